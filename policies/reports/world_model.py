"""The world-model report (issue 5): robot models against ground truth, and the report's Figure 4.

**Scripted games.** For each seed one game of the scripted policy is played once with the
tracking world model (report section 4.1) and once with the simple alternative (every model in
view cleared and replaced by the frame's detections), on both teams. The ``chaser`` reads only
its camera, so both variants see the same game (the report checks the true trajectories). Every
frame of play, for every robot on the field (the observer) and its world model:

- **precision**: the share of its robot models within ``match_radius`` of a true robot (any
  robot on the field but itself); also for the models marked ``in_view`` only;
- **recall**: the share of true robots inside the observer's view wedge (from its *true* pose and
  head pan, with the wedge and ranges its tracker uses) that have a model within ``match_radius``.
  The wedge ignores occlusion, so a robot hidden behind another counts as missed;
- **duplicates**: for each true robot with at least one model within ``match_radius``, how many
  more models lie there;
- **position error**: distance of each matching model to its nearest true robot;
- **velocity error**: for matching models that report a velocity, the norm of the difference to
  the true velocity (m/s); for true robots moving faster than ``moving_speed``, also the angle
  between the estimated and true velocity.

**Figure 4.** A placed scene: a standing robot (``red_1``, head straight) watches an opponent
walk left to right across its view in a straight line at ``walker_speed`` about ``walker_ahead``
ahead. Plotted: the detections projected with the watcher's true pose, the model track and its
velocity vectors over time, and the estimated speed and direction against the truth. The velocity
error one second after the walker was first detected is reported for ``fig4_seeds`` seeds with
the env's default (calibrated) camera, and with the same camera at lower distance and bearing
noise, to show how much of the error is the camera's: the walker crosses the view, so bearing noise
moves its detections along its path (speed error) and distance noise across it (direction error).

Outputs: ``world_model.json``, ``world_model.md`` and ``world_model.png`` (Figure 4).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cmdash_team.robot import ERS7
from cmdash_team.stack import StackConfig, with_simple_world_model
from cmdash_team.world_model.view import ViewWedge
from envs import soccer_v0
from envs.soccer.config import GeometricCameraConfig
from policies.reports import GameFrame, fmt, json_number, play_scripted_game, quantiles, scripted_policy_name

VARIANTS = ("tracking", "simple")


@dataclass(frozen=True)
class WorldModelReportConfig:
    """Parameters of the world-model report.

    Attributes:
        seeds: Games per variant (seeds 0..seeds-1).
        half_duration: Seconds per half.
        halves: Halves per game.
        match_radius: A model within this distance of a true robot matches it (m).
        moving_speed: True robots faster than this count as moving for the angle error (m/s).
        fig4_seeds: Seeds of the Figure 4 scene (its distribution of velocity errors).
        walker_speed: Walking speed of the robot crossing the view in Figure 4 (m/s).
        walker_ahead: How far ahead of the watcher's body centre it walks (m).
        walker_start: How far to the watcher's left it starts (m).
        fig4_duration: Length of the Figure 4 scene (s).
        low_noise_distance: Relative distance noise of the low-noise camera variant of Figure 4 (unitless).
        low_noise_bearing: Bearing noise of the low-noise camera variant of Figure 4 (rad).
        policy: Scripted policy of both teams; ``None`` picks ``cmdash`` if registered, else ``chaser``.
    """

    seeds: int = 4
    half_duration: float = 90.0
    halves: int = 2
    match_radius: float = 0.3
    moving_speed: float = 0.1
    fig4_seeds: int = 20
    walker_speed: float = 0.2
    walker_ahead: float = 0.8
    walker_start: float = 0.7
    fig4_duration: float = 6.5
    low_noise_distance: float = 0.02
    low_noise_bearing: float = math.radians(1.0)
    policy: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.seeds, int) or self.seeds < 0:
            raise ValueError(f"seeds must be an integer >= 0, got {self.seeds!r}")
        if not isinstance(self.fig4_seeds, int) or self.fig4_seeds < 1:
            raise ValueError(f"fig4_seeds must be an integer >= 1, got {self.fig4_seeds!r}")
        for name in ("half_duration", "match_radius", "walker_speed", "walker_ahead", "fig4_duration"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ValueError(f"{name} must be positive, got {v!r}")
        if self.walker_speed > ERS7.max_forward:
            raise ValueError(f"walker_speed must not exceed the fast walk ({ERS7.max_forward} m/s)")


def _angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Unsigned angle between two 2-D vectors (rad)."""
    return abs(math.remainder(math.atan2(a[1], a[0]) - math.atan2(b[1], b[0]), 2 * math.pi))


