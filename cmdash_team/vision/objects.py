"""Ball, goal, beacon and field-line detection from colour regions.

The detectors read CMVision regions (:mod:`cmdash_team.vision.cmvision`) of a *source*: either
the full segmented image or the reduced scan-grid image. A :class:`Source` carries the axes that
map its (row, column) coordinates to camera pixels, so distances always come from the camera
model. Results are robot-frame ground points (m); the caller turns them into distance and
bearing from the body centre.

Each frame runs this for every robot, so all of it is compiled with numba: :func:`find_objects`
finds the regions and the ball, beacons and goals of one source in one call (the configs and the
field map as an :class:`ObjectTables`), and :func:`detect_line_points` scans for line points. The
one-sample camera helpers they share (``_ray``, ``_ground``, built on the camera's ``ray_kernel``
and ``ground_kernel``) are also :class:`Source`'s methods.

The helpers that take arrays and run once or more per frame (the ray and ground helpers, the
border and share tests, the ball, beacon and goal steps) are inlined into their callers
(``inline="always"``): numba counts the references of a call's array arguments with atomic
operations, which cost about as much as such a helper's own work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from cmdash_team.camera import CameraView, ground_kernel, ray_kernel
from cmdash_team.field import (
    BLUE,
    GREEN,
    ORANGE,
    PINK,
    RED,
    SKYBLUE,
    WHITE,
    YELLOW,
    FieldSpec,
    LandmarkKind,
)
from cmdash_team.checks import check_thresholds
from cmdash_team.vision.bits import WORD_BITS, class_masks, left_set, lowest_bit, right_set
from cmdash_team.vision.cmvision import OBJECT_WANTED, region_arrays, span_kernel
from cmdash_team.vision.grid import ScanGrid, axes_from_pixel, axes_to_pixel

#: Sides for :meth:`Source.touches_border` (bit flags): the neighbour one row up, one row down,
#: one column left, one column right, and all four.
ABOVE, BELOW, LEFT, RIGHT = 1, 2, 4, 8
AROUND = ABOVE | BELOW | LEFT | RIGHT
_SIDE_STEPS = ((-1, 0), (1, 0), (0, -1), (0, 1))  # (drow, dcol) of the flags' bits, in order

#: Axes of the full image: a grid of step 1 along the image axes, centred on pixel (0, 0).
IMAGE_AXES = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0])
IMAGE_AXES.flags.writeable = False


@njit(cache=True, inline="always")
def _ray(axes, rot, fx, fy, cx, cy, row, col):  # pragma: no cover - compiled
    """:meth:`Source.ray` compiled."""
    u, v = axes_to_pixel(axes, row, col)
    dx, dy, dz = ray_kernel(rot, fx, fy, cx, cy, u, v)
    return dx, dy, dz, math.hypot(dx, dy)


@njit(cache=True, inline="always")
def _ground(axes, rot, pos, fx, fy, cx, cy, row, col, z):  # pragma: no cover - compiled
    """:meth:`Source.ground` compiled."""
    u, v = axes_to_pixel(axes, row, col)
    x, y, hit = ground_kernel(rot, pos, fx, fy, cx, cy, u, v, z)
    return x, y, math.hypot(x - pos[0], y - pos[1]) if hit else -1.0


@njit(cache=True, inline="always")
def _touches_border(valid, r0, r1, c0, c1, sides):  # pragma: no cover - compiled
    h, w = valid.shape
    for k in range(4):
        if not (sides >> k) & 1:
            continue
        dr, dc = _SIDE_STEPS[k]
        for r in range(r0 + dr, r1 + dr + 1):
            for c in range(c0 + dc, c1 + dc + 1):
                if r < 0 or r >= h or c < 0 or c >= w or not valid[r, c]:
                    return True
    return False


@njit(cache=True, inline="always")
def _share(classes, r0, r1, c0, c1, table):  # pragma: no cover - compiled
    """Share of the samples in rows ``r0..r1``, columns ``c0..c1`` whose class is in ``table``."""
    n = 0
    for r in range(r0, r1 + 1):
        for c in range(c0, c1 + 1):
            if table[classes[r, c]]:
                n += 1
    return n / ((r1 - r0 + 1) * (c1 - c0 + 1))


@dataclass(frozen=True)
class Source:
    """An image the detectors read, with its mapping to camera pixels.

    Sample ``(row, col)`` lies at pixel ``u = cx + c * along_u + r * down_u``,
    ``v = cy + c * along_v + r * down_v`` with ``r = (row - row0) * step`` and
    ``c = (col - col0) * step`` (as ``ScanGrid.to_pixels``); the full image is the grid of step
    1 along the image axes centred on pixel (0, 0) (:data:`IMAGE_AXES`), so ``u = col, v = row``.

    Attributes:
        classes: ``(rows, cols)`` uint8 class map (C-contiguous).
        valid: ``(rows, cols)`` mask of samples inside the camera image (C-contiguous).
        axes: ``(9,)`` float64 ``cx, cy, row0, col0, step, along_u, along_v, down_u, down_v``
            (:attr:`ScanGrid.axes <cmdash_team.vision.grid.ScanGrid.axes>`).
        scale: Camera pixels per sample (1 for the full image, the grid step for the grid).
    """

    classes: np.ndarray
    valid: np.ndarray
    axes: np.ndarray
    scale: float

    @classmethod
    def of_image(cls, image: np.ndarray) -> Source:
        """The full segmented image (every pixel valid)."""
        image = np.ascontiguousarray(image)
        return cls(image, np.ones(image.shape, dtype=np.bool_), IMAGE_AXES, 1.0)

    @classmethod
    def of_grid(cls, reduced: np.ndarray, grid: ScanGrid) -> Source:
        """Scan-grid samples of ``grid``."""
        axes = grid.axes
        return cls(np.ascontiguousarray(reduced), np.ascontiguousarray(grid.valid), axes, float(axes[4]))

    def to_pixels(self, row: float, col: float) -> tuple[float, float]:
        """Continuous pixel coordinates ``(u, v)`` of fractional source coordinates."""
        return axes_to_pixel(self.axes, float(row), float(col))

    def ray(self, view: CameraView, row: float, col: float) -> tuple[float, float, float, float]:
        """The unit robot-frame ray ``(dx, dy, dz)`` through fractional source coordinates, and
        ``hypot(dx, dy)``, the length of its ground projection."""
        return _ray(self.axes, view.rotation, *view.intrinsics, float(row), float(col))

    def ground(self, view: CameraView, row: float, col: float, z: float = 0.0) -> tuple[float, float, float]:
        """Where the ray through fractional source coordinates meets the plane at height ``z``:
        robot-frame ``(x, y)`` and the horizontal distance from the lens; the distance is -1
        (and ``x, y`` NaN) when the ray misses the plane."""
        return _ground(self.axes, view.rotation, view.position, *view.intrinsics, float(row), float(col), float(z))

    def touches_border(self, r0: int, r1: int, c0: int, c1: int, sides: int = AROUND) -> bool:
        """Whether a sample in rows ``r0..r1``, columns ``c0..c1`` has a neighbour on one of
        ``sides`` (flags :data:`ABOVE`, :data:`BELOW`, :data:`LEFT`, :data:`RIGHT`) outside the
        camera image: a region there may continue unseen."""
        return _touches_border(self.valid, r0, r1, c0, c1, sides)


#: Colours of things that may stand in front of a goal (robots, their shadows, the ball).
OCCLUDERS = np.array([WHITE, RED, BLUE, ORANGE], dtype=np.uint8)


@dataclass(frozen=True)
class BallConfig:
    """Ball detection.

    Attributes:
        min_area: Smallest orange region (samples) that is a ball.
        min_depression: Below this angle under the horizontal (rad) the ground projection is too
            sensitive and the ball's size gives the distance instead.
        max_distance: Farther estimates are rejected (m).
    """

    min_area: float = 2.0
    min_depression: float = math.radians(1.5)
    max_distance: float = 7.0

    def __post_init__(self) -> None:
        check_thresholds(self, positive=("max_distance",))


@dataclass(frozen=True)
class GoalConfig:
    """Goal detection.

    Attributes:
        min_area: Smallest goal-coloured region (samples).
        min_width: Narrower regions are not goals (samples; beacon bands are narrow).
        post_search: A post's foot is looked for within this share of the region's width from
            each side.
        max_occluded: A side whose outer neighbours are more than this share robot or ball
            colours is an occluder's edge, not a post.
        max_distance: Farther goal or post estimates are rejected (m).
    """

    min_area: float = 6.0
    min_width: int = 3
    post_search: float = 0.2
    max_occluded: float = 0.3
    max_distance: float = 7.0

    def __post_init__(self) -> None:
        check_thresholds(self, fractions=("post_search", "max_occluded"), positive=("max_distance",))


@dataclass(frozen=True)
class BeaconConfig:
    """Beacon detection.

    Attributes:
        min_area: Smallest pink region (samples) considered.
        max_gap: Largest vertical gap between the two bands (samples).
        max_overlap: The bands' rows may overlap by this share of the shorter band (the band
            boundary is curved in the image).
        min_overlap: Horizontal overlap of the bands as a share of the narrower band.
        min_base_depression: The foot of the white base gives the distance when it lies at least
            this far below the horizontal (rad); otherwise the band heights do.
        max_distance: Farther estimates are rejected (m).
    """

    min_area: float = 2.0
    min_base_depression: float = math.radians(3.0)
    max_gap: int = 2
    max_overlap: float = 0.3
    min_overlap: float = 0.5
    max_distance: float = 7.0

    def __post_init__(self) -> None:
        check_thresholds(self, fractions=("max_overlap", "min_overlap"), positive=("max_distance",))


@dataclass(frozen=True)
class LineConfig:
    """Field-line points.

    Attributes:
        max_distance: Points farther than this from the camera are dropped (projection error
            grows with the square of the distance) (m).
        max_points: At most this many points per frame, evenly subsampled.
        stride: Look at every ``stride``-th column and row of the source.
    """

    max_distance: float = 2.5
    max_points: int = 40
    stride: int = 1

    def __post_init__(self) -> None:
        check_thresholds(self, positive=("max_distance", "stride"))


#: Class lookup tables for the compiled scans.
_IS_OCCLUDER = np.zeros(256, dtype=np.bool_)
_IS_OCCLUDER[OCCLUDERS] = True
_IS_WHITE = np.zeros(256, dtype=np.bool_)
_IS_WHITE[WHITE] = True
for _table in (_IS_OCCLUDER, _IS_WHITE):
    _table.flags.writeable = False

class ObjectLimits(NamedTuple):
    """The ball, beacon and goal configs and the field's sizes as the compiled detectors read them
    (:func:`find_objects`): floats, so that one compiled version serves every config.

    Attributes are the configs' fields prefixed ``ball_``, ``beacon_`` or ``goal_``, with
    ``beacon_sin_base_depression`` the sine of ``BeaconConfig.min_base_depression``, and the field's
    ``ball_radius`` and the heights of the beacon's white base top, band boundary and top (m).
    """

    ball_min_area: float
    ball_min_depression: float
    ball_max_distance: float
    beacon_min_area: float
    beacon_sin_base_depression: float
    beacon_max_gap: float
    beacon_max_overlap: float
    beacon_min_overlap: float
    beacon_max_distance: float
    goal_min_area: float
    goal_min_width: float
    goal_post_search: float
    goal_max_occluded: float
    goal_max_distance: float
    ball_radius: float
    beacon_base_top: float
    beacon_band_middle: float
    beacon_band_top: float


@dataclass(frozen=True, eq=False)
class ObjectTables:
    """What :func:`find_objects` needs of the configs and the field map.

    Attributes:
        limits: The thresholds and sizes.
        beacons: ``(B, 4)`` rows ``top colour, bottom colour, landmark id, radius`` (m), one per
            band order.
        goals: ``(2, 3)`` landmark ids ``goal, left post, right post`` of the yellow and the
            sky-blue goal; the left post is the one on the image's left seen from the field: its
            y has the sign of the goal's x.
    """

    limits: ObjectLimits
    beacons: np.ndarray
    goals: np.ndarray

    @classmethod
    def of(cls, ball: BallConfig, beacon: BeaconConfig, goal: GoalConfig, fs: FieldSpec) -> ObjectTables:
        """The tables of three configs and a field map."""
        z0 = fs.beacon_white_height
        zb = z0 + fs.beacon_band_height
        z2 = zb + fs.beacon_band_height
        limits = ObjectLimits(*(float(x) for x in (
            ball.min_area, ball.min_depression, ball.max_distance,
            beacon.min_area, math.sin(beacon.min_base_depression), beacon.max_gap, beacon.max_overlap,
            beacon.min_overlap, beacon.max_distance,
            goal.min_area, goal.min_width, goal.post_search, goal.max_occluded, goal.max_distance,
            fs.ball_radius, z0, zb, z2)))
        by_bands = {(int(lm.top_colour), int(lm.bottom_colour)): lm for lm in fs.landmarks
                    if lm.kind == LandmarkKind.BEACON}
        beacons = np.array([(top, bottom, lm.id, lm.radius) for (top, bottom), lm in by_bands.items()],
                           dtype=np.float64).reshape(-1, 4)
        goals = np.empty((2, 3), dtype=np.int64)
        for k, colour in enumerate(_GOAL_COLOURS):
            goal_lm = next(lm for lm in fs.landmarks if lm.kind == LandmarkKind.GOAL and lm.top_colour == colour)
            posts = [lm for lm in fs.landmarks if lm.kind == LandmarkKind.POST and lm.top_colour == colour]
            left_sign = math.copysign(1.0, goal_lm.x)
            left_post = next(lm for lm in posts if math.copysign(1.0, lm.y) == left_sign)
            right_post = next(lm for lm in posts if lm is not left_post)
            goals[k] = (goal_lm.id, left_post.id, right_post.id)
        return cls(limits, beacons, goals)


#: The goal colours in the order of :attr:`ObjectTables.goals` (and of the goals' detection).
_GOAL_COLOURS = (YELLOW, SKYBLUE)
# Class codes as plain ints for the compiled detectors (they index region tables).
_ORANGE, _PINK, _YELLOW, _SKYBLUE = int(ORANGE), int(PINK), int(YELLOW), int(SKYBLUE)
_GOAL_CODES = tuple(int(c) for c in _GOAL_COLOURS)


@njit(cache=True, inline="always")
def _put(out, n, landmark, x, y):  # pragma: no cover - compiled
    """Write row ``n`` of a landmark table: ``landmark id, x, y``; return the next row."""
    out[n, 0] = landmark
    out[n, 1] = x
    out[n, 2] = y
    return n + 1


@njit(cache=True, inline="always")
def _ball(valid, axes, scale, cam, reg, lim):  # pragma: no cover - compiled
    """Robot-frame ground position ``(seen, x, y)`` of the ball's centre.

    The largest orange region is the ball. Its centre ray meets the plane at ball-radius height
    (the ground projection); when that ray is nearly horizontal, the region's radius gives the
    distance instead: ``D = r / sin(alpha)`` with ``alpha`` the angular radius. The projection
    is also used when the region's left, top or bottom edge touches the image border (the ball
    is cut, so its size is not its radius).
    """
    rot, pos, fx, fy, cx, cy = cam
    _, area, xmin, xmax, ymin, ymax, rcx, rcy, bounds = reg
    k, end = span_kernel(bounds, area, _ORANGE, lim.ball_min_area)
    if k == end:
        return False, 0.0, 0.0
    x0, x1, y0, y1 = xmin[k], xmax[k], ymin[k], ymax[k]
    row, col = rcy[k], rcx[k]
    dx, dy, dz, _ = _ray(axes, rot, fx, fy, cx, cy, row, col)
    if dz >= 0.0:
        return False, 0.0, 0.0  # a ball on the ground is always below the lens
    depression = -math.asin(min(max(dz, -1.0), 1.0))
    if (depression >= lim.ball_min_depression or _touches_border(valid, y0, y1, x0, x0, AROUND)
            or _touches_border(valid, y0, y0, x0, x1, AROUND) or _touches_border(valid, y1, y1, x0, x1, AROUND)):
        x, y, dist = _ground(axes, rot, pos, fx, fy, cx, cy, row, col, lim.ball_radius)
        if dist < 0.0:
            return False, 0.0, 0.0
    else:
        extent = max(x1 - x0 + 1, y1 - y0 + 1)
        radius_px = 0.5 * extent * scale
        alpha = math.atan(radius_px / fx)
        d = lim.ball_radius / max(math.sin(alpha), 1e-9)
        px, py = pos[0], pos[1]
        x, y = px + dx * d, py + dy * d
        dist = math.hypot(x - px, y - py)
    if dist > lim.ball_max_distance:
        return False, 0.0, 0.0
    return True, x, y


@njit(cache=True, inline="always")
def _beacon_pairs(reg, lim):  # pragma: no cover - compiled
    """``(P, 2)`` (upper, lower) region pairs that form a pink-and-goal-colour beacon: each pink
    region (largest first) takes the first yellow or sky-blue region not taken yet that overlaps
    it enough horizontally and lies just above or below it."""
    _, area, xmin, xmax, ymin, ymax, _, rcy, bounds = reg
    p0, p1 = span_kernel(bounds, area, _PINK, lim.beacon_min_area)
    y0, y1 = span_kernel(bounds, area, _YELLOW, 1.0)
    s0, s1 = span_kernel(bounds, area, _SKYBLUE, 1.0)
    n_yellow = y1 - y0
    pairs = np.empty((p1 - p0, 2), dtype=np.int64)
    taken = np.zeros(area.shape[0], dtype=np.bool_)
    n = 0
    for p in range(p0, p1):
        for j in range(n_yellow + s1 - s0):
            o = y0 + j if j < n_yellow else s0 + j - n_yellow
            if taken[o]:
                continue
            lo = max(xmin[p], xmin[o])
            hi = min(xmax[p], xmax[o])
            narrow = min(xmax[p] - xmin[p], xmax[o] - xmin[o]) + 1
            if hi - lo + 1 < lim.beacon_min_overlap * narrow:
                continue
            # The band boundary is an ellipse arc in the image, so the bands' rows may overlap.
            tall = min(ymax[p] - ymin[p], ymax[o] - ymin[o]) + 1
            slack = -max(1.0, lim.beacon_max_overlap * tall)
            below = ymin[o] - ymax[p] - 1
            above = ymin[p] - ymax[o] - 1
            if rcy[o] > rcy[p] and slack <= below <= lim.beacon_max_gap:
                pairs[n, 0] = p
                pairs[n, 1] = o
            elif rcy[p] > rcy[o] and slack <= above <= lim.beacon_max_gap:
                pairs[n, 0] = o
                pairs[n, 1] = p
            else:
                continue
            n += 1
            taken[o] = True
            break
    return pairs[:n]


@njit(cache=True)
def _white_run_end(classes, valid, r, c):  # pragma: no cover - compiled
    """Row of the green sample that ends the white run starting at ``(r, c)``, or -1 when
    there is no white there or the run does not end on green inside the image."""
    h = classes.shape[0]
    start = r
    while r < h and valid[r, c] and classes[r, c] == WHITE:
        r += 1
    if r == start or r >= h or not valid[r, c] or classes[r, c] != GREEN:
        return -1
    return r


@njit(cache=True)
def _beacon_base_distance(classes, valid, axes, cam, row, col, lim):  # pragma: no cover - compiled
    """Horizontal distance from the lens to a beacon's foot, or -1.

    Below the lower band (its last row ``row``) stands the white base; where it meets the green
    carpet is a ground point, and its projection is more precise than the band heights when the
    bands are only a few samples tall (far beacons, the reduced image). Used when the white run
    ends on green well below the horizon.
    """
    rot, pos, fx, fy, cx, cy = cam
    c = int(np.rint(col))  # half to even, as Python's round
    if not (0 <= c < classes.shape[1]):
        return -1.0
    r = _white_run_end(classes, valid, row + 1, c)
    if r < 0:
        return -1.0  # no base seen, or it runs out of the image or behind something
    if -_ray(axes, rot, fx, fy, cx, cy, r - 0.5, col)[2] < lim.beacon_sin_base_depression:
        return -1.0
    dist = _ground(axes, rot, pos, fx, fy, cx, cy, r - 0.5, col, 0.0)[2]
    return -1.0 if dist < 0.0 else dist


@njit(cache=True, inline="always")
def _beacons(classes, valid, axes, cam, reg, lim, table):  # pragma: no cover - compiled
    """Beacons seen: ``(M, 3)`` rows ``landmark id, x, y`` (robot-frame centres) and the mask of
    the regions they used.

    Identity comes from the band order (``table``: :attr:`ObjectTables.beacons`). The distance
    comes from the foot of the white base projected onto the ground when it is seen well below
    the horizon, else from the known heights of the band edges: with elevations ``e_a, e_b`` of
    two edges at heights ``z_a, z_b``, the horizontal distance is
    ``(z_a - z_b) / (tan e_a - tan e_b)``. Edges on the image border are not used.
    """
    rot, pos, fx, fy, cx, cy = cam
    colour, _, xmin, xmax, ymin, ymax, rcx, _, _ = reg
    used = np.zeros(colour.shape[0], dtype=np.bool_)
    pairs = _beacon_pairs(reg, lim)
    found = np.empty((pairs.shape[0], 3))
    n = 0
    px, py = pos[0], pos[1]
    for k in range(pairs.shape[0]):
        top, bot = pairs[k, 0], pairs[k, 1]
        lm = -1
        for j in range(table.shape[0]):
            if table[j, 0] == colour[top] and table[j, 1] == colour[bot]:
                lm = j
        if lm < 0:
            continue
        used[top] = True
        used[bot] = True
        tx0, tx1, ty0, ty1 = xmin[top], xmax[top], ymin[top], ymax[top]
        bx0, bx1, by0, by1 = xmin[bot], xmax[bot], ymin[bot], ymax[bot]
        col = 0.5 * (rcx[top] + rcx[bot])
        mid_row = 0.5 * (ty1 + 0.5 + by0 - 0.5)
        # The first and last usable edge (row, height): the top, the band boundary, the bottom.
        n_edges = 1
        ra, za = mid_row, lim.beacon_band_middle
        rb, zb = mid_row, lim.beacon_band_middle
        if not _touches_border(valid, ty0, ty0, tx0, tx1, ABOVE):
            ra, za = ty0 - 0.5, lim.beacon_band_top
            n_edges += 1
        if not _touches_border(valid, by1, by1, bx0, bx1, BELOW):
            rb, zb = by1 + 0.5, lim.beacon_base_top
            n_edges += 1
        d = _beacon_base_distance(classes, valid, axes, cam, by1, col, lim)
        if d < 0.0:
            if n_edges < 2:
                continue
            _, _, az, ah = _ray(axes, rot, fx, fy, cx, cy, ra, col)
            _, _, bz, bh = _ray(axes, rot, fx, fy, cx, cy, rb, col)
            dt = az / ah - bz / bh  # difference of the tangents of elevation
            if dt <= 1e-6:
                continue
            # Heights are relative to the lens; only their difference matters.
            d = (za - zb) / dt
        d += table[lm, 3]  # both measure the near surface; the centre is behind it
        if not (0.0 < d <= lim.beacon_max_distance):
            continue
        dx, dy, _, h = _ray(axes, rot, fx, fy, cx, cy, mid_row, col)
        h = max(h, 1e-12)
        n = _put(found, n, table[lm, 2], px + dx / h * d, py + dy / h * d)
    return found[:n], used


@njit(cache=True)
def _post_foot(classes, valid, colour, edge, step, reach, x0, x1, y0, y1, occluders,
               max_occluded):  # pragma: no cover - compiled
    """The foot ``(row, col)`` of the post at column ``edge`` of a goal region (``step`` -1 for
    its left side, +1 for its right side), or ``(-1, -1)`` when there is none.

    The side must lie inside the image, and the outer neighbours of the side must not be mostly
    robot or ball colours (then it is an occluder's edge). The goal's sides and back reach out
    past the posts higher up in the image when the goal is seen at an angle, so the foot is the
    lowest goal-coloured sample within ``reach`` columns of the side, not the side's own lowest
    sample; ties go to the column nearest the side.
    """
    if _touches_border(valid, y0, y1, edge, edge, LEFT if step < 0 else RIGHT):
        return -1, -1
    if step < 0:
        lo, hi = edge, min(edge + reach, x1)
    else:
        lo, hi = max(edge - reach, x0), edge
    best = -1
    col = -1
    for c in range(lo, hi + 1):
        r = y1
        while r >= y0 and classes[r, c] != colour:
            r -= 1
        if r >= y0 and (r > best or (r == best and step > 0)):
            best = r
            col = c
    if best < 0:
        return -1, -1
    if _share(classes, y0, y1, edge + step, edge + step, occluders) > max_occluded:
        return -1, -1
    return best, col


@njit(cache=True)
def _goal_feet(classes, valid, colour, x0, x1, y0, y1, reach, occluders, max_occluded):  # pragma: no cover - compiled
    """The sample tests of a goal region with bounding box ``x0..x1, y0..y1``.

    Returns ``(seen, left_row, left_col, right_row, right_col)``: ``seen`` is False when the
    region's bottom touches the image border (its foot is out of view) or mostly stands on white
    (a beacon's band over its base); the posts' feet are ``-1`` where :func:`_post_foot` finds none.
    """
    if _touches_border(valid, y1, y1, x0, x1, BELOW) or _share(classes, y1 + 1, y1 + 1, x0, x1, _IS_WHITE) > 0.5:
        return False, -1, -1, -1, -1
    lr, lc = _post_foot(classes, valid, colour, x0, -1, reach, x0, x1, y0, y1, occluders, max_occluded)
    rr, rc = _post_foot(classes, valid, colour, x1, 1, reach, x0, x1, y0, y1, occluders, max_occluded)
    return True, lr, lc, rr, rc


@njit(cache=True, inline="always")
def _goals(classes, valid, axes, cam, reg, lim, table, exclude):  # pragma: no cover - compiled
    """Goals and posts seen: ``(M, 3)`` rows ``landmark id, x, y`` (robot-frame points).

    The largest region of each goal colour (not part of a beacon: ``exclude``) is the goal. A post
    is reported where the region's side is inside the image: its lowest goal-coloured sample there
    is the post's foot. Seen from the field, the +y post of the yellow goal (at -x) is on the
    image's right and that of the sky-blue goal (at +x) on its left (``table``:
    :attr:`ObjectTables.goals`). A side next to a robot or the ball is an occluder's edge and gives
    no post. The goal centre is the middle of the two posts, reported only when both are seen.
    """
    rot, pos, fx, fy, cx, cy = cam
    _, area, xmin, xmax, ymin, ymax, _, _, bounds = reg
    out = np.empty((3 * len(_GOAL_CODES), 3))
    n = 0
    for g in range(len(_GOAL_CODES)):
        colour = _GOAL_CODES[g]
        k, hi = span_kernel(bounds, area, colour, lim.goal_min_area)
        while k < hi and (exclude[k] or xmax[k] - xmin[k] + 1 < lim.goal_min_width):
            k += 1
        if k == hi:
            continue
        x0, x1, y0, y1 = xmin[k], xmax[k], ymin[k], ymax[k]
        reach = max(1, int(np.rint(lim.goal_post_search * (x1 - x0 + 1))))  # half to even, as round
        seen, lr, lc, rr, rc = _goal_feet(classes, valid, colour, x0, x1, y0, y1, reach, _IS_OCCLUDER,
                                          lim.goal_max_occluded)
        if not seen:
            continue  # no distance: the foot is out of view, or it is a beacon band on its base
        posts = n
        feet = ((lr, lc), (rr, rc))  # the left and right posts' (row, col)
        for side in range(2):
            row, col = feet[side]
            if row >= 0:
                x, y, dist = _ground(axes, rot, pos, fx, fy, cx, cy, row + 0.5, float(col), 0.0)
                if 0.0 <= dist <= lim.goal_max_distance:
                    n = _put(out, n, table[g, 1 + side], x, y)
        if n == posts + 2:  # the centre is only known when both posts are
            gx, gy = 0.5 * (out[posts, 1] + out[posts + 1, 1]), 0.5 * (out[posts, 2] + out[posts + 1, 2])
            if math.hypot(gx - pos[0], gy - pos[1]) <= lim.goal_max_distance:
                n = _put(out, n, table[g, 0], gx, gy)
    return out[:n]


# Inlined into its callers (the detector's frame kernel): its regions' arrays and its results are then
# not reference-counted with atomic calls at the call (measured faster).
@njit(cache=True, inline="always")
def find_objects(classes, valid, axes, scale, cam, lim, beacon_table, goal_table,
                 runs):  # pragma: no cover - compiled
    """The ball, beacons and goals of one source image (``classes``, its ``valid`` mask, its
    :attr:`Source.axes` and pixels per sample ``scale``), seen by the camera ``cam``
    (``rotation, position, fx, fy, cx, cy``), from its CMVision regions; ``lim``,
    ``beacon_table`` and ``goal_table`` are an :class:`ObjectTables`' fields; ``runs`` is the
    regions' scratch space (:func:`~cmdash_team.vision.cmvision.region_arrays`).

    Returns ``(ball seen, ball x, ball y, landmarks)``: the ball's robot-frame centre, and
    ``(M, 3)`` rows ``landmark id, x, y`` of the beacons, then the goals and posts.
    """
    reg = region_arrays(classes, OBJECT_WANTED, runs)
    seen, bx, by = _ball(valid, axes, scale, cam, reg, lim)
    beacons, used = _beacons(classes, valid, axes, cam, reg, lim, beacon_table)
    goals = _goals(classes, valid, axes, cam, reg, lim, goal_table, used)
    marks = np.empty((beacons.shape[0] + goals.shape[0], 3))
    marks[:beacons.shape[0]] = beacons
    marks[beacons.shape[0]:] = goals
    return seen, bx, by, marks


@njit(cache=True)
def _line_points(classes, valid, axes, stride, scan_axes, horizon, boxes, rot, pos, fx, fy, cx, cy,
                 max_distance, max_points, out, white, green):  # pragma: no cover - compiled
    """The scan of :func:`detect_line_points`: edge test, keep test, ground projection, range
    limit and even subsampling (as ``np.linspace(0, n - 1, max_points).round()`` picks).
    ``out`` is scratch space for the points found, at least ``classes.size`` rows of two;
    ``white`` and ``green`` are the :mod:`~cmdash_team.vision.bits` row masks of the samples that
    are white and valid, and of the green samples (:func:`_line_masks`), from which the edge test
    takes each row's white samples next to green ones a word at a time (in column order)."""
    h, w = classes.shape
    if out.shape[0] < h * w or out.shape[1] != 2:
        raise ValueError("point buffer smaller than the image")
    words = white.shape[1]
    sure_in, sure_out = _range_bounds(max_distance)
    n = 0
    for r in range(h):
        # The scan-grid row is affine along a source row, so its largest value is at one end; a
        # row wholly above the horizon (with a margin for rounding) has no line points.
        first = axes_from_pixel(scan_axes, 0.0, float(r))[0]
        last = axes_from_pixel(scan_axes, w - 1.0, float(r))[0]
        if max(first, last) < horizon - 1e-6:
            continue
        for j in range(words):
            near = left_set(green, r, j) | right_set(green, r, j)
            if r > 0:
                near |= green[r - 1, j]
            if r + 1 < h:
                near |= green[r + 1, j]
            edge = white[r, j] & near
            while edge:
                c = WORD_BITS * j + lowest_bit(edge)
                edge &= edge - np.uint64(1)
                if stride > 1 and r % stride != 0 and c % stride != 0:
                    continue
                gr, gc = axes_from_pixel(scan_axes, float(c), float(r))
                if not gr >= horizon:
                    continue
                inside = False
                for b in range(boxes.shape[0]):
                    if gc >= boxes[b, 0] - 0.5 and gc <= boxes[b, 1] + 0.5 and gr <= boxes[b, 2]:
                        inside = True
                        break
                if inside:
                    continue
                u, v = axes_to_pixel(axes, float(r), float(c))
                x, y, hit = ground_kernel(rot, pos, fx, fy, cx, cy, u, v, 0.0)
                if hit and _within(x - pos[0], y - pos[1], max_distance, sure_in, sure_out):
                    out[n, 0] = x
                    out[n, 1] = y
                    n += 1
    if n <= max_points:
        return out[:n].copy()
    m = max(max_points, 0)
    picked = np.empty((m, 2))
    step = (n - 1) / (m - 1) if m > 1 else 0.0
    for i in range(m):
        k = n - 1 if (i == m - 1 and m > 1) else int(np.rint(i * step + 0.0))
        picked[i, 0] = out[k, 0]
        picked[i, 1] = out[k, 1]
    return picked


#: Relative margin of :func:`_within`'s squared-length test around the squared limit: far wider
#: than the rounding of ``a * a + b * b`` (a few units in the last place, 1e-16) and of hypot
#: (under one), so a length outside it is on the side its square says.
_RANGE_MARGIN = 1e-9
#: Limits outside these (m) take no squared-length test (their squares could under- or overflow).
_RANGE_LIMITS = (1e-100, 1e100)


@njit(cache=True)
def _range_bounds(limit):  # pragma: no cover - compiled
    """``(near, far)`` squared lengths for :func:`_within`: a squared length at most ``near`` is in
    range, one at least ``far`` is not; ``(-1, nan)`` (neither test holds, so hypot decides) for a
    limit that is not between :data:`_RANGE_LIMITS`."""
    if not (_RANGE_LIMITS[0] <= limit <= _RANGE_LIMITS[1]):
        return -1.0, math.nan
    square = limit * limit
    return square * (1.0 - _RANGE_MARGIN), square * (1.0 + _RANGE_MARGIN)


@njit(cache=True, inline="always")
def _within(a, b, limit, near, far):  # pragma: no cover - compiled
    """``math.hypot(a, b) <= limit``, with ``(near, far)`` of :func:`_range_bounds`: the squared
    length decides unless it lies between them, so hypot (a libm call) is taken only for the
    lengths within a hair of the limit."""
    square = a * a + b * b
    if square <= near:
        return True
    if square >= far:
        return False
    return math.hypot(a, b) <= limit


@njit(cache=True)
def _line_masks(classes, valid):  # pragma: no cover - compiled
    """``(white, green)`` row masks of a source for :func:`_line_points`: its samples that are
    white and valid, and its green samples."""
    h, w = classes.shape
    words = (w + WORD_BITS - 1) // WORD_BITS
    white = np.empty((h, words), dtype=np.uint64)
    green = np.empty((h, words), dtype=np.uint64)
    class_masks(classes, np.empty((h, w), dtype=np.uint8), white, green)
    for r in range(h):
        for c in range(w):
            if not valid[r, c]:
                white[r, c // WORD_BITS] &= ~(np.uint64(1) << np.uint64(c % WORD_BITS))
    return white, green


_NO_BOXES = np.zeros((0, 3))


def detect_line_points(src: Source, view: CameraView, cfg: LineConfig, horizon: float = -math.inf,
                       boxes: np.ndarray | None = None, scan_axes: np.ndarray | None = None) -> np.ndarray:
    """Robot-frame ground points on white field lines: white samples next to green ones.

    Args:
        src: The source image. view: Camera pose. cfg: Limits.
        horizon: Samples above this scan-grid row are not line points (the detector passes the
            field horizon).
        boxes: ``(B, 3)`` robot boxes ``col0, col1, row1`` in scan-grid coordinates; samples
            with ``col0 - 0.5 <= col <= col1 + 0.5`` and ``row <= row1`` are not line points.
        scan_axes: The :attr:`ScanGrid.axes <cmdash_team.vision.grid.ScanGrid.axes>` of the scan grid ``horizon`` and ``boxes`` refer to
            when the source is the full image; ``None`` when they are in the source's own
            coordinates (the source is the scan grid).

    Returns:
        ``(P, 2)`` points.
    """
    boxes = _NO_BOXES if boxes is None else np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 3)
    return _line_points(src.classes, src.valid, src.axes, int(cfg.stride),
                        IMAGE_AXES if scan_axes is None else scan_axes, float(horizon), boxes,
                        view.rotation, view.position, *view.intrinsics, float(cfg.max_distance), int(cfg.max_points),
                        np.empty((src.classes.size, 2)), *_line_masks(src.classes, src.valid))
