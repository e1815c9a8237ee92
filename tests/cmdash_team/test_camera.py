"""The pinhole camera: pixel <-> ray <-> ground round trips, the horizon, the scan grid."""

import math

import numpy as np
import pytest

from cmdash_team.camera import Camera, CameraConfig, camera_frames, walk_wobble
from cmdash_team.vision.grid import ScanGrid, ScanGridConfig


def test_intrinsics_match_the_ers7_field_of_view():
    c = CameraConfig()
    # The image edges (half a pixel beyond the outer pixel centres) subtend the FOV.
    assert math.isclose(2 * math.atan((c.image_width / 2) / c.fx), math.radians(56.9), rel_tol=1e-9)
    assert math.isclose(2 * math.atan((c.image_height / 2) / c.fy), math.radians(45.2), rel_tol=1e-9)


@pytest.mark.parametrize("pan,tilt,roll,pitch", [(0.0, -0.35, 0.0, 0.0), (0.7, -0.6, 0.05, -0.03),
                                                 (-1.2, -0.2, -0.08, 0.02)])
def test_pixel_ground_round_trip(pan, tilt, roll, pitch):
    view = Camera().view(pan, tilt, roll, pitch)
    rng = np.random.default_rng(1)
    u = rng.uniform(0, 207, 200)
    v = rng.uniform(100, 159, 200)  # lower part of the image: below the horizon for these poses
    pts, ok = view.pixel_to_ground(u, v)
    assert ok.all()
    u2, v2, front = view.ground_to_pixel(pts)
    assert front.all()
    np.testing.assert_allclose(u2, u, atol=1e-7)
    np.testing.assert_allclose(v2, v, atol=1e-7)


def test_optical_axis_points_along_pan_and_tilt():
    view = Camera().view(0.5, -0.3)
    d = view.pixel_to_ray(view.config.cx, view.config.cy)
    np.testing.assert_allclose(d, [math.cos(-0.3) * math.cos(0.5), math.cos(-0.3) * math.sin(0.5),
                                   math.sin(-0.3)], atol=1e-12)
    # A point straight ahead on the ground lands on the centre column.
    view0 = Camera().view(0.0, -0.3)
    u, v, _ = view0.ground_to_pixel(np.array([1.0, 0.0]))
    assert abs(float(u) - view0.config.cx) < 1e-9 and float(v) > view0.config.cy - 60


def test_horizon_rays_are_horizontal_even_when_rolled():
    for roll in (0.0, 0.1, -0.15):
        view = Camera().view(0.3, -0.25, roll, 0.02)
        hz = view.horizon()
        assert hz.valid
        us = np.array([0.0, 60.0, 150.0, 207.0])
        vs = hz.row_at(us)
        rays = view.pixel_to_ray(us, vs)
        np.testing.assert_allclose(rays[:, 2], 0.0, atol=1e-12)
        # Positive roll lifts the camera's left side, so the horizon's right end rises in the
        # image (v decreases): the line's angle is minus the roll.
        assert math.isclose(hz.angle, -roll, abs_tol=0.02)
        # Pixels below the line see the ground.
        _, ok = view.pixel_to_ground(104.0, float(hz.row_at(104.0)) + 5.0)
        assert ok


def test_camera_frames_match_single_views():
    cfg = CameraConfig()
    poses = np.array([[1.0, -0.5, 0.3], [-2.0, 1.0, -2.0]])
    o, R = camera_frames(cfg, poses, [0.2, -0.4], rolls=[0.05, 0.0])
    for i in range(2):
        view = Camera(cfg).view([0.2, -0.4][i], None, [0.05, 0.0][i])
        c, s = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        np.testing.assert_allclose(R[i], rz @ view.rotation, atol=1e-12)
        np.testing.assert_allclose(o[i, :2], poses[i, :2] + rz[:2, :2] @ view.position[:2], atol=1e-12)


