"""Compiled (numba) twins of the per-frame hot loops in ``filter.py``.

They consume the same random draws as the numpy path (from each robot's Generator, in the
same order) and perform the same arithmetic in the same order, so both paths give the same
particles up to the last bits of summation order; a test compares them. numba pays off here
because a frame for 8 robots x 100 particles is thousands of tiny array operations in numpy,
each with microseconds of dispatch overhead, while the loop itself is a few microseconds.

The kernels keep ``trig[b, i] = (cos, sin)`` of each particle's heading next to the particles,
with ``trig_ok[b]`` saying whether robot ``b``'s entries match its current particles. A heading's
cosine and sine are then computed once per frame (after the motion step, and for injected
poses) instead of three times (motion, line points, estimate); they are the same
``math.cos``/``math.sin`` of the same heading, so nothing changes but the time. Code that moves
particles outside these kernels must clear ``trig_ok`` for that robot.

The motion noise is drawn inside :func:`phase_a`, from each robot's own Generator, by numba's
implementation of ``Generator.standard_normal`` (the same ziggurat as numpy's C code, calling the
same bit generator through its C function pointers, so the streams are numpy's bit for bit). The
kernel reaches a robot's bit generator through the addresses in
:func:`cmdash_team.random_streams.bit_generator_table`.
"""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np
from numba.np.random.distributions import random_standard_normal
from numba.np.random.generator_core import next_double

# bit_generator_table is re-exported: the filter loads this module only when numba is there.
from cmdash_team.random_streams import bit_generator, bit_generator_table  # noqa: F401

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always")
def _wrap(a: float) -> float:
    """``(a + pi) % (2 pi) - pi`` with Python's float ``%``, bit for bit (see :func:`_mod_two_pi`)."""
    return _mod_two_pi(a + math.pi) - math.pi


@numba.njit(cache=True, inline="always")
def _mod_two_pi(x: float) -> float:
    """``x % (2 pi)`` exactly as Python (and numba's ``%``) computes it, without ``fmod``.

    LLVM executes a float remainder (about 9 ns) even on the branch that skips it, since it
    treats it as cheap to speculate; here the common case, ``x`` already in [0, 2 pi), returns
    at once, and the rest is reduced by exact subtractions (:func:`_fmod_positive`), which is
    what ``fmod`` computes. Zero results are +0.0 and non-finite ``x`` gives NaN, as Python's.
    """
    if 0.0 <= x < _TWO_PI:
        return x if x != 0.0 else 0.0
    if not (x - x == 0.0):  # NaN or infinity: fmod gives NaN
        return x - x
    if x >= 0.0:
        r = _fmod_positive(x, _TWO_PI)
        return r if r != 0.0 else 0.0
    r = -_fmod_positive(-x, _TWO_PI)  # fmod keeps the sign of x; Python's % moves it into [0, 2 pi)
    return r + _TWO_PI if r != 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def _fmod_positive(x: float, y: float) -> float:
    """``fmod(x, y)`` for finite ``x >= y > 0``, exactly: subtract ``y * 2**k`` from the largest ``k`` down.

    Each subtraction is exact (Sterbenz: ``x - z`` is exact for ``z <= x < 2 z``) and scaling by
    powers of two is exact, so the result is ``x - n y`` in [0, y) with no rounding, as fmod's.
    """
    z = y
    while z <= x - z:  # z * 2 <= x, without overflowing
        z *= 2.0
    while z >= y:
        if x >= z:
            x -= z
        z *= 0.5
    return x


