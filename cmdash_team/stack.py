"""The robot stack: each robot's per-frame pipeline from sensor data to belief.

Per frame and per robot: odometry and percepts -> Monte Carlo localization -> world model (robot
models, ball, teammates' reports) -> belief vector; every ``send_period`` frames the robot makes a
team message from its world model. Localization runs batched over all robots of a match
(:class:`~cmdash_team.localization.BatchParticleFilter`) because that is where the time goes;
everything else is per robot. :class:`RobotStack` is the view of one robot that
``env.unwrapped.stack(agent)`` returns.

The stack sees only what a robot sees: odometry, its camera's percepts, messages received, and
the game controller (state, kick-off team, penalties). When the game controller shows that a
robot was put back after a removal, the stack spreads its particles over both possible re-entry
spots (the rules say where, not which side); before a kick-off, the team's formation spot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from cmdash_team.belief import BeliefEncoder
from cmdash_team.checks import check_thresholds
from cmdash_team.field import FIELD, FieldSpec
from cmdash_team.layout import Layout
from cmdash_team.localization import BatchParticleFilter, LocalizationConfig, PoseEstimates
from cmdash_team.messaging import MessageConfig, Received, TeamMessage
from cmdash_team.vision.percepts import Percepts
from cmdash_team.world_model import WorldArrays, WorldModel, WorldModelConfig, update_world_models


@dataclass(frozen=True)
class StackConfig:
    """Parameters of one robot's stack.

    Attributes:
        world_model: World-model parameters (``robot_model_mode="simple"`` is the report's simple alternative).
        send_period: Frames between the robot's team messages (6 frames = 5 Hz at 30 fps).
        max_reported_robots: Robot models carried per message (count).
        message: Encoding limits of team messages.
        known_start_pose: At ``reset``, the robot is told where it was set down (as a robot put on
            its spot by hand); otherwise its particles start uniform on the carpet.
        start_std_xy: Position spread of the particles around a known start pose (m).
        start_std_theta: Heading spread of the particles around a known start pose (rad).
        reentry_hint: When the game controller shows that a removal ended, spread the particles
            over the two spots where the rules put a robot back; False leaves the robot to find out
            from its sensors alone (a harder kidnap).
        moving_opponent_speed: Section 6 option: opponents seen moving at least this fast (m/s)
            are reported first in team messages (fastest first), ahead of fresher still robots, so
            teammates hear about them whatever ``max_reported_robots`` cuts; ``None`` (default)
            reports the freshest models.
    """

    world_model: WorldModelConfig = field(default_factory=lambda: WorldModelConfig(view_range=1.5, view_range_min=0.0))
    send_period: int = 6
    max_reported_robots: int = 4
    message: MessageConfig = MessageConfig()
    known_start_pose: bool = True
    start_std_xy: float = 0.05
    start_std_theta: float = math.radians(5.0)
    reentry_hint: bool = True
    moving_opponent_speed: float | None = None

    def __post_init__(self) -> None:
        check_thresholds(self, positive=("send_period",))


class RobotStack:
    """One robot's view into the batched stacks: its pose estimate, world model and particles."""

    def __init__(self, batch: TeamStacks, index: int) -> None:
        self._batch = batch
        self.index = index

    @property
    def pose_estimate(self) -> np.ndarray:
        """``(x, y, theta)`` the robot's localization mean (field frame, m and rad)."""
        return self._batch.estimates.pose[self.index].copy()

    @property
    def pose_covariance(self) -> np.ndarray:
        """``(3, 3)`` covariance of the pose estimate."""
        return self._batch.estimates.covariance[self.index].copy()

    @property
    def confidence(self) -> float:
        """Localization confidence in [0, 1]."""
        return float(self._batch.estimates.confidence[self.index])

    @property
    def particles(self) -> np.ndarray:
        """``(N, 3)`` the robot's particles (a read-only view)."""
        return self._batch.filter.particles[self.index]

    @property
    def world_model(self) -> WorldModel:
        """The robot's world model (robot models, ball, teammates)."""
        return self._batch.world_models[self.index]

    @property
    def config(self) -> StackConfig:
        return self._batch.configs[self.index]


class TeamStacks:
    """The stacks of the robots of one match (both teams), updated together each frame.

    Args:
        robots: Indices (in the env's agent order) of the robots that run a stack.
        team: ``(n,)`` team of every robot of the match (0 red, 1 blue).
        team_size: Robots per team.
        configs: One StackConfig per robot in ``robots``.
        localization: Localization parameters (one set for the batch).
        layout: The belief layout rows are written in.
        field: The field map.
    """

    def __init__(self, robots: Sequence[int], team: np.ndarray, team_size: int, configs: Sequence[StackConfig],
                 localization: LocalizationConfig, layout: Layout, field: FieldSpec = FIELD) -> None:
        self.robots = np.asarray(robots, dtype=np.intp)
        self.team = np.asarray(team)
        self.team_size = team_size
        self.configs = list(configs)
        self.layout = layout
        self.field = field
        m = len(self.robots)
        # One set of state arrays for all the world models, so one kernel call per frame updates them.
        self.world_arrays = WorldArrays([cfg.world_model for cfg in self.configs])
        self.world_models = [
            WorldModel(int(self.team[r]), int(r % team_size), cfg.world_model, arrays=self.world_arrays, row=k)
            for k, (r, cfg) in enumerate(zip(self.robots, self.configs, strict=True))
        ]
        self.encoder = BeliefEncoder(layout, self.world_models)
        self.filter = BatchParticleFilter(m, localization, rng=np.random.default_rng(0), field=field)
        self._reset_estimates(self.filter.reset())
        self._was_penalized = [False] * m
        self._odometry = np.zeros((m, 3))
        self.views = [RobotStack(self, k) for k in range(m)]

    def __len__(self) -> int:
        return len(self.robots)

    @property
    def estimates(self) -> PoseEstimates:
        """The pose estimates of the latest frame (made on first use after it)."""
        if self._estimates is None:
            self._estimates = self.filter.estimates()
        return self._estimates

    def _reset_estimates(self, estimates: PoseEstimates) -> None:
        """Take the estimates of a filter reset as the latest."""
        self._estimates = estimates
        self._latest = (estimates.pose, estimates.covariance, estimates.confidence)

    def reset(self, rngs: Sequence[np.random.Generator], start_poses: np.ndarray | None) -> None:
        """New episode: fresh world models; particles at the start poses (if known) or uniform.

        Args:
            rngs: One Generator per robot in the batch.
            start_poses: ``(len, 3)`` where each robot was set down, or ``None`` (unknown).
        """
        for wm in self.world_models:
            wm.reset()
        initial: list = []
        for k, cfg in enumerate(self.configs):
            initial.append(start_poses[k] if (cfg.known_start_pose and start_poses is not None) else None)
        self.filter = BatchParticleFilter(len(self), self.filter.config, rng=list(rngs), field=self.field,
                                          initial_poses=initial)
        self._reset_estimates(self.filter.reset(initial_poses=initial))
        self._was_penalized = [False] * len(self)

    def relocate(self, k: int, hypotheses: np.ndarray, std_xy: float, std_theta: float) -> None:
        """Tell robot ``k``'s localization it was placed at one of ``hypotheses`` (the rules say so)."""
        self.estimates  # noqa: B018 - the latest frame's estimates, made before the reset changes the filter
        self.filter.reset_robot(k, np.asarray(hypotheses, dtype=np.float64), std_xy=std_xy, std_theta=std_theta)

    def update(self, time: float, odometry: np.ndarray, percepts: Sequence[Percepts | None],
               inboxes: Sequence[Sequence[TeamMessage | Received]], penalized: np.ndarray,
               reentry_spots: np.ndarray) -> None:
        """One frame for every robot of the batch.

        Args:
            time: Game time (s).
            odometry: ``(len, 3)`` odometry of each robot this frame.
            percepts: This frame's percepts per robot (``None`` while penalized).
            inboxes: Team messages delivered to each robot this frame, decoded (``decode``) or
                received (``receive``).
            penalized: ``(len,)`` what the game controller says about each robot.
            reentry_spots: ``(2, 3)`` the two poses where the rules put a robot back (field frame).
        """
        # Eight flags as plain bools: cheaper than numpy masks of eight.
        now, was = penalized.tolist(), self._was_penalized
        if len(now) != len(was):
            raise ValueError(f"penalized must have {len(was)} flags, got {len(now)}")
        self._was_penalized = now
        odo, frames = odometry, percepts
        if True in now or True in was:  # the usual frame has nobody serving or ending a removal
            odo, frames = self._odometry, list(percepts)
            odo[:] = odometry
            for k, (before, out, cfg) in enumerate(zip(was, now, self.configs, strict=True)):
                if before and not out and cfg.reentry_hint:
                    self.relocate(k, reentry_spots, 0.15, math.radians(8.0))
                if out:
                    odo[k] = 0.0
                    frames[k] = None
        # The filter's own arrays of pose, covariance and confidence, overwritten by its next frame.
        self._latest = self.filter.step(odo, frames)
        self._estimates = None
        self.update_world_models(time, frames, inboxes)

    def update_world_models(self, time: float, percepts: Sequence[Percepts | None],
                            inboxes: Sequence[Sequence[TeamMessage | Received]]) -> None:
        """Fold this frame into every world model (one kernel call), with the latest pose estimates.

        Args:
            time: Game time (s).
            percepts: This frame's percepts per robot (``None``: the robot skips the frame).
            inboxes: Team messages delivered to each robot this frame, decoded (``decode``) or
                received (``receive``).
        """
        pose, _, confidence = self._latest
        update_world_models(self.world_models, time, pose, confidence, percepts, inboxes)

    def write_beliefs(self, rows: np.ndarray) -> None:
        """Write each robot's belief blocks into ``rows`` (``(len, layout.size)``), in one compiled call."""
        self.encoder.write(rows, self._latest[1])

    def message(self, k: int, comm: Sequence[float] = (), role: int = 0, intent: int = 0) -> bytes:
        """Robot ``k``'s team message, encoded, announcing ``role`` and ``intent``."""
        cfg = self.configs[k]
        return self.world_models[k].message_bytes(role, intent, tuple(float(c) for c in comm) if len(comm) else (),
                                                  cfg.max_reported_robots, cfg.moving_opponent_speed, cfg.message)


def with_simple_world_model(config: StackConfig) -> StackConfig:
    """The same stack with the report's simple world model (clear in-view models each frame)."""
    return replace(config, world_model=replace(config.world_model, robot_model_mode="simple"))
