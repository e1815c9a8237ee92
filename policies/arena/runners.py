"""Where tournament matches run: in this process, in a pool of worker processes, or on Ray.

A match is described by a :class:`MatchTask`, a small frozen dataclass of plain values, so it
pickles under every multiprocessing start method (spawn and forkserver included) and ships to Ray
workers unchanged. :func:`run_task` plays it and returns a JSON-friendly record; it never raises
for a failure inside the match (a crashing policy, a bad action), it reports the error in the
record, so one bad match cannot stop a tournament.

Every runner yields records as matches finish, in completion order; the tournament sorts them,
so the order never changes a table. Results do not depend on the runner: a match is a pure
function of its task (seeds included), which is what makes the process and Ray backends agree.

Ray on a cluster: install this project (``pip install 'cmdash-team[ray]'``, the same version) on
every node, start the cluster (``ray start --head`` on one node, ``ray start --address HEAD:6379``
on the others), then run ``cmdash-team tournament ... --backend ray --address HEAD:6379`` (or
``--address auto`` on a node of the cluster). Without ``--address`` a local Ray is started with
``--workers`` CPUs and stopped at the end.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import multiprocessing
import os
import time
import traceback
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BACKENDS = ("process", "ray")
#: Thread-count variables of the numeric libraries, set to 1 in pool workers.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


@dataclass(frozen=True)
class MatchTask:
    """One tournament match.

    Attributes:
        a: First policy of the pair (name, or ``+``-joined names of a mixed team).
        b: Second policy of the pair.
        seed: Env seed.
        side: 0: ``a`` plays red and kicks off; 1: ``b`` plays red and kicks off (colours and
            kick-off swapped).
        env_kwargs: Keyword arguments of the env (JSON-friendly values).
        imports: Modules to import first (they may register extra policies).
        replay_path: Write a replay of the match here, if given.
    """

    a: str
    b: str
    seed: int
    side: int
    env_kwargs: tuple[tuple[str, Any], ...] = ()
    imports: tuple[str, ...] = ()
    replay_path: str | None = None

    @property
    def key(self) -> str:
        """Identity of the match within a tournament (pair, seed, side)."""
        return match_key(self.a, self.b, self.seed, self.side)

    @property
    def red(self) -> str:
        return self.a if self.side == 0 else self.b

    @property
    def blue(self) -> str:
        return self.b if self.side == 0 else self.a


def match_key(a: str, b: str, seed: int, side: int) -> str:
    """The resume key of a match."""
    return f"{a}|{b}|{seed}|{side}"


def team_spec(label: str) -> str | list[str]:
    """A policy label as a team spec: ``"a+b+c+d"`` is a mixed team, one name per robot."""
    return label.split("+") if "+" in label else label


def import_modules(modules: Sequence[str]) -> None:
    """Import ``modules`` (idempotent: Python caches modules)."""
    for m in modules:
        importlib.import_module(m)


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 (first 16 hex digits) of the project's Python sources (``cmdash_team``, ``envs``,
    ``policies``), as this process sees them.

    Match results depend on the code as much as on the seed; records carry this so a table that
    mixes matches of different code versions (a resume after an edit, a cluster node with other
    code) can say so.
    """
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]
    for pkg in ("cmdash_team", "envs", "policies"):
        for f in sorted((root / pkg).rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def run_task(task: MatchTask) -> dict[str, Any]:
    """Play one match; return its record (errors are reported in the record, not raised)."""
    from policies.arena.match import play_match

    t0 = time.perf_counter()
    base = {"key": task.key, "a": task.a, "b": task.b, "seed": task.seed, "side": task.side,
            "red": task.red, "blue": task.blue, "kickoff": "red", "code": code_fingerprint()}
    try:
        import_modules(task.imports)
        res = play_match(team_spec(task.red), team_spec(task.blue), seed=task.seed, kickoff="red",
                         record=task.replay_path, **dict(task.env_kwargs))
    except Exception as exc:  # a crashing policy or bad action must not stop the tournament
        tb = traceback.format_exc(limit=-4)
        return {**base, "error": f"{type(exc).__name__}: {exc}", "traceback": tb,
                "wall_time": round(time.perf_counter() - t0, 3)}
    goals_red, goals_blue = res.score["red"], res.score["blue"]
    goals = {"a": goals_red if task.side == 0 else goals_blue, "b": goals_blue if task.side == 0 else goals_red}
    return {**base, "error": None, "score": res.score, "goals_a": goals["a"], "goals_b": goals["b"],
            "winner": res.winner, "wall_time": res.wall_time, "result": res.to_dict(events=False)}


def _init_worker(imports: tuple[str, ...]) -> None:
    import_modules(imports)


class Runner:
    """Runs tasks and yields their records as they finish."""

    def start(self) -> None:
        """Acquire workers before any match is sent (raises ValueError when that is impossible)."""

    def run(self, tasks: Sequence[MatchTask]) -> Iterator[dict[str, Any]]:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        """Release workers."""


class InlineRunner(Runner):
    """Plays matches one after another in this process (``workers=1``: no start-up cost)."""

    def run(self, tasks: Sequence[MatchTask]) -> Iterator[dict[str, Any]]:
        for t in tasks:
            yield run_task(t)


@dataclass
class ProcessRunner(Runner):
    """A pool of worker processes.

    Attributes:
        workers: Number of processes.
        start_method: ``"spawn"`` (default: safe with threads and on every platform) or
            ``"forkserver"``; ``"fork"`` also works where available.
        imports: Modules each worker imports at start (policy registrations).
    """

    workers: int
    start_method: str = "spawn"
    imports: tuple[str, ...] = ()
    _pool: ProcessPoolExecutor | None = field(default=None, init=False, repr=False)

    def run(self, tasks: Sequence[MatchTask]) -> Iterator[dict[str, Any]]:
        ctx = multiprocessing.get_context(self.start_method)
        # One match per core: keep each worker's numeric libraries to one thread, or W workers
        # with W threads each oversubscribe the cores. Workers inherit the environment when they
        # start, which happens during the submits below; the caller's environment is restored after.
        saved = {k: os.environ.get(k) for k in _THREAD_VARS}
        for k in _THREAD_VARS:
            os.environ.setdefault(k, "1")
        try:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_init_worker,
                                             initargs=(tuple(self.imports),))
            pending: dict[Future, MatchTask] = {self._pool.submit(run_task, t): t for t in tasks}
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = pending.pop(fut)
                    exc = fut.exception()
                    if exc is None:
                        yield fut.result()
                    else:
                        # The worker died (e.g. killed, out of memory) or the task could not be sent.
                        hint = ""
                        if isinstance(exc, BrokenProcessPool):
                            hint = (" (a worker process died; when a script starts the tournament, guard it "
                                    "with `if __name__ == '__main__':` so spawned workers do not rerun it)")
                        yield {"key": task.key, "a": task.a, "b": task.b, "seed": task.seed, "side": task.side,
                               "red": task.red, "blue": task.blue, "kickoff": "red",
                               "error": f"worker failed: {type(exc).__name__}: {exc}{hint}", "wall_time": 0.0}
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            # On an interrupt, matches not yet started are dropped; running ones are abandoned.
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


