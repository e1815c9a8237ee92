"""Compiled kernels of the world model: one call per frame updates the robot models and the ball
filters of every world model of a batch (section 4.1, 4.2 and the ball model).

The state lives in the arrays of :class:`cmdash_team.world_model.store.WorldArrays`, one row per
world model: a table of robot models (columns ``M_*``) with their position-history ring buffers,
the ball filter (columns ``B_*``), counters (``C_*``) and the parameters taken from each
world model's configuration (``P_*``). The Python classes (:class:`RobotModel`,
:class:`BallModel`, :class:`WorldModel`) are views that read these arrays.

The kernels repeat the float operations of the reference formulas in the same order, so results
do not depend on whether a quantity is computed here or read back in Python. Two of CPython's own
float functions, which differ from the C library's, are written out here: :func:`py_hypot`
(CPython 3.11's ``math.hypot``) and :func:`py_remainder` (``math.remainder``); and Python's
``x ** 2`` is the C library's ``pow``, which is not always ``x * x``, so :func:`py_square` calls
``pow`` with an exponent the compiler cannot fold.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cmdash_team.messaging.message import pack_numbers

# -- robot-model table columns -----------------------------------------------------------------------
M_X, M_Y, M_TTL, M_LAST_SEEN, M_CREATED, M_AGE, M_IN_VIEW, M_RED, M_BLUE, M_TEAM, M_FRAME, M_ID = range(12)
# History bookkeeping: ring head and length, time origin and the running sums of the fit.
M_HEAD, M_N, M_T0, M_ST, M_SX, M_SY, M_STT, M_STX, M_STY = range(12, 21)
N_MODEL_FIELDS = 21

# -- ball-filter columns -------------------------------------------------------------------------------
# Mean, covariance (position, cross, velocity; shared by both axes), filter time, last sighting and
# its filtered position, and the flags (stored as 0.0 / 1.0) and the missed-in-view count.
B_X, B_Y, B_VX, B_VY, B_PP, B_PV, B_VV, B_TIME, B_LAST_SEEN, B_LAST_X, B_LAST_Y, B_VALID, B_SEEN, B_MISSED = range(14)
N_BALL_FIELDS = 14

# -- counters ------------------------------------------------------------------------------------------
C_COUNT, C_FRAME, C_NEXT_ID, C_MATES = range(4)
N_COUNTERS = 4

# -- teammates' latest messages (one row per sender, in the order they were first heard) ------------------
(MS_SENDER, MS_TIME, MS_X, MS_Y, MS_THETA, MS_CONFIDENCE, MS_ROLE, MS_INTENT, MS_HAS_BALL, MS_BALL_X, MS_BALL_Y,
 MS_BALL_VX, MS_BALL_VY, MS_BALL_AGE, MS_BALL_STD) = range(15)
N_MESSAGE_FIELDS = 15

# -- parameters ----------------------------------------------------------------------------------------
(P_TTL, P_TIMEOUT, P_MATCH2, P_TOL, P_GAIN, P_OFFSET, P_HISTORY, P_GAP, P_MIN_SAMPLES, P_APEX, P_TAN_HALF,
 P_RANGE_MIN, P_RANGE, P_BALL_RANGE, P_BALL_LOST, P_BALL_TIMEOUT, P_DECELERATION, P_Q, P_MEAS_SIGMA,
 P_MEAS_SIGMA_PER_M, P_INITIAL_VV, P_GATE2, P_POSE_SIGMA, P_RADIUS2, P_SIMPLE, P_TWO, P_RECENT, P_MATE_MAX_AGE,
 P_REPORT_GROWTH) = range(29)
N_PARAMS = 29

# -- per-frame input columns -------------------------------------------------------------------------
F_TIME, F_X, F_Y, F_THETA, F_CONFIDENCE, F_PAN, F_HAS_BALL, F_BALL_DISTANCE, F_BALL_BEARING = range(9)
N_FRAME_FIELDS = 9
# An input row of update_world_models: the state row, its detections' range, the row of its pose
# estimate and confidence, then the rest of its frame (head pan and ball percept, as F_PAN on).
I_SLOT, I_DET_START, I_DET_STOP, I_POSE, I_PAN, I_HAS_BALL, I_BALL_DISTANCE, I_BALL_BEARING = range(8)
N_INPUT_FIELDS = 8
#: What update_world_models returns when it has run every input; for a bad input it returns
#: ``bad_input(input, reason)`` with one of the reasons below (see :func:`bad_input_of`).
DONE = -1
TIME_BACKWARDS, POSE_NOT_FINITE = 0, 1
_N_REASONS = 2

TEAM_UNKNOWN_ = -1  # the percept code for an undecided team colour (cmdash_team.vision.percepts)
TEAM_RED_ = 0
TEAM_BLUE_ = 1
_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's split of a double into two 26-bit halves


# -- CPython's float functions ---------------------------------------------------------------------------
@njit(cache=True)
def py_hypot(x: float, y: float) -> float:  # pragma: no cover - compiled
    """CPython 3.11's ``math.hypot(x, y)`` (its ``vector_norm``), bit for bit, for finite normal inputs."""
    ax, ay = abs(x), abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    mx = ax if ax > ay else ay
    if mx == 0.0:
        return mx
    e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2, frac3 = 1.0, 0.0, 0.0, 0.0
    for v in (ax, ay):
        v *= scale
        t = v * _SPLIT
        hi = t - (t - v)
        lo = v - hi
        v = hi * hi
        old = csum
        csum += v
        frac1 += (old - csum) + v
        v = 2.0 * hi * lo
        old = csum
        csum += v
        frac2 += (old - csum) + v
        frac3 += lo * lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2 + frac3))
    t = h * _SPLIT
    hi = t - (t - h)
    lo = h - hi
    v = -hi * hi
    old = csum
    csum += v
    frac1 += (old - csum) + v
    v = -2.0 * hi * lo
    old = csum
    csum += v
    frac2 += (old - csum) + v
    v = -lo * lo
    old = csum
    csum += v
    frac3 += (old - csum) + v
    v = csum - 1.0 + (frac1 + frac2 + frac3)
    return (h + v / (2.0 * h)) / scale