@numba.njit(cache=True)
def _line_loglik(soa, pts, grid_codes, grid_levels, grid_par, cells, ll_out):  # pragma: no cover - compiled
    """``ll_out[i]`` = sum over the line points ``pts`` of particle ``i``'s grid log-likelihood.

    ``soa`` is ``(4, N)``: the particles' x, y and their headings' cosine and sine, one row each,
    so the inner loop over particles reads contiguous memory. A cell's value is
    ``levels[codes[ix, iy]]`` (the grid's distinct values and a small index per cell, a quarter
    of the float64 grid's memory, so fewer lookups miss the cache). Points are the outer loop so
    the particles' independent sums run side by side; each particle's sum still adds its points
    in order. For each point the cells of all particles are computed first (``cells``, ``(N,)``
    flat indices into ``codes``), a loop the compiler vectorizes, and then read.
    """
    n = ll_out.shape[0]
    n_y = grid_codes.shape[1]
    flat = grid_codes.reshape(grid_codes.size)
    stride = np.uint64(n_y)
    x_last, y_last = float(grid_codes.shape[0] - 1), float(n_y - 1)
    x0, y0, inv_res = grid_par[0], grid_par[1], grid_par[2]
    for i in range(n):
        ll_out[i] = 0.0
    for r in range(pts.shape[0]):
        px, py = pts[r, 0], pts[r, 1]
        for i in range(n):
            x, y, c, s = soa[0, i], soa[1, i], soa[2, i], soa[3, i]
            fx = x + c * px - s * py
            fy = y + s * px + c * py
            cells[i] = _cell(fx, x0, inv_res, x_last) * stride + _cell(fy, y0, inv_res, y_last)
        for i in range(n):
            ll_out[i] += grid_levels[flat[cells[i]]]


@numba.njit(cache=True, inline="always")
def _cell(v: float, origin: float, inv_res: float, last: float) -> np.uint64:
    """Grid cell of coordinate ``v``: ``floor((v - origin) * inv_res)`` clamped to ``0 .. last``.

    Clamping in floating point first and then truncating gives the same index as flooring and
    then clamping for every finite ``v`` (below 0 both give 0, from ``last`` up both give
    ``last``, in between truncation is the floor), without a floor instruction per lookup. The
    index is unsigned, so reading an array with it needs no negative-index wraparound.
    """
    return np.uint64(min(max((v - origin) * inv_res, 0.0), last))


@numba.njit(cache=True)
def _logaddexp(a: float, b: float) -> float:
    # np.logaddexp semantics (including -inf arguments) for scalars.
    if a == -np.inf:
        return b
    if b == -np.inf:
        return a
    if a > b:
        return a + math.log1p(math.exp(b - a))
    return b + math.log1p(math.exp(a - b))


