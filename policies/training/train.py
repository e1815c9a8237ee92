"""Train a learned team with stable-baselines3 (``cmdash-team train``).

One run: build a :class:`~policies.training.adapter.TeamVecEnv` (one shared policy for all the
learning team's robots), train PPO, A2C or SAC on it, and write to ``out``:

* ``progress.csv`` and ``tb/`` (TensorBoard): SB3's own logs, plus ``reward/<term>`` (each
  reward term's mean per-robot episode sum, the sparse ``goal`` term apart from the shaping
  terms), ``reward/shaping`` and ``rollout/goal_diff``.
* ``episodes.csv``: one row per finished training episode per game (timesteps, colour, goals
  for and against, the return and every reward term).
* ``eval.csv``: every ``eval_every`` timesteps, matches against each fixed opponent on fixed
  seeds (win rate, points rate, goal difference with its 95 % interval).
* ``checkpoints/step_<N>.zip`` and ``model.zip``: SB3 models with the training metadata, each
  loadable as a policy with ``policies.make("sb3:PATH")``.
* ``summary.json``: configuration, timings (robot-steps and env steps per second, learning
  included) and the last evaluation.

"Timesteps" are SB3's: one per learning robot per env step, so a 4-robot team counts four per
env step.
"""

from __future__ import annotations

import csv
import json
import os
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from envs.soccer.config import RewardConfig
from policies.learned import PREFIX, SB3Policy, write_metadata
from policies.training.adapter import TeamEnvConfig, TeamVecEnv
from policies.training.evaluate import evaluate

ALGOS = ("ppo", "a2c", "sac")
#: Per-algorithm defaults sized for short soccer episodes and small batches on a CPU; anything
#: in ``TrainConfig.algo_kwargs`` overrides them.
ALGO_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 256, "batch_size": 256, "n_epochs": 4, "learning_rate": 3e-4, "ent_coef": 0.0},
    "a2c": {"n_steps": 16, "learning_rate": 7e-4},
    "sac": {"learning_starts": 200, "buffer_size": 100_000, "batch_size": 128, "train_freq": 4, "gradient_steps": 1},
}

