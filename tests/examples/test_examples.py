"""Examples run top to bottom with tiny budgets."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_play_match_example_runs():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "play_match.py"), "--half-duration", "1"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "chaser (red)" in out.stdout and "events:" in out.stdout
