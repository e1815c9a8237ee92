"""Bad input gets a clear error and changes nothing; out-of-range actions are clipped with one warning."""

import math
import pickle
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from envs import soccer_v0

DIM = 7


def _env():
    env = soccer_v0.parallel_env(half_duration_s=3.0, halves=1)
    env.reset(seed=1)
    return env


def _zeros(env):
    return {a: np.zeros(DIM, np.float32) for a in env.agents}


def _snapshot(env):
    t = env.truth()
    return (t.poses.copy(), t.ball.copy(), t.cycle, env.unwrapped._motor.walk.copy())


def _unchanged(before, after):
    return all(np.array_equal(a, b) for a, b in zip(before, after))


BAD_VALUES = [np.nan, np.inf, -np.inf]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(agent=st.sampled_from([f"{t}_{i}" for t in ("red", "blue") for i in range(4)]),
       index=st.integers(0, DIM - 1), bad=st.sampled_from(BAD_VALUES))
def test_nan_or_inf_raises_naming_the_agent_and_changes_nothing(agent, index, bad):
    env = _env()
    acts = _zeros(env)
    acts[agent] = acts[agent].copy()
    acts[agent][index] = bad
    before = _snapshot(env)
    with pytest.raises(ValueError, match=agent):
        env.step(acts)
    assert _unchanged(before, _snapshot(env))


@settings(max_examples=40, deadline=None)
@given(shape=st.sampled_from([(), (DIM - 1,), (DIM + 1,), (1, DIM), (DIM, 1), (0,)]))
def test_wrong_shape_raises(shape):
    env = _env()
    acts = _zeros(env)
    acts["blue_2"] = np.zeros(shape, np.float32)
    before = _snapshot(env)
    with pytest.raises(ValueError, match="blue_2.*shape"):
        env.step(acts)
    assert _unchanged(before, _snapshot(env))


@pytest.mark.parametrize("value", [np.array(["a"] * DIM), np.array([None] * DIM, dtype=object),
                                   np.zeros(DIM, dtype=bool), np.zeros(DIM, dtype=complex)])
def test_wrong_dtype_kind_raises(value):
    env = _env()
    acts = _zeros(env)
    acts["red_3"] = value
    with pytest.raises(ValueError, match="red_3"):
        env.step(acts)


def test_missing_and_unknown_agents_raise():
    env = _env()
    acts = _zeros(env)
    del acts["red_1"]
    with pytest.raises(ValueError, match="missing.*red_1"):
        env.step(acts)
    acts = _zeros(env)
    acts["green_9"] = np.zeros(DIM, np.float32)
    with pytest.raises(ValueError, match="unknown.*green_9"):
        env.step(acts)
    with pytest.raises(ValueError, match="dict"):
        env.step([np.zeros(DIM)] * 8)
    assert env.truth().cycle == 0


