"""Unit tests of the Monte Carlo localization: models, resampling, validation, determinism, batching."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

from cmdash_team.field import FIELD, N_LANDMARKS
from cmdash_team.geometry import wrap_angle
from cmdash_team.localization import (
    BACKENDS,
    METHODS,
    BatchParticleFilter,
    LocalizationConfig,
    ParticleFilter,
    make_generators,
)
from cmdash_team.localization.bench import _walk, bench_localization
from cmdash_team.localization.resampling import low_variance_indices
from cmdash_team.localization.resetting import poses_from_landmarks
from cmdash_team.localization.sensor_model import (
    build_line_grid,
    distance_to_lines,
    landmark_loglik,
    line_loglik,
    pack_observations,
    percept_rows,
)
from cmdash_team.localization.synthetic import synthetic_percepts
from cmdash_team.vision.percepts import Percepts

HX, HY = FIELD.carpet_half_length, FIELD.carpet_half_width


@pytest.fixture(scope="module")
def walk():
    """A short synthetic run of 4 wandering robots: truth, odometry and percepts per frame."""
    return _walk(4, 120, np.random.default_rng(11))


def _state(pf: BatchParticleFilter):
    return (pf.particles.copy(), pf.weights.copy(), [g.bit_generator.state for g in pf.generators])


# -- config ----------------------------------------------------------------------------------------
def test_config_rejects_unknown_method_and_bad_values():
    with pytest.raises(ValueError, match="method"):
        LocalizationConfig(method="kalman")
    with pytest.raises(ValueError, match="backend"):
        LocalizationConfig(backend="cuda")
    with pytest.raises(ValueError, match="n_particles"):
        LocalizationConfig(n_particles=0)
    with pytest.raises(ValueError, match="landmark_bearing_std"):
        LocalizationConfig(landmark_bearing_std=float("nan"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        LocalizationConfig().n_particles = 5


# -- sensor model ------------------------------------------------------------------------------------
def test_line_distance_and_grid():
    half_w = FIELD.line_width / 2
    # On the halfway line, on the side line, on the centre circle: distance 0.
    assert distance_to_lines(FIELD, np.array([0.0, 1.0, 0.18]), np.array([1.0, 1.8, 0.0])) == pytest.approx(
        0.0
    )
    # (1.0, 0.5): nearest is the centre circle.
    d = distance_to_lines(FIELD, np.array(1.0), np.array(0.5))
    assert d == pytest.approx(math.hypot(1.0, 0.5) - FIELD.centre_circle_radius - half_w)
    grid = build_line_grid(LocalizationConfig())
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-HX, HX, 500), rng.uniform(-HY, HY, 500)
    nx, ny = grid.distance.shape
    ix = np.clip(np.floor((x - grid.x0) * grid.inv_resolution).astype(int), 0, nx - 1)
    iy = np.clip(np.floor((y - grid.y0) * grid.inv_resolution).astype(int), 0, ny - 1)
    # A cell's value is its centre's distance: within half a cell diagonal of the exact one.
    assert (
        np.abs(grid.distance[ix, iy] - distance_to_lines(FIELD, x, y)).max() <= 0.02 * math.sqrt(0.5) + 1e-9
    )
    # Off-grid points read the edge cells rather than failing.
    assert np.isfinite(grid.lookup(np.array([50.0, -50.0]), np.array([0.0, 90.0]))).all()


def test_line_grid_codes_index_its_values_exactly():
    grid = build_line_grid(LocalizationConfig())
    assert grid.codes.dtype.kind == "u" and grid.codes.shape == grid.loglik.shape
    assert np.array_equal(grid.levels[grid.codes], grid.loglik)


def test_compiled_grid_cell_is_floor_then_clamp():
    pytest.importorskip("numba")
    from cmdash_team.localization.kernels import _cell

    rng = np.random.default_rng(4)
    origin, inv_res, last = -3.4, 50.0, 399
    v = np.concatenate([rng.uniform(-20.0, 20.0, 2000), origin + np.arange(-2, last + 3) / inv_res])
    want = np.clip(np.floor((v - origin) * inv_res), 0, last).astype(int)
    assert [_cell(float(a), origin, inv_res, float(last)) for a in v] == want.tolist()


def test_true_pose_explains_percepts_better_than_a_shifted_one():
    rng = np.random.default_rng(3)
    pose = np.array([-1.0, 0.5, 0.8])
    cfg = LocalizationConfig()
    grid, positions = build_line_grid(cfg), FIELD.landmark_positions()
    # Two particles: the truth and a pose 0.45 m and 6 deg away.
    parts = np.array([[pose, pose + [0.4, -0.2, 0.1]]])
    wins = 0
    for t in range(20):
        pc = synthetic_percepts(pose, rng, head_pan=0.8 * math.sin(t))
        o = pack_observations([pc], 1, N_LANDMARKS, cfg.max_line_points)
        lm, lm_mask, pts, pts_mask = o.padded()
        ll = landmark_loglik(parts, lm, lm_mask, positions, cfg) + line_loglik(parts, pts, pts_mask, grid)
        wins += ll[0, 0] > ll[0, 1]
    assert wins >= 18


# -- resampling ----------------------------------------------------------------------------------
def test_low_variance_resampling():
    n = 10
    w = np.zeros((3, n))
    w[0, 4] = 1.0
    w[1] = 1.0 / n
    w[2, [1, 7]] = 0.5
    idx = low_variance_indices(w, np.array([0.3, 0.5, 0.99]), np.array([n, n, 4]))
    assert (idx[0] == 4).all()
    assert (idx[1] == np.arange(n)).all()
    assert sorted(idx[2, :4].tolist()) == [1, 1, 7, 7]
    assert ((idx >= 0) & (idx < n)).all()


def test_resampling_kernel_matches_numpy():
    pytest.importorskip("numba")
    from cmdash_team.localization import kernels

    rng = np.random.default_rng(5)
    b, n = 6, 50
    w = rng.random((b, n)) ** 4
    w[2, :] = 0.0
    w[2, 17] = 1.0
    w /= w.sum(axis=1, keepdims=True)
    parts = rng.random((b, n, 3))
    off = rng.random(b)
    n_inj = np.array([0, 3, 0, n, 49, 10])
    inject = rng.random((b, n, 3)) + 10.0
    p_nb, w_nb = parts.copy(), w.copy()
    trig = np.stack([np.cos(parts[:, :, 2]), np.sin(parts[:, :, 2])], axis=2)
    t_nb = trig.copy()
    kernels.phase_b(p_nb, w_nb, t_nb, np.zeros((n, 5)), np.ones(b, dtype=bool), off, n_inj, inject)
    idx = low_variance_indices(w, off, n - n_inj)
    for r in range(b):
        k = n - n_inj[r]
        np.testing.assert_array_equal(p_nb[r, :k], parts[r, idx[r, :k]])
        np.testing.assert_array_equal(p_nb[r, k:], inject[r, : n - k])
        # Drawn particles carry their heading's cosine and sine; injected ones get theirs computed.
        np.testing.assert_array_equal(t_nb[r, :k], trig[r, idx[r, :k]])
        np.testing.assert_allclose(t_nb[r, k:, 0], np.cos(inject[r, : n - k, 2]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(t_nb[r, k:, 1], np.sin(inject[r, : n - k, 2]), rtol=0, atol=1e-15)
    assert np.allclose(w_nb, 1.0 / n)


def test_kernel_wrap_is_pythons_modulo_bit_for_bit():
    """The kernels' angle wrap avoids fmod but gives exactly ``(a + pi) % (2 pi) - pi``."""
    pytest.importorskip("numba")
    import numba

    from cmdash_team.localization import kernels

    @numba.njit
    def wrap_all(a):
        out = np.empty_like(a)
        for i in range(len(a)):
            out[i] = kernels._wrap(a[i])
        return out

    rng = np.random.default_rng(9)
    k = np.arange(-50, 51) * math.pi
    edges = np.concatenate([k, np.nextafter(k, np.inf), np.nextafter(k, -np.inf)])
    a = np.concatenate([rng.uniform(-8, 8, 20000), rng.uniform(-1e4, 1e4, 2000),
                        np.exp(rng.uniform(-700, 700, 2000)) * rng.choice([-1.0, 1.0], 2000), edges,
                        [0.0, -0.0, 5e-324, -5e-324, 1e308, -1e308, np.inf, -np.inf, np.nan]])
    expected = np.array([(v + math.pi) % (2 * math.pi) - math.pi for v in a.tolist()])
    np.testing.assert_array_equal(wrap_all(a).view(np.int64)[:-3], expected.view(np.int64)[:-3])
    assert np.isnan(wrap_all(a)[-3:]).all()


