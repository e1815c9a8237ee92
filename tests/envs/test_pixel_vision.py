"""Pixel vision inside the env: the segmented images and the CMDash detectors feed every observation."""

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from envs import soccer_v0
from tests.envs.scenes import run, scene


@pytest.mark.slow
@pytest.mark.parametrize("kwargs", [dict(vision="pixels", obs_mode="belief"), dict(obs_mode="pixels"),
                                    dict(vision="pixels", obs_mode={"red": "pixels", "blue": "detections"})], ids=str)
def test_pixel_modes_pass_the_parallel_api_test(kwargs):
    parallel_api_test(soccer_v0.parallel_env(half_duration_s=1.0, halves=1, team_size=2, **kwargs), num_cycles=80)


def test_pixels_observation_is_the_segmented_image_and_the_game_vector():
    env = scene(obs_mode="pixels", positions={"red_1": (0.0, 0.0, 0.0), "blue_1": (0.7, 0.0, math.pi)})
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    o = obs["red_1"]
    assert o["image"].shape == (160, 208) and o["image"].dtype == np.uint8
    assert env.observation_space("red_1").contains(o)
    from cmdash_team.field import Colour

    classes = set(np.unique(o["image"]).tolist())
    assert {int(Colour.GREEN), int(Colour.WHITE)} <= classes  # carpet and a robot body or lines
    assert env.layout("red_1").decode(o["vector"])["game_state"][3] == 1.0


def test_pixel_vision_detects_a_robot_ahead_with_its_team():
    env = scene(vision="pixels", obs_mode="detections", positions={"red_1": (0.0, 0.0, 0.0), "blue_1": (0.6, 0.0, math.pi)})
    run(env, 2)
    p = env.unwrapped.percepts("red_1")
    near = p.robots[np.abs(p.robots[:, 0] - 0.6) < 0.1]
    assert len(near) == 1 and near[0, 2] == 1  # blue


def test_pixel_vision_localizes_the_belief():
    env = scene(vision="pixels", obs_mode="belief", positions={"red_1": (-1.0, 0.5, 0.3)})
    scan = [0, 0, 0, 0, 0, 0, -1]
    for k in range(60):
        scan[3] = math.sin(k / 8)
        run(env, 1, {"red_1": scan})
    err = np.hypot(*(env.unwrapped.stack("red_1").pose_estimate[:2] - env.truth().pose("red_1")[:2]))
    assert err < 0.15


def test_pixel_vision_is_deterministic():
    def roll():
        env = soccer_v0.parallel_env(vision="pixels", obs_mode="detections", team_size=2, half_duration_s=5)
        env.reset(seed=9)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(20):
            obs, *_ = env.step({a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.agents})
            out.append(np.concatenate([obs[a] for a in sorted(obs)]))
        return np.stack(out)
    assert np.array_equal(roll(), roll())


def test_render_can_show_a_robots_camera_image():
    env = soccer_v0.parallel_env(render_mode="rgb_array", team_size=2, half_duration_s=5)
    env.reset(seed=0)
    plain = env.render()
    env.unwrapped.show_camera("red_1")
    with_panel = env.render()
    assert with_panel.shape[0] == plain.shape[0] and with_panel.shape[1] > plain.shape[1]
    with pytest.raises(ValueError):
        env.unwrapped.show_camera("red_9")
    env.close()


def test_render_shows_the_chosen_robots_particles_and_estimate():
    env = soccer_v0.parallel_env(render_mode="rgb_array", obs_mode="belief", team_size=2, half_duration_s=5)
    env.reset(seed=0)
    env.unwrapped.show_camera("red_1")
    drawn = env.render()
    u = env.unwrapped
    plain = u._renderer.draw(u.truth(), {a: u.percepts(a) for a in u.possible_agents}, u.camera_config.robot_range,
                             extra_panels={"red_1 camera": u._pixels.image(1)})
    assert drawn.shape == plain.shape and not np.array_equal(drawn, plain)  # the overlay adds the particles
    env.close()