@numba.njit(cache=True)
def phase_a(
    particles,
    weights,
    odom,
    bit_generators,
    motion,
    lm_rows,
    lm_off,
    positions,
    lm_par,
    pts,
    pt_off,
    grid_codes,
    grid_levels,
    grid_par,
    carpet,
    trig,
    trig_ok,
    ll_out,
    p_out,
    ess_out,
    decide_par,
    resetting,
    quality,
    n_inject,
    resample,
):  # pragma: no cover - compiled
    """Motion, clamp, likelihood, reweighting and the decisions for every robot.

    The first four are ``filter._phase_a_numpy``, the decisions ``filter._decide_numpy``
    (see :func:`_decide`). Robot ``b``'s motion noise, one standard-normal triple per particle in
    the order of ``Generator.standard_normal(out=(N, 3) array)``, comes from its Generator, whose
    addresses are ``bit_generators[b]`` (see :func:`bit_generator_table`). ``motion`` = (trans,
    rot_to_trans, rot, trans_to_rot, trans_floor, rot_floor); ``lm_par`` = (rel_std, floor,
    bearing_std, log_eps, log1m_eps); ``grid_par`` = (x0, y0, inv_res); ``grid_codes``,
    ``grid_levels`` = the line grid's ``codes`` and ``levels`` (see ``sensor_model.LineGrid``);
    ``carpet`` = (half_length, half_width); ``trig``, ``trig_ok`` as in the module docstring (read
    before the motion step, valid for every robot after it).
    """
    n_b, n = weights.shape
    soa = np.empty((4, n))
    cells = np.empty(n, dtype=np.uint64)
    for b in range(n_b):
        dx0, dy0, dth0 = odom[b, 0], odom[b, 1], odom[b, 2]
        trans = math.hypot(dx0, dy0)
        rot = abs(dth0)
        sxy = motion[0] * trans + motion[1] * rot + motion[4]
        sth = motion[2] * rot + motion[3] * trans + motion[5]
        known = trig_ok[b]
        g = bit_generator(bit_generators[b, 0], bit_generators[b, 1], bit_generators[b, 2], bit_generators[b, 3])
        for i in range(n):
            dx = dx0 + sxy * random_standard_normal(g)
            dy = dy0 + sxy * random_standard_normal(g)
            dth = dth0 + sth * random_standard_normal(g)
            th = particles[b, i, 2]
            if known:
                c, s = trig[b, i, 0], trig[b, i, 1]
            else:
                c, s = math.cos(th), math.sin(th)
            x = min(max(particles[b, i, 0] + (c * dx - s * dy), -carpet[0]), carpet[0])
            y = min(max(particles[b, i, 1] + (s * dx + c * dy), -carpet[1]), carpet[1])
            th = _wrap(th + dth)
            c, s = math.cos(th), math.sin(th)
            particles[b, i, 0], particles[b, i, 1], particles[b, i, 2] = x, y, th
            trig[b, i, 0], trig[b, i, 1] = c, s
            soa[0, i], soa[1, i], soa[2, i], soa[3, i] = x, y, c, s
        trig_ok[b] = True
        m0, m1 = lm_off[b], lm_off[b + 1]
        q0, q1 = pt_off[b], pt_off[b + 1]
        n_lm = m1 - m0
        p_out[b] = 0.0
        ess_out[b] = 0.0
        if n_lm == 0 and q1 == q0:
            continue
        _line_loglik(soa, pts[q0:q1], grid_codes, grid_levels, grid_par, cells, ll_out[b])
        p = 0.0
        mx = -np.inf
        for i in range(n):
            x, y, th = particles[b, i, 0], particles[b, i, 1], particles[b, i, 2]
            ll_lm = 0.0
            for r in range(m0, m1):
                k = int(lm_rows[r, 0])
                d_obs, b_obs = lm_rows[r, 1], lm_rows[r, 2]
                ex = positions[k, 0] - x
                ey = positions[k, 1] - y
                sig_d = lm_par[0] * d_obs + lm_par[1]
                ed = (d_obs - math.sqrt(ex * ex + ey * ey)) / sig_d
                eb = _wrap(b_obs - (math.atan2(ey, ex) - th)) / lm_par[2]
                ll_lm += _logaddexp(lm_par[3], lm_par[4] - 0.5 * (ed * ed + eb * eb))
            if n_lm > 0:
                p += weights[b, i] * math.exp(ll_lm / n_lm)
            ll = ll_lm + ll_out[b, i]
            ll_out[b, i] = ll
            mx = max(mx, ll)
        p_out[b] = p
        tot = 0.0
        for i in range(n):
            w = weights[b, i] * math.exp(ll_out[b, i] - mx)
            weights[b, i] = w
            tot += w
        if not (tot > 0.0 and math.isfinite(tot)):
            for i in range(n):
                weights[b, i] = 1.0 / n
        else:
            for i in range(n):
                weights[b, i] = weights[b, i] / tot
        sq = 0.0
        for i in range(n):
            sq += weights[b, i] * weights[b, i]
        ess_out[b] = 1.0 / sq
    _decide(lm_off, pt_off, p_out, ess_out, decide_par, resetting, n, quality, n_inject, resample)


#: The sizes of the blocks of :func:`frame`'s ``par``, in order (see :func:`frame_parameters`),
#: where each starts, and the total.
_P_SIZES = (6, 5, 3, 2, 3, 2, 2, 1, 1)
_P_MOTION, _P_LM, _P_GRID, _P_CARPET, _P_DECIDE, _P_CONF, _P_ALPHA, _P_RESETTING, _P_AUGMENTED, _P_SIZE = (
    0, *itertools.accumulate(_P_SIZES)
)


def frame_parameters(
    motion: np.ndarray,
    lm_par: np.ndarray,
    grid_par: np.ndarray,
    carpet: np.ndarray,
    decide_par: np.ndarray,
    conf_par: np.ndarray,
    alpha: np.ndarray,
    resetting: bool,
    augmented: bool,
) -> np.ndarray:
    """:func:`frame`'s ``par``: a filter's constant parameters (the arrays of :func:`phase_a`,
    :func:`_draw` and :func:`estimate` and the two method flags) in one array, since each
    argument of a compiled call costs about 0.1 us to pass."""
    blocks = (motion, lm_par, grid_par, carpet, decide_par, conf_par, alpha, [resetting], [augmented])
    sizes = tuple(len(v) for v in blocks)
    if sizes != _P_SIZES:
        raise ValueError(f"frame parameter blocks have sizes {sizes}, expected {_P_SIZES}")
    return np.concatenate(blocks, dtype=np.float64)


