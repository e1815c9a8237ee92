"""Snapshots of the true world, for tests, metrics, rendering and centralized critics.

Policies never see these: a robot's observation comes from its own sensors. The env builds one
:class:`Truth` per call of ``env.unwrapped.truth()``; it holds copies, so it never changes after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Truth:
    """The true state of the world at one instant.

    Attributes:
        agents: Agent names, in the order of the per-robot arrays below.
        poses: ``(n, 3)`` true poses ``x, y, theta`` (m, rad), field frame.
        velocities: ``(n, 3)`` true velocities ``vx, vy, omega`` (m/s, rad/s), field frame.
        head_pans: ``(n,)`` head pan angles (rad).
        ball: ``(2,)`` ball position (m).
        ball_velocity: ``(2,)`` ball velocity (m/s).
        ball_holder: Agent holding the ball under its chin, or ``None``.
        penalized: Agent -> seconds of removal left (only penalized agents appear).
        penalty_reasons: Agent -> the rule that removed it (only penalized agents appear).
        score: ``{"red": goals, "blue": goals}``.
        game_state: ``"initial"``, ``"ready"``, ``"set"``, ``"playing"`` or ``"finished"``.
        kickoff_team: Team that has (or last had) the kick-off.
        half: 1-based index of the current half.
        clock: Seconds of play left in the current half.
        time: Simulated seconds since reset.
        cycle: Parallel steps since reset.
    """

    agents: tuple[str, ...]
    poses: np.ndarray
    velocities: np.ndarray
    head_pans: np.ndarray
    ball: np.ndarray
    ball_velocity: np.ndarray
    ball_holder: str | None
    penalized: dict[str, float]
    penalty_reasons: dict[str, str]
    score: dict[str, int]
    game_state: str
    kickoff_team: str
    half: int
    clock: float
    time: float
    cycle: int

    def pose(self, agent: str) -> np.ndarray:
        """True pose of ``agent``."""
        return self.poses[self.agents.index(agent)]
