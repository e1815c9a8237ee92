"""The report's robot detector (section 2.1) on synthesized segmented images."""

import math

import numpy as np
import pytest

from cmdash_team.camera import Camera
from cmdash_team.field import Colour
from cmdash_team.geometry import point_to_polar, to_robot_frame
from cmdash_team.vision.detector import VisionDetector
from cmdash_team.vision.grid import ScanGrid
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED
from cmdash_team.vision.robots import RobotDetector, RobotDetectorConfig
from envs.soccer.imaging import Imager, ImagingConfig

IMAGER = Imager(4)


def see(poses, teams, ball=None, pan=0.0, tilt=None, roll=0.0, noise=0.0, seed=0):
    """Robot 0's full image of a placed scene, and its percepts."""
    poses = np.asarray(poses, dtype=np.float64)
    n = len(poses)
    imager = IMAGER if n == 4 else Imager(n)
    pans = np.zeros(n)
    pans[0] = pan
    rolls = np.zeros(n)
    rolls[0] = roll
    scene = imager.scene(poses, teams, pans, np.ones(n, bool), ball, tilts=tilt, rolls=rolls)
    img = imager.render_images(scene)[0].copy()
    if noise:
        from envs.soccer.imaging import apply_noise
        apply_noise(img, np.random.default_rng(seed), noise)
    det = VisionDetector()
    return img, det.detect(img, pan, tilt, roll), det


def truth(observer, other):
    d, b = point_to_polar(to_robot_frame(np.asarray(observer, float), np.asarray(other, float)[:2]))
    return float(d), float(b)


PARK = [(-2.5, -1.7, 0.0), (-2.5, 1.7, 0.0)]  # out of view behind the observer


@pytest.mark.parametrize("team", [TEAM_RED, TEAM_BLUE])
@pytest.mark.parametrize("heading", [math.pi / 2, 0.0, 0.6])
def test_lone_robot_ahead_is_detected_once_with_team_and_distance(team, heading):
    me, other = (0.0, 0.0, 0.0), (0.6, 0.0, heading)
    _, p, _ = see([me, other, *PARK], [0, team, 0, 0])
    assert p.robots.shape == (1, 3)
    d, b = truth(me, other)
    assert abs(p.robots[0, 0] - d) <= 0.1 * d
    assert abs(p.robots[0, 1] - b) < 0.1
    assert int(p.robots[0, 2]) == team


@pytest.mark.parametrize("distance", [0.8, 1.0, 1.2])
def test_robot_detected_at_report_range(distance):
    me, other = (0.3, 0.2, 0.1), (0.3 + distance * math.cos(0.1), 0.2 + distance * math.sin(0.1), 2.0)
    _, p, _ = see([me, other, *PARK], [0, 0, 0, 0])
    assert len(p.robots) == 1 and int(p.robots[0, 2]) == TEAM_RED
    assert abs(p.robots[0, 0] - distance) <= 0.1 * distance


def test_two_robots_side_by_side_make_two_boxes():
    me = (0.0, 0.0, 0.0)
    a, b = (0.8, 0.25, math.pi / 2), (0.8, -0.25, math.pi / 2)
    _, p, _ = see([me, a, b, PARK[0]], [0, 0, 1, 0])
    assert len(p.robots) == 2
    order = np.argsort(-p.robots[:, 1])  # left one first
    for row, other, team in zip(p.robots[order], (a, b), (TEAM_RED, TEAM_BLUE)):
        d, br = truth(me, other)
        assert abs(row[0] - d) < 0.12 * d and abs(row[1] - br) < 0.1 and int(row[2]) == team


def test_robot_beyond_range_is_not_detected():
    me = (-1.0, 0.0, 0.0)
    _, p, det = see([me, (1.6, 0.0, 1.0), *PARK], [0, 1, 0, 0])
    assert len(p.robots) == 0
    # It is in the image, but too close to the field horizon for the column test.
    assert det.last.scan.horizon >= 0


def test_occluded_robot_is_not_detected_twice():
    me = (0.0, 0.0, 0.0)
    near, far = (0.6, 0.0, math.pi / 2), (1.1, 0.02, math.pi / 2)
    _, p, _ = see([me, near, far, PARK[0]], [0, 1, 0, 0])
    assert len(p.robots) == 1
    d, _ = truth(me, near)
    assert abs(p.robots[0, 0] - d) <= 0.1 * d


