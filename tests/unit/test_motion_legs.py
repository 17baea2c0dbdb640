"""Waypoints with a speed per leg, stops and an acceleration limit, and the recorded trajectory
of a CSV file (los_target_sim.core.motion, los_interfaces_py.trajectory): the old constant-speed
waypoints unchanged to the bit, the profiles' kinematics, the file's checks, and the scenario
loader's and the target_sim node's rules for the new keys."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from los_interfaces_py import params, trajectory
from los_interfaces_py import scenario as sc
from los_interfaces_py.measurement import wrap_angle
from los_interfaces_py.scenario import MotionSpec, ScenarioError
from los_target_sim import target_sim_node
from los_target_sim.core.motion import TrajectoryMotion, WaypointMotion, make_motion

DATA = Path(__file__).resolve().parents[1] / "data"
POINTS = [(0.0, 0.0), (3.0, 4.0), (3.0, 10.0), (-5.0, 10.0)]  # legs of 5, 6 and 8 m
LENGTHS = np.array([5.0, 6.0, 8.0])


def constant_speed_reference(points, speed, t):
    """The constant-speed waypoint model as it was before speeds, stops and max_accel (main
    at a3155bb), line for line: the states the new model must give to the bit."""
    pts = np.asarray(points, dtype=float)
    legs = np.diff(pts, axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    headings = np.arctan2(legs[:, 1], legs[:, 0])
    starts = np.concatenate([[0.0], np.cumsum(lengths) / speed])
    leg = int(np.searchsorted(starts, t, side="right") - 1)
    leg = min(leg, len(headings) - 1)
    heading = float(headings[leg])
    travelled = speed * (t - starts[leg])
    x = pts[leg, 0] + travelled * math.cos(heading)
    y = pts[leg, 1] + travelled * math.sin(heading)
    return (t, x, y, speed * math.cos(heading), speed * math.sin(heading), wrap_angle(heading))


def as_tuple(state):
    return (state.t, state.x, state.y, state.vx, state.vy, state.heading)


def sample(motion, t_end, step=0.01):
    times = np.arange(0.0, t_end, step)
    states = [motion.state(t) for t in times]
    return times, states


def leg_at(motion, t):
    """The leg the target is on at t (the last one past the last waypoint)."""
    starts = np.concatenate([[0.0], motion.departure_times])
    return min(int(np.searchsorted(starts, t, side="right") - 1), len(motion.leg_speeds) - 1)


# --------------------------------------------------------------------------- the old waypoints
@pytest.mark.parametrize("name", ["hard_zigzag", "polygon"])
def test_points_and_speed_alone_give_the_old_states_bit_for_bit(name):
    """A waypoints target of points and speed only (every existing file) gives exactly the
    states of the constant-speed model: every float equal, at random times, at the leg times
    and just before them, and past the last waypoint."""
    if name == "hard_zigzag":
        spec = sc.load(name).target.motion
        points, speed = spec.params["points"], spec.params["speed"]
        motion = make_motion(spec)
    else:
        points, speed = POINTS, 2.0
        motion = WaypointMotion(points, speed=speed)
    ends = np.cumsum(np.hypot(*np.diff(np.asarray(points), axis=0).T)) / speed
    rng = np.random.default_rng(7)
    times = np.concatenate(
        [[0.0], rng.uniform(0.0, 1.5 * ends[-1], 500), ends, np.nextafter(ends, 0.0)]
    )
    for t in times:
        assert as_tuple(motion.state(t)) == constant_speed_reference(points, speed, t), t


# --------------------------------------------------------------------------- speeds per leg
def test_a_speed_per_leg_gives_each_leg_its_time():
    """Legs of 5, 6, 8 m at 1, 2, 4 m/s: at the waypoints at 5, 8 and 10 s, each leg at its
    speed; past the last one on at 4 m/s; v_T is the fastest leg."""
    motion = WaypointMotion(POINTS, speeds=[1.0, 2.0, 4.0])
    np.testing.assert_allclose(motion.arrival_times, [5.0, 8.0, 10.0], rtol=1e-15)
    for t, point in zip([0.0, 5.0, 8.0, 10.0], POINTS, strict=True):
        s = motion.state(t)
        assert (s.x, s.y) == pytest.approx(point, abs=1e-12)
    for t, speed in ((2.5, 1.0), (6.5, 2.0), (9.0, 4.0), (12.0, 4.0)):
        assert motion.state(t).speed == pytest.approx(speed, rel=1e-12)
    assert (motion.state(12.0).x, motion.state(12.0).y) == pytest.approx((-13.0, 10.0))
    assert motion.speed == 4.0


def test_speeds_win_over_speed():
    assert WaypointMotion(POINTS, speed=9.0, speeds=[1.0, 2.0, 4.0]).arrival_times[0] == 5.0


# --------------------------------------------------------------------------- stops
def test_a_stop_holds_the_waypoint_with_zero_velocity_and_the_arriving_legs_heading():
    """2 s at the second waypoint, 3 s at the last: standing still there with v = 0 and the
    heading of the leg it came on; then on, past the last waypoint at the last leg's speed."""
    motion = WaypointMotion(POINTS, speed=2.0, stops=[0.0, 2.0, 3.0])
    np.testing.assert_allclose(motion.arrival_times, [2.5, 5.5, 11.5])
    np.testing.assert_allclose(motion.departure_times, [2.5, 7.5, 14.5])
    for t in np.linspace(5.5, 7.5, 21)[:-1]:  # it leaves at 7.5
        s = motion.state(t)
        assert (s.x, s.y, s.vx, s.vy) == pytest.approx((3.0, 10.0, 0.0, 0.0), abs=1e-12)
        assert s.heading == pytest.approx(math.pi / 2)
    for t in np.linspace(11.5, 14.5, 21)[:-1]:
        s = motion.state(t)
        assert (s.x, s.y, s.speed) == pytest.approx((-5.0, 10.0, 0.0), abs=1e-12)
        assert abs(s.heading) == pytest.approx(math.pi)
    s = motion.state(7.5 + 1.0)
    assert (s.x, s.y, s.vx, s.vy) == pytest.approx((1.0, 10.0, -2.0, 0.0), abs=1e-12)
    s = motion.state(14.5 + 2.0)
    assert (s.x, s.y, s.vx, s.vy) == pytest.approx((-9.0, 10.0, -2.0, 0.0), abs=1e-12)


