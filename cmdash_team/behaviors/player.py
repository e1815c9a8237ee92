"""The top of the hierarchy: one robot's behaviour for a whole game, from its belief alone.

``Player.act`` runs the game-state machine (initial / ready / set / playing / finished, and
penalized), and in play the role machine (:mod:`~cmdash_team.behaviors.roles`), whose roles run
the skills: the attacker takes the ball and shoots (:mod:`~cmdash_team.behaviors.shoot`), or
searches for it (:mod:`~cmdash_team.behaviors.search`); supporter and defender walk to their spots
facing the ball; the goalie blocks from inside its area and clears balls that enter it. All walking
goes through the navigator, so every role avoids robots (:mod:`~cmdash_team.behaviors.navigation`),
and the head follows the ball with landmark glances (:mod:`~cmdash_team.behaviors.head`).

A :class:`Player` holds only configuration; everything a robot remembers between frames lives in
its :class:`RobotMemory`, so one Player drives any number of robots.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cmdash_team.behaviors.areas import OwnArea
from cmdash_team.behaviors.config import BehaviorConfig
from cmdash_team.behaviors.engine import BeliefReader, Command, Frame, StateMachine, clip
from cmdash_team.behaviors.head import HeadControl
from cmdash_team.behaviors.navigation import Navigator
from cmdash_team.behaviors.roles import RoleAssigner, RoleSpots, teammate_id
from cmdash_team.behaviors.search import BallSearch
from cmdash_team.behaviors.shoot import APPROACH, CHARGE, HELD_STATES, Shooter
from cmdash_team.belief import Belief
from cmdash_team.formation import kickoff_formation
from cmdash_team.messaging import Intent, Role
from cmdash_team.world_model import Source

# Roles as module constants: reading an enum member off its class costs ~60 ns on Python 3.11, and
# the behaviour compares roles several times per frame.
GOALIE, ATTACKER, SUPPORTER, DEFENDER = Role.GOALIE, Role.ATTACKER, Role.SUPPORTER, Role.DEFENDER
_MEMORY = Source.MEMORY
_NO_INTENT, _POSITION, _CHASE_BALL, _PASS, _KICK, _SEARCH_BALL, _BLOCK = (
    Intent.NONE, Intent.POSITION, Intent.CHASE_BALL, Intent.PASS, Intent.KICK, Intent.SEARCH_BALL, Intent.BLOCK)


class RobotMemory:
    """Everything one robot remembers between frames: its machines, role and announced intent.

    Args:
        config: The behaviour configuration.
        index: The robot's index in its team (0 is the goalie).
        team_size: Robots per team.

    Attributes:
        index: Team index.
        team_size: Robots per team.
        goalie: Whether this robot is the goalie (index 0; a lone robot is too, by the naming rule).
        area: The own penalty area.
        nav: Go To Point / Avoid.
        head: Head control.
        shooter: Ball handling and dodge.
        search: Ball search.
        roles: Role assignment.
        spots: Role spots.
        game: The game-state machine (states are the game controller's, plus "penalized").
        cmd: The command being built this frame.
        role: The role played this frame.
        intent: What the robot is about to do (for its team message).
        aim: Where a held ball is going (team frame), locked when the ball is taken.
        aim_locked: Whether ``aim`` is locked for the current hold.
        open_spot: The supporter's current open spot (open positioning), or ``None``.
        skill: Index of the last skill run through :class:`~cmdash_team.behaviors.skills.Skills`.
    """

    def __init__(self, config: BehaviorConfig, index: int, team_size: int) -> None:
        c = config
        self.index = index
        self.team_size = team_size
        self.goalie = index == 0
        self.area = OwnArea(c.field, c.roles.field_player_margin, c.roles.goalie_area_inset,
                            c.roles.goalie_clear_margin,
                            c.roles.corner_clearance)
        self.nav = Navigator(c.navigation, c.robot, c.field, self.area)
        self.head = HeadControl(c.head, c.robot, c.field)
        self.shooter = Shooter(c.shoot, c.robot, self.nav)
        self.search = BallSearch(c.search, self.nav, self.head)
        self.roles = RoleAssigner(c.roles, c.robot, c.field, index, team_size)
        self.spots = RoleSpots(c.roles, c.field, self.area)
        self.game = StateMachine("initial")
        self.cmd = Command()
        self.role = self.roles.role
        self.intent = Intent.NONE
        self.aim = (c.field.half_length, 0.0)
        self.aim_locked = False
        self.open_spot: tuple[float, float] | None = None
        self.skill: int | None = None
        self._formation = {k: kickoff_formation(team_size, k, 1.0)[index, :2].tolist() for k in (True, False)}

    def reset(self) -> None:
        """Forget the episode."""
        for part in (self.nav, self.head, self.shooter, self.search, self.roles):
            part.reset()
        self.game.reset()
        self.cmd.clear()
        self.role = self.roles.role
        self.intent = Intent.NONE
        self.aim_locked = False
        self.open_spot = None
        self.skill = None

    def formation_spot(self, kicking: bool) -> tuple[float, float]:
        """The own kick-off spot (team frame)."""
        x, y = self._formation[kicking]
        return x, y

    @property
    def target(self) -> tuple[float, float] | None:
        """The last point the navigator walked to (team frame)."""
        return self.nav.target


class Player:
    """The CMDash behaviour: belief in, motion action out.

    Args:
        config: The behaviour configuration (the ablations switch parts off in it).

    Attributes:
        ball_bounds: ``(|x|, |y|)`` limits of a plausible ball (m): the carpet grown by
            ``ball_bounds_margin`` (the ``bounds`` of the frames it builds).
    """

    def __init__(self, config: BehaviorConfig | None = None) -> None:
        self.config = config if config is not None else BehaviorConfig()
        self.robot = self.config.robot
        self.dt = self.robot.frame_dt
        fld = self.config.field
        m = self.config.ball_bounds_margin
        self.ball_bounds = (fld.carpet_half_length + m, fld.carpet_half_width + m)
        # The opponent goal's centre, the aim of a ball not yet held (FieldSpec computes it on access).
        self._goal_centre = (fld.half_length, 0.0)

    def new_memory(self, index: int, team_size: int) -> RobotMemory:
        """A fresh memory for robot ``index`` of a team of ``team_size``."""
        return RobotMemory(self.config, index, team_size)

    def frame(self, belief: Belief) -> Frame:
        """The per-frame view of ``belief`` that the behaviours read."""
        return Frame(belief, self.config.use_comm, self.ball_bounds)

    def read(self, reader: BeliefReader, vector: np.ndarray) -> Frame:
        """The per-frame view of a belief observation vector, without decoding it into records."""
        return reader.frame(vector, self.config.use_comm, self.ball_bounds)

    def act(self, belief: Belief | Frame, mem: RobotMemory, out: np.ndarray | None = None,
            play: Callable[[Frame, RobotMemory, Command], None] | None = None, comm_dim: int = 0) -> np.ndarray:
        """One frame: the motion action for ``belief``, written into ``out`` (comm floats zeroed).

        Args:
            belief: This frame's decoded belief, or its :class:`Frame` (from :meth:`frame` or
                :meth:`read`).
            mem: The robot's memory.
            out: The action vector to fill (length 7 + comm_dim); a new float32 one if omitted.
            play: What to do in the "playing" state; :meth:`play` (the role machine) if omitted.
                The skills interface passes a single skill here.
            comm_dim: Message floats in a new action vector (written as zeros; ignored with ``out``).
        """
        f = belief if isinstance(belief, Frame) else self.frame(belief)
        cmd = mem.cmd
        cmd.clear()
        state = "penalized" if f.penalized else f.game_state
        g = mem.game
        g.state_time += self.dt  # g.tick(self.dt), written out: it runs every frame
        if state != g.state:
            g.goto(state)
            # Everything below was planned for the old situation (a placed robot, a new kick-off).
            mem.nav.reset()
            mem.shooter.reset()
            mem.search.stop()
        if state == "playing":
            (self.play if play is None else play)(f, mem, cmd)
        elif state == "ready":
            self.ready(f, mem, cmd)
        elif state == "set":
            mem.intent = _NO_INTENT
            mem.head.follow_ball(f, cmd, self.dt)
        else:
            mem.intent = _NO_INTENT
        if out is None:
            return cmd.action(self.robot, comm_dim)
        return cmd.write(out, self.robot)

    # -- game states --------------------------------------------------------------------------------
    def ready(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        """Walk to the own kick-off spot, facing the attack direction."""
        x, y = mem.formation_spot(f.own_kickoff)
        mem.intent = _POSITION
        mem.nav.step(f, cmd, self.dt, x, y, 0.0, avoid=self.config.avoid, field_player=not mem.goalie)
        mem.head.follow_ball(f, cmd, self.dt)

    def play(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        """The role machine: assign a role, then run its behaviour."""
        role = mem.roles.assign(f, mem.spots, self.dt)
        if role != mem.role and mem.shooter.machine.state not in HELD_STATES:
            mem.shooter.reset()
        mem.role = role
        if f.holding:
            # Whoever holds the ball shoots it, whatever its role: the holding rule is personal.
            self.shoot(f, mem, cmd, dodge=self.config.dodge and not mem.goalie)
        elif role == GOALIE:
            self.block_goal(f, mem, cmd)
        elif role == ATTACKER:
            self.attack(f, mem, cmd)
        else:
            self.go_to_role_position(f, mem, cmd)

    # -- skills -------------------------------------------------------------------------------------
    def ball_usable(self, f: Frame) -> bool:
        """Whether the ball estimate is good enough to walk onto (seen, or freshly remembered)."""
        if f.holding:
            return True
        if not f.ball_valid:
            return False
        if f.ball_seen:
            return True
        return (f.ball_source == _MEMORY and f.ball_age < self.config.search.memory_trust_age
                and f.occluder is None)

    def attack(self, f: Frame, mem: RobotMemory, cmd: Command, *, dodge: bool | None = None,
               passing: bool | str | None = None) -> None:
        """Take the ball and shoot it (with the dodge unless switched off), or search for it."""
        if self.ball_usable(f) or mem.shooter.machine.state not in (APPROACH, CHARGE):
            self.shoot(f, mem, cmd, dodge=self.config.dodge if dodge is None else dodge, passing=passing)
        else:
            self.search_ball(f, mem, cmd)

    def shoot(self, f: Frame, mem: RobotMemory, cmd: Command, *, dodge: bool, passing: bool | str | None = None,
              grab_only: bool = False) -> None:
        """Run the shooter towards the aim: the goal, or a teammate (see :meth:`choose_aim`).

        Args:
            f: This frame's belief.
            mem: The robot's memory.
            cmd: The command to write.
            dodge: Whether to dodge an opponent in front before kicking.
            passing: ``False`` shoots, ``True`` passes when the shot is poor, ``"always"`` passes
                whenever a teammate is open; ``None`` follows the config.
            grab_only: Take the ball and face the aim, but do not kick (until the holding deadline).
        """
        c = self.config
        mem.search.stop()
        if f.holding and not mem.aim_locked:
            mem.aim = self.choose_aim(f, mem, c.passing if passing is None else passing)
            mem.aim_locked = True
        elif not f.holding:
            mem.aim_locked = False
            mem.aim = self._goal_centre
        goalie = mem.goalie
        ball_target = mem.area.goalie_clear_target if goalie else mem.area.field_target
        if grab_only and f.holding:
            # Keep the ball and face the goal, but leave the kick to whoever asks for it next.
            mem.shooter.machine.tick(self.dt)
            cmd.grab = True
            aim_err = f.bearing_to(*mem.aim)
            cmd.turn = clip(c.shoot.turn_gain * aim_err, -c.robot.max_turn, c.robot.max_turn)
            if f.hold_time + 1e-9 >= c.shoot.kick_deadline:
                cmd.grab, cmd.kick = False, True
        else:
            mem.shooter.step(f, cmd, self.dt, mem.aim, dodge=dodge, direct_kick=c.direct_kick, avoid=c.avoid,
                             field_player=not goalie, ball_target=ball_target)
        if not f.holding:
            mem.intent = _CHASE_BALL
        elif mem.aim[0] < self._goal_centre[0]:  # the aim is a teammate, not the goal line
            mem.intent = _PASS
        else:
            mem.intent = _KICK
        if f.holding:
            mem.head.look_at(f, cmd, self.dt, *mem.aim)
        else:
            mem.head.follow_ball(f, cmd, self.dt)

    def go_to_role_position(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        """Walk to the role's spot facing the ball; the head follows the ball (or scans)."""
        c = self.config
        ball = (f.bx, f.by) if f.ball_valid else None
        role = mem.role if mem.role in (SUPPORTER, DEFENDER) else DEFENDER
        k = 0
        if role == DEFENDER and mem.team_size >= 5:
            k = 1 if mem.index == max(range(2, mem.team_size)) else 0
        x, y = mem.spots.supporter(ball, k) if role == SUPPORTER else mem.spots.defender(ball, k)
        if role == SUPPORTER and c.open_positioning:
            x, y = self.open_spot(f, mem, x, y)
        heading = math.atan2(f.by - y, f.bx - x) if ball is not None else 0.0
        mem.intent = _POSITION
        mem.nav.step(f, cmd, self.dt, x, y, heading, avoid=c.avoid, field_player=not mem.goalie)
        mem.head.follow_ball(f, cmd, self.dt)

    def search_ball(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        """Look for the ball: around an occluder, head scan, turn, teammates' reports, wander."""
        mem.intent = _SEARCH_BALL
        fallback = mem.spots.spot(mem.role if mem.role != ATTACKER else SUPPORTER, None)
        if mem.goalie:
            fallback = mem.spots.goalie(None)
        mem.search.step(f, cmd, self.dt, fallback, avoid=self.config.avoid, field_player=not mem.goalie)
        # A ball right under the chin is below the image, so it may be "lost" while in reach: the
        # grab takes it if it is there and does nothing otherwise.
        cmd.grab = True

    def block_goal(self, f: Frame, mem: RobotMemory, cmd: Command) -> None:
        """The goalie: stand between ball and goal inside the area; clear a ball in its reach.

        A field player given this skill blocks from just outside its penalty area instead.
        """
        c = self.config
        if not mem.goalie:
            ball = (f.bx, f.by) if f.ball_valid else (0.0, 0.0)
            x, y = mem.spots.goalie(ball)
            x, y = mem.area.field_target(x, y)
            mem.intent = _BLOCK
            mem.nav.step(f, cmd, self.dt, x, y, math.atan2(ball[1] - y, ball[0] - x), avoid=c.avoid)
            mem.head.follow_ball(f, cmd, self.dt)
            return
        if f.holding or (f.ball_valid and mem.area.inside(f.bx, f.by, c.roles.goalie_clear_margin)):
            self.shoot(f, mem, cmd, dodge=False)
            return
        if mem.shooter.machine.state != APPROACH:
            mem.shooter.reset()  # the ball left the area: the clearance is over
        ball = (f.bx, f.by) if f.ball_valid else None
        x, y = mem.spots.goalie(ball)
        heading = math.atan2(f.by - y, f.bx - x) if ball is not None else 0.0
        mem.intent = _BLOCK
        mem.nav.step(f, cmd, self.dt, x, y, heading, avoid=False, field_player=False)
        mem.head.follow_ball(f, cmd, self.dt)

    # -- section 6 options --------------------------------------------------------------------------
    def choose_aim(self, f: Frame, mem: RobotMemory, passing: bool | str) -> tuple[float, float]:
        """Where to kick a ball just taken: an open part of the goal, or an open teammate.

        With ``passing`` True the ball goes to an open teammate only when the shot is poor (an
        opponent in front, or the goal beyond ``shoot_range``); with ``"always"`` whenever one is open.
        """
        c = self.config
        hl = c.field.half_length
        goal_d = math.hypot(hl - f.x, f.y)
        aims = (0.0, c.shoot.goal_aim_offset, -c.shoot.goal_aim_offset)
        best, best_gap = (hl, 0.0), -math.inf
        for ay in aims:
            a = math.atan2(ay - f.y, hl - f.x)
            gap = math.pi
            for ox, oy in f.opponents:
                if ox > f.x:
                    gap = min(gap, abs(math.remainder(math.atan2(oy - f.y, ox - f.x) - a, 2 * math.pi)))
            if gap > best_gap + 1e-6:
                best, best_gap = (hl, ay), gap
        if not passing:
            return best
        shot_blocked = mem.shooter.opponent_in_front(f) is not None or goal_d > c.roles.shoot_range
        if passing != "always" and not shot_blocked:
            return best
        mate = self.pass_target(f, mem)
        return mate if mate is not None else best

    def pass_target(self, f: Frame, mem: RobotMemory) -> tuple[float, float] | None:
        """The open teammate farthest up the field that a pass can reach, or ``None``."""
        rc = self.config.roles
        candidates = [(t.x, t.y) for t in f.teammates
                      if teammate_id(t.slot, mem.index) != 0 and t.age <= rc.teammate_max_age]
        candidates += f.mates_seen
        best, best_x = None, -math.inf
        for mx, my in candidates:
            d = math.hypot(mx - f.x, my - f.y)
            if mx < f.x + rc.pass_min_advance or not rc.pass_range[0] <= d <= rc.pass_range[1]:
                continue
            ux, uy = (mx - f.x) / d, (my - f.y) / d
            lane_clear = True
            for ox, oy in f.opponents:
                t = (ox - f.x) * ux + (oy - f.y) * uy
                if 0.0 < t < d and abs((ox - f.x) * uy - (oy - f.y) * ux) < rc.pass_lane_width:
                    lane_clear = False
                    break
            if lane_clear and mx > best_x:
                best, best_x = (mx, my), mx
        return best

    def open_spot(self, f: Frame, mem: RobotMemory, x: float, y: float) -> tuple[float, float]:
        """Near the nominal spot ``(x, y)``, the candidate farthest from the opponents (with hysteresis)."""
        rc = self.config.roles
        hw = self.config.field.half_width - rc.side_line_inset
        hl = self.config.field.half_length - rc.side_line_inset

        def score(px: float, py: float) -> float:
            cap = rc.open_distance_cap
            nearest = min((math.hypot(ox - px, oy - py) for ox, oy in f.opponents), default=cap)
            return rc.open_weight * min(nearest, cap) - math.hypot(px - x, py - y)

        best, best_score = None, -math.inf
        for dx in rc.open_candidates:
            for dy in rc.open_candidates:
                px, py = mem.area.field_target(max(-hl, min(hl, x + dx)), max(-hw, min(hw, y + dy)))
                s = score(px, py)
                if s > best_score:
                    best, best_score = (px, py), s
        cur = mem.open_spot
        if cur is not None and score(*cur) + rc.open_hysteresis >= best_score:
            return cur
        mem.open_spot = best
        return best
