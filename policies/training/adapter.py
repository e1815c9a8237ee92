"""``soccer_v0`` as a single-team stable-baselines3 ``VecEnv`` (parameter sharing).

One shared policy drives every robot of the learning team: each learning robot is one slot of
the ``VecEnv``, so an env of four robots a side gives four slots. The other team (and, in the
single-robot view, the learner's own teammates) is driven by any policy from
:func:`policies.make`, including ``"sb3:PATH"`` for a frozen earlier snapshot (self-play).

Episode boundaries follow the env's: all robots of a game terminate (or truncate) on the same
step, so all slots of one game are done together, get their ``terminal_observation`` in
``infos``, and the game is reset at once. No slot is ever stepped in a finished game.

Seeding: :meth:`TeamVecEnv.seed` turns one integer into a :class:`numpy.random.SeedSequence`
and spawns one child per game; each game spawns one grandchild per episode, from which the env
seed, the opponent's seed and (with ``learner="swap"``) the learning team's colour are drawn.
The same seed therefore gives the same episodes in one process, in worker processes, and for
any number of workers.

Parts:
    * :class:`TeamEnvConfig`: everything that determines one game (picklable, for workers).
    * :class:`TeamGame`: one ``soccer_v0`` game seen from the learning team (the per-process core).
    * :class:`TeamVecEnv`: the ``VecEnv`` over several games, in this process or in spawned workers.
    * :class:`SingleRobotEnv`: a ``gymnasium.Env`` for one learning robot (others scripted), for
      the environment checkers and for single-agent tools.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from envs import soccer_v0
from envs.soccer.config import RewardConfig
from policies.base import Policy
from policies.registry import make

try:  # The adapter is a VecEnv only when stable-baselines3 is installed; the game core is not.
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError:  # pragma: no cover - exercised only without the train extra
    VecEnv = object  # type: ignore[assignment,misc]

TEAMS = ("red", "blue")
LEARNER_CHOICES = ("red", "blue", "swap")


@dataclass(frozen=True)
class TeamEnvConfig:
    """One training game: the env's arguments, the learning team and who plays the others.

    Attributes:
        obs_mode: Observation mode of the learning robots (``belief``, ``detections``, ``state``).
        action_mode: Action mode of the learning robots (``motion``; ``skills`` once the env has it).
        comm_dim: Learned message floats per robot (appended to the motion action).
        team_size: Robots per team (1..5).
        half_duration_s: Length of a half (s); training games are much shorter than real ones.
        halves: Number of halves.
        end_on_goal: End the episode at the first goal.
        max_cycles: Truncate after this many steps (``None``: the env's default).
        rewards: Goal reward and shaping weights (``envs.soccer.config.RewardConfig``).
        learner: Colour of the learning team: ``"red"``, ``"blue"`` or ``"swap"`` (drawn per
            episode from the episode's seed, so both attack directions are learned).
        opponent: Policy name for the other team (any :func:`policies.make` name, or ``"sb3:PATH"``).
        teammates: Policy name for learning-team robots the learner does not drive (only the
            single-robot view leaves some undriven).
        env_kwargs: Further ``soccer_v0.parallel_env`` keyword arguments (e.g. ``vision``).
    """

    obs_mode: str = "belief"
    action_mode: str = "motion"
    comm_dim: int = 0
    team_size: int = 4
    half_duration_s: float = 30.0
    halves: int = 1
    end_on_goal: bool = False
    max_cycles: int | None = None
    rewards: RewardConfig = RewardConfig()
    learner: str = "red"
    opponent: str = "chaser"
    teammates: str = "chaser"
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.learner not in LEARNER_CHOICES:
            raise ValueError(f"learner must be one of {LEARNER_CHOICES}, got {self.learner!r}")
        for key in ("obs_mode", "action_mode", "team_size", "comm_dim"):
            if key in self.env_kwargs:
                raise ValueError(f"pass {key} as a TeamEnvConfig field, not in env_kwargs")

    def env_arguments(self) -> dict[str, Any]:
        """``soccer_v0.parallel_env`` keyword arguments shared by every game (no obs/action modes)."""
        kw: dict[str, Any] = dict(team_size=self.team_size, comm_dim=self.comm_dim,
                                  half_duration_s=self.half_duration_s, halves=self.halves,
                                  end_on_goal=self.end_on_goal, rewards=self.rewards, **self.env_kwargs)
        if self.max_cycles is not None:
            kw["max_cycles"] = self.max_cycles
        return kw


def _seed_int(seq: np.random.SeedSequence) -> int:
    """A 32-bit integer seed drawn from ``seq`` (env and policy ``reset`` take integers)."""
    return int(seq.generate_state(1, dtype=np.uint32)[0])


class TeamGame:
    """One ``soccer_v0`` game seen from the learning team.

    Args:
        config: The game.
        controlled: Indices (0..team_size-1) of the learning team's robots the learner drives;
            ``None`` means all of them. The others are driven by ``config.teammates``.
    """

    #: Training games are never rendered (SB3's VecEnv asks).
    render_mode = None

    def __init__(self, config: TeamEnvConfig, controlled: Sequence[int] | None = None) -> None:
        self.config = config
        k = config.team_size
        self.controlled = list(range(k)) if controlled is None else [int(i) for i in controlled]
        if not self.controlled or any(not 0 <= i < k for i in self.controlled) or len(set(self.controlled)) != len(
                self.controlled):
            raise ValueError(f"controlled must be distinct robot indices in 0..{k - 1}, got {controlled!r}")
        self.n_slots = len(self.controlled)
        self.opponent: Policy = make(config.opponent)
        self._next_opponent: Policy | None = None
        self.teammates: Policy | None = make(config.teammates) if self.n_slots < k else None
        self._envs: dict[str, soccer_v0.SoccerEnv] = {}
        self._seq: np.random.SeedSequence | None = None
        self.colour = "blue" if config.learner == "blue" else "red"
        env = self._env(self.colour)
        probe = f"{self.colour}_{self.controlled[0]}"
        self.observation_space: spaces.Space = env.observation_space(probe)
        self.action_space: spaces.Space = env.action_space(probe)
        self.env: soccer_v0.SoccerEnv = env
        #: Reset a finished game inside :meth:`step` (the VecEnv contract); the single-robot
        #: gymnasium view turns it off and lets its caller reset.
        self.auto_reset = True
        self._obs: dict[str, np.ndarray] = {}
        self._new_episode_stats()

    # -- envs ---------------------------------------------------------------------------------------
    def _env(self, colour: str) -> soccer_v0.SoccerEnv:
        """The env with the learning team in ``colour`` (built once per colour, then reused)."""
        if colour not in self._envs:
            cfg = self.config
            other = TEAMS[1 - TEAMS.index(colour)]
            obs_mode: dict[str, str] = {colour: cfg.obs_mode, other: self.opponent.obs_mode}
            if self.teammates is not None:
                for i in range(cfg.team_size):
                    if i not in self.controlled:
                        obs_mode[f"{colour}_{i}"] = self.teammates.obs_mode
            action_mode: str | dict[str, str] = cfg.action_mode
            if self.opponent.action_mode != cfg.action_mode or (
                    self.teammates is not None and self.teammates.action_mode != cfg.action_mode):
                # Learner and scripted robots write different actions (e.g. skills against the
                # motion-driven chaser): ask the env for one mode per team, as obs_mode does.
                action_mode = {colour: cfg.action_mode, other: self.opponent.action_mode}
                if self.teammates is not None:
                    action_mode.update({f"{colour}_{i}": self.teammates.action_mode
                                        for i in range(cfg.team_size) if i not in self.controlled})
            try:
                env = soccer_v0.parallel_env(obs_mode=obs_mode, action_mode=action_mode, **cfg.env_arguments())
            except (TypeError, ValueError) as exc:
                if isinstance(action_mode, dict):
                    raise ValueError(f"the learner's action_mode {cfg.action_mode!r} differs from the scripted "
                                     f"robots' ({self.opponent.action_mode!r}) and the env refused a per-team "
                                     f"action_mode {action_mode}: {exc}") from exc
                raise
            self._envs[colour] = env
            drivers: list[tuple[Policy, list[str]]] = [(self.opponent, [f"{other}_{i}" for i in range(cfg.team_size)])]
            if self.teammates is not None:
                drivers.append((self.teammates, [f"{colour}_{i}" for i in range(cfg.team_size)
                                                 if i not in self.controlled]))
            for pol, agents in drivers:
                pol.bind({a: env.layout(a) for a in agents}, {a: env.action_space(a) for a in agents})
        return self._envs[colour]

    @property
    def learners(self) -> list[str]:
        """Agent names of the learning robots in the current episode, in slot order."""
        return [f"{self.colour}_{i}" for i in self.controlled]

    def set_opponent(self, name: str) -> None:
        """Replace the other team's policy (e.g. by a newer ``sb3:PATH`` snapshot) from the next episode.

        The running episode finishes with the current opponent, so no episode mixes two opponents.
        """
        self._next_opponent = make(name)
        self.config = replace(self.config, opponent=name)

    # -- episodes -------------------------------------------------------------------------------------
    def _new_episode_stats(self) -> None:
        self.ep_return = np.zeros(self.n_slots)
        self.ep_terms: dict[str, np.ndarray] = {t: np.zeros(self.n_slots) for t in self.config.rewards.terms()}
        self.ep_len = 0
        self.ep_start = time.perf_counter()

    def reset(self, seed: np.random.SeedSequence | int | None = None) -> np.ndarray:
        """Start an episode; returns the learning robots' observations, ``(n_slots, obs_dim)``.

        Args:
            seed: A new root for this game's episodes (a ``SeedSequence`` or an integer); ``None``
                continues from the previous root with its next child.
        """
        if seed is not None:
            self._seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        elif self._seq is None:
            self._seq = np.random.SeedSequence()
        # spawn() advances the parent's child counter, so successive episodes differ and the
        # sequence of episodes is fixed by the root alone.
        if self._next_opponent is not None:
            # A new opponent may read another observation mode: rebuild the envs around it.
            self.opponent, self._next_opponent = self._next_opponent, None
            self.close()
        episode = self._seq.spawn(1)[0]
        env_seq, opp_seq, mate_seq, colour_seq = episode.spawn(4)
        if self.config.learner == "swap":
            self.colour = TEAMS[int(colour_seq.generate_state(1)[0] & 1)]
        self.env = self._env(self.colour)
        obs, _ = self.env.reset(seed=_seed_int(env_seq))
        self.opponent.reset(seed=_seed_int(opp_seq))
        if self.teammates is not None:
            self.teammates.reset(seed=_seed_int(mate_seq))
        self._obs = obs
        self._new_episode_stats()
        return self._stack(obs)

    def _stack(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.stack([obs[a] for a in self.learners]).astype(np.float32, copy=False)

    def _decode_action(self, a: np.ndarray) -> np.ndarray | int:
        if isinstance(self.action_space, spaces.Discrete):
            return int(np.asarray(a).reshape(-1)[0])
        return np.asarray(a, dtype=np.float32).reshape(self.action_space.shape)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """One env step with the learners' actions (one row per slot); auto-resets a finished game.

        Returns:
            ``(obs, rewards, dones, infos)`` per slot. When the game ended on this step every slot
            is done, ``obs`` is the first observation of the next episode, and each slot's info
            holds ``terminal_observation``, ``TimeLimit.truncated``, ``episode`` (``r``, ``l``,
            ``t``), ``episode_terms`` (per reward term), ``goals_for``, ``goals_against`` and
            ``colour``.
        """
        env, obs = self.env, self._obs
        if len(actions) != self.n_slots:
            raise ValueError(f"expected {self.n_slots} actions (one per learning robot), got {len(actions)}")
        joint: dict[str, Any] = {a: self._decode_action(actions[s]) for s, a in enumerate(self.learners)}
        other = TEAMS[1 - TEAMS.index(self.colour)]
        for i in range(self.config.team_size):
            a = f"{other}_{i}"
            joint[a] = self.opponent.act(a, obs[a])
            if self.teammates is not None and i not in self.controlled:
                b = f"{self.colour}_{i}"
                joint[b] = self.teammates.act(b, obs[b])
        obs, rewards, terms, truncs, infos = env.step(joint)
        self._obs = obs
        learners = self.learners
        r = np.array([rewards[a] for a in learners], dtype=np.float64)
        self.ep_return += r
        self.ep_len += 1
        step_infos: list[dict[str, Any]] = []
        for s, a in enumerate(learners):
            for t, v in infos[a]["reward_terms"].items():
                self.ep_terms[t][s] += v
            step_infos.append({"reward_terms": infos[a]["reward_terms"]})
        # The env ends every agent on the same step; check that rather than trust it, because a
        # slot that ended alone would be a phantom-step bug in the adapter.
        ended = {bool(terms[a] or truncs[a]) for a in learners}
        if len(ended) != 1:
            raise RuntimeError(f"learning robots ended on different steps: {terms} {truncs}")
        done = ended.pop()
        if done:
            truncated = bool(truncs[learners[0]]) and not bool(terms[learners[0]])
            score = env.truth().score
            elapsed = round(time.perf_counter() - self.ep_start, 6)
            for s, a in enumerate(learners):
                step_infos[s].update({
                    "terminal_observation": obs[a].astype(np.float32, copy=False),
                    "TimeLimit.truncated": truncated,
                    "episode": {"r": float(self.ep_return[s]), "l": self.ep_len, "t": elapsed},
                    "episode_terms": {t: float(v[s]) for t, v in self.ep_terms.items()},
                    "goals_for": int(score[self.colour]),
                    "goals_against": int(score[other]),
                    "colour": self.colour,
                })
            next_obs = self.reset() if self.auto_reset else self._stack(obs)
        else:
            next_obs = self._stack(obs)
        return next_obs, r.astype(np.float32), np.full(self.n_slots, done), step_infos

    def close(self) -> None:
        """Close every env this game built."""
        for e in self._envs.values():
            e.close()
        self._envs.clear()


# -- worker processes ---------------------------------------------------------------------------------
def _worker(remote: Any, config: TeamEnvConfig) -> None:
    """A spawned process that owns one :class:`TeamGame` and serves commands over a pipe."""
    import os

    # Workers are plain numpy processes; keep any BLAS/torch import they trigger to one thread
    # so several workers share the machine's cores fairly.
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    game = TeamGame(config)
    try:
        while True:
            cmd, arg = remote.recv()
            if cmd == "step":
                remote.send(game.step(arg))
            elif cmd == "reset":
                remote.send(game.reset(arg))
            elif cmd == "spaces":
                remote.send((game.observation_space, game.action_space, game.n_slots))
            elif cmd == "get_attr":
                remote.send(getattr(game, arg))
            elif cmd == "set_attr":
                setattr(game, arg[0], arg[1])
                remote.send(None)
            elif cmd == "method":
                name, args, kwargs = arg
                remote.send(getattr(game, name)(*args, **kwargs))
            elif cmd == "close":
                game.close()
                remote.send(None)
                break
            else:  # pragma: no cover - a programming error in the parent
                raise ValueError(f"unknown worker command {cmd!r}")
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        remote.close()


class _RemoteGame:
    """The parent's handle on a game running in a spawned worker process."""

    def __init__(self, config: TeamEnvConfig, context: mp.context.BaseContext) -> None:
        self.remote, child = context.Pipe()
        self.process = context.Process(target=_worker, args=(child, config), daemon=True)
        self.process.start()
        child.close()
        self.remote.send(("spaces", None))
        self.observation_space, self.action_space, self.n_slots = self.remote.recv()

    def call(self, cmd: str, arg: Any = None) -> Any:
        self.remote.send((cmd, arg))
        return self.remote.recv()

    def close(self) -> None:
        if self.process.is_alive():
            try:
                self.call("close")
            except (BrokenPipeError, EOFError):
                pass
        self.process.join(timeout=5)
        if self.process.is_alive():  # pragma: no cover - a hung worker
            self.process.terminate()


class TeamVecEnv(VecEnv):
    """A stable-baselines3 ``VecEnv``: one slot per learning robot, over ``n_envs`` games.

    Args:
        config: The game every slot plays (see :class:`TeamEnvConfig`).
        n_envs: Number of independent games; the VecEnv has ``n_envs * team_size`` slots.
        seed: Root seed (see the module docstring); ``None`` seeds from the OS. SB3 calls
            :meth:`seed` again with the algorithm's seed, which replaces it.
        workers: Run each game in its own spawned worker process (``True``) or all in this
            process (``False``: cheaper when the machine has no spare core).
    """

    def __init__(self, config: TeamEnvConfig, n_envs: int = 1, seed: int | None = None, workers: bool = False) -> None:
        if not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
        if VecEnv is object:  # pragma: no cover
            raise ImportError("TeamVecEnv needs stable-baselines3: pip install -e '.[train]'")
        self.config = config
        self.n_games = n_envs
        self.workers = bool(workers)
        if self.workers:
            # spawn, not fork: a forked copy of a parent holding torch threads and numba caches
            # is fragile, and spawn behaves the same on every platform.
            ctx = mp.get_context("spawn")
            self.games: list[Any] = [_RemoteGame(config, ctx) for _ in range(n_envs)]
        else:
            self.games = [TeamGame(config) for _ in range(n_envs)]
        g0 = self.games[0]
        self.slots = g0.n_slots
        super().__init__(n_envs * self.slots, g0.observation_space, g0.action_space)
        self._pending_seeds: list[np.random.SeedSequence | None] = [None] * n_envs
        self._actions: np.ndarray | None = None
        self._closed = False
        self.seed(seed)

    # -- seeding and reset --------------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Set the root seed; takes effect at the next :meth:`reset`.

        Returns:
            One integer per slot: the entropy of its game's ``SeedSequence`` child (slots of one
            game share it, as they share the game).
        """
        root = np.random.SeedSequence(seed)
        children = root.spawn(self.n_games)
        self._pending_seeds = list(children)
        return [_seed_int(children[g]) for g in range(self.n_games) for _ in range(self.slots)]

    def reset(self) -> np.ndarray:
        """Reset every game; games seeded since the last reset restart from their new seed."""
        obs = []
        for g, game in enumerate(self.games):
            s = self._pending_seeds[g]
            obs.append(game.call("reset", s) if self.workers else game.reset(s))
        self._pending_seeds = [None] * self.n_games
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return np.concatenate(obs)

    # -- stepping -------------------------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)
        if self.workers:
            for g, game in enumerate(self.games):
                game.remote.send(("step", self._actions[g * self.slots:(g + 1) * self.slots]))

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        acts, self._actions = self._actions, None
        results = []
        for g, game in enumerate(self.games):
            if self.workers:
                results.append(game.remote.recv())
            else:
                results.append(game.step(acts[g * self.slots:(g + 1) * self.slots]))
        obs, rew, done, infos = zip(*results, strict=True)
        return (np.concatenate(obs), np.concatenate(rew), np.concatenate(done),
                [i for game_infos in infos for i in game_infos])

    def close(self) -> None:
        if self._closed:
            return
        for game in self.games:
            game.close()
        self._closed = True

    # -- attributes and methods (by game; a slot index selects its game) -------------------------------
    def _games_of(self, indices: Any) -> list[int]:
        idx = self._get_indices(indices)
        return sorted({int(i) // self.slots for i in idx})

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        out = []
        for g in self._games_of(indices):
            game = self.games[g]
            out.append(game.call("get_attr", attr_name) if self.workers else getattr(game, attr_name))
        return out

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for g in self._games_of(indices):
            game = self.games[g]
            if self.workers:
                game.call("set_attr", (attr_name, value))
            else:
                setattr(game, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        out = []
        for g in self._games_of(indices):
            game = self.games[g]
            if self.workers:
                out.append(game.call("method", (method_name, method_args, method_kwargs)))
            else:
                out.append(getattr(game, method_name)(*method_args, **method_kwargs))
        return out

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        # Games are not gymnasium envs, so nothing wraps them (SB3 asks about Monitor).
        return [False] * len(self._get_indices(indices))

    def set_opponent(self, name: str) -> None:
        """Give every game a new opponent policy (for self-play snapshots), from its next episode."""
        self.env_method("set_opponent", name)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs


class SingleRobotEnv(gymnasium.Env):
    """One learning robot as a ``gymnasium.Env``: its teammates and the opponents are scripted.

    Args:
        config: The game (``config.teammates`` drives the learner's teammates).
        robot: Index of the learning robot in its team (0 is the goalie).
    """

    metadata = {"render_modes": []}
    render_mode = None

    def __init__(self, config: TeamEnvConfig = TeamEnvConfig(), robot: int = 1) -> None:
        super().__init__()
        self.game = TeamGame(config, controlled=[robot])
        self.game.auto_reset = False
        self.observation_space = self.game.observation_space
        self.action_space = self.game.action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        # gymnasium's checker expects np_random to be (re)seeded by a seeded reset.
        super().reset(seed=seed)
        obs = self.game.reset(seed)
        return obs[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        action = np.asarray(action)
        if isinstance(self.action_space, spaces.Discrete):
            batch = action.reshape(1)
        else:
            batch = action.reshape((1, *self.action_space.shape))
        obs, r, done, infos = self.game.step(batch)
        info = infos[0]
        if done[0]:
            info.pop("terminal_observation")
            truncated = bool(info["TimeLimit.truncated"])
            return obs[0], float(r[0]), not truncated, truncated, info
        return obs[0], float(r[0]), False, False, info

    def close(self) -> None:
        self.game.close()


def make_vec_env(config: TeamEnvConfig, n_envs: int = 1, seed: int | None = None,
                 workers: bool = False) -> TeamVecEnv:
    """A :class:`TeamVecEnv` (the usual entry point; see its arguments)."""
    return TeamVecEnv(config, n_envs=n_envs, seed=seed, workers=workers)


def episode_terms(infos: Iterable[dict[str, Any]]) -> list[dict[str, float]]:
    """The per-term episode sums of the slots that finished an episode in one step's ``infos``."""
    return [i["episode_terms"] for i in infos if "episode_terms" in i]
