"""The league's rules as placed scenes, through reset(options=...)."""

import math

import numpy as np
import pytest

from envs.soccer.config import PhysicsConfig, RefereeConfig
from tests.envs.scenes import of_type, run, scene

GRAB = [0, 0, 0, 0, 0, 0, 1]
KICK = [0, 0, 0, 0, 1, 0, 0]
WALK = [1, 0, 0, 0, 0, 0, -1]


@pytest.mark.parametrize("x, vx, scorer", [(2.2, 2.0, "red"), (-2.2, -2.0, "blue")])
def test_ball_rolled_into_goal_scores_once_for_the_right_team(x, vx, scorer):
    env = scene(ball=(x, 0.05), ball_velocity=(vx, 0.0), positions={"red_0": (-2.4, 1.0, 0), "blue_0": (2.4, 1.0, math.pi)})
    events = run(env, 120)
    goals = of_type(events, "goal")
    assert len(goals) == 1 and goals[0]["team"] == scorer
    t = env.truth()
    assert t.score[scorer] == 1 and sum(t.score.values()) == 1
    # Play restarts with a kick-off for the team that conceded.
    assert np.allclose(t.ball, 0.0, atol=0.05) and t.kickoff_team != scorer


def test_ball_rolled_along_the_goal_line_outside_the_posts_is_not_a_goal():
    env = scene(ball=(2.2, 1.0), ball_velocity=(2.0, 0.0))
    events = run(env, 60)
    assert of_type(events, "goal") == []
    assert of_type(events, "ball_out")[0]["line"] == "end"


def _kick_out(robot_pose, steps=90, **kw):
    x, y, th = robot_pose
    ball = (x + 0.25 * math.cos(th), y + 0.25 * math.sin(th))
    env = scene(positions={"red_1": robot_pose}, ball=ball, **kw)
    return env, run(env, steps, {"red_1": KICK})


def test_side_line_out_is_placed_one_metre_back_towards_the_last_touchers_goal():
    env, events = _kick_out((0.5, 1.0, math.pi / 2))
    outs = of_type(events, "ball_out")
    assert len(outs) == 1 and outs[0]["line"] == "side" and outs[0]["last_touch"] == "red"
    # Red defends -x: the ball goes 1 m back towards -x, onto the throw-in line 0.4 m inside.
    x, y = outs[0]["placed"]
    assert y == pytest.approx(1.4)
    assert x == pytest.approx(0.5 - 1.0, abs=0.15)


def test_side_line_out_is_never_placed_within_one_metre_of_an_end():
    env, events = _kick_out((-2.2, -1.0, -math.pi / 2))
    x, y = of_type(events, "ball_out")[0]["placed"]
    assert (x, y) == (pytest.approx(-1.7), pytest.approx(-1.4))


def test_end_line_out_after_an_attacker_goes_to_the_halfway_line():
    # Red attacks +x; red kicks the ball over blue's end line beside the goal.
    env, events = _kick_out((2.2, 1.0, 0.0))
    out = of_type(events, "ball_out")[0]
    assert out["line"] == "end" and out["last_touch"] == "red"
    assert out["placed"] == [pytest.approx(0.0), pytest.approx(1.4)]


def test_end_line_out_after_a_defender_goes_to_the_end_of_the_throw_in_line():
    # Red kicks over its own end line (-x): red is the defender there.
    env, events = _kick_out((-2.2, -1.0, math.pi))
    out = of_type(events, "ball_out")[0]
    assert out["placed"] == [pytest.approx(-1.7), pytest.approx(-1.4)]


