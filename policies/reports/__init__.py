"""Evaluation reports of the robot's stack over scripted games (issues 4 and 5).

Both reports play short games between two teams of the scripted policy with every robot's stack
running (``obs_mode="belief"``), compare what each robot believes with the simulator's truth,
and write a JSON file, a Markdown table and a PNG figure:

- :mod:`policies.reports.localization`: pose error in normal play, recovery after removals and
  after forced kidnaps, for sensor resetting, plain MCL and Augmented MCL on the same games.
- :mod:`policies.reports.world_model`: tracking precision and recall of the robot models,
  duplicates, position and velocity error, for the tracking world model and the simple
  alternative; and the report's Figure 4 (a robot watching another walk across its view).

This module holds what they share: playing a scripted game frame by frame with hooks, feeding a
``detections``-mode policy (the ``chaser``) while every robot runs its stack, and small
statistics and formatting helpers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cmdash_team.layout import Layout, game_blocks
from cmdash_team.vision.percepts import TEAM_RED, Percepts
from envs import soccer_v0
from policies.base import Policy
from policies.registry import make, names

__all__ = [
    "DetectionsAdapter",
    "GameFrame",
    "fmt",
    "json_number",
    "play_scripted_game",
    "quantiles",
    "scripted_policy_name",
]


def scripted_policy_name() -> str:
    """The scripted team the reports play: ``cmdash`` once it is registered, else ``chaser``."""
    return "cmdash" if "cmdash" in names() else "chaser"


class DetectionsAdapter:
    """Builds a robot's ``detections`` observation from what the env offers in ``belief`` mode.

    A stack only runs for robots observing in ``belief`` mode, but the ``chaser`` reads the
    ``detections`` layout. The two layouts share their leading game blocks (the env writes them
    once for all layouts), and the rest of a detections row is the camera's percepts of the
    frame, which ``env.unwrapped.percepts(agent)`` returns. So the row is rebuilt exactly as the
    env would write it, and the policy drives the robot while its stack runs.

    Args:
        layout: The env's ``detections`` layout (``env.unwrapped.layouts["detections"]``).
        own_team_red: Agent -> whether it plays for red (decides "same colour" slots).
    """

    def __init__(self, layout: Layout, own_team_red: dict[str, bool]) -> None:
        self.layout = layout
        self._red = dict(own_team_red)
        self._n_game = Layout(game_blocks()).size
        self._row = np.zeros(layout.size, dtype=np.float32)
        self._n_robot_slots = layout.view(self._row, "robots").shape[0]
        self._n_landmarks = layout.view(self._row, "landmarks").shape[0]
        self._n_lines = layout.view(self._row, "lines").shape[0]

    def encode(self, agent: str, belief_obs: np.ndarray, percepts: Percepts) -> np.ndarray:
        """The detections row of ``agent`` (a new float32 array).

        Args:
            agent: The robot.
            belief_obs: Its belief observation of this frame (only the game blocks are read).
            percepts: Its camera percepts of this frame.
        """
        lay = self.layout
        row = np.zeros(lay.size, dtype=np.float32)
        row[: self._n_game] = belief_obs[: self._n_game]
        if percepts.ball is not None:
            lay.view(row, "ball")[:] = (1.0, percepts.ball[0], percepts.ball[1])
        robots = np.asarray(percepts.robots, dtype=np.float64).reshape(-1, 3)
        if len(robots):
            # Nearest first, ties in camera order, like the env's stable sort.
            robots = robots[np.argsort(robots[:, 0], kind="stable")][: self._n_robot_slots]
            slots = lay.view(row, "robots")
            k = len(robots)
            slots[:k, 0] = 1.0
            slots[:k, 1:3] = robots[:, 0:2]
            # The env calls a detection "mine" when its reported colour is red exactly when the
            # viewer is red, so an unknown colour counts as the viewer's own for blue viewers.
            mine = (robots[:, 2] == TEAM_RED) == self._red[agent]
            slots[:k, 3] = mine
            slots[:k, 4] = ~mine
        lms = np.asarray(percepts.landmarks, dtype=np.float64).reshape(-1, 3)
        if len(lms):
            view = lay.view(row, "landmarks")
            ids = lms[:, 0].astype(np.intp)
            keep = (ids >= 0) & (ids < self._n_landmarks)
            view[ids[keep], 0] = 1.0
            view[ids[keep], 1:3] = lms[keep, 1:3]
        lines = np.asarray(percepts.line_points, dtype=np.float64).reshape(-1, 2)[: self._n_lines]
        if len(lines):
            view = lay.view(row, "lines")
            view[: len(lines), 0] = 1.0
            view[: len(lines), 1:3] = lines
        # The env clips every row into its Box; so does the adapter, to hand over the same numbers.
        np.minimum(row, lay.high, out=row)
        np.maximum(row, lay.low, out=row)
        return row


@dataclass
class GameFrame:
    """What a frame hook gets after each step of a scripted game.

    Attributes:
        env: The unwrapped env (``truth()``, ``stack(agent)``, ``percepts(agent)``, ``place``).
        frame: Steps taken so far (1 after the first step).
        events: The referee events of this step.
    """

    env: Any
    frame: int
    events: tuple[dict, ...]


def play_scripted_game(
    seed: int,
    *,
    policy: str | None = None,
    half_duration: float = 60.0,
    halves: int = 1,
    before_step: Callable[[Any, int], None] | None = None,
    on_frame: Callable[[GameFrame], None] | None = None,
    **env_kwargs: Any,
) -> Any:
    """Play one game between two teams of a scripted policy, every robot running its stack.

    The policy's randomness is seeded from ``seed`` as in :func:`policies.arena.match.play_match`,
    so the same seed gives the same game whatever the stacks are configured to do, as long as
    the policy does not read the stacks' beliefs (the ``chaser`` reads its camera only).

    Args:
        seed: Seed of the env and of the policies.
        policy: Registry name of the scripted policy (default :func:`scripted_policy_name`).
        half_duration: Seconds per half.
        halves: Number of halves.
        before_step: Called as ``before_step(env, frame)`` before each step (e.g. to kidnap a robot).
        on_frame: Called with a :class:`GameFrame` after each step.
        **env_kwargs: Further ``soccer_v0.parallel_env`` arguments (``localization``, ``stack``, ...).

    Returns:
        The unwrapped env at the end of the game (for a last ``truth()``).

    Raises:
        ValueError: If the policy reads an observation mode other than ``belief`` or ``detections``.
    """
    name = policy or scripted_policy_name()
    env = soccer_v0.parallel_env(obs_mode="belief", half_duration_s=half_duration, halves=halves, **env_kwargs)
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    teams: dict[str, Policy] = {t: make(name) for t in ("red", "blue")}
    mode = teams["red"].obs_mode
    if mode not in ("belief", "detections"):
        raise ValueError(f"policy {name!r} reads obs_mode {mode!r}; the reports support 'belief' and 'detections'")
    adapter = None
    if mode == "detections":
        adapter = DetectionsAdapter(u.layouts["detections"], {a: a.startswith("red") for a in u.possible_agents})
    drivers = {a: teams[a.split("_")[0]] for a in u.possible_agents}
    for k, t in enumerate(("red", "blue")):
        mine = [a for a in u.possible_agents if a.startswith(t)]
        layouts = {a: (adapter.layout if adapter else u.layout(a)) for a in mine}
        teams[t].bind(layouts, {a: env.action_space(a) for a in mine})
        teams[t].reset(seed=int(np.random.SeedSequence([seed, k]).generate_state(1)[0]))
    frame = 0
    while env.agents:
        if before_step is not None:
            before_step(u, frame)
        actions = {}
        for a in env.agents:
            o = obs[a] if adapter is None else adapter.encode(a, obs[a], u.percepts(a))
            actions[a] = drivers[a].act(a, o)
        obs, _, _, _, infos = env.step(actions)
        frame += 1
        if on_frame is not None:
            events = next(iter(infos.values()))["events"] if infos else ()
            on_frame(GameFrame(u, frame, tuple(events)))
    return u


def quantiles(values: Sequence[float] | np.ndarray, qs: Sequence[float] = (0.5, 0.95)) -> list[float | None]:
    """Quantiles of ``values`` (``None`` for each when there are none; ``inf`` stays ``inf``).

    Uses the "higher" rule so that a quantile is always one of the values, and a share of
    infinite values (failures) larger than ``1 - q`` shows as an infinite quantile.
    """
    a = np.asarray(values, dtype=np.float64).ravel()
    if a.size == 0:
        return [None for _ in qs]
    return [float(np.quantile(a, q, method="higher")) for q in qs]


def fmt(value: float | None, digits: int = 3, unit: str = "") -> str:
    """A number for a Markdown table: ``-`` for none, ``inf`` for infinite."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if math.isinf(value):
        return "inf"
    return f"{value:.{digits}f}{unit}"


def json_number(value: float | None) -> float | None:
    """``value`` for JSON: infinities and NaN become ``None`` (JSON has no infinity)."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)
