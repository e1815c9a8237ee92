"""Low-variance (systematic) resampling, for a batch of robots at once (numpy reference path).

One uniform draw per robot places ``K`` equally spaced pointers on the cumulative weights
(Thrun et al., *Probabilistic Robotics*, table 4.4). Compared with drawing ``K`` independent
samples it never loses a particle whose weight is at least ``1/K`` and costs O(N).
"""

from __future__ import annotations

import numpy as np


def low_variance_indices(weights: np.ndarray, offsets: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Indices of the particles each robot keeps.

    Args:
        weights: ``(B, N)`` normalized weights (each row sums to 1).
        offsets: ``(B,)`` uniform draws in [0, 1), one per robot.
        counts: ``(B,)`` how many particles robot ``b`` draws (``K_b <= N``); slots ``K_b..N-1`` of
            the result are filled with valid but meaningless indices, for the caller to overwrite.

    Returns:
        ``(B, N)`` int64 indices into each robot's particles, non-decreasing in the first ``K_b`` slots.
    """
    b_, n_ = weights.shape
    cum = np.cumsum(weights, axis=1)
    # Rounding can leave the last sum a hair under 1; a pointer must never fall past it.
    cum[:, -1] = 1.0
    k = np.maximum(counts, 1).astype(np.float64)
    pos = (offsets[:, None] + np.arange(n_)[None, :]) / k[:, None]
    np.minimum(pos, 1.0, out=pos)
    # Shift each row into its own interval [2b, 2b + 1] so one searchsorted serves the batch.
    shift = 2.0 * np.arange(b_)[:, None]
    flat = np.searchsorted((cum + shift).ravel(), (pos + shift).ravel(), side="right")
    idx = flat.reshape(b_, n_) - n_ * np.arange(b_)[:, None]
    return np.clip(idx, 0, n_ - 1)
