"""The geometric camera: what each robot's camera cone sees, from scene geometry.

For every robot at once (numpy over a viewers x objects grid) it decides which objects lie in
the camera cone (56.9 x 45.2 deg, head pan, a fixed tilt, a range per object kind), which are
hidden behind other robots, and then applies a recognition model (detection probability falling
with distance), distance and bearing noise, red-uniform misses and false positives. The result is
a :class:`FrameDetections` of arrays; :meth:`FrameDetections.percepts` turns one robot's row into
the :class:`~cmdash_team.vision.Percepts` that the robot's stack consumes.

Distances are from the robot's body centre and bearings are in the body frame, as in Percepts.
Line points are not occluded by robots (a simplification of this camera, not of the pixel one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmdash_team.field import FieldSpec, LandmarkKind
from cmdash_team.robot import RobotSpec
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, Percepts
from envs.soccer.config import GeometricCameraConfig


def field_line_samples(field: FieldSpec, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along the painted lines and the centre circle, ``(S, 2)``."""
    pts = []
    for x0, y0, x1, y1 in field.line_segments():
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / spacing) + 1)
        t = np.linspace(0.0, 1.0, n)
        pts.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1))
    r = field.centre_circle_radius
    n = max(8, int(2 * math.pi * r / spacing))
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    pts.append(np.stack([r * np.cos(a), r * np.sin(a)], axis=1))
    return np.unique(np.round(np.concatenate(pts), 6), axis=0)


@dataclass
class FrameDetections:
    """One frame of detections for all robots, as arrays (row = viewing robot).

    Attributes:
        ball: ``(n, 3)`` rows ``seen, distance, bearing``.
        robots: ``(n, n, 4)`` for viewer i and robot j: ``seen, distance, bearing, reported_team``.
            The diagonal (a robot cannot see itself) holds a false-positive detection, if any.
        landmarks: ``(n, L, 3)`` rows ``seen, distance, bearing`` per landmark id.
        lines: ``(n, P, 3)`` rows ``present, x, y`` of robot-frame field-line points.
        head_pan: ``(n,)`` head pan of each camera.
    """

    ball: np.ndarray
    robots: np.ndarray
    landmarks: np.ndarray
    lines: np.ndarray
    head_pan: np.ndarray

    def percepts(self, i: int) -> Percepts:
        """Robot ``i``'s detections as a :class:`Percepts`."""
        b = self.ball[i]
        r = self.robots[i]
        seen = r[:, 0] > 0
        lm = self.landmarks[i]
        lseen = np.flatnonzero(lm[:, 0] > 0)
        ln = self.lines[i]
        return Percepts(
            ball=(float(b[1]), float(b[2])) if b[0] > 0 else None,
            robots=r[seen][:, 1:4].copy(),
            landmarks=np.column_stack([lseen.astype(np.float64), lm[lseen, 1], lm[lseen, 2]]),
            line_points=ln[ln[:, 0] > 0][:, 1:3].copy(),
            head_pan=float(self.head_pan[i]),
        )


