"""Rules for every test package: Hypothesis without wall-clock checks, and how a parallel run
(pytest-xdist) splits the suite.

Hypothesis: the `opsynth` profile (loaded unless HYPOTHESIS_PROFILE names another) turns off
the per-example deadline and the too-slow health check, both wall-clock limits that fail a
correct test when the machine is busy, derandomizes the examples (the same examples on every run,
so a run passes or fails for its code alone) and keeps no example database in the work tree.

xdist: `make test` runs pytest with `-n 2 --dist loadgroup`. loadgroup sends every test of one
xdist group to the same worker, and the hook below puts each module's tests in one group, so that
a module-scoped fixture (a trained policy, a warm simulator, a Ray instance) is built once and not
once per worker. The browser tests (tests/web) share one session-scoped service, one Chromium
and the procedures they look at across their modules, so all of tests/web is one group. A test
that names its own `xdist_group` keeps it.

Nothing here makes tests depend on each other: every test still runs alone (`pytest path::name`)
and in any order; the groups only decide where shared fixtures are built.
"""

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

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


def group_of(path: Path) -> str:
    """The xdist group of a test file: its folder for SHARED_SESSION, else its module path."""
    relative = path.resolve().relative_to(TESTS)
    if relative.parts[0] in SHARED_SESSION:
        return relative.parts[0]
    return relative.as_posix()


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(group_of(item.path)))
