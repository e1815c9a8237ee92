"""Head-to-head studies: one policy against another over a tournament's match records.

:func:`head_to_head` reads a two-policy tournament's ``matches.jsonl`` and reports, per match and
from the first policy's side: win, draw and loss rates (a Wilson 95 % interval on the win rate),
goal difference (a bootstrap interval over seeds, both sides of a seed resampled together),
collisions between a team's own robots, pushing penalties, shots (kicks on target), shots that did
not score (blocked or saved), goals per shot and goals per minute of possession. ``markdown`` turns
a list of such summaries into one table.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion ``k / n``."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def _team_stats(result: dict, team: str) -> dict[str, float]:
    robots = [r for a, r in result["robots"].items() if a.startswith(team + "_")]
    possession_s = sum(r["possession_s"] for r in robots)
    return {
        "goals": result["score"][team],
        "shots": result["shots"][team],
        "collisions": result["collisions"][team],
        "pushing": sum(r["penalty_reasons"].get("pushing", 0) for r in robots),
        "penalties": sum(r["penalties"] for r in robots),
        "possession_min": possession_s / 60.0,
    }


def head_to_head(directory: str | Path, policy: str, *, bootstrap: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Summarize ``policy`` against the other policy of a two-policy tournament in ``directory``.

    Raises:
        ValueError: The directory holds no finished matches of ``policy`` against one other policy.
    """
    path = Path(directory) / "matches.jsonl"
    if not path.is_file():
        raise ValueError(f"no match records at {path}")
    rows = []
    for line in path.read_text().splitlines():
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut off by an interrupted run
        if rec.get("error") is None and policy in (rec.get("red"), rec.get("blue")):
            rows.append(rec)
    opponents = {r["blue"] if r["red"] == policy else r["red"] for r in rows}
    if not rows or len(opponents) != 1:
        raise ValueError(f"{path} has no finished matches of {policy!r} against exactly one opponent")
    opponent = opponents.pop()
    per: dict[str, list[float]] = defaultdict(list)
    by_seed: dict[int, list[float]] = defaultdict(list)
    for r in rows:
        me = "red" if r["red"] == policy else "blue"
        other = "blue" if me == "red" else "red"
        res = r["result"]
        mine, theirs = _team_stats(res, me), _team_stats(res, other)
        gd = mine["goals"] - theirs["goals"]
        per["gd"].append(gd)
        per["win"].append(float(gd > 0))
        per["draw"].append(float(gd == 0))
        for k in ("goals", "shots", "collisions", "pushing", "penalties", "possession_min"):
            per[k].append(mine[k])
            per["opp_" + k].append(theirs[k])
        by_seed[int(r["seed"])].append(gd)
    n = len(rows)
    wins = int(sum(per["win"]))
    rng = np.random.default_rng(seed)
    seeds = list(by_seed)
    means = []
    for _ in range(bootstrap):
        pick = rng.integers(0, len(seeds), len(seeds))
        vals = [g for s in pick for g in by_seed[seeds[s]]]
        means.append(float(np.mean(vals)))
    lo, hi = np.percentile(means, [2.5, 97.5])
    shots, goals = sum(per["shots"]), sum(per["goals"])
    poss = sum(per["possession_min"])
    return {
        "policy": policy, "opponent": opponent, "matches": n, "seeds": len(seeds),
        "config": rows[0]["result"]["config"] | {"obs_mode": "per policy"},
        "win_rate": wins / n, "win_rate_ci": wilson(wins, n), "draw_rate": float(np.mean(per["draw"])),
        "loss_rate": 1.0 - wins / n - float(np.mean(per["draw"])),
        "goal_diff": float(np.mean(per["gd"])), "goal_diff_ci": (float(lo), float(hi)),
        "goals_for": goals / n, "goals_against": sum(per["opp_goals"]) / n,
        "collisions": float(np.mean(per["collisions"])), "opp_collisions": float(np.mean(per["opp_collisions"])),
        "pushing": float(np.mean(per["pushing"])), "opp_pushing": float(np.mean(per["opp_pushing"])),
        "shots": shots / n, "blocked_shots": (shots - goals) / n, "goals_per_shot": goals / shots if shots else 0.0,
        "goals_per_possession_min": goals / poss if poss else 0.0,
        "opp_shots": sum(per["opp_shots"]) / n,
        "opp_goals_per_shot": (sum(per["opp_goals"]) / sum(per["opp_shots"])) if sum(per["opp_shots"]) else 0.0,
    }


def markdown(studies: list[dict[str, Any]]) -> str:
    """One table of head-to-head summaries (per match, from the first policy's side)."""
    lines = [
        "| policy vs opponent | matches | win rate [95 % CI] | draws | goal diff / match [95 % CI] | "
        "own collisions | pushing penalties | shots | shots not scoring | goals per shot | goals per possession-min |",
        "|---|---:|---|---:|---|---|---|---|---|---|---|",
    ]
    for s in studies:
        wl, wh = s["win_rate_ci"]
        gl, gh = s["goal_diff_ci"]
        lines.append(
            f"| {s['policy']} vs {s['opponent']} | {s['matches']} | {s['win_rate']:.2f} [{wl:.2f}, {wh:.2f}] | "
            f"{s['draw_rate']:.2f} | {s['goal_diff']:+.2f} [{gl:+.2f}, {gh:+.2f}] | "
            f"{s['collisions']:.1f} vs {s['opp_collisions']:.1f} | {s['pushing']:.2f} vs {s['opp_pushing']:.2f} | "
            f"{s['shots']:.1f} vs {s['opp_shots']:.1f} | {s['blocked_shots']:.1f} | "
            f"{s['goals_per_shot']:.2f} vs {s['opp_goals_per_shot']:.2f} | {s['goals_per_possession_min']:.2f} |")
    return "\n".join(lines)
