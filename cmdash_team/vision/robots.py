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

The numeric work is compiled (numba): line removal (step 2) packs each row's white and green
samples into bit masks (:mod:`cmdash_team.vision.bits`), from which it finds where runs along a
row start and the runs along columns, and then the field horizon (step 1), of all columns at once; step 3 is one kernel, and steps 4-7 one kernel per image
(``_find_boxes``) that writes a row of numbers per group of columns, with the reason code of a
dropped box; so does the blocked-view extension (``_blocked_box``). Ground points are taken with
the camera's compiled ray kernels. :func:`scan_kernel` runs all the steps in one compiled call
(the pipeline's kernels call it too, with :func:`accepted_boxes`); :class:`RobotDetector` only
turns its rows into :class:`RobotBox` objects and ``(col0, col1, reason)`` tuples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from cmdash_team.camera import CameraView, ground_kernel
from cmdash_team.field import Colour
from cmdash_team.checks import check_thresholds
from cmdash_team.vision.bits import WORD_BITS, class_masks, left_set, lowest_bit
from cmdash_team.vision.grid import ScanGrid, axes_to_pixel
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

    def __post_init__(self) -> None:
        check_thresholds(self, fractions=("similar_rel", "min_white_fraction", "max_landmark_fraction",
                                          "beacon_columns", "min_body_above", "min_red_fraction",
                                          "blocked_min_white", "blocked_min_body"),
                         positive=("horizon_green_run", "floor_run"))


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
# IntEnum: 1 = GREEN, 2 = WHITE, 3 = ORANGE, 4 = YELLOW, 5 = SKYBLUE, 6 = PINK, 7 = RED, 8 = BLUE,
# 9 = BLACK.
assert [int(Colour[k]) for k in ("GREEN", "WHITE", "ORANGE", "YELLOW", "SKYBLUE", "PINK", "RED", "BLUE",
                                 "BLACK")] == list(range(1, 10))


@njit(cache=True)
def _remove_lines(img, max_run, out, masks):  # pragma: no cover - compiled
    """Copy ``img`` to ``out`` with short white runs bounded by green on both ends made green.

    ``masks`` (``(3, rows, words)`` uint64, :mod:`~cmdash_team.vision.bits` row masks) gets the
    white and the green samples of ``img`` and the green samples of ``out``; the last is returned,
    for :func:`_field_horizon`. A bounded run along a row starts at a white sample with green on
    its left (the masks find them), and is followed to its end; runs along columns are found in
    all columns at once from the row masks: a run of ``k`` white samples in rows
    ``s .. s + k - 1`` of a column, with green in rows ``s - 1`` and ``s + k``, is a bounded run
    (white and green are exclusive, so it is the whole run).
    """
    rows, cols = img.shape
    words = masks.shape[2]
    white, green, made = masks[0], masks[1], masks[2]  # ``made``: the samples made green, at first
    class_masks(img, out, white, green)
    made[:] = 0
    for r in range(rows):  # along rows
        for j in range(words):
            starts = white[r, j] & left_set(green, r, j)
            while starts:
                s = WORD_BITS * j + lowest_bit(starts)
                starts &= starts - np.uint64(1)
                c = s + 1
                while c < cols and img[r, c] == 2:
                    c += 1
                if c - s <= max_run and c < cols and img[r, c] == 1:
                    for k in range(s, c):
                        made[r, k // WORD_BITS] |= np.uint64(1) << np.uint64(k % WORD_BITS)
    for j in range(words):  # along columns, all at once
        for k in range(1, max_run + 1):
            for s in range(1, rows - k):
                m = green[s - 1, j] & green[s + k, j]
                for t in range(k):
                    m &= white[s + t, j]
                if m:
                    for t in range(k):
                        made[s + t, j] |= m
    for r in range(rows):
        for j in range(words):
            m = made[r, j]
            made[r, j] = m | green[r, j]
            base = WORD_BITS * j
            while m:  # the samples made green, lowest bit first
                out[r, base + lowest_bit(m)] = 1
                m &= m - np.uint64(1)
    return made


@njit(cache=True)
def _field_horizon(green, run):  # pragma: no cover - compiled
    """Highest row where a run of ``run`` green samples starts in any column (-1: none), from the
    image's green row masks (:func:`_remove_lines`): the first row whose mask and those of the
    ``run - 1`` rows below it share a bit."""
    rows, words = green.shape
    for r in range(rows - run + 1):
        for j in range(words):
            m = green[r, j]
            for t in range(1, run):
                m &= green[r + t, j]
            if m:
                return r
    return -1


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
            k = (k + 1) * np.int64((v == 1) | (v == 3))  # the floor run so far (branch-free)
            if k >= floor_run:
                end = r - floor_run + 1
                break
            r += 1
        if end < 0:
            end = last_valid + 1  # the obstacle runs out of the image's bottom
        lengths[c] = max(end - s, 0)


# Reason codes the box kernel writes for a dropped box (0 = accepted), and their names in
# ``RobotScan.rejected``.
_NARROW, _EMPTY, _LANDMARK, _BEACON, _NOT_WHITE, _NO_BODY, _ABOVE_HORIZON, _TOO_THIN = range(1, 9)
_REASONS = {_NARROW: "narrow", _EMPTY: "empty", _LANDMARK: "landmark colour", _BEACON: "beacon base",
            _NOT_WHITE: "not white", _NO_BODY: "no body above horizon", _ABOVE_HORIZON: "above horizon",
            _TOO_THIN: "too thin"}
# Columns of the box kernels' output rows, one row per group of columns: integers (box columns,
# reason code, whether the team is red, red samples) and floats (rows, length, robot-frame centre
# point and its distance, white share). The bearing is taken in Python with numpy's arctan2, whose
# last bit may differ from the compiled one's (numpy has its own vectorized arctan2).
_I_COL0, _I_COL1, _I_REASON, _I_RED_TEAM, _I_RED = range(5)
_F_ROW0, _F_ROW1, _F_LENGTH, _F_X, _F_Y, _F_DISTANCE, _F_WHITE = range(7)


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _grid_ground(rot, pos, fx, fy, cx, cy, axes, row, col):  # pragma: no cover - compiled
    """Robot-frame ground point ``(x, y, hit)`` of fractional grid coordinates ``(row, col)``
    (``axes``: the grid's :attr:`ScanGrid.axes`): the ray through that pixel meets the ground."""
    u, v = axes_to_pixel(axes, row, col)
    return ground_kernel(rot, pos, fx, fy, cx, cy, u, v, 0.0)


@njit(cache=True)
def _find_boxes(img, valid, horizon, starts, lengths, rot, pos, fx, fy, cx, cy, axes,
                min_column_length, min_column_body, similar_abs, similar_rel, max_gap, min_box_columns,
                rows_above, min_white_fraction, max_landmark_fraction, beacon_columns, min_body_above,
                min_width_m, min_red_samples, min_red_fraction, centre_offset,
                ints, floats):  # pragma: no cover - compiled
    """Steps 4-7 for one image: drop columns, group them, test and place each group's box.

    ``lengths`` is updated in place (dropped columns become 0). Writes one row per group, left to
    right, to ``ints`` (columns ``_I_*``, with a reason code of ``_REASONS`` or 0) and ``floats``
    (``_F_*``, filled only as far as the tests got) and returns the number of groups. Class codes:
    2 = WHITE, 4 = YELLOW, 5 = SKYBLUE, 6 = PINK, 7 = RED, 8 = BLUE.
    """
    rows, cols = img.shape
    top = max(horizon - rows_above, 0)
    # Step 4: short columns and columns without robot colours from ``top`` to their end (counted
    # row by row, all columns at once).
    ends = np.empty(cols, dtype=np.int64)
    body = np.zeros(cols, dtype=np.int64)
    last = top
    for c in range(cols):
        ends[c] = min(starts[c] + lengths[c], rows) if lengths[c] >= min_column_length else top
        last = max(last, ends[c])
    for r in range(top, last):
        for c in range(cols):
            v = img[r, c]
            body[c] += (r < ends[c]) & valid[r, c] & ((v == 2) | (v == 7) | (v == 8))  # branch-free counts
    for c in range(cols):
        if lengths[c] < min_column_length or body[c] < min_column_body:
            lengths[c] = 0
    # Groups of neighbouring kept columns of similar length. Every kept column between a group's
    # ends belongs to it (a dissimilar one starts a new group), so only the ends are stored.
    n = 0
    first = -1
    last = -1
    gap = 0
    for c in range(cols):
        ln = lengths[c]
        if ln > 0:
            if first >= 0:
                prev = lengths[last]
                if abs(ln - prev) <= max(similar_abs, similar_rel * max(prev, ln)):
                    last = c
                    gap = 0
                    continue
                ints[n, _I_COL0] = first
                ints[n, _I_COL1] = last
                n += 1
            first = c
            last = c
            gap = 0
        elif first >= 0:
            gap += 1
            if gap > max_gap:
                ints[n, _I_COL0] = first
                ints[n, _I_COL1] = last
                n += 1
                first = -1
                gap = 0
    if first >= 0:
        ints[n, _I_COL0] = first
        ints[n, _I_COL1] = last
        n += 1
    # Steps 5-7 per group.
    pink = np.empty(cols, dtype=np.bool_)  # columns with pink above the field horizon...
    pink_known = False  # ...found for the first box that needs them
    for g in range(n):
        c0 = ints[g, _I_COL0]
        c1 = ints[g, _I_COL1]
        ncol = c1 - c0 + 1
        ints[g, _I_REASON] = 0
        ints[g, _I_RED_TEAM] = 0
        ints[g, _I_RED] = 0
        if ncol < min_box_columns:
            ints[g, _I_REASON] = _NARROW
            continue
        members = 0
        sum_len = 0
        sum_start = 0
        for c in range(c0, c1 + 1):
            if lengths[c] > 0:
                members += 1
                sum_len += lengths[c]
                sum_start += starts[c]
        length = sum_len / members
        row0 = sum_start / members
        row1 = row0 + length
        floats[g, _F_ROW0] = row0
        floats[g, _F_ROW1] = row1
        floats[g, _F_LENGTH] = length
        bottom = min(math.ceil(row1), rows)
        count = 0
        white = 0
        landmark = 0
        red = 0
        for r in range(top, bottom):
            for c in range(c0, c1 + 1):
                inside = valid[r, c]
                v = img[r, c]
                count += inside
                white += inside & (v == 2)
                landmark += inside & ((v == 4) | (v == 5) | (v == 6))
                red += inside & (v == 7)
        if count == 0:
            ints[g, _I_REASON] = _EMPTY
            continue
        white_fraction = white / count
        floats[g, _F_WHITE] = white_fraction
        if landmark / count > max_landmark_fraction:
            ints[g, _I_REASON] = _LANDMARK
            continue
        if not pink_known:
            _pink_columns(img, horizon, pink)
            pink_known = True
        marked = 0
        for c in range(c0, c1 + 1):
            marked += pink[c]
        if marked / ncol >= beacon_columns:
            ints[g, _I_REASON] = _BEACON
            continue
        if white_fraction < min_white_fraction:
            ints[g, _I_REASON] = _NOT_WHITE
            continue
        band = 0
        band_body = 0
        for r in range(top, horizon):
            for c in range(c0, c1 + 1):
                inside = valid[r, c]
                v = img[r, c]
                band += inside
                band_body += inside & ((v == 2) | (v == 7) | (v == 8))
        if band >= ncol and band_body < min_body_above * band:  # only when the band is in the image
            ints[g, _I_REASON] = _NO_BODY
            continue
        ints[g, _I_RED_TEAM] = red >= max(min_red_samples, min_red_fraction * (count + band))
        ints[g, _I_RED] = red
        # Bottom-centre: the boundary between the box's last row and the floor below it.
        x, y, hit = _grid_ground(rot, pos, fx, fy, cx, cy, axes, row1 - 0.5,
                                 (c0 + c1) / 2.0)
        if not hit:
            ints[g, _I_REASON] = _ABOVE_HORIZON
            continue
        # Physical width of the bottom edge, unless the box is cut by the image's side.
        cut = c0 == 0 or c1 == cols - 1
        if not cut:
            left = False
            right = False
            for r in range(rows):
                left = left or valid[r, c0 - 1]
                right = right or valid[r, c1 + 1]
            cut = not (left and right)
        if not cut:
            x0, y0, hit0 = _grid_ground(rot, pos, fx, fy, cx, cy, axes, row1 - 0.5,
                                        c0 - 0.5)
            x1, y1, hit1 = _grid_ground(rot, pos, fx, fy, cx, cy, axes, row1 - 0.5,
                                        c1 + 0.5)
            if hit0 and hit1 and math.hypot(x1 - x0, y1 - y0) < min_width_m:
                ints[g, _I_REASON] = _TOO_THIN
                continue
        rx = x - pos[0]
        ry = y - pos[1]
        rng = math.hypot(rx, ry)
        # Columns that ran out of the image's bottom end at the nearest visible ground, which the
        # robot hides: its near side is closer, so its centre is taken at that ground point.
        ran_out = 0
        for c in range(c0, c1 + 1):
            if lengths[c] > 0:
                last_valid = -1
                for r in range(rows - 1, -1, -1):
                    if valid[r, c]:
                        last_valid = r
                        break
                if starts[c] + lengths[c] >= last_valid + 1:
                    ran_out += 1
        offset = 0.0 if ran_out / members > 0.5 else centre_offset
        scale = max(rng, 1e-9)
        px = pos[0] + rx / scale * (rng + offset)
        py = pos[1] + ry / scale * (rng + offset)
        floats[g, _F_X] = px
        floats[g, _F_Y] = py
        floats[g, _F_DISTANCE] = math.hypot(px, py)
    return n


@njit(cache=True)
def _pink_columns(img, horizon, out):  # pragma: no cover - compiled
    """Set ``out[c]`` where column ``c`` of ``img`` has pink (6) in rows ``0 .. horizon`` (row by
    row, all columns at once)."""
    out[:] = False
    for r in range(horizon + 1):
        for c in range(img.shape[1]):
            out[c] |= img[r, c] == 6


@njit(cache=True)
def _blocked_box(img, valid, rot, pos, fx, fy, cx, cy, axes, blocked_min_white,
                 blocked_min_body, min_red_samples, min_red_fraction, ints, floats):  # pragma: no cover - compiled
    """The one robot of a view without floor (row 0 of ``ints``/``floats``); returns 1, or 0 when
    the view is not mostly robot colours or its bottom-centre ray misses the ground. Class codes:
    2 = WHITE, 7 = RED, 8 = BLUE, 9 = BLACK."""
    rows, cols = img.shape
    count = 0
    white = 0
    body = 0
    red = 0
    row_first = -1
    row_last = -1
    col_first = cols
    col_last = -1
    for r in range(rows):
        for c in range(cols):
            if valid[r, c]:
                count += 1
                v = img[r, c]
                white += v == 2
                body += v == 2 or v == 7 or v == 8 or v == 9
                red += v == 7
                if row_first < 0:
                    row_first = r
                row_last = r
                col_first = min(col_first, c)
                col_last = max(col_last, c)
    if count == 0:
        return 0
    white_fraction = white / count
    if white_fraction < blocked_min_white or body / count < blocked_min_body:
        return 0
    r1 = row_last + 0.5
    x, y, hit = _grid_ground(rot, pos, fx, fy, cx, cy, axes, r1,
                             0.5 * (col_first + col_last))
    if not hit:
        return 0
    ints[0, _I_COL0] = col_first
    ints[0, _I_COL1] = col_last
    ints[0, _I_REASON] = 0
    ints[0, _I_RED_TEAM] = red >= max(min_red_samples, min_red_fraction * count)
    ints[0, _I_RED] = red
    floats[0, _F_ROW0] = row_first
    floats[0, _F_ROW1] = r1 + 0.5
    floats[0, _F_LENGTH] = r1 + 0.5 - row_first
    floats[0, _F_X] = x
    floats[0, _F_Y] = y
    floats[0, _F_DISTANCE] = math.hypot(x, y)
    floats[0, _F_WHITE] = white_fraction
    return 1


class RobotLimits(NamedTuple):
    """A :class:`RobotDetectorConfig` as the compiled scan (:func:`scan_kernel`) reads it: the run
    lengths and ``rows_above`` (they index samples) as ints, the switch as a bool, and the other
    thresholds as floats, so that one compiled version serves every config."""

    max_line_run: int
    horizon_green_run: int
    floor_run: int
    report_blocked_view: bool
    min_column_length: float
    min_column_body: float
    similar_abs: float
    similar_rel: float
    max_gap: float
    min_box_columns: float
    rows_above: int
    min_white_fraction: float
    max_landmark_fraction: float
    beacon_columns: float
    min_body_above: float
    min_width_m: float
    min_red_samples: float
    min_red_fraction: float
    centre_offset: float
    blocked_min_white: float
    blocked_min_body: float

    @classmethod
    def of(cls, cfg: RobotDetectorConfig) -> RobotLimits:
        """The limits of a config."""
        ints = {"max_line_run", "horizon_green_run", "floor_run", "rows_above"}
        return cls(**{name: int(getattr(cfg, name)) if name in ints
                      else bool(cfg.report_blocked_view) if name == "report_blocked_view"
                      else float(getattr(cfg, name)) for name in cls._fields})


@njit(cache=True)
def scan_kernel(img, valid, rot, pos, fx, fy, cx, cy, axes, lim, clean, starts, lengths, ints, floats,
                masks):  # pragma: no cover - compiled
    """Steps 1-7 on one reduced image: line removal into ``clean``, the field horizon, the column
    scan into ``starts`` and ``lengths``, and the box rows into ``ints`` and ``floats`` (see
    :func:`_find_boxes`; a view without floor gives :func:`_blocked_box`'s row when
    ``lim.report_blocked_view``), with the row masks of :func:`_remove_lines` in ``masks`` (its
    first two are those of ``img``: the line-point scan reads them too). ``lim`` is a
    :class:`RobotLimits`, ``axes`` the grid's :attr:`ScanGrid.axes`. Returns
    ``(horizon, rows written)``, the horizon -1 without floor."""
    green = _remove_lines(img, lim.max_line_run, clean, masks)
    horizon = _field_horizon(green, lim.horizon_green_run)
    if horizon < 0:
        if not lim.report_blocked_view:
            return -1, 0
        return -1, _blocked_box(clean, valid, rot, pos, fx, fy, cx, cy, axes, lim.blocked_min_white,
                                lim.blocked_min_body, lim.min_red_samples, lim.min_red_fraction, ints, floats)
    _column_lengths(clean, valid, horizon, lim.floor_run, starts, lengths)
    n = _find_boxes(clean, valid, horizon, starts, lengths, rot, pos, fx, fy, cx, cy, axes,
                    lim.min_column_length, lim.min_column_body, lim.similar_abs, lim.similar_rel, lim.max_gap,
                    lim.min_box_columns, lim.rows_above, lim.min_white_fraction, lim.max_landmark_fraction,
                    lim.beacon_columns, lim.min_body_above, lim.min_width_m, lim.min_red_samples,
                    lim.min_red_fraction, lim.centre_offset, ints, floats)
    return horizon, n


@njit(cache=True)
def accepted_boxes(ints, floats, n):  # pragma: no cover - compiled
    """The robots among the first ``n`` rows of :func:`scan_kernel`: ``(R, 3)`` rows ``team, x, y``
    (the robot-frame centre; ``TEAM_RED`` or ``TEAM_BLUE``) and ``(R, 3)`` rows ``col0, col1,
    row1`` (the box in grid coordinates), left to right."""
    k = 0
    for g in range(n):
        k += ints[g, _I_REASON] == 0
    robots = np.empty((k, 3))
    boxes = np.empty((k, 3))
    k = 0
    for g in range(n):
        if ints[g, _I_REASON] == 0:
            robots[k, 0] = TEAM_RED if ints[g, _I_RED_TEAM] else TEAM_BLUE
            robots[k, 1] = floats[g, _F_X]
            robots[k, 2] = floats[g, _F_Y]
            boxes[k, 0] = ints[g, _I_COL0]
            boxes[k, 1] = ints[g, _I_COL1]
            boxes[k, 2] = floats[g, _F_ROW1]
            k += 1
    return robots, boxes


@njit(cache=True)
def scan_buffers(shape):  # pragma: no cover - compiled
    """Fresh ``clean, starts, lengths, ints, floats, masks`` buffers of :func:`scan_kernel` for a
    reduced image of ``shape``: one output row per group of columns (at most one per column) and
    one for a blocked view, and three row masks."""
    rows, cols = shape
    words = (cols + WORD_BITS - 1) // WORD_BITS
    return (np.empty(shape, dtype=np.uint8), np.zeros(cols, dtype=np.int64), np.zeros(cols, dtype=np.int64),
            np.zeros((cols + 1, 5), dtype=np.int64), np.zeros((cols + 1, 7), dtype=np.float64),
            np.zeros((3, rows, words), dtype=np.uint64))


class RobotDetector:
    """The report's robot detector over the reduced image of one camera.

    Args:
        config: Thresholds.
    """

    def __init__(self, config: RobotDetectorConfig | None = None) -> None:
        self.config = config or RobotDetectorConfig()
        self._limits: tuple[RobotDetectorConfig | None, RobotLimits | None] = (None, None)

    @property
    def limits(self) -> RobotLimits:
        """The config's :class:`RobotLimits` (worked out again when ``config`` is replaced)."""
        of, limits = self._limits
        if of is not self.config:
            limits = RobotLimits.of(self.config)
            self._limits = (self.config, limits)
        return limits

    def detect(self, reduced: np.ndarray, grid: ScanGrid, view: CameraView) -> RobotScan:
        """Find robots in a reduced image.

        Args:
            reduced: ``(rows, cols)`` uint8 samples of the scan grid (UNKNOWN outside the image).
            grid: The scan grid the samples come from. view: The camera pose.

        Returns:
            The :class:`RobotScan` with the accepted boxes.

        Raises:
            ValueError: ``reduced`` is not of the grid's shape (the kernels index both alike).
        """
        img = np.ascontiguousarray(reduced, dtype=np.uint8)
        valid = np.ascontiguousarray(grid.valid)
        if img.ndim != 2 or img.shape != valid.shape:
            raise ValueError(f"reduced image of shape {img.shape} for a scan grid of shape {valid.shape}")
        clean, starts, lengths, ints, floats, masks = scan_buffers(img.shape)
        horizon, n = scan_kernel(img, valid, view.rotation, view.position, *view.intrinsics, grid.axes,
                                 self.limits, clean, starts, lengths, ints, floats, masks)
        rejected = [(c0, c1, _REASONS[why]) for c0, c1, why, _, _ in ints[:n].tolist() if why]
        return RobotScan(clean, int(horizon), starts, lengths, _boxes(ints, floats, n), rejected)


def _boxes(ints: np.ndarray, floats: np.ndarray, n: int) -> list[RobotBox]:
    """:class:`RobotBox` objects of the accepted rows among the first ``n`` kernel output rows."""
    if n == 0:
        return []
    bearings = np.arctan2(floats[:n, _F_Y], floats[:n, _F_X]).tolist()  # 0 on rejected rows
    out = []
    for (c0, c1, why, red_team, red), (row0, row1, length, x, y, dist, white), bearing in zip(
            ints[:n].tolist(), floats[:n].tolist(), bearings, strict=True):
        if not why:
            out.append(RobotBox(c0, c1, row0, row1, length, TEAM_RED if red_team else TEAM_BLUE,
                                np.array((x, y)), dist, bearing, red, white))
    return out
