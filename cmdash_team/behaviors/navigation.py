"""Navigation with obstacle avoidance: the report's Go To Point and Avoid states (section 5.1).

Go To Point walks to a target (turning to it first when it lies far to the side, and walking
omnidirectionally to a final heading when close). It switches to Avoid when it has run for at
least ``avoid_enter_time``, the robot roughly faces the target, and a robot model blocks the path
in front. Entering Avoid picks a side once: the side whose passing waypoint is more open (fewer
robots near it, inside the field, outside forbidden areas) and closer to the target. Avoid walks
sideways to that side at full speed while keeping at least ``min_distance`` from the avoided robot,
with forward motion allowed when the gap permits. It returns to Go To Point after
``avoid_min_time`` once the path is clear, or after ``avoid_max_time`` regardless.
"""

from __future__ import annotations

import math

from cmdash_team.behaviors.areas import OwnArea
from cmdash_team.behaviors.config import NavigationConfig
from cmdash_team.behaviors.engine import Command, Frame, StateMachine, clip
from cmdash_team.field import FieldSpec
from cmdash_team.robot import RobotSpec

_TWO_PI = 2.0 * math.pi  # rad

GO_TO_POINT = "go_to_point"
AVOID = "avoid"


class Navigator:
    """One robot's Go To Point / Avoid machine.

    Args:
        config: Navigation constants.
        robot: Walk limits.
        field: Field map (for the openness of a side).
        area: The own penalty area (a field player's avoid side must not lead into it).

    Attributes:
        machine: The state machine (``GO_TO_POINT`` or ``AVOID``).
        side: The Avoid side: +1 passes the obstacle on its left (as seen along the path), -1 right.
        obstacle: Team-frame position of the robot being avoided, or ``None``.
        target: The last target walked to (team frame), for inspection and tests.
    """

    def __init__(self, config: NavigationConfig, robot: RobotSpec, field: FieldSpec, area: OwnArea) -> None:
        self.config = config
        self.robot = robot
        self.field = field
        self.area = area
        self.machine = StateMachine(GO_TO_POINT)
        self.side = 1.0
        self.obstacle: tuple[float, float] | None = None
        self.target: tuple[float, float] | None = None

    def reset(self) -> None:
        """Forget the current avoidance."""
        self.machine.reset()
        self.side = 1.0
        self.obstacle = None
        self.target = None

    # -- perception of the path ---------------------------------------------------------------------
    def blocking(self, f: Frame, tx: float, ty: float) -> tuple[float, float] | None:
        """The nearest robot model that blocks the straight path to ``(tx, ty)``, or ``None``."""
        c = self.config
        x, y = f.x, f.y
        dx, dy = tx - x, ty - y
        d = math.hypot(dx, dy)
        if d < 1e-6:
            return None
        ux, uy = dx / d, dy / d
        limit = min(c.lookahead, d - c.target_clearance)
        best, best_t = None, math.inf
        hw = c.corridor_half_width
        for ox, oy in f.robots:
            rx, ry = ox - x, oy - y
            t = rx * ux + ry * uy
            if t <= 0.0 or t > limit or t >= best_t:
                continue
            if abs(ux * ry - uy * rx) < hw:
                best, best_t = (ox, oy), t
        return best

    def choose_side(self, f: Frame, tx: float, ty: float, ox: float, oy: float, field_player: bool) -> float:
        """The Avoid side for obstacle ``(ox, oy)`` on the way to ``(tx, ty)``: +1 left, -1 right."""
        c = self.config
        dx, dy = tx - f.x, ty - f.y
        d = math.hypot(dx, dy) or 1.0
        nx, ny = -dy / d, dx / d  # left normal of the path
        hl, hw = self.field.half_length - c.edge_margin, self.field.half_width - c.edge_margin
        best_side, best_cost = 1.0, math.inf
        for side in (1.0, -1.0):
            wx, wy = ox + side * nx * c.pass_clearance, oy + side * ny * c.pass_clearance
            # Closeness: the length of the detour through the waypoint.
            cost = math.hypot(wx - f.x, wy - f.y) + math.hypot(tx - wx, ty - wy)
            # Openness: other robots crowding the waypoint, the field's edge, the own area.
            for rx, ry in f.robots:
                if rx == ox and ry == oy:
                    continue
                gap = math.hypot(rx - wx, ry - wy)
                if gap < c.crowd_radius:
                    cost += c.crowd_weight * (c.crowd_radius - gap)
            if abs(wx) > hl or abs(wy) > hw:
                cost += c.closed_cost
            if field_player and self.area.inside(wx, wy, self.area.margin):
                cost += c.closed_cost
            if cost < best_cost - 1e-9:
                best_side, best_cost = side, cost
        return best_side

    # -- the machine --------------------------------------------------------------------------------
    def step(self, f: Frame, cmd: Command, dt: float, tx: float, ty: float, heading: float | None = None, *,
             avoid: bool = True, field_player: bool = True) -> None:
        """Walk one frame towards ``(tx, ty)`` (team frame), ending at ``heading`` if given.

        Writes ``cmd.forward``, ``cmd.sideways`` and ``cmd.turn``; head, kick and grab are left alone.

        Args:
            f: This frame's belief.
            cmd: The command to write.
            dt: Frame duration (s).
            tx, ty: Target (m).
            heading: Final heading (rad), or ``None`` to face the direction of travel.
            avoid: Whether Avoid may be entered (False in the no-avoid ablation).
            field_player: Whether the own penalty area is forbidden (all robots but the goalie).
        """
        c, m = self.config, self.machine
        if field_player:
            tx, ty = self.area.field_waypoint(f.x, f.y, tx, ty)
        self.target = (tx, ty)
        m.state_time += dt  # m.tick(dt), written out: the navigator runs in nearly every frame
        if m.state == GO_TO_POINT:
            # The path is only looked at once the other conditions hold (it is the costly test);
            # f.bearing_to(tx, ty), written out.
            if (avoid and m.elapsed(c.avoid_enter_time)
                    and abs(math.remainder(math.atan2(ty - f.y, tx - f.x) - f.theta, _TWO_PI)) < c.facing_tolerance):
                blocker = self.blocking(f, tx, ty)
                if blocker is not None:
                    self.side = self.choose_side(f, tx, ty, blocker[0], blocker[1], field_player)
                    self.obstacle = blocker
                    m.goto(AVOID)
        elif m.state == AVOID:
            blocker = self.blocking(f, tx, ty)
            self._follow_obstacle(f, blocker)
            if (m.elapsed(c.avoid_min_time) and blocker is None) or m.elapsed(c.avoid_max_time):
                self.obstacle = None
                m.goto(GO_TO_POINT)
        if m.state == AVOID:
            self._avoid(f, cmd, tx, ty)
        else:
            self.go_to_point(f, cmd, tx, ty, heading)

    def _follow_obstacle(self, f: Frame, blocker: tuple[float, float] | None) -> None:
        """Keep the avoided robot's position current: it may walk, and its model moves."""
        if self.obstacle is None:
            self.obstacle = blocker
            return
        ox, oy = self.obstacle
        best, best_d = None, self.config.obstacle_match_radius
        for rx, ry in f.robots:
            d = math.hypot(rx - ox, ry - oy)
            if d < best_d:
                best, best_d = (rx, ry), d
        if best is not None:
            self.obstacle = best

    def go_to_point(self, f: Frame, cmd: Command, tx: float, ty: float, heading: float | None = None) -> None:
        """The Go To Point action: walk to ``(tx, ty)``, no avoidance, no state."""
        c, r = self.config, self.robot
        # f.local() and wrap() written out: Go To Point runs in nearly every frame.
        dx, dy, cos, sin = tx - f.x, ty - f.y, f.cos, f.sin
        lx, ly = cos * dx + sin * dy, -sin * dx + cos * dy
        d = math.hypot(lx, ly)
        if d < c.heading_blend_distance:
            # Close: walk omnidirectionally and turn to the final heading (or keep facing).
            angle = math.remainder(heading - f.theta, _TWO_PI) if heading is not None else 0.0
            if d > c.arrive_distance:
                # clip() written out, here and below.
                fwd, side = c.distance_gain * lx, c.distance_gain * ly
                cmd.forward = -r.max_backward if fwd < -r.max_backward else (r.max_forward if fwd > r.max_forward
                                                                            else fwd)
                cmd.sideways = -r.max_sideways if side < -r.max_sideways else (r.max_sideways if side > r.max_sideways
                                                                              else side)
            else:
                cmd.forward = cmd.sideways = 0.0
        else:
            angle = bearing = math.atan2(ly, lx) if d > 1e-9 else 0.0
            # Conditionals, not max/min: the same choice (ties and NaN included), cheaper.
            scale = 1.0 - abs(bearing) / c.walk_cone
            scale = scale if scale > 0.0 else 0.0
            speed = c.distance_gain * d
            cmd.forward = (speed if speed < r.max_forward else r.max_forward) * scale
            side = c.distance_gain * ly
            side = -r.max_sideways if side < -r.max_sideways else (r.max_sideways if side > r.max_sideways else side)
            cmd.sideways = side * c.far_sideways_factor * scale
        turn = c.turn_gain * angle
        cmd.turn = -r.max_turn if turn < -r.max_turn else (r.max_turn if turn > r.max_turn else turn)

    def _avoid(self, f: Frame, cmd: Command, tx: float, ty: float) -> None:
        """The Avoid action: full-speed sideways, forward only as far as the gap allows."""
        c, r = self.config, self.robot
        # The side was chosen relative to the path; the robot roughly faces along it, so the
        # path's left is the robot's left.
        cmd.sideways = self.side * r.max_sideways
        forward = r.max_forward
        if self.obstacle is not None:
            olx, oly = f.local(*self.obstacle)
            if olx > 0.0 and abs(oly) < c.corridor_half_width:
                gap = math.hypot(olx, oly) - c.min_distance
                # Negative gap backs off: the minimum distance is kept, not just not-approached.
                forward = r.max_forward * clip(gap / c.forward_ramp, -c.max_backoff, 1.0)
        cmd.forward = forward
        cmd.turn = clip(c.turn_gain * c.avoid_turn_factor * f.bearing_to(tx, ty), -r.max_turn, r.max_turn)
