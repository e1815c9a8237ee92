"""The soccer ParallelEnv: one step is one 30 Hz camera frame of every robot.

See :mod:`envs.soccer_v0` for the env card (agents, spaces, arguments, versions). The order of
work inside :meth:`SoccerEnv.step` follows DESIGN.md: validate actions, apply motor commands,
step the physics once (in fixed sub-steps), referee, cameras, observations and rewards.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle
from pettingzoo import ParallelEnv

from cmdash_team.behaviors.engine import BeliefReader
from cmdash_team.behaviors.skills import N_SKILLS, Skills
from cmdash_team.belief import belief_layout
from cmdash_team.field import FIELD, N_COLOURS, FieldSpec
from cmdash_team.layout import Layout, game_blocks
from cmdash_team.localization import LocalizationConfig
from cmdash_team.messaging import Received, TeamMessage, encode, receive
from cmdash_team.robot import ERS7, RobotSpec
from cmdash_team.stack import RobotStack, StackConfig, TeamStacks
from cmdash_team.vision.detector import VisionConfig
from cmdash_team.vision.percepts import TEAM_RED, Percepts
from envs.soccer.actions import ActionValidator, motion_space
from envs.soccer.calibration import calibrated_camera_config
from envs.soccer.config import (
    GAME_STATES,
    TEAMS,
    GeometricCameraConfig,
    OdometryConfig,
    PhysicsConfig,
    RefereeConfig,
    RewardConfig,
)
from envs.soccer.geometric_camera import FrameDetections, GeometricCamera
from envs.soccer.imaging import ImagingConfig
from envs.soccer.motion import MotorSystem
from envs.soccer.observations import (
    ROBOT_FEATURES,
    box,
    clip_rows,
    detections_layout,
    game_columns,
    global_state_layout,
    pixels_layout,
    state_layout,
    write_detection_rows,
    write_game_rows,
    write_state_rows,
)
from envs.soccer.physics import World
from envs.soccer.radio import Radio, RadioConfig
from envs.soccer.referee import Referee
from envs.soccer.rewards import RewardFunction
from envs.soccer.truth import Truth

OBS_MODES = ("belief", "detections", "pixels", "state")
VISIONS = ("geometric", "pixels")
ACTION_MODES = ("motion", "skills")
RESET_OPTIONS = ("positions", "ball", "ball_velocity", "kickoff", "game_state")


_REQUIRED = object()


def _per_agent(value, agents: list[str], name: str, is_single, default=_REQUIRED) -> dict:
    """One value per agent from a single value or a map of team names / agents to values.

    An agent's own key wins over its team's; agents the map leaves out get ``default``, or raise
    ``ValueError`` when there is none.
    """
    if is_single(value):
        return dict.fromkeys(agents, value)
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a single value or a dict of team/agent -> value, got {type(value).__name__}")
    for key in value:
        if key not in TEAMS and key not in agents:
            raise ValueError(f"{name} key {key!r} is neither a team ('red', 'blue') nor an agent of {agents}")
    out = {}
    for a in agents:
        v = value.get(a, value.get(a.split("_")[0], default))
        if v is _REQUIRED:
            raise ValueError(f"{name} map gives no value for {a}")
        out[a] = v
    return out


def _resolve_modes(mode: str | dict, agents: list[str], allowed: tuple[str, ...], name: str) -> dict[str, str]:
    """Per-agent modes from a mode name or a map of team names / agents to modes."""
    modes = _per_agent(mode, agents, name, lambda v: isinstance(v, str))
    for a, m in modes.items():
        if m not in allowed:
            raise ValueError(f"unknown {name} {m!r} for {a}; expected one of {allowed}")
    return modes


def _resolve_per_agent(value, kind: type, agents: list[str], name: str) -> dict:
    """One ``kind`` per agent from a single value or a map of team names / agents to values."""
    out = _per_agent(value, agents, name, lambda v: isinstance(v, kind), default=kind())
    for a, v in out.items():
        if not isinstance(v, kind):
            raise ValueError(f"{name} for {a} must be a {kind.__name__}, got {type(v).__name__}")
    return out


class SoccerEnv(ParallelEnv, EzPickle):
    """Two teams of simulated AIBO robots playing the 2007 Four-Legged League game.

    All arguments are keyword-only; see :mod:`envs.soccer_v0` for their meaning.
    """

    metadata = {"name": "soccer_v0", "render_modes": ["human", "rgb_array"], "render_fps": 30,
                "is_parallelizable": True}

    def __init__(
        self,
        *,
        team_size: int = 4,
        obs_mode: str | dict[str, str] = "belief",
        vision: str = "geometric",
        action_mode: str | dict[str, str] = "motion",
        comm_dim: int = 0,
        half_duration_s: float = 600.0,
        halves: int = 2,
        end_on_goal: bool = False,
        max_cycles: int | None = None,
        render_mode: str | None = None,
        field: FieldSpec = FIELD,
        robot: RobotSpec = ERS7,
        physics: PhysicsConfig = PhysicsConfig(),
        referee: RefereeConfig = RefereeConfig(),
        camera: GeometricCameraConfig | None = None,
        odometry: OdometryConfig = OdometryConfig(),
        rewards: RewardConfig = RewardConfig(),
        radio: RadioConfig = RadioConfig(),
        stack: StackConfig | dict[str, StackConfig] = StackConfig(),
        localization: LocalizationConfig = LocalizationConfig(),
        imaging: ImagingConfig = ImagingConfig(),
        detector: VisionConfig = VisionConfig(),
    ) -> None:
        EzPickle.__init__(
            self, team_size=team_size, obs_mode=obs_mode, vision=vision, action_mode=action_mode,
            comm_dim=comm_dim, half_duration_s=half_duration_s, halves=halves, end_on_goal=end_on_goal,
            max_cycles=max_cycles, render_mode=render_mode, field=field, robot=robot, physics=physics,
            referee=referee, camera=camera, odometry=odometry, rewards=rewards, radio=radio, stack=stack,
            localization=localization, imaging=imaging, detector=detector,
        )
        if not isinstance(team_size, int) or isinstance(team_size, bool) or not 1 <= team_size <= 5:
            raise ValueError(f"team_size must be an integer from 1 to 5, got {team_size!r}")
        if vision not in VISIONS:
            raise ValueError(f"unknown vision {vision!r}; available: {VISIONS}")
        if not isinstance(comm_dim, int) or isinstance(comm_dim, bool) or not 0 <= comm_dim <= 64:
            raise ValueError(f"comm_dim must be an integer from 0 to 64, got {comm_dim!r}")
        if not (isinstance(half_duration_s, (int, float)) and math.isfinite(half_duration_s) and half_duration_s > 0):
            raise ValueError(f"half_duration_s must be a positive number of seconds, got {half_duration_s!r}")
        if not isinstance(halves, int) or halves < 1:
            raise ValueError(f"halves must be an integer >= 1, got {halves!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if camera is None:
            # The committed calibration against the pixel pipeline (cmdash-team calibrate-camera).
            camera = calibrated_camera_config()
        if max_cycles is None:
            # The whole game plus room for stoppages; the game normally ends (terminates) first.
            max_cycles = int(math.ceil(halves * half_duration_s * robot.frame_rate * 1.5)) + 300
        if not isinstance(max_cycles, int) or max_cycles < 1:
            raise ValueError(f"max_cycles must be a positive integer, got {max_cycles!r}")

        self.team_size = team_size
        self.vision = vision
        self.action_mode = action_mode
        self.comm_dim = comm_dim
        self.half_duration = float(half_duration_s)
        self.halves = halves
        self.end_on_goal = bool(end_on_goal)
        self.max_cycles = max_cycles
        self.render_mode = render_mode
        self.field = field
        self.robot = robot
        self.physics_config = physics
        self.referee_config = referee
        self.camera_config = camera
        self.odometry_config = odometry
        self.reward_config = rewards
        self.radio_config = radio
        self.localization_config = localization
        self.imaging_config = imaging
        self.detector_config = detector

        self.possible_agents = [f"{t}_{i}" for t in TEAMS for i in range(team_size)]
        self.agents: list[str] = []
        self.n = len(self.possible_agents)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.obs_modes = _resolve_modes(obs_mode, self.possible_agents, OBS_MODES, "obs_mode")
        self.action_modes = _resolve_modes(action_mode, self.possible_agents, ACTION_MODES, "action_mode")
        skill_agents = np.array([self.action_modes[a] == "skills" for a in self.possible_agents])
        if skill_agents.any() and comm_dim:
            raise ValueError("comm_dim > 0 needs action_mode='motion' for every agent: a skill action has no "
                             "room for message floats")
        self.team = np.array([0] * team_size + [1] * team_size)

        # Received message floats: comm_dim per teammate; none (and no comm block) without teammates.
        n_comm_in = comm_dim * (team_size - 1)
        self._comm_width = n_comm_in
        self.layouts: dict[str, Layout] = {
            "belief": belief_layout(team_size, n_comm_in),
            "detections": detections_layout(self.n, len(field.landmarks), camera.max_line_points, n_comm_in),
            "state": state_layout(team_size, n_comm_in),
            "pixels": pixels_layout(n_comm_in),
        }
        self.state_layout = global_state_layout(self.n)
        cam = imaging.camera
        image_space = spaces.Box(0, N_COLOURS - 1, (cam.image_height, cam.image_width), np.uint8)
        self.observation_spaces = {
            a: (spaces.Dict({"image": image_space, "vector": box(self.layouts["pixels"])})
                if self.obs_modes[a] == "pixels" else box(self.layouts[self.obs_modes[a]]))
            for a in self.possible_agents
        }
        self.action_spaces = {a: spaces.Discrete(N_SKILLS) if self.action_modes[a] == "skills" else motion_space(comm_dim)
                              for a in self.possible_agents}
        self.state_space = box(self.state_layout)
        self._groups = {
            m: np.array([self._index[a] for a in self.possible_agents if self.obs_modes[a] == m], dtype=np.intp)
            for m in OBS_MODES
        }
        dim = motion_space(comm_dim).shape[0]
        self._validator = ActionValidator(dim, skill_agents if skill_agents.any() else None, N_SKILLS)
        self._act = np.zeros((self.n, dim))
        self._skill_agents = np.flatnonzero(skill_agents)
        self._skills = Skills() if len(self._skill_agents) else None
        self._skill_memory: dict[int, object] = {}
        self._camera = GeometricCamera(self.n, self.team, field, robot, camera)
        self._pixels = None  # the pixel camera, built when vision or an observation needs images
        if vision == "pixels" or len(self._groups["pixels"]):
            self._pixels = self._make_pixel_camera()
        self._show = None  # agent whose camera image render() shows beside the field
        self._rewards = RewardFunction(rewards, self.team, field)
        self._referee = Referee(self.possible_agents, team_size, field, robot, referee, self.half_duration,
                                halves, self.end_on_goal)
        self._motor = MotorSystem(self.n, robot, physics, odometry)
        self._radio = Radio(self.team, radio, np.random.default_rng(0))
        self._stack_configs = _resolve_per_agent(stack, StackConfig, self.possible_agents, "stack")
        # Robots that run a stack: those observing beliefs, and those whose skills act on beliefs.
        believers = np.union1d(self._groups["belief"], self._skill_agents).astype(np.intp)
        self._stacks = (TeamStacks(believers, self.team, team_size, [self._stack_configs[self.possible_agents[i]] for i in believers],
                                   localization, self.layouts["belief"], field) if len(believers) else None)
        self._stack_slot = {int(r): k for k, r in enumerate(believers)}
        self._stack_robots = believers.tolist()
        self._no_mail = ((),) * len(believers)  # an empty inbox per stack robot
        self._belief_rows = np.zeros((len(believers), self.layouts["belief"].size), dtype=np.float32)
        self._belief_reader = BeliefReader(self.layouts["belief"])
        self._comm_in = np.zeros((self.n, max(team_size - 1, 0), comm_dim))
        self._send_period = min((c.send_period for c in self._stack_configs.values()), default=6)
        hw = field.half_width
        self._reentry_spots = np.array([(0.0, hw, -math.pi / 2), (0.0, -hw, math.pi / 2)])
        self._world: World | None = None
        self._seed_seq: np.random.SeedSequence | None = None
        self._renderer = None
        self._detections: FrameDetections | None = None
        self.cycle = 0
        shared = Layout(game_blocks())
        # Every layout starts with the shared game blocks, so they are written once for all agents.
        assert all(lay.blocks[: len(shared.blocks)] == shared.blocks for lay in self.layouts.values())
        self._game_width = shared.size
        self._game_cols = game_columns(shared)
        self._half_scale = max(1, self.halves - 1)
        self._inv_removal = 1.0 / max(referee.removal_duration, 1e-9)
        # Rows of the stack robots' belief rows that are the belief observers' observations.
        self._belief_obs_slots = np.array([self._stack_slot[int(i)] for i in self._groups["belief"]], dtype=np.intp)
        # The observers of each mode that has some, with their agent indices as ints.
        self._obs_groups = [(m, idx, idx.tolist()) for m, idx in self._groups.items() if len(idx)]
        # The stack robots as an index into per-robot arrays: a plain slice when every robot runs one.
        self._every_robot_stacks = self._stack_robots == list(range(self.n))
        self._stack_index = slice(None) if self._every_robot_stacks else believers
        # Whether every robot observes beliefs, so the stack rows are the observations in agent order.
        self._all_belief = len(self._groups["belief"]) == self.n and self._every_robot_stacks
        if self._stacks is not None:
            # A stack robot's belief row is its game blocks, its belief blocks and the comm block,
            # side by side: writing them writes every column.
            span = self._stacks.encoder.span
            assert span.start == self._game_width and span.stop + self._comm_width == self.layouts["belief"].size
        self._message_configs = [self._stack_configs[a].message for a in self.possible_agents]
        self._state_order = self._state_slots(self.layouts["state"], self._groups["state"])

    # -- spaces -----------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def layout(self, agent: str) -> Layout:
        """The observation layout of ``agent`` (use ``layout.decode(obs)`` to read an observation)."""
        return self.layouts[self.obs_modes[agent]]

    # -- reset ------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start a new game; ``options`` may place the scene (see the env card)."""
        placement = self._check_options(options or {})
        if seed is not None:
            self._seed_seq = np.random.SeedSequence(seed)
        elif self._seed_seq is None:
            self._seed_seq = np.random.SeedSequence()
        else:
            # Unseeded resets continue deterministically from the last seed.
            self._seed_seq = self._seed_seq.spawn(1)[0]
        children = self._seed_seq.spawn(4 + self.n)
        self._rng_physics, self._rng_camera, self._rng_odometry, self._rng_radio = (
            np.random.Generator(np.random.PCG64(c)) for c in children[:4]
        )
        # One stream per robot's stack, by agent index, so a robot's randomness does not depend
        # on which other robots run stacks.
        stack_rngs = [np.random.Generator(np.random.PCG64(c)) for c in children[4:]]
        self._world = World(self.n, self.field, self.robot, self.physics_config)
        self._motor.reset()
        self._validator.reset()
        self._rewards.reset()
        ref = self._referee
        ref.reset(placement["kickoff"])
        self.agents = list(self.possible_agents)
        self.cycle = 0
        placed = placement["positions"] or placement["ball"] is not None
        if placed:
            ref.start(self._world, placement["game_state"] or "playing", place=True)
            for agent, pose in placement["positions"].items():
                self._world.place_robot(self._index[agent], pose)
            if placement["ball"] is not None:
                self._world.place_ball(placement["ball"], placement["ball_velocity"])
        else:
            ref.start(self._world, placement["game_state"], place=True)
        ref.last_touch_time = ref.time
        self._radio.reset(self._rng_radio)
        self._comm_in[:] = 0.0
        self._ball_rel = self._world.ball_in_robot_frames()
        self._detections = self._observe_cameras(ref.active)
        if self._stacks is not None:
            rows = self._stacks.robots
            self._stacks.reset([stack_rngs[i] for i in rows], self._world.poses[rows].copy())
            self._update_stacks({}, ref.active)
        if self._skills is not None:
            self._skill_memory = {int(i): self._skills.new_memory(int(i) % self.team_size, self.team_size)
                                  for i in self._skill_agents}
        obs = self._observations()
        infos = {a: {"reward_terms": dict.fromkeys(self.reward_config.terms(), 0.0), "events": ()} for a in self.agents}
        return obs, infos

    def _check_options(self, options: dict) -> dict:
        """Validate reset options completely before anything changes."""
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict, got {type(options).__name__}")
        unknown = [k for k in options if k not in RESET_OPTIONS]
        if unknown:
            # PettingZoo's API test passes an arbitrary key and expects reset to accept it, so an
            # unknown key is a warning, not an error; known keys are checked strictly below.
            warnings.warn(f"ignoring unknown reset option(s) {unknown}; known: {RESET_OPTIONS}", stacklevel=3)
        out: dict[str, Any] = {"positions": {}, "ball": None, "ball_velocity": (0.0, 0.0), "kickoff": "red",
                               "game_state": None}
        for agent, pose in (options.get("positions") or {}).items():
            if agent not in self._index:
                raise ValueError(f"positions: unknown agent {agent!r}; agents are {self.possible_agents}")
            p = np.asarray(pose, dtype=np.float64)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise ValueError(f"positions[{agent!r}] must be three finite numbers (x, y, theta), got {pose!r}")
            if not self.field.on_carpet(p[0], p[1]):
                raise ValueError(f"positions[{agent!r}] = {pose!r} is off the carpet")
            out["positions"][agent] = p
        for key in ("ball", "ball_velocity"):
            if key in options:
                v = np.asarray(options[key], dtype=np.float64)
                if v.shape != (2,) or not np.all(np.isfinite(v)):
                    raise ValueError(f"{key} must be two finite numbers, got {options[key]!r}")
                if key == "ball" and not self.field.on_carpet(v[0], v[1]):
                    raise ValueError(f"ball {options[key]!r} is off the carpet")
                out[key] = v
        if "kickoff" in options:
            if options["kickoff"] not in TEAMS:
                raise ValueError(f"kickoff must be 'red' or 'blue', got {options['kickoff']!r}")
            out["kickoff"] = options["kickoff"]
        if "game_state" in options:
            if options["game_state"] not in GAME_STATES[:4]:
                raise ValueError(f"game_state must be one of {GAME_STATES[:4]}, got {options['game_state']!r}")
            out["game_state"] = options["game_state"]
        return out

    # -- step -------------------------------------------------------------------------------------
    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        """Advance one 1/30 s frame with every live agent's action."""
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        world, ref, motor = self._world, self._referee, self._motor
        act = self._validator(actions, self.agents, self._act)
        if self._skills is not None:
            self._run_skills(act)
        events = ref.events
        events.clear()
        active = active_before = ref.active

        # Motor commands; penalized robots and robots in set/initial do not walk.
        walk_world = motor.command(act, ref.walkers(active), world.holder, world.poses)
        kicked = self._kicks_and_grabs(act, active) if ref.state == "playing" else ()

        world.step(walk_world)
        self._ball_rel = world.ball_in_robot_frames()
        ref.update(world, walk_world, self._ball_rel, self.robot.frame_dt, kicked)
        active = ref.active
        motor.stop_removed(active)
        self.cycle += 1

        motor.update_odometry(active, self._rng_odometry)
        self._detections = self._observe_cameras(active)
        inboxes = self._radio_frame(act, active)
        if self._stacks is not None:
            self._update_stacks(inboxes, active, events)
        obs = self._observations()

        ev = tuple(events)
        rewards, terms = self._rewards(ev, kicked, world, ref, active_before, self.agents)
        done = ref.finished
        trunc = self.cycle >= self.max_cycles and not done
        terminations = dict.fromkeys(self.agents, done)
        truncations = dict.fromkeys(self.agents, trunc)
        infos = {a: {"reward_terms": t, "events": ev} for a, t in terms.items()}
        if done or trunc:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def _kicks_and_grabs(self, act: np.ndarray, active: np.ndarray) -> tuple[int, ...]:
        """Fire kicks and take or release the ball; returns the robots whose kick hit the ball."""
        world, motor, ref, p = self._world, self._motor, self._referee, self.physics_config
        rel = self._ball_rel
        n_kicks, n_grabs = motor.requests(act, active)
        kicking, wants = motor.kicking, motor.wanting
        kicked: tuple[int, ...] = ()
        if n_kicks:
            if world.holder >= 0:  # a held ball is kicked by its holder only
                hitter = world.holder if kicking[world.holder] else -1
            else:
                hitter = motor.nearest_in_zone(rel, kicking, p.kick_reach, p.kick_half_width)
            for i in np.flatnonzero(kicking):
                kind, v = motor.kick_velocity(int(i), float(act[i, 5]), world.poses[i], self._rng_physics)
                if i == hitter:
                    world.kick_ball(v)
                    kicked = (int(i),)
                    ref.events.append({"type": "kick", "time": round(ref.time, 6), "agent": self.possible_agents[i],
                                       "kind": ("forward", "left_head", "right_head")[kind],
                                       "speed": round(float(np.hypot(*v)), 4)})
            n_grabs = motor.requests(act, active)[1]  # robots that just kicked are mid-kick: no grab
        if world.holder >= 0:
            if not wants[world.holder]:
                world.release_ball()
        elif not kicked and n_grabs:
            i = motor.nearest_in_zone(rel, wants, p.grab_reach, p.grab_half_width)
            if i >= 0:
                world.grab_ball(i)
                ref.events.append({"type": "grab", "time": round(ref.time, 6), "agent": self.possible_agents[i]})
        return kicked

    # -- cameras ------------------------------------------------------------------------------------
    def _make_pixel_camera(self):
        from envs.soccer.pixel_camera import PixelCamera

        return PixelCamera(self.n, self.team, self.field, self.robot, self.imaging_config, self.detector_config,
                           self.camera_config.max_line_points)

    def _observe_cameras(self, active: np.ndarray) -> FrameDetections:
        w, m = self._world, self._motor
        if self.vision == "pixels":
            return self._pixels.observe(w.poses, m.head_pan, active, w.ball, self._rng_camera,
                                        self._referee.time, m.walk_fractions())
        dets = self._camera.observe(w.poses, m.head_pan, active, w.ball, self._rng_camera)
        if self._pixels is not None and len(self._groups["pixels"]):
            self._pixels.render_scene(w.poses, m.head_pan, active, w.ball)
        return dets

    def show_camera(self, agent: str | None) -> None:
        """Choose the robot whose camera image ``render()`` shows beside the field, with its particles
        and estimated pose when it runs a stack (``None``: none)."""
        if agent is not None:
            self._agent_index(agent)
        self._show = agent

    # -- radio and stacks ---------------------------------------------------------------------------
    def _radio_frame(self, act: np.ndarray, active: np.ndarray) -> dict[int, list[Received]]:
        """Deliver what arrived, then let robots whose turn it is send; returns inboxes by robot.

        Each message is checked (and its scalars decoded) once per receiving config; its robot
        reports are decoded only if somebody asks a world model for them.
        """
        radio, ref = self._radio, self._referee
        now = ref.time
        inboxes: dict[int, list[Received]] = {}
        k, mcfgs = self.team_size, self._message_configs
        active = active.tolist()
        received: dict[tuple[bytes, int], Received] = {}  # one broadcast reaches several teammates
        for i, items in radio.deliver(now).items():
            if not active[i]:
                continue
            mcfg = mcfgs[i]
            msgs = []
            for _, p in items:
                key = (p, id(mcfg))
                msg = received.get(key)
                if msg is None:
                    msg = received[key] = receive(p, mcfg)
                msgs.append(msg)
            inboxes[i] = msgs
            if self.comm_dim:
                for m in msgs:
                    slot = m.sender if m.sender < i % k else m.sender - 1
                    if 0 <= slot < k - 1 and len(m.comm) == self.comm_dim:
                        self._comm_in[i, slot] = m.comm
        if self._stacks is None and not self.comm_dim:
            return inboxes
        period = self._send_period
        for i in range(-self.cycle % period, self.n, period):  # robot i sends when (cycle + i) % period == 0
            if not active[i]:
                continue
            comm = act[i, -self.comm_dim:] if self.comm_dim else ()
            slot = self._stack_slot.get(i)
            if slot is not None:
                mem = self._skill_memory.get(i)  # skills robots announce the role and intent they play
                payload = self._stacks.message(slot, comm, *((int(mem.role), int(mem.intent)) if mem else ()))
            else:
                msg = TeamMessage(sender=i % k, time=now, pose=(0.0, 0.0, 0.0), pose_confidence=0.0,
                                  comm=tuple(float(c) for c in comm))
                payload = encode(msg, mcfgs[i])
            radio.send(i, now, payload)
        return inboxes

    def _update_stacks(self, inboxes: dict[int, list[Received]], active: np.ndarray,
                       events: list[dict] = ()) -> None:
        st, ref = self._stacks, self._referee
        rows = self._stack_index
        penalized = ~active[rows]
        removed = penalized.tolist()
        robots = self._stack_robots
        # The game controller announced a kick-off with automatic placement: every robot knows its
        # team's formation spot (a robot placed by the referee is put exactly there).
        if events and any(e["type"] == "set" and e.get("placed") for e in events):
            formation = ref.formation()
            for k, i in enumerate(robots):
                if not removed[k]:
                    st.relocate(k, formation[i][None, :], 0.05, math.radians(5.0))
        dets = self._detections
        if True in removed:
            percepts = [None if r else dets.percepts(i) for r, i in zip(removed, robots, strict=True)]
        elif dets.source is not None and self._every_robot_stacks:
            percepts = dets.source  # pixel vision's Percepts of every robot, as percepts(i) gives them
        else:  # the usual frame: every stack robot is on the field
            percepts = list(map(dets.percepts, robots))
        mail = list(map(inboxes.get, robots, self._no_mail)) if inboxes else list(self._no_mail)
        st.update(ref.time, self._motor.odometry[rows], percepts, mail, penalized, self._reentry_spots)

    def _run_skills(self, act: np.ndarray) -> None:
        """Each skills robot's chosen skill, run on its last belief, becomes its motion action."""
        scratch = np.zeros(act.shape[1], dtype=np.float32)
        for i in self._skill_agents:
            frame = self._belief_reader.frame(self._belief_rows[self._stack_slot[int(i)]])
            scratch[:] = 0.0
            self._skills.act(int(self._validator.skills[i]), frame, self._skill_memory[int(i)], out=scratch)
            act[i] = scratch

    def stack(self, agent: str) -> RobotStack:
        """``agent``'s robot stack (pose estimate, world model, particles), for inspection.

        Only robots observing in ``belief`` mode run a stack.
        """
        i = self._agent_index(agent)
        if i not in self._stack_slot:
            raise ValueError(f"{agent} runs no stack: stacks run for agents with obs_mode 'belief' or action_mode "
                             f"'skills' (its obs_mode is {self.obs_modes[agent]!r})")
        if self._world is None:
            raise RuntimeError("stack() called before reset()")
        return self._stacks.views[self._stack_slot[i]]

    # -- observations -----------------------------------------------------------------------------
    def _observations(self) -> dict[str, np.ndarray]:
        if self._stacks is not None:
            # Every stack robot's belief row, once per frame: the belief observations and the
            # skills both read it.
            lay = self.layouts["belief"]
            rows = self._belief_rows
            self._write_game_blocks(lay, rows, self._stacks.robots)  # every column is written: no zeroing
            self._stacks.write_beliefs(rows)
            if self._comm_width:
                rows[:, lay.slices["comm"]] = self._comm_in[self._stacks.robots].reshape(len(rows), -1)
            clip_rows(rows, lay.low, lay.high)
            if self._all_belief:  # every robot observes its own stack row: one copy, split into rows
                return dict(zip(self.possible_agents, rows.copy(), strict=True))
        out: list = [None] * self.n  # each robot's observation, by agent index
        for mode, idx, agents in self._obs_groups:
            layout = self.layouts[mode]
            if mode == "belief":  # the stack rows above are these robots' observations
                for i, row in zip(agents, self._belief_rows[self._belief_obs_slots], strict=True):
                    out[i] = row
                continue
            rows = np.zeros((len(idx), layout.size), dtype=np.float32)
            self._write_game_blocks(layout, rows, idx)
            if mode == "pixels":
                pass  # the image is added below; the vector holds the game blocks (and comm)
            elif mode == "detections":
                self._write_detections(layout, rows, idx)
            else:
                self._write_state(layout, rows, idx)
            if self._comm_width:
                rows[:, layout.slices["comm"]] = self._comm_in[idx].reshape(len(idx), -1)
            if mode == "pixels":
                images = self._pixels.images(self._rng_camera)
                for i, row in zip(agents, rows, strict=True):
                    out[i] = {"image": images[i].copy(), "vector": row}
                continue
            # Bounds hold by construction; this enforces them cheaply against rounding at the edges.
            clip_rows(rows, layout.low, layout.high)
            for i, row in zip(agents, rows, strict=True):
                out[i] = row
        return dict(zip(self.possible_agents, out, strict=True))

    def _write_game_blocks(self, layout: Layout, rows: np.ndarray, idx: np.ndarray) -> None:
        """The shared game blocks (the same first columns in every layout) of robots ``idx`` into ``rows``."""
        ref, motor = self._referee, self._motor
        score = ref.score
        write_game_rows(rows, idx, self._game_cols, self._game_width, GAME_STATES.index(ref.state), ref.penalty_left,
                        self._inv_removal, self.team, TEAMS.index(ref.kickoff_team), score["red"], score["blue"],
                        ref.clock / self.half_duration, (ref.half - 1) / self._half_scale, motor.odometry,
                        motor.head_pan, self._world.holder, motor.kick_timer, ref.hold_time)

    def _write_detections(self, layout: Layout, rows: np.ndarray, idx: np.ndarray) -> None:
        d, c = self._detections, layout.slices
        write_detection_rows(rows, idx, self.team, TEAM_RED, d.ball, d.robots, d.landmarks, d.lines, c["ball"].start,
                             c["robots"].start, c["landmarks"].start, c["lines"].start)

    def _state_slots(self, layout: Layout, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which robot each ``state`` observer sees in each robot slot (itself, its teammates, its
        opponents), and the first column of each slot in ``layout``."""
        k = self.team_size
        order = []
        for i in idx:
            t = self.team[i]
            mates = [j for j in range(t * k, (t + 1) * k) if j != i]
            order.append([i, *mates, *range((1 - t) * k, (2 - t) * k)])
        c = layout.slices
        cols = [c["self"].start] + [c["teammates"].start + ROBOT_FEATURES * m for m in range(k - 1)] + [
            c["opponents"].start + ROBOT_FEATURES * m for m in range(k)]
        return np.array(order, dtype=np.intp).reshape(len(idx), self.n), np.array(cols, dtype=np.intp)

    def _write_state(self, layout: Layout, rows: np.ndarray, idx: np.ndarray) -> None:
        w = self._world
        order, cols = self._state_order
        write_state_rows(rows, self.team[idx] == 1, order, cols, layout.slices["ball_state"].start, w.poses,
                         w.velocities, self._referee.penalty_left, w.ball, w.ball_velocity)

    def state(self) -> np.ndarray:
        """Ground truth in the field frame (see ``state_space``), for centralized critics."""
        if self._world is None:
            raise RuntimeError("state() called before reset()")
        L, ref, w = self.state_layout, self._referee, self._world
        out = np.zeros(L.size, dtype=np.float32)
        everyone = np.arange(self.n, dtype=np.intp)
        write_state_rows(out[None, :], np.zeros(1, dtype=bool), everyone[None, :],
                         L.slices["robots"].start + ROBOT_FEATURES * everyone, L.slices["ball_state"].start, w.poses,
                         w.velocities, ref.penalty_left, w.ball, w.ball_velocity)
        L.view(out, "game_state")[GAME_STATES.index(ref.state)] = 1.0
        L.view(out, "score")[:] = (ref.score["red"], ref.score["blue"])
        L.view(out, "clock")[...] = ref.clock / self.half_duration
        L.view(out, "kickoff_red")[...] = ref.kickoff_team == "red"
        np.clip(out, L.low, L.high, out=out)
        return out

    # -- inspection and the referee's hand ----------------------------------------------------------
    def truth(self) -> Truth:
        """A snapshot of the true world; policies never see it."""
        if self._world is None:
            raise RuntimeError("truth() called before reset()")
        w, ref = self._world, self._referee
        return Truth(
            agents=tuple(self.possible_agents),
            poses=w.poses.copy(),
            velocities=w.velocities.copy(),
            head_pans=self._motor.head_pan.copy(),
            ball=w.ball.copy(),
            ball_velocity=w.ball_velocity.copy(),
            ball_holder=self.possible_agents[w.holder] if w.holder >= 0 else None,
            penalized={a: float(ref.penalty_left[i]) for i, a in enumerate(self.possible_agents) if ref.penalty_left[i] > 0},
            penalty_reasons={a: ref.penalty_reason[i] for i, a in enumerate(self.possible_agents) if ref.penalty_left[i] > 0},
            score=dict(ref.score),
            game_state=ref.state,
            kickoff_team=ref.kickoff_team,
            half=ref.half,
            clock=float(ref.clock),
            time=float(ref.time),
            cycle=self.cycle,
        )

    def percepts(self, agent: str) -> Percepts:
        """What ``agent``'s camera detected in the last frame (for debugging and rendering)."""
        if self._detections is None:
            raise RuntimeError("percepts() called before reset()")
        return self._detections.percepts(self._agent_index(agent))

    def place(self, agent: str, pose: tuple[float, float, float]) -> None:
        """Move a robot between steps as a referee's hand would; the robot is not told."""
        if self._world is None:
            raise RuntimeError("place() called before reset()")
        i = self._agent_index(agent)
        p = np.asarray(pose, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"pose for {agent} must be three finite numbers (x, y, theta), got {pose!r}")
        if not self.field.on_carpet(p[0], p[1]):
            raise ValueError(f"pose {pose!r} for {agent} is off the carpet")
        self._world.place_robot(i, p)
        self._ball_rel = self._world.ball_in_robot_frames()

    def _agent_index(self, agent: str) -> int:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return self._index[agent]

    # -- rendering --------------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """Draw the field (``rgb_array`` returns the frame; ``human`` shows a window)."""
        if self.render_mode is None:
            warnings.warn("render() called with render_mode=None; pass render_mode to the env", stacklevel=2)
            return None
        if self._world is None:
            raise RuntimeError("render() called before reset()")
        if self._renderer is None:
            from envs.soccer.render import Renderer

            self._renderer = Renderer(self.field, self.robot, self.render_mode)
        percepts = {a: self._detections.percepts(i) for i, a in enumerate(self.possible_agents)}
        panels = None
        if self._show is not None:
            if self._pixels is None:
                self._pixels = self._make_pixel_camera()
            if self._pixels.scene is None or self.vision != "pixels":
                w = self._world
                self._pixels.render_scene(w.poses, self._motor.head_pan, self._referee.active, w.ball)
            panels = {f"{self._show} camera": self._pixels.image(self._index[self._show])}
        overlays = None
        if self._show is not None and self._index[self._show] in self._stack_slot:
            st = self.stack(self._show)  # its particles and estimated pose, beside the true robot
            overlays = {self._show: {"particles": st.particles, "pose": st.pose_estimate}}
        frame = self._renderer.draw(self.truth(), percepts, self.camera_config.robot_range, extra_panels=panels,
                                    overlays=overlays)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
