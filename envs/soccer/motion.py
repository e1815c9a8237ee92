"""The robots' motor side: walk with speed and acceleration limits, head pan, kicks, grabs, odometry.

Turns decoded motion actions into field-frame velocity commands for the physics, decides which
kick or grab happens this frame, and produces each robot's odometry: its own executed walk
command with systematic and random error. Odometry never sees the true motion, so a pushed or
carried robot does not know it moved (as on the real AIBO).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.np.random.distributions import random_standard_normal

from cmdash_team.random_streams import bit_generator, bit_generator_table
from cmdash_team.robot import RobotSpec
from envs.soccer.actions import (
    FORWARD_KICK,
    GRAB_THRESHOLD,
    KICK_THRESHOLD,
    KICK_TYPE_SPLIT,
    LEFT_HEAD_KICK,
    RIGHT_HEAD_KICK,
)
from envs.soccer.config import OdometryConfig, PhysicsConfig


class MotorSystem:
    """Per-robot walk state and the rules of kicking and grabbing.

    Args:
        n: Number of robots.
        robot: Body spec (walk limits, head range).
        physics: Kick speeds, zones and durations.
        odometry: Odometry error model.
    """

    def __init__(self, n: int, robot: RobotSpec, physics: PhysicsConfig, odometry: OdometryConfig) -> None:
        self.n = n
        self.robot = robot
        self.physics = physics
        self.odo = odometry
        self.dt = robot.frame_dt
        self.walk = np.zeros((n, 3))  # executed robot-frame walk command (m/s, m/s, rad/s)
        self.head_pan = np.zeros(n)
        self.kick_timer = np.zeros(n)  # seconds left of the current kick motion
        self.odometry = np.zeros((n, 3))  # last frame's odometry (robot frame)
        bias = 1.0 + np.array([odometry.systematic_forward, odometry.systematic_sideways, odometry.systematic_turn])
        # The odometry kernel's constants, in _odometry's order: dt (s), the three biases, the noise
        # scales (translation, its floor (m), rotation, its floor (rad)).
        self._odometry_par = np.array([self.dt, *bias, odometry.noise_translation, odometry.noise_floor_translation,
                                       odometry.noise_rotation, odometry.noise_floor_rotation])
        self._odometry_rng: np.random.Generator | None = None  # the Generator _odometry_bits points into
        self._odometry_bits = np.zeros(4, dtype=np.uintp)
        self._walk_world = np.zeros((n, 3))
        accel = np.array([robot.max_linear_accel, robot.max_linear_accel, robot.max_angular_accel]) * self.dt
        self._limits = np.array([robot.max_forward, robot.max_sideways, robot.max_turn])
        # The walk kernel's constants, at the _W_ indices: speed limits (m/s, m/s, rad/s), the
        # backward limit (m/s), the holder's speed factor, the per-frame speed steps (m/s, m/s,
        # rad/s), the head pan's limit and per-frame step (rad), the frame time (s).
        self._walk_par = np.array([*self._limits, robot.max_backward, robot.held_speed_factor, *accel,
                                   robot.head_pan_limit, robot.head_pan_speed * self.dt, self.dt])
        assert self._walk_par.shape == (_W_DT + 1,)
        self._walk_share = np.zeros(n)  # what walk_fractions() returns
        self.kicking = np.zeros(n, dtype=bool)  # robots requesting a kick (see requests())
        self.wanting = np.zeros(n, dtype=bool)  # robots requesting to hold the ball (see requests())

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_odometry_rng"] = None  # the addresses are the original Generator's, not a copy's
        state["_odometry_bits"] = np.zeros(4, dtype=np.uintp)
        return state

    def reset(self) -> None:
        """Stand still, head straight."""
        self.walk[:] = 0.0
        self.head_pan[:] = 0.0
        self.kick_timer[:] = 0.0
        self.odometry[:] = 0.0

    def stop_removed(self, active: np.ndarray) -> None:
        """Stop every robot not ``active`` at once (picked up by the referee): no walk, no kick."""
        _stop_removed(active, self.walk, self.kick_timer)

    def command(self, actions: np.ndarray, can_walk: np.ndarray, holder: int, poses: np.ndarray) -> np.ndarray:
        """Apply walk and head actions; return field-frame velocity commands ``(n, 3)``.

        Args:
            actions: ``(n, >=4)`` validated motion actions.
            can_walk: ``(n,)`` bool; robots that may move their legs this frame.
            holder: The robot holding the ball (it walks slower), -1 for none.
            poses: ``(n, 3)`` true poses, to turn robot-frame commands into field-frame ones.
        """
        _walk_commands(actions, can_walk, holder, poses, self._walk_par, self.walk, self.head_pan, self.kick_timer,
                       self._walk_world)
        return self._walk_world

    def walk_fractions(self) -> np.ndarray:
        """``(n,)`` each robot's executed walk as its largest share of a speed limit (0 standing, 1 flat out).

        The same array every call, rewritten.
        """
        return _walk_fractions(self.walk, self._limits, self._walk_share)

    def nearest_in_zone(self, ball_rel: np.ndarray, candidates: np.ndarray, reach: float, half_width: float) -> int:
        """The candidate robot nearest the ball among those with the ball (robot-frame ``(n, 2)``)
        in a zone ``reach`` deep and ``2 * half_width`` wide in front of it; -1 for none."""
        return _nearest_in_zone(ball_rel, candidates, self.robot.body_length / 2, reach, half_width)

    def requests(self, actions: np.ndarray, able: np.ndarray) -> tuple[int, int]:
        """Which robots fire a kick (kick > threshold) and which want to hold the ball (grab >
        threshold) now, of those ``able`` and not mid-kick, into :attr:`kicking` and
        :attr:`wanting`; returns how many of each."""
        return _requests(actions, KICK_THRESHOLD, GRAB_THRESHOLD, able, self.kick_timer, self.kicking, self.wanting)

    def kick_velocity(self, i: int, kick_type_value: float, pose: np.ndarray, rng: np.random.Generator) -> tuple[int, np.ndarray]:
        """Start a kick by robot ``i``; return its kind and the ball's new field-frame velocity."""
        p = self.physics
        if kick_type_value > KICK_TYPE_SPLIT:
            kind, speed, angle = LEFT_HEAD_KICK, p.head_kick_speed, p.head_kick_angle
        elif kick_type_value < -KICK_TYPE_SPLIT:
            kind, speed, angle = RIGHT_HEAD_KICK, p.head_kick_speed, -p.head_kick_angle
        else:
            kind, speed, angle = FORWARD_KICK, p.forward_kick_speed, 0.0
        speed *= max(0.0, 1.0 + p.kick_speed_noise * rng.standard_normal())
        angle += p.kick_angle_noise * rng.standard_normal()
        heading = pose[2] + angle
        self.kick_timer[i] = p.kick_duration
        self.walk[i] = 0.0
        return kind, np.array([speed * math.cos(heading), speed * math.sin(heading)])

    def update_odometry(self, active: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Odometry for this frame: executed walk x dt, biased and noisy; zero for inactive robots.

        The noise is ``rng.standard_normal((n, 3))``'s numbers (every robot's, active or not), drawn
        in the kernel from ``rng``'s bit generator (see ``cmdash_team.random_streams``).
        """
        if rng is not self._odometry_rng:
            self._odometry_bits = bit_generator_table([rng])[0]
            self._odometry_rng = rng  # kept, so the addresses stay valid
        _odometry(self.walk, self._odometry_par, self._odometry_bits, active, self.odometry)
        return self.odometry


#: Items of the walk kernel's constants (see MotorSystem._walk_par): the first of the three speed
#: limits, the backward limit, the holder's factor, the first of the three speed steps, the head
#: pan's limit and step, the frame time.
_W_LIMITS, _W_BACKWARD, _W_HELD, _W_ACCEL, _W_PAN_LIMIT, _W_PAN_STEP, _W_DT = 0, 3, 4, 5, 8, 9, 10


@njit(cache=True)
def _walk_commands(actions, can_walk, holder, poses, par, walk, head_pan, kick_timer,
                   walk_world):  # pragma: no cover - compiled
    """One frame of the walk and head for every robot, in place; ``walk_world`` gets the field-frame command.

    Per robot: the target walk is the action scaled by the speed limits (backward by the slower
    backward limit, the ``holder``'s translation by the held factor), zero for a robot that may not
    walk or is mid-kick; the executed walk and the head pan move towards their targets by at most
    their per-frame steps; the kick timer runs down by the frame time to zero; the walk is turned
    into the field frame by the robot's heading. ``par``: the constants at the ``_W_`` indices.
    """
    max_backward, held_factor, pan_limit, pan_step, dt = (par[_W_BACKWARD], par[_W_HELD], par[_W_PAN_LIMIT],
                                                          par[_W_PAN_STEP], par[_W_DT])
    for i in range(walk.shape[0]):
        free = can_walk[i] and kick_timer[i] <= 0.0
        for j in range(3):
            a = actions[i, j]
            t = a * max_backward if j == 0 and a < 0 else a * par[_W_LIMITS + j]
            if j < 2 and i == holder:
                t *= held_factor
            if not free:
                t = 0.0
            accel = par[_W_ACCEL + j]
            delta = min(max(t - walk[i, j], -accel), accel)
            walk[i, j] += delta
        pan = min(max(actions[i, 3] * pan_limit - head_pan[i], -pan_step), pan_step)
        head_pan[i] += pan
        kick_timer[i] = max(kick_timer[i] - dt, 0.0)
        c, s = math.cos(poses[i, 2]), math.sin(poses[i, 2])
        walk_world[i, 0] = c * walk[i, 0] - s * walk[i, 1]
        walk_world[i, 1] = s * walk[i, 0] + c * walk[i, 1]
        walk_world[i, 2] = walk[i, 2]


@njit(cache=True)
def _stop_removed(active, walk, kick_timer):  # pragma: no cover - compiled
    """Zero the executed walk and the kick timer of every robot not ``active``."""
    for i in range(active.shape[0]):
        if not active[i]:
            walk[i, :] = 0.0
            kick_timer[i] = 0.0


@njit(cache=True)
def _odometry(walk, par, bits, active, out):  # pragma: no cover - compiled
    """This frame's odometry into ``out``: the walk x ``dt``, biased, plus translation- and
    rotation-scaled standard normal noise (with a floor while moving); zero for inactive robots.

    ``par`` = (dt, forward, sideways and turn bias, translation noise, its floor, rotation noise, its
    floor). The noise is drawn from the Generator whose bit generator ``bits`` addresses (a row of
    ``bit_generator_table``), three numbers per robot in robot order, inactive robots included:
    the numbers of ``Generator.standard_normal((n, 3))``.
    """
    dt = par[0]
    g = bit_generator(bits[0], bits[1], bits[2], bits[3])
    for i in range(walk.shape[0]):
        n0 = random_standard_normal(g)
        n1 = random_standard_normal(g)
        n2 = random_standard_normal(g)
        d0 = walk[i, 0] * dt * par[1]
        d1 = walk[i, 1] * dt * par[2]
        d2 = walk[i, 2] * dt * par[3]
        trans = math.hypot(d0, d1)
        rot = abs(d2)
        moving = 1.0 if (trans > 0 or rot > 0) else 0.0
        sd_t = par[4] * trans + par[5] * moving
        sd_r = par[6] * rot + par[7] * moving
        if active[i]:
            out[i, 0] = d0 + sd_t * n0
            out[i, 1] = d1 + sd_t * n1
            out[i, 2] = d2 + sd_r * n2
        else:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0


@njit(cache=True)
def _walk_fractions(walk, limits, out):  # pragma: no cover - compiled
    """Per robot, the largest of ``|walk| / limits`` over the three walk components, into ``out``."""
    for i in range(walk.shape[0]):
        m = abs(walk[i, 0]) / limits[0]
        for j in range(1, 3):
            m = max(m, abs(walk[i, j]) / limits[j])
        out[i] = m
    return out


@njit(cache=True)
def _requests(actions, kick_threshold, grab_threshold, able, kick_timer, kicking,
              wanting):  # pragma: no cover - compiled
    """Robots that are ``able``, not mid-kick, and whose kick (column 4) or grab (column 6) action is
    above its threshold, into ``kicking`` and ``wanting``; returns the two counts."""
    n_kick, n_want = 0, 0
    for i in range(actions.shape[0]):
        free = able[i] and kick_timer[i] <= 0.0
        kicking[i] = free and actions[i, 4] > kick_threshold
        wanting[i] = free and actions[i, 6] > grab_threshold
        n_kick += kicking[i]
        n_want += wanting[i]
    return n_kick, n_want


@njit(cache=True)
def _nearest_in_zone(ball_rel, candidates, front, reach, half_width):  # pragma: no cover - compiled
    """Index of the nearest-to-the-ball candidate whose zone (from just behind its ``front`` edge
    to ``reach`` beyond it plus the ball's width, ``|y| <= half_width``) holds the ball; -1 for none."""
    best, best_d = -1, np.inf
    for i in range(ball_rel.shape[0]):
        x, y = ball_rel[i, 0], ball_rel[i, 1]
        if candidates[i] and x >= front - 0.01 and x <= front + reach + 0.042 and abs(y) <= half_width:
            d = math.hypot(x, y)
            if d < best_d:
                best, best_d = i, d
    return best
