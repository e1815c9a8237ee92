"""The referee: game states, kick-offs, goals, ball-out placement, penalties, halves and the clock.

Rules follow FACTS.md (the 2007 league, as written down in the SPL 2008 rules). The referee
reads the world's state arrays after each physics frame and acts on the world only the way a
human referee would: by placing the ball and picking up, parking and putting back robots.
Every decision is recorded as an event dict in :attr:`Referee.events`; the env clears the list
at the start of each frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cmdash_team.field import FieldSpec, point_in_penalty_area, point_on_carpet
from cmdash_team.formation import kickoff_formation
from cmdash_team.robot import RobotSpec
from envs.soccer.config import RefereeConfig
from envs.soccer.physics import World

_PARK_Y = 2.75  # parked robots wait outside the walls, where nothing can reach them
_PARK_SPACING = 0.5


class Referee:
    """Runs the game for one episode.

    Args:
        agents: Agent names, red team first.
        team_size: Robots per team.
        field: The field map.
        robot: The robot spec (footprint for touches).
        config: Rules and timings.
        half_duration: Seconds of play per half.
        halves: Number of halves.
        end_on_goal: Finish the game at the first goal.
    """

    def __init__(self, agents: list[str], team_size: int, field: FieldSpec, robot: RobotSpec,
                 config: RefereeConfig, half_duration: float, halves: int, end_on_goal: bool) -> None:
        self.agents = agents
        self.n = len(agents)
        self.k = team_size
        self.field = field
        self.robot = robot
        self.config = config
        self.half_duration = half_duration
        self.halves = halves
        self.end_on_goal = end_on_goal
        self.team = np.array([0] * team_size + [1] * team_size)
        self.team_names = ("red", "blue")
        self.goalie = np.array([i % team_size == 0 for i in range(self.n)])
        self.attack_sign = np.where(self.team == 0, 1.0, -1.0)
        # The field is symmetric: a robot is in its own penalty area when its x, mirrored for the
        # blue team, is in red's (so one test covers both teams).
        assert field.goal_x("blue") == -field.goal_x("red")
        self._own_area_mirror = np.where(self.team == 0, 1.0, -1.0)
        self._red_area = (field.goal_x("red"), field.penalty_area_depth, field.penalty_area_width / 2)
        self._foul_par = _foul_parameters(config, (field.carpet_half_length, field.carpet_half_width), self._red_area)
        # Per robot, for the foul kernel: whether it is a goalie (1.0 or 0.0), its penalty-area mirror
        # and its team.
        self._roster = np.array([self.goalie, self._own_area_mirror, self.team], dtype=np.float64)
        # The kernels' outputs: this frame's field foul of each robot (a _FOUL_ code), and the robots
        # a kernel picked out (removals ending, pushers).
        self._scratch = np.zeros((2, self.n), dtype=np.intp)
        self._fouls, self._due = self._scratch
        r = field.ball_radius
        # Where the ball (its centre, m) has left the centre circle, crossed the goal line, is
        # between the posts (|y|) and crossed a side line.
        self._ball_lines = (field.centre_circle_radius + r, field.half_length + r, field.goal_width / 2,
                            field.half_width + r)
        reach = field.ball_radius + 0.015
        self._touch_box = (robot.body_length / 2 + reach, robot.body_width / 2 + reach)
        self.reset("red")

    # -- state ------------------------------------------------------------------------------------
    def reset(self, kickoff_team: str) -> None:
        """Back to the start of a game."""
        self.state = "initial"
        self.state_time = 0.0
        self.time = 0.0
        self.half = 1
        self.clock = self.half_duration
        self.score = {"red": 0, "blue": 0}
        self.kickoff_team = kickoff_team
        self.first_kickoff_team = kickoff_team
        self.kickoff_pending = False
        self.kickoff_shot = False
        self.penalty_left = np.zeros(self.n)
        self._active: np.ndarray | None = None  # the cached active mask; None when it must be worked out
        self.penalty_reason: list[str] = [""] * self.n
        self.hold_time = np.zeros(self.n)
        self.push_time = np.zeros(self.n)
        self.last_touch_team = -1
        self.last_touch_time = 0.0
        self.touching = np.zeros(self.n, dtype=bool)
        self.events: list[dict] = []

    @property
    def active(self) -> np.ndarray:
        """Robots on the field (not serving a removal): ``penalty_left <= 0``.

        Worked out once and kept until a removal starts or ends (every write of a removal clock
        that can change the mask drops it), so the frames' several readers share one array. A new
        mask is a new array: a caller may keep the one it got (the env keeps the mask from before
        the frame's rules) but must not write to it.
        """
        active = self._active
        if active is None:
            active = self._active = self.penalty_left <= 0.0
        return active

    @property
    def can_walk(self) -> np.ndarray:
        """Robots whose walk commands are obeyed this frame."""
        return self.walkers(self.active)

    def walkers(self, active: np.ndarray) -> np.ndarray:
        """:attr:`can_walk` from this frame's :attr:`active` mask (for a caller that has it already)."""
        if self.state in ("initial", "set", "finished"):
            return np.zeros(self.n, dtype=bool)
        return active

    @property
    def finished(self) -> bool:
        return self.state == "finished"

    def _event(self, kind: str, **data: object) -> None:
        self.events.append({"type": kind, "time": round(self.time, 6), **data})

    # -- placement --------------------------------------------------------------------------------
    def formation(self) -> np.ndarray:
        """Kick-off poses of all robots for the current kick-off team."""
        poses = np.zeros((self.n, 3))
        for t, name in enumerate(self.team_names):
            sl = slice(t * self.k, (t + 1) * self.k)
            sign = 1.0 if t == 0 else -1.0
            poses[sl] = kickoff_formation(self.k, name == self.kickoff_team, sign)
        return poses

    def park_pose(self, i: int) -> tuple[float, float, float]:
        """Where robot ``i`` waits out a removal: its own spot outside the walls."""
        side = 1.0 if self.team[i] == 0 else -1.0
        x = (i % self.k - (self.k - 1) / 2) * _PARK_SPACING
        return (x, side * _PARK_Y, 0.0)

    def place_for_kickoff(self, world: World) -> None:
        """Put every active robot at its kick-off spot and the ball on the centre spot."""
        poses = self.formation()
        for i in range(self.n):
            if self.active[i]:
                world.place_robot(i, poses[i])
        world.place_ball((0.0, 0.0))
        self.kickoff_pending = self.config.kickoff_rule
        self.kickoff_shot = False
        self.last_touch_time = self.time
        self.hold_time[:] = 0.0
        self.push_time[:] = 0.0

    def start(self, world: World, state: str | None = None, place: bool = True) -> None:
        """Begin the game in ``state`` (default: the config's start state)."""
        state = state or self.config.start_state
        self.state = state
        self.state_time = 0.0
        if place:
            self.place_for_kickoff(world)
        else:
            self.kickoff_pending = False
            self.kickoff_shot = False
            self.last_touch_time = self.time
        if state == "ready" and self.config.auto_place_ready:
            self._enter_set(world, place=place)

    def _enter_ready(self, world: World) -> None:
        self.state = "ready"
        self.state_time = 0.0
        world.place_ball((0.0, 0.0))
        if self.config.auto_place_ready:
            self._enter_set(world, place=True)

    def _enter_set(self, world: World, place: bool) -> None:
        if place:
            self.place_for_kickoff(world)
        self.state = "set"
        self.state_time = 0.0
        self._event("set", kickoff_team=self.kickoff_team, placed=place)
        if self.config.set_duration <= 0.0:
            self._enter_playing()

    def _enter_playing(self) -> None:
        self.state = "playing"
        self.state_time = 0.0
        self.last_touch_time = self.time
        self._event("playing", kickoff_team=self.kickoff_team)

    def _restart(self, world: World, kickoff_team: str) -> None:
        self.kickoff_team = kickoff_team
        self._enter_ready(world)

    def penalize(self, world: World, i: int, reason: str) -> None:
        """Remove robot ``i`` for the standard removal time."""
        if world.holder == i:
            world.release_ball()
        self.penalty_left[i] = self.config.removal_duration
        self._active = None
        self.penalty_reason[i] = reason
        self.hold_time[i] = 0.0
        self.push_time[i] = 0.0
        world.place_robot(i, self.park_pose(i))
        self._event("penalty", agent=self.agents[i], reason=reason, duration=self.config.removal_duration)

    def reentry_pose(self, world: World, i: int) -> tuple[float, float, float]:
        """On the halfway line at the side line farthest from the ball, clear of other robots."""
        f = self.field
        side = -1.0 if world.ball[1] > 0 else 1.0
        y = side * f.half_width
        theta = -side * math.pi / 2  # facing into the field
        own = -self.attack_sign[i]  # towards the robot's own goal
        others = world.poses[self.active & (np.arange(self.n) != i), :2]
        x = 0.0
        for _ in range(12):
            if len(others) == 0 or np.min(np.hypot(others[:, 0] - x, others[:, 1] - y)) >= self.config.reentry_clearance:
                break
            x += own * self.config.reentry_clearance
        return (x, y, theta)

    # -- the per-frame rules ----------------------------------------------------------------------
    def update(self, world: World, walk_world: np.ndarray, ball_rel: np.ndarray, dt: float,
               kicked: tuple[int, ...] = ()) -> None:
        """Apply the rules after one physics frame.

        Args:
            world: The world, already stepped.
            walk_world: ``(n, 3)`` field-frame walk commands of this frame (for pushing).
            ball_rel: ``(n, 2)`` the ball in each robot's frame, after the step.
            dt: Frame length (s).
            kicked: Robots whose kick hit the ball this frame (a kick is a touch even though the
                ball has left the foot by the end of the frame).
        """
        self.time += dt
        self.state_time += dt
        cfg = self.config
        state = self.state
        if state == "initial":
            if self.state_time >= cfg.initial_duration:
                self._enter_ready(world)
            return
        if state == "ready":
            if self.state_time >= cfg.ready_duration:
                self._enter_set(world, place=True)
            return
        if state == "set":
            if self.state_time >= cfg.set_duration:
                self._enter_playing()
            return
        if state != "playing":
            return

        self.clock = max(0.0, self.clock - dt)
        self._serve_penalties_and_track_touches(world, dt, ball_rel, kicked)
        if self._check_ball(world):
            return
        self._check_fouls(world, walk_world, dt)
        if cfg.game_stuck and self.time - self.last_touch_time >= cfg.game_stuck_limit:
            self._event("game_stuck", seconds=cfg.game_stuck_limit)
            other = "blue" if self.kickoff_team == "red" else "red"
            self._restart(world, other)
            return
        if self.clock <= 0.0:
            self._end_half(world)

    def _serve_penalties_and_track_touches(self, world: World, dt: float, ball_rel: np.ndarray,
                                           kicked: tuple[int, ...]) -> None:
        """Run the removal clocks down, put back the robots whose removal ended, then find the
        robots touching the ball (one kernel call on a frame nobody comes back)."""
        touching = self.touching  # rewritten in place every frame
        due = self._due
        count, last = _clocks_and_touches(self.penalty_left, dt, due, ball_rel, *self._touch_box, touching)
        if count:
            for i in due[:count].tolist():
                self.penalty_left[i] = 0.0
                self._active = None  # the clocks ran down and this one is back on
                pose = self.reentry_pose(world, i)
                world.place_robot(i, pose)
                self._event("reentry", agent=self.agents[i], pose=[round(v, 4) for v in pose])
                self.penalty_reason[i] = ""
            last = _touches(ball_rel, *self._touch_box, self.penalty_left, touching)
        for i in kicked:
            touching[i] = True
            last = max(last, i)
        if last >= 0:
            self.last_touch_team = int(self.team[last])
            self.last_touch_time = self.time
            # A touch while the kick-off ball is still in the centre circle is the kick-off shot;
            # any later touch outside the circle makes the ball playable for a goal again.
            self.kickoff_shot = self.kickoff_pending

    def _check_ball(self, world: World) -> bool:
        """Goals and ball out; returns True when play restarted."""
        f = self.field
        bx, by = world.ball.tolist()
        circle, goal_line, posts, side_line = self._ball_lines
        if self.kickoff_pending and math.hypot(bx, by) > circle:
            self.kickoff_pending = False
        over_goal_line = abs(bx) > goal_line
        if over_goal_line and abs(by) < posts:
            scorer = "red" if bx > 0 else "blue"
            conceder = "blue" if scorer == "red" else "red"
            if self.kickoff_shot:
                self._event("goal_disallowed", team=scorer, reason="kickoff")
                self._restart(world, conceder)
                return True
            self.score[scorer] += 1
            self._event("goal", team=scorer, score=dict(self.score))
            if self.end_on_goal:
                self._finish()
                return True
            self._restart(world, conceder)
            return True
        if not self.config.ball_out:
            return False
        if abs(by) > side_line:
            # Side line: onto the throw-in line, 1 m back towards the last toucher's own goal.
            back = 1.0 if self.last_touch_team < 0 else -self._attack_sign_of(self.last_touch_team)
            x = float(np.clip(bx + back * 1.0, -f.throw_in_x, f.throw_in_x))
            y = math.copysign(f.throw_in_y, by)
            self._ball_out(world, "side", (x, y))
            return True
        if over_goal_line:
            end_sign = 1.0 if bx > 0 else -1.0
            attacker = 0 if end_sign > 0 else 1  # red attacks +x
            y = math.copysign(f.throw_in_y, by)
            if self.last_touch_team == attacker:
                xy = (0.0, y)
            else:
                xy = (end_sign * f.throw_in_x, y)
            self._ball_out(world, "end", xy)
            return True
        return False

    def _attack_sign_of(self, team: int) -> float:
        return 1.0 if team == 0 else -1.0

    def _ball_out(self, world: World, line: str, xy: tuple[float, float]) -> None:
        world.place_ball(xy)
        self.kickoff_pending = False
        self.kickoff_shot = False
        self.last_touch_time = self.time
        last = self.team_names[self.last_touch_team] if self.last_touch_team >= 0 else None
        self._event("ball_out", line=line, last_touch=last, placed=[round(xy[0], 4), round(xy[1], 4)])

    def _check_fouls(self, world: World, walk_world: np.ndarray, dt: float) -> None:
        """Ball holding, then leaving the field and illegal defenders, then pushing (one kernel call
        on a frame nobody is removed; after a removal the kernel goes on from the next rule)."""
        args = (world.poses, walk_world, world.ball, self.penalty_left, self.hold_time, self.push_time, self._roster,
                dt, self._foul_par, self._scratch)
        rule, count = _foul_rules(_HOLDING, world.holder, *args)
        if rule == _HOLDING:
            self.penalize(world, world.holder, "ball_holding")
            rule, count = _foul_rules(_FIELD, world.holder, *args)
        if rule == _FIELD:
            for i in np.flatnonzero(self._fouls):
                self.penalize(world, int(i), _FOUL_REASONS[self._fouls[i]])
            rule, count = _foul_rules(_PUSHING, world.holder, *args)
        for i in self._due[:count].tolist() if count else ():  # the usual frame, with nobody due: no slice and list
            self.penalize(world, i, "pushing")

    def _end_half(self, world: World) -> None:
        self._event("half_end", half=self.half, score=dict(self.score))
        if self.half >= self.halves:
            self._finish()
            return
        self.half += 1
        self.clock = self.half_duration
        second = "blue" if self.first_kickoff_team == "red" else "red"
        self._restart(world, second if self.half % 2 == 0 else self.first_kickoff_team)

    def _finish(self) -> None:
        self.state = "finished"
        self.state_time = 0.0
        self._event("game_end", score=dict(self.score))


@njit(cache=True)
def _clocks_and_touches(penalty_left, dt, due, ball_rel, half_length, half_width,
                        touching):  # pragma: no cover - compiled
    """:func:`_run_down`, and when no removal ended, :func:`_touches`; returns how many removals
    ended and the last robot touching the ball (-1 for none; not looked for when removals ended)."""
    count = _run_down(penalty_left, dt, due)
    if count:
        return count, -1
    return 0, _touches(ball_rel, half_length, half_width, penalty_left, touching)


@njit(cache=True)
def _run_down(penalty_left, dt, due):  # pragma: no cover - compiled
    """Run every serving robot's removal clock (``penalty_left > 0``) down by ``dt``; the robots
    whose clock reached zero (``<= 1e-9`` s) go into ``due`` in index order; returns how many."""
    count = 0
    for i in range(penalty_left.shape[0]):
        if penalty_left[i] > 0.0:
            penalty_left[i] -= dt
            if penalty_left[i] <= 1e-9:
                due[count] = i
                count += 1
    return count


#: Codes of the field fouls :func:`_field_fouls` finds, indexing their penalty reasons.
_NO_FOUL, _LEAVING_FIELD, _ILLEGAL_DEFENDER = 0, 1, 2
_FOUL_REASONS = ("", "leaving_field", "illegal_defender")

#: The foul rules in the order :func:`_foul_rules` applies them.
_HOLDING, _FIELD, _PUSHING = 0, 1, 2

#: Items of the rules' parameters (see :func:`_foul_parameters`): switches (1.0 on, 0.0 off),
#: holding limits (s), the carpet's half sizes (m), red's penalty area (goal line x, depth, half
#: width; m), and the pushing rule's contact distance (m), speed (m/s), limit (s), exempt radius (m).
(_P_BALL_HOLDING, _P_GOALIE_LIMIT, _P_HOLDING_LIMIT, _P_LEAVING_FIELD, _P_ILLEGAL_DEFENDER, _P_CARPET_X, _P_CARPET_Y,
 _P_GOAL_X, _P_AREA_DEPTH, _P_AREA_Y, _P_PUSHING, _P_CONTACT, _P_PUSH_SPEED, _P_PUSH_LIMIT, _P_EXEMPT) = range(15)


def _foul_parameters(cfg: RefereeConfig, carpet: tuple[float, float],
                     red_area: tuple[float, float, float]) -> np.ndarray:
    """The foul rules' parameters as one array, in the order of the ``_P_`` indices."""
    return np.array([cfg.ball_holding, cfg.goalie_holding_limit, cfg.ball_holding_limit, cfg.leaving_field,
                     cfg.illegal_defender, *carpet, *red_area, cfg.pushing, cfg.pushing_contact_distance,
                     cfg.pushing_min_speed, cfg.pushing_limit, cfg.pushing_exempt_radius], dtype=np.float64)


@njit(cache=True)
def _foul_rules(rule, holder, poses, walk_world, ball, penalty_left, hold_time, push_time, roster, dt, par,
                scratch):  # pragma: no cover - compiled
    """The foul rules of one frame, from ``rule`` on; returns the rule that removes robots (or
    ``_PUSHING`` when none does) and, for pushing, how many.

    ``_HOLDING``: the ``holder``'s (-1: nobody's) hold time grows by ``dt``; past its limit (the
    goalie's in its own penalty area, the field player's otherwise) it is removed: the caller
    penalizes it and calls again from ``_FIELD``. ``_FIELD``: every hold time but the holder's
    restarts at zero; the field fouls go into ``scratch[0]`` (:func:`_field_fouls`); when there
    are any, the caller penalizes them and calls again from ``_PUSHING``. ``_PUSHING``: the robots
    to remove for pushing go into ``scratch[1]`` (:func:`_pushers`). ``roster`` holds each robot's
    goalie flag, penalty-area mirror and team, one row each; ``par`` the rules' switches and sizes
    (see :func:`_foul_parameters`).
    """
    goalie, mirror, team = roster[0], roster[1], roster[2]
    if rule == _HOLDING and holder >= 0:
        hold_time[holder] += dt
        # Only the goalie's limit depends on where it holds the ball (its x mirrored for blue).
        in_area = goalie[holder] != 0.0 and point_in_penalty_area(poses[holder, 0] * mirror[holder], poses[holder, 1],
                                                           par[_P_GOAL_X], par[_P_AREA_DEPTH], par[_P_AREA_Y])
        limit = par[_P_GOALIE_LIMIT] if in_area else par[_P_HOLDING_LIMIT]
        if par[_P_BALL_HOLDING] != 0.0 and hold_time[holder] > limit:
            return _HOLDING, 0
    if rule <= _FIELD:
        for i in range(hold_time.shape[0]):
            if i != holder:
                hold_time[i] = 0.0
        leaving, illegal = par[_P_LEAVING_FIELD] != 0.0, par[_P_ILLEGAL_DEFENDER] != 0.0
        if (leaving or illegal) and _field_fouls(poses, penalty_left, goalie, mirror, leaving, illegal,
                                                 par[_P_CARPET_X], par[_P_CARPET_Y], par[_P_GOAL_X],
                                                 par[_P_AREA_DEPTH], par[_P_AREA_Y], scratch[0]):
            return _FIELD, 0
    if par[_P_PUSHING] == 0.0:
        return _PUSHING, 0
    return _PUSHING, _pushers(poses, walk_world, team, penalty_left, ball, dt, push_time, par[_P_CONTACT],
                              par[_P_PUSH_SPEED], par[_P_PUSH_LIMIT], par[_P_EXEMPT], scratch[1])


@njit(cache=True)
def _field_fouls(poses, penalty_left, goalie, mirror, leaving_field, illegal_defender, carpet_half_length,
                 carpet_half_width, goal_x, area_depth, area_half_width, fouls):  # pragma: no cover - compiled
    """Each active robot's field foul of this frame into ``fouls`` (a ``_FOUL`` code); returns how many.

    Leaving the field (off the carpet; checked when ``leaving_field``) comes before being an
    illegal defender (a field player in its own penalty area: red's area ``goal_x, area_depth,
    area_half_width`` with the robot's x times ``mirror``; checked when ``illegal_defender``).
    """
    count = 0
    for i in range(poses.shape[0]):
        fouls[i] = _NO_FOUL
        if penalty_left[i] > 0.0:
            continue
        x, y = poses[i, 0], poses[i, 1]
        if leaving_field and not point_on_carpet(x, y, carpet_half_length, carpet_half_width):
            fouls[i] = _LEAVING_FIELD
        elif illegal_defender and not goalie[i] and point_in_penalty_area(x * mirror[i], y, goal_x, area_depth,
                                                                          area_half_width):
            fouls[i] = _ILLEGAL_DEFENDER
        if fouls[i] != _NO_FOUL:
            count += 1
    return count


@njit(cache=True)
def _touches(ball_rel, half_length, half_width, penalty_left, touching):  # pragma: no cover - compiled
    """Set ``touching`` to the active robots whose touch box (``|x| <= half_length``, ``|y| <=
    half_width`` in the robot frame) holds the ball; return the last such robot, or -1."""
    last = -1
    for i in range(ball_rel.shape[0]):
        inside = abs(ball_rel[i, 0]) <= half_length and abs(ball_rel[i, 1]) <= half_width
        touching[i] = inside and penalty_left[i] <= 0.0
        if touching[i]:
            last = i
    return last


@njit(cache=True, error_model="numpy")
def _pushers(poses, walk_world, team, penalty_left, ball, dt, push_time, contact_distance, min_speed, limit,
             exempt_radius, out):  # pragma: no cover - compiled
    """The pushing rule for one frame: update ``push_time``; the robots to remove go into ``out`` in
    index order, and their number is returned.

    Active robots of opposite teams closer than ``contact_distance`` are in contact; a robot
    commanding more than ``min_speed`` towards an opponent it touches is pushing, and its
    ``push_time`` grows by ``dt`` (it restarts at zero otherwise; with no contact anywhere every
    clock restarts). A robot pushing for longer than ``limit`` is removed unless it is the active
    robot nearest the ball and within ``exempt_radius`` of it.
    """
    n = poses.shape[0]
    pushing = np.zeros(n, dtype=np.bool_)
    contact = False
    for i in range(n):
        if penalty_left[i] > 0.0:
            continue
        for j in range(n):
            if team[i] == team[j] or penalty_left[j] > 0.0:
                continue
            dx = poses[j, 0] - poses[i, 0]
            dy = poses[j, 1] - poses[i, 1]
            dist = math.hypot(dx, dy)
            if dist < contact_distance:
                contact = True
                if (walk_world[i, 0] * dx + walk_world[i, 1] * dy) / dist > min_speed:
                    pushing[i] = True
    if not contact:
        push_time[:] = 0.0
        return 0
    nearest, nearest_d = 0, np.inf
    for i in range(n):
        push_time[i] = push_time[i] + dt if pushing[i] else 0.0
        d = math.hypot(poses[i, 0] - ball[0], poses[i, 1] - ball[1]) if penalty_left[i] <= 0.0 else np.inf
        if d < nearest_d:
            nearest, nearest_d = i, d
    count = 0
    for i in range(n):
        if push_time[i] > limit and not (i == nearest and nearest_d <= exempt_radius):
            out[count] = i
            count += 1
    return count
