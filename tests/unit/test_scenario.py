"""Unit tests for los_interfaces_py.scenario and the bundled paper scenario files."""

import copy
import math
import re

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from los_interfaces_py import scenario as sc
from los_interfaces_py.scenario import ScenarioError, from_mapping, leaf_keys, list_bundled, load

BUNDLED = ["6.1ccw", "6.1cw", "6.2a", "6.2b", "6.3a", "6.3b", "6.4"]


def raw_of(name):
    """A fresh, mutable raw mapping of a bundled scenario file."""
    return yaml.safe_load(sc.bundled_path(name).read_text())


def assert_names_key(error, key):
    """The ScenarioError message names ``key`` as a whole dotted key."""
    message = str(error.value)
    pattern = rf"(?<![\w.\]]){re.escape(key)}(?![\w\[])"
    assert re.search(pattern, message), f"{key!r} not named in {message!r}"


def get_dotted(scenario, dotted):
    value = scenario
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


# --------------------------------------------------------------------------- bundled files
def test_list_bundled_gives_the_seven_paper_examples():
    """list_bundled() names exactly the seven shipped examples."""
    assert sorted(list_bundled()) == sorted(BUNDLED)
    assert len(list_bundled()) == 7


@pytest.mark.parametrize("name", BUNDLED)
def test_every_bundled_scenario_loads(name):
    """Each bundled example loads by name, carries its own name and positive timing."""
    scenario = load(name)
    assert isinstance(scenario, sc.Scenario)
    assert scenario.name == name
    assert scenario.sample_time > 0 and scenario.duration > scenario.sample_time
    assert scenario.steps == int(round(scenario.duration / scenario.sample_time))
    assert len(scenario.sensors) >= 1


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_loads_by_path_equal_to_by_name(name):
    """load(path) and load(name) give the same scenario."""
    assert load(sc.bundled_path(name)) == load(name)
    assert load(str(sc.bundled_path(name))) == load(name)


@pytest.mark.parametrize("name", BUNDLED)
def test_bundled_provenance_marks_every_leaf_key(name):
    """Every leaf key of the raw file is in provenance (and nothing else), each paper or chosen."""
    raw = raw_of(name)
    provenance = raw["provenance"]
    assert set(leaf_keys(raw)) == set(provenance)
    assert set(provenance.values()) <= {"paper", "chosen"}
    assert dict(load(name).provenance) == provenance


def test_leaf_keys_dotted_skips_provenance_and_treats_lists_as_leaves():
    """leaf_keys flattens nested mappings to dotted keys; lists are leaves; provenance skipped."""
    raw = {
        "a": 1,
        "b": {"c": [1, 2], "d": {"e": None}},
        "s": [{"x": 1}],
        "provenance": {"a": "paper"},
    }
    assert sorted(leaf_keys(raw)) == ["a", "b.c", "b.d.e", "s"]


PAPER_VALUES = [
    # (scenario, dotted attribute on the loaded Scenario, provenance key, value from EQUATIONS.md)
    ("6.1cw", "observer", "observer.position", (-5.0, -5.0)),
    ("6.1cw", "robot.start", "robot.start", (0.0, 0.0)),
    ("6.1cw", "robot.speed", "robot.speed", -2.55),
    ("6.1cw", "target.motion.type", "target.motion.type", "circle"),
    ("6.1ccw", "observer", "observer.position", (-5.0, -5.0)),
    ("6.1ccw", "robot.start", "robot.start", (0.0, 0.0)),
    ("6.1ccw", "robot.speed", "robot.speed", -2.55),
    ("6.1ccw", "target.motion.type", "target.motion.type", "circle"),
    ("6.2a", "target.motion.start_position", "target.motion.start", (160.0, 160.0)),
    ("6.2a", "robot.start", "robot.start", (0.0, 0.0)),
    ("6.2a", "observer", "observer.position", (-10.0, -10.0)),
    ("6.2a", "robot.speed", "robot.speed", 8.0),
    ("6.2a", "target.motion.speed", "target.motion.speed", 4.0),
    ("6.2b", "target.motion.start_position", "target.motion.start", (310.0, -189.0)),
    ("6.2b", "robot.start", "robot.start", (0.0, 0.0)),
    ("6.2b", "observer", "observer.position", (0.0, 0.0)),
    ("6.2b", "robot.speed", "robot.speed", -9.0),
    ("6.2b", "target.motion.speed", "target.motion.speed", 6.0),
    ("6.3a", "robot.speed", "robot.speed", 10.31),
    ("6.3a", "target.motion.speed", "target.motion.speed", 1.56),
    ("6.3b", "robot.speed", "robot.speed", -10.3),
    ("6.3b", "target.motion.speed", "target.motion.speed", 1.52),
    ("6.4", "delay.steps", "delay.steps", 2),
]


