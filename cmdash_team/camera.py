"""Pinhole model of the ERS-7 head camera: pixel <-> ray <-> ground point, and the image horizon.

Frames (all right-handed, SI units):

* robot frame: origin at the body centre on the ground, +x ahead, +y left, +z up;
* camera frame: origin at the lens, axes ``forward`` (the optical axis), ``left`` and ``up``;
* image: continuous pixel coordinates ``(u, v)`` with the centre of pixel ``(col, row)`` at
  ``u = col, v = row``; ``u`` grows to the right and ``v`` downwards, as in the stored image.

The camera sits ``forward`` metres ahead of the body centre at ``height`` metres; the head pan
turns it about the vertical axis through the lens (the neck-to-lens offset of the real head is a
few centimetres and is folded into ``forward``). The head tilt plus a walk pitch wobble turn it
about its left axis, and a walk roll wobble about its optical axis. Every function is vectorized:
pixel arrays broadcast, and :func:`camera_frames` builds the cameras of many robots at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from cmdash_team.robot import ERS7, RobotSpec


@dataclass(frozen=True)
class CameraConfig:
    """Parameters of the head camera (SI units; defaults from ``RobotSpec`` / FACTS.md).

    Attributes:
        image_width: Image width (pixels).
        image_height: Image height (pixels).
        fov_horizontal: Horizontal field of view, edge to edge (rad).
        fov_vertical: Vertical field of view, edge to edge (rad).
        height: Height of the lens above the ground when standing (m, estimate).
        forward: Distance of the lens ahead of the body centre (m, estimate).
        tilt: Default head tilt of the optical axis (rad, negative = looking down).
        roll_amplitude: Amplitude of the walk's roll wobble of the camera (rad).
        pitch_amplitude: Amplitude of the walk's pitch wobble of the camera (rad).
        wobble_frequency: Step frequency of the walk that drives the wobble (Hz).
    """

    image_width: int = ERS7.image_width
    image_height: int = ERS7.image_height
    fov_horizontal: float = ERS7.fov_horizontal
    fov_vertical: float = ERS7.fov_vertical
    height: float = ERS7.camera_height
    forward: float = ERS7.camera_forward
    tilt: float = ERS7.camera_tilt
    roll_amplitude: float = math.radians(3.0)
    pitch_amplitude: float = math.radians(2.0)
    wobble_frequency: float = 2.0

    @classmethod
    def from_robot(cls, spec: RobotSpec, **overrides: float) -> CameraConfig:
        """Camera parameters taken from a robot spec, with optional overrides."""
        base = {
            "image_width": spec.image_width,
            "image_height": spec.image_height,
            "fov_horizontal": spec.fov_horizontal,
            "fov_vertical": spec.fov_vertical,
            "height": spec.camera_height,
            "forward": spec.camera_forward,
            "tilt": spec.camera_tilt,
        }
        base.update(overrides)
        return cls(**base)

    # -- intrinsics ---------------------------------------------------------------------------------
    @property
    def fx(self) -> float:
        """Horizontal focal length (pixels): half the width over tan of half the FOV."""
        return (self.image_width / 2.0) / math.tan(self.fov_horizontal / 2.0)

    @property
    def fy(self) -> float:
        """Vertical focal length (pixels)."""
        return (self.image_height / 2.0) / math.tan(self.fov_vertical / 2.0)

    @property
    def cx(self) -> float:
        """u of the optical axis (pixels): the middle between the two centre columns."""
        return (self.image_width - 1) / 2.0

    @property
    def cy(self) -> float:
        """v of the optical axis (pixels)."""
        return (self.image_height - 1) / 2.0

    @cached_property
    def intrinsics(self) -> tuple[float, float, float, float]:
        """``(fx, fy, cx, cy)`` as plain floats, worked out once per config (for the compiled
        kernels, which every view of this camera calls)."""
        return (self.fx, self.fy, self.cx, self.cy)

    @cached_property
    def lens(self) -> np.ndarray:
        """``(3,)`` read-only lens position in the robot frame (m): ``forward`` ahead of the body
        centre at ``height``, worked out once per config (read by the compiled kernels that pose
        many views at once; :meth:`Camera.lens_position` gives copies)."""
        lens = np.array((self.forward, 0.0, self.height))
        lens.flags.writeable = False
        return lens


def walk_wobble(config: CameraConfig, time: np.ndarray | float, walking: np.ndarray | float = 1.0,
                phase: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch wobble of the camera caused by the trot.

    The roll follows the step cycle and the pitch twice its frequency (each step dips the head),
    so the horizon rocks in the image as it does on the walking AIBO.

    Args:
        config: Camera parameters (amplitudes and step frequency).
        time: Simulated time (s).
        walking: Fraction of the full walk speed, 0 when standing (no wobble).
        phase: Per-robot phase offset (rad), so that robots do not rock in lockstep.

    Returns:
        ``(roll, pitch)`` in radians, broadcast over the inputs (numpy scalars when all inputs
        are scalars).
    """
    t = np.asarray(time, dtype=np.float64)
    amp = np.asarray(walking, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.float64)
    scale = 2.0 * math.pi * config.wobble_frequency
    shape = np.broadcast_shapes(t.shape, amp.shape, ph.shape)
    roll = np.empty(shape)
    pitch = np.empty(shape)
    _wobble_kernel(scale, _flat_or_one(t, shape), _flat_or_one(amp, shape), _flat_or_one(ph, shape),
                   config.roll_amplitude, config.pitch_amplitude, _flat_or_one(roll, shape), _flat_or_one(pitch, shape))
    return (roll, pitch) if shape else (roll[()], pitch[()])


