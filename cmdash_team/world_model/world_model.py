"""The world model of one robot: robot models, the ball, teammates' reports, and the hierarchy.

Everything is in the field frame, projected with the robot's own pose estimate; nothing here
knows the simulator's truth. Each quantity keeps its estimates by source, and a query picks the
most informative one in the order of the report's section 4: own recent vision, then teammates'
reports (if newer than the own memory), then own older memory carried forward by prediction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from cmdash_team.messaging.message import (
    BallReport,
    MessageConfig,
    Received,
    RobotReport,
    TeamMessage,
    encode,
    finish_message,
    message_buffer,
    wrapped_heading,
)
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN, Percepts
from cmdash_team.world_model import kernels as K
from cmdash_team.world_model.ball import BallModel
from cmdash_team.world_model.config import WorldModelConfig
from cmdash_team.world_model.estimates import Estimate, Source, TeammateInfo
from cmdash_team.world_model.robot_models import RobotModel
from cmdash_team.world_model.store import WorldArrays

_NO_DETECTIONS = np.zeros((0, 3))


class WorldModel:
    """What one robot believes about the robots and the ball around it.

    Args:
        team: The robot's own team, ``TEAM_RED`` (0) or ``TEAM_BLUE`` (1); decides who is an opponent.
        robot_id: The robot's index within its team (its own messages are ignored if echoed back).
        config: Parameters; ``WorldModelConfig()`` if omitted.
        arrays: State arrays shared by a batch of world models (see :func:`update_world_models`),
            whose row ``row`` this world model uses (made with ``config``); its own if omitted.
        row: This world model's row in ``arrays``.
    """

    def __init__(self, team: int, robot_id: int = 0, config: WorldModelConfig | None = None, *,
                 arrays: WorldArrays | None = None, row: int = 0) -> None:
        if team not in (TEAM_RED, TEAM_BLUE):
            raise ValueError(f"team must be TEAM_RED (0) or TEAM_BLUE (1), got {team!r}")
        self.team = team
        self.robot_id = robot_id
        self.config = cfg = config if config is not None else WorldModelConfig()
        if arrays is None:
            arrays, row = WorldArrays([cfg]), 0
        elif arrays.configs[row] != cfg:
            raise ValueError("the world model's config must be the one its row of the arrays was made with")
        self._arrays, self._row = arrays, row
        self._ball = BallModel(arrays, row)
        self._min_samples = float(cfg.min_velocity_samples)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self._arrays.reset(self._row)
        self._views: dict[int, RobotModel] = {}
        self._messages: dict[int, TeamMessage | Received] = {}  # sender -> its latest message
        self._mate_rows: dict[int, int] = {}  # sender -> its row of the message table
        self._rows_key: tuple[int, bool] | None = None
        self._rows: list[tuple] = []
        self._mate_balls_frame = -1
        self._mate_balls: list[tuple] = []
        self._values_frame = -1
        self._values: list[list[float]] = []

    # -- per frame ----------------------------------------------------------------------------------
    def update(self, time: float, pose_estimate: Sequence[float] | np.ndarray, pose_confidence: float,
               percepts: Percepts, teammate_messages: Iterable[TeamMessage | Received] = ()) -> None:
        """Fold one camera frame and the newly received team messages into the model.

        Args:
            time: Frame time (s); must not go backwards between resets.
            pose_estimate: The robot's own pose estimate ``(x, y, theta)`` (m, rad).
            pose_confidence: Localization confidence in [0, 1]; low confidence widens uncertainties.
            percepts: This frame's detections (robot frame).
            teammate_messages: Messages delivered since the last frame (decoded, or checked by
                :func:`~cmdash_team.messaging.message.receive`).

        Raises:
            ValueError: ``time`` went backwards, or the pose is not finite.
        """
        update_world_models([self], time, [pose_estimate], [pose_confidence], [percepts], [teammate_messages])

    def _take_messages(self, teammate_messages: Iterable[TeamMessage | Received]) -> None:
        """Take the messages delivered with a frame the world model took: each teammate's latest is
        written into its row of the message table (rows in first-heard order)."""
        messages, rows, me = self._messages, self._mate_rows, self.robot_id
        for msg in teammate_messages:
            sender = msg.sender
            if sender == me:
                continue
            old = messages.get(sender)
            if old is None or msg.time >= old.time:  # a late, older message must not replace a newer one
                messages[sender] = msg
                i = rows.get(sender)
                if i is None:
                    i = rows[sender] = self._arrays.add_mate(self._row)
                self._arrays.write_message(self._row, i, msg.fields if type(msg) is Received else _message_fields(msg))

    def _latest_messages(self) -> Iterable[TeamMessage]:
        """Each teammate's latest message, whole: a :class:`Received` one is decoded (once) when first asked for."""
        messages = self._messages
        for sender, msg in messages.items():
            if type(msg) is Received:
                messages[sender] = msg.message()
        return messages.values()

    # -- state --------------------------------------------------------------------------------------
    # The latest frame's time, pose and confidence live in the arrays' frame row (the kernel writes
    # them), and its count of frames taken tells cached per-frame values when they are stale.
    @property
    def _time(self) -> float:
        return self._arrays.frames.item(self._row, K.F_TIME)

    @property
    def _pose(self) -> tuple[float, float, float]:
        return tuple(self._arrays.frames[self._row, K.F_X : K.F_THETA + 1].tolist())

    @property
    def _confidence(self) -> float:
        return self._arrays.frames.item(self._row, K.F_CONFIDENCE)

    @property
    def _frame_id(self) -> int:
        return self._arrays.counts.item(self._row, K.C_FRAME)

    @property
    def time(self) -> float:
        """Time of the latest update (s)."""
        return self._time

    @property
    def pose(self) -> np.ndarray:
        """``(3,)`` the pose estimate of the latest update (m, rad)."""
        return np.array(self._pose)

    @property
    def pose_values(self) -> tuple[float, float, float]:
        """:attr:`pose` as plain floats ``(x, y, theta)``, for per-frame readers (m, rad)."""
        return self._pose

    @property
    def pose_confidence(self) -> float:
        """Localization confidence of the latest update, in [0, 1]."""
        return self._confidence

    @property
    def opponent_team(self) -> int:
        """The other team's colour."""
        return TEAM_BLUE if self.team == TEAM_RED else TEAM_RED

    @property
    def robots(self) -> list[RobotModel]:
        """The own robot models (section 4.1), as a new list (the same view object for a model every call)."""
        views, live, out = self._views, {}, []
        for r in self.robot_values():
            mid = int(r[K.V_ID])
            view = views.get(mid)
            if view is None:
                view = RobotModel(self._arrays, self._row, mid)
            live[mid] = view
            out.append(view)
        self._views = live
        return out

    def robot_values(self) -> list[list[float]]:
        """The own robot models as plain-float rows (columns ``kernels.V_*``), in model order.

        For per-frame readers (the belief encoder, :meth:`to_message`): position, velocity (only
        for models in view, as ``RobotModel.velocity``), team, age and id. Computed once per frame.
        """
        if self._values_frame != self._frame_id:
            a, k = self._arrays, self._row
            self._values = K.model_values(a.models[k], a.counts[k, K.C_COUNT], self._min_samples).tolist()
            self._values_frame = self._frame_id
        return self._values

    def _model_view(self, model_id: int) -> RobotModel:
        view = self._views.get(model_id)
        if view is None:
            view = self._views[model_id] = RobotModel(self._arrays, self._row, model_id)
        return view

    @property
    def ball(self) -> BallModel:
        """The own ball filter (own vision and its prediction); see :meth:`best_ball` for the hierarchy."""
        return self._ball

    # -- the hierarchy: ball ------------------------------------------------------------------------
    def _pose_sigma(self, confidence: float) -> float:
        return (1.0 - confidence) * self.config.pose_sigma_at_zero_confidence

    def own_ball_estimate(self) -> Estimate | None:
        """The own ball filter as an estimate (``VISION`` or ``MEMORY``), or ``None`` if it has none."""
        b = self._ball
        if not b.valid:
            return None
        return Estimate(b.position, b.velocity, b.age, b.uncertainty, b.source)

    def _mate_ball_array(self) -> np.ndarray:
        a, k = self._arrays, self._row
        return K.mate_balls(a.params[k], a.mates[k], a.counts[k, K.C_MATES], self._time)

    def _mate_ball_rows(self) -> list[tuple]:
        # Teammates' ball reports as (x, y, vx, vy, age, sigma, sender) plain-float rows, rolled
        # forward once per update() and cached (the kernel that writes belief rows makes the same).
        if self._mate_balls_frame != self._frame_id:
            self._mate_balls = [(*r[:K.MB_SENDER], int(r[K.MB_SENDER])) for r in self._mate_ball_array().tolist()]
            self._mate_balls_frame = self._frame_id
        return self._mate_balls

    def teammate_ball_estimates(self) -> list[Estimate]:
        """Teammates' ball reports younger than ``teammate_max_age``, rolled forward to now."""
        return [Estimate(np.array((x, y)), np.array((vx, vy)), age, sigma, Source.TEAMMATE, sender=sender)
                for x, y, vx, vy, age, sigma, sender in self._mate_ball_rows()]

    def teammate_ball_positions(self) -> dict[int, tuple[float, float]]:
        """Sender id to ``(x, y)`` of :meth:`teammate_ball_estimates`, as plain floats (m)."""
        return {r[6]: (r[0], r[1]) for r in self._mate_ball_rows()}

    def ball_estimates(self) -> list[Estimate]:
        """Every ball estimate, own and teammates', unordered."""
        own = self.own_ball_estimate()
        return ([own] if own is not None else []) + self.teammate_ball_estimates()

    def best_ball_values(self) -> tuple[float, float, float, float, float, float, Source, int] | None:
        """:meth:`best_ball` as plain values ``(x, y, vx, vy, age, uncertainty, source, sender)``, or ``None``.

        For per-frame readers (the belief encoder) that would only unpack the :class:`Estimate`.
        """
        a, k = self._arrays, self._row
        best = K.best_ball(a.params[k], a.balls[k], self._mate_ball_array()).tolist()
        if best[K.BB_SOURCE] < 0:
            return None
        return (*best[: K.BB_SOURCE], Source(int(best[K.BB_SOURCE])), int(best[K.BB_SENDER]))

    def best_ball(self) -> Estimate | None:
        """The most informative ball estimate, or ``None`` if nobody knows where the ball is.

        Own recent vision wins; otherwise the teammates' report with the lowest uncertainty, if it
        is newer than the own memory; otherwise the own memory.
        """
        best = self.best_ball_values()
        if best is None:
            return None
        x, y, vx, vy, age, sigma, source, sender = best
        return Estimate(np.array((x, y)), np.array((vx, vy)), age, sigma, source, sender=sender)

    def ball_occluded_by(self) -> RobotModel | None:
        """The robot model now standing where the ball was last seen, or ``None``.

        Answers section 5's case "the ball was last seen where a robot now stands": the ball is
        not seen this frame, and a model seen no earlier than the ball's last sighting lies within
        one modelled radius of the last-seen ball position. The nearest such model is returned.
        """
        j = self._occluder_index()
        return None if j < 0 else self._model_view(int(self._arrays.models[self._row, j, K.M_ID]))

    def _occluder_index(self) -> int:
        a, k = self._arrays, self._row
        return K.ball_occluder(a.params[k], a.balls[k], a.models[k], a.counts[k, K.C_COUNT])

    def ball_occluder_position(self) -> tuple[float, float] | None:
        """``(x, y)`` of :meth:`ball_occluded_by`'s model as plain floats (m), or ``None``."""
        j = self._occluder_index()
        if j < 0:
            return None
        x, y = self._arrays.models[self._row, j, K.M_X : K.M_Y + 1].tolist()
        return x, y

    # -- the hierarchy: robots ----------------------------------------------------------------------
    def teammates(self, max_age: float | None = None) -> dict[int, TeammateInfo]:
        """What teammates' latest messages say about themselves, by sender id.

        Args:
            max_age: Drop messages older than this (s); ``teammate_max_age`` if omitted.
        """
        return {msg.sender: TeammateInfo(msg.sender, np.array(msg.pose), msg.pose_confidence, age, msg.role,
                                         msg.intent, msg.comm)
                for msg, age in self.teammate_messages(max_age)}

    def teammate_messages(self, max_age: float | None = None) -> list[tuple[TeamMessage, float]]:
        """Each teammate's latest message and its age (s), for the teammates :meth:`teammates` returns.

        Args:
            max_age: Drop messages older than this (s); ``teammate_max_age`` if omitted.
        """
        limit = self.config.teammate_max_age if max_age is None else max_age
        now = self._time
        out = []
        for msg in self._latest_messages():
            age = now - msg.time
            age = age if age > 0.0 else 0.0  # max(0.0, age) without the call
            if age <= limit:
                out.append((msg, age))
        return out

    def robot_estimates(self, include_reports: bool = True) -> list[Estimate]:
        """One estimate per robot believed to be on the field (other than this one).

        Own models seen recently come first; then teammates' own poses and the robots their
        messages report; then own older models. A later candidate closer than the match distance
        to an earlier one is the same robot and is dropped, except that a teammate's report
        replaces an own older model when the report is newer.

        Args:
            include_reports: Also use teammates' messages (False: own models only).
        """
        return [self._row_estimate(row) for row in self._robot_rows(include_reports)]

    def _robot_rows(self, include_reports: bool) -> list[tuple]:
        # Rows (x, y, age, sigma, source, team, sender, model, velocity) in plain floats, merged once
        # per frame and cached: behaviours ask several corridor questions per frame, and Estimates
        # (with their arrays) are only built for what a caller actually receives.
        key = (self._frame_id, include_reports)
        if self._rows_key == key:
            return self._rows
        cfg, now = self.config, self._time
        growth, base = cfg.robot_sigma_growth, cfg.robot_sigma + self._pose_sigma(self._confidence)
        recent = cfg.vision_recent_age
        vision, memory = [], []
        for r in self.robot_values():
            x, y, age, team, m = r[K.V_X], r[K.V_Y], r[K.V_AGE], int(r[K.V_TEAM]), self._model_view(int(r[K.V_ID]))
            if age <= recent:
                vision.append((x, y, age, base + growth * age, Source.VISION, team, -1, m, None))
            else:
                memory.append((x, y, age, base + growth * age, Source.MEMORY, team, -1, m, None))
        if not include_reports:
            rows = vision + memory
        else:
            match2 = cfg.match_distance ** 2
            own_x, own_y = self._pose[0], self._pose[1]
            msgs = [m for m in self._latest_messages() if now - m.time <= cfg.teammate_max_age]
            # Teammates' own poses first: a robot knows where it is better than others see it.
            reports = []
            for msg in msgs:
                age = max(0.0, now - msg.time)
                reports.append((msg.pose[0], msg.pose[1], age, self._pose_sigma(msg.pose_confidence) + growth * age,
                                Source.TEAMMATE, self.team, msg.sender, None, None))
            for msg in msgs:
                dt = max(0.0, now - msg.time)
                sender_sigma = cfg.robot_sigma + self._pose_sigma(msg.pose_confidence)
                for r in msg.robots:
                    age = dt + r.age
                    x, y = r.position
                    if (age > cfg.teammate_max_age or (x - own_x) ** 2 + (y - own_y) ** 2 < match2  # this robot
                            or _near(x, y, reports, match2)):
                        continue
                    reports.append((x, y, age, sender_sigma + growth * age, Source.TEAMMATE, r.team, msg.sender,
                                    None, r.velocity))
            rows = vision + [r for r in reports if not _near(r[0], r[1], vision, match2)]
            for row in memory:
                x, y, age = row[0], row[1], row[2]
                clash = [o for o in rows if o[4] == Source.TEAMMATE and (o[0] - x) ** 2 + (o[1] - y) ** 2 < match2]
                if not clash:
                    rows.append(row)
                elif all(o[2] >= age for o in clash):
                    # Own memory is newer than every report of that robot: it is the better estimate.
                    rows = [o for o in rows if all(o is not c for c in clash)]
                    rows.append(row)
        self._rows_key, self._rows = key, rows
        return rows

    @staticmethod
    def _row_estimate(row: tuple) -> Estimate:
        x, y, age, sigma, source, team, sender, model, velocity = row
        if model is not None:
            v = model.velocity
        else:
            v = None if velocity is None else np.array(velocity)
        return Estimate(np.array((x, y)), v, age, sigma, source, team, sender, model)

    def nearest_in_corridor(self, length: float, half_width: float, *, heading: float | None = None,
                            teams: Iterable[int] | None = None, include_reports: bool = True) -> Estimate | None:
        """The nearest robot whose centre lies in a corridor ahead of this robot.

        The corridor starts at the robot's position and runs ``length`` along ``heading``, reaching
        ``half_width`` to each side of its axis (measured to robot centres, so include the radii
        of both robots in ``half_width``).

        Args:
            length: Corridor length (m).
            half_width: Half the corridor width (m).
            heading: Field-frame direction of the corridor (rad); the pose heading if omitted.
            teams: Team colours to consider (e.g. ``(opponent, TEAM_UNKNOWN)``); all if omitted.
            include_reports: Also consider teammates' reports (see :meth:`robot_estimates`).

        Returns:
            The estimate with the smallest distance along the corridor, or ``None``.
        """
        px, py, pth = self._pose
        h = pth if heading is None else heading
        c, s = math.cos(h), math.sin(h)
        allowed = None if teams is None else set(teams)
        best, best_a = None, math.inf
        for row in self._robot_rows(include_reports):
            if allowed is not None and row[5] not in allowed:
                continue
            dx, dy = row[0] - px, row[1] - py
            ahead = dx * c + dy * s
            if 0.0 < ahead <= length and abs(dy * c - dx * s) <= half_width and ahead < best_a:
                best, best_a = row, ahead
        return None if best is None else self._row_estimate(best)

    def nearest_opponent_ahead(self, length: float, half_width: float, include_unknown: bool = True,
                               heading: float | None = None) -> Estimate | None:
        """The nearest opponent (or unknown-colour robot) in the corridor ahead (see :meth:`nearest_in_corridor`)."""
        teams = (self.opponent_team, TEAM_UNKNOWN) if include_unknown else (self.opponent_team,)
        return self.nearest_in_corridor(length, half_width, heading=heading, teams=teams)

    # -- messages -----------------------------------------------------------------------------------
    def to_message(self, role: int = 0, intent: int = 0, comm: Sequence[float] = (), max_robots: int = 4,
                   moving_opponent_speed: float | None = None) -> TeamMessage:
        """This robot's message for its teammates: pose, own ball estimate and freshest robot models.

        Only own estimates are sent, never relayed teammates' reports, so no report echoes around the
        team and ages stay honest.

        Args:
            role: Role to announce.
            intent: Intent to announce.
            comm: Learned communication vector (values in [-1, 1]).
            max_robots: Most robot models to include (the freshest first).
            moving_opponent_speed: When set, opponents in view moving at least this fast (m/s) go
                first, fastest first, so the message cap never drops them (section 6 of the report:
                telling teammates about moving opponents). ``None`` sends the freshest models.
        """
        b = self._ball
        ball = BallReport((b.x, b.y), (b.vx, b.vy), b.age, b.uncertainty) if b.valid else None
        robots = [RobotReport((x, y), v, team, age) for x, y, team, age, v in self._reported_rows(
            max_robots, moving_opponent_speed)]
        return TeamMessage(sender=self.robot_id, time=self._time, pose=self._pose, pose_confidence=self._confidence,
                           ball=ball, robots=tuple(robots), role=int(role), intent=int(intent), comm=tuple(comm))

    def message_bytes(self, role: int, intent: int, comm: tuple[float, ...], max_robots: int,
                      moving_opponent_speed: float | None, config: MessageConfig) -> bytes:
        """``encode(self.to_message(role, intent, comm, max_robots, moving_opponent_speed), config)``,
        packed from the world model's rows in one compiled call without building the message (what
        a stack sends every few frames; with ``moving_opponent_speed`` set, through the message).

        Raises:
            ValueError: As :func:`encode`, for a message that cannot be encoded.
        """
        data, role, intent = None, int(role), int(intent)
        if moving_opponent_speed is None and max_robots >= 0:
            a, k = self._arrays, self._row
            count = a.counts.item(k, K.C_COUNT)
            has_ball = a.balls.item(k, K.B_VALID) != 0.0
            out = message_buffer(self.robot_id, role, intent, has_ball, min(count, max_robots), comm, config)
            if out is not None:
                theta = wrapped_heading(a.frames.item(k, K.F_THETA))
                if K.pack_message(a.models, a.balls, a.frames, k, count, self._min_samples, max_robots, theta,
                                  self.robot_id, role, intent, len(comm), out):
                    data = finish_message(out, comm)
        if data is None:  # moving opponents first, or not encodable: encode() says why
            data = encode(self.to_message(role, intent, comm, max_robots, moving_opponent_speed), config)
        return data

    def _reported_rows(self, max_robots: int, moving_opponent_speed: float | None) -> list[tuple]:
        """The robot models a message reports, as ``(x, y, team, age, velocity or None)``, in order.

        See :meth:`to_message` for which models and in which order.
        """
        # Velocities only for models in view, as the report shows them: (x, y, team, age, velocity).
        rows = [(x, y, int(team), age, (vx, vy) if has_velocity else None)
                for x, y, has_velocity, vx, vy, team, age, _ in self.robot_values()]  # the V_* columns in order
        if moving_opponent_speed is None:
            rows.sort(key=lambda r: r[3])
        else:
            opp = self.opponent_team

            def speed(r: tuple) -> float:
                v = r[4]
                return math.hypot(*v) if v is not None and r[2] == opp else 0.0

            moving = [r for r in rows if speed(r) >= moving_opponent_speed]
            moving.sort(key=lambda r: -speed(r))
            rest = sorted((r for r in rows if speed(r) < moving_opponent_speed), key=lambda r: r[3])
            rows = moving + rest
        return rows[:max_robots]


