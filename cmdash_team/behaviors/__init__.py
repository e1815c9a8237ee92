"""The CMDash behaviours (report section 5): hierarchical state machines from belief to motion.

:class:`Player` is the whole behaviour of one robot (game states, roles, skills); it keeps no
state itself, so one Player drives a team, each robot with its own :class:`RobotMemory`.
:class:`Skills` runs one named skill per frame (for ``action_mode="skills"``). The parts:

- :mod:`~cmdash_team.behaviors.engine`: state machines with ``state_time``, the motion command,
  the per-frame view of a belief (:class:`Frame`, built from a ``Belief`` or, cheaper, straight
  from the observation vector by :class:`BeliefReader`).
- :mod:`~cmdash_team.behaviors.navigation`: Go To Point and Avoid (section 5.1).
- :mod:`~cmdash_team.behaviors.shoot`: grab, turn, dodge and kick (section 5.2).
- :mod:`~cmdash_team.behaviors.search`: ball search that reasons about occlusion.
- :mod:`~cmdash_team.behaviors.head`: ball tracking with landmark glances.
- :mod:`~cmdash_team.behaviors.roles`: goalie, attacker, supporter, defender and their spots.
- :mod:`~cmdash_team.behaviors.config`: every constant, with its unit.

Example:
    >>> from cmdash_team.behaviors import Player
    >>> player = Player()
    >>> memory = player.new_memory(index=1, team_size=4)
    >>> action = player.act(belief, memory, np.zeros(7, np.float32))  # doctest: +SKIP
"""

from cmdash_team.behaviors.config import (
    BehaviorConfig,
    HeadConfig,
    NavigationConfig,
    RoleConfig,
    SearchConfig,
    ShootConfig,
)
from cmdash_team.behaviors.engine import BeliefReader, Command, Frame, Mate, StateMachine
from cmdash_team.behaviors.player import Player, RobotMemory
from cmdash_team.behaviors.skills import N_SKILLS, SKILLS, Skills

__all__ = [
    "N_SKILLS",
    "SKILLS",
    "BehaviorConfig",
    "BeliefReader",
    "Command",
    "Frame",
    "HeadConfig",
    "Mate",
    "NavigationConfig",
    "Player",
    "RobotMemory",
    "RoleConfig",
    "SearchConfig",
    "ShootConfig",
    "Skills",
    "StateMachine",
]
