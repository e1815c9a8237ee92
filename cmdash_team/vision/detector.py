"""The CMDash'07 vision pipeline: a segmented image in, :class:`Percepts` out.

``perceive(image, head_pan, camera, config)`` runs, for one camera frame:

* the scan grid: the image sampled along lines parallel to the horizon (reduced by four);
* the report's robot detector (:mod:`cmdash_team.vision.robots`) on the reduced image;
* CMVision regions (:mod:`cmdash_team.vision.cmvision`) and the ball, goal and beacon detectors
  (:mod:`cmdash_team.vision.objects`) on the full image, or on the reduced image when
  ``VisionConfig.objects_on_grid`` is set (the simulator's fast path renders only the grid);
* field-line points below the field horizon, outside robot boxes.

Distances are measured on the ground from the robot's body centre and bearings in the robot
frame, as :class:`~cmdash_team.vision.percepts.Percepts` defines them.

All of a frame's detection is one compiled call (``_detect_in``); :func:`detect_grids` runs it
for every robot of a match frame in one call, with each camera's pose and scan grid worked out in
it as well, and the frames sharing one set of scratch buffers. Python builds the
:class:`Percepts`; the debug data (:attr:`VisionDetector.last`, with its camera view) is built
only when asked for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from cmdash_team.camera import Camera, CameraView, constant_per_camera, per_camera, view_rotation_into
from cmdash_team.field import COLOUR_RGB, FIELD, N_COLOURS, FieldSpec
from cmdash_team.vision.cmvision import Regions, find_regions
from cmdash_team.vision.grid import OfferedGrids, ScanGrid, ScanGridConfig, view_grid
from cmdash_team.vision.objects import (
    IMAGE_AXES,
    BallConfig,
    BeaconConfig,
    GoalConfig,
    LineConfig,
    ObjectLimits,
    ObjectTables,
    _line_masks,
    _line_points,
    find_objects,
)
from cmdash_team.vision.percepts import Percepts
from cmdash_team.vision.robots import (
    RobotDetector,
    RobotDetectorConfig,
    RobotLimits,
    RobotScan,
    accepted_boxes,
    scan_buffers,
    scan_kernel,
)


@dataclass(frozen=True)
class VisionConfig:
    """Parameters of the whole vision pipeline.

    Attributes:
        grid: The scan grid (the reduced image).
        robots: Robot detector thresholds (the report's section 2.1).
        ball: Ball detector. goals: Goal and post detector. beacons: Beacon detector.
        lines: Field-line points.
        objects_on_grid: Find ball, goals, beacons and lines in the reduced image instead of the
            full image (for the renderer's grid-only fast path; coarser distances).
    """

    grid: ScanGridConfig = field(default_factory=ScanGridConfig)
    robots: RobotDetectorConfig = field(default_factory=RobotDetectorConfig)
    ball: BallConfig = field(default_factory=BallConfig)
    goals: GoalConfig = field(default_factory=GoalConfig)
    beacons: BeaconConfig = field(default_factory=BeaconConfig)
    lines: LineConfig = field(default_factory=LineConfig)
    objects_on_grid: bool = False


@dataclass
class VisionDebug:
    """What the last frame's pipeline saw, for figures and tests.

    Attributes:
        view: Camera pose. grid: Scan grid. reduced: Reduced image (before line removal).
        scan: Robot detector results (field horizon, columns, boxes). regions: CMVision regions.
    """

    view: CameraView
    grid: ScanGrid
    reduced: np.ndarray
    scan: RobotScan
    regions: Regions


class VisionDetector:
    """One robot's vision: keeps its camera model, config and the last frame's debug data.

    Args:
        camera: Camera model (default ERS-7).
        config: Pipeline parameters.
        field_spec: The field map (landmark ids and sizes).
    """

    def __init__(self, camera: Camera | None = None, config: VisionConfig | None = None,
                 field_spec: FieldSpec = FIELD) -> None:
        self.camera = camera or Camera()
        self.config = config or VisionConfig()
        self.field = field_spec
        self.robot_detector = RobotDetector(self.config.robots)
        self._last: VisionDebug | tuple | None = None
        self._grids: dict[tuple[float, float], ScanGrid] = {}
        self._shape_of: tuple = ()
        self._shape = (0, 0)
        self._kernel_args: tuple[tuple | None, tuple] = (None, ())

    @property
    def last(self) -> VisionDebug | None:
        """What the last frame's pipeline saw (``None`` before the first frame). Built when first
        asked for, from the frame's kept inputs: the detectors are deterministic, so it is what
        the frame's detection saw."""
        last = self._last
        if isinstance(last, tuple):
            if len(last) == 2:  # frame i of a batch (detect_grid_rows): its view is posed now
                i, (pans, tilts, rolls, pitches, frames, grid_config, robots) = last
                view, grid, reduced = self.view(pans[i], tilts[i], rolls[i], pitches[i]), None, frames[i]
                classes = reduced
            else:
                view, grid, grid_config, reduced, classes, robots = last
            if grid is None:
                grid = ScanGrid.for_view(view, grid_config)
            last = self._last = VisionDebug(view, grid, reduced, RobotDetector(robots).detect(reduced, grid, view),
                                            find_regions(classes))
        return last

    def _grid_shape(self) -> tuple[int, int]:
        """Shape of the reduced image (recomputed when the config or camera is replaced)."""
        grid, camera = self.config.grid, self.camera.config
        of = self._shape_of
        if not of or of[0] is not grid or of[1] is not camera:
            self._shape = grid.shape(camera)
            self._shape_of = (grid, camera)
        return self._shape

    def _grid(self, view: CameraView, offered: ScanGrid | None = None) -> ScanGrid:
        """The scan grid of a view, cached: it depends on the camera's roll and pitch only (not
        on the pan), so a standing robot reuses one grid every frame. The key is exact: grid
        pixels are rounded, so a nearly equal view may sample different pixels. A walking robot's
        wobble changes the key every frame, so only the last few grids are kept (a small cache
        also keeps its memory warm).

        On a miss, ``offered`` (a grid the caller already has) is taken instead of building one
        when it was made for the same camera, grid shape and key: it then is this view's grid."""
        rot = view.rotation
        key = (float(rot[2, 1]), float(rot[2, 2]))
        grid = self._grids.get(key)
        if grid is None:
            if len(self._grids) > 4:
                self._grids.clear()
            if (offered is not None and offered.vertical == key
                    and (offered.config, offered.camera) == (self.config.grid, view.config)):
                grid = offered
            else:
                grid = ScanGrid.for_view(view, self.config.grid)
            self._grids[key] = grid
        return grid

    def _kernel_config(self) -> tuple:
        """The config as the compiled pipeline reads it: robot limits, object tables, line limits
        (the :class:`RobotLimits` and :class:`ObjectLimits` as plain tuples of their fields)
        (worked out again when the config, the robot detector's config or the field map is replaced)."""
        of, args = self._kernel_args
        now = (self.config, self.robot_detector.config, self.field)
        if of is None or of[0] is not now[0] or of[1] is not now[1] or of[2] is not now[2]:
            cfg = self.config
            objects = ObjectTables.of(cfg.ball, cfg.beacons, cfg.goals, self.field)
            lines = cfg.lines
            # The limits as plain tuples: numba types a named tuple's every field on each call
            # (~2.5 us each), a plain one's much faster; the kernels name the fields again.
            args = (tuple(self.robot_detector.limits), tuple(objects.limits), objects.beacons, objects.goals,
                    int(lines.stride), float(lines.max_distance), int(lines.max_points))
            self._kernel_args = (now, args)
        return args

    def view(self, head_pan: float, tilt: float | None = None, roll: float = 0.0, pitch: float = 0.0) -> CameraView:
        """The camera pose for a head pan (and optional tilt and walk wobble)."""
        return self.camera.view(float(head_pan), tilt, roll, pitch)

    def detect(self, image: np.ndarray, head_pan: float, tilt: float | None = None, roll: float = 0.0,
               pitch: float = 0.0) -> Percepts:
        """Percepts from a full segmented image.

        Args:
            image: ``(H, W)`` uint8 class map (values are ``Colour``).
            head_pan: Head pan when the image was taken (rad).
            tilt: Head tilt (rad), default the camera's. roll, pitch: Walk wobble (rad).

        Raises:
            ValueError: Wrong shape, dtype or class values.
        """
        c = self.camera.config
        _check_image(image, (c.image_height, c.image_width))
        view = self.view(head_pan, tilt, roll, pitch)
        grid = self._grid(view)
        on_grid = self.config.objects_on_grid
        return self._detect_one(view, grid, grid.sample(image), np.ascontiguousarray(image), on_grid)

    def detect_grid(self, reduced: np.ndarray, head_pan: float, tilt: float | None = None, roll: float = 0.0,
                    pitch: float = 0.0, *, grid: ScanGrid | None = None) -> Percepts:
        """Percepts from scan-grid samples alone (the renderer's fast path).

        Args:
            reduced: ``(rows, cols)`` uint8 samples of this camera's scan grid, as
                ``ScanGrid.sample`` or the renderer's ``render_grids`` give them.
            head_pan, tilt, roll, pitch: As in :meth:`detect`.
            grid: The grid the samples were taken on, when the caller has it already (the
                renderer's pixels, :meth:`ScanGrid.for_cameras`), to save building it. It is
                used only if its :attr:`~ScanGrid.vertical` key, camera and shape are exactly
                this view's (otherwise the detector builds its own grid, so the result never
                depends on it), and it is kept in the grid cache: do not change its arrays.

        Raises:
            ValueError: Wrong shape, dtype or class values.
        """
        _check_image(reduced, self._grid_shape(), classes=False)
        view = self.view(head_pan, tilt, roll, pitch)
        return self._detect_one(view, self._grid(view, grid), reduced, None, True)

    def _detect_one(self, view: CameraView, grid: ScanGrid, reduced: np.ndarray, image: np.ndarray | None,
                    on_grid: bool) -> Percepts:
        """The compiled pipeline (:func:`_detect_frame`) on one frame's samples of ``grid``, with
        the objects found in the samples (``on_grid``) or in the full ``image`` (C-contiguous)."""
        reduced = np.ascontiguousarray(reduced)
        cleared = np.empty(reduced.shape, dtype=np.uint8)  # a copy: the renderer reuses its buffer
        if on_grid:
            image = reduced  # not read
        top, counts, marks, xy, lines = _detect_frame(
            reduced, grid.valid, grid.axes, image, on_grid,
            (view.rotation, view.position, *view.intrinsics), *self._kernel_config(), cleared)
        _check_classes(top)
        self._last = (view, grid, None, cleared, cleared if on_grid else image.copy(), self.robot_detector.config)
        return _percepts(counts, marks, xy, lines, (view.pan,)).percepts[0]


class GridPercepts(NamedTuple):
    """:func:`detect_grid_rows`' result: the percepts, and the rows their arrays are slices of.

    Attributes:
        percepts: One :class:`Percepts` per frame.
        counts: ``(n, 4)`` per frame: ball seen (0 or 1), robots, landmarks, line points.
        robots: ``(M, 3)`` rows ``distance, bearing, team``, frame after frame: per frame its
            ball (when seen; team 0), its robots, its landmarks (their team column is the id).
        landmarks: ``(M, 3)`` the same rows as ``id, distance, bearing``.
        lines: ``(P, 2)`` the line points, frame after frame.
    """

    percepts: list[Percepts]
    counts: np.ndarray
    robots: np.ndarray
    landmarks: np.ndarray
    lines: np.ndarray


def detect_grids(detectors: Sequence[VisionDetector], reduced: np.ndarray, head_pans: np.ndarray, *,
                 tilts: np.ndarray | None = None, rolls: np.ndarray | float = 0.0,
                 pitches: np.ndarray | float = 0.0, active: np.ndarray | None = None,
                 offered: OfferedGrids | None = None) -> list[Percepts]:
    """:meth:`VisionDetector.detect_grid` of many frames at once (the percepts of
    :func:`detect_grid_rows`)."""
    return detect_grid_rows(detectors, reduced, head_pans, tilts=tilts, rolls=rolls, pitches=pitches, active=active,
                            offered=offered).percepts


def detect_grid_rows(detectors: Sequence[VisionDetector], reduced: np.ndarray, head_pans: np.ndarray, *,
                     tilts: np.ndarray | None = None, rolls: np.ndarray | float = 0.0,
                     pitches: np.ndarray | float = 0.0, active: np.ndarray | None = None,
                     offered: OfferedGrids | None = None) -> GridPercepts:
    """:meth:`VisionDetector.detect_grid` of many frames at once, one compiled call for all:
    detector ``i`` on frame ``i`` (each robot's own camera of a match frame), for every active
    ``i``. Each detector's :attr:`~VisionDetector.last` then describes its frame.

    Args:
        detectors: ``n`` detectors of one camera model, config and field map (each its robot's).
        reduced: ``(n, rows, cols)`` uint8 scan-grid samples, as the renderer's ``render_grids``
            gives them.
        head_pans: ``(n,)`` head pans (rad). tilts: ``(n,)`` head tilts (rad), default the
            camera's. rolls, pitches: ``(n,)`` walk wobble (rad).
        active: ``(n,)`` which frames to detect in (default all); the others get empty percepts.
        offered: The renderer's scan grids of these cameras (their valid masks), reused for each
            camera whose grid they are (:func:`~cmdash_team.vision.grid.view_grid`), when made
            with the detectors' camera and grid shape; ignored otherwise.

    Returns:
        ``n`` percepts, as each detector's ``detect_grid`` gives them, with their rows.

    Raises:
        ValueError: Detectors that differ, or samples of the wrong shape, dtype or class values.
    """
    n = len(detectors)
    if n == 0:
        return GridPercepts([], np.zeros((0, 4), dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)))
    first = detectors[0]
    camera, config, field_spec, robots = first.camera.config, first.config, first.field, first.robot_detector.config
    for det in detectors:
        if (det.camera.config is camera and det.config is config and det.field is field_spec
                and det.robot_detector.config is robots):
            continue  # the usual case: one set of config objects for all
        if not (det.camera.config == camera and det.config == config and det.field is field_spec
                and det.robot_detector.config == robots):
            raise ValueError("detect_grids needs detectors of one camera model, config and field map")
    grid_config = config.grid
    _check_image(reduced, (n, *first._grid_shape()), classes=False)
    pans, rolls, pitches = per_camera(head_pans, n), per_camera(rolls, n), per_camera(pitches, n)
    tilts = constant_per_camera(camera.tilt, n) if tilts is None else per_camera(tilts, n)
    on = per_camera(True if active is None else active, n, np.bool_)
    if offered is not None and _same(offered.camera, camera) and _same(offered.config, grid_config):
        offered_rots, offered_valid = offered.rotations, offered.valid
        if (offered_rots.shape != (n, 3, 3) or offered_valid.shape != reduced.shape
                or offered_valid.dtype != _BOOL):
            raise ValueError(f"offered grids must be rotations of shape {(n, 3, 3)} and bool valid masks of shape "
                             f"{reduced.shape}, got {offered_rots.shape} and {offered_valid.dtype} "
                             f"{offered_valid.shape}")
    else:
        offered_rots, offered_valid = np.full((n, 3, 3), np.nan), np.zeros(reduced.shape, dtype=np.bool_)
    cleared = np.empty(reduced.shape, dtype=np.uint8)  # a copy: the renderer reuses its buffer
    fx, fy, cx, cy = camera.intrinsics
    top, counts, marks, xy, lines = _detect_frames(
        reduced, on, pans, tilts, rolls, pitches, camera.lens, fx, fy, cx, cy,
        camera.image_width, camera.image_height, float(grid_config.step), np.ascontiguousarray(offered_rots),
        np.ascontiguousarray(offered_valid), *first._kernel_config(), cleared)
    _check_classes(top)
    pan_list = pans.tolist()
    # What ``last`` is built from when first read (the view posed then has the kernel's rotation).
    batch = (pan_list, tilts.tolist(), rolls.tolist(), pitches.tolist(), cleared, grid_config, robots)
    for i, detected in enumerate(on.tolist()):
        if detected:
            detectors[i]._last = (i, batch)
    return _percepts(counts, marks, xy, lines, pan_list)


def _same(a: object, b: object) -> bool:
    """Whether two configs are one (or equal: the identity test first, as it is the usual case)."""
    return a is b or a == b


#: The empty rows of percepts without robots or landmarks, and without line points (shared:
#: nothing can be written into an empty array).
_NO_ROWS = np.zeros((0, 3))
_NO_POINTS = np.zeros((0, 2))


def _percepts(counts: np.ndarray, marks: np.ndarray, xy: np.ndarray, lines: np.ndarray,
              pans: Sequence[float]) -> GridPercepts:
    """Percepts of the compiled pipeline's output (:func:`_collect`): per frame, its ``counts`` of
    ball, robot, landmark and line rows, and the rows themselves, one frame after another (with
    the rows, as :class:`GridPercepts`). ``marks`` rows are ``code, distance, -, code`` (the team
    or landmark id), their robot-frame points ``xy`` rows ``x, y``.

    Bearings are taken here with numpy's arctan2, as the project's polar coordinates are (the
    compiled arctan2 may differ in the last bit), and written into the free column of ``marks``
    (the kernel's distances are libm's hypot, which numpy's hypot is too): its columns ``1..3``
    are the robot rows ``distance, bearing, team`` and its columns ``0..2`` the landmark rows
    ``id, distance, bearing``, so every percept's arrays are views of ``marks`` and ``lines``
    (or, when empty, the shared empty :data:`_NO_ROWS` and :data:`_NO_POINTS`, which save a view).
    (numpy's arctan2 takes a different, vectorized path only when its output does not overlap its
    inputs, so the points are kept apart from ``marks``.)"""
    np.arctan2(xy[:, 1], xy[:, 0], out=marks[:, 2])
    robots, landmarks = marks[:, 1:4], marks[:, 0:3]
    out = []
    append = out.append
    m = k = 0
    flat = iter(counts.ravel().tolist())  # four numbers per frame
    for seen, n_robots, n_marks, n_lines, pan in zip(flat, flat, flat, flat, pans, strict=True):
        ball = None
        if seen:
            ball = (marks.item(m, 1), marks.item(m, 2))
            m += 1
        mid = m + n_robots
        end = mid + n_marks
        append(Percepts(ball, robots[m:mid] if n_robots else _NO_ROWS, landmarks[mid:end] if n_marks else _NO_ROWS,
                        lines[k:k + n_lines] if n_lines else _NO_POINTS, pan))
        m = end
        k += n_lines
    return GridPercepts(out, counts, robots, landmarks, lines)


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _cleared(reduced, valid, out):  # pragma: no cover - compiled
    """Copy scan-grid samples (C-contiguous) to ``out`` with those outside the camera image (not
    in the grid's ``valid`` mask) set to 0 (UNKNOWN); return the largest class value of the input
    (inside or outside). One flat loop over the samples (measured faster than rows and columns)."""
    best = np.uint8(0)
    samples, inside, cleared = reduced.ravel(), valid.ravel(), out.ravel()
    for k in range(samples.size):
        v = samples[k]
        best = max(best, v)
        cleared[k] = v * np.uint8(inside[k])  # branch-free (measured faster)
    return best


@njit(cache=True)
def _scratch(shape):  # pragma: no cover - compiled
    """Scratch buffers of :func:`_detect_in` for scan-grid samples of ``shape``: the robot scan's
    (:func:`scan_buffers`), then the regions' runs and the line points' of the samples. Every
    frame overwrites what it reads, so the frames of a call share one set."""
    clean, starts, lengths, ints, floats, masks = scan_buffers(shape)
    size = shape[0] * shape[1]
    return clean, starts, lengths, ints, floats, masks, np.empty((size, 4), dtype=np.int64), np.empty((size, 2))


# Inlined into its callers (the frames' kernels): the frame's views and its result's arrays are then not
# reference-counted with atomic calls at the call (measured faster).
@njit(cache=True, inline="always")
def _detect_in(reduced, valid, axes, image, on_grid, cam, robot_lim, object_lim, beacon_table, goal_table,
               line_stride, line_max_distance, line_max_points, scratch):  # pragma: no cover - compiled
    """The pipeline on one frame's cleared scan-grid samples (``valid`` mask, grid ``axes``):
    robots on the samples, then ball, beacons, goals and line points on the samples
    (``on_grid``) or on the full ``image``; line points only below the field horizon and outside
    robot boxes. ``cam`` is ``(rotation, position, fx, fy, cx, cy)``; ``scratch`` is
    :func:`_scratch` of the samples' shape.

    Returns ``(ball seen, ball x, ball y, robots, landmarks, lines)``: robot-frame points, robots
    as ``(R, 3)`` rows ``team, x, y``, landmarks ``(M, 3)`` rows ``id, x, y``, lines ``(P, 2)``.
    """
    rot, pos, fx, fy, cx, cy = cam
    clean, starts, lengths, ints, floats, masks, runs, points = scratch
    horizon, n = scan_kernel(reduced, valid, rot, pos, fx, fy, cx, cy, axes, robot_lim, clean, starts, lengths,
                             ints, floats, masks)
    robots, boxes = accepted_boxes(ints, floats, n)
    below = float(horizon if horizon >= 0 else reduced.shape[0])
    if on_grid:
        seen, bx, by, marks = find_objects(reduced, valid, axes, axes[4], cam, object_lim, beacon_table, goal_table,
                                           runs)
        # The scan's masks of the samples: white ones are valid, as the samples are cleared.
        lines = _line_points(reduced, valid, axes, line_stride, IMAGE_AXES, below, boxes, rot, pos, fx, fy, cx, cy,
                             line_max_distance, line_max_points, points, masks[0], masks[1])
    else:
        inside = np.ones(image.shape, dtype=np.bool_)
        runs = np.empty((image.size, 4), dtype=np.int64)
        points = np.empty((image.size, 2))
        seen, bx, by, marks = find_objects(image, inside, IMAGE_AXES, 1.0, cam, object_lim, beacon_table, goal_table,
                                           runs)
        white, green = _line_masks(image, inside)
        lines = _line_points(image, inside, IMAGE_AXES, line_stride, axes, below, boxes, rot, pos, fx, fy, cx, cy,
                             line_max_distance, line_max_points, points, white, green)
    return seen, bx, by, robots, marks, lines


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _room(buf, n, k):  # pragma: no cover - compiled
    """``buf``, or a bigger copy of its first ``n`` rows when it has no room for ``k`` more."""
    if n + k <= buf.shape[0]:
        return buf
    bigger = np.empty((max(2 * buf.shape[0], n + k), buf.shape[1]))
    bigger[:n] = buf[:n]
    return bigger


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _append(buf, n, rows):  # pragma: no cover - compiled
    """``rows`` written after the first ``n`` rows of ``buf`` (a bigger copy when it is full):
    returns the buffer and its new row count."""
    k = rows.shape[0]
    buf = _room(buf, n, k)
    buf[n:n + k] = rows
    return buf, n + k


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _append_marks(marks, xy, n, rows):  # pragma: no cover - compiled
    """Rows ``code, x, y`` written after the first ``n`` rows of the outputs as :func:`_put_mark`
    writes them (bigger copies when they are full). Returns both and their new row count."""
    k = rows.shape[0]
    marks = _room(marks, n, k)
    xy = _room(xy, n, k)
    for j in range(k):
        _put_mark(marks, xy, n + j, rows[j, 0], rows[j, 1], rows[j, 2])
    return marks, xy, n + k


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _put_mark(marks, xy, j, code, x, y):  # pragma: no cover - compiled
    """Row ``j`` of the outputs (which have room for it): ``code, distance, -, code`` in ``marks``
    (the distance ``hypot(x, y)``; the third column is left for the bearing) and ``x, y`` in
    ``xy``."""
    marks[j, 0] = code
    marks[j, 1] = math.hypot(x, y)
    marks[j, 3] = code
    xy[j, 0] = x
    xy[j, 1] = y


# Inlined into its callers: a call's reference counting of its arrays costs about as much as its work.
@njit(cache=True, inline="always")
def _collect(i, found, counts, out):  # pragma: no cover - compiled
    """Append frame ``i``'s :func:`_detect_in` result to the output ``out`` = ``(marks, xy,
    marks' rows, lines, lines' rows)``: ``counts[i]`` = ball seen, robots, landmarks, line points;
    :func:`_append_marks` rows ``0, x, y`` (the ball), ``team, x, y`` (the robots), ``id, x, y``
    (the landmarks); ``lines`` rows ``x, y``. Returns the grown output."""
    seen, bx, by, robots, landmarks, points = found
    marks, xy, n_marks, lines, n_lines = out
    if seen:  # the ball's row, written without building a one-row array
        marks = _room(marks, n_marks, 1)
        xy = _room(xy, n_marks, 1)
        _put_mark(marks, xy, n_marks, 0.0, bx, by)
        n_marks += 1
    marks, xy, n_marks = _append_marks(marks, xy, n_marks, robots)
    marks, xy, n_marks = _append_marks(marks, xy, n_marks, landmarks)
    lines, n_lines = _append(lines, n_lines, points)
    counts[i, 0] = 1 if seen else 0
    counts[i, 1] = robots.shape[0]
    counts[i, 2] = landmarks.shape[0]
    counts[i, 3] = points.shape[0]
    return marks, xy, n_marks, lines, n_lines


@njit(cache=True)
def _outputs(n):  # pragma: no cover - compiled
    """Empty :func:`_collect` outputs with room for the usual rows of ``n`` frames."""
    return np.empty((16 * n, 4)), np.empty((16 * n, 2)), 0, np.empty((64 * n, 2)), 0


@njit(cache=True)
def _trimmed(top, counts, out):  # pragma: no cover - compiled
    """``(top, counts, marks, xy, lines)``: the :func:`_collect` output cut to its rows."""
    marks, xy, n_marks, lines, n_lines = out
    return top, counts, marks[:n_marks], xy[:n_marks], lines[:n_lines]


@njit(cache=True)
def _detect_frame(reduced, valid, axes, image, on_grid, cam, robot_values, object_values, beacon_table, goal_table,
                  line_stride, line_max_distance, line_max_points, cleared):  # pragma: no cover - compiled
    """One frame on the grid of valid mask ``valid`` and ``axes``: the samples cleared outside the
    image into ``cleared``, then :func:`_detect_in`.
    Returns ``(top, counts, marks, xy, lines)`` as :func:`_detect_frames` does for one frame (the
    limits as :meth:`VisionDetector._kernel_config` gives them)."""
    robot_lim = RobotLimits(*robot_values)
    object_lim = ObjectLimits(*object_values)
    counts = np.zeros((1, 4), dtype=np.int64)
    out = _outputs(1)
    top = _cleared(reduced, valid, cleared)
    if top >= N_COLOURS:
        return _trimmed(top, counts, out)
    found = _detect_in(cleared, valid, axes, image, on_grid, cam, robot_lim, object_lim, beacon_table, goal_table,
                       line_stride, line_max_distance, line_max_points, _scratch(reduced.shape))
    return _trimmed(top, counts, _collect(0, found, counts, out))


@njit(cache=True)
def _detect_frames(images, active, pans, tilts, rolls, pitches, lens, fx, fy, cx, cy, width, height, step,
                   offered_rots, offered_valid, robot_values, object_values, beacon_table, goal_table, line_stride,
                   line_max_distance, line_max_points, cleared):  # pragma: no cover - compiled
    """Many frames (``images``: ``(n, rows, cols)`` scan-grid samples): each active frame's
    camera posed as :meth:`Camera.view` poses it (head angles ``pans``, ``tilts``, walk wobble
    ``rolls``, ``pitches``; the lens at ``lens``), the grid of its rotation (:func:`view_grid`,
    taking the valid mask ``offered_valid[i]`` when the grid offered for it, of rotation
    ``offered_rots[i]``, is its grid), its samples cleared outside the image into ``cleared``,
    then :func:`_detect_in` on the grid (the limits as :meth:`VisionDetector._kernel_config`
    gives them).

    Returns ``(top, counts, marks, xy, lines)``: the largest value of the samples (when it is no
    class, of the first frame holding one, and nothing is detected); ``counts`` ``(n, 4)`` and the
    rows of :func:`_collect`, one frame after another.
    """
    robot_lim = RobotLimits(*robot_values)
    object_lim = ObjectLimits(*object_values)
    n, rows, cols = images.shape
    # Filled for the active frames, the only ones read (``valid`` only for the grids not offered).
    valid = np.empty((n, rows, cols), dtype=np.bool_)
    own = np.zeros(n, dtype=np.bool_)  # whether frame i's mask is valid[i] (else offered_valid[i])
    axes = np.empty((n, 9))
    rots = np.empty((n, 3, 3))
    counts = np.zeros((n, 4), dtype=np.int64)
    out = _outputs(n)
    top = np.uint8(0)
    for i in range(n):
        if active[i]:
            view_rotation_into(pans[i], tilts[i], rolls[i], pitches[i], rots, i)
            own[i] = not view_grid(rots[i], fx, fy, cx, cy, width, height, step, offered_rots[i], axes[i], valid[i])
            mask = valid[i] if own[i] else offered_valid[i]
            top = max(top, _cleared(images[i], mask, cleared[i]))
            if top >= N_COLOURS:
                return _trimmed(top, counts, out)
    scratch = _scratch((rows, cols))
    for i in range(n):
        if active[i]:
            mask = valid[i] if own[i] else offered_valid[i]
            found = _detect_in(cleared[i], mask, axes[i], cleared[i], True, (rots[i], lens, fx, fy, cx, cy), robot_lim,
                               object_lim, beacon_table, goal_table, line_stride, line_max_distance,
                               line_max_points, scratch)
            out = _collect(i, found, counts, out)
    return _trimmed(top, counts, out)


_UINT8 = np.dtype(np.uint8)
_BOOL = np.dtype(np.bool_)


def _check_image(image: np.ndarray, shape: tuple[int, ...], classes: bool = True) -> None:
    """Raise ``ValueError`` unless ``image`` is a uint8 array of ``shape`` (and, with ``classes``,
    holds only class values)."""
    if not isinstance(image, np.ndarray):
        # ValueError, not TypeError: every bad image is a ValueError to callers (the env contract).
        raise ValueError(f"segmented image must be a numpy array, got {type(image).__name__}")
    if image.dtype != _UINT8:
        raise ValueError(f"segmented image must have dtype uint8, got {image.dtype}")
    if image.shape != tuple(shape):
        raise ValueError(f"segmented image must have shape {tuple(shape)}, got {image.shape}")
    if classes:
        _check_classes(_largest(image))


@njit(cache=True)
def _largest(image):  # pragma: no cover - compiled
    """Largest class value in an image (0 when empty)."""
    best = 0
    for v in image.ravel():
        best = max(best, v)
    return best


def _check_classes(top: int) -> None:
    """Raise ``ValueError`` when an image's largest value ``top`` is not a class."""
    if top >= N_COLOURS:
        raise ValueError(f"segmented image holds class {int(top)}; classes are 0..{N_COLOURS - 1}")


def perceive(image: np.ndarray, head_pan: float, camera: Camera | None = None,
             config: VisionConfig | None = None, *, tilt: float | None = None, roll: float = 0.0,
             pitch: float = 0.0, field_spec: FieldSpec = FIELD) -> Percepts:
    """Percepts of one full segmented image (a one-shot :class:`VisionDetector`).

    Args:
        image: ``(H, W)`` uint8 class map.
        head_pan: Head pan when the image was taken (rad).
        camera: Camera model. config: Pipeline parameters.
        tilt: Head tilt (rad). roll, pitch: Walk wobble (rad). field_spec: The field map.

    Raises:
        ValueError: Wrong image shape, dtype or class values.
    """
    return VisionDetector(camera, config, field_spec).detect(image, head_pan, tilt, roll, pitch)




def colourize(image: np.ndarray) -> np.ndarray:
    """``(..., 3)`` uint8 RGB picture of a class map, for display."""
    return COLOUR_RGB[np.clip(np.asarray(image), 0, len(COLOUR_RGB) - 1)]
