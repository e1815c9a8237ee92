"""Ball search that reasons about occlusion (report section 5).

When the ball vanished where a robot now stands (``Belief.ball_occluder``), spinning in place is
useless: the robot walks ``AROUND`` that robot to a point beside it, looking past it. Otherwise it
runs a head ``SCAN`` standing still, then a ``TURN`` in place with the head scanning, then follows
the ``TEAMMATE`` reports (the belief's best ball already folds them in: ``ball.source`` says
where it came from), and with nothing to follow ``WANDER``s towards a fallback point with the head
scanning before scanning again.
"""

from __future__ import annotations

import math

from cmdash_team.behaviors.config import SearchConfig
from cmdash_team.behaviors.engine import Command, Frame, StateMachine
from cmdash_team.behaviors.head import HeadControl
from cmdash_team.behaviors.navigation import Navigator
from cmdash_team.world_model import Source

AROUND = "around"
SCAN = "scan"
TURN = "turn"
TEAMMATE = "teammate"
WANDER = "wander"
_FROM_TEAMMATE = Source.TEAMMATE  # a module constant: an enum member lookup costs ~60 ns on Python 3.11


class BallSearch:
    """One robot's search machine.

    Args:
        config: Search constants.
        navigator: The robot's navigator (walking around, to reports, wandering).
        head: The robot's head control.

    Attributes:
        machine: The state machine.
        active: Whether a search is running (the next :meth:`step` after a stop starts afresh).
        waypoint: The walk-around point (team frame) while in ``AROUND``.
        turn_sign: Direction of the turn in place (+1 counter-clockwise).
    """

    def __init__(self, config: SearchConfig, navigator: Navigator, head: HeadControl) -> None:
        self.config = config
        self.nav = navigator
        self.head = head
        self.machine = StateMachine(SCAN)
        self.active = False
        self.waypoint: tuple[float, float] | None = None
        self.turn_sign = 1.0

    def reset(self) -> None:
        """No search running."""
        self.machine.reset()
        self.active = False
        self.waypoint = None
        self.turn_sign = 1.0

    def stop(self) -> None:
        """The ball is found: the next search starts from the beginning."""
        self.active = False

    def _start(self, f: Frame) -> None:
        self.active = True
        self.turn_sign = 1.0 if f.ball_bearing >= 0.0 else -1.0
        if f.occluder is not None:
            self.waypoint = self._around_point(f, *f.occluder)
            self.machine.reset(AROUND)
        elif (f.ball_valid and f.ball_source == _FROM_TEAMMATE
              and f.ball_distance > self.config.teammate_first_distance):
            self.machine.reset(TEAMMATE)
        else:
            self.machine.reset(SCAN)

    def _around_point(self, f: Frame, ox: float, oy: float) -> tuple[float, float]:
        """A point beside the occluder, on its more open side (nearer the field's axis, fewer robots).

        The point lies ``occluder_offset`` to the side of the occluder, perpendicular to the line of
        sight, so from there the line of sight passes the occluder and reaches where the ball was.
        """
        dx, dy = ox - f.x, oy - f.y
        d = math.hypot(dx, dy) or 1.0
        nx, ny = -dy / d, dx / d
        c = self.config
        off, back = c.occluder_offset, c.occluder_back
        best, best_cost = None, math.inf
        for side in (1.0, -1.0):
            wx, wy = ox + side * nx * off - back * dx / d, oy + side * ny * off - back * dy / d
            cost = abs(wy)  # prefer the side towards the field's inside
            for rx, ry in f.robots:
                if (rx, ry) != (ox, oy):
                    cost += max(0.0, c.crowd_radius - math.hypot(rx - wx, ry - wy)) * c.crowd_weight
            if cost < best_cost:
                best, best_cost = (wx, wy), cost
        return best

    def step(self, f: Frame, cmd: Command, dt: float, fallback: tuple[float, float], *, avoid: bool = True,
             field_player: bool = True) -> None:
        """One frame of search; ``fallback`` is where to wander with nothing to go on (team frame)."""
        c, m = self.config, self.machine
        if not self.active:
            self._start(f)
        m.tick(dt)
        if m.state == AROUND:
            wx, wy = self.waypoint
            if m.elapsed(c.around_timeout) or math.hypot(wx - f.x, wy - f.y) < c.arrive_distance:
                m.goto(SCAN)
            else:
                self.nav.step(f, cmd, dt, wx, wy, None, avoid=avoid, field_player=field_player)
                if f.occluder is not None:
                    self.head.look_at(f, cmd, dt, *f.occluder)
                else:
                    self.head.scan(f, cmd, dt)
                return
        if m.state == SCAN:
            if m.elapsed(c.scan_time):
                m.goto(TURN)
            else:
                cmd.stop_walk()
                self.head.scan(f, cmd, dt)
                return
        if m.state == TURN:
            if m.elapsed(c.turn_time):
                m.goto(TEAMMATE if f.ball_valid and f.ball_source == _FROM_TEAMMATE else WANDER)
            else:
                cmd.stop_walk()
                cmd.turn = self.turn_sign * c.turn_speed
                self.head.scan(f, cmd, dt)
                return
        if m.state == TEAMMATE:
            if not (f.ball_valid and f.ball_source == _FROM_TEAMMATE):
                m.goto(WANDER)
            else:
                self.nav.step(f, cmd, dt, f.bx, f.by, None, avoid=avoid, field_player=field_player)
                self.head.look_at(f, cmd, dt, f.bx, f.by)
                return
        if m.state == WANDER:
            if f.ball_valid and f.ball_source == _FROM_TEAMMATE:
                m.goto(TEAMMATE)
                self.nav.step(f, cmd, dt, f.bx, f.by, None, avoid=avoid, field_player=field_player)
                self.head.look_at(f, cmd, dt, f.bx, f.by)
                return
            if m.elapsed(c.wander_time):
                m.goto(SCAN)
                cmd.stop_walk()
            else:
                self.nav.step(f, cmd, dt, fallback[0], fallback[1], None, avoid=avoid, field_player=field_player)
            self.head.scan(f, cmd, dt)
