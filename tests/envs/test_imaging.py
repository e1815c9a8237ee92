"""The segmented-image synthesizer: numba == numpy, grid fast path == full image, scene content."""

import math

import numpy as np
import pytest

from cmdash_team.field import FIELD, Colour
from envs.soccer.imaging import Imager, ImagingConfig, apply_noise, render_images


def _frame(seed: int, n: int = 8):
    rng = np.random.default_rng(seed)
    poses = np.column_stack([rng.uniform(-2.7, 2.7, n), rng.uniform(-1.8, 1.8, n), rng.uniform(-math.pi, math.pi, n)])
    # Put some robots in front of others so that bodies, shadows and occlusion all show up.
    poses[1, :2] = poses[0, :2] + 0.7 * np.array([math.cos(poses[0, 2]), math.sin(poses[0, 2])])
    poses[2, :2] = poses[0, :2] + 1.1 * np.array([math.cos(poses[0, 2] + 0.2), math.sin(poses[0, 2] + 0.2)])
    ball = poses[3, :2] + 0.8 * np.array([math.cos(poses[3, 2]), math.sin(poses[3, 2])])
    return poses, np.arange(n) % 2, rng.uniform(-1.0, 1.0, n), ball, rng.uniform(-0.1, 0.1, n)


@pytest.mark.parametrize("seed", [0, 1])
def test_numba_kernel_equals_numpy_reference_pixel_for_pixel(seed):
    poses, teams, pans, ball, rolls = _frame(seed)
    active = np.ones(len(poses), dtype=bool)
    active[5] = False  # a penalized robot: off the field, its camera still renders
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, active, ball, rolls=rolls, tilts=-0.25)
    fast = imager.render_images(scene, backend="numba").copy()
    ref = imager.render_images(scene, backend="numpy").copy()
    assert fast.shape == (8, 160, 208) and fast.dtype == np.uint8
    np.testing.assert_array_equal(fast, ref)
    # The scenes are not trivial: robots, ball, lines and the field all appear somewhere.
    seen = set(np.unique(fast).tolist())
    assert {int(Colour.GREEN), int(Colour.WHITE), int(Colour.BLACK), int(Colour.ORANGE)} <= seen


def test_scan_grid_fast_path_equals_full_image_at_its_pixels():
    poses, teams, pans, ball, rolls = _frame(3)
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball, rolls=rolls)
    full = imager.render_images(scene).copy()
    grids = imager.render_grids(scene).copy()
    sampled_us, sampled_vs = (b.copy() for b in imager.grid_pixel_buffers)
    sampled_inside = imager.grid_inside_buffer.copy()
    grids_ref = imager.render_grids(scene, backend="numpy").copy()
    us, vs = imager.grid_pixels(scene)
    # The compiled fast path makes its pixels in the same call: they are grid_pixels' own.
    np.testing.assert_array_equal(sampled_us, us)
    np.testing.assert_array_equal(sampled_vs, vs)
    np.testing.assert_array_equal(sampled_inside, us >= 0)
    np.testing.assert_array_equal(imager.grid_inside_buffer, us >= 0)  # grid_pixels updates it too
    with pytest.raises(ValueError, match="cameras"):
        Imager(len(poses) - 1).render_grids(scene)
    ok = us >= 0
    cam = np.broadcast_to(np.arange(len(poses))[:, None, None], us.shape)
    np.testing.assert_array_equal(grids[ok], full[cam[ok], vs[ok], us[ok]])
    assert (grids[~ok] == 0).all()
    np.testing.assert_array_equal(grids, grids_ref)


def _lone_robot_image(team: int, distance: float = 0.6, heading: float = math.pi / 2):
    poses = np.array([[0.0, 0.0, 0.0], [distance, 0.0, heading]])
    return render_images(poses, [0, team], [0.0, 0.0], [True, True], None)[0]


