"""Team messages: round trips, the size cap, malformed messages and malformed bytes."""

from __future__ import annotations

import math
import struct
from dataclasses import FrozenInstanceError, fields, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cmdash_team.messaging import (
    BallReport,
    Intent,
    MessageConfig,
    Received,
    RobotReport,
    Role,
    TeamMessage,
    decode,
    encode,
    encoded_size,
    receive,
)

coord = st.floats(-30.0, 30.0, allow_nan=False)
speed = st.floats(-30.0, 30.0, allow_nan=False)
age = st.floats(0.0, 100.0, allow_nan=False)
pair = st.tuples(coord, coord)
robot = st.builds(RobotReport, pair, st.none() | st.tuples(speed, speed), st.sampled_from((-1, 0, 1)), age)
ball = st.builds(BallReport, pair, st.tuples(speed, speed), age, st.floats(0.0, 100.0, allow_nan=False))


@st.composite
def messages(draw):
    robots = tuple(draw(st.lists(robot, max_size=4)))
    b = draw(st.none() | ball)
    room = (128 - encoded_size(b is not None, len(robots), 0)) // 2
    comm = tuple(draw(st.lists(st.floats(-1.0, 1.0, width=32), max_size=room)))
    return TeamMessage(
        sender=draw(st.integers(0, 4)), time=draw(st.floats(0.0, 4e6)),
        pose=(draw(coord), draw(coord), draw(st.floats(-100.0, 100.0))),
        pose_confidence=draw(st.floats(0.0, 1.0)), ball=b, robots=robots,
        role=draw(st.integers(0, 255)), intent=draw(st.integers(0, 255)), comm=comm,
    )


def close(a, b, tol):
    assert abs(a - b) <= tol, (a, b)


@settings(max_examples=150, deadline=None)
@given(messages())
def test_round_trip_keeps_every_field_at_the_encoding_resolution(m):
    data = encode(m)
    assert len(data) == encoded_size(m.ball is not None, len(m.robots), len(m.comm)) <= 128
    d = decode(data)
    assert (d.sender, d.role, d.intent) == (m.sender, m.role, m.intent)
    close(d.time, m.time, 5e-4 + 1e-9 * m.time)
    close(d.pose[0], m.pose[0], 5e-4)
    close(d.pose[1], m.pose[1], 5e-4)
    close(math.remainder(d.pose[2] - m.pose[2], 2 * math.pi), 0.0, 1e-4)
    close(d.pose_confidence, m.pose_confidence, 0.5 / 255 + 1e-12)
    assert (d.ball is None) == (m.ball is None)
    if m.ball is not None:
        for got, want in zip(d.ball.position + d.ball.velocity, m.ball.position + m.ball.velocity):
            close(got, want, 5e-4)
        close(d.ball.age, min(m.ball.age, 65.535), 5e-4)
        close(d.ball.std, min(m.ball.std, 65.535), 5e-4)
    assert len(d.robots) == len(m.robots)
    for got, want in zip(d.robots, m.robots):
        assert got.team == want.team and (got.velocity is None) == (want.velocity is None)
        close(got.position[0], want.position[0], 5e-4)
        close(got.position[1], want.position[1], 5e-4)
        if want.velocity is not None:
            close(got.velocity[0], want.velocity[0], 5e-4)
            close(got.velocity[1], want.velocity[1], 5e-4)
        close(got.age, min(want.age, 65.535), 5e-4)
    assert len(d.comm) == len(m.comm)
    for got, want in zip(d.comm, m.comm):
        close(got, want, 1e-3 * max(1.0, abs(want)))
    # A decoded message is a fixed point of the encoding.
    assert encode(d) == data
    assert decode(encode(d)) == d


@settings(max_examples=50, deadline=None)
@given(messages())
def test_a_decoded_message_is_the_frozen_dataclass_its_constructor_builds(m):
    d = decode(encode(m))
    built = TeamMessage(**{f.name: getattr(d, f.name) for f in fields(TeamMessage)})
    assert type(d) is TeamMessage and d == built and hash(d) == hash(built) and repr(d) == repr(built)
    assert list(vars(d).items()) == list(vars(built).items())
    with pytest.raises(FrozenInstanceError):
        d.sender = 0  # type: ignore[misc]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=140))
def test_arbitrary_bytes_decode_or_raise_value_error(data):
    try:
        m = decode(data)
    except ValueError as e:
        assert str(e)
    else:
        assert encode(m) == data


@settings(max_examples=200, deadline=None)
@given(messages(), st.data())
def test_corrupted_valid_messages_decode_exactly_or_raise_value_error(m, data):
    raw = bytearray(encode(m))
    for _ in range(data.draw(st.integers(1, 4))):
        raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    try:
        d = decode(bytes(raw))
    except ValueError as e:
        assert str(e)
    else:
        assert encode(d) == bytes(raw)


