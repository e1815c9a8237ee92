"""The detector's scan grid: the image reduced by sampling along lines parallel to the horizon.

CMDash'07 reduces the 208 x 160 segmented image by four before looking for robots, sampling along
grid lines parallel to the image horizon, so that a column of the reduced image is a vertical
line of the world even when the walk rolls the camera. The grid is centred on the image centre;
its rows run along the horizon direction and its columns along the horizon's downward normal,
``step`` pixels apart. Samples that fall outside the image are marked invalid (``u = v = -1``).

The renderer in ``envs`` uses the same grid to synthesize only these pixels (its fast path), and
the detector reads the same pixels out of a full image, so both see identical samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmdash_team.camera import CameraConfig, CameraView


@dataclass(frozen=True)
class ScanGridConfig:
    """Shape of the reduced image.

    Attributes:
        step: Spacing of the grid lines (pixels); the report reduces the image by 4.
        max_roll: Largest image-horizon angle the grid covers without losing image corners (rad);
            it fixes the grid's size so that buffers can be preallocated.
    """

    step: int = 4
    max_roll: float = math.radians(12.0)

    def shape(self, camera: CameraConfig) -> tuple[int, int]:
        """``(rows, cols)`` of the reduced image for a camera."""
        c, s = math.cos(self.max_roll), math.sin(self.max_roll)
        w, h = camera.image_width, camera.image_height
        cols = math.ceil((w * c + h * s) / self.step) + 1
        rows = math.ceil((w * s + h * c) / self.step) + 1
        return rows, cols


def horizon_axes(config: CameraConfig, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image directions along the horizon and down its normal for camera rotations.

    Args:
        config: Camera intrinsics.
        rotations: ``(..., 3, 3)`` camera rotations (robot or field frame; only the vertical row
            matters, and it is the same in both).

    Returns:
        ``(along, down)``: ``(..., 2)`` unit image vectors ``(du, dv)``; ``along`` points left to
        right, ``down`` towards the ground. A camera looking straight up or down gets the image
        axes.
    """
    r = np.asarray(rotations, dtype=np.float64)
    gu = -r[..., 2, 1] / config.fx
    gv = -r[..., 2, 2] / config.fy
    norm = np.hypot(gu, gv)
    ok = norm > 1e-12
    safe = np.where(ok, norm, 1.0)
    down = np.stack([np.where(ok, -gu / safe, 0.0), np.where(ok, -gv / safe, 1.0)], axis=-1)
    # along is down turned back by 90 deg on screen, so it points left to right for an upright
    # camera; an upside-down camera keeps "down" towards the ground and lets along reverse.
    along = np.stack([down[..., 1], -down[..., 0]], axis=-1)
    return along, down


def grid_points(config: CameraConfig, grid: ScanGridConfig, along: np.ndarray, down: np.ndarray,
                rows: np.ndarray | float, cols: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous image coordinates of (possibly fractional) grid coordinates.

    Args:
        config: Camera intrinsics. grid: Grid shape.
        along: ``(2,)`` horizon direction. down: ``(2,)`` downward normal.
        rows: Grid rows. cols: Grid columns.

    Returns:
        ``(u, v)`` pixel coordinates.
    """
    gr, gc = grid.shape(config)
    r = (np.asarray(rows, dtype=np.float64) - (gr - 1) / 2.0) * grid.step
    c = (np.asarray(cols, dtype=np.float64) - (gc - 1) / 2.0) * grid.step
    u = config.cx + c * along[0] + r * down[0]
    v = config.cy + c * along[1] + r * down[1]
    return u, v


def grid_pixels(config: CameraConfig, grid: ScanGridConfig,
                rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixels of the scan grid for many cameras.

    Args:
        config: Camera intrinsics. grid: Grid shape.
        rotations: ``(n, 3, 3)`` camera rotations.

    Returns:
        ``(us, vs)``: ``(n, rows, cols)`` int32 pixel columns and rows; ``-1`` outside the image.
    """
    rot = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    along, down = horizon_axes(config, rot)
    gr, gc = grid.shape(config)
    r = ((np.arange(gr) - (gr - 1) / 2.0) * grid.step)[None, :, None]
    c = ((np.arange(gc) - (gc - 1) / 2.0) * grid.step)[None, None, :]
    u = config.cx + c * along[:, 0, None, None] + r * down[:, 0, None, None]
    v = config.cy + c * along[:, 1, None, None] + r * down[:, 1, None, None]
    ui = np.rint(u).astype(np.int32)
    vi = np.rint(v).astype(np.int32)
    ok = (ui >= 0) & (ui < config.image_width) & (vi >= 0) & (vi < config.image_height)
    ui[~ok] = -1
    vi[~ok] = -1
    return ui, vi


@dataclass(frozen=True)
class ScanGrid:
    """The scan grid of one camera view.

    Attributes:
        config: Grid shape. camera: Camera intrinsics.
        along: Horizon direction in the image. down: Downward normal in the image.
        us: ``(rows, cols)`` pixel columns (-1 = outside the image). vs: Pixel rows.
    """

    config: ScanGridConfig
    camera: CameraConfig
    along: np.ndarray
    down: np.ndarray
    us: np.ndarray
    vs: np.ndarray

    @classmethod
    def for_view(cls, view: CameraView, config: ScanGridConfig | None = None) -> ScanGrid:
        """The grid of a camera view."""
        config = config or ScanGridConfig()
        along, down = horizon_axes(view.config, view.rotation)
        us, vs = grid_pixels(view.config, config, view.rotation[None])
        return cls(config, view.config, along, down, us[0], vs[0])

    def __post_init__(self) -> None:
        object.__setattr__(self, "_valid", np.ascontiguousarray(self.us >= 0))

    @property
    def valid(self) -> np.ndarray:
        """``(rows, cols)`` mask of samples inside the image."""
        return self._valid

    def sample(self, image: np.ndarray, fill: int = 0) -> np.ndarray:
        """Read the grid's pixels out of a full image; samples outside the image get ``fill``."""
        out = np.full(self.us.shape, fill, dtype=image.dtype)
        ok = self.valid
        out[ok] = image[self.vs[ok], self.us[ok]]
        return out

    def to_pixels(self, rows: np.ndarray | float, cols: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous pixel coordinates of fractional grid coordinates."""
        return grid_points(self.camera, self.config, self.along, self.down, rows, cols)

    def from_pixels(self, u: np.ndarray | float, v: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Fractional grid ``(rows, cols)`` of continuous pixel coordinates (inverse of
        :meth:`to_pixels`; the grid axes are orthonormal, so it is a projection)."""
        gr, gc = self.config.shape(self.camera)
        du = np.asarray(u, dtype=np.float64) - self.camera.cx
        dv = np.asarray(v, dtype=np.float64) - self.camera.cy
        cols = (du * self.along[0] + dv * self.along[1]) / self.config.step + (gc - 1) / 2.0
        rows = (du * self.down[0] + dv * self.down[1]) / self.config.step + (gr - 1) / 2.0
        return rows, cols
