"""Env steps per second of soccer_v0 next to rSoccer, PettingZoo's MPE (8 agents) and VMAS, in one run.

What it measures
----------------
Single-env, single-thread speed: parallel env steps per second (one step = every agent acts once),
each env stepped a fixed number of steps after a warm-up, with a reset whenever an episode ends
(resets are inside the timed loop), seeded. Random actions are drawn from each env's own action
spaces before the clock starts (a pool of 64 joint actions, cycled), so the samplers are not timed.

    ours_stack_pixels    soccer_v0, obs_mode="belief", vision="pixels", 8 robots driven by
                         policies.make("cmdash"): the whole stack (rendered camera images, the
                         CMDash'07 detectors, localization, world models, radio, behaviours).
                         This is the reference: every ratio in the table is X / this, measured
                         in the same round of the same run.
    ours_stack_geometric the same with the default geometric vision
    ours_detections      soccer_v0, obs_mode="detections", random actions (8 agents)
    mpe_spread_8         mpe2 simple_spread (v4, or v3 on older mpe2), N=8, its default discrete
                         actions and max_cycles=25
    vmas_football_4v4    vmas.make_env("football", num_envs=1, device="cpu"), 4 blue + 4 red
                         agents, all 8 controlled (ai_red_agents=False), max_steps=500
    vmas_navigation_8    vmas.make_env("navigation", num_envs=1, device="cpu", n_agents=8), max_steps=500
    rsoccer_vss_ma       rsoccer-gym VSSMA-v0: VSS 3v3 (6 robots), 3 controlled blue robots, the
                         yellow ones moved by the env's own noise; 1200-step episodes
    rsoccer_vss          rsoccer-gym VSS-v0: VSS 3v3, 1 controlled robot; 1200-step episodes

Each measurement runs in its own subprocess (one crashing or missing peer is reported as
unavailable with its error, the rest go on), one after another; ``--repeats R`` runs the whole
sequence R times and reports medians (each ratio is taken within its round, then the median),
which keeps ratios meaningful on a busy machine. Torch and BLAS are held to one thread
(OMP_NUM_THREADS=1, torch.set_num_threads(1)) so every env gets one core, as ours uses. The
table also gives agent-steps per second, the simulated time per step (ours 1/30 s, MPE and VMAS
0.1 s, VSS 0.025 s) and the real-time factor (simulated seconds per wall second).

Caveats: episode lengths differ (ours plays the default game, 2 x 600 s = 36,000 steps, so it
never resets within a run; MPE resets every 25 steps, VMAS every 500 (our choice, the scenarios
have no horizon of their own), rSoccer every 1200), the "resets" column counts them in the last
round. VMAS is built to step thousands of envs at once on a GPU; num_envs=1 on a CPU is its worst
case, which is what "single-env speed" asks. rsoccer-gym 1.4's wheel lacks the module with
VSSMAOpp's trained opponent that VSSMA-v0's file imports; VSSMA-v0 itself does not use it, so a
stub stands in for that import (noted in the row's configuration).

How to run
----------
With the project's venv (``.venv/bin/python`` or ``python`` with it active), from anywhere:

    python examples/bench_peers.py                      # everything, table on stdout
    python examples/bench_peers.py --out runs/bench_peers/result.json --repeats 5
    python examples/bench_peers.py --only ours --steps 200            # just soccer_v0, no venv
    python examples/bench_peers.py --list

Why a separate venv
-------------------
The peers must not go into the project's venv: mpe2 pulls pygame-ce, which replaces the pygame
module our renderer uses, rsoccer-gym pulls the old ``gym`` and a protobuf too old for anything
else, and vmas pulls torch. So by default the script creates (or reuses) ``runs/bench_peers/.venv``
next to the repo (``python -m venv``), installs the repo into it (``pip install -e``) with
``mpe2 vmas rsoccer-gym torch==2.13.0`` (exactly that torch: the CPU build; other torch requests
can fetch a multi-GB CUDA build), and re-runs itself inside it to measure. The install is kept
and reused (``--reinstall`` redoes it; the log is ``runs/bench_peers/install.log``). Measuring only
ours (``--only ours``) or ``--no-venv`` uses the current interpreter and creates nothing.

rSoccer's simulator (rc-robosim) has only a source release: building it needs a C++ compiler,
CMake and the ODE library (Debian: ``apt-get install libode-dev``), and its CMake file downloads
pybind11 while building; the script instead installs pybind11 into the venv and points CMake at
it (``FETCHCONTENT_TRY_FIND_PACKAGE_MODE=ALWAYS``). rsoccer-gym 1.4's generated protobuf code
needs ``protobuf<=3.20.3``, and its envs use the old gym API (``reset()`` returns the observation,
``step`` four values, no seeding), so it is seeded through ``random`` and ``numpy.random`` and its
registered episode length is applied by hand. If rSoccer fails to install, the other peers are
still measured and rSoccer's rows say why.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCRIPT = Path(__file__).resolve()
DEFAULT_VENV = ROOT / "runs" / "bench_peers" / ".venv"
RESULT_TAG = "@@bench_peers@@ "
REFERENCE = "ours_stack_pixels"
POOL = 64  # pre-drawn random joint actions, cycled

# What goes into the separate venv (the repo itself is installed editable on top).
CORE_REQUIREMENTS = ["torch==2.13.0", "mpe2", "vmas", "pybind11>=2.10,<3"]
RSOCCER_REQUIREMENTS = ["rsoccer-gym", "protobuf<=3.20.3", "torch==2.13.0"]
RSOCCER_HINT = ("rc-robosim (rSoccer's simulator) is built from source: it needs a C++ compiler, CMake and ODE "
                "(Debian: apt-get install libode-dev); see install.log next to the peers' venv")


def _versions(*dists: str) -> dict[str, str]:
    from importlib import metadata

    out = {}
    for d in dists:
        try:
            out[d] = metadata.version(d)
        except metadata.PackageNotFoundError:
            out[d] = "?"
    return out


def _timed_loop(reset: Callable[[], None], step: Callable[[int], bool], steps: int, warmup: int) -> dict:
    """Warm up, then time ``steps`` steps; ``step(k)`` returns True when the episode has ended."""
    for k in range(warmup):
        if step(k):
            reset()
    resets = 0
    t = time.perf_counter()
    for k in range(steps):
        if step(k):
            reset()
            resets += 1
    seconds = time.perf_counter() - t
    return {"steps_per_s": steps / seconds, "seconds": seconds, "resets": resets}


# ---------------------------------------------------------------------------------------------
# Ours


def _ours_stack(steps: int, warmup: int, seed: int, vision: str | None) -> dict:
    from envs import soccer_v0
    from policies import make

    drivers = make("cmdash")
    kwargs = {"obs_mode": drivers.obs_mode}
    if vision is not None:
        kwargs["vision"] = vision
    env = soccer_v0.parallel_env(**kwargs)
    u = env.unwrapped
    state = {}

    def reset(s: int | None = None) -> None:
        state["obs"], _ = env.reset(seed=s)
        drivers.reset(seed=s)

    def step(_k: int) -> bool:
        obs = state["obs"]
        state["obs"], *_ = env.step({a: drivers.act(a, obs[a]) for a in env.agents})
        return not env.agents

    state["obs"], _ = env.reset(seed=seed)
    drivers.bind({a: u.layout(a) for a in u.possible_agents}, {a: u.action_space(a) for a in u.possible_agents})
    drivers.reset(seed=seed)
    res = _timed_loop(reset, step, steps, warmup)
    res.update(agents=len(u.possible_agents), robots=len(u.possible_agents), dt=float(u.robot.frame_dt),
               config=f"obs_mode={drivers.obs_mode!r}, vision={vision or 'default (geometric)'!r}, "
                      f"8 x policies.make('cmdash'), default game length",
               versions=_versions_ours())
    return res


def _git_commit() -> dict[str, str]:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if out.returncode != 0:
            return {}
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return {"git": out.stdout.strip() + ("+dirty" if dirty else "")}
    except (OSError, subprocess.SubprocessError):
        return {}


def _versions_ours() -> dict[str, str]:
    return {**_versions("cmdash-team", "pymunk", "numba", "numpy"), **_git_commit()}


def bench_ours_stack_pixels(steps: int, warmup: int, seed: int) -> dict:
    return _ours_stack(steps, warmup, seed, "pixels")


def bench_ours_stack_geometric(steps: int, warmup: int, seed: int) -> dict:
    return _ours_stack(steps, warmup, seed, None)


def _random_parallel_loop(env, steps: int, warmup: int, seed: int) -> dict:
    """Time a PettingZoo parallel env stepped with a seeded pool of random joint actions."""
    env.reset(seed=seed)
    for i, a in enumerate(env.possible_agents):
        env.action_space(a).seed(seed + i)
    pool = [{a: env.action_space(a).sample() for a in env.possible_agents} for _ in range(POOL)]

    def step(k: int) -> bool:
        acts = pool[k % POOL]
        env.step({a: acts[a] for a in env.agents})
        return not env.agents

    return _timed_loop(env.reset, step, steps, warmup)


def bench_ours_detections(steps: int, warmup: int, seed: int) -> dict:
    from envs import soccer_v0

    env = soccer_v0.parallel_env(obs_mode="detections")
    u = env.unwrapped
    res = _random_parallel_loop(env, steps, warmup, seed)
    res.update(agents=len(env.possible_agents), robots=len(env.possible_agents), dt=float(u.robot.frame_dt),
               config="obs_mode='detections', random actions, default game length",
               versions=_versions_ours())
    return res


# ---------------------------------------------------------------------------------------------
# PettingZoo MPE (mpe2)


def bench_mpe_spread_8(steps: int, warmup: int, seed: int) -> dict:
    import mpe2

    try:
        from mpe2 import simple_spread_v4 as spread
        name = "simple_spread_v4"
    except ImportError:
        from mpe2 import simple_spread_v3 as spread
        name = "simple_spread_v3"
    env = spread.parallel_env(N=8)
    res = _random_parallel_loop(env, steps, warmup, seed)
    u = env.unwrapped
    space = env.action_space(env.possible_agents[0])
    res.update(agents=len(env.possible_agents), robots=len(env.possible_agents), dt=float(u.world.dt),
               config=f"mpe2.{name}.parallel_env(N=8), {type(space).__name__} actions, "
                      f"max_cycles={getattr(u, 'max_cycles', '?')}",
               versions={"mpe2": getattr(mpe2, "__version__", "?"), **_versions("pettingzoo", "numpy")})
    return res


# ---------------------------------------------------------------------------------------------
# VMAS


def _vmas(steps: int, warmup: int, seed: int, scenario: str, **kwargs) -> dict:
    import torch

    torch.set_num_threads(1)
    import vmas

    max_steps = 500
    env = vmas.make_env(scenario=scenario, num_envs=1, device="cpu", seed=seed, max_steps=max_steps, **kwargs)
    env.reset()
    pool = [[env.get_random_action(a) for a in env.agents] for _ in range(POOL)]

    def step(k: int) -> bool:
        _obs, _rews, dones, _infos = env.step(pool[k % POOL])
        return bool(dones.any())

    res = _timed_loop(env.reset, step, steps, warmup)
    args = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
    res.update(agents=env.n_agents, robots=env.n_agents, dt=float(env.world.dt),
               config=f"vmas.make_env({scenario!r}, num_envs=1, device='cpu', {args}, max_steps={max_steps}), "
                      f"{'continuous' if env.continuous_actions else 'discrete'} actions, torch 1 thread",
               versions=_versions("vmas", "torch", "numpy"))
    return res


def bench_vmas_football_4v4(steps: int, warmup: int, seed: int) -> dict:
    return _vmas(steps, warmup, seed, "football", n_blue_agents=4, n_red_agents=4, ai_red_agents=False)


def bench_vmas_navigation_8(steps: int, warmup: int, seed: int) -> dict:
    return _vmas(steps, warmup, seed, "navigation", n_agents=8)


# ---------------------------------------------------------------------------------------------
# rSoccer


def _stub_rsoccer_opponent(package_dir: Path) -> bool:
    """rsoccer-gym 1.4's wheel lacks ``vss/env_ma/opponent``, which ``vss_gym_ma`` imports at the top for
    VSSMAOpp's trained opponent; VSSMAEnv (VSSMA-v0) never uses it. Stand a stub in for it; True if done."""
    import types

    if (package_dir / "vss" / "env_ma" / "opponent").exists():
        return False

    class DDPGActor:  # pragma: no cover - only VSSMAOpp builds one
        def __init__(self, *args, **kwargs):
            raise RuntimeError("rsoccer-gym's opponent model is not installed (stub from bench_peers.py)")

    pkg = types.ModuleType("rsoccer_gym.vss.env_ma.opponent")
    pkg.__path__ = []
    model = types.ModuleType("rsoccer_gym.vss.env_ma.opponent.model")
    model.DDPGActor = DDPGActor
    pkg.model = model
    sys.modules[pkg.__name__] = pkg
    sys.modules[model.__name__] = model
    return True


