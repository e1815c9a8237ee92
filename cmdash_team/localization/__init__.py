"""Localization: Monte Carlo localization with sensor resetting, vectorized across robots.

The integrator builds one :class:`BatchParticleFilter` for all robots of a match (or a
:class:`ParticleFilter` per robot), calls ``reset(rng, initial_poses)`` at the start of an
episode and ``update(odometry, percepts)`` once per camera frame; see ``filter.py``.
"""

from cmdash_team.localization.config import BACKENDS, METHODS, LocalizationConfig
from cmdash_team.localization.filter import (
    BatchParticleFilter,
    ParticleFilter,
    PoseEstimate,
    PoseEstimates,
    make_generators,
)

__all__ = [
    "BACKENDS",
    "METHODS",
    "BatchParticleFilter",
    "LocalizationConfig",
    "ParticleFilter",
    "PoseEstimate",
    "PoseEstimates",
    "make_generators",
]
