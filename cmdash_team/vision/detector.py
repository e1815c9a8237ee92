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


def _polar(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0])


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

    def _grid(self, view: CameraView) -> ScanGrid:
        """The scan grid of a view, cached: it depends on the camera's roll and pitch only (not
        on the pan), so a standing robot reuses one grid every frame. The key is exact: grid
        pixels are rounded, so a nearly equal view may sample different pixels."""
        key = (float(view.rotation[2, 1]), float(view.rotation[2, 2]))
        grid = self._grids.get(key)
        if grid is None:
            if len(self._grids) > 256:  # a walking robot's wobble: keep the cache bounded
                self._grids.clear()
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
            src = Source(reduced, grid.valid, grid.to_pixels, float(grid.config.step))
        else:
            src = Source(image, np.ones(image.shape, dtype=bool), lambda r, q: (q, r), 1.0)
        return self._run(view, grid, reduced, src, on_grid=self.config.objects_on_grid)

    def detect_grid(self, reduced: np.ndarray, head_pan: float, tilt: float | None = None, roll: float = 0.0,
                    pitch: float = 0.0) -> Percepts:
        """Percepts from scan-grid samples alone (the renderer's fast path).

        Args:
            reduced: ``(rows, cols)`` uint8 samples of this camera's scan grid, as
                ``ScanGrid.sample`` or the renderer's ``render_grids`` give them.
            head_pan, tilt, roll, pitch: As in :meth:`detect`.

        Raises:
            ValueError: Wrong shape, dtype or class values.
        """
        _check_image(reduced, self.config.grid.shape(self.camera.config))
        view = self.view(head_pan, tilt, roll, pitch)
        grid = self._grid(view)
        reduced = np.where(grid.valid, reduced, 0).astype(np.uint8)
        src = Source(reduced, grid.valid, grid.to_pixels, float(grid.config.step))
        return self._run(view, grid, reduced, src, on_grid=True)

    def _run(self, view: CameraView, grid: ScanGrid, reduced: np.ndarray, src: Source, on_grid: bool) -> Percepts:
        cfg = self.config
        scan = self.robot_detector.detect(reduced, grid, view)
        regions = find_regions(src.classes)
        ball = detect_ball(src, regions, view, self.field, cfg.ball)
        beacons, used = detect_beacons(src, regions, view, self.field, cfg.beacons)
        goals = detect_goals(src, regions, view, self.field, cfg.goals, used)
        horizon = scan.horizon if scan.horizon >= 0 else grid.us.shape[0]
        boxes = [(b.col0, b.col1, b.row1) for b in scan.boxes]

        def keep(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
            if on_grid:
                gr, gc = rows, cols
            else:
                gr, gc = grid.from_pixels(cols, rows)
            ok = gr >= horizon
            for c0, c1, r1 in boxes:
                ok &= ~((gc >= c0 - 0.5) & (gc <= c1 + 0.5) & (gr <= r1))
            return ok

        lines = detect_line_points(src, view, cfg.lines, keep)
        self.last = VisionDebug(view, grid, reduced, scan, regions)
        robots = np.zeros((len(scan.boxes), 3))
        for i, b in enumerate(scan.boxes):
            robots[i] = (b.distance, b.bearing, b.team)
        marks = beacons + goals
        landmarks = np.zeros((len(marks), 3))
        if marks:
            d, br = _polar(np.stack([p for _, p in marks]))
            landmarks[:, 0] = [i for i, _ in marks]
            landmarks[:, 1] = d
            landmarks[:, 2] = br
        ball_pc = None
        if ball is not None:
            d, br = _polar(ball)
            ball_pc = (float(d[0]), float(br[0]))
        return Percepts(ball=ball_pc, robots=robots, landmarks=landmarks, line_points=lines,
                        head_pan=float(view.pan))


def _check_image(image: np.ndarray, shape: tuple[int, int]) -> None:
    if not isinstance(image, np.ndarray):
        # ValueError, not TypeError: every bad image is a ValueError to callers (the env contract).
        raise ValueError(f"segmented image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ValueError(f"segmented image must have dtype uint8, got {image.dtype}")
    if image.shape != tuple(shape):
        raise ValueError(f"segmented image must have shape {tuple(shape)}, got {image.shape}")
    if image.size and int(image.max()) >= N_COLOURS:
        raise ValueError(f"segmented image holds class {int(image.max())}; classes are 0..{N_COLOURS - 1}")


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