@pytest.mark.parametrize("method", METHODS)
def test_kernels_heading_trig_cache_changes_nothing(walk, method):
    """Particles are bit for bit the same whether the kernels reuse stored cosines and sines or not."""
    pytest.importorskip("numba")
    _, odom, perc = walk
    cfg = LocalizationConfig(method=method, backend="numba")
    kept, fresh = BatchParticleFilter(4, cfg, rng=4), BatchParticleFilter(4, cfg, rng=4)
    for t in range(120):
        if t == 60:
            for pf in (kept, fresh):
                pf.reset_robot(1, [0.5, -0.3, 2.0])
        fresh._trig_ok[:] = False  # forces every cosine and sine to be recomputed from the heading
        ek, ef = kept.update(odom[t], perc[t]), fresh.update(odom[t], perc[t])
        np.testing.assert_array_equal(kept.particles, fresh.particles)
        np.testing.assert_array_equal(kept.weights, fresh.weights)
        np.testing.assert_array_equal(ek.pose, ef.pose)
        np.testing.assert_array_equal(ek.covariance, ef.covariance)
        np.testing.assert_array_equal(kept._trig, fresh._trig)


# -- sensor resetting samples ----------------------------------------------------------------------
def test_poses_from_one_and_two_landmarks():
    cfg = LocalizationConfig()
    rng = np.random.default_rng(2)
    pos = FIELD.landmark_positions()
    truth = np.array([0.3, -0.4, 2.0])

    def observe(ids):
        d = np.hypot(pos[ids, 0] - truth[0], pos[ids, 1] - truth[1])
        b = wrap_angle(np.arctan2(pos[ids, 1] - truth[1], pos[ids, 0] - truth[0]) - truth[2])
        return np.stack([np.array(ids, float), d, b], axis=1)

    one = poses_from_landmarks(observe([0]), 400, rng, pos, cfg, FIELD)
    assert one.shape == (400, 3) and FIELD.on_carpet(one[:, 0], one[:, 1]).all()
    # Every sample sees landmark 0 at about the observed distance and bearing.
    d = np.hypot(pos[0, 0] - one[:, 0], pos[0, 1] - one[:, 1])
    b = wrap_angle(np.arctan2(pos[0, 1] - one[:, 1], pos[0, 0] - one[:, 0]) - one[:, 2])
    d_true = observe([0])[0, 1]
    assert np.median(np.abs(d - d_true)) < 0.2 * d_true
    assert np.median(np.abs(wrap_angle(b - observe([0])[0, 2]))) < 3 * cfg.landmark_bearing_std
    two = poses_from_landmarks(observe([0, 1, 4]), 400, rng, pos, cfg, FIELD)
    err = np.hypot(two[:, 0] - truth[0], two[:, 1] - truth[1])
    err_one = np.hypot(one[:, 0] - truth[0], one[:, 1] - truth[1])
    # Two or more landmarks pin the pose down: most samples lie near the truth, far nearer than
    # on one landmark's circle.
    assert np.median(err) < 0.45
    assert np.median(err) < 0.25 * np.median(err_one)
    assert np.median(np.abs(wrap_angle(two[:, 2] - truth[2]))) < math.radians(10)
    # Contradictory detections (nothing on the carpet explains them) still give carpet poses.
    odd = poses_from_landmarks(np.array([[0.0, 0.5, 0.0], [3.0, 0.5, 0.0]]), 50, rng, pos, cfg, FIELD)
    assert odd.shape == (50, 3) and FIELD.on_carpet(odd[:, 0], odd[:, 1]).all()


