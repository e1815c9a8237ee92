"""The radio: loss, latency, rate budget and size cap behave as configured, reproducibly."""

import numpy as np
import pytest

from envs.soccer.radio import Radio, RadioConfig

TEAM = np.array([0, 0, 0, 0, 1, 1, 1, 1])


def _run(config, seed=0, frames=3000, send_every=6):
    radio = Radio(TEAM, config, np.random.default_rng(seed))
    delays, arrivals = [], []
    for f in range(frames):
        now = f / 30
        for receiver, items in radio.deliver(now).items():
            assert items  # only robots that get mail have an inbox
            for sender, payload in items:
                assert TEAM[sender] == TEAM[receiver] and sender != receiver
                sent_at = int.from_bytes(payload[:4], "little") / 30
                delays.append(now - sent_at)
                arrivals.append(receiver)
        for i in range(8):
            if (f + i) % send_every == 0:
                radio.send(i, now, f.to_bytes(4, "little") + bytes(20))
    return radio, np.array(delays)


def test_loss_rate_matches_its_configuration():
    radio, _ = _run(RadioConfig(loss=0.1))
    copies = radio.lost + radio.delivered + sum(len(q) for q in [radio._queue])
    assert radio.lost / copies == pytest.approx(0.1, abs=0.01)


def test_latency_matches_its_configuration():
    _, d = _run(RadioConfig(latency=0.05, loss=0.0))
    # Delivery happens on the first frame at or after send time + latency: 2 frames at 30 fps.
    assert np.all(d >= 0.05 - 1e-9) and np.all(d <= 0.05 + 1 / 30 + 1e-9)
    _, d = _run(RadioConfig(latency=0.1, latency_jitter=0.1, loss=0.0))
    assert 0.1 <= d.min() and d.max() <= 0.2 + 1 / 30 + 1e-9 and d.mean() == pytest.approx(0.15 + 1 / 60, abs=0.01)


def test_rate_budget_drops_messages_over_it():
    radio, _ = _run(RadioConfig(rate=5.0, loss=0.0), send_every=1)  # robots try 30 messages per second
    per_robot_per_s = radio.sent / 8 / 100.0
    assert per_robot_per_s == pytest.approx(5.0, rel=0.02)
    assert radio.over_budget > 0


def test_size_cap_and_bad_payload_raise_before_sending():
    radio = Radio(TEAM, RadioConfig(max_bytes=16), np.random.default_rng(0))
    with pytest.raises(ValueError, match="over the radio's cap"):
        radio.send(0, 0.0, bytes(17))
    with pytest.raises(ValueError, match="bytes"):
        radio.send(0, 0.0, "hello")
    assert radio.sent == 0 and radio.tokens[0] == 1.0


def test_same_seed_same_losses():
    a, da = _run(RadioConfig(loss=0.3, latency_jitter=0.05), seed=4, frames=600)
    b, db = _run(RadioConfig(loss=0.3, latency_jitter=0.05), seed=4, frames=600)
    assert a.lost == b.lost and np.array_equal(da, db)


@pytest.mark.parametrize("kwargs", [dict(loss=1.5), dict(latency=-1.0), dict(burst=0.5), dict(rate=float("nan"))])
def test_bad_config_raises(kwargs):
    with pytest.raises(ValueError):
        RadioConfig(**kwargs)