def test_walk_wobble_is_bounded_and_zero_when_standing():
    cfg = CameraConfig()
    roll, pitch = walk_wobble(cfg, np.linspace(0, 2, 101))
    assert np.abs(roll).max() <= cfg.roll_amplitude + 1e-12 and np.abs(roll).max() > 0.5 * cfg.roll_amplitude
    assert np.abs(pitch).max() <= cfg.pitch_amplitude + 1e-12
    r0, p0 = walk_wobble(cfg, 0.7, walking=0.0)
    assert r0 == 0.0 and p0 == 0.0


@pytest.mark.parametrize("time,walking,phase", [
    (1.3, np.array([0.0, 0.4, 1.0, 1.7, -0.2, -0.0, np.nan, np.inf]), np.linspace(0.0, 6.0, 8)),
    (np.linspace(0.0, 3.0, 6).reshape(2, 3), 0.5, np.array([0.0, 1.0, 2.0])),
    (np.array([0.2]), [[0.3], [0.9]], 0.0),
    (2.5, 0.7, 1.1),
])
def test_walk_wobble_is_the_clipped_amplitude_times_the_sines(time, walking, phase):
    cfg = CameraConfig()
    w = 2.0 * math.pi * cfg.wobble_frequency * np.asarray(time, dtype=np.float64) + np.asarray(phase)
    amp = np.clip(np.asarray(walking, dtype=np.float64), 0.0, 1.0)
    roll, pitch = walk_wobble(cfg, time, walking, phase)
    for got, want in ((roll, amp * cfg.roll_amplitude * np.sin(w)), (pitch, amp * cfg.pitch_amplitude * np.sin(2.0 * w))):
        assert np.shape(got) == np.shape(want) and type(got) is type(want)
        # Bit for bit, the signs of zeros and NaNs included.
        np.testing.assert_array_equal(np.asarray(got).view(np.int64), np.asarray(want).view(np.int64))


def test_walk_wobble_rejects_shapes_that_do_not_broadcast():
    with pytest.raises(ValueError):
        walk_wobble(CameraConfig(), 1.0, np.ones(3), np.ones(4))


def test_scan_grid_rows_follow_the_horizon():
    view = Camera().view(0.0, -0.3, 0.12)
    grid = ScanGrid.for_view(view, ScanGridConfig())
    hz = view.horizon()
    # Samples of one grid row keep the same distance below the horizon (rounding aside).
    ok = grid.valid
    depth = hz.depth_below(grid.us, grid.vs)
    for r in range(0, grid.us.shape[0], 7):
        row = depth[r][ok[r]]
        if len(row) > 3:
            assert row.max() - row.min() < 1.5
    # The rotated grid still covers the image with one sample per 4 x 4 pixels.
    assert ok.sum() >= 0.98 * (208 // 4) * (160 // 4)
    rows, cols = grid.from_pixels(*grid.to_pixels(3.0, 5.0))
    assert math.isclose(float(rows), 3.0, abs_tol=1e-9) and math.isclose(float(cols), 5.0, abs_tol=1e-9)


def test_scalar_ray_and_ground_match_the_vectorized_ones():
    """ray_at / ground_at (compiled, one pixel) agree with pixel_to_ray / pixel_to_ground."""
    rng = np.random.default_rng(3)
    cam = Camera()
    for _ in range(50):
        view = cam.view(rng.uniform(-1.5, 1.5), roll=rng.uniform(-0.1, 0.1), pitch=rng.uniform(-0.1, 0.1))
        u, v = rng.uniform(-5, 213), rng.uniform(-5, 165)
        np.testing.assert_allclose(view.ray_at(u, v), view.pixel_to_ray(u, v), atol=1e-12)
        for z in (0.0, 0.04):
            pts, ok = view.pixel_to_ground(u, v, z)
            got = view.ground_at(u, v, z)
            assert (got is not None) == bool(ok)
            if got is not None:
                np.testing.assert_allclose(got, pts, atol=1e-12)
