"""Localization: Monte Carlo localization with sensor resetting, vectorized across robots.

Each robot estimates its own pose ``(x, y, theta)`` from its odometry and its percepts only
(section 3 of the CMDash'07 report). The integrator builds one :class:`BatchParticleFilter` for
all robots of a match (or a :class:`ParticleFilter` per robot; both give the same numbers)::

    from cmdash_team.localization import BatchParticleFilter, LocalizationConfig

    pf = BatchParticleFilter(8, LocalizationConfig(), rng=robot_generators,  # one Generator each
                             initial_poses=kickoff_poses)                   # (8, 3), or None entries
    est = pf.update(odometry, percepts)  # odometry (8, 3); percepts: 8 Percepts or None
    est.pose, est.covariance, est.confidence  # (8, 3), (8, 3, 3), (8,)

    pf.reset(rng=..., initial_poses=...)      # new episode
    pf.reset_robot(i, [(0.0, 1.8, -pi / 2), (0.0, -1.8, pi / 2)])  # e.g. re-entry after a penalty

``LocalizationConfig.method`` selects ``"sensor_resetting"`` (default), ``"mcl"`` or
``"augmented"``; ``backend`` selects the compiled (``"numba"``) or reference (``"numpy"``) path.
``python -m cmdash_team.localization.bench`` prints the timing and the recovery comparison.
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
    "bench_localization",
    "make_generators",
]


def bench_localization(*args, **kwargs) -> float:
    """Milliseconds per frame of the batch filter (see ``bench.bench_localization``)."""
    # Imported on use so that ``python -m cmdash_team.localization.bench`` runs the module once.
    from cmdash_team.localization.bench import bench_localization as bench

    return bench(*args, **kwargs)