# --------------------------------------------------------------------------- max_accel
#: A profile with every case: a long first leg (its speed reached), a slower one (slowing down
#: on the end of the faster), a stop, a short fast leg between a stop and a slower leg (a
#: triangle that fits), and a stop at the last waypoint before going on.
PROFILE_POINTS = [(0.0, 0.0), (40.0, 0.0), (40.0, 10.0), (44.0, 10.0), (44.0, 40.0)]
PROFILE = dict(speeds=[4.0, 2.0, 6.0, 3.0], stops=[0.0, 2.0, 0.0, 1.5], max_accel=1.5)


@pytest.fixture(scope="module")
def profile():
    motion = WaypointMotion(PROFILE_POINTS, **PROFILE)
    times, states = sample(motion, motion.departure_times[-1] + 10.0)
    return motion, times, states


def test_with_max_accel_the_speed_is_continuous_and_within_the_limit(profile):
    motion, times, states = profile
    speed = np.array([s.speed for s in states])
    rate = np.abs(np.diff(speed)) / np.diff(times)
    assert rate.max() <= PROFILE["max_accel"] * (1 + 1e-9)
    assert rate.max() >= PROFILE["max_accel"] * 0.99  # the limit is used, not undercut


def test_with_max_accel_the_speed_never_exceeds_the_legs(profile):
    motion, times, states = profile
    for t, s in zip(times, states, strict=True):
        assert s.speed <= motion.leg_speeds[leg_at(motion, t)] * (1 + 1e-12), t


def test_with_max_accel_a_long_leg_reaches_its_speed_and_a_short_one_gets_what_fits(profile):
    """Leg 0 (40 m) cruises at 4 m/s; leg 2 (4 m from a stop to a 3 m/s corner at 1.5 m/s^2)
    peaks at sqrt((2 a L + 0 + 3^2) / 2) = sqrt(10.5) < 6 m/s; at the corner from 4 to 2 m/s
    the speed is 2, at a stop 0; past the end on at 3 m/s."""
    motion, times, states = profile
    by_leg: dict[int, float] = {}
    for t, s in zip(times, states, strict=True):
        by_leg[leg_at(motion, t)] = max(by_leg.get(leg_at(motion, t), 0.0), s.speed)
    assert by_leg[0] == pytest.approx(4.0)
    assert by_leg[2] == pytest.approx(math.sqrt(10.5), abs=0.02)
    arrivals = motion.arrival_times
    assert motion.state(arrivals[0]).speed == pytest.approx(2.0, abs=1e-9)
    assert motion.state(arrivals[1]).speed == pytest.approx(0.0, abs=1e-9)
    assert motion.state(arrivals[2]).speed == pytest.approx(3.0, abs=1e-9)
    assert motion.state(motion.departure_times[-1] + 9.0).speed == pytest.approx(3.0)
    assert motion.state(0.0).speed == 4.0  # starts at the first leg's speed


