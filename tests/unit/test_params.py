"""Scenario -> node parameters, and the generated config/ files."""

from pathlib import Path

import pytest
import yaml

from los_interfaces_py import params
from los_interfaces_py import scenario as scenarios

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", scenarios.list_bundled())
def test_config_files_are_generated_from_the_scenario_files(name):
    """Edit a scenario, then run `python -m los_interfaces_py.params .` to refresh config/."""
    for package, text in params.config_files(scenarios.load(name)).items():
        path = ROOT / package / "config" / params.config_file_name(name)
        assert path.read_text() == text, f"{path} is stale"


def test_node_parameters_carry_the_scenario_values():
    scenario = scenarios.load("6.4")
    p = params.node_parameters(scenario)
    assert set(p) == {
        "target_sim",
        "sensor_1",
        "sensor_2",
        "observer",
        "command_link",
        "robot_sim",
    }
    assert p["observer"]["delay_steps"] == 2
    assert p["observer"]["sensors"] == ["sensor_1", "sensor_2"]
    assert p["sensor_2"]["sensor_2"]["sigma_bearing"] == scenario.sensors[1].sigma_bearing
    assert p["target_sim"]["motion_type"] == "time_varying_heading"
    # n = 2: one sample on the wire, one the robot's sample-and-hold.
    assert p["command_link"]["delay"] == pytest.approx(scenario.sample_time)
    loaded = yaml.safe_load(params.parameters_yaml(p))
    assert loaded["robot_sim"]["ros__parameters"]["speed"] == scenario.robot.speed


def test_waypoints_travel_flattened():
    raw = yaml.safe_load(scenarios.bundled_path("6.2a").read_text())
    raw["target"]["motion"] = {
        "type": "waypoints",
        "points": [[160, 160], [100, 200], [0, 250]],
        "speed": 4.0,
    }
    raw["provenance"] = {}
    p = params.target_parameters(scenarios.from_mapping(raw))
    assert p["points"] == [160.0, 160.0, 100.0, 200.0, 0.0, 250.0]


def test_observer_parameters_carry_the_estimator():
    """The node runs the scenario's estimator: the paper's on the paper's files, the default
    estimator's settings otherwise (a node that fell back to its own defaults would run another)."""
    paper = params.observer_parameters(scenarios.load("6.4"))
    assert (
        paper["fusion"],
        paper["target_model"],
        paper["robot_model"],
        paper["innovation_gate"],
    ) == ("scalar", "ncv", "ncv", 0.0)
    default = params.observer_parameters(scenarios.load("6.4").with_default_estimator())
    assert (default["fusion"], default["target_model"], default["robot_model"]) == (
        "matrix",
        "imm",
        "commanded",
    )
    assert set(params.ESTIMATOR_KEYS) <= set(default)
