"""The command line: match writes its result and GIF; bad arguments fail with a clear message."""

import json
import subprocess
import sys

from PIL import Image

from policies.cli import main


def test_match_writes_json_and_gif(tmp_path, capsys):
    rc = main(["match", "--red", "chaser", "--blue", "random", "--seed", "2", "--half-duration", "1",
               "--halves", "1", "--team-size", "2", "--out", str(tmp_path), "--gif"])
    assert rc == 0
    data = json.loads((tmp_path / "result.json").read_text())
    assert data["seed"] == 2 and set(data["score"]) == {"red", "blue"}
    gif = Image.open(tmp_path / "match.gif")
    assert gif.n_frames >= 5
    assert "winner" in capsys.readouterr().out


def test_unknown_policy_fails_cleanly(tmp_path, capsys):
    assert main(["match", "--red", "zzz", "--blue", "random", "--out", str(tmp_path)]) == 2
    assert "unknown policy 'zzz'" in capsys.readouterr().err
    assert not (tmp_path / "result.json").exists()


def test_every_subcommand_has_help():
    for cmd in ("match", "bench"):
        out = subprocess.run([sys.executable, "-m", "policies.cli", cmd, "--help"], capture_output=True, text=True)
        assert out.returncode == 0 and "usage" in out.stdout


def test_bad_numbers_are_rejected():
    out = subprocess.run([sys.executable, "-m", "policies.cli", "match", "--red", "still", "--blue", "still",
                          "--half-duration", "-3", "--out", "x"], capture_output=True, text=True)
    assert out.returncode == 2 and "positive" in out.stderr


def test_bench_reports_ratios():
    import io

    from policies.bench import run_bench

    out = io.StringIO()
    res = run_bench(steps=60, pistonball=False, out=out, stack_steps=20)
    assert res["env detections (steps/s)"] > 0 and res["physics only (frames/s)"] > res["env detections (steps/s)"]
    text = out.getvalue()
    assert "physics" in text and "localization" in text and "vision (detectors)" in text and "cameras (scene" in text
    # The stage shares add up to the whole.
    shares = [float(line.split("|")[2].strip(" %")) for line in text.splitlines() if line.endswith("% |")]
    assert abs(sum(shares) - 100.0) < 0.5


def test_a_missing_saved_model_fails_before_the_match(tmp_path, capsys):
    assert main(["match", "--red", f"sb3:{tmp_path}/nope.zip", "--blue", "random", "--out", str(tmp_path)]) == 2
    assert "no saved model" in capsys.readouterr().err
