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
from numba import njit

#: Version byte of the current encoding; decode() rejects any other.
VERSION = 1

_HEADER = struct.Struct("<BBBBBBBIhhhB")
_BALL = struct.Struct("<hhhhHH")
_ROBOT = struct.Struct("<hhhhHbB")
_COMM = 2  # bytes per comm float ('e')
# Block sizes and byte offsets inside blocks, as plain ints for the compiled packer (bytes): the
# header's time, pose (x, y, theta) and confidence; a ball's or robot's age, after its four int16s.
_HEADER_BYTES, _BALL_BYTES, _ROBOT_BYTES = _HEADER.size, _BALL.size, _ROBOT.size
_AT_TIME = struct.calcsize("<BBBBBBB")
_AT_POSE = _AT_TIME + struct.calcsize("<I")
_AT_CONF = _AT_POSE + struct.calcsize("<hhh")
_AT_AGE = struct.calcsize("<hhhh")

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
# Most messages are made of plain values (int ids, float numbers, tuples), and encode() packs those
# after checking each kind of value at once (_pack_plain). Anything else -- numpy values, lists,
# IntEnum roles, and every malformed message -- goes through _checked(), which checks the fields one
# by one in encoding order, raises naming the first bad one, and otherwise returns the message made
# of plain values, which _pack_plain() then packs. Field names in _checked() are templates formatted
# with an index only when raising.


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
    data = _pack_plain(message, config)
    if data is None:
        data = _pack_plain(_checked(message, config), config)
        assert data is not None, "a checked message is made of plain, valid values"
    return data


_FLOAT_ONLY = {float}
_NO_VELOCITY = (0.0, 0.0)  # what a robot report without a velocity sends, with its velocity flag clear
_MAX_TIME = 0xFFFFFFFF / 1000  # latest encodable message time (s)
_TWO_PI = 2.0 * math.pi
#: Values per block in the numbers :func:`pack_numbers` packs: time, confidence and pose; the
#: ball's position, velocity, age and std; each robot's position, velocity and age.
_HEAD_REALS, _BALL_REALS, _ROBOT_REALS = 5, 6, 5


def _pack_plain(m: object, config: MessageConfig) -> bytes | None:
    """The encoding of ``m`` when it is valid and made of plain values, else None.

    Plain values: ``int`` ids and codes, ``float`` numbers, ``tuple`` vectors and sequences, and
    :class:`TeamMessage`, :class:`BallReport` and :class:`RobotReport` themselves (no subclasses).
    Every check of :func:`_checked` is made, the ranges and sizes in :func:`message_buffer` (the
    numeric ones all at once in :func:`pack_numbers`), so None only says that something is not
    plain or not valid.
    """
    if type(m) is not TeamMessage:
        return None
    sender, pose, ball, robots, role, intent, comm = m.sender, m.pose, m.ball, m.robots, m.role, m.intent, m.comm
    if not (type(sender) is int and type(role) is int and type(intent) is int and type(pose) is tuple
            and type(robots) is tuple and type(comm) is tuple and len(pose) == 3):
        return None
    reals = [m.time, m.pose_confidence, *pose]  # every real number in encoding order (s, m, m/s, rad)
    codes = [sender, role, intent]  # then the ids, and each robot's team code and velocity flag
    if ball is not None:
        if type(ball) is not BallReport:
            return None
        position, velocity, age, std = ball
        if type(position) is not tuple or type(velocity) is not tuple or len(position) != 2 or len(velocity) != 2:
            return None
        reals += position
        reals += velocity
        reals.append(age)
        reals.append(std)
    for r in robots:
        if type(r) is not RobotReport:
            return None
        position, velocity, team, age = r
        if type(position) is not tuple or len(position) != 2 or type(team) is not int:
            return None
        reals += position
        if velocity is None:
            reals += _NO_VELOCITY
            codes.append(team)
            codes.append(0)
        elif type(velocity) is tuple and len(velocity) == 2:
            reals += velocity
            codes.append(team)
            codes.append(_FLAG_VELOCITY)
        else:
            return None
        reals.append(age)
    out = message_buffer(sender, role, intent, ball is not None, len(robots), comm, config)
    if out is None or {*map(type, reals)} != _FLOAT_ONLY:
        return None
    reals[4] = wrapped_heading(reals[4])
    if not pack_numbers(np.array(reals + codes), ball is not None, len(robots), len(comm), out):
        return None
    return finish_message(out, comm)


