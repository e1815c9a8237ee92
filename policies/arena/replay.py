"""Replays: a match stored as its seed, configuration and per-step actions, re-simulated exactly.

The env is deterministic given the seed and the actions (DESIGN.md), so a replay needs neither
the policies nor their observations: it rebuilds the env from the recorded keyword arguments,
resets it with the recorded seed and kick-off, and feeds it the recorded actions. The final true
state is checked against the SHA-256 recorded when the match was played
(:func:`policies.arena.match.truth_hash`).

File format (``numpy.savez_compressed``, loaded with ``allow_pickle=False``):

- ``actions``: ``(steps, agents, action_dim)`` in the dtype the policies returned (float32 for
  every built-in policy). Stored exactly: float16 or any rounding would change the trajectory,
  and the compressed float32 stream is already small (~40 kB per minute of 4 v 4 play).
- ``meta``: one JSON string: format version, seed, kick-off, agents, JSON-friendly env keyword
  arguments, final hash, and free-form match information (teams, policies, score).
- ``env_pickle`` (only when a keyword argument is not JSON, e.g. a config dataclass): those
  arguments pickled. Loading it runs pickle, so :meth:`Replay.load` refuses it unless told the
  file is trusted.

Rendering (:func:`render_replay`) draws the re-simulated match as a GIF; with ``robot=`` it draws
only that robot's percepts and adds side panels with its camera image (the segmented image its
camera would see) and, when it runs a ``cmdash_team`` stack, its beliefs (pose estimate, robot
models and ball estimate over the true positions).
"""

from __future__ import annotations

import io
import json
import pickle
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from envs import soccer_v0
from envs.soccer.truth import Truth
from policies.arena.match import truth_hash

FORMAT_VERSION = 1


class ReplayError(ValueError):
    """A replay file that cannot be read or does not reproduce its match."""


class ActionLog:
    """Collects each step's action dict as one row of an ``(agents, dim)`` array.

    Args:
        agents: Agent order of the rows.
    """

    def __init__(self, agents: Sequence[str]) -> None:
        self.agents = list(agents)
        self._rows: list[list[np.ndarray]] = []

    def add(self, actions: dict[str, np.ndarray]) -> None:
        """Record the actions of one step (every agent must be present)."""
        self._rows.append([np.asarray(actions[a]) for a in self.agents])

    def array(self) -> np.ndarray:
        """All steps as ``(steps, agents, dim)``, in the widest dtype the policies returned."""
        if not self._rows:
            return np.zeros((0, len(self.agents), 0), dtype=np.float32)
        dtype = np.result_type(*{a.dtype for row in self._rows for a in row})
        if dtype.kind != "f":
            # Integer actions are exact in float64.
            dtype = np.dtype(np.float64)
        return np.array(self._rows, dtype=dtype)