class _TrackingTally:
    """Accumulates the per-frame comparison of every observer's robot models with the truth."""

    def __init__(self, radius: float, moving_speed: float) -> None:
        self.r = radius
        self.moving = moving_speed
        self.models = self.models_tp = 0
        self.in_view_models = self.in_view_tp = 0
        self.in_wedge = self.recalled = 0
        self.dup_counts: list[int] = []
        self.pos_err: list[float] = []
        self.vel_err: list[float] = []
        self.vel_angle: list[float] = []
        self.team_known = self.team_right = 0
        self.digest = hashlib.sha256()
        self._wedge: ViewWedge | None = None

    def frame(self, gf: GameFrame) -> None:
        env = gf.env
        truth = env.truth()
        self.digest.update(np.ascontiguousarray(truth.poses).tobytes())
        if truth.game_state != "playing":
            return
        agents = truth.agents
        active = np.array([a not in truth.penalized for a in agents])
        team = np.array([0 if a.startswith("red") else 1 for a in agents])
        for i, agent in enumerate(agents):
            if not active[i]:
                continue
            wm = env.stack(agent).world_model
            cfg = wm.config
            if self._wedge is None:
                self._wedge = ViewWedge(cfg.fov_horizontal / 2 - cfg.fov_margin)
            others = np.flatnonzero(active & (np.arange(len(agents)) != i))
            tp = truth.poses[others, :2]
            models = wm.robots
            mpos = np.array([m.position for m in models]).reshape(-1, 2)
            d = np.hypot(mpos[:, None, 0] - tp[None, :, 0], mpos[:, None, 1] - tp[None, :, 1])
            d = d.reshape(len(models), len(others))
            self.models += len(models)
            if len(others):
                nearest = np.argmin(d, axis=1) if len(models) else np.zeros(0, dtype=int)
                dmin = d[np.arange(len(models)), nearest] if len(models) else np.zeros(0)
            else:
                nearest, dmin = np.zeros(len(models), dtype=int), np.full(len(models), np.inf)
            hit = dmin < self.r
            self.models_tp += int(hit.sum())
            for k, m in enumerate(models):
                if m.in_view:
                    self.in_view_models += 1
                    self.in_view_tp += int(hit[k])
                if not hit[k]:
                    continue
                j = others[nearest[k]]
                self.pos_err.append(float(dmin[k]))
                if m.team in (0, 1):
                    self.team_known += 1
                    self.team_right += int(m.team == team[j])
                v = m.velocity
                if v is not None:
                    vt = truth.velocities[j, :2]
                    self.vel_err.append(float(np.hypot(*(v - vt))))
                    if np.hypot(*vt) > self.moving:
                        self.vel_angle.append(math.degrees(_angle_between(v, vt)))
            # Recall over the region the camera really sees: the wedge from the true pose.
            pose = truth.poses[i]
            f = cfg.view_apex_forward
            self._wedge.set(pose[0] + f * math.cos(pose[2]), pose[1] + f * math.sin(pose[2]),
                            pose[2] + truth.head_pans[i])
            close = d < self.r
            for c, j in enumerate(others):
                n_here = int(close[:, c].sum()) if len(models) else 0
                if n_here:
                    self.dup_counts.append(n_here - 1)
                if self._wedge.contains(truth.poses[j, 0], truth.poses[j, 1], cfg.view_range_min, cfg.view_range):
                    self.in_wedge += 1
                    self.recalled += int(n_here > 0)

    def summary(self) -> dict[str, Any]:
        dup = np.asarray(self.dup_counts, dtype=np.float64)
        pm, p95 = quantiles(self.pos_err)
        vm, v95 = quantiles(self.vel_err)
        am, a90 = quantiles(self.vel_angle, (0.5, 0.9))
        return {
            "precision": self.models_tp / self.models if self.models else None,
            "precision_in_view": self.in_view_tp / self.in_view_models if self.in_view_models else None,
            "recall": self.recalled / self.in_wedge if self.in_wedge else None,
            "models": self.models, "true_robots_in_view": self.in_wedge,
            "duplicates_per_tracked_robot": float(dup.mean()) if dup.size else None,
            "share_tracked_robots_with_duplicates": float(np.mean(dup > 0)) if dup.size else None,
            "pos_error_median_m": json_number(pm), "pos_error_p95_m": json_number(p95),
            "velocity_samples": len(self.vel_err),
            "velocity_error_median_mps": json_number(vm), "velocity_error_p95_mps": json_number(v95),
            "velocity_angle_median_deg": json_number(am), "velocity_angle_p90_deg": json_number(a90),
            "team_correct": self.team_right / self.team_known if self.team_known else None,
        }


