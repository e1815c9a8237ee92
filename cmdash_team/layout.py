"""Fixed-size float vectors with named blocks, bounds and a decoder.

A :class:`Layout` is an ordered list of named blocks, each with a shape and bounds. It writes
blocks by name into preallocated rows and decodes a vector back into a dict of named arrays
(``layout.decode(vector)``), so nobody counts indices by hand; ``layout.describe()`` prints its
table. Every observation mode of the env is a Layout, and so is the robot's own belief vector.
The layouts always begin with :func:`game_blocks`: what the game controller and the robot's own
body sensors report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmdash_team.game import GAME_STATES

MAX_DIST = 8.0  # m; farther than any two points in the world
MAX_SCORE = 50.0


@dataclass(frozen=True)
class Block:
    """A named slice of an observation vector.

    Attributes:
        name: Field name in the decoded dict.
        shape: Shape of the block (its values are stored flat, row-major).
        low: Lower bound of every value.
        high: Upper bound of every value.
        doc: What the values mean, with units.
    """

    name: str
    shape: tuple[int, ...]
    low: float
    high: float
    doc: str

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1


class Layout:
    """An observation vector made of named blocks."""

    def __init__(self, blocks: list[Block]) -> None:
        self.blocks = tuple(blocks)
        self.slices: dict[str, slice] = {}
        start = 0
        for b in blocks:
            self.slices[b.name] = slice(start, start + b.size)
            start += b.size
        self.size = start
        self.low = np.concatenate([np.full(b.size, b.low, np.float32) for b in blocks])
        self.high = np.concatenate([np.full(b.size, b.high, np.float32) for b in blocks])
        self._shapes = {b.name: b.shape for b in blocks}

    def view(self, rows: np.ndarray, name: str) -> np.ndarray:
        """A writable view of block ``name`` in ``rows`` (shape ``(..., size)``), block-shaped."""
        sl = self.slices[name]
        return rows[..., sl].reshape(rows.shape[:-1] + self._shapes[name])

    def decode(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """Split an observation (or a batch) into its named, shaped blocks."""
        obs = np.asarray(obs)
        if obs.shape[-1] != self.size:
            raise ValueError(f"observation has {obs.shape[-1]} values, this layout has {self.size}")
        return {b.name: obs[..., self.slices[b.name]].reshape(obs.shape[:-1] + b.shape) for b in self.blocks}

    def describe(self) -> str:
        """A Markdown table of the layout."""
        lines = ["| slice | name | shape | bounds | meaning |", "|---|---|---|---|---|"]
        for b in self.blocks:
            s = self.slices[b.name]
            lines.append(f"| {s.start}:{s.stop} | {b.name} | {b.shape} | [{b.low:g}, {b.high:g}] | {b.doc} |")
        return "\n".join(lines)


def game_blocks() -> list[Block]:
    """Blocks every observation mode shares: game state and the robot's own body sensors."""
    return [
        Block("game_state", (len(GAME_STATES),), 0, 1, "one-hot: " + ", ".join(GAME_STATES)),
        Block("penalized", (), 0, 1, "1 while this robot serves a removal"),
        Block("penalty_left", (), 0, 1, "seconds of removal left / removal duration"),
        Block("own_kickoff", (), 0, 1, "1 if this robot's team has the current kick-off"),
        Block("score", (2,), 0, MAX_SCORE, "goals of own team, of the opponent"),
        Block("clock", (), 0, 1, "seconds of play left in the half / half duration"),
        Block("half", (), 0, 1, "(half index - 1) / max(1, halves - 1)"),
        Block("odometry", (3,), -1, 1, "own walk since the last frame: dx, dy (m), dtheta (rad), robot frame"),
        Block("head_pan", (), -math.pi / 2, math.pi / 2, "head pan angle (rad), + left"),
        Block("holding", (), 0, 1, "1 while the ball is held under the chin (chin sensor)"),
        Block("kicking", (), 0, 1, "1 while a kick motion is running"),
        Block("hold_time", (), 0, 10, "seconds the ball has been held"),
    ]


