"""Play one match between two teams of policies and summarize it.

A team is a policy name (``"chaser"``), a Policy instance, or a list with one name or Policy
per robot (mixed teams). The env is built so every robot gets the observation mode its policy
needs (``Policy.obs_mode``).

Besides the score and the referee's events, a match measures what the events alone do not say,
from the true state after every step (:class:`MatchStats`): possession (which team's robot
holds the ball or is nearest to it, within reach), shots (kicks whose straight-line path enters
the opponent's goal mouth), collisions (robots coming into contact, as the referee's pushing rule
defines contact), and per-robot kicks, grabs, goals, penalties, distance walked and possession.
A match can also be recorded for an exact replay (``record=PATH``, see :mod:`policies.arena.replay`).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from envs import soccer_v0
from envs.soccer.truth import Truth
from policies.base import Policy
from policies.registry import make

TeamSpec = str | Policy | Sequence[str | Policy]

#: A team is in possession when its robot holds the ball or is the nearest robot to it within
#: this distance of centres (m): the ball under the chin is ~0.19 m from the centre, and a little
#: more covers a robot that is dribbling it.
POSSESSION_RADIUS = 0.3
#: A robot moving more than this in one frame was carried by the referee, not walking (m).
TELEPORT_DISTANCE = 0.2

TEAMS = ("red", "blue")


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


def truth_hash(truth: Truth) -> str:
    """SHA-256 of a truth snapshot: every array's exact bytes and every scalar field.

    Two worlds with the same hash are bit-identical in everything the snapshot holds, so a replay
    that ends on the recorded hash reproduced the match exactly.
    """
    h = hashlib.sha256()
    for f in fields(truth):
        v = getattr(truth, f.name)
        h.update(f.name.encode())
        if isinstance(v, np.ndarray):
            a = np.ascontiguousarray(v)
            h.update(str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
        else:
            # repr of a float is exact (shortest round-trip form), so json is too.
            h.update(json.dumps(v, sort_keys=True, default=str).encode())
    return h.hexdigest()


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
        kickoff: Team that had the first kick-off.
        possession: Fraction of the playing time each team was in possession (``"red"``,
            ``"blue"``) or nobody was (``"loose"``); see :data:`POSSESSION_RADIUS`.
        shots: Kicks per team whose straight-line path enters the opponent's goal mouth.
        kicks: Kicks per team.
        collisions: Contact onsets between robots: ``"red"`` (two red robots), ``"blue"`` (two
            blue robots), ``"opponents"`` (a red and a blue robot).
        robots: Agent -> per-robot stats (policy, kicks, grabs, shots, goals, own_goals,
            penalties, penalty_reasons, collisions, distance_m, possession_s, penalized_s).
        final_hash: :func:`truth_hash` of the final true state.
        replay: Path of the replay file, if the match was recorded.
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
    kickoff: str = "red"
    possession: dict[str, float] = field(default_factory=dict)
    shots: dict[str, int] = field(default_factory=dict)
    kicks: dict[str, int] = field(default_factory=dict)
    collisions: dict[str, int] = field(default_factory=dict)
    robots: dict[str, dict[str, Any]] = field(default_factory=dict)
    final_hash: str = ""
    replay: str | None = None

    def to_dict(self, *, events: bool = True) -> dict[str, Any]:
        """The result as a JSON-friendly dict (``events=False`` leaves the long event list out)."""
        d = asdict(self)
        if not events:
            d.pop("events")
        return d

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, sort_keys=True)

    def write(self, path: str | Path) -> Path:
        """Write the result as JSON; returns the path."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.to_json())
        return p


