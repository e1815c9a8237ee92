"""The robot's projected field of view on the ground: a wedge around the camera's yaw."""

from __future__ import annotations

import math

from cmdash_team.world_model.kernels import in_wedge


class ViewWedge:
    """The ground region the camera sees this frame, for "is this model in view" tests.

    The apex is the point the head pans about (ahead of the body centre) and the yaw is the pose
    heading plus the head pan. One instance is reused every frame (:meth:`set`). The world model's
    kernels test the same wedge with :func:`~cmdash_team.world_model.kernels.in_wedge`.

    Args:
        half_angle: Half the horizontal angle of the wedge (rad), below pi / 2.
    """

    __slots__ = ("cos", "sin", "tan_half", "x", "y")

    def __init__(self, half_angle: float) -> None:
        if not 0.0 < half_angle < math.pi / 2:
            raise ValueError(f"half_angle must be in (0, pi/2), got {half_angle}")
        self.tan_half = math.tan(half_angle)
        self.x = self.y = self.sin = 0.0
        self.cos = 1.0

    def set(self, x: float, y: float, yaw: float) -> None:
        """Place the wedge's apex at ``(x, y)`` (m), looking along ``yaw`` (rad, field frame)."""
        self.x, self.y = x, y
        self.cos, self.sin = math.cos(yaw), math.sin(yaw)

    def contains(self, px: float, py: float, range_min: float, range_max: float) -> bool:
        """Whether field point ``(px, py)`` lies in the wedge between the two distances (m)."""
        return in_wedge(self.x, self.y, self.cos, self.sin, self.tan_half, float(px), float(py), float(range_min),
                        float(range_max))
