"""The world model: robot models (report 4.1), velocities (4.2), the simple alternative, the view
wedge, the ball filter, teammates' reports, the estimate hierarchy, occlusion and behaviour queries."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cmdash_team.geometry import point_to_polar, to_robot_frame
from cmdash_team.messaging import BallReport, MessageConfig, RobotReport, TeamMessage, decode, encode, receive
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN, Percepts
from cmdash_team.world_model import Source, ViewWedge, WorldModel, WorldModelConfig, roll

DT = 1.0 / 30.0
ORIGIN = (0.0, 0.0, 0.0)


def percepts(pose, robots=(), ball=None, head_pan=0.0, rng=None, sd=0.0, sb=0.0) -> Percepts:
    """Percepts of field-frame robots ``(x, y, team)`` and ball ``(x, y)`` seen from ``pose``."""
    pose = np.asarray(pose, dtype=float)
    rows = []
    for x, y, team in robots:
        d, b = point_to_polar(to_robot_frame(pose, np.array([x, y])))
        if rng is not None:
            d, b = d + rng.normal(0.0, sd), b + rng.normal(0.0, sb)
        rows.append((float(d), float(b), team))
    p = Percepts(robots=np.array(rows, dtype=float).reshape(-1, 3), head_pan=head_pan)
    if ball is not None:
        d, b = point_to_polar(to_robot_frame(pose, np.array(ball)))
        p.ball = (float(d), float(b))
    return p


def test_two_detections_in_consecutive_frames_make_one_model():
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    wm.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.03, 0.02, TEAM_BLUE)]))
    assert len(wm.robots) == 1
    m = wm.robots[0]
    assert m.history_len == 2 and m.team == TEAM_BLUE
    assert 1.0 <= m.position[0] <= 1.03 and 0.0 <= m.position[1] <= 0.02


def test_detections_are_projected_with_the_pose_estimate():
    pose = (1.0, -0.5, math.pi / 2)  # looking along +y
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, pose, 1.0, Percepts(robots=np.array([[0.8, 0.0, TEAM_RED]])))
    np.testing.assert_allclose(wm.robots[0].position, (1.0, 0.3), atol=1e-12)


def test_model_leaves_after_ten_frames_in_view_without_detection():
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    for k in range(1, 10):
        wm.update(k * DT, ORIGIN, 1.0, Percepts())
        assert len(wm.robots) == 1, f"gone after only {k} frames"
        assert wm.robots[0].ttl == 10 - k
    wm.update(10 * DT, ORIGIN, 1.0, Percepts())
    assert wm.robots == []


def test_model_out_of_view_survives_until_its_timeout():
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    away = Percepts(head_pan=math.radians(80))  # the model is now 80 deg off the camera axis
    t = DT
    while t < 3.95:
        wm.update(t, ORIGIN, 1.0, away)
        t += DT
    assert len(wm.robots) == 1 and wm.robots[0].ttl == 10
    assert wm.robots[0].in_view is False
    wm.update(4.01, ORIGIN, 1.0, away)
    assert wm.robots == []


def test_every_match_resets_the_timeout_and_the_ttl():
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    for k in range(1, 6):
        wm.update(k * DT, ORIGIN, 1.0, Percepts())
    wm.update(6 * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    assert wm.robots[0].ttl == 10
    away = Percepts(head_pan=math.radians(80))
    wm.update(3.9, ORIGIN, 1.0, away)
    wm.update(4.1, ORIGIN, 1.0, away)  # 4.1 - 0.2 < 4 s since the last match
    assert len(wm.robots) == 1


def test_models_outside_the_range_limit_keep_their_lives():
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(2.0, 0.0, TEAM_BLUE), (0.15, 0.0, TEAM_RED)]))
    for k in range(1, 20):
        wm.update(k * DT, ORIGIN, 1.0, Percepts())
    assert len(wm.robots) == 2  # beyond the detector's range, and too close for its feet to show


def test_two_robots_side_by_side_stay_two_models():
    wm = WorldModel(TEAM_RED)
    robots = [(1.0, -0.2, TEAM_BLUE), (1.0, 0.2, TEAM_BLUE)]  # 0.4 m apart: within the 0.6 m match distance
    for k in range(5):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, robots))
    assert len(wm.robots) == 2
    assert sorted(m.history_len for m in wm.robots) == [5, 5]


def _two_models(first, second):
    wm = WorldModel(TEAM_RED)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [first, second]))
    return wm


def test_match_prefers_the_agreeing_team_colour_over_distance():
    wm = _two_models((1.0, 0.0, TEAM_RED), (1.0, 0.4, TEAM_BLUE))
    red, blue = sorted(wm.robots, key=lambda m: m.team)
    wm.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.15, TEAM_BLUE)]))  # nearer the red model
    assert blue.history_len == 2 and red.history_len == 1


def test_match_prefers_the_clearly_nearer_model():
    wm = _two_models((1.0, 0.0, TEAM_BLUE), (1.0, 0.4, TEAM_BLUE))
    a, b = sorted(wm.robots, key=lambda m: m.y)
    wm.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.3, TEAM_BLUE)]))
    assert b.history_len == 2 and a.history_len == 1


def test_equal_distance_longer_history_wins_and_a_tie_keeps_the_first():
    wm = _two_models((1.0, 0.0, TEAM_BLUE), (1.0, 0.4, TEAM_BLUE))
    first, second = wm.robots
    # Equidistant detection, equal histories: the first candidate stays the best.
    wm.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.2, TEAM_BLUE)]))
    assert first.history_len == 2 and second.history_len == 1
    # Give the second model a longer history, then detect equidistant again: the longer one wins.
    wm2 = _two_models((1.0, 0.0, TEAM_BLUE), (1.0, 0.4, TEAM_BLUE))
    first, second = wm2.robots
    for k in (1, 2):
        wm2.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE), (1.0, 0.4, TEAM_BLUE)]))
    wm2.update(3 * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.45, TEAM_BLUE)]))  # second leads by 1 sample
    assert second.history_len == 4
    first_len = first.history_len
    wm2.update(4 * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.21, TEAM_BLUE)]))  # ~equidistant
    assert second.history_len == 5 and first.history_len == first_len


def test_a_stray_detection_listed_first_does_not_take_the_tracked_model():
    wm = WorldModel(TEAM_RED)
    for k in range(5):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.3, TEAM_BLUE)]))
    tracked = wm.robots[0]
    # A false positive 0.4 m nearer (within the match distance) comes before the real detection.
    wm.update(5 * DT, ORIGIN, 1.0, percepts(ORIGIN, [(0.6, 0.3, TEAM_BLUE), (1.0, 0.31, TEAM_BLUE)]))
    assert tracked.history_len == 6 and abs(tracked.y - 0.305) < 1e-9
    stray = [m for m in wm.robots if m is not tracked]
    assert len(stray) == 1 and stray[0].history_len == 1


def test_model_team_follows_the_majority_of_detections():
    wm = WorldModel(TEAM_RED)
    for k, team in enumerate((TEAM_BLUE, TEAM_UNKNOWN, TEAM_RED, TEAM_BLUE)):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, team)]))
    assert len(wm.robots) == 1 and wm.robots[0].team == TEAM_BLUE


def test_no_velocity_before_ten_positions_and_none_out_of_view():
    wm = WorldModel(TEAM_RED)
    for k in range(9):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, -0.1 + 0.2 * k * DT, TEAM_BLUE)]))
        assert wm.robots[0].velocity is None
    wm.update(9 * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, -0.1 + 0.2 * 9 * DT, TEAM_BLUE)]))
    v = wm.robots[0].velocity
    assert v is not None and v.shape == (2,)
    np.testing.assert_allclose(v, (0.0, 0.2), atol=1e-9)
    wm.update(10 * DT, ORIGIN, 1.0, Percepts(head_pan=math.radians(80)))
    assert wm.robots[0].velocity is None
    assert wm.robots[0].velocity_estimate() is not None  # the fit is still there for those who want it


@pytest.mark.parametrize("seed", range(5))
def test_walking_robot_velocity_within_20_percent_and_15_degrees_after_one_second(seed):
    rng = np.random.default_rng(seed)
    wm = WorldModel(TEAM_RED)
    speed, heading = 0.2, math.pi / 2  # left to right as seen from the robot: across the view
    for k in range(31):
        t = k * DT
        x, y = 1.0, -0.1 + speed * t
        wm.update(t, ORIGIN, 1.0, percepts(ORIGIN, [(x, y, TEAM_BLUE)], rng=rng, sd=0.03, sb=math.radians(1.0)))
    assert len(wm.robots) == 1
    v = wm.robots[0].velocity
    assert v is not None
    assert abs(np.hypot(*v) - speed) <= 0.2 * speed
    err = abs(math.remainder(math.atan2(v[1], v[0]) - heading, 2 * math.pi))
    assert math.degrees(err) <= 15.0
    # The fitted lines predict ahead.
    p = wm.robots[0].predict(1.5)
    assert abs(p[1] - (-0.1 + speed * 1.5)) < 0.05


def test_history_is_a_bounded_ring_buffer_and_fits_stay_exact_over_long_tracks():
    cfg = WorldModelConfig(history_capacity=30)
    wm = WorldModel(TEAM_RED, config=cfg)
    pose = (-2.0, 0.0, 0.0)
    n = 400
    for k in range(n):
        t = 100.0 + k * DT
        x = -1.0 + 0.1 * math.sin(0.3 * t)
        wm.update(t, pose, 1.0, percepts(pose, [(x, 0.05 * k * DT, TEAM_BLUE)]))
    m = wm.robots[0]
    assert m.history_len == 30
    t, x, y = m.history()
    assert len(t) == 30 and np.all(np.diff(t) > 0) and t[-1] == pytest.approx(100.0 + (n - 1) * DT)
    bx = np.polyfit(t, x, 1)[0]
    by = np.polyfit(t, y, 1)[0]
    np.testing.assert_allclose(m.velocity, (bx, by), atol=1e-9)


def test_a_long_gap_starts_a_fresh_history():
    wm = WorldModel(TEAM_RED)
    for k in range(12):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    away = Percepts(head_pan=math.radians(80))
    wm.update(1.0, ORIGIN, 1.0, away)
    wm.update(2.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.2, 0.1, TEAM_BLUE)]))
    assert len(wm.robots) == 1 and wm.robots[0].history_len == 1


frame_st = st.tuples(
    st.tuples(st.floats(-2, 2), st.floats(-1.5, 1.5), st.floats(-4, 4)),  # pose
    st.floats(-1.5, 1.5),  # head pan
    st.lists(st.tuples(st.floats(0, 2), st.floats(-0.6, 0.6), st.sampled_from((-1, 0, 1))), max_size=4),
    st.floats(1 / 30, 0.3),  # time step
)


@settings(max_examples=100, deadline=None)
@given(st.lists(frame_st, min_size=1, max_size=40), st.sampled_from(("tracking", "simple")))
def test_invariants_hold_for_any_stream_of_frames(frames, mode):
    cfg = WorldModelConfig(robot_model_mode=mode)
    wm = WorldModel(TEAM_RED, config=cfg)
    t = 0.0
    for pose, pan, rows, dt in frames:
        t += dt
        wm.update(t, pose, 1.0, Percepts(robots=np.array(rows, dtype=float).reshape(-1, 3), head_pan=pan))
        ids = [m.id for m in wm.robots]
        assert len(ids) == len(set(ids))
        for m in wm.robots:
            assert 0 < m.ttl <= cfg.ttl_frames and 0.0 <= m.age <= cfg.model_timeout
            assert 1 <= m.history_len <= cfg.history_capacity
            assert m.team in (TEAM_RED, TEAM_BLUE, TEAM_UNKNOWN)
            v = m.velocity
            if v is not None:
                assert m.in_view and m.history_len >= cfg.min_velocity_samples and np.all(np.isfinite(v))
        # Every detection of this frame is now a model seen at this time.
        assert sum(m.age == 0.0 for m in wm.robots) == len(rows)


def test_simple_alternative_clears_models_in_view():
    cfg = WorldModelConfig(robot_model_mode="simple")
    wm = WorldModel(TEAM_RED, config=cfg)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE), (0.0, 1.0, TEAM_RED)], head_pan=0.0))
    ids = {m.id for m in wm.robots}
    assert len(ids) == 2
    # The robot in view has moved: its old model at (1, 0) is cleared at once, with no time-to-live,
    # and replaced by the new detection; the model at (0, 1), 90 deg off the camera axis, stays.
    wm.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.05, 0.3, TEAM_BLUE)]))
    positions = sorted(tuple(np.round(m.position, 3)) for m in wm.robots)
    assert positions == [(0.0, 1.0), (1.05, 0.3)]
    assert all(m.history_len == 1 and m.velocity is None for m in wm.robots)
    wm.update(2 * DT, ORIGIN, 1.0, Percepts())
    assert [tuple(np.round(m.position, 3)) for m in wm.robots] == [(0.0, 1.0)]
    # The tracking mode keeps the undetected model for its ten lives.
    wm2 = WorldModel(TEAM_RED)
    wm2.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    wm2.update(DT, ORIGIN, 1.0, Percepts())
    assert len(wm2.robots) == 1


def test_simple_alternative_models_time_out_out_of_view():
    wm = WorldModel(TEAM_RED, config=WorldModelConfig(robot_model_mode="simple"))
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    away = Percepts(head_pan=math.radians(80))
    wm.update(3.9, ORIGIN, 1.0, away)
    assert len(wm.robots) == 1
    wm.update(4.1, ORIGIN, 1.0, away)
    assert wm.robots == []


def test_view_wedge():
    v = ViewWedge(math.radians(25))
    v.set(1.0, 1.0, math.pi / 2)
    assert v.contains(1.0, 2.0, 0.3, 1.2)
    assert not v.contains(1.0, 0.0, 0.3, 1.2)  # behind
    assert not v.contains(1.0, 1.2, 0.3, 1.2)  # too close
    assert not v.contains(1.0, 2.3, 0.3, 1.2)  # too far
    assert v.contains(1.0 + 0.4 * math.tan(math.radians(24)), 1.4, 0.3, 1.2)
    assert not v.contains(1.0 + 0.4 * math.tan(math.radians(26)), 1.4, 0.3, 1.2)


def test_config_is_validated():
    with pytest.raises(ValueError, match="robot_model_mode"):
        WorldModelConfig(robot_model_mode="fancy")
    with pytest.raises(ValueError, match="ttl_frames"):
        WorldModelConfig(ttl_frames=0)
    with pytest.raises(ValueError, match="model_timeout"):
        replace(WorldModelConfig(), model_timeout=float("nan"))
    assert WorldModelConfig().modelled_radius == pytest.approx(0.3)
    assert WorldModelConfig().match_distance == pytest.approx(0.6)


def test_update_rejects_bad_input():
    wm = WorldModel(TEAM_BLUE)
    with pytest.raises(ValueError, match="finite"):
        wm.update(0.0, (0.0, float("nan"), 0.0), 1.0, Percepts())
    wm.update(1.0, ORIGIN, 1.0, Percepts())
    with pytest.raises(ValueError, match="backwards"):
        wm.update(0.5, ORIGIN, 1.0, Percepts())
    wm.reset()
    wm.update(0.5, ORIGIN, 1.0, Percepts())
    with pytest.raises(ValueError, match="team"):
        WorldModel(TEAM_UNKNOWN)


# -- ball, teammates and the hierarchy ---------------------------------------------------------


def ball_message(sender, time, ball_xy, age=0.1, velocity=(0.0, 0.0), std=0.05, pose=(-1.0, 1.0, 0.0), conf=0.9):
    return TeamMessage(sender=sender, time=time, pose=pose, pose_confidence=conf,
                       ball=BallReport(ball_xy, velocity, age, std))


def test_roll_decelerates_and_stops_without_reversing():
    x, y, vx, vy = roll(0.0, 0.0, 1.0, 0.0, 0.5, 0.5)
    assert (x, vx) == pytest.approx((0.5 - 0.0625, 0.75))
    x, y, vx, vy = roll(0.0, 0.0, 0.3, 0.4, 10.0, 0.5)  # stops after 1 s, 0.25 m along (0.6, 0.8)
    assert (x, y, vx, vy) == pytest.approx((0.15, 0.2, 0.0, 0.0))


def test_ball_filter_tracks_a_rolling_ball_and_predicts_it_to_rest():
    rng = np.random.default_rng(1)
    cfg = WorldModelConfig(ball_deceleration=0.5)
    wm = WorldModel(TEAM_RED, config=cfg)
    pose = (-1.0, 0.0, 0.0)
    bx, by, bvx, bvy = -0.5, -0.3, 0.6, 0.3
    for k in range(30):
        t = k * DT
        noisy = (bx + rng.normal(0, 0.01), by + rng.normal(0, 0.01))
        wm.update(t, pose, 1.0, percepts(pose, ball=noisy))
        bx, by, bvx, bvy = roll(bx, by, bvx, bvy, DT, 0.5)
    b = wm.ball
    assert b.source == Source.VISION and b.age == 0.0
    np.testing.assert_allclose(b.velocity, (bvx, bvy), atol=0.05)
    assert b.uncertainty < 0.05  # below the 6.4 cm std of one measurement at this range
    # Look away: the filter rolls the ball on and brings it to rest where the truth stops.
    look_away = Percepts(head_pan=math.radians(88))
    t = 30 * DT
    for _ in range(90):
        wm.update(t, pose, 1.0, look_away)
        t += DT
    bx, by, _, _ = roll(bx, by, bvx, bvy, 10.0, 0.5)
    assert b.source == Source.MEMORY and b.valid
    np.testing.assert_allclose(b.position, (bx, by), atol=0.08)
    np.testing.assert_allclose(b.velocity, (0.0, 0.0), atol=1e-12)
    assert b.uncertainty > 0.1  # it has not been seen for 3 s


def test_ball_seen_in_a_new_place_restarts_the_track():
    wm = WorldModel(TEAM_RED)
    for k in range(10):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.0, 0.0)))
    wm.update(10 * DT, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.5, 0.6)))
    np.testing.assert_allclose(wm.ball.position, (1.5, 0.6), atol=1e-9)


def test_teammate_ball_report_is_used_when_the_own_ball_is_not_seen():
    wm = WorldModel(TEAM_RED, robot_id=1)
    wm.update(0.0, ORIGIN, 1.0, Percepts(), [ball_message(2, 0.0, (2.0, -1.0))])
    assert wm.own_ball_estimate() is None
    best = wm.best_ball()
    assert best is not None and best.source == Source.TEAMMATE and best.sender == 2
    np.testing.assert_allclose(best.position, (2.0, -1.0))
    assert best.age == pytest.approx(0.1)
    # The report ages with the receiver's clock, and is dropped past teammate_max_age.
    wm.update(1.0, ORIGIN, 1.0, Percepts())
    assert wm.best_ball().age == pytest.approx(1.1)
    wm.update(2.0, ORIGIN, 1.0, Percepts())
    assert wm.best_ball() is None


def test_own_vision_wins_over_a_teammate_report_when_the_ball_is_seen():
    wm = WorldModel(TEAM_RED, robot_id=1)
    msg = ball_message(2, 0.0, (2.0, -1.0), age=0.0, std=0.01, conf=1.0)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.0, 0.2)), [msg])
    best = wm.best_ball()
    assert best.source == Source.VISION
    np.testing.assert_allclose(best.position, (1.0, 0.2))
    assert len(wm.ball_estimates()) == 2


def test_newer_teammate_report_beats_own_old_memory_and_older_one_does_not():
    wm = WorldModel(TEAM_RED, robot_id=0)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.0, 0.0)))
    away = Percepts(head_pan=math.radians(88))
    wm.update(1.0, ORIGIN, 1.0, away, [ball_message(3, 0.2, (0.5, 0.5), age=0.5)])  # seen at -0.3: older
    assert wm.best_ball().source == Source.MEMORY
    wm.update(1.2, ORIGIN, 1.0, away, [ball_message(3, 1.1, (0.5, 0.5), age=0.0)])  # seen at 1.1: newer
    best = wm.best_ball()
    assert best.source == Source.TEAMMATE and best.age == pytest.approx(0.1)


def test_float_queries_agree_with_the_estimate_queries():
    # best_ball_values, teammate_ball_positions and teammate_messages are what best_ball,
    # teammate_ball_estimates and teammates return, without building the records.
    wm = WorldModel(TEAM_RED, robot_id=0)
    msgs = [ball_message(1, 0.0, (0.5, 0.5), std=0.2), ball_message(2, 0.0, (1.0, -0.5), std=0.1),
            ball_message(3, 0.0, (-1.0, 0.5), std=0.1)]
    wm.update(0.1, ORIGIN, 1.0, Percepts(), msgs)
    for step in range(3):  # teammates' reports; then own vision; then own memory against the reports
        best, values = wm.best_ball(), wm.best_ball_values()
        assert values[6] == best.source and values[7] == best.sender
        assert values[:6] == (*best.position.tolist(), *best.velocity.tolist(), best.age, best.uncertainty)
        assert wm.teammate_ball_positions() == {e.sender: tuple(e.position.tolist())
                                                for e in wm.teammate_ball_estimates()}
        mates = wm.teammates()
        assert [(m.sender, a) for m, a in wm.teammate_messages()] == [(s, i.age) for s, i in mates.items()]
        if step == 0:
            assert best.source == Source.TEAMMATE and best.sender == 2  # the first of the two least uncertain
            wm.update(0.2, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.0, 0.2)))
        elif step == 1:
            assert best.source == Source.VISION
            wm.update(0.8, ORIGIN, 1.0, Percepts(head_pan=math.radians(88)))
        else:
            assert best.source == Source.MEMORY


def test_teammate_ball_report_is_rolled_forward_to_now():
    wm = WorldModel(TEAM_RED, config=WorldModelConfig(ball_deceleration=0.5))
    wm.update(0.5, ORIGIN, 1.0, Percepts(), [ball_message(2, 0.0, (0.0, 0.0), velocity=(1.0, 0.0), age=0.0)])
    np.testing.assert_allclose(wm.best_ball().position, (0.5 - 0.0625, 0.0))


def test_echoed_own_message_and_late_older_messages_are_ignored():
    wm = WorldModel(TEAM_RED, robot_id=2)
    wm.update(0.0, ORIGIN, 1.0, Percepts(), [ball_message(2, 0.0, (1.0, 1.0))])
    assert wm.best_ball() is None
    wm.update(0.1, ORIGIN, 1.0, Percepts(), [ball_message(3, 0.1, (1.0, 1.0))])
    wm.update(0.2, ORIGIN, 1.0, Percepts(), [ball_message(3, 0.05, (-1.0, -1.0))])
    np.testing.assert_allclose(wm.best_ball().position, (1.0, 1.0))


def test_received_messages_update_the_model_as_decoded_ones_do():
    # The env hands world models checked messages whose robot reports are decoded only when asked.
    sent = [replace(ball_message(3, 0.1, (1.0, 1.0)), robots=(RobotReport((2.0, -1.0), (0.5, 0.0), TEAM_BLUE, 0.2),)),
            ball_message(1, 0.15, (-0.5, 0.5)), ball_message(3, 0.05, (-1.0, -1.0))]  # the last one is late
    by_decode, by_receive = WorldModel(TEAM_RED, robot_id=2), WorldModel(TEAM_RED, robot_id=2)
    for t, m in ((0.2, sent[0]), (0.3, sent[1]), (0.4, sent[2])):
        by_decode.update(t, ORIGIN, 1.0, Percepts(), [decode(encode(m))])
        by_receive.update(t, ORIGIN, 1.0, Percepts(), [receive(encode(m))])
        assert by_receive.best_ball_values() == by_decode.best_ball_values()
    assert by_receive.teammate_messages() == by_decode.teammate_messages()
    assert [(e.position.tolist(), e.sender) for e in by_receive.robot_estimates()] == [
        (e.position.tolist(), e.sender) for e in by_decode.robot_estimates()]
    assert all(isinstance(m, TeamMessage) for m, _ in by_receive.teammate_messages())


def test_ball_in_view_but_unseen_is_dropped_after_the_lost_frames():
    cfg = WorldModelConfig(ball_lost_frames=15)
    wm = WorldModel(TEAM_RED, config=cfg)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, ball=(1.0, 0.0)))
    for k in range(1, 15):
        wm.update(k * DT, ORIGIN, 1.0, Percepts())
        assert wm.ball.valid
    wm.update(15 * DT, ORIGIN, 1.0, Percepts())
    assert not wm.ball.valid and wm.best_ball() is None


def test_ball_occluded_by_the_robot_now_standing_where_it_was_last_seen():
    wm = WorldModel(TEAM_RED)
    ball = (1.0, 0.0)
    # A blue robot walks up to the ball and stands on it; the ball disappears under it.
    for k in range(10):
        robot = (1.0, 0.6 - 0.06 * k, TEAM_BLUE)
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [robot], ball=ball))
        assert wm.ball_occluded_by() is None  # the ball is seen
    for k in range(10, 40):
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.05, TEAM_BLUE)]))
    occluder = wm.ball_occluded_by()
    assert occluder is not None and occluder is wm.robots[0] and occluder.team == TEAM_BLUE
    assert wm.ball.valid  # occluded, not lost: the memory stays
    np.testing.assert_allclose(wm.ball.last_seen_position, ball, atol=1e-3)
    # Nobody where the ball was: no occluder.
    wm2 = WorldModel(TEAM_RED)
    wm2.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.8, TEAM_BLUE)], ball=ball))
    wm2.update(DT, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.8, TEAM_BLUE)]))
    assert wm2.ball_occluded_by() is None


def test_robot_estimates_merge_own_models_with_teammates_reports():
    wm = WorldModel(TEAM_RED, robot_id=0)
    msg = TeamMessage(
        sender=1, time=0.0, pose=(-1.0, 1.0, 0.0), pose_confidence=1.0,
        robots=(RobotReport((1.02, 0.0), (0.1, 0.0), TEAM_BLUE, 0.0),  # the robot this one sees too
                RobotReport((2.0, -1.0), None, TEAM_BLUE, 0.2),  # one only the teammate sees
                RobotReport((0.05, 0.0), None, TEAM_RED, 0.0)),  # this robot, as the teammate sees it
    )
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]), [msg])
    est = wm.robot_estimates()
    by_source = sorted((e.source, round(float(e.position[0]), 2)) for e in est)
    assert by_source == [(Source.VISION, 1.0), (Source.TEAMMATE, -1.0), (Source.TEAMMATE, 2.0)]
    assert len(wm.robot_estimates(include_reports=False)) == 1
    mates = wm.teammates()
    assert list(mates) == [1] and tuple(mates[1].pose) == (-1.0, 1.0, 0.0)


def test_teammate_report_replaces_own_old_memory_of_a_robot():
    wm = WorldModel(TEAM_RED, robot_id=0)
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(1.0, 0.0, TEAM_BLUE)]))
    away = Percepts(head_pan=math.radians(80))
    msg = TeamMessage(sender=1, time=1.9, pose=(-1.0, 1.0, 0.0), pose_confidence=1.0,
                      robots=(RobotReport((1.2, 0.1), None, TEAM_BLUE, 0.0),))
    wm.update(2.0, ORIGIN, 1.0, away, [msg])
    est = [e for e in wm.robot_estimates() if e.team == TEAM_BLUE]
    assert len(est) == 1 and est[0].source == Source.TEAMMATE
    np.testing.assert_allclose(est[0].position, (1.2, 0.1))


def test_nearest_opponent_in_the_corridor_ahead():
    wm = WorldModel(TEAM_RED)
    robots = [(0.8, 0.4, TEAM_BLUE), (1.0, 0.05, TEAM_RED), (1.1, -0.1, TEAM_BLUE), (0.5, 0.0, TEAM_UNKNOWN)]
    wm.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, robots))
    e = wm.nearest_opponent_ahead(1.5, 0.3, include_unknown=False)
    np.testing.assert_allclose(e.position, (1.1, -0.1), atol=1e-9)
    e = wm.nearest_opponent_ahead(1.5, 0.3)
    np.testing.assert_allclose(e.position, (0.5, 0.0), atol=1e-9)
    assert wm.nearest_in_corridor(1.5, 0.3, teams=(TEAM_RED,)).team == TEAM_RED
    assert wm.nearest_in_corridor(1.5, 0.3, heading=math.pi) is None
    assert wm.nearest_opponent_ahead(1.0, 0.3, include_unknown=False) is None


def test_message_from_the_world_model_round_trips_into_a_teammate():
    a = WorldModel(TEAM_BLUE, robot_id=0)
    for k in range(12):
        a.update(k * DT, ORIGIN, 0.8, percepts(ORIGIN, [(1.0, -0.2 + 0.2 * k * DT, TEAM_RED)], ball=(0.7, 0.1)))
    msg = a.to_message(role=2, intent=1, comm=(0.5, -0.25))
    data = encode(msg)
    assert len(data) <= 128
    b = WorldModel(TEAM_BLUE, robot_id=1)
    b.update(12 * DT, (-1.0, 0.0, 0.0), 1.0, Percepts(head_pan=math.radians(80)), [decode(data)])
    best = b.best_ball()
    assert best.source == Source.TEAMMATE
    np.testing.assert_allclose(best.position, (0.7, 0.1), atol=0.01)
    mate = b.teammates()[0]
    assert (mate.role, mate.intent, mate.comm) == (2, 1, (0.5, -0.25))
    reported = [e for e in b.robot_estimates() if e.team == TEAM_RED]
    assert len(reported) == 1 and reported[0].velocity is not None
    np.testing.assert_allclose(reported[0].velocity, (0.0, 0.2), atol=0.01)


@pytest.mark.parametrize("moving", [None, 0.2])
def test_message_bytes_are_the_encoded_message(moving):
    """What a stack sends (packed from the numbers) is the encoding of :meth:`to_message`, byte for byte."""
    a = WorldModel(TEAM_RED, robot_id=2)
    for k in range(15):
        seen = [(0.6, 0.5, TEAM_RED), (0.7, -0.5, TEAM_BLUE), (1.0, -0.3 + 0.4 * k * DT, TEAM_BLUE)]
        a.update(k * DT, (0.1, -0.2, 3.0), 0.7, percepts((0.1, -0.2, 3.0), seen, ball=(0.7, 0.1) if k < 9 else None))
    cfg = MessageConfig()
    for role, intent, comm, cap in ((2, 1, (), 4), (0, 7, (0.5, -1.0, 1.0), 2), (3, 3, (0.25,), 0)):
        expected = encode(a.to_message(role, intent, comm, cap, moving), cfg)
        assert a.message_bytes(role, intent, comm, cap, moving, cfg) == expected


def test_message_bytes_that_cannot_be_encoded_raise_as_encode():
    a = WorldModel(TEAM_RED, robot_id=3)
    a.update(0.0, ORIGIN, 1.0, percepts(ORIGIN, [(0.8, 0.4, TEAM_BLUE)], ball=(0.7, 0.1)))
    with pytest.raises(ValueError, match=r"comm\[1\] must be in \[-1, 1\], got 1.5"):
        a.message_bytes(0, 0, (0.5, 1.5), 4, None, MessageConfig())
    with pytest.raises(ValueError, match=r"sender must be in 0\.\.1, got 3"):
        a.message_bytes(0, 0, (), 4, None, MessageConfig(max_team_size=2, max_robots=4))
    with pytest.raises(ValueError, match=r"at most 0 robots"):
        a.message_bytes(0, 0, (), 4, None, MessageConfig(max_robots=0))


def test_bench_runs_on_a_small_scene():
    from cmdash_team.world_model.bench import run

    r = run(n_robots=4, frames=20)
    assert r["update_us"] > 0 and r["total_us"] >= r["update_us"] and r["models_per_robot"] > 0


def test_moving_opponents_go_first_in_the_message_when_asked():
    """Section 6 option: a moving opponent is reported even when fresher still robots fill the cap."""
    wm = WorldModel(TEAM_RED, robot_id=0)
    still = [(0.6, 0.5, TEAM_RED), (0.7, -0.5, TEAM_BLUE), (1.3, 0.6, TEAM_RED)]
    for k in range(15):
        mover = (1.0, -0.3 + 0.4 * k * DT, TEAM_BLUE)  # an opponent crossing at 0.4 m/s
        seen = still + [mover] if k < 14 else still  # the mover is missed in the last frame: older
        wm.update(k * DT, ORIGIN, 1.0, percepts(ORIGIN, seen))
    fresh = wm.to_message(max_robots=3)
    assert all(r.velocity is None or math.hypot(*r.velocity) < 0.2 for r in fresh.robots)
    first = wm.to_message(max_robots=3, moving_opponent_speed=0.2)
    assert first.robots[0].team == TEAM_BLUE and first.robots[0].velocity is not None
    np.testing.assert_allclose(first.robots[0].velocity, (0.0, 0.4), atol=0.05)
    assert len(first.robots) == 3


@pytest.mark.parametrize("bad", [{"moving_opponent_speed": -0.1}, {"moving_opponent_speed": float("nan")},
                                 {"send_period": 0}, {"max_reported_robots": -1}])
def test_stack_config_rejects_bad_values(bad):
    from cmdash_team.stack import StackConfig

    with pytest.raises(ValueError):
        StackConfig(**bad)


def test_compiled_float_helpers_equal_cpythons_functions_bit_for_bit():
    # The kernels carry CPython's own hypot and remainder, and Python's x ** 2 (the C library's
    # pow, not always x * x), so compiled and Python code give the same floats.
    from cmdash_team.world_model.kernels import py_hypot, py_remainder, py_square

    rng = np.random.default_rng(7)
    for scale in (1e-3, 1.0, 1e3):
        xs, ys = (rng.normal(size=3000) * scale).tolist(), (rng.normal(size=3000) * scale).tolist()
        assert all(py_hypot(x, y) == math.hypot(x, y) for x, y in zip(xs, ys, strict=True))
        assert all(py_square(x, 2.0) == x ** 2 for x in xs)
    angles = rng.uniform(-20.0, 20.0, 3000).tolist()
    assert all(py_remainder(a, 2 * math.pi) == math.remainder(a, 2 * math.pi) for a in angles)
    assert py_hypot(0.0, -0.0) == 0.0
    assert py_remainder(3 * math.pi, 2 * math.pi) == math.remainder(3 * math.pi, 2 * math.pi)  # a tie: to even


@pytest.mark.parametrize("mode", ["tracking", "simple"])
def test_a_batch_of_world_models_in_shared_arrays_equals_each_updated_alone(mode):
    from cmdash_team.world_model import WorldArrays, update_world_models

    cfgs = [WorldModelConfig(robot_model_mode=mode), WorldModelConfig(robot_model_mode=mode, history_capacity=12)]
    arrays = WorldArrays(cfgs)
    batch = [WorldModel(TEAM_RED, k, c, arrays=arrays, row=k) for k, c in enumerate(cfgs)]
    alone = [WorldModel(TEAM_RED, k, c) for k, c in enumerate(cfgs)]
    rng = np.random.default_rng(3)
    for k in range(60):
        t = k * DT
        poses = [(0.1 * math.sin(t), 0.0, 0.2 * t), (-0.5, 0.3, -0.1 * t)]
        seen = [percepts(p, [(1.0 + 0.1 * j + 0.2 * t, 0.1 * j, j % 2) for j in range(int(rng.integers(0, 25)))],
                         ball=(1.0, 0.2 * t) if k % 7 else None, rng=rng, sd=0.01, sb=0.01) for p in poses]
        seen[1] = None if k % 5 == 0 else seen[1]
        update_world_models(batch, t, poses, [0.9, 0.5], seen, [(), ()])
        for wm, p, s in zip(alone, poses, seen, strict=True):
            if s is not None:
                wm.update(t, p, 0.9 if wm.robot_id == 0 else 0.5, s)
    for a, b in zip(batch, alone, strict=True):
        assert a.robot_values() == b.robot_values() and len(a.robots) > 16
        assert a.to_message() == b.to_message() and a.ball.valid
