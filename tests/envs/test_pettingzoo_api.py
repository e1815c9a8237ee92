"""PettingZoo's own conformance tests, run past the end of an episode, for every observation mode."""

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
    state_test,
)

from envs import soccer_v0

# A 2 s half x 2 halves is about 150 steps; the tests below run longer, so they cross the end.
SHORT = dict(half_duration_s=2.0, halves=2)
MODES = ["belief", "detections", "state", {"red": "belief", "blue": "state"}]


@pytest.mark.parametrize("mode", MODES, ids=str)
def test_aec_api(mode):
    api_test(soccer_v0.env(obs_mode=mode, **SHORT), num_cycles=400)


@pytest.mark.parametrize("mode", MODES, ids=str)
def test_parallel_api(mode):
    parallel_api_test(soccer_v0.parallel_env(obs_mode=mode, **SHORT), num_cycles=400)


@pytest.mark.parametrize("mode", ["belief", "detections", "state"])
def test_seed(mode):
    seed_test(lambda: soccer_v0.env(obs_mode=mode, **SHORT), num_cycles=400)
    parallel_seed_test(lambda: soccer_v0.parallel_env(obs_mode=mode, **SHORT), num_cycles=400)


def test_max_cycles():
    max_cycles_test(soccer_v0)


def test_render_modes():
    render_test(lambda render_mode=None: soccer_v0.env(render_mode=render_mode, **SHORT))


def test_state():
    state_test(soccer_v0.env(**SHORT), soccer_v0.parallel_env(**SHORT))


@pytest.mark.parametrize("team_size", [1, 2, 5])
def test_team_sizes_play_whole_episode(team_size):
    env = soccer_v0.parallel_env(team_size=team_size, **SHORT)
    obs, _ = env.reset(seed=3)
    assert env.agents == [f"red_{i}" for i in range(team_size)] + [f"blue_{i}" for i in range(team_size)]
    steps = 0
    while env.agents:
        obs, _, term, trunc, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
        steps += 1
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), a
    assert all(term.values())
    assert 2 * 2.0 * 30 <= steps < 2 * 2.0 * 30 + 200


@pytest.mark.parametrize("mode", ["belief", "detections", "state", "pixels"])
def test_a_robot_without_teammates_gets_no_comm_block(mode):
    """With team_size=1 there is nobody to hear: comm_dim keeps the message floats in the action
    but the observation has no comm block, and the episode runs."""
    env = soccer_v0.parallel_env(team_size=1, comm_dim=3, obs_mode=mode, half_duration_s=1.0, halves=1)
    obs, _ = env.reset(seed=0)
    layout = env.unwrapped.layout("red_0")
    assert "comm" not in layout.slices and env.action_space("red_0").shape == (7 + 3,)
    for _ in range(40):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), a


def test_all_agents_end_together_and_game_terminates():
    env = soccer_v0.parallel_env(**SHORT)
    env.reset(seed=0)
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    assert set(term.values()) == {True} and set(trunc.values()) == {False}


def test_truncation_at_max_cycles_is_shared():
    env = soccer_v0.parallel_env(max_cycles=5)
    env.reset(seed=0)
    for k in range(5):
        _, _, term, trunc, _ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    assert set(trunc.values()) == {True} and set(term.values()) == {False}
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_unknown_keyword_raises_type_error():
    with pytest.raises(TypeError):
        soccer_v0.parallel_env(team_sizes=3)


@pytest.mark.parametrize("kwargs", [dict(team_size=0), dict(team_size=6), dict(obs_mode="vision"),
                                    dict(obs_mode={"green": "state"}), dict(vision="lidar"),
                                    dict(half_duration_s=-1.0), dict(comm_dim=-2), dict(render_mode="ascii")])
def test_bad_arguments_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        soccer_v0.parallel_env(**kwargs)


def test_observation_clipping_matches_numpy_minimum_then_maximum_bit_for_bit():
    from envs.soccer.observations import clip_rows

    rng = np.random.default_rng(0)
    low = rng.choice(np.array([-1.0, 0.0, -0.0, -2.5], np.float32), 64)
    high = low + rng.choice(np.array([0.0, 1.0, 3.0], np.float32), 64)
    rows = rng.choice(np.concatenate([low, high, [np.nan, 0.0, -0.0, np.inf, -np.inf]]).astype(np.float32), (16, 64))
    rows[::3] += rng.normal(0, 1, (len(rows[::3]), 64)).astype(np.float32)
    expected = np.maximum(np.minimum(rows, high), low)
    clip_rows(rows, low, high)
    assert rows.view(np.uint32).tolist() == expected.view(np.uint32).tolist()
