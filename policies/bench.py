"""``cmdash-team bench``: env steps per second, measured in one run against references.

Every figure is measured in the same process, one after another, so ratios are meaningful on a
shared, noisy machine: physics alone (pymunk stepping the same world), the env in each
observation mode with random actions, and PettingZoo's ``pistonball_v6`` when it is importable.
"""

from __future__ import annotations

import time
from typing import TextIO

import numpy as np

from envs import soccer_v0


def _actions(env, rng: np.random.Generator, k: int = 64) -> list[dict]:
    return [{a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.possible_agents}
            for _ in range(k)]


def env_steps_per_second(steps: int, **kwargs) -> float:
    """Parallel env steps per second with pre-drawn random actions."""
    env = soccer_v0.parallel_env(**kwargs)
    env.reset(seed=0)
    acts = _actions(env, np.random.default_rng(0))
    for k in range(50):  # warm-up (numba compilation, caches)
        if not env.agents:
            env.reset()
        env.step(acts[k % len(acts)])
    t = time.perf_counter()
    for k in range(steps):
        if not env.agents:
            env.reset()
        env.step(acts[k % len(acts)])
    return steps / (time.perf_counter() - t)


def physics_steps_per_second(steps: int) -> float:
    """Frames per second of the pymunk world alone (same robots, sub-steps and bulk reads)."""
    env = soccer_v0.parallel_env()
    env.reset(seed=0)
    world = env._world
    rng = np.random.default_rng(0)
    cmds = rng.uniform(-0.3, 0.3, (64, env.n, 3))
    t = time.perf_counter()
    for k in range(steps):
        world.step(cmds[k % 64])
    return steps / (time.perf_counter() - t)


def pistonball_agent_steps_per_second(steps: int) -> float | None:
    """pistonball_v6 agent-steps per second (its 20 agents x parallel steps), or None."""
    try:
        from pettingzoo.butterfly import pistonball_v6
    except Exception:  # pragma: no cover - optional
        return None
    env = pistonball_v6.parallel_env()
    env.reset(seed=0)
    n = len(env.agents)
    t = time.perf_counter()
    done = 0
    while done < steps:
        if not env.agents:
            env.reset()
        env.step({a: env.action_space(a).sample() for a in env.agents})
        done += 1
    return done * n / (time.perf_counter() - t)


def run_bench(steps: int = 3000, pistonball: bool = True, out: TextIO | None = None) -> dict[str, float]:
    """Measure and print the table; returns the figures."""
    res: dict[str, float] = {"physics only (frames/s)": physics_steps_per_second(steps)}
    for mode in ("detections", "state"):
        res[f"env {mode} (steps/s)"] = env_steps_per_second(steps, obs_mode=mode, half_duration_s=60.0)
    pb = pistonball_agent_steps_per_second(max(200, steps // 10)) if pistonball else None
    if out is not None:
        print("| measurement | per second | ratio |", file=out)
        print("|---|---:|---:|", file=out)
        phys = res["physics only (frames/s)"]
        for k, v in res.items():
            print(f"| {k} | {v:,.0f} | {v / phys:.2f} x physics |", file=out)
        if pb is not None:
            det = res["env detections (steps/s)"]
            print(f"| pistonball_v6 (agent-steps/s) | {pb:,.0f} | |", file=out)
            print(f"| env detections agent-steps/s (8 agents) vs pistonball | {det * 8:,.0f} | "
                  f"{det * 8 / pb:.1f} x pistonball |", file=out)
    if pb is not None:
        res["pistonball_v6 (agent-steps/s)"] = pb
    return res
