"""Robot detection as in section 2.1 of the CMDash'07 report.

Works on the reduced image: the segmented image sampled every ``step`` pixels along grid lines
parallel to the image horizon (:mod:`cmdash_team.vision.grid`), so each reduced column is a
vertical line of the world. The steps, each with its named threshold in
:class:`RobotDetectorConfig`:

1. field horizon: the highest start of a run of green over the reduced image's columns;
2. field lines removed: short white runs with green at both ends (along a column or a row) become
   green, so lines and the centre circle are floor, not obstacles;
3. below the field horizon each column is scanned down until a run of four green/orange samples
   (orange is the ball, which lies on the floor); the samples passed over are the column's length;
4. short columns are dropped, and so are columns without robot colours (white, red, blue) in
   or just above them (black background); neighbouring columns of similar length are grouped;
   a group's length is the mean of its columns;
5. each group gives a bounding box (from the field horizon down by the mean length); boxes that
   are too small, hold too little robot white, or too much goal/beacon colour are dropped;
6. team: red samples in the box mean a red robot, otherwise blue (the dark blue uniform is mostly
   black, so blue is the default, as in the report);
7. distance: the ray through the box's bottom-centre is intersected with the ground plane.

Where the detector stops follows from the image: a far robot's bottom lies close to the field
horizon, so its columns become short and are dropped (``min_column_length``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cmdash_team.camera import CameraView
from cmdash_team.field import BLACK, BLUE, PINK, RED, SKYBLUE, WHITE, YELLOW, Colour
from cmdash_team.vision.grid import ScanGrid
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED


@dataclass(frozen=True)
class RobotDetectorConfig:
    """Thresholds of the robot detector; lengths in reduced-image samples unless noted.

    Attributes:
        horizon_green_run: Consecutive green samples that count as the start of the field when
            finding the field horizon (2 ignores lone misclassified pixels above the field).
        max_line_run: White runs at most this long with green at both ends are field lines.
        floor_run: A run of this many green/orange samples ends a column scan (the report's four).
        min_column_length: Columns shorter than this are dropped. This is where the detector's
            range ends: a robot's bottom nears the field horizon with distance (at 2 m it lies
            about 3.5 samples below it), so with 4 lone robots are found to about 1.8 m; 8
            reproduces the report's "about 1.2 m".
        min_column_body: Columns with fewer robot-coloured samples (white, red, blue) than this,
            from ``rows_above`` rows over the field horizon down to the column's end, are
            dropped: they are black background or the carpet's edge, not a robot.
        similar_abs: Neighbouring columns join a group when their lengths differ by at most
            ``max(similar_abs, similar_rel * length)``.
        similar_rel: Relative part of the similarity tolerance.
        max_gap: Up to this many dropped columns may lie inside a group (noise).
        min_box_columns: Boxes narrower than this are dropped.
        rows_above: The box's content (white, team colour) is also read this many rows above the
            field horizon, where a farther robot's body and uniform stand.
        min_white_fraction: Boxes whose samples are less white than this are not robots (black
            background, shadows alone).
        max_landmark_fraction: Boxes with more pink, yellow or sky-blue than this are goals or
            beacons, not robots.
        beacon_columns: A box is a beacon's white base when at least this share of its columns
            show pink anywhere above the field horizon (a beacon's bands stand on its base; pink
            is on nothing else, so a robot in front of a goal is not mistaken).
        min_body_above: Share of the samples in the ``rows_above`` band (above the field horizon)
            that must be robot colours (white, red, blue): a robot's body rises above the field
            horizon, while far field lines and the carpet's edge have black background above.
        min_width_m: Boxes whose bottom edge spans less than this on the ground are too thin for
            a robot (a beacon's white base is 0.1 m wide) (m); boxes cut by the image's side are
            exempt.
        min_red_samples: Red samples in a box that make it a red robot...
        min_red_fraction: ...and at least this share of the box's samples (so that scattered
            misclassified pixels do not paint a blue robot red).
        report_blocked_view: When no floor is visible at all but the view is mostly robot colours,
            report one robot at the nearest visible ground distance (an extension: the report's
            detector needs a field horizon, so it misses a robot that fills the view).
        blocked_min_white: Share of white samples such a view must have.
        blocked_min_body: Share of robot colours (white, red, blue, black) it must have.
        centre_offset: The bottom-centre ray meets the near edge of the robot's shadow; its centre
            lies this much farther along the ray (m): the mean of half the body's length and
            width (0.12) plus the shadow's few centimetres. Not added when the columns run out of
            the image's bottom (the robot hides the nearest visible ground, so it is nearer).
    """

    horizon_green_run: int = 2
    max_line_run: int = 3
    floor_run: int = 4
    min_column_length: int = 4
    min_column_body: int = 2
    similar_abs: int = 2
    similar_rel: float = 0.3
    max_gap: int = 1
    min_box_columns: int = 2
    rows_above: int = 4
    min_white_fraction: float = 0.08
    max_landmark_fraction: float = 0.25
    beacon_columns: float = 0.5
    min_body_above: float = 0.15
    min_width_m: float = 0.13
    min_red_samples: int = 2
    min_red_fraction: float = 0.03
    report_blocked_view: bool = True
    blocked_min_white: float = 0.15
    blocked_min_body: float = 0.8
    centre_offset: float = 0.15


@dataclass(frozen=True)
class RobotBox:
    """One detected robot in the reduced image.

    Attributes:
        col0: First column. col1: Last column (inclusive).
        row0: Top row (the field horizon). row1: Bottom row (exclusive), from the mean length.
        length: Mean column length (samples). team: ``TEAM_RED`` or ``TEAM_BLUE``.
        point: Robot-frame ground point of the robot's estimated centre (m).
        distance: Distance from the body centre (m). bearing: Bearing (rad).
        red: Red samples in the box. white_fraction: Share of white samples in the box.
    """

    col0: int
    col1: int
    row0: float
    row1: float
    length: float
    team: int
    point: np.ndarray
    distance: float
    bearing: float
    red: int
    white_fraction: float


@dataclass
class RobotScan:
    """Intermediate results of one scan, for figures and debugging.

    Attributes:
        reduced: The reduced image after line removal. horizon: Field-horizon row (-1: no field).
        starts: Per-column scan start rows. lengths: Per-column lengths (0 = dropped).
        boxes: Accepted boxes. rejected: Boxes dropped by the adequacy tests, with the reason.
    """

    reduced: np.ndarray
    horizon: int
    starts: np.ndarray
    lengths: np.ndarray
    boxes: list[RobotBox]
    rejected: list[tuple[int, int, str]]


# The compiled scans below compare with literal class codes, because numba cannot read the
# IntEnum: 1 = Colour.GREEN, 2 = Colour.WHITE, 3 = Colour.ORANGE.
assert (int(Colour.GREEN), int(Colour.WHITE), int(Colour.ORANGE)) == (1, 2, 3)


@njit(cache=True)
def _field_horizon(img, run):  # pragma: no cover - compiled
    """Highest row where a run of ``run`` green samples starts in any column (-1: none)."""
    rows, cols = img.shape
    best = -1
    for c in range(cols):
        k = 0
        for r in range(rows):
            if img[r, c] == 1:
                k += 1
                if k >= run:
                    start = r - run + 1
                    if best < 0 or start < best:
                        best = start
                    break
            else:
                k = 0
    return best


@njit(cache=True)
def _remove_lines(img, max_run, out):  # pragma: no cover - compiled
    """Copy ``img`` to ``out`` with short white runs bounded by green on both ends made green."""
    rows, cols = img.shape
    out[:, :] = img
    for r in range(rows):  # along rows
        c = 0
        while c < cols:
            if img[r, c] != 2:
                c += 1
                continue
            s = c
            while c < cols and img[r, c] == 2:
                c += 1
            if c - s <= max_run and s > 0 and c < cols and img[r, s - 1] == 1 and img[r, c] == 1:
                for k in range(s, c):
                    out[r, k] = 1
    for c in range(cols):  # along columns
        r = 0
        while r < rows:
            if img[r, c] != 2:
                r += 1
                continue
            s = r
            while r < rows and img[r, c] == 2:
                r += 1
            if r - s <= max_run and s > 0 and r < rows and img[s - 1, c] == 1 and img[r, c] == 1:
                for k in range(s, r):
                    out[k, c] = 1


@njit(cache=True)
def _column_lengths(img, valid, horizon, floor_run, starts, lengths):  # pragma: no cover - compiled
    """Scan each column from the field horizon to the first run of green/orange samples."""
    rows, cols = img.shape
    for c in range(cols):
        s = horizon
        while s < rows and not valid[s, c]:
            s += 1  # under roll a column may begin below the horizon row
        starts[c] = s
        k = 0
        r = s
        end = -1
        last_valid = s - 1
        while r < rows and valid[r, c]:
            last_valid = r
            v = img[r, c]
            if v == 1 or v == 3:
                k += 1
                if k >= floor_run:
                    end = r - floor_run + 1
                    break
            else:
                k = 0
            r += 1
        if end < 0:
            end = last_valid + 1  # the obstacle runs out of the image's bottom
        lengths[c] = max(end - s, 0)


class RobotDetector:
    """The report's robot detector over the reduced image of one camera.

    Args:
        config: Thresholds.
    """

    def __init__(self, config: RobotDetectorConfig | None = None) -> None:
        self.config = config or RobotDetectorConfig()

    def detect(self, reduced: np.ndarray, grid: ScanGrid, view: CameraView) -> RobotScan:
        """Find robots in a reduced image.

        Args:
            reduced: ``(rows, cols)`` uint8 samples of the scan grid (UNKNOWN outside the image).
            grid: The scan grid the samples come from. view: The camera pose.

        Returns:
            The :class:`RobotScan` with the accepted boxes.
        """
        cfg = self.config
        img = np.ascontiguousarray(reduced, dtype=np.uint8)
        valid = np.ascontiguousarray(grid.valid)
        rows, cols = img.shape
        clean = np.empty_like(img)
        _remove_lines(img, cfg.max_line_run, clean)
        horizon = int(_field_horizon(clean, cfg.horizon_green_run))
        starts = np.zeros(cols, dtype=np.int64)
        lengths = np.zeros(cols, dtype=np.int64)
        if horizon < 0:
            boxes = self._blocked_view(clean, valid, grid, view) if cfg.report_blocked_view else []
            return RobotScan(clean, -1, starts, lengths, boxes, [])
        _column_lengths(clean, valid, horizon, cfg.floor_run, starts, lengths)
        lengths[lengths < cfg.min_column_length] = 0
        top = max(horizon - cfg.rows_above, 0)
        r = np.arange(rows)[:, None]
        span = (r >= top) & (r < (starts + lengths)[None, :]) & valid
        body = ((clean == WHITE) | (clean == RED) | (clean == BLUE)) & span
        lengths[body.sum(axis=0) < cfg.min_column_body] = 0
        boxes: list[RobotBox] = []
        rejected: list[tuple[int, int, str]] = []
        for c0, c1, members in self._groups(lengths):
            box, why = self._make_box(clean, valid, grid, view, horizon, starts, lengths, c0, c1, members)
            if box is None:
                rejected.append((c0, c1, why))
            else:
                boxes.append(box)
        return RobotScan(clean, horizon, starts, lengths, boxes, rejected)

    def _blocked_view(self, img: np.ndarray, valid: np.ndarray, grid: ScanGrid, view: CameraView) -> list[RobotBox]:
        """One robot when no floor is visible because a robot fills the view.

        Not in the report (its detector needs a field horizon); without it a robot closer than
        about 0.4 m straight ahead would go unseen. The distance is that of the nearest ground
        the camera could see (the image's bottom centre), an upper bound.
        """
        cfg = self.config
        n = int(valid.sum())
        if n == 0:
            return []
        white = float(((img == WHITE) & valid).sum()) / n
        body = float((np.isin(img, (WHITE, RED, BLUE, BLACK)) & valid).sum()) / n
        if white < cfg.blocked_min_white or body < cfg.blocked_min_body:
            return []
        rows = np.flatnonzero(valid.any(axis=1))
        cols = np.flatnonzero(valid.any(axis=0))
        r1 = float(rows[-1]) + 0.5
        cc = 0.5 * (cols[0] + cols[-1])
        u, v = grid.to_pixels(r1, cc)
        pts, ok = view.pixel_to_ground(u, v)
        if not bool(ok):
            return []
        red = int(((img == RED) & valid).sum())
        team = TEAM_RED if red >= max(cfg.min_red_samples, cfg.min_red_fraction * n) else TEAM_BLUE
        return [RobotBox(int(cols[0]), int(cols[-1]), float(rows[0]), r1 + 0.5, r1 + 0.5 - rows[0], team,
                         np.asarray(pts, dtype=np.float64), float(np.hypot(*pts)), float(np.arctan2(pts[1], pts[0])),
                         red, white)]

    def _groups(self, lengths: np.ndarray) -> list[tuple[int, int, list[int]]]:
        """Runs of neighbouring kept columns of similar length (gaps up to ``max_gap``)."""
        cfg = self.config
        groups: list[tuple[int, int, list[int]]] = []
        members: list[int] = []
        gap = 0
        for c, ln in enumerate(lengths.tolist()):
            if ln > 0 and members:
                prev = lengths[members[-1]]
                tol = max(cfg.similar_abs, cfg.similar_rel * max(prev, ln))
                if abs(ln - prev) <= tol:
                    members.append(c)
                    gap = 0
                    continue
                groups.append((members[0], members[-1], members))
                members = [c]
                gap = 0
            elif ln > 0:
                members = [c]
                gap = 0
            elif members:
                gap += 1
                if gap > cfg.max_gap:
                    groups.append((members[0], members[-1], members))
                    members = []
                    gap = 0
        if members:
            groups.append((members[0], members[-1], members))
        return groups

    def _make_box(self, img, valid, grid, view, horizon, starts, lengths, c0, c1, members):
        cfg = self.config
        if c1 - c0 + 1 < cfg.min_box_columns:
            return None, "narrow"
        length = float(np.mean(lengths[members]))
        row0 = float(np.mean(starts[members]))
        row1 = row0 + length
        top = max(int(horizon) - cfg.rows_above, 0)
        bottom = int(np.ceil(row1))
        patch = img[top:bottom, c0:c1 + 1]
        ok = valid[top:bottom, c0:c1 + 1]
        n = int(ok.sum())
        if n == 0:
            return None, "empty"
        white = float(((patch == WHITE) & ok).sum()) / n
        landmark = float((((patch == PINK) | (patch == YELLOW) | (patch == SKYBLUE))
                          & ok).sum()) / n
        if landmark > cfg.max_landmark_fraction:
            return None, "landmark colour"
        above = img[:int(horizon) + 1, c0:c1 + 1]
        marked = (above == PINK).any(axis=0)
        if marked.size and marked.mean() >= cfg.beacon_columns:
            return None, "beacon base"
        if white < cfg.min_white_fraction:
            return None, "not white"
        band = img[top:int(horizon), c0:c1 + 1]
        band_ok = valid[top:int(horizon), c0:c1 + 1]
        if band_ok.sum() >= c1 - c0 + 1:  # only when the band is in the image
            body = ((band == WHITE) | (band == RED) | (band == BLUE)) & band_ok
            if body.sum() < cfg.min_body_above * band_ok.sum():
                return None, "no body above horizon"
        red = int(((patch == RED) & ok).sum())
        n_team = n + int(band_ok.sum()) if band_ok.size else n
        team = TEAM_RED if red >= max(cfg.min_red_samples, cfg.min_red_fraction * n_team) else TEAM_BLUE
        # Bottom-centre: the boundary between the box's last row and the floor below it.
        u, v = grid.to_pixels(row1 - 0.5, (c0 + c1) / 2.0)
        pts, hit = view.pixel_to_ground(u, v)
        if not bool(hit):
            return None, "above horizon"
        # Physical width of the bottom edge, unless the box is cut by the image's side.
        cut = c0 == 0 or c1 == img.shape[1] - 1 or not (valid[:, max(c0 - 1, 0)].any() and
                                                        valid[:, min(c1 + 1, img.shape[1] - 1)].any())
        if not cut:
            uu, vv = grid.to_pixels(np.array([row1 - 0.5, row1 - 0.5]), np.array([c0 - 0.5, c1 + 0.5]))
            ends, ends_ok = view.pixel_to_ground(uu, vv)
            if ends_ok.all() and float(np.hypot(*(ends[1] - ends[0]))) < cfg.min_width_m:
                return None, "too thin"
        cam = view.position[:2]
        ray = pts - cam
        rng = float(np.hypot(*ray))
        # Columns that ran out of the image's bottom end at the nearest visible ground, which the
        # robot hides: its near side is closer, so its centre is taken at that ground point.
        ends = np.asarray(starts)[members] + np.asarray(lengths)[members]
        last = np.array([np.flatnonzero(valid[:, c])[-1] if valid[:, c].any() else -1 for c in members])
        offset = 0.0 if np.mean(ends >= last + 1) > 0.5 else cfg.centre_offset
        centre = cam + ray / max(rng, 1e-9) * (rng + offset)
        dist = float(np.hypot(*centre))
        bearing = float(np.arctan2(centre[1], centre[0]))
        return RobotBox(c0, c1, row0, row1, length, team, centre, dist, bearing, red, white), ""