def message_buffer(sender: int, role: int, intent: int, has_ball: bool, n_robots: int, comm: tuple,
                   config: MessageConfig) -> bytearray | None:
    """The zeroed buffer that a message with these ids and contents is packed into (see
    :func:`pack_numbers`), or None if its ids, robot count, comm types or size cannot be encoded."""
    if not (n_robots <= config.max_robots and 0 <= sender < config.max_team_size and 0 <= role <= 255
            and 0 <= intent <= 255) or (comm and {*map(type, comm)} - _FLOAT_ONLY):  # (no sets for no comm)
        return None
    size = encoded_size(has_ball, n_robots, len(comm))
    return bytearray(size) if size <= config.max_bytes else None


def wrapped_heading(theta: float) -> float:
    """``theta`` wrapped to [-pi, pi), as a message carries it (rad)."""
    return (theta + math.pi) % _TWO_PI - math.pi


def finish_message(out: bytearray, comm: tuple) -> bytes | None:
    """The message whose header, ball and robots :func:`pack_numbers` put into ``out``, with the comm
    vector at its end; None if a comm value is outside [-1, 1]."""
    if comm:
        for v in comm:
            if not -1.0 <= v <= 1.0:
                return None
        struct.pack_into(f"<{len(comm)}e", out, len(out) - _COMM * len(comm), *comm)
    return bytes(out)


@njit(cache=True)
def _put(out, at, code, n_bytes):  # pragma: no cover - compiled
    """Write integer ``code`` into ``out[at:at + n_bytes]``, little-endian (two's complement if negative)."""
    for k in range(n_bytes):
        out[at + k] = (code >> (8 * k)) & 0xFF


@njit(cache=True)
def _fixed_code(value):  # pragma: no cover - compiled
    """``value``'s int16 thousandths (rounded half to even, as ``round``), or 2**15 when not encodable."""
    q = np.rint(value * 1000.0)
    if -_I16 <= q <= _I16:
        return int(q)
    return _I16 + 1


@njit(cache=True)
def _saturated_code(value):  # pragma: no cover - compiled
    """``value``'s uint16 thousandths, saturating at 65535; -1 for a negative or non-finite value."""
    if not 0.0 <= value < np.inf:
        return -1
    return int(min(np.rint(value * 1000.0), float(_U16)))