def _flat_or_one(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``a`` flat: its one value for a scalar, else broadcast to ``shape`` (``_wobble_kernel``'s
    inputs and outputs; a 1-D array of ``shape`` is its own flat view)."""
    if a.shape == shape:
        return a if a.ndim == 1 else a.reshape(-1)
    return a.reshape(-1) if a.ndim == 0 else np.broadcast_to(a, shape).reshape(-1)


@njit(cache=True)
def _wobble_kernel(scale, time, walking, phase, roll_amplitude, pitch_amplitude, roll,
                   pitch):  # pragma: no cover - compiled
    """:func:`walk_wobble` of flat inputs (each of the outputs' length, or of length 1 for a
    scalar): the step angle ``scale * time + phase``, the walking fraction clipped to ``[0, 1]``
    as ``np.clip`` does (NaN and -0.0 pass through), each amplitude times it times the sine."""
    for i in range(roll.shape[0]):
        w = scale * time[i if time.shape[0] > 1 else 0] + phase[i if phase.shape[0] > 1 else 0]
        amp = walking[i if walking.shape[0] > 1 else 0]
        amp = 0.0 if amp < 0.0 else (1.0 if amp > 1.0 else amp)
        roll[i] = amp * roll_amplitude * math.sin(w)
        pitch[i] = amp * pitch_amplitude * math.sin(2.0 * w)


def rotation_matrices(yaw: np.ndarray | float, pitch: np.ndarray | float,
                      roll: np.ndarray | float) -> np.ndarray:
    """Rotations whose columns are the camera's forward, left and up axes.

    ``R = Rz(yaw) @ Ry(-pitch) @ Rx(roll)``: roll about the optical axis (positive lifts the left
    axis), then pitch about the left axis (positive looks up), then yaw about the vertical.

    Returns:
        ``(..., 3, 3)`` matrices mapping camera-frame vectors to the parent frame.
    """
    yaw, pitch, roll = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (yaw, pitch, roll)))
    out = np.empty(yaw.shape + (3, 3))
    _rotations_kernel(np.ascontiguousarray(yaw).reshape(-1), np.ascontiguousarray(pitch).reshape(-1),
                      np.ascontiguousarray(roll).reshape(-1), out.reshape(-1, 3, 3))
    return out


@njit(cache=True)
def rotation_into(yaw, pitch, roll, out, i):  # pragma: no cover - compiled
    """Write the :func:`rotation_matrices` matrix of one camera into ``out[i]``.

    Its columns are forward ``(cp, 0, sp)``, left ``(-sp*sr, cr, cp*sr)`` and up
    ``(-sp*cr, -sr, cp*cr)`` (``Ry(-pitch) @ Rx(roll)``), each turned by the yaw; the zero of
    the forward column is multiplied in as written, so that the signs of zeros are kept.
    """
    cz = math.cos(yaw)
    sz = math.sin(yaw)
    cp = math.cos(pitch)
    sp = math.sin(pitch)
    cr = math.cos(roll)
    sr = math.sin(roll)
    l0 = -sp * sr
    u0 = -sp * cr
    u1 = -sr
    out[i, 0, 0] = cz * cp - sz * 0.0
    out[i, 0, 1] = cz * l0 - sz * cr
    out[i, 0, 2] = cz * u0 - sz * u1
    out[i, 1, 0] = sz * cp + cz * 0.0
    out[i, 1, 1] = sz * l0 + cz * cr
    out[i, 1, 2] = sz * u0 + cz * u1
    out[i, 2, 0] = sp
    out[i, 2, 1] = cp * sr
    out[i, 2, 2] = cp * cr


@njit(cache=True)
def view_rotation_into(pan, tilt, roll, pitch, out, i):  # pragma: no cover - compiled
    """Write the rotation of :meth:`Camera.view` at these angles into ``out[i]`` (the head tilt
    plus the pitch wobble is the pitch), for compiled callers that pose many views at once."""
    rotation_into(pan, tilt + pitch, roll, out, i)


@njit(cache=True)
def _rotations_kernel(yaw, pitch, roll, out):  # pragma: no cover - compiled
    """:func:`rotation_into` for every entry of flat angle arrays."""
    for i in range(yaw.shape[0]):
        rotation_into(yaw[i], pitch[i], roll[i], out, i)


@njit(cache=True)
def _view_rotation(pan, tilt, roll, pitch):  # pragma: no cover - compiled
    """One :func:`view_rotation_into` matrix ``(3, 3)`` from plain floats (a robot's view)."""
    out = np.empty((1, 3, 3))
    view_rotation_into(pan, tilt, roll, pitch, out, 0)
    return out[0]


@dataclass(frozen=True)
class Horizon:
    """The image of the horizontal plane through the lens: a straight line in the image.

    Attributes:
        point: ``(u, v)`` of a point on the line (pixels).
        direction: Unit vector ``(du, dv)`` along the line, left to right for an upright camera.
        down: Unit vector ``(du, dv)`` normal to the line, pointing towards the ground's side.
        valid: False when the camera looks straight up or down and the line does not exist.
    """

    point: np.ndarray
    direction: np.ndarray
    down: np.ndarray
    valid: bool

    @property
    def angle(self) -> float:
        """Angle of the line in the image (rad, positive = right end lower, clockwise on screen)."""
        return float(math.atan2(self.direction[1], self.direction[0]))

    def row_at(self, u: np.ndarray | float) -> np.ndarray:
        """v of the line at columns ``u`` (pixels); ``inf`` where the line is vertical."""
        du, dv = self.direction
        u = np.asarray(u, dtype=np.float64)
        if abs(du) < 1e-12:
            return np.full(u.shape, np.inf)
        return self.point[1] + (u - self.point[0]) * dv / du

    def depth_below(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Signed distance (pixels) of image points below the line (negative above it)."""
        return (np.asarray(u) - self.point[0]) * self.down[0] + (np.asarray(v) - self.point[1]) * self.down[1]


# Inlined into its callers (the detectors' per-sample loops): a call's reference counting of its arrays costs
# about as much as its work.
@njit(cache=True, inline="always")
def ray_kernel(rot, fx, fy, cx, cy, u, v):  # pragma: no cover - compiled
    """Unit robot-frame ray ``(dx, dy, dz)`` through pixel ``(u, v)``: :meth:`CameraView.pixel_to_ray`
    for one pixel, callable from compiled detectors (``rot`` is the view's rotation)."""
    a = (cx - u) / fx
    b = (cy - v) / fy
    dx = rot[0, 0] + a * rot[0, 1] + b * rot[0, 2]
    dy = rot[1, 0] + a * rot[1, 1] + b * rot[1, 2]
    dz = rot[2, 0] + a * rot[2, 1] + b * rot[2, 2]
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    return dx / n, dy / n, dz / n


# Inlined into its callers (the detectors' per-sample loops): a call's reference counting of its arrays costs
# about as much as its work.
@njit(cache=True, inline="always")
def ground_kernel(rot, pos, fx, fy, cx, cy, u, v, z):  # pragma: no cover - compiled
    """Robot-frame point ``(x, y, hit)`` where the ray through ``(u, v)`` meets the plane at
    height ``z``: :meth:`CameraView.pixel_to_ground` for one pixel (``x, y`` are NaN on a miss)."""
    dx, dy, dz = ray_kernel(rot, fx, fy, cx, cy, u, v)
    if dz == 0.0:
        return math.nan, math.nan, False
    t = (z - pos[2]) / dz
    if not (t > 0.0) or not math.isfinite(t):
        return math.nan, math.nan, False
    return pos[0] + dx * t, pos[1] + dy * t, True


@dataclass(frozen=True)
class CameraView:
    """The camera at one head pose, in the robot frame.

    Attributes:
        config: Intrinsic and mounting parameters.
        rotation: ``(3, 3)`` camera-to-robot rotation (columns forward, left, up).
        position: ``(3,)`` lens position in the robot frame (m).
        pan: Head pan (rad). tilt, roll, pitch: The other angles that built ``rotation`` (rad).
    """

    config: CameraConfig
    rotation: np.ndarray
    position: np.ndarray
    pan: float = 0.0
    tilt: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0

    @property
    def intrinsics(self) -> tuple[float, float, float, float]:
        """``(fx, fy, cx, cy)`` as plain floats, for the compiled kernels (the config's)."""
        return self.config.intrinsics

    def ray_at(self, u: float, v: float) -> tuple[float, float, float]:
        """:meth:`pixel_to_ray` of one pixel as three floats (no arrays built)."""
        return ray_kernel(self.rotation, *self.intrinsics, float(u), float(v))

    def ground_at(self, u: float, v: float, z: float = 0.0) -> tuple[float, float] | None:
        """:meth:`pixel_to_ground` of one pixel: ``(x, y)``, or ``None`` when the ray misses."""
        x, y, hit = ground_kernel(self.rotation, self.position, *self.intrinsics, float(u), float(v), float(z))
        return (x, y) if hit else None

    # -- pixels <-> rays ---------------------------------------------------------------------------
    def pixel_to_camera(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Camera-frame ray directions ``(forward=1, left, up)`` through pixels (not normalized)."""
        c = self.config
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        u, v = np.broadcast_arrays(u, v)
        return np.stack([np.ones_like(u), (c.cx - u) / c.fx, (c.cy - v) / c.fy], axis=-1)

    def pixel_to_ray(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Unit ray directions in the robot frame through pixels ``(u, v)``; shape ``(..., 3)``."""
        c = self.config
        # R @ (1, a, b) written out: cheaper than building the camera-frame vectors (this runs
        # several times per detected object).
        a = (c.cx - np.asarray(u, dtype=np.float64)) / c.fx
        b = (c.cy - np.asarray(v, dtype=np.float64)) / c.fy
        r = self.rotation
        d = r[:, 0] + a[..., None] * r[:, 1] + b[..., None] * r[:, 2]
        return d / np.sqrt((d * d).sum(axis=-1, keepdims=True))

    def ray_to_pixel(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels of robot-frame directions.

        Returns:
            ``(u, v, in_front)``; ``u, v`` are NaN where the direction points behind the lens.
        """
        c = self.config
        cam = np.asarray(d, dtype=np.float64) @ self.rotation  # components along forward, left, up
        front = cam[..., 0] > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(front, c.cx - c.fx * cam[..., 1] / cam[..., 0], np.nan)
            v = np.where(front, c.cy - c.fy * cam[..., 2] / cam[..., 0], np.nan)
        return u, v, front

    def point_to_pixel(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels of robot-frame 3D points ``(..., 3)``; see :meth:`ray_to_pixel`."""
        return self.ray_to_pixel(np.asarray(points, dtype=np.float64) - self.position)

    def in_image(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Whether continuous pixel coordinates fall inside the image."""
        c = self.config
        u = np.asarray(u)
        v = np.asarray(v)
        return (u >= -0.5) & (u < c.image_width - 0.5) & (v >= -0.5) & (v < c.image_height - 0.5)

    # -- ground plane ------------------------------------------------------------------------------
    def pixel_to_ground(self, u: np.ndarray | float, v: np.ndarray | float,
                        z: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Intersect pixel rays with the horizontal plane at height ``z``.

        Args:
            u: Pixel columns. v: Pixel rows.
            z: Height of the plane (m): 0 for the ground, the ball radius for the ball's centre.

        Returns:
            ``(points, valid)``: ``(..., 2)`` robot-frame points (NaN where invalid) and whether
            the ray meets the plane in front of the lens.
        """
        d = self.pixel_to_ray(u, v)
        dz = d[..., 2]
        dh = z - self.position[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = dh / dz
        valid = (t > 0) & np.isfinite(t)
        t = np.where(valid, t, np.nan)
        pts = self.position[:2] + d[..., :2] * t[..., None]
        return pts, valid

    def ground_to_pixel(self, points: np.ndarray, z: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels of robot-frame points ``(..., 2)`` at height ``z``; see :meth:`ray_to_pixel`."""
        p = np.asarray(points, dtype=np.float64)
        p3 = np.concatenate([p, np.full(p.shape[:-1] + (1,), float(z))], axis=-1)
        return self.point_to_pixel(p3)

    # -- horizon -----------------------------------------------------------------------------------
    def horizon(self) -> Horizon:
        """The image line of rays parallel to the ground (the horizon at infinity)."""
        c = self.config
        # Ray (1, (cx-u)/fx, (cy-v)/fy) is horizontal where its z component vanishes:
        # r0 + r1 (cx - u)/fx + r2 (cy - v)/fy = 0, with (r0, r1, r2) the rotation's last row.
        r0, r1, r2 = self.rotation[2]
        grad = np.array([-r1 / c.fx, -r2 / c.fy])  # gradient of the ray's z along (u, v)
        norm = float(np.hypot(*grad))
        if norm < 1e-12:
            return Horizon(np.array([c.cx, c.cy]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), False)
        down = -grad / norm
        # Turned back 90 deg on screen from "down": left to right for an upright camera.
        direction = np.array([down[1], -down[0]])
        # Closest point of the line to the image centre.
        g0 = r0 + r1 * 0.0 + r2 * 0.0  # z component at the centre pixel
        point = np.array([c.cx, c.cy]) - grad * g0 / norm**2
        return Horizon(point, direction, down, True)


@dataclass(frozen=True)
class Camera:
    """The ERS-7 camera model: builds :class:`CameraView` objects for head poses.

    Attributes:
        config: Camera parameters.
    """

    config: CameraConfig = field(default_factory=CameraConfig)

    def view(self, pan: float = 0.0, tilt: float | None = None, roll: float = 0.0,
             pitch: float = 0.0) -> CameraView:
        """The camera at head pan ``pan`` and tilt ``tilt`` (default: ``config.tilt``), in the robot
        frame, with walk wobble ``roll`` and ``pitch`` (rad)."""
        c = self.config
        pan, roll, pitch = float(pan), float(roll), float(pitch)
        tilt = c.tilt if tilt is None else float(tilt)
        rot = _view_rotation(pan, tilt, roll, pitch)
        # The fields set as CameraView(...) would, without its frozen per-field setattr calls.
        view = object.__new__(CameraView)
        view.__dict__.update(config=c, rotation=rot, position=self.lens_position(), pan=pan, tilt=tilt, roll=roll,
                             pitch=pitch)
        return view

    def lens_position(self) -> np.ndarray:
        """``(3,)`` lens position in the robot frame (m), the same in every view (a new array)."""
        return self.config.lens.copy()


def camera_frames(config: CameraConfig, poses: np.ndarray, pans: np.ndarray,
                  tilts: np.ndarray | float | None = None, rolls: np.ndarray | float = 0.0,
                  pitches: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Lens positions and camera-to-field rotations of many robots at once.

    Args:
        config: Camera parameters.
        poses: ``(n, 3)`` field-frame robot poses ``x, y, theta``.
        pans: ``(n,)`` head pans (rad).
        tilts: ``(n,)`` head tilts (rad), default ``config.tilt``.
        rolls: ``(n,)`` roll wobble (rad). pitches: ``(n,)`` pitch wobble (rad).

    Returns:
        ``(origins, rotations)``: ``(n, 3)`` field-frame lens positions (m) and ``(n, 3, 3)``
        rotations whose columns are the forward, left and up axes in the field frame.
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
    n = len(poses)
    origins = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    frames_into(poses, *frame_angles(config, n, pans, tilts, rolls, pitches), config.forward, config.height, origins,
                rot)
    return origins, rot


def frame_angles(config: CameraConfig, n: int, pans: np.ndarray, tilts: np.ndarray | float | None = None,
                 rolls: np.ndarray | float = 0.0,
                 pitches: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(pans, tilts, rolls, pitches)`` of :func:`camera_frames` as the ``(n,)`` float64 arrays
    :func:`frames_into` reads (the default tilt, ``config.tilt``, as :func:`constant_per_camera`)."""
    return (per_camera(pans, n), constant_per_camera(config.tilt, n) if tilts is None else per_camera(tilts, n),
            per_camera(rolls, n), per_camera(pitches, n))


def per_camera(values: np.ndarray | float, n: int, dtype: type = np.float64) -> np.ndarray:
    """``values`` as a contiguous ``(n,)`` array of ``dtype`` (a scalar repeated; other shapes are
    broadcast, or raise numpy's error)."""
    a = np.asarray(values, dtype=dtype)
    if a.ndim == 0:
        return np.full(n, a)
    if a.shape != (n,):
        a = np.broadcast_to(a, (n,))
    return np.ascontiguousarray(a)


#: The arrays of :func:`constant_per_camera`, by value and length (a few: most calls use one tilt).
_CONSTANTS: dict[tuple[float, int], np.ndarray] = {}


def constant_per_camera(value: float, n: int) -> np.ndarray:
    """A read-only ``(n,)`` float64 array of one value, kept for the next call with the same
    value and length (the default head tilt of every camera, each frame)."""
    key = (value, n)
    values = _CONSTANTS.get(key)
    if values is None:
        if len(_CONSTANTS) > 8:
            _CONSTANTS.clear()
        values = _CONSTANTS[key] = np.full(n, float(value))
        values.flags.writeable = False
    return values


@njit(cache=True)
def frames_into(poses, pans, tilts, rolls, pitches, forward, height, origins, rot):  # pragma: no cover - compiled
    """Fill ``origins`` and ``rot`` for :func:`camera_frames`: the lens ``forward`` metres ahead
    of each body centre at ``height``, and the rotation of yaw ``theta + pan``, pitch
    ``tilt + pitch`` and roll ``roll`` (the angles as :func:`frame_angles` gives them)."""
    for i in range(poses.shape[0]):
        rotation_into(poses[i, 2] + pans[i], tilts[i] + pitches[i], rolls[i], rot, i)
        origins[i, 0] = poses[i, 0] + math.cos(poses[i, 2]) * forward
        origins[i, 1] = poses[i, 1] + math.sin(poses[i, 2]) * forward
        origins[i, 2] = height