@njit(cache=True)
def py_remainder(x: float, y: float) -> float:  # pragma: no cover - compiled
    """CPython's ``math.remainder(x, y)`` (IEEE remainder), bit for bit, for finite ``x`` and ``y != 0``."""
    absx, absy = abs(x), abs(y)
    m = np.fmod(absx, absy)
    c = absy - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:
        r = m - 2.0 * np.fmod(0.5 * (absx - m), absy)
    return math.copysign(1.0, x) * r


@njit(cache=True)
def py_square(x: float, two: float) -> float:  # pragma: no cover - compiled
    """Python's ``x ** 2``: the C library's ``pow(|x|, 2.0)``; ``two`` must be 2.0, passed at run time."""
    return abs(x) ** two


# -- geometry ------------------------------------------------------------------------------------------
@njit(cache=True)
def roll(x: float, y: float, vx: float, vy: float, dt: float,
         deceleration: float) -> tuple[float, float, float, float]:  # pragma: no cover - compiled
    """Carry a rolling ball forward by ``dt`` under constant rolling deceleration.

    Args:
        x, y: Position (m).
        vx, vy: Velocity (m/s).
        dt: Time to roll (s, >= 0).
        deceleration: Rolling deceleration (m/s^2); the ball stops rather than reverses.

    Returns:
        ``(x, y, vx, vy)`` after ``dt``.
    """
    speed = py_hypot(vx, vy)
    if speed == 0.0 or dt <= 0.0:
        return x, y, vx, vy
    if deceleration <= 0.0:
        return x + vx * dt, y + vy * dt, vx, vy
    if speed > deceleration * dt:
        # Distance along the motion is speed*dt - a*dt^2/2; s is that over speed.
        s = dt - 0.5 * deceleration * dt * dt / speed
        k = 1.0 - deceleration * dt / speed
    else:
        s = 0.5 * speed / deceleration  # stops after speed/a, having covered speed^2 / (2a)
        k = 0.0
    return x + vx * s, y + vy * s, vx * k, vy * k


@njit(cache=True)
def in_wedge(apex_x: float, apex_y: float, cos_yaw: float, sin_yaw: float, tan_half: float, px: float, py: float,
             range_min: float, range_max: float) -> bool:  # pragma: no cover - compiled
    """Whether field point ``(px, py)`` lies in the view wedge between the two distances from its apex (m)."""
    dx, dy = px - apex_x, py - apex_y
    ahead = dx * cos_yaw + dy * sin_yaw
    if ahead <= 0.0:
        return False
    side = dy * cos_yaw - dx * sin_yaw
    d2 = dx * dx + dy * dy
    return abs(side) <= ahead * tan_half and range_min * range_min <= d2 <= range_max * range_max


# -- robot models ----------------------------------------------------------------------------------------
@njit(cache=True)
def fit_line(m: np.ndarray,
             min_samples: float) -> tuple[bool, float, float, float, float]:  # pragma: no cover - compiled
    """Least-squares lines of one model's history: ``(ok, ax, bx, ay, by)`` against t - t0.

    ``ok`` is False with fewer than ``min_samples`` positions or all of them at (nearly) one time.
    """
    n = m[M_N]
    if n < min_samples:
        return False, 0.0, 0.0, 0.0, 0.0
    st = m[M_ST]
    den = n * m[M_STT] - st * st
    if den <= 1e-12 * n * n:  # all samples at (nearly) one time: no slope
        return False, 0.0, 0.0, 0.0, 0.0
    bx = (n * m[M_STX] - st * m[M_SX]) / den
    by = (n * m[M_STY] - st * m[M_SY]) / den
    return True, (m[M_SX] - bx * st) / n, bx, (m[M_SY] - by * st) / n, by


#: Columns of :func:`model_values`' rows (readers may unpack a row in this order).
V_X, V_Y, V_HAS_VELOCITY, V_VX, V_VY, V_TEAM, V_AGE, V_ID = range(8)
N_VALUE_FIELDS = 8


@njit(cache=True)
def model_values(models: np.ndarray, count: int,
                 min_samples: float) -> np.ndarray:  # pragma: no cover - compiled
    """``(count, N_VALUE_FIELDS)`` what readers take of the first ``count`` models of one table.

    Columns ``V_*``: position (m), whether there is a velocity (only in view, as ``RobotModel.velocity``),
    the velocity (m/s, 0 without one), team, age (s) and id.
    """
    out = np.zeros((count, N_VALUE_FIELDS))
    for j in range(count):
        m = models[j]
        out[j, V_X], out[j, V_Y], out[j, V_TEAM], out[j, V_AGE], out[j, V_ID] = (
            m[M_X], m[M_Y], m[M_TEAM], m[M_AGE], m[M_ID])
        if m[M_IN_VIEW] != 0.0:
            ok, _, bx, _, by = fit_line(m, min_samples)
            if ok:
                out[j, V_HAS_VELOCITY], out[j, V_VX], out[j, V_VY] = 1.0, bx, by
    return out