@settings(max_examples=40, deadline=None)
@given(values=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), min_size=DIM, max_size=DIM))
def test_finite_actions_of_any_size_step_and_stay_in_spaces(values):
    env = _env()
    acts = _zeros(env)
    acts["red_1"] = np.array(values, np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        obs, rew, *_ = env.step(acts)
    for a, o in obs.items():
        assert env.observation_space(a).contains(o)
    assert all(math.isfinite(r) for r in rew.values())


def test_out_of_range_is_clipped_with_one_warning_per_episode():
    env = _env()
    acts = _zeros(env)
    acts["red_1"] = np.full(DIM, 5.0, np.float32)
    with pytest.warns(RuntimeWarning, match="clipped"):
        env.step(acts)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(acts)  # no second warning in the same episode
    env.reset(seed=2)
    with pytest.warns(RuntimeWarning, match="clipped"):
        env.step(acts)


def test_exact_bounds_and_one_ulp_inside_do_not_warn_but_one_ulp_past_does():
    env = _env()
    acts = _zeros(env)
    acts["red_1"] = np.array([1, -1, 1, -1, 1, -1, 1], np.float32)
    acts["red_2"] = np.nextafter(np.ones(DIM, np.float32), np.float32(0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(acts)
    acts["red_1"] = np.nextafter(np.ones(DIM, np.float32), np.float32(2))
    with pytest.warns(RuntimeWarning, match="clipped"):
        env.step(acts)


def test_clipped_action_acts_like_the_bound():
    a, b = _env(), _env()
    big, one = _zeros(a), _zeros(b)
    big["red_1"] = np.full(DIM, 1e30, np.float32)
    one["red_1"] = np.ones(DIM, np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(10):
            oa, *_ = a.step(big)
            ob, *_ = b.step(one)
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)


@settings(max_examples=3, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_observations_stay_in_their_spaces_over_whole_episodes(seed):
    for mode in ("belief", "detections", "state"):
        env = soccer_v0.parallel_env(obs_mode=mode, half_duration_s=2.0, comm_dim=2)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        while env.agents:
            acts = {a: rng.uniform(-1.2, 1.2, DIM + 2).astype(np.float32) for a in env.agents}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                obs, *_ = env.step(acts)
            for a, o in obs.items():
                assert env.observation_space(a).contains(o), (a, env.layout(a).decode(o))
            assert env.state_space.contains(env.state())


@pytest.mark.parametrize("options, match", [
    ({"positions": {"red_9": (0, 0, 0)}}, "unknown agent"),
    ({"positions": {"red_1": (0, 0)}}, "three finite"),
    ({"positions": {"red_1": (0, np.nan, 0)}}, "three finite"),
    ({"positions": {"red_1": (5.0, 0, 0)}}, "off the carpet"),
    ({"ball": (np.inf, 0)}, "two finite"),
    ({"ball": (0, 9.0)}, "off the carpet"),
    ({"ball_velocity": (1, 2, 3)}, "two finite"),
    ({"kickoff": "green"}, "kickoff"),
    ({"game_state": "halftime"}, "game_state"),
])
def test_bad_reset_options_raise_before_anything_changes(options, match):
    env = _env()
    env.step(_zeros(env))
    before = _snapshot(env)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=3, options=options)
    assert _unchanged(before, _snapshot(env))


def test_place_validates_its_input():
    env = _env()
    with pytest.raises(ValueError, match="unknown agent"):
        env.unwrapped.place("red_7", (0, 0, 0))
    with pytest.raises(ValueError, match="finite"):
        env.unwrapped.place("red_1", (0, np.nan, 0))
    with pytest.raises(ValueError, match="off the carpet"):
        env.unwrapped.place("red_1", (0, 3.0, 0))


def test_physics_fault_is_detected_not_propagated():
    from envs.soccer.physics import PhysicsFault

    env = _env()
    env.unwrapped._world.ball_body.velocity = (float("nan"), 0.0)  # a simulated bug
    with pytest.raises(PhysicsFault, match="NaN"):
        env.step(_zeros(env))


def test_env_pickles():
    env = _env()
    clone = pickle.loads(pickle.dumps(env))
    assert clone.possible_agents == env.possible_agents


@pytest.mark.parametrize("make, bad", [
    ("GeometricCameraConfig", {"recognition_near": 1.2}),
    ("GeometricCameraConfig", {"robot_range": 0.0}),
    ("GeometricCameraConfig", {"bearing_noise": float("nan")}),
    ("GeometricCameraConfig", {"max_line_points": -1}),
    ("ImagingConfig", {"noise_rate": -0.1}),
    ("ImagingConfig", {"background": 1.5}),
])
def test_camera_configs_reject_bad_numbers(make, bad):
    from envs.soccer import config, imaging

    cls = getattr(config, make, None) or getattr(imaging, make)
    with pytest.raises(ValueError, match=next(iter(bad))):
        cls(**bad)


@pytest.mark.parametrize("value", [1.0, 1.0 + 2**-25, 1.0 + 2**-24, math.nextafter(1.0 + 2**-24, 2.0), 1.0 + 2**-23,
                                   -1.0 - 2**-24, math.nextafter(-1.0 - 2**-24, -2.0), 1e300, -1e300])
def test_an_action_is_clipped_exactly_when_float32_puts_it_outside_the_box(value):
    from envs.soccer.actions import ActionValidator

    validator = ActionValidator(DIM)
    action = np.zeros(DIM)
    action[2] = value
    out = np.zeros((1, DIM))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        validator({"red_0": action}, ["red_0"], out)
    with np.errstate(over="ignore"):
        outside = not -1.0 <= np.float32(value) <= 1.0
    assert bool(caught) == outside
    assert out[0, 2] == (np.clip(value, -1.0, 1.0) if outside else value)
