"""Running ``los_graph`` from a test: the command, the run's result, a lockstep run at
``--rate max`` and its comparison with the offline simulator (the lockstep and trust tests)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest
from support import find_executable, ros_env

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import simulate


def graph_command(run_dir: Path, *args: str) -> list[str]:
    exe = find_executable("los_graph")
    assert exe, "los_graph is not installed"
    return [exe, *args, "--run-dir", str(run_dir), "--quiet"]


def read_result(run_dir: Path, out: str) -> dict:
    result_file = run_dir / "result.json"
    assert result_file.is_file(), out
    return json.loads(result_file.read_text())


def run_lockstep(
    tmp_path: Path, domain_id: int, scenario: str, *args: str, record=False, timeout=300
):
    run_dir = tmp_path / "run"
    extra = [] if record else ["--no-record"]
    graph = subprocess.Popen(
        graph_command(run_dir, scenario, "--rate", "max", *args, *extra),
        env=ros_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    out, err = finish(graph, timeout)
    print(out)
    return subprocess.CompletedProcess(graph.args, graph.returncode, out, err), read_result(
        run_dir, out + err
    )


def finish(graph: subprocess.Popen, timeout: float) -> tuple[str, str]:
    """The launcher's output once it ends; after ``timeout`` it is interrupted (SIGINT: it
    stops its nodes) and the test fails, leaving no node process behind."""
    try:
        return graph.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        nodes = child_pids(graph.pid)
        graph.send_signal(signal.SIGINT)
        try:
            out, err = graph.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            graph.kill()
            out, err = graph.communicate()
        for pid in nodes:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        pytest.fail(f"los_graph did not end within {timeout} s:\n{out}\n{err}")


def printed(capture, miss, rms, peak, rmse: dict) -> dict:
    """The numbers as los_graph and los_offline_sim print them."""
    return {
        "capture": f"{capture:.2f}",
        "miss": f"{miss:.3f}",
        "los": f"{rms:.3f} / {peak:.3f}",
        **{f"rmse {k}": f"{v:.3f}" for k, v in sorted(rmse.items())},
    }


def assert_equals_offline(result: dict, scenario: scenarios.Scenario) -> None:
    offline = simulate(scenario, with_centralised=False)
    assert result["captured"] and offline.captured, result.get("failure")
    graph = printed(
        result["capture_time"],
        result["miss_distance"],
        result["los_deviation_rms"],
        result["los_deviation_max"],
        result["target_rmse"],
    )
    reference = printed(
        offline.capture_time,
        offline.miss_distance,
        offline.los_deviation_rms,
        offline.los_deviation_max,
        offline.target_rmse,
    )
    print(f"graph   {graph}\noffline {reference}")
    assert graph == reference
    assert result["capture_time"] == pytest.approx(offline.capture_time, abs=1e-9)
    assert result["miss_distance"] == pytest.approx(offline.miss_distance, abs=1e-9)
    assert result["los_deviation_rms"] == pytest.approx(offline.los_deviation_rms, abs=1e-9)
    assert result["los_deviation_max"] == pytest.approx(offline.los_deviation_max, abs=1e-9)
    for key, value in result["target_rmse"].items():
        assert value == pytest.approx(offline.target_rmse[key], abs=1e-9), key
    robot, observer = result["robot"], result["observer"]
    assert robot["commands_late"] == "0" and robot["commands_superseded"] == "0"
    assert observer["fused_with_missing_sensor"] == "0"
    assert result["lockstep"] or result["clock"]["mode"] == "lockstep"


def child_pids(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc/<pid>/task/*/children)."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return out + [g for c in out for g in child_pids(c)]


def node_pid(launcher_pid: int, node: str) -> int | None:
    for pid in child_pids(launcher_pid):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"__node:={node}".encode() in cmdline:
            return pid
    return None