def test_holding_the_ball_past_three_seconds_removes_the_robot_for_thirty_seconds():
    # No touches for 30 s would restart the game; switch that rule off for this scene.
    env = scene(positions={"red_1": (0.0, 0.8, 0.0)}, ball=(0.2, 0.8), referee=RefereeConfig(game_stuck=False))
    events = run(env, 120, {"red_1": GRAB})
    grab, pen = of_type(events, "grab"), of_type(events, "penalty")
    assert len(grab) == 1 and len(pen) == 1
    assert pen[0]["agent"] == "red_1" and pen[0]["reason"] == "ball_holding"
    assert 3.0 < pen[0]["time"] - grab[0]["time"] <= 3.0 + 2 / 30
    t = env.truth()
    assert t.penalized["red_1"] == pytest.approx(30.0, abs=1.0) and t.ball_holder is None
    # Its actions are ignored while penalized, and its observation says so.
    obs, *_ = env.step({a: np.ones(7, np.float32) if a == "red_1" else np.zeros(7, np.float32) for a in env.agents})
    assert env.layout("red_1").decode(obs["red_1"])["penalized"] == 1.0
    events = run(env, 30 * 30)
    back = of_type(events, "reentry")
    assert len(back) == 1 and back[0]["agent"] == "red_1"
    t = env.truth()
    x, y, th = t.pose("red_1")
    # Halfway line, side line farthest from the ball, facing into the field.
    assert abs(x) < 0.45 and y == pytest.approx(-math.copysign(1.8, t.ball[1]), abs=0.05)
    assert math.cos(th - math.copysign(math.pi / 2, -y)) > 0.99
    assert "red_1" not in t.penalized


def test_the_referees_active_mask_follows_removals_and_returns_and_a_kept_mask_stays():
    env = scene(positions={"red_1": (0.0, 0.8, 0.0)}, ball=(0.2, 0.8), referee=RefereeConfig(game_stuck=False))
    ref = env.unwrapped._referee
    kept = ref.active
    assert kept.all() and ref.active is kept  # read again without a change: the same array
    events = run(env, 120, {"red_1": GRAB})
    assert len(of_type(events, "penalty")) == 1
    np.testing.assert_array_equal(ref.active, ref.penalty_left <= 0.0)
    assert not ref.active[1] and kept.all()  # the removal made a new mask; the kept one is as it was
    during = ref.active
    assert len(of_type(run(env, 30 * 30), "reentry")) == 1
    assert ref.active.all() and not during[1]


def test_goalie_may_hold_the_ball_five_seconds_in_its_own_area():
    env = scene(positions={"red_0": (-2.4, 0.0, 0.0)}, ball=(-2.2, 0.0))
    events = run(env, 200, {"red_0": GRAB})
    pen = of_type(events, "penalty")
    assert len(pen) == 1 and pen[0]["agent"] == "red_0"
    assert 5.0 < pen[0]["time"] - of_type(events, "grab")[0]["time"] <= 5.0 + 2 / 30


def test_a_robot_pushed_off_the_carpet_is_removed():
    env = scene(positions={"red_1": (0.0, 1.3, math.pi / 2), "blue_1": (0.0, 1.62, math.pi)}, ball=(-1.5, -1.0))
    events = run(env, 120, {"red_1": WALK})
    pens = of_type(events, "penalty")
    assert pens and pens[0]["agent"] == "blue_1" and pens[0]["reason"] == "leaving_field"


def test_pushing_an_opponent_for_three_seconds_is_penalized_unless_nearest_the_ball():
    # red_1 pushes blue_1 against the end wall beside the goal, where neither can move on.
    pos = {"red_1": (2.62, 1.5, 0.0), "blue_1": (2.94, 1.5, 0.0)}
    env = scene(positions=pos, ball=(-1.5, -1.0))
    events = run(env, 150, {"red_1": WALK})
    pens = of_type(events, "penalty")
    assert [p["agent"] for p in pens] == ["red_1"] and pens[0]["reason"] == "pushing"
    first = [e for e in events if e["type"] == "penalty"][0]["time"]
    assert 3.0 < first < 3.3
    # The same push next to the ball is exempt for the robot nearest to it.
    env = scene(positions=pos, ball=(2.3, 1.2))
    events = run(env, 150, {"red_1": WALK})
    assert of_type(events, "penalty") == []


def test_illegal_defender_is_removed_but_the_goalie_is_not():
    env = scene(positions={"red_1": (-2.3, 0.3, 0.0)}, ball=(0.5, 0.5))
    events = run(env, 3)
    assert [(p["agent"], p["reason"]) for p in of_type(events, "penalty")] == [("red_1", "illegal_defender")]


def test_rules_can_be_switched_off():
    ref = RefereeConfig(ball_holding=False)
    env = scene(positions={"red_1": (0.0, 0.8, 0.0)}, ball=(0.2, 0.8), referee=ref)
    events = run(env, 150, {"red_1": GRAB})
    assert of_type(events, "penalty") == [] and env.truth().ball_holder == "red_1"


