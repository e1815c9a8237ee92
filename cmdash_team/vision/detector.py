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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from cmdash_team.camera import Camera, CameraView
from cmdash_team.field import COLOUR_RGB, FIELD, N_COLOURS, FieldSpec
from cmdash_team.vision.cmvision import Regions, find_regions
from cmdash_team.vision.grid import ScanGrid, ScanGridConfig
from cmdash_team.vision.objects import (
    BallConfig,
    BeaconConfig,
    GoalConfig,
    LineConfig,
    Source,
    detect_ball,
    detect_beacons,
    detect_goals,
    detect_line_points,
)
from cmdash_team.vision.percepts import Percepts
from cmdash_team.vision.robots import RobotDetector, RobotDetectorConfig, RobotScan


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


def _polar(point: np.ndarray) -> tuple[float, float]:
    """Distance and bearing of a robot-frame point. (numpy's hypot and arctan2 on scalars give the
    same bits as on arrays; Python's math functions may differ in the last bit.)"""
    x, y = point
    return float(np.hypot(x, y)), float(np.arctan2(y, x))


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
        self.last: VisionDebug | None = None
        self._grids: dict[tuple[float, float], ScanGrid] = {}
        self._shape_of: tuple = ()
        self._shape = (0, 0)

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
        reduced = grid.sample(image)
        if self.config.objects_on_grid:
            src = Source.of_grid(reduced, grid)
        else:
            src = Source.of_image(image)
        return self._run(view, grid, reduced, src, on_grid=self.config.objects_on_grid)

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
        grid = self._grid(view, grid)
        valid = grid.valid
        reduced, top = _outside_cleared(reduced, valid)  # a copy: the renderer reuses its buffer
        _check_classes(top)
        src = Source(reduced, valid, grid.axes, float(grid.config.step))
        return self._run(view, grid, reduced, src, on_grid=True)

    def _run(self, view: CameraView, grid: ScanGrid, reduced: np.ndarray, src: Source, on_grid: bool) -> Percepts:
        cfg = self.config
        scan = self.robot_detector.detect(reduced, grid, view)
        regions = find_regions(src.classes)
        ball = detect_ball(src, regions, view, self.field, cfg.ball)
        beacons, used = detect_beacons(src, regions, view, self.field, cfg.beacons)
        goals = detect_goals(src, regions, view, self.field, cfg.goals, used)
        # Line points only below the field horizon and outside robot boxes (grid coordinates).
        horizon = scan.horizon if scan.horizon >= 0 else grid.us.shape[0]
        boxes = np.array([(b.col0, b.col1, b.row1) for b in scan.boxes], dtype=np.float64) if scan.boxes else None
        lines = detect_line_points(src, view, cfg.lines, horizon, boxes, None if on_grid else grid.axes)
        self.last = VisionDebug(view, grid, reduced, scan, regions)
        if scan.boxes:
            robots = np.array([(b.distance, b.bearing, b.team) for b in scan.boxes], dtype=np.float64)
        else:
            robots = np.zeros((0, 3))
        marks = beacons + goals
        landmarks = np.array([(i, *_polar(p)) for i, p in marks]) if marks else np.zeros((0, 3))
        return Percepts(ball=None if ball is None else _polar(ball), robots=robots, landmarks=landmarks,
                        line_points=lines, head_pan=float(view.pan))


@njit(cache=True)
def _largest(image):  # pragma: no cover - compiled
    """Largest class value in an image (0 when empty)."""
    best = 0
    for v in image.ravel():
        best = max(best, v)
    return best


@njit(cache=True)
def _outside_cleared(reduced, valid):  # pragma: no cover - compiled
    """A copy of scan-grid samples with those outside the camera image set to 0 (UNKNOWN), and
    the largest class value of the input (inside or outside)."""
    out = np.empty(reduced.shape, dtype=np.uint8)
    best = np.uint8(0)
    for r in range(reduced.shape[0]):
        for c in range(reduced.shape[1]):
            v = reduced[r, c]
            best = max(best, v)
            out[r, c] = v * np.uint8(valid[r, c])  # branch-free (measured faster)
    return out, best


_UINT8 = np.dtype(np.uint8)


def _check_image(image: np.ndarray, shape: tuple[int, int], classes: bool = True) -> None:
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
