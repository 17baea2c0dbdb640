"""``los_graph --groups 2``: two independent groups of the scenario's nodes in one graph, each
in its own namespace (/g1, /g2), with one sim_clock and one recorder.

Stated expectations. Both groups run the same scenario with the same seeds in lockstep (one
clock for both), so each equals the offline simulator (6.4, n = 2 with the predictor: the
capture time and the fused RMSE to 1e-9) and the other group, whatever the load of 14 node
processes on 2 cores. Every data topic of a group is published under
its namespace and none in the root namespace; each group's diagnostics (on /g<i>/diagnostics)
reach its monitor, so the result has the robot's and the link's counters per group; the bag
holds both groups' topics. The launcher's per-process CPU figures cover every process.
"""

import json
import subprocess

import pytest
from support import find_executable, ros_env

from los_interfaces_py import scenario as scenarios
from los_interfaces_py.bag import store
from los_observer.simulation.offline import simulate

GROUP_TOPICS = [
    "target/truth",
    "robot/truth",
    "sensor_1/detections",
    "sensor_2/detections",
    "observer/target",
    "observer/robot",
    "observer/sensor_1/target",
    "observer/sensor_2/target",
    "observer/target_predicted",
    "observer/cmd",
    "robot/cmd",
    "diagnostics",
]


def run_groups(tmp_path, domain_id, groups: int, *extra: str, timeout: float = 300):
    """``los_graph 6.4 --groups K --rate max`` to its end: (its stdout, result.json, run dir)."""
    exe = find_executable("los_graph")
    assert exe, "los_graph is not installed"
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [exe, "6.4", "--groups", str(groups), "--rate", "max", *extra]
        + ["--run-dir", str(run_dir), "--quiet"],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=tmp_path,
    )
    print(out.stdout)
    assert (run_dir / "result.json").is_file(), out.stdout + out.stderr
    result = json.loads((run_dir / "result.json").read_text())
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout, result, run_dir


def test_two_groups_capture_each_in_its_namespace(tmp_path, domain_id):
    _, result, run_dir = run_groups(tmp_path, domain_id, 2)
    assert result["groups"] == 2 and set(result["group_results"]) == {"g1", "g2"}

    scenario = scenarios.load("6.4")
    offline = simulate(scenario)
    for name, group in result["group_results"].items():
        assert group["captured"], name
        print(f"{name}: capture {group['capture_time']:.2f} s; offline {offline.capture_time:.2f}")
        assert group["robot"]["commands_late"] == "0", name
        assert group["capture_time"] == pytest.approx(offline.capture_time, abs=1e-9), name
        assert group["target_rmse"]["fused"] == pytest.approx(
            offline.target_rmse["fused"], abs=1e-9
        ), name
        # The group's own diagnostics reached its monitor: its robot and its link, not the other's.
        assert int(group["robot"]["commands_applied"]) > 0, name
        assert group["link"]["input_topic"] == f"/{name}/observer/cmd", name
        assert group["link"]["output_topic"] == f"/{name}/robot/cmd", name
    g1, g2 = result["group_results"]["g1"], result["group_results"]["g2"]
    assert g1["capture_time"] == g2["capture_time"] and g1["target_rmse"] == g2["target_rmse"]

    # Every group topic in its namespace, none in the root namespace: the bag saw them all.
    topics = {t.name: t.count for t in store.info(run_dir / "bag").topics}
    for topic in GROUP_TOPICS:
        assert f"/g1/{topic}" in topics and f"/g2/{topic}" in topics, topic
        if topic != "diagnostics":
            assert f"/{topic}" not in topics, topic
            assert topics[f"/g1/{topic}"] > 0 and topics[f"/g2/{topic}"] > 0, topic
    assert "/clock" in topics
    assert result["bag"]["messages"] == sum(topics.values())

    # CPU per process: every node of both groups, sim_clock, the recorder and the launcher.
    processes = result["processes"]
    for name in (
        "g1/observer",
        "g2/observer",
        "g1/robot_sim",
        "g2/command_link",
        "sim_clock",
        "recorder",
        "los_graph",
    ):
        assert processes[name]["cpu_seconds"] > 0, name
        assert processes[name]["run_cpu_seconds"] >= 0, name
    assert result["run_wall_seconds"] > 0


def test_eight_groups_run_one_process_each_and_all_capture(tmp_path, domain_id):
    """K = 8 is 51 DDS participants with one process per node, past the 32 that LOCALHOST
    discovery joins; los_graph then starts one group_host per group (with sim_clock, 9
    processes). Still in lockstep, every group equals the offline simulator, and each group's
    nodes are separate nodes in its namespace (each logs under its own name)."""
    stdout, result, run_dir = run_groups(tmp_path, domain_id, 8, "--no-record", timeout=600)
    assert "8 groups, 9 processes, lockstep" in stdout
    hosts = [f"g{i}/group_host" for i in range(1, 9)]
    assert sorted(result["processes"]) == sorted([*hosts, "sim_clock", "los_graph"])
    offline = simulate(scenarios.load("6.4"))
    for name, group in result["group_results"].items():
        assert group["captured"], name
        assert group["capture_time"] == pytest.approx(offline.capture_time, abs=1e-9), name
        assert group["target_rmse"]["fused"] == pytest.approx(
            offline.target_rmse["fused"], abs=1e-9
        ), name
        assert group["robot"]["commands_late"] == "0", name
        assert group["link"]["input_topic"] == f"/{name}/observer/cmd", name
        assert int(group["observer"]["samples_fused"]) > 0, name
    assert len(result["group_results"]) == 8
    for host in hosts:  # one log per host, each of its six nodes logging under its own name
        log = (run_dir / f"{host.replace('/', '_')}.log").read_text()
        ns = host.split("/")[0]
        for node in ["robot_sim", "target_sim", "sensor_1", "sensor_2", "observer"]:
            assert f"[{ns}.{node}]" in log, (host, node)
        assert "Traceback" not in log, log
