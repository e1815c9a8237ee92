"""Compare training configurations fairly (``cmdash-team compare CONFIG.toml``).

A comparison is a grid of training configurations (observation mode, ``comm_dim``, action
mode), each trained with several seeds, then:

* learning curves with 95 % confidence bands across seeds (``curves.png``): the periodic
  evaluation's goal difference against the training opponent, and the training episodes' return;
* every final model evaluated against the same fixed opponents on the same seeded matches
  (``cmdash``, ``chaser``, ``random``: those registered), colours alternating;
* a table per configuration (``results.md``, ``results.csv``): mean over seeds and 95 %
  t-interval of win rate and goal difference against each opponent, and training speed;
  ``runs.csv`` has one row per (configuration, seed).

The TOML file (see ``examples/configs/compare_default.toml``) has:

``out``, ``seeds`` (list), ``parallel`` (training runs at once), ``design``
(``"one_at_a_time"``: the baseline plus each grid value changed on its own; ``"factorial"``:
every combination), ``[baseline]`` and ``[grid]`` (``obs_mode``, ``comm_dim``, ``action_mode``),
``[train]`` (any :class:`~policies.training.train.TrainConfig` field, with ``[train.algo_kwargs]``),
``[rewards]`` (:class:`~envs.soccer.config.RewardConfig` weights), and ``[final_eval]``
(``opponents``, ``matches``, ``half_duration_s``, ``seed``).

A configuration whose action mode the env does not offer yet (``skills`` before the behaviours
work lands) is listed in the table as unavailable rather than silently dropped. Finished runs
are reused when the comparison is run again with the same ``out`` (delete it to retrain).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import resource
import time
import tomllib
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from policies.training.evaluate import mean_ci
from policies.training.train import TrainConfig, parse_rewards, train

AXES = ("obs_mode", "comm_dim", "action_mode")
DEFAULT_OPPONENTS = ("cmdash", "chaser", "random")


@dataclass(frozen=True)
class Variant:
    """One point of the grid."""

    obs_mode: str
    comm_dim: int
    action_mode: str

    @property
    def label(self) -> str:
        return f"{self.obs_mode}-comm{self.comm_dim}-{self.action_mode}"


@dataclass
class CompareConfig:
    """A parsed comparison file (see the module docstring for the TOML keys).

    Attributes:
        out: Output directory.
        seeds: Training seeds of every variant.
        parallel: Training runs at once (each in its own process, one torch thread).
        design: ``"one_at_a_time"`` or ``"factorial"``.
        baseline: The variant the one-at-a-time design changes one axis of.
        grid: Values of each axis.
        train: TrainConfig fields shared by every run.
        opponents: Opponents of the final evaluation (unregistered ones are left out).
        matches: Final-evaluation matches per model and opponent.
        eval_half_duration_s: Half length of the final-evaluation matches (s).
        eval_seed: First match seed of the final evaluation.
    """

    out: str = "runs/compare"
    seeds: tuple[int, ...] = (0, 1, 2)
    parallel: int = 1
    design: str = "one_at_a_time"
    baseline: Variant = Variant("belief", 0, "motion")
    grid: dict[str, list[Any]] = field(default_factory=lambda: {"obs_mode": ["belief", "detections", "state"],
                                                                 "comm_dim": [0, 8],
                                                                 "action_mode": ["motion", "skills"]})
    train: dict[str, Any] = field(default_factory=dict)
    opponents: tuple[str, ...] = DEFAULT_OPPONENTS
    matches: int = 6
    eval_half_duration_s: float = 60.0
    eval_seed: int = 5000

    def variants(self) -> list[Variant]:
        """The grid's variants in table order (baseline first for the one-at-a-time design)."""
        if self.design == "factorial":
            return [Variant(*v) for v in itertools.product(*(self.grid[a] for a in AXES))]
        out = [self.baseline]
        for axis in AXES:
            for value in self.grid.get(axis, []):
                v = Variant(**{**self.baseline.__dict__, axis: value})
                if v not in out:
                    out.append(v)
        return out

    def train_config(self, v: Variant, seed: int) -> TrainConfig:
        """The TrainConfig of one run."""
        return TrainConfig(**{**self.train, "obs_mode": v.obs_mode, "comm_dim": v.comm_dim,
                              "action_mode": v.action_mode, "seed": seed,
                              "out": str(Path(self.out) / "runs" / v.label / f"seed_{seed}")})


