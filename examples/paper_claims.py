"""Measure the CMDash'07 report's claims: does obstacle-avoiding navigation, and does dodging with
the ball, make the team play better?

Section 5 of the report says the Avoid state of Go To Point and the Dodge behaviour help the team.
This script tests each claim with a head-to-head tournament of the full team against the team
with that one behaviour switched off, on the same seeds from both sides (colours and kick-off
swapped), and writes a short Markdown report with effect sizes, 95 % confidence intervals and plots:

- outcome: goal difference per match and score rate (win 1, draw 1/2) of the full team;
- mechanism: what the behaviour should change directly, in the same matches: for avoidance,
  collisions between a team's own robots and its pushing penalties; for dodging, shots.

Each seed's two matches form one independent unit (they share the seed's noise), so intervals
are percentile bootstraps over seeds, and the p-value is an exact-as-sampled sign-flip
permutation test over seeds. Tournaments resume: rerun with more --seeds to tighten intervals.

    python examples/paper_claims.py --seeds 10 --half-duration 120 --workers 2 --out runs/paper_claims
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import policies
from policies.arena.ratings import bootstrap_mean_ci
from policies.arena.tournament import TournamentError, head_to_head, tournament

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--seeds", type=int, default=10, help="seeds per claim (each played from both sides)")
parser.add_argument("--half-duration", type=float, default=120.0, help="seconds per half")
parser.add_argument("--halves", type=int, default=2)
parser.add_argument("--team-size", type=int, default=4)
parser.add_argument("--workers", type=int, default=2, help="matches at a time")
parser.add_argument("--full", default="cmdash", help="the full team's policy name")
parser.add_argument("--no-avoid", default="cmdash_no_avoid", help="the team without obstacle avoidance")
parser.add_argument("--no-dodge", default="cmdash_no_dodge", help="the team without dodging")
parser.add_argument("--bootstrap", type=int, default=2000, help="bootstrap replicates for the intervals")
parser.add_argument("--out", default="runs/paper_claims", help="output directory")


def sign_flip_p(values: np.ndarray, rng: np.random.Generator, n: int = 20000) -> float:
    """Two-sided p-value of mean(values) = 0 by random sign flips of the per-seed values."""
    obs = abs(values.mean())
    flips = rng.choice([-1.0, 1.0], size=(n, values.size))
    return float(((np.abs((flips * values).mean(axis=1)) >= obs - 1e-12).sum() + 1) / (n + 1))


def ci(t: tuple[float, float, float], digits: int = 2) -> str:
    """``mean [low, high]`` with signs."""
    return f"{t[0]:+.{digits}f} [{t[1]:+.{digits}f}, {t[2]:+.{digits}f}]"


def main() -> int:
    """Run both head-to-head tournaments and write the report; returns the exit code."""
    args = parser.parse_args()

    # The ablations come from the behaviours package; without them there is nothing to measure.
    missing = [n for n in (args.full, args.no_avoid, args.no_dodge) if n not in policies.names()]
    if missing:
        print(f"error: policies {missing} are not registered (registered: {', '.join(policies.names())}); "
              "the claims need the full CMDash team and its ablations", file=sys.stderr)
        return 2

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env_kwargs = {"half_duration_s": args.half_duration, "halves": args.halves, "team_size": args.team_size}
    claims = {
        "obstacle avoidance": {"ablation": args.no_avoid, "mechanism": [
            ("own_collisions", "collisions between a team's own robots"),
            ("penalties", "penalties (pushing, holding, ...)")]},
        "dodging": {"ablation": args.no_dodge, "mechanism": [
            ("shots", "shots (kicks on target)"),
            ("penalties", "penalties (pushing, holding, ...)")]},
    }


    rng = np.random.Generator(np.random.PCG64(0))
    results = {}
    for claim, spec in claims.items():
        abl = spec["ablation"]
        print(f"== {claim}: {args.full} vs {abl}, {args.seeds} seeds x 2 sides", file=sys.stderr)
        try:
            res = tournament([args.full, abl], args.seeds, out / abl, workers=args.workers, bootstrap=200,
                             **env_kwargs)
        except TournamentError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        full_view = head_to_head(res.records, args.full, abl)
        abl_view = {r["seed"]: r for r in head_to_head(res.records, abl, args.full)}
        if not full_view:
            print(f"error: no finished {args.full} vs {abl} seed (both sides); see {out / abl / 'table.md'}",
                  file=sys.stderr)
            return 1
        # Per seed, per match (two matches a seed).
        gd = np.array([r["goal_diff"] / 2.0 for r in full_view])
        sr = np.array([r["points"] / 2.0 for r in full_view])
        entry = {"ablation": abl, "seeds": len(full_view), "matches": 2 * len(full_view), "errors": len(res.errors),
                 "code_versions": sorted({r.get("code", "?") for r in res.records})}
        entry["goal_diff"] = bootstrap_mean_ci(gd, args.bootstrap, seed=1)
        entry["score_rate"] = bootstrap_mean_ci(sr, args.bootstrap, seed=2)
        entry["cohens_d"] = float(gd.mean() / gd.std(ddof=1)) if len(gd) > 1 and gd.std(ddof=1) > 0 else float("nan")
        entry["p_value"] = sign_flip_p(gd, rng) if np.any(gd != 0) else 1.0
        mech = {}
        for key, label in spec["mechanism"]:
            full_v = np.array([r[key] / 2.0 for r in full_view])
            abl_v = np.array([abl_view[r["seed"]][key] / 2.0 for r in full_view])
            mech[key] = {"label": label, "full": float(full_v.mean()), "ablation": float(abl_v.mean()),
                         "difference": bootstrap_mean_ci(full_v - abl_v, args.bootstrap, seed=3)}
        entry["mechanism"] = mech
        lo, hi = entry["goal_diff"][1], entry["goal_diff"][2]
        entry["verdict"] = ("supported: the full team scores more" if lo > 0 else
                            "contradicted: the ablation scores more" if hi < 0 else
                            "not resolved at this budget (the interval contains 0)")
        results[claim] = entry

    # -- the report ------------------------------------------------------------------------------------
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
    names = list(results)
    for ax, key, title, ref in ((axes[0], "goal_diff", "goal diff per match", 0.0),
                                (axes[1], "score_rate", "score rate of the full team", 0.5)):
        m = np.array([results[c][key][0] for c in names])
        lo = np.array([results[c][key][1] for c in names])
        hi = np.array([results[c][key][2] for c in names])
        ax.errorbar(m, np.arange(len(names)), xerr=[m - lo, hi - m], fmt="o", capsize=5)
        ax.axvline(ref, color="grey", ls="--", lw=0.8)
        ax.set_yticks(np.arange(len(names)), [f"{args.full}\nvs {results[c]['ablation']}" for c in names])
        ax.set_title(title + " (95 % CI)")
    fig.tight_layout()
    fig.savefig(out / "effects.png", dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 3.2))
    for ax, c in zip(np.atleast_1d(axes), names, strict=True):
        mech = results[c]["mechanism"]
        keys = list(mech)
        x = np.arange(len(keys))
        ax.bar(x - 0.2, [mech[k]["full"] for k in keys], 0.4, label=args.full)
        ax.bar(x + 0.2, [mech[k]["ablation"] for k in keys], 0.4, label=results[c]["ablation"])
        ax.set_xticks(x, [k.replace("_", "\n") for k in keys])
        ax.set_ylabel("per match")
        ax.set_title(c)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "mechanisms.png", dpi=100)
    plt.close(fig)


    lines = ["# The report's claims, measured", "",
             (f"Head-to-head tournaments, {args.seeds} seeds x 2 sides per claim, {args.team_size} v {args.team_size}, "
              f"{args.halves} x {args.half_duration:g} s halves. Intervals: 95 % percentile bootstrap over seeds "
              f"({args.bootstrap} replicates); p: sign-flip permutation test over seeds."), "",
             "| claim | matches | goal diff / match | score rate | Cohen's d | p | verdict |",
             "|---|---|---|---|---|---|---|"]
    for c, e in results.items():
        sr = e["score_rate"]
        lines.append(f"| {c} ({args.full} vs {e['ablation']}) | {e['matches']} | {ci(e['goal_diff'])} | "
                     f"{sr[0]:.2f} [{sr[1]:.2f}, {sr[2]:.2f}] | {e['cohens_d']:.2f} | {e['p_value']:.3f} | "
                     f"{e['verdict']} |")
    lines += ["", "## Mechanisms (per match, same matches)", "",
              "| claim | measure | full team | ablation | difference [95 % CI] |", "|---|---|---|---|---|"]
    for c, e in results.items():
        for m in e["mechanism"].values():
            lines.append(f"| {c} | {m['label']} | {m['full']:.2f} | {m['ablation']:.2f} | {ci(m['difference'])} |")
    lines += ["", "![effects](effects.png)", "", "![mechanisms](mechanisms.png)", "",
              "Match records, tables and ratings of each tournament: " +
              ", ".join(f"`{e['ablation']}/`" for e in results.values()) + "."]
    mixed = {c: e["code_versions"] for c, e in results.items() if len(e["code_versions"]) > 1}
    if mixed:
        lines += ["", "**Warning:** some tournaments mix matches of several code versions "
                  f"({json.dumps(mixed)}); rerun them in a new --out for a single version."]
    if any(e["errors"] for e in results.values()):
        lines += ["", "Some matches failed and are left out: " +
                  ", ".join(f"{e['errors']} in {e['ablation']}" for e in results.values() if e["errors"]) + "."]
    (out / "paper_claims.md").write_text("\n".join(lines) + "\n")
    (out / "paper_claims.json").write_text(json.dumps(results, indent=1, default=float) + "\n")
    print("\n".join(lines))
    print(f"\nwrote {out / 'paper_claims.md'}, effects.png, mechanisms.png, paper_claims.json")
    return 0


# Worker processes import this file again, so the run must be guarded.
if __name__ == "__main__":
    sys.exit(main())
