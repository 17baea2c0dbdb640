"""The sample grid of the ROS graph (los_interfaces_py.timebase) and the pairing of truths by
stamp (core/sampling.py)."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from los_interfaces_py.timebase import SampleGrid, period_steps, resolve_origin, sample_period_ns
from los_target_sim.core.sampling import ROBOT, TARGET, TruthPairer

MS = 1_000_000  # ns
TS = 100 * MS  # 0.1 s


# --------------------------------------------------------------------------- grid
def test_sample_period_is_integer_nanoseconds():
    assert sample_period_ns(0.1) == 100_000_000
    assert sample_period_ns(0.005) == 5_000_000
    assert sample_period_ns(1e-9) == 1
    for bad in (0.0, -0.1, float("nan"), float("inf"), 4e-10):
        with pytest.raises(ValueError):
            sample_period_ns(bad)


def test_stamps_and_indices_on_the_grid():
    grid = SampleGrid(0.1, 0)
    assert [grid.stamp(k) for k in range(4)] == [0, TS, 2 * TS, 3 * TS]
    assert grid.index(7 * TS) == 7
    assert grid.index(7 * TS + 1) is None  # one nanosecond off the grid
    assert grid.index(0) == 0


def test_negative_origin_is_the_first_grid_point_at_or_after_the_start():
    assert resolve_origin(-1.0, TS, 1_230 * MS) == 1_300 * MS
    assert resolve_origin(-1.0, TS, 1_300 * MS) == 1_300 * MS  # on the grid: itself
    assert resolve_origin(-1.0, TS, 1_300 * MS + 1) == 1_400 * MS
    assert resolve_origin(2.5, TS, 9_999 * MS) == 2_500 * MS  # >= 0: as given, start ignored
    grid = SampleGrid.create(0.1, -1.0, 1_230 * MS)
    assert grid.origin_ns == 1_300 * MS and grid.first_index == 13 and grid.scenario_step(13) == 0


def test_scenario_time_equals_the_offline_simulators_k_times_ts():
    """Bit for bit (k * ts, as los_observer.simulation.offline computes it), with the origin on the grid."""
    grid = SampleGrid(0.1, 300 * MS)
    assert grid.first_index == 3
    for k in range(3, 200):
        assert grid.scenario_time(k) == (k - 3) * 0.1
    off = SampleGrid(0.1, 250 * MS)  # origin between grid points: t_k - origin
    assert off.first_index == 3 and off.scenario_time(3) == pytest.approx(0.05, abs=1e-15)
    assert off.scenario_step(3) == 0


def test_due_indices_catch_up_after_a_jump_and_start_at_the_origin():
    grid = SampleGrid(0.1, 0)
    assert list(grid.due(0, 0)) == [0]
    assert list(grid.due(1, 99 * MS)) == []  # t_1 = 0.1 not reached yet
    assert list(grid.due(1, TS)) == [1]
    assert list(grid.due(3, 750 * MS)) == [3, 4, 5, 6, 7]  # clock jumped: nothing skipped
    late = SampleGrid(0.1, 300 * MS)
    assert list(late.due(0, 550 * MS)) == [3, 4, 5]  # nothing before the origin
    assert list(late.due(0, 200 * MS)) == []


@pytest.mark.parametrize(
    "period, origin_ns, expected",
    [
        (1, 0, [0, 1, 2, 3, 4, 5, 6, 7, 8]),
        (3, 0, [0, 3, 6]),
        (3, 200 * MS, [2, 5, 8]),  # counted from the origin, not from ROS time 0
        (1, 200 * MS, [2, 3, 4, 5, 6, 7, 8]),
    ],
)
def test_due_sensor_indices(period, origin_ns, expected):
    grid = SampleGrid(0.1, origin_ns)
    assert [k for k in range(9) if grid.reports(k, period)] == expected


def test_period_steps_must_be_a_whole_number_of_samples():
    assert period_steps(10.0, 0.1) == 1
    assert period_steps(5.0, 0.1) == 2
    assert period_steps(2.0, 0.5) == 1
    assert period_steps(1.0 / 0.3, 0.1) == 3
    for rate in (3.0, 20.0, 0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            period_steps(rate, 0.1)


# --------------------------------------------------------------------------- pairing
def pairer(**kw) -> TruthPairer:
    kw.setdefault("horizon_ns", 10 * TS)
    kw.setdefault("robot_wait_ns", 2 * TS)
    return TruthPairer(**kw)


def stamps(pairs):
    return [p.stamp_ns for p in pairs]


def test_pairs_in_order():
    p = pairer()
    out = []
    for k in range(5):
        assert p.add(TARGET, k * TS, [k, 0.0]) is None
        assert p.pop_ready() == []  # the robot's truth is not there yet
        assert p.add(ROBOT, k * TS, [0.0, k]) is None
        out += p.pop_ready()
    assert stamps(out) == [k * TS for k in range(5)]
    assert [tuple(q.target) for q in out] == [(k, 0.0) for k in range(5)]
    assert [tuple(q.robot) for q in out] == [(0.0, k) for k in range(5)]
    assert p.summary()["paired"] == 5 and p.pending == 0 and p.newest == 4 * TS


def test_out_of_order_arrival_is_released_in_stamp_order():
    p = pairer(robot_wait_ns=3 * TS)
    p.add(TARGET, 0, [0, 0])
    p.add(TARGET, TS, [1, 1])
    p.add(ROBOT, TS, [1, 1])  # stamp 1 complete, but stamp 0 still waits for its robot
    assert p.pop_ready() == []
    p.add(ROBOT, 2 * TS, [2, 2])  # robot ahead of the target
    assert p.pop_ready() == []
    p.add(ROBOT, 0, [0, 0])
    p.add(TARGET, 2 * TS, [2, 2])
    assert stamps(p.pop_ready()) == [0, TS, 2 * TS]
    assert p.summary()["target_only"] == 0


@given(st.lists(st.booleans(), min_size=20, max_size=20))
def test_any_interleaving_of_two_in_order_streams_pairs_everything(order):
    """Each topic delivers in stamp order (one reliable publisher); across topics any order.
    With robot_wait longer than either stream can run ahead, every stamp is paired."""
    p = pairer(robot_wait_ns=20 * TS, horizon_ns=30 * TS)
    queues = {TARGET: list(range(10)), ROBOT: list(range(10))}
    out = []
    for pick_target in order:
        source = TARGET if pick_target else ROBOT
        if not queues[source]:
            source = ROBOT if source == TARGET else TARGET
        k = queues[source].pop(0)
        assert p.add(source, k * TS, [k, k]) is None
        out += p.pop_ready()
    assert stamps(out) == [k * TS for k in range(10)]
    assert all(q.robot is not None for q in out)


def test_target_alone_once_the_truths_move_robot_wait_past_it():
    p = pairer(robot_wait_ns=2 * TS)
    p.add(TARGET, 0, [0, 0])
    p.add(TARGET, TS, [1, 1])
    p.add(ROBOT, TS, [1, 1])  # 1 is complete but must not overtake 0
    assert p.pop_ready() == []  # the truths are 1 T_s past stamp 0
    p.add(TARGET, 2 * TS, [2, 2])  # now 2 T_s past: give up on stamp 0's robot
    out = p.pop_ready()
    assert stamps(out) == [0, TS] and out[0].robot is None and out[1].robot is not None
    assert p.add(ROBOT, 0, [0, 0]) == "late"  # its stamp is gone
    assert p.add(ROBOT, 2 * TS, [2, 2]) is None
    assert stamps(p.pop_ready()) == [2 * TS]
    assert (
        p.summary()["target_only"] == 1 and p.summary()["late"] == 1 and p.summary()["paired"] == 2
    )


def test_a_queued_robot_truth_is_not_given_up_however_late_by_the_clock():
    """Nothing but stamps counts: a robot truth that arrives after any wall or ROS delay still
    pairs, as long as the truths themselves have not moved robot_wait past it."""
    p = pairer(robot_wait_ns=2 * TS)
    p.add(TARGET, 5 * TS, [5, 5])
    for _ in range(3):
        assert p.pop_ready() == []
    p.add(ROBOT, 5 * TS, [5, 5])
    assert p.pop_ready()[0].robot is not None


def test_horizon_prunes_unmatched_entries_and_counts_them():
    p = pairer(robot_wait_ns=None, horizon_ns=5 * TS)  # target-only reporting off
    p.add(ROBOT, 0, [0, 0])  # its target never comes
    p.add(TARGET, TS, [1, 1])  # its robot never comes
    p.add(TARGET, 2 * TS, [2, 2])
    p.add(ROBOT, 2 * TS, [2, 2])
    p.add(ROBOT, 5 * TS, [5, 5])
    assert p.pop_ready() == []  # blocked by the older, still hoped-for stamps
    p.add(TARGET, 5 * TS + 1, [9, 9])  # (off the grid: the pairer does not care) 5 T_s + 1 ns
    assert p.pop_ready() == []  # stamp 0 dropped; stamp 1 (4 T_s + 1 ns old) still blocks
    p.add(ROBOT, 6 * TS + 1, [9, 9])
    out = p.pop_ready()
    assert stamps(out) == [2 * TS]
    s = p.summary()
    assert (s["unmatched_robot"], s["unmatched_target"], s["paired"]) == (1, 1, 1)
    assert p.add(TARGET, TS + 2, [3, 3]) == "late"  # before the last released stamp
    fresh = pairer(robot_wait_ns=None, horizon_ns=5 * TS)
    fresh.add(TARGET, 10 * TS, [0, 0])
    assert (
        fresh.add(ROBOT, 4 * TS, [0, 0]) == "late"
    )  # more than the horizon older than the newest
    assert fresh.add(ROBOT, 5 * TS, [0, 0]) is None


def test_duplicates_overflow_and_bad_settings():
    p = pairer()
    assert p.add(TARGET, 0, [0, 0]) is None
    assert p.add(TARGET, 0, [9, 9]) == "duplicate"
    small = pairer(max_pending=3)
    for k in range(5):
        small.add(ROBOT, k * TS, [k, k])
    assert (
        small.pending == 3
        and small.summary()["overflow"] == 2
        and small.summary()["unmatched_robot"] == 2
    )
    with pytest.raises(ValueError):
        TruthPairer(horizon_ns=TS, robot_wait_ns=TS)  # robot_wait must be shorter than the horizon
    with pytest.raises(ValueError):
        TruthPairer(horizon_ns=0)
    with pytest.raises(ValueError):
        p.add("observer", 0, [0, 0])


def test_stored_positions_are_copies():
    p = pairer()
    position = np.array([1.0, 2.0])
    p.add(TARGET, 0, position)
    p.add(ROBOT, 0, position)
    position[0] = 99.0
    (pair,) = p.pop_ready()
    assert pair.target[0] == 1.0 and pair.robot[0] == 1.0


def test_sampling_is_pure():
    code = "import sys, los_target_sim.core.sampling; assert 'rclpy' not in sys.modules, 'sampling imported rclpy'"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_restart_forgets_the_timeline_keeps_the_counts():
    """After time went back, the stamps of the new run are taken again, not as late ones."""
    p = pairer()
    for k in range(3):
        p.add(TARGET, k * TS, [k, 0.0])
        p.add(ROBOT, k * TS, [0.0, k])
    p.add(TARGET, 3 * TS, [3.0, 0.0])  # waiting for its robot truth
    assert stamps(p.pop_ready()) == [0, TS, 2 * TS]
    assert p.add(TARGET, TS, [9.0, 9.0]) == "late"
    assert p.restart() == 1
    assert p.pending == 0 and p.last_released is None and p.newest is None
    assert p.add(TARGET, 0, [0.0, 0.0]) is None and p.add(ROBOT, 0, [0.0, 0.0]) is None
    assert stamps(p.pop_ready()) == [0]
    s = p.summary()
    assert (s["paired"], s["late"], s["flushed"]) == (4, 1, 1)
