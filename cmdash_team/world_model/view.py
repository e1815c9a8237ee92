"""The robot's projected field of view on the ground: a wedge around the camera's yaw."""

from __future__ import annotations

import math


class ViewWedge:
    """The ground region the camera sees this frame, for "is this model in view" tests.

    The apex is the point the head pans about (ahead of the body centre) and the yaw is the pose
    heading plus the head pan. One instance is reused every frame (:meth:`set`), so the per-frame
    test allocates nothing.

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
        dx, dy = px - self.x, py - self.y
        ahead = dx * self.cos + dy * self.sin
        if ahead <= 0.0:
            return False
        side = dy * self.cos - dx * self.sin
        d2 = dx * dx + dy * dy
        return abs(side) <= ahead * self.tan_half and range_min * range_min <= d2 <= range_max * range_max