def _rsoccer(steps: int, warmup: int, seed: int, env_id: str) -> dict:
    import inspect
    import random

    import numpy as np

    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - only the multi-agent envs' opponents use torch
        pass
    import rsoccer_gym  # registers the envs

    stubbed = _stub_rsoccer_opponent(Path(rsoccer_gym.__file__).parent) if env_id.startswith("VSSMA") else False

    try:
        import gym
        spec = gym.spec(env_id)
    except Exception:  # newer rsoccer-gym registers with gymnasium
        import gymnasium as gym
        spec = gym.spec(env_id)
    random.seed(seed)
    np.random.seed(seed)
    env = gym.make(env_id, disable_env_checker=True).unwrapped  # the episode limit is applied below
    horizon = spec.max_episode_steps
    seedable = "seed" in inspect.signature(env.reset).parameters
    env.action_space.seed(seed)
    pool = [env.action_space.sample() for _ in range(POOL)]
    state = {"t": 0}

    def reset(s: int | None = None) -> None:
        env.reset(seed=s) if seedable else env.reset()
        state["t"] = 0

    def step(k: int) -> bool:
        out = env.step(pool[k % POOL])
        state["t"] += 1
        done = bool(out[2] or out[3]) if len(out) == 5 else bool(out[2])
        return done or (horizon is not None and state["t"] >= horizon)

    reset(seed)
    res = _timed_loop(reset, step, steps, warmup)
    shape = env.action_space.shape
    agents = shape[0] if len(shape) == 2 else 1
    robots = int(env.n_robots_blue + env.n_robots_yellow)
    api = "new (seeded reset)" if seedable else "old gym API, seeded via random/np.random"
    if stubbed:
        api += ", stub for the missing opponent module (used only by VSSMAOpp)"
    res.update(agents=agents, robots=robots, dt=float(env.time_step),
               config=f"gym.make({env_id!r}): {env.n_robots_blue}v{env.n_robots_yellow}, {agents} controlled, "
                      f"episodes of {horizon} steps, {api}",
               versions=_versions("rsoccer-gym", "rc-robosim", "gym", "protobuf", "numpy"))
    return res