#: The rows of :func:`frame`'s ``numbers`` and ``flags``: the per-robot arrays of the filter's
#: attributes of these names (``filter.BatchParticleFilter`` keeps them as the rows of two arrays).
ROBOT_NUMBERS = ("_p", "_ess", "_quality", "_w_slow", "_w_fast", "_offsets", "_resultant", "_conf_exponent",
                 "_conf_factor")
ROBOT_FLAGS = ("_trig_ok", "_resample", "_avg_started")
_N_P, _N_ESS, _N_QUALITY, _N_W_SLOW, _N_W_FAST, _N_OFFSETS, _N_RESULTANT, _N_EXPONENT, _N_FACTOR = range(9)
_F_TRIG_OK, _F_RESAMPLE, _F_AVG_STARTED = range(3)


@numba.njit(cache=True)
def frame(
    particles, weights, odom, bit_generators, par, lm_rows, lm_off, positions, pts, pt_off, grid_codes, grid_levels,
    trig, ll_out, numbers, flags, n_inject, scratch, inject, mean_out, cov_out,
):  # pragma: no cover - compiled
    """A whole frame for every robot, unless a robot injects poses; returns whether the frame is done.

    :func:`phase_a`, then the random draws that follow the decisions (:func:`_draw`), then, if no
    robot injects poses, :func:`phase_b_and_estimate`. If one does (``False`` is returned), its
    poses are drawn in Python (``filter.BatchParticleFilter._draw_poses``) into ``inject``, and
    :func:`phase_b_and_estimate` finishes the frame. ``par`` is :func:`frame_parameters`;
    ``numbers`` ``(9, B)`` and ``flags`` ``(3, B)`` hold the per-robot arrays named in
    :data:`ROBOT_NUMBERS` and :data:`ROBOT_FLAGS`, one per row (each argument of a compiled call
    costs about 0.1 us to pass); the other arguments are as in those functions.
    """
    motion, lm_par, grid_par = par[_P_MOTION:_P_LM], par[_P_LM:_P_GRID], par[_P_GRID:_P_CARPET]
    carpet, decide_par, conf_par = par[_P_CARPET:_P_DECIDE], par[_P_DECIDE:_P_CONF], par[_P_CONF:_P_ALPHA]
    alpha, resetting, augmented = par[_P_ALPHA:_P_RESETTING], par[_P_RESETTING] != 0.0, par[_P_AUGMENTED] != 0.0
    p_out, ess_out, quality = numbers[_N_P], numbers[_N_ESS], numbers[_N_QUALITY]
    w_slow, w_fast, offsets = numbers[_N_W_SLOW], numbers[_N_W_FAST], numbers[_N_OFFSETS]
    resultant_out, exponent_out, factor_out = numbers[_N_RESULTANT], numbers[_N_EXPONENT], numbers[_N_FACTOR]
    trig_ok, resample, avg_started = flags[_F_TRIG_OK], flags[_F_RESAMPLE], flags[_F_AVG_STARTED]
    phase_a(particles, weights, odom, bit_generators, motion, lm_rows, lm_off, positions, lm_par, pts, pt_off,
            grid_codes, grid_levels, grid_par, carpet, trig, trig_ok, ll_out, p_out, ess_out, decide_par, resetting,
            quality, n_inject, resample)
    if _draw(bit_generators, lm_off, p_out, augmented, alpha, w_slow, w_fast, avg_started, weights.shape[1], n_inject,
             resample, offsets):
        return False
    phase_b_and_estimate(particles, weights, trig, scratch, resample, offsets, n_inject, inject, trig_ok, quality,
                         conf_par, mean_out, cov_out, resultant_out, exponent_out, factor_out)
    return True


@numba.njit(cache=True)
def scale_confidence(conf, numbers):  # pragma: no cover - compiled
    """``conf[b] = min(conf[b] * resultant[b] * factor[b], 1)`` (``filter._scale_confidence_numpy``):
    ``conf`` holds ``exp`` of each robot's confidence exponent, ``numbers`` is :func:`frame`'s.

    Multiplied in the same order, and NaN kept, as numpy's in-place products and ``np.minimum``.
    """
    for b in range(conf.shape[0]):
        c = conf[b] * numbers[_N_RESULTANT, b]
        c = c * numbers[_N_FACTOR, b]
        conf[b] = 1.0 if c > 1.0 else c


