"""What a robot knows about its own body: the Sony AIBO ERS-7 (numbers from FACTS.md).

The simulator builds its robots from the same spec, and behaviours use it to plan (walk limits,
kick reach). Values marked "estimate" in FACTS.md are ordinary fields so they are easy to revise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RobotSpec:
    """Body, walk, head and camera parameters of the ERS-7 (SI units).

    Attributes:
        body_length: Length of the collision footprint along the robot's x (m, estimate).
        body_width: Width of the collision footprint along the robot's y (m, estimate).
        body_height: Height of the body used by cameras for occlusion and box size (m).
        physical_radius: Radius of the circle that stands for the robot in models (m).
        mass: Mass of the robot (kg).
        max_forward: Fast-walk forward speed (m/s).
        max_backward: Fast-walk backward speed (m/s).
        max_sideways: Fast-walk sideways speed (m/s).
        max_turn: Fast-walk turning rate (rad/s).
        held_speed_factor: Walk speeds are scaled by this while holding the ball (0.27 / 0.41).
        max_linear_accel: Walk acceleration limit (m/s^2, estimate).
        max_angular_accel: Turn acceleration limit (rad/s^2, estimate).
        head_pan_limit: Head pan range is +- this (rad).
        head_pan_speed: Maximum head pan rate (rad/s).
        camera_height: Height of the camera above the ground when standing (m, estimate).
        camera_forward: Distance of the camera ahead of the body centre (m, estimate).
        camera_tilt: Fixed downward tilt of the camera's optical axis (rad, negative = down).
        fov_horizontal: Horizontal field of view (rad).
        fov_vertical: Vertical field of view (rad).
        image_width: Camera image width (pixels).
        image_height: Camera image height (pixels).
        frame_rate: Camera frames per second (Hz).
        chin_offset: Distance from body centre to a held ball's centre (m).
    """

    body_length: float = 0.30
    body_width: float = 0.18
    body_height: float = 0.28
    physical_radius: float = 0.15
    mass: float = 1.6
    max_forward: float = 0.41
    max_backward: float = 0.29
    max_sideways: float = 0.20
    max_turn: float = 3.7
    held_speed_factor: float = 0.27 / 0.41
    max_linear_accel: float = 2.0
    max_angular_accel: float = 20.0
    head_pan_limit: float = math.radians(88.0)
    head_pan_speed: float = math.radians(576.0)
    camera_height: float = 0.22
    camera_forward: float = 0.12
    camera_tilt: float = math.radians(-20.0)
    fov_horizontal: float = math.radians(56.9)
    fov_vertical: float = math.radians(45.2)
    image_width: int = 208
    image_height: int = 160
    frame_rate: float = 30.0
    chin_offset: float = 0.192

    @property
    def frame_dt(self) -> float:
        """Seconds per camera frame."""
        return 1.0 / self.frame_rate


#: The default ERS-7.
ERS7 = RobotSpec()
