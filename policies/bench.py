"""``cmdash-team bench``: env steps per second, measured in one run against references.

Every figure is measured in the same process, one after another, so ratios are meaningful on a
shared, noisy machine: physics alone (pymunk stepping the same world), the env in each
observation mode with random actions, PettingZoo's ``pistonball_v6`` when it is importable, and
the whole stack (pixel vision, beliefs, a policy driving all eight robots) split into stages.
"""

from __future__ import annotations

import time
from collections import defaultdict
from typing import TextIO

import numpy as np

from envs import soccer_v0
from policies.registry import make, names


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
    env = soccer_v0.parallel_env(obs_mode="state")
    env.reset(seed=0)
    world = env.unwrapped._world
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
    except ImportError:  # pragma: no cover - optional (needs pygame and pymunk, which we have)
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


class StageTimer:
    """Times named stages of one env by wrapping its components' methods (benchmarks only)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, obj: object, method: str, stage: str) -> None:
        """Count the time of ``obj.method`` under ``stage`` from now on."""
        inner = getattr(obj, method)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - t

        setattr(obj, method, timed)


def stack_stages(steps: int, policy: str, vision: str = "pixels",
                 shares: bool = True) -> tuple[float, dict[str, float]]:
    """Steps per second of 8 robots driven by ``policy``, and each stage's share of the time.

    The rate is timed over ``steps`` steps with nothing wrapped; the shares (when ``shares``;
    else ``{}``) come from the next ``steps`` steps of the same game, with every stage's method
    wrapped by a :class:`StageTimer` (whose own cost, about 17 timed calls a step, would
    otherwise count against the rate).
    """
    drivers = make(policy)
    env = soccer_v0.parallel_env(obs_mode=drivers.obs_mode, vision=vision, half_duration_s=600.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    drivers.bind({a: u.layout(a) for a in u.possible_agents}, {a: u.action_space(a) for a in u.possible_agents})
    drivers.reset(seed=0)

    def run(n: int) -> float:
        nonlocal obs
        t = time.perf_counter()
        for _ in range(n):
            if not env.agents:
                obs, _ = env.reset()
            obs, *_ = env.step({a: drivers.act(a, obs[a]) for a in env.agents})
        return time.perf_counter() - t

    run(30)  # warm-up
    rate = steps / run(steps)
    if not shares:
        return rate, {}
    timer = StageTimer()
    timer.wrap(u._world, "step", "physics")
    timer.wrap(u._referee, "update", "referee")
    if vision == "pixels":
        # The detectors' share is what observe() spends outside the renderer.
        timer.wrap(u._pixels, "observe", "vision")
        timer.wrap(u._pixels.imager, "scene", "cameras (scene and scan-grid render)")
        timer.wrap(u._pixels.imager, "render_grids", "cameras (scene and scan-grid render)")
    else:
        timer.wrap(u._camera, "observe", "cameras and vision")
    if u._stacks is not None:
        timer.wrap(u._stacks.filter, "step", "localization")
        timer.wrap(u._stacks, "update_world_models", "world model")
        timer.wrap(u._stacks, "write_beliefs", "belief encoding")
    timer.wrap(u, "_radio_frame", "radio")
    timer.wrap(drivers, "act", "behaviours (policy)")
    total = run(steps)
    seconds = dict(timer.seconds)
    if vision == "pixels":
        seconds["vision (detectors)"] = seconds.pop("vision") - seconds["cameras (scene and scan-grid render)"]
    part = {k: v / total for k, v in seconds.items()}
    part["other (observations, rewards, motor, env glue)"] = 1.0 - sum(part.values())
    return rate, part


def run_bench(steps: int = 3000, pistonball: bool = True, out: TextIO | None = None,
              stack_steps: int | None = None) -> dict[str, float]:
    """Measure and print the tables; returns the figures."""
    res: dict[str, float] = {"physics only (frames/s)": physics_steps_per_second(steps)}
    for mode in ("detections", "state", "belief"):
        res[f"env {mode} (steps/s)"] = env_steps_per_second(steps, obs_mode=mode, half_duration_s=60.0)
    slow = max(50, steps // 10)
    res["env belief, pixel vision (steps/s)"] = env_steps_per_second(slow, obs_mode="belief", vision="pixels",
                                                                     half_duration_s=60.0)
    pb = pistonball_agent_steps_per_second(max(200, steps // 10)) if pistonball else None
    if pb is not None:
        res["pistonball_v6 (agent-steps/s)"] = pb
    policy = "cmdash" if "cmdash" in names() else "chaser"
    # The whole stack runs longer than the other rows: its behaviour varies over a game, and a
    # few hundred steps gave rates 20 % apart from run to run.
    stack_steps = stack_steps or max(slow, 2 * steps // 3)
    stack_rate, shares = stack_stages(stack_steps, policy)
    res[f"whole stack: 8 x {policy}, pixel vision (steps/s)"] = stack_rate
    res[f"whole stack: 8 x {policy}, geometric camera (steps/s)"] = stack_stages(stack_steps, policy,
                                                                               vision="geometric",
                                                                               shares=False)[0]
    if out is not None:
        phys = res["physics only (frames/s)"]
        print("| measurement | per second | ratio |", file=out)
        print("|---|---:|---:|", file=out)
        for k, v in res.items():
            if k.startswith("pistonball"):
                continue
            print(f"| {k} | {v:,.0f} | {v / phys:.3f} x physics |", file=out)
        if pb is not None:
            det = res["env detections (steps/s)"]
            print(f"| pistonball_v6 (agent-steps/s) | {pb:,.0f} | |", file=out)
            print(f"| env detections, agent-steps/s (8 agents) | {det * 8:,.0f} | {det * 8 / pb:.1f} x pistonball |",
                  file=out)
        print(f"\nWhole stack, 8 x {policy} on pixel vision: {stack_rate:,.0f} steps/s; share of the time:\n", file=out)
        print("| stage | share |", file=out)
        print("|---|---:|", file=out)
        for k, v in sorted(shares.items(), key=lambda kv: -kv[1]):
            print(f"| {k} | {100 * v:.1f} % |", file=out)
    return res
