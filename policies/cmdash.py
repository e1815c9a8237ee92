"""The scripted CMDash team and its ablations, acting from the ``belief`` observation alone.

One :class:`CMDashPolicy` drives any number of robots (a whole team): each agent gets its own
:class:`~cmdash_team.behaviors.RobotMemory`, keyed by the agent name, and the observation is
decoded with the agent's layout from :meth:`bind` (:func:`~cmdash_team.belief.decode_belief`, or
its cheaper equivalent :class:`~cmdash_team.behaviors.engine.BeliefReader`).

====================  ==========================================================================
name                  what differs from ``cmdash``
====================  ==========================================================================
``cmdash``            everything: avoidance, dodge, team messages, tracking world model
``cmdash_no_avoid``   Go To Point never switches to Avoid
``cmdash_no_dodge``   a held ball is turned to the goal and kicked, opponent in front or not
``cmdash_no_comm``    teammates' reports ignored: roles from the own belief only
``cmdash_simple_wm``  the robots' world models run the report's simple mode (``world_model_mode``)
====================  ==========================================================================

``world_model_mode`` (``"tracking"`` or ``"simple"``, a class attribute) and :attr:`stack_config`
(the matching :class:`cmdash_team.stack.StackConfig`) say how the env should build the stacks of the
robots this policy drives; the behaviour itself is the same as ``cmdash``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from gymnasium import spaces

from cmdash_team.behaviors import BehaviorConfig, BeliefReader, Frame, Player, RobotMemory
from cmdash_team.belief import TEAMMATE_FIELDS, decode_belief
from cmdash_team.layout import Layout
from cmdash_team.messaging import Intent, Role
from cmdash_team.stack import StackConfig, with_simple_world_model
from policies.base import BasePolicy


def _agent_index(agent: str) -> int:
    try:
        return int(agent.rsplit("_", 1)[1])
    except (IndexError, ValueError):
        raise ValueError(f"agent name {agent!r} is not of the form <team>_<index>") from None


class CMDashPolicy(BasePolicy):
    """The CMDash'07 behaviours as a Policy (``obs_mode="belief"``, ``action_mode="motion"``).

    Args:
        config: Behaviour configuration; the ablation subclasses switch parts of it off.
        fast_decode: Read the observation straight into the behaviours' frame
            (:class:`~cmdash_team.behaviors.engine.BeliefReader`) instead of through
            :func:`~cmdash_team.belief.decode_belief`; both give the same frame (a test checks),
            the fast path costs a fraction of the time.

    Attributes:
        world_model_mode: Robot-model mode the robots' world models should run (``"tracking"``).
        player: The behaviour (configuration only; the memories hold the state).
        memory: Per-agent memories, created on first use and cleared by :meth:`reset`.
    """

    name = "cmdash"
    obs_mode = "belief"
    action_mode = "motion"
    world_model_mode = "tracking"

    def __init__(self, config: BehaviorConfig | None = None, fast_decode: bool = True) -> None:
        super().__init__()
        self.config = self.default_config() if config is None else config
        self.fast_decode = fast_decode
        self.player = Player(self.config)
        self.memory: dict[str, RobotMemory] = {}
        self._team_size: dict[str, int] = {}
        self._readers: dict[str, BeliefReader] = {}
        # Per agent, what act() needs (built on first use): its reader's frame(), its memory, its comm
        # floats, and the frame()'s last two arguments (Player.read's, looked up once).
        self._robots: dict[str, tuple[Callable[..., Frame], RobotMemory, int, bool, tuple[float, float]]] = {}

    @classmethod
    def default_config(cls) -> BehaviorConfig:
        """The configuration of this variant."""
        return BehaviorConfig()

    @property
    def stack_config(self) -> StackConfig:
        """The default stack configuration with the world model in ``world_model_mode``.

        Pass it for the robots this policy drives, e.g. ``soccer_v0.parallel_env(stack={"red":
        policy.stack_config})``; :meth:`stack_for` applies the mode to another base configuration.
        """
        return self.stack_for(StackConfig())

    def stack_for(self, base: StackConfig) -> StackConfig:
        """``base`` with its world model switched to this policy's ``world_model_mode``."""
        if self.world_model_mode == "simple":
            return with_simple_world_model(base)
        return replace(base, world_model=replace(base.world_model, robot_model_mode=self.world_model_mode))

    def bind(self, layouts: dict[str, Layout], action_spaces: dict[str, spaces.Space]) -> None:
        for agent, layout in layouts.items():
            if "teammates" not in layout.slices:
                raise ValueError(f"{self.name} needs the 'belief' observation for {agent}; "
                                 f"its layout has blocks {[b.name for b in layout.blocks]}")
            sl = layout.slices["teammates"]
            self._team_size[agent] = (sl.stop - sl.start) // TEAMMATE_FIELDS + 1
            self._readers[agent] = BeliefReader(layout)
            _agent_index(agent)
        super().bind(layouts, action_spaces)
        for agent in layouts:
            self.memory.pop(agent, None)
            self._robots.pop(agent, None)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        for mem in self.memory.values():
            mem.reset()

    def _memory(self, agent: str) -> RobotMemory:
        mem = self.memory.get(agent)
        if mem is None:
            if agent not in self._team_size:
                raise ValueError(f"{self.name} policy was not bound to agent {agent!r}; call bind() first")
            mem = self.memory[agent] = self.player.new_memory(_agent_index(agent), self._team_size[agent])
        return mem

    def _robot(self, agent: str) -> tuple[Callable[..., Frame], RobotMemory, int, bool, tuple[float, float]]:
        robot = self._robots.get(agent)
        if robot is None:
            comm_dim = self._space(agent).shape[0] - 7
            robot = self._robots[agent] = (self._readers[agent].frame, self._memory(agent), comm_dim,
                                           self.player.config.use_comm, self.player.ball_bounds)
        return robot

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray:
        robot = self._robots.get(agent)
        read, mem, comm_dim, use_comm, bounds = self._robot(agent) if robot is None else robot
        if not self.fast_decode:
            frame = self.player.frame(decode_belief(self.layouts[agent], observation))
        elif type(observation) is np.ndarray:
            frame = read(observation, use_comm, bounds)  # player.read(), written out
        else:
            frame = read(np.asarray(observation), use_comm, bounds)
        return self.player.act(frame, mem, None, None, comm_dim)

    def announcement(self, agent: str) -> tuple[Role, Intent]:
        """The role and intent ``agent`` would put in its team message (``NONE`` before it acted)."""
        mem = self.memory.get(agent)
        if mem is None:
            return Role.NONE, Intent.NONE
        return mem.role, mem.intent


