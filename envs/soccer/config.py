"""Parameters of the simulated world, one frozen dataclass per component.

Every field has its unit and a one-line docstring. Make variants with ``dataclasses.replace``;
the env takes one instance of each as a keyword argument (``physics=``, ``referee=``, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from cmdash_team.game import GAME_STATES, TEAMS  # noqa: F401 - the env and its configs use both
from cmdash_team.checks import check_thresholds


@dataclass(frozen=True)
class PhysicsConfig:
    """The pymunk world: time steps, robot drive, ball, kicks, walls.

    Attributes:
        substeps: Physics sub-steps per 1/30 s frame; 4 keeps the fastest ball under one ball
            radius of travel per sub-step.
        robot_drive_force: Force the walk can exert at full commanded speed to reach its commanded
            velocity (N); also how hard robots push each other.
        robot_stand_force: Force a standing robot's legs resist being moved with (N); the drive
            force grows linearly from this to ``robot_drive_force`` with the commanded speed, so a
            walking robot can push a standing one.
        robot_drive_torque: Torque the walk can exert to reach its commanded turn rate (N m).
        robot_friction: Coulomb friction of robot shapes (unitless).
        robot_elasticity: Restitution of robot shapes (unitless).
        ball_mass: Mass of the ball (kg).
        ball_friction: Coulomb friction of the ball's shape (unitless).
        ball_elasticity: Restitution of the ball (unitless).
        ball_rolling_decel: Constant deceleration of a rolling ball on the carpet (m/s^2).
        ball_max_speed: Hard cap on the ball's speed (m/s); walls are sized for it.
        wall_margin: Walls stand this far beyond the carpet's edge (m).
        wall_thickness: Thickness of the outer walls (m).
        goal_wall_thickness: Thickness of the goal's side and back walls (m).
        forward_kick_speed: Ball speed of the forward (chest) kick (m/s).
        head_kick_speed: Ball speed of the left/right head kicks (m/s).
        head_kick_angle: Direction of a head kick from straight ahead (rad, estimate).
        kick_speed_noise: Relative standard deviation of kick speed (unitless).
        kick_angle_noise: Standard deviation of kick direction (rad).
        kick_duration: The robot cannot walk or kick again for this long after a kick (s).
        kick_reach: How far ahead of the body's front edge the ball can be kicked from (m).
        kick_half_width: Half the width of the kick zone across the robot (m).
        grab_reach: How far ahead of the body's front edge the ball can be grabbed from (m).
        grab_half_width: Half the width of the grab zone across the robot (m).
        touch_margin: Ball within this distance of a robot's footprint counts as a touch (m).
    """

    substeps: int = 4
    robot_drive_force: float = 30.0
    robot_stand_force: float = 12.0
    robot_drive_torque: float = 6.0
    robot_friction: float = 0.4
    robot_elasticity: float = 0.1
    ball_mass: float = 0.05
    ball_friction: float = 0.3
    ball_elasticity: float = 0.6
    ball_rolling_decel: float = 0.8
    ball_max_speed: float = 4.0
    wall_margin: float = 0.1
    wall_thickness: float = 0.2
    goal_wall_thickness: float = 0.04
    forward_kick_speed: float = 2.5
    head_kick_speed: float = 1.8
    head_kick_angle: float = math.radians(75.0)
    kick_speed_noise: float = 0.08
    kick_angle_noise: float = math.radians(4.0)
    kick_duration: float = 0.5
    kick_reach: float = 0.12
    kick_half_width: float = 0.10
    grab_reach: float = 0.09
    grab_half_width: float = 0.07
    touch_margin: float = 0.015


@dataclass(frozen=True)
class OdometryConfig:
    """The robot's only knowledge of its own motion: its commanded walk, with error.

    Attributes:
        systematic_forward: Relative scale error of forward motion (unitless).
        systematic_sideways: Relative scale error of sideways motion (unitless).
        systematic_turn: Relative scale error of turning (unitless).
        noise_translation: Standard deviation of translation error per metre walked (unitless).
        noise_rotation: Standard deviation of rotation error per radian turned (unitless).
        noise_floor_translation: Standard deviation of translation error per frame while walking (m).
        noise_floor_rotation: Standard deviation of rotation error per frame while walking (rad).
    """

    systematic_forward: float = 0.05
    systematic_sideways: float = -0.05
    systematic_turn: float = 0.03
    noise_translation: float = 0.1
    noise_rotation: float = 0.1
    noise_floor_translation: float = 0.0005
    noise_floor_rotation: float = 0.002


@dataclass(frozen=True)
class GeometricCameraConfig:
    """Detections computed from scene geometry, with a recognition, noise and false-positive model.

    Attributes:
        ball_range: Maximum distance at which the ball is detected (m).
        robot_range: Maximum distance at which robots are detected (m).
        landmark_range: Maximum distance at which beacons and goals are detected (m).
        line_range: Maximum distance of detected field-line points (m).
        max_line_points: Field-line points reported per frame (count).
        line_sample_spacing: Spacing of candidate points along the field lines (m).
        full_recognition_fraction: Recognition rate is ``recognition_near`` up to this fraction
            of an object's range, then falls linearly to ``recognition_far`` (unitless).
        recognition_near: Probability of detecting a visible object when near (unitless).
        recognition_far: Probability of detecting a visible object at its range limit (unitless).
        distance_noise: Relative standard deviation of distances (unitless).
        distance_noise_floor: Absolute standard deviation of distances (m).
        bearing_noise: Standard deviation of bearings (rad).
        red_team_recall: Probability that a red robot's uniform is seen as red (else it is
            reported blue, as the report's detector does when no red is found).
        false_robot_rate: Probability per frame of a false robot detection (unitless).
        false_ball_rate: Probability per frame of a false ball detection (unitless).
        occluder_radius: Radius of a robot as an occluder, seen from a camera (m).
    """

    ball_range: float = 4.5
    robot_range: float = 1.5
    landmark_range: float = 6.5
    line_range: float = 1.5
    max_line_points: int = 8
    line_sample_spacing: float = 0.1
    full_recognition_fraction: float = 0.5
    recognition_near: float = 0.95
    recognition_far: float = 0.5
    distance_noise: float = 0.08
    distance_noise_floor: float = 0.01
    bearing_noise: float = math.radians(2.0)
    red_team_recall: float = 0.9
    false_robot_rate: float = 0.01
    false_ball_rate: float = 0.005
    occluder_radius: float = 0.12

    def __post_init__(self) -> None:
        check_thresholds(self, fractions=("full_recognition_fraction", "recognition_near", "recognition_far",
                                          "red_team_recall", "false_robot_rate", "false_ball_rate"),
                         positive=("ball_range", "robot_range", "landmark_range", "line_range",
                                   "line_sample_spacing"))


@dataclass(frozen=True)
class RefereeConfig:
    """Game flow and the league's rules; each rule can be switched off.

    Attributes:
        start_state: Game state after ``reset``: "initial", "ready", "set" or "playing".
        auto_place_ready: In "ready", place robots at their kick-off positions at once instead of
            letting them walk there.
        ready_duration: Longest "ready" phase before the referee places robots (s).
        set_duration: Length of the "set" phase before play starts (s).
        initial_duration: Length of the "initial" phase (s).
        removal_duration: Length of a standard removal (s).
        ball_holding: Whether the ball-holding rule is enforced.
        ball_holding_limit: Longest a field player may hold the ball (s).
        goalie_holding_limit: Longest the goalie may hold the ball inside its own area (s).
        pushing: Whether the player-pushing rule is enforced.
        pushing_limit: Longest a robot may push an opponent (s).
        pushing_exempt_radius: The robot nearest the ball, within this distance of it, may push (m).
        pushing_contact_distance: Robot centres closer than this are in contact (m).
        pushing_min_speed: Commanded speed towards the other robot that counts as pushing (m/s).
        illegal_defender: Whether the illegal-defender rule is enforced.
        leaving_field: Whether leaving the carpet is penalized.
        game_stuck: Whether a game with no touch restarts with a kick-off.
        game_stuck_limit: Time without a touch before the restart (s).
        ball_out: Whether the ball is placed back after leaving the field.
        kickoff_rule: Whether a shot before the ball leaves the centre circle is disallowed.
        reentry_clearance: A re-entering robot steps along the halfway line until no robot is
            this close (m).
    """

    start_state: str = "ready"
    auto_place_ready: bool = True
    ready_duration: float = 45.0
    set_duration: float = 0.5
    initial_duration: float = 0.0
    removal_duration: float = 30.0
    ball_holding: bool = True
    ball_holding_limit: float = 3.0
    goalie_holding_limit: float = 5.0
    pushing: bool = True
    pushing_limit: float = 3.0
    pushing_exempt_radius: float = 0.5
    pushing_contact_distance: float = 0.33
    pushing_min_speed: float = 0.05
    illegal_defender: bool = True
    leaving_field: bool = True
    game_stuck: bool = True
    game_stuck_limit: float = 30.0
    ball_out: bool = True
    kickoff_rule: bool = True
    reentry_clearance: float = 0.4

    def __post_init__(self) -> None:
        if self.start_state not in GAME_STATES[:4]:
            raise ValueError(f"start_state must be one of {GAME_STATES[:4]}, got {self.start_state!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and (not math.isfinite(v) or v < 0):
                raise ValueError(f"RefereeConfig.{f.name} must be a finite number >= 0, got {v}")


@dataclass(frozen=True)
class RewardConfig:
    """Reward terms and their weights; each term is reported in ``infos[agent]["reward_terms"]``.

    Attributes:
        goal: Reward for every robot of the scoring team, and minus it for the conceding team.
        ball_progress: Weight of the ball's velocity towards the opponent goal (per m/s per frame).
        ball_distance: Weight of the robot's distance to the ball (per m per frame; use a
            negative weight to reward approaching).
        penalty: Reward when the robot is removed (use a negative weight).
        kick: Reward for each kick that touches the ball.
    """

    goal: float = 1.0
    ball_progress: float = 0.0
    ball_distance: float = 0.0
    penalty: float = 0.0
    kick: float = 0.0

    def terms(self) -> tuple[str, ...]:
        """Names of all terms, in the order they are reported."""
        return tuple(f.name for f in fields(self))
