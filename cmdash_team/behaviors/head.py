"""Head control: keep the ball in view, glance at landmarks for localization when it is stable.

The camera sees 57 degrees; the head pans +-88 degrees. Following the ball keeps the world model's
ball track alive, but localization needs landmarks (beacons and goals), which are rarely in the
same direction as the ball. So while the ball is seen, slow and not close, the head leaves it every
``glance_interval`` (more often while localization is poor) for a ``glance_time`` look at the
landmark whose bearing is reachable and nearest the ball's, then comes back.
"""

from __future__ import annotations

import math

from cmdash_team.behaviors.config import HeadConfig
from cmdash_team.behaviors.engine import Command, Frame, StateMachine, clip
from cmdash_team.field import FieldSpec, LandmarkKind
from cmdash_team.robot import RobotSpec

TRACK = "track"
GLANCE = "glance"
SCAN = "scan"


class HeadControl:
    """One robot's head machine: ``TRACK`` (look at a point), ``GLANCE`` (a landmark), ``SCAN``.

    Args:
        config: Head constants.
        robot: Head pan range.
        field: Landmark positions. Beacons and goal centres lie symmetrically about the centre
            spot, so the field-frame set is also the team-frame set of either team.
    """

    def __init__(self, config: HeadConfig, robot: RobotSpec, field: FieldSpec) -> None:
        self.config = config
        self.limit = robot.head_pan_limit
        self.landmarks = tuple((lm.x, lm.y) for lm in field.landmarks if lm.kind != LandmarkKind.POST)
        self.machine = StateMachine(SCAN)
        self.since_glance = 0.0
        self.glance_pan = 0.0
        self.scan_phase = 0.0

    def reset(self) -> None:
        """Start over: scanning, no glance pending."""
        self.machine.reset()
        self.since_glance = 0.0
        self.glance_pan = 0.0
        self.scan_phase = 0.0

    def look_at(self, f: Frame, cmd: Command, dt: float, px: float, py: float) -> None:
        """Point the head at a team-frame point (a glance cannot interrupt)."""
        self.machine.tick(dt)
        self.machine.goto(TRACK)
        cmd.head_pan = clip(f.bearing_to(px, py), -self.limit, self.limit)

    def scan(self, f: Frame, cmd: Command, dt: float) -> None:
        """Sweep the head from side to side."""
        c = self.config
        self.machine.tick(dt)
        self.machine.goto(SCAN)
        self.scan_phase += dt * 2.0 * math.pi / c.scan_period
        cmd.head_pan = c.scan_amplitude * math.sin(self.scan_phase)

    def follow_ball(self, f: Frame, cmd: Command, dt: float) -> None:
        """Keep the ball in view, with landmark glances while it is stable; scan if it is unknown."""
        c, m = self.config, self.machine
        if not f.ball_valid:
            self.scan(f, cmd, dt)
            return
        m.state_time += dt  # m.tick(dt), written out: the head follows the ball in nearly every frame
        self.since_glance += dt
        if m.state == GLANCE:
            if m.elapsed(c.glance_time):
                m.goto(TRACK)
                self.since_glance = 0.0
            else:
                cmd.head_pan = self.glance_pan
                return
        if m.state != TRACK:
            m.goto(TRACK)
        interval = c.glance_interval if f.confidence >= c.low_confidence else c.glance_interval_lost
        if (f.ball_seen and self.since_glance >= interval and math.hypot(f.bvx, f.bvy) < c.stable_speed
                and f.ball_distance > c.glance_min_ball_distance):
            pan = self._landmark_pan(f)
            if pan is not None:
                self.glance_pan = pan
                m.goto(GLANCE)
                cmd.head_pan = pan
                return
        pan, limit = f.ball_bearing, self.limit
        cmd.head_pan = -limit if pan < -limit else (limit if pan > limit else pan)  # clip(), written out

    def _landmark_pan(self, f: Frame) -> float | None:
        """Pan of the reachable landmark nearest in bearing to the ball, or ``None``."""
        best, best_gap = None, math.inf
        sep = self.config.glance_min_separation
        for lx, ly in self.landmarks:
            b = f.bearing_to(lx, ly)
            if abs(b) > self.limit:
                continue
            gap = abs(b - f.ball_bearing)
            if sep < gap < best_gap:
                best, best_gap = b, gap
        return best
