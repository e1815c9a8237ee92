"""Train a grid of learned teams over several seeds and compare them fairly, with error bars.

Does the observation mode (belief vs detections vs state), learned communication (comm_dim 0
vs 8) or the skills action help a team trained with PPO against the chaser? This script reads
a comparison file, trains every configuration with every seed (stable-baselines3, one shared
policy for the four robots of the learning team), evaluates every final model against the
same seeded matches with cmdash, chaser and random, and writes:

    OUT/results.md, OUT/results.csv   mean over seeds +- 95 % interval per configuration
    OUT/runs.csv                      one row per (configuration, seed)
    OUT/curves.png                    learning curves with 95 % bands across seeds
    OUT/runs/<variant>/seed_<s>/      each run's TensorBoard and CSV logs, checkpoints, model.zip

    python examples/compare_training.py --config examples/configs/compare_default.toml
    python examples/compare_training.py --timesteps 2000 --half-duration 5 --out runs/compare_quick

Every trained model is a policy: policies.make("sb3:OUT/runs/<variant>/seed_0/model.zip").
Needs the train extra: pip install -e ".[train]".
"""

import argparse
import os
from pathlib import Path

# One thread per process: the runs themselves are the parallelism (set before torch loads).
os.environ.setdefault("OMP_NUM_THREADS", "1")

from policies.training.compare import load_config, run_compare

HERE = Path(__file__).resolve().parent
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--config", default=str(HERE / "configs" / "compare_default.toml"), help="comparison TOML file")
parser.add_argument("--out", default=None, help="output directory (default: the config's)")
parser.add_argument("--timesteps", type=int, default=None, help="override the timesteps of every run")
parser.add_argument("--seeds", type=int, default=None, help="use seeds 0..N-1 instead of the config's")
parser.add_argument("--half-duration", type=float, default=None,
                    help="override the half length (s) of training and evaluation games")
parser.add_argument("--matches", type=int, default=None, help="override the final-evaluation seeds per opponent")
parser.add_argument("--parallel", type=int, default=None, help="override the runs at once")
args = parser.parse_args()

cfg = load_config(args.config, out=args.out)

# Quick variants of the same comparison: shrink the budget, keep the design.
if args.timesteps is not None:
    cfg.train["timesteps"] = args.timesteps
    cfg.train["eval_every"] = max(1, args.timesteps // 4)
if args.seeds is not None:
    cfg.seeds = tuple(range(args.seeds))
if args.half_duration is not None:
    cfg.train["half_duration_s"] = cfg.train["eval_half_duration_s"] = args.half_duration
    cfg.eval_half_duration_s = args.half_duration
if args.matches is not None:
    cfg.matches = args.matches
if args.parallel is not None:
    cfg.parallel = args.parallel

print(f"{len(cfg.variants())} variants x {len(cfg.seeds)} seeds, {cfg.train.get('timesteps')} timesteps each")
paths = run_compare(cfg)
print(Path(paths["markdown"]).read_text())
print(f"plot: {paths['plot']}")
