"""Rewards: the sparse goal reward plus optional named shaping terms.

Every term is computed for every robot each frame and reported, already weighted, in
``infos[agent]["reward_terms"]``; the reward is their sum. With the default weights only the
goal term is non-zero: +1 for every robot of the scoring team, -1 for the conceding team.
"""

from __future__ import annotations

import numpy as np

from cmdash_team.field import FieldSpec
from envs.soccer.config import TEAMS, RewardConfig


class RewardFunction:
    """Computes the weighted reward terms of one frame.

    Args:
        config: Term weights.
        team: ``(n,)`` team index of each robot (0 red, 1 blue).
        field: The field map (for attack directions).
    """

    def __init__(self, config: RewardConfig, team: np.ndarray, field: FieldSpec) -> None:
        self.config = config
        self.team = team
        self.n = len(team)
        self.attack = np.where(team == 0, field.attack_sign("red"), field.attack_sign("blue"))
        self.names = config.terms()
        self._zero_terms = dict.fromkeys(self.names, 0.0)
        self._shaping = any(getattr(config, name) for name in self.names if name != "goal")
        self._index = {a: i for i, a in enumerate(self._agent_names())}

    def reset(self) -> None:
        """Nothing carries over between episodes; kept for symmetry with the other components."""

    def __call__(self, events: tuple[dict, ...], kicked: tuple[int, ...], world, referee, active_before: np.ndarray,
                 agents: list[str]) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
        """Rewards and per-term breakdowns for ``agents`` after one frame."""
        c, n = self.config, self.n
        goal = 0.0
        for e in events:
            if e["type"] == "goal":
                goal += 1.0 if e["team"] == "red" else -1.0
        if goal == 0.0 and not self._shaping:
            # The common frame: no goal and no shaping terms, so every term is zero.
            zero = self._zero_terms
            return dict.fromkeys(agents, 0.0), {a: dict(zero) for a in agents}
        terms = np.zeros((len(self.names), n))
        # goal is +1 per red goal, -1 per blue goal; turn it into each robot's own sign.
        terms[0] = c.goal * goal * np.where(self.team == 0, 1.0, -1.0)
        if c.ball_progress:
            terms[1] = c.ball_progress * world.ball_velocity[0] * self.attack * world.frame_dt
        if c.ball_distance:
            d = np.hypot(world.poses[:, 0] - world.ball[0], world.poses[:, 1] - world.ball[1])
            terms[2] = np.where(referee.active, c.ball_distance * d * world.frame_dt, 0.0)
        if c.penalty:
            # Newly removed: on the field before the frame and not after it.
            terms[3] = c.penalty * (active_before & ~referee.active)
        if c.kick and kicked:
            terms[4, list(kicked)] = c.kick
        total = terms.sum(axis=0)
        index = self._index
        rewards = {a: float(total[index[a]]) for a in agents}
        breakdown = {a: {name: float(terms[k, index[a]]) for k, name in enumerate(self.names)} for a in agents}
        return rewards, breakdown

    def _agent_names(self) -> list[str]:
        k = self.n // 2
        return [f"{t}_{i}" for t in TEAMS for i in range(k)]