#: SB3 ``log_interval`` per algorithm: rollouts for PPO and A2C (A2C's are short), episodes for SAC.
LOG_INTERVAL = {"ppo": 1, "a2c": 20, "sac": 1}


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    Attributes:
        algo: ``"ppo"``, ``"a2c"`` or ``"sac"`` (SAC needs a continuous, i.e. ``motion``, action).
        obs_mode: Observation mode of the learning team.
        action_mode: ``"motion"`` or ``"skills"``.
        comm_dim: Learned message floats per robot.
        opponent: Policy name of the team trained against (``"sb3:PATH"`` for a frozen snapshot).
        timesteps: SB3 timesteps to train (robot-steps; see the module docstring).
        seed: Seed of the algorithm, torch and every game.
        out: Output directory.
        team_size: Robots per team.
        half_duration_s: Length of a training game's half (s).
        halves: Halves per training game.
        end_on_goal: End a training episode at the first goal.
        learner: Colour of the learning team: ``"red"``, ``"blue"`` or ``"swap"`` (per episode).
        rewards: Goal reward and shaping weights (each term is logged on its own).
        n_envs: Number of games (each gives ``team_size`` slots).
        workers: Run each game in a spawned worker process.
        eval_every: Evaluate and checkpoint every this many timesteps (0: only at the end).
        eval_opponents: Fixed opponents of the periodic evaluation.
        eval_seeds: Match seeds of every evaluation (the same for every checkpoint and run).
        eval_half_duration_s: Half length of evaluation matches (s; one half).
        self_play_every: With ``opponent="self"``, replace the opponent by the latest checkpoint
            every this many timesteps (the first opponent is ``self_play_start``).
        self_play_start: First opponent of a self-play run.
        algo_kwargs: Overrides of :data:`ALGO_DEFAULTS` (SB3 constructor arguments).
        net_arch: Hidden layer sizes of the policy (and value) network.
        tensorboard: Also write TensorBoard logs.
        verbose: Print SB3's progress table.
    """

    algo: str = "ppo"
    obs_mode: str = "belief"
    action_mode: str = "motion"
    comm_dim: int = 0
    opponent: str = "chaser"
    timesteps: int = 20_000
    seed: int = 0
    out: str = "runs/train"
    team_size: int = 4
    half_duration_s: float = 30.0
    halves: int = 1
    end_on_goal: bool = False
    learner: str = "swap"
    rewards: RewardConfig = RewardConfig()
    n_envs: int = 1
    workers: bool = False
    eval_every: int = 0
    eval_opponents: tuple[str, ...] = ("chaser",)
    eval_seeds: tuple[int, ...] = (1000, 1001)
    eval_half_duration_s: float = 30.0
    self_play_every: int = 0
    self_play_start: str = "chaser"
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    net_arch: tuple[int, ...] = (64, 64)
    tensorboard: bool = True
    verbose: int = 0

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown algo {self.algo!r}; choose one of {ALGOS}")
        if self.algo == "sac" and self.action_mode != "motion":
            raise ValueError("SAC needs a continuous action space: use action_mode='motion' (or PPO/A2C for skills)")
        if not isinstance(self.timesteps, int) or self.timesteps < 1:
            raise ValueError(f"timesteps must be a positive integer, got {self.timesteps!r}")
        if self.opponent == "self" and self.self_play_every <= 0:
            raise ValueError("opponent='self' needs self_play_every > 0")

    def env_config(self) -> TeamEnvConfig:
        """The game every slot plays."""
        return TeamEnvConfig(obs_mode=self.obs_mode, action_mode=self.action_mode, comm_dim=self.comm_dim,
                             team_size=self.team_size, half_duration_s=self.half_duration_s, halves=self.halves,
                             end_on_goal=self.end_on_goal, rewards=self.rewards, learner=self.learner,
                             opponent=self.self_play_start if self.opponent == "self" else self.opponent)

    def eval_env_kwargs(self) -> dict[str, Any]:
        """``play_match`` arguments of the evaluation matches: one half, the run's ``comm_dim``.

        The action mode is not here: it depends on both teams (see
        :func:`policies.training.evaluate.action_mode_kwargs`).
        """
        return dict(team_size=self.team_size, comm_dim=self.comm_dim, half_duration_s=self.eval_half_duration_s,
                    halves=1)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["rewards"] = asdict(self.rewards)
        return d


@dataclass
class TrainResult:
    """What a run produced.

    Attributes:
        out: Output directory.
        model: Path of the final model (use ``"sb3:" + model`` as a policy name).
        checkpoints: Paths of the periodic checkpoints.
        timesteps: SB3 timesteps trained.
        wall_time: Seconds of the whole run (evaluations included).
        train_time: Seconds spent in SB3's ``learn`` minus evaluation time.
        steps_per_second: Robot-steps (SB3 timesteps) per second of ``train_time``, learning included.
        env_steps_per_second: Env (game) steps per second of ``train_time``, learning included.
        last_eval: The last evaluation, one dict per opponent.
    """

    out: str
    model: str
    checkpoints: list[str]
    timesteps: int
    wall_time: float
    train_time: float
    steps_per_second: float
    env_steps_per_second: float
    last_eval: list[dict[str, Any]]


def _metadata(cfg: TrainConfig, timesteps: int) -> dict[str, Any]:
    return {"algo": cfg.algo, "obs_mode": cfg.obs_mode, "action_mode": cfg.action_mode, "comm_dim": cfg.comm_dim,
            "team_size": cfg.team_size, "seed": cfg.seed, "timesteps": timesteps, "opponent": cfg.opponent,
            "rewards": asdict(cfg.rewards)}


def save_model(model: Any, path: Path, cfg: TrainConfig, timesteps: int) -> Path:
    """Save an SB3 model with the metadata that makes it an ``sb3:PATH`` policy."""
    path.parent.mkdir(parents=True, exist_ok=True)
    model.save(str(path))
    write_metadata(path, _metadata(cfg, timesteps))
    return path


def _callbacks(cfg: TrainConfig, out: Path, clock: dict[str, float]) -> Any:
    """The run's SB3 callbacks (built here because their base class needs stable-baselines3)."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    terms = cfg.rewards.terms()

    class EpisodeLog(BaseCallback):
        """Per-episode rows in ``episodes.csv`` and reward terms in SB3's logger."""

        def _on_training_start(self) -> None:
            self.file = open(out / "episodes.csv", "w", newline="")
            self.writer = csv.writer(self.file)
            self.writer.writerow(["timesteps", "game", "colour", "goals_for", "goals_against", "length", "return",
                                  *terms])

        def _on_step(self) -> bool:
            infos = self.locals["infos"]
            slots = self.training_env.slots
            for g in range(len(infos) // slots):
                block = infos[g * slots:(g + 1) * slots]
                if "episode" not in block[0]:
                    continue
                # Team means: all robots of a game share the goal reward; shaping terms differ.
                ret = float(np.mean([i["episode"]["r"] for i in block]))
                means = {t: float(np.mean([i["episode_terms"][t] for i in block])) for t in terms}
                first = block[0]
                self.writer.writerow([self.num_timesteps, g, first["colour"], first["goals_for"],
                                      first["goals_against"], first["episode"]["l"], round(ret, 6),
                                      *(round(means[t], 6) for t in terms)])
                for t in terms:
                    self.logger.record_mean(f"reward/{t}", means[t])
                self.logger.record_mean("reward/shaping", ret - means["goal"])
                self.logger.record_mean("rollout/goal_diff", first["goals_for"] - first["goals_against"])
            return True

        def _on_training_end(self) -> None:
            self.file.close()

    class PeriodicEval(BaseCallback):
        """Checkpoint and evaluate every ``eval_every`` timesteps; self-play opponent updates."""

        def _on_training_start(self) -> None:
            self.next_eval = cfg.eval_every or None
            self.next_swap = cfg.self_play_every if cfg.opponent == "self" else None
            self.checkpoints: list[str] = []
            self.last: list[dict[str, Any]] = []
            new = not (out / "eval.csv").exists()
            self.file = open(out / "eval.csv", "a", newline="")
            self.writer = csv.writer(self.file)
            if new:
                self.writer.writerow(["timesteps", "opponent", "matches", "wins", "draws", "losses", "win_rate",
                                      "points_rate", "goals_for", "goals_against", "goal_diff", "goal_diff_ci"])

        def checkpoint(self) -> Path:
            path = out / "checkpoints" / f"step_{self.num_timesteps}.zip"
            save_model(self.model, path, cfg, self.num_timesteps)
            self.checkpoints.append(str(path))
            return path

        def run_eval(self, path: Path) -> None:
            t0 = time.perf_counter()
            policy = SB3Policy(path)
            self.last = []
            for opp in cfg.eval_opponents:
                res = evaluate(policy, opp, cfg.eval_seeds, **cfg.eval_env_kwargs())
                d = res.to_dict()
                self.last.append(d)
                self.writer.writerow([self.num_timesteps, opp, d["matches"], d["wins"], d["draws"], d["losses"],
                                      d["win_rate"], d["points_rate"], d["goals_for"], d["goals_against"],
                                      d["goal_diff"], d["goal_diff_ci"]])
                self.logger.record(f"eval/{opp}/win_rate", d["win_rate"])
                self.logger.record(f"eval/{opp}/goal_diff", d["goal_diff"])
            self.file.flush()
            clock["eval"] += time.perf_counter() - t0

        def _on_step(self) -> bool:
            if self.next_eval is not None and self.num_timesteps >= self.next_eval:
                self.next_eval += cfg.eval_every
                self.run_eval(self.checkpoint())
            if self.next_swap is not None and self.num_timesteps >= self.next_swap:
                self.next_swap += cfg.self_play_every
                path = self.checkpoints[-1] if self.checkpoints else str(self.checkpoint())
                self.training_env.set_opponent(PREFIX + path)
            return True

    return EpisodeLog(), PeriodicEval(), CallbackList


def build_model(cfg: TrainConfig, env: TeamVecEnv, out: Path) -> Any:
    """The SB3 algorithm for ``cfg`` on ``env``, seeded, logging to ``out``."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.logger import configure

    cls = {"ppo": sb3.PPO, "a2c": sb3.A2C, "sac": sb3.SAC}[cfg.algo]
    kwargs = {**ALGO_DEFAULTS[cfg.algo], **cfg.algo_kwargs}
    if cfg.algo == "ppo":
        # PPO needs its minibatch to divide the rollout; shrink it for tiny runs rather than fail.
        rollout = kwargs["n_steps"] * env.num_envs
        kwargs["batch_size"] = min(kwargs["batch_size"], rollout)
    model = cls("MlpPolicy", env, seed=cfg.seed, device="cpu", verbose=cfg.verbose,
                policy_kwargs={"net_arch": list(cfg.net_arch)}, **kwargs)
    formats = ["csv"] + (["tensorboard"] if cfg.tensorboard else []) + (["stdout"] if cfg.verbose else [])
    model.set_logger(configure(str(out), formats))
    return model


def train(cfg: TrainConfig) -> TrainResult:
    """Run one training configuration end to end (see the module docstring for what it writes)."""
    import torch

    # One torch thread: the machine's cores are for the env workers and for parallel runs.
    torch.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval.csv").unlink(missing_ok=True)
    t_start = time.perf_counter()
    env = TeamVecEnv(cfg.env_config(), n_envs=cfg.n_envs, seed=cfg.seed, workers=cfg.workers)
    clock = {"eval": 0.0}
    try:
        model = build_model(cfg, env, out)
        episodes, periodic, callback_list = _callbacks(cfg, out, clock)
        t0 = time.perf_counter()
        model.learn(total_timesteps=cfg.timesteps, callback=callback_list([episodes, periodic]),
                    log_interval=LOG_INTERVAL[cfg.algo], progress_bar=False)
        learn_time = time.perf_counter() - t0 - clock["eval"]
        final = save_model(model, out / "model.zip", cfg, model.num_timesteps)
        # The final evaluation always runs (on the final model), so every run ends with one row.
        periodic.run_eval(final)
        # Write what the last partial logging interval and the final evaluation recorded.
        model.logger.dump(model.num_timesteps)
        timesteps = int(model.num_timesteps)
    finally:
        env.close()
        if "periodic" in locals() and hasattr(periodic, "file"):
            periodic.file.close()
    sps = timesteps / learn_time if learn_time > 0 else float("nan")
    result = TrainResult(out=str(out), model=str(final), checkpoints=periodic.checkpoints, timesteps=timesteps,
                         wall_time=round(time.perf_counter() - t_start, 3), train_time=round(learn_time, 3),
                         steps_per_second=round(sps, 2), env_steps_per_second=round(sps / cfg.team_size, 2),
                         last_eval=periodic.last)
    (out / "summary.json").write_text(json.dumps({"config": cfg.to_dict(), "result": asdict(result)}, indent=1,
                                                 default=str))
    return result


def parse_rewards(items: Sequence[str] | dict[str, float] | None) -> RewardConfig:
    """A RewardConfig from ``NAME=WEIGHT`` strings or a mapping (unknown names are refused)."""
    known = {f.name for f in fields(RewardConfig)}
    if items is None:
        return RewardConfig()
    pairs: dict[str, float] = {}
    if isinstance(items, dict):
        pairs = {str(k): float(v) for k, v in items.items()}
    else:
        for it in items:
            name, sep, value = it.partition("=")
            if not sep:
                raise ValueError(f"reward term must be NAME=WEIGHT, got {it!r}")
            try:
                pairs[name.strip()] = float(value)
            except ValueError:
                raise ValueError(f"reward weight of {name!r} is not a number: {value!r}") from None
    bad = sorted(set(pairs) - known)
    if bad:
        raise ValueError(f"unknown reward term(s) {bad}; known: {sorted(known)}")
    return replace(RewardConfig(), **pairs)
