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
from typing import NamedTuple

import numpy as np
from numba import njit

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
    lead = r.shape[:-2]
    flat = np.ascontiguousarray(r.reshape(-1, 3, 3))
    along = np.empty((len(flat), 2))
    down = np.empty((len(flat), 2))
    axes_kernel(flat, config.fx, config.fy, along, down)
    return along.reshape(lead + (2,)), down.reshape(lead + (2,))


@njit(cache=True)
def axes_kernel(rot, fx, fy, along, down):  # pragma: no cover - compiled
    """Write :func:`horizon_axes`' unit vectors for ``(n, 3, 3)`` rotations into ``along`` and
    ``down`` (each ``(n, 2)``); ``fx, fy`` are the focal lengths in pixels."""
    for i in range(rot.shape[0]):
        gu = -rot[i, 2, 1] / fx
        gv = -rot[i, 2, 2] / fy
        norm = math.hypot(gu, gv)
        if norm > 1e-12:
            down[i, 0] = -gu / norm
            down[i, 1] = -gv / norm
        else:
            down[i, 0] = 0.0
            down[i, 1] = 1.0
        # along is down turned back by 90 deg on screen, so it points left to right for an upright
        # camera; an upside-down camera keeps "down" towards the ground and lets along reverse.
        along[i, 0] = down[i, 1]
        along[i, 1] = -down[i, 0]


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


@njit(cache=True)
def grid_pixels_kernel(along, down, cx, cy, step, width, height, us, vs, inside):  # pragma: no cover - compiled
    """Fill ``us, vs`` (``(n, rows, cols)`` int32) with the rounded grid pixels of ``n`` cameras,
    and ``inside`` (``(n, rows, cols)`` bool) with which of them lie in the image (``us >= 0``).

    A sample is ``rint(cx + c * along + r * down)`` per coordinate (column offset ``c``, row
    offset ``r``); the sum's first part depends on the column only and is worked out once per
    column (the same operations in the same order).
    """
    n, gr, gc = us.shape
    col_u = np.empty(gc)
    col_v = np.empty(gc)
    for i in range(n):
        for b in range(gc):
            c = (b - (gc - 1) / 2.0) * step
            col_u[b] = cx + c * along[i, 0]
            col_v[b] = cy + c * along[i, 1]
        for a in range(gr):
            r = (a - (gr - 1) / 2.0) * step
            ru = r * down[i, 0]
            rv = r * down[i, 1]
            for b in range(gc):
                u = np.rint(col_u[b] + ru)
                v = np.rint(col_v[b] + rv)
                if u >= 0 and u < width and v >= 0 and v < height:
                    us[i, a, b] = np.int32(u)
                    vs[i, a, b] = np.int32(v)
                    inside[i, a, b] = True
                else:
                    us[i, a, b] = -1
                    vs[i, a, b] = -1
                    inside[i, a, b] = False


