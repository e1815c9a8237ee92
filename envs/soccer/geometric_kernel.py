"""Numba kernel of the geometric camera: all robots of a frame in one compiled loop.

It follows :func:`envs.soccer.geometric_camera.observe_reference` step for step (the tests check
that both give the same detections from the same random numbers). Compiled on first use and
cached on disk (``cache=True``), so later processes start fast.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from envs.soccer.geometric_camera import (
    P_BALL_RANGE,
    P_BEAR_NOISE,
    P_CAM_FORWARD,
    P_CAM_HEIGHT,
    P_DIST_FLOOR,
    P_DIST_NOISE,
    P_FP_BALL,
    P_FP_ROBOT,
    P_HALF_FOV,
    P_LINE_NOISE,
    P_LINE_RANGE,
    P_LOWER_EDGE,
    P_NEAR_GROUND,
    P_OCC_RADIUS,
    P_OCC_TOP,
    P_REC_FAR,
    P_REC_FRAC,
    P_REC_NEAR,
    P_RED_RECALL,
    P_ROBOT_RANGE,
)

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always")
def _wrap(a: float) -> float:
    # Same formula as numpy's reference (Python-style modulo keeps the result in [-pi, pi)).
    return (a + _PI) % _TWO_PI - _PI


@numba.njit(cache=True)
def observe_kernel(poses, head_pan, active, team, obj, obj_radius, obj_top, obj_range, line_pts, p,
                   u_det, n_dist, n_bear, u_team, u_fp, u_line, n_line, out_ball, out_robots, out_lms,
                   out_lines):  # pragma: no cover - compiled
    n = poses.shape[0]
    M = obj.shape[0]
    S = line_pts.shape[0]
    P = out_lines.shape[1]
    out_ball[:] = 0.0
    out_robots[:] = 0.0
    out_lms[:] = 0.0
    out_lines[:] = 0.0
    dc = np.empty(M)
    ang = np.empty(M)
    top_elev = np.empty(M)
    vis = np.empty(M, dtype=np.bool_)
    picks = np.empty(S, dtype=np.int64)
    occ_half = np.empty(n)
    occ_elev = np.empty(n)
    near2 = p[P_NEAR_GROUND] * p[P_NEAR_GROUND]
    far2 = p[P_LINE_RANGE] * p[P_LINE_RANGE]
    f0 = p[P_REC_FRAC]
    for i in range(n):
        if not active[i]:
            continue
        ct = math.cos(poses[i, 2])
        st = math.sin(poses[i, 2])
        cx = poses[i, 0] + p[P_CAM_FORWARD] * ct
        cy = poses[i, 1] + p[P_CAM_FORWARD] * st
        yaw = poses[i, 2] + head_pan[i]
        for m in range(M):
            dx = obj[m, 0] - cx
            dy = obj[m, 1] - cy
            d = math.hypot(dx, dy) + 1e-9
            a = math.atan2(dy, dx)
            dc[m] = d
            ang[m] = a
            hw = math.asin(min(1.0, obj_radius[m] / d))
            te = math.atan2(obj_top[m] - p[P_CAM_HEIGHT], d)
            top_elev[m] = te
            v = abs(_wrap(a - yaw)) <= p[P_HALF_FOV] + hw and te >= p[P_LOWER_EDGE] and d <= obj_range[m]
            if 1 <= m <= n:
                j = m - 1
                v = v and active[j] and j != i
            vis[m] = v
        # Occlusion by nearer robots whose top rises at least as high in the image.
        for k in range(n):
            od = dc[k + 1]
            occ_half[k] = math.asin(min(1.0, p[P_OCC_RADIUS] / od))
            occ_elev[k] = math.atan2(p[P_OCC_TOP], od)
        for m in range(M):
            if not vis[m]:
                continue
            for k in range(n):
                if k == i or not active[k] or m == k + 1:
                    continue
                if not dc[k + 1] < dc[m] - 0.05:
                    continue
                if not occ_elev[k] >= top_elev[m]:
                    continue
                if abs(_wrap(ang[m] - ang[k + 1])) < occ_half[k]:
                    vis[m] = False
                    break
        for m in range(M):
            if not vis[m]:
                continue
            frac = dc[m] / obj_range[m]
            if frac <= f0:
                prob = p[P_REC_NEAR]
            else:
                prob = p[P_REC_NEAR] + (p[P_REC_FAR] - p[P_REC_NEAR]) * (frac - f0) / (1 - f0)
            if not u_det[i, m] < prob:
                continue
            bx = obj[m, 0] - poses[i, 0]
            by = obj[m, 1] - poses[i, 1]
            db = math.hypot(bx, by)
            bb = math.atan2(by, bx) - poses[i, 2]
            dist = max(0.0, db * (1.0 + p[P_DIST_NOISE] * n_dist[0, i, m]) + p[P_DIST_FLOOR] * n_dist[1, i, m])
            bear = _wrap(bb + p[P_BEAR_NOISE] * n_bear[i, m])
            if m == 0:
                out_ball[i, 0] = 1.0
                out_ball[i, 1] = dist
                out_ball[i, 2] = bear
            elif m <= n:
                j = m - 1
                out_robots[i, j, 0] = 1.0
                out_robots[i, j, 1] = dist
                out_robots[i, j, 2] = bear
                out_robots[i, j, 3] = 0.0 if (team[j] == 0 and u_team[i, j] < p[P_RED_RECALL]) else 1.0
            else:
                li = m - n - 1
                out_lms[i, li, 0] = 1.0
                out_lms[i, li, 1] = dist
                out_lms[i, li, 2] = bear
        # False positives.
        fp_bear = head_pan[i] + (2 * u_fp[i, 2] - 1) * p[P_HALF_FOV]
        if u_fp[i, 0] < p[P_FP_ROBOT]:
            out_robots[i, i, 0] = 1.0
            out_robots[i, i, 1] = 0.3 + u_fp[i, 3] * (p[P_ROBOT_RANGE] - 0.3)
            out_robots[i, i, 2] = fp_bear
            out_robots[i, i, 3] = 0.0 if u_fp[i, 4] < 0.5 else 1.0
        if u_fp[i, 1] < p[P_FP_BALL] and out_ball[i, 0] == 0:
            out_ball[i, 0] = 1.0
            out_ball[i, 1] = 0.3 + u_fp[i, 5] * (p[P_BALL_RANGE] - 0.3)
            out_ball[i, 2] = fp_bear
        # Field-line points: evenly spread picks among the visible samples.
        V = 0
        for s in range(S):
            dx = line_pts[s, 0] - cx
            dy = line_pts[s, 1] - cy
            d2 = dx * dx + dy * dy
            if d2 < near2 or d2 > far2:
                continue
            if abs(_wrap(math.atan2(dy, dx) - yaw)) <= p[P_HALF_FOV]:
                picks[V] = s
                V += 1
        if V == 0:
            continue
        k = min(P, V)
        for j in range(k):
            s = picks[int((j + u_line[i]) * V / k)]
            rx = line_pts[s, 0] - poses[i, 0]
            ry = line_pts[s, 1] - poses[i, 1]
            x = ct * rx + st * ry
            y = -st * rx + ct * ry
            sd = p[P_DIST_FLOOR] + p[P_LINE_NOISE] * math.hypot(x, y)
            out_lines[i, j, 0] = 1.0
            out_lines[i, j, 1] = x + sd * n_line[0, i, j]
            out_lines[i, j, 2] = y + sd * n_line[1, i, j]