@numba.njit(cache=True)
def _draw(bit_generators, lm_off, p, augmented, alpha, w_slow, w_fast, avg_started, n, n_inject, resample,
          offsets):  # pragma: no cover - compiled
    """The draws after the decisions (``filter.BatchParticleFilter._draw_numpy``); returns whether a
    robot that resamples injects poses.

    With ``augmented`` (Augmented MCL), a robot that sees landmarks updates its likelihood
    averages ``w_slow``, ``w_fast`` (rates ``alpha`` = (slow, fast)) and flips its N injection
    coins (:func:`_augmented_injections`, N = ``n``); then every robot that resamples draws its offset.
    """
    need_poses = False
    for b in range(len(p)):
        g = bit_generator(bit_generators[b, 0], bit_generators[b, 1], bit_generators[b, 2], bit_generators[b, 3])
        if augmented and lm_off[b + 1] > lm_off[b]:
            k = _augmented_injections(g, b, p[b], alpha, w_slow, w_fast, avg_started, n)
            n_inject[b] = k
            if k > 0:
                resample[b] = True
        if resample[b]:
            offsets[b] = next_double(g)
            need_poses = need_poses or n_inject[b] > 0
    return need_poses


@numba.njit(cache=True)
def _augmented_injections(g, b, p, alpha, w_slow, w_fast, avg_started, n):  # pragma: no cover - compiled
    """Augmented MCL on robot ``b``'s landmark frame (``filter.BatchParticleFilter._augmented_injections``):
    update its averages with the likelihood ``p``, flip ``n`` coins from its bit generator ``g``,
    return how many fall below ``max(0, 1 - w_fast / w_slow)``."""
    if not avg_started[b]:
        avg_started[b] = True
        slow = fast = p
    else:
        slow = w_slow[b] + alpha[0] * (p - w_slow[b])
        fast = w_fast[b] + alpha[1] * (p - w_fast[b])
    w_slow[b], w_fast[b] = slow, fast
    ratio = 1.0 - fast / slow if slow > 0 else 0.0
    k = 0
    for _ in range(n):
        if next_double(g) < ratio:
            k += 1
    return k


@numba.njit(cache=True)
def _decide(lm_off, pt_off, p, ess, decide_par, resetting, n, quality, n_inject, resample):  # pragma: no cover
    """Per robot: update the likelihood's running mean, count the injections, decide to resample.

    ``decide_par`` = (smoothing, reset_threshold, ess_limit), ``ess_limit`` infinite when every
    frame with observations resamples; ``resetting`` says whether sensor resetting injects. A
    robot without observations keeps its quality and neither injects nor resamples. Augmented
    MCL's injections, which need random draws, are counted afterwards (:func:`_draw`).
    """
    a, threshold, ess_limit = decide_par[0], decide_par[1], decide_par[2]
    for b in range(len(p)):
        k = 0
        has_lm = lm_off[b + 1] > lm_off[b]
        if has_lm:
            q = (1.0 - a) * quality[b] + a * p[b]
            quality[b] = q
            if resetting and q < threshold:
                k = round(n * (1.0 - q / threshold))  # round half to even, as Python's round
        n_inject[b] = k
        resample[b] = (has_lm or pt_off[b + 1] > pt_off[b]) and (k > 0 or ess[b] < ess_limit)


@numba.njit(cache=True)
def phase_b(particles, weights, trig, scratch, resample, offsets, n_inject, inject):  # pragma: no cover
    """Low-variance resampling of ``N - n_inject[b]`` particles, then the injected poses.

    ``scratch`` is ``(N, 5)``: a pose and its heading's cosine and sine; ``trig`` (see the module
    docstring) is carried along with the drawn particles and computed for the injected ones.
    """
    n_b, n = weights.shape
    for b in range(n_b):
        if not resample[b]:
            continue
        k_draw = n - n_inject[b]
        kf = float(max(k_draw, 1))
        j = 0
        cum = weights[b, 0] if n > 1 else 1.0
        for k in range(k_draw):
            u = min((offsets[b] + k) / kf, 1.0)
            # Same rule as searchsorted(side="right"): first j with cum[j] > u; the last
            # cumulative weight counts as exactly 1.
            while j < n - 1 and cum <= u:
                j += 1
                cum = cum + weights[b, j] if j < n - 1 else 1.0
            scratch[k, 0] = particles[b, j, 0]
            scratch[k, 1] = particles[b, j, 1]
            scratch[k, 2] = particles[b, j, 2]
            scratch[k, 3] = trig[b, j, 0]
            scratch[k, 4] = trig[b, j, 1]
        for r in range(n - k_draw):
            th = inject[b, r, 2]
            scratch[k_draw + r, 0] = inject[b, r, 0]
            scratch[k_draw + r, 1] = inject[b, r, 1]
            scratch[k_draw + r, 2] = th
            scratch[k_draw + r, 3] = math.cos(th)
            scratch[k_draw + r, 4] = math.sin(th)
        for i in range(n):
            particles[b, i, 0] = scratch[i, 0]
            particles[b, i, 1] = scratch[i, 1]
            particles[b, i, 2] = scratch[i, 2]
            trig[b, i, 0] = scratch[i, 3]
            trig[b, i, 1] = scratch[i, 4]
            weights[b, i] = 1.0 / n


