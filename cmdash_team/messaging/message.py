"""The team message: what one robot tells its teammates, and its fixed binary encoding.

A message carries the sender's pose estimate and confidence, its own ball estimate with age, up to
``MessageConfig.max_robots`` robot models with velocities, its role and intent, and an optional learned
communication vector. The encoding is fixed-point, little-endian (``struct``) and versioned:

======================  ======  =====================================================================
block                   bytes   layout (``<`` little-endian)
======================  ======  =====================================================================
header                  18      ``B`` version, ``B`` sender, ``B`` role, ``B`` intent, ``B`` flags
                                (bit 0: ball present), ``B`` robot count, ``B`` comm length,
                                ``I`` time (ms), ``hhh`` pose x, y (mm) and theta (1e-4 rad),
                                ``B`` pose confidence (1/255)
ball (if flag bit 0)    12      ``hh`` x, y (mm), ``hh`` vx, vy (mm/s), ``H`` age (ms), ``H`` std (mm)
each robot              12      ``hh`` x, y (mm), ``hh`` vx, vy (mm/s), ``H`` age (ms), ``b`` team
                                (0 red, 1 blue, -1 unknown), ``B`` flags (bit 0: velocity present)
comm vector             2 each  ``e`` (IEEE half precision), values in [-1, 1]
======================  ======  =====================================================================

So a message with a ball and four robots is 78 bytes, which leaves room for 25 comm floats under the
default 128-byte cap (the SPL's packet size). Ages and the ball's standard deviation saturate at
65.535 (s, m) because they grow without bound and "very old" is all a receiver needs to know; every
other value outside its range is an error, since it means the sender is broken.

Fixed point rather than float32 because it halves the size at a resolution (1 mm, 1 mm/s, 0.1 mrad,
1 ms) finer than any estimate a robot can make, and because a decoded message re-encodes to exactly
the same bytes.

Every problem, a wrong type included, raises ``ValueError``: a sender and a receiver each need one
``except`` clause, whatever arrived.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

#: Version byte of the current encoding; decode() rejects any other.
VERSION = 1

_HEADER = struct.Struct("<BBBBBBBIhhhB")
_BALL = struct.Struct("<hhhhHH")
_ROBOT = struct.Struct("<hhhhHbB")
_COMM = 2  # bytes per comm float ('e')

_FLAG_BALL = 0x01
_FLAG_VELOCITY = 0x01
_I16 = 32767
_U16 = 65535
_TEAMS = (-1, 0, 1)
_ANGLE_SCALE = 1e4  # int16 units per radian: 0.1 mrad
# Headings use codes -31415..31415 only: +-pi (31416) would decode to an angle just outside
# [-pi, pi] that wraps to the opposite code, and a decoded message must re-encode to the same bytes.
_ANGLE_MAX = 31415
# encode() never writes -32768, so seeing it means the bytes were not made by encode().
_BEYOND = "team message {} has a value outside the encodable range"


class Role(IntEnum):
    """Roles a robot may announce; the byte may carry any value 0..255 for future roles."""

    NONE = 0
    GOALIE = 1
    ATTACKER = 2
    SUPPORTER = 3
    DEFENDER = 4


class Intent(IntEnum):
    """What a robot is about to do; the byte may carry any value 0..255 for future intents."""

    NONE = 0
    CHASE_BALL = 1
    DRIBBLE = 2
    KICK = 3
    PASS = 4
    POSITION = 5
    SEARCH_BALL = 6
    BLOCK = 7


@dataclass(frozen=True)
class MessageConfig:
    """Limits of the team message encoding.

    Attributes:
        max_bytes: Size cap of one encoded message (bytes); encode() and decode() reject larger ones.
        max_robots: Most robot models one message may carry (count).
        max_team_size: Sender ids are ``0 .. max_team_size - 1`` (count).
    """

    max_bytes: int = 128
    max_robots: int = 4
    max_team_size: int = 5

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_robots", "max_team_size"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"MessageConfig.{name} must be a non-negative int, got {value!r}")
        if not 1 <= self.max_team_size <= 256:
            raise ValueError(f"MessageConfig.max_team_size must be 1..256, got {self.max_team_size}")
        if self.max_robots > 255:
            raise ValueError(f"MessageConfig.max_robots must be <= 255, got {self.max_robots}")
        if self.max_bytes < _HEADER.size:
            raise ValueError(f"MessageConfig.max_bytes must be >= {_HEADER.size} (the header), "
                             f"got {self.max_bytes}")


DEFAULT_MESSAGE_CONFIG = MessageConfig()


class BallReport(NamedTuple):
    """A sender's own ball estimate, in the field frame (a named tuple: cheap to build on decode).

    Attributes:
        position: ``(x, y)`` (m).
        velocity: ``(vx, vy)`` (m/s).
        age: Seconds since the sender last saw the ball, at the message's time (s).
        std: Standard deviation of the position estimate per axis (m).
    """

    position: tuple[float, float]
    velocity: tuple[float, float]
    age: float
    std: float


class RobotReport(NamedTuple):
    """One of the sender's robot models, in the field frame (a named tuple: cheap to build on decode).

    Attributes:
        position: ``(x, y)`` (m).
        velocity: ``(vx, vy)`` (m/s), or ``None`` when the sender has no velocity estimate.
        team: 0 red, 1 blue, -1 unknown.
        age: Seconds since the sender last saw this robot, at the message's time (s).
    """

    position: tuple[float, float]
    velocity: tuple[float, float] | None
    team: int
    age: float


@dataclass(frozen=True)
class TeamMessage:
    """What one robot broadcasts to its teammates.

    Fields are validated by :func:`encode`, not at construction, so that a malformed message can be
    built (and tested) and fails where it would be sent.

    Attributes:
        sender: The sender's index within its team (``red_2`` -> 2).
        time: Game time when the message was made (s, >= 0); receivers age the contents from it.
        pose: Sender's pose estimate ``(x, y, theta)`` (m, m, rad).
        pose_confidence: Sender's localization confidence in [0, 1].
        ball: Sender's own ball estimate, or ``None`` when it has none.
        robots: Up to ``MessageConfig.max_robots`` of the sender's robot models.
        role: Announced role (a :class:`Role` value or another int 0..255).
        intent: Announced intent (an :class:`Intent` value or another int 0..255).
        comm: Learned communication vector, values in [-1, 1]; empty when unused.
    """

    sender: int
    time: float
    pose: tuple[float, float, float]
    pose_confidence: float
    ball: BallReport | None = None
    robots: tuple[RobotReport, ...] = ()
    role: int = Role.NONE
    intent: int = Intent.NONE
    comm: tuple[float, ...] = ()


def encoded_size(has_ball: bool, n_robots: int, comm_dim: int) -> int:
    """Size in bytes of an encoded message with these contents."""
    return _HEADER.size + (_BALL.size if has_ball else 0) + n_robots * _ROBOT.size + comm_dim * _COMM


# -- encoding ------------------------------------------------------------------------------------
# Field names are templates formatted with an index only when raising: encode() runs for every
# message a robot sends, and building a name string per value would cost more than the packing.


def _int(value: object, what: str, lo: int, hi: int, i: int = 0) -> int:
    # bool is an int subclass, but a True sender id is a bug, not an id.
    if type(value) is not int and (isinstance(value, bool) or not isinstance(value, (int, np.integer))):
        raise ValueError(f"{what.format(i)} must be an int, got {type(value).__name__} {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{what.format(i)} must be in {lo}..{hi}, got {value}")
    return int(value)


def _real(value: object, what: str, i: int = 0) -> float:
    if type(value) is float:
        if value - value == 0.0:  # NaN and infinities give NaN
            return value
    elif not isinstance(value, bool) and isinstance(value, (int, np.integer, np.floating)):
        x = float(value)
        if math.isfinite(x):
            return x
    else:
        raise ValueError(f"{what.format(i)} must be a real number, got {type(value).__name__} {value!r}")
    raise ValueError(f"{what.format(i)} must be finite, got {value}")


def _vector(value: object, n: int, what: str, i: int = 0) -> tuple[float, ...]:
    if type(value) is not tuple:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
            raise ValueError(f"{what.format(i)} must be a sequence of {n} numbers, got {value!r}")
        value = tuple(value)  # type: ignore[arg-type]
    if len(value) != n:
        raise ValueError(f"{what.format(i)} must be a sequence of {n} numbers, got {value!r}")
    for v in value:
        if type(v) is not float or v - v != 0.0:
            # Slow path, for ints, numpy scalars and errors; the formatted name has no braces left.
            return tuple(_real(w, f"{what.format(i)}[{k}]") for k, w in enumerate(value))
    return value


def _fixed(value: float, scale: float, what: str, i: int = 0) -> int:
    q = round(value * scale)
    if not -_I16 <= q <= _I16:
        raise ValueError(f"{what.format(i)} = {value} is outside the encodable range +-{_I16 / scale:g}")
    return q


def _saturated(value: object, scale: float, what: str, i: int = 0) -> int:
    x = _real(value, what, i)
    if x < 0:
        raise ValueError(f"{what.format(i)} must be >= 0, got {x}")
    return min(round(x * scale), _U16)


def encode(message: TeamMessage, config: MessageConfig = DEFAULT_MESSAGE_CONFIG) -> bytes:
    """Encode a message into its fixed binary form.

    Args:
        message: The message to send.
        config: Limits (size cap, robot count, team size).

    Returns:
        The encoded bytes, at most ``config.max_bytes`` long.

    Raises:
        ValueError: A field has the wrong type, is NaN or infinite, is out of range, there are too
            many robots, or the encoding would exceed the size cap.
    """
    if not isinstance(message, TeamMessage):
        raise ValueError(f"expected a TeamMessage, got {type(message).__name__}")
    sender = _int(message.sender, "sender", 0, config.max_team_size - 1)
    time = _real(message.time, "time")
    if not 0.0 <= time <= 0xFFFFFFFF / 1000:
        raise ValueError(f"time must be in 0..{0xFFFFFFFF / 1000:g} s, got {time}")
    x, y, theta = _vector(message.pose, 3, "pose")
    conf = _real(message.pose_confidence, "pose_confidence")
    if not 0.0 <= conf <= 1.0:
        raise ValueError(f"pose_confidence must be in [0, 1], got {conf}")
    role = _int(message.role, "role", 0, 255)
    intent = _int(message.intent, "intent", 0, 255)
    robots = message.robots
    if not isinstance(robots, (tuple, list)):
        raise ValueError(f"robots must be a tuple of RobotReport, got {type(robots).__name__}")
    if len(robots) > config.max_robots:
        raise ValueError(f"a message carries at most {config.max_robots} robots, got {len(robots)}")
    comm = message.comm
    if isinstance(comm, np.ndarray):
        comm = comm.tolist()
    if not isinstance(comm, (tuple, list)):
        raise ValueError(f"comm must be a tuple of floats, got {type(comm).__name__}")
    size = encoded_size(message.ball is not None, len(robots), len(comm))
    if size > config.max_bytes:
        raise ValueError(f"message needs {size} bytes, over the {config.max_bytes}-byte cap "
                         f"({len(robots)} robots, {len(comm)} comm floats)")

    wrapped = (theta + math.pi) % (2.0 * math.pi) - math.pi
    out = bytearray(size)
    _HEADER.pack_into(
        out, 0, VERSION, sender, role, intent, _FLAG_BALL if message.ball is not None else 0, len(robots),
        len(comm), round(time * 1000), _fixed(x, 1000, "pose x"), _fixed(y, 1000, "pose y"),
        max(-_ANGLE_MAX, min(_ANGLE_MAX, round(wrapped * _ANGLE_SCALE))), round(conf * 255),
    )
    offset = _HEADER.size
    b = message.ball
    if b is not None:
        if not isinstance(b, BallReport):
            raise ValueError(f"ball must be a BallReport or None, got {type(b).__name__}")
        bx, by = _vector(b.position, 2, "ball.position")
        bvx, bvy = _vector(b.velocity, 2, "ball.velocity")
        _BALL.pack_into(
            out, offset, _fixed(bx, 1000, "ball x"), _fixed(by, 1000, "ball y"),
            _fixed(bvx, 1000, "ball vx"), _fixed(bvy, 1000, "ball vy"),
            _saturated(b.age, 1000, "ball.age"), _saturated(b.std, 1000, "ball.std"),
        )
        offset += _BALL.size
    for i, r in enumerate(robots):
        if not isinstance(r, RobotReport):
            raise ValueError(f"robots[{i}] must be a RobotReport, got {type(r).__name__}")
        rx, ry = _vector(r.position, 2, "robots[{}].position", i)
        if r.velocity is None:
            rvx = rvy = flags = 0
        else:
            vx, vy = _vector(r.velocity, 2, "robots[{}].velocity", i)
            rvx, rvy = _fixed(vx, 1000, "robots[{}] vx", i), _fixed(vy, 1000, "robots[{}] vy", i)
            flags = _FLAG_VELOCITY
        _ROBOT.pack_into(
            out, offset, _fixed(rx, 1000, "robots[{}] x", i), _fixed(ry, 1000, "robots[{}] y", i), rvx, rvy,
            _saturated(r.age, 1000, "robots[{}].age", i), _int(r.team, "robots[{}].team", -1, 1, i), flags,
        )
        offset += _ROBOT.size
    if comm:
        values = [_real(v, "comm[{}]", i) for i, v in enumerate(comm)]
        for i, v in enumerate(values):
            if not -1.0 <= v <= 1.0:
                raise ValueError(f"comm[{i}] must be in [-1, 1], got {v}")
        struct.pack_into(f"<{len(values)}e", out, offset, *values)
    return bytes(out)


# -- decoding ------------------------------------------------------------------------------------

#: Builds a named tuple from a tuple of all its fields in one C call: what the named tuple's
#: ``__new__`` does, without that Python-level function (a third of the cost per robot report).
_new_tuple = tuple.__new__



def decode(data: bytes | bytearray | memoryview, config: MessageConfig = DEFAULT_MESSAGE_CONFIG) -> TeamMessage:
    """Decode bytes made by :func:`encode`.

    Args:
        data: The received bytes.
        config: Limits the receiver enforces (size cap, robot count, team size).

    Returns:
        The message, with values at the encoding's resolution.

    Raises:
        ValueError: The bytes are not a valid message; the text says what is wrong.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"team message must be bytes, got {type(data).__name__}")
    data = bytes(data)
    n = len(data)
    if n > config.max_bytes:
        raise ValueError(f"team message of {n} bytes exceeds the {config.max_bytes}-byte cap")
    if n < _HEADER.size:
        raise ValueError(f"team message too short: {n} bytes, the header alone needs {_HEADER.size}")
    (version, sender, role, intent, flags, n_robots, comm_dim, time_ms, x, y, theta,
     conf) = _HEADER.unpack_from(data, 0)
    if version != VERSION:
        raise ValueError(f"team message version {version} is not supported (expected {VERSION})")
    if flags & ~_FLAG_BALL:
        raise ValueError(f"team message header has unknown flag bits 0x{flags:02x}")
    if sender >= config.max_team_size:
        raise ValueError(f"team message sender id {sender} is out of range 0..{config.max_team_size - 1}")
    if n_robots > config.max_robots:
        raise ValueError(f"team message claims {n_robots} robots; at most {config.max_robots} allowed")
    if not -_I16 <= x <= _I16 or not -_I16 <= y <= _I16 or not -_ANGLE_MAX <= theta <= _ANGLE_MAX:
        raise ValueError("team message pose is outside the encodable range")
    has_ball = bool(flags & _FLAG_BALL)
    expected = encoded_size(has_ball, n_robots, comm_dim)
    if n != expected:
        raise ValueError(f"team message length {n} does not match its header "
                         f"(ball={has_ball}, {n_robots} robots, {comm_dim} comm floats -> {expected} bytes)")
    offset = _HEADER.size
    ball = None
    if has_ball:
        bx, by, bvx, bvy, age, std = _BALL.unpack_from(data, offset)
        if min(bx, by, bvx, bvy) == -_I16 - 1:
            raise ValueError(_BEYOND.format("ball"))
        ball = _new_tuple(BallReport, ((bx / 1000, by / 1000), (bvx / 1000, bvy / 1000), age / 1000, std / 1000))
        offset += _BALL.size
    robots = []
    for i in range(n_robots):
        rx, ry, rvx, rvy, age, team, rflags = _ROBOT.unpack_from(data, offset)
        offset += _ROBOT.size
        if min(rx, ry, rvx, rvy) == -_I16 - 1:
            raise ValueError(_BEYOND.format(f"robot {i}"))
        if team not in _TEAMS:
            raise ValueError(f"team message robot {i} has team code {team}; expected -1, 0 or 1")
        if rflags & ~_FLAG_VELOCITY:
            raise ValueError(f"team message robot {i} has unknown flag bits 0x{rflags:02x}")
        if rflags & _FLAG_VELOCITY:
            velocity: tuple[float, float] | None = (rvx / 1000, rvy / 1000)
        elif rvx or rvy:
            raise ValueError(f"team message robot {i} has a velocity but its velocity flag is clear")
        else:
            velocity = None
        robots.append(_new_tuple(RobotReport, ((rx / 1000, ry / 1000), velocity, team, age / 1000)))
    comm: tuple[float, ...] = ()
    if comm_dim:
        comm = struct.unpack_from(f"<{comm_dim}e", data, offset)
        for i, v in enumerate(comm):
            if not -1.0 <= v <= 1.0:  # also rejects NaN
                raise ValueError(f"team message comm[{i}] = {v} is not in [-1, 1]")
    return _received(sender, time_ms / 1000, (x / 1000, y / 1000, theta / _ANGLE_SCALE), conf / 255, ball,
                     tuple(robots), role, intent, tuple(comm))


def _received(sender: int, time: float, pose: tuple[float, float, float], pose_confidence: float,
              ball: BallReport | None, robots: tuple[RobotReport, ...], role: int, intent: int,
              comm: tuple[float, ...]) -> TeamMessage:
    """A decoded :class:`TeamMessage` with every field given, built without the dataclass's ``__init__``.

    The frozen dataclass's ``__init__`` sets each of the nine fields through ``object.__setattr__``,
    which costs about half of a decode; a decoded message has all its fields, so they go into the
    instance dict at once, in field order, leaving the instance as ``__init__`` would.
    """
    message = object.__new__(TeamMessage)
    message.__dict__.update(sender=sender, time=time, pose=pose, pose_confidence=pose_confidence, ball=ball,
                            robots=robots, role=role, intent=intent, comm=comm)
    return message

