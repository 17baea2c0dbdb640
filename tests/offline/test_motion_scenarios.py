"""Scenario files with the new target motions (tests/data): waypoints with a speed per leg, a
stop and max_accel, and a recorded trajectory from a CSV file next to its scenario. Each loads,
runs offline and the robot captures; los_offline_sim runs the trajectory file from another
folder; a run's stored scenario text names the CSV by its absolute path."""

import subprocess
from pathlib import Path

import pytest
import yaml
from support import find_executable

from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import simulate
from los_target_sim.core.motion import TrajectoryMotion, WaypointMotion, make_motion

REPO_DATA = Path(__file__).resolve().parents[1] / "data"
FILES = {"waypoint_legs": WaypointMotion, "recorded_track": TrajectoryMotion}


@pytest.mark.parametrize("name", sorted(FILES))
def test_a_scenario_with_a_new_motion_loads_and_the_robot_captures(name):
    scenario = scenarios.load(REPO_DATA / f"{name}.yaml")
    assert isinstance(make_motion(scenario.target.motion), FILES[name])
    result = simulate(scenario, run_seed=0)
    assert result.captured, result.miss_distance


def test_los_offline_sim_runs_a_trajectory_file_from_another_folder(tmp_path):
    exe = find_executable("los_offline_sim")
    assert exe, "los_offline_sim is not on PATH: install the packages (make install)"
    out = subprocess.run(
        [exe, str(REPO_DATA / "recorded_track.yaml"), "--no-plot"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "yes, at t =" in out.stdout


def test_the_stored_scenario_text_names_the_trajectory_file_absolutely(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = run_info.scenario_text(REPO_DATA / "recorded_track.yaml")
    assert yaml.safe_load(text)["target"]["motion"]["file"] == str(
        REPO_DATA / "recorded_track.csv"
    )
    assert scenarios.from_mapping(yaml.safe_load(text)) == scenarios.load(
        REPO_DATA / "recorded_track.yaml"
    )