@pytest.mark.parametrize("name, attribute, provenance_key, expected", PAPER_VALUES)
def test_paper_values_match_equations_table_and_are_marked_paper(
    name, attribute, provenance_key, expected
):
    """Values the paper gives (EQUATIONS.md, Section 6 table) are in the file and marked paper."""
    scenario = load(name)
    value = get_dotted(scenario, attribute)
    if isinstance(expected, tuple):
        assert tuple(value) == pytest.approx(expected)
    else:
        assert (
            value == pytest.approx(expected) if isinstance(expected, float) else value == expected
        )
    assert scenario.provenance[provenance_key] == "paper"


@pytest.mark.parametrize("name", ["6.1cw", "6.1ccw"])
def test_6_1_circle_starts_at_paper_target_start(name):
    """6.1: the circle's start_position (centre + radius at initial_phase) is the paper's (50, 50)."""
    start = load(name).target.motion.start_position
    assert start == pytest.approx((50.0, 50.0), abs=1e-9)


def test_6_1_clockwise_and_counter_clockwise_variants():
    """6.1cw runs the circle clockwise, 6.1ccw counter-clockwise; both marked paper."""
    cw, ccw = load("6.1cw"), load("6.1ccw")
    assert cw.target.motion.params["clockwise"] is True
    assert ccw.target.motion.params["clockwise"] is False
    assert cw.provenance["target.motion.clockwise"] == "paper"
    assert ccw.provenance["target.motion.clockwise"] == "paper"


@pytest.mark.parametrize(
    "name, key",
    [
        ("6.1cw", "target.motion.speed"),  # v_T not given for 6.1
        ("6.1ccw", "target.motion.speed"),
        ("6.3a", "observer.position"),
        ("6.3a", "robot.start"),
        ("6.3a", "target.motion.start"),
        ("6.3b", "observer.position"),
        ("6.3b", "robot.start"),
        ("6.3b", "target.motion.start"),
        ("6.4", "robot.speed"),
        ("6.4", "target.motion.speed"),
        ("6.4", "observer.position"),
        ("6.2a", "sample_time"),
        ("6.2a", "target.motion.amplitude"),
        ("6.2a", "sensors"),
    ],
)
def test_values_the_paper_leaves_open_are_marked_chosen(name, key):
    """What EQUATIONS.md lists as 'not given' (or never stated, e.g. T_s) is marked chosen."""
    assert load(name).provenance[key] == "chosen"


@pytest.mark.parametrize(
    "name, sign",
    [("6.1cw", -1), ("6.1ccw", -1), ("6.2a", 1), ("6.2b", -1), ("6.3a", 1), ("6.3b", -1)],
)
def test_bundled_speed_signs_and_assumption_3_1(name, sign):
    """Law (12) examples have v_R > 0, law (26) examples v_R < 0; all satisfy |v_R| > v_T > 0."""
    scenario = load(name)
    assert math.copysign(1.0, scenario.robot.speed) == sign
    assert abs(scenario.robot.speed) > scenario.target.motion.speed > 0


# --------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    "path, key",
    [
        ((), "sample_tme"),
        (("sensors", 1), "sigma_rnage"),
        (("target", "motion"), "radiuss"),
        (("robot",), "sped"),
        (("estimation",), "initial_velocity"),
        (("delay",), "step"),
    ],
)
def test_unknown_key_is_rejected_naming_the_dotted_key(path, key):
    """A misspelt key anywhere raises ScenarioError naming its dotted path."""
    raw = raw_of("6.1cw")
    node = raw
    for part in path:
        node = node[part]
    node[key] = 1.0
    dotted = ".".join(f"[{p}]" if isinstance(p, int) else p for p in path + (key,)).replace(
        ".[", "["
    )
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, dotted)


