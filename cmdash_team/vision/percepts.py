"""Percepts: one camera frame's detections in the robot frame.

Both vision sources produce this type: the pixel pipeline (segmented image -> detectors) and the
simulator's geometric camera (scene geometry plus a noise and miss model). Downstream modules
(localization, world model, behaviours) depend only on it.

Distances are measured on the ground plane from the robot's body centre (m); bearings are
angles in the robot frame (rad, 0 = straight ahead of the body, + = to the left).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmdash_team.field import N_LANDMARKS

TEAM_RED = 0
TEAM_BLUE = 1
TEAM_UNKNOWN = -1

_EMPTY3 = np.zeros((0, 3), dtype=np.float64)
_EMPTY2 = np.zeros((0, 2), dtype=np.float64)


@dataclass
class Percepts:
    """Detections from one camera frame of one robot.

    Attributes:
        ball: ``(distance, bearing)`` of the ball, or ``None`` when no ball is seen.
        robots: ``(R, 3)`` rows ``distance, bearing, team`` with team ``TEAM_RED``, ``TEAM_BLUE``
            or ``TEAM_UNKNOWN``.
        landmarks: ``(M, 3)`` rows ``landmark_id, distance, bearing``; ids index
            ``FieldSpec.landmarks``.
        line_points: ``(P, 2)`` robot-frame ground points on white field lines (m).
        head_pan: Head pan angle when the frame was taken (rad).
    """

    ball: tuple[float, float] | None = None
    robots: np.ndarray = field(default_factory=lambda: _EMPTY3.copy())
    landmarks: np.ndarray = field(default_factory=lambda: _EMPTY3.copy())
    line_points: np.ndarray = field(default_factory=lambda: _EMPTY2.copy())
    head_pan: float = 0.0

    def validate(self, n_landmarks: int = N_LANDMARKS) -> Percepts:
        """Check shapes and values; raise ``ValueError`` naming the problem.

        Returns:
            ``self``, so calls can be chained.
        """
        if self.ball is not None:
            if len(self.ball) != 2 or not np.all(np.isfinite(self.ball)):
                raise ValueError(f"ball percept must be two finite numbers, got {self.ball!r}")
            if self.ball[0] < 0:
                raise ValueError(f"ball distance must be >= 0, got {self.ball[0]}")
        for name, arr, width in (("robots", self.robots, 3), ("landmarks", self.landmarks, 3),
                                 ("line_points", self.line_points, 2)):
            a = np.asarray(arr)
            if a.ndim != 2 or a.shape[1] != width:
                raise ValueError(f"{name} percepts must have shape (N, {width}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} percepts contain NaN or infinity")
        if len(self.robots) and np.any(self.robots[:, 0] < 0):
            raise ValueError("robot percept distances must be >= 0")
        if len(self.robots) and not np.all(np.isin(self.robots[:, 2], (TEAM_RED, TEAM_BLUE, TEAM_UNKNOWN))):
            raise ValueError(f"robot percept team must be 0 (red), 1 (blue) or -1, got {self.robots[:, 2]}")
        if len(self.landmarks):
            ids = self.landmarks[:, 0]
            if np.any(ids != np.round(ids)) or np.any(ids < 0) or np.any(ids >= n_landmarks):
                raise ValueError(f"unknown landmark id in {ids.tolist()}; ids are 0..{n_landmarks - 1}")
            if np.any(self.landmarks[:, 1] < 0):
                raise ValueError("landmark percept distances must be >= 0")
        return self
