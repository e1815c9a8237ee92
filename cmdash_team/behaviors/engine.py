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
from dataclasses import replace

import numpy as np

from cmdash_team.belief import Belief
from cmdash_team.robot import RobotSpec
from cmdash_team.world_model import Source

# state_time accumulates 1/30 s steps; a threshold of 0.3 s must hold after nine of them.
_TIME_EPS = 1e-9

FORWARD_KICK, LEFT_HEAD_KICK, RIGHT_HEAD_KICK = 0, 1, 2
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

    __slots__ = ("initial", "state", "state_time", "previous")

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

    __slots__ = ("forward", "sideways", "turn", "head_pan", "kick", "kick_type", "grab")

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

    def write(self, out: np.ndarray, robot: RobotSpec) -> np.ndarray:
        """Write the motion action (fractions of the walk limits, in [-1, 1]) into ``out``.

        Args:
            out: The action vector (length 7 + comm_dim); the comm floats are set to zero.
            robot: Walk and head limits that the fractions refer to.

        Returns:
            ``out``.
        """
        fwd = self.forward / (robot.max_forward if self.forward >= 0.0 else robot.max_backward)
        out[:] = 0.0
        out[0] = _clip1(fwd)
        out[1] = _clip1(self.sideways / robot.max_sideways)
        out[2] = _clip1(self.turn / robot.max_turn)
        out[3] = _clip1(self.head_pan / robot.head_pan_limit)
        out[4] = 1.0 if self.kick else 0.0
        out[5] = _KICK_TYPE_VALUE[self.kick_type]
        out[6] = 1.0 if self.grab else -1.0
        return out


def _clip1(v: float) -> float:
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


def clip(v: float, lo: float, hi: float) -> float:
    """``v`` limited to ``[lo, hi]`` (scalar; cheaper than ``numpy.clip`` on floats)."""
    return lo if v < lo else (hi if v > hi else v)


def wrap(a: float) -> float:
    """An angle wrapped to [-pi, pi] (rad)."""
    return math.remainder(a, 2.0 * math.pi)


class Frame:
    """The floats of one belief that behaviours read (team frame: own goal at -x).

    Args:
        belief: The decoded belief observation.
        use_comm: If False, teammates' reports are dropped (an empty teammate list, and a ball
            known only from teammates counts as unknown), for the no-communication ablation.
        bounds: ``(|x|, |y|)`` limits of a plausible ball (m): a ball estimate beyond them (a false
            detection, or a teammate's) counts as unknown, and so does a teammate's report of one.

    Attributes:
        belief: The belief itself.
        x, y, theta: Own pose estimate (m, m, rad).
        cos, sin: Cosine and sine of ``theta``.
        confidence: Localization confidence (0..1).
        ball_valid: Whether a ball estimate exists.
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
        teammates: The belief's teammate reports (empty without communication).
        holding, kicking: Chin sensor and kick motion flags.
        hold_time: Seconds the ball has been held.
        head_pan: Current head pan (rad).
    """

    __slots__ = ("belief", "x", "y", "theta", "cos", "sin", "confidence", "ball_valid", "ball_seen", "bx", "by",
                 "bvx", "bvy", "ball_age", "ball_source", "ball_distance", "ball_bearing", "occluder", "robots",
                 "opponents", "mates_seen", "teammates", "holding", "kicking", "hold_time", "head_pan")

    def __init__(self, belief: Belief, use_comm: bool = True, bounds: tuple[float, float] = (math.inf, math.inf)) -> None:
        self.belief = belief
        x, y, th = belief.pose.tolist()
        self.x, self.y, self.theta = x, y, th
        self.cos, self.sin = math.cos(th), math.sin(th)
        self.confidence = belief.confidence
        b = belief.ball
        valid = b.valid and (use_comm or b.source != Source.TEAMMATE)
        if valid:
            bx, by = b.position.tolist()
            valid = abs(bx) <= bounds[0] and abs(by) <= bounds[1]
        self.ball_valid = valid
        self.ball_seen = valid and b.source == Source.VISION
        self.ball_source = b.source if valid else None
        if valid:
            self.bx, self.by = b.position.tolist()
            self.bvx, self.bvy = b.velocity.tolist()
            self.ball_age = b.age
            self.ball_distance = b.distance
            self.ball_bearing = b.bearing
        else:
            self.bx = self.by = self.bvx = self.bvy = 0.0
            self.ball_age = math.inf
            self.ball_distance = math.inf
            self.ball_bearing = 0.0
        occ = belief.ball_occluder
        self.occluder = None if occ is None else tuple(occ.tolist())
        robots, opponents, mates = [], [], []
        for r in belief.robots:
            p = tuple(r.position.tolist())
            robots.append(p)
            (mates if r.teammate else opponents).append(p)
        self.robots, self.opponents, self.mates_seen = robots, opponents, mates
        if not use_comm:
            self.teammates = []
        elif all(t.ball is None or (abs(t.ball[0]) <= bounds[0] and abs(t.ball[1]) <= bounds[1])
                 for t in belief.teammates):
            self.teammates = belief.teammates
        else:
            self.teammates = [t if t.ball is None or (abs(t.ball[0]) <= bounds[0] and abs(t.ball[1]) <= bounds[1])
                              else replace(t, ball=None) for t in belief.teammates]
        self.holding = belief.holding
        self.kicking = belief.kicking
        self.hold_time = belief.hold_time
        self.head_pan = belief.head_pan

    def local(self, px: float, py: float) -> tuple[float, float]:
        """A team-frame point in the robot frame (m): ahead, to the left."""
        dx, dy = px - self.x, py - self.y
        return self.cos * dx + self.sin * dy, -self.sin * dx + self.cos * dy

    def bearing_to(self, px: float, py: float) -> float:
        """Bearing of a team-frame point from the own pose (rad)."""
        return wrap(math.atan2(py - self.y, px - self.x) - self.theta)