@njit(cache=True)
def pack_message(models: np.ndarray, balls: np.ndarray, frames: np.ndarray, k: int, count: int, min_samples: float,
                 max_robots: int, theta: float, sender: int, role: int, intent: int, n_comm: int,
                 out: bytearray) -> bool:  # pragma: no cover - compiled
    """Pack a team message from row ``k`` of a batch's world models into ``out`` (``messaging.pack_numbers``);
    False if a value is not encodable.

    The header holds row ``k``'s latest frame's time, confidence and pose ``x``, ``y`` (from
    ``frames``) with the wrapped heading ``theta``, and the ids ``sender``, ``role`` and
    ``intent``; the numbers packed are in ``messaging.pack_numbers``' order: the header's reals,
    the ball (its position, velocity, age and std) when row ``k``'s ball is valid, then the
    ``max_robots`` freshest of its first ``count`` models (stable order by age, as
    ``WorldModel.to_message``): position, velocity (only in view, else 0) and age; then the ids,
    and each robot's team and velocity flag.
    """
    models, ball = models[k], balls[k]
    values = model_values(models, count, min_samples)
    order = np.argsort(values[:, V_AGE], kind="mergesort")[:max_robots]
    n = len(order)
    has_ball = ball[B_VALID] != 0.0
    n_reals = 5 + (6 if has_ball else 0) + 5 * n
    numbers = np.empty(n_reals + 3 + 2 * n)
    frame = frames[k]
    numbers[0], numbers[1], numbers[2] = frame[F_TIME], frame[F_CONFIDENCE], frame[F_X]
    numbers[3], numbers[4] = frame[F_Y], theta
    at = 5
    if has_ball:
        numbers[at], numbers[at + 1], numbers[at + 2], numbers[at + 3] = ball[B_X], ball[B_Y], ball[B_VX], ball[B_VY]
        numbers[at + 4], numbers[at + 5] = ball[B_TIME] - ball[B_LAST_SEEN], math.sqrt(ball[B_PP])
        at += 6
    for j in order:
        numbers[at], numbers[at + 1], numbers[at + 2] = values[j, V_X], values[j, V_Y], values[j, V_VX]
        numbers[at + 3], numbers[at + 4] = values[j, V_VY], values[j, V_AGE]
        at += 5
    numbers[at], numbers[at + 1], numbers[at + 2] = sender, role, intent
    at += 3
    for j in order:
        numbers[at], numbers[at + 1] = values[j, V_TEAM], values[j, V_HAS_VELOCITY]
        at += 2
    return pack_numbers(numbers, has_ball, n, n_comm, out)


@njit(cache=True)
def _clear_history(m: np.ndarray) -> None:  # pragma: no cover - compiled
    m[M_HEAD] = m[M_N] = 0.0
    m[M_T0] = m[M_ST] = m[M_SX] = m[M_SY] = m[M_STT] = m[M_STX] = m[M_STY] = 0.0


@njit(cache=True)
def _rebase(m: np.ndarray, h: np.ndarray, cap: int) -> None:  # pragma: no cover - compiled
    # Once per buffer length: recompute the sums exactly, relative to the oldest sample, so that
    # neither rounding drift nor the size of t - t0 grows over a long game.
    t0 = h[int(m[M_HEAD]) % cap, 0]
    st = sx = sy = stt = stx = sty = 0.0
    for i in range(cap):
        t = h[i, 0] - t0
        x, y = h[i, 1], h[i, 2]
        st += t
        sx += x
        sy += y
        stt += t * t
        stx += t * x
        sty += t * y
    m[M_T0], m[M_ST], m[M_SX], m[M_SY], m[M_STT], m[M_STX], m[M_STY] = t0, st, sx, sy, stt, stx, sty


@njit(cache=True)
def _add_sample(m: np.ndarray, h: np.ndarray, cap: int, t: float, x: float,
                y: float) -> None:  # pragma: no cover - compiled
    """Append one position to a model's ring buffer, keeping the fit's running sums."""
    if m[M_N] == 0.0:
        m[M_T0] = t
    head = int(m[M_HEAD])
    t0 = m[M_T0]
    tr = t - t0
    if m[M_N] == cap:  # overwrite the oldest sample: take it out of the sums
        ot = h[head, 0] - t0
        ox, oy = h[head, 1], h[head, 2]
        m[M_ST] -= ot
        m[M_SX] -= ox
        m[M_SY] -= oy
        m[M_STT] -= ot * ot
        m[M_STX] -= ot * ox
        m[M_STY] -= ot * oy
    else:
        m[M_N] += 1.0
    h[head, 0], h[head, 1], h[head, 2] = t, x, y
    m[M_ST] += tr
    m[M_SX] += x
    m[M_SY] += y
    m[M_STT] += tr * tr
    m[M_STX] += tr * x
    m[M_STY] += tr * y
    head = (head + 1) % cap
    m[M_HEAD] = head
    if head == 0 and m[M_N] == cap:
        _rebase(m, h, cap)


@njit(cache=True)
def _count_colour(m: np.ndarray, team: int) -> None:  # pragma: no cover - compiled
    """Count one detection's team colour (unknown counts for neither) into the model's majority."""
    if team == TEAM_RED_:
        m[M_RED] += 1.0
    elif team == TEAM_BLUE_:
        m[M_BLUE] += 1.0
    else:
        return
    red, blue = m[M_RED], m[M_BLUE]
    m[M_TEAM] = TEAM_RED_ if red > blue else TEAM_BLUE_ if blue > red else TEAM_UNKNOWN_


@njit(cache=True)
def _new_model(p: np.ndarray, models: np.ndarray, hist: np.ndarray, counts: np.ndarray, time: float, x: float,
               y: float, team: int) -> None:  # pragma: no cover - compiled
    """Append a model started by one detection (the caller has made room)."""
    j = counts[C_COUNT]
    counts[C_COUNT] = j + 1
    m = models[j]
    m[:] = 0.0
    m[M_ID] = counts[C_NEXT_ID]
    counts[C_NEXT_ID] += 1
    m[M_X], m[M_Y] = x, y
    m[M_TTL] = p[P_TTL]
    m[M_CREATED] = m[M_LAST_SEEN] = time
    m[M_IN_VIEW] = 1.0
    m[M_TEAM] = TEAM_UNKNOWN_
    _count_colour(m, team)
    m[M_FRAME] = counts[C_FRAME]
    _add_sample(m, hist[j], int(p[P_HISTORY]), time, x, y)