@njit(cache=True)
def pack_numbers(values, has_ball, n_robots, n_comm, out):  # pragma: no cover - compiled
    """Pack a message's header, ball and robots into the bytearray ``out``; False (``out`` half
    written) if a value is out of range, NaN or infinite.

    ``values`` (float64) holds the reals (time, confidence, x, y and the wrapped
    heading; the ball's position, velocity, age and std; each robot's position, velocity and age),
    then the ids (sender, role, intent) and each robot's team code and velocity flag. Thousandths
    are rounded half to even, as Python's ``round``.
    """
    n_reals = _HEAD_REALS + (_BALL_REALS if has_ball else 0) + _ROBOT_REALS * n_robots
    time, conf = values[0], values[1]
    if not (0.0 <= time <= _MAX_TIME and 0.0 <= conf <= 1.0 and abs(values[4]) < np.inf):
        return False
    x, y = _fixed_code(values[2]), _fixed_code(values[3])
    if x > _I16 or y > _I16:
        return False
    out[0] = VERSION
    for k in range(3):  # sender, role, intent
        out[1 + k] = int(values[n_reals + k])
    out[4] = _FLAG_BALL if has_ball else 0
    out[5] = n_robots
    out[6] = n_comm
    _put(out, _AT_TIME, int(np.rint(time * 1000.0)), 4)
    _put(out, _AT_POSE, x, 2)
    _put(out, _AT_POSE + 2, y, 2)
    _put(out, _AT_POSE + 4, int(max(-_ANGLE_MAX, min(_ANGLE_MAX, np.rint(values[4] * _ANGLE_SCALE)))), 2)
    out[_AT_CONF] = int(np.rint(conf * 255.0))
    at, v = _HEADER_BYTES, _HEAD_REALS
    if has_ball:
        for k in range(4):
            q = _fixed_code(values[v + k])
            if q > _I16:
                return False
            _put(out, at + 2 * k, q, 2)
        for k in range(2):
            q = _saturated_code(values[v + 4 + k])
            if q < 0:
                return False
            _put(out, at + _AT_AGE + 2 * k, q, 2)
        at += _BALL_BYTES
        v += _BALL_REALS
    c = n_reals + 3
    for _ in range(n_robots):
        for k in range(4):
            q = _fixed_code(values[v + k])
            if q > _I16:
                return False
            _put(out, at + 2 * k, q, 2)
        q = _saturated_code(values[v + 4])
        team = values[c]
        if q < 0 or not -1.0 <= team <= 1.0:
            return False
        _put(out, at + _AT_AGE, q, 2)
        _put(out, at + _AT_AGE + 2, int(team), 1)
        out[at + _AT_AGE + 3] = int(values[c + 1])
        at += _ROBOT_BYTES
        v += _ROBOT_REALS
        c += 2
    return True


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
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ValueError(f"{what.format(i)} must be a sequence of {n} numbers, got {value!r}")
    value = tuple(value)  # type: ignore[arg-type]
    if len(value) != n:
        raise ValueError(f"{what.format(i)} must be a sequence of {n} numbers, got {value!r}")
    return tuple(_real(w, f"{what.format(i)}[{k}]") for k, w in enumerate(value))


def _check_fixed(value: float, what: str, i: int = 0) -> float:
    """``value`` (finite) if its int16 thousandths are encodable; else raises."""
    if not abs(value * 1000) < math.inf or not -_I16 <= round(value * 1000) <= _I16:
        raise ValueError(f"{what.format(i)} = {value} is outside the encodable range +-{_I16 / 1000:g}")
    return value


def _nonnegative(value: object, what: str, i: int = 0) -> float:
    x = _real(value, what, i)
    if x < 0:
        raise ValueError(f"{what.format(i)} must be >= 0, got {x}")
    return x


def _checked(message: object, config: MessageConfig) -> TeamMessage:
    """``message`` made of plain values (see :func:`_pack_plain`), after checking every field in
    encoding order; raises ``ValueError`` naming the first field that is wrong."""
    if not isinstance(message, TeamMessage):
        raise ValueError(f"expected a TeamMessage, got {type(message).__name__}")
    sender = _int(message.sender, "sender", 0, config.max_team_size - 1)
    time = _real(message.time, "time")
    if not 0.0 <= time <= _MAX_TIME:
        raise ValueError(f"time must be in 0..{_MAX_TIME:g} s, got {time}")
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
    pose = (_check_fixed(x, "pose x"), _check_fixed(y, "pose y"), theta)
    ball = b = message.ball
    if b is not None:
        if not isinstance(b, BallReport):
            raise ValueError(f"ball must be a BallReport or None, got {type(b).__name__}")
        bx, by = _vector(b.position, 2, "ball.position")
        bvx, bvy = _vector(b.velocity, 2, "ball.velocity")
        ball = BallReport((_check_fixed(bx, "ball x"), _check_fixed(by, "ball y")),
                          (_check_fixed(bvx, "ball vx"), _check_fixed(bvy, "ball vy")),
                          _nonnegative(b.age, "ball.age"), _nonnegative(b.std, "ball.std"))
    reports = []
    for i, r in enumerate(robots):
        if not isinstance(r, RobotReport):
            raise ValueError(f"robots[{i}] must be a RobotReport, got {type(r).__name__}")
        rx, ry = _vector(r.position, 2, "robots[{}].position", i)
        velocity = None
        if r.velocity is not None:
            vx, vy = _vector(r.velocity, 2, "robots[{}].velocity", i)
            velocity = (_check_fixed(vx, "robots[{}] vx", i), _check_fixed(vy, "robots[{}] vy", i))
        position = (_check_fixed(rx, "robots[{}] x", i), _check_fixed(ry, "robots[{}] y", i))
        age = _nonnegative(r.age, "robots[{}].age", i)
        reports.append(RobotReport(position, velocity, _int(r.team, "robots[{}].team", -1, 1, i), age))
    values = [_real(v, "comm[{}]", i) for i, v in enumerate(comm)]
    for i, v in enumerate(values):
        if not -1.0 <= v <= 1.0:
            raise ValueError(f"comm[{i}] must be in [-1, 1], got {v}")
    return TeamMessage(sender=sender, time=time, pose=pose, pose_confidence=conf, ball=ball, robots=tuple(reports),
                       role=role, intent=intent, comm=tuple(values))