def _split_kwargs(env_kwargs: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Keyword arguments that survive a JSON round trip unchanged, and the rest."""
    plain, other = {}, {}
    for k, v in env_kwargs.items():
        try:
            ok = json.loads(json.dumps(v)) == v
        except (TypeError, ValueError):
            ok = False
        (plain if ok else other)[k] = v
    return plain, other


@dataclass
class Replay:
    """A recorded match.

    Attributes:
        seed: Env seed.
        kickoff: Team with the first kick-off.
        env_kwargs: Keyword arguments of ``soccer_v0.parallel_env`` (``obs_mode`` included).
        agents: Agent order of the action rows.
        actions: ``(steps, agents, dim)`` actions, exactly as the env received them.
        final_hash: :func:`~policies.arena.match.truth_hash` of the final state.
        meta: Free-form match information (teams, policies, score).
    """

    seed: int
    kickoff: str
    env_kwargs: dict[str, Any]
    agents: list[str]
    actions: np.ndarray
    final_hash: str
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Number of recorded env steps."""
        return int(self.actions.shape[0])

    def save(self, path: str | Path) -> Path:
        """Write the replay (``.npz`` is appended when missing); returns the path."""
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_name(p.name + ".npz")
        p.parent.mkdir(parents=True, exist_ok=True)
        plain, other = _split_kwargs(self.env_kwargs)
        meta = {"format_version": FORMAT_VERSION, "seed": int(self.seed), "kickoff": self.kickoff,
                "agents": list(self.agents), "env_kwargs": plain, "pickled_kwargs": sorted(other),
                "final_hash": self.final_hash, "meta": self.meta}
        arrays = {"actions": self.actions, "meta": np.array(json.dumps(meta, sort_keys=True))}
        if other:
            arrays["env_pickle"] = np.frombuffer(pickle.dumps(other, protocol=pickle.HIGHEST_PROTOCOL), dtype=np.uint8)
        # Write to memory first, then the file in one go, so an interrupted save leaves no half file.
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        tmp = p.with_name(p.name + ".part")
        tmp.write_bytes(buf.getvalue())
        tmp.replace(p)
        return p

    @classmethod
    def load(cls, path: str | Path, *, trust_pickle: bool = False) -> Replay:
        """Read a replay file.

        Args:
            path: The ``.npz`` file.
            trust_pickle: Allow unpickling the non-JSON env arguments (config dataclasses) the
                file may hold; pickle can run code, so only for files you trust.

        Raises:
            ReplayError: If the file is missing, not a replay, of another format version, or
                holds pickled arguments and ``trust_pickle`` is False.
        """
        p = Path(path)
        if not p.is_file():
            raise ReplayError(f"replay file not found: {p}")
        try:
            with np.load(p, allow_pickle=False) as z:
                actions = z["actions"]
                meta = json.loads(str(z["meta"]))
                blob = z["env_pickle"].tobytes() if "env_pickle" in z.files else None
        except (OSError, ValueError, KeyError) as exc:
            raise ReplayError(f"{p} is not a replay file: {exc}") from None
        if meta.get("format_version") != FORMAT_VERSION:
            raise ReplayError(f"{p}: replay format {meta.get('format_version')!r}, this code reads {FORMAT_VERSION}")
        kwargs = dict(meta["env_kwargs"])
        if blob is not None:
            if not trust_pickle:
                raise ReplayError(f"{p} holds pickled env arguments {meta['pickled_kwargs']}; "
                                  "load it with trust_pickle=True (--trust) only if you trust the file")
            kwargs.update(pickle.loads(blob))
        return cls(seed=meta["seed"], kickoff=meta["kickoff"], env_kwargs=kwargs, agents=meta["agents"],
                   actions=actions, final_hash=meta["final_hash"], meta=meta.get("meta", {}))

    def make_env(self, **overrides: Any) -> soccer_v0.SoccerEnv:
        """A fresh env with the recorded configuration (``overrides`` replace arguments)."""
        return soccer_v0.parallel_env(**{**self.env_kwargs, **overrides})


@dataclass
class ReplayOutcome:
    """What re-simulating a replay gave.

    Attributes:
        truth: The final true state.
        final_hash: Its hash.
        matches: Whether it equals the recorded hash.
        steps: Env steps re-simulated.
    """

    truth: Truth
    final_hash: str
    matches: bool
    steps: int


def resimulate(replay: Replay, on_step: Callable[[soccer_v0.SoccerEnv, int], None] | None = None,
               *, check: bool = True) -> ReplayOutcome:
    """Re-run a replay's match in a fresh env.

    Args:
        replay: The replay.
        on_step: Called as ``on_step(env, t)`` after reset (``t = 0``) and after every step
            (``t`` = steps done), e.g. to draw frames.
        check: Raise if the final state differs from the recorded one.

    Raises:
        ReplayError: If the recorded actions do not fit the env, or (``check``) the final state
            hash differs from the recorded one.
    """
    env = replay.make_env()
    if list(env.possible_agents) != list(replay.agents):
        raise ReplayError(f"replay agents {replay.agents} do not match the env's {env.possible_agents}")
    env.reset(seed=replay.seed, options={"kickoff": replay.kickoff} if replay.kickoff != "red" else None)
    if on_step is not None:
        on_step(env, 0)
    agents = replay.agents
    for t in range(replay.steps):
        if not env.agents:
            raise ReplayError(f"the game ended after {t} steps, but the replay has {replay.steps}")
        row = replay.actions[t]
        env.step({a: row[i] for i, a in enumerate(agents)})
        if on_step is not None:
            on_step(env, t + 1)
    truth = env.truth()
    h = truth_hash(truth)
    env.close()
    if check and h != replay.final_hash:
        raise ReplayError(f"replay diverged: final state hash {h[:12]} != recorded {replay.final_hash[:12]}")
    return ReplayOutcome(truth=truth, final_hash=h, matches=h == replay.final_hash, steps=replay.steps)


# -- rendering ------------------------------------------------------------------------------------
_GREEN = np.array((40, 120, 50), np.uint8)
_WHITE = np.array((235, 235, 235), np.uint8)
_TEAM_RGB = {0: np.array((220, 40, 40), np.uint8), 1: np.array((40, 90, 230), np.uint8),
             -1: np.array((150, 150, 150), np.uint8)}
_ORANGE = np.array((255, 140, 0), np.uint8)
_BLACK = np.array((0, 0, 0), np.uint8)


class BeliefPanel:
    """Draws one robot's beliefs over the truth as a small top-down RGB image (numpy only).

    Hollow marks are the truth (the robot itself and the ball), filled marks what the robot
    believes: its pose estimate (with a heading tick), its robot models (team colour, grey when
    the team is undecided) and its ball estimate.

    Args:
        field_spec: The field map.
        scale: Pixels per metre.
    """

    def __init__(self, field_spec: Any, scale: float = 40.0) -> None:
        self.field = field_spec
        self.scale = scale
        self.w = round(field_spec.carpet_length * scale)
        self.h = round(field_spec.carpet_width * scale)
        bg = np.empty((self.h, self.w, 3), np.uint8)
        bg[:] = _GREEN
        for x0, y0, x1, y1 in field_spec.line_segments():
            self._segment(bg, (x0, y0), (x1, y1), _WHITE)
        yy, xx = np.mgrid[0:self.h, 0:self.w]
        self._yy, self._xx = yy, xx
        self._background = bg

    def _px(self, x: float, y: float) -> tuple[float, float]:
        return ((x + self.field.carpet_half_length) * self.scale, (self.field.carpet_half_width - y) * self.scale)

    def _segment(self, img: np.ndarray, p0: Sequence[float], p1: Sequence[float], rgb: np.ndarray) -> None:
        a, b = np.array(self._px(*p0)), np.array(self._px(*p1))
        n = int(np.ceil(np.hypot(*(b - a)))) + 1
        pts = np.round(a[None, :] + np.linspace(0, 1, n)[:, None] * (b - a)[None, :]).astype(int)
        ok = (pts[:, 0] >= 0) & (pts[:, 0] < img.shape[1]) & (pts[:, 1] >= 0) & (pts[:, 1] < img.shape[0])
        img[pts[ok, 1], pts[ok, 0]] = rgb

    def _disk(self, img: np.ndarray, x: float, y: float, r_px: float, rgb: np.ndarray, hollow: bool = False) -> None:
        cx, cy = self._px(x, y)
        d2 = (self._xx - cx) ** 2 + (self._yy - cy) ** 2
        mask = d2 <= r_px ** 2
        if hollow:
            mask &= d2 >= (r_px - 1.5) ** 2
        img[mask] = rgb

    def draw(self, truth: Truth, agent: str, stack: Any | None) -> np.ndarray:
        """The panel for ``agent`` (``stack`` is its ``cmdash_team`` stack, or None)."""
        img = self._background.copy()
        r = max(3.0, 0.15 * self.scale)
        true_pose = truth.pose(agent)
        self._disk(img, truth.ball[0], truth.ball[1], max(2.5, 0.06 * self.scale), _ORANGE, hollow=True)
        team = 0 if agent.startswith("red") else 1
        self._disk(img, true_pose[0], true_pose[1], r, _WHITE, hollow=True)
        if stack is None:
            return img
        wm = stack.world_model
        for m in wm.robots:
            x, y = m.position
            self._disk(img, x, y, r * 0.7, _TEAM_RGB.get(int(m.team), _TEAM_RGB[-1]))
        bx, by = wm.ball.position
        self._disk(img, bx, by, max(2.0, 0.05 * self.scale), _ORANGE)
        x, y, th = stack.pose_estimate
        self._disk(img, x, y, r * 0.8, _TEAM_RGB[team])
        self._segment(img, (x, y), (x + 0.25 * np.cos(th), y + 0.25 * np.sin(th)), _BLACK)
        return img


class CameraPanel:
    """The segmented image one robot's camera would see, from the true scene (noise-free)."""

    def __init__(self, env: soccer_v0.SoccerEnv) -> None:
        from envs.soccer.imaging import Imager, ImagingConfig

        self.imager = Imager(env.n, ImagingConfig(backend="numpy"), env.field, env.robot)
        self.team = np.asarray(env.team)

    def draw(self, truth: Truth, index: int) -> np.ndarray:
        """``(160, 208)`` class map of camera ``index``."""
        active = np.array([a not in truth.penalized for a in truth.agents])
        scene = self.imager.scene(truth.poses, self.team, truth.head_pans, active, truth.ball)
        return self.imager.render_image(scene, index)


def render_replay(replay: Replay, gif: str | Path, *, robot: str | None = None, fps: float = 10.0,
                  scale: float = 50.0, camera: bool = True) -> ReplayOutcome:
    """Re-simulate a replay and write it as an animated GIF, or an MP4 video when ``gif`` ends in ``.mp4``.

    Args:
        replay: The replay.
        gif: Output path.
        robot: Highlight this agent: only its percepts are drawn, and side panels show its
            camera image and beliefs.
        fps: GIF frames per second (frames are dropped from the 30 Hz simulation to fit).
        scale: Pixels per metre.
        camera: Add the camera-image panel when ``robot`` is given (it costs ~0.1 s a frame).

    Raises:
        ReplayError: For an unknown ``robot`` or a replay that does not reproduce its match.
    """
    from envs.soccer.recording import recorder_for
    from envs.soccer.render import Renderer

    if Path(gif).suffix.lower() not in (".gif", ".mp4"):
        raise ReplayError(f"cannot write {gif}: use a .gif or .mp4 file")
    if robot is not None and robot not in replay.agents:
        raise ReplayError(f"unknown robot {robot!r}; the replay's agents are {replay.agents}")
    state: dict[str, Any] = {}

    def on_step(env: soccer_v0.SoccerEnv, t: int) -> None:
        if t == 0:
            state["renderer"] = Renderer(env.field, env.robot, "rgb_array", scale)
            state["recorder"] = recorder_for(gif, fps=env.robot.frame_rate, max_fps=fps)
            state["belief"] = BeliefPanel(env.field, scale=0.8 * scale) if robot else None
            state["camera"] = None
            if robot and camera:
                try:
                    state["camera"] = CameraPanel(env)
                except Exception as exc:  # the camera panel is optional for a replay
                    warnings.warn(f"no camera panel: {exc}", stacklevel=2)
        rec = state["recorder"]
        if not rec.wants():
            rec.skip()
            return
        truth = env.truth()
        agents = [robot] if robot else env.possible_agents
        percepts = {a: env.percepts(a) for a in agents}
        panels: dict[str, np.ndarray] = {}
        if robot:
            i = env.possible_agents.index(robot)
            if state["camera"] is not None:
                panels[f"{robot} camera"] = state["camera"].draw(truth, i)
            stack = env.stack(robot) if env.obs_modes[robot] == "belief" else None
            panels[f"{robot} beliefs" if stack else f"{robot} (truth)"] = state["belief"].draw(truth, robot, stack)
        rec.add(state["renderer"].draw(truth, percepts, env.camera_config.robot_range, extra_panels=panels))

    try:
        return resimulate(replay, on_step)
    finally:
        if "recorder" in state:
            state["recorder"].close()
            state["renderer"].close()
