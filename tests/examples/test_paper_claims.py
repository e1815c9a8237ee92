"""examples/paper_claims.py runs with a tiny budget and writes its report; it refuses clearly
when the ablations are not registered."""

import pathlib
import subprocess
import sys

import pytest

import policies

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "paper_claims.py"
NEEDED = ("cmdash", "cmdash_no_avoid", "cmdash_no_dodge")


@pytest.mark.skipif(not set(NEEDED) <= set(policies.names()), reason="cmdash and its ablations are not registered")
def test_paper_claims_tiny_budget(tmp_path):
    out = subprocess.run([sys.executable, str(SCRIPT), "--seeds", "2", "--half-duration", "3", "--team-size", "2",
                          "--workers", "2", "--bootstrap", "100", "--out", str(tmp_path)],
                         check=False, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    report = (tmp_path / "paper_claims.md").read_text()
    assert "obstacle avoidance (cmdash vs cmdash_no_avoid)" in report
    assert "dodging (cmdash vs cmdash_no_dodge)" in report
    assert "goal diff / match" in report and "Mechanisms" in report
    for name in ("effects.png", "mechanisms.png", "paper_claims.json", "cmdash_no_avoid/table.md"):
        assert (tmp_path / name).stat().st_size > 0, name


def test_paper_claims_says_which_policies_are_missing(tmp_path):
    out = subprocess.run([sys.executable, str(SCRIPT), "--no-dodge", "no_such_ablation", "--out", str(tmp_path)],
                         check=False, capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert out.returncode != 0
    assert "no_such_ablation" in out.stderr and "not registered" in out.stderr
    assert not (tmp_path / "paper_claims.md").exists()