def _stack_for(variant: str) -> dict[str, StackConfig]:
    base = StackConfig()
    cfg = with_simple_world_model(base) if variant == "simple" else base
    return {"red": cfg, "blue": cfg}


def game_tracking(cfg: WorldModelReportConfig, seed: int, variant: str) -> tuple[_TrackingTally, str]:
    """Tracking tallies of one scripted game with ``variant``, and a digest of the true game."""
    tally = _TrackingTally(cfg.match_radius, cfg.moving_speed)
    play_scripted_game(seed, policy=cfg.policy, half_duration=cfg.half_duration, halves=cfg.halves,
                       on_frame=tally.frame, stack=_stack_for(variant))
    return tally, tally.digest.hexdigest()[:16]


def _merge(tallies: list[_TrackingTally], cfg: WorldModelReportConfig) -> dict[str, Any]:
    total = _TrackingTally(cfg.match_radius, cfg.moving_speed)
    for t in tallies:
        for name in ("models", "models_tp", "in_view_models", "in_view_tp", "in_wedge", "recalled",
                     "team_known", "team_right"):
            setattr(total, name, getattr(total, name) + getattr(t, name))
        for name in ("dup_counts", "pos_err", "vel_err", "vel_angle"):
            getattr(total, name).extend(getattr(t, name))
    return total.summary()


# -- Figure 4 --------------------------------------------------------------------------------------

WATCHER, WALKER = "red_1", "blue_1"


@dataclass
class Figure4Run:
    """One run of the Figure 4 scene.

    Attributes:
        seed: Env seed.
        time: ``(T,)`` game time (s).
        walker: ``(T, 2)`` true walker position (m).
        walker_velocity: ``(T, 2)`` true walker velocity (m/s).
        detections: ``(K, 3)`` rows ``time, x, y`` of the watcher's robot detections, projected
            with its true pose (m).
        track: ``(T, 2)`` position of the model nearest the walker (NaN when there is none within
            the match radius).
        track_velocity: ``(T, 2)`` its velocity (NaN when it reports none).
        first_seen: Time of the first detection of the walker (s), or ``None``.
        speed_error_pct: Relative speed error one second after ``first_seen`` (percent, signed).
        angle_error_deg: Direction error one second after ``first_seen`` (deg).
        models_at_1s: Robot models in the watcher's world model at that time.
    """

    seed: int
    time: np.ndarray
    walker: np.ndarray
    walker_velocity: np.ndarray
    detections: np.ndarray
    track: np.ndarray
    track_velocity: np.ndarray
    first_seen: float | None
    speed_error_pct: float | None
    angle_error_deg: float | None
    models_at_1s: int | None


def default_camera() -> GeometricCameraConfig:
    """The camera the env uses when none is given (its calibrated default)."""
    return soccer_v0.parallel_env(obs_mode="state").unwrapped.camera_config


