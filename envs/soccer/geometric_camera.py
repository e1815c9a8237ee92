"""The geometric camera: what each robot's camera cone sees, from scene geometry.

For every robot at once it decides which objects lie in the camera cone (56.9 x 45.2 deg, head
pan, a fixed tilt, a range per object kind), which are hidden behind other robots, and then
applies a recognition model (detection probability falling with distance), distance and bearing
noise, red-uniform misses and false positives. The result is a :class:`FrameDetections` of
arrays; :meth:`FrameDetections.percepts` turns one robot's row into the
:class:`~cmdash_team.vision.Percepts` that the robot's stack consumes.

All random numbers of a frame are drawn first from the camera's ``numpy.random.Generator``; the
geometry then runs either in a numba kernel (the default, :mod:`envs.soccer.geometric_kernel`) or
in the pure-numpy reference below, which the tests compare against the kernel.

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

# Indices into the parameter vector shared by both implementations.
P_CAM_FORWARD, P_HALF_FOV, P_LOWER_EDGE, P_CAM_HEIGHT, P_OCC_RADIUS, P_OCC_TOP, P_NEAR_GROUND = range(7)
P_LINE_RANGE, P_REC_NEAR, P_REC_FAR, P_REC_FRAC, P_DIST_NOISE, P_DIST_FLOOR, P_BEAR_NOISE = range(7, 14)
P_RED_RECALL, P_FP_ROBOT, P_FP_BALL, P_ROBOT_RANGE, P_BALL_RANGE, P_LINE_NOISE = range(14, 20)
N_PARAMS = 20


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
    return np.ascontiguousarray(np.unique(np.round(np.concatenate(pts), 6), axis=0))


@dataclass
class FrameDetections:
    """One frame of detections for all robots, as arrays (row = viewing robot).

    The arrays are the camera's own buffers: they stay valid until its next ``observe``.

    Attributes:
        ball: ``(n, 3)`` rows ``seen, distance, bearing``.
        robots: ``(n, n, 4)`` for viewer i and robot j: ``seen, distance, bearing, reported_team``.
            The diagonal (a robot cannot see itself) holds a false-positive detection, if any.
            From pixel vision, slots hold the detections in the detector's order (no identities).
        landmarks: ``(n, L, 3)`` rows ``seen, distance, bearing`` per landmark id.
        lines: ``(n, P, 3)`` rows ``present, x, y`` of robot-frame field-line points.
        head_pan: ``(n,)`` head pan of each camera.
        source: The pixel detector's Percepts per robot, when the frame came from pixel vision.
    """

    ball: np.ndarray
    robots: np.ndarray
    landmarks: np.ndarray
    lines: np.ndarray
    head_pan: np.ndarray
    source: list[Percepts] | None = None

    def percepts(self, i: int) -> Percepts:
        """Robot ``i``'s detections as a :class:`Percepts` (fresh arrays).

        With pixel vision (``source`` set) this is the detector's own output, uncapped.
        """
        if self.source is not None:
            return self.source[i]
        b = self.ball[i]
        r = self.robots[i]
        lm = self.landmarks[i]
        ln = self.lines[i]
        lseen = lm[:, 0] > 0
        lms = np.empty((int(lseen.sum()), 3))
        lms[:, 0] = np.flatnonzero(lseen)
        lms[:, 1:] = lm[lseen, 1:]
        return Percepts(
            ball=(float(b[1]), float(b[2])) if b[0] > 0 else None,
            robots=r[r[:, 0] > 0, 1:4],
            landmarks=lms,
            line_points=ln[ln[:, 0] > 0, 1:3],
            head_pan=float(self.head_pan[i]),
        )


@dataclass
class FrameNoise:
    """All random numbers one frame of the camera uses, drawn before any geometry."""

    detect: np.ndarray  # (n, M) uniform: recognition
    dist: np.ndarray  # (2, n, M) normal: relative and absolute distance noise
    bear: np.ndarray  # (n, M) normal: bearing noise
    team: np.ndarray  # (n, n) uniform: red uniform recognised
    fp: np.ndarray  # (n, 6) uniform: false positives
    line_pick: np.ndarray  # (n,) uniform: offset of the line-point selection
    line: np.ndarray  # (2, n, P) normal: line-point noise


class GeometricCamera:
    """Noisy detections from scene geometry for all robots of a match.

    Args:
        n: Number of robots.
        team: ``(n,)`` team of each robot (0 red, 1 blue).
        field: The field map.
        robot: The robot spec (camera mount and field of view).
        config: Ranges and the noise and recognition model.
        backend: ``"numba"`` (compiled kernel) or ``"numpy"`` (the reference implementation).
    """

    def __init__(self, n: int, team: np.ndarray, field: FieldSpec, robot: RobotSpec,
                 config: GeometricCameraConfig, backend: str = "numba") -> None:
        if backend not in ("numba", "numpy"):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.n = n
        self.team = np.ascontiguousarray(team, dtype=np.int64)
        self.field = field
        self.robot = robot
        self.config = config
        self.backend = backend
        lms = field.landmarks
        self.n_landmarks = L = len(lms)
        self.lm_xy = field.landmark_positions()
        beacon_top = field.beacon_white_height + 2 * field.beacon_band_height
        lm_radius = np.array([field.goal_width / 2 if lm.kind == LandmarkKind.GOAL else lm.radius for lm in lms])
        lm_top = np.array([beacon_top if lm.kind == LandmarkKind.BEACON else field.goal_height for lm in lms])
        self.line_pts = field_line_samples(field, config.line_sample_spacing)
        c = config
        half_fov = robot.fov_horizontal / 2
        lower_edge = robot.camera_tilt - robot.fov_vertical / 2
        # Nearest visible ground distance from the camera (the bottom edge of the image).
        near_ground = robot.camera_height / math.tan(-lower_edge) if lower_edge < 0 else 0.0
        self.near_ground = near_ground
        self.half_fov = half_fov
        # Objects along one axis: ball, robots, landmarks.
        self.obj_radius = np.concatenate([[field.ball_radius], np.full(n, robot.body_width / 2), lm_radius])
        self.obj_top = np.concatenate([[2 * field.ball_radius], np.full(n, robot.body_height), lm_top])
        self.obj_range = np.concatenate([[c.ball_range], np.full(n, c.robot_range), np.full(L, c.landmark_range)])
        params = np.zeros(N_PARAMS)
        params[P_CAM_FORWARD] = robot.camera_forward
        params[P_HALF_FOV] = half_fov
        params[P_LOWER_EDGE] = lower_edge
        params[P_CAM_HEIGHT] = robot.camera_height
        params[P_OCC_RADIUS] = c.occluder_radius
        params[P_OCC_TOP] = robot.body_height - robot.camera_height
        params[P_NEAR_GROUND] = near_ground
        params[P_LINE_RANGE] = c.line_range
        params[P_REC_NEAR] = c.recognition_near
        params[P_REC_FAR] = c.recognition_far
        params[P_REC_FRAC] = c.full_recognition_fraction
        params[P_DIST_NOISE] = c.distance_noise
        params[P_DIST_FLOOR] = c.distance_noise_floor
        params[P_BEAR_NOISE] = c.bearing_noise
        params[P_RED_RECALL] = c.red_team_recall
        params[P_FP_ROBOT] = c.false_robot_rate
        params[P_FP_BALL] = c.false_ball_rate
        params[P_ROBOT_RANGE] = c.robot_range
        params[P_BALL_RANGE] = c.ball_range
        params[P_LINE_NOISE] = 0.02
        self.params = params
        self.M = 1 + n + L
        P = c.max_line_points
        self._ball = np.zeros((n, 3))
        self._robots = np.zeros((n, n, 4))
        self._lms = np.zeros((n, L, 3))
        self._lines = np.zeros((n, P, 3))
        self._obj = np.zeros((self.M, 2))
        self._obj[1 + n :] = self.lm_xy
        self._sizes = (n * self.M, 2 * n * self.M, n * self.M, n * n, n * 6, n, 2 * n * P)

    def draw_noise(self, rng: np.random.Generator) -> FrameNoise:
        """Draw one frame's random numbers (two Generator calls)."""
        n, M, P = self.n, self.M, self.config.max_line_points
        s = self._sizes
        u = rng.random(s[0] + s[3] + s[4] + s[5])
        g = rng.standard_normal(s[1] + s[2] + s[6])
        a, b, c = s[0], s[0] + s[3], s[0] + s[3] + s[4]
        return FrameNoise(
            detect=u[:a].reshape(n, M), team=u[a:b].reshape(n, n), fp=u[b:c].reshape(n, 6), line_pick=u[c:],
            dist=g[: s[1]].reshape(2, n, M), bear=g[s[1] : s[1] + s[2]].reshape(n, M),
            line=g[s[1] + s[2] :].reshape(2, n, P),
        )

    def observe(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray,
                rng: np.random.Generator) -> FrameDetections:
        """Detections of every robot's camera this frame."""
        noise = self.draw_noise(rng)
        self._obj[0] = ball
        self._obj[1 : 1 + self.n] = poses[:, :2]
        args = (np.ascontiguousarray(poses), np.ascontiguousarray(head_pan, dtype=np.float64),
                np.ascontiguousarray(active, dtype=np.bool_), self.team, self._obj, self.obj_radius, self.obj_top,
                self.obj_range, self.line_pts, self.params, noise.detect, noise.dist, noise.bear, noise.team,
                noise.fp, noise.line_pick, noise.line, self._ball, self._robots, self._lms, self._lines)
        if self.backend == "numba":
            from envs.soccer.geometric_kernel import observe_kernel

            observe_kernel(*args)
        else:
            observe_reference(*args)
        return FrameDetections(ball=self._ball, robots=self._robots, landmarks=self._lms, lines=self._lines,
                               head_pan=np.array(head_pan, dtype=np.float64))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def observe_reference(poses, head_pan, active, team, obj, obj_radius, obj_top, obj_range, line_pts, params,
                      u_det, n_dist, n_bear, u_team, u_fp, u_line, n_line, out_ball, out_robots, out_lms,
                      out_lines) -> None:
    """Pure-numpy camera model; writes the four output arrays. Same contract as the kernel."""
    n = poses.shape[0]
    M = obj.shape[0]
    p = params
    eye = np.eye(n, dtype=bool)
    cos_t, sin_t = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    cam = poses[:, :2] + p[P_CAM_FORWARD] * np.stack([cos_t, sin_t], axis=1)
    yaw = poses[:, 2] + head_pan

    dxy = obj[None, :, :] - cam[:, None, :]
    dc = np.hypot(dxy[..., 0], dxy[..., 1]) + 1e-9
    ang = np.arctan2(dxy[..., 1], dxy[..., 0])
    rel = _wrap(ang - yaw[:, None])
    half_width = np.arcsin(np.minimum(1.0, obj_radius[None, :] / dc))
    in_cone = np.abs(rel) <= p[P_HALF_FOV] + half_width
    top_elev = np.arctan2((obj_top - p[P_CAM_HEIGHT])[None, :], dc)
    visible = in_cone & (top_elev >= p[P_LOWER_EDGE]) & (dc <= obj_range[None, :])
    visible[:, 1 : n + 1] &= active[None, :] & ~eye
    visible &= active[:, None]

    # Occlusion: a nearer robot covers the target's bearing and its top rises at least as high
    # in the image as the target's top.
    occ_d = dc[:, 1 : n + 1]
    occ_ang = ang[:, 1 : n + 1]
    occ_half = np.arcsin(np.minimum(1.0, p[P_OCC_RADIUS] / occ_d))
    occ_elev = np.arctan2(p[P_OCC_TOP], occ_d)
    occ_ok = active[None, :] & ~eye
    dang = np.abs(_wrap(ang[:, None, :] - occ_ang[:, :, None]))
    blocks = (occ_ok[:, :, None] & (occ_d[:, :, None] < dc[:, None, :] - 0.05) & (dang < occ_half[:, :, None])
              & (occ_elev[:, :, None] >= top_elev[:, None, :]))
    blocks[:, np.arange(n), 1 + np.arange(n)] = False
    visible &= ~blocks.any(axis=1)

    frac = dc / obj_range[None, :]
    f0 = p[P_REC_FRAC]
    prob = np.where(frac <= f0, p[P_REC_NEAR], p[P_REC_NEAR] + (p[P_REC_FAR] - p[P_REC_NEAR]) * (frac - f0) / (1 - f0))
    seen = visible & (u_det < prob)

    bxy = obj[None, :, :] - poses[:, None, :2]
    db = np.hypot(bxy[..., 0], bxy[..., 1])
    bb = np.arctan2(bxy[..., 1], bxy[..., 0]) - poses[:, 2:3]
    dist = np.maximum(0.0, db * (1.0 + p[P_DIST_NOISE] * n_dist[0]) + p[P_DIST_FLOOR] * n_dist[1])
    bear = _wrap(bb + p[P_BEAR_NOISE] * n_bear)

    out_ball[:] = 0.0
    out_robots[:] = 0.0
    out_lms[:] = 0.0
    s0 = seen[:, 0]
    out_ball[s0] = np.stack([np.ones(n), dist[:, 0], bear[:, 0]], axis=1)[s0]
    sr = seen[:, 1 : n + 1]
    red_seen = u_team < p[P_RED_RECALL]
    rteam = np.where((team[None, :] == 0) & red_seen, TEAM_RED, TEAM_BLUE).astype(np.float64)
    full = np.stack([np.ones((n, n)), dist[:, 1 : n + 1], bear[:, 1 : n + 1], rteam], axis=-1)
    out_robots[sr] = full[sr]
    sl = seen[:, n + 1 :]
    L = M - n - 1
    lfull = np.stack([np.ones((n, L)), dist[:, n + 1 :], bear[:, n + 1 :]], axis=-1)
    out_lms[sl] = lfull[sl]

    # False positives: somewhere in the cone at a plausible distance.
    fp_bear = head_pan + (2 * u_fp[:, 2] - 1) * p[P_HALF_FOV]
    for i in range(n):
        if not active[i]:
            continue
        if u_fp[i, 0] < p[P_FP_ROBOT]:
            out_robots[i, i] = (1.0, 0.3 + u_fp[i, 3] * (p[P_ROBOT_RANGE] - 0.3), fp_bear[i],
                                TEAM_RED if u_fp[i, 4] < 0.5 else TEAM_BLUE)
        if u_fp[i, 1] < p[P_FP_BALL] and out_ball[i, 0] == 0:
            out_ball[i] = (1.0, 0.3 + u_fp[i, 5] * (p[P_BALL_RANGE] - 0.3), fp_bear[i])

    # Field-line points: P evenly spread picks among the visible samples, with a random offset.
    P = out_lines.shape[1]
    out_lines[:] = 0.0
    d = line_pts[None, :, :] - cam[:, None, :]
    ldist = np.hypot(d[..., 0], d[..., 1])
    lrel = _wrap(np.arctan2(d[..., 1], d[..., 0]) - yaw[:, None])
    vis = (np.abs(lrel) <= p[P_HALF_FOV]) & (ldist >= p[P_NEAR_GROUND]) & (ldist <= p[P_LINE_RANGE]) & active[:, None]
    for i in range(n):
        idx = np.flatnonzero(vis[i])
        V = len(idx)
        if V == 0:
            continue
        k = min(P, V)
        for j in range(k):
            s = idx[int((j + u_line[i]) * V / k)]
            rx, ry = line_pts[s, 0] - poses[i, 0], line_pts[s, 1] - poses[i, 1]
            x = cos_t[i] * rx + sin_t[i] * ry
            y = -sin_t[i] * rx + cos_t[i] * ry
            sd = p[P_DIST_FLOOR] + p[P_LINE_NOISE] * math.hypot(x, y)
            out_lines[i, j] = (1.0, x + sd * n_line[0, i, j], y + sd * n_line[1, i, j])
