"""Robot models (report section 4.1) and their velocity estimates (section 4.2).

Each frame, robot detections (already in the field frame) are matched against the models: a
detection may match any model closer than ``match_radii`` modelled radii; the first candidate is
the best until another is strictly better by, in turn, team colour (agreeing > unknown >
conflicting), distance (closer by more than ``match_distance_tolerance``) and history length
(longer); a tie keeps the current best. A model matches at most one detection per frame, so two
robots side by side stay two models, and detections that fit their best model best are matched
first. An unmatched detection starts a new model. Models inside the field of view that were not
detected lose one of their ``ttl_frames`` lives and go at zero; any model unmatched for
``model_timeout`` goes, in view or not.

The simpler alternative (``robot_model_mode="simple"``) keeps no tracks: every model inside the
field of view is dropped each frame and the frame's detections become new models.

Velocities are least-squares slopes of (t, x) and (t, y) over each model's position history. The
history is a ring buffer with running sums, so a fit costs a handful of float operations instead
of a pass over the buffer.

The models live in the arrays of a :class:`~cmdash_team.world_model.store.WorldArrays` and are
updated by its compiled kernels (:mod:`cmdash_team.world_model.kernels`); a :class:`RobotModel`
is a view of one model that follows it by id while it lives.
"""

from __future__ import annotations

import numpy as np

from cmdash_team.world_model import kernels as K
from cmdash_team.world_model.store import WorldArrays


class RobotModel:
    """One modelled robot, in the field frame: a view of its row in the world model's arrays.

    Attributes:
        id: Number unique among the models of one world model, for following a model over time.
    """

    __slots__ = ("_arrays", "_row", "id")

    def __init__(self, arrays: WorldArrays, row: int, model_id: int) -> None:
        self._arrays = arrays
        self._row = row
        self.id = model_id

    def _fields(self) -> np.ndarray:
        """This model's row of the model table (raises ``LookupError`` once the model is gone)."""
        a, k = self._arrays, self._row
        table = a.models[k, : a.counts[k, K.C_COUNT]]
        hit = np.flatnonzero(table[:, K.M_ID] == self.id)
        if not len(hit):
            raise LookupError(f"robot model {self.id} no longer exists")
        return table[hit[0]]

    def _history_buffer(self) -> np.ndarray:
        a, k = self._arrays, self._row
        hit = np.flatnonzero(a.models[k, : a.counts[k, K.C_COUNT], K.M_ID] == self.id)
        if not len(hit):
            raise LookupError(f"robot model {self.id} no longer exists")
        return a.hist[k, hit[0], : a.configs[k].history_capacity]

    # -- public reading -----------------------------------------------------------------------------
    @property
    def x(self) -> float:
        """Modelled x position (m)."""
        return float(self._fields()[K.M_X])

    @property
    def y(self) -> float:
        """Modelled y position (m)."""
        return float(self._fields()[K.M_Y])

    @property
    def ttl(self) -> int:
        """Lives left while in view and undetected (frames)."""
        return int(self._fields()[K.M_TTL])

    @property
    def last_seen(self) -> float:
        """Time of the last matching detection (s)."""
        return float(self._fields()[K.M_LAST_SEEN])

    @property
    def created(self) -> float:
        """Time of the first detection (s)."""
        return float(self._fields()[K.M_CREATED])

    @property
    def in_view(self) -> bool:
        """Whether the model was detected or lay inside the field of view in the latest frame."""
        return bool(self._fields()[K.M_IN_VIEW] != 0.0)

    @property
    def age(self) -> float:
        """Seconds since the last matching detection, as of the latest frame (s)."""
        return float(self._fields()[K.M_AGE])

    @property
    def position(self) -> np.ndarray:
        """``(2,)`` modelled position (m)."""
        return self._fields()[K.M_X : K.M_Y + 1].copy()

    @property
    def team(self) -> int:
        """Team colour by majority of the detections: 0 red, 1 blue, -1 unknown or undecided."""
        return int(self._fields()[K.M_TEAM])

    @property
    def history_len(self) -> int:
        """Number of positions in the history (at most the buffer's capacity)."""
        return int(self._fields()[K.M_N])

    def _fit(self) -> tuple[bool, float, float, float, float]:
        return K.fit_line(self._fields(), float(self._arrays.configs[self._row].min_velocity_samples))

    @property
    def velocity(self) -> np.ndarray | None:
        """``(2,)`` least-squares velocity (m/s) while in view with enough history, else ``None``."""
        if not self.in_view:
            return None
        ok, _, bx, _, by = self._fit()
        return np.array((bx, by)) if ok else None

    def velocity_estimate(self) -> tuple[float, float] | None:
        """``(vx, vy)`` from the history whether or not in view (m/s), or ``None`` if too short.

        The report shows velocities only for models in view; this is for callers that handle
        staleness themselves (e.g. a predicted position shortly after the robot left the view).
        """
        ok, _, bx, _, by = self._fit()
        return (bx, by) if ok else None

    def predict(self, time: float) -> np.ndarray:
        """``(2,)`` position at ``time`` along the fitted lines (m); the modelled position if no fit."""
        ok, ax, bx, ay, by = self._fit()
        if not ok:
            return self.position
        dt = time - float(self._fields()[K.M_T0])
        return np.array((ax + bx * dt, ay + by * dt))

    def history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The history oldest first: times (s), x (m) and y (m) as ``(n,)`` arrays (copies)."""
        m, buf = self._fields(), self._history_buffer()
        n, head = int(m[K.M_N]), int(m[K.M_HEAD])
        order = (head - n + np.arange(n)) % len(buf)
        return buf[order, 0].copy(), buf[order, 1].copy(), buf[order, 2].copy()

    def __repr__(self) -> str:
        v = self.velocity
        vs = "None" if v is None else f"({v[0]:.3f}, {v[1]:.3f})"
        return (f"RobotModel(id={self.id}, position=({self.x:.3f}, {self.y:.3f}), velocity={vs}, team={self.team}, "
                f"history_len={self.history_len}, ttl={self.ttl}, age={self.age:.2f})")
