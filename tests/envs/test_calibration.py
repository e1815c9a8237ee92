"""The geometric camera's committed calibration against the pixel pipeline."""

import dataclasses
import json

import pytest

from envs import soccer_v0
from envs.soccer.calibration import CALIBRATION_FILE, calibrate, calibrated_camera_config
from envs.soccer.config import GeometricCameraConfig


def test_the_env_uses_the_committed_calibration_by_default():
    assert CALIBRATION_FILE.exists()
    fields = json.loads(CALIBRATION_FILE.read_text())["fields"]
    cfg = soccer_v0.parallel_env().camera_config
    for k, v in fields.items():
        assert getattr(cfg, k) == pytest.approx(v)
    assert cfg == calibrated_camera_config()


def test_calibrated_values_are_plausible_for_the_cmdash_detector():
    cfg = calibrated_camera_config()
    assert 0.85 < cfg.recognition_near <= 1.0 and cfg.recognition_far < cfg.recognition_near
    assert 1.5 < cfg.robot_range < 3.5  # detection fades out near 2-2.5 m (see the vision report)
    assert 0.0 < cfg.distance_noise < 0.2 and cfg.red_team_recall > 0.9


def test_calibrate_writes_a_file_the_loader_reads(tmp_path):
    path = tmp_path / "cam.json"
    record = calibrate(n_scenes=20, seed=3, path=path)
    loaded = calibrated_camera_config(path)
    calibrated_camera_config.cache_clear()
    assert set(record["fields"]) <= {f.name for f in dataclasses.fields(GeometricCameraConfig)}
    assert "ball_range" not in record["fields"]  # only a lower bound is measured
    for k, v in record["fields"].items():
        assert getattr(loaded, k) == pytest.approx(v)
    with pytest.raises(ValueError, match="n_scenes"):
        calibrate(n_scenes=2, path=path)


def test_vision_report_command_writes_the_figures(tmp_path, capsys):
    from policies.cli import main

    assert main(["vision-report", "--out", str(tmp_path), "--scenes", "10"]) == 0
    for name in ("figure1_segmented.png", "figure2_reduced.png", "figure3_boxes.png", "vision_report.md"):
        assert (tmp_path / name).stat().st_size > 0
    assert "recall" in capsys.readouterr().out
