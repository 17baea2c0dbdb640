"""Node parameters: the per-sensor subtree that the observer and the range_sensor read alike,
the scenario -> parameters -> config round trip, errors naming the full parameter, and the
read-only rule (a set is refused with the reason).

In-process nodes read a real ``--params-file`` (rcl's YAML parser flattens the nested sensor
mappings); each test has its own context and ROS domain (LOS_TEST_DOMAIN_BASE, conftest.py).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.parameter import Parameter
from support import REDUNDANT_SCENARIO

from los_interfaces_py import params, ros_params
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.ros_params import (
    GRID_PARAMETERS,
    SENSOR_PARAMETERS,
    ParameterError,
    declare_parameters,
    declare_sensor,
    declare_sensors,
)
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.node import declare_observer_parameters

NODE_MODULES = [
    "los_target_sim.sim_clock_node",
    "los_target_sim.target_sim_node",
    "los_target_sim.range_sensor_node",
    "los_observer.observer.node",
    "los_robot_sim.command_link_node",
    "los_robot_sim.robot_sim_node",
    "los_interfaces_py.recorder_node",
    "los_interfaces_py.player_node",
]


@pytest.fixture
def nodes(domain_id, tmp_path):
    """nodes(parameters, name) -> an rclpy node named ``name`` that reads ``parameters``
    ({node: {parameter: value}}) from a params file, in this test's own context."""
    made = []

    def make(parameters: dict, name: str):
        path = tmp_path / f"{name}.yaml"
        path.write_text(params.parameters_yaml(parameters))
        context = Context()
        rclpy.init(
            args=["--ros-args", "--params-file", str(path)], context=context, domain_id=domain_id
        )
        node = rclpy.create_node(name, context=context)
        made.append((node, context))
        return node

    yield make
    for node, context in made:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("name", [*scenarios.list_bundled(), str(REDUNDANT_SCENARIO)])
def test_the_observer_and_each_range_sensor_read_the_scenarios_sensors(nodes, name):
    """scenario -> node_parameters -> params file -> declared parameters gives back the scenario's
    SensorSpecs, the same in the observer and in the sensor's own node, and the observer's
    config equals ObserverConfig.from_scenario (one function builds both)."""
    scenario = scenarios.load(name)
    all_params = params.node_parameters(scenario)
    observer = nodes(all_params, params.OBSERVER_NODE)
    p, config = declare_observer_parameters(observer)
    assert config == ObserverConfig.from_scenario(scenario)  # the estimator and its monitor too
    assert p["sensors"] == [s.name for s in scenario.sensors]
    for spec in scenario.sensors:
        sensor_node = nodes(all_params, spec.name)
        ts = declare_parameters(sensor_node, GRID_PARAMETERS)["sample_time"]
        assert declare_sensor(sensor_node, spec.name, ts) == spec
        assert observer.get_parameter(f"{spec.name}.rate").value == spec.rate
    assert set(params.sensor_subtree(scenario.sensors[0])) == {q.name for q in SENSOR_PARAMETERS}


def test_a_rate_of_zero_is_one_report_per_sample(nodes):
    node = nodes({"s": {"sensors": ["s"], "s": {"position": [1.0, 2.0]}}}, "s")
    (spec,) = declare_sensors(node, ["s"], 0.5)
    assert spec == scenarios.SensorSpec("s", (1.0, 2.0), 0.0, 0.0, 2.0, 0)


@pytest.mark.parametrize(
    "observer_params, message",
    [
        ({"sensor_2": {"position": [1.0]}}, "sensor_2.position: must be [x, y]"),
        ({"sensor_1": {"rate": 3.0}}, "sensor_1.rate: the sensor period 1/rate"),
        ({"sensor_1": {"sigma_bearing": -0.1}}, "sensor_1.sigma_bearing:"),
        ({"sensors": ["sensor_1", "sensor_1"]}, "sensors: names must be unique"),
        ({"sensors": ["sensor 1"]}, "sensors: each name must be a node name"),
        ({"sensors": ["max_range"]}, "max_range: a sensor cannot be named after a parameter of "),
        ({"fusion": "best"}, "fusion: must be one of scalar, diagonal, matrix"),
        ({"health_probability": 1.0}, "health_probability: must be in (0, 1)"),
        (
            {"health_probability": 0.99, "health_recovery_probability": 0.999},
            "health_recovery_probability: must be below health_probability",
        ),
    ],
)
def test_an_invalid_sensor_parameter_is_named_in_full(nodes, observer_params, message):
    values = params.observer_parameters(scenarios.load("6.2a"))
    values.update(observer_params)
    node = nodes({"observer": values}, "observer")
    with pytest.raises(ParameterError) as error:
        declare_observer_parameters(node)
    assert str(error.value).startswith(message), error.value