@settings(max_examples=100, deadline=None)
@given(messages(), st.data())
def test_any_single_corruption_of_the_header_counts_is_caught(m, data):
    raw = bytearray(encode(m))
    index = data.draw(st.sampled_from([0, 4, 5, 6]))  # version, flags, robot count, comm length
    raw[index] = (raw[index] + data.draw(st.integers(1, 255))) % 256
    with pytest.raises(ValueError):
        decode(bytes(raw))


def full_message(n_robots=4, comm=()):
    return TeamMessage(
        sender=3, time=601.25, pose=(-1.2, 0.4, 2.0), pose_confidence=0.75,
        ball=BallReport((0.5, -0.5), (1.0, 0.25), 0.4, 0.08),
        robots=tuple(RobotReport((0.1 * i, 1.0), (0.2, 0.0), 1, 0.1) for i in range(n_robots)),
        role=Role.ATTACKER, intent=Intent.KICK, comm=comm,
    )


def test_a_full_message_fits_the_default_cap():
    data = encode(full_message(4, comm=(0.5,) * 25))
    assert len(data) == 128
    assert len(encode(full_message(4))) == 78


def test_messages_beyond_the_size_cap_raise():
    with pytest.raises(ValueError, match="128-byte cap"):
        encode(full_message(4, comm=(0.5,) * 26))
    with pytest.raises(ValueError, match="64-byte cap"):
        encode(full_message(4), MessageConfig(max_bytes=64))
    with pytest.raises(ValueError, match="at most 4 robots"):
        encode(full_message(5))
    data = encode(full_message(4))
    with pytest.raises(ValueError, match="cap"):
        decode(data + bytes(60))
    with pytest.raises(ValueError, match="claims 4 robots; at most 2"):
        decode(data, MessageConfig(max_robots=2))


@pytest.mark.parametrize("change, match", [
    ({"sender": 5}, "sender"),
    ({"sender": -1}, "sender"),
    ({"sender": 1.0}, "sender must be an int"),
    ({"sender": True}, "sender must be an int"),
    ({"time": float("nan")}, "time must be finite"),
    ({"time": -1.0}, "time"),
    ({"time": "now"}, "time must be a real number"),
    ({"pose": (0.0, float("nan"), 0.0)}, r"pose\[1\] must be finite"),
    ({"pose": (0.0, 0.0)}, "pose must be a sequence of 3"),
    ({"pose": (40.0, 0.0, 0.0)}, "pose x"),
    ({"pose": (0.0, 1e306, 0.0)}, "pose y = 1e"),  # its thousandths overflow to infinity
    ({"pose_confidence": 1.5}, "pose_confidence"),
    ({"pose_confidence": float("inf")}, "pose_confidence"),
    ({"role": 256}, "role"),
    ({"intent": -1}, "intent"),
    ({"ball": BallReport((0.0, 0.0), (float("nan"), 0.0), 0.1, 0.1)}, "ball.velocity"),
    ({"ball": BallReport((0.0, 0.0), (0.0, 0.0), -0.1, 0.1)}, "ball.age"),
    ({"ball": (0.0, 0.0)}, "BallReport"),
    ({"robots": (RobotReport((0.0, 0.0), None, 2, 0.1),)}, "team"),
    ({"robots": (RobotReport((0.0, 0.0), (50.0, 0.0), 1, 0.1),)}, "vx"),
    ({"robots": ((0.0, 0.0),)}, "RobotReport"),
    ({"robots": RobotReport((0.0, 0.0), None, 1, 0.1)}, "tuple"),
    ({"comm": (1.5,)}, r"comm\[0\]"),
    ({"comm": (float("nan"),)}, r"comm\[0\] must be finite"),
])
def test_malformed_fields_raise_value_error(change, match):
    with pytest.raises(ValueError, match=match):
        encode(replace(full_message(), **change))


def test_numpy_values_are_accepted():
    m = replace(full_message(), sender=np.int64(2), pose=np.array([0.1, 0.2, 0.3]), comm=np.array([0.5, -0.5]))
    d = decode(encode(m))
    assert d.sender == 2 and d.pose == pytest.approx((0.1, 0.2, 0.3)) and d.comm == (0.5, -0.5)


def test_headings_wrap_and_ages_saturate():
    m = replace(full_message(), pose=(0.0, 0.0, 3 * math.pi / 2),
                ball=BallReport((0.0, 0.0), (0.0, 0.0), 1e6, 100.0))
    d = decode(encode(m))
    assert d.pose[2] == pytest.approx(-math.pi / 2, abs=1e-4)
    assert d.ball.age == 65.535 and d.ball.std == 65.535
    d = decode(encode(replace(m, pose=(0.0, 0.0, math.pi))))
    assert abs(abs(d.pose[2]) - math.pi) < 2e-4