# -- validation ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "bad",
    [
        "nan_distance",
        "unknown_id",
        "negative_id",
        "fractional_id",
        "negative_distance",
        "lm_shape",
        "line_nan",
        "line_shape",
        "odom_nan",
        "odom_inf",
        "odom_shape",
        "count",
        "type",
    ],
)
@pytest.mark.parametrize("backend", BACKENDS)
def test_bad_observations_raise_and_leave_state_unchanged(bad, backend):
    cfg = LocalizationConfig(backend=backend)
    pf = BatchParticleFilter(2, cfg, rng=1)
    pose = np.array([0.5, 0.2, 0.1])
    good = synthetic_percepts(pose, np.random.default_rng(0))
    odom = np.zeros((2, 3))
    lm = np.array([[0.0, 1.0, 0.2]])
    percepts: list = [good, Percepts(landmarks=lm.copy())]
    if bad == "nan_distance":
        percepts[1].landmarks[0, 1] = np.nan
    elif bad == "unknown_id":
        percepts[1].landmarks[0, 0] = N_LANDMARKS
    elif bad == "negative_id":
        percepts[1].landmarks[0, 0] = -1
    elif bad == "fractional_id":
        percepts[1].landmarks[0, 0] = 1.5
    elif bad == "negative_distance":
        percepts[1].landmarks[0, 1] = -0.5
    elif bad == "lm_shape":
        percepts[1] = Percepts(landmarks=np.zeros((2, 2)))
    elif bad == "line_nan":
        percepts[1] = Percepts(line_points=np.array([[1.0, np.nan]]))
    elif bad == "line_shape":
        percepts[1] = Percepts(line_points=np.zeros((3, 3)))
    elif bad == "odom_nan":
        odom[1, 2] = np.nan
    elif bad == "odom_inf":
        odom[0, 0] = np.inf
    elif bad == "odom_shape":
        odom = np.zeros((3, 3))
    elif bad == "count":
        percepts = percepts[:1]
    elif bad == "type":
        percepts[0] = "beacon"
    twin = BatchParticleFilter(2, cfg, rng=1)
    before = _state(pf)
    with pytest.raises(ValueError):
        pf.update(odom, percepts)
    after = _state(pf)
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[1], after[1])
    assert before[2] == after[2]
    # The failed call left no trace: the next good frame gives what an untouched twin gives.
    good2 = [good, None]
    np.testing.assert_array_equal(
        pf.update(np.zeros((2, 3)), good2).pose, twin.update(np.zeros((2, 3)), good2).pose
    )


