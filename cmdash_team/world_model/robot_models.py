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
"""

from __future__ import annotations

import math

import numpy as np

from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN
from cmdash_team.world_model.config import WorldModelConfig
from cmdash_team.world_model.view import ViewWedge


class RobotModel:
    """One modelled robot, in the field frame.

    Attributes:
        id: Number unique among the models of one world model, for following a model over time.
        x: Modelled x position (m).
        y: Modelled y position (m).
        ttl: Lives left while in view and undetected (frames).
        last_seen: Time of the last matching detection (s).
        created: Time of the first detection (s).
        in_view: Whether the model was detected or lay inside the field of view in the latest frame.
        age: Seconds since the last matching detection, as of the latest frame (s).
    """

    __slots__ = (
        "_blue",
        "_frame",
        "_head",
        "_ht",
        "_hx",
        "_hy",
        "_min_n",
        "_n",
        "_red",
        "_st",
        "_stt",
        "_stx",
        "_sty",
        "_sx",
        "_sy",
        "_t0",
        "_team",
        "age",
        "created",
        "id",
        "in_view",
        "last_seen",
        "ttl",
        "x",
        "y",
    )

    def __init__(self, model_id: int, time: float, x: float, y: float, team: int, ttl: int, capacity: int,
                 min_samples: int) -> None:
        self.id = model_id
        self.x, self.y = x, y
        self.ttl = ttl
        self.created = self.last_seen = time
        self.in_view = True
        self.age = 0.0
        self._red = self._blue = 0
        self._team = TEAM_UNKNOWN
        self.count_colour(team)
        self._ht = [0.0] * capacity
        self._hx = [0.0] * capacity
        self._hy = [0.0] * capacity
        self._min_n = min_samples
        self._frame = -1
        self.clear_history()
        self._add(time, x, y)

    # -- public reading -----------------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """``(2,)`` modelled position (m)."""
        return np.array((self.x, self.y))

    @property
    def team(self) -> int:
        """Team colour by majority of the detections: 0 red, 1 blue, -1 unknown or undecided."""
        return self._team

    def count_colour(self, team: int) -> None:
        """Count one detection's team colour (``TEAM_UNKNOWN`` counts for neither) into the majority."""
        if team == TEAM_RED:
            self._red += 1
        elif team == TEAM_BLUE:
            self._blue += 1
        else:
            return
        self._team = TEAM_RED if self._red > self._blue else TEAM_BLUE if self._blue > self._red else TEAM_UNKNOWN

    @property
    def history_len(self) -> int:
        """Number of positions in the history (at most the buffer's capacity)."""
        return self._n

    @property
    def velocity(self) -> np.ndarray | None:
        """``(2,)`` least-squares velocity (m/s) while in view with enough history, else ``None``."""
        if not self.in_view:
            return None
        fit = self._fit()
        return None if fit is None else np.array((fit[1], fit[3]))

    def velocity_estimate(self) -> tuple[float, float] | None:
        """``(vx, vy)`` from the history whether or not in view (m/s), or ``None`` if too short.

        The report shows velocities only for models in view; this is for callers that handle
        staleness themselves (e.g. a predicted position shortly after the robot left the view).
        """
        fit = self._fit()
        return None if fit is None else (fit[1], fit[3])

    def predict(self, time: float) -> np.ndarray:
        """``(2,)`` position at ``time`` along the fitted lines (m); the modelled position if no fit."""
        fit = self._fit()
        if fit is None:
            return self.position
        ax, bx, ay, by = fit
        dt = time - self._t0
        return np.array((ax + bx * dt, ay + by * dt))

    def history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The history oldest first: times (s), x (m) and y (m) as ``(n,)`` arrays (copies)."""
        cap = len(self._ht)
        order = [(self._head - self._n + i) % cap for i in range(self._n)]
        return (np.array([self._ht[i] for i in order]), np.array([self._hx[i] for i in order]),
                np.array([self._hy[i] for i in order]))

    def __repr__(self) -> str:
        v = self.velocity
        vs = "None" if v is None else f"({v[0]:.3f}, {v[1]:.3f})"
        return (f"RobotModel(id={self.id}, position=({self.x:.3f}, {self.y:.3f}), velocity={vs}, team={self.team}, "
                f"history_len={self._n}, ttl={self.ttl}, age={self.age:.2f})")

    # -- history ------------------------------------------------------------------------------------
    def clear_history(self) -> None:
        """Empty the position history (the modelled position stays)."""
        self._head = self._n = 0
        self._t0 = self._st = self._sx = self._sy = self._stt = self._stx = self._sty = 0.0

    def _add(self, t: float, x: float, y: float) -> None:
        cap = len(self._ht)
        if self._n == 0:
            self._t0 = t
        h = self._head
        tr = t - self._t0
        if self._n == cap:  # overwrite the oldest sample: take it out of the sums
            ot = self._ht[h] - self._t0
            ox, oy = self._hx[h], self._hy[h]
            self._st -= ot
            self._sx -= ox
            self._sy -= oy
            self._stt -= ot * ot
            self._stx -= ot * ox
            self._sty -= ot * oy
        else:
            self._n += 1
        self._ht[h], self._hx[h], self._hy[h] = t, x, y
        self._st += tr
        self._sx += x
        self._sy += y
        self._stt += tr * tr
        self._stx += tr * x
        self._sty += tr * y
        self._head = h = (h + 1) % cap
        if h == 0 and self._n == cap:
            self._rebase()

    def _rebase(self) -> None:
        # Once per buffer length: recompute the sums exactly, relative to the oldest sample, so that
        # neither rounding drift nor the size of t - t0 grows over a long game.
        t0 = self._ht[self._head % len(self._ht)]
        st = sx = sy = stt = stx = sty = 0.0
        for t, x, y in zip(self._ht, self._hx, self._hy):
            t -= t0
            st += t
            sx += x
            sy += y
            stt += t * t
            stx += t * x
            sty += t * y
        self._t0, self._st, self._sx, self._sy, self._stt, self._stx, self._sty = t0, st, sx, sy, stt, stx, sty

    def _fit(self) -> tuple[float, float, float, float] | None:
        """Intercepts and slopes ``(ax, bx, ay, by)`` of x and y against t - t0, or None."""
        n = self._n
        if n < self._min_n:
            return None
        den = n * self._stt - self._st * self._st
        if den <= 1e-12 * n * n:  # all samples at (nearly) one time: no slope
            return None
        bx = (n * self._stx - self._st * self._sx) / den
        by = (n * self._sty - self._st * self._sy) / den
        return (self._sx - bx * self._st) / n, bx, (self._sy - by * self._st) / n, by


class RobotTracker:
    """The set of robot models of one robot, updated once per camera frame.

    Args:
        config: World-model parameters (time-to-live, radii, timeout, history, mode).
    """

    def __init__(self, config: WorldModelConfig) -> None:
        self._cfg = config
        self._match2 = config.match_distance ** 2
        self._tol = config.match_distance_tolerance
        self._simple = config.robot_model_mode == "simple"
        self.models: list[RobotModel] = []
        self._frame = 0
        self._next_id = 0

    def reset(self) -> None:
        """Forget every model."""
        self.models.clear()
        self._frame = 0
        self._next_id = 0

    def update(self, time: float, detections: list[tuple[float, float, int]], view: ViewWedge) -> None:
        """Run one frame of section 4.1.

        Args:
            time: Frame time (s).
            detections: This frame's robot detections as field-frame ``(x, y, team)``.
            view: This frame's field of view (for time-to-live).
        """
        self._frame += 1
        if self._simple:
            self._update_simple(time, detections, view)
        else:
            self._update_tracking(time, detections, view)

    def _new(self, time: float, x: float, y: float, team: int) -> RobotModel:
        cfg = self._cfg
        m = RobotModel(self._next_id, time, x, y, team, cfg.ttl_frames, cfg.history_capacity,
                       cfg.min_velocity_samples)
        m._frame = self._frame
        self._next_id += 1
        self.models.append(m)
        return m

    def _best_match(self, dx: float, dy: float, dteam: int) -> tuple[RobotModel | None, float, int]:
        """The report's rule: the first candidate is the best until another fits strictly better.

        Returns the best model not yet matched this frame, its distance (m) and colour fit.
        """
        frame, match2, tol = self._frame, self._match2, self._tol
        best: RobotModel | None = None
        best_d, best_c = 0.0, 0
        for m in self.models:
            if m._frame == frame:  # already took a detection this frame
                continue
            ex, ey = m.x - dx, m.y - dy
            d2 = ex * ex + ey * ey
            if d2 >= match2:
                continue
            d = math.sqrt(d2)
            # Colour fit: 2 if the team colours agree, 1 if either is unknown, 0 if they conflict.
            mteam = m._team
            c = 1 if dteam == TEAM_UNKNOWN or mteam == TEAM_UNKNOWN else 2 if dteam == mteam else 0
            if (best is None or c > best_c
                    or (c == best_c and (d < best_d - tol or (d <= best_d + tol and m._n > best._n)))):
                best, best_d, best_c = m, d, c
        return best, best_d, best_c

    def _fit_rank(self, det: tuple[float, float, int]) -> tuple[int, float]:
        m, d, c = self._best_match(*det)
        return (1, 0.0) if m is None else (-c, d)

    def _update_tracking(self, time: float, detections: list[tuple[float, float, int]], view: ViewWedge) -> None:
        cfg, frame = self._cfg, self._frame
        if len(detections) > 1 and self.models:
            # Detections that fit their best model best go first (colour, then distance), so a stray
            # detection (a false positive near a tracked robot) cannot take the model from the
            # detection that belongs to it and push the real robot into a duplicate model.
            detections = sorted(detections, key=self._fit_rank)
        for dx, dy, dteam in detections:
            best = self._best_match(dx, dy, dteam)[0]
            if best is None:
                self._new(time, dx, dy, dteam)
                continue
            g = cfg.position_gain
            best.x += g * (dx - best.x)
            best.y += g * (dy - best.y)
            if time - best.last_seen > cfg.history_reset_gap:
                best.clear_history()
            best._add(time, dx, dy)
            best.last_seen = time
            best.ttl = cfg.ttl_frames
            best._frame = frame
            best.count_colour(dteam)
        self._age_and_expire(time, view)

    def _update_simple(self, time: float, detections: list[tuple[float, float, int]], view: ViewWedge) -> None:
        cfg, match2 = self._cfg, self._match2
        rmin, rmax = cfg.view_range_min, cfg.view_range

        def replaced(m: RobotModel) -> bool:
            # In view: cleared. Also any model a detection lands on (a detection beyond the nominal
            # range, say), since the detection replaces it; otherwise it would become a duplicate.
            if view.contains(m.x, m.y, rmin, rmax):
                return True
            return any((m.x - dx) ** 2 + (m.y - dy) ** 2 < match2 for dx, dy, _ in detections)

        if self.models:
            self.models[:] = [m for m in self.models if not replaced(m)]
        for m in self.models:
            m.in_view = False
            m.age = time - m.last_seen
        if self.models:
            self.models[:] = [m for m in self.models if m.age <= cfg.model_timeout]
        for dx, dy, dteam in detections:
            self._new(time, dx, dy, dteam)

    def _age_and_expire(self, time: float, view: ViewWedge) -> None:
        cfg, frame = self._cfg, self._frame
        rmin, rmax, timeout = cfg.view_range_min, cfg.view_range, cfg.model_timeout
        dead = False
        for m in self.models:
            if m._frame == frame:
                m.in_view = True
                m.age = 0.0
                continue
            m.age = time - m.last_seen
            m.in_view = inside = view.contains(m.x, m.y, rmin, rmax)
            if inside:
                m.ttl -= 1
            if m.ttl <= 0 or m.age > timeout:
                dead = True
        if dead:
            self.models[:] = [m for m in self.models if m.ttl > 0 and m.age <= timeout]
