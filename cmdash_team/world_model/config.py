"""Parameters of the world model (SI units; the CMDash'07 constants are in shared/FACTS.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from cmdash_team.robot import ERS7

#: Robot-model modes: the report's tracker (section 4.1), or its simpler alternative.
ROBOT_MODEL_MODES = ("tracking", "simple")


@dataclass(frozen=True)
class WorldModelConfig:
    """Everything the world model can be tuned by; vary it with ``dataclasses.replace``.

    Attributes:
        robot_model_mode: ``"tracking"`` (section 4.1) or ``"simple"`` (clear in-view models and
            replace them with this frame's detections; the ``cmdash_simple_wm`` ablation).
        ttl_frames: Frames a model may stay inside the field of view undetected (frames).
        model_timeout: Seconds a model survives without a match, wherever it is (s).
        physical_radius: Radius of the circle that stands for a robot (m).
        modelled_radius_factor: Modelled radius = this x physical radius (ratio).
        match_radii: A detection matches models closer than this many modelled radii (count).
        match_distance_tolerance: Distances within this of each other count as equal when picking
            the best match, so team colour and history length decide (m).
        position_gain: Weight of a new detection in a model's position (0..1; 1 = raw detection).
        robot_distance_offset: Added to each robot detection's distance to reach the robot's centre
            (m; e.g. the physical radius if the detector reports the near edge).
        history_capacity: Length of each model's x and y position histories (samples).
        history_reset_gap: A match after this long unseen starts a fresh history, because the old
            samples no longer lie on the robot's current path (s).
        min_velocity_samples: Positions needed before a velocity is estimated (samples).
        fov_horizontal: Horizontal field of view of the camera (rad).
        view_apex_forward: The view's apex (the neck the head pans about) lies this far ahead of
            the body centre along the body heading (m).
        fov_margin: The view used for time-to-live is narrower by this on each side, so a robot at
            the image edge, which the detector may cut off, does not lose lives (rad).
        view_range: Farthest distance from the view's apex at which a robot detection is expected
            (m; the pixel detector's ~1.2 m; use the camera's robot range with geometric vision).
        view_range_min: Nearest distance from the view's apex at which a robot's feet are in the
            image (m, estimate; 0 with geometric vision, which sees robots at any distance).
        ball_view_range: Farthest distance at which the ball is reliably seen (m, estimate).
        ball_lost_frames: Frames the ball's estimate may lie in view unseen (and not hidden by a
            robot) before the own estimate is dropped (frames).
        ball_memory_timeout: Own ball estimates older than this are dropped (s).
        ball_deceleration: Rolling deceleration of the ball on the carpet (m/s^2, estimate).
        ball_accel_noise: Process noise of the ball filter, std of unmodelled acceleration (m/s^2).
        ball_meas_sigma: Std of a ball position measurement at zero distance (m).
        ball_meas_sigma_per_m: Growth of the ball measurement std with distance (m per m).
        ball_initial_speed_sigma: Std of the ball velocity when a track starts (m/s).
        ball_gate_sigma: A measurement farther than this many stds from the prediction restarts
            the ball track (count).
        pose_sigma_at_zero_confidence: Position uncertainty added to every estimate made from a
            pose of confidence 0; scaled by (1 - confidence) (m).
        robot_sigma: Position uncertainty of a freshly seen robot model (m).
        robot_sigma_growth: Growth of a robot estimate's uncertainty with age; about the fast-walk
            speed (m/s).
        report_sigma_growth: Growth of a teammate's ball report's uncertainty with age (m/s).
        vision_recent_age: Own sightings younger than this are "own recent vision" (s).
        teammate_max_age: Teammates' reports older than this are ignored (s).
    """

    robot_model_mode: str = "tracking"
    ttl_frames: int = 10
    model_timeout: float = 4.0
    physical_radius: float = ERS7.physical_radius
    modelled_radius_factor: float = 2.0
    match_radii: float = 2.0
    match_distance_tolerance: float = 0.05
    position_gain: float = 0.5
    robot_distance_offset: float = 0.0
    history_capacity: int = 30
    history_reset_gap: float = 0.5
    min_velocity_samples: int = 10
    fov_horizontal: float = ERS7.fov_horizontal
    view_apex_forward: float = ERS7.camera_forward
    fov_margin: float = math.radians(3.0)
    view_range: float = 1.2
    view_range_min: float = 0.3
    ball_view_range: float = 2.5
    ball_lost_frames: int = 15
    ball_memory_timeout: float = 10.0
    ball_deceleration: float = 0.8
    ball_accel_noise: float = 2.0
    ball_meas_sigma: float = 0.01
    ball_meas_sigma_per_m: float = 0.06
    ball_initial_speed_sigma: float = 1.0
    ball_gate_sigma: float = 4.0
    pose_sigma_at_zero_confidence: float = 0.5
    robot_sigma: float = 0.1
    robot_sigma_growth: float = ERS7.max_forward
    report_sigma_growth: float = 0.3
    vision_recent_age: float = 0.5
    teammate_max_age: float = 2.0

    def __post_init__(self) -> None:
        if self.robot_model_mode not in ROBOT_MODEL_MODES:
            raise ValueError(f"robot_model_mode must be one of {ROBOT_MODEL_MODES}, got {self.robot_model_mode!r}")
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "robot_model_mode":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"WorldModelConfig.{f.name} must be a finite number, got {value!r}")
            if value < 0:
                raise ValueError(f"WorldModelConfig.{f.name} must be >= 0, got {value}")
        for name in ("ttl_frames", "history_capacity", "min_velocity_samples", "ball_lost_frames"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"WorldModelConfig.{name} must be an int >= 1, got {getattr(self, name)!r}")
        if self.min_velocity_samples < 2 or self.min_velocity_samples > self.history_capacity:
            raise ValueError("WorldModelConfig.min_velocity_samples must be in 2..history_capacity, "
                             f"got {self.min_velocity_samples} (capacity {self.history_capacity})")
        if not 0.0 < self.position_gain <= 1.0:
            raise ValueError(f"WorldModelConfig.position_gain must be in (0, 1], got {self.position_gain}")
        if not 0.0 < self.fov_horizontal < math.pi:
            raise ValueError(f"WorldModelConfig.fov_horizontal must be in (0, pi), got {self.fov_horizontal}")
        if self.fov_margin * 2 >= self.fov_horizontal:
            raise ValueError("WorldModelConfig.fov_margin leaves no field of view")
        if self.view_range_min >= self.view_range:
            raise ValueError("WorldModelConfig.view_range_min must be below view_range")

    @property
    def modelled_radius(self) -> float:
        """Radius of a robot model (m): modelled_radius_factor x physical_radius."""
        return self.modelled_radius_factor * self.physical_radius

    @property
    def match_distance(self) -> float:
        """Detections closer than this to a model may match it (m)."""
        return self.match_radii * self.modelled_radius