@pytest.mark.parametrize("backend", BACKENDS)
def test_error_names_the_robot(backend):
    cfg = LocalizationConfig(backend=backend)
    pf = BatchParticleFilter(3, cfg, rng=0)
    bad = Percepts(landmarks=np.array([[42.0, 1.0, 0.0]]))
    with pytest.raises(ValueError, match=r"robot 2: unknown landmark id"):
        pf.update(np.zeros((3, 3)), [None, None, bad])
    with pytest.raises(ValueError, match=r"robot 1: line_points percepts contain NaN"):
        pf.update(np.zeros((3, 3)), [None, Percepts(line_points=np.array([[1.0, 0.0], [np.nan, 0.0]])), None])
    with pytest.raises(ValueError, match=r"robot 0: landmark percepts must have shape"):
        pf.update(np.zeros((3, 3)), [Percepts(landmarks=np.zeros((1, 4))), None, None])
    # A bad odometry is named first, whatever else is wrong with the frame.
    with pytest.raises(ValueError, match=r"odometry of robots \[1\]"):
        pf.update(np.array([[0.0] * 3, [np.inf] * 3, [0.0] * 3]), [None, "beacon", bad])
    single = ParticleFilter(cfg, rng=0)
    with pytest.raises(ValueError, match="NaN"):
        single.update([0.0, np.nan, 0.0], None)
    with pytest.raises(ValueError, match="shape"):
        single.update([0.0, 0.0], None)


