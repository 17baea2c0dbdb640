"""The lockstep graph (``los_graph``'s default clock) equals the offline simulator exactly: the
capture time, the miss distance, the LOS deviation and the target RMSE to every digit
``los_graph`` and ``los_offline_sim`` print (and to 1e-9),
whatever the machine does: at ``--rate max``, with two busy loops on the cores, with a node
stopped (SIGSTOP) for 2 s mid-run (6.2a runs only so: the test under load checks all the test
without it would). n = 0 included: a command computed from the sample at t_k
acts from t_k (6.2a captures at the offline 40.90 s; the free-running graph's one-sample hold
gave 41.10 s).

The target RMSE is the launcher monitor's, over the samples t_0 ... t_k of a capture in
(t_k, t_k+1], the offline simulator's steps.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from graph_runs import (
    assert_equals_offline,
    finish,
    graph_command,
    node_pid,
    read_result,
    run_lockstep,
)
from support import find_executable, ros_env

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import simulate

DATA = Path(__file__).resolve().parents[1] / "data"
THREE_SENSORS = DATA / "three_sensors_rates.yaml"
PAPER = ["6.1ccw", "6.1cw", "6.2a", "6.2b", "6.3a", "6.3b", "6.4"]
# A test not about processes runs each group's nodes in one group_host (fewer processes to
# start; lockstep is exact either way): 6.4 and 6.2a at max rate, under load, killed and
# restarted, and the trust tests keep one process per node.
GROUP_HOST = ("--processes", "group")


def test_lockstep_at_max_rate_equals_the_offline_simulator_and_its_bag(tmp_path, domain_id):
    """6.4, recorded (6.2a at max rate: under load, below)."""
    out, result = run_lockstep(tmp_path, domain_id, "6.4", record=True)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenarios.load("6.4"))
    # the observer's diagnostics carry the track-loss counts (none: the paper's filters)
    assert (result["observer"]["track_resets"], result["observer"]["track_resets_by_filter"]) == (
        "0",
        "none",
    )
    from los_interfaces_py.bag import store

    # the bag's report gives the same numbers, no command lost
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert report["capture_time"] == result["capture_time"]
    assert report["target_rmse"] == pytest.approx(result["target_rmse"], rel=1e-12)
    counts = {t.name: t.count for t in store.info(tmp_path / "run" / "bag").topics}
    assert counts["/observer/cmd"] == counts["/robot/cmd"] > 0  # the drain released all
    print(f"achieved rate x{float(result['clock']['achieved_rate_factor']):.2f}")


@pytest.mark.parametrize("name", [s for s in PAPER if s not in ("6.4", "6.2a")])
def test_every_paper_scenario_is_exact_in_lockstep(tmp_path, domain_id, name):
    out, result = run_lockstep(tmp_path, domain_id, name, *GROUP_HOST)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenarios.load(name))


def test_three_sensors_at_different_rates_are_exact_in_lockstep(tmp_path, domain_id):
    out, result = run_lockstep(tmp_path, domain_id, str(THREE_SENSORS), *GROUP_HOST)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenarios.load(str(THREE_SENSORS)))


def test_a_generated_scenario_is_exact_in_lockstep(tmp_path, domain_id):
    """A file of ``los_scenario generate`` (mixed, seed 7, file 4: three unequal sensors at
    different rates, no estimation section, so the default estimator), as a user would run
    it. The robot passes close to a range-poor sensor, so the converted update near a
    sensor is part of what is compared."""
    made = subprocess.run(
        [
            find_executable("los_scenario") or "los_scenario",
            "generate",
            "mixed",
            "--seed",
            "7",
            "--count",
            "5",
            "--out",
            "fam",
        ],
        env=ros_env(domain_id),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert made.returncode == 0, made.stderr
    path = tmp_path / "fam" / "mixed_7_4.yaml"
    scenario = scenarios.load(str(path))
    far = simulate(scenario.with_estimation(converted_within=0.0), with_centralised=False)
    assert far.robot_rmse != simulate(scenario, with_centralised=False).robot_rmse
    out, result = run_lockstep(tmp_path, domain_id, str(path), *GROUP_HOST)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenario)


def test_two_groups_under_one_lockstep_clock_are_each_exact(tmp_path, domain_id):
    out, result = run_lockstep(tmp_path, domain_id, "6.4", "--groups", "2", *GROUP_HOST)
    assert out.returncode == 0, out.stderr
    for group in ("g1", "g2"):
        assert_equals_offline(
            {**result["group_results"][group], "lockstep": True}, scenarios.load("6.4")
        )


# --------------------------------------------------------------------------- under load
def wait_until(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


def busy_loops(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def sim_time_probe(probe) -> dict:
    """The latest /clock time [s] the probe has seen, in ``seen["t"]``."""
    from rosgraph_msgs.msg import Clock

    seen = {"t": -1.0}

    def on_clock(msg) -> None:
        seen["t"] = msg.clock.sec + msg.clock.nanosec * 1e-9

    probe.node.create_subscription(Clock, "/clock", on_clock, 10)
    return seen


@pytest.mark.serial  # it loads both cores itself and times a 2 s stop (pytest.ini)
@pytest.mark.parametrize("name", ["6.4", "6.2a"])
def test_lockstep_is_exact_with_busy_cores_and_a_node_stopped_for_2_s(
    tmp_path, domain_id, probe, name
):
    run_dir = tmp_path / "run"
    seen = sim_time_probe(probe)
    loops = busy_loops(2)
    try:
        graph = subprocess.Popen(
            graph_command(run_dir, name, "--rate", "max", "--no-record"),
            env=ros_env(domain_id),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
        )
        probe.wait_for(lambda: seen["t"] >= 10.0, 180.0, "sim time 10 s")
        pid = node_pid(graph.pid, "observer")
        assert pid is not None
        os.kill(pid, signal.SIGSTOP)  # the fault: the observer stopped for 2 s of wall time
        try:
            # The probe sees /clock late (it takes no part): let what was in flight arrive,
            # then the time must stand still for the rest of the stop.
            settled, until = time.monotonic() + 0.5, time.monotonic() + 2.0
            probe.wait_for(lambda: time.monotonic() >= settled, 2.0, "the stop's first 0.5 s")
            stopped_at = seen["t"]
            probe.wait_for(lambda: time.monotonic() >= until, 3.0, "the stop's end")
            held = seen["t"] - stopped_at
        finally:
            os.kill(pid, signal.SIGCONT)
        out, err = finish(graph, 400)
    finally:
        for loop in loops:
            loop.kill()
            loop.wait()
    print(out)
    print(f"sim time advanced {held:.3f} s in the last 1.5 s of the observer's stop")
    assert held == 0.0  # the clock waited for it
    assert graph.returncode == 0, err
    result = read_result(run_dir, out + err)
    assert_equals_offline(result, scenarios.load(name))
    if name == "6.2a":  # n = 0: each command acts at its own sample, as offline
        assert f"{result['capture_time']:.2f}" == "40.90"
        assert result["robot"]["max_command_age_ms"] == "0.000"
    # The clock named the node that held it and for how long.
    held = [
        line for line in (run_dir / "sim_clock.log").read_text().splitlines() if "held at" in line
    ]
    assert any("/observer (" in line for line in held), held


# --------------------------------------------------------------------------- restart, leave
def test_lockstep_observer_killed_at_15_s_and_restarted_captures_within_2_s(
    observer_killed_at_15_s,
):
    out, result, _ = observer_killed_at_15_s  # recorded: test_trust reads the bag
    assert out.returncode == 0, out.stderr
    offline = simulate(scenarios.load("6.4"), with_centralised=False)
    print(f"graph {result['capture_time']:.2f} s, uninterrupted {offline.capture_time:.2f} s")
    # the monitors hold the clock at 15 s until the kill (session.hold_faults): exact
    assert result["faults"]["observer_killed_at"] == 15.0
    assert result["captured"]
    assert abs(result["capture_time"] - offline.capture_time) <= 2.0
    assert "/observer:1" in result["clock"]["restarts"]
    assert result["robot"]["command_timeouts"] == "0"  # the clock waited for the new observer


def test_a_node_killed_for_good_ends_the_lockstep_run_with_status_3_and_one_line(
    tmp_path, domain_id
):
    run_dir = tmp_path / "run"
    graph = subprocess.Popen(
        graph_command(run_dir, "6.4", "--rate", "2", "--no-record"),
        env=ros_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    wait_until(
        lambda: (
            (run_dir / "sim_clock.log").exists()
            and "starting" in (run_dir / "sim_clock.log").read_text()
        ),
        120.0,
        "the clock's start",
    )
    pid = node_pid(graph.pid, "sensor_2")
    assert pid is not None
    os.kill(pid, signal.SIGKILL)
    out, err = finish(graph, 120)
    lines = [line for line in err.splitlines() if line.startswith("los_graph: error:")]
    assert graph.returncode == 3, err
    assert len(lines) == 1 and "sensor_2" in lines[0], err


def test_a_node_started_by_hand_joins_by_parameter_and_its_leaving_ends_the_clock(
    start_node, probe
):
    """``ros2 run``-style: target_sim with ``lockstep:=true`` joins a lockstep sim_clock; the
    clock publishes every sample's time and waits for it; when the node leaves the graph for
    good the clock ends after lockstep_timeout with exit status 3 and one line naming it."""
    from nav_msgs.msg import Odometry

    stamps: list[int] = []
    probe.node.create_subscription(
        Odometry,
        "/target/truth",
        lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        50,
    )
    common = ["-p", "use_sim_time:=true", "-p", "sample_time:=0.5", "-p", "time_origin:=0.0"]
    target = start_node("target_sim", [*common, "-p", "lockstep:=true"])
    clock = start_node(
        "sim_clock",
        [
            "-p",
            "lockstep:=true",
            "-p",
            "max_rate:=true",
            "-p",
            "step:=0.5",
            "-p",
            "lockstep_timeout:=2.0",
            "-p",
            "lockstep_nodes:=['/target_sim']",
            "-p",
            "wait_for_subscribers:=2",
        ],
    )
    probe.wait_for(lambda: len(stamps) >= 20, 60.0, "20 truths from the joined target_sim")
    # Every sample in order (the probe takes no part: it may have matched after the first ones).
    assert all(b - a == 500_000_000 for a, b in zip(stamps[:20], stamps[1:20])), stamps[:20]
    code, _, _ = target.stop()  # leaves the graph (SIGINT) without a left report
    assert code == 0
    clock.proc.wait(timeout=30)
    code, _, err = clock.stop()
    lines = [line for line in err.splitlines() if line.startswith("sim_clock: ")]  # not logs
    assert code == 3, err
    assert len(lines) == 1 and lines[0].startswith("sim_clock: lockstep: /target_sim left"), err
    assert "held the clock at" in lines[0]


def test_faults_keep_their_meaning_in_lockstep(tmp_path, domain_id):
    """A silent sensor still reports its steps (the clock goes on, the samples are fused
    without it after the fusion timeout); a dropped command is taken and never sent, so
    nothing awaits it; a jittered one is released at its own deadline."""
    out, result = run_lockstep(
        tmp_path,
        domain_id,
        "6.4",
        "--silence",
        "sensor_2:5:10",
        "--drop",
        "0.2",
        "--jitter",
        "0.5",
        "--link-seed",
        "3",
        *GROUP_HOST,
    )
    assert out.returncode == 0, out.stderr
    assert result["sensors"]["sensor_2"]["silenced"] == "10"
    assert result["observer"]["fused_with_missing_sensor"] == "10"
    link = result["link"]
    assert int(link["dropped"]) > 0 and int(link["pending"]) <= 3
    assert int(link["received"]) == int(link["released"]) + int(link["dropped"]) + int(
        link["pending"]
    )
