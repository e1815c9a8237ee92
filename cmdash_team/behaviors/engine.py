"""The behaviour engine: state machines with state time, the motion command, the per-frame view.

Behaviours are hierarchical state machines written as plain code, in the style of CABSL and
rUNSWift: each machine has a current state and the time spent in it (``state_time``); transitions
are ``if`` statements that test the belief and ``state_time`` against named constants, and a
state's action may run a sub-machine (the shooter runs the navigator, the player runs the shooter).

A :class:`Command` is what one frame of behaviour decides, in SI units (m/s, rad/s, rad); it is
turned into the env's motion action (fractions of the walk limits) only at the end, by
:meth:`Command.write`. A :class:`Frame` holds the floats of a :class:`~cmdash_team.belief.Belief`
that the behaviours read, extracted once per frame so the machines do scalar math on Python floats
(numpy scalars cost several times more per operation at this size).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence
from itertools import pairwise
from typing import NamedTuple

import numpy as np

from cmdash_team.belief import ROBOT_FIELDS, TEAMMATE_FIELDS, Belief
from cmdash_team.game import GAME_STATES
from cmdash_team.layout import Layout
from cmdash_team.robot import RobotSpec
from cmdash_team.world_model import Source

# state_time accumulates 1/30 s steps; a threshold of 0.3 s must hold after nine of them.
_TIME_EPS = 1e-9

FORWARD_KICK, LEFT_HEAD_KICK, RIGHT_HEAD_KICK = 0, 1, 2
# Sources as module constants: reading an enum member off its class costs ~60 ns on Python 3.11.
_VISION, _TEAMMATE = Source.VISION, Source.TEAMMATE
_SOURCES = (_VISION, _TEAMMATE, Source.MEMORY)
_TWO_PI = 2.0 * math.pi  # rad
_new_tuple = tuple.__new__
_F32 = np.dtype(np.float32)  # the motion action's dtype, and the belief observation's
# Each game state by its one-hot in the belief vector.
_ONE_HOT_STATES = {tuple(1.0 if k == i else 0.0 for k in range(len(GAME_STATES))): state
                   for i, state in enumerate(GAME_STATES)}
# The env's kick_type component: < -1/3 right head kick, > 1/3 left head kick, else forward.
_KICK_TYPE_VALUE = {FORWARD_KICK: 0.0, LEFT_HEAD_KICK: 1.0, RIGHT_HEAD_KICK: -1.0}


class StateMachine:
    """A state and the time spent in it.

    Args:
        initial: The state to start in.

    Attributes:
        state: The current state's name.
        state_time: Seconds since the machine entered ``state``.
        previous: The state before the last transition (``None`` at first).
    """

    __slots__ = ("initial", "previous", "state", "state_time")

    def __init__(self, initial: str) -> None:
        self.initial = initial
        self.state = initial
        self.state_time = 0.0
        self.previous: str | None = None

    def reset(self, state: str | None = None) -> None:
        """Return to ``state`` (the initial state if omitted) with zero state time."""
        self.state = self.initial if state is None else state
        self.state_time = 0.0
        self.previous = None

    def tick(self, dt: float) -> None:
        """Let ``dt`` seconds pass in the current state (call once per frame, before transitions)."""
        self.state_time += dt

    def goto(self, state: str) -> None:
        """Enter ``state``; its state time starts at zero. Staying in the same state is a no-op."""
        if state != self.state:
            self.previous = self.state
            self.state = state
            self.state_time = 0.0

    def elapsed(self, seconds: float) -> bool:
        """Whether at least ``seconds`` have been spent in the current state."""
        return self.state_time + _TIME_EPS >= seconds


class Command:
    """One frame's motor command, in SI units, before it becomes a motion action.

    Attributes:
        forward: Forward walk speed (m/s; negative walks backwards).
        sideways: Sideways walk speed (m/s; + to the robot's left).
        turn: Turn rate (rad/s; + counter-clockwise).
        head_pan: Target head pan (rad; + left).
        kick: Whether to fire a kick this frame.
        kick_type: ``FORWARD_KICK``, ``LEFT_HEAD_KICK`` or ``RIGHT_HEAD_KICK``.
        grab: Whether to take (or keep holding) the ball.
    """

    __slots__ = ("forward", "grab", "head_pan", "kick", "kick_type", "sideways", "turn")

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Stand still, head straight, no kick, no grab."""
        self.forward = 0.0
        self.sideways = 0.0
        self.turn = 0.0
        self.head_pan = 0.0
        self.kick = False
        self.kick_type = FORWARD_KICK
        self.grab = False

    def stop_walk(self) -> None:
        """Zero the walk, keep head, kick and grab."""
        self.forward = self.sideways = self.turn = 0.0

    def fractions(self, robot: RobotSpec) -> tuple[float, float, float, float, float, float, float]:
        """The seven motion components (fractions of the walk and head limits, kick, kick type, grab)."""
        fwd = self.forward / (robot.max_forward if self.forward >= 0.0 else robot.max_backward)
        side = self.sideways / robot.max_sideways
        turn = self.turn / robot.max_turn
        pan = self.head_pan / robot.head_pan_limit
        # Each limited to [-1, 1] by conditionals written out (four clip() calls cost a fifth of the method).
        return (-1.0 if fwd < -1.0 else (1.0 if fwd > 1.0 else fwd),
                -1.0 if side < -1.0 else (1.0 if side > 1.0 else side),
                -1.0 if turn < -1.0 else (1.0 if turn > 1.0 else turn),
                -1.0 if pan < -1.0 else (1.0 if pan > 1.0 else pan),
                1.0 if self.kick else 0.0, _KICK_TYPE_VALUE[self.kick_type], 1.0 if self.grab else -1.0)

    def write(self, out: np.ndarray, robot: RobotSpec) -> np.ndarray:
        """Write the motion action (fractions of the walk limits, in [-1, 1]) into ``out``.

        Args:
            out: The action vector (length 7 + comm_dim); the comm floats are set to zero.
            robot: Walk and head limits that the fractions refer to.

        Returns:
            ``out``.
        """
        # Two slice writes instead of one per element (each numpy item write has a fixed cost).
        out[:7] = self.fractions(robot)
        out[7:] = 0.0
        return out

    def action(self, robot: RobotSpec, comm_dim: int = 0) -> np.ndarray:
        """A new float32 motion action (as :meth:`write` fills it) with ``comm_dim`` zero comm floats."""
        # One array built from the tuple costs half of zeros() plus a slice write.
        return np.array(self.fractions(robot) + (0.0,) * comm_dim, _F32)


def clip(v: float, lo: float, hi: float) -> float:
    """``v`` limited to ``[lo, hi]`` (scalar; cheaper than ``numpy.clip`` on floats)."""
    return lo if v < lo else (hi if v > hi else v)


def wrap(a: float) -> float:
    """An angle wrapped to [-pi, pi] (rad)."""
    return math.remainder(a, _TWO_PI)


def _beyond(x: float, y: float, bounds: tuple[float, float]) -> bool:
    """Whether a teammate's reported ball at ``(x, y)`` lies beyond the ``(|x|, |y|)`` ``bounds``
    (m) of a plausible ball (a NaN coordinate is not beyond them)."""
    return abs(x) > bounds[0] or abs(y) > bounds[1]


# A frame's robot models: all of them, the opponents (and unknown), the teammates seen.
_Models = tuple[list[tuple[float, float]], list[tuple[float, float]], list[tuple[float, float]]]


class Mate(NamedTuple):
    """A teammate's latest report, as floats (team frame).

    Attributes:
        slot: Its slot in the belief (teammates are indexed skipping the robot itself).
        x, y, theta: Its reported pose (m, m, rad).
        confidence: Its localization confidence (0..1).
        age: Age of the report (s).
        role: The role it announced (a ``Role`` value; 0 if none).
        ball: Its own ball estimate ``(x, y)`` (m), or ``None``.
    """

    slot: int
    x: float
    y: float
    theta: float
    confidence: float
    age: float
    role: int
    ball: tuple[float, float] | None


class Frame:
    """The floats of one belief that behaviours read (team frame: own goal at -x).

    Build it from a decoded :class:`~cmdash_team.belief.Belief` (``Frame(belief)``), or straight
    from an observation vector with :class:`BeliefReader` (the policy's fast path; a test checks that
    both give the same frame).

    Args:
        belief: The decoded belief observation.
        use_comm: If False, teammates' reports are dropped (an empty teammate list, and a ball
            known only from teammates counts as unknown), for the no-communication ablation.
        bounds: ``(|x|, |y|)`` limits of a plausible ball (m): a ball estimate beyond them (a false
            detection, or a teammate's) counts as unknown, and so does a teammate's report of one.

    Attributes:
        game_state: The game controller's state ("initial", "ready", "set", "playing", "finished").
        penalized: Whether the robot serves a removal.
        own_kickoff: Whether the own team has the kick-off.
        x, y, theta: Own pose estimate (m, m, rad).
        cos, sin: Cosine and sine of ``theta``.
        confidence: Localization confidence (0..1).
        ball_valid: Whether a (plausible) ball estimate exists.
        ball_seen: Whether the estimate is the robot's own recent vision.
        bx, by: Ball position (m).
        bvx, bvy: Ball velocity (m/s).
        ball_age: Age of the estimate (s).
        ball_source: Its source, or ``None``.
        ball_distance, ball_bearing: Ball distance (m) and bearing (rad) from the own pose.
        occluder: ``(x, y)`` of the robot hiding the ball, or ``None``.
        robots: ``(x, y)`` of every robot model.
        opponents: ``(x, y)`` of models that are not known teammates (opponents and unknown).
        mates_seen: ``(x, y)`` of models known to be teammates.
        holding, kicking: Chin sensor and kick motion flags.
        hold_time: Seconds the ball has been held.
        head_pan: Current head pan (rad).
    """

    __slots__ = (
        "_bounds",
        "_mates",
        "_mates_seen",
        "_mates_src",
        "_models_src",
        "_opponents",
        "_robots",
        "_use_comm",
        "ball_age",
        "ball_bearing",
        "ball_distance",
        "ball_seen",
        "ball_source",
        "ball_valid",
        "bvx",
        "bvy",
        "bx",
        "by",
        "confidence",
        "cos",
        "game_state",
        "head_pan",
        "hold_time",
        "holding",
        "kicking",
        "occluder",
        "own_kickoff",
        "penalized",
        "sin",
        "theta",
        "x",
        "y",
    )

    def __init__(self, belief: Belief, use_comm: bool = True,
                 bounds: tuple[float, float] = (math.inf, math.inf)) -> None:
        b = belief.ball
        occ = belief.ball_occluder
        x, y, th = belief.pose.tolist()
        bx, by = b.position.tolist()
        bvx, bvy = b.velocity.tolist()
        mates = [Mate(t.index, *t.pose.tolist(), t.confidence, t.age, t.role,
                      None if t.ball is None else tuple(t.ball.tolist())) for t in belief.teammates]
        robots = [tuple(r.position.tolist()) for r in belief.robots]
        seen = [p for p, r in zip(robots, belief.robots, strict=True) if r.teammate]
        others = [p for p, r in zip(robots, belief.robots, strict=True) if not r.teammate]
        self._set(belief.game_state, belief.penalized, belief.own_kickoff, x, y, th, belief.confidence,
                  b.valid, b.source, bx, by, bvx, bvy, b.age, b.distance, b.bearing,
                  None if occ is None else tuple(occ.tolist()), belief.holding, belief.kicking, belief.hold_time,
                  belief.head_pan, use_comm, bounds)
        self._models_src, self._mates_src = (robots, others, seen), mates

    def _set(self, game_state: str, penalized: bool, own_kickoff: bool, x: float, y: float, theta: float,
             confidence: float, ball_valid: bool, source: Source | None, bx: float, by: float, bvx: float, bvy: float,
             ball_age: float, ball_distance: float, ball_bearing: float, occluder: tuple[float, float] | None,
             holding: bool, kicking: bool, hold_time: float, head_pan: float, use_comm: bool,
             bounds: tuple[float, float]) -> None:
        """Set the scalars; the robot models and teammates are read on first use (see :meth:`_read_models`)."""
        self.game_state, self.penalized, self.own_kickoff = game_state, penalized, own_kickoff
        self.x, self.y, self.theta = x, y, theta
        self.cos, self.sin = math.cos(theta), math.sin(theta)
        self.confidence = confidence
        lim_x, lim_y = bounds
        valid = (ball_valid and (use_comm or source != _TEAMMATE)
                 and abs(bx) <= lim_x and abs(by) <= lim_y)
        self.ball_valid = valid
        self.ball_seen = valid and source == _VISION
        if valid:
            self.ball_source = source
            self.bx, self.by, self.bvx, self.bvy = bx, by, bvx, bvy
            self.ball_age, self.ball_distance, self.ball_bearing = ball_age, ball_distance, ball_bearing
        else:
            self.ball_source = None
            self.bx = self.by = self.bvx = self.bvy = 0.0
            self.ball_age = self.ball_distance = math.inf
            self.ball_bearing = 0.0
        self.occluder = occluder
        # Robot models too: about half of the frames (walking with no path check, set, penalized) never read them.
        self._robots = None
        # Teammates are built on first use: only role assignment and passing read them.
        self._mates, self._use_comm, self._bounds = None, use_comm, bounds
        self.holding, self.kicking, self.hold_time, self.head_pan = holding, kicking, hold_time, head_pan

    def _read_models(self) -> None:
        """Fill the three robot-model lists (the ones taken from the Belief)."""
        self._robots, self._opponents, self._mates_seen = self._models_src

    def _heard(self) -> list[Mate]:
        """A new list of the teammates' reports (the Belief's), a ball beyond the bounds dropped."""
        bounds = self._bounds
        return [m if m.ball is None or not _beyond(*m.ball, bounds) else m._replace(ball=None) for m in self._mates_src]

    @property
    def robots(self) -> list[tuple[float, float]]:
        """``(x, y)`` of every robot model."""
        if self._robots is None:
            self._read_models()
        return self._robots

    @property
    def opponents(self) -> list[tuple[float, float]]:
        """``(x, y)`` of the models that are not known teammates (opponents and unknown)."""
        if self._robots is None:
            self._read_models()
        return self._opponents

    @property
    def mates_seen(self) -> list[tuple[float, float]]:
        """``(x, y)`` of the models known to be teammates."""
        if self._robots is None:
            self._read_models()
        return self._mates_seen

    @property
    def teammates(self) -> list[Mate]:
        """Teammates' reports (:class:`Mate`; empty without communication; implausible balls dropped)."""
        mates = self._mates
        if mates is None:
            mates = self._mates = self._heard() if self._use_comm else []
        return mates

    def local(self, px: float, py: float) -> tuple[float, float]:
        """A team-frame point in the robot frame (m): ahead, to the left."""
        dx, dy = px - self.x, py - self.y
        return self.cos * dx + self.sin * dy, -self.sin * dx + self.cos * dy

    def bearing_to(self, px: float, py: float) -> float:
        """Bearing of a team-frame point from the own pose (rad), wrapped as :func:`wrap` does."""
        return math.remainder(math.atan2(py - self.y, px - self.x) - self.theta, _TWO_PI)


class BeliefReader:
    """Builds :class:`Frame` objects straight from belief observation vectors.

    Equivalent to ``Frame(decode_belief(layout, vector))`` but several times cheaper: it copies the
    vector's bytes once and unpacks only the floats it needs from them, with :class:`struct.Struct`
    formats that skip the others as padding: the scalars in one call per frame, and on first use the
    robot slots (read through a float view of the bytes) and each teammate slot in one call each,
    instead of building a dict of arrays and the typed records.

    Args:
        layout: The belief layout (:func:`cmdash_team.belief.belief_layout`).
    """

    def __init__(self, layout: Layout) -> None:
        sl = layout.slices
        missing = [n for n in ("game_state", "pose", "ball_belief", "robots", "teammates") if n not in sl]
        if missing:
            raise ValueError(f"not a belief layout: no blocks {missing}")
        if sl["game_state"].stop - sl["game_state"].start != len(GAME_STATES):
            raise ValueError(f"not a belief layout: the game_state block is not a one-hot of {GAME_STATES}")
        p, b, r, o = (sl[n].start for n in ("pose", "ball_belief", "ball_relative", "ball_occluder"))
        # The order of the unpacking in frame(), which is their order in the vector: game state
        # one-hot (of the five GAME_STATES), flags, head pan and hold time, pose, ball (valid, x, y,
        # vx, vy, age, source one-hot), ball distance and bearing, occluder (flag, x, y).
        scalars = [*range(sl["game_state"].start, sl["game_state"].stop),
                   *(sl[n].start for n in ("penalized", "own_kickoff", "head_pan", "holding", "kicking", "hold_time")),
                   p, p + 1, p + 2, p + 3, sl["pose_quality"].start,
                   b, b + 1, b + 2, b + 3, b + 4, b + 5, b + 7, b + 8, b + 9, r, r + 1, o, o + 1, o + 2]
        self.robots = range(sl["robots"].start, sl["robots"].stop, ROBOT_FIELDS)
        # A teammate slot's fields as mates() unpacks them: all but the intent (heard, x, y, cos,
        # sin, confidence, age, role, ball valid, ball x, ball y).
        mate_fields = (0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11)
        mates = range(sl["teammates"].start, sl["teammates"].stop, TEAMMATE_FIELDS)
        # Per item code (native float32 "f", and float64 "d" for anything else): the unpackers of the
        # scalars and of one teammate slot, and per teammate slot its index and byte offset.
        self.unpack = {code: (_unpacker(scalars, code), _unpacker(mate_fields, code),
                              [(k, i * struct.calcsize(code)) for k, i in enumerate(mates)])
                       for code in "fd"}

    def frame(self, vector: np.ndarray, use_comm: bool = True,
              bounds: tuple[float, float] = (math.inf, math.inf)) -> Frame:
        """The :class:`Frame` of one belief observation."""
        # A copy of the bytes: a frame's lazily read slots stay independent of later writes to the vector.
        dtype = vector.dtype
        code = "f" if dtype is _F32 or dtype == _F32 else "d"
        raw = (vector if code == "f" else np.asarray(vector, np.float64)).tobytes()  # float64: exact for all
        (g0, g1, g2, g3, g4, pen, kick_off, pan, hold, kicking, hold_time, x, y, c, s, conf, valid, bx, by, bvx, bvy,
         age, s0, s1, s2, distance, bearing, occ, ox, oy) = self.unpack[code][0](raw)
        states = (g0, g1, g2, g3, g4)
        # A clean one-hot is looked up; anything else is read as its (first) largest item.
        state = _ONE_HOT_STATES.get(states)
        if state is None:
            state = GAME_STATES[states.index(max(states))]
        source = None
        if s0 > 0.0 or s1 > 0.0 or s2 > 0.0:
            source = _SOURCES[0 if s0 >= s1 and s0 >= s2 else (1 if s1 >= s2 else 2)]
        f = _VectorFrame.__new__(_VectorFrame)
        f._set(state, pen > 0.5, kick_off > 0.5, x, y, math.atan2(s, c), conf,
               valid > 0.5, source, bx, by, bvx, bvy, age, distance, bearing, (ox, oy) if occ > 0.5 else None,
               hold > 0.5, kicking > 0.5, hold_time, pan, use_comm, bounds)
        f._reader, f._raw, f._code = self, raw, code
        return f

    def models(self, raw: bytes, code: str) -> _Models:
        """The robot-model lists (all, opponents and unknown, teammates) of a vector's bytes."""
        # One plain loop over the slots (a comprehension per list costs several times more), on a
        # float view of the bytes (cheaper here than unpacking all the slots' fields).
        v = memoryview(raw).cast(code)
        robots, opponents, seen = [], [], []
        for i in self.robots:
            if v[i] > 0.5:
                pt = (v[i + 1], v[i + 2])
                robots.append(pt)
                (seen if v[i + 6] > 0.5 else opponents).append(pt)
        return robots, opponents, seen

    def mates(self, raw: bytes, code: str, bounds: tuple[float, float]) -> list[Mate]:
        """The teammates heard from, as :class:`Mate` records, of a vector's bytes.

        A reported ball beyond the ``(|x|, |y|)`` ``bounds`` (m) counts as none, as in :attr:`Frame.teammates`.
        """
        _, fields, slots = self.unpack[code]
        heard = []
        for k, at in slots:
            is_heard, tx, ty, c, s, conf, age, role, has_ball, bx, by = fields(raw, at)
            if is_heard > 0.5:
                # tuple.__new__ makes the record without the NamedTuple's Python-level __new__.
                heard.append(_new_tuple(Mate, (k, tx, ty, math.atan2(s, c), conf, age, round(role),
                                               (bx, by) if has_ball > 0.5 and not _beyond(bx, by, bounds)
                                               else None)))
        return heard


class _VectorFrame(Frame):
    """A :class:`Frame` read by a :class:`BeliefReader`: the slots are unpacked from its bytes on first use."""

    __slots__ = ("_code", "_raw", "_reader")

    def _read_models(self) -> None:
        self._robots, self._opponents, self._mates_seen = self._reader.models(self._raw, self._code)

    def _heard(self) -> list[Mate]:
        return self._reader.mates(self._raw, self._code, self._bounds)


def _unpacker(offsets: Sequence[int], code: str) -> Callable[..., tuple[float, ...]]:
    """``unpack_from`` of a :class:`struct.Struct` that reads the items at ``offsets`` of a vector's bytes.

    The items between the offsets are skipped as padding; an ``unpack_from(buffer, at)`` call reads
    them counted from the byte offset ``at`` and returns Python floats with the items' values.

    Args:
        offsets: Item indices, in increasing order.
        code: The :mod:`struct` code of one item: ``"f"`` (float32) or ``"d"`` (float64).
    """
    if any(b <= a for a, b in pairwise(offsets)):
        raise ValueError(f"the belief blocks are out of their order in the layout (item offsets {list(offsets)})")
    size = struct.calcsize(code)
    parts, at = ["="], 0
    for i in offsets:
        if i > at:
            parts.append(f"{(i - at) * size}x")
        parts.append(code)
        at = i + 1
    return struct.Struct("".join(parts)).unpack_from
