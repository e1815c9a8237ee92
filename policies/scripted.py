"""Scripted baselines: ``still``, ``random`` and ``chaser``.

``chaser`` is the simplest sensible soccer player: it reads only its own camera detections,
walks to the ball it sees (turning to search when it sees none, towards where it last saw it),
lines up so that the opponent goal is behind the ball, and kicks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cmdash_team.field import FIELD
from cmdash_team.game import GAME_STATES
from envs.soccer.actions import N_MOTION
from policies.base import BasePolicy

PLAYING = GAME_STATES.index("playing")
READY = GAME_STATES.index("ready")
_GOAL_ID = {lm.name: lm.id for lm in FIELD.landmarks}
OPPONENT_GOAL = {"red": _GOAL_ID["goal_skyblue"], "blue": _GOAL_ID["goal_yellow"]}
OWN_GOAL = {"red": _GOAL_ID["goal_yellow"], "blue": _GOAL_ID["goal_skyblue"]}
# Landmarks on the opponent's half (its goal, posts and the beacons of its colour): seeing one
# ahead means the robot roughly faces the attack direction.
_ATTACK_X = {"red": 1.0, "blue": -1.0}
OPPONENT_SIDE = {t: np.array([lm.id for lm in FIELD.landmarks if lm.x * s > 0]) for t, s in _ATTACK_X.items()}
OWN_SIDE = {t: np.array([lm.id for lm in FIELD.landmarks if lm.x * s < 0]) for t, s in _ATTACK_X.items()}


class StillPolicy(BasePolicy):
    """Stands still, head straight."""

    name = "still"

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        return np.zeros(self._space(agent).shape, dtype=np.float32)


class RandomPolicy(BasePolicy):
    """Uniform random actions from its own seeded Generator."""

    name = "random"

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        sp = self._space(agent)
        return self.rng.uniform(sp.low, sp.high).astype(np.float32)


@dataclass
class _ChaserMemory:
    last_ball_bearing: float = 0.0
    last_ball_distance: float = 10.0
    frames_since_aligned: int = 10_000
    frames_since_ball: int = 10_000
    frames_since_goal: int = 10_000
    orbit: float = 1.0
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ChaserConfig:
    """Constants of the chaser, with units.

    Attributes:
        approach_gain: Turn command per radian of ball bearing (unitless).
        near_ball: Distance at which the robot starts lining up a kick (m).
        kick_distance: Ball distance under which a kick can hit (m).
        kick_bearing: Ball bearing under which a kick can hit (rad).
        goal_aligned: Opponent goal bearing under which the robot kicks (rad).
        lost_after: Frames without the ball before searching by turning (frames).
        side_cone: A landmark of the opponent's half within this bearing means "facing attack" (rad).
        yield_margin: Yield the ball to a teammate seen this much closer to it (m).
        support_distance: A yielding robot waits this far from the ball (m).
        goalie_reach: The goalie leaves its spot only for a ball nearer than this (m).
        under_chin_frames: A lined-up ball that vanished below the image this recently is kicked (frames).
    """

    approach_gain: float = 1.5
    near_ball: float = 0.45
    kick_distance: float = 0.28
    kick_bearing: float = 0.25
    goal_aligned: float = 0.45
    lost_after: int = 15
    side_cone: float = 0.5
    yield_margin: float = 0.25
    support_distance: float = 0.9
    goalie_reach: float = 0.9
    under_chin_frames: int = 6


class ChaserPolicy(BasePolicy):
    """Walks to the ball it sees and kicks it towards the opponent goal."""

    name = "chaser"

    def __init__(self, config: ChaserConfig = ChaserConfig()) -> None:
        super().__init__()
        self.config = config
        self.memory: dict[str, _ChaserMemory] = {}

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.memory.clear()

    def _teammate_closer(self, robots: np.ndarray, ball_d: float, ball_b: float) -> bool:
        """Whether a robot of my colour that I see stands nearer the ball than I do."""
        mates = robots[(robots[:, 0] > 0.5) & (robots[:, 3] > 0.5)]
        if len(mates) == 0:
            return False
        bx, by = ball_d * math.cos(ball_b), ball_d * math.sin(ball_b)
        mx, my = mates[:, 1] * np.cos(mates[:, 2]), mates[:, 1] * np.sin(mates[:, 2])
        return bool(np.min(np.hypot(mx - bx, my - by)) + self.config.yield_margin < ball_d)

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        sp = self._space(agent)
        action = np.zeros(sp.shape, dtype=np.float32)
        layout = self.layouts[agent]
        o = layout.decode(observation)
        mem = self.memory.setdefault(agent, _ChaserMemory(orbit=1.0 if int(agent.rsplit("_", 1)[1]) % 2 else -1.0))
        if o["penalized"] > 0.5 or np.argmax(o["game_state"]) != PLAYING:
            return action
        c = self.config
        team = agent.split("_")[0]
        ball_seen, ball_d, ball_b = o["ball"]
        goal = o["landmarks"][OPPONENT_GOAL[team]]
        if goal[0] > 0.5:
            mem.frames_since_goal = 0
        else:
            mem.frames_since_goal += 1
        if ball_seen > 0.5:
            mem.frames_since_ball = 0
            mem.last_ball_bearing = float(ball_b)
            mem.last_ball_distance = float(ball_d)
            action[3] = np.clip(ball_b / (88 * math.pi / 180), -1, 1)
            goalie = agent.endswith("_0")
            if (goalie and ball_d > c.goalie_reach) or self._teammate_closer(o["robots"], ball_d, ball_b):
                # Hold back: face the ball, keep the support distance (the goalie just watches).
                action[2] = np.clip(c.approach_gain * ball_b, -1, 1)
                if not goalie:
                    action[0] = np.clip(ball_d - c.support_distance, -0.5, 0.5)
                return action
            if ball_d > c.near_ball:
                action[0] = 1.0 if abs(ball_b) < 0.6 else 0.3
                action[2] = np.clip(c.approach_gain * ball_b, -1, 1)
                return action
            lms = o["landmarks"]
            ahead = (lms[:, 0] > 0.5) & (np.abs(lms[:, 2]) < c.side_cone)
            facing_attack = ahead[OPPONENT_SIDE[team]].any() and not ahead[OWN_SIDE[team]].any()
            # Trust the goal's own bearing when it is in view, the landmarks of its half otherwise.
            aligned = abs(goal[2]) < c.goal_aligned if goal[0] > 0.5 else facing_attack
            mem.frames_since_aligned = 0 if aligned else mem.frames_since_aligned + 1
            if aligned:
                action[0] = 0.6
                action[2] = np.clip(2.0 * ball_b, -1, 1)
                action[1] = np.clip(2.0 * math.sin(ball_b) * ball_d, -1, 1)
                if ball_d < c.kick_distance and abs(ball_b) < c.kick_bearing:
                    action[4] = 1.0
                return action
            # Orbit the ball: step sideways and turn back towards it, until the goal shows.
            if goal[0] > 0.5:
                mem.orbit = -1.0 if goal[2] > 0 else 1.0
            action[1] = mem.orbit * 0.8
            action[2] = np.clip(2.0 * ball_b - mem.orbit * 0.35, -1, 1)
            action[0] = np.clip(2.0 * (ball_d - 0.25), -0.5, 0.5)
            return action
        mem.frames_since_ball += 1
        mem.frames_since_aligned += 1
        if (mem.frames_since_ball <= c.under_chin_frames and mem.last_ball_distance < c.near_ball
                and abs(mem.last_ball_bearing) < c.kick_bearing
                and mem.frames_since_aligned <= 2 * c.under_chin_frames):
            # The ball was just in front and lined up: it has slipped below the image, so kick.
            action[0] = 0.4
            action[4] = 1.0
            return action
        if agent.endswith("_0"):
            action[2] = 0.3  # the goalie looks around from its spot
            return action
        if mem.frames_since_ball < c.lost_after:
            # Just lost it: keep turning towards where it was, head following.
            action[2] = np.clip(c.approach_gain * mem.last_ball_bearing, -1, 1)
            action[0] = 0.3
        else:
            # Search: turn towards the side it was last seen, head sweeping; every few seconds walk
            # a little, so a ball hidden behind a robot or out of range comes into view.
            action[2] = 0.6 if mem.last_ball_bearing >= 0 else -0.6
            action[3] = math.sin(mem.frames_since_ball / 10.0)
            if (mem.frames_since_ball // 60) % 2 == 1:
                action[0], action[2] = 0.8, 0.1 * action[2]
        return action


__all__ = ["N_MOTION", "ChaserConfig", "ChaserPolicy", "RandomPolicy", "StillPolicy"]