def test_red_uniform_is_red_and_blue_uniform_is_mostly_black():
    red = _lone_robot_image(0)
    blue = _lone_robot_image(1)
    assert (red == Colour.RED).sum() > 200 and (red == Colour.BLUE).sum() == 0
    # The report's problem: the dark blue uniform classifies mostly black, a little blue.
    n_blue, n_black_extra = (blue == Colour.BLUE).sum(), (blue == Colour.BLACK).sum() - (red == Colour.BLACK).sum()
    assert n_blue > 0 and n_black_extra > 2 * n_blue
    # Legs and shadow: the bottom of the robot is black in both.
    col = red[:, 104]
    rows = np.flatnonzero(col != Colour.GREEN)
    bottom = rows[rows > 80].max()
    assert red[bottom, 104] == Colour.BLACK


def test_penalized_robot_is_not_drawn():
    poses = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, 1.0]])
    seen = render_images(poses, [0, 0], [0.0, 0.0], [True, True], None)[0]
    gone = render_images(poses, [0, 0], [0.0, 0.0], [True, False], None)[0]
    assert (seen == Colour.RED).any() and not (gone == Colour.RED).any() and not (gone == Colour.BLACK)[100:].any()


def test_background_above_field_and_landmarks():
    imager = Imager(1)
    # Looking at the sky-blue goal from the centre, head level.
    scene = imager.scene(np.array([[0.5, 0.0, 0.0]]), [0], [0.0], [True], None, tilts=0.0)
    img = imager.render_images(scene)[0]
    assert (img[0] == Colour.BLACK).all()  # nothing above the field
    assert (img == Colour.SKYBLUE).sum() > 300
    # Looking at the pink-over-yellow beacon.
    lm = FIELD.landmarks[0]
    pose = np.array([[-0.5, 0.8, math.atan2(lm.y - 0.8, lm.x + 0.5)]])
    img = imager.render_image(imager.scene(pose, [0], [0.0], [True], None, tilts=0.0), 0)
    col = img[:, 104]
    pink, yellow = np.flatnonzero(col == Colour.PINK), np.flatnonzero(col == Colour.YELLOW)
    assert len(pink) and len(yellow) and pink.max() < yellow.min()  # pink above yellow
    assert (col[yellow.max() + 1: yellow.max() + 5] == Colour.WHITE).all()  # white base below


def test_noise_uses_the_generator_and_its_rate():
    img = np.full((4, 160, 208), int(Colour.GREEN), dtype=np.uint8)
    a = apply_noise(img.copy(), np.random.default_rng(5), 0.05)
    b = apply_noise(img.copy(), np.random.default_rng(5), 0.05)
    np.testing.assert_array_equal(a, b)
    changed = (a != Colour.GREEN).mean()
    assert 0.04 < changed < 0.05  # 5 % drawn, 1 in 9 redraws the same class
    assert apply_noise(img.copy(), np.random.default_rng(5), 0.0).tolist() == img.tolist()


def test_imager_noise_config_applies_to_grids():
    poses, teams, pans, ball, _ = _frame(4)
    imager = Imager(len(poses), ImagingConfig(noise_rate=0.1))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball)
    clean = imager.render_grids(scene).copy()
    noisy = imager.render_grids(scene, np.random.default_rng(0)).copy()
    us, _ = imager.grid_pixels(scene)
    diff = (clean != noisy)[us >= 0].mean()
    assert 0.07 < diff < 0.1 and (noisy[us < 0] == 0).all()


def test_yuv_mode_classifies_through_the_colour_table():
    from cmdash_team.vision.colour_table import NOMINAL_RGB, ColourTable, rgb_to_yuv

    table = ColourTable()
    nominal = np.clip(np.rint(rgb_to_yuv(np.array(list(NOMINAL_RGB.values())))), 0, 255).astype(np.uint8)
    got = table.classify(nominal).tolist()
    expected = [int(c) for c in NOMINAL_RGB]
    # Every surface reads as itself under the reference light, except the dark blue uniform,
    # which the table (calibrated on well-lit blue) reads as black: the report's problem.
    assert got == [int(Colour.BLACK) if c == Colour.BLUE else c for c in expected]
    with pytest.raises(ValueError):
        table.classify(np.zeros((4, 3), dtype=np.float32))

    poses = np.array([[0.0, 0.0, 0.0], [0.6, 0.0, math.pi / 2], [0.9, 0.5, 0.0]])
    imager = Imager(3, ImagingConfig(classify="yuv"))
    scene = imager.scene(poses, [0, 1, 0], np.zeros(3), np.ones(3, bool), (0.4, -0.2))
    a = imager.render_images(scene, np.random.default_rng(2)).copy()
    b = imager.render_images(scene, np.random.default_rng(2)).copy()
    np.testing.assert_array_equal(a, b)  # the lighting noise comes from the Generator only
    img = a[0]
    assert (img == Colour.RED).sum() > 100 and (img == Colour.ORANGE).sum() > 100
    assert (img == Colour.BLACK).sum() > 5 * max((img == Colour.BLUE).sum(), 1)
    # Vignetting darkens the corners: some misclassification appears there, little in the middle.
    clean = imager.render_images(scene).copy()[0]
    centre = (img[60:100, 80:130] != clean[60:100, 80:130]).mean()
    assert centre < 0.02
    grid = imager.render_grids(scene, np.random.default_rng(2))
    assert grid.shape[0] == 3 and set(np.unique(grid)) <= set(range(10))


