"""The geometric camera: cone, range, occlusion, noise model, and the numba kernel against numpy."""

import math

import numpy as np
import pytest

from cmdash_team.field import FIELD
from cmdash_team.robot import ERS7
from envs.soccer.config import GeometricCameraConfig
from envs.soccer.geometric_camera import GeometricCamera

TEAM = np.array([0] * 4 + [1] * 4)
EXACT = GeometricCameraConfig(recognition_near=1.0, recognition_far=1.0, distance_noise=0.0,
                              distance_noise_floor=0.0, bearing_noise=0.0, red_team_recall=1.0,
                              false_robot_rate=0.0, false_ball_rate=0.0)


def _poses(**placed):
    # Everybody far apart at the side, looking out of the field, unless placed.
    p = np.array([[-2.5 + 0.7 * i, -1.9, -math.pi / 2] for i in range(8)])
    for key, pose in placed.items():  # "r1" is red_1 (index 1), "b1" is blue_1 (index 5)
        p[int(key[1:]) + (4 if key[0] == "b" else 0)] = pose
    return p


def _observe(poses, ball=(5.0, 5.0), config=EXACT, pan=None, backend="numba", seed=0):
    cam = GeometricCamera(8, TEAM, FIELD, ERS7, config, backend)
    pan = np.zeros(8) if pan is None else pan
    return cam.observe(poses, pan, np.ones(8, bool), np.asarray(ball, float), np.random.default_rng(seed))


def test_numba_kernel_matches_numpy_reference_on_random_scenes():
    rng = np.random.default_rng(1)
    cfg = GeometricCameraConfig(false_robot_rate=0.2, false_ball_rate=0.2)
    kernel = GeometricCamera(8, TEAM, FIELD, ERS7, cfg, "numba")
    ref = GeometricCamera(8, TEAM, FIELD, ERS7, cfg, "numpy")
    seen = 0
    for t in range(200):
        poses = np.column_stack([rng.uniform(-2.7, 2.7, 8), rng.uniform(-1.8, 1.8, 8), rng.uniform(-np.pi, np.pi, 8)])
        pan, active, ball = rng.uniform(-1.5, 1.5, 8), rng.random(8) > 0.15, rng.uniform(-2.5, 2.5, 2)
        a = kernel.observe(poses, pan, active, ball, np.random.default_rng(t))
        got = [x.copy() for x in (a.ball, a.robots, a.landmarks, a.lines)]
        b = ref.observe(poses, pan, active, ball, np.random.default_rng(t))
        for x, y in zip(got, (b.ball, b.robots, b.landmarks, b.lines)):
            np.testing.assert_allclose(x, y, atol=1e-9)
        seen += int(got[0][:, 0].sum() + got[1][..., 0].sum())
    assert seen > 50  # the scenes really contained detections


def test_ball_ahead_is_seen_at_its_distance_and_bearing():
    d = _observe(_poses(r0=(0.0, 0.0, 0.0)), ball=(1.0, 0.2))
    seen, dist, bear = d.ball[0]
    assert seen == 1 and dist == pytest.approx(math.hypot(1.0, 0.2)) and bear == pytest.approx(math.atan2(0.2, 1.0))


def test_outside_the_cone_is_not_seen_but_panning_the_head_finds_it():
    poses = _poses(r0=(0.0, 0.0, 0.0))
    assert _observe(poses, ball=(0.0, 1.0)).ball[0, 0] == 0  # 90 deg to the left
    pan = np.zeros(8)
    pan[0] = math.radians(85)
    d = _observe(poses, ball=(0.0, 1.0), pan=pan)
    assert d.ball[0, 0] == 1 and d.ball[0, 2] == pytest.approx(math.pi / 2)


def test_ball_just_under_the_chin_is_below_the_image():
    assert _observe(_poses(r0=(0.0, 0.0, 0.0)), ball=(0.19, 0.0)).ball[0, 0] == 0


