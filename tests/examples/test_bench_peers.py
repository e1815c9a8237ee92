"""examples/bench_peers.py: its measuring part for ours only, with a few steps (no venv, no peers)."""

import importlib.util
import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "examples" / "bench_peers.py"
OURS = ["ours_stack_pixels", "ours_stack_geometric", "ours_detections"]


def _module():
    spec = importlib.util.spec_from_file_location("bench_peers", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while the class is made
    spec.loader.exec_module(mod)
    return mod


def test_ours_only_prints_the_table_and_writes_json(tmp_path):
    out = tmp_path / "result.json"
    venv = tmp_path / "venv"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--only", "ours", "--steps", "20", "--warmup", "3",
                           "--repeats", "1", "--venv", str(venv), "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert not venv.exists()  # ours only: the current interpreter, nothing installed
    table = [ln for ln in proc.stdout.splitlines() if ln.startswith("|")]
    assert table[0].startswith("| env | x ours (a) | steps/s |")
    assert len(table) == 2 + 3
    assert table[2].startswith("| ours (a): whole stack, pixel vision") and "| 1.00 |" in table[2]
    assert table[3].startswith("| ours (b)") and table[4].startswith("| ours (c)")
    assert "unavailable" not in proc.stdout

    data = json.loads(out.read_text())
    assert data["reference"] == "ours_stack_pixels"
    assert data["steps"] == 20 and data["repeats"] == 1
    rows = {r["id"]: r for r in data["results"]}
    assert list(rows) == OURS
    for r in rows.values():
        assert r["ok"], r
        assert r["steps"] == 20 and r["agents"] == 8 and r["steps_per_s"] > 0
        assert r["dt"] == pytest.approx(1 / 30)
        assert r["ratio_to_ours_a"] == pytest.approx(r["steps_per_s"] / rows["ours_stack_pixels"]["steps_per_s"])
        assert r["agent_steps_per_s"] == pytest.approx(8 * r["steps_per_s"])
    assert rows["ours_stack_pixels"]["ratio_to_ours_a"] == 1.0
    assert "vision='pixels'" in rows["ours_stack_pixels"]["config"]


def test_a_failing_bench_is_reported_unavailable_not_raised():
    mod = _module()
    broken = mod.Bench("no_such_bench", "mpe", "a peer that fails", lambda *a: {})
    res = mod.measure(broken, steps=5, warmup=0, seed=0, timeout=120)
    assert res["ok"] is False and "no_such_bench" in res["error"]

    row = {"id": broken.id, "group": "mpe", "label": broken.label, "ok": False, "error": res["error"]}
    meta = {"steps": 5, "warmup": 0, "seed": 0, "repeats": 1, "machine": mod.machine_info()}
    text = mod.markdown([row], meta)
    assert "| a peer that fails | unavailable |" in text and res["error"] in text


def test_selection_by_group_and_id():
    mod = _module()
    assert [b.id for b in mod.select("ours")] == OURS
    assert [b.id for b in mod.select("vmas,rsoccer_vss")] == ["vmas_football_4v4", "vmas_navigation_8", "rsoccer_vss"]
    assert len(mod.select(None)) == len(mod.BENCHES)
    with pytest.raises(SystemExit):
        mod.select("no_such_peer")