def test_unknown_classify_mode_raises():
    with pytest.raises(ValueError, match="classify"):
        Imager(1, ImagingConfig(classify="hsv"))


def _expected_corners(scene, st):
    """The objects' hull corners by their definition, in object order: a box around the ball,
    the static ones, and per robot the hull of its footprint grown by the 3 cm shadow margin on
    the ground and of the 0.28 m high body (corner bits: x sign 4, y sign 2, top 1)."""
    r = scene.ball[3]
    bx, by = scene.ball[:2]
    ball = [(x, y, z) for x in (bx - r, bx + r) for y in (by - r, by + r) for z in (0.0, 2 * r)]
    robots = []
    for x, y, c, s, hl, hw in scene.robots:
        local = [(sx * (hl if top else hl + 0.03), sy * (hw if top else hw + 0.03), 0.28 if top else 0.0)
                 for sx in (-1, 1) for sy in (-1, 1) for top in (0, 1)]
        robots.append([(x + c * lx - s * ly, y + s * lx + c * ly, z) for lx, ly, z in local])
    return np.concatenate([np.array(ball)[None], st.corners[1:], np.array(robots).reshape(-1, 8, 3)])


@pytest.mark.parametrize("with_ball", [True, False])
def test_scene_corners_are_the_objects_hulls_in_object_order(with_ball):
    poses, teams, pans, ball, rolls = _frame(4)
    active = np.ones(len(poses), bool)
    active[[2, 5]] = False  # penalized robots are left out of the objects
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, active, ball if with_ball else None, rolls=rolls)
    st = imager._static
    assert len(scene.robots) == 6
    np.testing.assert_allclose(scene.corners, _expected_corners(scene, st), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(scene.robots[:, :2], poses[active, :2])
    np.testing.assert_array_equal(scene.teams, teams[active])
    np.testing.assert_array_equal(scene.cam_self, [0, 1, -1, 2, 3, -1, 4, 5])
    # The static corners: the goal boxes' and the beacons' bounding boxes.
    lo, hi = st.corners[1:].min(axis=1), st.corners[1:].max(axis=1)
    np.testing.assert_array_equal(lo[:len(st.boxes)], st.boxes[:, 0::2])
    np.testing.assert_array_equal(hi[:len(st.boxes)], st.boxes[:, 1::2])
    np.testing.assert_allclose(lo[len(st.boxes):, :2], st.cyls[:, :2] - st.cyls[:, 2:])
    if not with_ball:
        assert 0 not in scene.vis_idx  # a missing ball is listed by no camera


def test_compiled_culling_boxes_match_the_numpy_definition():
    from envs.soccer.imaging import _project_bboxes

    poses, teams, pans, ball, rolls = _frame(6)
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball, rolls=rolls)
    st = imager._static
    ref = _project_bboxes(imager.config.camera, scene.origins, scene.rotations, _expected_corners(scene, st))
    np.testing.assert_allclose(scene.bboxes, ref, rtol=1e-9, atol=1e-6)
    for i in range(len(poses)):
        listed = scene.vis_idx[i, :scene.n_vis[i]]
        assert (np.diff(listed) > 0).all()  # ascending: the tie rule of both renderers
        assert 1 + len(st.boxes) + len(st.cyls) + scene.cam_self[i] not in listed


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_culling_changes_no_pixel(seed):
    """The image boxes, tiles, carpet cells and plain-carpet squares only skip tests that cannot
    change a pixel: the images equal those rendered with every object's box the whole image
    (every tile then lists every object, so no square is taken for plain carpet)."""
    from dataclasses import replace as dc_replace

    poses, teams, pans, ball, rolls = _frame(seed)
    # Close encounters too: robots beside and behind each other's lens.
    poses[4, :2] = poses[3, :2] + 0.3 * np.array([math.cos(poses[3, 2] + 1.2), math.sin(poses[3, 2] + 1.2)])
    poses[5, :2] = poses[3, :2] - 0.35 * np.array([math.cos(poses[3, 2] - 0.3), math.sin(poses[3, 2] - 0.3)])
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball, rolls=rolls,
                         tilts=np.linspace(-0.9, 0.3, len(poses)))
    culled = imager.render_images(scene).copy()
    n, o = scene.vis_idx.shape
    everything = np.broadcast_to(np.array([-1e9, 1e9, -1e9, 1e9]), (n, o, 4)).copy()
    big = np.empty((o, 8, 3))  # hulls that every lens is inside: no narrowing either
    for k in range(8):
        big[:, k, 0] = 1e3 if k & 4 else -1e3
        big[:, k, 1] = 1e3 if k & 2 else -1e3
        big[:, k, 2] = 1e3 if k & 1 else -1e3
    listed = np.broadcast_to(np.arange(o), (n, o)).copy()
    for i in range(n):
        mine = 1 + len(scene.boxes) + len(scene.cyls) + scene.cam_self[i]
        keep = [k for k in range(o) if k != mine]
        listed[i, :len(keep)] = keep
    plain = dc_replace(scene, bboxes=everything, corners=big, vis_idx=listed,
                       n_vis=np.full(n, o - 1, dtype=np.int64))
    np.testing.assert_array_equal(culled, imager.render_images(plain))
    seen = set(np.unique(culled).tolist())
    assert {int(Colour.WHITE), int(Colour.BLACK)} <= seen and seen & {int(Colour.RED), int(Colour.BLUE)}


