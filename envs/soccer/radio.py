"""The team radio: broadcast within a team, with latency, loss, a send-rate budget and a size cap.

Each robot hands the radio an encoded message; the radio delivers a copy to every teammate after
the latency, losing each copy independently with the loss probability (a broadcast over venue
wireless, seen from each receiver). A token bucket per robot enforces the send-rate budget: a
message over budget is dropped at the sender and counted. Every random draw comes from the
radio's own Generator, so lost and late messages are reproducible from the seed.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, fields

import numpy as np

#: Uniform numbers the radio draws from its stream at a time (count). They are used in the order
#: drawn, so every copy gets the numbers it would get from one draw per message.
DRAW_BLOCK = 256


@dataclass(frozen=True)
class RadioConfig:
    """Radio parameters (defaults: AIBO-era venue wireless, SPL-style budget).

    Attributes:
        latency: Delay from send to delivery (s).
        latency_jitter: Extra delay, uniform in [0, jitter] per delivered copy (s).
        loss: Probability that one receiver misses one message (unitless).
        rate: Messages a robot may send per second, on average (1/s).
        burst: Messages a robot may send at once after being quiet (count).
        max_bytes: Largest message the radio carries (bytes).
    """

    latency: float = 0.05
    latency_jitter: float = 0.0
    loss: float = 0.1
    rate: float = 5.0
    burst: float = 1.0
    max_bytes: int = 128

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"RadioConfig.{f.name} must be a finite number >= 0, got {v!r}")
        if self.loss > 1:
            raise ValueError(f"RadioConfig.loss must be in [0, 1], got {self.loss}")
        if self.burst < 1:
            raise ValueError(f"RadioConfig.burst must be >= 1, got {self.burst}")


class Radio:
    """Per-team message delivery for one match.

    Args:
        team: ``(n,)`` team index of each robot; messages reach the sender's teammates only.
        config: Latency, loss, budget and size cap.
        rng: The radio's random stream.
    """

    def __init__(self, team: np.ndarray, config: RadioConfig, rng: np.random.Generator) -> None:
        self.team = np.asarray(team)
        self.n = len(self.team)
        self.config = config
        self.mates = [np.flatnonzero((self.team == self.team[i]) & (np.arange(self.n) != i)).tolist()
                      for i in range(self.n)]
        self.reset(rng)

    def reset(self, rng: np.random.Generator) -> None:
        """Empty the air and refill every budget."""
        self.rng = rng
        self._draws: list[float] = []  # drawn uniform numbers, used from _next_draw on
        self._next_draw = 0
        self.tokens = [float(self.config.burst)] * self.n  # messages each robot may send now
        self.last_time = 0.0
        self._queue: list[tuple[float, int, int, int, bytes]] = []
        self._seq = 0
        self.sent = 0
        self.over_budget = 0
        self.lost = 0
        self.delivered = 0

    def _refill(self, now: float) -> None:
        dt = now - self.last_time
        if dt > 0:
            gain, burst = dt * self.config.rate, float(self.config.burst)
            self.tokens = [burst if burst < t + gain else t + gain for t in self.tokens]  # min(t + gain, burst)
            self.last_time = now

    def send(self, sender: int, now: float, payload: bytes) -> bool:
        """Broadcast ``payload`` from robot ``sender`` at time ``now``.

        Returns:
            True if the message went on the air, False if it was over the sender's rate budget.

        Raises:
            ValueError: the payload is not bytes or is over the size cap (nothing is sent).
        """
        cfg = self.config
        if not isinstance(payload, (bytes, bytearray)):
            raise ValueError(f"radio payload must be bytes, got {type(payload).__name__}")
        if len(payload) > cfg.max_bytes:
            raise ValueError(f"message of {len(payload)} bytes is over the radio's cap of {cfg.max_bytes}")
        self._refill(now)
        tokens = self.tokens
        if tokens[sender] < 1.0 - 1e-9:
            self.over_budget += 1
            return False
        tokens[sender] -= 1.0
        self.sent += 1
        mates = self.mates[sender]
        m = len(mates)
        if m == 0:
            return True
        draws = self._uniforms(2 * m)  # each copy's loss draw, then each copy's jitter draw
        payload = bytes(payload)
        loss, earliest, jitter = cfg.loss, now + cfg.latency, cfg.latency_jitter  # earliest: arrival with no jitter
        queue, seq = self._queue, self._seq
        for j, receiver in enumerate(mates):
            if draws[j] < loss:
                self.lost += 1
                continue
            heapq.heappush(queue, (earliest + jitter * draws[m + j], seq, receiver, sender, payload))
            seq += 1
        self._seq = seq
        return True

    def _uniforms(self, count: int) -> list[float]:
        """The next ``count`` uniform numbers in [0, 1) of the radio's stream, drawn in blocks."""
        i = self._next_draw
        if i + count > len(self._draws):
            self._draws = self._draws[i:] + self.rng.random(max(DRAW_BLOCK, count)).tolist()
            i = 0
        self._next_draw = i + count
        return self._draws[i : i + count]

    def deliver(self, now: float) -> dict[int, list[tuple[int, bytes]]]:
        """Messages arriving by ``now``: ``(sender, payload)`` in arrival order, for each robot that gets any.

        Most frames deliver to few robots or none, so only those robots have an inbox here.
        """
        inbox: dict[int, list[tuple[int, bytes]]] = {}
        q = self._queue
        due = now + 1e-9
        while q and q[0][0] <= due:
            _, _, receiver, sender, payload = heapq.heappop(q)
            items = inbox.get(receiver)
            if items is None:
                inbox[receiver] = [(sender, payload)]
            else:
                items.append((sender, payload))
            self.delivered += 1
        return inbox

    def drop_for(self, robot: int) -> None:
        """Discard what is on its way to ``robot`` (it was taken off the field)."""
        self._queue = [m for m in self._queue if m[2] != robot]
        heapq.heapify(self._queue)
