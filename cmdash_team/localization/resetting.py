"""Pose hypotheses drawn from the current landmark observations (sensor resetting) or the carpet.

Lenser and Veloso (ICRA 2000): when the particles explain the observations badly, some of them
are replaced by poses that explain the observations well. One landmark at distance d and bearing
b puts the robot anywhere on a circle of radius d around it, facing so that the landmark appears
at bearing b; two landmarks cut that circle down to (at most) two points, and the sign of the
bearing difference picks one. Distances and bearings are perturbed by their measurement noise so
the new samples cover the uncertainty rather than a single guess.
"""

from __future__ import annotations

import numpy as np

from cmdash_team.field import FieldSpec
from cmdash_team.localization.config import LocalizationConfig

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


def poses_around(centres: np.ndarray, n: int, rng: np.random.Generator, std_xy: float,
                 std_theta: float) -> np.ndarray:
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


def poses_from_landmarks(rows: np.ndarray, n: int, rng: np.random.Generator, positions: np.ndarray,
                         config: LocalizationConfig, field: FieldSpec) -> np.ndarray:
    """``(n, 3)`` poses consistent with one frame's landmark observations, all on the carpet.

    Args:
        rows: ``(M, 3)`` validated landmark rows ``id, distance, bearing``, ``M >= 1``.
        n: Number of poses.
        rng: Source of randomness.
        positions: ``(L, 2)`` landmark positions by id (m).
        config: Measurement noise used to perturb the observations.
        field: Carpet bounds.

    Returns:
        ``(n, 3)`` poses. Candidates off the carpet are redrawn once; the few left are clamped.
    """
    m = len(rows)
    if n == 0:
        return np.zeros((0, 3))
    # Twice as many candidates as needed: near a beacon half of a circle lies off the carpet.
    k = 2 * n
    ids = rows[:, 0].astype(np.int64)
    i = rng.integers(0, m, size=k)
    d_obs, b_obs = rows[:, 1], rows[:, 2]
    sig_d = config.landmark_distance_rel_std * d_obs + config.landmark_distance_floor
    di = np.maximum(d_obs[i] + sig_d[i] * rng.standard_normal(k), 0.0)
    bi = b_obs[i] + config.landmark_bearing_std * rng.standard_normal(k)
    li = positions[ids[i]]
    if m == 1:
        phi = rng.uniform(-np.pi, np.pi, size=k)
        cand = _single_landmark(li, di, bi, phi)
    else:
        # A second, different observation per candidate: a random pair spreads the candidates
        # over all pairs, so one bad detection spoils only its share of them.
        j = (i + rng.integers(1, m, size=k)) % m
        dj = np.maximum(d_obs[j] + sig_d[j] * rng.standard_normal(k), 0.0)
        bj = b_obs[j] + config.landmark_bearing_std * rng.standard_normal(k)
        lj = positions[ids[j]]
        cand = _two_landmarks(li, di, bi, lj, dj, bj)
        # The same landmark reported twice gives no baseline: fall back to its circle.
        same = np.hypot(*(lj - li).T) < 1e-6
        if np.any(same):
            phi = rng.uniform(-np.pi, np.pi, size=int(same.sum()))
            cand[same] = _single_landmark(li[same], di[same], bi[same], phi)
    on = field.on_carpet(cand[:, 0], cand[:, 1])
    chosen = np.concatenate([cand[on], cand[~on]])[:n]
    chosen[:, 0] = np.clip(chosen[:, 0], -field.carpet_half_length, field.carpet_half_length)
    chosen[:, 1] = np.clip(chosen[:, 1], -field.carpet_half_width, field.carpet_half_width)
    return chosen


def _two_landmarks(li: np.ndarray, di: np.ndarray, bi: np.ndarray, lj: np.ndarray, dj: np.ndarray,
                   bj: np.ndarray) -> np.ndarray:
    """Intersect the two distance circles; pick the point whose bearing order matches."""
    v = lj - li
    base_len = np.maximum(np.hypot(v[:, 0], v[:, 1]), 1e-9)
    ux, uy = v[:, 0] / base_len, v[:, 1] / base_len
    # Distance along the baseline from li to the chord; when noise makes the circles miss each
    # other this still gives the nearest point between them (h = 0).
    a = (di * di - dj * dj + base_len * base_len) / (2.0 * base_len)
    h = np.sqrt(np.maximum(di * di - a * a, 0.0))
    px, py = li[:, 0] + a * ux, li[:, 1] + a * uy
    best = np.empty((len(di), 3))
    best_err = np.full(len(di), np.inf)
    for sign in (1.0, -1.0):
        cx, cy = px - sign * h * uy, py + sign * h * ux
        phi_i = np.arctan2(li[:, 1] - cy, li[:, 0] - cx)
        phi_j = np.arctan2(lj[:, 1] - cy, lj[:, 0] - cx)
        # Mirror images across the baseline see the two landmarks in swapped order.
        err = np.abs(_wrap((phi_i - phi_j) - (bi - bj)))
        take = err < best_err
        th_i, th_j = phi_i - bi, phi_j - bj
        theta = np.arctan2(np.sin(th_i) + np.sin(th_j), np.cos(th_i) + np.cos(th_j))
        best[take, 0], best[take, 1], best[take, 2] = cx[take], cy[take], theta[take]
        best_err[take] = err[take]
    return best
