"""Helpers for rclpy integration tests: real nodes as separate processes, each test graph in
its own ROS_DOMAIN_ID with discovery on the local host, and an in-process probe node that
publishes, subscribes and waits for conditions with a deadline (never a bare sleep)."""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import time
from collections.abc import Callable

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from support import find_executable, ros_env

from los_interfaces_py import shm_cleanup

# Domain ids from LOS_TEST_DOMAIN_BASE (20) up, one per test that asks; 232 is the last one
# Fast DDS can map to ports. tests/test_* smoke tests use 10-19.
LAST_DOMAIN_ID = 232


def domain_id_range(
    base: int, worker: str | None, workers: int, last: int = LAST_DOMAIN_ID
) -> range:
    """This process's domain ids: all of base .. last, or under pytest-xdist (``worker``
    gw<i> of ``workers``) the i-th of ``workers`` equal disjoint slices of it, so that two
    workers' graphs never share a domain."""
    if not worker:
        return range(base, last + 1)
    index, span = int(worker.removeprefix("gw")), (last + 1 - base) // workers
    assert span > 0, f"no domain ids for {workers} workers from {base}"
    return range(base + index * span, base + (index + 1) * span)


_domain_range = domain_id_range(
    int(os.environ.get("LOS_TEST_DOMAIN_BASE", "20")),
    os.environ.get("PYTEST_XDIST_WORKER"),
    int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")),
)
# The suite asks for about 190 ids: one run alone never reuses one; an xdist worker that
# exhausts its slice starts it over (its earlier tests' processes are long gone by then).
_domain_ids = itertools.cycle(_domain_range)


@pytest.fixture(autouse=True)
def no_stale_shared_memory():
    """Each test ends with the Fast DDS shared-memory files of dead processes removed (a node
    killed with SIGKILL leaves them; hundreds of them made later graphs miss their ticks)."""
    shm_cleanup.remove_stale_segments()
    yield
    shm_cleanup.remove_stale_segments()


def next_domain_id() -> int:
    value = next(_domain_ids)
    assert value in _domain_range and value <= LAST_DOMAIN_ID, "ran out of ROS domain ids"
    return value


@pytest.fixture
def domain_id() -> int:
    """A fresh ROS_DOMAIN_ID for this test's graph."""
    return next_domain_id()


@pytest.fixture(scope="module")
def module_domain_id() -> int:
    """A fresh ROS_DOMAIN_ID for a module-scoped fixture's processes."""
    return next_domain_id()


@pytest.fixture(scope="session")
def observer_killed_at_15_s(tmp_path_factory):
    """One lockstep run of 6.4, recorded, whose observer the launcher kills (SIGKILL) at 15 s
    and starts again: (the finished los_graph, result.json, the run folder). test_lockstep
    checks the clock's side of it (restart, capture, no timeout), test_trust the resumed
    tracks; under xdist both are on the worker that runs it (tests/conftest.py)."""
    from graph_runs import run_lockstep

    tmp = tmp_path_factory.mktemp("observer_killed_at_15_s")
    out, result = run_lockstep(
        tmp, next_domain_id(), "6.4", "--kill-observer-at", "15", record=True
    )
    return out, result, tmp / "run"


class NodeProcess:
    """One node started as its own process (``exe --ros-args ...``)."""

    def __init__(
        self, exe: str, ros_args: list[str], domain_id: int, extra_args: list[str] | None = None
    ):
        path = find_executable(exe)
        assert path, f"{exe} is not installed"
        self.cmd = [path, *(extra_args or []), "--ros-args", *ros_args]
        self.proc = subprocess.Popen(
            self.cmd,
            env=ros_env(domain_id),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def stop(self, timeout: float = 10.0) -> tuple[int, str, str]:
        """SIGINT, wait; SIGKILL only if it hangs. Returns (returncode, stdout, stderr)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        return self.proc.returncode, out, err


#: The nodes with publisher allow-lists (allowed_publishers): a test feeds them from its probe.
GATED_NODES = ("observer", "range_sensor", "command_link", "robot_sim")
PROBE_NAME = "test_probe"


@pytest.fixture
def start_node(domain_id):
    """start_node(exe, ros_args) -> NodeProcess; every process is stopped at teardown. A node
    with allow-lists also takes data from the test's probe (``extra_allowed_publishers``),
    unless ``trust_probe=False``."""
    started: list[NodeProcess] = []

    def start(
        exe: str,
        ros_args: list[str],
        extra_args: list[str] | None = None,
        trust_probe: bool = True,
    ) -> NodeProcess:
        own = any(a.startswith("extra_allowed_publishers:=") for a in ros_args)
        if trust_probe and exe in GATED_NODES and not own:
            ros_args = [*ros_args, "-p", f"extra_allowed_publishers:=['{PROBE_NAME}']"]
        node = NodeProcess(exe, ros_args, domain_id, extra_args)
        started.append(node)
        return node

    yield start
    for node in reversed(started):
        node.stop()


class Probe:
    """An rclpy node inside the test process, in the test's own context and domain."""

    def __init__(self, domain_id: int, name: str = PROBE_NAME):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def wait_for(
        self, condition: Callable[[], bool], timeout: float, what: str = "condition"
    ) -> None:
        """Spin until condition() is true; fail the test after ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe(domain_id):
    p = Probe(domain_id)
    yield p
    p.close()


@pytest.fixture
def two_hosts():
    """Two network namespaces joined by a veth pair (``netns.TwoHosts``), removed after the
    test; skipped, with the reason, where they cannot be made (not root)."""
    from netns import NamespaceUnavailable, TwoHosts

    try:
        made = TwoHosts.make()
    except NamespaceUnavailable as why:
        pytest.skip(f"two hosts: {why}")
    try:
        yield made
    finally:
        made.close()
