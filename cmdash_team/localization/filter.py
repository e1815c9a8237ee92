"""Monte Carlo localization for a batch of robots, with sensor resetting (Lenser and Veloso 2000).

One :class:`BatchParticleFilter` holds the particles of B robots as a ``(B, N, 3)`` array, so the
environment updates all robots of a match in one call; :class:`ParticleFilter` is the same thing
for one robot. Each frame:

1. every particle moves by the robot's odometry plus noise (``motion_model``) and is clamped to
   the carpet (robots cannot leave it without being removed);
2. with observations, each particle is weighted by how well it explains the landmark and line
   percepts (``sensor_model``);
3. the recovery strategy chosen by ``config.method`` decides how many particles to replace:
   sensor resetting draws ``N * (1 - p / P)`` of them from the landmark observations when the
   mean per-landmark likelihood ``p`` falls below ``P``; Augmented MCL injects poses uniform on
   the carpet with probability ``max(0, 1 - w_fast / w_slow)``; plain MCL never replaces any;
4. low-variance resampling draws the other particles (``resampling``);
5. the estimate is the weighted mean (circular in heading) with its covariance and a confidence.

Randomness comes only from one ``numpy.random.Generator`` per robot, consumed in a fixed order
per frame (motion noise, then Augmented MCL's injection coins, the resampling offset, the new
poses), so a batch of B robots equals B single-robot filters given the same generators.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cmdash_team.field import FIELD, FieldSpec
from cmdash_team.localization.config import LocalizationConfig
from cmdash_team.localization.motion_model import apply_motion
from cmdash_team.localization.resampling import low_variance_indices
from cmdash_team.localization.resetting import poses_around, poses_from_landmarks, uniform_poses
from cmdash_team.localization.sensor_model import (
    NO_LANDMARKS,
    NO_LINE_POINTS,
    Observations,
    build_line_grid,
    landmark_loglik,
    line_loglik,
    pack_observations,
    pack_rows,
    percept_rows,
)

#: The filter's per-robot numbers, the rows of its ``_robot_numbers`` (in ``kernels.ROBOT_NUMBERS``' order):
#: the frame's mean per-landmark likelihood and effective sample size, the running likelihood
#: (quality), Augmented MCL's slow and fast averages, the resampling offsets, the headings'
#: resultant lengths and the confidence's exponent and factor.
_ROBOT_NUMBERS = ("_p", "_ess", "_quality", "_w_slow", "_w_fast", "_offsets", "_resultant", "_conf_exponent",
                  "_conf_factor")
#: Its per-robot flags, the rows of ``_robot_flags`` (``kernels.ROBOT_FLAGS``' order): whether the
#: kept cosines and sines are valid, whether the robot resamples this frame, whether its
#: Augmented MCL averages have started.
_ROBOT_FLAGS = ("_trig_ok", "_resample", "_avg_started")

RngLike = np.random.Generator | np.random.SeedSequence | int | Sequence[np.random.Generator] | None
PoseLike = Sequence[float] | np.ndarray


@dataclass(frozen=True)
class PoseEstimates:
    """The filter's belief for each of B robots after a frame.

    Attributes:
        pose: ``(B, 3)`` mean pose ``x, y, theta`` (m, m, rad); theta is the circular mean.
        covariance: ``(B, 3, 3)`` covariance of the particles about the mean (m^2, m rad, rad^2),
            heading deviations wrapped to [-pi, pi).
        confidence: ``(B,)`` in [0, 1]: 1 for a tight cloud whose heading agrees and that explains
            the recent landmarks; 0 for a lost robot. Product of ``exp(-spread / scale)``, the
            headings' mean resultant length and ``min(1, likelihood / reset_threshold)``.
        likelihood: ``(B,)`` running mean of the per-landmark observation likelihood (1).
        n_injected: ``(B,)`` particles replaced this frame by sensor resetting or injection.
    """

    pose: np.ndarray
    covariance: np.ndarray
    confidence: np.ndarray
    likelihood: np.ndarray
    n_injected: np.ndarray


@dataclass(frozen=True)
class PoseEstimate:
    """The filter's belief for one robot (fields as in :class:`PoseEstimates`, without the batch axis)."""

    pose: np.ndarray
    covariance: np.ndarray
    confidence: float
    likelihood: float
    n_injected: int


