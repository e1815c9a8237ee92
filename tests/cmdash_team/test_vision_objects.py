"""Ball, goal, beacon and field-line detection on synthesized segmented images."""

import math

import numpy as np
import pytest

from cmdash_team.camera import Camera
from cmdash_team.field import FIELD, GREEN, WHITE, LandmarkKind
from cmdash_team.geometry import point_to_polar, to_field_frame, to_robot_frame
from cmdash_team.vision.detector import VisionConfig, VisionDetector, perceive
from cmdash_team.vision.grid import ScanGrid
from cmdash_team.vision.objects import ABOVE, BELOW, LEFT, RIGHT, LineConfig, Source, detect_line_points
from envs.soccer.imaging import Imager

IMAGER = Imager(1)


def look(pose, ball=None, tilt=None, pan=0.0, roll=0.0):
    scene = IMAGER.scene(np.asarray([pose], float), [0], [pan], [True], ball, tilts=tilt, rolls=roll)
    return IMAGER.render_images(scene)[0].copy()


def truth(pose, xy):
    d, b = point_to_polar(to_robot_frame(np.asarray(pose, float), np.asarray(xy, float)))
    return float(d), float(b)


@pytest.mark.parametrize("on_grid", [False, True])
@pytest.mark.parametrize("distance,bearing", [(1.0, 0.0), (1.0, 0.3), (0.5, -0.2), (2.0, 0.1)])
def test_ball_distance_and_bearing(distance, bearing, on_grid):
    pose = (0.2, -0.3, 0.4)
    ball = to_field_frame(np.array(pose), [distance * math.cos(bearing), distance * math.sin(bearing)])
    img = look(pose, ball)
    p = VisionDetector(config=VisionConfig(objects_on_grid=on_grid)).detect(img, 0.0)
    assert p.ball is not None
    tol = 0.15 if on_grid or distance > 1.5 else 0.05
    assert abs(p.ball[0] - distance) <= tol * distance
    assert abs(p.ball[1] - bearing) < 0.05


def test_ball_with_level_head_uses_size():
    # With the head level a far ball lies just below the horizon, where the ground projection
    # is unreliable; the detector then measures the ball's size.
    pose = (0.0, 0.0, 0.0)
    img = look(pose, (3.0, 0.0), tilt=0.0)
    p = perceive(img, 0.0, tilt=0.0)
    assert p.ball is not None and abs(p.ball[0] - 3.0) < 0.15 * 3.0


BEACON_VIEWS = [  # a pose in front of each beacon, looking at it with the head level
    (-0.6, 0.9), (-0.6, -0.9), (0.6, 0.9), (0.6, -0.9)]


@pytest.mark.parametrize("index", range(4))
def test_beacon_identity_and_distance(index):
    lm = FIELD.landmarks[index]
    assert lm.kind == LandmarkKind.BEACON
    x, y = BEACON_VIEWS[index]
    pose = (x, y, math.atan2(lm.y - y, lm.x - x) + 0.15)
    p = perceive(look(pose, tilt=0.0), 0.0, tilt=0.0)
    ids = p.landmarks[:, 0].astype(int).tolist()
    assert ids.count(lm.id) == 1 and not any(FIELD.landmarks[i].kind == LandmarkKind.BEACON and i != lm.id
                                             for i in ids)
    row = p.landmarks[ids.index(lm.id)]
    d, b = truth(pose, (lm.x, lm.y))
    assert abs(row[1] - d) < 0.1 * d and abs(row[2] - b) < 0.05


@pytest.mark.parametrize("colour_goal", ["goal_yellow", "goal_skyblue"])
def test_goal_and_posts(colour_goal):
    lms = {lm.name: lm for lm in FIELD.landmarks}
    goal = lms[colour_goal]
    pose = (goal.x * 0.4, 0.1, 0.0 if goal.x > 0 else math.pi)
    p = perceive(look(pose, tilt=-0.15), 0.0, tilt=-0.15)
    seen = {FIELD.landmarks[int(i)].name: (d, b) for i, d, b in p.landmarks}
    colour = colour_goal.split("_")[1]
    expected = {colour_goal, f"post_{colour}_left", f"post_{colour}_right"}
    assert expected <= set(seen)
    for name in expected:
        d, b = truth(pose, (lms[name].x, lms[name].y))
        assert abs(seen[name][0] - d) < 0.1 * d and abs(seen[name][1] - b) < 0.05, name


