"""The pymunk world: carpet walls, goals, beacons, robots and the ball.

This module is the env's narrow adapter to the physics engine. Nothing outside it touches a
pymunk object: the env sends arrays of commands in and reads arrays of state out (read in bulk
with ``pymunk.batch``), so the rest of the simulator is plain numpy. What changes every frame
(walk velocities, drive forces, the rolling or held ball) is written through pymunk's public
properties.

Robots use pymunk's control-body pattern: each robot is a dynamic body tied to a kinematic
"control" body by a pivot joint and a gear joint with no positional correction and a capped
force. Setting the control body's velocity asks the walk for that velocity; the capped force is
what lets robots push each other and be pushed.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pbatch
from numba import njit

from cmdash_team.field import FieldSpec
from cmdash_team.robot import RobotSpec
from envs.soccer.config import PhysicsConfig

_FIELDS = (
    pbatch.BodyFields.ANGLE
    | pbatch.BodyFields.POSITION
    | pbatch.BodyFields.VELOCITY
    | pbatch.BodyFields.ANGULAR_VELOCITY
)
_LAYOUT = pbatch.get_body_layout(_FIELDS)
_STRIDE = _LAYOUT.float_stride
_OFF_ANGLE = _LAYOUT.fields[pbatch.BodyFields.ANGLE][0]
_OFF_POS = _LAYOUT.fields[pbatch.BodyFields.POSITION][0]
_OFF_VEL = _LAYOUT.fields[pbatch.BodyFields.VELOCITY][0]
_OFF_ANGVEL = _LAYOUT.fields[pbatch.BodyFields.ANGULAR_VELOCITY][0]

# The setters of the public properties written every frame (pymunk.Body's position, velocity and
# angular_velocity, a joint's max_force), called without pymunk's Python-level __setattr__ hook.
_SET_POSITION = pymunk.Body.position.fset
_SET_VELOCITY = pymunk.Body.velocity.fset
_SET_TURN_RATE = pymunk.Body.angular_velocity.fset
_SET_MAX_FORCE = pymunk.Constraint.max_force.fset

# The most robots a world holds: _drive_force_changes reports them as bits of one int64.
_MAX_ROBOTS = 63

# Collision types, so the ball can be told apart in contact queries.
_CT_ROBOT, _CT_BALL, _CT_WALL = 1, 2, 3


class PhysicsFault(RuntimeError):
    """The physics state became invalid (NaN or infinite). This is a bug, not bad input."""


class World:
    """The physical world of one match.

    All state is exposed as numpy arrays refreshed after every :meth:`step`:
    ``poses`` (n, 3), ``velocities`` (n, 3), ``ball`` (2,), ``ball_velocity`` (2,).

    Args:
        n_robots: Number of robots (both teams).
        field: The field map.
        robot: The robot body spec.
        config: Physics parameters.
    """

    def __init__(self, n_robots: int, field: FieldSpec, robot: RobotSpec, config: PhysicsConfig) -> None:
        if not 0 < n_robots <= _MAX_ROBOTS:
            raise ValueError(f"a world holds 1 to {_MAX_ROBOTS} robots, got {n_robots}")
        self.n = n_robots
        self.field = field
        self.robot = robot
        self.config = config
        self.frame_dt = robot.frame_dt
        self.sub_dt = self.frame_dt / config.substeps
        # The state arrays, and _ball_rel (what ball_in_robot_frames() returns), are views of one
        # block, which the bulk read's kernel takes as one array.
        self._state = np.zeros(_state_size(n_robots))
        self.poses, self.velocities, self.ball, self.ball_velocity, self._ball_rel = _state_views(self._state, n_robots)
        self._ball_rel_current = False  # whether _ball_rel is the ball in the robots' frames now
        self.holder: int = -1  # index of the robot holding the ball, -1 for none
        self._buffer = pbatch.Buffer()
        self._build()

    # -- construction -----------------------------------------------------------------------------
    def _build(self) -> None:
        f, c = self.field, self.config
        space = pymunk.Space()
        space.iterations = 10
        self.space = space
        static = space.static_body

        # Outer walls: thick segments just beyond the carpet, so nothing leaves the world.
        t = c.wall_thickness / 2
        ex = f.carpet_half_length + c.wall_margin + t
        ey = f.carpet_half_width + c.wall_margin + t
        corners = [(-ex, -ey), (ex, -ey), (ex, ey), (-ex, ey)]
        for a, b in zip(corners, corners[1:] + corners[:1]):
            self._add_static(pymunk.Segment(static, a, b, t))

        # Goals: two posts on the goal line and a three-sided box behind it.
        gt = c.goal_wall_thickness / 2
        hw = f.goal_width / 2
        for s in (-1.0, 1.0):
            gx = s * f.half_length
            back = s * (f.half_length + f.goal_depth)
            for y in (-hw, hw):
                self._add_static(pymunk.Circle(static, f.post_radius, (gx, y)))
                self._add_static(pymunk.Segment(static, (gx, y), (back, y), gt))
            self._add_static(pymunk.Segment(static, (back, -hw), (back, hw), gt))

        # Beacons: cylinders beside the field.
        for lm in f.landmarks:
            if lm.kind == 0:  # LandmarkKind.BEACON
                self._add_static(pymunk.Circle(static, lm.radius, (lm.x, lm.y)))

        # Robots and their control bodies.
        r = self.robot
        self.bodies: list[pymunk.Body] = []
        self.controls: list[pymunk.Body] = []
        self.pivots: list[pymunk.PivotJoint] = []
        self._force = np.full(self.n, -1.0)
        size = (r.body_length, r.body_width)
        corner = 0.02
        moment = pymunk.moment_for_box(r.mass, size)
        for _ in range(self.n):
            body = pymunk.Body(r.mass, moment)
            shape = pymunk.Poly.create_box(body, (size[0] - 2 * corner, size[1] - 2 * corner), corner)
            shape.friction = c.robot_friction
            shape.elasticity = c.robot_elasticity
            shape.collision_type = _CT_ROBOT
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
            pivot.max_bias = 0.0
            pivot.max_force = c.robot_drive_force
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = c.robot_drive_torque
            space.add(body, shape, control, pivot, gear)
            self.pivots.append(pivot)
            self.bodies.append(body)
            self.controls.append(control)

        ball = pymunk.Body(c.ball_mass, pymunk.moment_for_circle(c.ball_mass, 0, f.ball_radius))
        ball_shape = pymunk.Circle(ball, f.ball_radius)
        ball_shape.friction = c.ball_friction
        ball_shape.elasticity = c.ball_elasticity
        ball_shape.collision_type = _CT_BALL
        space.add(ball, ball_shape)
        self.ball_body = ball
        self.ball_shape = ball_shape

        # Row of each body in the bulk read (pymunk's iteration order, static body included).
        buf = self._buffer
        buf.clear()
        pbatch.get_space_bodies(space, pbatch.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.int64)
        order = {int(body_id): row for row, body_id in enumerate(ids)}
        # The robots' rows, then the ball's.
        self._rows = np.array([order[b.id] for b in self.bodies] + [order[ball.id]], dtype=np.intp)
        self._read_state()

    def _add_static(self, shape: pymunk.Shape) -> None:
        shape.friction = 0.5
        shape.elasticity = 0.5
        shape.collision_type = _CT_WALL
        self.space.add(shape)

    # -- commands ---------------------------------------------------------------------------------
    def place_robot(self, i: int, pose: tuple[float, float, float] | np.ndarray) -> None:
        """Teleport robot ``i`` to ``pose`` and stop it (a referee's hand)."""
        x, y, th = (float(v) for v in pose)
        for b in (self.bodies[i], self.controls[i]):
            b.position = (x, y)
            b.angle = th
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.bodies[i])
        self.poses[i] = (x, y, th)
        self.velocities[i] = 0.0
        self._ball_rel_current = False
        if self.holder == i:
            self.release_ball()

    def place_ball(self, xy: tuple[float, float] | np.ndarray, velocity: tuple[float, float] | np.ndarray = (0.0, 0.0)) -> None:
        """Put the ball at ``xy`` with ``velocity`` (m/s, capped), releasing any hold."""
        self.holder = -1
        self.ball_shape.sensor = False
        v = self._cap_ball_speed(np.asarray(velocity, dtype=np.float64))
        self.ball_body.position = (float(xy[0]), float(xy[1]))
        self.ball_body.velocity = (float(v[0]), float(v[1]))
        self.ball_body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(self.ball_body)
        self.ball[:] = xy
        self.ball_velocity[:] = v
        self._ball_rel_current = False

    def grab_ball(self, i: int) -> None:
        """Robot ``i`` takes the ball under its chin; the ball stops colliding while held."""
        self.holder = i
        self.ball_shape.sensor = True
        self._snap_held_ball()
        self._ball_rel_current = False

    def release_ball(self, extra_velocity: np.ndarray | None = None) -> None:
        """Drop a held ball in front of its holder, optionally with a kick's velocity added."""
        if self.holder < 0:
            return
        i = self.holder
        self._snap_held_ball()
        v = self.velocities[i, :2].copy()
        if extra_velocity is not None:
            v = v + extra_velocity
        self.holder = -1
        self.place_ball(self.ball.copy(), v)

    def kick_ball(self, velocity: np.ndarray) -> None:
        """Set the ball's velocity (capped); a held ball is released first."""
        if self.holder >= 0:
            self.release_ball(velocity)
            return
        v = self._cap_ball_speed(np.asarray(velocity, dtype=np.float64))
        self.ball_body.velocity = (float(v[0]), float(v[1]))
        self.ball_velocity[:] = v

    def _cap_ball_speed(self, v: np.ndarray) -> np.ndarray:
        speed = math.hypot(v[0], v[1])
        if speed > self.config.ball_max_speed:
            v = v * (self.config.ball_max_speed / speed)
        return v

    def _snap_held_ball(self) -> None:
        """Put the held ball under its holder's chin, moving with it (arrays and pymunk)."""
        _held_ball(self.poses, self.velocities, self.holder, self.robot.chin_offset, self.ball, self.ball_velocity)
        self._write_held_ball()

    def _write_held_ball(self) -> None:
        """Give pymunk's ball the position and velocity of the held ball's state arrays."""
        _SET_POSITION(self.ball_body, self.ball.tolist())
        _SET_VELOCITY(self.ball_body, self.ball_velocity.tolist())

    # -- stepping ---------------------------------------------------------------------------------
    def step(self, walk_world: np.ndarray) -> None:
        """Advance one camera frame.

        Args:
            walk_world: ``(n, 3)`` commanded velocities ``vx, vy, omega`` in the field frame.
        """
        cfg = self.config
        # Only touch a joint when its force changed noticeably: each pymunk attribute write costs.
        force = self._force
        changed = _drive_force_changes(walk_world, self.robot.max_forward, cfg.robot_stand_force,
                                       cfg.robot_drive_force, force)
        while changed:  # a bit per robot, lowest first
            i = (changed & -changed).bit_length() - 1
            _SET_MAX_FORCE(self.pivots[i], float(force[i]))
            changed &= changed - 1
        space = self.space
        self._drive_controls(walk_world)
        for _ in range(cfg.substeps):
            space.step(self.sub_dt)
        self._read_state()  # a held ball's arrays are already under its holder's chin
        if self.holder >= 0:
            self._write_held_ball()  # (the held ball does not roll: it moves with its holder)
        else:
            self._roll_ball()
        self._ball_rel_current = True

    def _drive_controls(self, walk_world: np.ndarray) -> None:
        """Set the control bodies' velocities and turn rates to the walk commands.

        Through pymunk's properties, one body at a time: measured in the running env at ~15 us a
        frame, against ~24 us for a bulk read and write of every body. The properties' setters are
        called directly, which skips the Python-level ``__setattr__`` pymunk adds for type checkers:
        ~5 us instead of ~8.6 us for eight robots outside the env. (Calling Chipmunk's setters
        would save more, but only through pymunk's private API.)
        """
        set_velocity, set_turn_rate = _SET_VELOCITY, _SET_TURN_RATE
        for control, (vx, vy, omega) in zip(self.controls, walk_world.tolist(), strict=True):
            set_velocity(control, (vx, vy))
            set_turn_rate(control, omega)

    def ball_in_robot_frames(self) -> np.ndarray:
        """``(n, 2)`` the ball's position in each robot's frame (x ahead, y to the left).

        The same array every call, rewritten: keep a copy to compare frames. :meth:`step` works it
        out with the bulk read, so right after a step this only returns it.
        """
        if not self._ball_rel_current:
            _ball_in_frames(self.poses, self.ball, self._ball_rel)
        return self._ball_rel

    def _roll_ball(self) -> None:
        """Carpet rolling friction of a free ball: a constant deceleration, applied once per frame."""
        v = self.ball_velocity
        vx, vy = v.tolist()
        speed = math.hypot(vx, vy)
        if speed == 0.0:
            return
        new = max(0.0, speed - self.config.ball_rolling_decel * self.frame_dt)
        new = min(new, self.config.ball_max_speed)
        k = new / speed
        vx, vy = vx * k, vy * k
        v[0], v[1] = vx, vy  # two item writes cost less than a numpy multiply of two numbers
        _SET_VELOCITY(self.ball_body, (vx, vy))

    def _read_state(self) -> None:
        """Refresh the state arrays from pymunk in one bulk read, and check them for NaN; a held
        ball's arrays are put under its holder's chin (not pymunk's ball: see
        :meth:`_write_held_ball`) and the ball in the robots' frames is worked out."""
        buf = self._buffer
        buf.clear()
        pbatch.get_space_bodies(self.space, _FIELDS, buf)
        data = np.frombuffer(buf.float_buf(), dtype=np.float64)
        if not _unpack_state(data, self._rows, self.holder, self.robot.chin_offset, self._state):
            raise PhysicsFault(
                "NaN or infinity in the physics state after a step; this is a simulator bug, "
                f"please report it with the seed and actions (robots: {self.poses.tolist()}, ball: {self.ball.tolist()})"
            )


