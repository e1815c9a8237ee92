"""The belief vector: what one robot believes, as a fixed-size float vector, and its typed decoder.

This is the ``obs_mode="belief"`` observation. It is built only from the robot's own stack (pose
estimate, world model, teammates' messages) and the game controller; nothing in it comes from the
simulator's truth. Positions are in the *team frame*: the robot's own goal at -x and the attack
towards +x, whichever colour it plays (blue's field coordinates are rotated by 180 degrees), so
one policy or one behaviour serves both teams.

:func:`belief_layout` gives the layout (it starts with the shared game blocks of
:func:`cmdash_team.layout.game_blocks`); :class:`BeliefEncoder` writes a row from a world model;
:func:`decode_belief` turns a row back into a :class:`Belief` of small typed records, which is what
the scripted behaviours read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cmdash_team.game import GAME_STATES
from cmdash_team.layout import Block, Layout, game_blocks
from cmdash_team.vision.percepts import TEAM_RED
from cmdash_team.world_model import Source, WorldModel
from cmdash_team.world_model import kernels as K

MAX_ROBOT_SLOTS = K.MAX_ROBOT_SLOTS_
MAX_AGE = K.MAX_AGE_  # s; older estimates are reported at this age
MAX_STD = K.MAX_STD_  # m
TEAMMATE_FIELDS = K.TEAMMATE_FIELDS_
ROBOT_FIELDS = K.ROBOT_FIELDS_
_POS = 4.0  # bound of team-frame coordinates (m); the world's walls are inside 3.2 x 2.2


def belief_layout(team_size: int, comm_in: int = 0) -> Layout:
    """The belief layout for a team of ``team_size`` and ``comm_in`` received message floats."""
    mates = max(team_size - 1, 0)
    blocks = game_blocks() + [
        Block("pose", (4,), -_POS, _POS, "own pose estimate: x, y (m), cos, sin of heading (team frame)"),
        Block("pose_quality", (3,), 0, MAX_STD, "localization confidence [0, 1], position std (m), heading std (rad)"),
        Block("ball_belief", (10,), -_POS, MAX_AGE,
              "valid, x, y (m), vx, vy (m/s), age (s), std (m), source one-hot: own vision, teammate, memory"),
        Block("ball_relative", (2,), -math.pi, 2 * _POS, "best ball estimate from the own pose: distance (m), bearing (rad)"),
        Block("ball_occluder", (3,), -_POS, _POS,
              "1 if a robot model now stands where the ball was last seen, and that robot's x, y (m)"),
        Block("robots", (MAX_ROBOT_SLOTS, ROBOT_FIELDS), -_POS, MAX_AGE,
              "robot models, nearest first: present, x, y (m), vx, vy (m/s), has velocity, teammate, opponent, age (s)"),
        Block("teammates", (mates, TEAMMATE_FIELDS), -_POS, MAX_AGE,
              "per teammate (by index): heard, x, y, cos, sin, confidence, age (s), role, intent, "
              "ball valid, ball x, ball y"),
    ]
    if comm_in:
        blocks.append(Block("comm", (comm_in,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


#: The belief blocks in the order they lie in a row, contiguous (``BeliefEncoder`` relies on it).
_BELIEF_BLOCKS = ("pose", "pose_quality", "ball_belief", "ball_relative", "ball_occluder", "robots", "teammates")


class BeliefEncoder:
    """Writes the belief rows (everything after the game blocks) of a batch of world models.

    One compiled call (:func:`cmdash_team.world_model.kernels.write_belief_rows`) writes every
    robot's row straight from the world models' arrays.

    Args:
        layout: The belief layout the rows follow.
        world_models: World models sharing one ``WorldArrays``, in the order of its rows (and of
            the rows written). A red robot's rows are in field coordinates; a blue robot's are
            rotated by 180 degrees (the team frame).
    """

    def __init__(self, layout: Layout, world_models: Sequence[WorldModel]) -> None:
        self.layout = layout
        sl = layout.slices
        #: The part of a row the encoder writes: the belief blocks, from "pose" to "teammates".
        self.span = slice(sl["pose"].start, sl["teammates"].stop)
        stops = [sl[name].stop for name in _BELIEF_BLOCKS]
        if [sl[name].start for name in _BELIEF_BLOCKS[1:]] != stops[:-1]:
            raise ValueError(f"the belief blocks {_BELIEF_BLOCKS} must follow each other in the layout")
        sizes = {"pose": 4, "pose_quality": 3, "ball_belief": 10, "ball_relative": 2, "ball_occluder": 3,
                 "robots": MAX_ROBOT_SLOTS * ROBOT_FIELDS}
        if any(sl[name].stop - sl[name].start != size for name, size in sizes.items()):
            raise ValueError(f"the belief blocks must have the sizes {sizes}")
        self._mate_slots = (sl["teammates"].stop - sl["teammates"].start) // TEAMMATE_FIELDS
        self._arrays = world_models[0]._arrays
        if [(wm._arrays, wm._row) for wm in world_models] != [(self._arrays, k) for k in range(len(self._arrays))]:
            raise ValueError("the world models must be the rows of one WorldArrays, in order")
        self._robot_ids = np.array([wm.robot_id for wm in world_models], np.int64)
        self._teams = np.array([wm.team for wm in world_models], np.int64)
        self._signs = np.array([1.0 if wm.team == TEAM_RED else -1.0 for wm in world_models])

    def write(self, rows: np.ndarray, covariances: np.ndarray) -> None:
        """Fill each world model's row of ``rows`` (``(n, layout.size)``, float64) with its belief blocks.

        Args:
            rows: The rows; the game blocks are the env's to write.
            covariances: ``(n, 3, 3)`` the pose estimates' covariances (their diagonals give the stds).
        """
        a = self._arrays
        K.write_belief_rows(rows, self.span.start, self._mate_slots, self._robot_ids, self._teams, self._signs,
                            np.ascontiguousarray(covariances, np.float64), a.frames, a.params, a.models, a.counts,
                            a.balls, a.mates)


# -- the typed view ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class BallBelief:
    """The best ball estimate (team frame). ``valid`` is False when the robot has none."""

    valid: bool
    position: np.ndarray
    velocity: np.ndarray
    age: float
    std: float
    source: Source | None
    distance: float
    bearing: float


@dataclass(frozen=True)
class RobotBelief:
    """One robot model (team frame). ``velocity`` is None when the model has no estimate."""

    position: np.ndarray
    velocity: np.ndarray | None
    teammate: bool
    opponent: bool
    age: float


@dataclass(frozen=True)
class TeammateBelief:
    """The latest report of one teammate (team frame)."""

    index: int
    pose: np.ndarray
    confidence: float
    age: float
    role: int
    intent: int
    ball: np.ndarray | None


@dataclass(frozen=True)
class Belief:
    """A decoded belief observation.

    Attributes:
        game_state: "initial", "ready", "set", "playing" or "finished".
        penalized: Whether the robot is serving a removal.
        own_kickoff: Whether the robot's team has the kick-off.
        score: Goals (own, opponent).
        clock: Fraction of the half left.
        pose: ``(x, y, theta)`` own pose estimate (team frame).
        confidence: Localization confidence in [0, 1].
        ball: The best ball estimate.
        ball_occluder: Team-frame position of the robot standing where the ball was last seen, or None.
        robots: Robot models, nearest first.
        teammates: Teammates heard from, by index.
        holding: Whether the ball is held under the chin.
        kicking: Whether a kick motion runs.
        hold_time: Seconds the ball has been held.
        head_pan: Head pan (rad).
        comm: Received learned message floats.
    """

    game_state: str
    penalized: bool
    own_kickoff: bool
    score: tuple[float, float]
    clock: float
    pose: np.ndarray
    confidence: float
    ball: BallBelief
    ball_occluder: np.ndarray | None
    robots: list[RobotBelief] = field(default_factory=list)
    teammates: list[TeammateBelief] = field(default_factory=list)
    holding: bool = False
    kicking: bool = False
    hold_time: float = 0.0
    head_pan: float = 0.0
    comm: np.ndarray = field(default_factory=lambda: np.zeros(0))


def decode_belief(layout: Layout, vector: np.ndarray) -> Belief:
    """Turn one belief observation into a :class:`Belief`."""
    d = layout.decode(np.asarray(vector, dtype=np.float64))
    px, py, c, s = d["pose"]
    b = d["ball_belief"]
    src = int(np.argmax(b[7:10])) if b[7:10].any() else None
    ball = BallBelief(valid=bool(b[0] > 0.5), position=b[1:3].copy(), velocity=b[3:5].copy(), age=float(b[5]),
                      std=float(b[6]), source=Source(src) if src is not None else None,
                      distance=float(d["ball_relative"][0]), bearing=float(d["ball_relative"][1]))
    robots = [RobotBelief(position=r[1:3].copy(), velocity=r[3:5].copy() if r[5] > 0.5 else None,
                          teammate=bool(r[6] > 0.5), opponent=bool(r[7] > 0.5), age=float(r[8]))
              for r in d["robots"] if r[0] > 0.5]
    mates = []
    for k, t in enumerate(d["teammates"]):
        if t[0] > 0.5:
            mates.append(TeammateBelief(index=k, pose=np.array([t[1], t[2], math.atan2(t[4], t[3])]),
                                        confidence=float(t[5]), age=float(t[6]), role=int(round(t[7])),
                                        intent=int(round(t[8])), ball=t[10:12].copy() if t[9] > 0.5 else None))
    occ = d["ball_occluder"]
    return Belief(
        game_state=GAME_STATES[int(np.argmax(d["game_state"]))], penalized=bool(d["penalized"] > 0.5),
        own_kickoff=bool(d["own_kickoff"] > 0.5), score=(float(d["score"][0]), float(d["score"][1])),
        clock=float(d["clock"]), pose=np.array([px, py, math.atan2(s, c)]), confidence=float(d["pose_quality"][0]),
        ball=ball, ball_occluder=occ[1:3].copy() if occ[0] > 0.5 else None, robots=robots, teammates=mates,
        holding=bool(d["holding"] > 0.5), kicking=bool(d["kicking"] > 0.5), hold_time=float(d["hold_time"]),
        head_pan=float(d["head_pan"]), comm=d["comm"].copy() if "comm" in d else np.zeros(0),
    )
