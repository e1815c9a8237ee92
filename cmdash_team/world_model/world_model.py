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

from cmdash_team.messaging.message import BallReport, RobotReport, TeamMessage
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN, Percepts
from cmdash_team.world_model.ball import BallModel, roll
from cmdash_team.world_model.config import WorldModelConfig
from cmdash_team.world_model.estimates import Estimate, Source, TeammateInfo
from cmdash_team.world_model.robot_models import RobotModel, RobotTracker
from cmdash_team.world_model.view import ViewWedge


class WorldModel:
    """What one robot believes about the robots and the ball around it.

    Args:
        team: The robot's own team, ``TEAM_RED`` (0) or ``TEAM_BLUE`` (1); decides who is an opponent.
        robot_id: The robot's index within its team (its own messages are ignored if echoed back).
        config: Parameters; ``WorldModelConfig()`` if omitted.
    """

    def __init__(self, team: int, robot_id: int = 0, config: WorldModelConfig | None = None) -> None:
        if team not in (TEAM_RED, TEAM_BLUE):
            raise ValueError(f"team must be TEAM_RED (0) or TEAM_BLUE (1), got {team!r}")
        self.team = team
        self.robot_id = robot_id
        self.config = cfg = config if config is not None else WorldModelConfig()
        self._tracker = RobotTracker(cfg)
        self._ball = BallModel(cfg)
        self._view = ViewWedge(cfg.fov_horizontal / 2 - cfg.fov_margin)
        self._detections: list[tuple[float, float, int]] = []
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self._tracker.reset()
        self._ball.reset()
        self._messages: dict[int, TeamMessage] = {}
        self._time = 0.0
        self._pose = (0.0, 0.0, 0.0)
        self._confidence = 0.0
        self._started = False
        self._frame_id = 0
        self._rows_key: tuple[int, bool] | None = None
        self._rows: list[tuple] = []
        self._mate_balls_frame = -1
        self._mate_balls: list[tuple] = []

    # -- per frame ----------------------------------------------------------------------------------
    def update(self, time: float, pose_estimate: Sequence[float] | np.ndarray, pose_confidence: float,
               percepts: Percepts, teammate_messages: Iterable[TeamMessage] = ()) -> None:
        """Fold one camera frame and the newly received team messages into the model.

        Args:
            time: Frame time (s); must not go backwards between resets.
            pose_estimate: The robot's own pose estimate ``(x, y, theta)`` (m, rad).
            pose_confidence: Localization confidence in [0, 1]; low confidence widens uncertainties.
            percepts: This frame's detections (robot frame).
            teammate_messages: Messages delivered since the last frame (decoded).

        Raises:
            ValueError: ``time`` went backwards, or the pose is not finite.
        """
        cfg = self.config
        time = float(time)
        if self._started and time < self._time:
            raise ValueError(f"world model time went backwards ({time} < {self._time}); call reset() first")
        if isinstance(pose_estimate, np.ndarray):
            pose_estimate = pose_estimate.tolist()
        px, py, pth = pose_estimate
        px, py, pth = float(px), float(py), float(pth)
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pth)):
            raise ValueError(f"pose estimate must be finite, got {(px, py, pth)}")
        self._started = True
        self._frame_id += 1
        self._time = time
        self._pose = (px, py, pth)
        self._confidence = conf = min(1.0, max(0.0, float(pose_confidence)))
        f = cfg.view_apex_forward
        self._view.set(px + f * math.cos(pth), py + f * math.sin(pth), pth + percepts.head_pan)

        # Robots: project the detections into the field frame with the own pose estimate.
        det = self._detections
        det.clear()
        if len(percepts.robots):
            off = cfg.robot_distance_offset
            for d, b, t in percepts.robots.tolist():
                a = pth + b
                d += off
                det.append((px + d * math.cos(a), py + d * math.sin(a), int(t)))
        self._tracker.update(time, det, self._view)

        # Ball: predict to now, then fuse the sighting, or count the frames it should have been seen.
        ball = self._ball
        ball.predict(time)
        ball.seen = False
        if percepts.ball is not None:
            d, b = percepts.ball
            a = pth + b
            sigma = cfg.ball_meas_sigma + cfg.ball_meas_sigma_per_m * d
            # The pose's uncertainty enters each measurement, so the filter's std carries it.
            pose_sigma = self._pose_sigma(conf)
            ball.measure(px + d * math.cos(a), py + d * math.sin(a), sigma * sigma + pose_sigma * pose_sigma)
        elif ball.valid:
            if ball.age > cfg.ball_memory_timeout:
                ball.valid = False
            elif (self._view.contains(ball.x, ball.y, cfg.view_range_min, cfg.ball_view_range)
                  and self.ball_occluded_by() is None):
                # Negative information: it should be visible and is not, so the memory is wrong.
                ball.missed_in_view += 1
                if ball.missed_in_view >= cfg.ball_lost_frames:
                    ball.valid = False

        for msg in teammate_messages:
            if msg.sender == self.robot_id:
                continue
            old = self._messages.get(msg.sender)
            if old is None or msg.time >= old.time:  # a late, older message must not replace a newer one
                self._messages[msg.sender] = msg

    # -- state --------------------------------------------------------------------------------------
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
        """The own robot models (section 4.1), as a new list."""
        return list(self._tracker.models)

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

    def _mate_ball_rows(self) -> list[tuple]:
        # Teammates' ball reports as (x, y, vx, vy, age, sigma, sender) plain-float rows, rolled
        # forward once per update() and cached: both the best-ball query and the belief encoder
        # read them every frame, and Estimates are only built for callers that ask for them.
        if self._mate_balls_frame == self._frame_id:
            return self._mate_balls
        cfg, now = self.config, self._time
        limit, deceleration, growth = cfg.teammate_max_age, cfg.ball_deceleration, cfg.report_sigma_growth
        out = []
        for msg in self._messages.values():
            rep = msg.ball
            if rep is None:
                continue
            dt = now - msg.time
            dt = dt if dt > 0.0 else 0.0  # max(0.0, dt) without the call
            age = dt + rep.age
            if age > limit:
                continue
            (x, y), (vx, vy) = rep.position, rep.velocity
            x, y, vx, vy = roll(x, y, vx, vy, dt, deceleration)
            # The sender's filter std already holds its pose uncertainty (update() puts it in).
            out.append((x, y, vx, vy, age, rep.std + growth * dt, msg.sender))
        self._mate_balls_frame, self._mate_balls = self._frame_id, out
        return out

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
        b = self._ball
        own = None
        if b.valid:
            own_age = b.age
            own = (b.x, b.y, b.vx, b.vy, own_age, b.uncertainty, b.source, -1)
            if own[6] == Source.VISION:
                return own
        best = None
        for r in self._mate_ball_rows():
            if best is None or r[5] < best[5]:  # the first of equally uncertain reports, as min() picks
                best = r
        if best is not None and (own is None or best[4] < own_age):
            return (*best[:6], Source.TEAMMATE, best[6])
        return own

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
        b = self._ball
        if b.seen or b.last_seen == -math.inf:
            return None
        r2 = self.config.modelled_radius ** 2
        sx, sy = b.last_seen_x, b.last_seen_y
        best, best_d2 = None, r2
        for m in self._tracker.models:
            if m.last_seen < b.last_seen:
                continue
            d2 = (m.x - sx) ** 2 + (m.y - sy) ** 2
            if d2 <= best_d2:
                best, best_d2 = m, d2
        return best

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
        for msg in self._messages.values():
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
        for m in self._tracker.models:
            age = m.age
            if age <= recent:
                vision.append((m.x, m.y, age, base + growth * age, Source.VISION, m.team, -1, m, None))
            else:
                memory.append((m.x, m.y, age, base + growth * age, Source.MEMORY, m.team, -1, m, None))
        if not include_reports:
            rows = vision + memory
        else:
            match2 = cfg.match_distance ** 2
            own_x, own_y = self._pose[0], self._pose[1]
            msgs = [m for m in self._messages.values() if now - m.time <= cfg.teammate_max_age]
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
        ball = None
        if b.valid:
            ball = BallReport((b.x, b.y), (b.vx, b.vy), b.age, b.uncertainty)
        # Velocities only for models in view, as the report shows them.
        rows = [(m, m.velocity_estimate() if m.in_view else None) for m in self._tracker.models]
        if moving_opponent_speed is None:
            rows.sort(key=lambda r: r[0].age)
        else:
            opp = self.opponent_team

            def speed(r: tuple) -> float:
                m, v = r
                return math.hypot(*v) if v is not None and m.team == opp else 0.0

            moving = [r for r in rows if speed(r) >= moving_opponent_speed]
            moving.sort(key=lambda r: -speed(r))
            rest = sorted((r for r in rows if speed(r) < moving_opponent_speed), key=lambda r: r[0].age)
            rows = moving + rest
        robots = [RobotReport((m.x, m.y), v, m.team, m.age) for m, v in rows[:max_robots]]
        return TeamMessage(sender=self.robot_id, time=self._time, pose=self._pose, pose_confidence=self._confidence,
                           ball=ball, robots=tuple(robots), role=int(role), intent=int(intent), comm=tuple(comm))


def _near(x: float, y: float, rows: list[tuple], d2: float) -> bool:
    """Whether any row's position (its first two items) lies closer than sqrt(d2) to (x, y)."""
    for r in rows:
        dx, dy = r[0] - x, r[1] - y
        if dx * dx + dy * dy < d2:
            return True
    return False