def test_packing_keeps_the_nearest_landmark_and_spreads_the_line_points():
    from envs.soccer.pixel_camera import _pack_row

    n, n_lms, n_lines = 3, 4, 5
    ball, robots, lms, lines = np.ones((n, 3)), np.ones((n, n, 4)), np.ones((n, n_lms, 3)), np.ones((n, n_lines, 3))
    seen = np.array([(2.0, 0.1, 1.0), (3.0, -0.2, 0.0), (4.0, 0.3, -1.0), (5.0, 0.0, 1.0)])
    marks = np.array([(1.0, 3.0, 0.5), (1.0, 2.0, 0.4), (3.0, 1.0, -0.1), (1.0, 2.5, 0.3)])
    points = np.column_stack([np.arange(23.0), -np.arange(23.0)])
    _pack_row(1, True, 1.5, -0.25, seen, marks, points, ball, robots, lms, lines)
    np.testing.assert_array_equal(ball[1], (1.0, 1.5, -0.25))
    np.testing.assert_array_equal(robots[1, :, 1:], seen[:n])  # the first n detections
    assert (robots[1, :, 0] == 1.0).all()
    np.testing.assert_array_equal(lms[1], [(0, 0, 0), (1.0, 2.0, 0.4), (0, 0, 0), (1.0, 1.0, -0.1)])
    pick = np.linspace(0, len(points) - 1, n_lines).astype(int)
    np.testing.assert_array_equal(lines[1, :, 1:], points[pick])
    # Nothing seen: the row is cleared; fewer points than slots fill the first ones.
    _pack_row(2, False, 0.0, 0.0, np.zeros((0, 3)), np.zeros((0, 3)), points[:2], ball, robots, lms, lines)
    assert not ball[2].any() and not robots[2].any() and not lms[2].any()
    np.testing.assert_array_equal(lines[2], [(1.0, 0.0, 0.0), (1.0, 1.0, -1.0), (0, 0, 0), (0, 0, 0), (0, 0, 0)])
    assert (ball[0] == 1.0).all()  # other rows untouched
    with pytest.raises(IndexError):
        _pack_row(0, False, 0.0, 0.0, seen, np.array([(7.0, 1.0, 0.0)]), points, ball, robots, lms, lines)


def _rendered_frame(seed: int, n: int = 8):
    """A random frame of ``n`` robots: the renderer's scan-grid samples and what made them."""
    from envs.soccer.imaging import Imager

    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-2.7, 2.7, n), rng.uniform(-1.8, 1.8, n), rng.uniform(-math.pi, math.pi, n)])
    poses[1, :2] = poses[0, :2] + 0.7 * np.array([math.cos(poses[0, 2]), math.sin(poses[0, 2])])  # one robot ahead
    ball = poses[-1, :2] + 0.8 * np.array([math.cos(poses[-1, 2]), math.sin(poses[-1, 2])])
    pans, rolls, pitches = rng.uniform(-1.0, 1.0, n), rng.uniform(-0.05, 0.05, n), rng.uniform(-0.03, 0.03, n)
    imager = Imager(n)
    scene = imager.scene(poses, np.arange(n) % 2, pans, np.ones(n, bool), ball, rolls=rolls, pitches=pitches)
    images = imager.render_grids(scene).copy()
    return imager, scene, images, pans, rolls, pitches


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_detection_is_each_detectors_own(seed):
    """``detect_grids`` gives every active robot what its own ``detect_grid`` gives, with or without
    the renderer's grid pixels (and when they were made for other cameras), sets each detector's
    ``last`` to its frame, and leaves inactive robots with empty percepts."""
    from cmdash_team.camera import Camera
    from cmdash_team.vision.detector import VisionConfig, VisionDetector, detect_grids
    from cmdash_team.vision.grid import OfferedGrids, ScanGrid

    imager, scene, images, pans, rolls, pitches = _rendered_frame(seed)
    n = len(pans)
    cam, config = Camera(imager.config.camera), VisionConfig(grid=imager.config.grid)
    active = np.ones(n, bool)
    active[5] = False
    valid = imager.grid_inside_buffer
    others = np.roll(scene.rotations, 1, axis=0), np.roll(valid, 1, axis=0)  # grids of other cameras
    for offered in (None, OfferedGrids(cam.config, config.grid, scene.rotations, valid),
                    OfferedGrids(cam.config, config.grid, *others)):
        dets = [VisionDetector(cam, config) for _ in range(n)]
        got = detect_grids(dets, images, pans, rolls=rolls, pitches=pitches, active=active, offered=offered)
        assert len(got) == n
        for i in range(n):
            if not active[i]:
                assert got[i].ball is None and got[i].head_pan == pans[i] and dets[i].last is None
                assert got[i].robots.shape == got[i].landmarks.shape == (0, 3) and got[i].line_points.shape == (0, 2)
                continue
            own = VisionDetector(cam, config)
            want = own.detect_grid(images[i], pans[i], roll=rolls[i], pitch=pitches[i])
            assert got[i].ball == want.ball and got[i].head_pan == want.head_pan
            for name in ("robots", "landmarks", "line_points"):
                np.testing.assert_array_equal(getattr(got[i], name), getattr(want, name))
            last, ref = dets[i].last, own.last
            assert last.view.pan == pans[i]
            np.testing.assert_array_equal(last.view.rotation, ref.view.rotation)
            np.testing.assert_array_equal(last.reduced, ref.reduced)
            boxes = [(b.col0, b.col1, b.team, b.distance, b.bearing) for b in last.scan.boxes]
            assert boxes == [(b.col0, b.col1, b.team, b.distance, b.bearing) for b in ref.scan.boxes]
            assert [[d, b, t] for *_, t, d, b in boxes] == got[i].robots.tolist()
            assert len(last.regions) == len(ref.regions)
            own_grid = ScanGrid.for_view(last.view, config.grid)
            np.testing.assert_array_equal(last.grid.valid, own_grid.valid)


