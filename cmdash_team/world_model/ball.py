"""The ball model: a Kalman filter in the field frame with friction-aware prediction.

The state is position and velocity. Process noise (white acceleration) and measurement noise are
isotropic, and the friction scales the velocity vector by one scalar, so the x and y axes share
one 2x2 covariance (position, cross, velocity) that stays identical for both: the filter is a few
float operations per frame, with no matrices and no allocation. The filter's state is a row of a
:class:`~cmdash_team.world_model.store.WorldArrays`, run by the compiled kernels
(:func:`~cmdash_team.world_model.kernels.ball_predict`, :func:`~cmdash_team.world_model.kernels.ball_measure`);
:class:`BallModel` reads and drives that row.
"""

from __future__ import annotations

import math

import numpy as np

from cmdash_team.world_model import kernels as K
from cmdash_team.world_model.estimates import Source
from cmdash_team.world_model.kernels import roll
from cmdash_team.world_model.store import WorldArrays

__all__ = ["BallModel", "roll"]


class BallModel:
    """The robot's own ball estimate from its own camera (the filter and its bookkeeping).

    Args:
        arrays: The state arrays holding the filter.
        row: The filter's row in ``arrays``.
    """

    __slots__ = ("_arrays", "_row")

    def __init__(self, arrays: WorldArrays, row: int) -> None:
        self._arrays = arrays
        self._row = row

    @property
    def _b(self) -> np.ndarray:
        return self._arrays.balls[self._row]

    def reset(self) -> None:
        """Forget the ball."""
        b = self._b
        b[:] = 0.0
        b[K.B_LAST_SEEN] = -math.inf

    # -- filter -------------------------------------------------------------------------------------
    def predict(self, time: float) -> None:
        """Advance the estimate to ``time`` (s): friction on the mean, constant-velocity spread."""
        K.ball_predict(self._arrays.params[self._row], self._b, float(time))

    def measure(self, zx: float, zy: float, variance: float) -> None:
        """Fuse one field-frame position measurement (m) of per-axis ``variance`` (m^2).

        Call :meth:`predict` for the measurement's time first. A measurement beyond the gate
        (a kick the model could not follow, or a jump of the robot's own pose) restarts the track.
        """
        K.ball_measure(self._arrays.params[self._row], self._b, float(zx), float(zy), float(variance))

    # -- reading ------------------------------------------------------------------------------------
    @property
    def valid(self) -> bool:
        """Whether there is an own estimate at all (seen, not timed out, not lost in view)."""
        return bool(self._b[K.B_VALID] != 0.0)

    @property
    def seen(self) -> bool:
        """Whether the ball was seen in the latest frame."""
        return bool(self._b[K.B_SEEN] != 0.0)

    @property
    def missed_in_view(self) -> int:
        """Consecutive frames the estimate lay in view without a sighting."""
        return int(self._b[K.B_MISSED])

    @property
    def last_seen(self) -> float:
        """Time of the last own sighting (s), or -inf."""
        return float(self._b[K.B_LAST_SEEN])

    @property
    def x(self) -> float:
        """Estimated x now (m)."""
        return float(self._b[K.B_X])

    @property
    def y(self) -> float:
        """Estimated y now (m)."""
        return float(self._b[K.B_Y])

    @property
    def vx(self) -> float:
        """Estimated x velocity now (m/s)."""
        return float(self._b[K.B_VX])

    @property
    def vy(self) -> float:
        """Estimated y velocity now (m/s)."""
        return float(self._b[K.B_VY])

    @property
    def last_seen_x(self) -> float:
        """Filtered x right after the last own sighting (m)."""
        return float(self._b[K.B_LAST_X])

    @property
    def last_seen_y(self) -> float:
        """Filtered y right after the last own sighting (m)."""
        return float(self._b[K.B_LAST_Y])

    @property
    def position(self) -> np.ndarray:
        """``(2,)`` estimated position now (m)."""
        return self._b[K.B_X : K.B_Y + 1].copy()

    @property
    def velocity(self) -> np.ndarray:
        """``(2,)`` estimated velocity now (m/s)."""
        return self._b[K.B_VX : K.B_VY + 1].copy()

    @property
    def last_seen_position(self) -> np.ndarray:
        """``(2,)`` filtered position right after the last own sighting (m)."""
        return self._b[K.B_LAST_X : K.B_LAST_Y + 1].copy()

    @property
    def age(self) -> float:
        """Seconds since the last own sighting (s); inf if never seen."""
        b = self._b
        return float(b[K.B_TIME] - b[K.B_LAST_SEEN])

    @property
    def uncertainty(self) -> float:
        """Standard deviation of the position estimate per axis (m)."""
        return math.sqrt(self._b[K.B_PP])

    @property
    def velocity_uncertainty(self) -> float:
        """Standard deviation of the velocity estimate per axis (m/s)."""
        return math.sqrt(self._b[K.B_VV])

    @property
    def source(self) -> Source | None:
        """``VISION`` if seen recently, ``MEMORY`` if predicted from older sightings, ``None`` if invalid."""
        if not self.valid:
            return None
        return Source.VISION if self.age <= self._arrays.configs[self._row].vision_recent_age else Source.MEMORY

    def __repr__(self) -> str:
        if not self.valid:
            return "BallModel(invalid)"
        return (f"BallModel(position=({self.x:.3f}, {self.y:.3f}), velocity=({self.vx:.3f}, {self.vy:.3f}), "
                f"age={self.age:.2f}, uncertainty={self.uncertainty:.3f}, source={self.source.name})")
