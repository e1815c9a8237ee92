"""Parameters of the CMDash behaviours (SI units: m, s, rad, m/s, rad/s).

Every constant a behaviour uses is a named field here, so a variant is a ``dataclasses.replace``
away and nothing is tuned by a number buried in code. The report's own constants (the 0.3 s /
0.5 s / 2 s of navigation, the 0.3 s of dodging, the 3 s ball-holding limit) keep their values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cmdash_team.field import FIELD, FieldSpec
from cmdash_team.robot import ERS7, RobotSpec


@dataclass(frozen=True)
class NavigationConfig:
    """Go To Point and Avoid (report section 5.1).

    Attributes:
        avoid_enter_time: Go To Point must have run this long before it may switch to Avoid (s).
        avoid_min_time: Avoid runs at least this long before a clear path ends it (s).
        avoid_max_time: Avoid ends after this long whatever the path looks like (s).
        facing_tolerance: "Roughly facing the target": bearing of the target below this (rad).
        lookahead: Robots farther along the path than this do not block it (m).
        corridor_half_width: A robot whose centre is closer than this to the path blocks it (m).
        target_clearance: Robots within this of the target along the path do not block it, so a
            robot at the ball is contested, not avoided (m; the rules let the robot nearest the
            ball push within 0.5 m of it).
        pass_clearance: Lateral offset from the obstacle of the waypoint that scores a side (m).
        crowd_radius: Other robots within this of a side's waypoint make that side less open (m).
        crowd_weight: Cost of a side per metre a robot intrudes into its crowd radius (m/m).
        edge_margin: A side whose waypoint lies closer than this to the field edge is penalized (m).
        closed_cost: Cost added to a side that leaves the field or enters a forbidden area (m).
        min_distance: Avoid keeps obstacle centres at least this far ahead (m).
        forward_ramp: Forward speed in Avoid rises from zero at ``min_distance`` to full over this (m).
        max_backoff: Closer than ``min_distance``, Avoid backs off at up to this fraction of the
            forward speed (ratio).
        avoid_turn_factor: Avoid turns towards the target this much slower than Go To Point (ratio).
        obstacle_match_radius: The avoided robot is followed to the nearest model within this (m).
        turn_gain: Turn rate per radian of bearing error (1/s).
        distance_gain: Walk speed per metre of distance to the target (1/s).
        walk_cone: Beyond this target bearing the robot turns in place before walking (rad).
        far_sideways_factor: Far from the target, the sideways correction is scaled by this so the
            robot mostly turns towards the target instead of crabbing (ratio).
        arrive_distance: The target counts as reached within this distance (m).
        heading_blend_distance: Within this of the target the robot walks omnidirectionally and
            turns to the requested final heading (m).
    """

    avoid_enter_time: float = 0.3
    avoid_min_time: float = 0.5
    avoid_max_time: float = 2.0
    facing_tolerance: float = 0.6
    lookahead: float = 0.9
    corridor_half_width: float = 0.32
    target_clearance: float = 0.5
    pass_clearance: float = 0.5
    crowd_radius: float = 0.6
    crowd_weight: float = 2.0
    edge_margin: float = 0.2
    closed_cost: float = 3.0
    min_distance: float = 0.45
    forward_ramp: float = 0.3
    max_backoff: float = 0.5
    avoid_turn_factor: float = 0.5
    obstacle_match_radius: float = 0.5
    turn_gain: float = 3.0
    distance_gain: float = 1.5
    walk_cone: float = 0.9
    far_sideways_factor: float = 0.5
    arrive_distance: float = 0.06
    heading_blend_distance: float = 0.4


@dataclass(frozen=True)
class ShootConfig:
    """Taking the ball, turning with it, dodging and kicking (report section 5.2).

    Attributes:
        charge_distance: Within this ball distance (and bearing) the robot walks onto the ball (m).
        charge_bearing: Largest ball bearing at which the charge starts (rad).
        charge_exit_distance: A charge gives up when the ball is farther than this (m; hysteresis).
        charge_exit_bearing: A charge gives up when the ball bearing exceeds this (rad).
        charge_speed: Forward speed while walking onto the ball (m/s).
        charge_timeout: A charge that has not taken the ball after this long starts over (s).
        lateral_gain: Sideways speed per metre of lateral ball offset while charging (1/s).
        turn_gain: Turn rate per radian of aim error while turning with the ball (1/s).
        kick_alignment: Aim error under which the held ball is kicked (rad).
        front_length: An opponent closer than this ahead is "in front" (m).
        front_half_width: ... and within this of the robot's axis (m).
        dodge_clear_time: Dodge runs at least this long, then kicks once nobody is in front (s).
        kick_deadline: Holding this long kicks at once, before the 3 s ball-holding penalty (s).
        centre_band: Within this |y| of the field's axis "the inside" is undefined and the dodge
            goes away from the opponent instead (m).
        head_kick_error: At the deadline an aim error beyond this uses the head kick to that side (rad).
        direct_kick_cone: Facing the aim within this, a loose ball is kicked without grabbing (rad).
        direct_kick_clear: ... when no opponent stands this close ahead (m).
        kick_zone_near: A loose ball is kicked when it lies this far ahead of the body centre... (m).
        kick_zone_far: ... up to this far (m; the env's kick zone ends at 0.312 m).
        kick_zone_half_width: ... and within this of the body axis (m).
        recover_time: After a kick the robot waits this long before approaching again (s).
        goal_aim_offset: Candidate aim points lie this far either side of the goal centre (m).
    """

    charge_distance: float = 0.45
    charge_bearing: float = 0.35
    charge_exit_distance: float = 0.65
    charge_exit_bearing: float = 0.8
    charge_speed: float = 0.3
    charge_timeout: float = 1.5
    lateral_gain: float = 2.0
    turn_gain: float = 4.0
    kick_alignment: float = 0.12
    front_length: float = 0.8
    front_half_width: float = 0.2
    dodge_clear_time: float = 0.3
    kick_deadline: float = 2.4
    centre_band: float = 0.2
    head_kick_error: float = 0.9
    direct_kick_cone: float = 0.3
    direct_kick_clear: float = 0.8
    kick_zone_near: float = 0.17
    kick_zone_far: float = 0.29
    kick_zone_half_width: float = 0.07
    recover_time: float = 0.6
    goal_aim_offset: float = 0.22


@dataclass(frozen=True)
class SearchConfig:
    """Ball search (report section 5): around an occluder, head scan, turn, teammates' reports.

    Attributes:
        occluder_offset: The walk-around waypoint lies this far beside the occluding robot (m).
        occluder_back: ... and this much nearer the robot than the occluder, so it is reached
            without walking into the hidden ball (m).
        crowd_radius: Robots within this of a walk-around point make that side less open (m).
        crowd_weight: Cost per metre a robot intrudes into that radius (m/m).
        arrive_distance: The walk-around point counts as reached within this (m).
        around_timeout: Walking around an occluder gives up after this long (s).
        scan_time: Length of the standing head scan (s).
        turn_time: Length of the turn in place (s).
        turn_speed: Turn rate of the turn in place (rad/s).
        wander_time: Walking towards the role position with the head scanning lasts this long
            before the scan starts again (s).
        memory_trust_age: Own memory of the ball younger than this is chased like a sighting (s).
        teammate_first_distance: A teammate's report of a ball farther than this is followed at
            once, since looking around cannot confirm a ball beyond the camera's range (m).
        face_gain: Turn rate per radian of ball bearing once the search skill has found the ball (1/s).
    """

    occluder_offset: float = 0.45
    occluder_back: float = 0.3
    crowd_radius: float = 0.6
    crowd_weight: float = 2.0
    arrive_distance: float = 0.15
    around_timeout: float = 4.0
    scan_time: float = 1.6
    turn_time: float = 2.4
    turn_speed: float = 2.6
    wander_time: float = 3.0
    memory_trust_age: float = 1.5
    teammate_first_distance: float = 2.0
    face_gain: float = 2.0


@dataclass(frozen=True)
class HeadConfig:
    """Head control: follow the ball, glance at landmarks when the ball is stable.

    Attributes:
        glance_interval: Time between landmark glances while localization is confident (s).
        glance_interval_lost: Time between glances while it is not (s).
        low_confidence: Localization confidence under which the shorter interval applies (0..1).
        glance_time: Length of one glance (s).
        stable_speed: The ball is stable (a glance may leave it) below this speed (m/s).
        glance_min_ball_distance: No glances while the ball is closer than this (m).
        glance_min_separation: Landmarks this close in bearing to the ball are already in the
            image; a glance goes farther (rad).
        scan_amplitude: Head scan swings +- this (rad).
        scan_period: Period of one head scan swing, left and back (s).
    """

    glance_interval: float = 3.0
    glance_interval_lost: float = 1.2
    low_confidence: float = 0.5
    glance_time: float = 0.4
    stable_speed: float = 0.3
    glance_min_ball_distance: float = 0.7
    glance_min_separation: float = 0.5
    scan_amplitude: float = math.radians(85.0)
    scan_period: float = 1.6


@dataclass(frozen=True)
class RoleConfig:
    """Role assignment (estimated time to the ball) and the role positions.

    Attributes:
        update_period: Roles are re-assigned this often; the reports they rest on arrive at ~5 Hz (s).
        teammate_max_age: Teammate reports older than this are ignored (s).
        confidence_penalty: Time added to an estimate at zero localization confidence (s).
        behind_penalty: Time added when the robot stands between the ball and the opponent goal (s).
        no_ball_penalty: Time added for a teammate that reports no ball of its own (s).
        unheard_penalty: Time added for a silent teammate assumed at its kick-off spot (s).
        attacker_bonus: Time taken off the current attacker, so roles do not flicker (s).
        unknown_time: Time to the ball of a robot that knows no ball (s).
        seen_teammate_radius: A teammate model this close to a heard teammate is that teammate (m).
        defender_distance: The defender stands at least this far from the own goal towards the ball (m).
        defender_fraction: ... and otherwise at this fraction of the goal-ball distance (ratio).
        defender_x_range: The defender's x stays within this range (m, team frame).
        defender_y_limit: The defender's |y| stays below this (m).
        second_defender_offset: A second defender (teams of 5) stands this far across from the first (m).
        supporter_back: The supporter stands this far behind the ball (m).
        supporter_side: ... and this far to the side of it, towards the field's open half (m).
        supporter_switch: The supporter changes sides when the ball crosses this far past the axis (m).
        side_line_inset: Spots stay this far inside the side lines (m).
        supporter_x_range: The supporter's x stays within this range (m, team frame).
        goalie_radius: The goalie blocks at this distance from the goal centre towards the ball (m).
        goalie_clear_margin: The goalie clears a ball up to this far outside its area (m).
        goalie_area_inset: Goalie targets stay this far inside its area's edges (m).
        field_player_margin: Field player targets stay this far outside the own penalty area (m).
        corner_clearance: A path around the own penalty area passes its grown corner this far out (m).
        open_candidates: Offsets of the candidate spots tried by open positioning (m).
        open_weight: Open positioning trades this much distance from the nominal spot per metre
            of distance gained from the nearest opponent (m/m).
        open_distance_cap: Distances from opponents beyond this count as this much (m).
        open_hysteresis: A new open spot must score this much better than the current one (m).
        pass_min_advance: A pass goes to a teammate at least this much nearer the opponent goal (m).
        pass_range: Passes go to teammates between these distances (m).
        pass_lane_width: No opponent may stand closer than this to the pass line (m).
        shoot_range: Beyond this distance from the goal a pass is preferred to a shot (m).
    """

    update_period: float = 0.1
    teammate_max_age: float = 1.5
    confidence_penalty: float = 1.0
    behind_penalty: float = 0.7
    no_ball_penalty: float = 1.0
    unheard_penalty: float = 1.0
    attacker_bonus: float = 0.4
    unknown_time: float = 60.0
    seen_teammate_radius: float = 0.4
    defender_distance: float = 1.0
    defender_fraction: float = 0.45
    defender_x_range: tuple[float, float] = (-1.85, -0.6)
    defender_y_limit: float = 1.0
    second_defender_offset: float = 0.5
    supporter_back: float = 0.6
    supporter_side: float = 0.9
    supporter_switch: float = 0.3
    side_line_inset: float = 0.3
    supporter_x_range: tuple[float, float] = (-1.0, 2.0)
    goalie_radius: float = 0.35
    goalie_clear_margin: float = 0.25
    goalie_area_inset: float = 0.05
    field_player_margin: float = 0.15
    corner_clearance: float = 0.1
    open_candidates: tuple[float, ...] = (-0.4, 0.0, 0.4)
    open_weight: float = 0.6
    open_distance_cap: float = 2.0
    open_hysteresis: float = 0.15
    pass_min_advance: float = 0.6
    pass_range: tuple[float, float] = (0.8, 3.0)
    pass_lane_width: float = 0.35
    shoot_range: float = 3.0


@dataclass(frozen=True)
class BehaviorConfig:
    """The whole behaviour: its parts and the switches the ablations use.

    Attributes:
        navigation: Go To Point / Avoid parameters.
        shoot: Ball handling and dodge parameters.
        search: Ball search parameters.
        head: Head control parameters.
        roles: Role assignment and positions.
        avoid: Whether Go To Point may switch to Avoid (off in ``cmdash_no_avoid``).
        dodge: Whether a shot with an opponent in front dodges first (off in ``cmdash_no_dodge``).
        use_comm: Whether teammates' messages are used (off in ``cmdash_no_comm``).
        direct_kick: Whether a loose ball already lined up with the aim is kicked without grabbing.
        passing: Section 6: pass to an open teammate nearer the goal when the shot is poor.
        open_positioning: Section 6: the supporter picks a spot away from opponents.
        ball_bounds_margin: A ball estimate farther than this outside the carpet is implausible
            (a false detection) and counts as unknown (m).
        robot: The robot's body (walk limits, kick reach).
        field: The field map.
    """

    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    shoot: ShootConfig = field(default_factory=ShootConfig)
    search: SearchConfig = field(default_factory=SearchConfig)
    head: HeadConfig = field(default_factory=HeadConfig)
    roles: RoleConfig = field(default_factory=RoleConfig)
    avoid: bool = True
    dodge: bool = True
    use_comm: bool = True
    direct_kick: bool = True
    passing: bool = False
    open_positioning: bool = False
    ball_bounds_margin: float = 0.1
    robot: RobotSpec = ERS7
    field: FieldSpec = FIELD
