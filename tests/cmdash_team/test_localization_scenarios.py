"""Scenario tests of the localization on synthetic percepts: convergence and kidnap recovery.

The runs are scripted in ``cmdash_team.localization.bench`` (which also prints the numbers for
the README: ``python -m cmdash_team.localization.bench``); here they are held to the targets of
issue 4 over several seeds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cmdash_team.localization.bench import recovery_frames, run_scenario, run_walk_scenario

SEEDS = range(6)


def test_standing_still_among_beacons_converges():
    for seed in SEEDS:
        r = run_scenario("sensor_resetting", seed, frames=150, kidnap_frame=-1)
        settled = r.settle_frame(0, 0.15, math.radians(10))
        assert settled is not None and settled < 120, f"seed {seed}: did not converge ({settled})"
        assert r.pos_error[-15:].max() < 0.15 and r.heading_error[-15:].max() < math.radians(10)


@pytest.mark.slow
def test_kidnapped_standing_robot_recovers_with_sensor_resetting_not_with_mcl():
    times = {}
    for method in ("sensor_resetting", "mcl", "augmented"):
        t = []
        for seed in SEEDS:
            r = run_scenario(method, seed, known_start=True)
            assert r.pos_error[r.kidnap_frame] > 1.3  # the move really displaced the estimate
            k = r.settle_frame(r.kidnap_frame, 0.3)
            t.append(np.inf if k is None else k - r.kidnap_frame)
        times[method] = np.array(t, dtype=float)
    # Within 5 s (150 frames) on every seed with sensor resetting.
    assert (times["sensor_resetting"] <= 150).all(), times
    # Plain MCL is measurably slower: it fails on most seeds.
    assert np.isinf(times["mcl"]).sum() >= len(SEEDS) // 2, times
    assert np.median(times["sensor_resetting"]) < np.median(times["mcl"])
    assert np.median(times["sensor_resetting"]) <= np.median(times["augmented"])


@pytest.mark.slow
def test_walking_robots_pushed_1_5_m_recover():
    seeds = (0, 1)
    sr = [run_walk_scenario("sensor_resetting", s, frames=480, kidnap_frame=300) for s in seeds]
    mcl = [run_walk_scenario("mcl", s, frames=480, kidnap_frame=300) for s in seeds]
    before = np.concatenate([e[30:300].ravel() for e in sr])
    # Tracking while walking on noisy odometry.
    assert np.median(before) < 0.05 and np.quantile(before, 0.95) < 0.15
    rec_sr = np.concatenate([recovery_frames(e, 300) for e in sr])
    rec_mcl = np.concatenate([recovery_frames(e, 300) for e in mcl])
    assert (rec_sr <= 150).all(), rec_sr
    assert np.isinf(rec_mcl).mean() > 0.5, rec_mcl