def bench_rsoccer_vss_ma(steps: int, warmup: int, seed: int) -> dict:
    return _rsoccer(steps, warmup, seed, "VSSMA-v0")


def bench_rsoccer_vss(steps: int, warmup: int, seed: int) -> dict:
    return _rsoccer(steps, warmup, seed, "VSS-v0")


# ---------------------------------------------------------------------------------------------
# The registry, the subprocess driver, the table


@dataclass(frozen=True)
class Bench:
    id: str
    group: str
    label: str
    fn: Callable[[int, int, int], dict]


BENCHES = [
    Bench("ours_stack_pixels", "ours", "ours (a): whole stack, pixel vision, 8 x cmdash", bench_ours_stack_pixels),
    Bench("ours_stack_geometric", "ours", "ours (b): whole stack, geometric vision, 8 x cmdash",
          bench_ours_stack_geometric),
    Bench("ours_detections", "ours", "ours (c): detections, random actions", bench_ours_detections),
    Bench("mpe_spread_8", "mpe", "PettingZoo MPE simple_spread, N=8", bench_mpe_spread_8),
    Bench("vmas_football_4v4", "vmas", "VMAS football 4v4, num_envs=1", bench_vmas_football_4v4),
    Bench("vmas_navigation_8", "vmas", "VMAS navigation, 8 agents, num_envs=1", bench_vmas_navigation_8),
    Bench("rsoccer_vss_ma", "rsoccer", "rSoccer VSSMA-v0 (VSS 3v3, 3 controlled)", bench_rsoccer_vss_ma),
    Bench("rsoccer_vss", "rsoccer", "rSoccer VSS-v0 (VSS 3v3, 1 controlled)", bench_rsoccer_vss),
]
BY_ID = {b.id: b for b in BENCHES}


