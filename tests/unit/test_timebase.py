"""los_interfaces_py.timebase: the one time base (ns, the sample grid, the sensor period rule,
the sample time check), and every place that uses it instead of a copy of its own."""

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from los_interfaces_py import scenario as scenarios
from los_interfaces_py import timebase as tb
from los_interfaces_py.timebase import (
    NS_PER_S,
    SampleGrid,
    TimeBaseError,
    check_sample_time,
    index_at_or_after,
    ns_to_seconds,
    period_steps,
    sample_period_ns,
    sample_time_problem,
    seconds_to_ns,
    sensor_period,
)

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["los_interfaces_py", "los_target_sim", "los_robot_sim", "los_observer"]


def sources():
    for package in PACKAGES:
        yield from (ROOT / package / package).rglob("*.py")


# --------------------------------------------------------------------------- seconds <-> ns
def test_seconds_to_ns_rounds_a_float_and_takes_an_int_exactly():
    assert seconds_to_ns(0.1) == 100_000_000
    assert seconds_to_ns(-0.1) == -100_000_000
    assert seconds_to_ns(0.005) == 5_000_000
    assert seconds_to_ns(1.4e-9) == 1 and seconds_to_ns(1.6e-9) == 2
    assert seconds_to_ns(0.5e-9) == 0 and seconds_to_ns(2.5e-9) == 2  # half to even
    assert seconds_to_ns(10**12) == 10**21  # an int: exact, beyond a float's 53 bits
    assert isinstance(seconds_to_ns(3), int) and seconds_to_ns(True) == NS_PER_S


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e300, 10**300, "1", None, [1.0]])
def test_seconds_to_ns_refuses_what_is_no_finite_time(bad):
    with pytest.raises(TimeBaseError) as error:
        seconds_to_ns(bad)
    assert str(error.value)
    assert isinstance(error.value, ValueError)


def test_seconds_problem_says_why_seconds_to_ns_would_refuse():
    assert tb.seconds_problem(1.5) is None and tb.seconds_problem(-1.0) is None
    assert tb.seconds_problem(1e300) == "time 1e+300 s out of range"
    assert tb.seconds_problem(math.nan) == "non-finite time nan"


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e9, max_value=1e9))
def test_seconds_to_ns_is_round_half_even_of_the_float_product(seconds):
    assert seconds_to_ns(seconds) == round(seconds * NS_PER_S)


@given(st.integers(min_value=-(2**62), max_value=2**62))
def test_ns_to_seconds_is_the_correctly_rounded_quotient(ns):
    assert ns_to_seconds(ns) == ns / NS_PER_S
    if abs(ns) <= 2**50:  # float slack below half a nanosecond
        assert seconds_to_ns(ns_to_seconds(ns)) == ns


# --------------------------------------------------------------------------- sample time
def test_sample_time_check_is_finite_positive_and_at_least_1_ns():
    for good in (0.1, 0.005, 1e-9, 2):
        assert sample_time_problem(good) is None
        assert check_sample_time(good) == float(good)
    for bad, says in (
        (0.0, "finite and > 0"),
        (-0.1, "finite and > 0"),
        (math.nan, "finite"),
        (math.inf, "finite"),
        (True, "finite"),
        ("0.1", "finite"),
        (4e-10, "shorter than 1 ns"),
        (1e300, "out of range"),
    ):
        assert says in sample_time_problem(bad)
        with pytest.raises(TimeBaseError, match=f"^sample_time .*{says}"):
            check_sample_time(bad)
    assert sample_period_ns(0.1) == 100_000_000 and sample_period_ns(1e-9) == 1


# --------------------------------------------------------------------------- the grid
@pytest.mark.parametrize(
    "stamp, sample, expected",
    [(0, 10, 0), (1, 10, 1), (10, 10, 1), (11, 10, 2), (-1, 10, 0), (-10, 10, -1), (-11, 10, -1)],
)
def test_index_at_or_after_is_the_ceiling(stamp, sample, expected):
    assert index_at_or_after(stamp, sample) == expected
    assert expected * sample >= stamp > (expected - 1) * sample


@given(k=st.integers(-(10**9), 10**9), sample_time=st.sampled_from([0.1, 0.5, 0.005, 1e-9, 3.0]))
def test_grid_index_and_stamp_are_inverse(k, sample_time):
    grid = SampleGrid(sample_time, 0)
    assert grid.stamp(k) == k * sample_period_ns(sample_time)
    assert grid.index(grid.stamp(k)) == k
    assert grid.index(grid.stamp(k) + 1) is None or grid.sample_ns == 1


def test_grid_of_a_negative_origin_starts_at_the_first_grid_point_after_the_start():
    grid = SampleGrid.create(0.1, -1.0, 1_230_000_000)
    assert grid.origin_ns == 1_300_000_000 and grid.first_index == 13
    assert [k for k in range(12, 20) if grid.reports(k, 3)] == [13, 16, 19]


# --------------------------------------------------------------------------- sensor period
@pytest.mark.parametrize(
    "rate, sample_time, steps",
    [(10.0, 0.1, 1), (5.0, 0.1, 2), (2.0, 0.5, 1), (1.0 / 0.3, 0.1, 3), (1.0, 0.001, 1000)],
)
def test_period_steps_of_whole_periods(rate, sample_time, steps):
    assert period_steps(rate, sample_time) == steps
    assert sensor_period(rate, sample_time) == pytest.approx(steps)


