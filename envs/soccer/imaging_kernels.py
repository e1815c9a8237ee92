"""Numba kernels of the segmented-image synthesizer (see :mod:`envs.soccer.imaging`).

:func:`scene_kernel` gathers a frame's moving objects, their hulls and every camera's image
boxes of all objects. :func:`render_samples` is one loop over cameras and their pixels (for given
pixels through :func:`render_kernel`; for the scan grids through :func:`render_grid_kernel`, which
makes the grids' pixels in the same call); every ray
is tested against the objects whose image box contains the pixel, and the nearest hit decides
the symbolic colour. The arithmetic mirrors :func:`envs.soccer.imaging.render_reference`
operation for operation, so the two agree bit for bit (a test checks it pixel for pixel); the
lookups that skip work (tiles, carpet cells, plain-carpet squares) only skip what cannot change
a pixel (a test renders without them). ``error_model="numpy"`` makes a division by zero give
infinity as in numpy instead of raising.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cmdash_team.camera import frames_into
from cmdash_team.vision.grid import axes_kernel, grid_pixels_kernel

# Indices into the packed parameter vector; imaging.py builds it with the same layout.
P_FX, P_FY, P_CX, P_CY = 0, 1, 2, 3
P_CARPET_HL, P_CARPET_HW, P_HALF_LINE, P_CIRCLE_R = 4, 5, 6, 7
P_ROBOT_H, P_LEG_H, P_UNI_Z0, P_UNI_Z1, P_UNI_FRAC, P_SHADOW = 8, 9, 10, 11, 12, 13
P_BLUE_BLACK, P_BLUE_CELL = 14, 15
P_BEACON_Z0, P_BEACON_Z1, P_BEACON_Z2 = 16, 17, 18
P_BACKGROUND, P_OFF_CARPET = 19, 20
N_PARAMS = 21

# Colour codes used by the kernel (cmdash_team.field.Colour values, duplicated as plain ints
# because numba cannot read an IntEnum; imaging.py asserts they match).
C_GREEN, C_WHITE, C_ORANGE, C_RED, C_BLUE, C_BLACK = 1, 2, 3, 7, 8, 9

#: log2 of :data:`TILE`: a pixel's tile is its offset from the tiles' corner shifted right by it.
TILE_SHIFT = 3
#: Side (pixels) of the square image tiles that list the objects a pixel may see.
TILE = 1 << TILE_SHIFT
#: Object count given to the object-free tiles of plain-carpet squares (:func:`plain_carpet_squares`); the
#: kernel tests for a negative count, after which the compiler knows the count is not negative.
PLAIN_TILE = -1
#: Side (tiles) of the squares of pixels checked at once for seeing nothing but plain carpet
#: (:func:`plain_carpet_squares`).
SQUARE = 2
#: Slack (m) around a square's ground footprint: far above the rounding of the ground point of
#: any pixel on the carpet seen from a lens at least ``MIN_LENS_HEIGHT`` up (below 1e-10 m).
GROUND_SLACK = 1e-6
#: Lowest lens (m) whose squares are checked for plain carpet (a lens nearer the ground sees
#: the carpet through nearly horizontal rays, whose ground points round more).
MIN_LENS_HEIGHT = 1e-3
#: A square's corner rays must point down by more than this (their z component, per unit of
#: forward distance): far above the rounding of a pixel's ray (below 1e-15).
DOWN_SLACK = 1e-9


@njit(cache=True)
def blue_is_black(lx: float, ly: float, z: float, cell: float, frac: float) -> bool:
    """Whether a point of a dark-blue uniform classifies black: a fixed hash of its surface cell."""
    ix = np.int64(math.floor(lx / cell))
    iy = np.int64(math.floor(ly / cell))
    iz = np.int64(math.floor(z / cell))
    h = ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & 0xFFFFFF
    h = ((h * 2654435761) >> 12) & 0x3FF
    return h < np.int64(frac * 1024.0)


@njit(cache=True)
def inbox(bboxes, i: int, k: int, u: float, v: float) -> bool:
    """Whether pixel (u, v) lies in object k's image box for camera i.

    Indexing, not slicing, because array views in a hot loop cost reference counting; and a
    plain function (LLVM inlines it) rather than numba's IR inlining, which measured 6x slower.
    """
    if bboxes[i, k, 0] > u or u > bboxes[i, k, 1]:
        return False
    return bboxes[i, k, 2] <= v <= bboxes[i, k, 3]


@njit(cache=True)
def corner_in_camera(corners, k, c, rots, i, ox, oy, oz):  # pragma: no cover - compiled
    """Corner ``c`` of object ``k``'s box in camera ``i``'s frame: its ``(forward, left, up)``
    offsets from the lens at ``(ox, oy, oz)``."""
    rx = corners[k, c, 0] - ox
    ry = corners[k, c, 1] - oy
    rz = corners[k, c, 2] - oz
    return (rx * rots[i, 0, 0] + ry * rots[i, 1, 0] + rz * rots[i, 2, 0],
            rx * rots[i, 0, 1] + ry * rots[i, 1, 1] + rz * rots[i, 2, 1],
            rx * rots[i, 0, 2] + ry * rots[i, 1, 2] + rz * rots[i, 2, 2])


@njit(cache=True)
def widen_with_image_of(box, fx, fy, cx, cy, f, left, up):  # pragma: no cover - compiled
    """``box = (umin, umax, vmin, vmax)`` grown to hold the image of the camera-frame point
    ``(f, left, up)`` (forward, left, up; ``f > 0``) under the pinhole ``fx, fy, cx, cy``."""
    u = cx - fx * left / f
    v = cy - fy * up / f
    return min(box[0], u), max(box[1], u), min(box[2], v), max(box[3], v)


@njit(cache=True)
def front_box(corners, k: int, origins, rots, i: int, fx: float, fy: float, cx: float, cy: float,
              reach: float, pts):
    """An image box ``umin, umax, vmin, vmax`` holding every pixel through which camera ``i`` can
    see a point of object ``k``'s bounding box (corners ``corners[k]``), for pixels whose rays
    are no longer than ``reach / 2`` per unit of forward distance.

    Such a ray reaches a point at distance ``r`` from the lens only at forward distance
    ``f >= 2 r / reach``; with ``r`` the lens's distance to the box, only the part of the box at
    ``f >= 2 r / reach`` can be seen, and the box is cut at half that, ``f = r / reach``, for
    slack. What is left is convex and in front of the lens, so its image lies in the hull of the
    images of its vertices (the corners beyond the cut and the cut's crossings of the 12 edges),
    grown by 2 pixels as in ``project_bboxes_kernel``. Unlike the whole image given to a box
    straddling the lens plane, this is small for objects beside the camera. A lens inside the box
    gives an unbounded box, a box wholly short of the cut an empty one. ``pts``: ``(8, 3)`` scratch.
    """
    ox = origins[i, 0]
    oy = origins[i, 1]
    oz = origins[i, 2]
    d2 = 0.0
    for ax in range(3):
        o = origins[i, ax]
        lo = corners[k, 0, ax]
        hi = corners[k, 0, ax]
        for c in range(1, 8):
            lo = min(lo, corners[k, c, ax])
            hi = max(hi, corners[k, c, ax])
        e = max(lo - o, o - hi, 0.0)
        d2 += e * e
    if not d2 > 0.0:
        return -np.inf, np.inf, -np.inf, np.inf
    cut = math.sqrt(d2) / reach
    box = (np.inf, -np.inf, np.inf, -np.inf)
    for c in range(8):
        f, left, up = corner_in_camera(corners, k, c, rots, i, ox, oy, oz)
        pts[c, 0] = f
        pts[c, 1] = left
        pts[c, 2] = up
        if f >= cut:
            box = widen_with_image_of(box, fx, fy, cx, cy, f, left, up)
    for c in range(8):
        for bit in (1, 2, 4):
            e = c | bit
            if e == c or (pts[c, 0] >= cut) == (pts[e, 0] >= cut):
                continue
            s = (cut - pts[c, 0]) / (pts[e, 0] - pts[c, 0])
            box = widen_with_image_of(box, fx, fy, cx, cy, cut, pts[c, 1] + s * (pts[e, 1] - pts[c, 1]),
                                      pts[c, 2] + s * (pts[e, 2] - pts[c, 2]))
    pad = 2.0
    return box[0] - pad, box[1] + pad, box[2] - pad, box[3] + pad


@njit(cache=True)
def pixel_range(us, vs):  # pragma: no cover - compiled
    """``(u_lo, u_hi, v_lo, v_hi)``: the extent of the samples with ``us >= 0`` (``u_hi = -1``
    when there are none). Selects rather than branches, which the compiler runs without jumps."""
    far = np.int32(1 << 30)
    u_lo = far
    u_hi = np.int32(-1)
    v_lo = far
    v_hi = -far
    n, npx = us.shape
    for i in range(n):
        for p in range(npx):
            u = us[i, p]
            v = vs[i, p]
            ok = u >= 0
            u_lo = min(u_lo, u if ok else far)
            u_hi = max(u_hi, u)
            v_lo = min(v_lo, v if ok else far)
            v_hi = max(v_hi, v if ok else -far)
    return np.int64(u_lo), np.int64(u_hi), np.int64(v_lo), np.int64(v_hi)


@njit(cache=True)
def lines_clear_of(segs, params, xmin, xmax, ymin, ymax):  # pragma: no cover - compiled
    """Whether no field line can whiten a ground point in the box ``[xmin, xmax] x [ymin, ymax]``
    by the kernel's tests: the box misses every segment's grown bounding box (``segs[:, 4:8]``,
    where the kernel's exact early reject turns each point away), and the centre circle's ring
    (radius ``P_CIRCLE_R`` +- ``P_HALF_LINE``) lies more than ``GROUND_SLACK`` (far above the
    rounding of a point's distance) outside or inside all of it."""
    for k in range(segs.shape[0]):
        if not (xmax < segs[k, 4] or xmin > segs[k, 5] or ymax < segs[k, 6] or ymin > segs[k, 7]):
            return False
    near_x = max(max(xmin, -xmax), 0.0)
    near_y = max(max(ymin, -ymax), 0.0)
    far_x = max(abs(xmin), abs(xmax))
    far_y = max(abs(ymin), abs(ymax))
    ring_in = params[P_CIRCLE_R] - params[P_HALF_LINE] - GROUND_SLACK
    ring_out = params[P_CIRCLE_R] + params[P_HALF_LINE] + GROUND_SLACK
    return (math.sqrt(near_x * near_x + near_y * near_y) > ring_out
            or math.sqrt(far_x * far_x + far_y * far_y) < ring_in)


@njit(cache=True, error_model="numpy")
def plain_carpet_squares(i, origins, rots, params, segs, cell_busy, a_sq, b_sq, ntx, nty, tile_n,
                         ground):  # pragma: no cover - compiled
    """Set to ``PLAIN_TILE`` the object counts ``tile_n`` (``ntx x nty`` tiles of camera ``i``)
    of the tiles that list no object in the squares of ``SQUARE`` x ``SQUARE`` tiles in which
    every pixel is sure to see the ground as plain green carpet, so that the kernel need not
    trace them (one lookup per pixel).

    A square qualifies when the rays through the corners of its pixel range (``TILE * SQUARE``
    pixels a side) point down by more than ``DOWN_SLACK`` and meet the ground, ``GROUND_SLACK``
    inside the carpet, in a box clear of lines: in carpet cells that list no line
    (``cell_busy``, a summed-area table), or else missing every line (:func:`lines_clear_of`).
    A ray's z component is affine in the pixel, so every ray of the square points down too;
    rays all pointing down meet the ground in the convex quadrilateral of the corners' ground
    points, so every pixel's ground point lies in the box of the corners', and its rounding
    (pixels on the carpet are at most a few metres away, the lens at least ``MIN_LENS_HEIGHT``
    up) stays far inside the slack: every pixel of the square that meets no object gets the
    kernel's green.
    ``segs``: the line segments (as :func:`render_samples`'s);
    ``a_sq, b_sq``: ``(nsx + 1,)``, ``(nsy + 1,)`` the corners' ray coordinates ``(cx - u) / fx``
    and ``(cy - v) / fy`` (the same for every camera); ``ground``: ``(3, nsy + 1, nsx + 1)``
    scratch for the corners' ground points and whether their rays point down (``x, y, down``
    planes).
    """
    chl = params[P_CARPET_HL]
    chw = params[P_CARPET_HW]
    ncy = cell_busy.shape[0] - 1
    ncx = cell_busy.shape[1] - 1
    cell_sx = ncx / (2.0 * chl)
    cell_sy = ncy / (2.0 * chw)
    ox = origins[i, 0]
    oy = origins[i, 1]
    oz = origins[i, 2]
    if not oz >= MIN_LENS_HEIGHT:
        return
    nsy = ground.shape[1] - 1
    nsx = ground.shape[2] - 1
    r00, r01, r02 = rots[i, 0, 0], rots[i, 0, 1], rots[i, 0, 2]
    r10, r11, r12 = rots[i, 1, 0], rots[i, 1, 1], rots[i, 1, 2]
    r20, r21, r22 = rots[i, 2, 0], rots[i, 2, 1], rots[i, 2, 2]
    # Without branches, so that the compiler runs a row of corners in vector lanes (the ground
    # points of rays that do not point down are computed but never read).
    for gy in range(nsy + 1):
        b = b_sq[gy]
        for gx in range(nsx + 1):
            a = a_sq[gx]
            dz = r20 + r21 * a + r22 * b
            t = -oz / dz
            ground[0, gy, gx] = ox + t * (r00 + r01 * a + r02 * b)
            ground[1, gy, gx] = oy + t * (r10 + r11 * a + r12 * b)
            ground[2, gy, gx] = 1.0 if dz < -DOWN_SLACK else 0.0
    for sy in range(nsy):
        for sx in range(nsx):
            # The tests combined without branching until the last (NaN fails every comparison).
            down = ((ground[2, sy, sx] > 0.0) & (ground[2, sy, sx + 1] > 0.0) & (ground[2, sy + 1, sx] > 0.0)
                    & (ground[2, sy + 1, sx + 1] > 0.0))
            x00 = ground[0, sy, sx]
            x01 = ground[0, sy, sx + 1]
            x10 = ground[0, sy + 1, sx]
            x11 = ground[0, sy + 1, sx + 1]
            y00 = ground[1, sy, sx]
            y01 = ground[1, sy, sx + 1]
            y10 = ground[1, sy + 1, sx]
            y11 = ground[1, sy + 1, sx + 1]
            xmin = min(min(x00, x01), min(x10, x11)) - GROUND_SLACK
            xmax = max(max(x00, x01), max(x10, x11)) + GROUND_SLACK
            ymin = min(min(y00, y01), min(y10, y11)) - GROUND_SLACK
            ymax = max(max(y00, y01), max(y10, y11)) + GROUND_SLACK
            if not (down & (-chl <= xmin) & (xmax <= chl) & (-chw <= ymin) & (ymax <= chw)):
                continue
            ix0 = min(np.int64((xmin + chl) * cell_sx), ncx - 1)
            ix1 = min(np.int64((xmax + chl) * cell_sx), ncx - 1)
            iy0 = min(np.int64((ymin + chw) * cell_sy), ncy - 1)
            iy1 = min(np.int64((ymax + chw) * cell_sy), ncy - 1)
            busy = (cell_busy[iy1 + 1, ix1 + 1] - cell_busy[iy0, ix1 + 1] - cell_busy[iy1 + 1, ix0]
                    + cell_busy[iy0, ix0])
            if busy != 0 and not lines_clear_of(segs, params, xmin, xmax, ymin, ymax):
                continue
            # Its tiles that list no object are plain (counts are never negative); constant
            # trip counts, which the compiler unrolls.
            for dy in range(SQUARE):
                ty = SQUARE * sy + dy
                for dx in range(SQUARE):
                    tx = SQUARE * sx + dx
                    if ty < nty and tx < ntx and tile_n[ty * ntx + tx] == 0:
                        tile_n[ty * ntx + tx] = PLAIN_TILE


@njit(cache=True)
def render_kernel(us, vs, origins, rots, params, robots, teams, cam_self, ball, boxes, box_col,
                  cyls, cyl_cols, segs, cell_segs, cell_circle, cell_busy, corners, bboxes, vis_idx, n_vis,
                  out):  # pragma: no cover - compiled
    """Fill ``out[i, p]`` with the symbolic colour seen by camera ``i`` through pixel ``p``
    (:func:`render_samples` over the extent of the valid samples; same arguments)."""
    u_lo, u_hi, v_lo, v_hi = pixel_range(us, vs)
    render_samples(u_lo, u_hi, v_lo, v_hi, us, vs, origins, rots, params, robots, teams, cam_self, ball, boxes,
                   box_col, cyls, cyl_cols, segs, cell_segs, cell_circle, cell_busy, corners, bboxes, vis_idx,
                   n_vis, out)


@njit(cache=True)
def render_grid_kernel(fx, fy, cx, cy, step, width, height, along, down, us, vs, inside, origins, rots, params,
                       robots, teams, cam_self, ball, boxes, box_col, cyls, cyl_cols, segs, cell_segs, cell_circle,
                       cell_busy, corners, bboxes, vis_idx, n_vis, out):  # pragma: no cover - compiled
    """Every camera's scan grid in one call: its pixels into ``us, vs`` (``(n, rows, cols)``
    int32, as ``cmdash_team.vision.grid.grid_pixels`` makes them, by its compiled kernels), which
    of them lie in the image into ``inside`` (``(n, rows, cols)`` bool, ``us >= 0``), and their
    colours into ``out`` (``(n, rows * cols)`` uint8; :func:`render_samples`).

    The grid's pixels lie in the ``width x height`` image, whose extent therefore replaces the
    scan of :func:`pixel_range`. ``fx, fy, cx, cy``: intrinsics; ``step``: grid spacing
    (pixels); ``along, down``: ``(n, 2)`` scratch for the grids' axes; the rest as
    :func:`render_kernel`'s.
    """
    axes_kernel(rots, fx, fy, along, down)
    grid_pixels_kernel(along, down, cx, cy, step, width, height, us, vs, inside)
    n = us.shape[0]
    render_samples(np.int64(0), np.int64(width - 1), np.int64(0), np.int64(height - 1), us.reshape((n, -1)),
                   vs.reshape((n, -1)), origins, rots, params, robots, teams, cam_self, ball, boxes, box_col, cyls,
                   cyl_cols, segs, cell_segs, cell_circle, cell_busy, corners, bboxes, vis_idx, n_vis, out)


@njit(cache=True, error_model="numpy")
def render_samples(u_lo, u_hi, v_lo, v_hi, us, vs, origins, rots, params, robots, teams, cam_self, ball, boxes,
                   box_col, cyls, cyl_cols, segs, cell_segs, cell_circle, cell_busy, corners, bboxes, vis_idx,
                   n_vis, out):  # pragma: no cover - compiled
    """Fill ``out[i, p]`` with the symbolic colour seen by camera ``i`` through pixel ``p``.

    Objects are numbered ball (0), goal boxes (1..k), beacons (k+1..k+b), robots (k+b+1..);
    on equal distances the lower number wins, as in the numpy reference.

    Two lookups only skip work whose outcome is known, so the image is the reference's: per
    camera, the pixel range is cut into ``TILE``-pixel tiles, each listing (in ascending order)
    the visible objects whose image box (narrowed by :func:`front_box`) reaches it, and a pixel
    tests only its tile's objects; a ground point on the carpet tests only the segments its
    carpet cell lists (``cell_segs``), and the centre circle only if the cell is flagged
    (``cell_circle``); and the squares of tiles that surely see plain carpet
    (:func:`plain_carpet_squares`) are filled with green untraced.

    Args:
        u_lo, u_hi, v_lo, v_hi: Bounds (pixels) of the columns and rows of every valid sample
            (``u_hi < 0``: there are none); the tiles cut this range.
        us, vs: ``(n, P)`` int32 pixel columns/rows; ``us < 0`` marks a sample outside the image.
        origins: ``(n, 3)`` lens positions. rots: ``(n, 3, 3)`` camera-to-field rotations.
        params: Packed float parameters (``P_*`` indices).
        robots: ``(m, 6)`` active robots ``x, y, cos, sin, half_length, half_width``.
        teams: ``(m,)`` 0 red, 1 blue. cam_self: ``(n,)`` index of each camera's own robot or -1.
        ball: ``(4,)`` ``x, y, z, r``; ``r <= 0`` means no ball.
        boxes: ``(k, 6)`` goal parts ``xmin, xmax, ymin, ymax, zmin, zmax``; box_col: colours.
        cyls: ``(b, 3)`` beacons ``x, y, r``; cyl_cols: ``(b, 3)`` white, bottom, top colours.
        segs: ``(s, 8)`` line segments ``x0, y0, x1, y1`` and their bounding boxes grown by half
            a line width ``xlo, xhi, ylo, yhi``.
        cell_segs: ``(ny, nx, c)`` for each cell of a regular grid over the carpet, the numbers of
            the segments that may pass within half a line width of it (-1 padded).
        cell_circle: ``(ny, nx)`` whether the centre circle's line may reach the cell.
        cell_busy: ``(ny + 1, nx + 1)`` summed-area table of the cells that list a line.
        corners: ``(1 + k + b + m, 8, 3)`` corners of each object's hull (the ones ``bboxes``
            were projected from), in :func:`box_corners_into` order.
        bboxes: ``(n, 1 + k + b + m, 4)`` per-camera image boxes ``umin, umax, vmin, vmax``.
        vis_idx: ``(n, 1 + k + b + m)`` per camera, the ascending numbers of the objects whose
            box meets the image (padding after ``n_vis[i]``). n_vis: ``(n,)`` their count.
        out: ``(n, P)`` uint8 output.
    """
    n, npx = us.shape
    nk = boxes.shape[0]
    nb = cyls.shape[0]
    n_obj = bboxes.shape[1]
    o_cyl = 1 + nk
    o_rob = 1 + nk + nb
    fx = params[P_FX]
    fy = params[P_FY]
    cx = params[P_CX]
    cy = params[P_CY]
    hlw = params[P_HALF_LINE]
    hlw2 = hlw * hlw
    rh = params[P_ROBOT_H]
    margin = params[P_SHADOW]
    chl = params[P_CARPET_HL]
    chw = params[P_CARPET_HW]
    ncy, ncx, nc = cell_segs.shape
    # Cell (ix, iy) covers x in chl * (2 ix / ncx - 1) + [0, 2 chl / ncx] (y alike).
    cell_sx = ncx / (2.0 * chl)
    cell_sy = ncy / (2.0 * chw)
    br = ball[3]
    br2 = br * br
    inf = np.inf
    # The pixel range of all valid samples, cut into tiles.
    if u_hi < 0:
        out[:, :] = 0
        return
    ntx = (u_hi - u_lo) // TILE + 1
    nty = (v_hi - v_lo) // TILE + 1
    tile_n = np.empty(ntx * nty, dtype=np.int64)
    # Entry q of every tile side by side: the first entries, which most pixels read, share cache
    # lines (a tile's row of all n_obj entries would spread them over much more memory).
    tile_obj = np.empty((n_obj, ntx * nty), dtype=np.int64)
    nsx = (ntx + SQUARE - 1) // SQUARE
    nsy = (nty + SQUARE - 1) // SQUARE
    square_ground = np.empty((3, nsy + 1, nsx + 1))
    f_ulo = float(u_lo)
    f_uhi = float(u_hi)
    f_vlo = float(v_lo)
    f_vhi = float(v_hi)
    # Twice the longest ray per unit of forward distance over the pixel range (see front_box).
    amax = max(abs(cx - f_ulo), abs(cx - f_uhi)) / fx
    bmax = max(abs(cy - f_vlo), abs(cy - f_vhi)) / fy
    reach = 2.0 * math.sqrt(1.0 + amax * amax + bmax * bmax)
    pts = np.empty((8, 3))
    lens_local = np.empty((robots.shape[0], 2))
    # The robots whose image box holds the pixel (the ones whose shadow its ground point may lie in).
    in_box = np.empty(robots.shape[0], dtype=np.int64)
    # Each column's and row's ray coordinates, computed once (the same expressions).
    a_of = np.empty(u_hi - u_lo + 1)
    for ui in range(u_lo, u_hi + 1):
        a_of[ui - u_lo] = (cx - float(ui)) / fx
    b_of = np.empty(v_hi - v_lo + 1)
    for vi in range(v_lo, v_hi + 1):
        b_of[vi - v_lo] = (cy - float(vi)) / fy
    # Those of the plain-carpet squares' corners.
    side = TILE * SQUARE
    a_sq = np.empty(nsx + 1)
    for gx in range(nsx + 1):
        a_sq[gx] = (cx - float(u_lo + side * gx)) / fx
    b_sq = np.empty(nsy + 1)
    for gy in range(nsy + 1):
        b_sq[gy] = (cy - float(v_lo + side * gy)) / fy
    for i in range(n):
        ox = origins[i, 0]
        oy = origins[i, 1]
        oz = origins[i, 2]
        r00 = rots[i, 0, 0]
        r01 = rots[i, 0, 1]
        r02 = rots[i, 0, 2]
        r10 = rots[i, 1, 0]
        r11 = rots[i, 1, 1]
        r12 = rots[i, 1, 2]
        r20 = rots[i, 2, 0]
        r21 = rots[i, 2, 1]
        r22 = rots[i, 2, 2]
        me = cam_self[i]
        # The lens in each robot's frame (the robot tests' ray origins).
        for j in range(robots.shape[0]):
            rx = ox - robots[j, 0]
            ry = oy - robots[j, 1]
            lens_local[j, 0] = robots[j, 2] * rx + robots[j, 3] * ry
            lens_local[j, 1] = -robots[j, 3] * rx + robots[j, 2] * ry
        # List each object in the tiles its box reaches. A valid pixel u satisfies
        # floor(umin) <= u <= floor(umax) whenever umin <= u <= umax (u is an integer), so the
        # tile range from the floors of the clipped box misses none of the box's pixels.
        tile_n[:] = 0
        for q in range(n_vis[i]):
            obj = vis_idx[i, q]
            if obj == 0 and br <= 0.0:
                continue  # no ball
            if obj >= o_rob and obj - o_rob == me:
                continue  # the camera's own robot
            umin = bboxes[i, obj, 0]
            umax = bboxes[i, obj, 1]
            vmin = bboxes[i, obj, 2]
            vmax = bboxes[i, obj, 3]
            # Also rejects NaN boxes, which no pixel is in.
            if not (umin <= f_uhi and umax >= f_ulo and vmin <= f_vhi and vmax >= f_vlo):
                continue
            cu0, cu1, cv0, cv1 = front_box(corners, obj, origins, rots, i, fx, fy, cx, cy, reach, pts)
            umin = max(umin, cu0)
            umax = min(umax, cu1)
            vmin = max(vmin, cv0)
            vmax = min(vmax, cv1)
            # The part of the object in front of the camera may lie outside the pixel range.
            if not (umin <= f_uhi and umax >= f_ulo and vmin <= f_vhi and vmax >= f_vlo):
                continue
            tx0 = (np.int64(math.floor(max(umin, f_ulo))) - u_lo) // TILE
            tx1 = (np.int64(math.floor(min(umax, f_uhi))) - u_lo) // TILE
            ty0 = (np.int64(math.floor(max(vmin, f_vlo))) - v_lo) // TILE
            ty1 = (np.int64(math.floor(min(vmax, f_vhi))) - v_lo) // TILE
            for ty in range(ty0, ty1 + 1):
                for tx in range(tx0, tx1 + 1):
                    t = ty * ntx + tx
                    tile_obj[tile_n[t], t] = obj
                    tile_n[t] += 1
        plain_carpet_squares(i, origins, rots, params, segs, cell_busy, a_sq, b_sq, ntx, nty, tile_n, square_ground)
        for p in range(npx):
            ui = us[i, p]
            if ui < 0:
                out[i, p] = 0
                continue
            vi = vs[i, p]
            tile = ((vi - v_lo) >> TILE_SHIFT) * ntx + ((ui - u_lo) >> TILE_SHIFT)
            nt = tile_n[tile]
            if nt < 0:  # PLAIN_TILE
                out[i, p] = C_GREEN
                continue
            u = float(ui)
            v = float(vi)
            a = a_of[ui - u_lo]
            b = b_of[vi - v_lo]
            dx = r00 + r01 * a + r02 * b
            dy = r10 + r11 * a + r12 * b
            dz = r20 + r21 * a + r22 * b
            best = inf
            colour = np.int64(params[P_BACKGROUND])
            ground = False
            # The robot hit nearest so far, the axis of the face entered and the ray in the robot's
            # frame: its colour is worked out once, after the loop, for the robot that wins (a
            # tighter loop than colouring every hit).
            hit_robot = -1
            hit_face = -1
            hit_ldx = 0.0
            hit_ldy = 0.0
            n_in = 0
            if dz < 0.0:
                best = -oz / dz
                ground = True
            for q in range(nt):
                obj = tile_obj[q, tile]
                if not inbox(bboxes, i, obj, u, v):
                    continue
                if obj == 0:
                    qx = ox - ball[0]
                    qy = oy - ball[1]
                    qz = oz - ball[2]
                    aq = dx * dx + dy * dy + dz * dz
                    bq = qx * dx + qy * dy + qz * dz
                    cq = qx * qx + qy * qy + qz * qz - br2
                    disc = bq * bq - aq * cq
                    if disc >= 0.0:
                        t = (-bq - math.sqrt(disc)) / aq
                        if t > 0.0 and t < best:
                            best = t
                            colour = C_ORANGE
                            ground = False
                            hit_robot = -1
                elif obj < o_cyl:
                    k = obj - 1
                    tn = -inf
                    tf = inf
                    hit = True
                    for ax in range(3):
                        o = ox if ax == 0 else (oy if ax == 1 else oz)
                        d = dx if ax == 0 else (dy if ax == 1 else dz)
                        lo = boxes[k, 2 * ax]
                        hi = boxes[k, 2 * ax + 1]
                        if d == 0.0:
                            if o < lo or o > hi:
                                hit = False
                        else:
                            t1 = (lo - o) / d
                            t2 = (hi - o) / d
                            if t1 > t2:
                                t1, t2 = t2, t1
                            tn = max(tn, t1)
                            tf = min(tf, t2)
                    if hit and tn <= tf and tn > 0.0 and tn < best:
                        best = tn
                        colour = box_col[k]
                        ground = False
                        hit_robot = -1
                elif obj < o_rob:
                    k = obj - o_cyl
                    qx = ox - cyls[k, 0]
                    qy = oy - cyls[k, 1]
                    aq = dx * dx + dy * dy
                    bq = qx * dx + qy * dy
                    cq = qx * qx + qy * qy - cyls[k, 2] * cyls[k, 2]
                    disc = bq * bq - aq * cq
                    if aq > 0.0 and disc >= 0.0:
                        t = (-bq - math.sqrt(disc)) / aq
                        if t > 0.0 and t < best:
                            z = oz + t * dz
                            if z >= 0.0 and z <= params[P_BEACON_Z2]:
                                best = t
                                ground = False
                                hit_robot = -1
                                if z < params[P_BEACON_Z0]:
                                    colour = cyl_cols[k, 0]
                                elif z < params[P_BEACON_Z1]:
                                    colour = cyl_cols[k, 1]
                                else:
                                    colour = cyl_cols[k, 2]
                else:
                    j = obj - o_rob
                    in_box[n_in] = j
                    n_in += 1
                    c = robots[j, 2]
                    s = robots[j, 3]
                    hl = robots[j, 4]
                    hw = robots[j, 5]
                    lox = lens_local[j, 0]
                    loy = lens_local[j, 1]
                    ldx = c * dx + s * dy
                    ldy = -s * dx + c * dy
                    tn = -inf
                    tf = inf
                    face = -1
                    hit = True
                    for ax in range(3):
                        o = lox if ax == 0 else (loy if ax == 1 else oz)
                        d = ldx if ax == 0 else (ldy if ax == 1 else dz)
                        lo = -hl if ax == 0 else (-hw if ax == 1 else 0.0)
                        hi = hl if ax == 0 else (hw if ax == 1 else rh)
                        if d == 0.0:
                            if o < lo or o > hi:
                                hit = False
                        else:
                            t1 = (lo - o) / d
                            t2 = (hi - o) / d
                            if t1 > t2:
                                t1, t2 = t2, t1
                            if t1 > tn:
                                tn = t1
                                face = ax
                            tf = min(tf, t2)
                    if hit and tn <= tf and tn > 0.0 and tn < best:
                        best = tn
                        ground = False
                        hit_robot = j
                        hit_face = face
                        hit_ldx = ldx
                        hit_ldy = ldy
            if hit_robot >= 0:
                j = hit_robot
                face = hit_face
                hl = robots[j, 4]
                hw = robots[j, 5]
                lx = lens_local[j, 0] + best * hit_ldx
                ly = lens_local[j, 1] + best * hit_ldy
                z = oz + best * dz
                if z < params[P_LEG_H]:
                    colour = C_BLACK
                elif (params[P_UNI_Z0] <= z <= params[P_UNI_Z1]
                      and ((face == 0 and abs(ly) <= params[P_UNI_FRAC] * hw)
                           or (face == 1 and abs(lx) <= params[P_UNI_FRAC] * hl))):
                    if teams[j] == 0:
                        colour = C_RED
                    elif blue_is_black(lx, ly, z, params[P_BLUE_CELL], params[P_BLUE_BLACK]):
                        colour = C_BLACK
                    else:
                        colour = C_BLUE
                else:
                    colour = C_WHITE
            if ground:
                gx = ox + best * dx
                gy = oy + best * dy
                if abs(gx) > chl or abs(gy) > chw:
                    colour = np.int64(params[P_OFF_CARPET])
                else:
                    colour = C_GREEN
                    shadow = False
                    for q in range(n_in):
                        j = in_box[q]
                        c = robots[j, 2]
                        s = robots[j, 3]
                        rx = gx - robots[j, 0]
                        ry = gy - robots[j, 1]
                        if (abs(c * rx + s * ry) <= robots[j, 4] + margin
                                and abs(-s * rx + c * ry) <= robots[j, 5] + margin):
                            shadow = True
                            break
                    if shadow:
                        colour = C_BLACK
                    else:
                        # The carpet cell of (gx, gy); a NaN point gets cell 0 and, as every
                        # test below fails for it, stays green as in the reference.
                        fcx = (gx + chl) * cell_sx
                        fcy = (gy + chw) * cell_sy
                        ix = np.int64(fcx) if 0.0 <= fcx < ncx else (ncx - 1 if fcx >= ncx else 0)
                        iy = np.int64(fcy) if 0.0 <= fcy < ncy else (ncy - 1 if fcy >= ncy else 0)
                        for q in range(nc):
                            k = cell_segs[iy, ix, q]
                            if k < 0:
                                break
                            x0 = segs[k, 0]
                            y0 = segs[k, 1]
                            x1 = segs[k, 2]
                            y1 = segs[k, 3]
                            # Exact early reject: farther than a half line width from the
                            # segment's bounding box (columns 4..7) means farther from the segment.
                            if gx < segs[k, 4] or gx > segs[k, 5] or gy < segs[k, 6] or gy > segs[k, 7]:
                                continue
                            ex = x1 - x0
                            ey = y1 - y0
                            tt = ((gx - x0) * ex + (gy - y0) * ey) / (ex * ex + ey * ey)
                            tt = min(max(tt, 0.0), 1.0)
                            qx = gx - (x0 + tt * ex)
                            qy = gy - (y0 + tt * ey)
                            if qx * qx + qy * qy <= hlw2:
                                colour = C_WHITE
                                break
                        if colour == C_GREEN and cell_circle[iy, ix]:
                            r = math.sqrt(gx * gx + gy * gy)
                            if abs(r - params[P_CIRCLE_R]) <= hlw:
                                colour = C_WHITE
            out[i, p] = colour


@njit(cache=True)
def box_corners_into(corners, k, xmin, xmax, ymin, ymax, zmin, zmax):  # pragma: no cover - compiled
    """Write the corners of an axis-aligned box to ``corners[k]``: corner ``q`` takes the upper
    x bound when bit 4 of ``q`` is set, the upper y bound for bit 2 and the upper z bound for
    bit 1, so corners one bit apart share an edge."""
    for c in range(8):
        corners[k, c, 0] = xmax if c & 4 else xmin
        corners[k, c, 1] = ymax if c & 2 else ymin
        corners[k, c, 2] = zmax if c & 1 else zmin


@njit(cache=True)
def robot_corners_into(corners, k, x, y, c, s, hl, hw, margin, height):  # pragma: no cover - compiled
    """Write to ``corners[k]`` the corners of the hull of a robot's body and its shadow: the
    footprint grown by ``margin`` on the ground, the footprint ``height`` up (heading ``c, s``).

    The corners are numbered as :func:`box_corners_into`'s (bit 4 the body-frame x sign, bit 2
    the y sign, bit 1 the top), so that corners one bit apart share an edge (the hull's faces
    are planar quadrilaterals), as :func:`front_box` needs.
    """
    for q in range(8):
        top = q & 1
        lx = (hl if top else hl + margin) * (1.0 if q & 4 else -1.0)
        ly = (hw if top else hw + margin) * (1.0 if q & 2 else -1.0)
        corners[k, q, 0] = x + c * lx - s * ly
        corners[k, q, 1] = y + s * lx + c * ly
        corners[k, q, 2] = height if top else 0.0


@njit(cache=True)
def scene_kernel(poses, pans, tilts, rolls, pitches, teams, active, has_ball, bx, by, forward, lens_height, ball_r,
                 hl, hw, margin, body_h, width, height, static_corners, params, origins, rots, robots, teams_on,
                 cam_self, ball, corners, bboxes, vis_idx, n_vis):  # pragma: no cover - compiled
    """Gather one frame's cameras, moving objects and every camera's image boxes (``imaging.build_scene``).

    Args:
        poses: ``(n, 3)`` robot poses. pans, tilts, rolls, pitches: ``(n,)`` head angles and walk
            wobble (``cmdash_team.camera.frame_angles``). teams: ``(n,)``. active: ``(n,)``
            robots on the field. has_ball, bx, by: Whether there is a ball, and where.
        forward, lens_height: The lens's mount (``CameraConfig``). ball_r: The ball's radius.
        hl, hw: Half length and width of a robot's footprint. margin: Shadow margin around it.
        body_h: Body height. width, height: Image size (pixels). (These constants are the
            ``imaging.StaticScene``'s ``frame_constants``.)
        static_corners: ``(1 + k + b, 8, 3)`` the static scene's corners (the ball's slot
            first, ignored). params: Packed parameters.
        origins, rots: ``(n, 3)`` and ``(n, 3, 3)`` output, the cameras
            (``cmdash_team.camera.frames_into``, as ``camera_frames`` gives them).
        robots: ``(m, 6)`` output, the active robots ``x, y, cos, sin, hl, hw``; teams_on:
            ``(m,)`` their teams; cam_self: ``(n,)`` each camera's row in ``robots`` (-1 when
            off the field); ball: ``(4,)`` ``x, y, z, r`` (zeros without a ball);
            corners: ``(1 + k + b + m, 8, 3)`` the objects' hulls (ball, statics, robots);
            bboxes, vis_idx, n_vis: their image boxes and each camera's list
            (:func:`project_bboxes_kernel`; no camera lists a missing ball or its own robot).
    """
    frames_into(poses, pans, tilts, rolls, pitches, forward, lens_height, origins, rots)
    m = 0
    for i in range(poses.shape[0]):
        if active[i]:
            robots[m, 0] = poses[i, 0]
            robots[m, 1] = poses[i, 1]
            robots[m, 2] = math.cos(poses[i, 2])
            robots[m, 3] = math.sin(poses[i, 2])
            robots[m, 4] = hl
            robots[m, 5] = hw
            teams_on[m] = teams[i]
            cam_self[i] = m
            m += 1
        else:
            cam_self[i] = -1
    ball[0] = bx if has_ball else 0.0
    ball[1] = by if has_ball else 0.0
    ball[2] = ball_r if has_ball else 0.0
    ball[3] = ball_r if has_ball else 0.0
    r = ball[3]
    box_corners_into(corners, 0, ball[0] - r, ball[0] + r, ball[1] - r, ball[1] + r, 0.0, 2 * r)
    o_rob = static_corners.shape[0]
    corners[1:o_rob] = static_corners[1:]
    for j in range(m):
        robot_corners_into(corners, o_rob + j, robots[j, 0], robots[j, 1], robots[j, 2], robots[j, 3], hl, hw,
                           margin, body_h)
    project_bboxes_kernel(origins, rots, corners, params, width, height, has_ball, cam_self, o_rob, bboxes,
                          vis_idx, n_vis)


@njit(cache=True)
def project_bboxes_kernel(origins, rots, corners, params, width, height, has_ball, cam_self, o_rob, bboxes,
                          vis_idx, n_vis):  # pragma: no cover - compiled
    """Image boxes of objects from their 3D bounding-box corners, and each camera's visible list.

    The compiled twin of ``imaging._project_bboxes`` (same rules: a convex object in front of the
    lens projects inside its corners' hull; straddling the lens plane -> the whole image; behind
    it -> empty), plus the per-camera list of objects whose box meets the image.

    Args:
        origins: ``(n, 3)``. rots: ``(n, 3, 3)``. corners: ``(o, 8, 3)``. params: Packed parameters.
        width, height: Image size (pixels). has_ball: Whether object 0 (the ball) exists.
        cam_self: ``(n,)`` each camera's own robot (object ``o_rob + cam_self[i]``) or -1; a
            camera lists neither its own robot nor a missing ball.
        bboxes: ``(n, o, 4)`` output. vis_idx: ``(n, o)`` output (-1 padded). n_vis: ``(n,)`` output.
    """
    n = origins.shape[0]
    o = corners.shape[0]
    fx = params[P_FX]
    fy = params[P_FY]
    cx = params[P_CX]
    cy = params[P_CY]
    big = 1e9
    pad = 2.0
    for i in range(n):
        cnt = 0
        for k in range(o):
            box = (np.inf, -np.inf, np.inf, -np.inf)
            n_front = 0
            for c in range(8):
                f, left, up = corner_in_camera(corners, k, c, rots, i, origins[i, 0], origins[i, 1], origins[i, 2])
                if f > 1e-6:
                    n_front += 1
                    box = widen_with_image_of(box, fx, fy, cx, cy, f, left, up)
            if n_front == 8:
                bboxes[i, k, 0] = box[0] - pad
                bboxes[i, k, 1] = box[1] + pad
                bboxes[i, k, 2] = box[2] - pad
                bboxes[i, k, 3] = box[3] + pad
            elif n_front > 0:
                bboxes[i, k, 0] = -big
                bboxes[i, k, 1] = big
                bboxes[i, k, 2] = -big
                bboxes[i, k, 3] = big
            else:
                bboxes[i, k, 0] = big
                bboxes[i, k, 1] = -big
                bboxes[i, k, 2] = big
                bboxes[i, k, 3] = -big
            meets = (bboxes[i, k, 0] <= width and bboxes[i, k, 1] >= -1.0
                     and bboxes[i, k, 2] <= height and bboxes[i, k, 3] >= -1.0)
            skip = (k == 0 and not has_ball) or (cam_self[i] >= 0 and k == o_rob + cam_self[i])
            if meets and not skip:
                vis_idx[i, cnt] = k
                cnt += 1
        for k in range(cnt, o):
            vis_idx[i, k] = -1
        n_vis[i] = cnt
