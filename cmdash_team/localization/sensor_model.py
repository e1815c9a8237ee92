"""Sensor model: how well each particle explains a frame's landmark and field-line percepts.

Landmarks (beacons, goal centres, goal posts) are ``(id, distance, bearing)`` rows. A particle
predicts the distance and bearing of that landmark from the field map; the likelihood is Gaussian
in the bearing error and in the distance error, whose std grows with the distance (the camera
measures distance from an object's size or its foot point, both worse far away). A small outlier
term keeps a single false detection from zeroing every particle.

Line points are robot-frame ground points on white lines. Each is projected into the field
through the particle's pose, and its likelihood depends on the distance to the nearest painted
line (straight lines and the centre circle). That distance is read from a grid precomputed once
over the carpet, so a frame costs one table lookup per point and particle.

Everything here is the numpy reference path; ``kernels.py`` has the compiled twin.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cmdash_team.field import FIELD, FieldSpec
from cmdash_team.localization.config import LocalizationConfig


# -- field-line lookup grid -----------------------------------------------------------------------
@dataclass(frozen=True)
class LineGrid:
    """Per-cell log-likelihood of a line point, over the carpet plus a margin.

    Attributes:
        loglik: ``(nx, ny)`` log-likelihood of a point falling in each cell (already multiplied by
            ``line_point_weight``).
        distance: ``(nx, ny)`` distance from each cell centre to the nearest painted line edge (m).
        levels: The distinct values of ``loglik``, ascending (a few thousand).
        codes: ``(nx, ny)`` unsigned index of each cell's value in ``levels``: ``levels[codes]``
            equals ``loglik`` exactly, in a quarter of its memory (what the compiled kernel reads).
        x0: Field x of the grid's lower edge (m).
        y0: Field y of the grid's lower edge (m).
        inv_resolution: Cells per metre (1/m).
    """

    loglik: np.ndarray
    distance: np.ndarray
    levels: np.ndarray
    codes: np.ndarray
    x0: float
    y0: float
    inv_resolution: float

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Log-likelihood of field points; points beyond the grid read its edge cells."""
        nx, ny = self.loglik.shape
        ix = np.clip(np.floor((x - self.x0) * self.inv_resolution).astype(np.int64), 0, nx - 1)
        iy = np.clip(np.floor((y - self.y0) * self.inv_resolution).astype(np.int64), 0, ny - 1)
        return self.loglik[ix, iy]


