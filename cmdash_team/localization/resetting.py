"""Pose hypotheses drawn from the current landmark observations (sensor resetting) or the carpet.

Lenser and Veloso (ICRA 2000): when the particles explain the observations badly, some of them
are replaced by poses that explain the observations well. One landmark at distance d and bearing
b puts the robot anywhere on a circle of radius d around it, facing so that the landmark appears
at bearing b. Two landmarks do better: the difference of their bearings (free of the unknown
heading) puts the robot on a circle through both, and a distance picks the point on it. Candidates
of both kinds are built from observations perturbed by their noise, weighted by the likelihood of
all the frame's landmark observations, and resampled, so the new samples cover what the
observations allow rather than a single guess.
"""

from __future__ import annotations

import numpy as np

from cmdash_team.field import FieldSpec
from cmdash_team.localization.config import LocalizationConfig
from cmdash_team.localization.resampling import low_variance_indices
from cmdash_team.localization.sensor_model import landmark_loglik

_TWO_PI = 2.0 * np.pi


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % _TWO_PI - np.pi


def uniform_poses(n: int, rng: np.random.Generator, field: FieldSpec) -> np.ndarray:
    """``(n, 3)`` poses uniform over the carpet and over headings."""
    u = rng.random((n, 3))
    out = np.empty((n, 3))
    out[:, 0] = (2.0 * u[:, 0] - 1.0) * field.carpet_half_length
    out[:, 1] = (2.0 * u[:, 1] - 1.0) * field.carpet_half_width
    out[:, 2] = (2.0 * u[:, 2] - 1.0) * np.pi
    return out


def poses_around(
    centres: np.ndarray, n: int, rng: np.random.Generator, std_xy: float, std_theta: float
) -> np.ndarray:
    """``(n, 3)`` Gaussian poses around one or more centres, split as evenly as possible.

    Args:
        centres: ``(3,)`` or ``(K, 3)`` pose hypotheses (m, m, rad).
        n: Number of poses.
        rng: Source of randomness.
        std_xy: Std per position axis (m).
        std_theta: Std of the heading (rad).
    """
    c = np.atleast_2d(np.asarray(centres, dtype=np.float64))
    owner = np.arange(n) % len(c)
    out = c[owner] + rng.standard_normal((n, 3)) * np.array([std_xy, std_xy, std_theta])
    out[:, 2] = _wrap(out[:, 2])
    return out


def _single_landmark(l_xy: np.ndarray, d: np.ndarray, b: np.ndarray, phi: np.ndarray) -> np.ndarray:
    # phi is the field direction from the robot to the landmark.
    out = np.empty((len(d), 3))
    out[:, 0] = l_xy[:, 0] - d * np.cos(phi)
    out[:, 1] = l_xy[:, 1] - d * np.sin(phi)
    out[:, 2] = _wrap(phi - b)
    return out


