"""The project's own hard cases (``scenarios/hard_*.yaml``) and the default estimator on every
bundled scenario: each loads, marks every value, and captures offline with the default
estimator, which no bundled file tunes."""

import subprocess

import numpy as np
import pytest
import yaml
from support import find_executable

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import simulate

OWN = ["hard_long_delay", "hard_unequal_sensors", "hard_zigzag"]
DEFAULT_ONLY_KEYS = ("imm_accel_std", "turn_rate_std", "mode_sojourn", "commanded_accel_std")


def raw(name):
    return yaml.safe_load(scenarios.bundled_path(name).read_text())


def test_the_own_cases_are_listed_apart_from_the_paper_ones():
    assert scenarios.list_own() == OWN
    assert not set(OWN) & set(scenarios.list_bundled())
    assert len(scenarios.list_bundled()) == 7


@pytest.mark.parametrize("name", OWN)
def test_an_own_case_loads_by_name_and_marks_every_value_chosen(name):
    scenario = scenarios.load(name)
    assert scenario.name == name
    assert scenarios.bundled_path(name).name == f"{name}.yaml"
    assert scenarios.load(scenarios.bundled_path(name)) == scenario
    keys = scenarios.leaf_keys(raw(name))
    assert sorted(scenario.provenance) == sorted(keys)
    assert set(scenario.provenance.values()) == {"chosen"}
    e = scenario.estimation
    assert (e.fusion, e.target_model, e.robot_model) == ("matrix", "imm", "commanded")
    assert e.innovation_gate == pytest.approx(scenarios.DEFAULT_INNOVATION_GATE)


def test_the_hard_cases_are_hard_in_the_ways_they_claim():
    zigzag = scenarios.load("hard_zigzag")
    points = np.asarray(zigzag.target.motion.params["points"])
    headings = np.unwrap(np.arctan2(*np.diff(points, axis=0).T[::-1]))
    assert np.ptp(headings) >= np.radians(119)  # 120-degree turns
    sensors = scenarios.load("hard_unequal_sensors")
    periods = [sensors.sensor_period_steps(s) for s in sensors.sensors]
    assert periods == [1, 2, 5]
    for sigma in ("sigma_range", "sigma_bearing"):
        values = [getattr(s, sigma) for s in sensors.sensors]
        assert max(values) >= 10 * min(values)
    delay = scenarios.load("hard_long_delay").delay
    assert delay.steps == 5 and delay.predictor


def test_an_own_case_by_a_name_with_a_path_in_it_is_refused():
    with pytest.raises(scenarios.ScenarioError, match="bundled"):
        scenarios.load("hard_../paper_6_4")


@pytest.mark.parametrize("name", scenarios.list_bundled() + OWN)
def test_every_bundled_scenario_captures_offline_with_the_default_estimator(name):
    scenario = scenarios.load(name).with_default_estimator()
    result = simulate(scenario, run_seed=0)
    assert result.captured, (name, result.miss_distance)


@pytest.mark.parametrize("name", scenarios.list_bundled() + OWN)
def test_no_bundled_file_tunes_the_default_estimator(name):
    """The defaults serve: an own case has no estimation section, and a paper file sets only
    the paper's estimator (which the bags replay), none of the keys that only the default
    estimator reads."""
    estimation = raw(name).get("estimation")
    if name in OWN:
        assert estimation is None
        return
    assert not set(DEFAULT_ONLY_KEYS) & set(estimation)
    e = scenarios.load(name).estimation
    assert (e.fusion, e.target_model, e.robot_model) == ("scalar", "ncv", "ncv")
    assert e.innovation_gate == 0.0


def test_los_offline_sim_lists_and_runs_an_own_case(tmp_path):
    exe = find_executable("los_offline_sim")
    assert exe, "los_offline_sim is not installed: make install"
    listed = subprocess.run([exe, "--list"], capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0
    for name in scenarios.list_bundled() + OWN:
        assert name in listed.stdout
    out = subprocess.run(
        [exe, "hard_zigzag", "--no-plot"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "scenario hard_zigzag" in out.stdout and "yes, at t =" in out.stdout
