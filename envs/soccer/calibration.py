"""Calibration of the geometric camera against the pixel pipeline.

``cmdash-team calibrate-camera`` measures the CMDash detectors on random rendered scenes
(:func:`envs.soccer.imaging.fit_geometric_camera`) and writes the fitted recognition and noise
parameters to ``envs/soccer/data/geometric_camera.json``, which is committed. The env's default
geometric camera (:func:`calibrated_camera_config`) is ``GeometricCameraConfig`` with those values,
so ``vision="geometric"`` misses, confuses and mismeasures as often as ``vision="pixels"`` does,
at a fraction of the cost.
"""

from __future__ import annotations

import dataclasses
import json
from functools import lru_cache
from pathlib import Path

from envs.soccer.config import GeometricCameraConfig

CALIBRATION_FILE = Path(__file__).with_name("data") / "geometric_camera.json"
# The fit reports ball_range only as a lower bound (no ball was placed farther), so the
# configured range stays; every other fitted field replaces its default.
_NOT_FITTED = {"ball_range"}


def calibrate(n_scenes: int = 300, seed: int = 0, path: Path = CALIBRATION_FILE) -> dict:
    """Fit the geometric camera to the pixel pipeline and write the parameter file.

    Returns:
        What was written: ``{"fields": {...}, "n_scenes": ..., "seed": ..., "measured": {...}}``.
    """
    if n_scenes < 10:
        raise ValueError(f"n_scenes must be at least 10 for a meaningful fit, got {n_scenes}")
    from envs.soccer.imaging import fit_geometric_camera

    fit = fit_geometric_camera(n_scenes, seed)
    known = {f.name for f in dataclasses.fields(GeometricCameraConfig)}
    fields = {k: float(v) for k, v in fit["fields"].items() if k in known and k not in _NOT_FITTED}
    record = {"fields": fields, "n_scenes": n_scenes, "seed": seed, "recall_curve": fit["recall_curve"],
              "team_accuracy": fit["measured"]["team_accuracy"]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, sort_keys=True, default=float) + "\n")
    calibrated_camera_config.cache_clear()
    return record


@lru_cache(maxsize=1)
def calibrated_camera_config(path: Path = CALIBRATION_FILE) -> GeometricCameraConfig:
    """``GeometricCameraConfig`` with the committed calibration applied (defaults if there is none)."""
    if not path.exists():
        return GeometricCameraConfig()
    fields = json.loads(path.read_text())["fields"]
    return dataclasses.replace(GeometricCameraConfig(), **fields)
