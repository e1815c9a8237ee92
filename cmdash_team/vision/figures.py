"""The report's vision figures as RGB arrays: segmented image, reduced image, detected boxes.

* Figure 1: the segmented image (:func:`segmented_figure`);
* Figure 2: the reduced image after field-line removal, with the detected field horizon and each
  column's scanned length (:func:`reduced_figure`);
* Figure 3: the image with the detected robots' bounding boxes in their predicted team colour
  (:func:`boxes_figure`).

Arrays only (numpy); saving them is the caller's business (PIL, pygame).
"""

from __future__ import annotations

import numpy as np

from cmdash_team.vision.detector import VisionDebug, colourize
from cmdash_team.vision.percepts import TEAM_RED

HORIZON_RGB = (255, 0, 255)
RED_BOX_RGB = (255, 60, 60)
BLUE_BOX_RGB = (60, 120, 255)
LENGTH_RGB = (255, 255, 0)


def _draw_segment(rgb: np.ndarray, p0: tuple[float, float], p1: tuple[float, float], colour, width: int = 1) -> None:
    """Draw a straight segment (pixel coordinates ``(u, v)``) into an RGB array in place."""
    h, w = rgb.shape[:2]
    n = int(max(abs(p1[0] - p0[0]), abs(p1[1] - p0[1]))) * 2 + 2
    t = np.linspace(0.0, 1.0, n)
    u = np.rint(p0[0] + t * (p1[0] - p0[0])).astype(int)
    v = np.rint(p0[1] + t * (p1[1] - p0[1])).astype(int)
    for du in range(-(width // 2), width // 2 + 1):
        for dv in range(-(width // 2), width // 2 + 1):
            uu, vv = u + du, v + dv
            ok = (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
            rgb[vv[ok], uu[ok]] = colour


def segmented_figure(image: np.ndarray, scale: int = 2) -> np.ndarray:
    """Figure 1: the segmented image in display colours, enlarged ``scale`` times."""
    return np.kron(colourize(image), np.ones((scale, scale, 1), dtype=np.uint8))


def reduced_figure(debug: VisionDebug, scale: int = 8) -> np.ndarray:
    """Figure 2: the reduced image (rows parallel to the horizon) with the field horizon (a
    magenta row) and each kept column's length (yellow marks at the column's end)."""
    scan = debug.scan
    rgb = np.kron(colourize(scan.reduced), np.ones((scale, scale, 1), dtype=np.uint8))
    rgb[~np.kron(debug.grid.valid, np.ones((scale, scale), dtype=bool))] = (60, 60, 60)
    if scan.horizon >= 0:
        y = scan.horizon * scale
        rgb[y:y + max(scale // 4, 1), :] = HORIZON_RGB
    for c, (s, ln) in enumerate(zip(scan.starts.tolist(), scan.lengths.tolist())):
        if ln > 0:
            y = (s + ln) * scale
            rgb[max(y - 2, 0):y, c * scale:(c + 1) * scale] = LENGTH_RGB
    return rgb


def boxes_figure(image: np.ndarray, debug: VisionDebug, scale: int = 2) -> np.ndarray:
    """Figure 3: the image with each detected robot's box in its predicted team's colour."""
    rgb = segmented_figure(image, scale)
    grid = debug.grid
    for b in debug.scan.boxes:
        rows = np.array([b.row0 - 0.5, b.row0 - 0.5, b.row1 - 0.5, b.row1 - 0.5])
        cols = np.array([b.col0 - 0.5, b.col1 + 0.5, b.col1 + 0.5, b.col0 - 0.5])
        u, v = grid.to_pixels(rows, cols)
        pts = [((uu + 0.5) * scale, (vv + 0.5) * scale) for uu, vv in zip(u.tolist(), v.tolist())]
        colour = RED_BOX_RGB if b.team == TEAM_RED else BLUE_BOX_RGB
        for k in range(4):
            _draw_segment(rgb, pts[k], pts[(k + 1) % 4], colour, width=max(scale, 1))
    return rgb
