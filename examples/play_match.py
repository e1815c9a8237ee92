"""Play one match between two policies with the raw PettingZoo loop, then print the score.

Copy this page to start your own experiments: it builds the env, gives every robot the
observation its policy needs, runs the parallel API loop to the end of the game and reads the
rule events the referee reports each step.

    python examples/play_match.py --red chaser --blue random --half-duration 30
"""

import argparse
from collections import Counter

import numpy as np

import policies
from envs import soccer_v0

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--red", default="chaser", help=f"one of {policies.names()}")
parser.add_argument("--blue", default="random")
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--half-duration", type=float, default=30.0, help="seconds per half")
args = parser.parse_args()

# One policy instance per team; each says which observation mode it reads.
teams = {"red": policies.make(args.red), "blue": policies.make(args.blue)}
env = soccer_v0.parallel_env(
    obs_mode={team: p.obs_mode for team, p in teams.items()},
    half_duration_s=args.half_duration,
)
observations, infos = env.reset(seed=args.seed)


def driver(agent):
    return teams[agent.split("_")[0]]


for team, policy in teams.items():
    mine = [a for a in env.possible_agents if a.startswith(team)]
    policy.bind({a: env.layout(a) for a in mine}, {a: env.action_space(a) for a in mine})
    policy.reset(seed=args.seed)

events = Counter()
returns = dict.fromkeys(env.possible_agents, 0.0)
while env.agents:
    actions = {agent: driver(agent).act(agent, observations[agent]) for agent in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
    for agent, r in rewards.items():
        returns[agent] += r
    # Every agent's info carries the same list of this step's referee events.
    for event in infos[env.possible_agents[0]]["events"] if infos else ():
        events[event["type"]] += 1

truth = env.unwrapped.truth()
print(f"{args.red} (red) {truth.score['red']} - {truth.score['blue']} {args.blue} (blue) after {truth.cycle} steps")
print("events:", dict(sorted(events.items())))
print("return of red_1:", returns["red_1"], " of blue_1:", returns["blue_1"])
print("final observation of red_1, decoded ball block:", np.round(env.layout("red_1").decode(observations["red_1"])["ball"], 3))
