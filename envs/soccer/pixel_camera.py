"""Pixel vision in the env: every robot's segmented image, and the CMDash'07 detectors run on it.

Each frame builds the 3D scene once (:mod:`envs.soccer.imaging`), renders each camera's scan grid
(the only pixels the detectors read), and runs each robot's
:class:`~cmdash_team.vision.detector.VisionDetector` on its own grid, all in one compiled call
(:func:`~cmdash_team.vision.detector.detect_grids`). The camera rocks with the
walk (roll and pitch wobble, by walking speed); the robot's detector is given the same posture,
as the real robot knows it from its joints. The detectors reuse the renderer's scan grids (their
valid masks) rather than computing them again; each detector takes them only when its own view's rotation
gives exactly the same grid (:func:`~cmdash_team.vision.grid.view_grid`). The result is packed into the same
:class:`~envs.soccer.geometric_camera.FrameDetections` as the geometric camera's, so observations,
rendering and the stacks do not care which camera made them; the stacks get the detector's full
percepts (``FrameDetections.source``), and the packing is done when its arrays are first read
(:class:`PixelDetections`: the belief observations never read them).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cmdash_team.camera import Camera, walk_wobble
from cmdash_team.field import FieldSpec
from cmdash_team.robot import RobotSpec
from cmdash_team.vision.detector import GridPercepts, VisionConfig, VisionDetector, detect_grid_rows
from cmdash_team.vision.grid import OfferedGrids
from cmdash_team.vision.percepts import Percepts
from envs.soccer.geometric_camera import FrameDetections
from envs.soccer.imaging import Imager, ImagingConfig


class PixelCamera:
    """Segmented images and CMDash detections for all robots of a match.

    Args:
        n: Number of robots.
        team: ``(n,)`` team of each robot (0 red, 1 blue): the uniform colours.
        field: The field map.
        robot: The robot spec.
        imaging: Renderer parameters (noise, YUV lighting, backend).
        vision: Detector thresholds.
        max_line_points: Line points kept per robot in the packed arrays (the stacks get all).
    """

    def __init__(self, n: int, team: np.ndarray, field: FieldSpec, robot: RobotSpec, imaging: ImagingConfig,
                 vision: VisionConfig, max_line_points: int) -> None:
        self.n = n
        self.team = np.asarray(team)
        self.imager = Imager(n, imaging, field, robot)
        camera = Camera()  # the detectors' camera model (one shared, immutable)
        self.detectors = [VisionDetector(camera=camera, config=vision, field_spec=field) for _ in range(n)]
        # The renderer's grids are the detectors' when both use the same camera and grid shape;
        # they are then built with the detectors' config objects (equal values, same pixels).
        self._offer_grids = imaging.camera == camera.config and imaging.grid == vision.grid
        self._grid_args = (camera.config, vision.grid)
        self.camera = imaging.camera
        self.robot = robot
        self.n_landmarks = len(field.landmarks)
        self._phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        self._ball = np.zeros((n, 3))
        self._robots = np.zeros((n, n, 4))
        self._lms = np.zeros((n, self.n_landmarks, 3))
        self._lines = np.zeros((n, max_line_points, 3))
        self._unpacked: GridPercepts | None = None  # the last frame's percepts, until packed
        self.scene = None

    def observe(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray,
                rng: np.random.Generator, time: float, walk_fraction: np.ndarray) -> FrameDetections:
        """Render every active robot's scan grid and detect in it."""
        roll, pitch = walk_wobble(self.camera, time, walk_fraction, self._phase)
        self.scene = self.imager.scene(poses, self.team, head_pan, active, ball, rolls=roll, pitches=pitch)
        images = self.imager.render_grids(self.scene, rng)
        offered = None
        if self._offer_grids:
            # The valid masks of the grids render_grids just sampled (the Imager's buffer).
            offered = OfferedGrids(*self._grid_args, self.scene.rotations, self.imager.grid_inside_buffer)
        pans = np.asarray(head_pan, dtype=np.float64)
        found = detect_grid_rows(self.detectors, images, pans, rolls=roll, pitches=pitch, active=active,
                                 offered=offered)
        self._unpacked = found
        return PixelDetections(self, pans.copy(), found.percepts)

    def render_scene(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray) -> None:
        """Build this frame's scene without detecting (for image observations and display)."""
        self.scene = self.imager.scene(poses, self.team, head_pan, active, ball)

    def images(self, rng: np.random.Generator | None) -> np.ndarray:
        """Full ``(n, H, W)`` segmented images of this frame's scene (a reused buffer)."""
        return self.imager.render_images(self.scene, rng)

    def image(self, i: int) -> np.ndarray:
        """A noise-free full image of robot ``i``'s camera, for display."""
        return self.imager.render_image(self.scene, i)

    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(ball, robots, landmarks, lines)``: the packed arrays of the last frame (the camera's
        buffers, which :class:`PixelDetections` read), packed now if they were not yet."""
        if self._unpacked is not None:
            self._pack(self._unpacked)
            self._unpacked = None
        return self._ball, self._robots, self._lms, self._lines

    def _pack(self, found: GridPercepts) -> None:
        """Write the frame's percepts into the fixed-size arrays the observations read (one
        compiled call for all robots, from the percepts' rows: :func:`_pack_frames`)."""
        _pack_frames(found.counts, found.robots, found.landmarks, found.lines, self._ball, self._robots, self._lms,
                     self._lines)