def test_vision_report_writes_figures_and_tables(tmp_path):
    from envs.soccer.imaging import write_vision_report

    res = write_vision_report(str(tmp_path), n_scenes=3, seed=1)
    for name in ("figure1_segmented.png", "figure2_reduced.png", "figure3_boxes.png", "vision_report.md"):
        assert (tmp_path / name).stat().st_size > 100
    text = (tmp_path / "vision_report.md").read_text()
    assert "| 0.5-1.0 |" in text and "Team colour accuracy" in text
    assert res["timing"]["grid_numba_ms"] > 0


def test_fit_geometric_camera_returns_config_fields():
    import dataclasses

    from envs.soccer.config import GeometricCameraConfig
    from envs.soccer.imaging import fit_geometric_camera

    fit = fit_geometric_camera(12, seed=2)
    names = {f.name for f in dataclasses.fields(GeometricCameraConfig)}
    assert set(fit["fields"]) <= names
    f = fit["fields"]
    assert 0.5 < f["recognition_near"] <= 1.0 and 1.0 < f["robot_range"] < 4.0
    assert 0.0 < f["distance_noise"] < 0.3 and 0.0 < f["bearing_noise"] < 0.2
    dataclasses.replace(GeometricCameraConfig(), **f)  # usable as a config as it is


def test_rendered_grid_samples_the_pixels_each_robots_detector_reads():
    """The renderer's scan grid (field-frame cameras, all at once) is the grid each robot's
    detector builds from its own robot-frame view: the samples land where the detector looks."""
    from cmdash_team.camera import Camera
    from cmdash_team.vision.grid import ScanGrid

    poses, teams, pans, ball, rolls = _frame(8)
    rolls[:3] = 0.0  # level cameras put many samples exactly half-way between pixels
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball, rolls=rolls, pitches=rolls[::-1])
    us, vs = imager.grid_pixels(scene)
    cam = Camera(imager.config.camera)
    for i in range(len(poses)):
        grid = ScanGrid.for_view(cam.view(pans[i], roll=rolls[i], pitch=rolls[::-1][i]), imager.config.grid)
        np.testing.assert_array_equal(us[i], grid.us)
        np.testing.assert_array_equal(vs[i], grid.vs)


