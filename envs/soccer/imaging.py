"""Synthesized segmented images: what CMVision would output on each robot's camera.

Every pixel's ray is cast into a 3D scene built from the field map and the robots' true poses:

* the ground: green carpet with white lines (``FieldSpec.line_segments()`` and the centre circle),
  black beyond the carpet; nothing (the ``background`` colour, black) above the field;
* the orange ball (a sphere), the yellow and sky-blue goals (posts, crossbar, sides and back as
  boxes, ``goal_height`` high), the four beacons (cylinders: white base, then the landmark's
  ``bottom_colour`` and ``top_colour`` bands);
* robots as white boxes (``RobotSpec`` footprint and height) whose lowest part (legs and the dark
  underside) and the ground shadow around them classify BLACK, with a uniform band on each face:
  the red team's classifies RED, the blue team's dark blue classifies mostly BLACK (a fixed
  per-cell hash, ``blue_black_fraction`` of the cells) and the rest BLUE. That is the problem the
  CMDash'07 report describes, reproduced on purpose: blue robots and shadows look alike.

Two implementations compute the same image: a numba kernel (:mod:`envs.soccer.imaging_kernels`)
and a vectorized numpy reference (:func:`render_reference`); a test compares them pixel for pixel.
The detector only needs the pixels of its scan grid (:mod:`cmdash_team.vision.grid`), so the
fast path renders just those; the full 208 x 160 image is there for display and ``obs_mode="pixels"``.
Per-pixel misclassification noise is applied afterwards from a ``numpy.random.Generator``.

Typical use, once per frame (``rng`` is the cameras' Generator)::

    imager = Imager(n_robots=8, ImagingConfig(noise_rate=0.01))      # once, at env creation
    detectors = [VisionDetector() for _ in range(8)]                 # cmdash_team.vision.detector
    scene = imager.scene(poses, teams, head_pans, active, ball_xy, rolls=rolls, pitches=pitches)
    grids = imager.render_grids(scene, rng)        # (8, rows, cols) uint8: the fast path
    percepts = [detectors[i].detect_grid(grids[i], head_pans[i], roll=rolls[i], pitch=pitches[i])
                for i in range(8)]
    images = imager.render_images(scene, rng)      # (8, 160, 208) uint8 full images, for
                                                   # obs_mode="pixels" or display
    # detectors[i].detect(images[i], head_pans[i]) reads the same scan grid out of a full image.

``Imager.render_image(scene, i)`` returns a fresh noise-free full image of one camera for display,
and ``cmdash_team.vision.detector.colourize`` turns class maps into RGB. ``benchmark()``,
``evaluate_robot_detection()`` and ``evaluate_objects()`` measure speed and accuracy
(``python -m envs.soccer.imaging`` prints them).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cmdash_team.camera import CameraConfig, frame_angles
from cmdash_team.field import FIELD, N_COLOURS, Colour, FieldSpec
from cmdash_team.robot import ERS7, RobotSpec
from cmdash_team.checks import check_thresholds
from cmdash_team.vision.grid import ScanGridConfig, grid_pixels
from envs.soccer import imaging_kernels as K

assert (K.C_GREEN, K.C_WHITE, K.C_ORANGE, K.C_RED, K.C_BLUE, K.C_BLACK) == (
    Colour.GREEN, Colour.WHITE, Colour.ORANGE, Colour.RED, Colour.BLUE, Colour.BLACK)


@dataclass(frozen=True)
class LightingConfig:
    """The YUV camera model used when ``ImagingConfig.classify == "yuv"``.

    Each surface's nominal colour (``cmdash_team.vision.colour_table.NOMINAL_RGB``) is scaled by
    the light, darkened towards the image corners (the ERS-7's strong vignetting) and on
    vertical surfaces (the light is overhead), converted to YUV and blurred by sensor noise; the
    robot's colour table then classifies it. Misclassification thus comes from the lighting.

    Attributes:
        brightness: Overall gain of the light.
        brightness_jitter: Per-frame standard deviation of the gain (flicker, auto-exposure).
        vignetting: Gain lost at the image corners (gain = 1 - vignetting * r^2 / r_corner^2).
        vertical_shading: Gain of vertical surfaces (robots, goals, beacons) under overhead light.
        sensor_noise: Standard deviation of the per-channel YUV noise (0..255 units).
    """

    brightness: float = 1.0
    brightness_jitter: float = 0.04
    vignetting: float = 0.45
    vertical_shading: float = 0.85
    sensor_noise: float = 4.0


@dataclass(frozen=True)
class ImagingConfig:
    """Appearance of the synthesized scene (SI units).

    Attributes:
        camera: Camera intrinsics and mounting.
        grid: The detector's scan grid (for the fast path).
        leg_height: Height below which a robot (legs, dark underside) classifies BLACK (m).
        uniform_bottom: Lower edge of the uniform band on a robot's faces (m).
        uniform_top: Upper edge of the uniform band (m).
        uniform_fraction: The band covers this central fraction of each face's width.
        shadow_margin: The black shadow on the ground extends this far around the footprint (m).
        blue_black_fraction: Fraction of the dark-blue uniform that classifies BLACK, not BLUE.
        blue_cell: Size of the surface cells over which the blue/black choice is constant (m).
        goal_wall_thickness: Thickness of the goals' sides and back (m).
        background: Colour of rays that hit nothing (above the field).
        off_carpet: Colour of the ground beyond the carpet.
        noise_rate: Probability that a pixel's class is replaced by a random class.
        backend: ``"numba"`` (the compiled kernel) or ``"numpy"`` (the reference).
        classify: ``"direct"``: surfaces give their class directly (the blue uniform by the
            ``blue_black_fraction`` hash); ``"yuv"``: surfaces give YUV pixels under ``lighting``
            and the robot's colour table classifies them.
        lighting: The lighting and sensor model of the ``"yuv"`` mode.
    """

    camera: CameraConfig = field(default_factory=CameraConfig)
    grid: ScanGridConfig = field(default_factory=ScanGridConfig)
    leg_height: float = 0.08
    uniform_bottom: float = 0.10
    uniform_top: float = 0.20
    uniform_fraction: float = 0.8
    shadow_margin: float = 0.03
    blue_black_fraction: float = 0.8
    blue_cell: float = 0.02
    goal_wall_thickness: float = 0.03
    background: int = int(Colour.BLACK)
    off_carpet: int = int(Colour.BLACK)
    noise_rate: float = 0.0
    backend: str = "numba"
    classify: str = "direct"
    lighting: LightingConfig = field(default_factory=LightingConfig)

    def __post_init__(self) -> None:
        check_thresholds(self, fractions=("uniform_fraction", "blue_black_fraction", "noise_rate"),
                         positive=("blue_cell",))


@dataclass
class Scene:
    """One frame's scene and cameras as plain arrays (see :func:`build_scene`).

    Attributes:
        origins: ``(n, 3)`` lens positions (field frame, m). rotations: ``(n, 3, 3)`` camera axes.
        params: Packed float parameters (``imaging_kernels.P_*``).
        robots: ``(m, 6)`` active robots ``x, y, cos, sin, half_length, half_width``.
        teams: ``(m,)`` team of each active robot. cam_self: ``(n,)`` own robot index or -1.
        ball: ``(4,)`` ``x, y, z, r`` (``r = 0``: no ball).
        boxes, box_col: Goal parts (posts, crossbar, sides, back) and their colours.
        cyls, cyl_cols: Beacons and their band colours.
        segs: Line segments.
        cell_segs, cell_circle: Which segments, and whether the centre circle, may be near each
            cell of a grid over the carpet (see :func:`_carpet_cells`).
        cell_busy: Counts of the cells that list a line, summed over cell ranges
            (:func:`_busy_cell_sums`).
        corners: ``(o, 8, 3)`` corners of the objects' convex hulls (field frame): the boxes
            around the ball, goal parts and beacons, and for each robot the hull of its body and
            shadow (``imaging_kernels.robot_corners_into``).
        bboxes: ``(n, o, 4)`` per-camera image boxes of the objects, numbered ball (0), goal
            boxes, beacons, robots.
        vis_idx: ``(n, o)`` per camera, ascending numbers of the objects whose box meets the
            image, padded with -1. n_vis: ``(n,)`` how many.
        config: The imaging config used.
    """

    origins: np.ndarray
    rotations: np.ndarray
    params: np.ndarray
    robots: np.ndarray
    teams: np.ndarray
    cam_self: np.ndarray
    ball: np.ndarray
    boxes: np.ndarray
    box_col: np.ndarray
    cyls: np.ndarray
    cyl_cols: np.ndarray
    segs: np.ndarray
    cell_segs: np.ndarray
    cell_circle: np.ndarray
    cell_busy: np.ndarray
    corners: np.ndarray
    bboxes: np.ndarray
    vis_idx: np.ndarray
    n_vis: np.ndarray
    config: ImagingConfig

    @property
    def n_cameras(self) -> int:
        """Number of cameras (robots, active or not) in the frame."""
        return len(self.origins)

    def kernel_args(self) -> tuple:
        """The scene arrays in the kernels' argument order (after the pixel arrays)."""
        return (self.origins, self.rotations, self.params, self.robots, self.teams, self.cam_self,
                self.ball, self.boxes, self.box_col, self.cyls, self.cyl_cols, self.segs, self.cell_segs,
                self.cell_circle, self.cell_busy, self.corners, self.bboxes, self.vis_idx, self.n_vis)


def _static_geometry(fs: FieldSpec, cfg: ImagingConfig) -> tuple[np.ndarray, ...]:
    """Goal boxes and beacon cylinders of the field (they never move)."""
    boxes, cols, grps = [], [], []
    th, pr, gh = cfg.goal_wall_thickness, fs.post_radius, fs.goal_height
    gw = fs.goal_width / 2
    for g, (sgn, colour) in enumerate(((-1.0, Colour.YELLOW), (1.0, Colour.SKYBLUE))):
        x_line = sgn * fs.half_length
        x_back = sgn * (fs.half_length + fs.goal_depth)
        parts = [
            (x_line - pr, x_line + pr, gw - pr, gw + pr, 0.0, gh),  # +y post
            (x_line - pr, x_line + pr, -gw - pr, -gw + pr, 0.0, gh),  # -y post
            (x_line - pr, x_line + pr, -gw, gw, gh - 2 * pr, gh),  # crossbar
            (min(x_back, x_back + sgn * th), max(x_back, x_back + sgn * th), -gw - pr, gw + pr, 0.0, gh),
            (min(x_line, x_back), max(x_line, x_back), gw, gw + th, 0.0, gh),  # +y side
            (min(x_line, x_back), max(x_line, x_back), -gw - th, -gw, 0.0, gh),  # -y side
        ]
        boxes += parts
        cols += [int(colour)] * len(parts)
        grps += [g] * len(parts)
    beacons = [lm for lm in fs.landmarks if lm.kind.name == "BEACON"]
    cyls = np.array([(lm.x, lm.y, lm.radius) for lm in beacons], dtype=np.float64).reshape(-1, 3)
    cyl_cols = np.array([(int(Colour.WHITE), int(lm.bottom_colour), int(lm.top_colour)) for lm in beacons],
                        dtype=np.int64).reshape(-1, 3)
    return (np.array(boxes, dtype=np.float64), np.array(cols, dtype=np.int64), np.array(grps, dtype=np.int64),
            2, cyls, cyl_cols)


def _project_bboxes(cam: CameraConfig, origins: np.ndarray, rotations: np.ndarray,
                    corners: np.ndarray) -> np.ndarray:
    """Conservative image boxes of objects given their 3D bounding-box corners.

    A convex object in front of the lens projects inside the convex hull of its corners'
    projections, so a pixel outside that box cannot see it. Objects straddling the lens plane get
    the whole image; objects entirely behind it get an empty box.

    Args:
        cam: Camera intrinsics. origins: ``(n, 3)``. rotations: ``(n, 3, 3)``.
        corners: ``(o, 8, 3)`` corners of each object's bounding box (field frame).

    Returns:
        ``(n, o, 4)`` boxes ``umin, umax, vmin, vmax`` (pixels).
    """
    n, o = len(origins), len(corners)
    out = np.empty((n, o, 4))
    if o == 0:
        return out
    rel = corners[None, :, :, :] - origins[:, None, None, :]  # (n, o, 8, 3)
    # Components along forward, left, up: rel @ R for each camera.
    camc = (rel.reshape(n, -1, 3) @ rotations).reshape(n, o, 8, 3)
    f = camc[..., 0]
    front = f > 1e-6
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.cx - cam.fx * camc[..., 1] / f
        v = cam.cy - cam.fy * camc[..., 2] / f
    all_front = front.all(axis=-1)
    any_front = front.any(axis=-1)
    pad = 2.0  # pixels of slack for rounding
    big = 1e9
    out[..., 0] = np.where(all_front, np.nanmin(np.where(front, u, np.inf), axis=-1) - pad, -big)
    out[..., 1] = np.where(all_front, np.nanmax(np.where(front, u, -np.inf), axis=-1) + pad, big)
    out[..., 2] = np.where(all_front, np.nanmin(np.where(front, v, np.inf), axis=-1) - pad, -big)
    out[..., 3] = np.where(all_front, np.nanmax(np.where(front, v, -np.inf), axis=-1) + pad, big)
    # Entirely behind the lens: an empty box (umin > umax).
    out[~any_front] = (big, -big, big, -big)
    return out


@dataclass(frozen=True)
class StaticScene:
    """The parts of the scene that never move, computed once per field and config.

    Attributes:
        boxes: Goal boxes. box_col: Their colours. cyls: Beacons. cyl_cols: Beacon colours.
        segs: ``(s, 8)`` line segments with their bounding boxes grown by half a line width.
        cell_segs, cell_circle: The carpet-cell lookup of the lines (see :func:`_carpet_cells`).
        cell_busy: Their summed-area table (:func:`_busy_cell_sums`).
        corners: ``(1 + k + b, 8, 3)`` bounding-box corners of ball slot (zeros), goals, beacons.
        params: The packed parameters (camera, field, robot appearance).
        frame_constants: The constants of every frame's ``imaging_kernels.scene_kernel`` call, in
            its order: the lens's forward offset and height, the ball radius, a robot's half
            length and half width, the shadow margin, the body height (m), and the image width
            and height (pixels).
    """

    boxes: np.ndarray
    box_col: np.ndarray
    cyls: np.ndarray
    cyl_cols: np.ndarray
    segs: np.ndarray
    cell_segs: np.ndarray
    cell_circle: np.ndarray
    cell_busy: np.ndarray
    corners: np.ndarray
    params: np.ndarray
    frame_constants: tuple[float, ...]


#: Side (m) of the carpet cells that list the field lines near them.
_CARPET_CELL = 0.1


def _carpet_cells(segs: np.ndarray, half_line: float, circle_r: float, half_length: float,
                  half_width: float, cell: float = _CARPET_CELL, slack: float = 1e-3):
    """For a grid of cells over the carpet, the lines that can colour a point of each cell.

    The cells split ``[-half_length, half_length] x [-half_width, half_width]`` evenly. A segment
    is listed in a cell when its grown bounding box (``segs[:, 4:8]``) meets the cell grown by
    ``slack``; the circle flag is set when the ring ``circle_r +- half_line`` meets it. The slack
    (far above rounding in the kernel's cell index) makes the lists supersets of what the
    kernel's exact tests can accept, so consulting only them changes no pixel.

    Returns:
        ``cell_segs``: ``(ny, nx, c)`` int64 ascending segment numbers, -1 padded (``c >= 1``);
        ``cell_circle``: ``(ny, nx)`` bool.
    """
    nx = max(1, int(np.ceil(2 * half_length / cell)))
    ny = max(1, int(np.ceil(2 * half_width / cell)))
    ex = -half_length + 2 * half_length * np.arange(nx + 1) / nx
    ey = -half_width + 2 * half_width * np.arange(ny + 1) / ny
    x0, x1 = ex[:-1] - slack, ex[1:] + slack
    y0, y1 = ey[:-1] - slack, ey[1:] + slack
    near = ((segs[None, None, :, 4] <= x1[None, :, None]) & (segs[None, None, :, 5] >= x0[None, :, None])
            & (segs[None, None, :, 6] <= y1[:, None, None]) & (segs[None, None, :, 7] >= y0[:, None, None]))
    width = max(1, int(near.sum(-1).max())) if len(segs) else 1
    cell_segs = np.full((ny, nx, width), -1, dtype=np.int64)
    for iy, ix in zip(*np.nonzero(near.any(-1)), strict=True):
        ks = np.flatnonzero(near[iy, ix])
        cell_segs[iy, ix, :len(ks)] = ks
    # Nearest and farthest distances from the circle's centre (the origin) to each cell.
    nx_d = np.maximum(np.maximum(x0, -x1), 0.0)[None, :]
    ny_d = np.maximum(np.maximum(y0, -y1), 0.0)[:, None]
    fx_d = np.maximum(np.abs(x0), np.abs(x1))[None, :]
    fy_d = np.maximum(np.abs(y0), np.abs(y1))[:, None]
    cell_circle = ((np.hypot(nx_d, ny_d) <= circle_r + half_line + slack)
                   & (np.hypot(fx_d, fy_d) >= circle_r - half_line - slack))
    return cell_segs, cell_circle


def _busy_cell_sums(cell_segs: np.ndarray, cell_circle: np.ndarray) -> np.ndarray:
    """Summed-area table of the carpet cells that list a segment or the circle: entry
    ``[iy, ix]`` counts such cells ``[:iy, :ix]``, so that any rectangle of cells is checked for
    lines with four lookups. ``(ny + 1, nx + 1)`` int64."""
    busy = (cell_segs[..., 0] >= 0) | cell_circle
    sums = np.zeros((busy.shape[0] + 1, busy.shape[1] + 1), dtype=np.int64)
    sums[1:, 1:] = busy.cumsum(axis=0).cumsum(axis=1)
    return sums


def static_scene(config: ImagingConfig | None = None, field_spec: FieldSpec = FIELD,
                 robot: RobotSpec = ERS7) -> StaticScene:
    """Build the static part of the scene (goals, beacons, lines, parameters)."""
    cfg = config or ImagingConfig()
    cam = cfg.camera
    boxes, box_col, _, _, cyls, cyl_cols = _static_geometry(field_spec, cfg)
    lines = field_spec.line_segments()
    hlw = field_spec.line_width / 2
    segs = np.column_stack([lines, np.minimum(lines[:, 0], lines[:, 2]) - hlw, np.maximum(lines[:, 0], lines[:, 2]) + hlw,
                            np.minimum(lines[:, 1], lines[:, 3]) - hlw, np.maximum(lines[:, 1], lines[:, 3]) + hlw])
    cell_segs, cell_circle = _carpet_cells(segs, hlw, field_spec.centre_circle_radius,
                                           field_spec.carpet_half_length, field_spec.carpet_half_width)
    top = field_spec.beacon_white_height + 2 * field_spec.beacon_band_height
    # Bounding-box corners: the ball's slot (filled per frame), the goal boxes, the beacons.
    corners = np.zeros((1 + len(boxes) + len(cyls), 8, 3))
    for k, b in enumerate(boxes):
        K.box_corners_into(corners, 1 + k, *b)
    for k, (x, y, r) in enumerate(cyls):
        K.box_corners_into(corners, 1 + len(boxes) + k, x - r, x + r, y - r, y + r, 0.0, top)
    params = np.zeros(K.N_PARAMS)
    params[K.P_FX], params[K.P_FY], params[K.P_CX], params[K.P_CY] = cam.fx, cam.fy, cam.cx, cam.cy
    params[K.P_CARPET_HL] = field_spec.carpet_half_length
    params[K.P_CARPET_HW] = field_spec.carpet_half_width
    params[K.P_HALF_LINE] = hlw
    params[K.P_CIRCLE_R] = field_spec.centre_circle_radius
    params[K.P_ROBOT_H] = robot.body_height
    params[K.P_LEG_H] = cfg.leg_height
    params[K.P_UNI_Z0], params[K.P_UNI_Z1] = cfg.uniform_bottom, cfg.uniform_top
    params[K.P_UNI_FRAC] = cfg.uniform_fraction
    params[K.P_SHADOW] = cfg.shadow_margin
    # In YUV mode the uniform is dark blue material and the colour table decides what it becomes.
    params[K.P_BLUE_BLACK] = 0.0 if cfg.classify == "yuv" else cfg.blue_black_fraction
    params[K.P_BLUE_CELL] = cfg.blue_cell
    params[K.P_BEACON_Z0] = field_spec.beacon_white_height
    params[K.P_BEACON_Z1] = field_spec.beacon_white_height + field_spec.beacon_band_height
    params[K.P_BEACON_Z2] = top
    params[K.P_BACKGROUND], params[K.P_OFF_CARPET] = cfg.background, cfg.off_carpet
    frame_constants = (float(cam.forward), float(cam.height), float(field_spec.ball_radius), robot.body_length / 2,
                       robot.body_width / 2, float(cfg.shadow_margin), float(robot.body_height), float(cam.image_width),
                       float(cam.image_height))
    return StaticScene(boxes, box_col, cyls, cyl_cols, np.ascontiguousarray(segs), cell_segs, cell_circle,
                       _busy_cell_sums(cell_segs, cell_circle), corners, params, frame_constants)


def build_scene(poses: np.ndarray, teams: np.ndarray, head_pans: np.ndarray, active: np.ndarray,
                ball: np.ndarray | None, *, config: ImagingConfig | None = None, field_spec: FieldSpec = FIELD,
                robot: RobotSpec = ERS7, tilts: np.ndarray | float | None = None,
                rolls: np.ndarray | float = 0.0, pitches: np.ndarray | float = 0.0,
                static: StaticScene | None = None) -> Scene:
    """Gather one frame's scene into the kernels' arrays.

    Args:
        poses: ``(n, 3)`` true field-frame poses of all robots.
        teams: ``(n,)`` 0 for red, 1 for blue.
        head_pans: ``(n,)`` head pans (rad).
        active: ``(n,)`` bool; penalized robots are off the field: not drawn, and their cameras
            see nothing of them (their own images are still rendered).
        ball: ``(2,)`` ball position on the ground (m), or ``None`` when there is no ball.
        config: Imaging parameters. field_spec: Field map. robot: Robot body spec.
        tilts: ``(n,)`` head tilts (rad), default the camera config's tilt.
        rolls: ``(n,)`` camera roll wobble (rad). pitches: ``(n,)`` pitch wobble (rad).
        static: The precomputed static scene for ``config``/``field_spec``/``robot`` (built
            here when omitted).

    Returns:
        The :class:`Scene`.
    """
    cfg = config or ImagingConfig()
    cam = cfg.camera
    poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
    n = len(poses)
    teams = np.ascontiguousarray(teams, dtype=np.int64).reshape(n)
    active = np.ascontiguousarray(active, dtype=np.bool_).reshape(n)
    angles = frame_angles(cam, n, head_pans, tilts, rolls, pitches)
    m = int(np.count_nonzero(active))
    has_ball = ball is not None
    bx, by = np.asarray(ball, dtype=np.float64).reshape(2).tolist() if has_ball else (0.0, 0.0)
    st = static or static_scene(cfg, field_spec, robot)
    o = len(st.corners) + m
    origins = np.empty((n, 3))
    rots = np.empty((n, 3, 3))
    robots = np.empty((m, 6))
    teams_on = np.empty(m, dtype=np.int64)
    cam_self = np.empty(n, dtype=np.int64)
    ball_arr = np.empty(4)
    corners = np.empty((o, 8, 3))
    bboxes = np.empty((n, o, 4))
    vis_idx = np.empty((n, o), dtype=np.int64)
    n_vis = np.empty(n, dtype=np.int64)
    K.scene_kernel(poses, *angles, teams, active, has_ball, bx, by, *st.frame_constants, st.corners, st.params, origins,
                   rots, robots, teams_on, cam_self, ball_arr, corners, bboxes, vis_idx, n_vis)
    return Scene(origins, rots, st.params, robots, teams_on, cam_self, ball_arr,
                 st.boxes, st.box_col, st.cyls, st.cyl_cols, st.segs, st.cell_segs, st.cell_circle, st.cell_busy, corners,
                 bboxes, vis_idx, n_vis, cfg)


# -- the numpy reference -------------------------------------------------------------------------------
def _slab(o, d, lo, hi):
    """Entry/exit parameters of rays through the slab ``lo <= x <= hi`` (the kernel's arithmetic)."""
    zero = d == 0.0
    safe = np.where(zero, 1.0, d)
    t1 = (lo - o) / safe
    t2 = (hi - o) / safe
    lo_t = np.where(t1 > t2, t2, t1)
    hi_t = np.where(t1 > t2, t1, t2)
    inside = (o >= lo) & (o <= hi)
    lo_t = np.where(zero, -np.inf, lo_t)
    hi_t = np.where(zero, np.inf, hi_t)
    miss = zero & ~inside
    return lo_t, hi_t, miss


def _blue_is_black(lx, ly, z, cell, frac):
    ix = np.floor(lx / cell).astype(np.int64)
    iy = np.floor(ly / cell).astype(np.int64)
    iz = np.floor(z / cell).astype(np.int64)
    h = ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & 0xFFFFFF
    h = ((h * 2654435761) >> 12) & 0x3FF
    return h < np.int64(frac * 1024.0)


def render_reference(us: np.ndarray, vs: np.ndarray, scene: Scene) -> np.ndarray:
    """Pure-numpy rendering of pixels ``(us, vs)`` (``(n, P)``, -1 = outside) of every camera.

    The same arithmetic as the numba kernel, vectorized over all rays: the slow, readable
    definition of the image that the kernel is tested against.
    """
    (origins, rots, prm, robots, teams, cam_self, ball, boxes, box_col, cyls, cyl_cols, segs, _, _,
     _, _, bboxes, _, _) = scene.kernel_args()
    o_box, o_cyl, o_rob = 1, 1 + len(boxes), 1 + len(boxes) + len(cyls)
    n, npx = us.shape
    m = len(robots)
    u = us.astype(np.float64)
    v = vs.astype(np.float64)
    a = (prm[K.P_CX] - u) / prm[K.P_FX]
    b = (prm[K.P_CY] - v) / prm[K.P_FY]
    R = rots[:, None]
    dx = R[..., 0, 0] + R[..., 0, 1] * a + R[..., 0, 2] * b
    dy = R[..., 1, 0] + R[..., 1, 1] * a + R[..., 1, 2] * b
    dz = R[..., 2, 0] + R[..., 2, 1] * a + R[..., 2, 2] * b
    ox, oy, oz = (np.broadcast_to(origins[:, k, None], (n, npx)) for k in range(3))
    best = np.full((n, npx), np.inf)
    colour = np.full((n, npx), int(prm[K.P_BACKGROUND]), dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        ground = dz < 0.0
        best = np.where(ground, -oz / dz, best)

        def inbox(k):
            bb = bboxes[:, k, None, :]
            return (bb[..., 0] <= u) & (u <= bb[..., 1]) & (bb[..., 2] <= v) & (v <= bb[..., 3])

        if ball[3] > 0.0:
            qx, qy, qz = ox - ball[0], oy - ball[1], oz - ball[2]
            aq = dx * dx + dy * dy + dz * dz
            bq = qx * dx + qy * dy + qz * dz
            cq = qx * qx + qy * qy + qz * qz - ball[3] * ball[3]
            disc = bq * bq - aq * cq
            t = (-bq - np.sqrt(np.maximum(disc, 0.0))) / aq
            hit = inbox(0) & (disc >= 0.0) & (t > 0.0) & (t < best)
            best = np.where(hit, t, best)
            colour = np.where(hit, K.C_ORANGE, colour)
            ground &= ~hit
        for k in range(len(boxes)):
            tn = np.full((n, npx), -np.inf)
            tf = np.full((n, npx), np.inf)
            miss = np.zeros((n, npx), dtype=bool)
            for ax, (o, d) in enumerate(((ox, dx), (oy, dy), (oz, dz))):
                t1, t2, mz = _slab(o, d, boxes[k, 2 * ax], boxes[k, 2 * ax + 1])
                tn = np.where(t1 > tn, t1, tn)
                tf = np.where(t2 < tf, t2, tf)
                miss |= mz
            hit = inbox(o_box + k) & ~miss & (tn <= tf) & (tn > 0.0) & (tn < best)
            best = np.where(hit, tn, best)
            colour = np.where(hit, box_col[k], colour)
            ground &= ~hit
        for k in range(len(cyls)):
            qx, qy = ox - cyls[k, 0], oy - cyls[k, 1]
            aq = dx * dx + dy * dy
            bq = qx * dx + qy * dy
            cq = qx * qx + qy * qy - cyls[k, 2] * cyls[k, 2]
            disc = bq * bq - aq * cq
            t = (-bq - np.sqrt(np.maximum(disc, 0.0))) / aq
            z = oz + t * dz
            hit = (inbox(o_cyl + k) & (aq > 0.0) & (disc >= 0.0) & (t > 0.0) & (t < best)
                   & (z >= 0.0) & (z <= prm[K.P_BEACON_Z2]))
            c = np.where(z < prm[K.P_BEACON_Z0], cyl_cols[k, 0],
                         np.where(z < prm[K.P_BEACON_Z1], cyl_cols[k, 1], cyl_cols[k, 2]))
            best = np.where(hit, t, best)
            colour = np.where(hit, c, colour)
            ground &= ~hit
        for j in range(m):
            c, s, hl, hw = robots[j, 2], robots[j, 3], robots[j, 4], robots[j, 5]
            rx, ry = ox - robots[j, 0], oy - robots[j, 1]
            lox, loy = c * rx + s * ry, -s * rx + c * ry
            ldx, ldy = c * dx + s * dy, -s * dx + c * dy
            tn = np.full((n, npx), -np.inf)
            tf = np.full((n, npx), np.inf)
            face = np.full((n, npx), -1)
            miss = np.zeros((n, npx), dtype=bool)
            for ax, (o, d, lo, hi) in enumerate(((lox, ldx, -hl, hl), (loy, ldy, -hw, hw),
                                                 (oz, dz, 0.0, prm[K.P_ROBOT_H]))):
                t1, t2, mz = _slab(o, d, lo, hi)
                upd = t1 > tn
                tn = np.where(upd, t1, tn)
                face = np.where(upd, ax, face)
                tf = np.where(t2 < tf, t2, tf)
                miss |= mz
            hit = ((cam_self != j)[:, None] & inbox(o_rob + j) & ~miss & (tn <= tf) & (tn > 0.0) & (tn < best))
            lx, ly, z = lox + tn * ldx, loy + tn * ldy, oz + tn * dz
            band = ((prm[K.P_UNI_Z0] <= z) & (z <= prm[K.P_UNI_Z1])
                    & (((face == 0) & (np.abs(ly) <= prm[K.P_UNI_FRAC] * hw))
                       | ((face == 1) & (np.abs(lx) <= prm[K.P_UNI_FRAC] * hl))))
            if teams[j] == 0:
                uni = np.full((n, npx), K.C_RED)
            else:
                finite = np.isfinite(lx) & np.isfinite(ly) & np.isfinite(z)
                blk = _blue_is_black(np.where(finite, lx, 0.0), np.where(finite, ly, 0.0),
                                     np.where(finite, z, 0.0), prm[K.P_BLUE_CELL], prm[K.P_BLUE_BLACK])
                uni = np.where(blk, K.C_BLACK, K.C_BLUE)
            c_r = np.where(z < prm[K.P_LEG_H], K.C_BLACK, np.where(band, uni, K.C_WHITE))
            best = np.where(hit, tn, best)
            colour = np.where(hit, c_r, colour)
            ground &= ~hit
        # Ground colours.
        gx, gy = ox + best * dx, oy + best * dy
        off = (np.abs(gx) > prm[K.P_CARPET_HL]) | (np.abs(gy) > prm[K.P_CARPET_HW])
        gcol = np.full((n, npx), K.C_GREEN, dtype=np.int64)
        shadow = np.zeros((n, npx), dtype=bool)
        for j in range(m):
            c, s = robots[j, 2], robots[j, 3]
            rx, ry = gx - robots[j, 0], gy - robots[j, 1]
            shadow |= ((cam_self != j)[:, None] & inbox(o_rob + j)
                       & (np.abs(c * rx + s * ry) <= robots[j, 4] + prm[K.P_SHADOW])
                       & (np.abs(-s * rx + c * ry) <= robots[j, 5] + prm[K.P_SHADOW]))
        hlw = prm[K.P_HALF_LINE]
        white = np.zeros((n, npx), dtype=bool)
        for x0, y0, x1, y1 in segs[:, :4]:
            ex, ey = x1 - x0, y1 - y0
            tt = ((gx - x0) * ex + (gy - y0) * ey) / (ex * ex + ey * ey)
            tt = np.minimum(np.maximum(tt, 0.0), 1.0)
            qx, qy = gx - (x0 + tt * ex), gy - (y0 + tt * ey)
            white |= qx * qx + qy * qy <= hlw * hlw
        white |= np.abs(np.sqrt(gx * gx + gy * gy) - prm[K.P_CIRCLE_R]) <= hlw
        gcol = np.where(shadow, K.C_BLACK, np.where(white, K.C_WHITE, K.C_GREEN))
        gcol = np.where(off, int(prm[K.P_OFF_CARPET]), gcol)
        colour = np.where(ground, gcol, colour)
    colour = np.where(us < 0, 0, colour)
    return colour.astype(np.uint8)


# -- rendering front ends ------------------------------------------------------------------------------
def _render(us: np.ndarray, vs: np.ndarray, scene: Scene, out: np.ndarray | None, backend: str) -> np.ndarray:
    n = scene.n_cameras
    us2 = np.ascontiguousarray(us.reshape(n, -1), dtype=np.int32)
    vs2 = np.ascontiguousarray(vs.reshape(n, -1), dtype=np.int32)
    if backend == "numpy":
        res = render_reference(us2, vs2, scene).reshape(us.shape)
        if out is not None:
            out[...] = res
            return out
        return res
    if backend != "numba":
        raise ValueError(f"unknown imaging backend {backend!r}; expected 'numba' or 'numpy'")
    if out is None:
        out = np.empty(us.shape, dtype=np.uint8)
    K.render_kernel(us2, vs2, *scene.kernel_args(), out.reshape(n, -1))
    return out


#: Classes that are vertical surfaces under the overhead light (robots, goals, beacons).
_VERTICAL = np.zeros(N_COLOURS, dtype=bool)
_VERTICAL[[Colour.WHITE, Colour.YELLOW, Colour.SKYBLUE, Colour.PINK, Colour.RED, Colour.BLUE]] = True


def yuv_pixels(classes: np.ndarray, us: np.ndarray, vs: np.ndarray, camera: CameraConfig,
               lighting: LightingConfig, rng: np.random.Generator | None) -> np.ndarray:
    """YUV values of rendered surface classes under the lighting model.

    Args:
        classes: ``(n, ...)`` surface classes (the renderer's output). us, vs: Their pixel
            coordinates (same shape; -1 = outside the image).
        camera: Intrinsics (for the vignetting radius). lighting: The light and sensor.
        rng: Draws the frame's brightness jitter and the sensor noise (none when ``None``).

    Returns:
        ``(*classes.shape, 3)`` uint8 YUV.
    """
    from cmdash_team.vision.colour_table import NOMINAL_RGB, rgb_to_yuv

    base = np.zeros((N_COLOURS, 3))
    for c, rgb in NOMINAL_RGB.items():
        base[int(c)] = rgb
    base[0] = NOMINAL_RGB[Colour.BLACK]
    n = classes.shape[0]
    gain = np.full(n, lighting.brightness)
    if rng is not None and lighting.brightness_jitter > 0:
        gain = gain * (1.0 + lighting.brightness_jitter * rng.standard_normal(n))
    du = (us - camera.cx) / (camera.image_width / 2.0)
    dv = (vs - camera.cy) / (camera.image_height / 2.0)
    vign = 1.0 - lighting.vignetting * (du * du + dv * dv) / 2.0
    g = gain.reshape((n,) + (1,) * (classes.ndim - 1)) * vign
    g = g * np.where(_VERTICAL[classes], lighting.vertical_shading, 1.0)
    yuv = rgb_to_yuv(base[classes] * g[..., None])
    if rng is not None and lighting.sensor_noise > 0:
        yuv += lighting.sensor_noise * rng.standard_normal(yuv.shape)
    return np.clip(np.rint(yuv), 0, 255).astype(np.uint8)


def apply_noise(images: np.ndarray, rng: np.random.Generator, rate: float) -> np.ndarray:
    """Replace each pixel's class, with probability ``rate``, by a random class (in place).

    Pixels outside the image (class UNKNOWN on a scan grid) stay untouched only if the noise
    happens to draw UNKNOWN; the detector treats UNKNOWN and invalid samples alike.
    """
    if rate <= 0.0:
        return images
    flip = rng.random(images.shape) < rate
    k = int(flip.sum())
    if k:
        images[flip] = rng.integers(1, N_COLOURS, size=k, dtype=np.uint8)
    return images


class Imager:
    """Renders every robot's segmented image for a frame, with preallocated buffers.

    Args:
        n_robots: Number of cameras (all robots, active or not).
        config: Imaging parameters (``config.backend`` picks numba or numpy).
        field_spec: Field map. robot: Robot spec.
    """

    def __init__(self, n_robots: int, config: ImagingConfig | None = None, field_spec: FieldSpec = FIELD,
                 robot: RobotSpec = ERS7) -> None:
        self.config = config or ImagingConfig()
        self.field = field_spec
        self.robot = robot
        self.n = int(n_robots)
        cam = self.config.camera
        h, w = cam.image_height, cam.image_width
        vv, uu = np.mgrid[0:h, 0:w]
        self._full_us = np.ascontiguousarray(np.broadcast_to(uu.astype(np.int32), (self.n, h, w)))
        self._full_vs = np.ascontiguousarray(np.broadcast_to(vv.astype(np.int32), (self.n, h, w)))
        self._images = np.zeros((self.n, h, w), dtype=np.uint8)
        self._grids = np.zeros((self.n,) + self.config.grid.shape(cam), dtype=np.uint8)
        self._grid_us = np.empty(self._grids.shape, dtype=np.int32)
        self._grid_vs = np.empty(self._grids.shape, dtype=np.int32)
        self._grid_inside = np.empty(self._grids.shape, dtype=np.bool_)
        self._grid_along = np.empty((self.n, 2))
        self._grid_down = np.empty((self.n, 2))
        # render_grid_kernel's arguments before and after the scene's, fixed for the imager.
        self._grid_kernel_head = (cam.fx, cam.fy, cam.cx, cam.cy, float(self.config.grid.step), cam.image_width,
                                  cam.image_height, self._grid_along, self._grid_down, self._grid_us, self._grid_vs,
                                  self._grid_inside)
        self._grid_flat = self._grids.reshape(self.n, -1)
        self._static = static_scene(self.config, field_spec, robot)
        self._table = None
        if self.config.classify == "yuv":
            from cmdash_team.vision.colour_table import ColourTable

            self._table = ColourTable()
        elif self.config.classify != "direct":
            raise ValueError(f"unknown classify mode {self.config.classify!r}; expected 'direct' or 'yuv'")

    def _through_camera(self, out: np.ndarray, us: np.ndarray, vs: np.ndarray,
                        rng: np.random.Generator | None) -> None:
        """In YUV mode, replace surface classes by the colour table's reading of their YUV."""
        if self._table is None:
            return
        inside = us >= 0
        yuv = yuv_pixels(out, us, vs, self.config.camera, self.config.lighting, rng)
        out[...] = np.where(inside, self._table.classify(yuv), 0)

    def scene(self, poses: np.ndarray, teams: np.ndarray, head_pans: np.ndarray, active: np.ndarray,
              ball: np.ndarray | None, *, tilts: np.ndarray | float | None = None,
              rolls: np.ndarray | float = 0.0, pitches: np.ndarray | float = 0.0) -> Scene:
        """Build the frame's :class:`Scene` (see :func:`build_scene`)."""
        return build_scene(poses, teams, head_pans, active, ball, config=self.config, field_spec=self.field,
                           robot=self.robot, tilts=tilts, rolls=rolls, pitches=pitches, static=self._static)

    def grid_pixels(self, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
        """``(us, vs)``: ``(n, rows, cols)`` pixels of each camera's scan grid, the detector's
        ``cmdash_team.vision.grid.grid_pixels`` (reused buffers; :attr:`grid_inside_buffer`
        is updated with them)."""
        us, vs = grid_pixels(self.config.camera, self.config.grid, scene.rotations,
                             out=(self._grid_us, self._grid_vs))
        np.greater_equal(us, 0, out=self._grid_inside)
        return us, vs

    @property
    def grid_pixel_buffers(self) -> tuple[np.ndarray, np.ndarray]:
        """``(us, vs)`` the scan-grid pixels the last :meth:`render_grids` (or :meth:`grid_pixels`)
        sampled: the reused buffers themselves, valid until the next call."""
        return self._grid_us, self._grid_vs

    @property
    def grid_inside_buffer(self) -> np.ndarray:
        """``(n, rows, cols)`` bool: which of :attr:`grid_pixel_buffers`' samples lie in the image
        (``us >= 0``; the scan grids' valid masks), the reused buffer itself, valid until the next
        :meth:`render_grids` (or :meth:`grid_pixels`) call."""
        return self._grid_inside

    def render_images(self, scene: Scene, rng: np.random.Generator | None = None,
                      backend: str | None = None) -> np.ndarray:
        """Full ``(n, H, W)`` uint8 images of all cameras (a view into a reused buffer: copy it
        to keep it past the next call)."""
        _render(self._full_us, self._full_vs, scene, self._images, backend or self.config.backend)
        self._through_camera(self._images, self._full_us, self._full_vs, rng)
        if rng is not None:
            apply_noise(self._images, rng, self.config.noise_rate)
        return self._images

    def render_grids(self, scene: Scene, rng: np.random.Generator | None = None,
                     backend: str | None = None) -> np.ndarray:
        """``(n, rows, cols)`` uint8 scan-grid samples of all cameras (the fast path; 0 outside
        the image). The buffer is reused by the next call."""
        backend = backend or self.config.backend
        if backend == "numba":
            if scene.n_cameras != self.n:
                raise ValueError(f"scene has {scene.n_cameras} cameras, the imager {self.n}")
            us, vs = self._grid_us, self._grid_vs
            K.render_grid_kernel(*self._grid_kernel_head, *scene.kernel_args(), self._grid_flat)
        else:
            us, vs = self.grid_pixels(scene)
            _render(us, vs, scene, self._grids, backend)
        self._through_camera(self._grids, us, vs, rng)
        if rng is not None and self.config.noise_rate > 0.0:
            apply_noise(self._grids, rng, self.config.noise_rate)
            self._grids[us < 0] = 0  # the samples outside the image stay UNKNOWN
        return self._grids

    def render_image(self, scene: Scene, index: int, backend: str | None = None) -> np.ndarray:
        """A fresh full image of camera ``index`` for display (noise-free)."""
        h, w = self._images.shape[1:]
        vv, uu = np.mgrid[0:h, 0:w]
        sub = Scene(**{**scene.__dict__, "origins": scene.origins[index:index + 1],
                       "rotations": scene.rotations[index:index + 1],
                       "cam_self": scene.cam_self[index:index + 1],
                       "bboxes": scene.bboxes[index:index + 1],
                       "vis_idx": scene.vis_idx[index:index + 1], "n_vis": scene.n_vis[index:index + 1]})
        return _render(uu[None].astype(np.int32), vv[None].astype(np.int32), sub, None,
                       backend or self.config.backend)[0]


def render_images(poses: np.ndarray, teams: np.ndarray, head_pans: np.ndarray, active: np.ndarray,
                  ball: np.ndarray | None, rng: np.random.Generator | None = None,
                  config: ImagingConfig | None = None, **scene_kw) -> np.ndarray:
    """One-shot convenience: full images of all robots (allocates; use :class:`Imager` per frame)."""
    imager = Imager(len(np.asarray(poses).reshape(-1, 3)), config)
    return imager.render_images(imager.scene(poses, teams, head_pans, active, ball, **scene_kw), rng).copy()


def benchmark(repeats: int = 50, n_robots: int = 8, seed: int = 0,
              config: ImagingConfig | None = None) -> dict[str, float]:
    """Time the renderer for one frame of ``n_robots`` cameras in a random scene.

    Not a test: call it by hand (``python -m envs.soccer.imaging``). Times are the median over
    ``repeats`` frames, in milliseconds, after a warm-up call that compiles the kernel.

    Returns:
        ``{"scene_ms", "grid_numba_ms", "full_numba_ms", "grid_numpy_ms", "full_numpy_ms"}``.
    """
    rng = np.random.default_rng(seed)
    fs = FIELD
    poses = np.column_stack([rng.uniform(-fs.half_length, fs.half_length, n_robots),
                             rng.uniform(-fs.half_width, fs.half_width, n_robots),
                             rng.uniform(-math.pi, math.pi, n_robots)])
    teams = np.arange(n_robots) % 2
    pans = rng.uniform(-1.0, 1.0, n_robots)
    active = np.ones(n_robots, dtype=bool)
    ball = rng.uniform(-1.0, 1.0, 2)
    imager = Imager(n_robots, config)

    def timed(fn, reps):
        fn()
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return 1000.0 * float(np.median(ts))

    res = {"scene_ms": timed(lambda: imager.scene(poses, teams, pans, active, ball), repeats)}
    scene = imager.scene(poses, teams, pans, active, ball)
    res["grid_numba_ms"] = timed(lambda: imager.render_grids(scene, backend="numba"), repeats)
    res["full_numba_ms"] = timed(lambda: imager.render_images(scene, backend="numba"), max(3, repeats // 5))
    res["grid_numpy_ms"] = timed(lambda: imager.render_grids(scene, backend="numpy"), 3)
    res["full_numpy_ms"] = timed(lambda: imager.render_images(scene, backend="numpy"), 1)
    return res


def evaluate_robot_detection(n_scenes: int = 200, seed: int = 0, *, use_grid: bool = True,
                             bands: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, math.inf),
                             config: ImagingConfig | None = None, noise_rate: float | None = None,
                             max_bearing_error: float = 0.15, max_relative_error: float = 0.35,
                             wobble: float = 0.0) -> dict:
    """Precision, recall, distance error and team accuracy of the pixel robot detector.

    Random scenes of eight robots (four per team) and a ball; every camera's image is rendered
    and passed through :class:`cmdash_team.vision.detector.VisionDetector`. A true robot counts
    for recall when its centre lies inside the camera's horizontal field of view (occluded ones
    included: occlusion is part of what the detector misses). Detections are matched greedily to
    true robots by bearing (within ``max_bearing_error`` plus the body's angular half-size, since a
    box may cover any part of a body) and relative distance error (within
    ``max_relative_error``); unmatched detections are false positives.

    Args:
        n_scenes: Number of random frames (each gives eight cameras).
        seed: Seed of the scene generator and of the pixel noise.
        use_grid: Detect from the scan-grid fast path (``detect_grid``) instead of full images.
        bands: Edges of the distance bands (m).
        config: Imaging config. noise_rate: Overrides ``config.noise_rate``.
        max_bearing_error: Matching gate on bearing (rad).
        max_relative_error: Matching gate on distance, as a share of the true distance.
        wobble: Standard deviation of a random camera roll and pitch per robot (rad), as the walk
            causes; the detector is told the values, as the robot's body sensors would.

    Returns:
        ``{"bands": [...], "team_accuracy": {"red": a, "blue": b}, "false_positives": k,
        "frames": f, "records": [...]}`` with one dict per band: ``lo, hi, truths, detections,
        recall, precision, mean_abs_error, mean_rel_error``; and one record per robot in view:
        ``(distance, occluded, detected, signed relative distance error, bearing error, team,
        reported team)``.
    """
    from cmdash_team.vision.detector import VisionDetector  # a user of the renderer, not a dependency

    cfg = config or ImagingConfig()
    if noise_rate is not None:
        cfg = replace(cfg, noise_rate=noise_rate)
    # Separate streams, so that scenes do not depend on how much noise the cameras drew.
    rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    fs = FIELD
    n = 8
    imager = Imager(n, cfg)
    det = VisionDetector()
    cam = cfg.camera
    fs_robot = ERS7
    half_diag = 0.5 * math.hypot(fs_robot.body_length, fs_robot.body_width)
    nb = len(bands) - 1
    truths = np.zeros(nb, int)
    found = np.zeros(nb, int)
    dets = np.zeros(nb, int)
    good = np.zeros(nb, int)
    abs_err = [[] for _ in range(nb)]
    rel_err = [[] for _ in range(nb)]
    team_ok = {0: [0, 0], 1: [0, 0]}
    false_pos = 0
    records: list[tuple] = []
    for _ in range(n_scenes):
        poses = np.column_stack([rng.uniform(-fs.half_length, fs.half_length, n),
                                 rng.uniform(-fs.half_width, fs.half_width, n), rng.uniform(-math.pi, math.pi, n)])
        # Keep bodies apart (the physics would) and make near encounters common.
        for i in range(1, n):
            if rng.random() < 0.5:
                d, a = rng.uniform(0.35, 2.2), rng.uniform(-0.5, 0.5)
                poses[i, :2] = poses[0, :2] + d * np.array([math.cos(poses[0, 2] + a), math.sin(poses[0, 2] + a)])
        poses[:, 0] = np.clip(poses[:, 0], -fs.half_length, fs.half_length)
        poses[:, 1] = np.clip(poses[:, 1], -fs.half_width, fs.half_width)
        for _retry in range(50):  # move robots that overlap another until none do
            dmat = np.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
            np.fill_diagonal(dmat, np.inf)
            bad = np.flatnonzero(dmat.min(axis=1) < 0.32)
            if len(bad) == 0:
                break
            j = bad[-1]
            poses[j, :2] = rng.uniform([-fs.half_length, -fs.half_width], [fs.half_length, fs.half_width])
        else:
            continue
        teams = np.array([0, 0, 0, 0, 1, 1, 1, 1])
        pans = rng.uniform(-0.8, 0.8, n)
        ball = rng.uniform([-2.5, -1.6], [2.5, 1.6])
        rolls = wobble * rng.standard_normal(n) if wobble > 0 else np.zeros(n)
        pitches = wobble * rng.standard_normal(n) if wobble > 0 else np.zeros(n)
        scene = imager.scene(poses, teams, pans, np.ones(n, bool), ball, rolls=rolls, pitches=pitches)
        frames = imager.render_grids(scene, noise_rng) if use_grid else imager.render_images(scene, noise_rng)
        for i in range(n):
            if use_grid:
                p = det.detect_grid(frames[i], pans[i], roll=rolls[i], pitch=pitches[i])
            else:
                p = det.detect(frames[i], pans[i], roll=rolls[i], pitch=pitches[i])
            # Truth in the robot frame of camera i.
            rel = poses[:, :2] - poses[i, :2]
            c, s_ = math.cos(poses[i, 2]), math.sin(poses[i, 2])
            loc = np.column_stack([c * rel[:, 0] + s_ * rel[:, 1], -s_ * rel[:, 0] + c * rel[:, 1]])
            lens = loc - np.array([cam.forward, 0.0])
            ang = np.arctan2(lens[:, 1], lens[:, 0]) - pans[i]
            ang = (ang + math.pi) % (2 * math.pi) - math.pi
            td = np.hypot(loc[:, 0], loc[:, 1])
            tb = np.arctan2(loc[:, 1], loc[:, 0])
            others = np.arange(n) != i
            vis = (np.abs(ang) < cam.fov_horizontal / 2) & others
            # Robots whose centre is outside the view but whose body reaches into it may be
            # detected (rightly) without counting towards recall.
            reach = np.arctan2(np.hypot(fs_robot.body_length, fs_robot.body_width) / 2,
                               np.maximum(np.hypot(*lens.T), 1e-6))
            cand = [j for j in np.flatnonzero(vis)] + [
                j for j in np.flatnonzero(others & ~vis & (np.abs(ang) < cam.fov_horizontal / 2 + reach))]
            for j in np.flatnonzero(vis):
                truths[np.searchsorted(bands, td[j], side="right") - 1] += 1
            used: set[int] = set()
            matched: dict[int, np.ndarray] = {}
            for row in p.robots:
                band = min(np.searchsorted(bands, row[0], side="right") - 1, nb - 1)
                dets[band] += 1
                best, best_cost = None, math.inf
                for j in cand:
                    if j in used:
                        continue
                    db = abs((row[1] - tb[j] + math.pi) % (2 * math.pi) - math.pi)
                    # A box may cover any part of the body (e.g. when the image's side cuts it).
                    gate = max_bearing_error + math.atan2(half_diag, max(td[j], 1e-6))
                    if db <= gate and abs(row[0] - td[j]) <= max_relative_error * td[j] and db < best_cost:
                        best, best_cost = j, db
                if best is None:
                    false_pos += 1
                    continue
                used.add(best)
                matched[best] = row
                good[band] += 1
                if not vis[best]:
                    continue  # a correct detection of a robot at the image's side
                tband = np.searchsorted(bands, td[best], side="right") - 1
                found[tband] += 1
                abs_err[tband].append(abs(row[0] - td[best]))
                rel_err[tband].append(abs(row[0] - td[best]) / td[best])
                team_ok[int(teams[best])][0] += int(int(row[2]) == int(teams[best]))
                team_ok[int(teams[best])][1] += 1
            # One record per robot in view: is it hidden behind a nearer one (angular overlap)?
            half = np.arctan2(half_diag, np.maximum(td, 1e-6))
            for j in np.flatnonzero(vis):
                occluded = bool(np.any(others & (np.arange(n) != j) & (td < td[j])
                                       & (np.abs(ang - ang[j]) < half + half[j])))
                row = matched.get(int(j))
                records.append((float(td[j]), occluded, row is not None,
                                float((row[0] - td[j]) / td[j]) if row is not None else float("nan"),
                                float((row[1] - tb[j] + math.pi) % (2 * math.pi) - math.pi)
                                if row is not None else float("nan"),
                                int(teams[j]), int(row[2]) if row is not None else -1))
    out = []
    for k in range(nb):
        out.append({"lo": bands[k], "hi": bands[k + 1], "truths": int(truths[k]), "detections": int(dets[k]),
                        "recall": float(found[k] / truths[k]) if truths[k] else float("nan"),
                        "precision": float(good[k] / dets[k]) if dets[k] else float("nan"),
                        "mean_abs_error": float(np.mean(abs_err[k])) if abs_err[k] else float("nan"),
                        "mean_rel_error": float(np.mean(rel_err[k])) if rel_err[k] else float("nan")})
    acc = {name: (team_ok[t][0] / team_ok[t][1] if team_ok[t][1] else float("nan"))
           for t, name in ((0, "red"), (1, "blue"))}
    return {"bands": out, "team_accuracy": acc, "false_positives": false_pos, "frames": n_scenes * n,
            "records": records}


def evaluate_objects(n_scenes: int = 100, seed: int = 0, *, use_grid: bool = True,
                     bands: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, math.inf), tilt: float | None = None,
                     config: ImagingConfig | None = None) -> dict:
    """Ball and landmark accuracy of the pixel pipeline over random single-robot views.

    One robot at a random pose and head pan, the ball at a random spot within 3.5 m in front of
    it, the other robots off the field. The ball counts as visible when its centre projects into
    the image.

    Args:
        n_scenes: Number of views. seed: Scene seed.
        use_grid: Use the grid-only fast path (``detect_grid``) instead of full images.
        bands: Distance bands (m) for the ball table. tilt: Head tilt (rad), default the camera's.
        config: Imaging config.

    Returns:
        ``{"ball": [per band: lo, hi, visible, detected, recall, mean_rel_error, mean_bearing_error],
        "landmarks": {kind: {count, mean_rel_error, mean_bearing_error, wrong_id}}}``.
    """
    from cmdash_team.camera import Camera
    from cmdash_team.field import LandmarkKind
    from cmdash_team.vision.detector import VisionConfig, VisionDetector

    cfg = config or ImagingConfig()
    rng = np.random.default_rng(seed)
    fs = FIELD
    imager = Imager(1, cfg)
    det = VisionDetector(Camera(cfg.camera), VisionConfig(objects_on_grid=use_grid))
    nb = len(bands) - 1
    vis = np.zeros(nb, int)
    hit = np.zeros(nb, int)
    rel = [[] for _ in range(nb)]
    berr = [[] for _ in range(nb)]
    lm_stats: dict[str, dict[str, list]] = {k.name.lower(): {"rel": [], "bearing": [], "wrong": []}
                                            for k in LandmarkKind}
    for _ in range(n_scenes):
        pose = np.array([rng.uniform(-fs.half_length, fs.half_length), rng.uniform(-fs.half_width, fs.half_width),
                         rng.uniform(-math.pi, math.pi)])
        pan = rng.uniform(-0.8, 0.8)
        d, a = rng.uniform(0.3, 3.5), pan + rng.uniform(-0.5, 0.5)
        ball = pose[:2] + d * np.array([math.cos(pose[2] + a), math.sin(pose[2] + a)])
        ball = np.clip(ball, [-fs.half_length, -fs.half_width], [fs.half_length, fs.half_width])
        scene = imager.scene(pose[None], [0], [pan], [True], ball, tilts=tilt)
        if use_grid:
            p = det.detect_grid(imager.render_grids(scene)[0], pan, tilt)
        else:
            p = det.detect(imager.render_images(scene)[0], pan, tilt)
        view = det.last.view
        c, s_ = math.cos(pose[2]), math.sin(pose[2])
        rel_b = ball - pose[:2]
        loc = np.array([c * rel_b[0] + s_ * rel_b[1], -s_ * rel_b[0] + c * rel_b[1]])
        u, v, front = view.point_to_pixel(np.array([loc[0], loc[1], fs.ball_radius]))
        td, tb = float(np.hypot(*loc)), float(np.arctan2(loc[1], loc[0]))
        if bool(front) and bool(view.in_image(u, v)):
            k = np.searchsorted(bands, td, side="right") - 1
            vis[k] += 1
            if p.ball is not None:
                hit[k] += 1
                rel[k].append(abs(p.ball[0] - td) / td)
                berr[k].append(abs((p.ball[1] - tb + math.pi) % (2 * math.pi) - math.pi))
        for lid, dist, bear in p.landmarks:
            lm = fs.landmarks[int(lid)]
            r = np.array([lm.x, lm.y]) - pose[:2]
            l2 = np.array([c * r[0] + s_ * r[1], -s_ * r[0] + c * r[1]])
            ld, lb = float(np.hypot(*l2)), float(np.arctan2(l2[1], l2[0]))
            eb = abs((bear - lb + math.pi) % (2 * math.pi) - math.pi)
            st = lm_stats[lm.kind.name.lower()]
            st["wrong"].append(eb > 0.3)
            if eb <= 0.3:
                st["rel"].append(abs(dist - ld) / ld)
                st["bearing"].append(eb)
    ball_rows = [{"lo": bands[k], "hi": bands[k + 1], "visible": int(vis[k]), "detected": int(hit[k]),
                      "recall": float(hit[k] / vis[k]) if vis[k] else float("nan"),
                      "mean_rel_error": float(np.mean(rel[k])) if rel[k] else float("nan"),
                      "mean_bearing_error": float(np.mean(berr[k])) if berr[k] else float("nan")}
                 for k in range(nb)]
    lms = {k: {"count": len(v["wrong"]), "wrong_id": int(np.sum(v["wrong"])),
                   "mean_rel_error": float(np.mean(v["rel"])) if v["rel"] else float("nan"),
                   "median_rel_error": float(np.median(v["rel"])) if v["rel"] else float("nan"),
                   "mean_bearing_error": float(np.mean(v["bearing"])) if v["bearing"] else float("nan")}
           for k, v in lm_stats.items()}
    return {"ball": ball_rows, "landmarks": lms}


def fit_geometric_camera(n_scenes: int = 300, seed: int = 0, *, use_grid: bool = True,
                         bin_width: float = 0.25) -> dict:
    """Fit the geometric camera's recognition and noise model to the pixel pipeline.

    Measures the pixel detectors on random scenes (:func:`evaluate_robot_detection`,
    :func:`evaluate_objects`) and returns values named after the fields of
    ``envs.soccer.config.GeometricCameraConfig``, for a calibration command to write into its
    parameter file. Robot recognition is measured on robots in view and not hidden behind a
    nearer one (the geometric camera models occlusion itself): ``recognition_near`` is the
    recall below 1 m; ``robot_range`` is where the recall first falls below 10 %;
    ``recognition_far`` the recall in the last bin before it; ``full_recognition_fraction`` the
    share of the range before the recall drops under 90 % of ``recognition_near``; ``ball_range``
    is where the ball's recall falls below 50 % (at least 3.5 m, the farthest ball placed).
    ``false_ball_rate`` is not measured (every view has a ball).

    Args:
        n_scenes: Random scenes for the robot measurements (eight cameras each) and views for
            the ball. seed: Their seed. use_grid: Measure the grid-only fast path.
        bin_width: Width of the distance bins of the recall curve (m).

    Returns:
        ``{"fields": {...GeometricCameraConfig field: value}, "recall_curve": [(d, recall, n)],
        "measured": {...}}``.
    """
    rob = evaluate_robot_detection(n_scenes, seed, use_grid=use_grid)
    rec = np.array([r[:5] for r in rob["records"]], dtype=np.float64).reshape(-1, 5)
    clear = rec[:, 1] == 0.0
    dist, hit = rec[clear, 0], rec[clear, 2] > 0
    edges = np.arange(0.0, max(float(dist.max(initial=0.0)), bin_width) + bin_width, bin_width)
    curve = []
    for lo, hi in itertools.pairwise(edges):
        sel = (dist >= lo) & (dist < hi)
        if sel.sum() >= 5:
            curve.append((float(0.5 * (lo + hi)), float(hit[sel].mean()), int(sel.sum())))
    near = [r for d, r, _ in curve if d < 1.0]
    rec_near = float(np.mean(near)) if near else float("nan")
    rng_edge = next((d for d, r, _ in curve if d > 0.5 and r < 0.1), curve[-1][0] if curve else float("nan"))
    before = [r for d, r, _ in curve if d < rng_edge]
    rec_far = float(before[-1]) if before else float("nan")
    drop = next((d for d, r, _ in curve if d > 0.5 and r < 0.9 * rec_near), rng_edge)
    matched = rec[clear & (rec[:, 2] > 0)]
    red = [(t, rt) for *_, t, rt in rob["records"] if rt >= 0 and t == 0]
    obj = evaluate_objects(n_scenes, seed, use_grid=use_grid)
    ball_rows = obj["ball"]
    # The views place the ball within 3.5 m; if it is still seen there, that is the range found.
    ball_range = next((b["lo"] for b in ball_rows if b["visible"] >= 5 and b["recall"] < 0.5), 3.5)
    fields = {
        "robot_range": float(rng_edge),
        "recognition_near": rec_near,
        "recognition_far": rec_far,
        "full_recognition_fraction": float(min(max(drop / rng_edge, 0.0), 1.0)) if rng_edge else float("nan"),
        "distance_noise": float(np.std(matched[:, 3])) if len(matched) else float("nan"),
        "bearing_noise": float(np.std(matched[:, 4])) if len(matched) else float("nan"),
        "red_team_recall": float(np.mean([rt == 0 for _, rt in red])) if red else float("nan"),
        "false_robot_rate": float(rob["false_positives"] / max(rob["frames"], 1)),
        "ball_range": float(ball_range),
    }
    measured = {"team_accuracy": rob["team_accuracy"], "bands": rob["bands"], "ball": ball_rows,
                    "landmarks": obj["landmarks"], "distance_bias": float(np.mean(matched[:, 3])) if len(matched) else 0.0}
    return {"fields": fields, "recall_curve": curve, "measured": measured}


def write_vision_report(out_dir: str, n_scenes: int = 200, seed: int = 0, use_grid: bool = True) -> dict:
    """Write the vision report: the CMDash'07 report's Figures 1-3 for a placed scene, and the
    accuracy tables over random scenes (for a ``vision-report`` command).

    Files written to ``out_dir``: ``figure1_segmented.png``, ``figure2_reduced.png``,
    ``figure3_boxes.png`` and ``vision_report.md`` (robot precision/recall/distance error by
    distance band, team accuracy, ball and landmark errors, the renderer's timings).

    Args:
        out_dir: Directory (created if missing).
        n_scenes: Random scenes for the tables. seed: Their seed.
        use_grid: Evaluate the grid-only fast path (what the env uses) instead of full images.

    Returns:
        ``{"robots": ..., "objects": ..., "timing": ...}``, the numbers in the tables.
    """
    import os

    from PIL import Image

    from cmdash_team.vision.detector import VisionDetector
    from cmdash_team.vision.figures import boxes_figure, reduced_figure, segmented_figure

    os.makedirs(out_dir, exist_ok=True)
    # The placed scene: a red and a blue robot ahead, one behind the other partly, and the ball.
    poses = np.array([(-1.0, 0.0, 0.0), (-0.3, 0.25, 1.2), (-0.1, -0.35, 0.2), (0.4, 0.05, 2.5)])
    imager = Imager(len(poses))
    scene = imager.scene(poses, [0, 0, 1, 1], np.zeros(len(poses)), np.ones(len(poses), bool), (-0.4, -0.05),
                         rolls=[0.05, 0.0, 0.0, 0.0])
    img = imager.render_image(scene, 0)
    det = VisionDetector()
    det.detect(img, 0.0, roll=0.05)
    for name, fig in (("figure1_segmented.png", segmented_figure(img)), ("figure2_reduced.png", reduced_figure(det.last)),
                      ("figure3_boxes.png", boxes_figure(img, det.last))):
        Image.fromarray(fig).save(os.path.join(out_dir, name))
    robots = evaluate_robot_detection(n_scenes, seed, use_grid=use_grid)
    objects = evaluate_objects(n_scenes, seed, use_grid=use_grid)
    timing = benchmark(repeats=30)
    lines = ["# Vision report", "", (f"{robots['frames']} camera frames of random 8-robot scenes "
             f"({'scan-grid fast path' if use_grid else 'full images'})."), "",
             "## Robot detection (report section 2.1)", "",
             "| band (m) | truths | detections | recall | precision | mean abs error (m) | mean rel error |",
             "|---|---|---|---|---|---|---|"]
    for b in robots["bands"]:
        lines.append(f"| {b['lo']:.1f}-{b['hi']:.1f} | {b['truths']} | {b['detections']} | {b['recall']:.2f} | "
                     f"{b['precision']:.2f} | {b['mean_abs_error']:.3f} | {b['mean_rel_error']:.3f} |")
    acc = robots["team_accuracy"]
    lines += ["", (f"Team colour accuracy: red {acc['red']:.3f}, blue {acc['blue']:.3f}; "
              f"false positives {robots['false_positives']}."), "", "## Ball", "",
              "| band (m) | visible | recall | mean rel error | mean bearing error (rad) |", "|---|---|---|---|---|"]
    for b in objects["ball"]:
        lines.append(f"| {b['lo']:.1f}-{b['hi']:.1f} | {b['visible']} | {b['recall']:.2f} | "
                     f"{b['mean_rel_error']:.3f} | {b['mean_bearing_error']:.4f} |")
    lines += ["", "## Landmarks", "", ("| kind | count | wrong id | mean rel error | median rel error | "
              "mean bearing error (rad) |"), "|---|---|---|---|---|---|"]
    for k, v in objects["landmarks"].items():
        lines.append(f"| {k} | {v['count']} | {v['wrong_id']} | {v['mean_rel_error']:.3f} | "
                     f"{v['median_rel_error']:.3f} | {v['mean_bearing_error']:.4f} |")
    lines += ["", "## Renderer timing (8 cameras, one core, ms)", ""]
    lines += [f"- {k}: {v:.3f}" for k, v in timing.items()]
    with open(os.path.join(out_dir, "vision_report.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return {"robots": robots, "objects": objects, "timing": timing}


if __name__ == "__main__":  # pragma: no cover - manual benchmark
    for key, val in benchmark().items():
        print(f"{key:>15s}: {val:8.3f}")
    res = evaluate_robot_detection(150)
    for b in res["bands"]:
        print(b)
    print(res["team_accuracy"], "false positives:", res["false_positives"])
    for grid in (False, True):
        obj = evaluate_objects(200, use_grid=grid, tilt=-0.1)
        print("grid" if grid else "full", obj)
