"""The ``los_offline_sim`` console entry point, run as a user runs it."""

import json
import subprocess

import pytest
from support import find_executable

EXE = find_executable("los_offline_sim")


@pytest.fixture(autouse=True)
def _installed():
    assert EXE, "los_offline_sim is not on PATH: install the packages (make install)"


def run(*args, cwd):
    return subprocess.run([EXE, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_default_run_prints_the_table_and_writes_a_png(tmp_path):
    out = run(
        "6.2a",
        "--plot",
        str(tmp_path / "traj.png"),
        "--json",
        str(tmp_path / "result.json"),
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "captured" in out.stdout and "yes, at t =" in out.stdout
    png = (tmp_path / "traj.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["captured"] is True and summary["scenario"] == "6.2a"


def test_no_predictor_flag_reaches_the_simulator(tmp_path):
    out = run("6.4", "--no-predictor", "--no-plot", cwd=tmp_path)
    assert "no compensation" in out.stdout
    assert not list(tmp_path.iterdir())  # --no-plot writes nothing


def test_invalid_scenario_exits_2_with_one_line_naming_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nsample_time: -1\n")
    out = run(str(bad), "--no-plot", cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "sample_time" in lines[0]


def test_unknown_scenario_name_exits_2(tmp_path):
    out = run("9.9", "--no-plot", cwd=tmp_path)
    assert out.returncode == 2 and "bundled" in out.stderr


def test_list_shows_every_bundled_scenario(tmp_path):
    out = run("--list", cwd=tmp_path)
    assert out.returncode == 0
    for name in ("6.1cw", "6.1ccw", "6.2a", "6.2b", "6.3a", "6.3b", "6.4"):
        assert name in out.stdout


def test_corrupt_reaches_the_simulator_and_the_table_says_when_the_sensor_was_out(tmp_path):
    """los_offline_sim --corrupt as los_graph --corrupt: the same Corruptor, the health monitor
    of the scenario's default estimator."""
    from support import REDUNDANT_SCENARIO

    from los_interfaces_py import scenario as scenarios
    from los_observer.simulation.offline import simulate
    from los_target_sim.core.corruption import CorruptionSpec

    out = run(
        str(REDUNDANT_SCENARIO),
        "--corrupt",
        "sensor_2:5:25",
        "--no-plot",
        "--json",
        str(tmp_path / "result.json"),
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert "  sensor_2 left out (target)    5.00-34.00 s" in out.stdout
    expected = simulate(
        scenarios.load(REDUNDANT_SCENARIO),
        corruptions={"sensor_2": CorruptionSpec(((5.0, 25.0),), "random")},
    )
    summary = json.loads((tmp_path / "result.json").read_text())
    assert summary["target_rmse"] == pytest.approx(expected.target_rmse, rel=1e-12)


@pytest.mark.parametrize(
    "option, message",
    [
        ("sensor_9:1:2", "--corrupt: no sensor sensor_9 in scenario 6.4"),
        ("sensor_1:1:2:jam", "KIND must be one of offset, random, stale"),
    ],
)
def test_a_bad_corrupt_option_exits_2_naming_it(tmp_path, option, message):
    """(argparse's own errors come after its usage lines, as for every option here)"""
    out = run("6.4", "--corrupt", option, "--no-plot", cwd=tmp_path)
    last = out.stderr.strip().splitlines()[-1]
    assert out.returncode == 2 and last.startswith("los_offline_sim: error: ") and message in last
