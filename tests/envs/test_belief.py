"""The belief observation and the robot stacks inside the env: own sensors only, messages over the radio."""

import math

import numpy as np
import pytest

from cmdash_team.belief import decode_belief
from envs import soccer_v0
from envs.soccer.radio import RadioConfig
from tests.envs.scenes import run, scene


def _belief_env(**kw):
    return scene(obs_mode="belief", **kw)


def test_stack_exposes_the_contract_and_tracks_the_true_pose():
    env = _belief_env(positions={"red_1": (0.0, 0.0, 0.0), "blue_1": (0.8, 0.1, math.pi)}, ball=(0.6, -0.2))
    run(env, 30)
    st = env.unwrapped.stack("red_1")
    est = st.pose_estimate
    assert est.shape == (3,) and np.hypot(*(est[:2] - env.truth().pose("red_1")[:2])) < 0.15
    models = st.world_model.robots
    assert any(m.team == 1 and np.hypot(*(m.position - (0.8, 0.1))) < 0.25 for m in models)
    for m in models:
        assert m.position.shape == (2,) and (m.velocity is None or m.velocity.shape == (2,)) and m.history_len >= 1
    assert st.world_model.ball.valid


def test_the_belief_does_not_see_a_kidnapping_until_the_sensors_say_so():
    env = _belief_env(positions={"red_1": (-1.0, 0.0, 0.0)})
    obs = None
    for _ in range(20):
        obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    before = decode_belief(env.layout("red_1"), obs["red_1"]).pose
    env.unwrapped.place("red_1", (1.0, 1.0, 0.5))
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    after = decode_belief(env.layout("red_1"), obs["red_1"]).pose
    # One frame later the robot still believes it is roughly where it was (odometry says it stood still).
    assert np.hypot(*(after[:2] - before[:2])) < 0.3


def test_blue_beliefs_are_in_the_team_frame():
    env = _belief_env(positions={"blue_1": (1.0, 0.5, math.pi)})
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    b = decode_belief(env.layout("blue_1"), obs["blue_1"])
    assert b.pose[0] == pytest.approx(-1.0, abs=0.1) and b.pose[1] == pytest.approx(-0.5, abs=0.1)
    assert abs(math.remainder(b.pose[2], 2 * math.pi)) < 0.2  # it faces its attack direction


def test_teammates_hear_each_other_and_losing_every_message_silences_them():
    env = _belief_env()
    obs = {}
    for _ in range(30):
        obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    assert len(decode_belief(env.layout("red_1"), obs["red_1"]).teammates) == 3
    env = _belief_env(radio=RadioConfig(loss=1.0))
    for _ in range(30):
        obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    assert decode_belief(env.layout("red_1"), obs["red_1"]).teammates == []


@pytest.mark.parametrize("mode", ["belief", "detections", "state"])
def test_learned_messages_reach_teammates_only_after_the_latency(mode):
    env = soccer_v0.parallel_env(obs_mode=mode, comm_dim=3, radio=RadioConfig(loss=0.0), half_duration_s=5)
    env.reset(seed=0)
    assert env.action_space("red_0").shape == (10,)
    got = []
    for f in range(8):
        acts = {a: np.zeros(10, np.float32) for a in env.agents}
        acts["red_1"][7:] = (0.5, -0.25, 1.0)
        obs, *_ = env.step(acts)
        got.append(env.layout("red_0").decode(obs["red_0"])["comm"].reshape(3, 3)[0].copy())  # red_0's slot of red_1
        assert np.all(env.layout("blue_0").decode(obs["blue_0"])["comm"] == 0)
    arrived = [k for k, g in enumerate(got) if np.allclose(g, (0.5, -0.25, 1.0), atol=1e-3)]
    assert arrived and arrived[0] >= 1  # never in the frame it was sent


def test_a_penalized_robot_relocalizes_after_reentry():
    from envs.soccer.config import RefereeConfig

    env = _belief_env(positions={"red_1": (0.0, 0.8, 0.0)}, ball=(0.2, 0.8),
                      referee=RefereeConfig(removal_duration=2.0, game_stuck=False))
    run(env, 150, {"red_1": [0, 0, 0, 0, 0, 0, 1]})  # held too long: removed, back after 2 s
    run(env, 60, {"red_1": [0, 0, 0, 0.8, 0, 0, -1]})
    assert "red_1" not in env.truth().penalized
    err = np.hypot(*(env.unwrapped.stack("red_1").pose_estimate[:2] - env.truth().pose("red_1")[:2]))
    assert err < 0.3


