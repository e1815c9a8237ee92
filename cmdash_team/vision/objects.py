"""Ball, goal, beacon and field-line detection from colour regions.

The detectors read CMVision regions (:mod:`cmdash_team.vision.cmvision`) of a *source*: either
the full segmented image or the reduced scan-grid image. A :class:`Source` carries the axes that
map its (row, column) coordinates to camera pixels, so distances always come from the camera
model. Results are robot-frame ground points (m); the caller turns them into distance and
bearing from the body centre.

Each frame runs this for every robot, so the sample-level work (border tests, the post-foot
search, the field-line scan and its ground projection) is compiled with numba, and the
per-object arithmetic works on plain floats with compiled one-sample camera helpers
(:meth:`Source.ray`, :meth:`Source.ground`, built on the camera's ``ray_kernel`` and
``ground_kernel``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
from cmdash_team.vision.cmvision import Regions
from cmdash_team.vision.grid import ScanGrid, axes_from_pixel, axes_to_pixel

#: Sides for :meth:`Source.touches_border` (bit flags): the neighbour one row up, one row down,
#: one column left, one column right, and all four.
ABOVE, BELOW, LEFT, RIGHT = 1, 2, 4, 8
AROUND = ABOVE | BELOW | LEFT | RIGHT
_SIDE_STEPS = ((-1, 0), (1, 0), (0, -1), (0, 1))  # (drow, dcol) of the flags' bits, in order

#: Axes of the full image: a grid of step 1 along the image axes, centred on pixel (0, 0).
IMAGE_AXES = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0])
IMAGE_AXES.flags.writeable = False


@njit(cache=True)
def _hypot(x, y):  # pragma: no cover - compiled
    # libm's hypot, as numpy's; Python's math.hypot rounds differently in the last bit.
    return math.hypot(x, y)


@njit(cache=True)
def _ray(axes, rot, fx, fy, cx, cy, row, col):  # pragma: no cover - compiled
    """:meth:`Source.ray` compiled."""
    u, v = axes_to_pixel(axes, row, col)
    dx, dy, dz = ray_kernel(rot, fx, fy, cx, cy, u, v)
    return dx, dy, dz, math.hypot(dx, dy)


@njit(cache=True)
def _ground(axes, rot, pos, fx, fy, cx, cy, row, col, z):  # pragma: no cover - compiled
    """:meth:`Source.ground` compiled."""
    u, v = axes_to_pixel(axes, row, col)
    x, y, hit = ground_kernel(rot, pos, fx, fy, cx, cy, u, v, z)
    return x, y, math.hypot(x - pos[0], y - pos[1]) if hit else -1.0


@njit(cache=True)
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


@njit(cache=True)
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

_TABLES: dict[int, tuple] = {}


def _landmarks(fs: FieldSpec) -> tuple[dict, dict]:
    """A field map's beacons by ``(top, bottom)`` colour and, per goal colour, its
    ``(goal, left post, right post)``, where the left post is the one on the image's left seen
    from the field: its y has the sign of the goal's x. Cached per map (the map stays referenced,
    so its id is not reused)."""
    entry = _TABLES.get(id(fs))
    if entry is None or entry[0] is not fs:
        beacons = {(int(lm.top_colour), int(lm.bottom_colour)): lm for lm in fs.landmarks
                   if lm.kind == LandmarkKind.BEACON}
        goals = {}
        for colour in (YELLOW, SKYBLUE):
            goal = next(lm for lm in fs.landmarks if lm.kind == LandmarkKind.GOAL and lm.top_colour == colour)
            posts = [lm for lm in fs.landmarks if lm.kind == LandmarkKind.POST and lm.top_colour == colour]
            left_sign = math.copysign(1.0, goal.x)
            left_post = next(lm for lm in posts if math.copysign(1.0, lm.y) == left_sign)
            right_post = next(lm for lm in posts if lm is not left_post)
            goals[colour] = (goal, left_post, right_post)
        entry = (fs, beacons, goals)
        _TABLES[id(fs)] = entry
    return entry[1], entry[2]


def _box(regions: Regions, k: int) -> tuple[int, int, int, int]:
    """``(xmin, xmax, ymin, ymax)`` of region ``k`` as plain ints."""
    return int(regions.xmin[k]), int(regions.xmax[k]), int(regions.ymin[k]), int(regions.ymax[k])


def detect_ball(src: Source, regions: Regions, view: CameraView, fs: FieldSpec,
                cfg: BallConfig) -> np.ndarray | None:
    """Robot-frame ground position of the ball's centre, or ``None``.

    The largest orange region is the ball. Its centre ray meets the plane at ball-radius height
    (the ground projection); when that ray is nearly horizontal, the region's radius gives the
    distance instead: ``D = r / sin(alpha)`` with ``alpha`` the angular radius. The projection
    is also used when the region's left, top or bottom edge touches the image border (the ball
    is cut, so its size is not its radius).
    """
    k, end = regions.span(ORANGE, cfg.min_area)
    if k == end:
        return None
    x0, x1, y0, y1 = _box(regions, k)
    row, col = float(regions.cy[k]), float(regions.cx[k])
    dx, dy, dz, _ = src.ray(view, row, col)
    if dz >= 0.0:
        return None  # a ball on the ground is always below the lens
    depression = -math.asin(min(max(dz, -1.0), 1.0))
    if (depression >= cfg.min_depression or src.touches_border(y0, y1, x0, x0)
            or src.touches_border(y0, y0, x0, x1) or src.touches_border(y1, y1, x0, x1)):
        x, y, dist = src.ground(view, row, col, fs.ball_radius)
        if dist < 0.0:
            return None
    else:
        extent = max(x1 - x0 + 1, y1 - y0 + 1)
        radius_px = 0.5 * extent * src.scale
        alpha = math.atan(radius_px / view.intrinsics[0])
        d = fs.ball_radius / max(math.sin(alpha), 1e-9)
        px, py = float(view.position[0]), float(view.position[1])
        x, y = px + dx * d, py + dy * d
        dist = _hypot(x - px, y - py)
    if dist > cfg.max_distance:
        return None
    return np.array([x, y])


def _beacon_pairs(regions: Regions, cfg: BeaconConfig) -> list[tuple[int, int]]:
    """(upper, lower) region pairs that form a pink-and-goal-colour beacon."""
    p0, p1 = regions.span(PINK, cfg.min_area)
    if p0 == p1:
        return []
    y0, y1 = regions.span(YELLOW, 1.0)
    s0, s1 = regions.span(SKYBLUE, 1.0)
    others = [*range(y0, y1), *range(s0, s1)]
    if not others:
        return []
    xmin, xmax, ymin, ymax, cy = (a.tolist() for a in (regions.xmin, regions.xmax, regions.ymin, regions.ymax,
                                                       regions.cy))
    pairs = []
    used = set()
    for p in range(p0, p1):
        for o in others:
            if o in used:
                continue
            lo = max(xmin[p], xmin[o])
            hi = min(xmax[p], xmax[o])
            narrow = min(xmax[p] - xmin[p], xmax[o] - xmin[o]) + 1
            if hi - lo + 1 < cfg.min_overlap * narrow:
                continue
            # The band boundary is an ellipse arc in the image, so the bands' rows may overlap.
            tall = min(ymax[p] - ymin[p], ymax[o] - ymin[o]) + 1
            slack = -max(1.0, cfg.max_overlap * tall)
            if cy[o] > cy[p] and slack <= ymin[o] - ymax[p] - 1 <= cfg.max_gap:
                pairs.append((p, o))
            elif cy[p] > cy[o] and slack <= ymin[p] - ymax[o] - 1 <= cfg.max_gap:
                pairs.append((o, p))
            else:
                continue
            used.add(o)
            break
    return pairs


def detect_beacons(src: Source, regions: Regions, view: CameraView, fs: FieldSpec,
                   cfg: BeaconConfig) -> tuple[list[tuple[int, np.ndarray]], set[int]]:
    """Beacons seen: ``[(landmark_id, robot-frame centre)]`` and the regions they used.

    Identity comes from the band order (``Landmark.top_colour`` over ``bottom_colour``). The
    distance comes from the foot of the white base projected onto the ground when it is seen
    well below the horizon, else from the known heights of the band edges: with elevations
    ``e_a, e_b`` of two edges at heights ``z_a, z_b``, the horizontal distance is
    ``(z_a - z_b) / (tan e_a - tan e_b)``. Edges on the image border are not used.
    """
    found: list[tuple[int, np.ndarray]] = []
    used: set[int] = set()
    pairs = _beacon_pairs(regions, cfg)
    if not pairs:
        return found, used
    table, _ = _landmarks(fs)
    z0 = fs.beacon_white_height
    zb = z0 + fs.beacon_band_height
    z2 = zb + fs.beacon_band_height
    px, py = float(view.position[0]), float(view.position[1])
    for top, bot in pairs:
        lm = table.get((int(regions.colour[top]), int(regions.colour[bot])))
        if lm is None:
            continue
        used.update((top, bot))
        tx0, tx1, ty0, ty1 = _box(regions, top)
        bx0, bx1, by0, by1 = _box(regions, bot)
        col = 0.5 * (float(regions.cx[top]) + float(regions.cx[bot]))
        mid_row = 0.5 * (ty1 + 0.5 + by0 - 0.5)
        edges = []
        if not src.touches_border(ty0, ty0, tx0, tx1, ABOVE):
            edges.append((ty0 - 0.5, z2))
        edges.append((mid_row, zb))
        if not src.touches_border(by1, by1, bx0, bx1, BELOW):
            edges.append((by1 + 0.5, z0))
        d = _beacon_base_distance(src, view, by1, col, cfg)
        if d is None:
            if len(edges) < 2:
                continue
            (ra, za), (rb, zb_) = edges[0], edges[-1]
            _, _, az, ah = src.ray(view, ra, col)
            _, _, bz, bh = src.ray(view, rb, col)
            dt = az / ah - bz / bh  # difference of the tangents of elevation
            if dt <= 1e-6:
                continue
            # Heights are relative to the lens; only their difference matters.
            d = (za - zb_) / dt
        d += lm.radius  # both measure the near surface; the centre is behind it
        if not (0.0 < d <= cfg.max_distance):
            continue
        dx, dy, _, n = src.ray(view, mid_row, col)
        n = max(n, 1e-12)
        found.append((lm.id, np.array([px + dx / n * d, py + dy / n * d])))
    return found, used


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


def _beacon_base_distance(src: Source, view: CameraView, row: int, col: float, cfg: BeaconConfig) -> float | None:
    """Horizontal distance from the lens to a beacon's foot, or ``None``.

    Below the lower band (its last row ``row``) stands the white base; where it meets the green
    carpet is a ground point, and its projection is more precise than the band heights when the
    bands are only a few samples tall (far beacons, the reduced image). Used when the white run
    ends on green well below the horizon.
    """
    c = round(col)
    if not (0 <= c < src.classes.shape[1]):
        return None
    r = _white_run_end(src.classes, src.valid, row + 1, c)
    if r < 0:
        return None  # no base seen, or it runs out of the image or behind something
    if -src.ray(view, r - 0.5, col)[2] < math.sin(cfg.min_base_depression):
        return None
    dist = src.ground(view, r - 0.5, col)[2]
    return None if dist < 0.0 else dist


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


def detect_goals(src: Source, regions: Regions, view: CameraView, fs: FieldSpec, cfg: GoalConfig,
                 exclude: set[int]) -> list[tuple[int, np.ndarray]]:
    """Goals and posts seen: ``[(landmark_id, robot-frame point)]``.

    The largest region of each goal colour (not part of a beacon) is the goal. A post is
    reported where the region's side is inside the image: its lowest goal-coloured sample there
    is the post's foot. Seen from the field, the +y post of the yellow goal (at -x) is on the
    image's right and that of the sky-blue goal (at +x) on its left. A side next to a robot or
    the ball is an occluder's edge and gives no post. The goal centre is the middle of the two
    posts, reported only when both are seen.
    """
    out: list[tuple[int, np.ndarray]] = []
    for colour in (YELLOW, SKYBLUE):
        k, hi = regions.span(colour, cfg.min_area)
        while k < hi and (k in exclude or regions.xmax[k] - regions.xmin[k] + 1 < cfg.min_width):
            k += 1
        if k == hi:
            continue
        goal, left_post, right_post = _landmarks(fs)[1][colour]
        x0, x1, y0, y1 = _box(regions, k)
        reach = max(1, round(cfg.post_search * (x1 - x0 + 1)))
        seen, lr, lc, rr, rc = _goal_feet(src.classes, src.valid, colour, x0, x1, y0, y1, reach, _IS_OCCLUDER,
                                          float(cfg.max_occluded))
        if not seen:
            continue  # no distance: the foot is out of view, or it is a beacon band on its base
        feet = {}
        for lm, row, col in ((left_post, lr, lc), (right_post, rr, rc)):
            if row < 0:
                continue
            x, y, dist = src.ground(view, row + 0.5, col)
            if 0.0 <= dist <= cfg.max_distance:
                feet[lm.id] = (x, y)
        out.extend((i, np.array(p)) for i, p in feet.items())
        if len(feet) == 2:  # the centre is only known when both posts are
            (lx, ly), (rx, ry) = feet[left_post.id], feet[right_post.id]
            cx, cy = 0.5 * (lx + rx), 0.5 * (ly + ry)
            if _hypot(cx - float(view.position[0]), cy - float(view.position[1])) <= cfg.max_distance:
                out.append((goal.id, np.array([cx, cy])))
    return out


@njit(cache=True)
def _line_points(classes, valid, axes, stride, scan_axes, horizon, boxes, rot, pos, fx, fy, cx, cy,
                 max_distance, max_points):  # pragma: no cover - compiled
    """The scan of :func:`detect_line_points`: edge test, keep test, ground projection, range
    limit and even subsampling (as ``np.linspace(0, n - 1, max_points).round()`` picks)."""
    h, w = classes.shape
    out = np.empty((h * w, 2))
    n = 0
    for r in range(h):
        # The scan-grid row is affine along a source row, so its largest value is at one end; a
        # row wholly above the horizon (with a margin for rounding) has no line points.
        first = axes_from_pixel(scan_axes, 0.0, float(r))[0]
        last = axes_from_pixel(scan_axes, w - 1.0, float(r))[0]
        if max(first, last) < horizon - 1e-6:
            continue
        for c in range(w):
            if classes[r, c] != WHITE or not valid[r, c]:
                continue
            if stride > 1 and r % stride != 0 and c % stride != 0:
                continue
            if not ((r > 0 and classes[r - 1, c] == GREEN) or (r + 1 < h and classes[r + 1, c] == GREEN)
                    or (c > 0 and classes[r, c - 1] == GREEN) or (c + 1 < w and classes[r, c + 1] == GREEN)):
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
            if hit and math.hypot(x - pos[0], y - pos[1]) <= max_distance:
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
                        view.rotation, view.position, *view.intrinsics, float(cfg.max_distance), int(cfg.max_points))