def test_detectors_reuse_the_rendered_grids_only_when_they_are_their_own():
    """``ScanGrid.for_cameras`` on the renderer's pixels gives each robot's own grid (same axes,
    pixels and key), and a detector given it detects exactly as when it builds the grid itself;
    a grid made for another camera pose is ignored."""
    from cmdash_team.camera import Camera
    from cmdash_team.vision.detector import VisionConfig, VisionDetector
    from cmdash_team.vision.grid import ScanGrid

    poses, teams, pans, ball, rolls = _frame(8)
    imager = Imager(len(poses))
    scene = imager.scene(poses, teams, pans, np.ones(len(poses), bool), ball, rolls=rolls, pitches=rolls[::-1])
    images = imager.render_grids(scene).copy()
    cam = Camera(imager.config.camera)
    offered = ScanGrid.for_cameras(cam.config, imager.config.grid, scene.rotations, imager.grid_pixels(scene))
    config = VisionConfig(grid=imager.config.grid)
    for i in range(len(poses)):
        view = cam.view(pans[i], roll=rolls[i], pitch=rolls[::-1][i])
        own = ScanGrid.for_view(view, imager.config.grid)
        assert offered[i].vertical == own.vertical
        for name in ("along", "down", "us", "vs", "valid"):
            np.testing.assert_array_equal(getattr(offered[i], name), getattr(own, name))
        args = (images[i], pans[i])
        kw = {"roll": rolls[i], "pitch": rolls[::-1][i]}
        plain = VisionDetector(cam, config).detect_grid(*args, **kw)
        for grid, used in ((offered[i], True), (offered[(i + 1) % len(poses)], False)):
            det = VisionDetector(cam, config)
            got = det.detect_grid(*args, **kw, grid=grid)
            assert (det.last.grid is grid) == used
            assert got.ball == plain.ball
            for name in ("robots", "landmarks", "line_points"):
                np.testing.assert_array_equal(getattr(got, name), getattr(plain, name))


