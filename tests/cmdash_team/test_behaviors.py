"""CMDash behaviours on hand-built beliefs: the report's transitions, dodge side, holding, roles, areas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmdash_team.behaviors import SKILLS, BehaviorConfig, Command, Player, Skills, StateMachine
from cmdash_team.behaviors.engine import Frame
from cmdash_team.behaviors.navigation import AVOID, GO_TO_POINT
from cmdash_team.behaviors.search import AROUND, SCAN, TEAMMATE, TURN
from cmdash_team.behaviors.shoot import DODGE
from cmdash_team.belief import BallBelief, Belief, RobotBelief, TeammateBelief
from cmdash_team.field import FIELD
from cmdash_team.messaging import Role
from cmdash_team.robot import ERS7
from cmdash_team.world_model import Source

DT = ERS7.frame_dt
CFG = BehaviorConfig()


def make_belief(pose=(0.0, 0.0, 0.0), ball=None, source=Source.VISION, ball_velocity=(0.0, 0.0), ball_age=0.0,
                robots=(), teammates=(), occluder=None, game_state="playing", holding=False, hold_time=0.0,
                kicking=False, confidence=1.0, own_kickoff=False):
    """A Belief as decode_belief would build it. ``robots``: (x, y, kind) with kind 'opp'|'mate'|'unk'."""
    x, y, th = pose
    if ball is None:
        bb = BallBelief(False, np.zeros(2), np.zeros(2), 0.0, 0.0, None, 0.0, 0.0)
    else:
        dx, dy = ball[0] - x, ball[1] - y
        bb = BallBelief(True, np.array(ball, float), np.array(ball_velocity, float), ball_age, 0.05, source,
                        math.hypot(dx, dy), math.remainder(math.atan2(dy, dx) - th, 2 * math.pi))
    models = [RobotBelief(np.array(r[:2], float), None, r[2] == "mate", r[2] == "opp", 0.0) for r in robots]
    mates = [TeammateBelief(index=slot, pose=np.array(p, float), confidence=conf, age=age, role=role, intent=0,
                            ball=None if b is None else np.array(b, float))
             for slot, p, conf, age, role, b in teammates]
    return Belief(game_state=game_state, penalized=False, own_kickoff=own_kickoff, score=(0.0, 0.0), clock=1.0,
                  pose=np.array(pose, float), confidence=confidence, ball=bb,
                  ball_occluder=None if occluder is None else np.array(occluder, float), robots=models,
                  teammates=mates, holding=holding, kicking=kicking, hold_time=hold_time, head_pan=0.0)


def frame(**kw) -> Frame:
    return Frame(make_belief(**kw))


def nav_parts(config=CFG):
    mem = Player(config).new_memory(1, 4)
    return mem.nav, Command()


# -- the engine ------------------------------------------------------------------------------------
def test_state_machine_counts_state_time_and_restarts_it_on_a_transition():
    m = StateMachine("a")
    for _ in range(9):
        m.tick(DT)
    assert m.elapsed(0.3) and not m.elapsed(0.31)
    m.goto("a")
    assert m.state_time > 0.29  # staying is not a transition
    m.goto("b")
    assert (m.state, m.previous, m.state_time) == ("b", "a", 0.0)


def test_command_writes_fractions_of_the_walk_limits():
    c = Command()
    c.forward, c.sideways, c.turn, c.head_pan, c.grab = 0.41, -0.1, 7.4, ERS7.head_pan_limit / 2, True
    out = c.write(np.full(9, 5.0, np.float32), ERS7)
    assert out[:4] == pytest.approx([1.0, -0.5, 1.0, 0.5]) and out[6] > 0 and out[4] == 0 and not out[7:].any()
    c.forward = -0.29
    assert c.write(np.zeros(7, np.float32), ERS7)[0] == pytest.approx(-1.0)


# Every field a behaviour may read: the public slots, and the lazily built lists.
FRAME_FIELDS = [n for n in Frame.__slots__ if not n.startswith("_")] + ["teammates", "robots", "opponents",
                                                                         "mates_seen"]


def _frame_values(f: Frame) -> dict:
    return {n: getattr(f, n) for n in FRAME_FIELDS}


def test_belief_reader_reads_any_float_dtype_alike_and_keeps_its_own_copy():
    from cmdash_team.behaviors.bench import synthetic_beliefs
    from cmdash_team.behaviors.engine import BeliefReader
    from cmdash_team.belief import belief_layout

    reader = BeliefReader(belief_layout(4))
    row = synthetic_beliefs(4, 3)[-1][1]
    f = reader.frame(row)
    assert f.teammates and f.robots and f.ball_valid
    for other in (row.astype(np.float64), row.astype(">f4"), row[::-1].copy()[::-1]):
        assert _frame_values(reader.frame(other)) == _frame_values(f)
    g = reader.frame(row)
    want = _frame_values(f)
    row[:] = 0.0  # the teammates are read on first use, from the frame's copy of the vector
    assert _frame_values(g) == want



def test_belief_reader_reads_the_game_state_as_the_one_hot_s_first_largest_item():
    from cmdash_team.behaviors.bench import synthetic_beliefs
    from cmdash_team.behaviors.engine import BeliefReader
    from cmdash_team.belief import belief_layout
    from cmdash_team.game import GAME_STATES

    layout = belief_layout(4)
    reader, block = BeliefReader(layout), layout.slices["game_state"]
    row = synthetic_beliefs(4, 3)[-1][1].copy()
    for hot, want in (([0.0, 0.0, 1.0, 0.0, 0.0], "set"), ([-0.0, 0.0, 0.0, 1.0, 0.0], "playing"),
                      ([0.1, 0.7, 0.7, 0.2, 0.0], "ready"), ([0.0, 0.0, 0.0, 0.0, 0.0], "initial"),
                      ([0.0, 0.0, 0.0, 0.0, 2.0], "finished")):
        row[block] = hot
        assert reader.frame(row).game_state == want == GAME_STATES[int(np.argmax(hot))]


def test_belief_reader_unpacker_reads_the_items_at_the_offsets_and_rejects_an_unordered_layout():
    import struct

    from cmdash_team.behaviors.engine import _unpacker

    raw = struct.pack("=5d", 0.5, 1.5, 2.5, 3.5, 4.5)
    assert _unpacker([1, 3], "d")(raw) == (1.5, 3.5)
    assert _unpacker([0, 1], "d")(raw, 3 * 8) == (3.5, 4.5)  # counted from a byte offset
    with pytest.raises(ValueError, match="out of their order"):
        _unpacker([3, 1], "d")

# -- navigation (report 5.1) -----------------------------------------------------------------------
@pytest.mark.parametrize(("segment", "hits"), [
    ((0.0, 0.0, 1.0, 0.5), False),     # wholly in front of the box
    ((-1.0, 0.0, 0.5, 0.2), False),    # starts on the front edge, walks away
    ((0.5, 0.0, -1.0, 0.9), False),    # ends on the front edge
    ((0.5, 0.0, -2.0, 0.0), True),     # through the front edge
    ((-2.0, 2.0, -2.0, -2.0), True),   # across both sides
    ((-2.0, 2.0, -1.5, 1.5), False),   # beside the box
    ((-2.0, 0.0, -1.5, 0.1), True),    # inside
])
def test_segment_hits_box_x_below_front_and_within_half_width(segment, hits):
    from cmdash_team.behaviors.areas import _segment_hits_box

    assert _segment_hits_box(*segment, -1.0, 1.0) is hits


def _frames_until(nav, cmd, f, state, target=(2.0, 0.0), limit=200, **kw):
    for k in range(1, limit + 1):
        cmd.clear()
        nav.step(f, cmd, DT, *target, **kw)
        if nav.machine.state == state:
            return k
    return None


def test_go_to_point_switches_to_avoid_after_0_3_s_when_a_robot_blocks_the_path():
    nav, cmd = nav_parts()
    f = frame(robots=[(0.6, 0.05, "opp")])
    k = _frames_until(nav, cmd, f, AVOID)
    # The transition is tested after the frame's tick: in the 9th frame, state_time reaches 0.3 s.
    assert k == round(0.3 / DT)


def test_go_to_point_does_not_avoid_a_clear_path_a_robot_beyond_the_target_or_when_not_facing():
    for f, target in [(frame(robots=[(0.6, 0.6, "opp")]), (2.0, 0.0)),
                      (frame(robots=[(1.0, 0.0, "opp")]), (1.1, 0.0)),
                      (frame(pose=(0.0, 0.0, math.pi / 2), robots=[(0.6, 0.0, "opp")]), (2.0, 0.0))]:
        nav, cmd = nav_parts()
        assert _frames_until(nav, cmd, f, AVOID, target=target, limit=60) is None


def test_avoid_returns_after_0_5_s_once_clear_and_after_2_s_regardless():
    nav, cmd = nav_parts()
    blocked = frame(robots=[(0.6, 0.05, "opp")])
    _frames_until(nav, cmd, blocked, AVOID)
    clear = frame(robots=[(0.6, 0.9, "opp")])
    assert _frames_until(nav, cmd, clear, GO_TO_POINT) == round(0.5 / DT)
    nav, cmd = nav_parts()
    _frames_until(nav, cmd, blocked, AVOID)
    assert _frames_until(nav, cmd, blocked, GO_TO_POINT) == round(2.0 / DT)


@pytest.mark.parametrize("crowd_y, side", [(-0.5, 1.0), (0.5, -1.0)])
def test_avoid_takes_the_open_side(crowd_y, side):
    nav, cmd = nav_parts()
    f = frame(robots=[(0.6, 0.0, "opp"), (0.7, crowd_y, "opp")])
    _frames_until(nav, cmd, f, AVOID)
    assert nav.side == side and np.sign(cmd.sideways) == side


@pytest.mark.parametrize("target_y, side", [(0.6, 1.0), (-0.6, -1.0)])
def test_avoid_takes_the_side_closer_to_the_target(target_y, side):
    nav, cmd = nav_parts()
    f = frame(robots=[(0.6, target_y * 0.15, "opp")])
    _frames_until(nav, cmd, f, AVOID, target=(2.0, target_y))
    assert nav.side == side


def test_avoid_side_stays_on_the_field():
    nav, cmd = nav_parts()
    f = frame(pose=(0.0, 1.45, 0.0), robots=[(0.6, 1.45, "opp")])
    _frames_until(nav, cmd, f, AVOID, target=(2.0, 1.45))
    assert nav.side == -1.0  # the left waypoint would be beyond the side line


def test_avoid_keeps_a_minimum_distance_but_allows_forward_motion():
    for x, ok in ((0.35, lambda fw: fw <= 0.0), (0.85, lambda fw: fw > 0.2)):
        nav, cmd = nav_parts()
        _frames_until(nav, cmd, frame(robots=[(x, 0.05, "opp")]), AVOID)
        nav.step(frame(robots=[(x, 0.05, "opp")]), cmd, DT, 2.0, 0.0)
        assert ok(cmd.forward) and abs(cmd.sideways) == pytest.approx(ERS7.max_sideways), (x, cmd.forward)


def test_no_avoid_ablation_never_enters_avoid():
    nav, cmd = nav_parts()
    f = frame(robots=[(0.6, 0.05, "opp")])
    assert _frames_until(nav, cmd, f, AVOID, limit=90, avoid=False) is None


# -- shooting and the dodge (report 5.2) -------------------------------------------------------------
def _shoot_frames(shooter, beliefs, dodge=True):
    """Run the shooter over beliefs (an iterable); yield (frame index, command, state)."""
    for k, b in enumerate(beliefs):
        cmd = Command()
        shooter.step(Frame(b), cmd, DT, (FIELD.half_length, 0.0), dodge=dodge)
        yield k, cmd, shooter.machine.state


def _holding(pose, opp=True, start=0.0, n=120):
    c, s = math.cos(pose[2]), math.sin(pose[2])
    robots = [(pose[0] + 0.5 * c, pose[1] + 0.5 * s, "opp")] if opp else []  # straight ahead
    return [make_belief(pose=pose, ball=(pose[0] + 0.19 * c, pose[1] + 0.19 * s), holding=True,
                        hold_time=start + k * DT, robots=robots)
            for k in range(n)]


@pytest.mark.parametrize("y, side", [(1.0, -1.0), (-1.0, 1.0)])
def test_dodge_steps_sideways_at_full_speed_towards_the_inside(y, side):
    pose = (1.8, y, math.atan2(-y, FIELD.half_length - 1.8))  # lined up with the goal centre
    shooter = Player().new_memory(1, 4).shooter
    for _, cmd, state in _shoot_frames(shooter, _holding(pose, n=5)):
        if state == DODGE:
            assert cmd.sideways == pytest.approx(side * ERS7.max_sideways) and cmd.forward == 0.0 and cmd.grab
            break
    else:
        pytest.fail("never dodged")


def test_dodge_kicks_after_0_3_s_once_nobody_is_in_front():
    pose = (1.8, 0.5, math.atan2(-0.5, FIELD.half_length - 1.8))
    shooter = Player().new_memory(1, 4).shooter
    beliefs = _holding(pose, n=2) + _holding(pose, opp=False, start=2 * DT, n=30)
    states = [(k, cmd.kick, state) for k, cmd, state in _shoot_frames(shooter, beliefs)]
    dodge_start = next(k for k, _, s in states if s == DODGE)
    first_kick = next(k for k, kick, _ in states if kick)
    assert (first_kick - dodge_start) * DT == pytest.approx(0.3, abs=DT / 2)


def test_the_dodge_kicks_before_2_6_s_of_holding_when_the_opponent_stays_in_front():
    pose = (1.8, 0.0, 0.0)
    shooter = Player().new_memory(1, 4).shooter
    beliefs = _holding(pose, n=90)
    kicks = [b.hold_time for (_, cmd, _), b in zip(_shoot_frames(shooter, beliefs), beliefs, strict=True) if cmd.kick]
    assert kicks and kicks[0] < 2.6


def test_without_dodge_the_held_ball_is_kicked_once_aligned_opponent_or_not():
    pose = (1.8, 0.0, 0.0)
    shooter = Player().new_memory(1, 4).shooter
    first = next(k for k, cmd, _ in _shoot_frames(shooter, _holding(pose, n=10), dodge=False) if cmd.kick)
    assert first == 0


def test_turn_with_the_ball_faces_the_aim_before_kicking():
    pose = (0.0, 0.0, math.pi / 2)
    shooter = Player().new_memory(1, 4).shooter
    out = list(_shoot_frames(shooter, _holding(pose, opp=False, n=3)))
    assert all(cmd.turn < 0 and not cmd.kick and cmd.grab for _, cmd, _ in out)


def test_a_loose_ball_lined_up_with_the_goal_is_kicked_without_grabbing():
    player = Player()
    mem = player.new_memory(1, 4)
    out = np.zeros(7, np.float32)
    kicked = False
    for k in range(40):
        d = max(0.6 - 0.3 * k * DT, 0.22)
        player.act(make_belief(pose=(1.0, 0.0, 0.0), ball=(1.0 + d, 0.0)), mem, out)
        kicked |= out[4] > 0.5
        if kicked:
            assert out[6] < 0
            break
    assert kicked


# -- ball search ------------------------------------------------------------------------------------
def test_a_ball_hidden_behind_a_robot_is_searched_by_walking_around_it():
    player = Player()
    mem = player.new_memory(1, 4)
    out = np.zeros(7, np.float32)
    b = make_belief(ball=(1.2, 0.0), source=Source.MEMORY, ball_age=0.5, occluder=(1.0, 0.0),
                    robots=[(1.0, 0.0, "opp")])
    for _ in range(10):
        player.act(b, mem, out)
    assert mem.search.machine.state == AROUND and out[0] > 0
    wx, wy = mem.search.waypoint
    assert abs(wy) > 0.3 and wx < 1.0


def test_search_without_occluder_scans_then_turns_then_follows_teammates():
    player = Player()
    mem = player.new_memory(1, 2)  # goalie and attacker: robot 1 is always the attacker
    out = np.zeros(7, np.float32)
    seen = []
    for k in range(int((CFG.search.scan_time + CFG.search.turn_time) / DT) + 5):
        b = make_belief(ball=(-1.0, 1.0), source=Source.TEAMMATE, ball_age=0.3) if k > 10 else make_belief()
        player.act(b, mem, out)
        seen.append((mem.search.machine.state, float(out[0]), float(out[2]), float(out[3])))
    states = [s for s, *_ in seen]
    assert states[0] == SCAN and TURN in states and states[-1] == TEAMMATE
    scan = [s for s in seen if s[0] == SCAN]
    assert all(fw == 0 and tu == 0 for _, fw, tu, _ in scan) and np.ptp([h for *_, h in scan]) > 0.5
    assert all(tu != 0 for s, _, tu, _ in seen if s == TURN)


def test_head_glances_at_a_landmark_when_the_ball_is_stable_and_comes_back():
    player = Player()
    mem = player.new_memory(2, 4)
    out = np.zeros(7, np.float32)
    pans = []
    for _ in range(int((CFG.head.glance_interval + 1.0) / DT)):
        b = make_belief(pose=(-0.5, 0.9, 0.0), ball=(0.5, 0.9), teammates=[(0, (-2.4, 0, 0), 1, 0, 1, None),
                                                                         (0, (0.3, 0.9, 0), 1, 0, 2, (0.5, 0.9))])
        player.act(b, mem, out)
        pans.append(float(out[3]) * ERS7.head_pan_limit)
    ball_pan = 0.0
    away = [abs(p - ball_pan) > CFG.head.glance_min_separation for p in pans]
    assert any(away) and not away[-1]
    assert sum(away) * DT == pytest.approx(CFG.head.glance_time, abs=2 * DT)


# -- roles ------------------------------------------------------------------------------------------
def _team_beliefs(poses, ball, heard=None, confidence=1.0):
    """Beliefs of robots 0..3 at ``poses`` with the true ball; ``heard[i]`` = ids robot i hears."""
    out = []
    for i, p in enumerate(poses):
        mates = []
        for j, q in enumerate(poses):
            if j == i or (heard is not None and j not in heard[i]):
                continue
            slot = j if j < i else j - 1
            mates.append((slot, q, confidence, 0.0, 0, ball))
        out.append(make_belief(pose=p, ball=ball, teammates=mates, confidence=confidence))
    return out


def _roles(beliefs):
    player = Player()
    roles = []
    for i, b in enumerate(beliefs):
        mem = player.new_memory(i, len(beliefs))
        roles.append(mem.roles.assign(player.frame(b), mem.spots))
    return roles


def test_roles_exactly_one_attacker_with_full_information():
    rng = np.random.default_rng(3)
    for _ in range(200):
        poses = [(-2.4, 0.0, 0.0)] + [(rng.uniform(-2, 2.5), rng.uniform(-1.7, 1.7), rng.uniform(-3, 3))
                                      for _ in range(3)]
        ball = (rng.uniform(-2.5, 2.5), rng.uniform(-1.7, 1.7))
        roles = _roles(_team_beliefs(poses, ball))
        assert roles[0] == Role.GOALIE and roles.count(Role.ATTACKER) == 1
        assert sorted(roles[1:]) == sorted([Role.ATTACKER, Role.SUPPORTER, Role.DEFENDER])


def test_roles_attacker_is_the_robot_nearest_in_time_ties_to_the_lower_index():
    poses = [(-2.4, 0.0, 0.0), (-1.0, 0.5, 0.0), (-1.0, -0.5, 0.0), (-2.0, 0.0, 0.0)]
    assert _roles(_team_beliefs(poses, (0.0, 0.0)))[1] == Role.ATTACKER
    poses[2] = (-0.3, 0.0, 0.0)
    assert _roles(_team_beliefs(poses, (0.0, 0.0)))[2] == Role.ATTACKER


def test_roles_exactly_one_attacker_when_a_silent_teammate_is_not_heard():
    # Robot 3 (the defender, far back) is heard by nobody; it hears everyone.
    poses = [(-2.4, 0.0, 0.0), (0.3, 0.2, 0.0), (-0.5, 1.0, 0.0), (-1.8, -0.3, 0.0)]
    heard = {0: {1, 2}, 1: {0, 2}, 2: {0, 1}, 3: {0, 1, 2}}
    roles = _roles(_team_beliefs(poses, (0.8, 0.3), heard))
    assert roles.count(Role.ATTACKER) == 1 and roles[1] == Role.ATTACKER


def test_roles_a_silent_attacker_seen_at_the_ball_keeps_the_others_off_it():
    poses = [(-2.4, 0.0, 0.0), (0.5, 0.0, 0.0), (-0.5, 0.8, 0.0), (-0.6, -0.8, 0.0)]
    ball = (0.75, 0.0)
    heard = {0: {2, 3}, 1: {0, 2, 3}, 2: {0, 3}, 3: {0, 2}}
    beliefs = _team_beliefs(poses, ball, heard)
    # 2 and 3 see robot 1 (a teammate model) at the ball.
    seen = [RobotBelief(np.array(poses[1][:2]), None, True, False, 0.0)]
    beliefs = [b if i in (0, 1) else Belief(**{**b.__dict__, "robots": seen}) for i, b in enumerate(beliefs)]
    roles = _roles(beliefs)
    assert roles.count(Role.ATTACKER) == 1 and roles[1] == Role.ATTACKER


def test_roles_stale_teammate_reports_age_out():
    poses = [(-2.4, 0.0, 0.0), (-0.2, 0.0, 0.0), (-1.0, 0.0, 0.0), (-1.8, 0.0, 0.0)]
    stale = CFG.roles.teammate_max_age + 1
    b = make_belief(pose=poses[2], ball=(0.0, 0.0), teammates=[(0, poses[0], 1, 0.1, 1, None),
                                                                (1, poses[1], 1, stale, 2, (0.0, 0.0)),
                                                                (2, poses[3], 1, 0.1, 4, None)])
    player = Player()
    mem = player.new_memory(2, 4)
    mem.roles.assign(player.frame(b), mem.spots)
    # Robot 1 is no longer taken at its reported pose but at its kick-off spot, with a penalty.
    assert mem.roles.etas[1] > mem.roles.eta(*poses[1], 1.0, 0.0, 0.0) + CFG.roles.unheard_penalty - 1e-9


# -- where robots may go ---------------------------------------------------------------------------
def _random_play(index, n, seed):
    rng = np.random.default_rng(seed)
    player = Player()
    mem = player.new_memory(index, 4)
    out = np.zeros(7, np.float32)
    for _ in range(n):
        pose = (rng.uniform(-2.6, 2.6), rng.uniform(-1.7, 1.7), rng.uniform(-3, 3))
        if index == 0:
            pose = (rng.uniform(-2.65, -2.1), rng.uniform(-0.6, 0.6), rng.uniform(-3, 3))
        ball = (rng.uniform(-2.9, 2.9), rng.uniform(-1.9, 1.9)) if rng.random() < 0.8 else None
        opp = [(rng.uniform(-2.5, 2.5), rng.uniform(-1.7, 1.7), "opp") for _ in range(rng.integers(0, 4))]
        mates = [(s, (rng.uniform(-2.5, 2.5), rng.uniform(-1.7, 1.7), 0.0), 1.0, 0.2, 0, ball) for s in range(3)]
        for _ in range(3):
            player.act(make_belief(pose=pose, ball=ball, robots=opp, teammates=mates), mem, out)
            yield mem, pose, ball


def test_goalie_never_targets_a_point_outside_its_area():
    a = FIELD.penalty_area_depth
    margin = CFG.roles.goalie_clear_margin
    for mem, pose, ball in _random_play(0, 300, 0):
        if mem.target is None:
            continue
        x, y = mem.target
        assert -FIELD.half_length <= x <= -FIELD.half_length + a + margin, (pose, ball, mem.target)
        assert abs(y) <= FIELD.penalty_area_width / 2 + margin, (pose, ball, mem.target)


@pytest.mark.parametrize("index", [1, 2, 3])
def test_field_players_never_target_a_point_inside_their_own_penalty_area(index):
    front = -FIELD.half_length + FIELD.penalty_area_depth
    for mem, pose, ball in _random_play(index, 300, index):
        x, y = mem.target if mem.target is not None else (0.0, 0.0)
        inside = x < front + 0.1 and abs(y) < FIELD.penalty_area_width / 2 + 0.1
        assert not inside, (pose, ball, mem.target)


def test_field_player_path_goes_around_the_own_penalty_area():
    player = Player()
    mem = player.new_memory(3, 4)
    f = frame(pose=(-2.5, -1.0, math.pi / 2))
    mem.nav.step(f, Command(), DT, -2.5, 1.0, None)
    assert mem.target[0] > -FIELD.half_length + FIELD.penalty_area_depth


def test_ready_walks_to_the_kickoff_spot():
    from cmdash_team.formation import kickoff_formation
    player = Player()
    mem = player.new_memory(2, 4)
    out = np.zeros(7, np.float32)
    player.act(make_belief(pose=(1.0, -1.0, math.pi), game_state="ready", own_kickoff=True), mem, out)
    assert mem.target == pytest.approx(tuple(kickoff_formation(4, True, 1.0)[2, :2]))
    player.act(make_belief(game_state="set"), mem, out)
    assert not out[:3].any()


# -- skills ------------------------------------------------------------------------------------------
def test_every_skill_returns_a_motion_action_and_bad_indices_raise():
    skills = Skills()
    mem = skills.new_memory(1, 4)
    b = make_belief(pose=(0.0, 0.0, 0.0), ball=(1.0, 0.5), robots=[(0.5, 0.0, "opp")],
                    teammates=[(0, (-2.4, 0, 0), 1, 0, 1, None), (1, (1.5, -0.5, 0), 1, 0, 3, None)])
    for k, name in enumerate(SKILLS):
        for _ in range(5):
            a = skills.act(k, b, mem, comm_dim=2)
            assert a.shape == (9,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1) and not a[7:].any(), name
    for bad in (-1, len(SKILLS), 1.5):
        with pytest.raises(ValueError, match="skill"):
            skills.act(bad, b, mem)


def test_pass_skill_kicks_to_an_open_teammate_up_the_field():
    skills = Skills()
    mem = skills.new_memory(1, 4)
    b = make_belief(pose=(-1.0, 0.0, 0.0), ball=(-0.81, 0.0), holding=True, hold_time=0.1,
                    teammates=[(0, (-2.4, 0, 0), 1, 0, 1, None), (1, (0.5, 1.0, 0), 1, 0, 3, None)])
    skills.act(SKILLS.index("pass"), b, mem)
    assert mem.aim == pytest.approx((0.5, 1.0))


def test_bench_runs_on_a_synthetic_game():
    from cmdash_team.behaviors.bench import bench

    r = bench(team_size=2, frames=20, repeats=1)
    assert set(r) == {"read_us", "act_us", "decode_belief_us"} and all(v > 0 for v in r.values())