def select(only: str | None) -> list[Bench]:
    """Benches named by a comma list of ids or groups (ours, mpe, vmas, rsoccer); all by default."""
    if not only:
        return list(BENCHES)
    keys = [k.strip() for k in only.split(",") if k.strip()]
    unknown = [k for k in keys if k not in BY_ID and k not in {b.group for b in BENCHES}]
    if unknown:
        raise SystemExit(f"unknown --only {unknown}; ids: {list(BY_ID)}; groups: ours, mpe, vmas, rsoccer")
    return [b for b in BENCHES if b.id in keys or b.group in keys]


def run_worker(bench_id: str, steps: int, warmup: int, seed: int) -> None:
    """Inside a subprocess: measure one bench and print its result on a tagged line."""
    res = BY_ID[bench_id].fn(steps, warmup, seed)
    res.update(steps=steps, warmup=warmup, seed=seed)
    sys.stdout.flush()
    print(RESULT_TAG + json.dumps(res), flush=True)


def measure(bench: Bench, steps: int, warmup: int, seed: int, timeout: float, python: str = sys.executable) -> dict:
    """One bench in a fresh subprocess; ``{"ok": False, "error": ...}`` when it fails."""
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               PYGAME_HIDE_SUPPORT_PROMPT="1", SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy",
               PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p))
    cmd = [python, str(SCRIPT), "--worker", bench.id, "--steps", str(steps), "--warmup", str(warmup),
           "--seed", str(seed)]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": f"timed out after {timeout:.0f} s"}
    for line in reversed(out.stdout.splitlines()):
        if line.startswith(RESULT_TAG):
            return {"ok": True, **json.loads(line[len(RESULT_TAG):])}
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    error = lines[-1].strip() if lines else f"exit code {out.returncode}, no output"
    if bench.group == "rsoccer" and ("No module named 'rsoccer_gym'" in error or "robosim" in error):
        error += f" ({RSOCCER_HINT})"
    return {"ok": False, "error": error, "stderr_tail": "\n".join(lines[-15:])}


