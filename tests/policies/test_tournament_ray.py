"""The Ray backend plays the same matches as the process backend, with identical results.

Skipped when Ray is not installed (it is the optional ``ray`` extra).
"""

import pytest

from policies.arena.tournament import tournament
from tests.policies.test_tournament import THIS_MODULE, TINY, comparable

ray = pytest.importorskip("ray")


@pytest.fixture
def local_ray():
    # A local Ray of two CPUs for this test only; the tournament reuses it and leaves it running.
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_backend_matches_the_process_backend(tmp_path, local_ray):
    pols = ["still", "random", "chaser"]
    proc = tournament(pols, 1, tmp_path / "proc", workers=1, bootstrap=100, progress=False, **TINY)
    on_ray = tournament(pols, 1, tmp_path / "ray", workers=2, backend="ray", bootstrap=100, progress=False, **TINY)
    assert on_ray.played_now == 6 and not on_ray.errors
    assert comparable(on_ray.records) == comparable(proc.records)
    assert on_ray.standings == proc.standings and on_ray.ratings == proc.ratings


def test_ray_backend_reports_a_crashing_policy(tmp_path, local_ray):
    res = tournament(["still", "crashy"], 1, tmp_path / "c", workers=2, backend="ray", imports=[THIS_MODULE],
                     bootstrap=10, progress=False, **TINY)
    assert len(res.errors) == 2 and all("deliberate failure" in e["error"] for e in res.errors)
