"""Training runs: every algorithm and action mode trains, saves an sb3:PATH policy that plays; determinism."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")
torch.set_num_threads(1)

from envs.soccer import env as soccer_env  # noqa: E402
from envs.soccer.config import RewardConfig  # noqa: E402
from policies import make  # noqa: E402
from policies.arena.match import play_match  # noqa: E402
from policies.learned import SB3Policy, read_metadata  # noqa: E402
from policies.training.evaluate import action_mode_kwargs  # noqa: E402
from policies.training.train import TrainConfig, parse_rewards, train  # noqa: E402

HAS_SKILLS = "skills" in soccer_env.ACTION_MODES
CASES = [("ppo", "motion"), ("a2c", "motion"), ("sac", "motion"), ("ppo", "skills"), ("a2c", "skills")]


def tiny(tmp_path: Path, **kw) -> TrainConfig:
    """A run of a few hundred timesteps on a 2-a-side, 1-second game."""
    base = dict(obs_mode="state", timesteps=256, team_size=2, half_duration_s=1.0, eval_every=128,
                eval_seeds=(1000, 1001), eval_half_duration_s=1.0, rewards=RewardConfig(ball_distance=-0.1),
                out=str(tmp_path / "run"), tensorboard=False,
                algo_kwargs={"ppo": {"n_steps": 32, "batch_size": 64}, "a2c": {"n_steps": 8},
                             "sac": {"learning_starts": 32, "batch_size": 32}}[kw.get("algo", "ppo")])
    return TrainConfig(**{**base, **kw})


@pytest.mark.parametrize("algo,action", CASES)
def test_tiny_run_saves_a_policy_that_plays(tmp_path: Path, algo: str, action: str) -> None:
    if action == "skills" and not HAS_SKILLS:
        pytest.skip("the env has no action_mode='skills' yet")
    res = train(tiny(tmp_path, algo=algo, action_mode=action))
    out = Path(res.out)
    assert res.timesteps >= 256 and Path(res.model).is_file()
    assert len(res.checkpoints) >= 2 and all(Path(c).is_file() for c in res.checkpoints)
    for name in ("progress.csv", "episodes.csv", "eval.csv", "summary.json"):
        assert (out / name).is_file(), name
    meta = read_metadata(res.model)
    assert meta["algo"] == algo and meta["action_mode"] == action and meta["obs_mode"] == "state"
    # Shaping terms are logged apart from the sparse goal reward.
    header = (out / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"reward/goal", "reward/ball_distance", "reward/shaping"} <= set(header)
    eval_rows = (out / "eval.csv").read_text().splitlines()
    assert eval_rows[0].startswith("timesteps,opponent") and len(eval_rows) >= 3
    assert res.steps_per_second > 0 and res.last_eval[0]["opponent"] == "chaser"

    for path in (res.model, res.checkpoints[0]):
        policy = make(f"sb3:{path}")
        assert isinstance(policy, SB3Policy) and policy.obs_mode == "state"
        # A skills model against the motion-driven random team: one action mode per team.
        kw = action_mode_kwargs(action, "motion", mine_red=True)
        result = play_match(policy, "random", seed=4, team_size=2, half_duration_s=1.0, halves=1, **kw)
        assert result.cycles > 0 and set(result.score) == {"red", "blue"}


def _weights(path: str) -> dict[str, np.ndarray]:
    return {k: v.numpy().copy() for k, v in SB3Policy(path).model.policy.state_dict().items()}


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_same_seed_gives_identical_weights(tmp_path: Path, algo: str) -> None:
    cfg = tiny(tmp_path, algo=algo, obs_mode="detections", eval_every=0, learner="swap")
    a = train(replace(cfg, out=str(tmp_path / "a")))
    b = train(replace(cfg, out=str(tmp_path / "b")))
    c = train(replace(cfg, out=str(tmp_path / "c"), seed=1))
    wa, wb, wc = _weights(a.model), _weights(b.model), _weights(c.model)
    assert wa.keys() == wb.keys()
    for k in wa:
        np.testing.assert_array_equal(wa[k], wb[k], err_msg=k)
    assert any(not np.array_equal(wa[k], wc[k]) for k in wa)
    assert (tmp_path / "a" / "episodes.csv").read_text() == (tmp_path / "b" / "episodes.csv").read_text()


def test_learned_policy_refuses_other_spaces_and_bad_paths(tmp_path: Path) -> None:
    res = train(tiny(tmp_path, timesteps=64, eval_every=0, eval_opponents=("random",)))
    with pytest.raises(ValueError, match=r"action space|observes"):
        play_match(f"sb3:{res.model}", "still", seed=0, team_size=2, half_duration_s=1.0, comm_dim=4)
    with pytest.raises(ValueError, match="no saved model"):
        make(f"sb3:{tmp_path / 'missing.zip'}")
    (tmp_path / "junk.zip").write_text("not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model"):
        make(f"sb3:{tmp_path / 'junk.zip'}")
    with pytest.raises(ValueError, match="sb3:PATH"):
        make("sb3:")


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="SAC needs a continuous"):
        TrainConfig(algo="sac", action_mode="skills")
    with pytest.raises(ValueError, match="unknown algo"):
        TrainConfig(algo="dqn")
    with pytest.raises(ValueError, match="self_play_every"):
        TrainConfig(opponent="self")
    assert parse_rewards(["ball_distance=-0.5", "kick=0.1"]) == RewardConfig(ball_distance=-0.5, kick=0.1)
    with pytest.raises(ValueError, match="unknown reward term"):
        parse_rewards(["speed=1"])
    with pytest.raises(ValueError, match="NAME=WEIGHT"):
        parse_rewards(["goal"])


def test_self_play_swaps_in_snapshots(tmp_path: Path) -> None:
    res = train(tiny(tmp_path, opponent="self", self_play_every=64, self_play_start="random", eval_every=64,
                     timesteps=192))
    summary = json.loads((Path(res.out) / "summary.json").read_text())
    assert summary["config"]["opponent"] == "self" and len(res.checkpoints) >= 3


def test_cli_train(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from policies.cli import main

    out = tmp_path / "cli"
    rc = main(["train", "--algo", "a2c", "--obs", "state", "--timesteps", "64", "--half-duration", "1",
               "--seed", "3", "--out", str(out), "--reward", "ball_distance=-0.1", "--eval-opponents", "random",
               "--eval-matches", "1"])
    assert rc == 0 and (out / "model.zip").is_file()
    assert "sb3:" in capsys.readouterr().out
    assert main(["train", "--algo", "sac", "--action", "skills", "--out", str(out)]) == 2


def test_evaluate_alternates_colours_and_counts_consistently() -> None:
    from policies.training.evaluate import evaluate, mean_ci

    res = evaluate("chaser", "still", (7, 8, 9), team_size=2, half_duration_s=2.0, halves=1)
    assert res.matches == 3 == res.wins + res.draws + res.losses
    assert res.goal_diff == pytest.approx((res.goals_for - res.goals_against) / 3)
    assert res.win_rate == res.wins / 3
    assert mean_ci([1.0, 1.0]) == (1.0, 0.0) and mean_ci([2.0])[0] == 2.0
    assert action_mode_kwargs("motion", "motion", True) == {}
    assert action_mode_kwargs("skills", "motion", False) == {"action_mode": {"red": "motion", "blue": "skills"}}
