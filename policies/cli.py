"""The ``cmdash-team`` command: match, bench (and more as the project grows)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from policies.registry import names


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def _team_size(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= v <= 5:
        raise argparse.ArgumentTypeError(f"team size must be 1..5, got {v}")
    return v


def _cmd_match(args: argparse.Namespace) -> int:
    from policies.arena.match import play_match
    from policies.registry import check_name

    for side in (args.red, args.blue):
        try:
            check_name(side)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gif = out / "match.gif" if args.gif else None
    result = play_match(args.red, args.blue, seed=args.seed, gif=gif, gif_fps=args.gif_fps, gif_scale=args.gif_scale,
                        half_duration_s=args.half_duration, halves=args.halves, team_size=args.team_size)
    path = result.write(out / "result.json")
    print(f"{result.red} (red) {result.score['red']} - {result.score['blue']} {result.blue} (blue); "
          f"winner: {result.winner}; {result.cycles} steps in {result.wall_time:.1f} s")
    print(f"events: {json.dumps(result.event_counts)}")
    print(f"wrote {path}" + (f" and {gif}" if gif else ""))
    return 0


def _cmd_vision_report(args: argparse.Namespace) -> int:
    from envs.soccer.imaging import write_vision_report

    res = write_vision_report(args.out, n_scenes=args.scenes, seed=args.seed)
    bands = res["robots"]["bands"]
    for b in bands:
        print(f"robots {b['lo']:.1f}-{b['hi']:.1f} m: recall {b['recall']:.2f}, precision {b['precision']:.2f}, "
              f"distance error {100 * b['mean_rel_error']:.1f} %")
    print(f"wrote the vision report to {args.out}")
    return 0


def _cmd_calibrate_camera(args: argparse.Namespace) -> int:
    from envs.soccer.calibration import CALIBRATION_FILE, calibrate

    out = Path(args.out) if args.out else CALIBRATION_FILE
    record = calibrate(n_scenes=args.scenes, seed=args.seed, path=out)
    for k, v in sorted(record["fields"].items()):
        print(f"{k} = {v:.4g}")
    print(f"wrote {out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from policies.bench import run_bench

    run_bench(steps=args.steps, pistonball=not args.no_pistonball, out=sys.stdout, stack_steps=args.stack_steps)
    return 0


def _cmd_localization_report(args: argparse.Namespace) -> int:
    from policies.reports.localization import LocalizationReportConfig, run_localization_report

    cfg = LocalizationReportConfig(seeds=args.seeds, half_duration=args.half_duration, halves=args.halves,
                                   policy=args.policy, reentry_hint=not args.no_reentry_hint)
    report = run_localization_report(cfg, args.out)
    print((Path(args.out) / "localization.md").read_text())
    print(f"wrote {args.out}/localization.json, .md, .png in {report['wall_time_s']:.0f} s")
    return 0


def _cmd_world_model_report(args: argparse.Namespace) -> int:
    from policies.reports.world_model import WorldModelReportConfig, run_world_model_report

    cfg = WorldModelReportConfig(seeds=args.seeds, half_duration=args.half_duration, halves=args.halves,
                                 fig4_seeds=args.fig4_seeds, policy=args.policy)
    report = run_world_model_report(cfg, args.out)
    print((Path(args.out) / "world_model.md").read_text())
    print(f"wrote {args.out}/world_model.json, .md, .png in {report['wall_time_s']:.0f} s")
    return 0


def _cmd_tournament(args: argparse.Namespace) -> int:
    from policies.arena.tournament import TournamentError, format_table, tournament

    policies = [x.strip() for x in args.policies.split(",") if x.strip()]
    try:
        res = tournament(policies, args.seeds, args.out, workers=args.workers, backend=args.backend,
                         address=args.address, imports=args.imports, replays=args.replays,
                         bootstrap=args.bootstrap, half_duration_s=args.half_duration, halves=args.halves,
                         team_size=args.team_size)
    except TournamentError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_table(res))
    if res.errors:
        print(f"{len(res.errors)} match(es) failed; see {res.paths['table.md']} (a rerun retries them)")
    if res.played_now:
        print(f"{res.played_now} matches in {res.wall_time:.1f} s ({res.matches_per_hour:.0f} matches/hour); "
              f"{res.skipped} reused")
    print(f"wrote {args.out}/table.md, table.csv, winrate.csv, ratings.png, winrate.png, matches.jsonl")
    return 1 if res.errors else 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from policies.arena.replay import Replay, ReplayError, render_replay, resimulate

    try:
        rep = Replay.load(args.file, trust_pickle=args.trust)
        video = args.gif or args.mp4
        if args.gif and args.mp4:
            print("error: give --gif or --mp4, not both", file=sys.stderr)
            return 2
        if video:
            outcome = render_replay(rep, video, robot=args.robot, fps=args.gif_fps, scale=args.gif_scale,
                                    camera=not args.no_camera)
        else:
            if args.robot:
                print("note: --robot only changes the rendering; pass --gif OUT to draw it", file=sys.stderr)
            outcome = resimulate(rep)
    except ReplayError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    t = outcome.truth
    print(f"replayed {outcome.steps} steps of {rep.meta.get('red', '?')} (red) vs {rep.meta.get('blue', '?')} (blue), "
          f"seed {rep.seed}: {t.score['red']} - {t.score['blue']}; final state matches the recording "
          f"(sha256 {outcome.final_hash[:16]})")
    if video:
        print(f"wrote {video}")
    return 0


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def _cmd_train(args: argparse.Namespace) -> int:
    from policies.training.train import TrainConfig, parse_rewards, train

    try:
        cfg = TrainConfig(algo=args.algo, obs_mode=args.obs, action_mode=args.action, comm_dim=args.comm_dim,
                          opponent=args.opponent, timesteps=args.timesteps, seed=args.seed, out=args.out,
                          half_duration_s=args.half_duration, n_envs=args.n_envs, workers=args.workers,
                          eval_every=args.eval_every, eval_opponents=tuple(args.eval_opponents.split(",")),
                          eval_seeds=tuple(range(1000, 1000 + args.eval_matches)),
                          self_play_every=args.self_play_every, rewards=parse_rewards(args.reward),
                          verbose=int(args.verbose))
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    res = train(cfg)
    print(f"trained {res.timesteps} timesteps in {res.train_time:.1f} s ({res.env_steps_per_second:.0f} env steps/s, "
          f"learning included); model: sb3:{res.model}")
    for e in res.last_eval:
        print(f"vs {e['opponent']}: win rate {e['win_rate']:.2f}, goal difference {e['goal_diff']:+.2f} "
              f"over {e['matches']} matches")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from policies.training.compare import load_config, run_compare

    try:
        cfg = load_config(args.config, out=args.out)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    paths = run_compare(cfg)
    print(f"wrote {paths['markdown']}, {paths['csv']} and {paths['plot']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cmdash-team", description="CMDash'07 robot soccer: matches, benchmarks.")
    sub = p.add_subparsers(dest="command", required=True)

    m = sub.add_parser("match", help="play one match and write its result as JSON (and a GIF)")
    m.add_argument("--red", required=True, help=f"red team policy ({', '.join(names())}, or sb3:PATH)")
    m.add_argument("--blue", required=True, help="blue team policy")
    m.add_argument("--seed", type=int, default=0, help="env and policy seed (default 0)")
    m.add_argument("--half-duration", type=_positive_float, default=600.0, help="seconds per half (default 600)")
    m.add_argument("--halves", type=int, default=2, help="number of halves (default 2)")
    m.add_argument("--team-size", type=_team_size, default=4, help="robots per team, 1..5 (default 4)")
    m.add_argument("--out", required=True, help="output directory for result.json (and match.gif)")
    m.add_argument("--gif", action="store_true", help="also write an animated GIF of the match")
    m.add_argument("--gif-fps", type=_positive_float, default=8.0, help="GIF frames per second (default 8)")
    m.add_argument("--gif-scale", type=_positive_float, default=50.0, help="GIF pixels per metre (default 50)")
    m.set_defaults(func=_cmd_match)

    v = sub.add_parser("vision-report", help="the report's Figures 1-3 and detector accuracy by distance band")
    v.add_argument("--out", required=True, help="output directory (PNG figures and vision_report.md)")
    v.add_argument("--scenes", type=int, default=200, help="random scenes for the accuracy tables (default 200)")
    v.add_argument("--seed", type=int, default=0, help="seed of the random scenes (default 0)")
    v.set_defaults(func=_cmd_vision_report)

    cc = sub.add_parser("calibrate-camera", help="fit the geometric camera's noise and miss model to the pixel pipeline")
    cc.add_argument("--scenes", type=int, default=300, help="random scenes to measure (default 300)")
    cc.add_argument("--seed", type=int, default=0, help="seed of the random scenes (default 0)")
    cc.add_argument("--out", default=None, help="parameter file (default: the committed envs/soccer/data/geometric_camera.json)")
    cc.set_defaults(func=_cmd_calibrate_camera)

    b = sub.add_parser("bench", help="env steps per second per observation mode, against pistonball")
    b.add_argument("--steps", type=int, default=3000, help="env steps per measurement (default 3000)")
    b.add_argument("--no-pistonball", action="store_true", help="skip the PettingZoo pistonball reference")
    b.add_argument("--stack-steps", type=int, default=None,
                   help="steps of each whole-stack measurement (default: two thirds of --steps, at least 50)")
    b.set_defaults(func=_cmd_bench)

    for cmd, what, func in (
        ("localization-report", "pose error and recovery of sensor resetting, MCL and Augmented MCL",
         _cmd_localization_report),
        ("world-model-report", "robot-model precision, recall, duplicates, position and velocity error; Figure 4",
         _cmd_world_model_report),
    ):
        r = sub.add_parser(cmd, help=f"{what}, over scripted games (JSON, Markdown, PNG)")
        r.add_argument("--seeds", type=_positive_int, default=4, help="games (seeds 0..N-1) per variant (default 4)")
        r.add_argument("--half-duration", type=_positive_float, default=90.0, help="seconds per half (default 90)")
        r.add_argument("--halves", type=_positive_int, default=2, help="halves per game (default 2)")
        if cmd == "localization-report":
            r.add_argument("--no-reentry-hint", action="store_true",
                           help="do not tell a robot put back after a removal where the rules put it")
        if cmd == "world-model-report":
            r.add_argument("--fig4-seeds", type=_positive_int, default=20,
                           help="runs of the Figure 4 scene for its error distribution (default 20)")
        r.add_argument("--policy", choices=names(), default=None,
                       help="scripted policy of both teams (default: cmdash if registered, else chaser)")
        r.add_argument("--out", required=True, help="output directory")
        r.set_defaults(func=func)

    t = sub.add_parser("tournament", help="round-robin between policies: every pair, every seed, both sides; "
                                          "table, ratings with 95 % intervals, plots")
    t.add_argument("--policies", required=True,
                   help=f"comma-separated policy names ({', '.join(names())}); a+b+c+d is a mixed team")
    t.add_argument("--seeds", type=_positive_int, default=4, help="seeds 0..N-1 per pair and side (default 4)")
    t.add_argument("--half-duration", type=_positive_float, default=120.0, help="seconds per half (default 120)")
    t.add_argument("--halves", type=_positive_int, default=2, help="number of halves (default 2)")
    t.add_argument("--team-size", type=_team_size, default=4, help="robots per team, 1..5 (default 4)")
    t.add_argument("--workers", type=_positive_int, default=1, help="matches at a time (default 1)")
    t.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="process: local worker processes; ray: Ray tasks (pip install 'cmdash-team[ray]')")
    t.add_argument("--address", default=None,
                   help="Ray cluster address (HOST:PORT or auto); default starts a local Ray")
    t.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                   help="import MODULE in every worker first (to register extra policies); repeatable")
    t.add_argument("--replays", action="store_true", help="also record every match as a replay under OUT/replays")
    t.add_argument("--bootstrap", type=int, default=1000,
                   help="bootstrap replicates of the rating intervals (default 1000)")
    t.add_argument("--out", required=True, help="output directory (reuse it to resume a stopped tournament)")
    t.set_defaults(func=_cmd_tournament)

    rp = sub.add_parser("replay", help="re-simulate a recorded match bit-exactly and render it")
    rp.add_argument("file", help="replay file (.npz) written by a match or tournament with replays on")
    rp.add_argument("--gif", default=None, metavar="OUT", help="write an animated GIF of the match")
    rp.add_argument("--mp4", default=None, metavar="OUT", help="write an MP4 video of the match (the video extra)")
    rp.add_argument("--robot", default=None,
                    help="highlight this robot (e.g. red_2): its percepts, camera image, beliefs")
    rp.add_argument("--gif-fps", type=_positive_float, default=10.0, help="GIF or MP4 frames per second (default 10)")
    rp.add_argument("--gif-scale", type=_positive_float, default=50.0, help="GIF or MP4 pixels per metre (default 50)")
    rp.add_argument("--no-camera", action="store_true", help="leave out the camera-image panel (faster)")
    rp.add_argument("--trust", action="store_true",
                    help="allow loading pickled env configs stored in the file (only for files you trust)")
    rp.set_defaults(func=_cmd_replay)

    t = sub.add_parser("train", help="train a learned team with stable-baselines3 (needs the train extra)")
    t.add_argument("--algo", choices=("ppo", "a2c", "sac"), default="ppo", help="algorithm (default ppo)")
    t.add_argument("--obs", choices=("belief", "detections", "state"), default="belief", help="observation mode")
    t.add_argument("--action", choices=("motion", "skills"), default="motion", help="action mode (default motion)")
    t.add_argument("--comm-dim", type=int, default=0, help="learned message floats per robot (default 0)")
    t.add_argument("--opponent", default="chaser", help="policy trained against, sb3:PATH, or 'self' (default chaser)")
    t.add_argument("--timesteps", type=int, default=20000, help="SB3 timesteps, one per robot-step (default 20000)")
    t.add_argument("--seed", type=int, default=0, help="seed of the algorithm and every game (default 0)")
    t.add_argument("--out", required=True, help="output directory (logs, checkpoints, model.zip)")
    t.add_argument("--half-duration", type=_positive_float, default=30.0, help="training game half, s (default 30)")
    t.add_argument("--n-envs", type=int, default=1, help="games in parallel (default 1)")
    t.add_argument("--workers", action="store_true", help="run each game in its own worker process")
    t.add_argument("--eval-every", type=int, default=0, help="evaluate and checkpoint every N timesteps (0: at the end)")
    t.add_argument("--eval-opponents", default="chaser", help="comma-separated fixed opponents (default chaser)")
    t.add_argument("--eval-matches", type=int, default=2, help="matches per opponent per evaluation (default 2)")
    t.add_argument("--self-play-every", type=int, default=0, help="with --opponent self: snapshot period, timesteps")
    t.add_argument("--reward", action="append", metavar="TERM=WEIGHT",
                   help="reward weight, repeatable (terms: goal, ball_progress, ball_distance, penalty, kick)")
    t.add_argument("--verbose", action="store_true", help="print SB3's progress table")
    t.set_defaults(func=_cmd_train)

    c = sub.add_parser("compare", help="train a grid of configurations over seeds, plot and tabulate them")
    c.add_argument("config", help="comparison TOML file (see examples/configs/compare_default.toml)")
    c.add_argument("--out", default=None, help="output directory (default: the file's 'out')")
    c.set_defaults(func=_cmd_compare)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
