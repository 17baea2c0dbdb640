"""The whole ROS 2 graph free-running (every node its own process, real DDS, sim time at an
accelerated rate that waits for nobody) against the offline simulator on the same scenario
and seeds. In lockstep (the default) the graph equals it exactly: tests/integration/
test_lockstep.py. Free-running is exact only while the machine keeps up, hence the forms below.

Stated tolerances. 6.4 (n = 2, predictor on): when the run is timing-exact (no late command,
no step fused with a missing sensor), capture time within one sample time, target RMSE
within 5 % and the same miss distance (measured: the graph and the offline simulator compute
identical numbers). A run the machine stalled (some commands late) is held to capture within
10 s: how late it ran depends on the load.

6.2a (n = 0): the graph has an inherent one-sample hold (a command computed from t_k data
takes effect at t_{k+1} at the earliest), so it is compared with the
offline simulator at n = 1, no compensation, which models exactly that; a command that misses
its tick by processing time acts one sample later still, so the tolerance is two samples and
the rate x1.5 (at x3 one CI run missed enough ticks to move the capture by 7.5 s). n = 0
leaves the pipeline 67 ms of wall time per sample: when the machine stalls it for longer (a CI
run at x1.5 once saw commands 800 ms old, 4.7 s later capture), the run is not timing-exact
and only the capture itself is held, within 10 s; the robot's max command age tells which.
"""

import json
import subprocess

import pytest
from support import (
    STALLED_CAPTURE_TOLERANCE,
    find_executable,
    ros_env,
    stall_description,
    timing_exact,
)

from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.bag import store
from los_observer.simulation.offline import simulate

pytestmark = pytest.mark.serial  # free-running on wall time (pytest.ini)


def run_graph(tmp_path, domain_id, *args, timeout=240):
    exe = find_executable("los_graph")
    assert exe, "los_graph is not installed"
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [exe, *args, "--run-dir", str(run_dir), "--quiet"],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=tmp_path,
    )
    print(out.stdout)
    result_file = run_dir / "result.json"
    assert result_file.is_file(), out.stdout + out.stderr
    return out, json.loads(result_file.read_text())


def assert_matches_offline(result, offline, time_tolerance, rmse_tolerance=0.05):
    """Capture within time_tolerance; each RMSE within rmse_tolerance (None: not compared)."""
    assert result["captured"] and offline.captured
    assert abs(result["capture_time"] - offline.capture_time) <= time_tolerance + 1e-9
    if rmse_tolerance is None:
        return
    for key, value in offline.target_rmse.items():
        if key in result["target_rmse"]:
            assert result["target_rmse"][key] == pytest.approx(value, rel=rmse_tolerance), key