def test_with_max_accel_position_is_the_integral_of_velocity(profile):
    """Central differences of the position equal the velocity to 1e-6 (away from the corners,
    where the heading turns at once; where the acceleration switches they are off by at most
    max_accel h / 4), and the target is at each waypoint on arrival."""
    motion, times, _ = profile
    h = 1e-6
    corners = motion.arrival_times
    for t in times[1::3]:
        if np.min(np.abs(corners - t)) < 2 * h:
            continue
        ahead, behind = motion.state(t + h).position, motion.state(t - h).position
        np.testing.assert_allclose((ahead - behind) / (2 * h), motion.state(t).velocity, atol=1e-6)
    for t, point in zip(corners, PROFILE_POINTS[1:], strict=True):
        np.testing.assert_allclose(motion.state(t).position, point, atol=1e-9)


def test_a_huge_max_accel_is_the_instantaneous_profile():
    slow = WaypointMotion(PROFILE_POINTS, **{**PROFILE, "max_accel": 1e9})
    instant = WaypointMotion(PROFILE_POINTS, **{**PROFILE, "max_accel": None})
    for t in np.linspace(0.0, 40.0, 401):
        np.testing.assert_allclose(slow.state(t).position, instant.state(t).position, atol=1e-6)


def test_a_leg_too_short_to_stop_lowers_the_speed_before_it():
    """A 1 m leg at 5 m/s ending in a stop, at 1 m/s^2: the target cannot stop from 5 m/s in
    1 m, so it reaches the corner before it at sqrt(2 a L) = sqrt(2) m/s, and even the start
    is lowered when the first leg is short."""
    motion = WaypointMotion(
        [(0, 0), (10, 0), (11, 0)], speeds=[5.0, 5.0], stops=[0.0, 1.0], max_accel=1.0
    )
    assert motion.state(motion.arrival_times[0]).speed == pytest.approx(math.sqrt(2.0))
    assert motion.state(motion.arrival_times[1]).speed == pytest.approx(0.0, abs=1e-9)
    short = WaypointMotion([(0, 0), (1, 0), (2, 0)], speed=5.0, stops=[1.0, 0.0], max_accel=1.0)
    assert short.state(0.0).speed == pytest.approx(math.sqrt(2.0))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(), "need a speed"),
        (dict(speeds=[1.0, 2.0]), "one speed per leg (3 legs), got 2"),
        (dict(speeds=[1.0, 0.0, 1.0]), "speed must be finite and > 0"),
        (dict(speed=1.0, stops=[1.0]), "one stop per leg (3 legs), got 1"),
        (dict(speed=1.0, stops=[1.0, -1.0, 0.0]), "stop must be finite and >= 0"),
        (dict(speed=1.0, max_accel=0.0), "max_accel must be > 0"),
    ],
)
def test_bad_leg_values_raise(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        WaypointMotion(POINTS, **kwargs)


# --------------------------------------------------------------------------- trajectory files
def write(tmp_path, text, name="track.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


ROWS = "t,x,y\n0,0,0\n1,1,0\n2,2,1\n3,2,3\n4,1,5\n"


@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_a_trajectory_passes_through_its_rows_and_goes_straight_on(tmp_path, interpolation):
    rows = np.array([[0, 0, 0], [1, 1, 0], [2, 2, 1], [3, 2, 3], [4, 1, 5]], dtype=float)
    motion = TrajectoryMotion(str(write(tmp_path, ROWS)), interpolation)
    for t, x, y in rows:
        s = motion.state(t)
        assert (s.x, s.y) == pytest.approx((x, y), abs=1e-12)
    end = motion.state(4.0)
    for dt in (0.5, 10.0):
        s = motion.state(4.0 + dt)
        assert (s.vx, s.vy) == pytest.approx((end.vx, end.vy), abs=1e-12)
        assert (s.x, s.y) == pytest.approx((1 + end.vx * dt, 5 + end.vy * dt), abs=1e-9)
    if interpolation == "linear":
        assert (end.vx, end.vy) == (-1.0, 2.0)  # the last segment's
        assert (motion.state(1.5).vx, motion.state(1.5).vy) == (1.0, 1.0)


@pytest.mark.parametrize("interpolation", ["linear", "cubic"])
def test_a_trajectorys_velocity_is_the_derivative_and_speed_its_top_speed(interpolation):
    """Central differences of the position equal the velocity (linear: inside the segments);
    the motion's speed is the largest speed anywhere, between the rows too; the heading is the
    velocity's."""
    motion = TrajectoryMotion(str(DATA / "recorded_track.csv"), interpolation)
    h = 1e-5
    times = np.arange(0.013, 70.0, 0.1)
    for t in times:
        if interpolation == "linear" and abs(t - round(t)) < 2 * h:
            continue
        s = motion.state(t)
        fd = (motion.state(t + h).position - motion.state(t - h).position) / (2 * h)
        np.testing.assert_allclose(fd, s.velocity, atol=1e-6)
        assert s.heading == pytest.approx(math.atan2(s.vy, s.vx))
    dense = max(motion.state(t).speed for t in np.arange(0.0, 61.0, 0.01))
    assert dense <= motion.speed * (1 + 1e-12)
    assert dense == pytest.approx(motion.speed, rel=1e-4)


def test_a_trajectorys_clock_is_shifted_to_start_at_zero(tmp_path):
    shifted = "t,x,y\n" + "".join(
        f"{1700000000.0 + float(r.split(',')[0])},{r.split(',', 1)[1]}\n"
        for r in ROWS.splitlines()[1:]
    )
    a = TrajectoryMotion(str(write(tmp_path, ROWS)), "cubic")
    b = TrajectoryMotion(str(write(tmp_path, shifted, "shifted.csv")), "cubic")
    for t in (0.0, 0.7, 2.2, 5.0):
        assert a.state(t).position == pytest.approx(b.state(t).position, abs=1e-9)


def test_a_standing_linear_segment_keeps_the_heading_it_had(tmp_path):
    motion = TrajectoryMotion(
        str(write(tmp_path, "t,x,y\n0,0,0\n1,0,1\n2,0,1\n3,1,1\n")), "linear"
    )
    s = motion.state(1.5)
    assert (s.x, s.y, s.speed) == (0.0, 1.0, 0.0)
    assert s.heading == pytest.approx(math.pi / 2)
    assert motion.state(2.5).heading == 0.0


@pytest.mark.parametrize(
    "text, interpolation, message",
    [
        ("", "cubic", "track.csv: empty"),
        ("time,x,y\n0,0,0\n1,1,1\n", "linear", "track.csv, line 1: expected the header t,x,y"),
        ("t,x,y\n0,0,0\n1,1\n", "linear", "track.csv, row 2 (line 3): expected 3 numbers"),
        ("t,x,y\n0,0,0\n1,a,1\n", "linear", "track.csv, row 2 (line 3): x = 'a' is not a number"),
        ("t,x,y\n0,0,0\n1,1,nan\n", "linear", "row 2 (line 3): y = nan is not a finite number"),
        ("t,x,y\n0,0,0\n\n1,1,1\n1,2,2\n", "linear", "row 3 (line 5): t = 1.0 does not increase"),
        ("t,x,y\n0,0,0\n2,1,1\n1,2,2\n", "linear", "row 3 (line 4): t = 1.0 does not increase"),
        ("t,x,y\n0,0,0\n", "linear", "track.csv: 1 rows, linear interpolation needs at least 2"),
        ("t,x,y\n0,0,0\n1,1,1\n2,2,2\n", "cubic", "3 rows, cubic interpolation needs at least 4"),
    ],
)
def test_a_bad_trajectory_file_is_refused_in_one_line_naming_file_and_row(
    tmp_path, text, interpolation, message
):
    path = write(tmp_path, text)
    with pytest.raises(trajectory.TrajectoryError) as error:
        TrajectoryMotion(str(path), interpolation)
    assert message in str(error.value) and "\n" not in str(error.value)
    assert str(error.value).startswith(str(path))


# --------------------------------------------------------------------------- the loader's rules
def scenario_raw(motion):
    raw = yaml.safe_load((DATA / "waypoint_legs.yaml").read_text())
    raw["target"]["motion"] = motion
    return raw


@pytest.mark.parametrize(
    "motion, message",
    [
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]]},
            "target.motion.speed: required key is missing (or give speeds, one per leg)",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speed": 1, "speeds": [1]},
            "target.motion.speeds: give speed (every leg) or speeds (one per leg), not both",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speeds": [1, 2]},
            "target.motion.speeds: expected one speed per leg (1 legs), got 2",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speeds": [-1]},
            "target.motion.speeds: item [0] must be > 0, got -1.0",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speed": 1, "stops": []},
            "target.motion.stops: expected a non-empty list of numbers",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speed": 1, "stops": [1, 1]},
            "target.motion.stops: expected one stop per leg end (1: the waypoints after the "
            "first), got 2",
        ),
        (
            {"type": "waypoints", "points": [[150, 150], [100, 150]], "speed": 1, "max_accel": 0},
            "target.motion.max_accel: must be > 0, got 0.0",
        ),
        ({"type": "trajectory"}, "target.motion.file: required key is missing"),
        (
            {"type": "trajectory", "file": "no_such.csv"},
            "target.motion.file: {data}/no_such.csv: cannot be read: No such file or directory",
        ),
        (
            {"type": "trajectory", "file": "recorded_track.csv", "interpolation": "spline"},
            "target.motion.interpolation: expected one of linear, cubic, got 'spline'",
        ),
        (
            {"type": "trajectory", "file": "waypoint_legs.yaml"},
            "target.motion.file: {data}/waypoint_legs.yaml, line 1: expected the header t,x,y",
        ),
    ],
)
def test_the_loader_refuses_bad_new_keys_in_one_line_naming_the_key(motion, message):
    with pytest.raises(ScenarioError) as error:
        sc.from_mapping(scenario_raw(motion), "my.yaml", base=DATA)
    text = str(error.value)
    assert text.startswith("scenario my.yaml: " + message.format(data=DATA)), text
    assert "\n" not in text