@njit(cache=True)
def _best_match(p: np.ndarray, models: np.ndarray, count: int, frame: float, dx: float, dy: float,
                dteam: int) -> tuple[int, float, int]:  # pragma: no cover - compiled
    """The report's rule: the first candidate is the best until another fits strictly better.

    Returns the index of the best model not yet matched this frame (-1 if none), its distance (m)
    and its colour fit.
    """
    match2, tol = p[P_MATCH2], p[P_TOL]
    best, best_d, best_c = -1, 0.0, 0
    for j in range(count):
        m = models[j]
        if m[M_FRAME] == frame:  # already took a detection this frame
            continue
        ex, ey = m[M_X] - dx, m[M_Y] - dy
        d2 = ex * ex + ey * ey
        if d2 >= match2:
            continue
        d = math.sqrt(d2)
        # Colour fit: 2 if the team colours agree, 1 if either is unknown, 0 if they conflict.
        mteam = int(m[M_TEAM])
        c = 1 if dteam == TEAM_UNKNOWN_ or mteam == TEAM_UNKNOWN_ else 2 if dteam == mteam else 0
        if (best < 0 or c > best_c
                or (c == best_c and (d < best_d - tol or (d <= best_d + tol and m[M_N] > models[best, M_N])))):
            best, best_d, best_c = j, d, c
    return best, best_d, best_c


