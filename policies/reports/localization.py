"""The localization report (issue 4): pose error and recovery of every robot in scripted games.

For each seed one scripted game is played once per localization method (sensor resetting, plain
MCL, Augmented MCL) with the same seed, the same policies and the same kidnap schedule. The
scripted ``chaser`` reads only its camera, so its games do not depend on the method: the true
trajectories are the same for all three methods, which the report checks and records.

Measured per method, over all robots of all games:

- **Normal play**: position error (m) and heading error (deg), median and 95th percentile, over
  frames in which the game is playing, the robot is not penalized and is not recovering from a
  removal or kidnap (those frames are measured separately below).
- **Re-entry after a removal**: from the frame the robot is put back on the field (the stack is
  told, by the game controller, that it stands at one of the two re-entry spots), the time until
  its position error stays under ``recovery_tol`` for ``hold_frames`` frames. A robot that has not
  recovered after ``recovery_window`` seconds is a failure; one whose window is cut short by the
  end of the game, another removal or another kidnap is censored (left out of the statistics).
- **Kidnaps**: the same recovery time after ``env.unwrapped.place`` moves a field player by
  ``kidnap_distance`` at fixed times, without telling it. Goalies are not kidnapped (moving them
  out of their area is a different experiment) and targets stay out of the penalty areas (a
  field player placed there would be removed as an illegal defender).

Outputs: ``localization.json`` (every number, the config and the per-event records),
``localization.md`` (the table), ``localization.png`` (position error over time of one robot
for each method, removals shaded and kidnaps marked) and ``localization_particles.png`` (the
renderer's particle overlay: one robot half a second after a kidnap, each method side by side).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cmdash_team.field import FIELD
from cmdash_team.geometry import wrap_angle
from cmdash_team.localization import LocalizationConfig
from cmdash_team.localization.config import METHODS
from cmdash_team.robot import ERS7
from cmdash_team.stack import StackConfig
from policies.reports import GameFrame, fmt, json_number, play_scripted_game, quantiles, scripted_policy_name

FPS = ERS7.frame_rate


@dataclass(frozen=True)
class LocalizationReportConfig:
    """Parameters of the localization report.

    Attributes:
        seeds: Games per method (seeds 0..seeds-1).
        half_duration: Seconds per half.
        halves: Halves per game.
        methods: Localization methods compared, on the same games.
        kidnap_first: Game time of the first kidnap (s).
        kidnap_period: Seconds between kidnaps (one robot each).
        kidnap_distance: How far a kidnapped robot is moved (m).
        removal_first: Game time of the first forced removal (s).
        removal_period: Seconds between forced removals (one robot each); 0 for none.
        recovery_tol: Position error under which a robot counts as localized (m).
        hold_frames: Frames the error must stay under the tolerance to count as recovered (frames).
        recovery_window: Seconds after a re-entry or kidnap after which a robot not yet recovered
            is a failure (s).
        policy: Scripted policy of both teams; ``None`` picks ``cmdash`` if registered, else ``chaser``.
        reentry_hint: Whether a robot put back after a removal is told the two re-entry spots
            (``StackConfig.reentry_hint``); False makes re-entry a kidnap the filter must detect.
    """

    seeds: int = 4
    half_duration: float = 90.0
    halves: int = 2
    methods: tuple[str, ...] = METHODS
    kidnap_first: float = 12.0
    kidnap_period: float = 15.0
    kidnap_distance: float = 1.5
    removal_first: float = 5.0
    removal_period: float = 20.0
    recovery_tol: float = 0.3
    hold_frames: int = 15
    recovery_window: float = 10.0
    policy: str | None = None
    reentry_hint: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.seeds, int) or self.seeds < 1:
            raise ValueError(f"seeds must be an integer >= 1, got {self.seeds!r}")
        if not (self.half_duration > 0 and math.isfinite(self.half_duration)):
            raise ValueError(f"half_duration must be a positive number of seconds, got {self.half_duration!r}")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            raise ValueError(f"methods must be a non-empty subset of {METHODS}, got {self.methods!r}")
        for name in ("kidnap_period", "kidnap_distance", "recovery_tol", "recovery_window"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if not (self.removal_period >= 0 and math.isfinite(self.removal_period)):
            raise ValueError(f"removal_period must be >= 0 (0: no forced removals), got {self.removal_period!r}")


@dataclass
class GameRecord:
    """Per-frame errors of one game (rows are frames after each step, columns agents).

    Attributes:
        agents: Agent names, the column order.
        time: ``(T,)`` game time of each row (s).
        playing: ``(T,)`` whether the game state was ``playing``.
        penalized: ``(T, n)`` robots serving a removal.
        pos_error: ``(T, n)`` position error of each robot's estimate (m).
        heading_error: ``(T, n)`` absolute heading error (rad).
        disturbances: ``(kind, agent index, row)`` with kind ``"reentry"``, ``"kidnap"`` or ``"penalty"``.
        truth_digest: Hash of the true poses over the game (equal digests = the same game).
    """

    agents: tuple[str, ...]
    time: np.ndarray
    playing: np.ndarray
    penalized: np.ndarray
    pos_error: np.ndarray
    heading_error: np.ndarray
    disturbances: list[tuple[str, int, int]] = field(default_factory=list)
    truth_digest: str = ""


class _Disturber:
    """Kidnaps and forced removals at fixed game times, by the same rule for every method.

    A kidnap moves a field player by ``kidnap_distance``; a forced removal puts a field player in
    its own penalty area, where the referee removes it as an illegal defender at once, so that
    the game has removals (and, 30 s later, re-entries) at known times and not only when the
    behaviour happens to break a rule. The victim is the next field player in a seeded rotation
    that is on the field and has not been disturbed (removed, put back, kidnapped) within the
    recovery window; a kidnap's direction is the first of a seeded list of angles whose target
    lies inside the lines, outside both penalty areas and clear of the other robots.
    """

    def __init__(self, cfg: LocalizationReportConfig, seed: int, agents: tuple[str, ...]) -> None:
        self.cfg = cfg
        rng = np.random.default_rng(np.random.SeedSequence([seed, 7001]))
        players = [a for a in agents if not a.endswith("_0")]
        shift = int(rng.integers(len(players))) if players else 0
        self.order = players[shift:] + players[:shift]
        self.angles = rng.uniform(-math.pi, math.pi, 24)
        self.next_kidnap = cfg.kidnap_first
        self.next_removal = cfg.removal_first if cfg.removal_period > 0 else math.inf
        self.count = 0
        self.removal_count = 0
        self.last_disturbed: dict[str, float] = {}
        self.kidnaps: list[dict[str, Any]] = []
        self.removals: list[dict[str, Any]] = []

    def _target(self, i: int, poses: np.ndarray, active: np.ndarray) -> np.ndarray | None:
        f, d = FIELD, self.cfg.kidnap_distance
        x_max = f.half_length - f.penalty_area_depth - 0.3
        y_max = f.half_width - 0.25
        others = poses[active & (np.arange(len(poses)) != i), :2]
        for k in range(len(self.angles)):
            a = self.angles[(self.count * 5 + k) % len(self.angles)]
            x, y = poses[i, 0] + d * math.cos(a), poses[i, 1] + d * math.sin(a)
            if abs(x) > x_max or abs(y) > y_max:
                continue
            if len(others) and np.min(np.hypot(others[:, 0] - x, others[:, 1] - y)) < 0.45:
                continue
            return np.array([x, y, poses[i, 2]])
        return None

    def _victims(self, truth: Any, active: np.ndarray, start: int) -> list[tuple[str, int]]:
        out = []
        for k in range(len(self.order)):
            agent = self.order[(start + k) % len(self.order)]
            i = truth.agents.index(agent)
            if active[i] and truth.time - self.last_disturbed.get(agent, -math.inf) >= self.cfg.recovery_window:
                out.append((agent, i))
        return out

    def __call__(self, env: Any, frame: int) -> list[tuple[str, str]]:
        """Disturb whoever is due before the next step; returns ``(kind, agent)`` of each move."""
        truth = env.truth()
        if truth.game_state != "playing":
            return []
        done: list[tuple[str, str]] = []
        active = np.array([a not in truth.penalized for a in truth.agents])
        if truth.time >= self.next_removal:
            for agent, i in self._victims(truth, active, 3 * self.removal_count + 1):
                team = agent.split("_")[0]
                gx = FIELD.goal_x(team)
                goalie = truth.poses[truth.agents.index(f"{team}_0")]
                # Inside the own area, on the side away from the goalie so the bodies do not overlap.
                y = -0.45 if goalie[1] > 0 else 0.45
                pose = (gx - math.copysign(FIELD.penalty_area_depth / 2, gx), y, float(truth.poses[i, 2]))
                env.place(agent, pose)
                self.removals.append({"agent": agent, "row": frame, "time": round(truth.time, 4)})
                self.last_disturbed[agent] = truth.time
                active[i] = False
                done.append(("removal", agent))
                break
            self.removal_count += 1
            self.next_removal += self.cfg.removal_period
        if truth.time >= self.next_kidnap:
            for agent, i in self._victims(truth, active, self.count):
                target = self._target(i, truth.poses, active)
                if target is None:
                    continue
                env.place(agent, tuple(target))
                self.kidnaps.append({"agent": agent, "row": frame, "time": round(truth.time, 4),
                                     "from": [round(float(v), 3) for v in truth.poses[i]],
                                     "to": [round(float(v), 3) for v in target]})
                self.last_disturbed[agent] = truth.time
                done.append(("kidnap", agent))
                break
            # One attempt per scheduled time: if nobody could be moved, the next slot tries again.
            self.count += 1
            self.next_kidnap += self.cfg.kidnap_period
        return done


def record_game(cfg: LocalizationReportConfig, seed: int, method: str) -> tuple[GameRecord, dict[str, list[dict]]]:
    """Play one scripted game with ``method`` and record every robot's pose error each frame.

    Returns:
        The record, and the kidnaps and forced removals made (``{"kidnaps": [...], "removals": [...]}``).
    """
    rows_t, rows_play, rows_pen, rows_pos, rows_head = [], [], [], [], []
    digest = hashlib.sha256()
    disturbances: list[tuple[str, int, int]] = []
    kidnapper: _Disturber | None = None

    def before(env: Any, frame: int) -> None:
        nonlocal kidnapper
        if kidnapper is None:
            kidnapper = _Disturber(cfg, seed, tuple(env.possible_agents))
        for kind, agent in kidnapper(env, frame):
            # A forced removal shows up as the referee's penalty event; only kidnaps are recorded here.
            if kind == "kidnap":
                disturbances.append(("kidnap", env.possible_agents.index(agent), frame))

    def after(gf: GameFrame) -> None:
        env = gf.env
        truth = env.truth()
        est = np.array([env.stack(a).pose_estimate for a in truth.agents])
        rows_t.append(truth.time)
        rows_play.append(truth.game_state == "playing")
        rows_pen.append([a in truth.penalized for a in truth.agents])
        rows_pos.append(np.hypot(est[:, 0] - truth.poses[:, 0], est[:, 1] - truth.poses[:, 1]))
        rows_head.append(np.abs(wrap_angle(est[:, 2] - truth.poses[:, 2])))
        digest.update(np.ascontiguousarray(truth.poses).tobytes())
        for e in gf.events:
            if e["type"] in ("penalty", "reentry"):
                disturbances.append((e["type"], truth.agents.index(e["agent"]), gf.frame - 1))
                if kidnapper is not None:
                    kidnapper.last_disturbed[e["agent"]] = truth.time

    env = play_scripted_game(seed, policy=cfg.policy, half_duration=cfg.half_duration, halves=cfg.halves,
                             before_step=before, on_frame=after,
                             localization=LocalizationConfig(method=method),
                             stack=StackConfig(reentry_hint=cfg.reentry_hint))
    rec = GameRecord(
        agents=tuple(env.possible_agents), time=np.array(rows_t), playing=np.array(rows_play, dtype=bool),
        penalized=np.array(rows_pen, dtype=bool), pos_error=np.array(rows_pos), heading_error=np.array(rows_head),
        disturbances=disturbances, truth_digest=digest.hexdigest()[:16],
    )
    return rec, {"kidnaps": kidnapper.kidnaps if kidnapper else [], "removals": kidnapper.removals if kidnapper else []}


def recoveries(rec: GameRecord, cfg: LocalizationReportConfig) -> tuple[list[dict], np.ndarray]:
    """Recovery time of every re-entry and kidnap of a game, and the mask of recovering frames.

    Returns:
        One dict per event (``kind``, ``agent``, ``time``, ``outcome`` of ``"recovered"``,
        ``"failed"`` or ``"censored"``, ``seconds`` to recover or ``None``), and a ``(T, n)`` bool
        mask of the frames spent recovering (excluded from the normal-play statistics).
    """
    T = len(rec.time)
    hold, window = cfg.hold_frames, round(cfg.recovery_window * FPS)
    mask = np.zeros(rec.pos_error.shape, dtype=bool)
    events = []
    for kind, i, row in rec.disturbances:
        if kind == "penalty" or row >= T:
            continue
        # The window ends early at the robot's next disturbance of any kind.
        later = [r for _, j, r in rec.disturbances if j == i and r > row]
        stop = min([T, row + window, *later])
        ok = rec.pos_error[row:stop, i] <= cfg.recovery_tol
        found = None
        if len(ok) >= hold:
            run = np.convolve(ok.astype(np.int32), np.ones(hold, dtype=np.int32), mode="valid")
            hits = np.flatnonzero(run == hold)
            if len(hits):
                found = int(hits[0])
        if found is not None:
            outcome, seconds = "recovered", found / FPS
            mask[row : row + found + hold, i] = True
        elif row + window <= min([T, *later]):
            outcome, seconds = "failed", None
            mask[row:stop, i] = True
        else:
            outcome, seconds = "censored", None
            mask[row:stop, i] = True
        events.append({"kind": kind, "agent": rec.agents[i], "time": round(float(rec.time[row]), 3),
                       "outcome": outcome, "seconds": None if seconds is None else round(seconds, 4)})
    return events, mask


def _recovery_stats(events: list[dict], kind: str, window: float) -> dict[str, Any]:
    mine = [e for e in events if e["kind"] == kind]
    done = [e for e in mine if e["outcome"] != "censored"]
    # Failures count as infinitely slow, so a p90 over a set with > 10 % failures shows as inf.
    times = [e["seconds"] if e["outcome"] == "recovered" else math.inf for e in done]
    med, p90 = quantiles(times, (0.5, 0.9))
    return {"events": len(mine), "recovered": sum(e["outcome"] == "recovered" for e in mine),
            "failed": sum(e["outcome"] == "failed" for e in mine),
            "censored": sum(e["outcome"] == "censored" for e in mine),
            "median_s": json_number(med), "p90_s": json_number(p90),
            "median_is_failure": med is not None and math.isinf(med),
            "p90_is_failure": p90 is not None and math.isinf(p90), "window_s": window}


def method_summary(records: list[GameRecord], cfg: LocalizationReportConfig) -> dict[str, Any]:
    """Statistics of one method over its games: normal-play errors and recovery times."""
    pos, head, all_events = [], [], []
    for rec in records:
        events, recovering = recoveries(rec, cfg)
        all_events.extend(events)
        normal = rec.playing[:, None] & ~rec.penalized & ~recovering
        pos.append(rec.pos_error[normal])
        head.append(rec.heading_error[normal])
    p, h = np.concatenate(pos), np.degrees(np.concatenate(head))
    pm, p95 = quantiles(p)
    hm, h95 = quantiles(h)
    return {
        "normal_play": {"frames": int(p.size), "pos_median_m": json_number(pm), "pos_p95_m": json_number(p95),
                        "heading_median_deg": json_number(hm), "heading_p95_deg": json_number(h95),
                        "share_over_tol": float(np.mean(p > cfg.recovery_tol)) if p.size else None},
        "removals": sum(kind == "penalty" for rec in records for kind, _, _ in rec.disturbances),
        "reentry": _recovery_stats(all_events, "reentry", cfg.recovery_window),
        "kidnap": _recovery_stats(all_events, "kidnap", cfg.recovery_window),
        "events": all_events,
    }


def run_localization_report(cfg: LocalizationReportConfig, out: str | Path | None = None) -> dict[str, Any]:
    """Play the games, compute the statistics and (if ``out`` is given) write the three files.

    Args:
        cfg: Report parameters.
        out: Output directory for ``localization.json``, ``.md`` and ``.png``; ``None`` writes nothing.

    Returns:
        The report as a JSON-friendly dict.
    """
    t0 = time.perf_counter()
    records: dict[str, list[GameRecord]] = {m: [] for m in cfg.methods}
    moves: dict[str, dict[str, dict[str, list[dict]]]] = {}
    for seed in range(cfg.seeds):
        for method in cfg.methods:
            rec, made = record_game(cfg, seed, method)
            records[method].append(rec)
            moves.setdefault(str(seed), {})[method] = made
    digests = {s: {m: records[m][s].truth_digest for m in cfg.methods} for s in range(cfg.seeds)}
    same = all(len(set(d.values())) == 1 for d in digests.values())
    report: dict[str, Any] = {
        "report": "localization",
        "config": {**asdict(cfg), "methods": list(cfg.methods),
                   "policy": cfg.policy or scripted_policy_name()},
        "identical_games_across_methods": same,
        "truth_digests": {str(s): d for s, d in digests.items()},
        # Per seed and method: with a policy that acts on its beliefs the games, and so who is on
        # the field when a kidnap or removal is due, differ between methods.
        "disturbances": moves,
        "methods": {m: method_summary(records[m], cfg) for m in cfg.methods},
        "frames_per_game": [len(r.time) for r in records[cfg.methods[0]]],
    }
    report["wall_time_s"] = round(time.perf_counter() - t0, 2)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "localization.json").write_text(json.dumps(report, indent=1))
        (out / "localization.md").write_text(markdown(report))
        plot_errors({m: records[m][0] for m in cfg.methods}, cfg, out / "localization.png")
        render_kidnap(cfg, out / "localization_particles.png")
    return report


def _recovery_cell(r: dict[str, Any]) -> str:
    med = f"> {r['window_s']:g}" if r["median_is_failure"] else fmt(r["median_s"], 2)
    p90 = f"> {r['window_s']:g}" if r["p90_is_failure"] else fmt(r["p90_s"], 2)
    return (f"{med} | {p90} | {r['failed']}/{r['events'] - r['censored']}"
            + (f" ({r['censored']} cens.)" if r["censored"] else ""))


def markdown(report: dict[str, Any]) -> str:
    """The report's table as Markdown."""
    c = report["config"]
    lines = [
        "### Localization report",
        "",
        (f"{c['seeds']} scripted games ({c['policy']} vs {c['policy']}, 8 robots in belief mode, "
        f"{c['halves']} x {c['half_duration']:g} s), the same seeds, policies and kidnap/removal schedule for "
        f"every method; "
        + ("the true trajectories are identical across methods. " if report["identical_games_across_methods"] else
           "the policy acts on its beliefs, so the games diverge once the estimates differ. ")
        + "Normal play excludes penalized robots and recovery periods. Recovery: seconds until the "
        + f"position error stays under {c['recovery_tol']} m for {c['hold_frames']} frames; failure = "
        f"not within {c['recovery_window']:g} s. Kidnaps: a field player moved {c['kidnap_distance']} m "
        f"by `env.unwrapped.place` every {c['kidnap_period']:g} s from t = {c['kidnap_first']:g} s. "
        + (f"Re-entries follow the game's own removals and forced ones: every {c['removal_period']:g} s from "
           f"t = {c['removal_first']:g} s a field player is placed in its own penalty area, and the referee "
           "removes it (illegal defender) for 30 s." if c["removal_period"] > 0 else "")),
        "",
        ("| method | pos median (m) | pos p95 (m) | heading median (deg) | heading p95 (deg) | "
         "re-entry median (s) | re-entry p90 (s) | re-entry failed | "
         "kidnap median (s) | kidnap p90 (s) | kidnap failed |"),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m, s in report["methods"].items():
        n = s["normal_play"]
        lines.append(
            f"| {m} | {fmt(n['pos_median_m'])} | {fmt(n['pos_p95_m'])} | {fmt(n['heading_median_deg'], 1)} | "
            f"{fmt(n['heading_p95_deg'], 1)} | {_recovery_cell(s['reentry'])} | {_recovery_cell(s['kidnap'])} |"
        )
    counts = "; ".join(f"{m}: {s['normal_play']['frames']} robot-frames of normal play, {s['removals']} removals, "
                       f"{s['reentry']['events']} re-entries, {s['kidnap']['events']} kidnaps"
                       for m, s in report["methods"].items())
    lines += ["", (f"{counts}. Failed = failures / events not censored (cut short by the game's end or another "
              f"removal). Wall time {report['wall_time_s']:.0f} s."), ""]
    return "\n".join(lines)


def plot_errors(records: dict[str, GameRecord], cfg: LocalizationReportConfig, path: str | Path) -> Path:
    """Position error over time of one robot of the first game, one panel per method.

    The robot is the one with the most re-entries and kidnaps (ties: the first); removals are
    shaded, kidnaps are red dashed lines, re-entries green dotted lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = next(iter(records.values()))
    counts = np.zeros(len(first.agents), dtype=int)
    for kind, i, _ in first.disturbances:
        if kind != "penalty":
            counts[i] += 1
    i = int(np.argmax(counts))
    fig, axes = plt.subplots(len(records), 1, figsize=(9, 1.9 * len(records) + 0.6), sharex=True, sharey=True)
    axes = np.atleast_1d(axes)
    for ax, (method, rec) in zip(axes, records.items(), strict=True):
        t = rec.time
        err = np.where(rec.penalized[:, i], np.nan, rec.pos_error[:, i])
        ax.plot(t, err, lw=0.8, color="tab:blue")
        ax.axhline(cfg.recovery_tol, color="grey", ls="--", lw=0.8)
        pen = rec.penalized[:, i].astype(int)
        starts = np.flatnonzero(np.diff(np.r_[0, pen]) == 1)
        ends = np.flatnonzero(np.diff(np.r_[pen, 0]) == -1)
        for s, e in zip(starts, ends, strict=True):
            ax.axvspan(t[s], t[e], color="0.85", lw=0)
        for kind, j, row in rec.disturbances:
            if j != i or row >= len(t):
                continue
            if kind == "kidnap":
                ax.axvline(t[row], color="tab:red", ls="--", lw=1.0)
            elif kind == "reentry":
                ax.axvline(t[row], color="tab:green", ls=":", lw=1.2)
        ax.set_ylabel("error (m)")
        ax.set_title(f"{method}", fontsize=9, loc="left")
        # Errors of a robot put back on the wrong side reach several metres; the clip keeps the
        # interesting range (around the 0.3 m tolerance) readable.
        ax.set_ylim(0, 2.0)
    axes[-1].set_xlabel("game time (s)")
    fig.suptitle(f"{first.agents[i]}, seed 0: position error (grey: removed; red dashed: kidnap 1.5 m; "
                 f"green dotted: re-entry)", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def render_kidnap(cfg: LocalizationReportConfig, path: str | Path, agent: str = "red_2", seed: int = 0,
                  after: float = 0.5, scale: float = 45.0) -> Path:
    """Draw ``agent``'s particles and estimate ``after`` seconds after a kidnap, one frame per method.

    Every robot stands still at its kick-off spot (head straight) while ``agent`` is moved by
    ``kidnap_distance`` towards the centre line; each frame is the renderer's top-down view with
    the belief overlay of ``agent`` (particles as dots, estimate as a ghost outline).
    """
    from envs import soccer_v0
    from envs.soccer.render import Renderer

    frames = []
    renderer = None
    try:
        for method in cfg.methods:
            env = soccer_v0.parallel_env(obs_mode="belief", half_duration_s=60.0, halves=1,
                                         localization=LocalizationConfig(method=method))
            u = env.unwrapped
            env.reset(seed=seed, options={"game_state": "playing"})
            zero = {a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in u.possible_agents}
            for _ in range(15):  # settle on the known start pose first
                env.step(zero)
            pose = u.truth().pose(agent)
            # Towards the centre line along x: open carpet, away from the penalty areas.
            step = -math.copysign(cfg.kidnap_distance, pose[0]) if abs(pose[0]) > 0.2 else cfg.kidnap_distance
            u.place(agent, (float(pose[0] + step), float(pose[1]), float(pose[2])))
            for _ in range(round(after * FPS)):
                env.step(zero)
            if renderer is None:
                renderer = Renderer(u.field, u.robot, "rgb_array", scale)
            st = u.stack(agent)
            frames.append(renderer.draw(u.truth(), None, camera_range=0.0,
                                        overlays={agent: {"particles": st.particles, "pose": st.pose_estimate}}))
    finally:
        if renderer is not None:
            renderer.close()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w, _ = frames[0].shape
    fig, axes = plt.subplots(1, len(frames), figsize=(len(frames) * w / 100, h / 100 + 0.35), dpi=100)
    for ax, method, frame in zip(np.atleast_1d(axes), cfg.methods, frames, strict=True):
        ax.imshow(frame)
        ax.set_title(f"{method}: {agent}, {after:g} s after kidnap", fontsize=8)
        ax.axis("off")
    fig.tight_layout(pad=0.3)
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
