"""Poses, frame transforms and angle wrapping (field frame and robot frame, SI units).

A pose is ``(x, y, theta)``: position in metres, heading in radians measured from +x towards +y.
The robot frame has +x straight ahead and +y to the robot's left. All functions accept numpy
arrays and broadcast, so the same code serves one robot or all of them at once.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to [-pi, pi)."""
    if isinstance(a, np.ndarray):
        return (a + np.pi) % TWO_PI - np.pi
    return float((a + np.pi) % TWO_PI - np.pi)


def to_robot_frame(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Express field-frame points in the frame of a robot at ``pose``.

    Args:
        pose: ``(..., 3)`` poses ``x, y, theta``.
        points: ``(..., 2)`` field-frame points, broadcastable against ``pose[..., :2]``.

    Returns:
        ``(..., 2)`` points in the robot frame.
    """
    pose = np.asarray(pose, dtype=np.float64)
    d = np.asarray(points, dtype=np.float64) - pose[..., :2]
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def to_field_frame(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Express robot-frame points in the field frame (the inverse of :func:`to_robot_frame`)."""
    pose = np.asarray(pose, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack(
        [pose[..., 0] + c * p[..., 0] - s * p[..., 1], pose[..., 1] + s * p[..., 0] + c * p[..., 1]], axis=-1
    )


def polar_to_point(distance: np.ndarray | float, bearing: np.ndarray | float) -> np.ndarray:
    """Robot-frame point from a distance (m) and bearing (rad, 0 = straight ahead, + = left)."""
    d = np.asarray(distance, dtype=np.float64)
    b = np.asarray(bearing, dtype=np.float64)
    return np.stack([d * np.cos(b), d * np.sin(b)], axis=-1)


def point_to_polar(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) and bearing (rad) of robot-frame points."""
    p = np.asarray(points, dtype=np.float64)
    return np.hypot(p[..., 0], p[..., 1]), np.arctan2(p[..., 1], p[..., 0])


def compose(pose: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Apply a robot-frame motion ``delta = (dx, dy, dtheta)`` to field-frame ``pose``."""
    pose = np.asarray(pose, dtype=np.float64)
    delta = np.asarray(delta, dtype=np.float64)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    x = pose[..., 0] + c * delta[..., 0] - s * delta[..., 1]
    y = pose[..., 1] + s * delta[..., 0] + c * delta[..., 1]
    return np.stack([x, y, wrap_angle(pose[..., 2] + delta[..., 2])], axis=-1)
