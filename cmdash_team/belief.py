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
from dataclasses import dataclass, field

import numpy as np

from cmdash_team.game import GAME_STATES
from cmdash_team.layout import Block, Layout, game_blocks
from cmdash_team.messaging import TeamMessage
from cmdash_team.vision.percepts import TEAM_UNKNOWN
from cmdash_team.world_model import Source, WorldModel

MAX_ROBOT_SLOTS = 8
MAX_AGE = 30.0  # s; older estimates are reported at this age
MAX_STD = 5.0  # m
TEAMMATE_FIELDS = 12
ROBOT_FIELDS = 9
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


#: The ball source one-hot (own vision, teammate, memory) by ``Source`` value.
_SOURCE_ONE_HOT = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_TWO_PI = 2 * math.pi  # rad, one turn
#: A robot slot's velocity fields (vx, vy, has velocity) when its model has no velocity estimate.
_NO_VELOCITY = (0.0, 0.0, 0.0)
#: The belief blocks in the order they lie in a row, contiguous (``BeliefEncoder`` relies on it).
_BELIEF_BLOCKS = ("pose", "pose_quality", "ball_belief", "ball_relative", "ball_occluder", "robots", "teammates")


class BeliefEncoder:
    """Writes belief rows (everything after the game blocks) from a robot's world model.

    Args:
        layout: The belief layout the rows follow.
        team_sign: +1 for a team attacking +x (red), -1 for blue (its coordinates are rotated).
        team_size: Robots per team (teammate slots are indexed by teammate id, skipping self).
    """

    def __init__(self, layout: Layout, team_sign: float, team_size: int) -> None:
        self.layout = layout
        self.sign = float(team_sign)
        self.team_size = team_size
        sl = layout.slices
        # The belief blocks are contiguous, from "pose" to "teammates": they are built as one flat
        # list of plain floats and written with one assignment (many small numpy writes, or
        # arithmetic on numpy scalars, cost more than the numbers).
        #: The part of a row the encoder writes: the belief blocks, from "pose" to "teammates".
        self.span = slice(sl["pose"].start, sl["teammates"].stop)
        stops = [sl[name].stop for name in _BELIEF_BLOCKS]
        if [sl[name].start for name in _BELIEF_BLOCKS[1:]] != stops[:-1]:
            raise ValueError(f"the belief blocks {_BELIEF_BLOCKS} must follow each other in the layout")
        self._n_mates = (sl["teammates"].stop - sl["teammates"].start) // TEAMMATE_FIELDS
        # Zeros for the blocks of what a robot does not know (no ball, no occluder, empty slots).
        self._no_ball = [0.0] * (sl["ball_relative"].stop - sl["ball_belief"].start)
        self._no_occluder = [0.0] * (sl["ball_occluder"].stop - sl["ball_occluder"].start)
        self._robot_pad = [0.0] * (sl["robots"].stop - sl["robots"].start)
        self._mate_zeros = [0.0] * (self._n_mates * TEAMMATE_FIELDS)
        # Sender -> (its latest message, the team-frame fields that depend on the message alone),
        # so a teammate's pose is turned once per message, not once per frame.
        self._mate_fields: dict[int, tuple] = {}

    def write(self, row: np.ndarray, wm: WorldModel, robot_id: int, pose_std: tuple[float, float]) -> None:
        """Fill ``row``'s belief blocks from ``wm`` (the game blocks are the env's to write)."""
        row[self.span] = self.values(wm, robot_id, pose_std)

    def values(self, wm: WorldModel, robot_id: int, pose_std: tuple[float, float]) -> list[float]:
        """The belief blocks of ``wm`` as one list of floats, in layout order from "pose" to "teammates"."""
        sg = self.sign
        x, y, th = wm.pose_values
        sxy, sth = pose_std
        # "M if M < v else v" is min(v, M), NaN included, without the call.
        v = [sg * x, sg * y, sg * math.cos(th), sg * math.sin(th), wm.pose_confidence,
             MAX_STD if MAX_STD < sxy else sxy, MAX_STD if MAX_STD < sth else sth]

        best = wm.best_ball_values()
        if best is None:
            v += self._no_ball
        else:
            bx, by, bvx, bvy, age, std, source, _ = best
            dx, dy = bx - x, by - y
            v += (1.0, sg * bx, sg * by, sg * bvx, sg * bvy, MAX_AGE if MAX_AGE < age else age,
                  MAX_STD if MAX_STD < std else std)
            v += _SOURCE_ONE_HOT[source]
            v += (math.hypot(dx, dy), math.remainder(math.atan2(dy, dx) - th, _TWO_PI))
        blocker = wm.ball_occluded_by()
        v += self._no_occluder if blocker is None else (1.0, sg * blocker.x, sg * blocker.y)

        models = wm.robots
        n_robot_values = len(v)
        if models:
            own_team = wm.team
            if len(models) > 1:
                # Nearest first; the index breaks distance ties in list order, as a stable sort does.
                order = sorted([((m.x - x) ** 2 + (m.y - y) ** 2, i) for i, m in enumerate(models)])
                models = [models[i] for _, i in order[:MAX_ROBOT_SLOTS]]
            for m in models:
                mv = m.velocity_estimate() if m.in_view else None  # RobotModel.velocity, as floats
                team = m.team
                age = m.age
                v += (1.0, sg * m.x, sg * m.y)
                v += _NO_VELOCITY if mv is None else (sg * mv[0], sg * mv[1], 1.0)
                v += (1.0 if team == own_team else 0.0, 1.0 if team != own_team and team != TEAM_UNKNOWN else 0.0,
                      MAX_AGE if MAX_AGE < age else age)
        v += self._robot_pad[len(v) - n_robot_values :]

        mates = wm.teammate_messages()  # what teammates() holds, without building its records
        if mates and self._n_mates:
            block = self._mate_zeros.copy()
            balls = wm.teammate_ball_positions()
            for msg, age in mates:
                sender = msg.sender
                slot = sender if sender < robot_id else sender - 1
                if not 0 <= slot < self._n_mates:
                    continue
                head, tail = self._message_fields(msg)
                ball = balls.get(sender)
                k = slot * TEAMMATE_FIELDS
                block[k : k + TEAMMATE_FIELDS] = (
                    *head, MAX_AGE if MAX_AGE < age else age, *tail,
                    *((0.0, 0.0, 0.0) if ball is None else (1.0, sg * ball[0], sg * ball[1])))
            v += block
        else:
            v += self._mate_zeros
        return v

    def _message_fields(self, msg: TeamMessage) -> tuple[tuple, tuple]:
        """A teammate's fields before and after its age: (heard, x, y, cos, sin, confidence), (role, intent)."""
        known = self._mate_fields.get(msg.sender)
        if known is not None and known[0] is msg:
            return known[1]
        sg = self.sign
        px, py, pth = map(float, msg.pose)
        fields = ((1.0, sg * px, sg * py, sg * math.cos(pth), sg * math.sin(pth), msg.pose_confidence),
                  (float(msg.role), float(msg.intent)))
        self._mate_fields[msg.sender] = (msg, fields)
        return fields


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