def test_unknown_key_dotted_names_hand_checked():
    """The dotted names built above are the documented spelling (sensors[1].sigma_rnage)."""
    raw = raw_of("6.1cw")
    raw["sensors"][1]["sigma_rnage"] = 1.0
    with pytest.raises(ScenarioError, match=re.escape("sensors[1].sigma_rnage")):
        from_mapping(raw)
    raw = raw_of("6.1cw")
    raw["target"]["motion"]["radiuss"] = 1.0
    with pytest.raises(ScenarioError, match=re.escape("target.motion.radiuss")):
        from_mapping(raw)


@pytest.mark.parametrize("speed", [4.0, -4.0, 3.0, -1.0, 0.0])
def test_robot_not_faster_than_target_is_rejected(speed):
    """|v_R| <= v_T (6.2a has v_T = 4) violates Assumption 3.1: error names robot.speed."""
    raw = raw_of("6.2a")
    raw["robot"]["speed"] = speed
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "robot.speed")


def test_robot_just_faster_than_target_is_accepted():
    """|v_R| slightly above v_T is fine, with either sign."""
    for speed in (4.01, -4.01):
        raw = raw_of("6.2a")
        raw["robot"]["speed"] = speed
        assert from_mapping(raw).robot.speed == speed


@pytest.mark.parametrize("value", [0.0, 0, -0.1, -1])
def test_non_positive_sample_time_is_rejected(value):
    """sample_time 0 or negative raises ScenarioError naming sample_time."""
    raw = raw_of("6.2a")
    raw["sample_time"] = value
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "sample_time")


@pytest.mark.parametrize("key", ["sigma_range", "sigma_bearing"])
def test_negative_sensor_sigma_is_rejected(key):
    """A negative noise std raises ScenarioError naming sensors[0].<key>."""
    raw = raw_of("6.3a")
    raw["sensors"][0][key] = -0.5
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, f"sensors[0].{key}")


@pytest.mark.parametrize(
    "name, path",
    [
        ("6.2a", ("capture_radius",)),
        ("6.2a", ("robot", "speed")),
        ("6.2a", ("robot", "start")),
        ("6.2a", ("observer", "position")),
        ("6.2a", ("target", "motion", "start")),
        ("6.1cw", ("target", "motion", "radius")),
        ("6.2a", ("sensors", 1, "position")),
        ("6.2a", ("sensors", 0, "sigma_bearing")),
    ],
)
def test_missing_required_key_is_rejected(name, path):
    """Removing a required key raises ScenarioError naming it."""
    raw = raw_of(name)
    node = raw
    for part in path[:-1]:
        node = node[part]
    del node[path[-1]]
    raw["provenance"] = None  # provenance may not name a removed key; that is a separate check
    dotted = ".".join(f"[{p}]" if isinstance(p, int) else p for p in path).replace(".[", "[")
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, dotted)
    assert "missing" in str(error.value)


def test_missing_motion_type_is_rejected():
    """target.motion without type raises naming target.motion.type."""
    raw = raw_of("6.2a")
    del raw["target"]["motion"]["type"]
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "target.motion.type")


def test_optional_sections_take_defaults():
    """estimation, guidance, delay and provenance may be left out; the defaults apply."""
    raw = raw_of("6.2a")
    for key in ("estimation", "guidance", "delay", "provenance", "description"):
        del raw[key]
    for sensor in raw["sensors"]:
        del sensor["seed"]
        del sensor["name"]
    scenario = from_mapping(raw)
    assert scenario.delay == sc.DelaySpec(steps=0, predictor=True)
    assert scenario.guidance == sc.GuidanceSpec(source="fused", correction_gain=0.0)
    assert scenario.estimation.initial_velocity_std == 10.0
    assert [s.name for s in scenario.sensors] == ["sensor_1", "sensor_2"]
    assert [s.seed for s in scenario.sensors] == [1, 2]
    assert all(s.rate == pytest.approx(1.0 / scenario.sample_time) for s in scenario.sensors)
    assert dict(scenario.provenance) == {}