def grid_pixels(config: CameraConfig, grid: ScanGridConfig, rotations: np.ndarray,
                out: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Integer pixels of the scan grid for many cameras (compiled; the renderer's grid fast path
    and the detector both use it, so they sample the same pixels).

    Args:
        config: Camera intrinsics. grid: Grid shape.
        rotations: ``(n, 3, 3)`` camera rotations.
        out: Optional ``(us, vs)`` int32 ``(n, rows, cols)`` buffers to fill.

    Returns:
        ``(us, vs)``: ``(n, rows, cols)`` int32 pixel columns and rows (grid coordinates rounded
        half to even); ``-1`` outside the image.
    """
    rot = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    along, down = horizon_axes(config, rot)
    return _axes_to_pixels(config, grid, along.reshape(-1, 2), down.reshape(-1, 2), out)


def _vertical(rotation: np.ndarray) -> tuple[float, float]:
    """The rotation entries ``(r21, r22)`` that fix a view's scan grid (:attr:`ScanGrid.vertical`)."""
    return float(rotation[2, 1]), float(rotation[2, 2])


def _axes_to_pixels(config: CameraConfig, grid: ScanGridConfig, along: np.ndarray, down: np.ndarray,
                    out: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray]:
    shape = (len(along),) + grid.shape(config)
    if out is None:
        us, vs = np.empty(shape, dtype=np.int32), np.empty(shape, dtype=np.int32)
    else:
        us, vs = out
        if us.shape != shape or vs.shape != shape or us.dtype != np.int32 or vs.dtype != np.int32:
            raise ValueError(f"grid pixel buffers must be int32 of shape {shape}, got {us.shape} {us.dtype}, "
                             f"{vs.shape} {vs.dtype}")
    grid_pixels_kernel(np.ascontiguousarray(along), np.ascontiguousarray(down), config.cx, config.cy,
                        float(grid.step), config.image_width, config.image_height, us, vs,
                        np.empty(shape, dtype=np.bool_))
    return us, vs


@njit(cache=True)
def axes_to_pixel(axes, row, col):  # pragma: no cover - compiled
    """Pixel ``(u, v)`` of fractional grid coordinates ``(row, col)``, given a grid's
    :attr:`ScanGrid.axes`: :meth:`ScanGrid.to_pixels` of one sample, for compiled callers."""
    r = (row - axes[2]) * axes[4]
    c = (col - axes[3]) * axes[4]
    return axes[0] + c * axes[5] + r * axes[7], axes[1] + c * axes[6] + r * axes[8]


@njit(cache=True)
def axes_from_pixel(axes, u, v):  # pragma: no cover - compiled
    """Fractional grid ``(row, col)`` of pixel ``(u, v)`` (:meth:`ScanGrid.from_pixels` of one
    point; the axes are orthonormal, so it is a projection)."""
    du = u - axes[0]
    dv = v - axes[1]
    return (du * axes[7] + dv * axes[8]) / axes[4] + axes[2], (du * axes[5] + dv * axes[6]) / axes[4] + axes[3]


class OfferedGrids(NamedTuple):
    """Scan grids a caller already has for many cameras (the renderer's), for :func:`view_grid`
    to reuse.

    Attributes:
        camera: Camera intrinsics. config: Grid shape. (Those the grids were made with.)
        rotations: ``(n, 3, 3)`` camera rotations they were made for (any frame: only the
            vertical row matters).
        valid: ``(n, rows, cols)`` bool: which samples lie in the image (the grids'
            :attr:`ScanGrid.valid` masks, ``us >= 0`` of :func:`grid_pixels`' columns; the
            renderer's compiled fast path writes them as it makes the pixels).
    """

    camera: CameraConfig
    config: ScanGridConfig
    rotations: np.ndarray
    valid: np.ndarray


@njit(cache=True)
def _axes_vector(cx, cy, rows, cols, step, along, down, out):  # pragma: no cover - compiled
    """Write the :attr:`ScanGrid.axes` of a ``rows x cols`` grid with these directions to ``out``."""
    out[0] = cx
    out[1] = cy
    out[2] = (rows - 1) / 2.0
    out[3] = (cols - 1) / 2.0
    out[4] = step
    out[5] = along[0]
    out[6] = along[1]
    out[7] = down[0]
    out[8] = down[1]


@njit(cache=True)
def view_grid(rot, fx, fy, cx, cy, width, height, step, offered_rot, axes, valid):  # pragma: no cover - compiled
    """The scan grid of one camera rotation for compiled callers, as :meth:`ScanGrid.for_view`
    makes it: its :attr:`ScanGrid.axes` into ``axes``, and whether it is the grid offered for a
    camera of rotation ``offered_rot`` (a rotation with exactly this one's vertical entries,
    :attr:`ScanGrid.vertical`, has this grid): returns ``True`` then, so that the offered grid's
    :attr:`ScanGrid.valid` mask is this one's; otherwise the grid's pixels are worked out, its
    ``(rows, cols)`` mask (which samples lie in the image) is written into ``valid`` and
    ``False`` is returned."""
    rows, cols = valid.shape
    along = np.empty((1, 2))
    down = np.empty((1, 2))
    axes_kernel(rot.reshape(1, 3, 3), fx, fy, along, down)
    _axes_vector(cx, cy, rows, cols, step, along[0], down[0], axes)
    if offered_rot[2, 1] == rot[2, 1] and offered_rot[2, 2] == rot[2, 2]:
        return True
    us3 = np.empty((1, rows, cols), dtype=np.int32)
    vs3 = np.empty((1, rows, cols), dtype=np.int32)
    grid_pixels_kernel(along, down, cx, cy, step, width, height, us3, vs3, valid.reshape((1, rows, cols)))
    return False


@dataclass(frozen=True)
class ScanGrid:
    """The scan grid of one camera view.

    Attributes:
        config: Grid shape. camera: Camera intrinsics.
        along: Horizon direction in the image. down: Downward normal in the image.
        us: ``(rows, cols)`` pixel columns (-1 = outside the image). vs: Pixel rows.
        vertical: The entries ``(r21, r22)`` of the camera rotation the grid was made for, or
            ``None`` when not known. With the intrinsics they alone fix ``along`` and ``down``
            (:func:`horizon_axes` reads nothing else of the rotation), and with the grid shape
            the pixels, so a view of the same camera whose rotation has exactly these entries
            has exactly this grid.
    """

    config: ScanGridConfig
    camera: CameraConfig
    along: np.ndarray
    down: np.ndarray
    us: np.ndarray
    vs: np.ndarray
    vertical: tuple[float, float] | None = None

    @classmethod
    def for_view(cls, view: CameraView, config: ScanGridConfig | None = None) -> ScanGrid:
        """The grid of a camera view."""
        config = config or ScanGridConfig()
        along, down = horizon_axes(view.config, view.rotation)
        us, vs = _axes_to_pixels(view.config, config, along[None], down[None], None)
        return cls(config, view.config, along, down, us[0], vs[0], _vertical(view.rotation))

    @classmethod
    def for_cameras(cls, camera: CameraConfig, config: ScanGridConfig, rotations: np.ndarray,
                    pixels: tuple[np.ndarray, np.ndarray] | None = None) -> list[ScanGrid]:
        """The grids of many cameras at once (one call of each kernel for all of them).

        Args:
            camera: Camera intrinsics. config: Grid shape.
            rotations: ``(n, 3, 3)`` camera rotations (robot or field frame: only the vertical
                row matters).
            pixels: ``(us, vs)`` that :func:`grid_pixels` already gave for these intrinsics,
                grid and rotations (the renderer's), to reuse instead of computing them again.
                They are copied, so the grids stay valid when the caller's buffers are refilled.

        Returns:
            ``n`` grids, equal to :meth:`for_view` of views with these rotations.
        """
        rot = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
        along, down = horizon_axes(camera, rot)
        if pixels is None:
            us, vs = _axes_to_pixels(camera, config, along, down, None)
        else:
            shape = (len(rot), *config.shape(camera))
            us, vs = (np.array(a, dtype=np.int32, order="C") for a in pixels)
            if us.shape != shape or vs.shape != shape:
                raise ValueError(f"grid pixels must have shape {shape}, got {us.shape} and {vs.shape}")
        valid = us >= 0
        grids = []
        for i, (r21, r22) in enumerate(rot[:, 2, 1:].tolist()):
            # The fields (and the valid mask, known already) set as __init__ would, without its
            # frozen per-field setattr calls: this runs for every camera every frame.
            grid = object.__new__(cls)
            grid.__dict__.update(config=config, camera=camera, along=along[i], down=down[i], us=us[i], vs=vs[i],
                                 vertical=(r21, r22), _valid=valid[i])
            grids.append(grid)
        return grids

    @property
    def valid(self) -> np.ndarray:
        """``(rows, cols)`` mask of samples inside the image (C-contiguous)."""
        v = self.__dict__.get("_valid")
        if v is None:
            v = np.ascontiguousarray(self.us >= 0)
            object.__setattr__(self, "_valid", v)
        return v

    @property
    def axes(self) -> np.ndarray:
        """The grid's pixel mapping as one read-only ``(9,)`` float64 vector for compiled code:
        ``cx, cy`` (the pixel of the grid centre), the centre's row and column, the step
        (pixels), the horizon direction ``(du, dv)`` and its downward normal ``(du, dv)``
        (see :func:`axes_to_pixel`)."""
        a = self.__dict__.get("_axes")
        if a is None:
            gr, gc = self.us.shape
            a = np.empty(9)
            _axes_vector(self.camera.cx, self.camera.cy, gr, gc, float(self.config.step), self.along, self.down, a)
            a.flags.writeable = False  # one compiled signature with the detectors' other read-only axes
            object.__setattr__(self, "_axes", a)
        return a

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