def figure4_scene(cfg: WorldModelReportConfig, seed: int, camera: GeometricCameraConfig | None = None) -> Figure4Run:
    """Play the Figure 4 scene once: ``red_1`` stands, ``blue_1`` walks left to right in front of it.

    The watcher stands at (-0.5, 0) facing +x, head straight; the walker starts ``walker_start``
    to its left, ``walker_ahead`` ahead, facing -y, and walks forward at ``walker_speed``. The
    other robots stand outside the watcher's view, the ball far away.
    """
    wx = -0.5
    positions = {
        "red_0": (-2.4, 0.0, 0.0), WATCHER: (wx, 0.0, 0.0), "red_2": (-1.5, -1.4, 0.0), "red_3": (-1.5, 1.4, 0.0),
        "blue_0": (1.5, 1.7, math.pi), WALKER: (wx + cfg.walker_ahead, cfg.walker_start, -math.pi / 2),
        "blue_2": (1.5, -1.7, math.pi), "blue_3": (2.2, 1.7, math.pi),
    }
    kw: dict[str, Any] = {"camera": camera} if camera is not None else {}
    env = soccer_v0.parallel_env(obs_mode="belief", half_duration_s=60.0, halves=1, **kw)
    u = env.unwrapped
    env.reset(seed=seed, options={"positions": positions, "ball": (2.0, -1.0), "game_state": "playing"})
    forward = cfg.walker_speed / ERS7.max_forward
    r2 = cfg.match_radius ** 2
    frames = round(cfg.fig4_duration * ERS7.frame_rate)
    times, walker, wvel, track, tvel, dets = [], [], [], [], [], []
    first_seen = speed_err = angle_err = models_at = None
    zero = {a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in u.possible_agents}
    for _ in range(frames):
        actions = {a: zero[a].copy() for a in env.agents}
        actions[WALKER][0] = forward
        env.step(actions)
        truth = u.truth()
        wi, oi = truth.agents.index(WALKER), truth.agents.index(WATCHER)
        wp, wv = truth.poses[wi, :2].copy(), truth.velocities[wi, :2].copy()
        pose = truth.poses[oi]
        pc = u.percepts(WATCHER)
        for dist, bearing, _ in np.asarray(pc.robots).reshape(-1, 3):
            a = pose[2] + bearing
            x, y = pose[0] + dist * math.cos(a), pose[1] + dist * math.sin(a)
            dets.append((truth.time, x, y))
            if first_seen is None and (x - wp[0]) ** 2 + (y - wp[1]) ** 2 < r2:
                first_seen = truth.time
        models = u.stack(WATCHER).world_model.robots
        best = min(models, key=lambda m: float(np.sum((m.position - wp) ** 2)), default=None)
        if best is not None and float(np.sum((best.position - wp) ** 2)) < r2:
            track.append(best.position)
            v = best.velocity
            tvel.append(v if v is not None else (math.nan, math.nan))
        else:
            track.append((math.nan, math.nan))
            tvel.append((math.nan, math.nan))
        times.append(truth.time)
        walker.append(wp)
        wvel.append(wv)
        # "After 1 s": the first frame at least one second after the walker was first detected.
        if first_seen is not None and speed_err is None and truth.time >= first_seen + 1.0 - 1e-9:
            models_at = len(models)
            v = np.asarray(tvel[-1])
            if np.all(np.isfinite(v)):
                speed_err = (float(np.hypot(*v)) - float(np.hypot(*wv))) / float(np.hypot(*wv)) * 100.0
                angle_err = math.degrees(_angle_between(v, wv))
            else:
                speed_err, angle_err = math.inf, math.inf
    return Figure4Run(seed, np.array(times), np.array(walker), np.array(wvel), np.array(dets).reshape(-1, 3),
                      np.array(track, dtype=np.float64), np.array(tvel, dtype=np.float64), first_seen,
                      speed_err, angle_err, models_at)


def _fig4_stats(runs: list[Figure4Run]) -> dict[str, Any]:
    sp = np.array([abs(r.speed_error_pct) if r.speed_error_pct is not None else math.inf for r in runs])
    an = np.array([r.angle_error_deg if r.angle_error_deg is not None else math.inf for r in runs])
    sm, s90 = quantiles(sp, (0.5, 0.9))
    am, a90 = quantiles(an, (0.5, 0.9))
    return {
        "runs": len(runs),
        "abs_speed_error_median_pct": json_number(sm), "abs_speed_error_p90_pct": json_number(s90),
        "angle_error_median_deg": json_number(am), "angle_error_p90_deg": json_number(a90),
        "share_within_20pct_and_15deg": float(np.mean((sp <= 20.0) & (an <= 15.0))),
        "per_seed": [{"seed": r.seed, "speed_error_pct": json_number(r.speed_error_pct),
                      "angle_error_deg": json_number(r.angle_error_deg), "first_seen_s": r.first_seen,
                      "models_at_1s": r.models_at_1s} for r in runs],
    }


