"""Helpers for placed-scene tests: build an env, place robots and ball, run scripted actions."""

from __future__ import annotations

import numpy as np

from envs import soccer_v0

FAR = {  # everybody parked well away from the action, facing along the side lines
    "red_0": (-2.4, 0.0, 0.0), "red_1": (-1.0, -1.6, 0.0), "red_2": (-1.5, -1.6, 0.0), "red_3": (-2.0, -1.6, 0.0),
    "blue_0": (2.4, 0.0, np.pi), "blue_1": (1.0, -1.6, np.pi), "blue_2": (1.5, -1.6, np.pi), "blue_3": (2.0, -1.6, np.pi),
}


def scene(positions=None, ball=(0.0, 0.0), ball_velocity=(0.0, 0.0), seed=0, **kwargs):
    """A parallel env reset into ``playing`` with the given placements (others at FAR)."""
    env = soccer_v0.parallel_env(**kwargs)
    pos = dict(FAR)
    pos.update(positions or {})
    env.reset(seed=seed, options={"positions": pos, "ball": ball, "ball_velocity": ball_velocity})
    return env


def zeros(env):
    return {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}


def run(env, steps, actions=None):
    """Step ``steps`` times with fixed per-agent actions (others still); returns all events."""
    events = []
    for _ in range(steps):
        if not env.agents:
            break
        act = zeros(env)
        for a, v in (actions or {}).items():
            act[a] = np.asarray(v, np.float32)
        _, _, _, _, infos = env.step(act)
        events.extend(next(iter(infos.values()))["events"])
    return events


def of_type(events, kind):
    return [e for e in events if e["type"] == kind]
