"""action_mode="skills": a Discrete choice of CMDash skills that the env runs on the robot's belief."""

import math

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from cmdash_team.behaviors.skills import SKILLS
from envs import soccer_v0
from tests.envs.scenes import FAR, of_type


def test_skills_space_and_api():
    env = soccer_v0.parallel_env(action_mode="skills", obs_mode="state", team_size=2, half_duration_s=1.0, halves=1)
    assert env.action_space("red_1").n == len(SKILLS)
    parallel_api_test(env, num_cycles=80)


def test_mixed_action_modes_per_team():
    env = soccer_v0.parallel_env(action_mode={"red": "skills", "blue": "motion"}, team_size=2, half_duration_s=2.0)
    env.reset(seed=0)
    assert env.action_space("red_0").shape == () and env.action_space("blue_0").shape == (7,)
    obs, *_ = env.step({"red_0": 6, "red_1": 0, "blue_0": np.zeros(7, np.float32), "blue_1": np.zeros(7, np.float32)})
    assert env.unwrapped.stack("red_1") is not None  # skills robots run a stack


@pytest.mark.parametrize("bad", [7, -1, 2.5, np.array([1, 2]), "kick", None])
def test_bad_skill_raises_naming_the_agent_and_changes_nothing(bad):
    env = soccer_v0.parallel_env(action_mode="skills", team_size=2, half_duration_s=2.0)
    env.reset(seed=0)
    before = env.unwrapped.truth().poses.copy()
    acts = dict.fromkeys(env.agents, 0)
    acts["blue_1"] = bad
    with pytest.raises(ValueError, match="blue_1"):
        env.step(acts)
    assert np.array_equal(env.unwrapped.truth().poses, before) and env.unwrapped.truth().cycle == 0


def test_comm_needs_motion_actions():
    with pytest.raises(ValueError, match="comm_dim"):
        soccer_v0.parallel_env(action_mode="skills", comm_dim=4)


def test_kick_to_goal_skill_scores_from_in_front_of_an_empty_goal():
    env = soccer_v0.parallel_env(action_mode="skills", obs_mode="belief")
    pos = dict(FAR)
    pos["red_1"] = (1.2, 0.2, 0.0)
    pos["blue_0"] = (2.4, 1.5, math.pi)  # the goalie is away
    env.reset(seed=1, options={"positions": pos, "ball": (1.6, 0.2)})
    events = []
    for _ in range(300):
        acts = dict.fromkeys(env.agents, SKILLS.index("go_to_role_position"))
        acts["red_1"] = SKILLS.index("kick_to_goal")
        *_, infos = env.step(acts)
        events += infos["red_1"]["events"]
        if of_type(events, "goal"):
            break
    assert of_type(events, "goal") and of_type(events, "goal")[0]["team"] == "red"


def test_skills_mode_is_deterministic():
    def roll():
        env = soccer_v0.parallel_env(action_mode="skills", obs_mode="state", team_size=2, half_duration_s=5)
        env.reset(seed=4)
        rng = np.random.default_rng(1)
        out = []
        for _ in range(60):
            obs, *_ = env.step({a: int(rng.integers(len(SKILLS))) for a in env.agents})
            out.append(env.unwrapped.truth().poses.copy())
        return np.stack(out)
    assert np.array_equal(roll(), roll())


def test_search_ball_skill_faces_a_found_ball_and_never_holds_it():
    env = soccer_v0.parallel_env(action_mode="skills", obs_mode="state")
    pos = dict(FAR)
    pos["red_1"] = (0.0, 0.0, 1.2)  # the ball is ahead and to the right, inside the camera's reach
    env.reset(seed=2, options={"positions": pos, "ball": (0.7, 0.0)})
    events = []
    for _ in range(200):
        acts = dict.fromkeys(env.agents, SKILLS.index("go_to_role_position"))
        acts["red_1"] = SKILLS.index("search_ball")
        *_, infos = env.step(acts)
        events += infos["red_1"]["events"]
    assert not [e for e in events if e["type"] == "penalty" and e["agent"] == "red_1"]
    x, y, th = env.unwrapped.truth().pose("red_1")
    bearing = math.remainder(math.atan2(0.0 - y, 0.7 - x) - th, 2 * math.pi)
    assert abs(bearing) < 0.3  # it turned to face the ball
    assert env.unwrapped.truth().ball_holder != "red_1"
