"""The robots' motor side: walk with speed and acceleration limits, head pan, kicks, grabs, odometry.

Turns decoded motion actions into field-frame velocity commands for the physics, decides which
kick or grab happens this frame, and produces each robot's odometry: its own executed walk
command with systematic and random error. Odometry never sees the true motion, so a pushed or
carried robot does not know it moved (as on the real AIBO).
"""

from __future__ import annotations

import math

import numpy as np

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
        self._bias = 1.0 + np.array([odometry.systematic_forward, odometry.systematic_sideways, odometry.systematic_turn])
        self._walk_world = np.zeros((n, 3))
        self._accel = np.array([robot.max_linear_accel, robot.max_linear_accel, robot.max_angular_accel]) * self.dt
        self._limits = np.array([robot.max_forward, robot.max_sideways, robot.max_turn])
        self._pan_step = robot.head_pan_speed * self.dt

    def reset(self) -> None:
        """Stand still, head straight."""
        self.walk[:] = 0.0
        self.head_pan[:] = 0.0
        self.kick_timer[:] = 0.0
        self.odometry[:] = 0.0

    def stop(self, i: int) -> None:
        """Stop robot ``i`` at once (picked up by the referee)."""
        self.walk[i] = 0.0
        self.kick_timer[i] = 0.0

    def command(self, actions: np.ndarray, can_walk: np.ndarray, holding: np.ndarray,
                poses: np.ndarray) -> np.ndarray:
        """Apply walk and head actions; return field-frame velocity commands ``(n, 3)``.

        Args:
            actions: ``(n, >=4)`` validated motion actions.
            can_walk: ``(n,)`` bool; robots that may move their legs this frame.
            holding: ``(n,)`` bool; robots holding the ball walk slower.
            poses: ``(n, 3)`` true poses, to turn robot-frame commands into field-frame ones.
        """
        r = self.robot
        # Scale each action column by its speed limit in one multiply; backward walking is slower.
        target = actions[:, :3] * self._limits
        back = actions[:, 0] < 0
        if back.any():
            target[back, 0] = actions[back, 0] * r.max_backward
        if holding.any():
            target[holding, :2] *= r.held_speed_factor
        target[~(can_walk & (self.kick_timer <= 0.0))] = 0.0
        # Acceleration limits: the executed command moves towards the target by at most a*dt.
        delta = target - self.walk
        np.clip(delta, -self._accel, self._accel, out=delta)
        self.walk += delta
        # The head moves at a capped rate towards its target pan.
        pan = actions[:, 3] * r.head_pan_limit - self.head_pan
        np.clip(pan, -self._pan_step, self._pan_step, out=pan)
        self.head_pan += pan
        self.kick_timer -= self.dt
        np.maximum(self.kick_timer, 0.0, out=self.kick_timer)
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        w = self._walk_world
        w[:, 0] = c * self.walk[:, 0] - s * self.walk[:, 1]
        w[:, 1] = s * self.walk[:, 0] + c * self.walk[:, 1]
        w[:, 2] = self.walk[:, 2]
        return w

    def ball_in_zone(self, ball_rel: np.ndarray, reach: float, half_width: float) -> np.ndarray:
        """Whether the ball (robot-frame ``(n, 2)``) lies in a zone in front of each robot."""
        front = self.robot.body_length / 2
        x, y = ball_rel[:, 0], ball_rel[:, 1]
        return (x >= front - 0.01) & (x <= front + reach + 0.042) & (np.abs(y) <= half_width)

    def kick_requests(self, actions: np.ndarray, able: np.ndarray) -> np.ndarray:
        """Robots that fire a kick this frame: kick > threshold, able, and not mid-kick."""
        return able & (actions[:, 4] > KICK_THRESHOLD) & (self.kick_timer <= 0.0)

    def grab_requests(self, actions: np.ndarray) -> np.ndarray:
        """Robots that want to hold the ball this frame."""
        return actions[:, 6] > GRAB_THRESHOLD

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
        """Odometry for this frame: executed walk x dt, biased and noisy; zero for inactive robots."""
        o = self.odo
        delta = self.walk * self.dt * self._bias
        trans = np.hypot(delta[:, 0], delta[:, 1])
        rot = np.abs(delta[:, 2])
        moving = (trans > 0) | (rot > 0)
        sd_t = o.noise_translation * trans + o.noise_floor_translation * moving
        sd_r = o.noise_rotation * rot + o.noise_floor_rotation * moving
        noise = rng.standard_normal((self.n, 3))
        delta[:, 0] += sd_t * noise[:, 0]
        delta[:, 1] += sd_t * noise[:, 1]
        delta[:, 2] += sd_r * noise[:, 2]
        delta[~active] = 0.0
        self.odometry[:] = delta
        return self.odometry