@pytest.mark.parametrize(
    "name, path, value",
    [
        ("6.2a", ("sample_time",), True),  # a bool is not a number
        ("6.2a", ("duration",), "300"),  # a string is not a number
        ("6.2a", ("robot", "speed"), math.nan),  # non-finite
        ("6.2a", ("observer", "position"), [1.0, 2.0, 3.0]),  # a point has two coordinates
        ("6.2a", ("robot", "start"), [0.0]),
        ("6.1cw", ("target", "motion", "clockwise"), "yes"),  # must be a real bool
        ("6.1cw", ("target", "motion", "clockwise"), 1),
        ("6.2a", ("delay", "steps"), 2.0),  # must be an integer
        ("6.2a", ("delay", "steps"), -1),
        ("6.2a", ("guidance", "source"), "magic"),
        ("6.2a", ("sensors", 0, "seed"), -3),
        ("6.2a", ("name",), ""),
    ],
)
def test_wrongly_typed_value_is_rejected(name, path, value):
    """Values of the wrong type or out of range raise ScenarioError naming the key."""
    raw = raw_of(name)
    node = raw
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    dotted = ".".join(f"[{p}]" if isinstance(p, int) else p for p in path).replace(".[", "[")
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, dotted)


def test_robot_farther_than_target_is_rejected():
    """A robot starting farther from the observer than the target raises naming robot.start."""
    raw = raw_of("6.2a")
    raw["robot"]["start"] = [400.0, 400.0]
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "robot.start")


@pytest.mark.parametrize("index, rate", [(0, 3.0), (1, 3.0), (1, 20.0), (0, 7.0)])
def test_sensor_rate_not_whole_multiple_of_sample_time_is_rejected(index, rate):
    """With T_s = 0.1 s, periods 1/3 s, 1/7 s or 0.05 s are not whole multiples: error names sensors[i].rate."""
    raw = raw_of("6.2a")
    raw["sensors"][index]["rate"] = rate
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, f"sensors[{index}].rate")


@pytest.mark.parametrize("rate, steps", [(10.0, 1), (5.0, 2), (2.5, 4), (1.0, 10)])
def test_sensor_rate_whole_multiple_gives_period_steps(rate, steps):
    """A rate whose period is k sample times is accepted and reports every k steps."""
    raw = raw_of("6.2a")
    raw["sensors"][1]["rate"] = rate
    scenario = from_mapping(raw)
    assert scenario.sensor_period_steps(scenario.sensors[1]) == steps


def test_provenance_with_bad_origin_or_unknown_key_is_rejected():
    """Provenance values must be paper/chosen, and its keys must name keys of the scenario."""
    raw = raw_of("6.2a")
    raw["provenance"]["robot.speed"] = "guessed"
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "provenance.robot.speed")
    raw = raw_of("6.2a")
    raw["provenance"]["robot.max_turn_rate"] = "chosen"
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "provenance.robot.max_turn_rate")


def test_error_message_names_the_source():
    """from_mapping prefixes the message with the source it was given."""
    raw = raw_of("6.2a")
    raw["sample_time"] = -1.0
    with pytest.raises(ScenarioError, match=r"^scenario my-source: "):
        from_mapping(raw, source="my-source")


def test_scenario_error_is_a_value_error():
    """ScenarioError subclasses ValueError, so callers may catch either."""
    assert issubclass(ScenarioError, ValueError)


# --------------------------------------------------------------------------- files
def test_invalid_yaml_file_raises_scenario_error(tmp_path):
    """A file that is not valid YAML raises ScenarioError, not a yaml exception."""
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\nsample_time: {\n")
    with pytest.raises(ScenarioError) as error:
        load(path)
    assert not isinstance(error.value, yaml.YAMLError)
    assert "YAML" in str(error.value)


def test_yaml_that_is_not_a_mapping_raises_scenario_error(tmp_path):
    """A YAML list or an empty file is rejected with ScenarioError."""
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError):
        load(listing)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ScenarioError) as error:
        load(empty)
    assert_names_key(error, "name")


def test_load_of_modified_copy_by_path(tmp_path):
    """load() of a user file path reads that file, and its errors name the file."""
    raw = raw_of("6.2a")
    raw["name"] = "mine"
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert load(path).name == "mine"
    raw["duration"] = 0
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ScenarioError) as error:
        load(path)
    assert str(path) in str(error.value)
    assert_names_key(error, "duration")


@pytest.mark.parametrize("name", ["6.9", "no-such-scenario", "paper_6_2a", ""])
def test_load_unknown_name_raises_scenario_error(name):
    """An unknown bundled name (not a file either) raises ScenarioError."""
    with pytest.raises(ScenarioError):
        load(name)