def test_a_relative_file_is_resolved_against_the_scenario_files_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = sc.load(DATA / "recorded_track.yaml").target.motion
    assert spec.params["file"] == str(DATA / "recorded_track.csv")
    assert spec.start_position == (150.0, 150.0)
    assert spec.speed == make_motion(spec).speed > 3.0  # v_T: the spline's top speed
    with pytest.raises(ScenarioError, match="target.motion.file: .*cannot be read"):
        sc.from_mapping(yaml.safe_load((DATA / "recorded_track.yaml").read_text()))
    raw = yaml.safe_load((DATA / "recorded_track.yaml").read_text())
    assert sc.from_mapping(raw, base=DATA).target.motion == spec


def test_the_waypoint_speed_is_the_fastest_leg():
    spec = sc.load(DATA / "waypoint_legs.yaml").target.motion
    assert spec.params["speed"] is None and spec.speed == 5.0


# --------------------------------------------------------------------------- the node's rules
@pytest.mark.parametrize("name", ["waypoint_legs", "recorded_track", "hard_zigzag"])
def test_the_node_builds_the_scenarios_motion_from_its_parameters(name):
    """scenario -> target_sim parameters -> the node's motion: the same states; every value a
    valid node parameter (the trajectory's file an absolute path)."""
    scenario = sc.load(DATA / f"{name}.yaml" if name != "hard_zigzag" else name)
    values = {p.name: p.default for p in target_sim_node.PARAMETERS}
    values.update(params.target_parameters(scenario))
    for p in target_sim_node.PARAMETERS:
        assert p.problem(values[p.name]) is None, p.name
    motion, expected = (
        target_sim_node.motion_from_parameters(values),
        make_motion(scenario.target.motion),
    )
    for t in (0.0, 3.3, 12.5, 40.0, 100.0):
        assert motion.state(t) == expected.state(t)


