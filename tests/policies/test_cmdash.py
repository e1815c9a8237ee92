"""The CMDash policy through the env: registry, protocol, and the report's figures as placed scenes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import policies
from cmdash_team.behaviors.shoot import DODGE
from cmdash_team.field import FIELD
from cmdash_team.messaging import Role
from envs.soccer.config import GeometricCameraConfig
from policies.arena import play_match
from policies.base import Policy
from policies.cmdash import CMDashPolicy
from tests.envs.scenes import of_type, scene

CMDASH_NAMES = ["cmdash", "cmdash_no_avoid", "cmdash_no_dodge", "cmdash_no_comm", "cmdash_simple_wm"]


def _bind(env, policy, agents):
    policy.bind({a: env.layout(a) for a in agents}, {a: env.action_space(a) for a in agents})
    policy.reset(seed=0)


def _play(env, red, blue, steps, watch=None):
    """Step ``red`` and ``blue`` policies; return (truth per step, watched memory states, events)."""
    reds = [a for a in env.possible_agents if a.startswith("red")]
    blues = [a for a in env.possible_agents if a.startswith("blue")]
    _bind(env, red, reds)
    _bind(env, blue, blues)
    obs, *_ = env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})
    truths, states, events = [], [], []
    for _ in range(steps):
        if not env.agents:
            break
        acts = {a: (red if a in reds else blue).act(a, obs[a]) for a in env.agents}
        obs, _, _, _, infos = env.step(acts)
        truths.append(env.truth())
        if watch is not None:
            states.append(red.memory[watch].shooter.machine.state)
        events += next(iter(infos.values()))["events"]
    return truths, states, events


def test_registry_builds_every_cmdash_variant_on_the_belief_observation():
    for name in CMDASH_NAMES:
        p = policies.make(name)
        assert isinstance(p, Policy) and isinstance(p, CMDashPolicy)
        assert (p.name, p.obs_mode, p.action_mode) == (name, "belief", "motion")
    assert policies.make("cmdash_simple_wm").world_model_mode == "simple"
    assert policies.make("cmdash_simple_wm").stack_config.world_model.robot_model_mode == "simple"
    assert policies.make("cmdash").world_model_mode == "tracking"
    assert not policies.make("cmdash_no_avoid").config.avoid and not policies.make("cmdash_no_dodge").config.dodge
    assert not policies.make("cmdash_no_comm").config.use_comm


def test_cmdash_refuses_a_non_belief_layout_and_unbound_agents():
    env = scene(obs_mode="detections")
    p = policies.make("cmdash")
    with pytest.raises(ValueError, match="belief"):
        p.bind({"red_1": env.layout("red_1")}, {"red_1": env.action_space("red_1")})
    with pytest.raises(ValueError, match="bind"):
        p.act("red_2", np.zeros(3, np.float32))


def test_one_cmdash_instance_drives_a_team_within_the_action_space():
    env = scene(comm_dim=2)
    p = policies.make("cmdash")
    _bind(env, p, env.possible_agents)
    obs, *_ = env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})
    for _ in range(40):
        acts = {a: p.act(a, obs[a]) for a in env.agents}
        for a, act in acts.items():
            assert env.action_space(a).contains(act) and not act[7:].any(), (a, act)
        obs, *_ = env.step(acts)
    assert set(p.memory) == set(env.possible_agents)
    assert p.announcement("red_0")[0] == Role.GOALIE and p.announcement("nobody") == (Role.NONE, 0)


# The figures test behaviour, not perception: no false ball detections to chase.
NO_FALSE_BALLS = replace(GeometricCameraConfig(), false_ball_rate=0.0)
FIGURE5 = {"red_1": (-1.2, 0.0, 0.0), "blue_1": (-0.3, 0.02, np.pi), "blue_2": (-0.25, -0.55, np.pi)}


def test_figure5_walks_around_an_opponent_in_its_path_on_the_open_side():
    # red_1 walks to the ball; blue_1 stands in its path and blue_2 closes the right-hand side.
    env = scene(FIGURE5, ball=(0.8, 0.45), camera=NO_FALSE_BALLS)
    truths, _, events = _play(env, policies.make("cmdash"), policies.make("still"), 240)
    i, j = env.possible_agents.index("red_1"), env.possible_agents.index("blue_1")
    path = np.array([t.poses[i, :2] for t in truths])
    passing = path[np.argmin(np.abs(path[:, 0] - truths[0].poses[j, 0]))]
    assert passing[1] > 0.25, passing  # went round on the left, the open side
    gap = min(np.hypot(*(t.poses[i, :2] - t.poses[j, :2])) for t in truths)
    assert gap > 0.3, gap  # kept clear of the robot it avoided
    assert any(e["agent"] == "red_1" for e in of_type(events, "grab") + of_type(events, "kick"))


def test_figure5_without_avoid_walks_into_the_robot():
    env = scene(FIGURE5, ball=(0.8, 0.45), camera=NO_FALSE_BALLS)
    truths, _, _ = _play(env, policies.make("cmdash_no_avoid"), policies.make("still"), 90)
    i, j = env.possible_agents.index("red_1"), env.possible_agents.index("blue_1")
    gap = min(np.hypot(*(t.poses[i, :2] - t.poses[j, :2])) for t in truths)
    assert gap < 0.35, gap


def test_figure7_holding_the_ball_before_the_goalie_sidesteps_and_scores():
    x, y = 1.55, 0.35
    # The ball starts where the camera sees it (closer, it is below the image); the robot takes it.
    env = scene({"red_1": (x, y, 0.0), "blue_0": (2.3, 0.2, np.pi)}, ball=(x + 0.4, y), camera=NO_FALSE_BALLS)
    truths, states, events = _play(env, policies.make("cmdash"), policies.make("still"), 150, watch="red_1")
    assert of_type(events, "grab") and of_type(events, "grab")[0]["agent"] == "red_1"
    assert DODGE in states
    goals = of_type(events, "goal")
    assert goals and goals[0].get("team", "red") == "red", events
    i = env.possible_agents.index("red_1")
    first = next(k for k, t in enumerate(truths) if t.ball_holder == "red_1")
    last = next(k for k in range(first, len(truths)) if truths[k].ball_holder != "red_1") - 1
    grab_y, kick_y = truths[first].poses[i, 1], truths[last].poses[i, 1]
    assert kick_y < grab_y - 0.02, (grab_y, kick_y)  # it stepped towards the inside before the kick
    assert (last - first) * env.robot.frame_dt < 2.6
    assert not of_type(events, "penalty")


@pytest.mark.slow
def test_goalie_stays_in_its_area_in_a_short_match():
    env = scene(half_duration_s=40.0, halves=1, obs_mode={"red": "belief", "blue": "detections"})
    env.reset(seed=1)
    truths, _, events = _play(env, policies.make("cmdash"), policies.make("chaser"), 1500)
    i = env.possible_agents.index("red_0")
    margin = 0.3
    front = -FIELD.half_length + FIELD.penalty_area_depth
    for t in truths:
        if "red_0" in t.penalized:
            continue
        x, y = t.poses[i, :2]
        assert x < front + margin and abs(y) < FIELD.penalty_area_width / 2 + margin, (t.cycle, x, y)
    assert not [e for e in of_type(events, "penalty") if e["agent"].startswith("red")
                and e.get("reason") == "illegal_defender"]


@pytest.mark.slow
def test_cmdash_beats_chaser_in_a_short_match():
    r = play_match("cmdash", "chaser", seed=1, half_duration_s=90.0, halves=1)
    assert r.score["red"] > r.score["blue"], r.score


def test_belief_reader_gives_the_same_frame_as_decode_belief():
    from cmdash_team.behaviors.engine import BeliefReader, Frame
    from cmdash_team.belief import decode_belief

    env = scene({"red_1": (-1.0, 0.3, 0.2), "blue_1": (-0.4, 0.3, np.pi)}, ball=(0.2, 0.3))
    reader = {a: BeliefReader(env.layout(a)) for a in env.possible_agents}
    p = policies.make("cmdash")
    _bind(env, p, env.possible_agents)
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    fields = [n for n in Frame.__slots__ if not n.startswith("_")] + ["teammates", "robots", "opponents", "mates_seen"]
    compared = 0
    for _ in range(45):
        for a, o in obs.items():
            slow, fast = Frame(decode_belief(env.layout(a), o)), reader[a].frame(o)
            for name in fields:
                x, y = getattr(slow, name), getattr(fast, name)
                assert x == pytest.approx(y, abs=1e-6) if isinstance(x, float) else x == y, (a, name, x, y)
            compared += bool(fast.teammates) and bool(fast.robots) and fast.ball_valid
        obs, *_ = env.step({a: p.act(a, o) for a, o in obs.items()})
    assert compared > 0


def test_simple_wm_stack_config_builds_simple_world_models_in_the_env():
    p = policies.make("cmdash_simple_wm")
    env = scene(stack={"red": p.stack_config})
    assert env.unwrapped.stack("red_1").world_model.config.robot_model_mode == "simple"
    assert env.unwrapped.stack("blue_1").world_model.config.robot_model_mode == "tracking"


@pytest.mark.slow
def test_ready_state_walks_every_robot_to_its_kickoff_spot():
    from cmdash_team.formation import kickoff_formation
    from envs.soccer.config import RefereeConfig

    start = {"red_0": (-1.0, 1.2, 1.0), "red_1": (-2.0, -1.3, 0.0), "red_2": (0.5, -1.0, 2.0),
             "red_3": (-0.3, 1.5, -1.0)}
    env = scene(start, referee=replace(RefereeConfig(), auto_place_ready=False))
    env.reset(seed=0, options={"positions": {**start}, "game_state": "ready", "kickoff": "red"})
    truths, _, _ = _play(env, policies.make("cmdash"), policies.make("still"), 25 * 30)
    spots = kickoff_formation(4, True, 1.0)
    end = truths[-1]
    assert end.game_state == "ready"
    for k in range(4):
        i = env.possible_agents.index(f"red_{k}")
        assert np.hypot(*(end.poses[i, :2] - spots[k, :2])) < 0.2, (k, end.poses[i], spots[k])
