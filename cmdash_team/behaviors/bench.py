"""Per-frame cost of the behaviours for two teams: ``python -m cmdash_team.behaviors.bench``.

A synthetic game (no simulator): robots wander over the field, the ball rolls and bounces off the
walls, and every robot's belief vector is written from that scene in its team frame (pose, ball,
the robot models within 1.5 m, teammates' reports) before the clock starts. Then the clock times
what the CMDash policy does per robot and frame: read the vector (:class:`BeliefReader`) and run
the behaviour (:meth:`Player.act`); and, for comparison, the typed decoder
(:func:`~cmdash_team.belief.decode_belief`).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from cmdash_team.behaviors.engine import BeliefReader
from cmdash_team.behaviors.player import Player
from cmdash_team.belief import ROBOT_FIELDS, TEAMMATE_FIELDS, belief_layout, decode_belief
from cmdash_team.game import GAME_STATES


def synthetic_beliefs(team_size: int, frames: int, seed: int = 0) -> list[np.ndarray]:
    """Belief rows ``(2 * team_size, size)`` per frame of a synthetic game (team frames)."""
    rng = np.random.default_rng(seed)
    lay = belief_layout(team_size)
    n = 2 * team_size
    poses = np.column_stack([rng.uniform(-2.4, 2.4, n), rng.uniform(-1.6, 1.6, n), rng.uniform(-np.pi, np.pi, n)])
    vel = rng.uniform(-0.3, 0.3, (n, 2))
    ball, bvel = np.zeros(2), np.array([0.6, 0.4])
    sign = np.where(np.arange(n) < team_size, 1.0, -1.0)
    out = []
    for _ in range(frames):
        poses[:, :2] += vel / 30
        vel[np.abs(poses[:, :2]) > (2.4, 1.6)] *= -1
        poses[:, 2] += 0.03
        ball += bvel / 30
        bvel[np.abs(ball) > (2.6, 1.7)] *= -1
        rows = np.zeros((n, lay.size), np.float32)
        lay.view(rows, "game_state")[:, GAME_STATES.index("playing")] = 1.0
        for i in range(n):
            s = sign[i]
            r = rows[i]
            x, y, th = poses[i]
            lay.view(r, "pose")[:] = (s * x, s * y, s * math.cos(th), s * math.sin(th))
            lay.view(r, "pose_quality")[:] = (0.8, 0.1, 0.05)
            d = ball - poses[i, :2]
            lay.view(r, "ball_belief")[:] = (1, s * ball[0], s * ball[1], s * bvel[0], s * bvel[1], 0.1, 0.05, 1, 0, 0)
            lay.view(r, "ball_relative")[:] = (math.hypot(*d), math.remainder(math.atan2(d[1], d[0]) - th, 2 * math.pi))
            slots = lay.view(r, "robots").reshape(-1, ROBOT_FIELDS)
            near = sorted((float(np.hypot(*(poses[j, :2] - poses[i, :2]))), j) for j in range(n) if j != i)
            for k, (_, j) in enumerate(t for t in near if t[0] < 1.5):
                if k < len(slots):
                    mate = (j < team_size) == (i < team_size)
                    slots[k] = (1, s * poses[j, 0], s * poses[j, 1], 0, 0, 0, mate, not mate, 0.2)
            mates = lay.view(r, "teammates").reshape(-1, TEAMMATE_FIELDS)
            base = 0 if i < team_size else team_size
            for k, j in enumerate(j for j in range(base, base + team_size) if j != i):
                mx, my, mth = poses[j]
                mates[k] = (1, s * mx, s * my, s * math.cos(mth), s * math.sin(mth), 0.8, 0.3, 0, 0, 1,
                            s * ball[0], s * ball[1])
        out.append(rows)
    return out


def bench(team_size: int = 4, frames: int = 600, seed: int = 0, repeats: int = 3) -> dict[str, float]:
    """Microseconds per robot and frame of reading, acting, and (for comparison) typed decoding.

    Each is the best of ``repeats`` runs, since other processes on a shared machine only ever add time.
    """
    lay = belief_layout(team_size)
    data = synthetic_beliefs(team_size, frames, seed)
    n = 2 * team_size
    player = Player()
    reader = BeliefReader(lay)
    best = {"read_us": math.inf, "act_us": math.inf, "decode_belief_us": math.inf}
    few = data[: max(1, frames // 4)]
    for _ in range(repeats):
        mems = [player.new_memory(i % team_size, team_size) for i in range(n)]
        read = act = 0.0
        # Frame by frame, as the policy runs: each frame's views are dropped before the next.
        for rows in data:
            t0 = time.perf_counter()
            views = [player.read(reader, rows[i]) for i in range(n)]
            t1 = time.perf_counter()
            for i in range(n):
                player.act(views[i], mems[i])  # a new action array, as the policy asks for
            t2 = time.perf_counter()
            read += t1 - t0
            act += t2 - t1
        t2 = time.perf_counter()
        for rows in few:
            for i in range(n):
                decode_belief(lay, rows[i])
        t3 = time.perf_counter()
        k = frames * n
        for key, v in (("read_us", read / k), ("act_us", act / k), ("decode_belief_us", (t3 - t2) / (len(few) * n))):
            best[key] = min(best[key], v * 1e6)
    return best


def main() -> None:
    """Print the per-robot costs for two teams."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--team-size", type=int, default=4)
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    r = bench(args.team_size, args.frames, args.seed, args.repeats)
    n = 2 * args.team_size
    per = r["read_us"] + r["act_us"]
    print(f"{n} robots, {args.frames} frames: read {r['read_us']:.1f} us + act {r['act_us']:.1f} us = "
          f"{per:.1f} us per robot per frame ({per * n:.0f} us per frame for all {n}); "
          f"decode_belief alone {r['decode_belief_us']:.1f} us per robot")


if __name__ == "__main__":
    main()