class GeometricCamera:
    """Noisy detections from scene geometry for all robots of a match.

    Args:
        n: Number of robots.
        team: ``(n,)`` team of each robot (0 red, 1 blue).
        field: The field map.
        robot: The robot spec (camera mount and field of view).
        config: Ranges and the noise and recognition model.
    """

    def __init__(self, n: int, team: np.ndarray, field: FieldSpec, robot: RobotSpec,
                 config: GeometricCameraConfig) -> None:
        self.n = n
        self.team = np.asarray(team)
        self.field = field
        self.robot = robot
        self.config = config
        lms = field.landmarks
        self.n_landmarks = len(lms)
        self.lm_xy = field.landmark_positions()
        beacon_top = field.beacon_white_height + 2 * field.beacon_band_height
        self.lm_radius = np.array([lm.radius if lm.kind != LandmarkKind.GOAL else field.goal_width / 2 for lm in lms])
        self.lm_top = np.array([beacon_top if lm.kind == LandmarkKind.BEACON else field.goal_height for lm in lms])
        self.line_pts = field_line_samples(field, config.line_sample_spacing)
        c = config
        self.half_fov = robot.fov_horizontal / 2
        self.lower_edge = robot.camera_tilt - robot.fov_vertical / 2
        # Nearest visible ground distance from the camera (the bottom edge of the image).
        self.near_ground = robot.camera_height / math.tan(-self.lower_edge) if self.lower_edge < 0 else 0.0
        # Object kinds: ball, robots, landmarks, in that order along the object axis.
        self.obj_radius = np.concatenate([[field.ball_radius], np.full(n, robot.body_width / 2), self.lm_radius])
        self.obj_top = np.concatenate([[2 * field.ball_radius], np.full(n, robot.body_height), self.lm_top])
        self.obj_range = np.concatenate([[c.ball_range], np.full(n, c.robot_range), np.full(self.n_landmarks, c.landmark_range)])
        self._top_elev_const = self.obj_top - robot.camera_height
        self._occ_top = robot.body_height - robot.camera_height
        self._eye = np.eye(n, dtype=bool)

    def observe(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray,
                rng: np.random.Generator) -> FrameDetections:
        """Detections of every robot's camera this frame."""
        n, L, c = self.n, self.n_landmarks, self.config
        cos_t, sin_t = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        cam = poses[:, :2] + self.robot.camera_forward * np.stack([cos_t, sin_t], axis=1)
        yaw = poses[:, 2] + head_pan

        obj = np.concatenate([ball[None, :], poses[:, :2], self.lm_xy], axis=0)  # (M, 2)
        M = obj.shape[0]
        dxy = obj[None, :, :] - cam[:, None, :]  # (n, M, 2)
        dc = np.hypot(dxy[..., 0], dxy[..., 1]) + 1e-9
        ang = np.arctan2(dxy[..., 1], dxy[..., 0])
        rel = (ang - yaw[:, None] + np.pi) % (2 * np.pi) - np.pi
        half_width = np.arcsin(np.minimum(1.0, self.obj_radius[None, :] / dc))
        in_cone = np.abs(rel) <= self.half_fov + half_width
        top_elev = np.arctan2(self._top_elev_const[None, :], dc)
        visible = in_cone & (top_elev >= self.lower_edge) & (dc <= self.obj_range[None, :])
        visible[:, 1 : n + 1] &= active[None, :] & ~self._eye
        visible &= active[:, None]

        # Occlusion by robots: an occluder covers the target's bearing, is nearer, and its top
        # rises at least as high in the image as the target's top.
        occ_d = dc[:, 1 : n + 1]  # (n, n) viewer -> occluder distance
        occ_ang = ang[:, 1 : n + 1]
        occ_half = np.arcsin(np.minimum(1.0, c.occluder_radius / occ_d))
        occ_elev = np.arctan2(self._occ_top, occ_d)
        occ_ok = active[None, :] & ~self._eye
        dang = np.abs((ang[:, None, :] - occ_ang[:, :, None] + np.pi) % (2 * np.pi) - np.pi)  # (n, occ, M)
        blocks = (
            occ_ok[:, :, None]
            & (occ_d[:, :, None] < dc[:, None, :] - 0.05)
            & (dang < occ_half[:, :, None])
            & (occ_elev[:, :, None] >= top_elev[:, None, :])
        )
        # A robot does not occlude itself.
        blocks[:, np.arange(n), 1 + np.arange(n)] = False
        visible &= ~blocks.any(axis=1)

        # Recognition: certain-ish when near, falling linearly to the range limit.
        frac = dc / self.obj_range[None, :]
        f0 = c.full_recognition_fraction
        p = np.where(frac <= f0, c.recognition_near,
                     c.recognition_near + (c.recognition_far - c.recognition_near) * (frac - f0) / (1 - f0))
        u = rng.random((n, M))
        seen = visible & (u < p)

        # Body-frame distance and bearing with noise.
        bxy = obj[None, :, :] - poses[:, None, :2]
        db = np.hypot(bxy[..., 0], bxy[..., 1])
        bb = np.arctan2(bxy[..., 1], bxy[..., 0]) - poses[:, 2:3]
        noise = rng.standard_normal((2, n, M))
        dist = np.maximum(0.0, db * (1.0 + c.distance_noise * noise[0]) + c.distance_noise_floor * noise[1])
        bear = (bb + c.bearing_noise * rng.standard_normal((n, M)) + np.pi) % (2 * np.pi) - np.pi

        ball_out = np.stack([seen[:, 0], dist[:, 0], bear[:, 0]], axis=1).astype(np.float64)
        robots = np.zeros((n, n, 4))
        robots[..., 0] = seen[:, 1 : n + 1]
        robots[..., 1] = dist[:, 1 : n + 1]
        robots[..., 2] = bear[:, 1 : n + 1]
        # The report's team rule: red if red is found in the box, else blue.
        red_seen = rng.random((n, n)) < c.red_team_recall
        robots[..., 3] = np.where((self.team[None, :] == 0) & red_seen, TEAM_RED, TEAM_BLUE)
        lms = np.zeros((n, L, 3))
        lms[..., 0] = seen[:, n + 1 :]
        lms[..., 1] = dist[:, n + 1 :]
        lms[..., 2] = bear[:, n + 1 :]

        self._false_positives(ball_out, robots, active, head_pan, rng)
        lines = self._line_points(poses, cam, yaw, active, rng)
        robots[~robots[..., 0].astype(bool)] = 0.0
        lms[~lms[..., 0].astype(bool)] = 0.0
        ball_out[ball_out[:, 0] == 0] = 0.0
        return FrameDetections(ball=ball_out, robots=robots, landmarks=lms, lines=lines, head_pan=head_pan.copy())

    def _false_positives(self, ball: np.ndarray, robots: np.ndarray, active: np.ndarray, head_pan: np.ndarray,
                         rng: np.random.Generator) -> None:
        n, c = self.n, self.config
        u = rng.random((n, 6))
        fp_robot = active & (u[:, 0] < c.false_robot_rate)
        fp_ball = active & (u[:, 1] < c.false_ball_rate) & (ball[:, 0] == 0)
        # A false detection lies somewhere in the camera cone, at a plausible distance.
        bear = head_pan + (2 * u[:, 2] - 1) * self.half_fov
        idx = np.arange(n)
        robots[idx[fp_robot], idx[fp_robot]] = np.stack(
            [np.ones(n), 0.3 + u[:, 3] * (c.robot_range - 0.3), bear, np.where(u[:, 4] < 0.5, TEAM_RED, TEAM_BLUE)], axis=1
        )[fp_robot]
        ball[fp_ball] = np.stack([np.ones(n), 0.3 + u[:, 5] * (c.ball_range - 0.3), bear], axis=1)[fp_ball]

    def _line_points(self, poses: np.ndarray, cam: np.ndarray, yaw: np.ndarray, active: np.ndarray,
                     rng: np.random.Generator) -> np.ndarray:
        n, c = self.n, self.config
        P = c.max_line_points
        out = np.zeros((n, P, 3))
        d = self.line_pts[None, :, :] - cam[:, None, :]  # (n, S, 2)
        dist = np.hypot(d[..., 0], d[..., 1])
        rel = (np.arctan2(d[..., 1], d[..., 0]) - yaw[:, None] + np.pi) % (2 * np.pi) - np.pi
        vis = (np.abs(rel) <= self.half_fov) & (dist >= self.near_ground) & (dist <= c.line_range) & active[:, None]
        # Pick up to P visible points at random: smallest random keys among the visible ones.
        keys = np.where(vis, rng.random(vis.shape), 2.0)
        pick = np.argpartition(keys, P - 1, axis=1)[:, :P] if keys.shape[1] > P else np.argsort(keys, axis=1)[:, :P]
        rows = np.arange(n)[:, None]
        ok = keys[rows, pick] < 2.0
        pts = self.line_pts[pick]  # (n, P, 2)
        rel_xy = pts - poses[:, None, :2]
        ct, st = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        x = ct * rel_xy[..., 0] + st * rel_xy[..., 1]
        y = -st * rel_xy[..., 0] + ct * rel_xy[..., 1]
        noise = rng.standard_normal((2, n, P)) * (c.distance_noise_floor + 0.02 * np.hypot(x, y))
        out[..., 0] = ok
        out[..., 1] = np.where(ok, x + noise[0], 0.0)
        out[..., 2] = np.where(ok, y + noise[1], 0.0)
        return out
