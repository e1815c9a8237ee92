"""Low-level vision as CMVision does it: run-length encoding and connected colour regions.

The segmented image is encoded row by row into runs of one colour; runs of the same colour
that overlap in neighbouring rows are joined (union-find, 4-connectivity) into regions, and each
region gets its colour, bounding box, centroid and area. Regions are returned sorted by colour,
then by area (largest first), which is the order the high-level detectors consume them in.

Only the colours asked for are encoded (the detectors never need green or black regions), which
keeps the work proportional to the interesting part of the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cmdash_team.field import N_COLOURS, Colour


@njit(cache=True)
def _encode_runs(image, wanted, runs):  # pragma: no cover - compiled
    """Write runs ``row, start, end (exclusive), colour`` of wanted colours; return their count."""
    h, w = image.shape
    # Most rows hold no wanted colour; a bit mask of the wanted colours finds them in one
    # vectorizable pass per row. Values of 64 and more wrap around in the mask (a row may be
    # scanned for nothing, never skipped wrongly), and wanted colours above 63 turn it off.
    mask = np.uint64(0)
    for col in range(256):
        if wanted[col]:
            mask |= np.uint64(1) << np.uint64(col) if col < 64 else ~np.uint64(0)
    n = 0
    for r in range(h):
        hit = np.uint64(0)
        for c in range(w):
            hit |= mask >> (np.uint64(image[r, c]) & np.uint64(63))
        if not hit & np.uint64(1):
            continue
        c = 0
        while c < w:
            col = image[r, c]
            s = c
            c += 1
            while c < w and image[r, c] == col:
                c += 1
            if wanted[col]:
                runs[n, 0] = r
                runs[n, 1] = s
                runs[n, 2] = c
                runs[n, 3] = col
                n += 1
    return n


@njit(cache=True)
def _find(parent, i):  # pragma: no cover - compiled
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:  # path compression keeps later finds short
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(cache=True)
def _connect(runs, n, parent):  # pragma: no cover - compiled
    """Union runs of equal colour that overlap in consecutive rows."""
    for i in range(n):
        parent[i] = i
    # Runs are ordered by row then start; walk two rows at once with two pointers.
    prev_lo = 0
    prev_hi = 0  # runs of the previous row are [prev_lo, prev_hi)
    i = 0
    while i < n:
        row = runs[i, 0]
        j = i
        while j < n and runs[j, 0] == row:
            j += 1
        if prev_hi > prev_lo and runs[prev_lo, 0] == row - 1:
            a = prev_lo
            for b in range(i, j):
                while a < prev_hi and runs[a, 2] <= runs[b, 1]:
                    a += 1
                k = a
                while k < prev_hi and runs[k, 1] < runs[b, 2]:
                    if runs[k, 3] == runs[b, 3]:
                        ra = _find(parent, k)
                        rb = _find(parent, b)
                        if ra != rb:
                            if ra < rb:
                                parent[rb] = ra
                            else:
                                parent[ra] = rb
                    k += 1
        prev_lo = i
        prev_hi = j
        i = j


@njit(cache=True)
def _stats(runs, n, parent, out):  # pragma: no cover - compiled
    """Per region: colour, area, xmin, xmax, ymin, ymax, sum x, sum y. Returns region count."""
    label = np.full(n, -1, dtype=np.int64)
    m = 0
    for i in range(n):
        r = _find(parent, i)
        if label[r] < 0:
            label[r] = m
            out[m, 0] = runs[i, 3]
            out[m, 1] = 0.0
            out[m, 2] = 1e18
            out[m, 3] = -1e18
            out[m, 4] = 1e18
            out[m, 5] = -1e18
            out[m, 6] = 0.0
            out[m, 7] = 0.0
            m += 1
        k = label[r]
        row = runs[i, 0]
        s = runs[i, 1]
        e = runs[i, 2]
        length = e - s
        out[k, 1] += length
        out[k, 2] = min(out[k, 2], s)
        out[k, 3] = max(out[k, 3], e - 1)
        out[k, 4] = min(out[k, 4], row)
        out[k, 5] = max(out[k, 5], row)
        out[k, 6] += length * (s + e - 1) / 2.0
        out[k, 7] += length * row
    return m


@njit(cache=True)
def _regions(image, wanted, runs):  # pragma: no cover - compiled
    """Encode, connect, measure and sort in one call; ``runs`` is scratch space of at least
    ``image.size`` rows of four int64 (a caller looking at many images passes one buffer to all).

    Returns ``(ints, floats)``: ``(5 k + 257,)`` colour, xmin, xmax, ymin, ymax of the ``k``
    regions one after the other, then the index of each colour's first region; ``(3, k)`` rows
    area, cx, cy (unpacked by :func:`region_arrays`).
    """
    h, w = image.shape
    if runs.shape[0] < h * w or runs.shape[1] != 4:
        raise ValueError("run buffer smaller than the image")
    n = _encode_runs(image, wanted, runs)
    parent = np.empty(n, dtype=np.int64)
    _connect(runs, n, parent)
    stats = np.empty((n, 8))
    m = _stats(runs, n, parent, stats)
    # Colour ascending, then area descending; the merge sort is stable, so equal areas keep
    # their label order (the order of their first run).
    size = h * w + 1
    key = np.empty(m, dtype=np.int64)
    for i in range(m):
        key[i] = np.int64(stats[i, 0]) * size + (size - 1 - np.int64(stats[i, 1]))
    order = np.argsort(key, kind="mergesort")
    ints = np.zeros(5 * m + 257, dtype=np.int64)
    floats = np.empty((3, m))
    b = 5 * m  # the colour bounds
    for j in range(m):
        i = order[j]
        colour = np.int64(stats[i, 0])
        ints[j] = colour
        for f in range(4):
            ints[(1 + f) * m + j] = np.int64(stats[i, 2 + f])
        area = stats[i, 1]
        safe = area if area > 0 else 1.0
        floats[0, j] = area
        floats[1, j] = stats[i, 6] / safe
        floats[2, j] = stats[i, 7] / safe
        ints[b + colour + 1] += 1
    for c in range(256):
        ints[b + c + 1] += ints[b + c]
    return ints, floats


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def region_arrays(image, wanted, runs):  # pragma: no cover - compiled
    """The regions of the colours ``wanted`` (a 256-entry table) for compiled callers: the fields
    of :class:`Regions` in its order, ``colour, area, xmin, xmax, ymin, ymax, cx, cy, bounds``
    (``runs``: scratch space, as :func:`_regions` takes it)."""
    ints, floats = _regions(image, wanted, runs)
    m = floats.shape[1]
    return (ints[:m], floats[0], ints[m:2 * m], ints[2 * m:3 * m], ints[3 * m:4 * m], ints[4 * m:5 * m],
            floats[1], floats[2], ints[5 * m:])


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def span_kernel(bounds, area, colour, min_area):  # pragma: no cover - compiled
    """:meth:`Regions.span` for compiled callers."""
    if colour < 0 or colour > 255:
        return 0, 0
    lo = bounds[colour]
    hi = bounds[colour + 1]
    end = lo
    while end < hi and area[end] >= min_area:
        end += 1
    return lo, end


@dataclass(frozen=True)
class Regions:
    """Connected regions of one image, sorted by colour and then by area (largest first).

    All attributes but ``bounds`` are ``(k,)`` arrays in image coordinates (columns x, rows y;
    inclusive bounds). ``colour`` holds :class:`~cmdash_team.field.Colour` values; the regions of
    colour ``c`` are ``bounds[c]`` up to (not including) ``bounds[c + 1]``.
    """

    colour: np.ndarray
    area: np.ndarray
    xmin: np.ndarray
    xmax: np.ndarray
    ymin: np.ndarray
    ymax: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    bounds: np.ndarray

    def __len__(self) -> int:
        return len(self.colour)

    def span(self, colour: int, min_area: float = 1.0) -> tuple[int, int]:
        """``(lo, hi)``: regions ``lo .. hi - 1`` are those of ``colour`` with at least
        ``min_area`` pixels (they are consecutive: each colour's regions are sorted by area)."""
        return span_kernel(self.bounds, self.area, int(colour), float(min_area))

    def of(self, colour: int, min_area: float = 1.0) -> np.ndarray:
        """Indices of the regions of ``colour`` with at least ``min_area`` pixels, largest first."""
        return np.arange(*self.span(colour, min_area))


#: Colours the high-level detectors look for as regions.
OBJECT_COLOURS = (Colour.ORANGE, Colour.YELLOW, Colour.SKYBLUE, Colour.PINK, Colour.RED)


def encode_runs(image: np.ndarray, colours: tuple[int, ...] | None = None) -> np.ndarray:
    """Run-length encode a segmented image.

    Args:
        image: ``(H, W)`` uint8 class map.
        colours: Colours to keep (default all).

    Returns:
        ``(R, 4)`` int64 runs ``row, start, end (exclusive), colour`` ordered by row and start.
    """
    img = _check(image)
    wanted = _wanted(colours)
    runs = np.empty((img.size, 4), dtype=np.int64)
    n = _encode_runs(img, wanted, runs)
    return runs[:n].copy()


def find_regions(image: np.ndarray, colours: tuple[int, ...] | None = OBJECT_COLOURS) -> Regions:
    """Connected regions of the given colours (see :class:`Regions`).

    Args:
        image: ``(H, W)`` uint8 class map.
        colours: Colours to find regions of (default: the detectors' object colours).
    """
    img = _check(image)
    return Regions(*region_arrays(img, _wanted(colours), np.empty((img.size, 4), dtype=np.int64)))


def _table(colours: tuple[int, ...] | None) -> np.ndarray:
    wanted = np.zeros(256, dtype=np.bool_)
    if colours is None:
        wanted[:N_COLOURS] = True
    else:
        wanted[np.asarray([int(c) for c in colours], dtype=np.int64)] = True
    wanted.flags.writeable = False
    return wanted


#: The :func:`region_arrays` table of :data:`OBJECT_COLOURS`.
OBJECT_WANTED = _table(OBJECT_COLOURS)
_UINT8 = np.dtype(np.uint8)
_WANTED: dict = {}


def _wanted(colours: tuple[int, ...] | None) -> np.ndarray:
    """Lookup table of the colours to encode (cached: the detectors ask for the same ones every frame)."""
    if colours is OBJECT_COLOURS:
        return OBJECT_WANTED
    try:
        return _WANTED[colours]
    except KeyError:
        wanted = _WANTED[colours] = _table(colours)
        return wanted
    except TypeError:  # an unhashable list of colours
        return _table(colours)


def _check(image: np.ndarray) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.ndim != 2 or image.dtype != _UINT8:
        raise ValueError(f"segmented image must be a 2-D uint8 array, got "
                         f"{getattr(image, 'shape', None)} {getattr(image, 'dtype', type(image).__name__)}")
    return image if image.flags.c_contiguous else np.ascontiguousarray(image)
