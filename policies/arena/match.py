"""Play one match between two teams of policies and summarize it.

A team is a policy name (``"chaser"``), a Policy instance, or a list with one name or Policy
per robot (mixed teams). The env is built so every robot gets the observation mode its policy
needs (``Policy.obs_mode``).
"""

from __future__ import annotations

import json
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence, Union

import numpy as np

from envs import soccer_v0
from policies.base import Policy
from policies.registry import make

TeamSpec = Union[str, Policy, Sequence[Union[str, Policy]]]


def resolve_team(spec: TeamSpec, team_size: int) -> list[Policy]:
    """One Policy per robot of a team. Names are checked before anything is built."""
    if isinstance(spec, (str,)) or not isinstance(spec, Sequence):
        items = [spec] * team_size
        shared = True
    else:
        items = list(spec)
        shared = False
        if len(items) != team_size:
            raise ValueError(f"a mixed team needs {team_size} policies, one per robot; got {len(items)}")
    built: dict[str, Policy] = {}
    out = []
    for it in items:
        if isinstance(it, str):
            if shared:
                # One instance drives the whole team, as a team's shared program would.
                it = built.setdefault(it, make(it))
            else:
                it = make(it)
        elif not isinstance(it, Policy):
            raise ValueError(f"team member must be a policy name or a Policy, got {type(it).__name__}")
        out.append(it)
    return out


def team_label(spec: TeamSpec) -> str:
    """A short name for a team spec."""
    if isinstance(spec, str):
        return spec
    if isinstance(spec, Sequence):
        return "+".join(team_label(s) for s in spec)
    return getattr(spec, "name", type(spec).__name__)


@dataclass
class MatchResult:
    """The outcome and record of one match.

    Attributes:
        red: Label of the red team.
        blue: Label of the blue team.
        seed: Env seed.
        score: Goals per team.
        winner: ``"red"``, ``"blue"`` or ``"draw"``.
        cycles: Env steps played.
        sim_time: Simulated seconds.
        wall_time: Seconds of wall-clock time.
        events: Every referee event of the match (kicks and grabs included).
        penalties: Penalty events only.
        event_counts: Number of events of each type.
        config: The env keyword arguments of the match (JSON-friendly).
    """

    red: str
    blue: str
    seed: int
    score: dict[str, int]
    winner: str
    cycles: int
    sim_time: float
    wall_time: float
    events: list[dict] = field(default_factory=list)
    penalties: list[dict] = field(default_factory=list)
    event_counts: dict[str, int] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True)

    def write(self, path: str | Path) -> Path:
        """Write the result as JSON; returns the path."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.to_json())
        return p


def _jsonable(kwargs: dict) -> dict:
    out = {}
    for k, v in kwargs.items():
        if hasattr(v, "__dataclass_fields__"):
            out[k] = {"type": type(v).__name__, **{f: getattr(v, f) for f in v.__dataclass_fields__ if f != "landmarks"}}
        else:
            out[k] = v
    return json.loads(json.dumps(out, default=str))


def play_match(red: TeamSpec, blue: TeamSpec, seed: int = 0, *, gif: str | Path | None = None,
               gif_fps: float = 10.0, gif_scale: float = 60.0, **env_kwargs: Any) -> MatchResult:
    """Play a whole match and return its result.

    Args:
        red: The red team (a policy name, a Policy, or one per robot).
        blue: The blue team.
        seed: Seed of the env and of every policy.
        gif: If given, write an animated GIF of the match to this path.
        gif_fps: Frames per second of the GIF.
        gif_scale: Pixels per metre of the GIF.
        **env_kwargs: Passed to ``soccer_v0.parallel_env`` (``obs_mode`` is set from the policies).
    """
    if "obs_mode" in env_kwargs:
        raise ValueError("play_match sets obs_mode from the policies; do not pass it")
    team_size = env_kwargs.get("team_size", 4)
    if not isinstance(team_size, int) or not 1 <= team_size <= 5:
        raise ValueError(f"team_size must be an integer from 1 to 5, got {team_size!r}")
    teams = {"red": resolve_team(red, team_size), "blue": resolve_team(blue, team_size)}
    drivers = {f"{t}_{i}": p for t, ps in teams.items() for i, p in enumerate(ps)}
    obs_mode = {a: p.obs_mode for a, p in drivers.items()}
    env = soccer_v0.parallel_env(obs_mode=obs_mode, **env_kwargs)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    policies = list({id(p): p for p in drivers.values()}.values())
    for k, p in enumerate(policies):
        mine = [a for a, q in drivers.items() if q is p]
        p.bind({a: env.layout(a) for a in mine}, {a: env.action_space(a) for a in mine})
        p.reset(seed=int(np.random.SeedSequence([seed, k]).generate_state(1)[0]))
    recorder = renderer = None
    if gif is not None:
        from envs.soccer.recording import GifRecorder
        from envs.soccer.render import Renderer

        renderer = Renderer(env.field, env.robot, "rgb_array", gif_scale)
        recorder = GifRecorder(gif, fps=env.robot.frame_rate, max_fps=gif_fps)
    events: list[dict] = []
    try:
        while env.agents:
            if recorder is not None and recorder.wants():
                percepts = {a: env.percepts(a) for a in env.possible_agents}
                recorder.add(renderer.draw(env.truth(), percepts, env.camera_config.robot_range))
            elif recorder is not None:
                recorder.skip()
            actions = {a: drivers[a].act(a, obs[a]) for a in env.agents}
            obs, _, _, _, infos = env.step(actions)
            if infos:
                events.extend(next(iter(infos.values()))["events"])
    finally:
        if recorder is not None:
            recorder.close()
            renderer.close()
    truth = env.truth()
    score = truth.score
    winner = "draw" if score["red"] == score["blue"] else max(score, key=score.get)
    config = _jsonable({"obs_mode": obs_mode, **env_kwargs})
    return MatchResult(
        red=team_label(red), blue=team_label(blue), seed=seed, score=dict(score), winner=winner, cycles=truth.cycle,
        sim_time=round(truth.time, 6), wall_time=round(time.perf_counter() - t0, 3), events=events,
        penalties=[e for e in events if e["type"] == "penalty"],
        event_counts=dict(sorted(Counter(e["type"] for e in events).items())), config=config,
    )
