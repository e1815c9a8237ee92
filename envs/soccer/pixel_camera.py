"""Pixel vision in the env: every robot's segmented image, and the CMDash'07 detectors run on it.

Each frame builds the 3D scene once (:mod:`envs.soccer.imaging`), renders each camera's scan grid
(the only pixels the detectors read), and runs each robot's
:class:`~cmdash_team.vision.detector.VisionDetector` on its own grid. The camera rocks with the
walk (roll and pitch wobble, by walking speed); the robot's detector is given the same posture,
as the real robot knows it from its joints. The result is packed into the same
:class:`~envs.soccer.geometric_camera.FrameDetections` as the geometric camera's, so observations,
rendering and the stacks do not care which camera made them; the stacks get the detector's full
percepts (``FrameDetections.source``).
"""

from __future__ import annotations

import numpy as np

from cmdash_team.camera import walk_wobble
from cmdash_team.field import FieldSpec
from cmdash_team.robot import RobotSpec
from cmdash_team.vision.detector import VisionConfig, VisionDetector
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
        self.detectors = [VisionDetector(config=vision, field_spec=field) for _ in range(n)]
        self.camera = imaging.camera
        self.robot = robot
        self.n_landmarks = len(field.landmarks)
        self._phase = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        self._ball = np.zeros((n, 3))
        self._robots = np.zeros((n, n, 4))
        self._lms = np.zeros((n, self.n_landmarks, 3))
        self._lines = np.zeros((n, max_line_points, 3))
        self._ramp = np.arange(max_line_points, dtype=np.float64)
        self.scene = None

    def observe(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray,
                rng: np.random.Generator, time: float, walk_fraction: np.ndarray) -> FrameDetections:
        """Render every active robot's scan grid and detect in it."""
        roll, pitch = walk_wobble(self.camera, time, walk_fraction, self._phase)
        self.scene = self.imager.scene(poses, self.team, head_pan, active, ball, rolls=roll, pitches=pitch)
        grids = self.imager.render_grids(self.scene, rng)
        percepts: list[Percepts] = []
        for i in range(self.n):
            if active[i]:
                percepts.append(self.detectors[i].detect_grid(grids[i], float(head_pan[i]), roll=float(roll[i]),
                                                              pitch=float(pitch[i])))
            else:
                percepts.append(Percepts(head_pan=float(head_pan[i])))
        self._pack(percepts)
        return FrameDetections(ball=self._ball, robots=self._robots, landmarks=self._lms, lines=self._lines,
                               head_pan=np.array(head_pan, dtype=np.float64), source=percepts)

    def render_scene(self, poses: np.ndarray, head_pan: np.ndarray, active: np.ndarray, ball: np.ndarray) -> None:
        """Build this frame's scene without detecting (for image observations and display)."""
        self.scene = self.imager.scene(poses, self.team, head_pan, active, ball)

    def images(self, rng: np.random.Generator | None) -> np.ndarray:
        """Full ``(n, H, W)`` segmented images of this frame's scene (a reused buffer)."""
        return self.imager.render_images(self.scene, rng)

    def image(self, i: int) -> np.ndarray:
        """A noise-free full image of robot ``i``'s camera, for display."""
        return self.imager.render_image(self.scene, i)

    def _pack(self, percepts: list[Percepts]) -> None:
        """Write percepts into the fixed-size arrays the observations read."""
        self._ball.fill(0.0)
        self._robots.fill(0.0)
        self._lms.fill(0.0)
        self._lines.fill(0.0)
        n, P = self.n, self._lines.shape[1]
        for i, p in enumerate(percepts):
            if p.ball is not None:
                self._ball[i] = (1.0, p.ball[0], p.ball[1])
            r = p.robots[: n]
            if len(r):
                self._robots[i, : len(r), 0] = 1.0
                self._robots[i, : len(r), 1:] = r
            # One row per landmark id; the nearest sighting wins if an id is reported twice.
            if len(p.landmarks):
                for lid, d, b in p.landmarks[np.argsort(-p.landmarks[:, 1])].tolist():
                    self._lms[i, int(lid)] = (1.0, d, b)
            lp = p.line_points
            if len(lp):
                m = min(P, len(lp))
                # m evenly spaced indices from 0 to len - 1: np.linspace(0, len - 1, m).astype(int)
                # written out (the same floats), without linspace's overhead.
                pick = (self._ramp[:m] * ((len(lp) - 1) / max(m - 1, 1))).astype(np.intp)
                pick[-1] = len(lp) - 1
                self._lines[i, :m, 0] = 1.0
                self._lines[i, :m, 1:] = lp[pick]