@pytest.mark.parametrize(
    "values, message",
    [
        ({"motion_type": "trajectory"}, "file: expected a non-empty string, got ''"),
        ({"motion_type": "trajectory", "file": "/no/such.csv"}, "file: trajectory: /no/such.csv"),
        ({"motion_type": "waypoints", "speeds": [1.0, 2.0]}, "speeds: expected one speed per"),
        ({"motion_type": "waypoints", "stops": [-1.0]}, "stops: item [0] must be >= 0"),
    ],
)
def test_the_node_refuses_bad_motion_parameters_naming_them(values, message):
    defaults = {p.name: p.default for p in target_sim_node.PARAMETERS}
    with pytest.raises(target_sim_node.ParameterError) as error:
        target_sim_node.motion_from_parameters({**defaults, **values})
    assert str(error.value).startswith(message), error.value


def test_the_node_takes_none_as_an_empty_list_and_zero():
    defaults = {p.name: p.default for p in target_sim_node.PARAMETERS}
    motion = target_sim_node.motion_from_parameters({**defaults, "motion_type": "waypoints"})
    assert isinstance(motion, WaypointMotion) and motion.max_accel is None
    assert motion.state(0.5).x == 0.5  # the default points at the default speed, 1 m/s


def test_motion_spec_speed_of_a_trajectory_reads_the_file_once(tmp_path):
    path = write(tmp_path, ROWS)
    spec = MotionSpec("trajectory", {"file": str(path), "interpolation": "linear"})
    assert spec.speed == pytest.approx(math.sqrt(5.0)) and spec.start_position == (0.0, 0.0)
    assert spec.recorded() is spec.recorded()