def test_a_stuck_game_restarts_with_a_kick_off_after_thirty_seconds():
    env = scene(ball=(1.0, 1.0))
    events = run(env, 30 * 30 + 5)
    stuck = of_type(events, "game_stuck")
    assert len(stuck) == 1 and stuck[0]["time"] == pytest.approx(30.0, abs=0.1)
    assert np.allclose(env.truth().ball, 0.0, atol=0.05)


def test_a_shot_straight_from_the_kick_off_does_not_score():
    env = scene(positions={"red_1": (-0.25, 0.0, 0.0), "blue_0": (2.4, 1.2, math.pi)}, ball=(0.0, 0.0))
    events = run(env, 150, {"red_1": KICK})
    assert of_type(events, "goal") == []
    assert of_type(events, "goal_disallowed")[0]["reason"] == "kickoff"


@pytest.mark.parametrize("target, velocity", [((2.2, 0.4), (4.0, 0.0)),   # at a post
                                               ((2.0, 1.2), (4.0, 0.0)),   # at the end wall
                                               ((0.0, 1.5), (0.0, 4.0)),   # at a side wall
                                               ((2.4, 0.0), (4.0, 0.0))])  # into the back of the goal
def test_the_fastest_ball_never_tunnels_through_posts_walls_or_the_goal(target, velocity):
    ref = RefereeConfig(ball_out=False)
    env = scene(ball=target, ball_velocity=(velocity[0] * 5, velocity[1] * 5), referee=ref)
    t = env.truth()
    assert np.hypot(*t.ball_velocity) <= PhysicsConfig().ball_max_speed + 1e-9  # capped at the source
    limit_x = 3.0 + PhysicsConfig().wall_margin
    limit_y = 2.0 + PhysicsConfig().wall_margin
    for _ in range(90):
        run(env, 1)
        bx, by = env.truth().ball
        assert abs(bx) < limit_x and abs(by) < limit_y
        if abs(by) <= 0.4:
            assert abs(bx) < 3.0  # inside the goal box, never behind its back wall
    if target == (2.2, 0.4):
        assert env.truth().ball[0] < 2.7  # bounced back off the post


def test_kick_speed_is_realistic_and_noisy():
    speeds = []
    for seed in range(5):
        env = scene(positions={"red_1": (0.0, 0.0, 0.0)}, ball=(0.25, 0.0), seed=seed)
        ev = of_type(run(env, 2, {"red_1": KICK}), "kick")
        speeds.append(ev[0]["speed"])
    assert all(1.8 < s < 3.2 for s in speeds) and len(set(speeds)) > 1


def test_goal_restarts_play_and_end_on_goal_terminates():
    env = scene(ball=(2.2, 0.0), ball_velocity=(2.0, 0.0), end_on_goal=True,
                positions={"blue_0": (2.4, 1.0, math.pi)})
    for _ in range(60):
        _, rew, term, _, infos = env.step({a: np.zeros(7, np.float32) for a in env.agents})
        if any(term.values()):
            break
    assert all(term.values()) and env.agents == []
    assert rew["red_2"] == 1.0 and rew["blue_2"] == -1.0
    assert infos["red_2"]["reward_terms"]["goal"] == 1.0


def test_walk_speed_limits_and_slower_with_the_ball():
    env = scene(positions={"red_1": (-1.0, 0.0, 0.0)}, ball=(1.5, 1.0))
    run(env, 60, {"red_1": WALK})
    v = env.truth().velocities[1]
    assert 0.35 < v[0] <= 0.41 + 1e-6
    env = scene(positions={"red_1": (-1.0, 0.0, 0.0)}, ball=(-0.8, 0.0))
    run(env, 45, {"red_1": [1, 0, 0, 0, 0, 0, 1]})
    assert env.truth().ball_holder == "red_1"
    assert env.truth().velocities[1][0] <= 0.27 + 1e-3


def test_odometry_reports_commanded_motion_not_being_carried():
    env = scene(positions={"red_1": (0.0, 0.0, 0.0)})
    env.unwrapped.place("red_1", (1.0, 1.0, 1.0))
    obs, *_ = env.step({a: np.zeros(7, np.float32) for a in env.agents})
    assert np.all(env.layout("red_1").decode(obs["red_1"])["odometry"] == 0.0)
    assert np.allclose(env.truth().pose("red_1"), (1.0, 1.0, 1.0), atol=1e-6)


