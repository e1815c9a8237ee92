"""The single-team VecEnv adapter: checkers, episode boundaries, rewards and seeding against the env itself."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from envs import soccer_v0
from envs.soccer.config import RewardConfig
from policies import make
from policies.training.adapter import SingleRobotEnv, TeamEnvConfig, TeamGame, TeamVecEnv, _seed_int

# Short games with a shaping term, so rewards are non-zero on most steps and episodes end quickly.
SHAPED = RewardConfig(ball_distance=-0.1, ball_progress=1.0)


def tiny(**kw) -> TeamEnvConfig:
    base = dict(obs_mode="state", team_size=2, half_duration_s=1.0, rewards=SHAPED, opponent="chaser")
    return TeamEnvConfig(**{**base, **kw})


@pytest.mark.parametrize("action_mode", ["motion", "skills"])
def test_single_robot_view_passes_sb3_and_gymnasium_checkers(action_mode: str) -> None:
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    from envs.soccer import env as soccer_env

    if action_mode not in soccer_env.ACTION_MODES:
        pytest.skip(f"the env has no action_mode={action_mode!r}")
    # Skills against scripted motion robots: the view asks the env for per-team action modes.
    env = SingleRobotEnv(tiny(obs_mode="belief", team_size=2, action_mode=action_mode), robot=1)
    sb3_check(env, warn=True)
    gym_check(env, skip_render_check=True)
    env.close()


def test_single_robot_view_ends_like_a_gymnasium_env() -> None:
    env = SingleRobotEnv(tiny(), robot=0)
    env.reset(seed=3)
    steps, done = 0, False
    while not done:
        _, r, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        done = term or trunc
        assert np.isfinite(r)
    assert term and not trunc and "episode" in info and info["episode"]["l"] == steps
    # No auto-reset inside the gymnasium view: the caller resets.
    assert env.game.env.agents == []
    env.close()


def _manual_episode_seeds(seed: int, n_games: int, game: int, episodes: int) -> list[tuple[int, int]]:
    """(env seed, opponent seed) of each episode, derived exactly as the adapter documents."""
    root = np.random.SeedSequence(seed).spawn(n_games)[game]
    out = []
    for _ in range(episodes):
        env_seq, opp_seq, _, _ = root.spawn(1)[0].spawn(4)
        out.append((_seed_int(env_seq), _seed_int(opp_seq)))
    return out


@pytest.mark.parametrize("learner", ["red", "blue"])
def test_episode_boundaries_and_rewards_match_the_env(learner: str) -> None:
    cfg = tiny(learner=learner)
    vec = TeamVecEnv(cfg, n_envs=2, seed=11)
    vec_obs = vec.reset()
    rng = np.random.default_rng(0)
    k = cfg.team_size
    actions = [rng.uniform(-1, 1, (vec.num_envs, 7)).astype(np.float32) for _ in range(400)]

    # The same two games by hand: the env, the chaser opponent, the same seeds and actions.
    other = "blue" if learner == "red" else "red"
    mine = [f"{learner}_{i}" for i in range(k)]
    for g in range(2):
        seeds = _manual_episode_seeds(11, 2, g, 3)
        env = soccer_v0.parallel_env(obs_mode={learner: "state", other: "detections"}, team_size=k,
                                     half_duration_s=1.0, halves=1, end_on_goal=False, rewards=SHAPED, comm_dim=0)
        opp = make("chaser")
        theirs = [f"{other}_{i}" for i in range(k)]
        opp.bind({a: env.layout(a) for a in theirs}, {a: env.action_space(a) for a in theirs})
        episode = 0
        obs, _ = env.reset(seed=seeds[0][0])
        opp.reset(seed=seeds[0][1])
        np.testing.assert_array_equal(vec_obs[g * k:(g + 1) * k], np.stack([obs[a] for a in mine]))
        vec2 = vec if g == 0 else TeamVecEnv(cfg, n_envs=2, seed=11)
        if g == 1:
            vec2.reset()
        ended_at = []
        for t, act in enumerate(actions):
            v_obs, v_rew, v_done, v_info = vec2.step(act)
            joint = {a: act[g * k + i] for i, a in enumerate(mine)}
            joint.update({a: opp.act(a, obs[a]) for a in theirs})
            obs, rew, term, trunc, _ = env.step(joint)
            sl = slice(g * k, (g + 1) * k)
            np.testing.assert_array_equal(v_rew[sl], np.array([rew[a] for a in mine], dtype=np.float32))
            finished = all(term[a] or trunc[a] for a in mine)
            assert list(v_done[sl]) == [finished] * k, f"step {t}: adapter done {v_done[sl]} vs env {finished}"
            if finished:
                ended_at.append(t)
                for i, a in enumerate(mine):
                    np.testing.assert_array_equal(v_info[g * k + i]["terminal_observation"], obs[a])
                episode += 1
                if episode == len(seeds):
                    break
                obs, _ = env.reset(seed=seeds[episode][0])
                opp.reset(seed=seeds[episode][1])
            np.testing.assert_array_equal(v_obs[sl], np.stack([obs[a] for a in mine]))
        assert len(ended_at) >= 2, "the test should cross at least two episode boundaries"
        if vec2 is not vec:
            vec2.close()
    vec.close()


def test_all_slots_of_a_game_end_together_and_report_the_episode() -> None:
    vec = TeamVecEnv(tiny(team_size=3), n_envs=1, seed=2)
    vec.reset()
    length = 0
    while True:
        _, _, done, infos = vec.step(np.zeros((vec.num_envs, 7), dtype=np.float32))
        length += 1
        if done.any():
            break
    assert done.all()
    for info in infos:
        assert info["episode"]["l"] == length
        assert set(info["episode_terms"]) == set(SHAPED.terms())
        assert info["episode"]["r"] == pytest.approx(sum(info["episode_terms"].values()), abs=1e-4)
        assert info["TimeLimit.truncated"] is False
    vec.close()


def test_same_seed_same_trajectories_and_workers_agree() -> None:
    cfg = tiny(learner="swap")
    rng = np.random.default_rng(1)
    acts = [rng.uniform(-1, 1, (2 * cfg.team_size, 7)).astype(np.float32) for _ in range(120)]

    def run(workers: bool, seed: int) -> tuple[np.ndarray, list[str]]:
        vec = TeamVecEnv(cfg, n_envs=2, seed=seed, workers=workers)
        trace = [vec.reset()]
        colours = []
        for a in acts:
            o, r, _, infos = vec.step(a)
            trace += [o, r[:, None]]
            colours += [i["colour"] for i in infos if "colour" in i]
        vec.close()
        return np.concatenate([t.reshape(len(t), -1) for t in trace], axis=1), colours

    a, ca = run(False, 5)
    b, cb = run(False, 5)
    c, cc = run(True, 5)
    d, _ = run(False, 6)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert ca == cb == cc and ca
    assert not np.array_equal(a, d)


def test_seed_spawns_distinct_games_and_swap_plays_both_colours() -> None:
    vec = TeamVecEnv(tiny(learner="swap"), n_envs=3, seed=0)
    seeds = vec.seed(7)
    assert len(seeds) == vec.num_envs and len({seeds[0], seeds[2], seeds[4]}) == 3
    obs = vec.reset()
    k = 2
    assert not np.array_equal(obs[:k], obs[k:2 * k]) or not np.array_equal(obs[k:2 * k], obs[2 * k:])
    game = TeamGame(tiny(learner="swap"))
    colours = set()
    game.reset(0)
    for _ in range(12):
        game.reset()
        colours.add(game.colour)
    assert colours == {"red", "blue"}
    vec.close()


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="learner"):
        TeamEnvConfig(learner="green")
    with pytest.raises(ValueError, match="env_kwargs"):
        TeamEnvConfig(env_kwargs={"obs_mode": "state"})
    with pytest.raises(ValueError, match="n_envs"):
        TeamVecEnv(tiny(), n_envs=0)
    with pytest.raises(ValueError, match="controlled"):
        TeamGame(tiny(), controlled=[5])
    game = TeamGame(tiny())
    game.reset(0)
    with pytest.raises(ValueError, match="expected 2 actions"):
        game.step(np.zeros((3, 7), dtype=np.float32))


def test_set_opponent_takes_effect_at_the_next_episode() -> None:
    game = TeamGame(tiny())
    game.reset(0)
    game.step(np.zeros((2, 7), dtype=np.float32))
    game.set_opponent("random")
    assert game.opponent.name == "chaser"
    game.step(np.zeros((2, 7), dtype=np.float32))
    game.reset()
    assert game.opponent.name == "random" and game.config.opponent == "random"
    game.step(np.zeros((2, 7), dtype=np.float32))
