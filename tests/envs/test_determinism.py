"""Same seed and actions, bit-identical trajectories: in one process, across processes, after reset, after pickling."""

import pickle
import subprocess
import sys
import textwrap

import numpy as np

from envs import soccer_v0

ROLLOUT = textwrap.dedent("""
    import hashlib, numpy as np
    from envs import soccer_v0

    def rollout(env, seed, steps=240):
        h = hashlib.sha256()
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            if not env.agents:
                break
            acts = {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.agents}
            obs, rew, term, trunc, infos = env.step(acts)
            for a in sorted(obs):
                h.update(obs[a].tobytes())
                h.update(np.float64(rew[a]).tobytes())
            h.update(env.state().tobytes())
            h.update(env.truth().poses.tobytes())
        return h.hexdigest()
""")
exec(ROLLOUT)


def test_same_seed_same_trajectory_in_one_process():
    assert rollout(soccer_v0.parallel_env(), 7) == rollout(soccer_v0.parallel_env(), 7)  # noqa: F821


def test_belief_mode_with_radio_and_stacks_is_deterministic():
    def env():
        return soccer_v0.parallel_env(obs_mode="belief")
    assert rollout(env(), 21) == rollout(env(), 21)  # noqa: F821


def test_different_seeds_differ():
    assert rollout(soccer_v0.parallel_env(), 7) != rollout(soccer_v0.parallel_env(), 8)  # noqa: F821


def test_reset_of_a_used_env_replays_exactly():
    env = soccer_v0.parallel_env()
    first = rollout(env, 11)  # noqa: F821
    rollout(env, 99)  # noqa: F821
    assert rollout(env, 11) == first  # noqa: F821


def test_unseeded_resets_continue_deterministically_from_the_first_seed():
    def chain():
        env = soccer_v0.parallel_env()
        env.reset(seed=5)
        env.reset()
        return env.truth().poses.tobytes() + env.state().tobytes() + bytes(str(env._seed_seq.entropy), "ascii")
    assert chain() == chain()


def test_across_processes():
    code = ROLLOUT + "\nprint(rollout(soccer_v0.parallel_env(obs_mode='belief'), 13))\n"
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={"PYTHONHASHSEED": str(k), "PATH": ""}).stdout.strip() for k in (1, 2)}
    assert outs == {rollout(soccer_v0.parallel_env(obs_mode="belief"), 13)}  # noqa: F821


def test_pickled_copy_replays_the_same():
    env = soccer_v0.parallel_env(obs_mode="state")
    clone = pickle.loads(pickle.dumps(env))
    assert rollout(clone, 3) == rollout(env, 3)  # noqa: F821


def test_observations_do_not_depend_on_rendering():
    plain = soccer_v0.parallel_env()
    drawn = soccer_v0.parallel_env(render_mode="rgb_array")
    o1, _ = plain.reset(seed=4)
    o2, _ = drawn.reset(seed=4)
    rng = np.random.default_rng(0)
    for k in range(60):
        acts = {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in plain.agents}
        o1, *_ = plain.step(acts)
        o2, *_ = drawn.step(acts)
        if k % 10 == 0:
            frame = drawn.render()
            assert frame.ndim == 3 and frame.dtype == np.uint8
        for a in o1:
            assert np.array_equal(o1[a], o2[a])
    drawn.close()