def test_ready_without_auto_placement_lets_robots_walk_then_places_the_stragglers():
    from envs import soccer_v0

    ref = RefereeConfig(auto_place_ready=False, ready_duration=2.0, set_duration=0.5)
    env = soccer_v0.parallel_env(obs_mode="detections", referee=ref)
    env.reset(seed=0, options={"positions": {"red_1": (1.0, 1.0, 0.0)}, "game_state": "ready"})
    events = run(env, 30, {"red_1": WALK})
    assert env.truth().game_state == "ready"
    assert env.truth().pose("red_1")[0] > 1.2  # it walked during ready
    events = run(env, 60)  # ready ends at 2 s, set lasts 0.5 s
    sets = of_type(events, "set")
    assert sets and sets[0]["placed"] and sets[0]["time"] == pytest.approx(2.0, abs=0.05)
    from cmdash_team.formation import kickoff_formation

    spot = kickoff_formation(4, True, 1.0)[1]
    assert np.allclose(env.truth().pose("red_1")[:2], spot[:2], atol=0.05)
    assert of_type(events, "playing")


def test_shaping_terms_are_reported_by_name_and_sum_to_the_reward():
    from envs.soccer.config import RewardConfig

    env = scene(positions={"red_1": (0.0, 0.0, 0.0)}, ball=(0.25, 0.0), obs_mode="detections",
                rewards=RewardConfig(ball_progress=1.0, ball_distance=-0.5, kick=0.2))
    act = {a: np.zeros(7, np.float32) for a in env.agents}
    act["red_1"] = np.array(KICK, np.float32)
    _, rew, _, _, infos = env.step(act)
    terms = infos["red_1"]["reward_terms"]
    assert set(terms) == {"goal", "ball_progress", "ball_distance", "penalty", "kick"}
    assert terms["kick"] == pytest.approx(0.2) and terms["ball_progress"] > 0 and terms["ball_distance"] < 0
    assert rew["red_1"] == pytest.approx(sum(terms.values()))
    # The ball moving towards blue's goal is progress for red and regress for blue.
    assert infos["blue_1"]["reward_terms"]["ball_progress"] == pytest.approx(-terms["ball_progress"])


def test_penalty_area_and_carpet_point_tests_match_the_field_map():
    """The compiled point tests against the map's own definitions, on random points, edges and
    both teams' areas; scalars give numpy bools and the inputs broadcast."""
    from cmdash_team.field import FIELD

    rng = np.random.default_rng(0)
    hl, hw = FIELD.half_length, FIELD.carpet_half_width
    depth, half = FIELD.penalty_area_depth, FIELD.penalty_area_width / 2
    edges_x = np.array([-hl, -hl + depth, hl - depth, hl, -FIELD.carpet_half_length, FIELD.carpet_half_length])
    edges_y = np.array([-half, half, -hw, hw, 0.0])
    x = np.concatenate([rng.uniform(-3.3, 3.3, 4000), np.repeat(edges_x, len(edges_y)), [np.nan]])
    y = np.concatenate([rng.uniform(-2.3, 2.3, 4000), np.tile(edges_y, len(edges_x)), [0.0]])
    red = (x >= -hl) & (x <= -hl + depth) & (np.abs(y) <= half)
    blue = (x <= hl) & (x >= hl - depth) & (np.abs(y) <= half)
    carpet = (np.abs(x) <= FIELD.carpet_half_length) & (np.abs(y) <= hw)
    assert np.array_equal(FIELD.in_penalty_area("red", x, y), red)
    assert np.array_equal(FIELD.in_penalty_area("blue", x, y), blue)
    assert np.array_equal(FIELD.on_carpet(x, y), carpet)
    assert red.any() and blue.any() and not carpet.all()
    inside = FIELD.in_penalty_area("red", -2.5, 0.0)
    assert isinstance(inside, np.bool_) and inside and not FIELD.on_carpet(3.1, 0.0)
    assert FIELD.on_carpet(np.array([[0.0], [3.5]]), np.zeros(3)).tolist() == [[True] * 3, [False] * 3]