def run_all(benches: list[Bench], steps: int, warmup: int, seed: int, repeats: int, timeout: float,
            log=sys.stderr) -> list[dict]:
    """Every bench, ``repeats`` rounds in sequence; medians, and ratios to ours (a) within each round."""
    rounds: dict[str, list[dict]] = {b.id: [] for b in benches}
    for r in range(repeats):
        for b in benches:
            print(f"[round {r + 1}/{repeats}] {b.id} ...", file=log, flush=True)
            res = measure(b, steps, warmup, seed, timeout)
            print(f"    {res['steps_per_s']:,.1f} steps/s" if res["ok"] else f"    unavailable: {res['error']}",
                  file=log, flush=True)
            rounds[b.id].append(res)
    ref = rounds.get(REFERENCE)
    results = []
    for b in benches:
        runs = rounds[b.id]
        ok = [x for x in runs if x["ok"]]
        row = {"id": b.id, "group": b.group, "label": b.label, "ok": bool(ok), "rounds": len(runs)}
        if not ok:
            row["error"] = runs[-1]["error"]
            row["stderr_tail"] = runs[-1].get("stderr_tail", "")
            results.append(row)
            continue
        last = ok[-1]
        rates = [x["steps_per_s"] for x in ok]
        sps = statistics.median(rates)
        ratios = []
        if ref is not None:
            ratios = [x["steps_per_s"] / rx["steps_per_s"] for x, rx in zip(runs, ref, strict=True)
                      if x["ok"] and rx["ok"]]
        row.update(steps_per_s=sps, steps_per_s_rounds=rates,
                   ratio_to_ours_a=statistics.median(ratios) if ratios else None,
                   agent_steps_per_s=sps * last["agents"], realtime_factor=sps * last["dt"],
                   agents=last["agents"], robots=last["robots"], dt=last["dt"], resets=last["resets"],
                   steps=last["steps"], warmup=last["warmup"], seed=last["seed"], config=last["config"],
                   versions=last["versions"], failed_rounds=len(runs) - len(ok))
        results.append(row)
    return results


