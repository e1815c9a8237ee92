"""The Policy protocol: who drives the robots.

A policy maps one robot's observation to its action. One instance may drive several robots (a
whole team), so per-robot memory is keyed by the agent name. Before the first episode the match
runner calls :meth:`Policy.bind` with the env's observation layouts and action spaces, then
:meth:`Policy.reset` at the start of every episode.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from gymnasium import spaces

from cmdash_team.layout import Layout


@runtime_checkable
class Policy(Protocol):
    """What the arena needs from a policy.

    Attributes:
        name: Registry name, e.g. ``"chaser"``.
        obs_mode: Observation mode the policy reads (the match builds the env from it).
        action_mode: Action mode the policy writes.
    """

    name: str
    obs_mode: str
    action_mode: str

    def bind(self, layouts: dict[str, Layout], action_spaces: dict[str, spaces.Space]) -> None:
        """Learn the observation layout and action space of each agent it may drive."""

    def reset(self, seed: int | None = None) -> None:
        """Forget per-episode memory and reseed any randomness."""

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        """The action of ``agent`` for ``observation``."""


class BasePolicy:
    """Shared plumbing: layouts and action spaces per agent, a seeded Generator."""

    name = "base"
    obs_mode = "detections"
    action_mode = "motion"

    def __init__(self) -> None:
        self.layouts: dict[str, Layout] = {}
        self.action_spaces: dict[str, spaces.Space] = {}
        self.rng = np.random.default_rng(0)

    def bind(self, layouts: dict[str, Layout], action_spaces: dict[str, spaces.Space]) -> None:
        self.layouts.update(layouts)
        self.action_spaces.update(action_spaces)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def _space(self, agent: str) -> spaces.Box:
        try:
            return self.action_spaces[agent]
        except KeyError:
            raise ValueError(f"{self.name} policy was not bound to agent {agent!r}; call bind() first") from None

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError
