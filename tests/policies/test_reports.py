"""The evaluation reports (policies/reports): tiny budgets, consistent numbers, Figure 4's velocity."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cmdash_team.localization.config import METHODS
from envs import soccer_v0
from policies import make
from policies.cli import main
from policies.reports import DetectionsAdapter, quantiles
from policies.reports.localization import LocalizationReportConfig, run_localization_report
from policies.reports.world_model import WorldModelReportConfig, default_camera, figure4_scene, run_world_model_report


def _ordered(lo: float | None, hi: float | None) -> bool:
    return lo is None or hi is None or lo <= hi


def test_detections_adapter_rebuilds_the_env_detections_exactly() -> None:
    # In detections mode the env writes the rows itself; the adapter must give the same numbers
    # from the shared game blocks and the public percepts.
    env = soccer_v0.parallel_env(obs_mode="detections", half_duration_s=5.0, halves=1)
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    adapter = DetectionsAdapter(u.layouts["detections"], {a: a.startswith("red") for a in u.possible_agents})
    chaser = make("chaser")
    chaser.bind({a: u.layout(a) for a in u.possible_agents}, {a: env.action_space(a) for a in u.possible_agents})
    chaser.reset(seed=0)
    for _ in range(60):
        for a in u.possible_agents:
            np.testing.assert_array_equal(adapter.encode(a, obs[a], u.percepts(a)), obs[a])
        obs, *_ = env.step({a: chaser.act(a, obs[a]) for a in env.agents})


def test_quantiles_count_failures_as_infinite() -> None:
    assert quantiles([]) == [None, None]
    # "higher": a quantile is always one of the values; one failure in five makes the p90 infinite.
    assert quantiles([1.0, 2.0, 3.0, 4.0, math.inf], (0.5, 0.9)) == [3.0, math.inf]
    assert quantiles([1.0, 2.0, 3.0, 4.0], (0.5,)) == [3.0]


@pytest.fixture(scope="module")
def localization_report(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("loc")
    # The chaser reads only its camera, so the three methods see the very same game; kidnaps
    # early and often so that a 4 s game has some.
    cfg = LocalizationReportConfig(seeds=1, half_duration=4.0, halves=1, kidnap_first=1.0, kidnap_period=1.5,
                                   removal_first=0.5, removal_period=10.0, recovery_window=2.0, policy="chaser")
    return run_localization_report(cfg, out), out


def test_localization_report_files_and_numbers(localization_report: tuple[dict, Path]) -> None:
    report, out = localization_report
    for name in ("localization.json", "localization.md", "localization.png", "localization_particles.png"):
        assert (out / name).is_file()
        assert (out / name).stat().st_size < 300_000
    assert json.loads((out / "localization.json").read_text()) == json.loads(json.dumps(report))
    assert set(report["methods"]) == set(METHODS)
    assert report["identical_games_across_methods"]
    moves = report["disturbances"]["0"]
    # The same game for every method, so the same robots were moved at the same times.
    assert all(m == moves[METHODS[0]] for m in moves.values())
    kidnaps = moves[METHODS[0]]["kidnaps"]
    assert len(kidnaps) >= 1 and len(moves[METHODS[0]]["removals"]) >= 1
    for k in kidnaps:
        moved = np.hypot(k["to"][0] - k["from"][0], k["to"][1] - k["from"][1])
        assert moved == pytest.approx(1.5, abs=2e-3)
    md = (out / "localization.md").read_text()
    for method, s in report["methods"].items():
        n = s["normal_play"]
        assert n["frames"] > 0
        assert 0 <= n["pos_median_m"] <= n["pos_p95_m"] < 6.0
        assert 0 <= n["heading_median_deg"] <= n["heading_p95_deg"] <= 180.0
        k = s["kidnap"]
        assert k["events"] == len(kidnaps) == k["recovered"] + k["failed"] + k["censored"]
        assert _ordered(k["median_s"], k["p90_s"])
        if k["median_s"] is not None:
            assert 0 <= k["median_s"] <= 2.0
        # The forced removal is the referee's own; it lasts 30 s, longer than this game.
        assert s["removals"] >= 1 and s["reentry"]["events"] == 0
        assert f"| {method} | {n['pos_median_m']:.3f} | {n['pos_p95_m']:.3f} |" in md


def test_cli_reports_run_with_tiny_budgets(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["localization-report", "--seeds", "1", "--half-duration", "2", "--halves", "1",
                 "--policy", "chaser", "--out", str(tmp_path)]) == 0
    assert main(["world-model-report", "--seeds", "1", "--half-duration", "2", "--halves", "1", "--fig4-seeds", "1",
                 "--policy", "chaser", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "### Localization report" in printed and "### World-model report" in printed
    for name in ("localization", "world_model"):
        for ext in ("json", "md", "png"):
            assert (tmp_path / f"{name}.{ext}").is_file()
    with pytest.raises(SystemExit):
        main(["localization-report", "--seeds", "0", "--out", str(tmp_path)])


def test_world_model_report_files_and_numbers(tmp_path: Path) -> None:
    cfg = WorldModelReportConfig(seeds=1, half_duration=3.0, halves=1, fig4_seeds=1, policy="chaser")
    report = run_world_model_report(cfg, tmp_path)
    for name in ("world_model.json", "world_model.md", "world_model.png"):
        assert (tmp_path / name).is_file()
    assert (tmp_path / "world_model.png").stat().st_size < 300_000
    assert set(report["variants"]) == {"tracking", "simple"}
    assert report["identical_games_across_variants"]
    for s in report["variants"].values():
        for key in ("precision", "precision_in_view", "recall", "share_tracked_robots_with_duplicates", "team_correct"):
            assert s[key] is not None and 0.0 <= s[key] <= 1.0, key
        assert s["duplicates_per_tracked_robot"] >= 0
        assert s["models"] > 0 and s["true_robots_in_view"] > 0
        assert 0 <= s["pos_error_median_m"] <= s["pos_error_p95_m"] < cfg.match_radius
        assert _ordered(s["velocity_error_median_mps"], s["velocity_error_p95_mps"])
    # The tracker's models gather histories and so velocities; the simple mode's models live one
    # frame in view, so they never reach the ten positions a velocity needs.
    assert report["variants"]["tracking"]["velocity_samples"] > 0
    assert report["variants"]["simple"]["velocity_samples"] == 0
    f4 = report["figure4"]["default_camera"]
    assert f4["runs"] == 1 and 0.0 <= f4["share_within_20pct_and_15deg"] <= 1.0


def test_figure4_velocity_after_one_second() -> None:
    cfg = WorldModelReportConfig()
    run = figure4_scene(cfg, seed=1)
    true_speed = float(np.median(np.hypot(*run.walker_velocity.T)))
    assert true_speed == pytest.approx(cfg.walker_speed, rel=0.02)
    # The walker walks straight: its true path deviates from a line by millimetres.
    assert np.ptp(run.walker[:, 0]) < 0.01
    assert run.first_seen is not None and run.models_at_1s is not None
    # Seed 1 with the default camera: the bound holds.
    assert abs(run.speed_error_pct) <= 20.0 and run.angle_error_deg <= 15.0


def test_figure4_velocity_error_distribution() -> None:
    # With the env's default (calibrated) camera, about 8 % distance and 2.7 deg bearing noise,
    # one second of detections leaves a spread: over seeds 0-9, 6 met 20 % / 15 deg when measured
    # (the report lists 20 seeds). The honest bound: the medians meet the numbers and at
    # least half of the runs do. With 2 % distance and 1 deg bearing noise every run meets both,
    # so the spread is the camera's, not the fit's.
    cfg = WorldModelReportConfig()
    runs = [figure4_scene(cfg, seed=s) for s in range(10)]
    speed = np.array([abs(r.speed_error_pct) for r in runs])
    angle = np.array([r.angle_error_deg for r in runs])
    assert np.median(speed) <= 20.0 and np.median(angle) <= 15.0
    assert np.mean((speed <= 20.0) & (angle <= 15.0)) >= 0.5
    from dataclasses import replace

    low = replace(default_camera(), distance_noise=cfg.low_noise_distance, bearing_noise=cfg.low_noise_bearing)
    quiet = [figure4_scene(cfg, seed=s, camera=low) for s in range(5)]
    assert all(abs(r.speed_error_pct) <= 20.0 and r.angle_error_deg <= 15.0 for r in quiet)