def _distance_to_lines(points):
    segs = FIELD.line_segments()
    best = np.full(len(points), np.inf)
    for x0, y0, x1, y1 in segs:
        a, e = np.array([x0, y0]), np.array([x1 - x0, y1 - y0])
        t = np.clip(((points - a) @ e) / (e @ e), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * e), axis=1))
    circle = np.abs(np.linalg.norm(points, axis=1) - FIELD.centre_circle_radius)
    return np.minimum(best, circle)


@pytest.mark.parametrize("pose", [(-0.6, 0.1, 0.0), (1.5, -1.2, -0.5), (-2.0, 0.4, math.pi)])
def test_line_points_lie_on_painted_lines(pose):
    p = perceive(look(pose), 0.0)
    assert len(p.line_points) >= 5
    field_pts = to_field_frame(np.array(pose), p.line_points)
    err = _distance_to_lines(field_pts)
    assert np.median(err) < 0.03 and np.quantile(err, 0.9) < 0.06


def test_percepts_validate():
    pose = (-0.5, 0.8, math.atan2(1.95 - 0.8, -1.35 + 0.5))
    p = perceive(look(pose, (0.0, 1.2), tilt=0.0), 0.3, tilt=0.0)
    assert p.validate() is p
    assert p.head_pan == pytest.approx(0.3)


def test_grid_fast_path_finds_ball_goal_and_beacon():
    imager = Imager(1)
    lm = FIELD.landmarks[2]  # pink over sky-blue, at +x +y
    pose = (-0.5, 0.9, 0.07)  # the beacon on the left, the sky-blue goal on the right
    scene = imager.scene(np.asarray([pose], float), [0], [0.0], [True], to_field_frame(np.array(pose), [0.9, 0.0]),
                         tilts=-0.1)
    grid = imager.render_grids(scene)[0].copy()
    p = VisionDetector().detect_grid(grid, 0.0, tilt=-0.1)
    assert p.ball is not None and abs(p.ball[0] - 0.9) < 0.1 * 0.9
    names = {FIELD.landmarks[int(i)].name: (d, b) for i, d, b in p.landmarks}
    assert "beacon_pink_over_skyblue" in names and not any(n.startswith("beacon") and n != lm.name for n in names)
    d, b = truth(pose, (lm.x, lm.y))
    assert abs(names[lm.name][0] - d) < 0.2 * d and abs(names[lm.name][1] - b) < 0.05
    assert any(n.startswith("post_skyblue") for n in names)


def test_known_pitch_wobble_keeps_ball_distance():
    pose = (0.0, 0.0, 0.0)
    for pitch in (-0.03, 0.03):
        scene = IMAGER.scene(np.asarray([pose], float), [0], [0.0], [True], (1.12, 0.0), pitches=pitch)
        img = IMAGER.render_images(scene)[0].copy()
        told = perceive(img, 0.0, pitch=pitch)
        assert abs(told.ball[0] - 1.12) < 0.03
        # Not telling the detector about the wobble biases the ground projection.
        blind = perceive(img, 0.0)
        assert abs(blind.ball[0] - 1.12) > 2 * abs(told.ball[0] - 1.12)


def _tilted_grid():
    view = Camera().view(0.2, -0.3, roll=0.07, pitch=0.02)
    return view, ScanGrid.for_view(view)


def test_source_pixels_match_the_scan_grid_and_the_image():
    _, grid = _tilted_grid()
    src = Source.of_grid(grid.sample(np.ones((160, 208), np.uint8)), grid)
    for row, col in ((0.0, 0.0), (10.5, 3.25), (-0.5, 60.0), (50.0, 30.5)):
        u, v = grid.to_pixels(np.array(row), np.array(col))
        assert src.to_pixels(row, col) == (float(u), float(v))  # the same bits, not just close
    assert Source.of_image(np.zeros((160, 208), np.uint8)).to_pixels(12.5, -0.5) == (-0.5, 12.5)


