"""Ratings with confidence intervals: Elo-scale Bradley-Terry fits and a cluster bootstrap.

Why not sequential Elo: the classic Elo update depends on the order in which matches are fed to
it, and a parallel tournament finishes matches in an arbitrary order, so two identical runs
could rate differently. Why not a rating library: openskill is not installed, and the model
below is the one Elo approximates anyway. Instead, the ratings are the maximum a-posteriori fit
of the Bradley-Terry model behind Elo,

    P(i scores against j) = 1 / (1 + 10 ** ((R_j - R_i) / 400)),

to all matches at once (a draw counts half a win for each side), which depends only on the set
of results. A weak prior, ``prior_games`` virtual drawn games against an average opponent, keeps
ratings finite when a policy wins (or loses) every match, as happens often between a real team
and ``still``. Ratings are shifted so their mean is 1500: only differences mean anything.

Confidence intervals come from a bootstrap over matches, resampled by cluster and stratified by
pair: the two matches of one pair on one seed (colours swapped) share the seed's noise, so they
are resampled together, and each pair keeps its number of seeds, so every pair stays in every
replicate. The 2.5 and 97.5 percentiles of the replicate ratings give the 95 % interval. The
bootstrap draws from its own seeded ``numpy.random.Generator``, so the intervals are reproducible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Elo points per natural-log unit of strength.
ELO_PER_NAT = 400.0 / math.log(10.0)
#: Mean rating of the field.
BASE_RATING = 1500.0


@dataclass(frozen=True)
class Game:
    """One match for rating purposes.

    Attributes:
        a: Index of one player.
        b: Index of the other.
        score_a: 1 for a win of ``a``, 0.5 for a draw, 0 for a loss.
        cluster: Matches with the same cluster id are resampled together (pair and seed).
    """

    a: int
    b: int
    score_a: float
    cluster: int


@dataclass(frozen=True)
class Rating:
    """A player's rating and its bootstrap interval (Elo points).

    Attributes:
        rating: Point estimate.
        low: 2.5th percentile of the bootstrap replicates.
        high: 97.5th percentile.
        games: Matches the rating rests on.
    """

    rating: float
    low: float
    high: float
    games: int


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def fit_bradley_terry(points: np.ndarray, games: np.ndarray, prior_games: float = 1.0,
                      iterations: int = 100, tol: float = 1e-10) -> np.ndarray:
    """MAP strengths (natural-log units) of a Bradley-Terry model, batched.

    Args:
        points: ``(..., n, n)``: ``points[i, j]`` = points of ``i`` against ``j`` (wins + half draws).
        games: ``(..., n, n)`` symmetric: games between ``i`` and ``j``.
        prior_games: Virtual drawn games of each player against a strength-0 opponent.
        iterations: Newton iterations at most.
        tol: Stop when the largest step is below this.

    Returns:
        ``(..., n)`` strengths (not yet centred).
    """
    points = np.asarray(points, dtype=np.float64)
    games = np.asarray(games, dtype=np.float64)
    n = points.shape[-1]
    theta = np.zeros(points.shape[:-1])
    eye = np.eye(n)
    for _ in range(iterations):
        diff = theta[..., :, None] - theta[..., None, :]
        s = _sigmoid(diff)
        grad = (points - games * s).sum(-1) + prior_games * (0.5 - _sigmoid(theta))
        w = games * s * (1.0 - s)
        sp = _sigmoid(theta)
        # The log-posterior is concave; its Hessian is -(graph Laplacian of w) - prior on the diagonal.
        hess = w - eye * (w.sum(-1) + prior_games * sp * (1.0 - sp))[..., None, :]
        step = np.linalg.solve(hess, grad[..., None])[..., 0]
        # Newton on a logistic likelihood can overshoot far from the optimum; cap the step.
        big = np.abs(step).max(-1, keepdims=True)
        step = np.where(big > 2.0, step * 2.0 / np.maximum(big, 1e-300), step)
        theta = theta - step
        if np.abs(step).max() < tol:
            break
    return theta


def _matrices(games: Sequence[Game], n: int, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([g.a for g in games], dtype=np.intp)
    b = np.array([g.b for g in games], dtype=np.intp)
    s = np.array([g.score_a for g in games], dtype=np.float64)
    wts = np.ones((1, len(games))) if weights is None else np.atleast_2d(weights)
    B = wts.shape[0]
    pts = np.zeros((B, n, n))
    cnt = np.zeros((B, n, n))
    for k in range(len(games)):
        pts[:, a[k], b[k]] += wts[:, k] * s[k]
        pts[:, b[k], a[k]] += wts[:, k] * (1.0 - s[k])
        cnt[:, a[k], b[k]] += wts[:, k]
        cnt[:, b[k], a[k]] += wts[:, k]
    return pts, cnt


def elo_ratings(games: Sequence[Game], n: int, *, bootstrap: int = 1000, seed: int = 0,
                prior_games: float = 1.0, level: float = 0.95) -> list[Rating]:
    """Elo-scale ratings of ``n`` players with bootstrap confidence intervals.

    Args:
        games: The matches.
        n: Number of players (indices ``0..n-1``).
        bootstrap: Bootstrap replicates (0: intervals collapse onto the point estimate).
        seed: Seed of the bootstrap's Generator.
        prior_games: Strength of the prior (virtual drawn games against an average player).
        level: Coverage of the interval.

    Returns:
        One :class:`Rating` per player, in index order.
    """
    if n < 1:
        return []
    pts, cnt = _matrices(games, n)
    point = _centre(fit_bradley_terry(pts, cnt, prior_games))[0]
    played = cnt[0].sum(-1)
    if bootstrap <= 0 or not games:
        return [Rating(float(point[i]), float(point[i]), float(point[i]), int(played[i])) for i in range(n)]
    weights = cluster_bootstrap_weights(games, bootstrap, seed)
    reps = []
    # Batches bound the memory of the (B, n, n) matrices.
    for lo in range(0, bootstrap, 250):
        p_b, c_b = _matrices(games, n, weights[lo:lo + 250])
        reps.append(_centre(fit_bradley_terry(p_b, c_b, prior_games)))
    rep = np.concatenate(reps)
    q = (1.0 - level) / 2.0
    low, high = np.quantile(rep, [q, 1.0 - q], axis=0)
    return [Rating(float(point[i]), float(low[i]), float(high[i]), int(played[i])) for i in range(n)]


def _centre(theta: np.ndarray) -> np.ndarray:
    elo = theta * ELO_PER_NAT
    return BASE_RATING + elo - elo.mean(-1, keepdims=True)


def cluster_bootstrap_weights(games: Sequence[Game], replicates: int, seed: int) -> np.ndarray:
    """``(replicates, len(games))`` multiplicities of a stratified cluster bootstrap.

    Clusters (e.g. pair and seed) are drawn with replacement within their stratum (the pair of
    players), as many as the stratum has; every match of a drawn cluster counts once per draw.
    A stratum with a single cluster resamples its matches instead.
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    weights = np.zeros((replicates, len(games)))
    strata: dict[tuple[int, int], dict[int, list[int]]] = {}
    for k, g in enumerate(games):
        strata.setdefault((min(g.a, g.b), max(g.a, g.b)), {}).setdefault(g.cluster, []).append(k)
    for key in sorted(strata):
        clusters = [strata[key][c] for c in sorted(strata[key])]
        if len(clusters) == 1:
            # One seed: resampling it alone would give zero-width intervals; fall back to its
            # matches (the two sides), which at least shows how much the outcome varied.
            clusters = [[k] for k in clusters[0]]
        m = len(clusters)
        draws = rng.integers(0, m, size=(replicates, m))
        counts = np.zeros((replicates, m))
        np.add.at(counts, (np.arange(replicates)[:, None], draws), 1.0)
        for c, members in enumerate(clusters):
            weights[:, members] += counts[:, c:c + 1]
    return weights


def bootstrap_mean_ci(values: np.ndarray, replicates: int = 2000, seed: int = 0,
                      level: float = 0.95) -> tuple[float, float, float]:
    """Mean of ``values`` (one per independent unit, e.g. a seed) and its percentile bootstrap CI."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return float("nan"), float("nan"), float("nan")
    rng = np.random.Generator(np.random.PCG64(seed))
    means = v[rng.integers(0, v.size, size=(replicates, v.size))].mean(axis=1)
    q = (1.0 - level) / 2.0
    lo, hi = np.quantile(means, [q, 1.0 - q])
    return float(v.mean()), float(lo), float(hi)