# -- decoding ------------------------------------------------------------------------------------

#: Builds a named tuple from a tuple of all its fields in one C call: what the named tuple's
#: ``__new__`` does, without that Python-level function (a third of the cost per robot report).
_new_tuple = tuple.__new__


class Received(NamedTuple):
    """A team message as a receiver takes it in: checked, with its scalar fields decoded, and the
    rest (robot reports) decoded from its bytes only when asked (:meth:`message`).

    A world model's message table needs only the scalars, and most messages are replaced by the
    sender's next one before anybody asks for its robot reports.

    Attributes:
        sender: As :attr:`TeamMessage.sender`.
        time: As :attr:`TeamMessage.time` (s).
        fields: The scalars as plain numbers: sender, time (s), pose x, y (m) and theta (rad), pose
            confidence, role, intent, then 1.0 and the ball's x, y (m), vx, vy (m/s), age (s) and
            std (m) if the message carries a ball, else seven zeros.
        comm: As :attr:`TeamMessage.comm`.
        data: The received bytes.
        config: The limits they were checked against.
    """

    sender: int
    time: float
    fields: tuple[float, ...]
    comm: tuple[float, ...]
    data: bytes
    config: MessageConfig

    def message(self) -> TeamMessage:
        """The whole message, as :func:`decode` returns it."""
        return _decoded(self.data, self.config, True)


_NO_BALL_FIELDS = (0.0,) * 7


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
    return _decoded(data, config, True)


def receive(data: bytes | bytearray | memoryview, config: MessageConfig = DEFAULT_MESSAGE_CONFIG) -> Received:
    """Check bytes made by :func:`encode` as :func:`decode` does, and decode their scalars only.

    Raises:
        ValueError: As :func:`decode`, with the same text.
    """
    return _decoded(data, config, False)


def _decoded(data: bytes | bytearray | memoryview, config: MessageConfig, whole: bool) -> TeamMessage | Received:
    """:func:`decode` (``whole``) or :func:`receive`: every check, then the message or its scalars."""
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
        bx, by, bvx, bvy, age, std = bx / 1000, by / 1000, bvx / 1000, bvy / 1000, age / 1000, std / 1000
        ball = _new_tuple(BallReport, ((bx, by), (bvx, bvy), age, std)) if whole else (bx, by, bvx, bvy, age, std)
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
        if whole:
            robots.append(_new_tuple(RobotReport, ((rx / 1000, ry / 1000), velocity, team, age / 1000)))
    comm: tuple[float, ...] = ()
    if comm_dim:
        comm = struct.unpack_from(f"<{comm_dim}e", data, offset)
        for i, v in enumerate(comm):
            if not -1.0 <= v <= 1.0:  # also rejects NaN
                raise ValueError(f"team message comm[{i}] = {v} is not in [-1, 1]")
    time = time_ms / 1000
    if whole:
        return _received(sender, time, (x / 1000, y / 1000, theta / _ANGLE_SCALE), conf / 255, ball, tuple(robots),
                         role, intent, tuple(comm))
    fields = (sender, time, x / 1000, y / 1000, theta / _ANGLE_SCALE, conf / 255, role, intent,
              *(_NO_BALL_FIELDS if ball is None else (1.0, *ball)))
    return _new_tuple(Received, (sender, time, fields, tuple(comm), data, config))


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