@njit(cache=True)
def _drive_force_changes(walk_world, max_forward, stand_force, drive_force, force):  # pragma: no cover - compiled
    """Robots whose walk force moved by more than 0.5 N, as a bit mask (bit ``i`` for robot ``i``);
    their new force is written into ``force``.

    A robot's force grows linearly from ``stand_force`` at rest to ``drive_force`` at (and above)
    the full forward speed ``max_forward`` of its commanded field-frame velocity.
    """
    changed = 0
    for i in range(walk_world.shape[0]):
        speed = math.hypot(walk_world[i, 0], walk_world[i, 1]) / max_forward
        f = stand_force + (drive_force - stand_force) * min(speed, 1.0)
        if abs(f - force[i]) > 0.5:
            force[i] = f
            changed |= 1 << i
    return changed


@njit(cache=True)
def _state_size(n):  # pragma: no cover - compiled
    """Floats in the state block of ``n`` robots (see :func:`_state_views`)."""
    return 8 * n + 4


@njit(cache=True)
def _state_views(state, n):  # pragma: no cover - compiled
    """The arrays in the state block of ``n`` robots, one after another: poses ``(n, 3)``, velocities
    ``(n, 3)``, the ball ``(2,)``, its velocity ``(2,)`` and the ball in each robot's frame ``(n, 2)``."""
    return (state[: 3 * n].reshape((n, 3)), state[3 * n : 6 * n].reshape((n, 3)), state[6 * n : 6 * n + 2],
            state[6 * n + 2 : 6 * n + 4], state[6 * n + 4 : 8 * n + 4].reshape((n, 2)))