def test_graph_6_4_with_predictor_reproduces_offline_and_commands_arrive_on_time(
    tmp_path, domain_id
):
    scenario = scenarios.load("6.4")
    out, result = run_graph(tmp_path, domain_id, "6.4", "--rate", "5", "--free-running")
    assert out.returncode == 0, out.stderr
    offline = simulate(scenario)
    link, robot = result["link"], result["robot"]
    print(
        f"graph: capture {result['capture_time']:.3f} s, RMSE {result['target_rmse']}; offline: "
        f"{offline.capture_time:.3f} s, {offline.target_rmse}"
    )
    # The link's measured delays match the configured one (n - 1 samples on the wire).
    assert float(link["configured_delay_ms"]) == pytest.approx(500.0)
    assert float(link["applied_delay_min_ms"]) >= 500.0 - 1e-6
    assert float(link["applied_delay_mean_ms"]) == pytest.approx(500.0, abs=60.0)
    if timing_exact(result):
        # With n = 2 and the predictor, no command arrives after its stamp (timing_exact: none
        # late); most arrive before it and wait, one the machine held back may arrive at its
        # stamp's very instant (on time, seen under load: 47 early of 49): each acts at its
        # stamp's tick (age 0), and the graph computes what the offline simulator computes.
        # An early command still waiting for its stamp when the graph stops is pending, not
        # applied (seen: 50 early, 49 applied, 1 pending).
        early, applied = int(robot["commands_early"]), int(robot["commands_applied"])
        assert 0 < early <= applied + int(robot["commands_pending"])
        assert float(robot["max_command_age_ms"]) == pytest.approx(0.0, abs=1e-6)
        assert int(robot["commands_superseded"]) == 0
        assert_matches_offline(result, offline, scenario.sample_time)
        assert result["miss_distance"] == pytest.approx(offline.miss_distance, abs=1e-6)
    else:
        # A stalled machine is not timing-exact (seen once on CI: 3 of 51 commands late, capture
        # 1.4 s later; the observer stopped for 0.3 s of wall time by hand: 3 late, 6.7 s later).
        # The diagnostics say so and the robot must still capture; how many commands are late
        # depends on the load (a broken link or robot: the lockstep tests, which allow none).
        print(stall_description(result))
        assert_matches_offline(result, offline, STALLED_CAPTURE_TOLERANCE, rmse_tolerance=None)

    # The run was recorded: the report from the bag alone gives the monitor's numbers.
    run_dir = tmp_path / "run"
    bag_info = store.info(run_dir / "bag")
    assert run_info.scenario_from_custom_data(bag_info.custom_data).name == "6.4"
    counts = {t.name: t.count for t in bag_info.topics}
    assert (
        counts["/observer/cmd"] == counts["/robot/cmd"] > 0
        and counts["/target/truth"] >= result["samples"]
    )
    report = json.loads((run_dir / "report.json").read_text())
    assert report["capture_time"] == pytest.approx(result["capture_time"], abs=1e-9)
    assert report["target_rmse"] == pytest.approx(result["target_rmse"], rel=1e-9)
    assert (run_dir / "report.png").stat().st_size > 10_000 and result["bag"][
        "messages"
    ] == bag_info.message_count


def test_graph_6_2a_captures_and_agrees_with_offline(tmp_path, domain_id):
    scenario = scenarios.load("6.2a")
    out, result = run_graph(
        tmp_path, domain_id, "6.2a", "--rate", "1.5", "--no-record", "--free-running"
    )
    assert out.returncode == 0, out.stderr
    assert not (tmp_path / "run" / "bag").exists() and "bag" not in result
    offline = simulate(scenario, delay_steps=1, predictor=False)
    print(
        f"graph: capture {result['capture_time']:.3f} s; "
        f"offline (n = 1 hold): {offline.capture_time:.3f} s; "
        f"offline n = 0: {simulate(scenario).capture_time:.3f} s"
    )
    max_age_ms = float(result["robot"]["max_command_age_ms"])
    # Timing-exact: no command older than the one-sample hold, none superseded (two acting in
    # one sample), no sample fused without a sensor (seen on CI: 2, capture 0.5 s later).
    exact = (
        max_age_ms <= 1e3 * scenario.sample_time + 1e-6
        and result["robot"]["commands_superseded"] == "0"
        and result["observer"]["fused_with_missing_sensor"] == "0"
    )
    print(
        f"robot: {result['robot']['commands_late']} commands late, max age {max_age_ms:.1f} ms"
        + f", {result['robot']['commands_superseded']} superseded, "
        f"{result['observer']['fused_with_missing_sensor']} samples fused with a missing sensor"
        + ("" if exact else ": not timing-exact")
    )
    print(f"graph RMSE {result['target_rmse']}; offline {offline.target_rmse}")
    if exact:
        assert_matches_offline(result, offline, 2 * scenario.sample_time)
    else:  # a stalled run: only the capture is held (the lockstep tests hold the numbers)
        assert_matches_offline(result, offline, STALLED_CAPTURE_TOLERANCE, rmse_tolerance=None)


def test_launcher_rejects_invalid_arguments(tmp_path, domain_id):
    exe = find_executable("los_graph")
    out = subprocess.run([exe, "6.2a", "--rate", "-1"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--rate" in out.stderr
    out = subprocess.run([exe, "no-such-scenario"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "bundled" in out.stderr