@pytest.mark.parametrize("pose,pan,tilt", [
    ((0.0, 0.0, 0.0), 0.0, None),  # on the centre spot: centre circle and halfway line
    ((-0.5, 0.0, 0.0), 0.0, -0.5),  # looking down at the centre circle
    ((0.0, -1.6, 0.0), 0.3, None),  # along a side line
    ((-1.6, 0.5, math.pi), -0.4, None),  # at the penalty area of the yellow goal
    ((2.0, 0.0, 0.0), 0.0, -0.1),  # at the sky-blue goal
    ((1.0, 1.5, 2.0), 0.8, None),  # at a corner: beacon and carpet edge
])
def test_empty_field_makes_no_false_robots(pose, pan, tilt):
    far = [(-2.6, -1.9, 0.0), (-2.6, 1.9, 0.0), (2.6, 1.9, 0.0)]
    if pose[0] > 0:
        far = [(-2.6, -1.9, 0.0), (-2.6, 1.9, 0.0), (-2.6, 0.0, 0.0)]
    _, p, det = see([pose, *far], [0, 0, 1, 1], pan=pan, tilt=tilt)
    assert len(p.robots) == 0, det.last.scan.boxes


@pytest.mark.parametrize("seed", [0, 1])
def test_noise_makes_no_false_robots(seed):
    _, p, _ = see([(0.0, 0.0, 0.3), *PARK, (-2.6, 0.0, 0.0)], [0, 0, 1, 1], noise=0.02, seed=seed)
    assert len(p.robots) == 0


@pytest.mark.parametrize("distance", [0.35, 0.6, 1.0, 1.5])
def test_ball_is_never_a_robot(distance):
    me = (0.0, 0.0, 0.0)
    _, p, _ = see([me, *PARK, (-2.6, 0.0, 0.0)], [0, 0, 1, 1], ball=(0.12 + distance, 0.05))
    assert len(p.robots) == 0
    assert p.ball is not None


@pytest.mark.parametrize("roll", [0.1, -0.12])
def test_rolled_camera_still_finds_horizon_and_robot(roll):
    me, other = (0.0, 0.0, 0.0), (0.7, 0.1, 1.0)
    _, p, det = see([me, other, *PARK], [0, 0, 0, 0], roll=roll)
    assert det.last.scan.horizon >= 0
    assert len(p.robots) == 1
    d, _ = truth(me, other)
    assert abs(p.robots[0, 0] - d) <= 0.1 * d and int(p.robots[0, 2]) == TEAM_RED
    # The scan grid follows the horizon: the field horizon row is parallel to the image horizon,
    # so the reduced image of a level field has its green starting on one row.
    scan = det.last.scan
    assert scan.lengths.max() > 0


def test_grid_fast_path_gives_the_same_robots():
    poses = np.array([(0.0, 0.0, 0.0), (0.7, 0.2, 1.0), (0.9, -0.3, 0.0), PARK[0]])
    teams = [0, 0, 1, 0]
    imager = Imager(4, ImagingConfig())
    scene = imager.scene(poses, teams, np.zeros(4), np.ones(4, bool), None)
    img = imager.render_images(scene)[0].copy()
    grid = imager.render_grids(scene)[0].copy()
    det = VisionDetector()
    full = det.detect(img, 0.0)
    fast = det.detect_grid(grid, 0.0)
    np.testing.assert_allclose(full.robots, fast.robots)
    assert len(full.robots) == 2


def test_bad_input_raises_value_error():
    det = VisionDetector()
    with pytest.raises(ValueError, match="shape"):
        det.detect(np.zeros((160, 207), dtype=np.uint8), 0.0)
    with pytest.raises(ValueError, match="dtype"):
        det.detect(np.zeros((160, 208), dtype=np.float32), 0.0)
    with pytest.raises(ValueError, match="class"):
        det.detect(np.full((160, 208), 42, dtype=np.uint8), 0.0)
    with pytest.raises(ValueError):
        det.detect([[0] * 208] * 160, 0.0)
    with pytest.raises(ValueError, match="shape"):
        det.detect_grid(np.zeros((160, 208), dtype=np.uint8), 0.0)


def test_report_figures_draw_horizon_and_boxes():
    from cmdash_team.vision.figures import boxes_figure, reduced_figure, segmented_figure

    img, p, det = see([(0.0, 0.0, 0.0), (0.7, 0.0, 1.0), *PARK], [0, 0, 0, 0])
    assert len(p.robots) == 1
    seg = segmented_figure(img)
    red = reduced_figure(det.last)
    boxes = boxes_figure(img, det.last)
    assert seg.shape == (320, 416, 3) and boxes.shape == seg.shape
    assert (red == (255, 0, 255)).all(axis=-1).any()  # the field horizon is drawn
    assert (boxes == (255, 60, 60)).all(axis=-1).sum() > 50  # a red team box is drawn
    assert not (seg == (255, 60, 60)).all(axis=-1).any()