def distance_to_lines(field: FieldSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance from field points to the nearest edge of a painted line, 0 on a line (m).

    Args:
        field: The field map (straight segments and the centre circle).
        x: Field x of the points (m), any shape.
        y: Field y of the points (m), same shape as ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    best = np.abs(np.hypot(x, y) - field.centre_circle_radius)
    for x0, y0, x1, y1 in field.line_segments():
        vx, vy = x1 - x0, y1 - y0
        t = np.clip(((x - x0) * vx + (y - y0) * vy) / (vx * vx + vy * vy), 0.0, 1.0)
        best = np.minimum(best, np.hypot(x - (x0 + t * vx), y - (y0 + t * vy)))
    # Lines are painted with a width; a point anywhere on the paint is a perfect match.
    return np.maximum(best - field.line_width / 2, 0.0)


@functools.lru_cache(maxsize=8)
def _distance_grid(field: FieldSpec, resolution: float, margin: float) -> tuple[np.ndarray, float, float]:
    # Cached because every filter on the same map shares it and it takes ~20 ms to build.
    hx, hy = field.carpet_half_length + margin, field.carpet_half_width + margin
    nx, ny = math.ceil(2 * hx / resolution), math.ceil(2 * hy / resolution)
    cx = -hx + (np.arange(nx) + 0.5) * resolution
    cy = -hy + (np.arange(ny) + 0.5) * resolution
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    d = distance_to_lines(field, gx, gy)
    d.setflags(write=False)
    return d, -hx, -hy


_UINT16_VALUES = 1 << 16  # distinct values a uint16 code can index (count)


def build_line_grid(config: LocalizationConfig, field: FieldSpec = FIELD) -> LineGrid:
    """Precompute the line-point log-likelihood grid for ``config`` on ``field``."""
    d, x0, y0 = _distance_grid(field, float(config.grid_resolution), float(config.grid_margin))
    eps = config.line_outlier_prob
    log_eps = math.log(eps) if eps > 0 else -np.inf
    ll = np.logaddexp(log_eps, math.log1p(-eps) - 0.5 * (d / config.line_point_std) ** 2)
    ll = np.ascontiguousarray(config.line_point_weight * ll)
    levels, codes = np.unique(ll, return_inverse=True)
    code_type = np.uint16 if len(levels) <= _UINT16_VALUES else np.uint32
    codes = np.ascontiguousarray(codes.reshape(ll.shape).astype(code_type))
    return LineGrid(loglik=ll, distance=d, levels=levels, codes=codes, x0=x0, y0=y0,
                    inv_resolution=1.0 / config.grid_resolution)


# -- observations of a batch of robots ------------------------------------------------------------
@dataclass
class Observations:
    """One frame's landmark and line percepts of B robots in ragged (CSR) form.

    Robot ``b``'s landmark rows are ``landmarks[lm_offsets[b]:lm_offsets[b + 1]]``; likewise for
    line points. Line points are already subsampled to at most ``max_line_points`` per robot.

    Attributes:
        landmarks: ``(T, 3)`` rows ``id, distance, bearing`` (id as float, checked integral).
        lm_offsets: ``(B + 1,)`` int64 row offsets.
        line_points: ``(Q, 2)`` robot-frame ground points (m).
        line_offsets: ``(B + 1,)`` int64 row offsets.
    """

    landmarks: np.ndarray
    lm_offsets: np.ndarray
    line_points: np.ndarray
    line_offsets: np.ndarray

    @property
    def n_landmarks(self) -> np.ndarray:
        """``(B,)`` landmark rows per robot."""
        return self.lm_offsets[1:] - self.lm_offsets[:-1]

    @property
    def n_line_points(self) -> np.ndarray:
        """``(B,)`` line points per robot."""
        return self.line_offsets[1:] - self.line_offsets[:-1]

    def padded(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Dense copies for vectorized numpy: ``(lm (B, M, 3), lm_mask, pts (B, P, 2), pts_mask)``."""
        lm, lm_mask = _pad(self.landmarks, self.lm_offsets)
        pts, pts_mask = _pad(self.line_points, self.line_offsets)
        return lm, lm_mask, pts, pts_mask


def _pad(rows: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    counts = np.diff(offsets)
    b = len(counts)
    width = int(counts.max()) if b else 0
    out = np.zeros((b, width, rows.shape[1]), dtype=np.float64)
    mask = np.zeros((b, width), dtype=bool)
    if len(rows):
        owner = np.repeat(np.arange(b), counts)
        slot = np.arange(len(rows)) - offsets[owner]
        out[owner, slot] = rows
        mask[owner, slot] = True
    return out, mask


_FLOAT64 = np.dtype(np.float64)
#: numpy flag bits (``ndarray.flags.num``) of a C-contiguous, aligned, writeable array: with
#: float64 values, an array type ``kernels.pack_frame`` takes.
_PLAIN_FLAGS = 0x0001 | 0x0100 | 0x0400
#: The rows of a robot without a camera frame (shared, empty, so never written).
NO_LANDMARKS = np.zeros((0, 3))
NO_LINE_POINTS = np.zeros((0, 2))


def _is_rows(value: object, width: int) -> bool:
    """Whether ``value`` is already a plain float64 ``(N, width)`` array, usable as it is.

    Plain: native byte order, C-contiguous, aligned and writeable (see ``_PLAIN_FLAGS``).
    """
    # dtype equality, not identity: equal dtypes are often distinct objects (a pickled array's is).
    return (type(value) is np.ndarray and value.dtype == _FLOAT64 and value.ndim == 2
            and value.shape[1] == width and value.flags.num & _PLAIN_FLAGS == _PLAIN_FLAGS)


def _as_rows(value: object, width: int, what: str, b: int) -> np.ndarray:
    """``value`` as a new plain float64 ``(N, width)`` array; ValueError naming robot ``b`` if it is none."""
    try:
        a = np.array(value, dtype=np.float64, order="C")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"robot {b}: {what} percepts are not numeric: {exc}") from None
    if a.ndim != 2 or a.shape[1] != width:
        raise ValueError(f"robot {b}: {what} percepts must have shape (N, {width}), got {a.shape}")
    return a


def _check_landmark_rows(a: np.ndarray, n_ids: int, b: int) -> None:
    if not np.all(np.isfinite(a)):
        raise ValueError(f"robot {b}: landmark percepts contain NaN or infinity: {a.tolist()}")
    ids = a[:, 0]
    if np.any(ids != np.round(ids)) or np.any(ids < 0) or np.any(ids >= n_ids):
        raise ValueError(f"robot {b}: unknown landmark id in {ids.tolist()}; ids are 0..{n_ids - 1}")
    if np.any(a[:, 1] < 0):
        raise ValueError(f"robot {b}: landmark distances must be >= 0, got {a[:, 1].tolist()}")


def percept_rows(
    percepts: Sequence[object | None], n_robots: int
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Each robot's landmark rows and line points as plain float64 arrays (checked in shape only).

    Args:
        percepts: One entry per robot: a :class:`~cmdash_team.vision.percepts.Percepts` (or any
            object with ``landmarks`` and ``line_points``), or ``None`` when the robot has no frame.
        n_robots: Expected number of entries (B).

    Returns:
        ``(landmarks, line_points)``: B ``(M_b, 3)`` and B ``(P_b, 2)`` arrays, empty for ``None``.
        Arrays that are already plain float64 are passed through, others are copied.

    Raises:
        ValueError: Wrong number of entries, an entry without the two attributes, non-numeric
            values or wrong shapes, naming the robot.
    """
    if isinstance(percepts, (str, bytes)) or not hasattr(percepts, "__len__"):
        raise ValueError(
            f"percepts must be a sequence of {n_robots} Percepts or None, got {type(percepts).__name__}"
        )
    if len(percepts) != n_robots:
        raise ValueError(f"expected percepts for {n_robots} robots, got {len(percepts)}")
    lms: list[np.ndarray] = []
    pts: list[np.ndarray] = []
    for b, p in enumerate(percepts):
        if p is None:
            lms.append(NO_LANDMARKS)
            pts.append(NO_LINE_POINTS)
            continue
        try:
            lm, pt = p.landmarks, p.line_points
        except AttributeError:
            raise ValueError(f"robot {b}: expected Percepts or None, got {type(p).__name__}") from None
        lms.append(lm if _is_rows(lm, 3) else _as_rows(lm, 3, "landmark", b))
        pts.append(pt if _is_rows(pt, 2) else _as_rows(pt, 2, "line_points", b))
    return tuple(lms), tuple(pts)


def pack_observations(
    percepts: Sequence[object | None], n_robots: int, n_ids: int, max_line_points: int
) -> Observations:
    """Validate a frame's percepts and pack them for the filter.

    Args:
        percepts: One entry per robot, as in :func:`percept_rows`.
        n_robots: Expected number of entries (B).
        n_ids: Number of landmarks in the map; ids must lie in ``0..n_ids - 1``.
        max_line_points: Line points kept per robot, subsampled evenly along the list.

    Raises:
        ValueError: Wrong number of entries, wrong shapes, non-finite values, unknown landmark ids
            or negative distances, naming the robot.
    """
    lm_rows, pt_rows = percept_rows(percepts, n_robots)
    return pack_rows(lm_rows, pt_rows, n_ids, max_line_points)


def pack_rows(
    lm_rows: Sequence[np.ndarray], pt_rows: Sequence[np.ndarray], n_ids: int, max_line_points: int
) -> Observations:
    """Validate the values of :func:`percept_rows`' arrays and pack them (see :func:`pack_observations`).

    ``kernels.pack_frame`` is the compiled twin (same checks, same subsampling); the filter falls
    back on this function to name the problem when that kernel finds one.
    """
    lms: list[np.ndarray] = []
    pts: list[np.ndarray] = []
    # Offsets are counted in Python ints and converted to an array once, which is cheaper than
    # reading and writing numpy items robot by robot; empty arrays are not concatenated.
    lm_off, pt_off = [0], [0]
    n_lm = n_pt = 0
    for lm, pt in zip(lm_rows, pt_rows, strict=True):
        k = len(pt)
        if k > max_line_points:
            # Even subsampling keeps the points' spread along the lines (which is what
            # constrains the pose) at a fixed cost; a stride needs no random draws.
            pt = pt[:: -(-k // max_line_points)] if max_line_points else pt[:0]
            k = len(pt)
        if k:
            pts.append(pt)
            n_pt += k
        k = len(lm)
        if k:
            lms.append(lm)
            n_lm += k
        lm_off.append(n_lm)
        pt_off.append(n_pt)
    n_robots = len(lm_off) - 1
    lm_all = np.concatenate(lms) if lms else np.zeros((0, 3))
    pt_all = np.concatenate(pts) if pts else np.zeros((0, 2))
    # One check over the whole frame is cheap; only on failure look for the robot to blame. A sum
    # is finite only if every term is (a NaN or an infinity carries into it; an overflow only
    # sends the frame to the exact check).
    if n_lm and not _landmarks_plausible(lm_all, n_ids):
        for b in range(n_robots):
            _check_landmark_rows(lm_all[lm_off[b] : lm_off[b + 1]], n_ids, b)
    if n_pt and not math.isfinite(pt_all.sum()):
        pt_offsets = np.array(pt_off, dtype=np.int64)
        if not np.isfinite(pt_all).all():
            bad = int(
                np.searchsorted(pt_offsets, np.flatnonzero(~np.isfinite(pt_all).all(axis=1))[0], side="right") - 1
            )
            raise ValueError(f"robot {bad}: line_points percepts contain NaN or infinity")
    return Observations(lm_all, np.array(lm_off, dtype=np.int64), pt_all, np.array(pt_off, dtype=np.int64))


@functools.lru_cache(maxsize=8)
def _landmark_ids(n_ids: int) -> frozenset[float]:
    """The valid landmark ids ``0 .. n_ids - 1`` as floats (``-0.0`` counts as 0, NaN is none)."""
    return frozenset(float(i) for i in range(n_ids))


def _landmarks_plausible(rows: np.ndarray, n_ids: int) -> bool:
    """Whether every row of ``rows`` is finite, has a known integral id and a distance >= 0."""
    return (math.isfinite(rows.sum()) and rows[:, 1].min() >= 0.0
            and _landmark_ids(n_ids).issuperset(rows[:, 0].tolist()))


# -- likelihoods (numpy reference path) ------------------------------------------------------------
def landmark_loglik(
    particles: np.ndarray, lm: np.ndarray, mask: np.ndarray, positions: np.ndarray, config: LocalizationConfig
) -> np.ndarray:
    """Sum over each robot's landmark rows of each particle's log-likelihood.

    Args:
        particles: ``(B, N, 3)`` poses.
        lm: ``(B, M, 3)`` padded landmark rows ``id, distance, bearing``.
        mask: ``(B, M)`` which rows are real.
        positions: ``(L, 2)`` landmark positions by id (m).
        config: Noise parameters.

    Returns:
        ``(B, N)`` log-likelihoods (0 for a robot without landmarks).
    """
    b_, n_, _ = particles.shape
    if lm.shape[1] == 0:
        return np.zeros((b_, n_))
    ids = lm[:, :, 0].astype(np.int64)
    lx, ly = positions[ids, 0], positions[ids, 1]
    x, y, th = particles[:, :, 0, None], particles[:, :, 1, None], particles[:, :, 2, None]
    ex = lx[:, None, :] - x
    ey = ly[:, None, :] - y
    d_obs, b_obs = lm[:, None, :, 1], lm[:, None, :, 2]
    sig_d = config.landmark_distance_rel_std * d_obs + config.landmark_distance_floor
    ed = (d_obs - np.sqrt(ex * ex + ey * ey)) / sig_d
    eb = ((b_obs - (np.arctan2(ey, ex) - th)) + np.pi) % (2.0 * np.pi) - np.pi
    eb = eb / config.landmark_bearing_std
    eps = config.landmark_outlier_prob
    log_eps = math.log(eps) if eps > 0 else -np.inf
    ll = np.logaddexp(log_eps, math.log1p(-eps) - 0.5 * (ed * ed + eb * eb))
    return np.sum(np.where(mask[:, None, :], ll, 0.0), axis=2)


def line_loglik(particles: np.ndarray, pts: np.ndarray, mask: np.ndarray, grid: LineGrid) -> np.ndarray:
    """Sum over each robot's line points of each particle's log-likelihood.

    Args:
        particles: ``(B, N, 3)`` poses.
        pts: ``(B, P, 2)`` padded robot-frame line points (m).
        mask: ``(B, P)`` which points are real.
        grid: Precomputed line-point log-likelihood grid.

    Returns:
        ``(B, N)`` log-likelihoods (0 for a robot without line points).
    """
    b_, n_, _ = particles.shape
    if pts.shape[1] == 0:
        return np.zeros((b_, n_))
    x, y, th = particles[:, :, 0, None], particles[:, :, 1, None], particles[:, :, 2, None]
    c, s = np.cos(th), np.sin(th)
    px, py = pts[:, None, :, 0], pts[:, None, :, 1]
    fx = x + c * px - s * py
    fy = y + s * px + c * py
    return np.sum(np.where(mask[:, None, :], grid.lookup(fx, fy), 0.0), axis=2)
