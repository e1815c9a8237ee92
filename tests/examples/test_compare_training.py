"""The training-comparison example and ``cmdash-team compare`` run end to end on a tiny grid."""

import csv
import os
import pathlib
import subprocess
import sys

import pytest

pytest.importorskip("stable_baselines3")

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _has_skills() -> bool:
    from envs.soccer import env as soccer_env

    return "skills" in soccer_env.ACTION_MODES

TINY = """
out = "{out}"
seeds = [0, 1, 2]
parallel = 1
design = "one_at_a_time"

[baseline]
obs_mode = "state"
comm_dim = 0
action_mode = "motion"

[grid]
obs_mode = ["state", "detections"]
action_mode = ["motion", "skills"]

[train]
algo = "a2c"
timesteps = 96
team_size = 2
half_duration_s = 1.0
eval_every = 48
eval_opponents = ["random"]
eval_seeds = [1000]
eval_half_duration_s = 1.0
tensorboard = false

[train.algo_kwargs]
n_steps = 4

[rewards]
ball_distance = -0.1

[final_eval]
opponents = ["random", "chaser", "no_such_policy"]
matches = 1
half_duration_s = 1.0
"""


def _check_outputs(out: pathlib.Path, seeds: int = 3, matches: int = 2) -> None:
    md = (out / "results.md").read_text()
    assert f"| state-comm0-motion | {seeds} |" in md and f"| detections-comm0-motion | {seeds} |" in md
    assert "vs random" in md and "vs chaser" in md and "no_such_policy" not in md
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    by = {r["variant"]: r for r in rows}
    assert {"state-comm0-motion", "detections-comm0-motion", "state-comm0-skills"} <= set(by)
    # The skills variant runs once the env offers it; before that it is listed as unavailable.
    trained = ["state-comm0-motion", "detections-comm0-motion"] + (["state-comm0-skills"] if _has_skills() else [])
    assert (by["state-comm0-skills"]["seeds"] == str(seeds)) == _has_skills()
    for v in trained:
        assert 0.0 <= float(by[v]["random_win_rate"]) <= 1.0
        assert by[v]["seeds"] == str(seeds)
    with open(out / "runs.csv") as f:
        assert len(list(csv.DictReader(f))) == len(trained) * seeds
    # Every model, 2 opponents, every match seed from both sides.
    assert len((out / "final_matches.jsonl").read_text().splitlines()) == len(trained) * seeds * 2 * matches * 2
    png = (out / "curves.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    for v in trained:
        for s in range(seeds):
            assert (out / "runs" / v / f"seed_{s}" / "model.zip").is_file()


def test_compare_command_tiny_grid(tmp_path: pathlib.Path) -> None:
    from policies.cli import main

    out = tmp_path / "cmp"
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY.format(out=out).replace("matches = 1", "matches = 2"))
    assert main(["compare", str(cfg)]) == 0
    _check_outputs(out)
    # A rerun reuses the finished runs and matches (nothing is retrained or replayed).
    stamp = (out / "runs" / "state-comm0-motion" / "seed_0" / "model.zip").stat().st_mtime_ns
    table = (out / "results.csv").read_text()
    assert main(["compare", str(cfg)]) == 0
    assert (out / "runs" / "state-comm0-motion" / "seed_0" / "model.zip").stat().st_mtime_ns == stamp
    assert (out / "results.csv").read_text() == table
    _check_outputs(out)


def test_compare_rejects_bad_configs(tmp_path: pathlib.Path) -> None:
    from policies.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.format(out=tmp_path / "x") + "\n[extra]\nx = 1\n")
    assert main(["compare", str(bad)]) == 2
    bad.write_text(TINY.format(out=tmp_path / "x").replace('algo = "a2c"', 'algo = "a2c"\nspeed = 3'))
    assert main(["compare", str(bad)]) == 2
    assert not (tmp_path / "x").exists()


def test_compare_training_example_runs(tmp_path: pathlib.Path) -> None:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY.format(out=tmp_path / "unused"))
    out = tmp_path / "example"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, str(ROOT / "examples" / "compare_training.py"), "--config", str(cfg),
                          "--out", str(out), "--matches", "1", "--timesteps", "64", "--seeds", "1"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600, env=env)
    assert run.returncode == 0, run.stderr
    assert "state-comm0-motion" in run.stdout and "plot:" in run.stdout
    _check_outputs(out, seeds=1, matches=1)


def test_default_config_loads() -> None:
    from policies.training.compare import load_config

    cfg = load_config(ROOT / "examples" / "configs" / "compare_default.toml")
    labels = [v.label for v in cfg.variants()]
    assert labels == ["belief-comm0-motion", "detections-comm0-motion", "state-comm0-motion",
                      "belief-comm8-motion", "belief-comm0-skills"]
    assert len(cfg.seeds) >= 3 and set(cfg.opponents) == {"cmdash", "chaser", "random"}


def test_rllib_example_smoke(tmp_path: pathlib.Path) -> None:
    # Only where Ray RLlib imports (ray[rllib] installed with its dependencies).
    pytest.importorskip("ray.rllib.algorithms.ppo")
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = subprocess.run([sys.executable, str(ROOT / "examples" / "train_rllib.py"), "--iterations", "1",
                          "--team-size", "2", "--half-duration", "1", "--batch", "200", "--out", str(tmp_path / "rl")],
                         capture_output=True, text=True, cwd=ROOT, timeout=600, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "iteration 1:" in run.stdout and "checkpoint:" in run.stdout
