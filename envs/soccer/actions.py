"""The motion action: its space, its layout, and validation of what agents send.

A motion action is a float32 vector in [-1, 1]:

====  ===========  =================================================================
idx   name         meaning
====  ===========  =================================================================
0     forward      fraction of the fast-walk speed; + forward (0.41 m/s), - back (0.29)
1     sideways     fraction of the sideways speed (0.20 m/s); + to the robot's left
2     turn         fraction of the turn rate (3.7 rad/s); + counter-clockwise
3     head_pan     target head pan as a fraction of +-88 deg; + to the left
4     kick         > 0.5 fires a kick when the ball is in the kick zone (or held)
5     kick_type    < -1/3 right head kick, > 1/3 left head kick, otherwise forward kick
6     grab         > 0 grabs the ball under the chin when it is in reach, and holds it
7..   comm         ``comm_dim`` message floats carried to teammates by the radio
====  ===========  =================================================================

With ``action_mode="skills"`` an agent's action is instead one integer, the index of a CMDash
skill (:data:`cmdash_team.behaviors.skills.SKILLS`), which the env runs for the frame on the
robot's own belief.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from gymnasium import spaces
from numba import njit

MOTION_FIELDS = ("forward", "sideways", "turn", "head_pan", "kick", "kick_type", "grab")
N_MOTION = len(MOTION_FIELDS)
KICK_THRESHOLD = 0.5
KICK_TYPE_SPLIT = 1.0 / 3.0
GRAB_THRESHOLD = 0.0

FORWARD_KICK, LEFT_HEAD_KICK, RIGHT_HEAD_KICK = 0, 1, 2

# The largest float64 that float32 rounds to 1.0 (halfway to the next float32, a tie to even):
# an action value is out of the float32 Box exactly when its magnitude is above this.
_ROUNDS_TO_ONE = 1.0 + 2.0**-24


def motion_space(comm_dim: int) -> spaces.Box:
    """The motion action space for ``comm_dim`` message floats."""
    n = N_MOTION + comm_dim
    return spaces.Box(low=-1.0, high=1.0, shape=(n,), dtype=np.float32)


class ActionValidator:
    """Turns an agent -> action dict into one ``(n, dim)`` array, or refuses it whole.

    Bad input raises ``ValueError`` naming the agent and the problem, before anything in the
    world changes. Finite motion values outside [-1, 1] are clipped; the first clip of an episode
    warns. Agents in skills mode send one integer skill index, collected in :attr:`skills`.

    Args:
        dim: Length of a motion action.
        skill_agents: Agent index -> True for agents whose action is a skill index.
        n_skills: Number of skills.
    """

    def __init__(self, dim: int, skill_agents: np.ndarray | None = None, n_skills: int = 0) -> None:
        self.dim = dim
        self.warned = False
        self.skill_agents = skill_agents
        self.n_skills = n_skills
        self.skills = np.zeros(0 if skill_agents is None else len(skill_agents), dtype=np.int64)

    def reset(self) -> None:
        """Start a new episode: the next clip warns again."""
        self.warned = False

    def _skill(self, agent: str, a: object) -> int:
        arr = np.asarray(a)
        if arr.shape not in ((), (1,)) or arr.dtype.kind not in "iu":
            raise ValueError(f"action for {agent} must be one integer skill index, got {a!r}")
        k = int(arr.reshape(()))
        if not 0 <= k < self.n_skills:
            raise ValueError(f"skill index for {agent} must be 0..{self.n_skills - 1}, got {k}")
        return k

    def __call__(self, actions: object, agents: list[str], out: np.ndarray) -> np.ndarray:
        """Validate ``actions`` for the live ``agents`` into ``out`` (rows in ``agents`` order)."""
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict of agent -> action, got {type(actions).__name__}")
        if len(actions) != len(agents) or not all(map(actions.__contains__, agents)):
            missing = [a for a in agents if a not in actions]
            unknown = [a for a in actions if a not in agents]
            parts = []
            if missing:
                parts.append(f"missing actions for {missing}")
            if unknown:
                parts.append(f"actions for unknown or finished agents {unknown}")
            raise ValueError("; ".join(parts) + f" (live agents: {agents})")
        skills = self.skill_agents
        chosen = None if skills is None else self.skills.copy()
        motion = []  # rows of motion actions, when some agents choose skills
        shape = (self.dim,)
        for i, agent in enumerate(agents):
            arr = actions[agent]
            if chosen is not None:
                if skills[i]:
                    chosen[i] = self._skill(agent, arr)
                    continue
                motion.append(i)
            if not isinstance(arr, np.ndarray):
                arr = np.asarray(arr)
            if arr.dtype.kind not in "fiu":
                raise ValueError(f"action for {agent} must be numeric (float), got dtype {arr.dtype}")
            if arr.shape != shape:
                raise ValueError(f"action for {agent} must have shape ({self.dim},), got {arr.shape}")
            out[i] = arr
        if chosen is None:
            self._check_and_clip(actions, agents, out, slice(0, len(agents)))
            return out
        if motion:
            self._check_and_clip(actions, agents, out, motion)
        self.skills[:] = chosen
        return out

    def _check_and_clip(self, actions: dict, agents: list[str], out: np.ndarray, rows: slice | list[int]) -> None:
        """Refuse NaN or infinity in the motion ``rows`` of ``out``; clip them to [-1, 1] (warning once)."""
        largest = _largest_magnitude(out[rows])
        if not math.isfinite(largest):
            index = range(len(agents))[rows] if isinstance(rows, slice) else rows
            bad = [agents[i] for i in index if not np.isfinite(out[i]).all()][0]
            raise ValueError(f"action for {bad} contains NaN or infinity: {np.asarray(actions[bad]).tolist()}")
        # Whether float32 (the space's dtype) puts a value outside [-1, 1] depends on the largest
        # magnitude only: rounding to float32 keeps the order.
        if largest > _ROUNDS_TO_ONE:
            out[rows] = np.clip(out[rows], -1.0, 1.0)
            if not self.warned:
                self.warned = True
                warnings.warn(
                    "an action outside [-1, 1] was clipped (this warning is shown once per episode)",
                    RuntimeWarning,
                    stacklevel=4,
                )


@njit(cache=True)
def _largest_magnitude(values):  # pragma: no cover - compiled
    """The largest ``|v|`` of ``values``, or NaN when any value is NaN or infinite."""
    largest = 0.0
    for v in values.ravel():
        if not math.isfinite(v):
            return np.nan
        largest = max(largest, abs(v))
    return largest
