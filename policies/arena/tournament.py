"""Round-robin tournaments between policies: schedule, run in parallel, resume, rank, report.

Every pair of policies plays every seed twice, once from each side: in side 0 the first policy
of the pair (in name order) plays red and kicks off, in side 1 the other one does. So colours,
the kick-off and the seed's noise are balanced within each pair.

The output directory holds:

- ``tournament.json``: the match configuration (to refuse resuming with different settings);
- ``matches.jsonl``: one JSON record per finished match, appended as it finishes (keyed by pair,
  seed and side; a rerun with the same directory skips the finished ones, so a stopped tournament
  resumes where it was, and a new policy or more seeds only add the missing matches);
- ``table.md`` and ``table.csv``: standings (played, won, drawn, lost, goals for and against, goal
  difference, points at 3 for a win and 1 for a draw) with Elo-scale ratings and 95 % intervals
  (see :mod:`policies.arena.ratings` for the model and why), the pairwise score matrix and the
  errors, and ``winrate.csv``;
- ``ratings.png`` (ratings with interval bars) and ``winrate.png`` (pairwise score-rate matrix).

A match that fails (a policy raising, say) is recorded with its error and left out of the
table; the tournament goes on, and a later resume retries it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from policies.arena.ratings import Game, Rating, elo_ratings
from policies.arena.runners import (
    BACKENDS,
    MatchTask,
    code_fingerprint,
    import_modules,
    make_runner,
    match_key,
    require_ray,
)

MANIFEST = "tournament.json"
RECORDS = "matches.jsonl"
FORMAT_VERSION = 1
POINTS_WIN, POINTS_DRAW = 3, 1


class TournamentError(ValueError):
    """A tournament that cannot start: bad policies, arguments or output directory."""


@dataclass
class TournamentResult:
    """What a tournament run produced.

    Attributes:
        policies: Policy labels, in the order given.
        seeds: Seeds played.
        records: Successful match records of the schedule, sorted by key.
        errors: Failed match records of the schedule (latest attempt), sorted by key.
        standings: One row per policy (see :func:`standings`), best first.
        ratings: Policy -> :class:`~policies.arena.ratings.Rating`.
        score_rate: ``(n, n)`` points per match of row against column (NaN where none).
        played_now: Matches played by this run (the rest came from an earlier run).
        skipped: Matches skipped because an earlier run had finished them.
        wall_time: Seconds this run took.
        paths: Output name -> path.
    """

    policies: list[str]
    seeds: list[int]
    records: list[dict[str, Any]]
    errors: list[dict[str, Any]]
    standings: list[dict[str, Any]]
    ratings: dict[str, Rating]
    score_rate: np.ndarray
    played_now: int
    skipped: int
    wall_time: float
    paths: dict[str, Path] = field(default_factory=dict)

    @property
    def matches_per_hour(self) -> float:
        """Matches this run finished per hour of wall time (NaN if it played none)."""
        return self.played_now * 3600.0 / self.wall_time if self.played_now and self.wall_time > 0 else float("nan")


# -- validation -----------------------------------------------------------------------------------
def _check_policies(policies: Sequence[str], team_size: int) -> list[str]:
    from policies.registry import make, names

    if isinstance(policies, str) or not isinstance(policies, Sequence):
        raise TournamentError(f"policies must be a list of names, got {policies!r}")
    out = [str(p).strip() for p in policies]
    if len(out) < 2:
        raise TournamentError(f"a tournament needs at least two policies, got {out}")
    dup = sorted({p for p in out if out.count(p) > 1})
    if dup:
        raise TournamentError(f"policies listed twice: {dup}")
    for label in out:
        parts = label.split("+") if "+" in label else [label]
        if len(parts) > 1 and len(parts) != team_size:
            raise TournamentError(f"mixed team {label!r} names {len(parts)} policies; team_size is {team_size}")
        for name in parts:
            try:
                make(name)
            except ValueError as exc:
                raise TournamentError(str(exc)) from None
            except Exception as exc:  # a factory that fails to build is as fatal as an unknown name
                raise TournamentError(f"policy {name!r} cannot be built: {type(exc).__name__}: {exc}; "
                                      f"known policies: {', '.join(names())}") from None
    return out


def _check_seeds(seeds: int | Sequence[int]) -> list[int]:
    if isinstance(seeds, bool):
        raise TournamentError(f"seeds must be a count or a list of seeds, got {seeds!r}")
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise TournamentError(f"seeds must be at least 1, got {seeds}")
        return list(range(int(seeds)))
    out = list(seeds)
    if not out or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0 for s in out):
        raise TournamentError(f"seeds must be non-negative integers, got {out!r}")
    if len(set(out)) != len(out):
        raise TournamentError(f"seeds listed twice in {out!r}")
    return [int(s) for s in out]


def _check_env_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    from envs import soccer_v0

    if "obs_mode" in env_kwargs:
        raise TournamentError("obs_mode is set from each policy; do not pass it")
    for k, v in env_kwargs.items():
        try:
            same = json.loads(json.dumps(v)) == v
        except (TypeError, ValueError):
            same = False
        if not same:
            raise TournamentError(f"env argument {k}={v!r} must be a plain JSON value (number, string, bool, list)")
    try:
        # Building the env checks names and values exactly as every match will.
        soccer_v0.parallel_env(obs_mode="detections", **env_kwargs).close()
    except TypeError as exc:
        raise TournamentError(f"bad env argument: {exc}") from None
    except ValueError as exc:
        raise TournamentError(f"bad env argument: {exc}") from None
    return dict(env_kwargs)


def schedule(policies: Sequence[str], seeds: Sequence[int], env_kwargs: dict[str, Any],
             imports: Sequence[str] = (), replay_dir: Path | None = None) -> list[MatchTask]:
    """Every pair (in name order) on every seed from both sides."""
    tasks = []
    kw = tuple(sorted(env_kwargs.items()))
    for i, p in enumerate(policies):
        for q in policies[i + 1:]:
            a, b = sorted((p, q))
            for s in seeds:
                for side in (0, 1):
                    rp = None
                    if replay_dir is not None:
                        rp = str(replay_dir / (match_key(a, b, s, side).replace("|", "__").replace("+", "-") + ".npz"))
                    tasks.append(MatchTask(a, b, int(s), side, kw, tuple(imports), rp))
    return tasks


# -- records --------------------------------------------------------------------------------------
def load_records(path: Path) -> dict[str, dict[str, Any]]:
    """Key -> latest record in a ``matches.jsonl`` (a line cut short by a kill is skipped)."""
    out: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return out
    bad = 0
    with path.open() as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                rec = json.loads(line)
                key = rec["key"]
            except (json.JSONDecodeError, KeyError, TypeError):
                bad += 1
                continue
            # A success is never replaced by a later failure of the same match.
            if rec.get("error") is None or out.get(key, {}).get("error", "x") is not None:
                out[key] = rec
    if bad:
        warnings.warn(f"{path}: skipped {bad} unreadable line(s) (an interrupted write?)", stacklevel=2)
    return out


def _points(gf: int, ga: int) -> float:
    return 1.0 if gf > ga else (0.5 if gf == ga else 0.0)


def standings(records: Iterable[dict[str, Any]], policies: Sequence[str],
              ratings: dict[str, Rating] | None = None) -> list[dict[str, Any]]:
    """Standings rows, best first (points, then goal difference, goals for, name).

    Each row: policy, played, won, drawn, lost, goals_for, goals_against, goal_diff, points, and
    with ``ratings`` also rating, rating_low, rating_high.
    """
    rows = {p: {"policy": p, "played": 0, "won": 0, "drawn": 0, "lost": 0, "goals_for": 0, "goals_against": 0}
            for p in policies}
    for r in records:
        for me, gf, ga in ((r["a"], r["goals_a"], r["goals_b"]), (r["b"], r["goals_b"], r["goals_a"])):
            row = rows[me]
            row["played"] += 1
            row["goals_for"] += gf
            row["goals_against"] += ga
            row["won" if gf > ga else "drawn" if gf == ga else "lost"] += 1
    out = []
    for p, row in rows.items():
        row["goal_diff"] = row["goals_for"] - row["goals_against"]
        row["points"] = POINTS_WIN * row["won"] + POINTS_DRAW * row["drawn"]
        if ratings is not None:
            rt = ratings[p]
            row.update(rating=round(rt.rating, 1), rating_low=round(rt.low, 1), rating_high=round(rt.high, 1))
        out.append(row)
    out.sort(key=lambda r: (-r["points"], -r["goal_diff"], -r["goals_for"], r["policy"]))
    return out


def score_rate_matrix(records: Iterable[dict[str, Any]], policies: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """``(rate, games)``: points per match (win 1, draw 1/2) of row against column, and match counts."""
    idx = {p: i for i, p in enumerate(policies)}
    n = len(policies)
    pts = np.zeros((n, n))
    cnt = np.zeros((n, n), dtype=int)
    for r in records:
        i, j = idx[r["a"]], idx[r["b"]]
        s = _points(r["goals_a"], r["goals_b"])
        pts[i, j] += s
        pts[j, i] += 1.0 - s
        cnt[i, j] += 1
        cnt[j, i] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(cnt > 0, pts / np.maximum(cnt, 1), np.nan)
    return rate, cnt


def rate(records: Sequence[dict[str, Any]], policies: Sequence[str], *, bootstrap: int = 1000,
         seed: int = 0) -> dict[str, Rating]:
    """Elo-scale ratings with 95 % cluster-bootstrap intervals (clusters: pair and seed)."""
    idx = {p: i for i, p in enumerate(policies)}
    clusters: dict[tuple[str, str, int], int] = {}
    games = []
    for r in records:
        c = clusters.setdefault((r["a"], r["b"], r["seed"]), len(clusters))
        games.append(Game(idx[r["a"]], idx[r["b"]], _points(r["goals_a"], r["goals_b"]), c))
    rts = elo_ratings(games, len(policies), bootstrap=bootstrap, seed=seed)
    return {p: rts[i] for p, i in idx.items()}


# -- reports --------------------------------------------------------------------------------------
_COLUMNS = ("policy", "played", "won", "drawn", "lost", "goals_for", "goals_against", "goal_diff", "points",
            "rating", "rating_low", "rating_high")


def _markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str],
                    headers: Sequence[str] | None = None) -> str:
    headers = headers or columns
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(str(r[c]) for c in columns) + " |")
    return "\n".join(lines)


def write_reports(out: Path, result: TournamentResult, env_kwargs: dict[str, Any], *,
                  plots: bool = True) -> dict[str, Path]:
    """Write ``table.md``, ``table.csv``, ``winrate.csv`` and (``plots``) the two PNGs."""
    paths: dict[str, Path] = {}
    pol = result.policies
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_COLUMNS, lineterminator="\n")
    w.writeheader()
    for row in result.standings:
        w.writerow({c: row[c] for c in _COLUMNS})
    paths["table.csv"] = out / "table.csv"
    paths["table.csv"].write_text(buf.getvalue())

    buf = io.StringIO()
    w2 = csv.writer(buf, lineterminator="\n")
    w2.writerow(["row_vs_column", *pol])
    for i, p in enumerate(pol):
        w2.writerow([p, *("" if math.isnan(v) else f"{v:.4f}" for v in result.score_rate[i])])
    paths["winrate.csv"] = out / "winrate.csv"
    paths["winrate.csv"].write_text(buf.getvalue())

    rows = [{**r, "interval": f"[{r['rating_low']}, {r['rating_high']}]", "rank": k + 1}
            for k, r in enumerate(result.standings)]
    n_sched = len(result.records) + len(result.errors)
    md = [f"# Tournament: {', '.join(pol)}", "",
          (f"{len(result.seeds)} seeds x 2 sides per pair; env: `{json.dumps(env_kwargs, sort_keys=True)}`; "
           f"{len(result.records)} of {n_sched} matches finished, {len(result.errors)} failed."), "",
          "## Standings", "",
          _markdown_table(rows, ("rank", "policy", "played", "won", "drawn", "lost", "goals_for", "goals_against",
                                 "goal_diff", "points", "rating", "interval"),
                          ("#", "policy", "P", "W", "D", "L", "GF", "GA", "GD", "Pts", "Elo", "95 % CI")), "",
          ("Points: 3 for a win, 1 for a draw. Elo: Bradley-Terry maximum a-posteriori fit on the Elo scale "
           "(mean 1500), 95 % interval from a bootstrap over seeds, stratified by pair "
           "(see `policies/arena/ratings.py`)."), "",
          "## Pairwise score rate (row against column; win 1, draw 1/2)", ""]
    header = "| | " + " | ".join(pol) + " |"
    md += [header, "|" + "---|" * (len(pol) + 1)]
    for i, p in enumerate(pol):
        md.append(f"| {p} | " + " | ".join("-" if math.isnan(v) else f"{v:.2f}" for v in result.score_rate[i]) + " |")
    if len(result.seeds) < 5:
        md += ["", (f"Note: with {len(result.seeds)} seed(s) per pair the intervals are rough "
                    "(a bootstrap needs more independent seeds to be trusted); use more --seeds.")]
    codes = sorted({r.get("code", "?") for r in result.records})
    if len(codes) > 1:
        md += ["", (f"**Warning:** these matches ran on {len(codes)} versions of the code ({', '.join(codes)}): "
                    "a rerun in a new directory gives a table of one version.")]
    if result.errors:
        md += ["", "## Failed matches", ""]
        for e in result.errors:
            md.append(f"- `{e['key']}` ({e['red']} red vs {e['blue']} blue): {e['error']}")
    if result.played_now:
        md += ["", (f"This run: {result.played_now} matches in {result.wall_time:.1f} s "
                    f"({result.matches_per_hour:.0f} matches/hour); {result.skipped} reused from earlier runs.")]
    paths["table.md"] = out / "table.md"
    paths["table.md"].write_text("\n".join(md) + "\n")
    if plots:
        paths.update(_plots(out, result))
    return paths


def _plots(out: Path, result: TournamentResult) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")  # headless; never opens a window
    import matplotlib.pyplot as plt

    paths = {}
    order = [r["policy"] for r in result.standings][::-1]
    rt = [result.ratings[p] for p in order]
    fig, ax = plt.subplots(figsize=(6, 0.5 * len(order) + 1.5))
    y = np.arange(len(order))
    x = np.array([r.rating for r in rt])
    err = np.array([[r.rating - r.low for r in rt], [r.high - r.rating for r in rt]])
    ax.errorbar(x, y, xerr=np.maximum(err, 0.0), fmt="o", capsize=4, color="tab:blue")
    ax.axvline(1500, color="grey", lw=0.8, ls="--")
    ax.set_yticks(y, order)
    ax.set_xlabel("Elo-scale rating (95 % bootstrap interval)")
    ax.set_title("Tournament ratings")
    fig.tight_layout()
    paths["ratings.png"] = out / "ratings.png"
    fig.savefig(paths["ratings.png"], dpi=100)
    plt.close(fig)

    pol = result.policies
    fig, ax = plt.subplots(figsize=(1.1 * len(pol) + 2.5, 1.0 * len(pol) + 1.5))
    m = np.ma.masked_invalid(result.score_rate)
    im = ax.imshow(m, vmin=0.0, vmax=1.0, cmap="RdYlGn")
    for i in range(len(pol)):
        for j in range(len(pol)):
            v = result.score_rate[i, j]
            ax.text(j, i, "-" if math.isnan(v) else f"{v:.2f}", ha="center", va="center", fontsize=9)
    ax.set_xticks(range(len(pol)), pol, rotation=30, ha="right")
    ax.set_yticks(range(len(pol)), pol)
    ax.set_xlabel("opponent")
    ax.set_title("Score rate of row against column")
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    paths["winrate.png"] = out / "winrate.png"
    fig.savefig(paths["winrate.png"], dpi=100)
    plt.close(fig)
    return paths


# -- progress -------------------------------------------------------------------------------------
class Progress:
    """A plain-text progress bar: redrawn in place on a terminal, one line per match otherwise.

    Args:
        total: Matches to play.
        stream: Where to write (stderr by default); None is silent.
    """

    def __init__(self, total: int, stream: TextIO | None) -> None:
        self.total = total
        self.stream = stream
        self.done = 0
        self.errors = 0
        self.t0 = time.perf_counter()
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())

    def update(self, rec: dict[str, Any]) -> None:
        """Count a finished match and redraw."""
        self.done += 1
        self.errors += rec.get("error") is not None
        if self.stream is None:
            return
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        width = 30
        fill = round(width * self.done / max(self.total, 1))
        bar = "#" * fill + "-" * (width - fill)
        what = (f"{rec['red']} {rec['score']['red']}-{rec['score']['blue']} {rec['blue']} (seed {rec['seed']})"
                if rec.get("error") is None else f"{rec['red']} vs {rec['blue']} (seed {rec['seed']}): ERROR")
        line = (f"[{bar}] {self.done}/{self.total} matches, {self.errors} errors, "
                f"{el:.0f} s elapsed, ETA {eta:.0f} s | {what}")
        if self.tty:
            self.stream.write("\r\x1b[K" + line)
            if self.done == self.total:
                self.stream.write("\n")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


# -- the tournament -------------------------------------------------------------------------------
def tournament(policies: Sequence[str], seeds: int | Sequence[int], out: str | Path, *, workers: int = 1,
               backend: str = "process", address: str | None = None, imports: Sequence[str] = (),
               replays: bool = False, bootstrap: int = 1000, rating_seed: int = 0, plots: bool = True,
               progress: TextIO | bool | None = True, **env_kwargs: Any) -> TournamentResult:
    """Run (or resume) a round-robin tournament and write its reports.

    Args:
        policies: Policy names (``"a+b+c+d"`` is a mixed team, one name per robot).
        seeds: Number of seeds (``0..seeds-1``) or the seeds themselves.
        out: Output directory (created; reused to resume).
        workers: Matches run at the same time (1 runs them in this process).
        backend: ``"process"`` (a local process pool) or ``"ray"``.
        address: Ray cluster address (``backend="ray"`` only); None starts a local Ray.
        imports: Modules to import in every worker first, e.g. to register extra policies.
        replays: Also record every match as a replay under ``out/replays``.
        bootstrap: Bootstrap replicates of the rating intervals.
        rating_seed: Seed of the bootstrap.
        plots: Write the PNG plots.
        progress: Stream of the progress bar; True is stderr, False or None is silent.
        **env_kwargs: Env arguments of every match (``team_size``, ``half_duration_s``, ``halves``, ...).

    Returns:
        The :class:`TournamentResult`.

    Raises:
        TournamentError: Before any match starts, for an unknown policy, a bad argument or an
            output directory that holds a tournament with another match configuration.

    Note:
        With ``workers > 1`` the matches run in spawned processes, which import the calling
        script again: a script must call ``tournament`` under ``if __name__ == "__main__":``.
        Policies registered at run time must be registered by a module named in ``imports``, so
        the workers (which start fresh) register them too.
    """
    t0 = time.perf_counter()
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise TournamentError(f"workers must be a positive integer, got {workers!r}")
    if backend not in BACKENDS:
        raise TournamentError(f"unknown backend {backend!r}; expected one of {BACKENDS}")
    if address is not None and backend != "ray":
        raise TournamentError("address is only for backend='ray'")
    if not isinstance(bootstrap, int) or bootstrap < 0:
        raise TournamentError(f"bootstrap must be a non-negative integer, got {bootstrap!r}")
    if backend == "ray":
        try:
            require_ray()
        except ValueError as exc:
            raise TournamentError(str(exc)) from None
    try:
        import_modules(imports)
    except ImportError as exc:
        raise TournamentError(f"cannot import {exc.name!r} (from imports={list(imports)})") from None
    env_kwargs = _check_env_kwargs(env_kwargs)
    team_size = env_kwargs.get("team_size", 4)
    pols = _check_policies(policies, team_size)
    seed_list = _check_seeds(seeds)

    out = Path(out)
    if out.exists() and not out.is_dir():
        raise TournamentError(f"output {out} exists and is not a directory")
    manifest_path = out / MANIFEST
    match_config = {"format_version": FORMAT_VERSION, "env_kwargs": env_kwargs}
    if manifest_path.is_file():
        try:
            old = json.loads(manifest_path.read_text())
        except json.JSONDecodeError:
            raise TournamentError(f"{manifest_path} is not readable JSON; use a new output directory") from None
        if {k: old.get(k) for k in match_config} != match_config:
            raise TournamentError(f"{out} holds a tournament with another match configuration "
                                  f"({json.dumps(old.get('env_kwargs'))}); use a new --out or the same settings")
        if old.get("code") not in (None, code_fingerprint()):
            warnings.warn(f"{out}: resuming a tournament whose earlier matches ran another version of the code "
                          f"({old.get('code')} != {code_fingerprint()}); table.md will say so", stacklevel=2)
    out.mkdir(parents=True, exist_ok=True)
    manifest_path.write_text(json.dumps({**match_config, "policies": pols, "seeds": seed_list,
                                         "code": code_fingerprint()}, indent=1) + "\n")

    replay_dir = out / "replays" if replays else None
    tasks = schedule(pols, seed_list, env_kwargs, imports, replay_dir)
    records_path = out / RECORDS
    previous = load_records(records_path)
    todo = [t for t in tasks if previous.get(t.key, {}).get("error", "missing") is not None]
    skipped = len(tasks) - len(todo)
    stream = sys.stderr if progress is True else (progress or None)
    bar = Progress(len(todo), stream)
    if stream is not None and skipped:
        stream.write(f"resuming: {skipped} of {len(tasks)} matches already finished in {records_path}\n")
    played_now = 0
    t_run = time.perf_counter()
    if todo:
        runner = make_runner(backend, min(workers, len(todo)), address, imports)
        try:
            runner.start()
        except ValueError as exc:
            raise TournamentError(str(exc)) from None
        with records_path.open("a") as f:
            for rec in runner.run(todo):
                f.write(json.dumps(rec, sort_keys=True) + "\n")
                f.flush()
                # Only unfinished matches were scheduled, so the new record is the best one.
                previous[rec["key"]] = rec
                played_now += 1
                bar.update(rec)
    run_time = time.perf_counter() - t_run

    keys = [t.key for t in tasks]
    good = [previous[k] for k in sorted(keys) if k in previous and previous[k].get("error") is None]
    errors = [previous[k] for k in sorted(keys) if k in previous and previous[k].get("error") is not None]
    ratings = rate(good, pols, bootstrap=bootstrap, seed=rating_seed)
    table = standings(good, pols, ratings)
    score_rate, _ = score_rate_matrix(good, pols)
    result = TournamentResult(policies=pols, seeds=seed_list, records=good, errors=errors, standings=table,
                              ratings=ratings, score_rate=score_rate, played_now=played_now, skipped=skipped,
                              wall_time=run_time if played_now else time.perf_counter() - t0)
    result.paths = {"tournament.json": manifest_path, "matches.jsonl": records_path,
                    **write_reports(out, result, env_kwargs, plots=plots)}
    return result


def format_table(result: TournamentResult) -> str:
    """The standings as a Markdown table (for printing)."""
    rows = [{**r, "interval": f"[{r['rating_low']}, {r['rating_high']}]"} for r in result.standings]
    return _markdown_table(rows, ("policy", "played", "won", "drawn", "lost", "goals_for", "goals_against",
                                  "goal_diff", "points", "rating", "interval"),
                           ("policy", "P", "W", "D", "L", "GF", "GA", "GD", "Pts", "Elo", "95 % CI"))


def head_to_head(records: Sequence[dict[str, Any]], a: str, b: str) -> list[dict[str, Any]]:
    """Per seed, ``a``'s view of its two matches against ``b``: goal difference, points, and
    team stats (collisions among its own robots, collisions with opponents, shots, penalties,
    possession), summed over both sides.

    Returns:
        One dict per seed with both sides played, sorted by seed.
    """
    by_seed: dict[int, list[dict[str, Any]]] = {}
    for r in records:
        if {r["a"], r["b"]} == {a, b} and r.get("error") is None:
            by_seed.setdefault(r["seed"], []).append(r)
    out = []
    for s in sorted(by_seed):
        rs = by_seed[s]
        if len(rs) != 2:
            continue
        row = {"seed": s, "goal_diff": 0, "points": 0.0, "own_collisions": 0, "opponent_collisions": 0,
               "shots": 0, "shots_against": 0, "penalties": 0, "penalties_against": 0, "possession": 0.0}
        for r in rs:
            mine = "red" if r["red"] == a else "blue"
            theirs = "blue" if mine == "red" else "red"
            res = r["result"]
            ga, gb = res["score"][mine], res["score"][theirs]
            row["goal_diff"] += ga - gb
            row["points"] += _points(ga, gb)
            row["own_collisions"] += res["collisions"][mine]
            row["opponent_collisions"] += res["collisions"]["opponents"]
            row["shots"] += res["shots"][mine]
            row["shots_against"] += res["shots"][theirs]
            pen = [p for p in res["penalties"]]
            row["penalties"] += sum(p["agent"].startswith(mine) for p in pen)
            row["penalties_against"] += sum(p["agent"].startswith(theirs) for p in pen)
            row["possession"] += res["possession"][mine] / 2.0
        out.append(row)
    return out
