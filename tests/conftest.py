"""Workspace-wide test settings: DDS discovery never leaves the local host; hypothesis is
derandomized; under pytest-xdist the tests that share a module-scoped fixture stay on one
worker, and every other test goes wherever a worker is free."""

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
sys.path.insert(0, str(Path(__file__).resolve().parent))  # for `import support`

# Hypothesis draws the same examples on every run (no unseeded randomness in CI); set
# HYPOTHESIS_PROFILE=explore to search with fresh random examples.
from hypothesis import settings  # noqa: E402

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


def pytest_runtest_logreport(report) -> None:
    """With LOS_TEST_DURATIONS set (make test), each phase's duration is appended to that file
    (by the main process only, under pytest-xdist too): tests/slowest.py lists the slowest of
    all passes."""
    path = os.environ.get("LOS_TEST_DURATIONS")
    if path and "PYTEST_XDIST_WORKER" not in os.environ:
        with open(path, "a", encoding="utf-8") as out:
            out.write(f"{report.duration:.2f}\t{report.when}\t{report.nodeid}\n")


def pytest_collection_modifyitems(config, items) -> None:
    """Under ``--dist loadgroup``: a test that uses one of the suite's own fixtures of module
    (or wider) scope is in that fixture's group (a module's: the module), so that the fixture
    runs once, on one worker."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        shared = sorted(
            defs[-1].baseid if defs[-1].baseid.endswith(".py") else f"{defs[-1].baseid}::{name}"
            for name, defs in (info.name2fixturedefs.items() if info else ())
            if defs and defs[-1].baseid and defs[-1].scope != "function"
        )
        if shared:
            item.add_marker(pytest.mark.xdist_group(shared[0]))
