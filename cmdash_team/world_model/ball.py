"""The ball model: a Kalman filter in the field frame with friction-aware prediction.

The state is position and velocity. Process noise (white acceleration) and measurement noise are
isotropic, and the friction scales the velocity vector by one scalar, so the x and y axes share
one 2x2 covariance (position, cross, velocity) that stays identical for both: the filter is a few
float operations per frame, with no matrices and no allocation.
"""

from __future__ import annotations

import math

import numpy as np

from cmdash_team.world_model.config import WorldModelConfig
from cmdash_team.world_model.estimates import Source


def roll(x: float, y: float, vx: float, vy: float, dt: float, deceleration: float) -> tuple[float, float, float, float]:
    """Carry a rolling ball forward by ``dt`` under constant rolling deceleration.

    Args:
        x, y: Position (m).
        vx, vy: Velocity (m/s).
        dt: Time to roll (s, >= 0).
        deceleration: Rolling deceleration (m/s^2); the ball stops rather than reverses.

    Returns:
        ``(x, y, vx, vy)`` after ``dt``.
    """
    speed = math.hypot(vx, vy)
    if speed == 0.0 or dt <= 0.0:
        return x, y, vx, vy
    if deceleration <= 0.0:
        return x + vx * dt, y + vy * dt, vx, vy
    if speed > deceleration * dt:
        # Distance along the motion is speed*dt - a*dt^2/2; s is that over speed.
        s = dt - 0.5 * deceleration * dt * dt / speed
        k = 1.0 - deceleration * dt / speed
    else:
        s = 0.5 * speed / deceleration  # stops after speed/a, having covered speed^2 / (2a)
        k = 0.0
    return x + vx * s, y + vy * s, vx * k, vy * k


class BallModel:
    """The robot's own ball estimate from its own camera (the filter and its bookkeeping).

    Attributes:
        valid: Whether there is an own estimate at all (seen, not timed out, not lost in view).
        last_seen: Time of the last own sighting (s), or -inf.
        last_seen_x: Filtered x right after the last own sighting (m).
        last_seen_y: Filtered y right after the last own sighting (m).
        x: Estimated x now (m).
        y: Estimated y now (m).
        vx: Estimated x velocity now (m/s).
        vy: Estimated y velocity now (m/s).
        seen: Whether the ball was seen in the latest frame.
        missed_in_view: Consecutive frames the estimate lay in view without a sighting.
    """

    __slots__ = (
        "_cfg",
        "_gate2",
        "_pp",
        "_pv",
        "_q",
        "_time",
        "_vv",
        "last_seen",
        "last_seen_x",
        "last_seen_y",
        "missed_in_view",
        "seen",
        "valid",
        "vx",
        "vy",
        "x",
        "y",
    )

    def __init__(self, config: WorldModelConfig) -> None:
        self._cfg = config
        self._q = config.ball_accel_noise ** 2
        self._gate2 = config.ball_gate_sigma ** 2
        self.reset()

    def reset(self) -> None:
        """Forget the ball."""
        self.x = self.y = self.vx = self.vy = 0.0
        self._pp = self._pv = self._vv = 0.0
        self._time = 0.0
        self.last_seen = -math.inf
        self.last_seen_x = self.last_seen_y = 0.0
        self.valid = False
        self.seen = False
        self.missed_in_view = 0

    # -- filter -------------------------------------------------------------------------------------
    def predict(self, time: float) -> None:
        """Advance the estimate to ``time`` (s): friction on the mean, constant-velocity spread.

        The covariance uses the constant-velocity model even after friction has stopped the mean,
        so a resting ball's velocity stays open to the next kick instead of becoming certain.
        """
        dt = time - self._time
        self._time = time
        if not self.valid or dt <= 0.0:
            return
        self.x, self.y, self.vx, self.vy = roll(self.x, self.y, self.vx, self.vy, dt, self._cfg.ball_deceleration)
        q, pv, vv = self._q, self._pv, self._vv
        dt2 = dt * dt
        self._pp += 2.0 * dt * pv + dt2 * vv + 0.25 * q * dt2 * dt2
        self._pv = pv + dt * vv + 0.5 * q * dt2 * dt
        self._vv = vv + q * dt2

    def measure(self, zx: float, zy: float, variance: float) -> None:
        """Fuse one field-frame position measurement (m) of per-axis ``variance`` (m^2).

        Call :meth:`predict` for the measurement's time first. A measurement beyond the gate
        (a kick the model could not follow, or a jump of the robot's own pose) restarts the track.
        """
        ix, iy = zx - self.x, zy - self.y
        s = self._pp + variance
        if not self.valid or (ix * ix + iy * iy) > self._gate2 * s:
            self.x, self.y, self.vx, self.vy = zx, zy, 0.0, 0.0
            self._pp, self._pv, self._vv = variance, 0.0, self._cfg.ball_initial_speed_sigma ** 2
        else:
            kp, kv = self._pp / s, self._pv / s
            self.x += kp * ix
            self.y += kp * iy
            self.vx += kv * ix
            self.vy += kv * iy
            self._vv -= kv * self._pv
            self._pv *= 1.0 - kp
            self._pp *= 1.0 - kp
        self.valid = True
        self.seen = True
        self.missed_in_view = 0
        self.last_seen = self._time
        self.last_seen_x, self.last_seen_y = self.x, self.y

    # -- reading ------------------------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """``(2,)`` estimated position now (m)."""
        return np.array((self.x, self.y))

    @property
    def velocity(self) -> np.ndarray:
        """``(2,)`` estimated velocity now (m/s)."""
        return np.array((self.vx, self.vy))

    @property
    def last_seen_position(self) -> np.ndarray:
        """``(2,)`` filtered position right after the last own sighting (m)."""
        return np.array((self.last_seen_x, self.last_seen_y))

    @property
    def age(self) -> float:
        """Seconds since the last own sighting (s); inf if never seen."""
        return self._time - self.last_seen

    @property
    def uncertainty(self) -> float:
        """Standard deviation of the position estimate per axis (m)."""
        return math.sqrt(self._pp)

    @property
    def velocity_uncertainty(self) -> float:
        """Standard deviation of the velocity estimate per axis (m/s)."""
        return math.sqrt(self._vv)

    @property
    def source(self) -> Source | None:
        """``VISION`` if seen recently, ``MEMORY`` if predicted from older sightings, ``None`` if invalid."""
        if not self.valid:
            return None
        return Source.VISION if self.age <= self._cfg.vision_recent_age else Source.MEMORY

    def __repr__(self) -> str:
        if not self.valid:
            return "BallModel(invalid)"
        return (f"BallModel(position=({self.x:.3f}, {self.y:.3f}), velocity=({self.vx:.3f}, {self.vy:.3f}), "
                f"age={self.age:.2f}, uncertainty={self.uncertainty:.3f}, source={self.source.name})")