@pytest.mark.parametrize("seed", [0, 1])
def test_frames_packed_at_once_as_row_by_row(seed):
    """``_pack_frames`` on ``detect_grid_rows``' rows writes what ``_pack_row`` writes for each
    robot's percepts (an inactive robot's rows cleared)."""
    from cmdash_team.camera import Camera
    from cmdash_team.vision.detector import VisionConfig, VisionDetector, detect_grid_rows
    from envs.soccer.pixel_camera import _pack_frames, _pack_row

    imager, _scene, images, pans, rolls, pitches = _rendered_frame(seed)
    n = len(pans)
    cam, config = Camera(imager.config.camera), VisionConfig(grid=imager.config.grid)
    active = np.ones(n, bool)
    active[2] = False
    found = detect_grid_rows([VisionDetector(cam, config) for _ in range(n)], images, pans, rolls=rolls,
                             pitches=pitches, active=active)
    assert sum(p.ball is not None for p in found.percepts) + sum(len(p.robots) for p in found.percepts) > 0
    shapes = ((n, 3), (n, 3, 4), (n, 10, 3), (n, 6, 3))
    got = [np.ones(s) for s in shapes]
    want = [np.ones(s) for s in shapes]
    _pack_frames(found.counts, found.robots, found.landmarks, found.lines, *got)
    for i, p in enumerate(found.percepts):
        b = p.ball
        _pack_row(i, b is not None, 0.0 if b is None else b[0], 0.0 if b is None else b[1], p.robots, p.landmarks,
                  p.line_points, *want)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    assert not got[0][2].any() and not got[1][2].any()


def test_batched_detection_rejects_bad_input():
    from cmdash_team.camera import Camera
    from cmdash_team.vision.detector import VisionConfig, VisionDetector, detect_grids
    from cmdash_team.vision.grid import OfferedGrids
    from cmdash_team.vision.objects import BallConfig

    imager, _, images, pans, _, _ = _rendered_frame(0, n=3)
    cam, config = Camera(imager.config.camera), VisionConfig(grid=imager.config.grid)
    dets = [VisionDetector(cam, config) for _ in range(3)]
    bad = images.copy()
    bad[1, 20, 20] = 42
    with pytest.raises(ValueError, match="class 42"):
        detect_grids(dets, bad, pans)
    detect_grids(dets, bad, pans, active=np.array([True, False, True]))  # an inactive frame is not read
    with pytest.raises(ValueError, match="shape"):
        detect_grids(dets, images[:2], pans)
    with pytest.raises(ValueError, match="dtype"):
        detect_grids(dets, images.astype(np.int32), pans)
    with pytest.raises(ValueError, match="offered grids"):
        detect_grids(dets, images, pans, offered=OfferedGrids(cam.config, config.grid, np.zeros((2, 3, 3)),
                                                              np.zeros(images.shape, bool)))
    with pytest.raises(ValueError, match="bool valid masks"):  # pixel columns are not a mask
        detect_grids(dets, images, pans, offered=OfferedGrids(cam.config, config.grid, np.zeros((3, 3, 3)),
                                                              np.zeros(images.shape, np.int32)))
    assert detect_grids([], images[:0], pans[:0]) == []
    other = VisionDetector(cam, VisionConfig(grid=imager.config.grid, ball=BallConfig(min_area=5.0)))
    with pytest.raises(ValueError, match="one camera model"):
        detect_grids([*dets[:2], other], images, pans)


def test_pixel_detections_are_packed_when_first_read_and_hold_the_cameras_last_frame():
    from envs.soccer.pixel_camera import _pack_frames

    env = scene(vision="pixels", obs_mode="belief", positions={"red_1": (0.0, 0.0, 0.0), "blue_1": (0.6, 0.0, math.pi)})
    run(env, 1)
    cam, first = env.unwrapped._pixels, env.unwrapped._detections
    found = cam._unpacked  # the belief observations did not read the arrays
    assert found is not None
    want = [np.full_like(a, 7.0) for a in (cam._ball, cam._robots, cam._lms, cam._lines)]
    _pack_frames(found.counts, found.robots, found.landmarks, found.lines, *want)
    assert want[0][:, 0].any() or want[1][..., 0].any()  # something to compare: a ball or a robot seen
    for got, expected in zip((first.ball, first.robots, first.landmarks, first.lines), want, strict=True):
        np.testing.assert_array_equal(got, expected)
    assert cam._unpacked is None
    run(env, 1)
    second = env.unwrapped._detections
    # As every camera's frame: the arrays are the camera's buffers, holding its last frame.
    assert second.ball is first.ball and second.lines is first.lines
    np.testing.assert_array_equal(second.robots, first.robots)
