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


def test_the_lockstep_graph_split_over_two_hosts_equals_the_offline_simulator(
    two_hosts, domain_id, tmp_path
):
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4",
    }
    log = (tmp_path / "nodes.log").open("w")
    out = dict(env=env, stdout=log, stderr=subprocess.STDOUT)
    a, b = 0, 1
    two_hosts.start(a, *node("target_sim", "los_target_sim", *LOCKSTEP, *GRID), **out)
    for sensor in ("sensor_1", "sensor_2"):
        two_hosts.start(
            a,
            *node("range_sensor", "los_target_sim", "-r", f"__node:={sensor}", *LOCKSTEP, *GRID),
            **out,
        )
    two_hosts.start(b, *node("robot_sim", "los_robot_sim", *LOCKSTEP, *GRID), **out)
    two_hosts.start(b, *node("command_link", "los_robot_sim", *LOCKSTEP), **out)
    two_hosts.start(b, *node("observer", "los_observer", *LOCKSTEP, *GRID), **out)
    clock = find_executable("sim_clock")
    assert clock, "sim_clock is not installed: make install"
    listed = ", ".join(f"'{n}'" for n in NODES)
    two_hosts.start(
        a,
        clock,
        "--ros-args",
        "-p",
        "lockstep:=true",
        "-p",
        "max_rate:=true",
        "-p",
        "step:=0.5",
        "-p",
        f"lockstep_nodes:=[{listed}]",
        **out,
    )
    probe = subprocess.run(
        two_hosts.command(
            b, sys.executable, str(Path(__file__).with_name("truth_probe.py")), "30", "120"
        ),
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    log.close()
    assert probe.returncode == 0, probe.stderr
    seen = json.loads(probe.stdout.strip().splitlines()[-1])
    nodes_log = (tmp_path / "nodes.log").read_text()
    assert seen["clock"] > 30.0, f"the clock stopped at {seen['clock']} s:\n{nodes_log[-3000:]}"
    offline = simulate(scenarios.load("6.4"), with_centralised=False).history
    stamps = np.round(offline.t * 1e9).astype(np.int64)
    graph = {int(k): v for k, v in seen["truth"].items()}
    common = [k for k in range(len(stamps)) if int(stamps[k]) in graph]
    assert len(common) >= 0.9 * len(stamps), (len(common), len(stamps))
    for k in common:
        np.testing.assert_allclose(
            graph[int(stamps[k])], offline.robot_true[k, [0, 2]], atol=1e-9, err_msg=f"t_{k}"
        )
    print(f"{len(common)} of {len(stamps)} samples equal, up to t = {offline.t[-1]:.2f} s")
