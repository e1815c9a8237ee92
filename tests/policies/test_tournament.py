"""Tournaments: a tiny round-robin is consistent, reproducible and resumable; bad input fails
before any match; a crashing policy costs only its own matches; ratings behave."""

import json
import shutil

import numpy as np
import pytest

import policies
from policies.arena.ratings import Game, bootstrap_mean_ci, elo_ratings
from policies.arena.tournament import TournamentError, head_to_head, load_records, standings, tournament
from policies.base import BasePolicy
from policies.cli import main

TINY = {"half_duration_s": 2.0, "team_size": 2}
THREE = ["still", "random", "chaser"]
THIS_MODULE = "tests.policies.test_tournament"


class CrashingPolicy(BasePolicy):
    """Test-only: plays still for a few frames, then raises, as a buggy policy would."""

    name = "crashy"
    obs_mode = "detections"

    def reset(self, seed=None):
        super().reset(seed)
        self.calls = 0

    def act(self, agent, observation):
        self.calls += 1
        if self.calls > 20:
            raise RuntimeError("crashy: deliberate failure for the test")
        return np.zeros(self._space(agent).shape, dtype=np.float32)


# Imported again in each worker process (imports=[THIS_MODULE]), which registers it there too.
if "crashy" not in policies.names():
    policies.register("crashy", CrashingPolicy)


def comparable(records):
    """Records without their wall-clock times and code fingerprint (the rest must be identical)."""
    out = []
    for r in records:
        r = json.loads(json.dumps(r))
        r.pop("wall_time", None)
        r.pop("code", None)  # the source fingerprint; other sessions may edit the tree mid-test
        r.get("result", {}).pop("wall_time", None)
        out.append(r)
    return out


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    out = tmp_path_factory.mktemp("tour") / "base"
    res = tournament(THREE, 2, out, workers=2, bootstrap=200, progress=False, **TINY)
    return out, res


def test_tiny_tournament_table_is_consistent(base):
    out, res = base
    assert res.played_now == 12 and not res.errors and len(res.records) == 12
    keys = {(r["a"], r["b"], r["seed"], r["side"]) for r in res.records}
    assert len(keys) == 12  # every pair, every seed, both sides, once
    for r in res.records:
        red_is_a = r["side"] == 0
        assert r["red"] == (r["a"] if red_is_a else r["b"]) and r["kickoff"] == "red"
        score = r["result"]["score"]
        expected = (score["red"], score["blue"]) if red_is_a else (score["blue"], score["red"])
        assert (r["goals_a"], r["goals_b"]) == expected
        assert sum(score.values()) == r["result"]["event_counts"].get("goal", 0)
    for row in res.standings:
        assert row["won"] + row["drawn"] + row["lost"] == row["played"] == 2 * 2 * (len(THREE) - 1)
        assert row["points"] == 3 * row["won"] + row["drawn"]
        assert row["goal_diff"] == row["goals_for"] - row["goals_against"]
        mine = [r for r in res.records if row["policy"] in (r["a"], r["b"])]
        assert row["goals_for"] == sum(r["goals_a"] if r["a"] == row["policy"] else r["goals_b"] for r in mine)
        assert row["rating_low"] <= row["rating"] <= row["rating_high"]
    assert sum(r["goals_for"] for r in res.standings) == sum(r["goals_against"] for r in res.standings)
    for name in ("table.md", "table.csv", "winrate.csv", "ratings.png", "winrate.png", "matches.jsonl"):
        assert (out / name).stat().st_size > 0, name
    csv_lines = (out / "table.csv").read_text().splitlines()
    assert csv_lines[0].startswith("policy,played,won,drawn,lost,goals_for,goals_against,goal_diff,points,rating")
    assert len(csv_lines) == 1 + len(THREE)
    assert "## Standings" in (out / "table.md").read_text()
    assert len((out / "matches.jsonl").read_text().splitlines()) == 12


def test_rerun_gives_identical_results_whatever_the_workers(base, tmp_path):
    _, first = base
    again = tournament(THREE, 2, tmp_path / "again", workers=1, bootstrap=200, progress=False, **TINY)
    assert comparable(again.records) == comparable(first.records)
    assert again.standings == first.standings
    assert again.ratings == first.ratings


def test_rerun_in_the_same_directory_plays_nothing(base, tmp_path):
    out, first = base
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    res = tournament(THREE, 2, copy, workers=1, bootstrap=200, progress=False, **TINY)
    assert res.played_now == 0 and res.skipped == 12
    assert res.standings == first.standings


