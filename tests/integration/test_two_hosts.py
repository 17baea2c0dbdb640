"""The graph on two hosts (issue 22, item 1), by hand as docs/usage.md's "Lockstep by hand"
says, split over two network namespaces (``netns.TwoHosts``): target_sim, both range sensors
and sim_clock on one; robot_sim, command_link and the observer on the other. Discovery by
SUBNET multicast over the veth pair, DDS over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``:
the namespaces share /dev/shm, real hosts share no memory). In lockstep the robot's path,
which closes the loop through every node and both hosts, equals the offline simulator's at
every sample to 1e-9."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import find_executable

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import simulate

REPO = Path(__file__).resolve().parents[2]
CONFIG = "{}/config/paper_6_4.yaml"
LOCKSTEP = ["-p", "use_sim_time:=true", "-p", "lockstep:=true"]
GRID = ["-p", "time_origin:=0.0"]
NODES = ["/robot_sim", "/target_sim", "/sensor_1", "/sensor_2", "/observer", "/command_link"]


def node(exe: str, package: str, *extra: str) -> list[str]:
    path = find_executable(exe)
    assert path, f"{exe} is not installed: make install"
    return [path, "--ros-args", "--params-file", str(REPO / CONFIG.format(package)), *extra]


def start_split_graph(hosts, env: dict[str, str], log, lockstep: bool) -> None:
    """6.4's nodes by hand: target_sim, the sensors and sim_clock on host 0, robot_sim,
    command_link and the observer on host 1; in lockstep at max rate, else free-running at 5 x
    real time (not a test yet: split so, the robot first came within the capture radius at
    27.0 s against the offline 24.0 s; target_sim took its first tick 0.9 s of wall time after
    the clock, holding for 6 matched /clock subscriptions, had started)."""
    out = dict(env=env, stdout=log, stderr=subprocess.STDOUT)
    sync = LOCKSTEP if lockstep else ["-p", "use_sim_time:=true"]
    hosts.start(0, *node("target_sim", "los_target_sim", *sync, *GRID), **out)
    for sensor in ("sensor_1", "sensor_2"):
        hosts.start(
            0,
            *node("range_sensor", "los_target_sim", "-r", f"__node:={sensor}", *sync, *GRID),
            **out,
        )
    hosts.start(1, *node("robot_sim", "los_robot_sim", *sync, *GRID), **out)
    hosts.start(1, *node("command_link", "los_robot_sim", *sync), **out)
    hosts.start(1, *node("observer", "los_observer", *sync, *GRID), **out)


def start_clock(hosts, out: dict, lockstep: bool) -> None:
    """sim_clock on host 0 (started last, as by hand)."""
    clock = find_executable("sim_clock")
    assert clock, "sim_clock is not installed: make install"
    listed = ", ".join(f"'{n}'" for n in NODES)
    pace = (
        [
            "-p",
            "lockstep:=true",
            "-p",
            "max_rate:=true",
            "-p",
            "step:=0.5",
            "-p",
            f"lockstep_nodes:=[{listed}]",
        ]
        if lockstep
        # free-running, the clock waits for every node's /clock subscription (discovery
        # across hosts takes a second or two: started at once, the time would run ahead)
        else ["-p", "rate_factor:=5.0", "-p", f"wait_for_subscribers:={len(NODES)}"]
    )
    hosts.start(0, clock, "--ros-args", *pace, **out)


def run_split_graph(hosts, domain_id: int, tmp_path: Path, lockstep: bool) -> dict:
    """Start the split graph and read the truths on host 1 until t = 30 s."""
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }
    with (tmp_path / "nodes.log").open("w") as log:
        start_split_graph(hosts, env, log, lockstep)
        probe = hosts.start(
            1,
            sys.executable,
            str(Path(__file__).with_name("truth_probe.py")),
            "30",
            "120",
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert probe.stdout.readline().strip() == "READY"
        start_clock(hosts, dict(env=env, stdout=log, stderr=subprocess.STDOUT), lockstep)
        stdout, stderr = probe.communicate(timeout=180)
    assert probe.returncode == 0, stderr
    seen = json.loads(stdout.strip().splitlines()[-1])
    nodes_log = (tmp_path / "nodes.log").read_text()
    assert seen["clock"] > 30.0, f"the clock stopped at {seen['clock']} s:\n{nodes_log[-3000:]}"
    return {key: {int(k): v for k, v in seen[key].items()} for key in ("robot", "target")}


@pytest.mark.serial  # eight processes at once: never beside another graph
def test_the_lockstep_graph_split_over_two_hosts_equals_the_offline_simulator(
    two_hosts, domain_id, tmp_path
):
    graph = run_split_graph(two_hosts, domain_id, tmp_path, lockstep=True)["robot"]
    offline = simulate(scenarios.load("6.4"), with_centralised=False).history
    stamps = np.round(offline.t * 1e9).astype(np.int64)
    common = [k for k in range(len(stamps)) if int(stamps[k]) in graph]
    assert len(common) >= 0.9 * len(stamps), (len(common), len(stamps))
    for k in common:
        np.testing.assert_allclose(
            graph[int(stamps[k])], offline.robot_true[k, [0, 2]], atol=1e-9, err_msg=f"t_{k}"
        )
    print(f"{len(common)} of {len(stamps)} samples equal, up to t = {offline.t[-1]:.2f} s")
