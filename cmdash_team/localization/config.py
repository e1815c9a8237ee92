"""Parameters of the Monte Carlo localization (one frozen dataclass, SI units).

Variants are made with ``dataclasses.replace(LocalizationConfig(), method="mcl")``. Noise values
marked "per update" apply once per call of the filter's ``update`` (one 30 Hz camera frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The recovery strategies a filter can use; see :class:`LocalizationConfig.method`.
METHODS = ("sensor_resetting", "mcl", "augmented")

#: The two implementations of the per-frame hot loop.
BACKENDS = ("numba", "numpy")


@dataclass(frozen=True)
class LocalizationConfig:
    """Monte Carlo localization parameters (SI units; angles in radians).

    Attributes:
        n_particles: Particles per robot (count).
        method: Recovery strategy: ``"sensor_resetting"`` (Lenser and Veloso 2000), ``"mcl"``
            (plain MCL, no recovery) or ``"augmented"`` (Augmented MCL, random injection).
        backend: ``"numba"`` (compiled per-robot loops) or ``"numpy"`` (vectorized reference path).
        odom_trans_noise: Std of translation error per metre of commanded translation (m/m).
        odom_rot_to_trans_noise: Std of translation error per radian of commanded turn (m/rad).
        odom_rot_noise: Std of heading error per radian of commanded turn (rad/rad).
        odom_trans_to_rot_noise: Std of heading error per metre of commanded translation (rad/m).
        odom_trans_floor: Std of translation error per update even when standing (m); lets the
            cloud follow small pushes the odometry never reports.
        odom_rot_floor: Std of heading error per update even when standing (rad).
        landmark_bearing_std: Std of a landmark bearing measurement (rad).
        landmark_distance_rel_std: Std of a landmark distance as a fraction of that distance (1).
        landmark_distance_floor: Std of a landmark distance at zero range (m).
        landmark_outlier_prob: Weight of the uniform outlier term in each landmark likelihood (1);
            keeps one false detection from killing every particle.
        line_point_std: Std of a line point's distance to the nearest painted line (m).
        line_outlier_prob: Weight of the outlier term in each line-point likelihood (1).
        line_point_weight: Exponent on each line point's likelihood (1); < 1 because neighbouring
            points of one line are strongly correlated, not independent evidence.
        max_line_points: Line points used per frame; more are subsampled evenly (count).
        grid_resolution: Cell size of the distance-to-line lookup grid (m).
        grid_margin: The grid extends this far beyond the carpet on each side (m).
        reset_threshold: Sensor resetting threshold P on the mean per-landmark likelihood (1).
        reset_likelihood_smoothing: Weight of the newest frame in the running mean of the landmark
            likelihood that drives resetting and confidence (1; 1.0 = the current frame only).
        alpha_slow: Long-term likelihood average rate for Augmented MCL (1 per update).
        alpha_fast: Short-term likelihood average rate for Augmented MCL (1 per update).
        resample_ess_fraction: Resample when the effective sample size falls below this fraction
            of ``n_particles`` (1; 1.0 resamples on every frame with observations).
        init_pose_std_xy: Std of the initial cloud around a given pose, per axis (m).
        init_pose_std_theta: Std of the initial cloud's heading around a given pose (rad).
        confidence_pos_scale: Position spread at which the spread term of the confidence is 1/e (m).
    """

    n_particles: int = 100
    method: str = "sensor_resetting"
    backend: str = "numba"
    odom_trans_noise: float = 0.15
    odom_rot_to_trans_noise: float = 0.02
    odom_rot_noise: float = 0.15
    odom_trans_to_rot_noise: float = 0.2
    odom_trans_floor: float = 0.008
    odom_rot_floor: float = 0.008
    landmark_bearing_std: float = math.radians(6.0)
    landmark_distance_rel_std: float = 0.15
    landmark_distance_floor: float = 0.05
    landmark_outlier_prob: float = 0.02
    line_point_std: float = 0.08
    line_outlier_prob: float = 0.2
    line_point_weight: float = 0.2
    max_line_points: int = 12
    grid_resolution: float = 0.02
    grid_margin: float = 1.0
    reset_threshold: float = 0.15
    reset_likelihood_smoothing: float = 0.5
    alpha_slow: float = 0.001
    alpha_fast: float = 0.1
    resample_ess_fraction: float = 0.5
    init_pose_std_xy: float = 0.15
    init_pose_std_theta: float = math.radians(10.0)
    confidence_pos_scale: float = 0.3

    def __post_init__(self) -> None:
        # Fail at construction, not deep inside a frame, when a variant is mistyped.
        if self.method not in METHODS:
            raise ValueError(f"unknown localization method {self.method!r}; expected one of {METHODS}")
        if self.backend not in BACKENDS:
            raise ValueError(f"unknown localization backend {self.backend!r}; expected one of {BACKENDS}")
        if int(self.n_particles) != self.n_particles or self.n_particles < 1:
            raise ValueError(f"n_particles must be a positive integer, got {self.n_particles!r}")
        if int(self.max_line_points) != self.max_line_points or self.max_line_points < 0:
            raise ValueError(f"max_line_points must be a non-negative integer, got {self.max_line_points!r}")
        positive = (
            "landmark_bearing_std",
            "landmark_distance_floor",
            "line_point_std",
            "grid_resolution",
            "reset_threshold",
            "confidence_pos_scale",
        )
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        non_negative = (
            "odom_trans_noise",
            "odom_rot_to_trans_noise",
            "odom_rot_noise",
            "odom_trans_to_rot_noise",
            "odom_trans_floor",
            "odom_rot_floor",
            "landmark_distance_rel_std",
            "line_point_weight",
            "grid_margin",
            "init_pose_std_xy",
            "init_pose_std_theta",
        )
        for name in non_negative:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        unit_open = ("landmark_outlier_prob", "line_outlier_prob")
        for name in unit_open:
            v = getattr(self, name)
            if not (0.0 <= v < 1.0):
                raise ValueError(f"{name} must lie in [0, 1), got {v!r}")
        unit_closed = ("reset_likelihood_smoothing", "alpha_slow", "alpha_fast", "resample_ess_fraction")
        for name in unit_closed:
            v = getattr(self, name)
            if not (0.0 < v <= 1.0):
                raise ValueError(f"{name} must lie in (0, 1], got {v!r}")