@numba.njit(cache=True)
def phase_b_and_estimate(
    particles, weights, trig, scratch, resample, offsets, n_inject, inject,
    trig_ok, quality, conf_par, mean_out, cov_out, resultant_out, exponent_out, factor_out,
):  # pragma: no cover - compiled
    """:func:`phase_b` then :func:`estimate`, in one call from Python (the frame's last kernel)."""
    phase_b(particles, weights, trig, scratch, resample, offsets, n_inject, inject)
    estimate(particles, weights, trig, trig_ok, quality, conf_par, mean_out, cov_out, resultant_out, exponent_out,
             factor_out)


@numba.njit(cache=True)
def estimate(
    particles, weights, trig, trig_ok, quality, conf_par, mean_out, cov_out, resultant_out, exponent_out, factor_out
):  # pragma: no cover - compiled
    """Weighted mean (circular in theta), covariance, heading resultant length and confidence terms per robot.

    Headings' cosines and sines come from ``trig`` where ``trig_ok`` says they are current, and
    are computed (and stored there) where not. ``conf_par`` = (pos_scale, reset_threshold);
    ``exponent_out[b]`` = ``-spread / pos_scale`` and ``factor_out[b]`` =
    ``min(1, quality[b] / reset_threshold)`` are the exponent and last factor of
    ``filter.BatchParticleFilter._confidence`` (the exponential itself stays in numpy, whose
    ``exp`` differs from libm's in the last bit).
    """
    n_b, n = weights.shape
    for b in range(n_b):
        if not trig_ok[b]:
            for i in range(n):
                trig[b, i, 0] = math.cos(particles[b, i, 2])
                trig[b, i, 1] = math.sin(particles[b, i, 2])
            trig_ok[b] = True
        sx = sy = sc = ss = 0.0
        for i in range(n):
            w = weights[b, i]
            sx += w * particles[b, i, 0]
            sy += w * particles[b, i, 1]
            sc += w * trig[b, i, 0]
            ss += w * trig[b, i, 1]
        mth = math.atan2(ss, sc)
        mean_out[b, 0], mean_out[b, 1], mean_out[b, 2] = sx, sy, mth
        resultant_out[b] = min(math.hypot(sc, ss), 1.0)
        for r in range(3):
            for c in range(3):
                cov_out[b, r, c] = 0.0
        for i in range(n):
            w = weights[b, i]
            e0 = particles[b, i, 0] - sx
            e1 = particles[b, i, 1] - sy
            e2 = _wrap(particles[b, i, 2] - mth)
            cov_out[b, 0, 0] += w * e0 * e0
            cov_out[b, 0, 1] += w * e0 * e1
            cov_out[b, 0, 2] += w * e0 * e2
            cov_out[b, 1, 1] += w * e1 * e1
            cov_out[b, 1, 2] += w * e1 * e2
            cov_out[b, 2, 2] += w * e2 * e2
        cov_out[b, 1, 0] = cov_out[b, 0, 1]
        cov_out[b, 2, 0] = cov_out[b, 0, 2]
        cov_out[b, 2, 1] = cov_out[b, 1, 2]
        spread = math.sqrt(max(cov_out[b, 0, 0] + cov_out[b, 1, 1], 0.0))
        exponent_out[b] = -spread / conf_par[0]
        factor_out[b] = min(1.0, quality[b] / conf_par[1])


