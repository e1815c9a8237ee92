"""Row bit masks of class maps, for the compiled scans.

A mask array is ``(rows, words)`` uint64: bit ``b`` of word ``j`` of row ``r`` stands for column
``64 j + b`` (bits past the last column are 0). Whole rows of samples are then tested a word at a
time: the robot detector removes field lines and finds the field horizon on them
(:mod:`cmdash_team.vision.robots`), and the line-point scan visits only the white samples next to
green ones (:mod:`cmdash_team.vision.objects`).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros

#: Bits in one mask word.
WORD_BITS = 64


@njit(cache=True)
def class_masks(img, out, white, green):  # pragma: no cover - compiled
    """Copy ``img`` to ``out`` and write, per row, bit masks of its white (2) and green (1)
    samples into ``white`` and ``green``."""
    rows, cols = img.shape
    for r in range(rows):
        for j in range(white.shape[1]):
            base = WORD_BITS * j
            w = np.uint64(0)
            g = np.uint64(0)
            for b in range(min(WORD_BITS, cols - base)):  # a loop from 0 (vectorized)
                v = img[r, base + b]
                out[r, base + b] = v
                w |= np.uint64(v == 2) << np.uint64(b)
                g |= np.uint64(v == 1) << np.uint64(b)
            white[r, j] = w
            green[r, j] = g


@njit(cache=True)
def left_set(masks, r, j):  # pragma: no cover - compiled
    """Word ``j`` of row ``r`` with bit ``b`` set where column ``64 j + b - 1`` is set (each
    column's left neighbour)."""
    m = masks[r, j] << np.uint64(1)
    if j > 0:
        m |= masks[r, j - 1] >> np.uint64(WORD_BITS - 1)
    return m


@njit(cache=True)
def right_set(masks, r, j):  # pragma: no cover - compiled
    """Word ``j`` of row ``r`` with bit ``b`` set where column ``64 j + b + 1`` is set (each
    column's right neighbour)."""
    m = masks[r, j] >> np.uint64(1)
    if j + 1 < masks.shape[1]:
        m |= masks[r, j + 1] << np.uint64(WORD_BITS - 1)
    return m


@njit(cache=True)
def lowest_bit(m):  # pragma: no cover - compiled
    """Index of the lowest set bit of a non-zero word (take it off with ``m & (m - 1)``)."""
    return np.int64(trailing_zeros(m))