def test_resume_after_an_interruption_plays_only_the_missing_matches(base, tmp_path):
    out, first = base
    part = tmp_path / "part"
    shutil.copytree(out, part)
    lines = (part / "matches.jsonl").read_text().splitlines()
    # A killed run: five matches written, the sixth cut off in the middle of its line.
    (part / "matches.jsonl").write_text("\n".join(lines[:5]) + "\n" + lines[5][: len(lines[5]) // 2])
    with pytest.warns(UserWarning, match="unreadable"):
        res = tournament(THREE, 2, part, workers=1, bootstrap=200, progress=False, **TINY)
    assert res.skipped == 5 and res.played_now == 7
    assert comparable(res.records) == comparable(first.records)
    assert res.standings == first.standings


def test_more_seeds_add_only_the_new_matches(base, tmp_path):
    out, _ = base
    grow = tmp_path / "grow"
    shutil.copytree(out, grow)
    res = tournament(THREE, 3, grow, workers=1, bootstrap=50, progress=False, **TINY)
    assert res.skipped == 12 and res.played_now == 6 and len(res.records) == 18


@pytest.mark.parametrize("kwargs, message", [
    ({"policies": ["still", "nope", "chaser"]}, "unknown policy 'nope'"),
    ({"policies": ["still"]}, "at least two"),
    ({"policies": ["still", "still"]}, "twice"),
    ({"seeds": 0}, "seeds must be at least 1"),
    ({"workers": 0}, "workers must be a positive integer"),
    ({"backend": "gpu"}, "unknown backend"),
    ({"address": "localhost:6379"}, "only for backend='ray'"),
    ({"half_duration_s": -1.0}, "half_duration_s"),
    ({"halfs": 2}, "bad env argument"),
    ({"policies": ["still+chaser+random", "random"]}, "mixed team"),
    ({"imports": ["no_such_module_xyz"]}, "cannot import"),
])
def test_bad_input_fails_before_any_match(tmp_path, kwargs, message):
    args = {"policies": THREE, "seeds": 1, **TINY, **kwargs}
    with pytest.raises(TournamentError, match=message):
        tournament(args.pop("policies"), args.pop("seeds"), tmp_path / "t", progress=False, **args)
    assert not (tmp_path / "t" / "matches.jsonl").exists()


def test_a_directory_with_another_configuration_is_not_resumed(base, tmp_path):
    out, _ = base
    other = tmp_path / "other"
    shutil.copytree(out, other)
    with pytest.raises(TournamentError, match="another match configuration"):
        tournament(THREE, 2, other, progress=False, half_duration_s=3.0, team_size=2)


def test_a_crashing_policy_costs_only_its_own_matches(tmp_path):
    res = tournament(["still", "crashy", "random"], 1, tmp_path / "c", workers=2, imports=[THIS_MODULE],
                     bootstrap=50, progress=False, **TINY)
    assert len(res.errors) == 4 and len(res.records) == 2  # crashy's two pairs x two sides fail
    assert all("crashy: deliberate failure" in e["error"] for e in res.errors)
    assert all("crashy" in (e["a"], e["b"]) for e in res.errors)
    crashy = next(r for r in res.standings if r["policy"] == "crashy")
    assert crashy["played"] == 0
    assert "Failed matches" in (tmp_path / "c" / "table.md").read_text()
    # A resume retries the failed matches (they fail again, deterministically).
    again = tournament(["still", "crashy", "random"], 1, tmp_path / "c", workers=1, imports=[THIS_MODULE],
                       bootstrap=50, progress=False, **TINY)
    assert again.played_now == 4 and again.skipped == 2 and len(again.errors) == 4


def test_cli_tournament_prints_the_table_and_rejects_unknown_names(tmp_path, capsys):
    rc = main(["tournament", "--policies", "still,random", "--seeds", "1", "--half-duration", "1", "--halves", "1",
               "--team-size", "1", "--bootstrap", "20", "--out", str(tmp_path / "cli")])
    out = capsys.readouterr()
    assert rc == 0 and "| policy | P | W | D | L |" in out.out and "matches/hour" in out.out
    assert "2/2 matches" in out.err  # the progress bar
    rc = main(["tournament", "--policies", "still,zzz", "--out", str(tmp_path / "bad")])
    assert rc == 2 and "unknown policy 'zzz'" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def _record(a, b, seed, side, ga, gb):
    return {"key": f"{a}|{b}|{seed}|{side}", "a": a, "b": b, "seed": seed, "side": side, "goals_a": ga, "goals_b": gb,
            "error": None}


def test_standings_arithmetic_with_goals():
    recs = [_record("x", "y", 0, 0, 3, 1), _record("x", "y", 0, 1, 0, 0), _record("y", "z", 0, 0, 2, 2),
            _record("x", "z", 0, 0, 0, 1)]
    rows = {r["policy"]: r for r in standings(recs, ["x", "y", "z"])}
    assert rows["x"] == {"policy": "x", "played": 3, "won": 1, "drawn": 1, "lost": 1, "goals_for": 3,
                         "goals_against": 2, "goal_diff": 1, "points": 4}
    assert rows["y"]["goals_for"] == 3 and rows["y"]["goals_against"] == 5 and rows["y"]["drawn"] == 2
    assert rows["z"]["points"] == 4 and rows["z"]["won"] == 1
    assert [r["policy"] for r in standings(recs, ["x", "y", "z"])] == ["x", "z", "y"]  # tie on points: goal diff


def test_ratings_order_finite_and_reproducible():
    # 0 beats 1 beats 2, mostly; 0 beats 2 always (a perfect record stays finite thanks to the prior).
    rng = np.random.default_rng(7)
    games, c = [], 0
    for _seed in range(20):
        for a, b, p in ((0, 1, 0.8), (1, 2, 0.7), (0, 2, 1.0)):
            for _side in range(2):
                games.append(Game(a, b, float(rng.random() < p), c))
            c += 1
    r1 = elo_ratings(games, 3, bootstrap=300, seed=1)
    r2 = elo_ratings(games, 3, bootstrap=300, seed=1)
    assert r1 == r2
    assert r1[0].rating > r1[1].rating > r1[2].rating
    assert all(np.isfinite([r.low, r.rating, r.high]).all() and r.low <= r.rating <= r.high for r in r1)
    assert abs(np.mean([r.rating for r in r1]) - 1500.0) < 1e-6
    # More evidence narrows the interval.
    wide = elo_ratings(games[:18], 3, bootstrap=300, seed=1)
    assert (r1[0].high - r1[0].low) < (wide[0].high - wide[0].low)


def test_bootstrap_mean_ci_and_head_to_head():
    m, lo, hi = bootstrap_mean_ci(np.array([1.0, 2.0, 3.0, 4.0]), seed=0)
    assert m == 2.5 and lo < m < hi
    def rec(side, red_goals, blue_goals):
        result = {"score": {"red": red_goals, "blue": blue_goals}, "collisions": {"red": 1, "blue": 2, "opponents": 3},
                  "shots": {"red": 4, "blue": 5}, "penalties": [{"agent": "red_1"}],
                  "possession": {"red": 0.6, "blue": 0.2}}
        return {"a": "p", "b": "q", "seed": 0, "side": side, "red": "p" if side == 0 else "q", "error": None,
                "result": result}

    rows = head_to_head([rec(0, 2, 0), rec(1, 1, 1)], "p", "q")
    assert rows == [{"seed": 0, "goal_diff": 2, "points": 1.5, "own_collisions": 3, "opponent_collisions": 6,
                     "shots": 9, "shots_against": 9, "penalties": 1, "penalties_against": 1,
                     "possession": pytest.approx(0.4)}]


def test_load_records_prefers_a_success_over_a_later_failure(tmp_path):
    p = tmp_path / "m.jsonl"
    ok = {"key": "a|b|0|0", "error": None, "n": 1}
    bad = {"key": "a|b|0|0", "error": "boom"}
    p.write_text(json.dumps(ok) + "\n" + json.dumps(bad) + "\n")
    assert load_records(p)["a|b|0|0"]["n"] == 1


def test_tournament_and_replay_subcommands_have_help():
    import subprocess
    import sys

    for cmd in ("tournament", "replay"):
        out = subprocess.run([sys.executable, "-m", "policies.cli", cmd, "--help"], check=False,
                             capture_output=True, text=True)
        assert out.returncode == 0 and "usage" in out.stdout, out.stderr


def test_one_seed_still_gives_intervals_of_nonzero_width():
    # Two sides of one seed that disagree: the interval must show that uncertainty.
    games = [Game(0, 1, 1.0, 0), Game(0, 1, 0.0, 0), Game(0, 2, 1.0, 1), Game(0, 2, 1.0, 1)]
    r = elo_ratings(games, 3, bootstrap=200, seed=0)
    assert r[1].high - r[1].low > 10.0
