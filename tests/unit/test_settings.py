"""The schema (los_interfaces_py/settings.py): one row per setting, from which the scenario
loader, the nodes' parameters, the config objects and docs/parameters.md are derived."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from los_interfaces_py import params
from los_interfaces_py import scenario as sc
from los_interfaces_py.settings import REQUIRED, Setting, SettingError, row, rows

ROOT = Path(__file__).resolve().parents[2]


def test_every_field_of_a_family_has_its_row():
    """Each scenario family's fields (but the nested sections) carry a row; the observer's
    parameters cover every estimation key."""
    sections = {
        "motion",
        "observer",
        "target",
        "robot",
        "sensors",
        "estimation",
        "guidance",
        "delay",
        "provenance",
    }
    for family in (
        sc.Scenario,
        sc.TargetSpec,
        sc.RobotSpec,
        sc.SensorSpec,
        sc.EstimationSpec,
        sc.GuidanceSpec,
        sc.DelaySpec,
    ):
        names = {f.name for f in dataclasses.fields(family)} - sections
        assert names == {r.name for r in rows(family)}, family.__name__
    observer_keys = {path for _, path in params.OBSERVER_FROM_SCENARIO}
    assert {f"estimation.{r.name}" for r in rows(sc.EstimationSpec)} <= observer_keys


def test_one_set_of_defaults_and_the_paper_as_a_preset():
    """A spec built with no arguments has the rows' defaults; the default preset is those rows'
    defaults; the paper's preset differs in every key it sets."""
    spec = sc.EstimationSpec()
    assert all(getattr(spec, r.name) == r.default for r in rows(sc.EstimationSpec))
    assert sc.preset("default") == {
        k: row(sc.EstimationSpec, k).default for k in sc.PRESETS["paper"]
    }
    assert all(sc.preset("paper")[k] != v for k, v in sc.preset("default").items())
    paper = sc.load("6.4").with_estimation(preset="default").with_estimation(preset="paper")
    assert paper.estimation == sc.load("6.4").estimation  # the paper's file is the preset


@pytest.mark.parametrize(
    "setting, value, message",
    [
        (Setting("x", low=0.0, low_open=True), 0.0, "must be > 0, got 0.0"),
        (Setting("x", low=0.0), -1.0, "must be >= 0, got -1.0"),
        (Setting("x", low=0.0, high=1.0, low_open=True, high_open=True), 1.0, "must be in (0, 1)"),
        (Setting("x", kind="int", low=0), -1, "expected an integer >= 0, got -1"),
        (Setting("x", kind="int", low=0, high=10, unit="reports"), 11, "at most 10 reports"),
        (Setting("x", kind="int"), 2.5, "expected an integer, got 2.5"),
        (Setting("x", choices=("a", "b"), kind="str"), "c", "expected one of a, b, got 'c'"),
        (Setting("x", kind="point"), [1.0], "expected [x, y]"),
        (Setting("x"), "2e-3", "expected a number, got '2e-3'"),
        (Setting("x"), math.inf, "must be finite"),
        (Setting("x", kind="floats", low=0.0), [1, -1], "item [1] must be >= 0, got -1.0"),
        (Setting("x", kind="floats"), [], "expected a non-empty list of numbers"),
        (Setting("x", kind="path"), "", "expected a non-empty string"),
    ],
)
def test_a_row_refuses_a_bad_value_naming_the_key(setting, value, message):
    with pytest.raises(SettingError) as error:
        setting.convert("a.key", value)
    assert str(error.value).startswith("a.key: ")
    assert message in str(error.value)


def test_optional_rows_spell_none_as_a_node_value():
    """imm_accel_std: None in a scenario is 0 as a node parameter, and back."""
    r = row(sc.EstimationSpec, "imm_accel_std")
    assert r.optional and r.convert("k", None) is None
    assert r.to_ros(None) == 0.0 and r.from_ros(0.0) is None and r.from_ros(2.0) == 2.0
    assert row(sc.SensorSpec, "position").default is REQUIRED


def test_a_list_of_numbers_is_a_double_array_and_none_an_empty_one():
    """``floats`` (waypoints' speeds): a tuple in the spec, a list of floats as a node
    parameter (declared as a double array), an empty one for none."""
    r = Setting("x", kind="floats", low=0.0, low_open=True, optional=True, default=None)
    assert r.convert("k", [1, 2.5]) == (1.0, 2.5) and r.convert("k", None) is None
    assert r.to_ros((1.0, 2.5)) == [1.0, 2.5] and r.to_ros(None) == [] == r.ros_default()
    assert r.from_ros([1.0, 2.5]) == (1.0, 2.5) and r.from_ros([]) is None
    assert r.problem(r.from_ros([1.0, 0.0])) == "item [1] must be > 0, got 0.0"


@pytest.mark.parametrize(
    "text, value", [("2e-3", 0.002), ("1e12", 1e12), ("1.5E3", 1500.0), ("+4e-1", 0.4)]
)
def test_numbers_as_users_write_them(text, value):
    """YAML 1.1 reads an exponent without a dot as a string; a scenario file reads it as the
    number it is (a quoted one stays a string and is refused)."""
    raw = sc.read_yaml(
        (ROOT / "los_interfaces_py/los_interfaces_py/scenarios/paper_6_4.yaml").read_text()
    )
    raw["sensors"][0]["sigma_bearing"] = sc.read_yaml(f"v: {text}")["v"]
    assert sc.from_mapping(raw).sensors[0].sigma_bearing == value
    raw["sensors"][0]["sigma_bearing"] = sc.read_yaml(f"v: '{text}'")["v"]
    with pytest.raises(sc.ScenarioError, match=r"sensors\[0\]\.sigma_bearing: expected a number"):
        sc.from_mapping(raw)
    assert sc.read_yaml("v: 5")["v"] == 5 and isinstance(sc.read_yaml("v: 5")["v"], int)


def test_a_preset_in_a_scenario_file():
    """estimation: {preset: paper, fusion: matrix}: the preset's values, then the file's."""
    raw = sc.read_yaml(
        (ROOT / "los_interfaces_py/los_interfaces_py/scenarios/hard_zigzag.yaml").read_text()
    )
    raw["estimation"] = {"preset": "paper", "fusion": "matrix"}
    del raw["provenance"]
    estimation = sc.from_mapping(raw).estimation
    assert (estimation.fusion, estimation.target_model, estimation.health_window) == (
        "matrix",
        "ncv",
        0,
    )
    raw["estimation"] = {"preset": "fast"}
    with pytest.raises(
        sc.ScenarioError, match="estimation.preset: expected one of default, paper"
    ):
        sc.from_mapping(raw)