@pytest.mark.parametrize("data, match", [
    (b"", "too short"),
    (b"\x01" * 10, "too short"),
    ("not bytes", "must be bytes"),
])
def test_malformed_bytes_raise_value_error(data, match):
    with pytest.raises(ValueError, match=match):
        decode(data)


def test_corrupted_bytes_raise_clear_errors():
    data = bytearray(encode(full_message(2)))
    with pytest.raises(ValueError, match="version"):
        decode(bytes([9]) + bytes(data[1:]))
    with pytest.raises(ValueError, match="length"):
        decode(bytes(data[:-1]))
    bad = bytearray(data)
    bad[1] = 7  # sender 7 with the default team size of 5
    with pytest.raises(ValueError, match="sender id 7"):
        decode(bytes(bad))
    robot0 = 18 + 12
    bad = bytearray(data)
    bad[robot0 + 10] = 5  # team code
    with pytest.raises(ValueError, match="team code 5"):
        decode(bytes(bad))
    bad = bytearray(encode(replace(full_message(1), robots=(RobotReport((0.0, 0.0), None, 1, 0.0),))))
    struct.pack_into("<h", bad, robot0 + 4, 100)  # a velocity without its flag
    with pytest.raises(ValueError, match="velocity flag"):
        decode(bytes(bad))
    bad = bytearray(encode(full_message(0, comm=(0.5,))))
    struct.pack_into("<e", bad, len(bad) - 2, float("nan"))
    with pytest.raises(ValueError, match="comm"):
        decode(bytes(bad))


@pytest.mark.parametrize("n_robots, has_ball, comm", [(4, True, ()), (0, False, (0.5, -0.25)), (2, True, (1.0,))])
def test_receive_checks_as_decode_does_and_keeps_the_scalars(n_robots, has_ball, comm):
    m = full_message(n_robots, comm=comm)
    m = m if has_ball else replace(m, ball=None)
    data = encode(m)
    r, d = receive(data), decode(data)
    assert isinstance(r, Received) and r.message() == d and (r.sender, r.time, r.comm) == (d.sender, d.time, d.comm)
    b = d.ball
    ball = (1.0, *b.position, *b.velocity, b.age, b.std) if has_ball else (0.0,) * 7
    assert r.fields == (d.sender, d.time, *d.pose, d.pose_confidence, d.role, d.intent, *ball)


def test_receive_raises_what_decode_raises():
    data = bytearray(encode(full_message(2)))
    bad = [b"", "not bytes", bytes([9]) + bytes(data[1:]), bytes(data[:-1])]
    for at, code in ((1, 7), (18 + 12 + 10, 5), (18 + 12 + 11, 4), (18, 0)):
        corrupt = bytearray(data)
        corrupt[at : at + 1 + (at == 18)] = bytes([code]) if at != 18 else b"\x00\x80"  # 18: ball x = -32768
        bad.append(bytes(corrupt))
    for data in bad:
        with pytest.raises(ValueError) as decoded:
            decode(data)
        with pytest.raises(ValueError) as received:
            receive(data)
        assert str(received.value) == str(decoded.value)


def test_message_config_is_validated():
    with pytest.raises(ValueError, match="max_bytes"):
        MessageConfig(max_bytes=10)
    with pytest.raises(ValueError, match="max_team_size"):
        MessageConfig(max_team_size=0)


def test_fixed_point_codes_are_rounded_half_to_even_like_round():
    rng = np.random.default_rng(0)
    ties = (rng.integers(-32767, 32767, 300) + 0.5) / 1000  # halfway between two codes (as near as floats get)
    values = np.concatenate([ties, rng.uniform(-32.7, 32.7, 300), rng.uniform(-0.01, 0.01, 300)]).tolist()
    ages = np.abs(values).tolist()
    for k in range(0, len(values), 4):
        x, y, vx, vy = (values + values[:4])[k:k + 4]
        m = replace(full_message(1), pose=(x, y, 0.0), ball=BallReport((vx, vy), (y, x), ages[k], ages[k - 1]),
                    robots=(RobotReport((vy, vx), (x, vy), 0, ages[k - 2]),))
        got = struct.unpack_from("<hh", encode(m), 11) + struct.unpack_from("<hhhhHH", encode(m), 18) + \
            struct.unpack_from("<hhhhH", encode(m), 30)
        want = (x, y, vx, vy, y, x, ages[k], ages[k - 1], vy, vx, x, vy, ages[k - 2])
        assert got == tuple(min(round(v * 1000), 65535) for v in want)


@pytest.mark.parametrize("age", [1e6, 1e300, 1.7e308])
def test_ages_saturate_however_old(age):
    d = decode(encode(replace(full_message(1), ball=BallReport((0.0, 0.0), (0.0, 0.0), age, age),
                              robots=(RobotReport((0.0, 0.0), None, 1, age),))))
    assert d.ball.age == d.ball.std == d.robots[0].age == 65.535
