"""Train a team with Ray RLlib's multi-agent API: the path when one machine is not enough.

The stable-baselines3 tools (``cmdash-team train`` / ``compare``) run on one machine. RLlib runs
the same env, through the PettingZoo wrapper it ships (``ParallelPettingZooEnv``), with env
runners spread over a Ray cluster. This script trains the red team with one shared PPO policy
(parameter sharing: every red robot maps to the module ``"team"``) against a scripted blue team,
which a thin PettingZoo wrapper plays inside the env, so RLlib only sees the learning robots.

On this machine:

    pip install "ray[rllib]"          # plus this project with the train extra (torch)
    python examples/train_rllib.py --iterations 5 --env-runners 1

On a cluster (install this project, the same version, on every node first):

    ray start --head                              # on the head node
    ray start --address HEAD:6379                 # on every other node
    python examples/train_rllib.py --address auto --env-runners 32 --iterations 200

Each env runner is a Ray actor with its own env copies; ``--envs-per-runner`` vectorizes inside
each runner. RLlib checkpoints go to ``--out``.
"""

import argparse
import os
from pathlib import Path

import numpy as np
from pettingzoo import ParallelEnv

import policies
from envs import soccer_v0
from envs.soccer.config import RewardConfig

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--iterations", type=int, default=5, help="RLlib training iterations")
parser.add_argument("--opponent", default="chaser", help=f"scripted blue team, one of {policies.names()}")
parser.add_argument("--obs", default="state", choices=("belief", "detections", "state"), help="red observation mode")
parser.add_argument("--team-size", type=int, default=4)
parser.add_argument("--half-duration", type=float, default=30.0, help="seconds per training game")
parser.add_argument("--env-runners", type=int, default=0, help="Ray env-runner actors (0: sample in the driver)")
parser.add_argument("--envs-per-runner", type=int, default=1)
parser.add_argument("--batch", type=int, default=2000, help="train batch size (robot-steps) per iteration")
parser.add_argument("--address", default=None, help="Ray cluster address ('auto' on a cluster node)")
parser.add_argument("--out", default="runs/rllib", help="checkpoint directory")
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()
os.environ.setdefault("OMP_NUM_THREADS", "1")


class ScriptedOpponent(ParallelEnv):
    """``soccer_v0`` with the blue team played by a scripted policy: only red robots are agents.

    All red robots end on the same step (the env's contract), so RLlib's ``__all__`` flags are
    exact and there is never a step for a finished robot.
    """

    metadata = {"name": "soccer_scripted_opponent_v0", "is_parallelizable": True}

    def __init__(self, config: dict) -> None:
        self.opponent = policies.make(config.get("opponent", "chaser"))
        k = int(config.get("team_size", 4))
        self.env = soccer_v0.parallel_env(
            team_size=k, obs_mode={"red": config.get("obs_mode", "state"), "blue": self.opponent.obs_mode},
            half_duration_s=float(config.get("half_duration_s", 30.0)), halves=1,
            rewards=RewardConfig(ball_progress=0.5, ball_distance=-0.01))
        self.possible_agents = [f"red_{i}" for i in range(k)]
        self.agents: list[str] = []
        self.blue = [f"blue_{i}" for i in range(k)]
        self.opponent.bind({a: self.env.layout(a) for a in self.blue}, {a: self.env.action_space(a) for a in self.blue})
        # Episode seeds come from one SeedSequence per env copy: RLlib seeds the first reset,
        # later resets draw the next child, so every copy plays its own reproducible episodes.
        self._seq = np.random.SeedSequence(int(config.get("seed", 0)))
        self._obs: dict = {}

    def observation_space(self, agent: str):
        return self.env.observation_space(agent)

    def action_space(self, agent: str):
        return self.env.action_space(agent)

    def reset(self, seed=None, options=None):
        if seed is not None:
            self._seq = np.random.SeedSequence(seed)
        episode = self._seq.spawn(1)[0]
        env_seed, opp_seed = (int(s) for s in episode.generate_state(2))
        obs, _ = self.env.reset(seed=env_seed, options=options)
        self.opponent.reset(seed=opp_seed)
        self._obs = obs
        self.agents = list(self.possible_agents)
        return {a: obs[a] for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        joint = dict(actions)
        joint.update({a: self.opponent.act(a, self._obs[a]) for a in self.blue})
        obs, rew, term, trunc, _ = self.env.step(joint)
        self._obs = obs
        red = self.possible_agents
        if not self.env.agents:
            self.agents = []
        # Infos stay empty: the env's event tuples are for matches, not for RLlib's batches.
        return ({a: obs[a] for a in red}, {a: rew[a] for a in red}, {a: term[a] for a in red},
                {a: trunc[a] for a in red}, {a: {} for a in red})


import ray  # noqa: E402  (after argparse, so --help works without Ray)
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig  # noqa: E402
from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec  # noqa: E402
from ray.rllib.core.rl_module.rl_module import RLModuleSpec  # noqa: E402
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

ray.init(address=args.address, include_dashboard=False, ignore_reinit_error=True,
         num_cpus=None if args.address else max(1, args.env_runners + 1))
env_config = {"opponent": args.opponent, "team_size": args.team_size, "obs_mode": args.obs,
              "half_duration_s": args.half_duration, "seed": args.seed}
register_env("soccer_vs_scripted", lambda cfg: ParallelPettingZooEnv(ScriptedOpponent(cfg)))

config = (
    PPOConfig()
    .environment("soccer_vs_scripted", env_config=env_config)
    .env_runners(num_env_runners=args.env_runners, num_envs_per_env_runner=args.envs_per_runner,
                 num_cpus_per_env_runner=1)
    # Parameter sharing: every red robot is driven by the one module "team".
    .multi_agent(policies={"team"}, policy_mapping_fn=lambda agent_id, *a, **kw: "team")
    .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
        "team": RLModuleSpec(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64]))}))
    .training(train_batch_size_per_learner=args.batch, minibatch_size=min(256, args.batch), num_epochs=4, lr=3e-4)
    .debugging(seed=args.seed)
)
algo = config.build_algo()
for it in range(args.iterations):
    result = algo.train()
    runners = result.get("env_runners", {})
    print(f"iteration {it + 1}: env steps {runners.get('num_env_steps_sampled_lifetime', '?')}, "
          f"episode return (team) {runners.get('episode_return_mean', float('nan'))}")
out = Path(args.out).resolve()
out.mkdir(parents=True, exist_ok=True)
print(f"checkpoint: {algo.save_to_path(str(out))}")
algo.stop()
ray.shutdown()