class MatchStats:
    """Accumulates possession, shots, collisions and per-robot stats from per-step truth.

    Args:
        env: The match env (read for the field, the frame period and the contact distance).
        policies: Agent -> label of the policy driving it.
    """

    def __init__(self, env: soccer_v0.SoccerEnv, policies: dict[str, str]) -> None:
        self.agents = list(env.possible_agents)
        self.n = len(self.agents)
        self.team = np.array([TEAMS.index(a.split("_")[0]) for a in self.agents])
        self.dt = env.robot.frame_dt
        self.field = env.field
        self.contact = env.referee_config.pushing_contact_distance
        self.robots: dict[str, dict[str, Any]] = {
            a: {"policy": policies[a], "kicks": 0, "grabs": 0, "shots": 0, "goals": 0, "own_goals": 0,
                "penalties": 0, "penalty_reasons": {}, "collisions": 0, "distance_m": 0.0,
                "possession_s": 0.0, "penalized_s": 0.0}
            for a in self.agents
        }
        self.possession_s = {"red": 0.0, "blue": 0.0, "loose": 0.0}
        self.shots = dict.fromkeys(TEAMS, 0)
        self.kicks = dict.fromkeys(TEAMS, 0)
        self.collisions = {"red": 0, "blue": 0, "opponents": 0}
        self._in_contact = np.zeros((self.n, self.n), dtype=bool)
        self._upper = np.triu(np.ones((self.n, self.n), dtype=bool), k=1)
        self._last_touch: str | None = None
        self._prev: Truth | None = None
        self._distance = np.zeros(self.n)

    def start(self, truth: Truth) -> None:
        """Remember the state after reset."""
        self._prev = truth

    def _on_target(self, team: str, ball: np.ndarray, vel: np.ndarray) -> bool:
        sign = 1.0 if team == "red" else -1.0  # red attacks +x
        vx = float(vel[0]) * sign
        if vx <= 1e-6:
            return False
        t = (self.field.half_length - float(ball[0]) * sign) / vx
        y = float(ball[1]) + t * float(vel[1])
        return t >= 0.0 and abs(y) < self.field.goal_width / 2

    def step(self, truth: Truth, events: Sequence[dict]) -> None:
        """Account for one env step: ``truth`` is the state after it, ``events`` its events."""
        prev = self._prev
        active = np.array([a not in truth.penalized for a in self.agents])
        for e in events:
            kind = e["type"]
            if kind == "kick":
                a = e["agent"]
                team = a.split("_")[0]
                r = self.robots[a]
                r["kicks"] += 1
                self.kicks[team] += 1
                self._last_touch = a
                if self._on_target(team, truth.ball, truth.ball_velocity):
                    r["shots"] += 1
                    self.shots[team] += 1
            elif kind == "grab":
                self.robots[e["agent"]]["grabs"] += 1
                self._last_touch = e["agent"]
            elif kind == "penalty":
                r = self.robots[e["agent"]]
                r["penalties"] += 1
                r["penalty_reasons"][e["reason"]] = r["penalty_reasons"].get(e["reason"], 0) + 1
            elif kind == "goal":
                # Credit the last robot seen kicking or grabbing the ball; a goal for the other
                # team than that robot's is an own goal.
                if self._last_touch is not None:
                    r = self.robots[self._last_touch]
                    r["goals" if self._last_touch.startswith(e["team"]) else "own_goals"] += 1
                self._last_touch = None
            elif kind in ("set", "ball_out", "game_stuck"):
                self._last_touch = None
        for i in np.flatnonzero(~active):
            self.robots[self.agents[i]]["penalized_s"] += self.dt

        poses = truth.poses[:, :2]
        d = np.hypot(poses[:, None, 0] - poses[None, :, 0], poses[:, None, 1] - poses[None, :, 1])
        touching = (d < self.contact) & active[:, None] & active[None, :]
        onset = touching & ~self._in_contact & self._upper
        self._in_contact = touching
        for i, j in zip(*np.nonzero(onset), strict=True):
            ti, tj = self.team[i], self.team[j]
            self.collisions[TEAMS[ti] if ti == tj else "opponents"] += 1
            self.robots[self.agents[i]]["collisions"] += 1
            self.robots[self.agents[j]]["collisions"] += 1

        if prev is not None:
            step = np.hypot(*(truth.poses[:, :2] - prev.poses[:, :2]).T)
            was_active = np.array([a not in prev.penalized for a in self.agents])
            walked = active & was_active & (step < TELEPORT_DISTANCE)
            self._distance += np.where(walked, step, 0.0)

        if truth.game_state == "playing":
            holder = truth.ball_holder
            if holder is None:
                bd = np.hypot(poses[:, 0] - truth.ball[0], poses[:, 1] - truth.ball[1])
                bd = np.where(active, bd, np.inf)
                i = int(np.argmin(bd))
                holder = self.agents[i] if bd[i] < POSSESSION_RADIUS else None
            if holder is None:
                self.possession_s["loose"] += self.dt
            else:
                self.possession_s[holder.split("_")[0]] += self.dt
                self.robots[holder]["possession_s"] += self.dt
        self._prev = truth

    def summary(self) -> dict[str, Any]:
        """Possession fractions, shots, kicks, collisions and per-robot stats (JSON-friendly)."""
        total = sum(self.possession_s.values())
        possession = {k: (round(v / total, 4) if total > 0 else 0.0) for k, v in self.possession_s.items()}
        robots = {}
        for i, (a, r) in enumerate(self.robots.items()):
            robots[a] = {**r, "distance_m": round(float(self._distance[i]), 3),
                         "possession_s": round(r["possession_s"], 3), "penalized_s": round(r["penalized_s"], 3)}
        return {"possession": possession, "shots": dict(self.shots), "kicks": dict(self.kicks),
                "collisions": dict(self.collisions), "robots": robots}


def _jsonable(kwargs: dict) -> dict:
    out = {}
    for k, v in kwargs.items():
        if hasattr(v, "__dataclass_fields__"):
            fields_ = {f: getattr(v, f) for f in v.__dataclass_fields__ if f != "landmarks"}
            out[k] = {"type": type(v).__name__, **fields_}
        else:
            out[k] = v
    return json.loads(json.dumps(out, default=str))