@pytest.mark.slow
def test_detector_precision_and_recall_over_random_scenes():
    from envs.soccer.imaging import evaluate_robot_detection

    res = evaluate_robot_detection(40, seed=3)
    near = res["bands"][1]  # 0.5-1.0 m
    assert near["truths"] > 30
    assert near["recall"] > 0.75 and near["precision"] > 0.85 and near["mean_rel_error"] < 0.08
    far = res["bands"][-1]  # beyond 2 m the column test rejects almost everything
    assert far["recall"] < 0.3
    assert res["team_accuracy"]["red"] > 0.9 and res["team_accuracy"]["blue"] > 0.85


@pytest.mark.parametrize("team", [TEAM_RED, TEAM_BLUE])
def test_lone_robot_detected_through_yuv_lighting(team):
    imager = Imager(4, ImagingConfig(classify="yuv"))
    me, other = (0.0, 0.0, 0.0), (0.6, 0.0, math.pi / 2)
    scene = imager.scene(np.array([me, other, *PARK]), [0, team, 0, 0], np.zeros(4), np.ones(4, bool), None)
    img = imager.render_images(scene, np.random.default_rng(7))[0]
    p = VisionDetector().detect(img, 0.0)
    assert len(p.robots) == 1 and int(p.robots[0, 2]) == team
    d, _ = truth(me, other)
    assert abs(p.robots[0, 0] - d) <= 0.1 * d


@pytest.mark.parametrize("team", [TEAM_RED, TEAM_BLUE])
def test_robot_filling_the_view_is_reported_once(team):
    me, other = (0.0, 0.0, 0.0), (0.4, 0.0, math.pi / 2)
    _, p, det = see([me, other, *PARK], [0, team, 0, 0])
    assert det.last.scan.horizon < 0  # no floor in view: the report's detector has nothing to scan
    assert len(p.robots) == 1 and int(p.robots[0, 2]) == team
    assert p.robots[0, 0] < 0.5 and abs(p.robots[0, 1]) < 0.1
    # A view of nothing but background is not a robot.
    _, p2, _ = see([(2.6, 1.7, 0.8), *PARK, (-2.6, 0.0, 0.0)], [0, 0, 0, 0], tilt=0.3)
    assert len(p2.robots) == 0


@pytest.mark.parametrize("pan", [0.8, -1.2])
def test_bearing_includes_the_head_pan(pan):
    me = (0.0, 0.0, 0.0)
    other = (0.12 + 0.8 * math.cos(pan), 0.8 * math.sin(pan), 0.3)
    _, p, _ = see([me, other, *PARK], [0, 1, 0, 0], pan=pan)
    assert len(p.robots) == 1 and int(p.robots[0, 2]) == TEAM_BLUE
    d, b = truth(me, other)
    assert abs(p.robots[0, 1] - b) < 0.08 and abs(p.robots[0, 0] - d) < 0.1 * d
    assert p.head_pan == pytest.approx(pan)


# -- the detector alone, on hand-painted reduced images -----------------------------------------------

VIEW = Camera().view(0.0)
GRID = ScanGrid.for_view(VIEW)
W, R, B, K, Y, P = Colour.WHITE, Colour.RED, Colour.BLUE, Colour.BLACK, Colour.YELLOW, Colour.PINK


def field(grid=GRID, horizon=15):
    """A reduced image of black background over green floor from row ``horizon`` down."""
    img = np.full(grid.valid.shape, int(K), np.uint8)
    img[horizon:] = Colour.GREEN
    return img


def scan(img, grid=GRID, view=VIEW, detector=None):
    """The robot detector's scan of a painted image (samples outside the grid's image are UNKNOWN)."""
    return (detector or RobotDetector()).detect(np.where(grid.valid, img, 0).astype(np.uint8), grid, view)


def _robot(img):
    img[11:25, 24:36] = W  # body from 4 rows above the field horizon down to row 24


def _narrow(img):
    img[11:25, 30] = R  # one column (a white one would be removed as a field line)


def _landmark(img):
    img[11:25, 24:36] = Y
    img[11:13, 24:36] = W


def _beacon(img):
    _robot(img)
    img[8:11, 24:36] = P


def _not_white(img):
    img[11:25, 24:36] = B


def _no_body(img):
    img[15:25, 24:36] = W  # black above the field horizon


def _thin(img):
    img[11:25, 30:34] = W


def _gap(img):
    _robot(img)
    img[11:25, 30] = K  # a column without robot colours is dropped


