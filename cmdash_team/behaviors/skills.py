"""CMDash skills as discrete actions (for the env's ``action_mode="skills"``).

A skill is one of the scripted behaviours, run for one frame: the policy (learned or hierarchical)
picks a skill index each step and :class:`Skills` turns it, with the robot's belief and memory, into
that frame's motion action. Outside the "playing" state every skill does what the full behaviour
does (walk to the kick-off spot in "ready", stand in "set"), because the rules fix what a robot may
do there. Switching skills restarts the ball handling unless the ball is held, so a new skill does
not inherit a half-finished charge.

====  ====================  ==========================================================================
idx   skill                 what it does
====  ====================  ==========================================================================
0     go_to_ball            walk to the ball with obstacle avoidance and take it; hold it facing the goal
1     dodge_and_shoot       take the ball, turn to the goal, dodge an opponent in front, kick
2     kick_to_goal          take the ball, turn to the goal, kick (no dodge)
3     pass                  take the ball and kick it to the open teammate farthest up the field
4     go_to_role_position   walk to the spot of the robot's role (supporter/defender; goalie: its spot)
5     search_ball           look for the ball: around an occluder, head scan, turn, teammates' reports
6     block_goal            stand between ball and own goal (the goalie inside its area, and clears)
====  ====================  ==========================================================================
"""

from __future__ import annotations

import numpy as np

from cmdash_team.behaviors.config import BehaviorConfig
from cmdash_team.behaviors.engine import Command, Frame, clip
from cmdash_team.behaviors.player import Player, RobotMemory
from cmdash_team.behaviors.shoot import HELD_STATES
from cmdash_team.belief import Belief
from cmdash_team.messaging import Role
from cmdash_team.robot import ERS7

SKILLS = ("go_to_ball", "dodge_and_shoot", "kick_to_goal", "pass", "go_to_role_position", "search_ball",
          "block_goal")
N_SKILLS = len(SKILLS)


class Skills:
    """Runs one CMDash skill for one frame.

    Args:
        config: The behaviour configuration the skills use (navigation, shooting, search, roles).

    Example:
        >>> skills = Skills()
        >>> memory = skills.new_memory(index=1, team_size=4)
        >>> action = skills.act(SKILLS.index("kick_to_goal"), belief, memory)  # doctest: +SKIP
    """

    def __init__(self, config: BehaviorConfig | None = None) -> None:
        self.player = Player(config)
        self.config = self.player.config
        self._runners = (self._go_to_ball, self._dodge_and_shoot, self._kick_to_goal, self._pass,
                         self._go_to_role_position, self._search_ball, self._block_goal)

    def new_memory(self, index: int, team_size: int) -> RobotMemory:
        """A fresh per-robot memory (one per robot, reset it at every episode)."""
        return self.player.new_memory(index, team_size)

    def act(self, skill: int, belief: Belief | Frame, memory: RobotMemory, out: np.ndarray | None = None,
            comm_dim: int = 0) -> np.ndarray:
        """The motion action of ``skill`` for this frame.

        Args:
            skill: Index into :data:`SKILLS`.
            belief: The robot's decoded belief (or its :class:`~cmdash_team.behaviors.engine.Frame`).
            memory: The robot's memory (from :meth:`new_memory`).
            out: Action vector to fill (length 7 + comm_dim); a new float32 one if omitted.
            comm_dim: Message floats in a new action vector (written as zeros).

        Raises:
            ValueError: ``skill`` is not an index of :data:`SKILLS`.
        """
        k = int(skill)
        if k != skill or not 0 <= k < N_SKILLS:
            raise ValueError(f"skill must be an integer index 0..{N_SKILLS - 1} of {SKILLS}, got {skill!r}")
        if memory.skill != k:
            memory.skill = k
            if memory.shooter.machine.state not in HELD_STATES:
                memory.shooter.reset()
            memory.search.stop()
        return self.player.act(belief, memory, out, self._runners[k], comm_dim)

    # -- one runner per skill -----------------------------------------------------------------------
    def _go_to_ball(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        p = self.player
        if p.ball_usable(f):
            p.shoot(f, mem, cmd, dodge=False, passing=False, grab_only=True)
        else:
            p.search_ball(f, mem, cmd)

    def _dodge_and_shoot(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        self.player.attack(f, mem, cmd, dodge=True, passing=False)

    def _kick_to_goal(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        self.player.attack(f, mem, cmd, dodge=False, passing=False)

    def _pass(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        self.player.attack(f, mem, cmd, dodge=False, passing="always")

    def _go_to_role_position(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        p = self.player
        mem.role = mem.roles.assign(f, mem.spots, self.player.dt)
        if mem.goalie and mem.team_size > 1:
            p.block_goal(f, mem, cmd)
        else:
            if mem.role == Role.ATTACKER:
                mem.role = Role.SUPPORTER  # the attacker's "spot" is the ball; stand by it instead
            p.go_to_role_position(f, mem, cmd)

    def _search_ball(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        p = self.player
        if p.ball_usable(f) and not f.holding:
            # Found: the search is over. Turn to face the ball and keep it in view, so that the
            # next skill starts from a robot that sees it.
            mem.search.stop()
            cmd.turn = clip(p.config.search.face_gain * f.ball_bearing, -ERS7.max_turn, ERS7.max_turn)
            mem.head.follow_ball(f, cmd, p.dt)
            return
        p.search_ball(f, mem, cmd)
        # The full behaviour grabs a ball that slipped under the chin for the state that follows;
        # as a skill of its own, searching must not hold the ball (the 3 s holding rule).
        cmd.grab = False

    def _block_goal(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        self.player.block_goal(f, mem, cmd)