def test_carpet_cells_list_every_line_that_can_whiten_a_point():
    """The kernel tests only the lines its carpet cell lists: check on points at and near the lines
    (many on cell edges) that every segment, and the circle, a point is white for is listed."""
    from envs.soccer.imaging import static_scene

    st = static_scene()
    hl, hw = FIELD.carpet_half_length, FIELD.carpet_half_width
    hlw, rc = FIELD.line_width / 2, FIELD.centre_circle_radius
    ny, nx, _ = st.cell_segs.shape
    rng = np.random.default_rng(0)
    pts = [rng.uniform((-hl, -hw), (hl, hw), (20000, 2))]
    for x0, y0, x1, y1 in st.segs[:, :4]:  # along each line, across its width
        t = rng.uniform(0, 1, 4000)[:, None]
        pts.append(np.column_stack([x0, y0]) + t * np.array([[x1 - x0, y1 - y0]])
                   + rng.uniform(-1.2 * hlw, 1.2 * hlw, (4000, 2)))
    ang = rng.uniform(-math.pi, math.pi, 4000)
    rad = rc + rng.uniform(-1.2 * hlw, 1.2 * hlw, 4000)
    pts.append(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
    grid_x = -hl + 2 * hl * np.arange(nx + 1) / nx  # points exactly on cell edges
    pts.append(np.column_stack([np.repeat(grid_x, 40), np.tile(np.linspace(-hw, hw, 40), nx + 1)]))
    p = np.concatenate(pts)
    p = p[(np.abs(p[:, 0]) <= hl) & (np.abs(p[:, 1]) <= hw)]
    ix = np.clip(((p[:, 0] + hl) * (nx / (2 * hl))).astype(int), 0, nx - 1)
    iy = np.clip(((p[:, 1] + hw) * (ny / (2 * hw))).astype(int), 0, ny - 1)
    n_white = 0
    for k, (x0, y0, x1, y1) in enumerate(st.segs[:, :4]):
        ex, ey = x1 - x0, y1 - y0
        tt = np.clip(((p[:, 0] - x0) * ex + (p[:, 1] - y0) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
        white = (p[:, 0] - (x0 + tt * ex)) ** 2 + (p[:, 1] - (y0 + tt * ey)) ** 2 <= hlw * hlw
        n_white += white.sum()
        assert (st.cell_segs[iy[white], ix[white]] == k).any(axis=-1).all()
    ring = np.abs(np.hypot(p[:, 0], p[:, 1]) - rc) <= hlw
    assert n_white > 10000 and ring.sum() > 1000 and st.cell_circle[iy[ring], ix[ring]].all()
    assert (st.cell_segs[..., 0] < 0).mean() > 0.5  # and most cells list nothing
    # The summed-area table counts the cells that list a line in any rectangle of cells.
    busy = (st.cell_segs[..., 0] >= 0) | st.cell_circle
    rng = np.random.default_rng(0)
    for _ in range(200):
        (y0, y1), (x0, x1) = np.sort(rng.integers(0, ny, 2)), np.sort(rng.integers(0, nx, 2))
        total = st.cell_busy[y1 + 1, x1 + 1] - st.cell_busy[y0, x1 + 1] - st.cell_busy[y1 + 1, x0] + st.cell_busy[y0, x0]
        assert total == busy[y0:y1 + 1, x0:x1 + 1].sum()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_numba_equals_numpy_on_close_ups(seed):
    """Objects right beside and behind the lens (whose image boxes the kernel cuts down to the
    part in front of the camera), a ball at the feet, a goal or beacon at arm's length."""
    rng = np.random.default_rng(seed)
    spots = [(lm.x, lm.y) for lm in FIELD.landmarks] + [(2.7, 0.0), (-2.7, 0.3), (0.0, 0.0)]
    c = np.array(spots[rng.integers(len(spots))]) + rng.uniform(-0.3, 0.3, 2)
    n = 5
    ang = rng.uniform(-math.pi, math.pi, n)
    rad = np.r_[0.0, rng.uniform(0.2, 0.45, n - 1)]
    poses = np.column_stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang), rng.uniform(-math.pi, math.pi, n)])
    imager = Imager(n)
    scene = imager.scene(poses, np.arange(n) % 2, rng.uniform(-1.5, 1.5, n), np.ones(n, bool),
                         c + rng.uniform(-0.2, 0.2, 2), tilts=rng.uniform(-1.0, 0.4, n),
                         rolls=rng.uniform(-0.2, 0.2, n))
    fast = imager.render_images(scene, backend="numba").copy()
    np.testing.assert_array_equal(fast, imager.render_images(scene, backend="numpy"))
    assert len(np.unique(fast)) >= 4


def test_boxes_cleared_of_lines_hold_no_white_point():
    """``lines_clear_of`` (which lets the kernel skip plain-carpet squares near lines) clears only
    ground boxes in which no point is within half a line width of a segment or of the circle, and
    clears most boxes away from the lines."""
    from envs.soccer.imaging import static_scene
    from envs.soccer.imaging_kernels import lines_clear_of

    st = static_scene()
    hlw, rc = FIELD.line_width / 2, FIELD.centre_circle_radius
    rng = np.random.default_rng(0)
    n_clear = 0
    for _ in range(3000):
        x0, y0 = rng.uniform((-3.2, -2.2), (3.2, 2.2))
        w, h = rng.uniform(0.001, 0.4, 2)
        if not lines_clear_of(st.segs, st.params, x0, x0 + w, y0, y0 + h):
            continue
        n_clear += 1
        # The box's edges and inside, densely: nowhere white.
        gx, gy = np.meshgrid(np.linspace(x0, x0 + w, 41), np.linspace(y0, y0 + h, 41))
        p = np.column_stack([gx.ravel(), gy.ravel()])
        assert (np.abs(np.hypot(p[:, 0], p[:, 1]) - rc) > hlw).all()
        for sx0, sy0, sx1, sy1 in st.segs[:, :4]:
            ex, ey = sx1 - sx0, sy1 - sy0
            tt = np.clip(((p[:, 0] - sx0) * ex + (p[:, 1] - sy0) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            assert ((p[:, 0] - (sx0 + tt * ex)) ** 2 + (p[:, 1] - (sy0 + tt * ey)) ** 2 > hlw * hlw).all()
    assert n_clear > 1000
