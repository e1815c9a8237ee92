"""Estimates by source: the vocabulary of the prioritized estimate hierarchy (report section 4)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

import numpy as np

from cmdash_team.vision.percepts import TEAM_UNKNOWN

if TYPE_CHECKING:
    from cmdash_team.world_model.robot_models import RobotModel


class Source(IntEnum):
    """Where an estimate comes from; a lower value has higher priority."""

    VISION = 0
    """The robot's own camera, recently (within ``WorldModelConfig.vision_recent_age``)."""
    TEAMMATE = 1
    """A teammate's message."""
    MEMORY = 2
    """The robot's own older sightings, carried forward by prediction."""


@dataclass(frozen=True, slots=True, eq=False)
class Estimate:
    """One estimate of a quantity (the ball, or one robot) from one source, in the field frame.

    Attributes:
        position: ``(2,)`` position (m).
        velocity: ``(2,)`` velocity (m/s), or ``None`` when the source has no velocity estimate.
        age: Seconds since the source last observed the quantity (s).
        uncertainty: Standard deviation of the position per axis, including pose uncertainty (m).
        source: Where the estimate comes from.
        team: For robots: 0 red, 1 blue, -1 unknown; ``TEAM_UNKNOWN`` for the ball.
        sender: The teammate's id for ``Source.TEAMMATE``, else -1.
        model: The own robot model behind the estimate, else ``None``.
    """

    position: np.ndarray
    velocity: np.ndarray | None
    age: float
    uncertainty: float
    source: Source
    team: int = TEAM_UNKNOWN
    sender: int = -1
    model: RobotModel | None = None


@dataclass(frozen=True, slots=True, eq=False)
class TeammateInfo:
    """What the latest message of one teammate says about the teammate itself.

    Attributes:
        sender: Teammate's index within the team.
        pose: ``(3,)`` the teammate's own pose estimate ``x, y, theta`` (m, rad).
        confidence: The teammate's localization confidence in [0, 1].
        age: Seconds since the message was made (s).
        role: Announced role (see :class:`cmdash_team.messaging.Role`).
        intent: Announced intent (see :class:`cmdash_team.messaging.Intent`).
        comm: Learned communication vector (empty when unused).
    """

    sender: int
    pose: np.ndarray
    confidence: float
    age: float
    role: int
    intent: int
    comm: tuple[float, ...]
