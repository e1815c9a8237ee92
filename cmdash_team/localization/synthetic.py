"""Synthetic percepts from a known pose, for tests and benchmarks of localization without a simulator.

This is geometry only: which landmarks and line points fall inside the camera's horizontal
field of view and range, with Gaussian noise on what is reported. It is deliberately simpler than
the simulator's camera (no occlusion by robots, no false positives) so that localization tests
measure the filter, not the vision model.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from cmdash_team.field import FIELD, FieldSpec
from cmdash_team.robot import ERS7
from cmdash_team.vision.percepts import Percepts


@dataclass(frozen=True)
class SyntheticCamera:
    """Visibility and noise of the synthetic percepts (SI units).

    Attributes:
        fov: Horizontal field of view, centred on the head pan (rad).
        landmark_range: Landmarks farther than this are not seen (m).
        landmark_min_range: Landmarks nearer than this are not seen (too big for the image) (m).
        line_min_range: Nearest visible ground point (below the image's bottom edge) (m).
        line_max_range: Farthest line point detected (m).
        line_spacing: Spacing of candidate points along the painted lines (m).
        max_line_points: At most this many line points per frame (count).
        bearing_std: Std of a landmark bearing (rad).
        distance_rel_std: Std of a landmark distance as a fraction of it (1).
        line_point_std: Std of each line point's position, per axis (m).
        detection_prob: Probability that a visible landmark is reported (1).
    """

    fov: float = ERS7.fov_horizontal
    landmark_range: float = 4.5
    landmark_min_range: float = 0.15
    line_min_range: float = 0.2
    line_max_range: float = 1.5
    line_spacing: float = 0.05
    max_line_points: int = 20
    bearing_std: float = math.radians(3.0)
    distance_rel_std: float = 0.08
    line_point_std: float = 0.02
    detection_prob: float = 0.9


#: The default synthetic camera.
DEFAULT_CAMERA = SyntheticCamera()


@functools.lru_cache(maxsize=4)
def _line_samples(field: FieldSpec, spacing: float) -> np.ndarray:
    pts = []
    for x0, y0, x1, y1 in field.line_segments():
        k = max(int(math.hypot(x1 - x0, y1 - y0) / spacing), 1)
        t = (np.arange(k) + 0.5) / k
        pts.append(np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1))
    k = max(int(2 * math.pi * field.centre_circle_radius / spacing), 8)
    a = np.arange(k) * (2 * math.pi / k)
    pts.append(field.centre_circle_radius * np.stack([np.cos(a), np.sin(a)], axis=1))
    out = np.concatenate(pts)
    out.setflags(write=False)
    return out


def synthetic_percepts(
    pose: np.ndarray,
    rng: np.random.Generator,
    head_pan: float = 0.0,
    camera: SyntheticCamera = DEFAULT_CAMERA,
    field: FieldSpec = FIELD,
) -> Percepts:
    """What a robot at ``pose`` would detect, looking along ``head_pan``.

    Args:
        pose: True pose ``(x, y, theta)`` (m, m, rad).
        rng: Source of the detection and noise draws.
        head_pan: Head pan relative to the body (rad, + = left).
        camera: Visibility and noise model.
        field: The field map.

    Returns:
        Percepts with ``landmarks`` and ``line_points`` filled; no ball or robots.
    """
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    half = camera.fov / 2
    lm = field.landmark_positions()
    dx, dy = lm[:, 0] - x, lm[:, 1] - y
    d = np.hypot(dx, dy)
    b = np.arctan2(dy, dx) - th
    rel = (b - head_pan + np.pi) % (2 * np.pi) - np.pi
    seen = (np.abs(rel) < half) & (d < camera.landmark_range) & (d > camera.landmark_min_range)
    seen &= rng.random(len(d)) < camera.detection_prob
    ids = np.flatnonzero(seen)
    d_noisy = d[ids] * np.maximum(1.0 + camera.distance_rel_std * rng.standard_normal(len(ids)), 0.05)
    b_noisy = (b[ids] + camera.bearing_std * rng.standard_normal(len(ids)) + np.pi) % (2 * np.pi) - np.pi
    landmarks = np.stack([ids.astype(np.float64), d_noisy, b_noisy], axis=1) if len(ids) else np.zeros((0, 3))
    fp = _line_samples(field, camera.line_spacing)
    ex, ey = fp[:, 0] - x, fp[:, 1] - y
    rx, ry = c * ex + s * ey, -s * ex + c * ey
    r = np.hypot(rx, ry)
    rel = (np.arctan2(ry, rx) - head_pan + np.pi) % (2 * np.pi) - np.pi
    vis = np.flatnonzero((np.abs(rel) < half) & (r > camera.line_min_range) & (r < camera.line_max_range))
    if len(vis) > camera.max_line_points:
        vis = np.sort(rng.choice(vis, size=camera.max_line_points, replace=False))
    pts = np.stack([rx[vis], ry[vis]], axis=1) + camera.line_point_std * rng.standard_normal((len(vis), 2))
    return Percepts(landmarks=landmarks, line_points=pts.reshape(-1, 2), head_pan=float(head_pan))