def test_source_ray_and_ground_match_the_camera():
    view, grid = _tilted_grid()
    src = Source.of_grid(grid.sample(np.ones((160, 208), np.uint8)), grid)
    u, v = src.to_pixels(40.0, 20.0)
    dx, dy, dz, horizontal = src.ray(view, 40.0, 20.0)
    assert (dx, dy, dz) == tuple(view.pixel_to_ray(u, v).tolist()) and horizontal == np.hypot(dx, dy)
    pts, ok = view.pixel_to_ground(u, v, 0.04)
    x, y, dist = src.ground(view, 40.0, 20.0, 0.04)
    assert bool(ok) and (x, y) == tuple(pts.tolist()) and dist == np.hypot(x - view.position[0], y - view.position[1])
    assert src.ground(view, 0.0, 30.0)[2] == -1.0  # above the horizon: the ray misses the ground


def test_touches_border_by_side():
    valid = np.ones((5, 6), bool)
    valid[0, 4] = False  # a sample outside the camera image
    src = Source(np.zeros((5, 6), np.uint8), valid, _tilted_grid()[1].axes, 4.0)
    assert src.touches_border(1, 1, 4, 4, ABOVE) and not src.touches_border(1, 1, 4, 4, BELOW | LEFT | RIGHT)
    assert src.touches_border(2, 3, 0, 0, LEFT) and not src.touches_border(2, 3, 0, 0, RIGHT)
    assert src.touches_border(4, 4, 1, 2, BELOW) and not src.touches_border(1, 3, 1, 3)


def _line_image():
    img = np.full((51, 61), GREEN, np.uint8)
    img[30:33, 5:55] = WHITE  # a painted line across the view, and one along it
    img[10:48, 28:30] = WHITE
    return img


def _edges(img):
    """(row, col) of white samples next to green ones, row by row."""
    h, w = img.shape
    return [(r, c) for r in range(h) for c in range(w) if img[r, c] == WHITE and any(
        0 <= r + dr < h and 0 <= c + dc < w and img[r + dr, c + dc] == GREEN
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)))]


def test_line_points_filtered_by_horizon_boxes_and_range_then_subsampled_evenly():
    view, grid = _tilted_grid()
    img = _line_image()
    img[~grid.valid] = 0  # outside the camera image, as VisionDetector.detect_grid clears it
    src = Source.of_grid(img, grid)
    cfg = LineConfig(max_points=10_000, max_distance=3.0)

    def expected(keep):
        out = []
        for r, c in _edges(img):
            x, y, dist = src.ground(view, r, c)
            if keep(r, c) and 0.0 <= dist <= cfg.max_distance:
                out.append([x, y])
        return out

    every = detect_line_points(src, view, cfg)
    assert every.tolist() == expected(lambda r, c: True) and len(every) > 60
    kept = detect_line_points(src, view, cfg, horizon=20.0, boxes=np.array([[25.0, 40.0, 35.0]]))
    assert kept.tolist() == expected(lambda r, c: r >= 20.0 and not (24.5 <= c <= 40.5 and r <= 35.0))
    assert 0 < len(kept) < len(every)
    few = detect_line_points(src, view, LineConfig(max_points=25, max_distance=3.0))
    assert few.tolist() == every[np.linspace(0, len(every) - 1, 25).round().astype(int)].tolist()


@pytest.mark.parametrize("seed", range(3))
def test_line_points_are_the_valid_white_samples_next_to_green(seed):
    """On random images one to four mask words wide, with invalid samples not cleared and a
    stride: a point for every valid white sample (on a kept row or column) with a green
    4-neighbour, in row-major order."""
    rng = np.random.default_rng(seed)
    view = Camera().view(0.0)
    axes = np.array([0.0, 100.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0])  # u = col, v = 100 + row: the ground
    for _ in range(12):
        h, w = int(rng.integers(1, 30)), int(rng.integers(1, 208))
        img = rng.choice(np.array([0, GREEN, WHITE], np.uint8), size=(h, w), p=rng.dirichlet(np.ones(3)))
        valid = rng.random((h, w)) < 0.8
        stride = int(rng.integers(1, 3))
        src = Source(img, valid, axes, 1.0)
        cfg = LineConfig(max_points=10_000, max_distance=50.0, stride=stride)
        want = []
        for r, c in _edges(img):
            if valid[r, c] and not (stride > 1 and r % stride and c % stride):
                x, y, dist = src.ground(view, r, c)
                if 0.0 <= dist <= cfg.max_distance:
                    want.append([x, y])
        got = detect_line_points(src, view, cfg)
        assert got.tolist() == want


