"""The scripted CMDash team against its baselines and ablations, over seeded head-to-head matches.

Runs (or resumes) four two-policy tournaments, each seed played from both sides:

- cmdash vs chaser and cmdash vs random: win rates and goal differences with 95 % intervals;
- cmdash vs cmdash_no_avoid: own-team collisions and pushing penalties per match;
- cmdash vs cmdash_no_dodge: shots, shots that did not score, goals per shot and per minute of possession.

It writes ``baselines.md`` and ``baselines.json`` to ``--out``, with the exact configuration.

    python examples/baseline_study.py --seeds 25 --half-duration 60 --workers 2 --out docs/reports/baselines
"""

import argparse
import json
from pathlib import Path

from policies.arena.study import head_to_head, markdown
from policies.arena.tournament import tournament

PAIRS = [("cmdash", "chaser"), ("cmdash", "random"), ("cmdash", "cmdash_no_avoid"), ("cmdash", "cmdash_no_dodge")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=25, help="seeds per pair, each played from both sides")
    parser.add_argument("--half-duration", type=float, default=60.0, help="seconds of the single half")
    parser.add_argument("--team-size", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="runs/baselines")
    args = parser.parse_args()

    out = Path(args.out)
    env = {"half_duration_s": args.half_duration, "halves": 1, "team_size": args.team_size}
    studies = []
    for a, b in PAIRS:
        pair_dir = out / f"{a}_vs_{b}"
        tournament([a, b], args.seeds, pair_dir, workers=args.workers, progress=False, **env)
        studies.append(head_to_head(pair_dir, a))
        print(f"{a} vs {b}: {studies[-1]['matches']} matches", flush=True)

    text = "\n".join([
        "# CMDash against its baselines and ablations",
        "",
        f"Every pair plays {args.seeds} seeds from both sides ({2 * args.seeds} matches), {args.team_size} v "
        f"{args.team_size}, one half of {args.half_duration:g} s; env defaults otherwise (geometric vision "
        "calibrated to the pixel pipeline, belief observations for the CMDash teams, detections for chaser). "
        "Per match, from cmdash's side; 'A vs B' columns give cmdash's value, then the opponent's. "
        "Win-rate interval: Wilson; goal-difference interval: bootstrap over seeds. Shots are kicks whose "
        "straight path enters the goal mouth; 'shots not scoring' were blocked, saved or deflected.",
        "",
        markdown(studies),
        "",
        f"Command: `python examples/baseline_study.py --seeds {args.seeds} --half-duration {args.half_duration:g} "
        f"--team-size {args.team_size} --workers {args.workers} --out {args.out}`",
    ])
    (out / "baselines.md").write_text(text + "\n")
    (out / "baselines.json").write_text(json.dumps(studies, indent=1))
    print(text)


if __name__ == "__main__":
    main()