def machine_info() -> dict:
    info = {"platform": platform.platform(), "python": platform.python_version(), "cpus": os.cpu_count(),
            "executable": sys.executable}
    if hasattr(os, "getloadavg"):
        info["loadavg_at_start"] = [round(x, 2) for x in os.getloadavg()]
    return info


def markdown(results: list[dict], meta: dict) -> str:
    """The table: steps/s and, first, each row's ratio to ours (a) measured in the same run."""
    lines = [
        f"Env steps/s, single env, one thread; {meta['steps']} steps after {meta['warmup']} warm-up, seed "
        f"{meta['seed']}, median of {meta['repeats']} round(s); machine: {meta['machine']['cpus']} CPUs, "
        f"load average at start {meta['machine'].get('loadavg_at_start', '?')}.",
        "Ratio = this env's steps/s / ours (a)'s steps/s in the same round (> 1: faster than our whole stack).",
        "",
        "| env | x ours (a) | steps/s | agents (robots) | agent-steps/s | sim s/step | real-time x | resets |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        if not r["ok"]:
            lines.append(f"| {r['label']} | unavailable | | | | | | |")
            continue
        ratio = "n/a" if r["ratio_to_ours_a"] is None else f"{r['ratio_to_ours_a']:.2f}"
        lines.append(f"| {r['label']} | {ratio} | {r['steps_per_s']:,.1f} | {r['agents']} ({r['robots']}) | "
                     f"{r['agent_steps_per_s']:,.0f} | {r['dt']:.4g} | {r['realtime_factor']:,.1f} | {r['resets']} |")
    lines += ["", "Configurations and versions:", ""]
    for r in results:
        if r["ok"]:
            vers = ", ".join(f"{k} {v}" for k, v in r["versions"].items())
            lines.append(f"- {r['label']}: {r['config']}; {vers}")
        else:
            lines.append(f"- {r['label']}: unavailable: {r['error']}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# The separate venv


def _in_venv(venv: Path) -> bool:
    return Path(sys.prefix).resolve() == venv.resolve()


def _pip(vpy: Path, args: list[str], log: Path, env: dict | None = None) -> bool:
    with log.open("a") as f:
        f.write(f"\n$ pip {' '.join(args)}\n")
        f.flush()
        out = subprocess.run([str(vpy), "-m", "pip", *args], stdout=f, stderr=subprocess.STDOUT,
                             env=env or dict(os.environ), cwd=ROOT)
    return out.returncode == 0


def ensure_venv(venv: Path, reinstall: bool = False) -> Path:
    """Create ``venv`` and install the repo and the peers into it, unless already done; its python."""
    vpy = venv / "bin" / "python"
    stamp = venv / ".bench_peers.json"
    want = {"core": CORE_REQUIREMENTS, "rsoccer": RSOCCER_REQUIREMENTS, "root": str(ROOT)}
    if not reinstall and vpy.exists() and stamp.exists():
        have = json.loads(stamp.read_text())
        if {k: have.get(k) for k in want} == want:
            return vpy
    log = venv.parent / "install.log"
    venv.parent.mkdir(parents=True, exist_ok=True)
    log.write_text("")
    if not vpy.exists():
        print(f"creating {venv} ...", file=sys.stderr, flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    print(f"installing the repo and {' '.join(CORE_REQUIREMENTS)} into {venv} (log: {log}) ...",
          file=sys.stderr, flush=True)
    if not _pip(vpy, ["install", "-e", str(ROOT), *CORE_REQUIREMENTS], log):
        raise SystemExit(f"installing into {venv} failed; see {log}")
    # rc-robosim's CMake file fetches pybind11 from the network at build time; find the installed one instead.
    cmake_dir = subprocess.run([str(vpy), "-c", "import pybind11; print(pybind11.get_cmake_dir())"],
                               capture_output=True, text=True).stdout.strip()
    env = dict(os.environ)
    env["CMAKE_ARGS"] = " ".join(x for x in (env.get("CMAKE_ARGS", ""), "-DFETCHCONTENT_TRY_FIND_PACKAGE_MODE=ALWAYS",
                                             f"-Dpybind11_DIR={cmake_dir}") if x)
    print(f"installing {' '.join(RSOCCER_REQUIREMENTS)} (builds rc-robosim) ...", file=sys.stderr, flush=True)
    rsoccer_ok = _pip(vpy, ["install", *RSOCCER_REQUIREMENTS], log, env=env)
    if not rsoccer_ok:
        print(f"rsoccer-gym did not install: {RSOCCER_HINT}; its rows will say unavailable", file=sys.stderr)
    stamp.write_text(json.dumps({**want, "rsoccer_ok": rsoccer_ok}, indent=1))
    return vpy


# ---------------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=2000, help="timed steps per env (default 2000)")
    p.add_argument("--warmup", type=int, default=200, help="untimed steps first (default 200)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=int, default=3, help="rounds of the whole sequence; medians (default 3)")
    p.add_argument("--only", default=None, help="comma list of bench ids or groups: ours, mpe, vmas, rsoccer")
    p.add_argument("--out", default=None, help="also write the results as JSON to this file")
    p.add_argument("--venv", default=str(DEFAULT_VENV), help=f"the peers' venv (default {DEFAULT_VENV})")
    p.add_argument("--no-venv", action="store_true", help="measure with the current interpreter, install nothing")
    p.add_argument("--reinstall", action="store_true", help="redo the venv's install")
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per measurement before it is given up")
    p.add_argument("--list", action="store_true", help="list the bench ids and exit")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)

    if args.worker:
        run_worker(args.worker, args.steps, args.warmup, args.seed)
        return 0
    benches = select(args.only)
    if args.list:
        for b in benches:
            print(f"{b.id:22s} {b.label}")
        return 0
    venv = Path(args.venv)
    needs_peers = any(b.group != "ours" for b in benches)
    if needs_peers and not args.no_venv and not _in_venv(venv):
        if os.environ.get("BENCH_PEERS_REEXEC"):
            raise SystemExit(f"re-ran inside {venv} but sys.prefix is {sys.prefix}")
        vpy = ensure_venv(venv.resolve(), args.reinstall)
        argv = sys.argv[1:] if argv is None else argv
        env = dict(os.environ, BENCH_PEERS_REEXEC="1")
        # Same arguments, the venv made absolute (the last --venv wins), from the same working directory.
        return subprocess.run([str(vpy), str(SCRIPT), *argv, "--venv", str(venv.resolve())], env=env).returncode

    results = run_all(benches, args.steps, args.warmup, args.seed, args.repeats, args.timeout)
    meta = {"steps": args.steps, "warmup": args.warmup, "seed": args.seed, "repeats": args.repeats,
            "reference": REFERENCE, "machine": machine_info(), "date": time.strftime("%Y-%m-%d %H:%M:%S")}
    print(markdown(results, meta))
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({**meta, "results": results}, indent=1))
        print(f"\nwrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