#: :func:`pack_frame`'s results: packed; a bad value or shape somewhere; ``lm_out`` too short.
PACKED, BAD_VALUE, NO_ROOM = 0, 1, 2

_PLAIN_ROWS = numba.types.Array(numba.types.float64, 2, "C")
_STRIDED_ROWS = numba.types.Array(numba.types.float64, 2, "A")  # contiguous or not (e.g. views of wider rows)
_OFFSETS = numba.types.Array(numba.types.int64, 1, "C")


def prepare_pack_frame(n_robots: int) -> None:
    """Compile :func:`pack_frame` for B = ``n_robots`` robots' rows, and let it compile nothing else.

    It is compiled for rows that are plain float64 arrays (aligned, writeable, contiguous or
    strided), so numba's own argument check does what a Python check per array would cost: called
    with anything else (another dtype or dimension, a list, a wrong number of robots) it raises
    ``TypeError`` at once instead of compiling a specialization for it (or failing to, seconds
    later, for a tuple of mixed array types).
    """
    rows = numba.types.UniTuple(_STRIDED_ROWS, int(n_robots))
    sig = (_PLAIN_ROWS, rows, rows, numba.types.int64, numba.types.int64, _PLAIN_ROWS, _OFFSETS, _PLAIN_ROWS,
           _OFFSETS)
    if sig in pack_frame.overloads:
        return
    pack_frame.disable_compile(False)
    try:
        pack_frame.compile(sig)
    finally:
        pack_frame.disable_compile(True)


@numba.njit(cache=True)
def pack_frame(odom, lm_rows, pt_rows, n_ids, max_pts, lm_out, lm_off, pt_out, pt_off):  # pragma: no cover
    """Check a frame's values and pack its percepts for :func:`phase_a`; returns :data:`PACKED` or why not.

    The compiled twin of ``sensor_model.pack_rows`` plus the odometry's shape and finiteness
    check: ``odom`` must be ``(B, 3)`` and finite; ``lm_rows``/``pt_rows`` are B arrays each, of widths 3
    and 2. Landmark rows need a finite bearing, a distance >= 0 and an integral id in
    ``0 .. n_ids - 1``; every robot's line points are subsampled with the stride
    ``ceil(P / max_pts)`` and the kept ones must be finite. Rows are written to ``lm_out`` and
    ``pt_out`` (at least ``B * max_pts`` rows) with their CSR offsets ``lm_off``, ``pt_off``
    (``(B + 1,)``); :data:`NO_ROOM` when ``lm_out`` has fewer rows than the frame's landmarks.
    Unless :data:`PACKED` is returned, the outputs are meaningless. See
    :func:`prepare_pack_frame` for the argument types.
    """
    if odom.shape[0] != len(lm_rows) or odom.shape[1] != 3:
        return BAD_VALUE
    for b in range(odom.shape[0]):
        for j in range(3):
            if not math.isfinite(odom[b, j]):
                return BAD_VALUE
    for b in range(len(lm_rows)):
        if lm_rows[b].shape[1] != 3 or pt_rows[b].shape[1] != 2:
            return BAD_VALUE
    n_lm = n_pt = 0
    lm_off[0] = pt_off[0] = 0
    for b in range(len(lm_rows)):
        lm = lm_rows[b]
        for r in range(lm.shape[0]):
            k, d, bearing = lm[r, 0], lm[r, 1], lm[r, 2]
            if not (0.0 <= k < n_ids and math.floor(k) == k and d >= 0.0 and math.isfinite(d)
                    and math.isfinite(bearing)):
                return BAD_VALUE
            if n_lm == lm_out.shape[0]:
                return NO_ROOM
            lm_out[n_lm, 0], lm_out[n_lm, 1], lm_out[n_lm, 2] = k, d, bearing
            n_lm += 1
        lm_off[b + 1] = n_lm
        pt = pt_rows[b]
        k_pts, step = pt.shape[0], 1
        if max_pts == 0:
            k_pts = 0
        elif k_pts > max_pts:
            step = -(-k_pts // max_pts)
        for r in range(0, k_pts, step):
            x, y = pt[r, 0], pt[r, 1]
            if not (math.isfinite(x) and math.isfinite(y)):
                return BAD_VALUE
            pt_out[n_pt, 0], pt_out[n_pt, 1] = x, y
            n_pt += 1
        pt_off[b + 1] = n_pt
    return PACKED