@pytest.mark.parametrize("module", NODE_MODULES)
def test_every_node_parameter_is_read_only(module):
    """Every node reads its parameters once, at start: the rule makes each one read-only."""
    table = importlib.import_module(module).PARAMETERS
    assert table and all(p.read_only and p.descriptor().read_only for p in table)
    assert all(p.read_only for p in SENSOR_PARAMETERS + (ros_params.SENSORS,))


def test_setting_a_parameter_read_at_start_is_refused_with_the_reason(nodes):
    values = params.observer_parameters(scenarios.load("6.4"))
    node = nodes({"observer": values}, "observer")
    declare_observer_parameters(node)
    for name, value in (("delay_steps", 5), ("sensor_1.sigma_range", 2.0), ("sensors", ["x"])):
        (result,) = node.set_parameters([Parameter(name, value=value)])
        assert not result.successful and "read-only" in result.reason and name in result.reason
    assert node.get_parameter("delay_steps").value == 2


def test_ros2_param_set_on_a_running_node_is_refused_and_an_old_flat_name_is_warned_about(
    start_node, probe
):
    """What ``ros2 param set /range_sensor range_sensor.rate 5.0`` does: a call of the node's
    set_parameters service. The flat ``sigma_range`` of the old layout names nothing: a warning."""
    node = start_node("range_sensor", ["-p", "sigma_range:=1.0"])
    client = probe.node.create_client(SetParameters, "/range_sensor/set_parameters")
    probe.wait_for(client.service_is_ready, 20.0, "range_sensor's set_parameters service")
    rate = Parameter("range_sensor.rate", value=5.0).to_parameter_msg()
    request = SetParameters.Request(parameters=[rate])
    future = client.call_async(request)
    probe.wait_for(future.done, 10.0, "the set_parameters answer")
    (result,) = future.result().results
    assert not result.successful
    assert result.reason == "Trying to set a read-only parameter: range_sensor.rate."
    assert node.proc.poll() is None  # still running: a refusal, no failure
    code, _, err = node.stop()
    assert code == 0, err
    assert "ignored, not parameters of this node: sigma_range" in err, err


def test_the_parameter_tables_are_generated_from_the_schema():
    """docs/parameters.md is what the schema gives (regenerate: its first lines say how)."""
    from los_observer.bringup import parameters_doc

    committed = (Path(__file__).resolve().parents[2] / "docs" / "parameters.md").read_text()
    assert committed == parameters_doc.render(), f"regenerate: {parameters_doc.COMMAND}"


def test_a_default_changed_in_the_schema_shows_everywhere(nodes, monkeypatch):
    """One default changed in its row (estimation.turn_rate_std) is the loader's default, the
    generated node parameters', the observer node's declared parameter, its config object's
    and the generated table's."""
    from los_observer.bringup import parameters_doc

    changed = 0.0625
    field = scenarios.EstimationSpec.__dataclass_fields__["turn_rate_std"]
    monkeypatch.setattr(field, "default", changed)
    observer_module = importlib.reload(importlib.import_module("los_observer.observer.node"))
    try:
        raw = scenarios.read_yaml(scenarios.bundled_path("6.4").read_text())
        raw["estimation"].pop("turn_rate_std", None)  # (no bundled file sets it)
        del raw["provenance"]
        loaded = scenarios.from_mapping(raw)
        assert loaded.estimation.turn_rate_std == changed  # the loader
        config = ObserverConfig.from_scenario(loaded)
        assert config.estimation.turn_rate_std == changed  # the config object
        assert params.observer_parameters(loaded)["turn_rate_std"] == changed  # config/*.yaml
        node = nodes({}, "observer")
        _, config = observer_module.declare_observer_parameters(node)
        assert node.get_parameter("turn_rate_std").value == changed  # the declared parameter
        assert "random walk" in node.describe_parameter("turn_rate_std").description
        assert config.estimation.turn_rate_std == changed
        table = importlib.reload(parameters_doc).render()
        assert f"| `turn_rate_std` | float | `{changed!r}` |" in table  # scenario table
        assert f"| `turn_rate_std` | `{changed!r}` |" in table  # the observer's table
    finally:
        monkeypatch.undo()
        importlib.reload(observer_module)
        importlib.reload(parameters_doc)
