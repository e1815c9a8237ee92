"""Taking the ball and shooting, with the report's dodge (section 5.2).

``APPROACH`` walks to the ball with the navigator (so it avoids robots on the way). Close and
roughly facing it, ``CHARGE`` walks onto it with the grab on; the ball is then below the image
(closer than ~0.27 m), so the charge steers by the world model's memory of it. A loose ball that is
already lined up with the aim, with nobody close ahead, is kicked directly instead of grabbed.

With the ball held: ``TURN`` to the aim. Aligned, with an opponent in front (and dodging on):
``INITIAL`` picks the side towards the inside of the field, ``DODGE`` walks sideways at full speed
with no forward motion and, after at least ``dodge_clear_time`` with nobody in front, ``KICK``.
Whatever the state, once the ball has been held for ``kick_deadline`` the robot kicks at once (with
a head kick if the aim is far to one side), so the ball leaves before the 3 s holding penalty.
``RECOVER`` waits for the kick motion to end.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from cmdash_team.behaviors.config import ShootConfig
from cmdash_team.behaviors.engine import (
    FORWARD_KICK,
    LEFT_HEAD_KICK,
    RIGHT_HEAD_KICK,
    Command,
    Frame,
    StateMachine,
    clip,
    wrap,
)
from cmdash_team.behaviors.navigation import Navigator
from cmdash_team.robot import RobotSpec

APPROACH = "approach"
CHARGE = "charge"
TURN = "turn"
INITIAL = "initial"
DODGE = "dodge"
KICK = "kick"
RECOVER = "recover"
HELD_STATES = (TURN, INITIAL, DODGE, KICK)


class Shooter:
    """One robot's ball-handling machine.

    Args:
        config: Shooting constants.
        robot: Walk limits.
        navigator: The robot's navigator, used by ``APPROACH``.

    Attributes:
        machine: The state machine.
        side: The dodge side (+1 left, -1 right), chosen in ``INITIAL``.
        kicked: Whether the last frame's command fired a kick.
    """

    def __init__(self, config: ShootConfig, robot: RobotSpec, navigator: Navigator) -> None:
        self.config = config
        self.robot = robot
        self.nav = navigator
        self.machine = StateMachine(APPROACH)
        self.side = 1.0
        self.kicked = False

    def reset(self) -> None:
        """Start over with an approach."""
        self.machine.reset()
        self.side = 1.0
        self.kicked = False

    def opponent_in_front(self, f: Frame) -> tuple[float, float] | None:
        """Robot-frame position of the nearest non-teammate model in the front corridor, or ``None``."""
        c = self.config
        best, best_x = None, c.front_length
        for ox, oy in f.opponents:
            lx, ly = f.local(ox, oy)
            if 0.0 < lx < best_x and abs(ly) < c.front_half_width:
                best, best_x = (lx, ly), lx
        return best

    def inside_side(self, f: Frame, opponent: tuple[float, float] | None) -> float:
        """The sideways direction (+1 left, -1 right) towards the field's inside.

        The inside is towards the field's long axis (y = 0); its robot-frame lateral component is
        ``-y * cos(theta)``. Near the axis the inside is undefined, so the side away from the
        opponent is taken.
        """
        if abs(f.y) >= self.config.centre_band:
            lateral = -f.y * f.cos
            if lateral != 0.0:
                return 1.0 if lateral > 0.0 else -1.0
        if opponent is not None and opponent[1] > 0.0:
            return -1.0
        return 1.0

    def step(self, f: Frame, cmd: Command, dt: float, aim: tuple[float, float], *, dodge: bool = True,
             direct_kick: bool = True, avoid: bool = True, field_player: bool = True,
             ball_target: Callable[[float, float], tuple[float, float]] | None = None) -> None:
        """One frame of ball handling towards ``aim`` (team frame).

        Args:
            f: This frame's belief.
            cmd: The command to write (walk, kick and grab; the head is the caller's).
            dt: Frame duration (s).
            aim: Where the ball should go (m).
            dodge: Whether to dodge an opponent in front before kicking.
            direct_kick: Whether a lined-up loose ball is kicked without grabbing.
            avoid: Whether the approach may avoid robots.
            field_player: Whether the own penalty area is forbidden.
            ball_target: Maps the ball position to the point the approach may walk to (the role's
                legal region); the charge only starts when that point is the ball itself.
        """
        c, m, r = self.config, self.machine, self.robot
        m.state_time += dt  # m.tick(dt), written out: the attacker runs the shooter in nearly every frame
        self.kicked = False

        # Transitions that hold in every state: the ball arrived under the chin, or left it.
        if f.holding:
            if m.state not in HELD_STATES:
                m.goto(TURN)
            if f.hold_time + 1e-9 >= c.kick_deadline:
                m.goto(KICK)
        elif m.state in HELD_STATES and m.state != KICK:
            m.goto(APPROACH)

        if m.state == APPROACH:
            if not f.ball_valid:
                cmd.stop_walk()
                return
            tx, ty = (f.bx, f.by) if ball_target is None else ball_target(f.bx, f.by)
            reachable = abs(tx - f.bx) < 1e-6 and abs(ty - f.by) < 1e-6
            if reachable and f.ball_distance < c.charge_distance and abs(f.ball_bearing) < c.charge_bearing:
                m.goto(CHARGE)
            else:
                self.nav.step(f, cmd, dt, tx, ty, math.atan2(f.by - f.y, f.bx - f.x),
                              avoid=avoid, field_player=field_player)
                cmd.grab = True  # harmless until the ball is in reach
                return
        # The aim's bearing, which every state from here on steers or kicks by (the approach does not).
        aim_err = wrap(math.atan2(aim[1] - f.y, aim[0] - f.x) - f.theta)
        if m.state == CHARGE:
            if f.kicking:
                m.goto(RECOVER)
            elif (not f.ball_valid or m.elapsed(c.charge_timeout) or f.ball_distance > c.charge_exit_distance
                  or abs(f.ball_bearing) > c.charge_exit_bearing):
                m.goto(APPROACH)
                cmd.stop_walk()
                return
            else:
                self._charge(f, cmd, aim_err, direct_kick)
                return
        if m.state == TURN:
            cmd.stop_walk()
            cmd.grab = True
            cmd.turn = clip(c.turn_gain * aim_err, -r.max_turn, r.max_turn)
            if abs(aim_err) < c.kick_alignment:
                front = self.opponent_in_front(f) if dodge else None
                if front is None:
                    m.goto(KICK)
                else:
                    m.goto(INITIAL)
            else:
                return
        if m.state == INITIAL:
            self.side = self.inside_side(f, self.opponent_in_front(f))
            m.goto(DODGE)
        if m.state == DODGE:
            if m.elapsed(c.dodge_clear_time) and self.opponent_in_front(f) is None:
                m.goto(KICK)
            else:
                cmd.forward = 0.0
                cmd.sideways = self.side * r.max_sideways
                cmd.turn = clip(c.turn_gain * aim_err, -r.max_turn, r.max_turn)
                cmd.grab = True
                return
        if m.state == KICK:
            if f.kicking and m.state_time > 0.0:
                m.goto(RECOVER)
            elif not f.holding and m.state_time > 0.0:
                m.goto(RECOVER)  # the ball went (kicked or lost); start over after the motion
            else:
                cmd.stop_walk()
                cmd.kick = True
                cmd.kick_type = self._kick_type(aim_err)
                cmd.grab = False
                self.kicked = True
                return
        if m.state == RECOVER:
            cmd.stop_walk()
            if not f.kicking and m.elapsed(c.recover_time):
                m.goto(APPROACH)

    def _charge(self, f: Frame, cmd: Command, aim_err: float, direct_kick: bool) -> None:
        """Walk onto the ball, steering by its (remembered) position; kick it if it is lined up."""
        c, r = self.config, self.robot
        lx, ly = f.local(f.bx, f.by)
        cmd.forward = c.charge_speed
        cmd.sideways = clip(c.lateral_gain * ly, -r.max_sideways, r.max_sideways)
        cmd.turn = clip(c.turn_gain * f.ball_bearing, -r.max_turn, r.max_turn)
        cmd.grab = True
        if direct_kick and abs(aim_err) < c.direct_kick_cone:
            front = self.opponent_in_front(f)
            if (front is None or front[0] > c.direct_kick_clear) and (
                    c.kick_zone_near < lx < c.kick_zone_far and abs(ly) < c.kick_zone_half_width):
                cmd.kick = True
                cmd.kick_type = FORWARD_KICK
                cmd.grab = False
                self.kicked = True

    def _kick_type(self, aim_err: float) -> int:
        """Forward kick, or at the deadline a head kick towards an aim far to one side."""
        if aim_err > self.config.head_kick_error:
            return LEFT_HEAD_KICK
        if aim_err < -self.config.head_kick_error:
            return RIGHT_HEAD_KICK
        return FORWARD_KICK