def load_config(path: str | Path, **overrides: Any) -> CompareConfig:
    """Read a comparison TOML file; ``overrides`` replace top-level keys (e.g. ``out``).

    Raises:
        ValueError: For an unknown key, a bad design, or a bad train/reward field, before any run.
    """
    raw = tomllib.loads(Path(path).read_text())
    raw.update({k: v for k, v in overrides.items() if v is not None})
    known = {"out", "seeds", "parallel", "design", "baseline", "grid", "train", "rewards", "final_eval"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in {path}; known: {sorted(known)}")
    train_fields = {f.name for f in fields(TrainConfig)} - {"obs_mode", "comm_dim", "action_mode", "seed", "out"}
    tr = dict(raw.get("train", {}))
    bad = sorted(set(tr) - train_fields)
    if bad:
        raise ValueError(f"unknown [train] key(s) {bad}; known: {sorted(train_fields)}")
    for key in ("eval_opponents", "eval_seeds", "net_arch"):
        if key in tr:
            tr[key] = tuple(tr[key])
    tr["rewards"] = parse_rewards(raw.get("rewards"))
    base = {"obs_mode": "belief", "comm_dim": 0, "action_mode": "motion", **raw.get("baseline", {})}
    grid = dict(raw.get("grid", {}))
    if set(grid) - set(AXES) or set(base) - set(AXES):
        raise ValueError(f"[grid] and [baseline] take only {AXES}")
    design = raw.get("design", "one_at_a_time")
    if design not in ("one_at_a_time", "factorial"):
        raise ValueError(f"design must be 'one_at_a_time' or 'factorial', got {design!r}")
    if design == "factorial":
        for a in AXES:
            grid.setdefault(a, [base[a]])
    fe = dict(raw.get("final_eval", {}))
    bad = sorted(set(fe) - {"opponents", "matches", "half_duration_s", "seed"})
    if bad:
        raise ValueError(f"unknown [final_eval] key(s) {bad}")
    seeds = tuple(int(s) for s in raw.get("seeds", (0, 1, 2)))
    if not seeds:
        raise ValueError("seeds must list at least one seed")
    cfg = CompareConfig(out=str(raw.get("out", "runs/compare")), seeds=seeds, parallel=int(raw.get("parallel", 1)),
                        design=design, baseline=Variant(**base), grid=grid, train=tr,
                        opponents=tuple(fe.get("opponents", DEFAULT_OPPONENTS)), matches=int(fe.get("matches", 6)),
                        eval_half_duration_s=float(fe.get("half_duration_s", 60.0)),
                        eval_seed=int(fe.get("seed", 5000)))
    # Build every run's TrainConfig now so a bad field fails before hours of training.
    for v in cfg.variants():
        cfg.train_config(v, seeds[0])
    return cfg


def available_action_modes() -> tuple[str, ...]:
    """Action modes the env offers now."""
    from envs.soccer import env as soccer_env

    return tuple(soccer_env.ACTION_MODES)


def final_opponents(requested: Sequence[str]) -> list[str]:
    """The requested final-evaluation opponents that are registered."""
    from policies.registry import names

    known = set(names())
    return [o for o in requested if o in known]


def _train_one(cfg: TrainConfig) -> dict[str, Any]:
    """Train one run (a process-pool task: everything is picklable); reuses a finished run."""
    os.environ["OMP_NUM_THREADS"] = "1"
    out = Path(cfg.out)
    done = out / "summary.json"
    if done.exists() and (out / "model.zip").exists():
        return json.loads(done.read_text())["result"]
    from dataclasses import asdict

    return asdict(train(cfg))


def final_matches(models: dict[Any, str], opponents: Sequence[str], seeds: Sequence[int],
                  env_kwargs: dict[Any, dict[str, Any]], workers: int = 1,
                  cache: Path | None = None) -> list[dict[str, Any]]:
    """Play every final model against every opponent on every seed from both sides.

    Uses the tournament's match runners (:mod:`policies.arena.runners`): each match is a
    ``MatchTask`` (model and opponent, seed, side 0 = model red with the kick-off, side 1 =
    colours and kick-off swapped), run in this process or in ``workers`` spawned processes. Only
    model-against-opponent pairs are scheduled: the opponents' games among themselves say
    nothing about the models and would double the cost.

    Args:
        models: Run key -> ``sb3:PATH`` name.
        opponents: Opponent policy names.
        seeds: Match seeds.
        env_kwargs: Run key -> env arguments of its matches (``comm_dim`` etc. differ per variant).
        workers: Matches at once.
        cache: A JSON-lines file of finished matches: matches found there with the same key and
            env arguments are not played again, and newly played ones are appended.

    Returns:
        One record per match (key, red, blue, seed, side, score, goals_a, goals_b, winner,
        wall_time, env_kwargs), with ``run`` (the run key) and ``opponent`` added.

    Raises:
        RuntimeError: If any match failed (its error is in the message).
    """
    from policies.arena.runners import MatchTask, make_runner
    from policies.learned import PREFIX, read_metadata
    from policies.registry import make
    from policies.training.evaluate import action_mode_kwargs

    opp_modes = {o: make(o).action_mode for o in opponents}
    tasks, owner = [], {}
    for key, name in models.items():
        mode = read_metadata(name[len(PREFIX):])["action_mode"] if name.startswith(PREFIX) else make(name).action_mode
        for o in opponents:
            for s in seeds:
                for side in (0, 1):
                    kw = tuple(sorted({**env_kwargs[key], **action_mode_kwargs(mode, opp_modes[o], side == 0)}.items()))
                    t = MatchTask(name, o, int(s), side, kw)
                    tasks.append(t)
                    # Model names (their paths) differ between runs, so a match key names its run.
                    owner[t.key] = (key, o)
    if len(owner) != len(tasks):
        raise ValueError("two runs share a model path; every run needs its own output directory")
    done: dict[str, dict[str, Any]] = {}
    if cache is not None and cache.exists():
        for line in cache.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:  # a line cut short by a kill
                continue
            done[r["key"]] = r
    fields_kept = ("key", "red", "blue", "seed", "side", "score", "goals_a", "goals_b", "winner", "wall_time")
    records, todo = [], []
    for t in tasks:
        r = done.get(t.key)
        if r is not None and r.get("env_kwargs") == dict(t.env_kwargs):
            records.append(r)
        else:
            todo.append(t)
    if todo:
        runner = make_runner("process", max(1, workers))
        log = open(cache, "a") if cache is not None else None
        try:
            for r in runner.run(todo):
                if r.get("error"):
                    raise RuntimeError(f"final-evaluation match {r['key']} failed: {r['error']}\n"
                                       f"{r.get('traceback', '')}")
                # The env arguments the task asked for (the match's own config adds obs_mode).
                kw = {k: v for k, v in r["result"]["config"].items() if k != "obs_mode"}
                kept = {k: r[k] for k in fields_kept} | {"env_kwargs": kw}
                records.append(kept)
                if log is not None:
                    log.write(json.dumps(kept) + "\n")
                    log.flush()
        finally:
            runner.close()
            if log is not None:
                log.close()
    wanted = {t.key for t in tasks}
    return [{**r, "run": owner[r["key"]][0], "opponent": owner[r["key"]][1]} for r in records if r["key"] in wanted]


def summarize_matches(records: Sequence[dict[str, Any]], opponent: str) -> dict[str, float]:
    """Win rate and mean goal difference of the model (side ``a``) against ``opponent``."""
    rs = [r for r in records if r["opponent"] == opponent]
    if not rs:
        return {"matches": 0, "win_rate": float("nan"), "goal_diff": float("nan")}
    diffs = [r["goals_a"] - r["goals_b"] for r in rs]
    return {"matches": len(rs), "win_rate": sum(d > 0 for d in diffs) / len(rs),
            "draw_rate": sum(d == 0 for d in diffs) / len(rs), "goal_diff": sum(diffs) / len(rs)}


def _binned_curve(paths: Sequence[Path], x: str, y: str, bins: np.ndarray,
                  where: tuple[str, str] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Mean and 95 % half-width across runs of ``y`` averaged within ``x`` bins (nan where empty)."""
    per_run = []
    for p in paths:
        if not p.exists():
            continue
        with open(p) as f:
            rows = [r for r in csv.DictReader(f) if where is None or r[where[0]] == where[1]]
        xs = np.array([float(r[x]) for r in rows])
        ys = np.array([float(r[y]) for r in rows])
        idx = np.digitize(xs, bins[1:-1]) if len(xs) else np.array([], dtype=int)
        per_run.append([ys[idx == b].mean() if np.any(idx == b) else np.nan for b in range(len(bins) - 1)])
    if not per_run:
        nan = np.full(len(bins) - 1, np.nan)
        return nan, nan
    arr = np.array(per_run)
    mean, half = [], []
    for col in arr.T:
        vals = [float(v) for v in col if not math.isnan(v)]
        m, h = mean_ci(vals) if vals else (float("nan"), float("nan"))
        mean.append(m)
        half.append(0.0 if math.isnan(h) and vals else h)
    return np.array(mean), np.array(half)


def plot_curves(cfg: CompareConfig, variants: Sequence[Variant], path: Path) -> Path:
    """Learning curves of every variant with 95 % bands across seeds, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    total = int(cfg.train.get("timesteps", TrainConfig.timesteps))
    opponent = cfg.train.get("eval_opponents", TrainConfig.eval_opponents)[0]
    bins = np.linspace(0, total * 1.05, 13)
    centres = 0.5 * (bins[1:] + bins[:-1])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for v in variants:
        runs = [Path(cfg.train_config(v, s).out) for s in cfg.seeds]
        for ax, (fname, col, where) in zip(axes, (("eval.csv", "goal_diff", ("opponent", opponent)),
                                                  ("episodes.csv", "return", None)), strict=True):
            m, h = _binned_curve([r / fname for r in runs], "timesteps", col, bins, where)
            ok = ~np.isnan(m)
            if not ok.any():
                continue
            line, = ax.plot(centres[ok], m[ok], marker="o", ms=3, label=v.label)
            ax.fill_between(centres[ok], (m - np.nan_to_num(h))[ok], (m + np.nan_to_num(h))[ok],
                            color=line.get_color(), alpha=0.2)
    axes[0].set_title(f"evaluation vs {opponent}: goal difference per match")
    axes[1].set_title("training episodes: return per robot (goal + shaping)")
    for ax in axes:
        ax.set_xlabel("timesteps (robot-steps)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("goals for - against")
    axes[1].set_ylabel("episode return")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"mean over {len(cfg.seeds)} seeds, bands: 95 % t-interval")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished children (worker pools count once they exit)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _fmt(m: float, h: float, digits: int = 2) -> str:
    if math.isnan(m):
        return "-"
    return f"{m:.{digits}f}" if math.isnan(h) else f"{m:.{digits}f} ± {h:.{digits}f}"


def run_compare(cfg: CompareConfig, log: Any = print) -> dict[str, Path]:
    """Run every training run of the grid, evaluate, plot and tabulate.

    Returns:
        Paths of ``results.md``, ``results.csv``, ``runs.csv`` and ``curves.png``.
    """
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    modes = available_action_modes()
    variants = cfg.variants()
    runnable = [v for v in variants if v.action_mode in modes]
    skipped = [v for v in variants if v.action_mode not in modes]
    for v in skipped:
        log(f"skipping {v.label}: the env has no action_mode {v.action_mode!r} yet (available: {modes})")
    opponents = final_opponents(cfg.opponents)
    missing = sorted(set(cfg.opponents) - set(opponents))
    if missing:
        log(f"final evaluation leaves out unregistered opponent(s) {missing}")
    seeds = [cfg.eval_seed + k for k in range(cfg.matches)]
    tasks = [(v, s) for v in runnable for s in cfg.seeds]
    t0, c0 = time.perf_counter(), _cpu_seconds()
    trained: dict[tuple[Variant, int], dict[str, Any]] = {}
    configs = [cfg.train_config(v, s) for v, s in tasks]
    if cfg.parallel > 1:
        with ProcessPoolExecutor(max_workers=cfg.parallel, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(_train_one, c): t for c, t in zip(configs, tasks, strict=True)}
            for fut, t in futures.items():
                trained[t] = fut.result()
                log(f"trained {t[0].label} seed {t[1]} ({time.perf_counter() - t0:.0f} s)")
    else:
        for c, t in zip(configs, tasks, strict=True):
            trained[t] = _train_one(c)
            log(f"trained {t[0].label} seed {t[1]} ({time.perf_counter() - t0:.0f} s)")
    train_wall, train_cpu = time.perf_counter() - t0, _cpu_seconds() - c0

    t1, c1 = time.perf_counter(), _cpu_seconds()
    models = {t: "sb3:" + trained[t]["model"] for t in tasks}
    match_kwargs = {}
    for c, t in zip(configs, tasks, strict=True):
        match_kwargs[t] = {**c.eval_env_kwargs(), "half_duration_s": cfg.eval_half_duration_s}
    matches = final_matches(models, opponents, seeds, match_kwargs, workers=cfg.parallel,
                            cache=out / "final_matches.jsonl") if opponents else []
    eval_wall, eval_cpu = time.perf_counter() - t1, _cpu_seconds() - c1
    records: dict[tuple[Variant, int], dict[str, Any]] = {}
    for t in tasks:
        mine = [r for r in matches if r["run"] == t]
        records[t] = {**trained[t], "final": {o: summarize_matches(mine, o) for o in opponents}}
    total_time = time.perf_counter() - t0

    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["variant", "obs_mode", "comm_dim", "action_mode", "seed", "timesteps", "train_time_s",
                    "env_steps_per_s", *[f"{o}_{k}" for o in opponents for k in ("win_rate", "goal_diff")]])
        for (v, s), r in records.items():
            w.writerow([v.label, v.obs_mode, v.comm_dim, v.action_mode, s, r["timesteps"], r["train_time"],
                        r["env_steps_per_second"],
                        *[r["final"][o][k] for o in opponents for k in ("win_rate", "goal_diff")]])

    header = ["variant", "obs_mode", "comm_dim", "action_mode", "seeds", "env_steps_per_s"]
    for o in opponents:
        header += [f"{o}_win_rate", f"{o}_win_rate_ci", f"{o}_goal_diff", f"{o}_goal_diff_ci"]
    rows, md_rows = [], []
    for v in variants:
        if v in skipped:
            rows.append([v.label, v.obs_mode, v.comm_dim, v.action_mode, 0, ""] + [""] * 4 * len(opponents))
            md_rows.append(f"| {v.label} | 0 | unavailable: env has no action_mode {v.action_mode!r} |"
                           + " |" * (len(opponents) - 1) + " |")
            continue
        recs = [records[(v, s)] for s in cfg.seeds]
        sps = float(np.mean([r["env_steps_per_second"] for r in recs]))
        row: list[Any] = [v.label, v.obs_mode, v.comm_dim, v.action_mode, len(recs), round(sps, 1)]
        cells = []
        for o in opponents:
            wr = mean_ci([r["final"][o]["win_rate"] for r in recs])
            gd = mean_ci([r["final"][o]["goal_diff"] for r in recs])
            row += [round(wr[0], 4), round(wr[1], 4), round(gd[0], 4), round(gd[1], 4)]
            cells.append(f"{_fmt(*wr)} / {_fmt(*gd)}")
        rows.append(row)
        md_rows.append(f"| {v.label} | {len(recs)} | {sps:.0f} | " + " | ".join(cells) + " |")
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)

    plot = plot_curves(cfg, runnable, out / "curves.png")
    t = cfg.train
    md = [f"# Training comparison: {out}", "",
          f"Design `{cfg.design}`, seeds {list(cfg.seeds)}, algorithm `{t.get('algo', TrainConfig.algo)}`, "
          f"{t.get('timesteps', TrainConfig.timesteps)} timesteps (robot-steps) per run against "
          f"`{t.get('opponent', TrainConfig.opponent)}`, training halves of "
          f"{t.get('half_duration_s', TrainConfig.half_duration_s)} s.",
          f"Final evaluation: every model against each opponent on seeds {seeds[0]}..{seeds[-1]} from both "
          f"sides ({2 * cfg.matches} matches per model and opponent, one half of {cfg.eval_half_duration_s:g} s), "
          "through the tournament's match runners.",
          "Cells: win rate / goal difference per match, mean over seeds ± 95 % t-interval.",
          f"Wall time: {total_time:.0f} s ({train_wall:.0f} s training {len(tasks)} runs, {eval_wall:.0f} s for "
          f"{len(matches)} final matches; {cfg.parallel} at once).", "",
          "| variant | seeds | env steps/s | " + " | ".join(f"vs {o}" for o in opponents) + " |",
          "|---|---|---|" + "---|" * len(opponents), *md_rows, "", f"![learning curves]({plot.name})", ""]
    (out / "results.md").write_text("\n".join(md))
    timing = {"wall_time_s": round(total_time, 2), "train_s": round(train_wall, 2), "final_eval_s": round(eval_wall, 2),
              "train_cpu_s": round(train_cpu, 2), "final_eval_cpu_s": round(eval_cpu, 2), "runs": len(tasks),
              "final_matches": len(matches), "parallel": cfg.parallel}
    (out / "timing.json").write_text(json.dumps(timing, indent=1))
    return {"markdown": out / "results.md", "csv": out / "results.csv", "runs": out / "runs.csv", "plot": plot}