@dataclass
class RayRunner(Runner):
    """Matches as Ray tasks, one CPU each.

    Attributes:
        workers: CPUs of the local Ray started when ``address`` is None (ignored on a cluster).
        address: Address of a running Ray cluster (``"auto"``, ``"HOST:PORT"``), or None.
        imports: Modules each task imports first (policy registrations).
    """

    workers: int
    address: str | None = None
    imports: tuple[str, ...] = ()
    _started: bool = field(default=False, init=False, repr=False)

    def start(self) -> None:
        ray = require_ray()
        if ray.is_initialized():
            return  # the caller's Ray (a test, a notebook) is used as it is
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if self.address is None:
            kw["num_cpus"] = self.workers
        else:
            kw["address"] = self.address
        try:
            ray.init(**kw)
        except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ... depending on the failure
            where = f"the Ray cluster at {self.address!r}" if self.address else "a local Ray"
            raise ValueError(f"cannot start {where}: {type(exc).__name__}: {exc}") from None
        self._started = True

    def run(self, tasks: Sequence[MatchTask]) -> Iterator[dict[str, Any]]:
        ray = require_ray()
        self.start()
        remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
        pending = {remote.remote(t): t for t in tasks}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        yield ray.get(ref)
                    except Exception as exc:  # a worker crash surfaces here (RayTaskError, WorkerCrashedError)
                        yield {"key": task.key, "a": task.a, "b": task.b, "seed": task.seed, "side": task.side,
                               "red": task.red, "blue": task.blue, "kickoff": "red",
                               "error": f"ray task failed: {type(exc).__name__}: {exc}", "wall_time": 0.0}
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            self.close()

    def close(self) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False


def require_ray() -> Any:
    """The ``ray`` module, or a clear error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install 'cmdash-team[ray]' (or 'ray>=2.9')") from None
    return ray


def make_runner(backend: str, workers: int, address: str | None = None, imports: Sequence[str] = ()) -> Runner:
    """The runner for ``backend`` (``"process"``: inline for one worker, a pool for more)."""
    if backend == "process":
        if workers == 1:
            return InlineRunner()
        return ProcessRunner(workers, imports=tuple(imports))
    if backend == "ray":
        return RayRunner(workers, address, tuple(imports))
    raise ValueError(f"unknown backend {backend!r}; expected one of {BACKENDS}")