@njit(cache=True)
def _fit_order(p: np.ndarray, models: np.ndarray, count: int, frame: float,
               det: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Detections that fit their best model best first (colour, then distance); a stable sort."""
    nd = det.shape[0]
    k1 = np.empty(nd, np.int64)
    k2 = np.empty(nd)
    for i in range(nd):
        j, d, c = _best_match(p, models, count, frame, det[i, 0], det[i, 1], int(det[i, 2]))
        if j < 0:
            k1[i], k2[i] = 1, 0.0
        else:
            k1[i], k2[i] = -c, d
    order = np.arange(nd)
    for i in range(1, nd):  # insertion sort: moves an item only past strictly greater keys
        o = order[i]
        a, b = k1[o], k2[o]
        q = i - 1
        while q >= 0 and (k1[order[q]] > a or (k1[order[q]] == a and k2[order[q]] > b)):
            order[q + 1] = order[q]
            q -= 1
        order[q + 1] = o
    return order


@njit(cache=True)
def _move(models: np.ndarray, hist: np.ndarray, src: int, dst: int) -> None:  # pragma: no cover - compiled
    """Copy model ``src`` (and its history) to slot ``dst``: compacting a table in place, keeping the order."""
    if src != dst:
        models[dst] = models[src]
        hist[dst] = hist[src]


@njit(cache=True)
def _match_detection(p: np.ndarray, models: np.ndarray, hist: np.ndarray, counts: np.ndarray, time: float,
                     frame: float, dx: float, dy: float, dteam: int) -> None:  # pragma: no cover - compiled
    """Fold one detection into its best model, or start a new model with it."""
    j = _best_match(p, models, counts[C_COUNT], frame, dx, dy, dteam)[0]
    if j < 0:
        _new_model(p, models, hist, counts, time, dx, dy, dteam)
        return
    m = models[j]
    g = p[P_GAIN]
    m[M_X] += g * (dx - m[M_X])
    m[M_Y] += g * (dy - m[M_Y])
    if time - m[M_LAST_SEEN] > p[P_GAP]:
        _clear_history(m)
    _add_sample(m, hist[j], int(p[P_HISTORY]), time, dx, dy)
    m[M_LAST_SEEN] = time
    m[M_TTL] = p[P_TTL]
    m[M_FRAME] = frame
    _count_colour(m, dteam)


@njit(cache=True)
def _update_tracking(p: np.ndarray, models: np.ndarray, hist: np.ndarray, counts: np.ndarray, time: float,
                     det: np.ndarray, view: tuple) -> None:  # pragma: no cover - compiled
    frame = float(counts[C_FRAME])
    nd = det.shape[0]
    if nd > 1 and counts[C_COUNT] > 0:
        # Detections that fit their best model best go first (colour, then distance), so a stray
        # detection (a false positive near a tracked robot) cannot take the model from the
        # detection that belongs to it and push the real robot into a duplicate model.
        for i in _fit_order(p, models, counts[C_COUNT], frame, det):
            _match_detection(p, models, hist, counts, time, frame, det[i, 0], det[i, 1], int(det[i, 2]))
    else:
        for i in range(nd):
            _match_detection(p, models, hist, counts, time, frame, det[i, 0], det[i, 1], int(det[i, 2]))
    # Age the models and expire those out of lives or time (compacting the table as it goes).
    ax, ay, c, s, tan_half = view
    rmin, rmax, timeout = p[P_RANGE_MIN], p[P_RANGE], p[P_TIMEOUT]
    w = 0
    for j in range(counts[C_COUNT]):
        m = models[j]
        if m[M_FRAME] == frame:
            m[M_IN_VIEW] = 1.0
            m[M_AGE] = 0.0
        else:
            m[M_AGE] = time - m[M_LAST_SEEN]
            inside = in_wedge(ax, ay, c, s, tan_half, m[M_X], m[M_Y], rmin, rmax)
            m[M_IN_VIEW] = 1.0 if inside else 0.0
            if inside:
                m[M_TTL] -= 1.0
            if m[M_TTL] <= 0.0 or m[M_AGE] > timeout:
                continue
        _move(models, hist, j, w)
        w += 1
    counts[C_COUNT] = w


@njit(cache=True)
def _update_simple(p: np.ndarray, models: np.ndarray, hist: np.ndarray, counts: np.ndarray, time: float,
                   det: np.ndarray, view: tuple) -> None:  # pragma: no cover - compiled
    ax, ay, c, s, tan_half = view
    match2, rmin, rmax, two = p[P_MATCH2], p[P_RANGE_MIN], p[P_RANGE], p[P_TWO]
    nd = det.shape[0]
    w = 0
    for j in range(counts[C_COUNT]):
        m = models[j]
        # In view: cleared. Also any model a detection lands on (a detection beyond the nominal
        # range, say), since the detection replaces it; otherwise it would become a duplicate.
        if in_wedge(ax, ay, c, s, tan_half, m[M_X], m[M_Y], rmin, rmax):
            continue
        replaced = False
        for i in range(nd):
            if py_square(m[M_X] - det[i, 0], two) + py_square(m[M_Y] - det[i, 1], two) < match2:
                replaced = True
                break
        m[M_IN_VIEW] = 0.0
        m[M_AGE] = time - m[M_LAST_SEEN]
        if replaced or m[M_AGE] > p[P_TIMEOUT]:
            continue
        _move(models, hist, j, w)
        w += 1
    counts[C_COUNT] = w
    for i in range(nd):
        _new_model(p, models, hist, counts, time, det[i, 0], det[i, 1], int(det[i, 2]))


# -- the ball ------------------------------------------------------------------------------------------
@njit(cache=True)
def ball_predict(p: np.ndarray, b: np.ndarray, time: float) -> None:  # pragma: no cover - compiled
    """Advance the ball estimate to ``time`` (s): friction on the mean, constant-velocity spread.

    The covariance uses the constant-velocity model even after friction has stopped the mean,
    so a resting ball's velocity stays open to the next kick instead of becoming certain.
    """
    dt = time - b[B_TIME]
    b[B_TIME] = time
    if b[B_VALID] == 0.0 or dt <= 0.0:
        return
    b[B_X], b[B_Y], b[B_VX], b[B_VY] = roll(b[B_X], b[B_Y], b[B_VX], b[B_VY], dt, p[P_DECELERATION])
    q, pv, vv = p[P_Q], b[B_PV], b[B_VV]
    dt2 = dt * dt
    b[B_PP] += 2.0 * dt * pv + dt2 * vv + 0.25 * q * dt2 * dt2
    b[B_PV] = pv + dt * vv + 0.5 * q * dt2 * dt
    b[B_VV] = vv + q * dt2


@njit(cache=True)
def ball_measure(p: np.ndarray, b: np.ndarray, zx: float, zy: float,
                 variance: float) -> None:  # pragma: no cover - compiled
    """Fuse one field-frame position measurement (m) of per-axis ``variance`` (m^2).

    Predict to the measurement's time first. A measurement beyond the gate (a kick the model could
    not follow, or a jump of the robot's own pose) restarts the track.
    """
    ix, iy = zx - b[B_X], zy - b[B_Y]
    s = b[B_PP] + variance
    if b[B_VALID] == 0.0 or (ix * ix + iy * iy) > p[P_GATE2] * s:
        b[B_X], b[B_Y], b[B_VX], b[B_VY] = zx, zy, 0.0, 0.0
        b[B_PP], b[B_PV], b[B_VV] = variance, 0.0, p[P_INITIAL_VV]
    else:
        kp, kv = b[B_PP] / s, b[B_PV] / s
        b[B_X] += kp * ix
        b[B_Y] += kp * iy
        b[B_VX] += kv * ix
        b[B_VY] += kv * iy
        b[B_VV] -= kv * b[B_PV]
        b[B_PV] *= 1.0 - kp
        b[B_PP] *= 1.0 - kp
    b[B_VALID] = 1.0
    b[B_SEEN] = 1.0
    b[B_MISSED] = 0.0
    b[B_LAST_SEEN] = b[B_TIME]
    b[B_LAST_X], b[B_LAST_Y] = b[B_X], b[B_Y]


@njit(cache=True)
def ball_occluder(p: np.ndarray, b: np.ndarray, models: np.ndarray,
                  count: int) -> int:  # pragma: no cover - compiled
    """Index of the model now standing where the ball was last seen (the nearest), or -1.

    The ball is not seen this frame, and a model seen no earlier than the ball's last sighting lies
    within one modelled radius of the last-seen ball position.
    """
    if b[B_SEEN] != 0.0 or b[B_LAST_SEEN] == -math.inf:
        return -1
    sx, sy, two = b[B_LAST_X], b[B_LAST_Y], p[P_TWO]
    best, best_d2 = -1, p[P_RADIUS2]
    for j in range(count):
        m = models[j]
        if m[M_LAST_SEEN] < b[B_LAST_SEEN]:
            continue
        d2 = py_square(m[M_X] - sx, two) + py_square(m[M_Y] - sy, two)
        if d2 <= best_d2:
            best, best_d2 = j, d2
    return best


# -- one frame -----------------------------------------------------------------------------------------
@njit(cache=True)
def _update_one(p: np.ndarray, f: np.ndarray, det: np.ndarray, models: np.ndarray, hist: np.ndarray,
                counts: np.ndarray, b: np.ndarray) -> None:  # pragma: no cover - compiled
    time, px, py, pth, conf = f[F_TIME], f[F_X], f[F_Y], f[F_THETA], f[F_CONFIDENCE]
    counts[C_FRAME] += 1
    apex = p[P_APEX]
    yaw = pth + f[F_PAN]
    view = (px + apex * math.cos(pth), py + apex * math.sin(pth), math.cos(yaw), math.sin(yaw), p[P_TAN_HALF])

    # Robots: project the detections into the field frame with the own pose estimate (in place).
    off = p[P_OFFSET]
    for i in range(det.shape[0]):
        a = pth + det[i, 1]
        d = det[i, 0] + off
        det[i, 0], det[i, 1] = px + d * math.cos(a), py + d * math.sin(a)
    if p[P_SIMPLE] != 0.0:
        _update_simple(p, models, hist, counts, time, det, view)
    else:
        _update_tracking(p, models, hist, counts, time, det, view)

    # Ball: predict to now, then fuse the sighting, or count the frames it should have been seen.
    ball_predict(p, b, time)
    b[B_SEEN] = 0.0
    if f[F_HAS_BALL] != 0.0:
        d = f[F_BALL_DISTANCE]
        a = pth + f[F_BALL_BEARING]
        sigma = p[P_MEAS_SIGMA] + p[P_MEAS_SIGMA_PER_M] * d
        # The pose's uncertainty enters each measurement, so the filter's std carries it.
        pose_sigma = (1.0 - conf) * p[P_POSE_SIGMA]
        ball_measure(p, b, px + d * math.cos(a), py + d * math.sin(a), sigma * sigma + pose_sigma * pose_sigma)
    elif b[B_VALID] != 0.0:
        if b[B_TIME] - b[B_LAST_SEEN] > p[P_BALL_TIMEOUT]:
            b[B_VALID] = 0.0
        elif (in_wedge(view[0], view[1], view[2], view[3], view[4], b[B_X], b[B_Y], p[P_RANGE_MIN], p[P_BALL_RANGE])
              and ball_occluder(p, b, models, counts[C_COUNT]) < 0):
            # Negative information: it should be visible and is not, so the memory is wrong.
            b[B_MISSED] += 1.0
            if b[B_MISSED] >= p[P_BALL_LOST]:
                b[B_VALID] = 0.0


@njit(cache=True)
def bad_input(s: int, reason: int) -> int:  # pragma: no cover - compiled
    """:func:`update_world_models`' result for input ``s`` rejected for ``reason`` (a number below ``DONE``)."""
    return DONE - 1 - (s * _N_REASONS + reason)


def bad_input_of(result: int) -> tuple[int, int]:
    """``(input, reason)`` of a :func:`bad_input` result."""
    return divmod(DONE - 1 - result, _N_REASONS)


@njit(cache=True)
def update_world_models(inputs: np.ndarray, time: float, poses: np.ndarray, confidences: np.ndarray,
                        detections: np.ndarray, params: np.ndarray, frames: np.ndarray, models: np.ndarray,
                        hist: np.ndarray, counts: np.ndarray, balls: np.ndarray) -> int:  # pragma: no cover - compiled
    """One camera frame at ``time`` (s) for some world models of a batch (rows of the state arrays).

    Every input is checked before any row changes: the frame must not be older than the row's
    latest one, and the pose estimate must be finite. Each row's frame (``frames``) then takes the
    time, the pose, the confidence clamped to [0, 1] (NaN to 0) and the input's head pan and ball
    percept.

    Args:
        inputs: ``(m, N_INPUT_FIELDS)`` one row per world model to update: its row in the state
            arrays, where its robot percepts start and stop in ``detections``, the row of its pose
            estimate in ``poses`` and ``confidences``, its head pan and ball percept (flag,
            distance, bearing).
        poses: ``(n, 3)`` pose estimates ``x, y, theta`` (m, rad); confidences: ``(n,)`` their
            localization confidences.
        detections: ``(D, 3)`` robot percepts ``distance, bearing, team`` of all of them; a scratch
            copy: each is overwritten with its field-frame ``x, y, team``.
        params, frames, models, hist, counts, balls: The state (see
            :class:`~cmdash_team.world_model.store.WorldArrays`).

    Returns:
        ``DONE``; a :func:`bad_input` result, with nothing changed; or the input at which it
        stopped untouched because that row's model table could not hold all its detections (grow
        the tables and call again from there).
    """
    for s in range(inputs.shape[0]):
        k, i = int(inputs[s, I_SLOT]), int(inputs[s, I_POSE])
        if counts[k, C_FRAME] > 0 and time < frames[k, F_TIME]:
            return bad_input(s, TIME_BACKWARDS)
        if not (math.isfinite(poses[i, 0]) and math.isfinite(poses[i, 1]) and math.isfinite(poses[i, 2])):
            return bad_input(s, POSE_NOT_FINITE)
    cap = models.shape[1]
    for s in range(inputs.shape[0]):
        k, start, stop = int(inputs[s, I_SLOT]), int(inputs[s, I_DET_START]), int(inputs[s, I_DET_STOP])
        if counts[k, C_COUNT] + (stop - start) > cap:
            return s
        i, f = int(inputs[s, I_POSE]), frames[k]
        conf = confidences[i]
        conf = conf if conf > 0.0 else 0.0  # max(0.0, conf), NaN to 0
        f[F_TIME], f[F_X], f[F_Y], f[F_THETA] = time, poses[i, 0], poses[i, 1], poses[i, 2]
        f[F_CONFIDENCE] = conf if conf < 1.0 else 1.0  # min(1.0, conf)
        f[F_PAN], f[F_HAS_BALL] = inputs[s, I_PAN], inputs[s, I_HAS_BALL]
        f[F_BALL_DISTANCE], f[F_BALL_BEARING] = inputs[s, I_BALL_DISTANCE], inputs[s, I_BALL_BEARING]
        _update_one(params[k], f, detections[start:stop], models[k], hist[k], counts[k], balls[k])
    return DONE


# -- the hierarchy: ball -----------------------------------------------------------------------------
#: Columns of :func:`mate_balls`' rows.
MB_X, MB_Y, MB_VX, MB_VY, MB_AGE, MB_SIGMA, MB_SENDER = range(7)
N_MATE_BALL_FIELDS = 7
#: Columns of :func:`best_ball`'s result (``source`` is a ``Source`` value; -1 without a ball).
BB_X, BB_Y, BB_VX, BB_VY, BB_AGE, BB_SIGMA, BB_SOURCE, BB_SENDER = range(8)
N_BEST_BALL_FIELDS = 8
SOURCE_VISION, SOURCE_TEAMMATE, SOURCE_MEMORY = 0, 1, 2  # the values of world_model.estimates.Source


@njit(cache=True)
def mate_balls(p: np.ndarray, mates: np.ndarray, n_mates: int, now: float) -> np.ndarray:  # pragma: no cover - compiled
    """Teammates' ball reports younger than the teammate age limit, rolled forward to ``now``.

    Returns ``(count, N_MATE_BALL_FIELDS)`` rows (``MB_*``), in the order the senders were first heard;
    the sender's filter std already holds its pose uncertainty and grows with the report's age.
    """
    out = np.empty((n_mates, N_MATE_BALL_FIELDS))
    limit, deceleration, growth = p[P_MATE_MAX_AGE], p[P_DECELERATION], p[P_REPORT_GROWTH]
    n = 0
    for i in range(n_mates):
        msg = mates[i]
        if msg[MS_HAS_BALL] == 0.0:
            continue
        dt = now - msg[MS_TIME]
        dt = dt if dt > 0.0 else 0.0
        age = dt + msg[MS_BALL_AGE]
        if age > limit:
            continue
        x, y, vx, vy = roll(msg[MS_BALL_X], msg[MS_BALL_Y], msg[MS_BALL_VX], msg[MS_BALL_VY], dt, deceleration)
        out[n, MB_X], out[n, MB_Y], out[n, MB_VX], out[n, MB_VY] = x, y, vx, vy
        out[n, MB_AGE], out[n, MB_SIGMA], out[n, MB_SENDER] = age, msg[MS_BALL_STD] + growth * dt, msg[MS_SENDER]
        n += 1
    return out[:n]


@njit(cache=True)
def best_ball(p: np.ndarray, b: np.ndarray, balls: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The most informative ball estimate as ``(N_BEST_BALL_FIELDS,)`` (``BB_*``; source -1: none).

    Own recent vision wins; otherwise the teammates' report (rows of :func:`mate_balls`) with the
    lowest uncertainty, the first of equals, if it is newer than the own memory; otherwise the own memory.
    """
    out = np.zeros(N_BEST_BALL_FIELDS)
    out[BB_SOURCE] = -1.0
    own = b[B_VALID] != 0.0
    own_age = 0.0
    if own:
        own_age = b[B_TIME] - b[B_LAST_SEEN]
        out[BB_X], out[BB_Y], out[BB_VX], out[BB_VY] = b[B_X], b[B_Y], b[B_VX], b[B_VY]
        out[BB_AGE], out[BB_SIGMA], out[BB_SENDER] = own_age, math.sqrt(b[B_PP]), -1.0
        out[BB_SOURCE] = SOURCE_VISION if own_age <= p[P_RECENT] else SOURCE_MEMORY
        if out[BB_SOURCE] == SOURCE_VISION:
            return out
    best = -1
    for i in range(balls.shape[0]):
        if best < 0 or balls[i, MB_SIGMA] < balls[best, MB_SIGMA]:
            best = i
    if best >= 0 and (not own or balls[best, MB_AGE] < own_age):
        r = balls[best]
        out[BB_X], out[BB_Y], out[BB_VX], out[BB_VY] = r[MB_X], r[MB_Y], r[MB_VX], r[MB_VY]
        out[BB_AGE], out[BB_SIGMA] = r[MB_AGE], r[MB_SIGMA]
        out[BB_SOURCE], out[BB_SENDER] = SOURCE_TEAMMATE, r[MB_SENDER]
    return out


# -- belief rows ---------------------------------------------------------------------------------------
MAX_ROBOT_SLOTS_ = 8  # robot slots of a belief row (cmdash_team.belief.MAX_ROBOT_SLOTS)
ROBOT_FIELDS_ = 9  # floats per robot slot (cmdash_team.belief.ROBOT_FIELDS)
TEAMMATE_FIELDS_ = 12  # floats per teammate slot (cmdash_team.belief.TEAMMATE_FIELDS)
MAX_AGE_ = 30.0  # s; older estimates are reported at this age (cmdash_team.belief.MAX_AGE)
MAX_STD_ = 5.0  # m (cmdash_team.belief.MAX_STD)
_TWO_PI = 2 * math.pi  # rad, one turn


@njit(cache=True)
def _write_pose(row: np.ndarray, o: int, sg: float, f: np.ndarray,
                cov: np.ndarray) -> int:  # pragma: no cover - compiled
    x, y, th = f[F_X], f[F_Y], f[F_THETA]
    sxy = cov[0, 0] + cov[1, 1]
    sxy = math.sqrt((0.0 if 0.0 > sxy else sxy) / 2)
    sth = cov[2, 2]
    sth = math.sqrt(0.0 if 0.0 > sth else sth)
    row[o], row[o + 1], row[o + 2], row[o + 3] = sg * x, sg * y, sg * math.cos(th), sg * math.sin(th)
    row[o + 4] = f[F_CONFIDENCE]
    # "M if M < v else v" is min(v, M), NaN included.
    row[o + 5] = MAX_STD_ if MAX_STD_ < sxy else sxy
    row[o + 6] = MAX_STD_ if MAX_STD_ < sth else sth
    return o + 7


@njit(cache=True)
def _write_ball(row: np.ndarray, o: int, sg: float, f: np.ndarray,
                best: np.ndarray) -> int:  # pragma: no cover - compiled
    source = int(best[BB_SOURCE])
    if source >= 0:
        bx, by = best[BB_X], best[BB_Y]
        age, std = best[BB_AGE], best[BB_SIGMA]
        dx, dy = bx - f[F_X], by - f[F_Y]
        row[o], row[o + 1], row[o + 2] = 1.0, sg * bx, sg * by
        row[o + 3], row[o + 4] = sg * best[BB_VX], sg * best[BB_VY]
        row[o + 5] = MAX_AGE_ if MAX_AGE_ < age else age
        row[o + 6] = MAX_STD_ if MAX_STD_ < std else std
        row[o + 7 + source] = 1.0  # the source one-hot: own vision, teammate, memory
        row[o + 10] = py_hypot(dx, dy)
        row[o + 11] = py_remainder(math.atan2(dy, dx) - f[F_THETA], _TWO_PI)
    return o + 12


@njit(cache=True)
def _write_robots(row: np.ndarray, o: int, sg: float, f: np.ndarray, p: np.ndarray, models: np.ndarray, count: int,
                  own_team: int) -> int:  # pragma: no cover - compiled
    # Nearest first; the index breaks distance ties in model order, as a stable sort does.
    x, y, two = f[F_X], f[F_Y], p[P_TWO]
    d2 = np.empty(count)
    order = np.empty(count, np.int64)
    for j in range(count):
        d = py_square(models[j, M_X] - x, two) + py_square(models[j, M_Y] - y, two)
        q = j - 1  # insertion sort: a model moves only past strictly farther ones
        while q >= 0 and d2[q] > d:
            d2[q + 1], order[q + 1] = d2[q], order[q]
            q -= 1
        d2[q + 1], order[q + 1] = d, j
    for q in range(min(count, MAX_ROBOT_SLOTS_)):
        m = models[order[q]]
        k = o + q * ROBOT_FIELDS_
        row[k], row[k + 1], row[k + 2] = 1.0, sg * m[M_X], sg * m[M_Y]
        if m[M_IN_VIEW] != 0.0:
            ok, _, bx, _, by = fit_line(m, p[P_MIN_SAMPLES])
            if ok:
                row[k + 3], row[k + 4], row[k + 5] = sg * bx, sg * by, 1.0
        team = int(m[M_TEAM])
        row[k + 6] = 1.0 if team == own_team else 0.0
        row[k + 7] = 1.0 if team != own_team and team != TEAM_UNKNOWN_ else 0.0
        age = m[M_AGE]
        row[k + 8] = MAX_AGE_ if MAX_AGE_ < age else age
    return o + MAX_ROBOT_SLOTS_ * ROBOT_FIELDS_


@njit(cache=True)
def _write_mates(row: np.ndarray, o: int, sg: float, f: np.ndarray, p: np.ndarray, mates: np.ndarray, n_mates: int,
                 balls: np.ndarray, robot_id: int, slots: int) -> None:  # pragma: no cover - compiled
    now, limit = f[F_TIME], p[P_MATE_MAX_AGE]
    for i in range(n_mates):
        msg = mates[i]
        age = now - msg[MS_TIME]
        age = age if age > 0.0 else 0.0
        if age > limit:
            continue
        sender = int(msg[MS_SENDER])
        slot = sender if sender < robot_id else sender - 1
        if not 0 <= slot < slots:
            continue
        k = o + slot * TEAMMATE_FIELDS_
        th = msg[MS_THETA]
        row[k], row[k + 1], row[k + 2] = 1.0, sg * msg[MS_X], sg * msg[MS_Y]
        row[k + 3], row[k + 4], row[k + 5] = sg * math.cos(th), sg * math.sin(th), msg[MS_CONFIDENCE]
        row[k + 6], row[k + 7], row[k + 8] = MAX_AGE_ if MAX_AGE_ < age else age, msg[MS_ROLE], msg[MS_INTENT]
        for r in range(balls.shape[0]):
            if balls[r, MB_SENDER] == msg[MS_SENDER]:
                row[k + 9], row[k + 10], row[k + 11] = 1.0, sg * balls[r, MB_X], sg * balls[r, MB_Y]


@njit(cache=True)
def write_belief_rows(rows: np.ndarray, start: int, mate_slots: int, robot_ids: np.ndarray, teams: np.ndarray,
                      signs: np.ndarray, covariances: np.ndarray, frames: np.ndarray, params: np.ndarray,
                      models: np.ndarray, counts: np.ndarray, balls: np.ndarray,
                      mates: np.ndarray) -> None:  # pragma: no cover - compiled
    """Write every world model's belief blocks ("pose" to "teammates") into its row of ``rows``.

    Args:
        rows: ``(n, layout size)`` belief rows; columns from ``start`` on are written (zeros where
            nothing is known).
        start: Column of the "pose" block.
        mate_slots: Teammate slots of a row (team size - 1).
        robot_ids: ``(n,)`` each robot's index within its team; teams: ``(n,)`` its team colour.
        signs: ``(n,)`` +1 for a team attacking +x, -1 for one whose coordinates are rotated.
        covariances: ``(n, 3, 3)`` the pose estimates' covariances.
        frames, params, models, counts, balls, mates: The world models' state (``WorldArrays``).
    """
    for k in range(rows.shape[0]):
        row, f, p, sg = rows[k], frames[k], params[k], signs[k]
        end = start + 7 + 12 + 3 + MAX_ROBOT_SLOTS_ * ROBOT_FIELDS_ + mate_slots * TEAMMATE_FIELDS_
        row[start:end] = 0.0
        o = _write_pose(row, start, sg, f, covariances[k])
        mb = mate_balls(p, mates[k], counts[k, C_MATES], f[F_TIME])
        o = _write_ball(row, o, sg, f, best_ball(p, balls[k], mb))
        j = ball_occluder(p, balls[k], models[k], counts[k, C_COUNT])
        if j >= 0:
            row[o], row[o + 1], row[o + 2] = 1.0, sg * models[k, j, M_X], sg * models[k, j, M_Y]
        o = _write_robots(row, o + 3, sg, f, p, models[k], counts[k, C_COUNT], int(teams[k]))
        _write_mates(row, o, sg, f, p, mates[k], counts[k, C_MATES], mb, int(robot_ids[k]), mate_slots)