@pytest.mark.parametrize(
    "rate, sample_time, says",
    [
        (3.0, 0.1, "whole multiple"),
        (20.0, 0.1, "whole multiple"),
        (10.0 * (1 + 1e-5), 0.1, "whole multiple"),
        (5e-324, 0.1, "whole multiple"),
        (1e-300, 5e-9, "whole multiple"),
        (0.0, 0.1, "finite and > 0"),
        (-1.0, 0.1, "finite and > 0"),
        (math.nan, 0.1, "finite and > 0"),
        (True, 0.1, "finite and > 0"),
        (10.0, 0.0, "sample_time"),
    ],
)
def test_period_steps_refuses_a_period_that_is_no_whole_number_of_samples(rate, sample_time, says):
    with pytest.raises(TimeBaseError, match=says):
        period_steps(rate, sample_time)


def test_period_tolerance_accepts_float_slack_only():
    assert period_steps(10.0 * (1 + 1e-10), 0.1) == 1
    assert period_steps(5.0 / (1 + 1e-7), 0.1) == 2
    with pytest.raises(TimeBaseError):
        period_steps(5.0 / (1 + 1e-5), 0.1)
    assert sensor_period(5e-324, 0.1) == math.inf


# --------------------------------------------------------------------------- one time base
def test_the_time_base_is_pure():
    code = "import sys, los_interfaces_py.timebase; assert 'rclpy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_ns_per_s_and_seconds_to_ns_are_defined_once():
    """Every other module imports them: NS_PER_S is assigned only in timebase, and the only other
    seconds_to_ns is conversions' (the same function, raising the message layer's error)."""
    defines_ns = [p for p in sources() if re.search(r"^\s*NS_PER_S\s*=", p.read_text(), re.M)]
    assert [p.name for p in defines_ns] == ["timebase.py"]
    defines_conversion = sorted(
        p.name for p in sources() if re.search(r"def _?seconds_to_ns\(", p.read_text())
    )
    assert defines_conversion == ["conversions.py", "timebase.py"]
    assert (
        "timebase.seconds_to_ns(seconds)"
        in (ROOT / "los_interfaces_py" / "los_interfaces_py" / "conversions.py").read_text()
    )


def test_no_other_sensor_period_rule_or_sample_time_check():
    """The period 1 / (rate T_s) and its tolerance, and the sample time check, live in timebase."""
    for path in sources():
        if path.name == "timebase.py":
            continue
        text = path.read_text()
        period = re.search(r"1(\.0)?\s*/\s*\(\s*[\w.]*rate[\w.]*\s*\*", text)
        assert not period, f"{path}: a sensor period rule of its own"
        assert "_check_sample_time" not in text and "def sample_time_problem" not in text, path


def test_conversions_seconds_to_ns_is_the_time_bases(monkeypatch):
    from los_interfaces_py import conversions

    assert conversions.NS_PER_S is NS_PER_S
    assert conversions.seconds_to_ns(0.25) == seconds_to_ns(0.25)
    with pytest.raises(conversions.ConversionError, match="non-finite"):
        conversions.seconds_to_ns(math.nan)
    monkeypatch.setattr(tb, "seconds_to_ns", lambda seconds: 42)
    assert conversions.seconds_to_ns(1.0) == 42  # a call, not a copy


def test_the_scenario_loader_applies_the_time_bases_rules():
    scenario = scenarios.load("6.4")
    assert [scenario.sensor_period_steps(s) for s in scenario.sensors] == [
        period_steps(s.rate, scenario.sample_time) for s in scenario.sensors
    ]
    raw = scenarios.bundled_path("6.2a").read_text()
    import yaml

    mapping = yaml.safe_load(raw)
    mapping["sample_time"] = 1e-10
    with pytest.raises(scenarios.ScenarioError, match=r"sample_time: 1e-10 s is shorter than 1"):
        scenarios.from_mapping(mapping)
    mapping = yaml.safe_load(raw)
    mapping["sensors"][1]["rate"] = 3.0
    with pytest.raises(scenarios.ScenarioError, match=r"sensors\[1\]\.rate: the sensor period"):
        scenarios.from_mapping(mapping)


def test_the_robot_core_uses_the_time_bases_grid_and_check():
    from los_robot_sim.core.command_schedule import CommandSchedule, ScheduledRobot
    from los_robot_sim.core.kinematics import RobotKinematics

    robot = ScheduledRobot(
        RobotKinematics((0.0, 0.0), 2.0),
        CommandSchedule(),
        sample_period_ns(0.1),
        time_origin_ns=250_000_000,
    )
    ticks = robot.advance(500_000_000)
    assert [t.k for t in ticks] == [3, 4, 5]  # from the first grid point after the origin
    assert robot.sample_time == ns_to_seconds(100_000_000) == 0.1
    with pytest.raises(TimeBaseError, match="sample_time .*shorter than 1 ns"):
        RobotKinematics((0.0, 0.0), 2.0).step(1e-10)