def _percepts_as(p: Percepts | None, kind: str) -> Percepts | None:
    """``p`` with its landmark and line-point arrays in another form holding the same numbers."""
    if p is None:
        return None
    convert = {
        "lists": lambda a: a.tolist() if len(a) else a,  # an empty list has no second dimension
        "read_only": lambda a: _read_only(a),
        "strided": lambda a: np.repeat(a, 2, axis=0)[::2],
        "fortran": np.asfortranarray,
        "big_endian": lambda a: a.astype(">f8"),
    }[kind]
    return Percepts(landmarks=convert(p.landmarks), line_points=convert(p.line_points))


def _read_only(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a.setflags(write=False)
    return a


@pytest.mark.parametrize("kind", ["lists", "read_only", "strided", "fortran", "big_endian"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_percept_arrays_in_any_form_give_the_same_frames(walk, kind, backend):
    _, odom, perc = walk
    cfg = LocalizationConfig(backend=backend)
    plain, other = BatchParticleFilter(4, cfg, rng=5), BatchParticleFilter(4, cfg, rng=5)
    for t in range(25):
        frame = list(perc[t])
        frame[t % 4] = None
        # Twenty copies of one detection: more landmark rows than the packing buffer first holds.
        if frame[1] is not None and len(frame[1].landmarks):
            frame[1] = Percepts(landmarks=np.repeat(frame[1].landmarks[:1], 20, axis=0),
                                line_points=frame[1].line_points)
        a = plain.update(odom[t], frame)
        b = other.update(odom[t], [_percepts_as(p, kind) for p in frame])
        np.testing.assert_array_equal(a.pose, b.pose)
        np.testing.assert_array_equal(a.covariance, b.covariance)
    np.testing.assert_array_equal(plain.particles, other.particles)


def test_plain_percepts_go_to_the_compiled_packing_as_they_are(walk, monkeypatch):
    pytest.importorskip("numba")
    from cmdash_team.localization import filter as filter_module

    _, odom, perc = walk
    pf = BatchParticleFilter(4, LocalizationConfig(backend="numba"), rng=5)
    copied = []

    def counting_percept_rows(*args):
        copied.append(len(copied))
        return percept_rows(*args)

    monkeypatch.setattr(filter_module, "percept_rows", counting_percept_rows)
    for t in range(5):
        pf.update(odom[t], [None, *perc[t][1:]])
    # Strided rows (views of wider arrays, as the pixel vision's landmarks are) are made
    # contiguous on the way, without percept_rows.
    pf.update(odom[5], [_percepts_as(p, "strided") for p in perc[5]])
    assert copied == []
    # A read-only frame goes through percept_rows, and so does the next (plain) one; from then on
    # plain frames go to the kernel as they are again.
    pf.update(odom[5], [_percepts_as(p, "read_only") for p in perc[5]])
    for t in range(6, 10):
        pf.update(odom[t], perc[t])
    assert copied == [0, 1]
    # After a read-only frame, strided frames are back on the kernel path after one frame too.
    pf.update(odom[10], [_percepts_as(p, "read_only") for p in perc[10]])
    for t in range(11, 15):
        pf.update(odom[t], [_percepts_as(p, "strided") for p in perc[t]])
    assert copied == [0, 1, 2, 3]


def test_packing_kernel_checks_and_subsamples():
    pytest.importorskip("numba")
    from cmdash_team.localization import kernels

    rng = np.random.default_rng(6)
    kernels.prepare_pack_frame(3)
    for max_pts in (0, 5, 12):
        lms = tuple(np.column_stack([rng.integers(0, N_LANDMARKS, k), rng.uniform(0, 5, k), rng.uniform(-3, 3, k)])
                    for k in (0, 3, 1))
        pts = tuple(rng.uniform(-2, 2, (k, 2)) for k in (40, 0, 7))
        lm_out, pt_out = np.zeros((4, 3)), np.zeros((3 * max_pts, 2))
        lm_off, pt_off = np.zeros(4, dtype=np.int64), np.zeros(4, dtype=np.int64)
        args = (np.zeros((3, 3)), lms, pts, N_LANDMARKS, max_pts)
        assert kernels.pack_frame(*args, lm_out, lm_off, pt_out, pt_off) == kernels.PACKED
        np.testing.assert_array_equal(lm_off, [0, 0, 3, 4])
        np.testing.assert_array_equal(lm_out, np.concatenate(lms))
        # Robot 0's 40 points: every ceil(40 / max_pts)-th one; robot 2's 7 all fit unless max_pts < 7.
        kept = [p[:: math.ceil(len(p) / max_pts)] if max_pts and len(p) > max_pts else p[: len(p) if max_pts else 0]
                for p in pts]
        np.testing.assert_array_equal(pt_off, np.cumsum([0] + [len(k) for k in kept]))
        np.testing.assert_array_equal(pt_out[: pt_off[-1]], np.concatenate(kept))
        assert kernels.pack_frame(*args, np.zeros((3, 3)), lm_off, pt_out, pt_off) == kernels.NO_ROOM
    bad_odom = np.zeros((3, 3))
    bad_odom[2, 1] = np.nan
    assert kernels.pack_frame(bad_odom, *args[1:], lm_out, lm_off, pt_out, pt_off) == kernels.BAD_VALUE
    for row in ([N_LANDMARKS, 1.0, 0.0], [0.5, 1.0, 0.0], [-1.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, np.inf]):
        bad = (lms[0], np.array([row]), lms[2])
        status = kernels.pack_frame(args[0], bad, pts, N_LANDMARKS, 5, lm_out, lm_off, pt_out, pt_off)
        assert status == kernels.BAD_VALUE
    with pytest.raises(TypeError):  # compiled for plain float64 rows only
        kernels.pack_frame(args[0], lms, tuple(p.astype(np.float32) for p in pts), N_LANDMARKS, 5,
                           lm_out, lm_off, pt_out, pt_off)


# -- determinism and batching -------------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_same_seed_same_particles(walk, method):
    _, odom, perc = walk
    cfg = LocalizationConfig(method=method)
    a, b = BatchParticleFilter(4, cfg, rng=7), BatchParticleFilter(4, cfg, rng=7)
    c = BatchParticleFilter(4, cfg, rng=8)
    for t in range(60):
        a.update(odom[t], perc[t])
        b.update(odom[t], perc[t])
        c.update(odom[t], perc[t])
    np.testing.assert_array_equal(a.particles, b.particles)
    assert not np.array_equal(a.particles, c.particles)
    # reset with the same seed replays exactly.
    a.reset(rng=7)
    b.reset(rng=7)
    for t in range(20):
        a.update(odom[t], perc[t])
    for t in range(20):
        b.update(odom[t], perc[t])
    np.testing.assert_array_equal(a.particles, b.particles)


@pytest.mark.parametrize("method", METHODS)
def test_batch_equals_single_robot_filters(walk, method):
    _, odom, perc = walk
    cfg = LocalizationConfig(method=method)
    batch = BatchParticleFilter(4, cfg, rng=[np.random.default_rng(100 + i) for i in range(4)])
    singles = [ParticleFilter(cfg, np.random.default_rng(100 + i)) for i in range(4)]
    for t in range(90):
        est = batch.update(odom[t], perc[t])
        for i, s in enumerate(singles):
            e = s.update(odom[t][i], perc[t][i])
            np.testing.assert_array_equal(e.pose, est.pose[i])
    for i, s in enumerate(singles):
        np.testing.assert_array_equal(s.particles, batch.particles[i])


@pytest.mark.parametrize("method", METHODS)
def test_numba_matches_numpy_reference(walk, method):
    pytest.importorskip("numba")
    _, odom, perc = walk
    fast = BatchParticleFilter(4, LocalizationConfig(method=method, backend="numba"), rng=3)
    ref = BatchParticleFilter(4, LocalizationConfig(method=method, backend="numpy"), rng=3)
    for t in range(120):
        ef, er = fast.update(odom[t], perc[t]), ref.update(odom[t], perc[t])
        np.testing.assert_allclose(fast.particles, ref.particles, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.weights, ref.weights, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(ef.pose, er.pose, atol=1e-9)
        np.testing.assert_allclose(ef.covariance, er.covariance, atol=1e-9)
        np.testing.assert_allclose(ef.confidence, er.confidence, atol=1e-9)
        np.testing.assert_array_equal(ef.n_injected, er.n_injected)


def test_augmented_injections_match_numpy_reference():
    """Augmented MCL's coins and offsets, drawn in the kernel, are the numpy path's: after a kidnap
    both inject the same numbers of poses."""
    pytest.importorskip("numba")
    world = np.random.default_rng(1)
    pose = np.array([-0.8, 0.4, 0.3])
    fast, ref = (ParticleFilter(LocalizationConfig(method="augmented", backend=b), rng=5) for b in BACKENDS)
    injected = 0
    for t in range(200):
        if t == 100:
            pose = pose + np.array([1.5, 0.0, 0.0])
        perc = synthetic_percepts(pose, world, 1.4 * math.sin(t / 15.0))
        ef, er = fast.update(np.zeros(3), perc), ref.update(np.zeros(3), perc)
        assert ef.n_injected == er.n_injected
        np.testing.assert_allclose(fast.particles, ref.particles, rtol=0, atol=1e-9)
        injected += ef.n_injected
    assert injected > 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_resampling_on_every_frame_with_observations(walk, backend):
    _, odom, perc = walk
    cfg = LocalizationConfig(backend=backend, resample_ess_fraction=1.0, method="mcl")
    pf = BatchParticleFilter(4, cfg, rng=4)
    for t in range(30):
        frame = list(perc[t])
        frame[t % 4] = None
        before = pf.weights.copy()
        pf.update(odom[t], frame)
        for b, p in enumerate(frame):
            seen = p is not None and (len(p.landmarks) or len(p.line_points))
            # Resampled clouds carry equal weights; a robot without a frame keeps its own.
            np.testing.assert_array_equal(pf.weights[b], 1.0 / cfg.n_particles if seen else before[b])


def test_pickle_and_deepcopy_continue_identically(walk):
    _, odom, perc = walk
    pf = BatchParticleFilter(4, rng=2)
    for t in range(10):
        pf.update(odom[t], perc[t])
    clones = [pickle.loads(pickle.dumps(pf)), copy.deepcopy(pf)]
    for t in range(10, 40):
        e = pf.update(odom[t], perc[t])
        for c in clones:
            np.testing.assert_array_equal(c.update(odom[t], perc[t]).pose, e.pose)


def test_generators():
    g = np.random.default_rng(0)
    assert make_generators(g, 1)[0] is g
    assert len(make_generators(g, 3)) == 3
    assert len(make_generators(np.random.SeedSequence(1), 2)) == 2
    with pytest.raises(ValueError):
        make_generators([np.random.default_rng(0)], 2)


# -- initialization and robustness ---------------------------------------------------------------------
def test_initialization_uniform_and_around_poses():
    cfg = LocalizationConfig(n_particles=400)
    pf = BatchParticleFilter(
        3, cfg, rng=0, initial_poses=[None, (1.0, -0.5, 0.3), [(0.0, 1.8, -1.57), (0.0, -1.8, 1.57)]]
    )
    p = pf.particles
    assert p[0, :, 0].std() > 1.2 and p[0, :, 1].std() > 0.8  # uniform over 6 x 4 m
    np.testing.assert_allclose(p[1].mean(axis=0), [1.0, -0.5, 0.3], atol=0.05)
    # Two hypotheses share the cloud (the re-entry point on either side line).
    assert abs((p[2, :, 1] > 0).mean() - 0.5) < 0.01
    assert FIELD.on_carpet(p[..., 0], p[..., 1]).all()
    pf.reset_robot(0, (2.0, 0.0, 0.0), std_xy=0.01, std_theta=0.01)
    np.testing.assert_allclose(pf.particles[0].mean(axis=0), [2.0, 0.0, 0.0], atol=0.01)
    with pytest.raises(ValueError):
        pf.reset_robot(5)
    with pytest.raises(ValueError):
        BatchParticleFilter(2, cfg, rng=0, initial_poses=[None, (np.nan, 0.0, 0.0)])
    with pytest.raises(ValueError):
        BatchParticleFilter(2, cfg, rng=0, initial_poses=np.zeros((3, 3)))


@pytest.mark.parametrize("method", METHODS)
def test_never_nan_never_off_carpet(method):
    rng = np.random.default_rng(9)
    b = 4
    pf = BatchParticleFilter(b, LocalizationConfig(method=method), rng=4)
    pose = np.array([[2.9, 1.9, 0.5], [-2.9, -1.9, 3.0], [0.0, 0.0, 0.0], [1.0, -1.0, -2.0]])
    for t in range(300):
        # Wild odometry (a robot "walking" off the carpet at 3 m/s, spinning) and contradictory,
        # random percepts: the cloud must stay finite and on the carpet regardless.
        odom = rng.normal(0.0, [0.1, 0.1, 0.5], (b, 3))
        odom[0] = [0.1, 0.0, 0.0]
        percepts = []
        for r in range(b):
            if t % 3 == 0:
                percepts.append(synthetic_percepts(pose[r], rng, rng.uniform(-1.5, 1.5)))
            elif t % 3 == 1:
                m = rng.integers(0, 4)
                percepts.append(
                    Percepts(
                        landmarks=np.stack(
                            [
                                rng.integers(0, N_LANDMARKS, m).astype(float),
                                rng.uniform(0, 8, m),
                                rng.uniform(-4, 4, m),
                            ],
                            1,
                        ),
                        line_points=rng.uniform(-3, 3, (rng.integers(0, 30), 2)),
                    )
                )
            else:
                percepts.append(None)
        est = pf.update(odom, percepts)
        p = pf.particles
        assert np.isfinite(p).all() and np.isfinite(pf.weights).all()
        assert (np.abs(p[..., 0]) <= HX).all() and (np.abs(p[..., 1]) <= HY).all()
        assert (np.abs(p[..., 2]) <= math.pi).all()
        assert np.isfinite(est.pose).all() and np.isfinite(est.covariance).all()
        assert ((est.confidence >= 0) & (est.confidence <= 1)).all()
        assert np.allclose(pf.weights.sum(axis=1), 1.0)


def test_estimate_and_confidence(walk):
    truth, odom, perc = walk
    pf = BatchParticleFilter(4, rng=0)
    first = pf.update(odom[0], [None] * 4)
    assert (first.confidence < 0.05).all()  # a uniform cloud knows nothing
    for t in range(1, 120):
        est = pf.update(odom[t], perc[t])
    err = np.hypot(*(est.pose[:, :2] - truth[119][:, :2]).T)
    assert (err < 0.2).all()
    assert (est.confidence > 0.5).all()
    # Covariance is symmetric positive semi-definite.
    np.testing.assert_allclose(est.covariance, np.swapaxes(est.covariance, 1, 2))
    assert (np.linalg.eigvalsh(est.covariance) > -1e-12).all()


def test_bench_runs():
    ms = bench_localization(n_robots=2, n_particles=20, frames=10, repeats=1)
    assert ms > 0 and math.isfinite(ms)


def test_scale_confidence_kernel_is_numpys_products_and_minimum():
    """The compiled confidence scaling equals numpy's ``minimum(e * r * f, 1)`` bit for bit, NaN and
    infinity included."""
    from cmdash_team.localization import kernels

    rng = np.random.default_rng(7)
    n = 200_000
    e, r, f = np.exp(rng.uniform(-30.0, 3.0, n)), rng.uniform(0.0, 1.0, n), rng.uniform(0.0, 2.5, n)
    e[:5], r[5:10], f[10:15] = np.nan, np.inf, 0.0
    numbers = np.zeros((len(kernels.ROBOT_NUMBERS), n))
    numbers[kernels.ROBOT_NUMBERS.index("_resultant")] = r
    numbers[kernels.ROBOT_NUMBERS.index("_conf_factor")] = f
    got = e.copy()
    kernels.scale_confidence(got, numbers)
    expected = np.minimum(e * r * f, 1.0)
    assert got.tobytes() == expected.tobytes()