def run_world_model_report(cfg: WorldModelReportConfig, out: str | Path | None = None) -> dict[str, Any]:
    """Play the games and the Figure 4 scenes; (if ``out`` is given) write the three files.

    Returns:
        The report as a JSON-friendly dict.
    """
    t0 = time.perf_counter()
    tallies: dict[str, list[_TrackingTally]] = {v: [] for v in VARIANTS}
    digests: dict[int, dict[str, str]] = {}
    for seed in range(cfg.seeds):
        for variant in VARIANTS:
            tally, digest = game_tracking(cfg, seed, variant)
            tallies[variant].append(tally)
            digests.setdefault(seed, {})[variant] = digest
    default_runs = [figure4_scene(cfg, s) for s in range(cfg.fig4_seeds)]
    camera = default_camera()
    low = dataclasses.replace(camera, distance_noise=cfg.low_noise_distance, bearing_noise=cfg.low_noise_bearing)
    low_runs = [figure4_scene(cfg, s, low) for s in range(cfg.fig4_seeds)]
    report: dict[str, Any] = {
        "report": "world_model",
        "config": {**asdict(cfg), "policy": cfg.policy or scripted_policy_name()},
        "identical_games_across_variants": all(len(set(d.values())) == 1 for d in digests.values()),
        "variants": {v: _merge(tallies[v], cfg) for v in VARIANTS} if cfg.seeds else {},
        "figure4": {
            "seed0": {"speed_error_pct": json_number(default_runs[0].speed_error_pct),
                      "angle_error_deg": json_number(default_runs[0].angle_error_deg),
                      "true_speed_mps": float(np.median(np.hypot(*default_runs[0].walker_velocity.T)))},
            "default_camera": {"distance_noise": camera.distance_noise,
                               "bearing_noise_deg": math.degrees(camera.bearing_noise), **_fig4_stats(default_runs)},
            "low_noise_camera": {"distance_noise": cfg.low_noise_distance,
                                 "bearing_noise_deg": math.degrees(low.bearing_noise), **_fig4_stats(low_runs)},
        },
    }
    report["wall_time_s"] = round(time.perf_counter() - t0, 2)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "world_model.json").write_text(json.dumps(report, indent=1))
        (out / "world_model.md").write_text(markdown(report))
        plot_figure4(default_runs[0], cfg, out / "world_model.png")
    return report


