"""Observation layouts: fixed-size float32 vectors with named fields, bounds and a decoder.

Every observation mode is a :class:`Layout`: an ordered list of named blocks, each with a shape
and bounds. The layout gives the gymnasium ``Box``, writes blocks by name into preallocated rows,
and decodes a vector back into a dict of named arrays (``layout.decode(obs)``), so a user never
counts indices by hand. ``layout.describe()`` prints the table for the env card.

Observations are in the robot's own terms so one policy can play either colour: robot-frame
detections in ``detections`` mode; in ``state`` mode the field is seen from the agent's team,
which always attacks +x (blue's coordinates are rotated by 180 degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from envs.soccer.config import GAME_STATES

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

    def space(self) -> spaces.Box:
        """The gymnasium Box of this layout."""
        return spaces.Box(low=self.low.copy(), high=self.high.copy(), dtype=np.float32)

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


def detections_layout(n_robots: int, n_landmarks: int, n_line_points: int, comm: int) -> Layout:
    """Layout of ``obs_mode="detections"``: this frame's camera detections and own sensors.

    Args:
        n_robots: Robot slots (all other robots plus one for a false positive).
        n_landmarks: Landmark slots, one per landmark id of the field map.
        n_line_points: Field-line point slots.
        comm: Received learned-message floats (teammates x comm_dim).
    """
    blocks = game_blocks() + [
        Block("ball", (3,), -math.pi, MAX_DIST, "seen (0/1), distance (m), bearing (rad) of the ball"),
        Block("robots", (n_robots, 5), -math.pi, MAX_DIST,
              "per slot, nearest first: present, distance (m), bearing (rad), same colour as me, other colour"),
        Block("landmarks", (n_landmarks, 3), -math.pi, MAX_DIST,
              "per landmark id (field.landmarks): seen, distance (m), bearing (rad)"),
        Block("lines", (n_line_points, 3), -MAX_DIST, MAX_DIST, "field-line points: present, x, y (m, robot frame)"),
    ]
    if comm:
        blocks.append(Block("comm", (comm,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


def state_layout(team_size: int, comm: int) -> Layout:
    """Layout of ``obs_mode="state"``: normalized ground truth from the agent's team's side."""
    robot_doc = "x/3, y/2, cos, sin of heading, vx, vy (m/s), omega/4 (rad/s), penalized"
    blocks = game_blocks() + [
        Block("self", (8,), -2, 2, "own " + robot_doc),
        Block("teammates", (max(team_size - 1, 0), 8), -2, 2, "teammates' " + robot_doc),
        Block("opponents", (team_size, 8), -2, 2, "opponents' " + robot_doc),
        Block("ball_state", (4,), -5, 5, "ball x/3, y/2, vx, vy (m/s)"),
    ]
    if comm:
        blocks.append(Block("comm", (comm,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


def global_state_layout(n_robots: int) -> Layout:
    """Layout of ``env.state()``: ground truth in the field frame for centralized critics."""
    return Layout([
        Block("robots", (n_robots, 8), -2, 2, "per agent: x/3, y/2, cos, sin, vx, vy, omega/4, penalized"),
        Block("ball_state", (4,), -5, 5, "ball x/3, y/2, vx, vy (m/s)"),
        Block("game_state", (len(GAME_STATES),), 0, 1, "one-hot: " + ", ".join(GAME_STATES)),
        Block("score", (2,), 0, MAX_SCORE, "red goals, blue goals"),
        Block("clock", (), 0, 1, "seconds of play left in the half / half duration"),
        Block("kickoff_red", (), 0, 1, "1 if red has the kick-off"),
    ])