def test_range_limits_per_object_kind():
    poses = _poses(r0=(-2.0, 0.0, 0.0), b0=(-2.0 + EXACT.robot_range + 0.2, 0.0, 0.0))
    d = _observe(poses, ball=(-2.0 + EXACT.ball_range + 0.3, 0.0))
    assert d.robots[0, 4, 0] == 0 and d.ball[0, 0] == 0
    poses = _poses(r0=(-2.0, 0.0, 0.0), b0=(-2.0 + EXACT.robot_range - 0.2, 0.0, 0.0))
    assert _observe(poses).robots[0, 4, 0] == 1


def test_a_robot_in_between_hides_the_ball_and_the_robot_behind_it():
    poses = _poses(r0=(0.0, 0.0, 0.0), r1=(0.5, 0.0, 0.0), b1=(1.0, 0.0, math.pi))
    d = _observe(poses, ball=(0.8, 0.0))
    assert d.robots[0, 1, 0] == 1  # the near robot is seen
    assert d.robots[0, 5, 0] == 0 and d.ball[0, 0] == 0
    # Step the occluder aside and both appear.
    poses[1] = (0.5, 0.6, 0.0)
    d = _observe(poses, ball=(0.8, 0.0))
    assert d.robots[0, 5, 0] == 1 and d.ball[0, 0] == 1


def test_a_tall_beacon_shows_over_a_nearby_robot_but_not_over_a_close_one():
    beacon = FIELD.landmarks[2]  # pink over sky-blue at (+1.35, +1.95)
    viewer = (beacon.x - 2.0, beacon.y, 0.0)
    far = _poses(r0=viewer, b1=(beacon.x - 0.8, beacon.y, 0.0))
    near = _poses(r0=viewer, b1=(beacon.x - 1.7, beacon.y, 0.0))
    assert _observe(far).landmarks[0, 2, 0] == 1
    assert _observe(near).landmarks[0, 2, 0] == 0


def test_team_colour_follows_the_report_rule():
    poses = _poses(r0=(0.0, 0.0, 0.0), r1=(0.8, 0.3, 0.0), b1=(0.8, -0.3, 0.0))
    d = _observe(poses)
    assert d.robots[0, 1, 3] == 0 and d.robots[0, 5, 3] == 1
    # With the red uniform never recognised, red robots are reported blue (the report's fallback).
    from dataclasses import replace
    d = _observe(poses, config=replace(EXACT, red_team_recall=0.0))
    assert d.robots[0, 1, 3] == 1


def test_recognition_rate_and_noise_follow_the_config():
    poses = _poses(r0=(0.0, 0.0, 0.0))
    cfg = GeometricCameraConfig(false_ball_rate=0.0)
    hits, dists = 0, []
    for s in range(400):
        d = _observe(poses, ball=(1.0, 0.0), config=cfg, seed=s)
        if d.ball[0, 0]:
            hits += 1
            dists.append(d.ball[0, 1])
    assert abs(hits / 400 - cfg.recognition_near) < 0.04
    assert abs(np.std(dists) - math.hypot(cfg.distance_noise * 1.0, cfg.distance_noise_floor)) < 0.02
    assert abs(np.mean(dists) - 1.0) < 0.02


def test_line_points_lie_on_painted_lines():
    poses = _poses(r0=(0.0, -1.2, -math.pi / 2))  # looking at the side line from 0.6 m
    d = _observe(poses)
    pts = d.lines[0][d.lines[0, :, 0] > 0][:, 1:]
    assert 5 <= len(pts) <= EXACT.max_line_points
    world = np.column_stack([0.0 + pts[:, 1], -1.2 - pts[:, 0]])  # robot faces -y: x_r -> -y, y_r -> +x
    on_side_line = np.isclose(world[:, 1], -1.8, atol=0.06)  # line points carry ~2 % noise
    on_halfway = np.isclose(world[:, 0], 0.0, atol=0.06)
    assert np.all(on_side_line | on_halfway)


def test_percepts_of_a_frame_validate():
    poses = _poses(r0=(0.0, 0.0, 0.0), b1=(0.8, 0.1, math.pi))
    d = _observe(poses, ball=(1.2, -0.2))
    p = d.percepts(0).validate()
    assert p.ball is not None and len(p.robots) == 1 and p.robots[0, 2] == 1
    assert set(p.landmarks[:, 0].astype(int)) <= set(range(len(FIELD.landmarks)))