class PixelDetections(FrameDetections):
    """:class:`~envs.soccer.geometric_camera.FrameDetections` of a :class:`PixelCamera` frame,
    whose packed arrays are written when first read (:meth:`PixelCamera.packed`): the stacks read
    the percepts (``source``), and only the detections observations the arrays. As with every
    camera's frame, the arrays are the camera's buffers and hold its last frame's detections.

    Args:
        camera: The camera that made the frame. head_pan: ``(n,)`` head pans. source: The percepts.
    """

    def __init__(self, camera: PixelCamera, head_pan: np.ndarray, source: list[Percepts]) -> None:
        self._camera = camera
        self.head_pan = head_pan
        self.source = source

    @property
    def ball(self) -> np.ndarray:
        """``(n, 3)`` rows ``seen, distance, bearing``."""
        return self._camera.packed()[0]

    @property
    def robots(self) -> np.ndarray:
        """``(n, n, 4)`` robot slots ``seen, distance, bearing, reported_team`` (the detector's order)."""
        return self._camera.packed()[1]

    @property
    def landmarks(self) -> np.ndarray:
        """``(n, L, 3)`` rows ``seen, distance, bearing`` per landmark id."""
        return self._camera.packed()[2]

    @property
    def lines(self) -> np.ndarray:
        """``(n, P, 3)`` rows ``present, x, y`` of robot-frame field-line points."""
        return self._camera.packed()[3]


@njit(cache=True)
def _pack_frames(counts, robots, landmarks, lines, out_ball, out_robots, out_lms,
                 out_lines):  # pragma: no cover - compiled
    """:func:`_pack_row` of every frame of a :class:`~cmdash_team.vision.detector.GridPercepts`
    (its ``counts`` and rows): frame ``i``'s ball is its first row when seen, then come its robots
    and its landmarks, and its line points."""
    m = 0
    k = 0
    for i in range(counts.shape[0]):
        seen, n_robots, n_marks, n_lines = counts[i, 0], counts[i, 1], counts[i, 2], counts[i, 3]
        distance = bearing = 0.0
        if seen:
            distance, bearing = robots[m, 0], robots[m, 1]
            m += 1
        marks = m + n_robots
        _pack_row(i, seen != 0, distance, bearing, robots[m:marks], landmarks[marks:marks + n_marks],
                  lines[k:k + n_lines], out_ball, out_robots, out_lms, out_lines)
        m = marks + n_marks
        k += n_lines


@njit(cache=True)
def _pack_row(i, seen, distance, bearing, robots, landmarks, lines, out_ball, out_robots, out_lms,
              out_lines):  # pragma: no cover - compiled
    """Overwrite row ``i`` of the packed arrays with one robot's percepts.

    Ball: ``(1, distance, bearing)`` when ``seen``. Robots: the first ``out_robots.shape[1]``
    detections in order, each ``(1, distance, bearing, team)``. Landmarks: one row per id,
    ``(1, distance, bearing)`` of its nearest sighting (the first of equally near ones). Lines:
    ``m = min(P, len)`` points at ``int(k * (len - 1) / max(m - 1, 1))`` for ``k < m - 1`` and the
    last point, i.e. ``np.linspace(0, len - 1, m).astype(int)``, each ``(1, x, y)``.
    Rows and slots not written are zero.
    """
    out_ball[i, :] = 0.0
    if seen:
        out_ball[i, 0] = 1.0
        out_ball[i, 1] = distance
        out_ball[i, 2] = bearing
    out_robots[i] = 0.0
    for j in range(min(robots.shape[0], out_robots.shape[1])):
        out_robots[i, j, 0] = 1.0
        for k in range(3):
            out_robots[i, j, k + 1] = robots[j, k]
    out_lms[i] = 0.0
    for j in range(landmarks.shape[0]):
        lid = int(landmarks[j, 0])
        if lid < 0 or lid >= out_lms.shape[1]:
            raise IndexError("landmark id out of range")
        d = landmarks[j, 1]
        if out_lms[i, lid, 0] == 0.0 or d < out_lms[i, lid, 1]:
            out_lms[i, lid, 0] = 1.0
            out_lms[i, lid, 1] = d
            out_lms[i, lid, 2] = landmarks[j, 2]
    out_lines[i] = 0.0
    n = lines.shape[0]
    if n:
        m = min(out_lines.shape[1], n)
        scale = (n - 1) / max(m - 1, 1)
        for k in range(m):
            j = n - 1 if k == m - 1 else int(float(k) * scale)
            out_lines[i, k, 0] = 1.0
            out_lines[i, k, 1] = lines[j, 0]
            out_lines[i, k, 2] = lines[j, 1]