def _recovery_frames(method, seed):
    from cmdash_team.localization import LocalizationConfig

    env = _belief_env(seed=seed, positions={"red_1": (-1.0, 0.0, 0.0)}, localization=LocalizationConfig(method=method))
    scan = [0, 0, 0, 0, 0, 0, -1]
    for k in range(30):
        scan[3] = math.sin(k / 8)
        run(env, 1, {"red_1": scan})
    env.unwrapped.place("red_1", (0.2, 0.9, 0.0))  # 1.5 m away, not told
    for k in range(150):
        scan[3] = math.sin(k / 8)
        run(env, 1, {"red_1": scan})
        err = np.hypot(*(env.unwrapped.stack("red_1").pose_estimate[:2] - env.truth().pose("red_1")[:2]))
        if err < 0.3:
            return k + 1
    return 10_000


@pytest.mark.slow
def test_localization_recovers_from_a_kidnap_within_five_seconds_and_faster_with_sensor_resetting():
    sr = [_recovery_frames("sensor_resetting", s) for s in range(3)]
    mcl = [_recovery_frames("mcl", s) for s in range(3)]
    assert max(sr) <= 150
    assert np.median(mcl) > np.median(sr)


def test_stack_of_a_non_belief_agent_is_refused():
    env = scene(obs_mode={"red": "belief", "blue": "detections"})
    with pytest.raises(ValueError, match="runs no stack"):
        env.unwrapped.stack("blue_1")


def test_stack_config_per_team_selects_the_simple_world_model():
    from cmdash_team.stack import StackConfig, with_simple_world_model

    env = scene(obs_mode="belief", stack={"blue": with_simple_world_model(StackConfig())})
    assert env.unwrapped.stack("blue_1").world_model.config.robot_model_mode == "simple"
    assert env.unwrapped.stack("red_1").world_model.config.robot_model_mode == "tracking"


def test_without_the_reentry_hint_a_returning_robot_must_find_itself():
    from cmdash_team.stack import StackConfig
    from envs.soccer.config import RefereeConfig

    def after_reentry(hint):
        env = _belief_env(positions={"red_1": (-1.0, 0.8, 0.0)}, ball=(-0.8, 0.8), stack=StackConfig(reentry_hint=hint),
                          referee=RefereeConfig(removal_duration=2.0, game_stuck=False))
        run(env, 130, {"red_1": [0, 0, 0, 0, 0, 0, 1]})  # held too long: removed for 2 s
        errs = []
        for k in range(150):
            run(env, 1, {"red_1": [0, 0, 0, math.sin(k / 8), 0, 0, -1]})
            if "red_1" not in env.truth().penalized:
                errs.append(np.hypot(*(env.unwrapped.stack("red_1").pose_estimate[:2] - env.truth().pose("red_1")[:2])))
        return errs
    told, untold = after_reentry(True), after_reentry(False)
    assert told[0] < 0.3  # told: on one of the two spots at once
    assert untold[0] > 0.5  # not told: it still believes it is where it was picked up
    assert min(untold) < 0.3  # and sensor resetting finds it again


def test_moving_opponent_option_puts_a_walking_opponent_in_the_message():
    """StackConfig(moving_opponent_speed=...) reaches the env's messages: with room for one robot,
    red_1 reports the opponent walking across its view, not the still ones beside it."""
    from cmdash_team.messaging import decode
    from cmdash_team.stack import StackConfig

    placed = {"red_1": (0.0, 0.0, 0.0), "blue_1": (1.0, -0.4, math.pi / 2), "blue_2": (1.1, 0.35, math.pi)}
    walk = {"blue_1": [0.6, 0, 0, 0, 0, 0, 0]}
    reported = {}
    for option in (None, 0.15):
        env = _belief_env(positions=placed, ball=(-1.5, 1.0), seed=3,
                          stack=StackConfig(max_reported_robots=1, moving_opponent_speed=option))
        run(env, 25, walk)
        st = env.unwrapped.stack("red_1")
        msg = decode(st._batch.message(st.index), StackConfig().message)
        reported[option] = msg.robots
    moving = reported[0.15]
    assert len(moving) == 1 and moving[0].team == 1 and moving[0].velocity is not None
    assert math.hypot(*moving[0].velocity) > 0.15 and moving[0].position[1] > -0.4
    still = reported[None]
    assert len(still) == 1 and (still[0].velocity is None or math.hypot(*still[0].velocity) < 0.15)
