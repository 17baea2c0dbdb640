"""Sweeps on a cluster across two hosts (issue 22, item 3): a dask scheduler in one network
namespace and its workers in the other (``netns.TwoHosts``), ``los_sweep --scheduler`` run on
the scheduler's host gives the same numbers, bit for bit, as ``--serial``; with a worker
killed during the sweep dask runs its tasks again elsewhere, and the numbers are still the
same. Where namespaces cannot be made (not root), the tests skip with the reason."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from netns import TwoHosts
from support import find_executable

# The cluster's processes and the serial sweep load both cores: never beside another graph.
pytestmark = pytest.mark.serial
PORT = 8786
SWEEP = ["6.4", "--estimator", "file", "default", "--first-seed", "5"]
EXE = find_executable("los_sweep")


def dask_exe() -> str:
    exe = find_executable("dask")
    assert exe, "dask is not installed: make install"
    return exe


def start_cluster(hosts: TwoHosts, workers: int) -> tuple[str, list[subprocess.Popen]]:
    """A scheduler on host 0 and ``workers`` single-threaded workers (no nanny: a killed one
    stays dead) on host 1; returns the scheduler's address once every worker has joined."""
    address = f"tcp://{hosts.addresses[0]}:{PORT}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    hosts.start(
        0,
        dask_exe(),
        "scheduler",
        "--host",
        hosts.addresses[0],
        "--port",
        str(PORT),
        "--no-dashboard",
        **quiet,
    )
    started = [
        hosts.start(
            1,
            dask_exe(),
            "worker",
            address,
            "--host",
            hosts.addresses[1],
            "--nthreads",
            "1",
            "--no-nanny",
            "--no-dashboard",
            "--name",
            f"w{i}",
            **quiet,
        )
        for i in range(workers)
    ]
    wait = (
        "from distributed import Client; "
        f"c = Client('{address}', timeout=60); c.wait_for_workers({workers}, timeout=60); "
        "print(sorted(w['host'] for w in c.scheduler_info()['workers'].values()))"
    )
    joined = subprocess.run(
        hosts.command(0, sys.executable, "-c", wait), capture_output=True, text=True, timeout=120
    )
    assert joined.returncode == 0, joined.stderr
    assert joined.stdout.strip() == str([hosts.addresses[1]] * workers)
    return address, started


def per_run(path) -> list:
    return [(c["case"], c["per_run"]) for c in json.loads(path.read_text())["cases"]]


def sweep_argv(runs: int, out, *where: str) -> list[str]:
    """los_sweep of SWEEP's cases on ``runs`` seeds in chunks of 2, every run to ``out``."""
    return [EXE, *SWEEP, "--runs", str(runs), "--chunk", "2", *where, "--json", str(out)]


def serial_sweep(tmp_path, runs: int) -> list:
    out = tmp_path / "serial.json"
    done = subprocess.run(
        sweep_argv(runs, out, "--serial", "--quiet"), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return per_run(out)


def test_a_sweep_on_a_scheduler_across_two_hosts_equals_the_serial_one(two_hosts, tmp_path):
    hosts = two_hosts
    address, _ = start_cluster(hosts, workers=2)
    out = tmp_path / "cluster.json"
    done = subprocess.run(
        hosts.command(0, *sweep_argv(7, out, "--scheduler", address, "--quiet")),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert f"on the dask scheduler {address}: 2 worker processes" in done.stdout
    assert per_run(out) == serial_sweep(tmp_path, 7)


def test_a_worker_killed_during_the_sweep_leaves_the_numbers_unchanged(two_hosts, tmp_path):
    """Worker w0 is SIGKILLed once the first chunk is done; the scheduler gives its tasks to
    w1 and the sweep completes with every run as the serial sweep has it."""
    hosts = two_hosts
    address, workers = start_cluster(hosts, workers=2)
    out = tmp_path / "cluster.json"
    sweep = subprocess.Popen(
        hosts.command(0, *sweep_argv(24, out, "--scheduler", address)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    watchdog = threading.Timer(300, sweep.kill)  # a hung sweep ends the reads below
    watchdog.start()
    first = sweep.stderr.readline()
    assert "chunk 1/" in first, first
    os.killpg(workers[0].pid, signal.SIGKILL)
    killed = time.monotonic()
    workers[0].wait(timeout=30)
    later = []  # the progress lines, with when they were read
    for line in sweep.stderr:
        later.append((time.monotonic() - killed, line))
    sweep.wait(timeout=60)
    watchdog.cancel()
    assert sweep.returncode == 0, "".join(line for _, line in later)
    done_lines = [line for line in [first, *(line for _, line in later)] if " done (" in line]
    assert len(done_lines) == 2 * 12  # every chunk of the 2 cases, once
    # chunks finished well after the kill (not lines already in the pipe): the sweep went on
    # on the one worker left
    assert any(delay > 0.3 and " done (" in line for delay, line in later)
    assert per_run(out) == serial_sweep(tmp_path, 24)
