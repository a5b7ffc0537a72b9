"""Rules for every test package: Hypothesis without wall-clock checks, and how a parallel run
(pytest-xdist) splits the suite.

Hypothesis: the `opsynth` profile (loaded unless HYPOTHESIS_PROFILE names another) turns off
the per-example deadline and the too-slow health check, both wall-clock limits that fail a
correct test when the machine is busy, derandomizes the examples (the same examples on every run,
so a run passes or fails for its code alone) and keeps no example database in the work tree.

xdist: `make test` runs pytest with `-n 2 --dist loadgroup --no-loadscope-reorder`. loadgroup
sends every test of one xdist group to the same worker, and the hook below puts each module's
tests in one group, so that a module-scoped fixture (a trained policy, a warm simulator, a Ray
instance) is built once and not once per worker. The browser tests (tests/web) share one
session-scoped service, one Chromium and the procedures they look at across their modules, so
all of tests/web is one group. A test that names its own `xdist_group` keeps it. The longest
groups are handed out first (LONGEST_FIRST), so that none is left to run alone at the end.

Nothing here makes tests depend on each other: every test still runs alone (`pytest path::name`)
and in any order; the groups only decide where shared fixtures are built.

Environment: the service's allowed hosts include TestClient's `testserver`. Threads: one BLAS
and OpenMP thread per process (set before numpy or torch is imported, and
inherited by the servers and workers the tests start). Two xdist workers already fill the two
cores; OpenBLAS's extra threads would only spin against each other (the whole-plant property
tests took 47 s of CPU with the default threads and 19 s with one, on a loaded machine).
Cache: every server, worker and CLI the tests start shares one oracle cache
(OPSYNTH_CACHE_DIR, made by the first process and removed at its end), so an exact problem
that several tests' jobs face (MAL03 at magnitude 1.2 on PC130.SV) is optimised once per run;
tests/agent/test_baselines.py tests the cache itself on folders of its own.
"""

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
# FastAPI's TestClient sends `Host: testserver`; the service answers loopback names only
# unless told otherwise (tests/service/test_exposure.py checks the defaults themselves)
os.environ.setdefault("OPSYNTH_ALLOWED_HOSTS", '["localhost", "127.0.0.1", "::1", "testserver"]')
# made by the first process (xdist's controller); its workers inherit the variable
_OWN_CACHE = "OPSYNTH_CACHE_DIR" not in os.environ
if _OWN_CACHE:
    os.environ["OPSYNTH_CACHE_DIR"] = tempfile.mkdtemp(prefix="opsynth-test-cache-")

settings.register_profile(
    "opsynth",
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "opsynth"))

TESTS = Path(__file__).resolve().parent
# Folders under tests/ whose modules share session-scoped fixtures: one group each.
SHARED_SESSION = ("web",)
# The groups that take longest (each a minute or more of trainings and spawned servers): a
# parallel run starts them first, so that no long group is left to run alone at the end.
LONGEST_FIRST = (
    "web",
    "service/test_pipeline_api.py",
    "service/test_pipeline_training.py",
    "service/test_restart.py",
)


def group_of(path: Path) -> str:
    """The xdist group of a test file: its folder for SHARED_SESSION, else its module path."""
    relative = path.resolve().relative_to(TESTS)
    if relative.parts[0] in SHARED_SESSION:
        return relative.parts[0]
    return relative.as_posix()


def start_rank(item: pytest.Item) -> int:
    """0, 1, ... for the groups in LONGEST_FIRST, then one rank for every other test."""
    group = group_of(item.path)
    return LONGEST_FIRST.index(group) if group in LONGEST_FIRST else len(LONGEST_FIRST)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group_of(item.path)))
    # In an xdist worker (the scheduler hands out groups in this order, given
    # --no-loadscope-reorder): the longest groups first, the rest in collection order.
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items.sort(key=start_rank)


def pytest_unconfigure(config: pytest.Config) -> None:
    if _OWN_CACHE:
        shutil.rmtree(os.environ["OPSYNTH_CACHE_DIR"], ignore_errors=True)