def play_match(red: TeamSpec, blue: TeamSpec, seed: int = 0, *, gif: str | Path | None = None,
               gif_fps: float = 10.0, gif_scale: float = 60.0, kickoff: str = "red",
               record: str | Path | None = None, **env_kwargs: Any) -> MatchResult:
    """Play a whole match and return its result.

    Args:
        red: The red team (a policy name, a Policy, or one per robot).
        blue: The blue team.
        seed: Seed of the env and of every policy.
        gif: If given, write an animated GIF of the match to this path.
        gif_fps: Frames per second of the GIF.
        gif_scale: Pixels per metre of the GIF.
        kickoff: Team with the first kick-off (``"red"`` or ``"blue"``).
        record: If given, write a replay of the match to this path (``.npz``; see
            :mod:`policies.arena.replay`).
        **env_kwargs: Passed to ``soccer_v0.parallel_env`` (``obs_mode`` is set from the policies).

    Raises:
        ValueError: For a bad team, ``kickoff`` or env argument, before any step is played.
    """
    if "obs_mode" in env_kwargs:
        raise ValueError("play_match sets obs_mode from the policies; do not pass it")
    if kickoff not in TEAMS:
        raise ValueError(f"kickoff must be 'red' or 'blue', got {kickoff!r}")
    team_size = env_kwargs.get("team_size", 4)
    if not isinstance(team_size, int) or not 1 <= team_size <= 5:
        raise ValueError(f"team_size must be an integer from 1 to 5, got {team_size!r}")
    teams = {"red": resolve_team(red, team_size), "blue": resolve_team(blue, team_size)}
    drivers = {f"{t}_{i}": p for t, ps in teams.items() for i, p in enumerate(ps)}
    obs_mode = {a: p.obs_mode for a, p in drivers.items()}
    if "stack" not in env_kwargs and any(hasattr(p, "stack_for") for p in drivers.values()):
        # Policies that need a particular robot software (e.g. cmdash_simple_wm's simple world
        # model) say so; other robots get the default stack.
        from cmdash_team.stack import StackConfig

        base = StackConfig()
        stacks = {a: (p.stack_for(base) if hasattr(p, "stack_for") else base) for a, p in drivers.items()}
        if any(st != base for st in stacks.values()):
            env_kwargs = {**env_kwargs, "stack": stacks}
    env = soccer_v0.parallel_env(obs_mode=obs_mode, **env_kwargs)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed, options={"kickoff": kickoff} if kickoff != "red" else None)
    policies = list({id(p): p for p in drivers.values()}.values())
    for k, p in enumerate(policies):
        mine = [a for a, q in drivers.items() if q is p]
        p.bind({a: env.layout(a) for a in mine}, {a: env.action_space(a) for a in mine})
        p.reset(seed=int(np.random.SeedSequence([seed, k]).generate_state(1)[0]))
    labels = {a: team_label(p) for a, p in drivers.items()}
    stats = MatchStats(env, labels)
    stats.start(env.truth())
    log = None
    if record is not None:
        from policies.arena.replay import ActionLog

        log = ActionLog(env.possible_agents)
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
            if log is not None:
                log.add(actions)
            obs, _, _, _, infos = env.step(actions)
            step_events = next(iter(infos.values()))["events"] if infos else ()
            events.extend(step_events)
            stats.step(env.truth(), step_events)
    finally:
        if recorder is not None:
            recorder.close()
            renderer.close()
    truth = env.truth()
    score = truth.score
    winner = "draw" if score["red"] == score["blue"] else max(score, key=score.get)
    config = _jsonable({"obs_mode": obs_mode, **env_kwargs})
    final_hash = truth_hash(truth)
    replay_path = None
    if log is not None:
        from policies.arena.replay import Replay

        rep = Replay(seed=seed, kickoff=kickoff, env_kwargs={"obs_mode": obs_mode, **env_kwargs},
                     agents=list(env.possible_agents), actions=log.array(), final_hash=final_hash,
                     meta={"red": team_label(red), "blue": team_label(blue), "policies": labels,
                           "score": dict(score)})
        replay_path = str(rep.save(record))
    summary = stats.summary()
    return MatchResult(
        red=team_label(red), blue=team_label(blue), seed=seed, score=dict(score), winner=winner, cycles=truth.cycle,
        sim_time=round(truth.time, 6), wall_time=round(time.perf_counter() - t0, 3), events=events,
        penalties=[e for e in events if e["type"] == "penalty"],
        event_counts=dict(sorted(Counter(e["type"] for e in events).items())), config=config,
        kickoff=kickoff, final_hash=final_hash, replay=replay_path, **summary,
    )