def markdown(report: dict[str, Any]) -> str:
    """The report's tables as Markdown."""
    c = report["config"]
    lines = ["### World-model report", ""]
    if report["variants"]:
        lines += [
            (f"{c['seeds']} scripted games ({c['policy']} vs {c['policy']}, 8 robots in belief mode, "
            f"{c['halves']} x {c['half_duration']:g} s), every frame of play, every robot on the field as observer; "
            "the same seeds and policies for both variants; "
            + ("the true trajectories are identical. " if report["identical_games_across_variants"] else
               "the policy acts on its beliefs, so the games diverge. ")
            + f"A model matches a true robot "
            f"within {c['match_radius']} m; recall counts true robots inside the observer's view wedge "
            f"(true pose, no occlusion); velocity angle only for robots faster than {c['moving_speed']} m/s."),
            "",
            ("| world model | precision | precision (in view) | recall | duplicates / tracked robot | "
            "share with duplicates | pos error median (m) | pos error p95 (m) | vel error median (m/s) | "
            "vel error p95 (m/s) | vel angle median (deg) | team correct |"),
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for v, s in report["variants"].items():
            lines.append(
                f"| {v} | {fmt(s['precision'])} | {fmt(s['precision_in_view'])} | {fmt(s['recall'])} | "
                f"{fmt(s['duplicates_per_tracked_robot'])} | {fmt(s['share_tracked_robots_with_duplicates'])} | "
                f"{fmt(s['pos_error_median_m'])} | {fmt(s['pos_error_p95_m'])} | "
                f"{fmt(s['velocity_error_median_mps'])} | {fmt(s['velocity_error_p95_mps'])} | "
                f"{fmt(s['velocity_angle_median_deg'], 1)} | {fmt(s['team_correct'])} |"
            )
        lines.append("")
    f4 = report["figure4"]
    lines += [
        (f"Figure 4 scene: a standing robot watches another walk left to right at {c['walker_speed']} m/s, "
        f"{c['walker_ahead']} m ahead; velocity error one second after the walker is first detected "
        f"(seed 0: speed {fmt(f4['seed0']['speed_error_pct'], 1)} %, direction "
        f"{fmt(f4['seed0']['angle_error_deg'], 1)} deg)."),
        "",
        ("| camera | runs | abs speed error median (%) | p90 (%) | direction error median (deg) | p90 (deg) | "
        "within 20 % and 15 deg |"),
        "|---|---|---|---|---|---|---|",
    ]
    for name, key in (("env default (distance noise {:.1%}, bearing {:.1f} deg)", "default_camera"),
                      ("low noise (distance {:.1%}, bearing {:.1f} deg)", "low_noise_camera")):
        s = f4[key]
        lines.append(
            f"| {name.format(s['distance_noise'], s['bearing_noise_deg'])} | {s['runs']} | "
            f"{fmt(s['abs_speed_error_median_pct'], 1)} | "
            f"{fmt(s['abs_speed_error_p90_pct'], 1)} | {fmt(s['angle_error_median_deg'], 1)} | "
            f"{fmt(s['angle_error_p90_deg'], 1)} | {s['share_within_20pct_and_15deg']:.0%} |"
        )
    lines += ["", f"Wall time {report['wall_time_s']:.0f} s.", ""]
    return "\n".join(lines)


def plot_figure4(run: Figure4Run, cfg: WorldModelReportConfig, path: str | Path) -> Path:
    """The Figure 4 plot: the scene seen from above the watcher, and the velocity estimate over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 4.6))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.25, 1])
    ax = fig.add_subplot(grid[:, 0])
    ax2 = fig.add_subplot(grid[0, 1])
    ax3 = fig.add_subplot(grid[1, 1], sharex=ax2)
    # The watcher's view from behind it: its left (+y) to the left of the picture, ahead (+x) up.
    # The watcher stands at (-0.5, 0) facing +x, so the picture's axes are (-y, x).
    wx = -0.5
    ax.plot(-run.walker[:, 1], run.walker[:, 0] - wx, color="0.4", lw=2, label="true walker path")
    if len(run.detections):
        sc = ax.scatter(-run.detections[:, 2], run.detections[:, 1] - wx, c=run.detections[:, 0], s=9,
                        cmap="viridis", label="detections (true pose)")
        fig.colorbar(sc, ax=ax, label="time (s)", fraction=0.04)
    ok = np.all(np.isfinite(run.track), axis=1)
    ax.plot(-run.track[ok, 1], run.track[ok, 0] - wx, color="tab:red", lw=0.8, alpha=0.7, label="model track")
    step = 15
    has_v = np.flatnonzero(np.all(np.isfinite(run.track_velocity), axis=1) & ok)[::step]
    if len(has_v):
        ax.quiver(-run.track[has_v, 1], run.track[has_v, 0] - wx, -run.track_velocity[has_v, 1],
                  run.track_velocity[has_v, 0], color="tab:red", angles="xy", scale_units="xy", scale=1.0,
                  width=0.004, label="model velocity (1 s of motion)")
    half = ERS7.fov_horizontal / 2
    apex = ERS7.camera_forward
    for s in (-1, 1):
        ax.plot([0, s * 1.2 * math.tan(half)], [apex, apex + 1.2], color="tab:blue", lw=0.8, ls="--")
    ax.plot([0], [0], marker="^", color="tab:red", ms=12, label="watcher")
    ax.set_xlabel("to the watcher's right (m)")
    ax.set_ylabel("ahead of the watcher (m)")
    ax.set_aspect("equal")
    ax.set_xlim(-0.9, 0.9)
    ax.set_ylim(-0.1, 1.35)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Figure 4 scene, seed {run.seed}", fontsize=9)

    t = run.time
    v = run.track_velocity
    true_speed = np.hypot(run.walker_velocity[:, 0], run.walker_velocity[:, 1])
    ax2.plot(t, true_speed, color="0.4", lw=2, label="true speed")
    ax2.plot(t, np.hypot(v[:, 0], v[:, 1]), color="tab:red", label="estimated speed")
    ax2.fill_between(t, 0.8 * true_speed, 1.2 * true_speed, color="0.9", label="+-20 %")
    ax2.set_ylabel("speed (m/s)")
    ax2.set_ylim(0, 0.4)
    ang = np.degrees(np.arctan2(v[:, 1], v[:, 0]) - np.arctan2(run.walker_velocity[:, 1], run.walker_velocity[:, 0]))
    ang = (ang + 180.0) % 360.0 - 180.0
    ax3.plot(t, ang, color="tab:purple", lw=0.9, label="direction error")
    ax3.axhspan(-15, 15, color="0.9", label="+-15 deg")
    ax3.set_ylim(-60, 60)
    ax3.set_ylabel("direction error (deg)")
    ax3.set_xlabel("time (s)")
    for a in (ax2, ax3):
        if run.first_seen is not None:
            a.axvline(run.first_seen, color="k", ls=":", lw=0.8)
            a.axvline(run.first_seen + 1.0, color="k", ls="--", lw=0.8)
        a.legend(fontsize=7, loc="upper right")
    se, ae = run.speed_error_pct, run.angle_error_deg
    ax2.set_title(f"1 s after first detection (dashed): speed {fmt(se, 1)} %, direction {fmt(ae, 1)} deg",
                  fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
