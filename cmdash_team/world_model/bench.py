"""Per-frame cost of the world model for a team of robots: ``python -m cmdash_team.world_model.bench``.

A synthetic scene (no simulator): robots wander in a square and pan their heads; each sees the
others inside its camera wedge with noise and misses, and the ball when it is in view. Every robot
sends a message at 5 Hz (``to_message``, ``encode``, ``decode``) to its teammates. The percepts are
made before the clock starts, so only the world model is timed.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cmdash_team.messaging import decode, encode
from cmdash_team.vision.percepts import TEAM_UNKNOWN, Percepts
from cmdash_team.world_model.config import WorldModelConfig
from cmdash_team.world_model.world_model import WorldModel


def _scene(n: int, frames: int, span: float, rng: np.random.Generator) -> list[list[tuple[np.ndarray, Percepts]]]:
    poses = np.column_stack([rng.uniform(-span, span, n), rng.uniform(-span, span, n), rng.uniform(-np.pi, np.pi, n)])
    vel = rng.uniform(-0.3, 0.3, (n, 2))
    half_fov = math.radians(56.9) / 2
    ball = np.zeros(2)
    out = []
    for f in range(frames):
        poses[:, :2] += vel / 30
        vel[np.abs(poses[:, :2]) > span] *= -1
        poses[:, 2] += 0.02
        row = []
        for i in range(n):
            pan = 0.8 * math.sin(f / 20 + i)
            rows = []
            for j in range(n):
                if j == i:
                    continue
                dx, dy = poses[j, :2] - poses[i, :2]
                d = math.hypot(dx, dy)
                b = math.remainder(math.atan2(dy, dx) - poses[i, 2], 2 * math.pi)
                if d < 1.2 and abs(math.remainder(b - pan, 2 * math.pi)) < half_fov and rng.random() < 0.8:
                    team = j * 2 // n if rng.random() < 0.8 else TEAM_UNKNOWN
                    rows.append((d + rng.normal(0, 0.03), b + rng.normal(0, 0.02), team))
            dx, dy = ball - poses[i, :2]
            d = math.hypot(dx, dy)
            b = math.remainder(math.atan2(dy, dx) - poses[i, 2], 2 * math.pi)
            seen = d < 2.5 and abs(math.remainder(b - pan, 2 * math.pi)) < half_fov
            row.append((poses[i].copy(), Percepts(ball=(d, b) if seen else None, head_pan=pan,
                                                  robots=np.array(rows, dtype=float).reshape(-1, 3))))
        out.append(row)
    return out


def run(n_robots: int = 8, frames: int = 3000, mode: str = "tracking", span: float = 0.8, seed: int = 0) -> dict:
    """Time ``frames`` frames of ``n_robots`` world models.

    Args:
        n_robots: Robots in the scene, half per team.
        frames: Frames to time (at 30 per simulated second).
        mode: ``robot_model_mode`` of the world models.
        span: Robots wander in ``[-span, span]^2`` (m); smaller means more robots in view.
        seed: Seed of the scene.

    Returns:
        Microseconds per frame for all robots: ``update_us`` (updates only), ``total_us`` (with
        the 5 Hz messages), ``query_us`` (best_ball, nearest_opponent_ahead and every model's
        velocity, for every robot), and ``models_per_robot``.
    """
    rng = np.random.default_rng(seed)
    scene = _scene(n_robots, frames, span, rng)
    cfg = WorldModelConfig(robot_model_mode=mode)
    half = n_robots // 2
    wms = [WorldModel(i // half if half else 0, i % max(half, 1), cfg) for i in range(n_robots)]
    inbox: list[list] = [[] for _ in range(n_robots)]
    t_msg = 0.0
    models = 0
    start = time.perf_counter()
    for f, row in enumerate(scene):
        t = f / 30
        for i, (pose, p) in enumerate(row):
            wms[i].update(t, pose, 0.8, p, inbox[i])
        for box in inbox:
            box.clear()
        if f % 6 == 0:
            s = time.perf_counter()
            for i, wm in enumerate(wms):
                msg = decode(encode(wm.to_message(2, 1)))
                for j in range(n_robots):
                    if j != i and wms[j].team == wm.team:
                        inbox[j].append(msg)
            t_msg += time.perf_counter() - s
        models += sum(len(w.robots) for w in wms)
    total = time.perf_counter() - start
    reps = 1000
    start = time.perf_counter()
    for _ in range(reps):
        for w in wms:
            w.best_ball()
            w.nearest_opponent_ahead(1.0, 0.3)
            for m in w.robots:
                m.velocity  # noqa: B018 - the property is the work being timed
    query = time.perf_counter() - start
    return {"update_us": 1e6 * (total - t_msg) / frames, "total_us": 1e6 * total / frames,
            "query_us": 1e6 * query / reps, "models_per_robot": models / frames / n_robots}


def main() -> None:
    """Command-line entry: print the timings."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--mode", choices=("tracking", "simple"), default="tracking")
    ap.add_argument("--span", type=float, default=0.8)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    r = run(a.robots, a.frames, a.mode, a.span, a.seed)
    print(f"{a.robots} robots, {a.mode}: update {r['update_us']:.1f} us/frame, with 5 Hz messages "
          f"{r['total_us']:.1f} us/frame, queries {r['query_us']:.1f} us/frame, "
          f"{r['models_per_robot']:.2f} models per robot")


if __name__ == "__main__":
    main()