@njit(cache=True)
def _unpack_state(data, rows, holder, chin_offset, state):  # pragma: no cover - compiled
    """Copy one bulk read (``data``: a row of ``_STRIDE`` floats of ``_FIELDS`` per body, one after
    another; ``rows``: the robots' rows, then the ball's) into the state block (see
    :func:`_state_views`); False if any value of the read is NaN or infinite. Angles are wrapped to
    [-pi, pi). Then the ball held by robot ``holder`` (none if -1) is put under its chin
    (:func:`_held_ball`) and the ball's position in each robot's frame is worked out."""
    n = rows.shape[0] - 1
    poses, velocities, ball, ball_velocity, ball_rel = _state_views(state, n)
    for k in range(n):
        row = data[rows[k] * _STRIDE : (rows[k] + 1) * _STRIDE]
        poses[k, 0] = row[_OFF_POS]
        poses[k, 1] = row[_OFF_POS + 1]
        poses[k, 2] = (row[_OFF_ANGLE] + np.pi) % (2 * np.pi) - np.pi
        velocities[k, 0] = row[_OFF_VEL]
        velocities[k, 1] = row[_OFF_VEL + 1]
        velocities[k, 2] = row[_OFF_ANGVEL]
    b = data[rows[n] * _STRIDE : (rows[n] + 1) * _STRIDE]
    ball[0] = b[_OFF_POS]
    ball[1] = b[_OFF_POS + 1]
    ball_velocity[0] = b[_OFF_VEL]
    ball_velocity[1] = b[_OFF_VEL + 1]
    for v in data:
        if not math.isfinite(v):
            return False
    if holder >= 0:
        _held_ball(poses, velocities, holder, chin_offset, ball, ball_velocity)
    _ball_in_frames(poses, ball, ball_rel)
    return True


@njit(cache=True)
def _held_ball(poses, velocities, holder, chin_offset, ball, ball_velocity):  # pragma: no cover - compiled
    """The ball held by robot ``holder``: ``chin_offset`` ahead of it, with its velocity."""
    x, y, th = poses[holder, 0], poses[holder, 1], poses[holder, 2]
    ball[0] = x + chin_offset * math.cos(th)
    ball[1] = y + chin_offset * math.sin(th)
    ball_velocity[0] = velocities[holder, 0]
    ball_velocity[1] = velocities[holder, 1]


@njit(cache=True)
def _ball_in_frames(poses, ball, out):  # pragma: no cover - compiled
    """The ball's offset from each robot, turned into that robot's frame, into ``out``."""
    for i in range(poses.shape[0]):
        dx = ball[0] - poses[i, 0]
        dy = ball[1] - poses[i, 1]
        c, s = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        out[i, 0] = c * dx + s * dy
        out[i, 1] = c * dy - s * dx
    return out