@pytest.mark.parametrize("paint,reason", [
    (_narrow, "narrow"), (_landmark, "landmark colour"), (_beacon, "beacon base"), (_not_white, "not white"),
    (_no_body, "no body above horizon"), (_thin, "too thin"),
])
def test_each_box_test_names_its_reason(paint, reason):
    img = field()
    paint(img)
    s = scan(img)
    assert s.horizon == 15 and s.boxes == []
    assert [why for *_, why in s.rejected] == [reason]


def test_box_whose_bottom_is_above_the_image_horizon_is_rejected():
    up = Camera().view(0.0, tilt=0.3)
    grid = ScanGrid.for_view(up)
    img = field(grid)
    _robot(img)
    s = scan(img, grid, up)
    assert s.boxes == [] and s.rejected == [(24, 35, "above horizon")]


def test_painted_robot_box_team_and_centre():
    img = field()
    _robot(img)
    (box,) = scan(img).boxes
    assert (box.col0, box.col1, box.row0, box.row1, box.length) == (24, 35, 15.0, 25.0, 10.0)
    assert box.team == TEAM_BLUE and box.red == 0 and box.white_fraction == 1.0
    # The centre lies centre_offset beyond the ground point under the box's bottom-centre.
    u, v = GRID.to_pixels(box.row1 - 0.5, 29.5)
    ground, ok = VIEW.pixel_to_ground(u, v)
    cam = VIEW.position[:2]
    assert ok
    ray = ground - cam
    np.testing.assert_allclose(box.point, cam + ray * (1 + 0.15 / np.hypot(*ray)), rtol=0, atol=1e-12)
    assert box.distance == pytest.approx(np.hypot(*box.point), abs=1e-12)
    assert box.bearing == pytest.approx(np.arctan2(box.point[1], box.point[0]), abs=1e-12)
    img[16:20, 26:34] = R
    (box,) = scan(img).boxes
    assert box.team == TEAM_RED and box.red == 32


def test_robot_running_out_of_the_image_gets_no_centre_offset():
    img = field()
    img[11:, 14:46] = W  # no floor below it
    a = scan(img).boxes
    b = scan(img, detector=RobotDetector(RobotDetectorConfig(centre_offset=0.0))).boxes
    assert len(a) == len(b) == 1
    np.testing.assert_array_equal(a[0].point, b[0].point)
    img[40:] = Colour.GREEN  # now it stands on visible floor
    c = scan(img).boxes
    d = scan(img, detector=RobotDetector(RobotDetectorConfig(centre_offset=0.0))).boxes
    cam = VIEW.position[:2]
    assert np.hypot(*(c[0].point - cam)) - np.hypot(*(d[0].point - cam)) == pytest.approx(0.15, abs=1e-12)


def test_grouping_splits_different_lengths_and_bridges_gaps():
    img = field()
    img[11:25, 12:26] = W
    img[11:33, 26:40] = W  # reaches 8 rows lower: another, nearer robot
    s = scan(img)
    assert [(b.col0, b.col1) for b in s.boxes] == [(12, 25), (26, 39)]  # left to right
    assert s.boxes[0].distance > s.boxes[1].distance
    img = field()
    _gap(img)
    s = scan(img)
    assert s.lengths[30] == 0 and [(b.col0, b.col1) for b in s.boxes] == [(24, 35)]
    s = scan(img, detector=RobotDetector(RobotDetectorConfig(max_gap=0)))
    assert s.boxes == [] and s.rejected == [(24, 29, "too thin"), (31, 35, "too thin")]


def test_replaced_config_takes_effect():
    img = field()
    _robot(img)
    det = RobotDetector()
    assert len(scan(img, detector=det).boxes) == 1
    det.config = RobotDetectorConfig(min_box_columns=13)
    assert scan(img, detector=det).rejected == [(24, 35, "narrow")]


def test_blocked_view_box_from_the_whole_image():
    img = np.full(GRID.valid.shape, int(K), np.uint8)
    img[10:, 20:40] = W
    s = scan(img)
    assert s.horizon == -1 and s.rejected == [] and not s.lengths.any()
    (box,) = s.boxes
    assert (box.col0, box.col1, box.row0, box.row1) == (4, 55, 5.0, 45.0) and box.team == TEAM_BLUE
    u, v = GRID.to_pixels(44.5, 29.5)  # the nearest ground the camera sees
    ground, _ = VIEW.pixel_to_ground(u, v)
    np.testing.assert_allclose(box.point, ground, rtol=0, atol=1e-12)
    img[30:, 20:40] = R
    assert scan(img).boxes[0].team == TEAM_RED
    assert scan(img, detector=RobotDetector(RobotDetectorConfig(report_blocked_view=False))).boxes == []
    img[:] = K  # background alone
    assert scan(img).boxes == []