def test_non_utf8_file_raises_scenario_error(tmp_path):
    """A binary / non-UTF-8 file is an invalid scenario file: ScenarioError."""
    path = tmp_path / "binary.yaml"
    path.write_bytes(b"\xff\xfe\x00name: x\n")
    with pytest.raises(ScenarioError):
        load(path)


def test_huge_integer_value_raises_scenario_error():
    """An integer too large for a float is an invalid number: ScenarioError naming the key."""
    raw = raw_of("6.2a")
    raw["duration"] = 10**400
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, "duration")


# --------------------------------------------------------------------------- junk property
def _paths(node, prefix=()):
    out = []
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        return out
    for key, value in items:
        out.append(prefix + (key,))
        out.extend(_paths(value, prefix + (key,)))
    return out


RAWS = {name: raw_of(name) for name in BUNDLED}
# Every existing key (leaves and whole sections) plus optional keys the files leave out.
# sensors[i].rate is exercised separately below, with the underflow/overflow examples.
JUNK_PATHS = sorted(
    {(name,) + path for name, raw in RAWS.items() for path in _paths(raw)}
    | {(name, "robot", "max_turn_rate") for name in BUNDLED}
    | {(name, "robot", "initial_heading") for name in BUNDLED},
    key=repr,
)

junk_scalars = st.one_of(
    st.none(), st.booleans(), st.text(max_size=10), st.integers(), st.just(10**400), st.floats()
)
junk_values = st.recursive(
    junk_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


def _substitute(name, path, value):
    raw = copy.deepcopy(RAWS[name])
    node = raw
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return raw


@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(JUNK_PATHS), junk_values)
def test_junk_value_for_one_key_raises_only_scenario_error(path, value):
    """Property: any junk value for one key either loads or raises ScenarioError, nothing else."""
    raw = _substitute(path[0], path[1:], value)
    try:
        scenario = from_mapping(raw)
    except ScenarioError as error:
        assert str(error).startswith("scenario <mapping>: ")
    else:
        assert isinstance(scenario, sc.Scenario)


@settings(max_examples=50, suppress_health_check=[HealthCheck.too_slow])
@example(rate=5e-324)
@example(rate=2.2250738585072014e-308)
@given(rate=junk_values)
def test_junk_sensor_rate_raises_only_scenario_error(rate):
    """Property: junk for sensors[0].rate either loads or raises ScenarioError, nothing else."""
    raw = _substitute("6.2a", ("sensors", 0, "rate"), rate)
    try:
        from_mapping(raw)
    except ScenarioError as error:
        assert "sensors[0].rate" in str(error)


# --------------------------------------------------------------------------- sensor health keys
def test_the_health_monitor_is_on_by_default_and_off_in_every_paper_file():
    """A file that chooses no estimator gets the monitor (20 reports, p = 0.9999, back at 0.99);
    the paper's files pin it off, so their bags replay unchanged."""
    raw = raw_of("6.4")
    del raw["estimation"]
    raw["provenance"] = {}
    default = from_mapping(raw).estimation
    chosen = (
        default.health_window,
        default.health_probability,
        default.health_recovery_probability,
    )
    assert chosen == (sc.HEALTH_WINDOW, sc.HEALTH_PROBABILITY, sc.HEALTH_RECOVERY_PROBABILITY)
    assert chosen == (20, 0.9999, 0.99)
    assert all(load(name).estimation.health_window == 0 for name in list_bundled())
    assert load("6.4").with_default_estimator().estimation.health_window == sc.HEALTH_WINDOW


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("health_window", -1, "expected an integer >= 0"),
        ("health_window", 2.5, "expected an integer"),
        ("health_window", 1001, "at most 1000 reports"),
        ("health_probability", 1.0, "must be in (0, 1)"),
        ("health_recovery_probability", 0.0, "must be in (0, 1)"),
        ("health_recovery_probability", 0.99999, "must be below health_probability"),
    ],
)
def test_invalid_health_settings_name_the_key(key, value, message):
    raw = raw_of("6.4")
    raw["estimation"][key] = value
    with pytest.raises(ScenarioError) as error:
        from_mapping(raw)
    assert_names_key(error, f"estimation.{key}")
    assert message in str(error.value)
    with pytest.raises(ScenarioError, match=re.escape(f"estimation.{key}")):
        load("6.4").with_estimation(**{key: value})
