"""Policies: the registry, the protocol, the baselines' behaviour and the match runner."""

import json
import math

import numpy as np
import pytest

import policies
from policies.arena import play_match
from policies.base import Policy
from tests.envs.scenes import of_type, scene


def test_registry_names_and_unknown_name():
    assert {"still", "random", "chaser"} <= set(policies.names())
    with pytest.raises(ValueError, match="unknown policy 'nope'.*chaser"):
        policies.make("nope")


@pytest.mark.parametrize("name", ["still", "random", "chaser"])
def test_policies_follow_the_protocol_and_stay_in_the_action_space(name):
    p = policies.make(name)
    assert isinstance(p, Policy)
    env = scene(obs_mode=p.obs_mode)
    p.bind({a: env.layout(a) for a in env.agents}, {a: env.action_space(a) for a in env.agents})
    p.reset(seed=0)
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    for _ in range(30):
        acts = {a: p.act(a, obs[a]) for a in env.agents}
        for a, act in acts.items():
            assert env.action_space(a).contains(act), (a, act)
        obs, *_ = env.step(acts)


def test_unbound_policy_says_so():
    with pytest.raises(ValueError, match="bind"):
        policies.make("random").act("red_1", np.zeros(3))


def test_random_policy_is_reproducible_by_seed():
    def draws(seed):
        p = policies.make("random")
        env = scene(obs_mode=p.obs_mode)
        p.bind({"red_1": env.layout("red_1")}, {"red_1": env.action_space("red_1")})
        p.reset(seed=seed)
        return np.stack([p.act("red_1", None) for _ in range(5)])
    assert np.array_equal(draws(1), draws(1)) and not np.array_equal(draws(1), draws(2))


def _drive(env, policy, agent, steps):
    policy.bind({agent: env.layout(agent)}, {agent: env.action_space(agent)})
    policy.reset(seed=0)
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    events = []
    for _ in range(steps):
        acts = {a: np.zeros(7, np.float32) for a in env.agents}
        acts[agent] = policy.act(agent, obs[agent])
        obs, _, _, _, infos = env.step(acts)
        events += infos[agent]["events"]
    return events


def test_chaser_walks_to_a_ball_it_sees_and_kicks_it_towards_the_opponent_goal():
    env = scene(positions={"red_1": (0.5, 0.0, 0.0)}, ball=(1.3, 0.1), obs_mode="detections")
    events = _drive(env, policies.make("chaser"), "red_1", 150)
    kicks = [e for e in events if e["type"] == "kick" and e["agent"] == "red_1"]
    assert kicks, "the chaser never kicked"
    assert of_type(events, "goal") and of_type(events, "goal")[0]["team"] == "red"


def test_chaser_searches_by_turning_when_it_sees_no_ball():
    env = scene(positions={"red_1": (0.0, 0.0, 0.0)}, ball=(-1.0, 0.0), obs_mode="detections")  # behind it
    _drive(env, policies.make("chaser"), "red_1", 60)
    x, y, th = env.truth().pose("red_1")
    assert abs(math.remainder(th, 2 * math.pi)) > 1.0  # it turned around towards the ball


def test_play_match_writes_a_consistent_result(tmp_path):
    res = play_match("chaser", "random", seed=3, half_duration_s=2.0, halves=1, team_size=2)
    assert res.red == "chaser" and res.blue == "random" and res.seed == 3
    assert res.cycles > 60 and res.winner in ("red", "blue", "draw")
    goals = [e for e in res.events if e["type"] == "goal"]
    assert sum(res.score.values()) == len(goals)
    path = res.write(tmp_path / "r.json")
    data = json.loads(path.read_text())
    assert data["config"]["team_size"] == 2 and data["score"] == res.score


def test_play_match_is_reproducible_and_mixed_teams_work():
    a = play_match(["chaser", "still"], "random", seed=5, half_duration_s=2.0, halves=1, team_size=2)
    b = play_match(["chaser", "still"], "random", seed=5, half_duration_s=2.0, halves=1, team_size=2)
    assert a.events == b.events and a.red == "chaser+still"


def test_play_match_rejects_bad_teams_before_playing():
    with pytest.raises(ValueError, match="unknown policy"):
        play_match("chaser", "nobody", half_duration_s=2.0)
    with pytest.raises(ValueError, match="one per robot"):
        play_match(["chaser"] * 3, "random", half_duration_s=2.0)


def test_play_match_gives_cmdash_simple_wm_robots_the_simple_world_model():
    res = play_match("cmdash_simple_wm", "cmdash", seed=0, half_duration_s=1.0, halves=1, team_size=2)
    stack = res.config["stack"]  # the recorded config holds each robot's StackConfig (as text)
    assert all("robot_model_mode='simple'" in stack[a] for a in ("red_0", "red_1"))
    assert all("robot_model_mode='tracking'" in stack[a] for a in ("blue_0", "blue_1"))
    assert "stack" not in play_match("cmdash", "chaser", seed=0, half_duration_s=1.0, halves=1, team_size=2).config
