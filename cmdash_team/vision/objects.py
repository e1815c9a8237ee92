"""Ball, goal, beacon and field-line detection from colour regions.

The detectors read CMVision regions (:mod:`cmdash_team.vision.cmvision`) of a *source*: either
the full segmented image or the reduced scan-grid image. A :class:`Source` knows how its
(row, column) coordinates map to camera pixels, so distances always come from the camera model.
Results are robot-frame ground points (m); the caller turns them into distance and bearing from
the body centre.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cmdash_team.camera import CameraView
from cmdash_team.field import (
    BLUE,
    GREEN,
    ORANGE,
    PINK,
    RED,
    SKYBLUE,
    WHITE,
    YELLOW,
    Colour,
    FieldSpec,
    LandmarkKind,
)
from cmdash_team.vision.cmvision import Regions


@dataclass(frozen=True)
class Source:
    """An image the detectors read, with its mapping to camera pixels.

    Attributes:
        classes: ``(rows, cols)`` uint8 class map.
        valid: ``(rows, cols)`` mask of samples inside the camera image.
        to_pixels: Maps fractional ``(rows, cols)`` to continuous pixel coordinates ``(u, v)``.
        scale: Camera pixels per sample (1 for the full image, the grid step for the grid).
    """

    classes: np.ndarray
    valid: np.ndarray
    to_pixels: Callable[[np.ndarray | float, np.ndarray | float], tuple[np.ndarray, np.ndarray]]
    scale: float

    def touches_border(self, rows: np.ndarray, cols: np.ndarray,
                       directions: tuple[tuple[int, int], ...] = ((1, 0), (-1, 0), (0, 1), (0, -1))) -> bool:
        """Whether any sample's neighbour in one of ``directions`` (``(drow, dcol)``) lies outside
        the camera image: the region may continue there unseen."""
        h, w = self.valid.shape
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        for dr, dc in directions:
            r, c = rows + dr, cols + dc
            outside = (r < 0) | (r >= h) | (c < 0) | (c >= w)
            if outside.any():
                return True
            if not self.valid[r, c].all():
                return True
        return False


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


def _ground(view: CameraView, src: Source, rows, cols, z: float = 0.0):
    u, v = src.to_pixels(rows, cols)
    return view.pixel_to_ground(u, v, z)


def detect_ball(src: Source, regions: Regions, view: CameraView, fs: FieldSpec,
                cfg: BallConfig) -> np.ndarray | None:
    """Robot-frame ground position of the ball's centre, or ``None``.

    The largest orange region is the ball. Its centre ray meets the plane at ball-radius height
    (the ground projection); when that ray is nearly horizontal, the region's radius gives the
    distance instead: ``D = r / sin(alpha)`` with ``alpha`` the angular radius.
    """
    idx = regions.of(ORANGE, cfg.min_area)
    if len(idx) == 0:
        return None
    k = int(idx[0])
    u, v = src.to_pixels(regions.cy[k], regions.cx[k])
    ray = view.pixel_to_ray(u, v)
    if ray[2] >= 0.0:
        return None  # a ball on the ground is always below the lens
    depression = -math.asin(float(np.clip(ray[2], -1.0, 1.0)))
    rows = np.arange(regions.ymin[k], regions.ymax[k] + 1)
    cols = np.arange(regions.xmin[k], regions.xmax[k] + 1)
    cut = src.touches_border(np.concatenate([rows, np.full(len(cols), regions.ymin[k]),
                                             np.full(len(cols), regions.ymax[k])]),
                             np.concatenate([np.full(len(rows), regions.xmin[k]), cols, cols]))
    if depression >= cfg.min_depression or cut:
        pts, ok = view.pixel_to_ground(u, v, fs.ball_radius)
        if not bool(ok):
            return None
        p = pts
    else:
        extent = max(regions.xmax[k] - regions.xmin[k] + 1, regions.ymax[k] - regions.ymin[k] + 1)
        radius_px = 0.5 * extent * src.scale
        alpha = math.atan(radius_px / view.config.fx)
        d = fs.ball_radius / max(math.sin(alpha), 1e-9)
        p = view.position[:2] + ray[:2] * d
    if float(np.hypot(*(p - view.position[:2]))) > cfg.max_distance:
        return None
    return np.asarray(p, dtype=np.float64)


def _beacon_pairs(regions: Regions, cfg: BeaconConfig) -> list[tuple[int, int]]:
    """(upper, lower) region pairs that form a pink-and-goal-colour beacon."""
    pinks = regions.of(PINK, cfg.min_area)
    others = np.concatenate([regions.of(YELLOW, 1.0), regions.of(SKYBLUE, 1.0)])
    pairs = []
    used = set()
    for p in pinks:
        for o in others:
            if int(o) in used:
                continue
            lo = max(regions.xmin[p], regions.xmin[o])
            hi = min(regions.xmax[p], regions.xmax[o])
            narrow = min(regions.xmax[p] - regions.xmin[p], regions.xmax[o] - regions.xmin[o]) + 1
            if hi - lo + 1 < cfg.min_overlap * narrow:
                continue
            # The band boundary is an ellipse arc in the image, so the bands' rows may overlap.
            tall = min(regions.ymax[p] - regions.ymin[p], regions.ymax[o] - regions.ymin[o]) + 1
            slack = -max(1.0, cfg.max_overlap * tall)
            if regions.cy[o] > regions.cy[p] and slack <= regions.ymin[o] - regions.ymax[p] - 1 <= cfg.max_gap:
                pairs.append((int(p), int(o)))
            elif regions.cy[p] > regions.cy[o] and slack <= regions.ymin[p] - regions.ymax[o] - 1 <= cfg.max_gap:
                pairs.append((int(o), int(p)))
            else:
                continue
            used.add(int(o))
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
    table = {(lm.top_colour, lm.bottom_colour): lm for lm in fs.landmarks if lm.kind == LandmarkKind.BEACON}
    found: list[tuple[int, np.ndarray]] = []
    used: set[int] = set()
    z0 = fs.beacon_white_height
    zb = z0 + fs.beacon_band_height
    z2 = zb + fs.beacon_band_height
    for top, bot in _beacon_pairs(regions, cfg):
        lm = table.get((Colour(int(regions.colour[top])), Colour(int(regions.colour[bot]))))
        if lm is None:
            continue
        used.update((top, bot))
        col = 0.5 * (regions.cx[top] + regions.cx[bot])
        top_row = regions.ymin[top] - 0.5
        mid_row = 0.5 * (regions.ymax[top] + 0.5 + regions.ymin[bot] - 0.5)
        bot_row = regions.ymax[bot] + 0.5
        edges = []
        top_cut = src.touches_border(np.full(regions.xmax[top] - regions.xmin[top] + 1, regions.ymin[top]),
                                     np.arange(regions.xmin[top], regions.xmax[top] + 1), ((-1, 0),))
        bot_cut = src.touches_border(np.full(regions.xmax[bot] - regions.xmin[bot] + 1, regions.ymax[bot]),
                                     np.arange(regions.xmin[bot], regions.xmax[bot] + 1), ((1, 0),))
        if not top_cut:
            edges.append((top_row, z2))
        edges.append((mid_row, zb))
        if not bot_cut:
            edges.append((bot_row, z0))
        d = _beacon_base_distance(src, view, regions, bot, col, cfg)
        if d is None:
            if len(edges) < 2:
                continue
            (ra, za), (rb, zb_) = edges[0], edges[-1]
            u, v = src.to_pixels(np.array([ra, rb]), np.array([col, col]))
            rays = view.pixel_to_ray(u, v)
            tan_e = rays[:, 2] / np.hypot(rays[:, 0], rays[:, 1])
            dt = tan_e[0] - tan_e[1]
            if dt <= 1e-6:
                continue
            # Heights are relative to the lens; only their difference matters.
            d = (za - zb_) / dt
        d += lm.radius  # both measure the near surface; the centre is behind it
        if not (0.0 < d <= cfg.max_distance):
            continue
        uc, vc = src.to_pixels(mid_row, col)
        dirn = view.pixel_to_ray(uc, vc)[:2]
        dirn = dirn / max(float(np.hypot(*dirn)), 1e-12)
        found.append((lm.id, view.position[:2] + dirn * d))
    return found, used


def _beacon_base_distance(src: Source, view: CameraView, regions: Regions, lower: int, col: float,
                          cfg: BeaconConfig) -> float | None:
    """Horizontal distance from the lens to a beacon's foot, or ``None``.

    Below the lower band stands the white base; where it meets the green carpet is a ground
    point, and its projection is more precise than the band heights when the bands are only a
    few samples tall (far beacons, the reduced image). Used when the white run ends on green
    well below the horizon.
    """
    img = src.classes
    c = round(col)
    if not (0 <= c < img.shape[1]):
        return None
    r = int(regions.ymax[lower]) + 1
    h = img.shape[0]
    start = r
    while r < h and src.valid[r, c] and img[r, c] == WHITE:
        r += 1
    if r == start or r >= h or not src.valid[r, c] or img[r, c] != GREEN:
        return None  # no base seen, or it runs out of the image or behind something
    u, v = src.to_pixels(r - 0.5, col)
    ray = view.pixel_to_ray(u, v)
    if -float(ray[2]) < math.sin(cfg.min_base_depression):
        return None
    pts, ok = view.pixel_to_ground(u, v)
    if not bool(ok):
        return None
    return float(np.hypot(*(pts - view.position[:2])))


def _post_foot(src: Source, colour: int, c0: int, c1: int, r0: int, r1: int,
               from_left: bool) -> tuple[float, float] | None:
    """Lowest goal-coloured sample in columns ``c0..c1`` (rows ``r0..r1``): a post's foot.

    The goal's sides and back reach out past the posts higher up in the image when the goal is
    seen at an angle, so the foot is the lowest sample near the region's side, not the side's
    own lowest sample. Ties go to the column nearest the side.

    Returns:
        ``(row, col)`` or ``None``.
    """
    patch = src.classes[r0:r1 + 1, c0:c1 + 1] == colour
    if not patch.any():
        return None
    has = patch.any(axis=0)
    low = np.where(has, patch.shape[0] - 1 - np.argmax(patch[::-1], axis=0), -1)
    best = int(low.max())
    cols = np.flatnonzero(low == best)
    col = cols[0] if from_left else cols[-1]
    return float(r0 + best), float(c0 + col)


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
        cand = [int(k) for k in regions.of(colour, cfg.min_area)
                if int(k) not in exclude and regions.xmax[k] - regions.xmin[k] + 1 >= cfg.min_width]
        if not cand:
            continue
        k = cand[0]
        goal = next(lm for lm in fs.landmarks if lm.kind == LandmarkKind.GOAL and lm.top_colour == colour)
        posts = [lm for lm in fs.landmarks if lm.kind == LandmarkKind.POST and lm.top_colour == colour]
        left_sign = math.copysign(1.0, goal.x)  # sign of y of the post on the image's left
        left_post = next(lm for lm in posts if math.copysign(1.0, lm.y) == left_sign)
        right_post = next(lm for lm in posts if lm is not left_post)
        x0, x1, y0, y1 = regions.xmin[k], regions.xmax[k], regions.ymin[k], regions.ymax[k]
        rows = np.arange(y0, y1 + 1)
        bottom_cut = src.touches_border(np.full(x1 - x0 + 1, y1), np.arange(x0, x1 + 1), ((1, 0),))
        if bottom_cut:
            continue  # the goal's foot is out of view: no distance
        below = src.classes[y1 + 1, x0:x1 + 1]
        if np.mean(below == WHITE) > 0.5:
            continue  # a beacon's band over its white base (its pink band out of view)
        feet = {}
        reach = max(1, round(cfg.post_search * (x1 - x0 + 1)))
        for lm, edge, side in ((left_post, x0, (0, -1)), (right_post, x1, (0, 1))):
            if src.touches_border(rows, np.full(len(rows), edge), (side,)):
                continue
            lo, hi = (edge, min(edge + reach, x1)) if side[1] < 0 else (max(edge - reach, x0), edge)
            foot = _post_foot(src, int(colour), lo, hi, y0, y1, from_left=side[1] < 0)
            if foot is None:
                continue
            # A side next to a robot or the ball is an occluder's edge, not a post.
            beyond = src.classes[y0:y1 + 1, edge + side[1]]
            if np.isin(beyond, OCCLUDERS).mean() > cfg.max_occluded:
                continue
            pts, ok = _ground(view, src, foot[0] + 0.5, foot[1])
            if bool(ok) and float(np.hypot(*(pts - view.position[:2]))) <= cfg.max_distance:
                feet[lm.id] = pts
        out.extend(feet.items())
        if len(feet) == 2:  # the centre is only known when both posts are
            centre = 0.5 * (feet[left_post.id] + feet[right_post.id])
            if float(np.hypot(*(centre - view.position[:2]))) <= cfg.max_distance:
                out.append((goal.id, centre))
    return out


def detect_line_points(src: Source, view: CameraView, cfg: LineConfig,
                       keep: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Robot-frame ground points on white field lines: white samples next to green ones.

    Args:
        src: The source image. view: Camera pose. cfg: Limits.
        keep: Optional filter ``(rows, cols) -> mask`` of source samples that may be line points
            (the detector passes "below the field horizon and outside robot boxes").

    Returns:
        ``(P, 2)`` points.
    """
    img = src.classes
    green = img == GREEN
    white = img == WHITE
    edge = np.zeros_like(white)
    edge[1:, :] |= white[1:, :] & green[:-1, :]
    edge[:-1, :] |= white[:-1, :] & green[1:, :]
    edge[:, 1:] |= white[:, 1:] & green[:, :-1]
    edge[:, :-1] |= white[:, :-1] & green[:, 1:]
    edge &= src.valid
    if cfg.stride > 1:
        sub = np.zeros_like(edge)
        sub[::cfg.stride, :] = True
        sub[:, ::cfg.stride] = True
        edge &= sub
    rows, cols = np.nonzero(edge)
    if keep is not None and len(rows):
        sel = keep(rows.astype(np.float64), cols.astype(np.float64))
        rows, cols = rows[sel], cols[sel]
    if len(rows) == 0:
        return np.zeros((0, 2))
    pts, ok = _ground(view, src, rows.astype(np.float64), cols.astype(np.float64))
    near = ok & (np.hypot(pts[:, 0] - view.position[0], pts[:, 1] - view.position[1]) <= cfg.max_distance)
    pts = pts[near]
    if len(pts) > cfg.max_points:
        pts = pts[np.linspace(0, len(pts) - 1, cfg.max_points).round().astype(np.int64)]
    return np.ascontiguousarray(pts)