class CMDashNoAvoidPolicy(CMDashPolicy):
    """``cmdash`` without the Avoid state: robots walk straight at their targets."""

    name = "cmdash_no_avoid"

    @classmethod
    def default_config(cls) -> BehaviorConfig:
        return replace(BehaviorConfig(), avoid=False)


class CMDashNoDodgePolicy(CMDashPolicy):
    """``cmdash`` without the dodge: a held ball is turned to the goal and kicked directly."""

    name = "cmdash_no_dodge"

    @classmethod
    def default_config(cls) -> BehaviorConfig:
        return replace(BehaviorConfig(), dodge=False)


class CMDashNoCommPolicy(CMDashPolicy):
    """``cmdash`` ignoring teammates' messages: roles and the ball from the own belief only."""

    name = "cmdash_no_comm"

    @classmethod
    def default_config(cls) -> BehaviorConfig:
        return replace(BehaviorConfig(), use_comm=False)


class CMDashSimpleWMPolicy(CMDashPolicy):
    """``cmdash`` behaviour on the report's simple world model (``world_model_mode = "simple"``)."""

    name = "cmdash_simple_wm"
    world_model_mode = "simple"


CMDASH_POLICIES = {p.name: p for p in (CMDashPolicy, CMDashNoAvoidPolicy, CMDashNoDodgePolicy, CMDashNoCommPolicy,
                                       CMDashSimpleWMPolicy)}

__all__ = ["CMDASH_POLICIES", "CMDashNoAvoidPolicy", "CMDashNoCommPolicy", "CMDashNoDodgePolicy", "CMDashPolicy",
           "CMDashSimpleWMPolicy"]