def poses_from_landmarks(
    rows: np.ndarray,
    n: int,
    rng: np.random.Generator,
    positions: np.ndarray,
    config: LocalizationConfig,
    field: FieldSpec,
) -> np.ndarray:
    """``(n, 3)`` poses drawn from what one frame's landmark observations say, all on the carpet.

    Candidates come from geometry (the circle of one observation; for pairs, the points fixed by
    the bearing difference and a distance), built from observations perturbed by their noise.
    Each candidate is then weighted by the likelihood of *all* the frame's observations, and
    ``n`` are drawn by low-variance resampling: the result approximates the pose distribution
    the observations alone imply, so one wrong detection cannot dominate it.

    Args:
        rows: ``(M, 3)`` validated landmark rows ``id, distance, bearing``, ``M >= 1``.
        n: Number of poses.
        rng: Source of randomness.
        positions: ``(L, 2)`` landmark positions by id (m).
        config: Measurement noise used to perturb and to weight.
        field: Carpet bounds.
    """
    if n == 0:
        return np.zeros((0, 3))
    m = len(rows)
    ids = rows[:, 0].astype(np.int64)
    d_obs, b_obs = rows[:, 1], rows[:, 2]
    sig_d = config.landmark_distance_rel_std * d_obs + config.landmark_distance_floor

    def draw(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        i = rng.integers(0, m, size=k)
        d = np.maximum(d_obs[i] + sig_d[i] * rng.standard_normal(k), 0.0)
        b = b_obs[i] + config.landmark_bearing_std * rng.standard_normal(k)
        return i, d, b, positions[ids[i]]

    # Circle candidates serve every case (one landmark, or a pair whose geometry is poor).
    k1 = 4 * n
    i, di, bi, li = draw(k1)
    cands = [_single_landmark(li, di, bi, rng.uniform(-np.pi, np.pi, size=k1))]
    if m >= 2:
        k2 = n
        i, di, bi, li = draw(k2)
        # A second, different observation: a random pair spreads candidates over all pairs.
        j = (i + rng.integers(1, m, size=k2)) % m
        dj = np.maximum(d_obs[j] + sig_d[j] * rng.standard_normal(k2), 0.0)
        bj = b_obs[j] + config.landmark_bearing_std * rng.standard_normal(k2)
        lj = positions[ids[j]]
        distinct = np.hypot(*(lj - li).T) > 1e-6
        if np.any(distinct):
            sel = np.flatnonzero(distinct)
            cands.append(_two_landmarks(li[sel], di[sel], bi[sel], lj[sel], dj[sel], bj[sel]).reshape(-1, 3))
    cand = np.concatenate(cands)
    ll = landmark_loglik(cand[None], rows[None], np.ones((1, m), dtype=bool), positions, config)[0]
    on = field.on_carpet(cand[:, 0], cand[:, 1])
    w = np.where(on, np.exp(ll - ll[on].max()) if on.any() else 0.0, 0.0)
    tot = w.sum()
    if not (tot > 0 and np.isfinite(tot)):
        # Nothing on the carpet explains the frame (a contradictory set of detections):
        # fall back to the candidates as drawn, clamped below.
        w = np.ones(len(cand))
        tot = float(len(cand))
    idx = low_variance_indices((w / tot)[None], np.array([rng.random()]), np.array([n]))[0, :n]
    out = cand[idx]
    out[:, 0] = np.clip(out[:, 0], -field.carpet_half_length, field.carpet_half_length)
    out[:, 1] = np.clip(out[:, 1], -field.carpet_half_width, field.carpet_half_width)
    out[:, 2] = _wrap(out[:, 2])
    return out


def _circle_intersection(li: np.ndarray, di: np.ndarray, lj: np.ndarray, dj: np.ndarray) -> np.ndarray:
    """Both intersections ``(K, 2, 2)`` of the distance circles; the nearest points if they miss."""
    v = lj - li
    base_len = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9)
    ux, uy = v[:, 0] / base_len, v[:, 1] / base_len
    a = (di * di - dj * dj + base_len * base_len) / (2.0 * base_len)
    h = np.sqrt(np.maximum(di * di - a * a, 0.0))
    px, py = li[:, 0] + a * ux, li[:, 1] + a * uy
    return np.stack([np.stack([px - h * uy, py + h * ux], 1), np.stack([px + h * uy, py - h * ux], 1)], 1)


def _two_landmarks(
    li: np.ndarray, di: np.ndarray, bi: np.ndarray, lj: np.ndarray, dj: np.ndarray, bj: np.ndarray
) -> np.ndarray:
    """``(K, 6, 3)`` candidate poses from a pair of observations, one pair per row.

    Bearings are far more precise than distances, and the heading cancels out of their
    difference, which puts the robot on a circle through both landmarks (the inscribed-angle
    theorem); the distance to the first landmark picks points on it (4 candidates: two circles,
    two chord directions). The two intersections of the distance circles are added for nearly
    collinear views, where the arc degenerates. The caller's weighting sorts out which are right.
    """
    alpha = _wrap(bi - bj)  # = phi_i - phi_j, the field directions from the robot to each landmark
    v = lj - li
    base = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9)
    radius = base / (2.0 * np.maximum(np.abs(np.sin(alpha)), 1e-6))
    off = np.sqrt(np.maximum(radius * radius - 0.25 * base * base, 0.0))
    nx, ny = -v[:, 1] / base, v[:, 0] / base
    mx, my = 0.5 * (li[:, 0] + lj[:, 0]), 0.5 * (li[:, 1] + lj[:, 1])
    ang = 2.0 * np.arcsin(np.minimum(di / (2.0 * radius), 1.0))
    pts = []
    for side in (1.0, -1.0):
        ox, oy = mx + side * off * nx, my + side * off * ny
        rx, ry = li[:, 0] - ox, li[:, 1] - oy
        for turn in (1.0, -1.0):
            c, s = np.cos(turn * ang), np.sin(turn * ang)
            pts.append(np.stack([ox + c * rx - s * ry, oy + s * rx + c * ry], 1))
    inter = _circle_intersection(li, di, lj, dj)
    cand = np.concatenate([np.stack(pts, 1), inter], axis=1)  # (K, 6, 2)
    phi_i = np.arctan2(li[:, None, 1] - cand[..., 1], li[:, None, 0] - cand[..., 0])
    phi_j = np.arctan2(lj[:, None, 1] - cand[..., 1], lj[:, None, 0] - cand[..., 0])
    th_i, th_j = phi_i - bi[:, None], phi_j - bj[:, None]
    theta = np.arctan2(np.sin(th_i) + np.sin(th_j), np.cos(th_i) + np.cos(th_j))
    return np.concatenate([cand, theta[..., None]], axis=2)
