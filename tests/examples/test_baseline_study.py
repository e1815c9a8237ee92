"""The baseline study runs with a tiny budget and its table agrees with the match records."""

import json
import pathlib
import subprocess
import sys

import pytest

from policies.arena.study import head_to_head, wilson

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_baseline_study_tiny(tmp_path):
    out = tmp_path / "b"
    run = subprocess.run([sys.executable, str(ROOT / "examples" / "baseline_study.py"), "--seeds", "1",
                          "--half-duration", "2", "--team-size", "2", "--workers", "1", "--out", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert run.returncode == 0, run.stderr
    studies = json.loads((out / "baselines.json").read_text())
    assert [s["opponent"] for s in studies] == ["chaser", "random", "cmdash_no_avoid", "cmdash_no_dodge"]
    for s in studies:
        assert s["matches"] == 2
        assert abs(s["win_rate"] + s["draw_rate"] + s["loss_rate"] - 1.0) < 1e-9
        lo, hi = s["goal_diff_ci"]
        assert lo <= s["goal_diff"] <= hi
    records = [json.loads(x) for x in (out / "cmdash_vs_chaser" / "matches.jsonl").read_text().splitlines()]
    gd = sum((r["goals_a"] - r["goals_b"]) if r["a"] == "cmdash" else (r["goals_b"] - r["goals_a"]) for r in records)
    assert studies[0]["goal_diff"] == pytest.approx(gd / len(records))
    assert "| cmdash vs chaser |" in (out / "baselines.md").read_text()


def test_wilson_interval_and_bad_input(tmp_path):
    lo, hi = wilson(43, 50)
    assert 0.73 < lo < 0.75 and 0.92 < hi < 0.94
    assert wilson(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="no match records"):
        head_to_head(tmp_path, "cmdash")