@pytest.mark.parametrize("bad", [{"max_points": -1}, {"max_distance": 0.0}, {"max_distance": float("nan")},
                                 {"stride": 0}, {"max_points": 2.5}])
def test_line_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        LineConfig(**bad)


@pytest.mark.parametrize("make, bad", [
    ("RobotDetectorConfig", {"min_column_length": -1}),
    ("RobotDetectorConfig", {"floor_run": 0}),
    ("RobotDetectorConfig", {"min_white_fraction": 1.5}),
    ("RobotDetectorConfig", {"min_box_columns": 2.0}),
    ("RobotDetectorConfig", {"report_blocked_view": 1}),
    ("BallConfig", {"max_distance": 0.0}),
    ("BallConfig", {"min_area": float("inf")}),
    ("GoalConfig", {"max_occluded": 2.0}),
    ("BeaconConfig", {"max_gap": -2}),
    ("BeaconConfig", {"min_overlap": -0.1}),
])
def test_detector_configs_reject_bad_thresholds(make, bad):
    from cmdash_team.vision import objects, robots

    cls = getattr(robots, make, None) or getattr(objects, make)
    with pytest.raises(ValueError, match=next(iter(bad))):
        cls(**bad)
    cls()  # the defaults are valid


def test_compiled_mark_distances_are_numpys_hypot():
    """The pipeline's kernel writes each mark's distance with libm's hypot; the project's polar
    coordinates use numpy's, which must give the same bits (ordinary, tiny, huge and special
    values)."""
    from cmdash_team.vision.detector import _put_mark

    rng = np.random.default_rng(0)
    n = 200_000
    scale = 10.0 ** rng.uniform(-310, 307, n)
    x = rng.normal(size=n) * np.where(rng.random(n) < 0.5, scale, 1.0)
    y = rng.normal(size=n) * np.where(rng.random(n) < 0.5, scale, 1.0)
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 1.7e308])
    x = np.concatenate([x, np.repeat(special, len(special))])
    y = np.concatenate([y, np.tile(special, len(special))])
    marks, xy = np.empty((len(x), 4)), np.empty((len(x), 2))
    for j in range(len(x)):
        _put_mark(marks, xy, j, 0.0, x[j], y[j])
    with np.errstate(over="ignore"):  # the largest values' lengths overflow to infinity
        want = np.hypot(x, y)
    np.testing.assert_array_equal(marks[:, 1], want)


@pytest.mark.parametrize("limit", [2.5, 7.0, 1e-3, 0.0, -1.0, 1e-200, 1e200, math.inf, math.nan])
def test_range_test_is_hypot_against_the_limit(limit):
    """The line points' range test (squared length first, hypot only near the limit) decides as
    the compiled ``math.hypot(a, b) <= limit`` does (libm's hypot, which numpy's is; Python's
    differs in the last bit): random lengths, lengths a hair from the limit, tiny, huge and zero
    ones."""
    from cmdash_team.vision.objects import _range_bounds, _within

    rng = np.random.default_rng(7)
    scale = limit if math.isfinite(limit) and limit > 0 else 1.0
    angle = rng.uniform(0, 2 * np.pi, 20000)
    length = np.concatenate([rng.uniform(0, 2 * scale, 10000),
                             scale * (1 + rng.uniform(-1e-8, 1e-8, 5000)),
                             scale * (1 + rng.integers(-40, 40, 5000) * 2.0 ** -52)])
    pairs = list(zip((length * np.cos(angle)).tolist(), (length * np.sin(angle)).tolist(), strict=True))
    pairs += [(0.0, 0.0), (1e-170, 1e-170), (1e170, 1e170), (-1e-160, 3e-155), (1e300, 0.0), (0.0, -scale)]
    sure_in, sure_out = _range_bounds(limit)
    for a, b in pairs:
        assert _within(a, b, limit, sure_in, sure_out) == (np.hypot(a, b) <= limit), (a, b)