def make_generators(rng: RngLike, n: int) -> list[np.random.Generator]:
    """One Generator per robot.

    Args:
        rng: A sequence of ``n`` Generators (used as they are); a single Generator (used as it is
            when ``n == 1``, else ``n`` children are spawned from it); an int seed or SeedSequence
            (``n`` children spawned); or ``None`` (fresh OS entropy).
        n: Number of robots.
    """
    if isinstance(rng, np.random.Generator):
        return [rng] if n == 1 else list(rng.spawn(n))
    if rng is None or isinstance(rng, (int, np.integer, np.random.SeedSequence)):
        ss = (
            rng
            if isinstance(rng, np.random.SeedSequence)
            else np.random.SeedSequence(None if rng is None else int(rng))
        )
        return [np.random.default_rng(s) for s in ss.spawn(n)]
    gens = list(rng)
    if len(gens) != n or not all(isinstance(g, np.random.Generator) for g in gens):
        raise ValueError(f"expected {n} numpy Generators, got {len(gens)} items")
    return gens


class BatchParticleFilter:
    """Particle filters over ``(x, y, theta)`` for B robots, updated together.

    Args:
        n_robots: Number of robots B.
        config: Filter parameters; ``config.method`` selects sensor resetting, MCL or Augmented MCL.
        rng: Randomness, see :func:`make_generators`.
        field: The field map (landmark positions, lines, carpet).
        initial_poses: See :meth:`reset`.

    Example:
        >>> pf = BatchParticleFilter(8, rng=np.random.default_rng(0))
        >>> est = pf.update(np.zeros((8, 3)), [None] * 8)
        >>> est.pose.shape
        (8, 3)
    """

    def __init__(
        self,
        n_robots: int,
        config: LocalizationConfig | None = None,
        rng: RngLike = None,
        field: FieldSpec = FIELD,
        initial_poses: Sequence[PoseLike | None] | np.ndarray | None = None,
    ) -> None:
        if int(n_robots) != n_robots or n_robots < 1:
            raise ValueError(f"n_robots must be a positive integer, got {n_robots!r}")
        self.config = config if config is not None else LocalizationConfig()
        self.field = field
        self.n_robots = b = int(n_robots)
        self.n_particles = n = int(self.config.n_particles)
        self._positions = np.ascontiguousarray(field.landmark_positions())
        self._n_ids = len(self._positions)
        self._grid = build_line_grid(self.config, field)
        self._carpet = np.array([field.carpet_half_length, field.carpet_half_width])
        cfg = self.config
        self._motion_par = np.array(
            [
                cfg.odom_trans_noise,
                cfg.odom_rot_to_trans_noise,
                cfg.odom_rot_noise,
                cfg.odom_trans_to_rot_noise,
                cfg.odom_trans_floor,
                cfg.odom_rot_floor,
            ]
        )
        eps = cfg.landmark_outlier_prob
        self._lm_par = np.array(
            [
                cfg.landmark_distance_rel_std,
                cfg.landmark_distance_floor,
                cfg.landmark_bearing_std,
                math.log(eps) if eps > 0 else -np.inf,
                math.log1p(-eps),
            ]
        )
        self._grid_par = np.array([self._grid.x0, self._grid.y0, self._grid.inv_resolution])
        # Preallocated state and per-frame buffers: a frame allocates only small temporaries.
        self._particles = np.zeros((b, n, 3))
        self._weights = np.full((b, n), 1.0 / n)
        self._noise = np.zeros((b, n, 3))  # the numpy path's motion noise (the kernels draw their own)
        self._noise_rows = list(self._noise)  # robot b's (N, 3) view, filled by its Generator
        self._ll = np.zeros((b, n))
        # The per-robot numbers and flags (attributes named in _ROBOT_NUMBERS and _ROBOT_FLAGS) are
        # the rows of two arrays, which kernels.frame takes as two arguments.
        self._robot_numbers = np.zeros((len(_ROBOT_NUMBERS), b))
        self._robot_flags = np.zeros((len(_ROBOT_FLAGS), b), dtype=np.bool_)
        self._bind_robot_rows()
        self._inject = np.zeros((b, n, 3))
        self._scratch = np.zeros((n, 5))
        # The compiled path's packed percepts (see kernels.pack_frame); the landmark rows grow as needed.
        self._lm_rows = np.zeros((4 * b, 3))
        self._lm_off = np.zeros(b + 1, dtype=np.int64)
        self._pt_rows = np.zeros((b * cfg.max_line_points, 2))
        self._pt_off = np.zeros(b + 1, dtype=np.int64)
        self._plain_rows = True  # whether the last frame's percepts were plain arrays (see _pack_compiled)
        # Cosine and sine of each particle's heading, kept by the numba kernels (see kernels.py);
        # _trig_ok[b] is cleared whenever robot b's particles are set outside them.
        self._trig = np.zeros((b, n, 2))
        self._n_inject = np.zeros(b, dtype=np.int64)
        self._mean = np.zeros((b, 3))
        self._cov = np.zeros((b, 3, 3))
        self._conf = np.zeros(b)  # the confidence of the latest estimates (see _update_confidence)
        self._conf_par = np.array([cfg.confidence_pos_scale, cfg.reset_threshold])
        self._ones = np.ones(b)  # the confidence's upper bound, per robot
        self._resetting = cfg.method == "sensor_resetting"
        self._augmented = cfg.method == "augmented"
        self._alpha = np.array([cfg.alpha_slow, cfg.alpha_fast])  # Augmented MCL's averaging rates (1)
        ess_limit = math.inf if cfg.resample_ess_fraction >= 1.0 else cfg.resample_ess_fraction * n
        self._decide_par = np.array([cfg.reset_likelihood_smoothing, cfg.reset_threshold, ess_limit])
        self._kernels = self._load_kernels()
        if self._kernels is not None:
            self._frame_par = self._kernels.frame_parameters(
                self._motion_par, self._lm_par, self._grid_par, self._carpet, self._decide_par, self._conf_par,
                self._alpha, self._resetting, self._augmented,
            )
        self._rngs: list[np.random.Generator] = []
        self._bit_generators = np.zeros((0, 4), dtype=np.uintp)  # the kernels' view of _rngs (see _set_generators)
        self.reset(rng, initial_poses)

    def __getstate__(self) -> dict:
        # A module object does not pickle; the kernels are re-imported on unpickling, so a
        # pickled or deep-copied filter continues bit for bit like the original.
        state = self.__dict__.copy()
        state["_kernels"] = None
        del state["_noise_rows"]  # views of _noise would come back as copies
        for name in _ROBOT_NUMBERS + _ROBOT_FLAGS:  # so would the rows of _robot_numbers and _robot_flags
            del state[name]
        del state["_bit_generators"]  # addresses of the original's Generators, not of the copies'
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._noise_rows = list(self._noise)
        self._bind_robot_rows()
        self._kernels = self._load_kernels()
        self._set_generators(self._rngs)

    def _bind_robot_rows(self) -> None:
        """Name each row of ``_robot_numbers`` and ``_robot_flags`` (``_p``, ``_quality``, ...)."""
        for rows, names in ((self._robot_numbers, _ROBOT_NUMBERS), (self._robot_flags, _ROBOT_FLAGS)):
            for name, row in zip(names, rows, strict=True):
                setattr(self, name, row)

    def _load_kernels(self) -> object | None:
        """The compiled kernels' module, ready for this batch, or ``None`` on the numpy backend."""
        if self.config.backend != "numba":
            return None
        # Imported lazily so numpy-only users never pay numba's import and compile time.
        from cmdash_team.localization import kernels

        if (kernels.ROBOT_NUMBERS, kernels.ROBOT_FLAGS) != (_ROBOT_NUMBERS, _ROBOT_FLAGS):
            raise RuntimeError("kernels.frame's per-robot rows are not the filter's")
        kernels.prepare_pack_frame(self.n_robots)
        return kernels

    # -- state ------------------------------------------------------------------------------------
    @property
    def particles(self) -> np.ndarray:
        """``(B, N, 3)`` read-only view of the particles."""
        v = self._particles.view()
        v.setflags(write=False)
        return v

    @property
    def weights(self) -> np.ndarray:
        """``(B, N)`` read-only view of the normalized weights."""
        v = self._weights.view()
        v.setflags(write=False)
        return v

    @property
    def generators(self) -> list[np.random.Generator]:
        """The per-robot Generators (shared, not copies)."""
        return list(self._rngs)

    def reset(
        self, rng: RngLike = None, initial_poses: Sequence[PoseLike | None] | np.ndarray | None = None
    ) -> PoseEstimates:
        """Reinitialize every robot's particles.

        Args:
            rng: New randomness (see :func:`make_generators`); ``None`` keeps the current
                generators if there are any (their streams continue), else uses OS entropy.
            initial_poses: ``None`` (every robot uniform on the carpet), a ``(B, 3)`` array, or a
                sequence of B entries each ``None`` (uniform), a pose ``(3,)`` or ``(K, 3)`` pose
                hypotheses (e.g. both possible re-entry points) to spread the cloud around.

        Returns:
            The estimates of the new clouds.
        """
        if rng is not None or not self._rngs:
            self._set_generators(make_generators(rng, self.n_robots))
        entries = self._check_initial_poses(initial_poses)
        for b, pose in enumerate(entries):
            self._init_robot(b, pose, None, None)
        self._n_inject[:] = 0
        return self._estimate()

    def reset_robot(
        self,
        robot: int,
        pose: PoseLike | None = None,
        std_xy: float | None = None,
        std_theta: float | None = None,
    ) -> None:
        """Reinitialize one robot's cloud, e.g. when it is put back on the field after a penalty.

        Args:
            robot: Index in the batch.
            pose: ``None`` (uniform on the carpet), a pose ``(3,)`` or ``(K, 3)`` hypotheses.
            std_xy: Std per position axis around ``pose`` (m); default ``config.init_pose_std_xy``.
            std_theta: Heading std around ``pose`` (rad); default ``config.init_pose_std_theta``.
        """
        if not (0 <= int(robot) < self.n_robots):
            raise ValueError(f"robot index {robot} out of range 0..{self.n_robots - 1}")
        for name, v in (("std_xy", std_xy), ("std_theta", std_theta)):
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        self._init_robot(int(robot), self._check_pose_entry(pose, int(robot)), std_xy, std_theta)

    def _set_generators(self, generators: list[np.random.Generator]) -> None:
        """Use ``generators`` (one per robot) from now on, in Python and in the kernels."""
        self._rngs = generators
        if self._kernels is not None:
            self._bit_generators = self._kernels.bit_generator_table(generators)

    def _check_pose_entry(self, pose: PoseLike | None, b: int) -> np.ndarray | None:
        if pose is None:
            return None
        p = np.asarray(pose, dtype=np.float64)
        if p.ndim == 1:
            p = p[None, :]
        if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
            raise ValueError(f"robot {b}: initial pose must have shape (3,) or (K, 3), got {np.shape(pose)}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"robot {b}: initial pose contains NaN or infinity")
        return p

    def _check_initial_poses(
        self, initial_poses: Sequence[PoseLike | None] | np.ndarray | None
    ) -> list[np.ndarray | None]:
        if initial_poses is None:
            return [None] * self.n_robots
        if isinstance(initial_poses, np.ndarray) and initial_poses.ndim == 2:
            if initial_poses.shape != (self.n_robots, 3):
                raise ValueError(
                    f"initial_poses must have shape ({self.n_robots}, 3), got {initial_poses.shape}"
                )
            initial_poses = list(initial_poses)
        if len(initial_poses) != self.n_robots:
            raise ValueError(f"expected {self.n_robots} initial poses, got {len(initial_poses)}")
        return [self._check_pose_entry(p, b) for b, p in enumerate(initial_poses)]

    def _init_robot(
        self, b: int, pose: np.ndarray | None, std_xy: float | None, std_theta: float | None
    ) -> None:
        cfg, n, rng = self.config, self.n_particles, self._rngs[b]
        if pose is None:
            self._particles[b] = uniform_poses(n, rng, self.field)
            self._quality[b] = 0.0
        else:
            sxy = cfg.init_pose_std_xy if std_xy is None else std_xy
            sth = cfg.init_pose_std_theta if std_theta is None else std_theta
            self._particles[b] = poses_around(pose, n, rng, sxy, sth)
            np.clip(self._particles[b, :, 0], -self._carpet[0], self._carpet[0], out=self._particles[b, :, 0])
            np.clip(self._particles[b, :, 1], -self._carpet[1], self._carpet[1], out=self._particles[b, :, 1])
            # Told where it is, the robot starts confident; observations will correct that.
            self._quality[b] = 1.0
        self._weights[b] = 1.0 / n
        self._trig_ok[b] = False
        self._w_slow[b] = self._w_fast[b] = 0.0
        self._avg_started[b] = False

    # -- the frame --------------------------------------------------------------------------------
    def update(self, odometry: np.ndarray, percepts: Sequence[object | None]) -> PoseEstimates:
        """Advance every robot's filter by one frame (:meth:`step`) and return the new estimates."""
        self.step(odometry, percepts)
        return self.estimates()

    def estimates(self) -> PoseEstimates:
        """The estimates of the latest frame or reset, as new arrays."""
        # Positional: a frozen dataclass takes them faster than keywords.
        return PoseEstimates(self._mean.copy(), self._cov.copy(), self._conf.copy(), self._quality.copy(),
                             self._n_inject.copy())

    def step(self, odometry: np.ndarray, percepts: Sequence[object | None]) -> tuple[np.ndarray, np.ndarray,
                                                                                    np.ndarray]:
        """Advance every robot's filter by one frame.

        Args:
            odometry: ``(B, 3)`` robot-frame odometry deltas ``dx, dy, dtheta`` since the last frame
                (m, m, rad).
            percepts: B entries, each a :class:`~cmdash_team.vision.percepts.Percepts` or ``None``
                for a robot without a camera frame. Only ``landmarks`` and ``line_points`` are used.

        Returns:
            The new estimates' ``pose`` ``(B, 3)``, ``covariance`` ``(B, 3, 3)`` and ``confidence``
            ``(B,)`` (see :class:`PoseEstimates`) as the filter's own arrays, which the next frame
            or reset overwrites: read them, do not write them (:meth:`estimates` copies them all).

        Raises:
            ValueError: Bad odometry (shape, NaN, infinity) or bad percepts (shape, NaN distance,
                unknown landmark id, ...). Nothing in the filter, including its random streams,
                changes when this is raised.
        """
        if self._kernels is not None:
            odom, (lm, lm_off, pts, pt_off) = self._pack_compiled(odometry, percepts)
        else:
            odom = self._check_odometry(odometry)
            obs = pack_observations(percepts, self.n_robots, self._n_ids, self.config.max_line_points)
            lm, lm_off, pts, pt_off = obs.landmarks, obs.lm_offsets, obs.line_points, obs.line_offsets
        # Validation is complete: from here on the state changes.
        if self._kernels is not None:
            self._frame_compiled(odom, lm, lm_off, pts, pt_off)
        else:
            self._phase_a_numpy(odom, obs)
            self._decide_numpy(obs)
            self._draw_numpy(lm_off)
            self._draw_poses(lm, lm_off)
            self._phase_b_numpy()
            self._estimate_numpy()
        self._update_confidence()
        return self._mean, self._cov, self._conf

    def _frame_compiled(
        self, odom: np.ndarray, lm: np.ndarray, lm_off: np.ndarray, pts: np.ndarray, pt_off: np.ndarray
    ) -> None:
        """The frame after validation on the compiled path: ``kernels.frame``, and when a robot
        injects poses, those poses and then ``kernels.phase_b_and_estimate``."""
        k, grid = self._kernels, self._grid
        done = k.frame(
            self._particles, self._weights, odom, self._bit_generators, self._frame_par, lm, lm_off, self._positions,
            pts, pt_off, grid.codes, grid.levels, self._trig, self._ll, self._robot_numbers, self._robot_flags,
            self._n_inject, self._scratch, self._inject, self._mean, self._cov,
        )
        if not done:
            self._draw_poses(lm, lm_off)
            k.phase_b_and_estimate(
                self._particles, self._weights, self._trig, self._scratch, self._resample, self._offsets,
                self._n_inject, self._inject, self._trig_ok, self._quality, self._conf_par, self._mean, self._cov,
                self._resultant, self._conf_exponent, self._conf_factor,
            )

    def _pack_compiled(
        self, odometry: np.ndarray, percepts: Sequence[object | None]
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """The frame's odometry and packed percepts, checked by ``kernels.pack_frame``.

        The percepts are the fields of :class:`Observations` (``landmarks, lm_offsets,
        line_points, line_offsets``), except that the row arrays are buffers that may hold more
        rows than the frame's: the offsets say which rows are.

        The percepts' arrays go to the kernel as they are when they are plain float64 arrays,
        strided or not (the usual case, which numba's argument check confirms); otherwise
        ``percept_rows`` checks
        their shapes and copies them. As numba takes long to reject arguments, after a frame that
        was not plain the next ones go through ``percept_rows`` until one that the fast path takes
        (plain or strided) comes again.
        The fast path passes the odometry as it is too (numba's check takes a plain float64 array,
        the kernel checks its shape); anything else goes through :meth:`_odometry_array`.
        When the kernel finds a bad value, the numpy checks run to name it (odometry first, as on
        the numpy path).
        """
        k, max_pts = self._kernels, int(self.config.max_line_points)
        bufs = (self._lm_rows, self._lm_off, self._pt_rows, self._pt_off)
        status, odom = None, odometry
        if self._plain_rows:
            try:
                lm_rows = tuple([NO_LANDMARKS if p is None else p.landmarks for p in percepts])
                pt_rows = tuple([NO_LINE_POINTS if p is None else p.line_points for p in percepts])
                status = k.pack_frame(odom, lm_rows, pt_rows, self._n_ids, max_pts, *bufs)
            # Not Percepts, not a sequence, not plain rows (numba cannot type an empty list: ValueError),
            # not B of them, odometry not a plain array.
            except (AttributeError, TypeError, ValueError):
                self._plain_rows = False
        if status is None:
            odom = self._odometry_array(odometry)
            try:
                lm_rows, pt_rows = percept_rows(percepts, self.n_robots)
            except ValueError:
                self._check_odometry(odometry)
                raise
            status = k.pack_frame(odom, lm_rows, pt_rows, self._n_ids, max_pts, *bufs)
            self._plain_rows = all(p is None or (_compiled_takes(p.landmarks) and _compiled_takes(p.line_points))
                                   for p in percepts)
        if status == k.NO_ROOM:
            self._lm_rows = np.zeros((sum(len(lm) for lm in lm_rows), 3))
            bufs = (self._lm_rows, *bufs[1:])
            status = k.pack_frame(odom, lm_rows, pt_rows, self._n_ids, max_pts, *bufs)
        if status != k.PACKED:
            # These raise the error naming the robot (and, were they ever to accept the frame,
            # pack it as the numpy path does).
            self._check_odometry(odometry)
            lm_rows, pt_rows = percept_rows(percepts, self.n_robots)
            obs = pack_rows(lm_rows, pt_rows, self._n_ids, max_pts)
            return odom, (obs.landmarks, obs.lm_offsets, obs.line_points, obs.line_offsets)
        return odom, (self._lm_rows, self._lm_off, self._pt_rows, self._pt_off)

    def _odometry_array(self, odometry: np.ndarray) -> np.ndarray:
        """``odometry`` as a C-contiguous float64 ``(B, 3)`` array (values not checked)."""
        try:
            odom = np.asarray(odometry, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"odometry is not numeric: {exc}") from None
        if odom.shape != (self.n_robots, 3):
            raise ValueError(f"odometry must have shape ({self.n_robots}, 3), got {odom.shape}")
        return np.ascontiguousarray(odom)

    def _check_odometry(self, odometry: np.ndarray) -> np.ndarray:
        """``odometry`` as by :meth:`_odometry_array`, checked to be finite."""
        odom = self._odometry_array(odometry)
        # A sum is finite only if every term is; only then is the exact per-robot test skipped.
        if not math.isfinite(odom.sum()) and not np.all(np.isfinite(odom)):
            bad = np.flatnonzero(~np.isfinite(odom).all(axis=1)).tolist()
            raise ValueError(f"odometry of robots {bad} contains NaN or infinity")
        return odom

    def _phase_a_numpy(self, odom: np.ndarray, obs: Observations) -> None:
        """Reference path of ``kernels.phase_a``: motion noise, motion, clamp, likelihood, reweighting."""
        parts, w = self._particles, self._weights
        for rng, noise in zip(self._rngs, self._noise_rows, strict=True):
            rng.standard_normal(out=noise)
        apply_motion(parts, odom, self._noise, self.config)
        np.clip(parts[:, :, 0], -self._carpet[0], self._carpet[0], out=parts[:, :, 0])
        np.clip(parts[:, :, 1], -self._carpet[1], self._carpet[1], out=parts[:, :, 1])
        n_lm, n_pt = obs.n_landmarks, obs.n_line_points
        has_obs = (n_lm + n_pt) > 0
        self._p[:] = 0.0
        self._ess[:] = 0.0
        if not np.any(has_obs):
            return
        lm, lm_mask, pts, pts_mask = obs.padded()
        ll_lm = landmark_loglik(parts, lm, lm_mask, self._positions, self.config)
        ll = ll_lm + line_loglik(parts, pts, pts_mask, self._grid)
        per_lm = np.exp(ll_lm / np.maximum(n_lm, 1)[:, None])
        self._p[:] = np.where(n_lm > 0, np.sum(w * per_lm, axis=1), 0.0)
        self._ll[:] = ll
        new_w = w * np.exp(ll - ll.max(axis=1, keepdims=True))
        tot = new_w.sum(axis=1, keepdims=True)
        good = (tot > 0) & np.isfinite(tot)
        new_w = np.where(good, new_w / np.where(good, tot, 1.0), 1.0 / self.n_particles)
        w[has_obs] = new_w[has_obs]
        self._ess[has_obs] = 1.0 / np.sum(w[has_obs] ** 2, axis=1)

    def _decide_numpy(self, obs: Observations) -> None:
        """Reference path of ``kernels._decide``: update the running likelihood, count, choose to resample.

        Eight robots' worth of scalars: plain floats in one loop cost less than numpy's masked
        updates, and give the same numbers (the same IEEE operations in the same order).
        """
        n = self.n_particles
        a, threshold, ess_limit = self._decide_par.tolist()
        resetting = self._resetting
        lm_off, pt_off = obs.lm_offsets.tolist(), obs.line_offsets.tolist()
        quality, p, ess = self._quality.tolist(), self._p.tolist(), self._ess.tolist()
        n_inject = [0] * self.n_robots
        resample = [False] * self.n_robots
        for b in range(self.n_robots):
            has_lm = lm_off[b + 1] > lm_off[b]
            if has_lm:
                quality[b] = q = (1.0 - a) * quality[b] + a * p[b]
                if resetting and q < threshold:
                    n_inject[b] = round(n * (1.0 - q / threshold))  # round half to even, as np.rint
            resample[b] = (has_lm or pt_off[b + 1] > pt_off[b]) and (n_inject[b] > 0 or ess[b] < ess_limit)
        self._quality[:] = quality
        self._n_inject[:] = n_inject
        self._resample[:] = resample

    def _draw_numpy(self, lm_offsets: np.ndarray) -> None:
        """Reference path of ``kernels._draw``: the frame's random draws after the decisions but
        the injected poses, i.e. Augmented MCL's injection coins, then the resampling offset of
        every robot that resamples.

        Args:
            lm_offsets: The ``(B + 1,)`` offsets per robot of the frame's landmark rows.
        """
        if self._augmented:
            off, p = lm_offsets.tolist(), self._p.tolist()
            for b, rng in enumerate(self._rngs):
                if off[b + 1] > off[b]:
                    k = self._n_inject[b] = self._augmented_injections(b, p[b], rng)
                    if k > 0:
                        self._resample[b] = True
        for b in np.flatnonzero(self._resample).tolist():
            self._offsets[b] = self._rngs[b].random()

    def _draw_poses(self, landmarks: np.ndarray, lm_offsets: np.ndarray) -> None:
        """The poses injected by each robot that resamples and injects (the frame's last draws).

        Args:
            landmarks: The frame's packed landmark rows (see :class:`Observations`).
            lm_offsets: Their ``(B + 1,)`` offsets per robot.
        """
        cfg = self.config
        for b, (resample, k) in enumerate(zip(self._resample.tolist(), self._n_inject.tolist(), strict=True)):
            if not resample or k == 0:
                continue
            rng = self._rngs[b]
            if self._resetting:
                rows = landmarks[lm_offsets[b] : lm_offsets[b + 1]]
                self._inject[b, :k] = poses_from_landmarks(rows, k, rng, self._positions, cfg, self.field)
            else:
                self._inject[b, :k] = uniform_poses(k, rng, self.field)

    def _augmented_injections(self, b: int, p: float, rng: np.random.Generator) -> int:
        """Augmented MCL on a landmark frame: update robot ``b``'s averages, count the injections
        (reference path of ``kernels._augmented_injections``)."""
        cfg = self.config
        if not self._avg_started[b]:
            # Starting both averages at the first observation (not at 0, as the textbook does)
            # avoids a warm-up of ~1/alpha_slow frames during which nothing is ever injected.
            self._avg_started[b] = True
            w_slow = w_fast = p
        else:
            w_slow = self._w_slow[b] + cfg.alpha_slow * (p - self._w_slow[b])
            w_fast = self._w_fast[b] + cfg.alpha_fast * (p - self._w_fast[b])
        self._w_slow[b], self._w_fast[b] = w_slow, w_fast
        ratio = 1.0 - w_fast / w_slow if w_slow > 0 else 0.0
        # One uniform per particle on every landmark frame (Thrun's per-sample coin), not a
        # binomial only when the ratio is positive: the draws must not depend on the sign of a
        # difference of two nearly equal averages, or the last-bit differences between the numpy
        # and numba paths would fork the random streams.
        return int(np.count_nonzero(rng.random(self.n_particles) < ratio))

    def _phase_b_numpy(self) -> None:
        """Reference path of ``kernels.phase_b``: low-variance resampling plus injected poses."""
        rs = self._resample
        if not np.any(rs):
            return
        n = self.n_particles
        counts = n - self._n_inject
        idx = low_variance_indices(self._weights, self._offsets, counts)
        new = np.take_along_axis(self._particles, idx[:, :, None], axis=1)
        slot = np.arange(n)[None, :]
        injected = slot >= counts[:, None]
        src = np.clip(slot - counts[:, None], 0, n - 1)
        inj = np.take_along_axis(self._inject, src[:, :, None], axis=1)
        new = np.where(injected[:, :, None], inj, new)
        self._particles[rs] = new[rs]
        self._weights[rs] = 1.0 / n

    def _estimate(self) -> PoseEstimates:
        """Compute the estimates of the current clouds and return them."""
        if self._kernels is not None:
            self._kernels.estimate(
                self._particles, self._weights, self._trig, self._trig_ok, self._quality, self._conf_par,
                self._mean, self._cov, self._resultant, self._conf_exponent, self._conf_factor,
            )
        else:
            self._estimate_numpy()
        self._update_confidence()
        return self.estimates()

    def _update_confidence(self) -> None:
        """Compute the ``(B,)`` confidence ``exp(-spread / scale) * resultant * min(1, likelihood / P)``
        in [0, 1] into ``_conf``.

        The exponent and the last factor are ``_conf_exponent`` and ``_conf_factor``, computed with
        the estimate. The exponential is numpy's on both paths (the C library's, which numba
        calls, differs from it in the last bit for some inputs); ``kernels.scale_confidence``
        does the rest on the compiled path, :meth:`_scale_confidence_numpy` on the numpy path.
        """
        conf = np.exp(self._conf_exponent, out=self._conf)
        if self._kernels is not None:
            self._kernels.scale_confidence(conf, self._robot_numbers)
        else:
            self._scale_confidence_numpy(conf)

    def _scale_confidence_numpy(self, conf: np.ndarray) -> None:
        """Reference path of ``kernels.scale_confidence``: ``conf`` times the resultants and factors, at most 1."""
        conf *= self._resultant
        conf *= self._conf_factor
        # Only the upper bound needs enforcing: each factor is +0 or more (an exponential, a
        # length, a ratio of sums of non-negative terms), so the product is too.
        np.minimum(conf, self._ones, out=conf)  # an array of ones: a float 1.0 is converted on every call

    def _estimate_numpy(self) -> None:
        """Reference path of ``kernels.estimate`` (mean, covariance, resultant, confidence terms)."""
        w, p = self._weights, self._particles
        mx = np.sum(w * p[:, :, 0], axis=1)
        my = np.sum(w * p[:, :, 1], axis=1)
        sc = np.sum(w * np.cos(p[:, :, 2]), axis=1)
        ss = np.sum(w * np.sin(p[:, :, 2]), axis=1)
        mth = np.arctan2(ss, sc)
        self._mean[:, 0], self._mean[:, 1], self._mean[:, 2] = mx, my, mth
        self._resultant[:] = np.minimum(np.hypot(sc, ss), 1.0)
        e = np.stack(
            [
                p[:, :, 0] - mx[:, None],
                p[:, :, 1] - my[:, None],
                (p[:, :, 2] - mth[:, None] + np.pi) % (2.0 * np.pi) - np.pi,
            ],
            axis=2,
        )
        self._cov[:] = np.einsum("bn,bni,bnj->bij", w, e, e)
        cfg = self.config
        spread = np.sqrt(np.maximum(self._cov[:, 0, 0] + self._cov[:, 1, 1], 0.0))
        self._conf_exponent[:] = -spread / cfg.confidence_pos_scale
        self._conf_factor[:] = np.minimum(1.0, self._quality / cfg.reset_threshold)


class ParticleFilter:
    """A single robot's particle filter: :class:`BatchParticleFilter` with B = 1.

    Args:
        config: Filter parameters.
        rng: A Generator (used as it is), a seed or SeedSequence, or ``None``.
        field: The field map.
        initial_pose: ``None`` (uniform on the carpet), a pose ``(3,)`` or ``(K, 3)`` hypotheses.
    """

    def __init__(
        self,
        config: LocalizationConfig | None = None,
        rng: RngLike = None,
        field: FieldSpec = FIELD,
        initial_pose: PoseLike | None = None,
    ) -> None:
        self._batch = BatchParticleFilter(1, config, rng, field, [initial_pose])

    @property
    def config(self) -> LocalizationConfig:
        """The filter's parameters."""
        return self._batch.config

    @property
    def particles(self) -> np.ndarray:
        """``(N, 3)`` read-only view of the particles."""
        return self._batch.particles[0]

    @property
    def weights(self) -> np.ndarray:
        """``(N,)`` read-only view of the weights."""
        return self._batch.weights[0]

    def reset(self, rng: RngLike = None, initial_pose: PoseLike | None = None) -> PoseEstimate:
        """Reinitialize; arguments as in the constructor (``rng=None`` keeps the current generator)."""
        return self._single(self._batch.reset(rng, [initial_pose]))

    def update(self, odometry: PoseLike, percepts: object | None) -> PoseEstimate:
        """One frame: odometry ``(dx, dy, dtheta)`` (m, m, rad) and a Percepts or ``None``."""
        try:
            odom = np.asarray(odometry, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"odometry is not numeric: {exc}") from None
        if odom.shape != (3,):
            raise ValueError(f"odometry must have shape (3,), got {odom.shape}")
        return self._single(self._batch.update(odom[None, :], [percepts]))

    @staticmethod
    def _single(e: PoseEstimates) -> PoseEstimate:
        return PoseEstimate(
            pose=e.pose[0],
            covariance=e.covariance[0],
            confidence=float(e.confidence[0]),
            likelihood=float(e.likelihood[0]),
            n_injected=int(e.n_injected[0]),
        )


def _compiled_takes(rows: object) -> bool:
    """Whether the fast path of ``_pack_compiled`` takes ``rows`` as they come: a 2-D, aligned,
    writeable, native float64 array, strided or not."""
    return (type(rows) is np.ndarray and rows.dtype == np.float64 and rows.ndim == 2
            and rows.flags.aligned and rows.flags.writeable)
