"""Benchmark and scripted scenarios of the localization on synthetic percepts.

``bench_localization()`` times the filter alone (percepts and odometry are made beforehand), for
the target of issue 4: 8 robots x 100 particles in under 0.5 ms per frame on one core.

``run_scenario()`` drives one robot through a scripted run (stand, look around, get kidnapped)
and returns its pose errors; tests and the README numbers use it, and
``python -m cmdash_team.localization.bench`` prints both.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from cmdash_team.geometry import compose, wrap_angle
from cmdash_team.localization.config import METHODS, LocalizationConfig
from cmdash_team.localization.filter import BatchParticleFilter, ParticleFilter
from cmdash_team.localization.synthetic import DEFAULT_CAMERA, SyntheticCamera, synthetic_percepts
from cmdash_team.robot import ERS7

DT = ERS7.frame_dt


def _walk(n_robots: int, frames: int, rng: np.random.Generator, odom_noise: float = 0.1):
    """True poses, odometry and percepts of robots wandering about with their heads scanning."""
    poses = np.zeros((n_robots, 3))
    poses[:, 0] = rng.uniform(-2.5, 2.5, n_robots)
    poses[:, 1] = rng.uniform(-1.6, 1.6, n_robots)
    poses[:, 2] = rng.uniform(-np.pi, np.pi, n_robots)
    cmd = np.zeros((n_robots, 3))
    phase = rng.uniform(0, 2 * np.pi, n_robots)
    truth, odom, percepts = [], [], []
    for t in range(frames):
        # Slowly varying commands keep the walk smooth like a behaviour's output.
        cmd += 0.05 * (rng.uniform(-1, 1, (n_robots, 3)) * [0.35, 0.15, 1.5] - cmd)
        delta = cmd * DT
        real = delta * (1 + odom_noise * rng.standard_normal((n_robots, 3)))
        poses = compose(poses, real)
        poses[:, 0] = np.clip(poses[:, 0], -2.8, 2.8)
        poses[:, 1] = np.clip(poses[:, 1], -1.8, 1.8)
        pan = 1.2 * np.sin(2 * np.pi * t * DT / 2.0 + phase)
        truth.append(poses.copy())
        odom.append(delta)
        percepts.append([synthetic_percepts(poses[b], rng, pan[b]) for b in range(n_robots)])
    return truth, odom, percepts


def bench_localization(
    n_robots: int = 8,
    n_particles: int = 100,
    frames: int = 300,
    backend: str = "numba",
    method: str = "sensor_resetting",
    seed: int = 0,
    repeats: int = 3,
) -> float:
    """Milliseconds per frame of ``BatchParticleFilter.update`` for ``n_robots`` robots.

    Args:
        n_robots: Robots in the batch.
        n_particles: Particles per robot.
        frames: Frames per timed run.
        backend: ``"numba"`` or ``"numpy"``.
        method: Recovery method.
        seed: Seed of the synthetic run and of the filter.
        repeats: Timed runs; the best is reported (the least disturbed by other processes).

    Returns:
        Best mean wall time per frame (ms), validation and packing of percepts included.
    """
    cfg = LocalizationConfig(n_particles=n_particles, backend=backend, method=method)
    _, odom, percepts = _walk(n_robots, frames, np.random.default_rng(seed))
    pf = BatchParticleFilter(n_robots, cfg, rng=seed)
    for t in range(min(frames, 20)):  # warm-up: compile, fill caches
        pf.update(odom[t], percepts[t])
    best = math.inf
    for _ in range(repeats):
        pf.reset(rng=seed)
        t0 = time.perf_counter()
        for t in range(frames):
            pf.update(odom[t], percepts[t])
        best = min(best, (time.perf_counter() - t0) / frames * 1e3)
    return best


@dataclass(frozen=True)
class ScenarioResult:
    """Pose errors of one scripted run.

    Attributes:
        pos_error: ``(T,)`` position error per frame (m).
        heading_error: ``(T,)`` absolute heading error per frame (rad).
        kidnap_frame: Frame at which the robot was moved, or -1.
    """

    pos_error: np.ndarray
    heading_error: np.ndarray
    kidnap_frame: int

    def settle_frame(
        self, start: int, pos_tol: float, head_tol: float = math.inf, hold: int = 15
    ) -> int | None:
        """First frame >= ``start`` from which errors stay within tolerance for ``hold`` frames."""
        ok = (self.pos_error <= pos_tol) & (self.heading_error <= head_tol)
        for t in range(start, len(ok) - hold + 1):
            if ok[t : t + hold].all():
                return t
        return None


def run_scenario(
    method: str = "sensor_resetting",
    seed: int = 0,
    frames: int = 330,
    kidnap_frame: int = 150,
    kidnap: tuple[float, float] = (1.5, 0.0),
    start: tuple[float, float, float] = (-0.8, 0.4, 0.3),
    known_start: bool = False,
    camera: SyntheticCamera = DEFAULT_CAMERA,
    config: LocalizationConfig | None = None,
) -> ScenarioResult:
    """A robot standing with its head scanning, moved by ``kidnap`` (m) at ``kidnap_frame``, not told.

    Args:
        method: Recovery method to use.
        seed: Seeds the percepts and the filter (separate streams).
        frames: Length of the run.
        kidnap_frame: Frame of the move; < 0 for none.
        kidnap: Field-frame displacement of the move (m).
        start: True starting pose.
        known_start: Initialize the filter around the true start instead of uniformly.
        camera: Synthetic camera.
        config: Base config (``method`` is replaced).

    Returns:
        Per-frame errors.
    """
    cfg = dataclasses.replace(config or LocalizationConfig(), method=method)
    ss = np.random.SeedSequence(seed)
    world_rng, filter_rng = (np.random.default_rng(s) for s in ss.spawn(2))
    pose = np.array(start, dtype=np.float64)
    pf = ParticleFilter(cfg, filter_rng, initial_pose=pose if known_start else None)
    pos_err, head_err = np.zeros(frames), np.zeros(frames)
    for t in range(frames):
        if t == kidnap_frame:
            pose = pose + [kidnap[0], kidnap[1], 0.0]
        pan = 1.4 * math.sin(2 * math.pi * t * DT / 3.0)
        est = pf.update(np.zeros(3), synthetic_percepts(pose, world_rng, pan, camera))
        pos_err[t] = math.hypot(est.pose[0] - pose[0], est.pose[1] - pose[1])
        head_err[t] = abs(wrap_angle(est.pose[2] - pose[2]))
    return ScenarioResult(pos_err, head_err, kidnap_frame)


def run_walk_scenario(
    method: str = "sensor_resetting",
    seed: int = 0,
    n_robots: int = 8,
    frames: int = 600,
    kidnap_frame: int = 300,
    kidnap_distance: float = 1.5,
    config: LocalizationConfig | None = None,
) -> np.ndarray:
    """Robots wandering with their heads scanning, each shoved ``kidnap_distance`` towards the centre.

    Every filter starts around its robot's true pose (kick-off placement knowledge); odometry is
    the commanded motion while the real motion differs by 10 % noise; at ``kidnap_frame`` every
    robot is moved without being told.

    Returns:
        ``(frames, n_robots)`` position errors (m).
    """
    cfg = dataclasses.replace(config or LocalizationConfig(), method=method)
    world, filt = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
    poses = np.stack(
        [
            world.uniform(-2.3, 2.3, n_robots),
            world.uniform(-1.4, 1.4, n_robots),
            world.uniform(-np.pi, np.pi, n_robots),
        ],
        axis=1,
    )
    pf = BatchParticleFilter(n_robots, cfg, rng=filt, initial_poses=poses.copy())
    cmd = np.zeros((n_robots, 3))
    phase = world.uniform(0, 2 * np.pi, n_robots)
    errors = np.zeros((frames, n_robots))
    for t in range(frames):
        cmd += 0.05 * (world.uniform(-1, 1, (n_robots, 3)) * [0.35, 0.15, 1.5] - cmd)
        delta = cmd * DT
        poses = compose(poses, delta * (1 + 0.1 * world.standard_normal((n_robots, 3))))
        if t == kidnap_frame:
            towards_centre = -poses[:, :2] / np.maximum(
                np.linalg.norm(poses[:, :2], axis=1, keepdims=True), 1e-9
            )
            poses[:, :2] += kidnap_distance * towards_centre
        poses[:, 0] = np.clip(poses[:, 0], -2.8, 2.8)
        poses[:, 1] = np.clip(poses[:, 1], -1.8, 1.8)
        pan = 1.2 * np.sin(2 * np.pi * t * DT / 2.0 + phase)
        est = pf.update(delta, [synthetic_percepts(poses[b], world, pan[b]) for b in range(n_robots)])
        errors[t] = np.hypot(est.pose[:, 0] - poses[:, 0], est.pose[:, 1] - poses[:, 1])
    return errors


def recovery_frames(errors: np.ndarray, start: int, tol: float = 0.3, hold: int = 15) -> np.ndarray:
    """Per robot, frames after ``start`` until the error stays under ``tol`` for ``hold`` frames.

    Robots that never settle get ``inf``.
    """
    out = np.full(errors.shape[1], np.inf)
    for b in range(errors.shape[1]):
        ok = errors[start:, b] <= tol
        for t in range(len(ok) - hold + 1):
            if ok[t : t + hold].all():
                out[b] = t
                break
    return out


def _report(seeds: int) -> None:
    for backend in ("numba", "numpy"):
        print(
            f"bench 8 robots x 100 particles, {backend}: {bench_localization(backend=backend):.3f} ms/frame"
        )
    print(
        "synthetic robot standing, head scanning, 30 Hz; frames until the error stays under the tolerance"
        " for 15 frames;\n  converge: from a uniform cloud; recover: started at the known pose,"
        " moved 1.5 m at frame 150 without being told"
    )
    for method in METHODS:
        conv, rec = [], []
        for seed in range(seeds):
            c = run_scenario(method, seed, kidnap_frame=-1, frames=150).settle_frame(
                0, 0.15, math.radians(10)
            )
            r = run_scenario(method, seed, known_start=True)
            k = r.settle_frame(r.kidnap_frame, 0.3)
            conv.append(np.inf if c is None else c)
            rec.append(np.inf if k is None else k - r.kidnap_frame)
        conv_a, rec_a = np.array(conv, float), np.array(rec, float)
        print(
            f"  {method:17s} converge (<0.15 m, <10 deg): median {np.median(conv_a):6.1f} frames, "
            f"max {conv_a.max():6.1f};  recover (<0.3 m): median {np.median(rec_a):6.1f} frames, "
            f"max {rec_a.max():6.1f}, failed {int(np.isinf(rec_a).sum())}/{seeds}"
        )
    print(
        "synthetic walk, 8 robots, each moved 1.5 m at frame 300 without being told; position error (m) over"
        " frames 30-300, frames to recover (< 0.3 m for 15 frames) within 300:"
    )
    for method in METHODS:
        runs = [run_walk_scenario(method, seed) for seed in range(max(1, seeds // 4))]
        pre = np.concatenate([e[30:300].ravel() for e in runs])
        rec = np.concatenate([recovery_frames(e, 300) for e in runs])
        p90 = np.quantile(rec, 0.9, method="higher")
        print(
            f"  {method:17s} error median {np.median(pre):.3f}, p95 {np.percentile(pre, 95):.3f};  "
            f"recover median {np.median(rec):6.1f}, p90 {p90:6.1f}, "
            f"failed {int(np.isinf(rec).sum())}/{len(rec)}"
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="seeds per method for the scenario table")
    _report(ap.parse_args().seeds)