def _message_fields(msg: TeamMessage) -> tuple[float, ...]:
    """A decoded message's row of the message table (as :attr:`Received.fields`)."""
    x, y, th = msg.pose
    rep = msg.ball
    if rep is None:
        ball = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    else:
        (bx, by), (bvx, bvy) = rep.position, rep.velocity
        ball = (1.0, bx, by, bvx, bvy, rep.age, rep.std)
    return (msg.sender, msg.time, x, y, th, msg.pose_confidence, msg.role, msg.intent, *ball)


def _near(x: float, y: float, rows: list[tuple], d2: float) -> bool:
    """Whether any row's position (its first two items) lies closer than sqrt(d2) to (x, y)."""
    for r in rows:
        dx, dy = r[0] - x, r[1] - y
        if dx * dx + dy * dy < d2:
            return True
    return False


def update_world_models(world_models: Sequence[WorldModel], time: float,
                        poses: Sequence[Sequence[float]] | np.ndarray, confidences: Sequence[float] | np.ndarray,
                        percepts: Sequence[Percepts | None],
                        inboxes: Sequence[Iterable[TeamMessage | Received]]) -> None:
    """One camera frame for world models that share one :class:`WorldArrays`, in one kernel call.

    The batch form of :meth:`WorldModel.update` (which calls it with one world model): a world
    model whose percepts are ``None`` (a penalized robot) skips the frame. Every input is checked
    before any world model changes.

    Args:
        world_models: The world models, rows of one ``WorldArrays``.
        time: Frame time (s).
        poses: ``(n, 3)`` each one's pose estimate (m, rad); confidences: ``(n,)`` their
            localization confidences (clamped to [0, 1]). Arrays of float64 are read as they are.
        percepts: Each one's percepts, or ``None``.
        inboxes: The messages delivered to each one.

    Raises:
        ValueError: ``time`` went backwards for one of them, or a pose is not finite.
    """
    n = len(world_models)
    poses = _float_rows(poses, (n, 3), "pose estimates")
    confidences = _float_rows(confidences, (n,), "confidences")
    inputs: list[float] = []  # the kernel's input rows, one after another
    mail = []  # (world model, messages) of each world model that takes the frame with messages
    dets, start = [], 0
    for i, (wm, pc, inbox) in enumerate(zip(world_models, percepts, inboxes, strict=True)):
        if pc is None:
            continue
        robots = pc.robots
        stop = start + len(robots)
        if stop > start:
            dets.append(robots)
        ball = pc.ball
        if ball is None:
            inputs += (wm._row, start, stop, i, pc.head_pan, 0.0, 0.0, 0.0)
        else:
            inputs += (wm._row, start, stop, i, pc.head_pan, 1.0, ball[0], ball[1])
        if inbox:
            mail.append((wm, inbox))
        start = stop
    count = len(inputs) // K.N_INPUT_FIELDS
    if not count:
        return
    # np.concatenate copies even one array: the kernel projects the detections in place.
    world_models[0]._arrays.update(inputs, count, float(time), poses, confidences,
                                   np.concatenate(dets, dtype=np.float64) if dets else _NO_DETECTIONS)
    for wm, inbox in mail:
        wm._take_messages(inbox)


def _float_rows(values: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``values`` as a C-contiguous float64 array of ``shape`` (an array that is one comes back as it is)."""
    try:
        out = np.ascontiguousarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} are not numeric: {exc}") from None
    if out.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {out.shape}")
    return out