def test_reduced_image_must_match_the_grid():
    with pytest.raises(ValueError, match="shape"):
        RobotDetector().detect(np.zeros((50, 61), np.uint8), GRID, VIEW)


def _short_lines_made_green(img, max_run):
    """Reference: every maximal white run of at most ``max_run`` samples, along a row or a column,
    with green just before and just after it, becomes green."""
    out = img.copy()
    for grid, target in ((img, out), (img.T, out.T)):
        for r, line in enumerate(grid):
            runs, start = [], None
            for c, v in enumerate([*line.tolist(), -1]):
                if v == W and start is None:
                    start = c
                elif v != W and start is not None:
                    runs.append((start, c))
                    start = None
            for s, e in runs:
                bounded = s > 0 and e < len(line) and line[s - 1] == Colour.GREEN and line[e] == Colour.GREEN
                if e - s <= max_run and bounded:
                    target[r, s:e] = Colour.GREEN
    return out


def _masks(img):
    """A row-mask buffer of ``_remove_lines`` for an image."""
    return np.zeros((3, img.shape[0], (img.shape[1] + 63) // 64), dtype=np.uint64)


@pytest.mark.parametrize("seed", range(4))
def test_field_lines_removed_as_short_white_runs_between_green(seed):
    from cmdash_team.vision.robots import _remove_lines

    rng = np.random.default_rng(seed)
    for _ in range(200):
        h, w = rng.integers(1, 40), rng.integers(1, 150)  # rows of one, two and three mask words
        img = rng.choice(np.array([0, Colour.GREEN, W, K], np.uint8), size=(h, w), p=rng.dirichlet(np.ones(4)))
        max_run = int(rng.integers(0, 5))
        out = np.empty_like(img)
        green = _remove_lines(img, max_run, out, _masks(img))
        np.testing.assert_array_equal(out, _short_lines_made_green(img, max_run))
        bits = (green[:, :, None] >> np.arange(64, dtype=np.uint64)) & np.uint64(1)
        np.testing.assert_array_equal(bits.reshape(h, -1)[:, :w].astype(bool), out == Colour.GREEN)


@pytest.mark.parametrize("seed", range(3))
def test_field_horizon_is_the_highest_start_of_a_green_run(seed):
    from cmdash_team.vision.robots import _field_horizon, _remove_lines

    rng = np.random.default_rng(seed)
    for _ in range(200):
        h, w = rng.integers(1, 30), rng.integers(1, 150)
        img = rng.choice(np.array([0, Colour.GREEN, W], np.uint8), size=(h, w), p=[0.6, 0.3, 0.1])
        run = int(rng.integers(1, 4))
        green = _remove_lines(img, 0, np.empty_like(img), _masks(img))  # max_run 0: nothing is made green
        g = img == Colour.GREEN
        starts = [r for r in range(h - run + 1) if g[r:r + run].all(axis=0).any()]
        assert _field_horizon(green, run) == (starts[0] if starts else -1)


@pytest.mark.parametrize("cols", [1, 5, 61, 63, 64, 65, 127, 128, 130])
def test_class_masks_are_the_rows_white_and_green_bits(cols):
    """The row masks (a vector compare per word) hold bit b of word j where column 64 j + b is
    white (2) or green (1), nothing past the last column, and the copy is the image."""
    from cmdash_team.vision.bits import WORD_BITS, class_masks

    rng = np.random.default_rng(cols)
    frames = rng.integers(0, 4, (3, 7, cols), dtype=np.uint8)  # rows of one buffer, back to back
    frames[0, 0] = 255  # values that are no class are neither
    words = (cols + WORD_BITS - 1) // WORD_BITS
    for img in frames:
        out = np.full_like(img, 77)
        white = np.zeros((img.shape[0], words), np.uint64)
        green = np.zeros_like(white)
        class_masks(img, out, white, green)
        for code, masks in ((2, white), (1, green)):
            want = [[sum(1 << b for b in range(min(WORD_BITS, cols - WORD_BITS * j)) if row[WORD_BITS * j + b] == code)
                     for j in range(words)] for row in img.tolist()]
            assert masks.tolist() == want
        assert np.array_equal(out, img)
    strided = frames[:, :, ::2]  # a view that is not C-contiguous is read as its values
    out = np.empty(strided.shape[1:], np.uint8)
    white = np.zeros((strided.shape[1], (strided.shape[2] + WORD_BITS - 1) // WORD_BITS), np.uint64)
    class_masks(strided[1], out, white, white.copy())
    assert np.array_equal(out, strided[1])
