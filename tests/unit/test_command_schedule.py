"""Unit tests for los_robot_sim.core.command_schedule: time-stamped commands on the sample grid."""

import math

import pytest

from los_robot_sim.core.command_schedule import (
    EARLY,
    LATE,
    ON_TIME,
    REJECTED,
    CommandSchedule,
    ScheduledRobot,
)
from los_robot_sim.core.kinematics import RobotKinematics

T = 100_000_000  # T_s = 0.1 s in ns
S = 1_000_000_000


# --------------------------------------------------------------------------- CommandSchedule
def test_early_command_waits_until_its_stamp():
    s = CommandSchedule()
    assert s.receive(5 * T, 0.3, 2.0, received_ns=2 * T).status == EARLY
    for k in range(5):
        assert s.take_effect(k * T) is None
    applied = s.take_effect(5 * T)
    assert applied.command.heading == 0.3 and applied.tick_ns == 5 * T and applied.age_ns == 0
    assert (s.early, s.late, s.applied, s.pending) == (1, 0, 1, 0)
    assert s.take_effect(6 * T) is None and s.current is applied  # stays in effect


def test_late_command_takes_effect_at_the_next_tick_and_is_counted():
    """Stamped t_3, arrived at t_3 + 5 ms (after tick 3 was processed): applied at t_4, age T_s."""
    s = CommandSchedule()
    assert s.take_effect(3 * T) is None
    assert s.receive(3 * T, 1.0, 2.0, received_ns=3 * T + 5_000_000).status == LATE
    applied = s.take_effect(4 * T)
    assert applied.age_ns == T and (s.late, s.early) == (1, 0)
    assert (s.last_age_ns, s.max_age_ns) == (T, T)
    assert (s.max_lateness_ns, s.last_late_stamp_ns) == (5_000_000, 3 * T)


def test_on_time_command_is_neither_late_nor_early():
    s = CommandSchedule()
    assert s.receive(2 * T, 0.0, 1.0, received_ns=2 * T).status == ON_TIME
    assert s.take_effect(2 * T).age_ns == 0
    assert (
        (s.late, s.early) == (0, 0) and s.max_lateness_ns is None and s.last_late_stamp_ns is None
    )


def test_off_grid_stamp_takes_effect_at_the_next_tick_with_its_age():
    s = CommandSchedule()
    s.receive(2 * T + 30_000_000, 0.0, 1.0, received_ns=0)  # stamped 0.23 s, early
    assert s.take_effect(2 * T) is None
    assert s.take_effect(3 * T).age_ns == 70_000_000


def test_latest_stamp_wins_and_the_others_are_superseded():
    s = CommandSchedule()
    s.receive(1 * T, 0.1, 1.0, received_ns=0)
    s.receive(2 * T, 0.2, 1.0, received_ns=0)
    s.receive(9 * T, 0.9, 1.0, received_ns=0)  # still in the future at t_3: waits
    applied = s.take_effect(3 * T)
    assert applied.command.heading == 0.2 and applied.age_ns == T
    assert (s.superseded, s.applied, s.pending) == (1, 1, 1)
    assert s.take_effect(9 * T).command.heading == 0.9
    assert (s.superseded, s.applied, s.max_age_ns, s.last_age_ns) == (1, 2, T, 0)


def test_command_older_than_the_one_in_effect_is_superseded():
    s = CommandSchedule()
    s.receive(5 * T, 0.5, 1.0, received_ns=5 * T)
    s.take_effect(5 * T)
    s.receive(4 * T, 0.4, 1.0, received_ns=5 * T + 1)  # overtaken on the wire: late and stale
    assert s.take_effect(6 * T) is None
    assert (
        s.current.command.heading == 0.5 and s.superseded == 1 and s.late == 1 and s.pending == 0
    )


def test_equal_stamps_the_later_received_wins():
    s = CommandSchedule()
    s.receive(2 * T, 0.1, 1.0, received_ns=0)
    s.receive(2 * T, 0.2, 1.0, received_ns=1)
    assert s.take_effect(2 * T).command.heading == 0.2 and s.superseded == 1
    s.receive(
        2 * T, 0.3, 1.0, received_ns=2 * T + 1
    )  # a repeat of the stamp in effect, received later
    assert s.take_effect(3 * T).command.heading == 0.3


@pytest.mark.parametrize(
    "stamp, heading, speed",
    [(T, math.nan, 1.0), (T, math.inf, 1.0), (T, 0.0, math.nan), (-1, 0.0, 1.0)],
)
def test_bad_commands_are_rejected_and_counted_never_applied(stamp, heading, speed):
    s = CommandSchedule()
    receipt = s.receive(stamp, heading, speed, received_ns=0)
    assert receipt.status == REJECTED and receipt.reason
    assert (s.received, s.rejected, s.pending) == (1, 1, 0)
    assert s.take_effect(10 * T) is None and s.last_rejection == receipt.reason


def test_reject_counts_unreadable_messages_and_full_queue_rejects():
    s = CommandSchedule(max_pending=2)
    s.reject("not a readable command")
    s.receive(9 * T, 0.0, 1.0, 0)
    s.receive(9 * T, 0.0, 1.0, 0)
    assert s.receive(9 * T, 0.0, 1.0, 0).status == REJECTED
    assert (s.received, s.rejected, s.pending) == (4, 2, 2)


# ------------------------------------------------------------------------ ScheduledRobot: the grid
def robot(speed=2.0, origin=0, start=(1.0, -1.0), **kwargs):
    return ScheduledRobot(RobotKinematics(start, speed), CommandSchedule(), T, origin, **kwargs)


def test_ticks_lie_on_the_grid_from_the_origin():
    r = robot(origin=0)
    ticks = r.advance(250_000_000)  # first call at 0.25 s: ticks 0, 1, 2
    assert [(t.k, t.stamp_ns) for t in ticks] == [(0, 0), (1, T), (2, 2 * T)]
    assert r.advance(299_999_999) == []
    assert [t.stamp_ns for t in r.advance(3 * T)] == [3 * T]
    # a clock jump: every tick, in order
    assert [t.k for t in r.advance(7 * T + 1)] == [4, 5, 6, 7]


def test_off_grid_origin_starts_at_the_next_grid_index():
    r = robot(origin=50_000_000)
    assert [t.k for t in r.advance(3 * T)] == [1, 2, 3] and r.first_index == 1


def test_no_origin_starts_at_the_first_tick_at_or_after_the_first_call():
    r = robot(origin=None)
    assert r.advance(12 * S + 250_000_000) == []  # 12.25 s: the next tick is 12.3 s
    assert [t.k for t in r.advance(12 * S + 3 * T)] == [123]
    r2 = robot(origin=None)
    assert [t.k for t in r2.advance(4 * T)] == [4]  # exactly on a tick: that tick


def test_origin_far_in_the_past_skips_to_now():
    r = robot(origin=0, max_start_lag_ns=10 * S)
    ticks = r.advance(1_700_000_000 * S + 5)  # origin 0 on wall time
    assert (
        ticks == []
        and r.first_index == r.next_index == 17_000_000_001
        and r.skipped_ticks == 17_000_000_001
    )
    r2 = robot(origin=0, max_start_lag_ns=10 * S)
    assert len(r2.advance(10 * S)) == 101 and r2.skipped_ticks == 0  # within the lag: catches up


# -------------------------------------------------------------------------- ScheduledRobot: motion
@pytest.mark.parametrize("speed", [2.0, -3.0])
def test_robot_waits_then_moves_v_ts_per_tick_from_the_command_stamp(speed):
    """Early command stamped t_5: x(0..5) = start, then x(k+1) = x(k) + v_R T_s (cos, sin)."""
    r = robot(speed=speed)
    heading = 0.6
    r.schedule.receive(5 * T, heading, speed, received_ns=T)
    ticks = r.advance(9 * T)
    xs = [(t.state.x, t.state.y) for t in ticks]
    assert all(p == (1.0, -1.0) for p in xs[:6])
    assert all(t.state.speed == 0.0 for t in ticks[:6])
    step = (speed * 0.1 * math.cos(heading), speed * 0.1 * math.sin(heading))
    for j, k in enumerate(range(6, 10), start=1):
        assert xs[k] == pytest.approx((1.0 + j * step[0], -1.0 + j * step[1]), abs=1e-12)
        assert ticks[k].state.speed == speed
    assert (
        ticks[5].applied is not None
        and ticks[5].applied.age_ns == 0
        and ticks[5].heading_set == heading
    )
    assert all(t.applied is None for i, t in enumerate(ticks) if i != 5)


def test_delay_of_n_samples_with_and_without_predictor_stamps():
    """The graph's delay semantics: a command from t_k data that reaches the robot just after
    t_{k+n-1} takes effect at t_{k+n}, stamped t_{k+n} (early, age 0) or t_k (late, age n T_s)."""
    n = 2
    for stamp, expected_status, expected_age in ((3 * T + n * T, EARLY, 0), (3 * T, LATE, n * T)):
        r = robot()
        r.advance(4 * T)  # ticks 0..4 (k + n - 1 = 4)
        assert (
            r.schedule.receive(stamp, 0.0, 2.0, received_ns=4 * T + 1_000_000).status
            == expected_status
        )
        (tick,) = r.advance(5 * T)
        assert tick.applied.tick_ns == 5 * T and tick.applied.age_ns == expected_age


def test_superseded_command_never_moves_the_robot():
    """North (stamped t_1) and east (t_2) both arrive after tick 1: at t_2 east wins, north never
    acts; a west command stamped before the one in effect is superseded too."""
    r = robot(start=(0.0, 0.0))
    r.advance(T)  # ticks 0, 1: no command yet
    assert r.schedule.receive(T, math.pi / 2, 2.0, received_ns=T + 1).status == LATE
    assert r.schedule.receive(2 * T, 0.0, 2.0, received_ns=T + 1).status == EARLY
    ticks = r.advance(4 * T)  # ticks 2, 3, 4
    assert ticks[0].applied.command.heading == 0.0 and r.schedule.superseded == 1
    r.schedule.receive(T // 2, math.pi, 2.0, received_ns=4 * T + 1)
    ticks += r.advance(6 * T)  # ticks 5, 6
    assert all(t.applied is None for t in ticks[1:])
    assert r.schedule.superseded == 2 and r.schedule.applied == 1
    assert (r.state.x, r.state.y) == (
        pytest.approx(2.0 * 0.1 * 5, abs=1e-12),
        0.0,
    )  # x(7): 5 steps east


def test_commands_out_of_bounds_are_rejected_by_kind():
    from los_robot_sim.core.command_schedule import REJECTED, CommandSchedule

    schedule = CommandSchedule(max_speed=8.0, age_limit_ns=10 * S, lead_limit_ns=60 * S)
    now = 100 * S
    assert schedule.receive(now, 0.1, 8.0, now).status != REJECTED
    assert schedule.receive(now, 0.1, -8.0, now).status != REJECTED
    assert schedule.receive(now, 0.1, 9.0, now).status == REJECTED
    assert schedule.receive(now - 11 * S, 0.1, 8.0, now).status == REJECTED
    assert schedule.receive(now + 61 * S, 0.1, 8.0, now).status == REJECTED
    assert schedule.receive(now, float("nan"), 8.0, now).status == REJECTED
    assert schedule.rejections == {
        "over speed": 1,
        "stale stamp": 1,
        "future stamp": 1,
        "non-finite": 1,
    }
    assert schedule.rejected == 4 and schedule.last_valid_received_ns == now


def test_the_robot_stops_without_commands_and_resumes_on_the_next():
    from los_robot_sim.core.command_schedule import CommandSchedule, ScheduledRobot
    from los_robot_sim.core.kinematics import RobotKinematics

    schedule = CommandSchedule()
    robot = ScheduledRobot(
        RobotKinematics((0.0, 0.0), 2.0),
        schedule,
        S // 10,
        time_origin_ns=0,
        command_timeout_ns=1 * S,
    )
    schedule.receive(0, 0.0, 2.0, 0)
    robot.advance(S)  # moving along +x at 2 m/s
    moved = robot.state.x
    assert moved > 0 and not robot.stopped
    robot.advance(3 * S)  # no command since t = 0: stopped after 1 s
    assert robot.stopped and robot.timeouts == 1 and robot.state.speed == 0.0
    x_stopped = robot.state.x
    robot.advance(4 * S)
    assert robot.state.x == x_stopped  # stands still
    schedule.receive(4 * S + S // 10, 1.5707963267948966, 2.0, 4 * S)
    robot.advance(5 * S)
    assert not robot.stopped and robot.state.y > 0.0 and robot.timeouts == 1


def test_restart_puts_the_robot_back_at_its_start_and_drops_pending_commands():
    """Time went back (a sim clock restarted): the robot starts again from the start state at
    the origin, the commands of the old timeline are gone, the counters are kept."""
    r = robot(speed=2.0)
    r.schedule.receive(0, 0.5, 2.0, received_ns=0)
    r.schedule.receive(50 * T, 1.0, 2.0, received_ns=T)  # still pending at the jump
    moved = r.advance(10 * T)
    assert moved[-1].state.x != 1.0 and r.schedule.current is not None
    assert r.restart(RobotKinematics((1.0, -1.0), 2.0)) == 1
    assert r.schedule.pending == 0 and r.schedule.current is None and r.schedule.flushed == 1
    assert r.schedule.received == 2  # counters kept
    ticks = r.advance(2 * T)  # the new run: ticks from the origin again
    assert [t.k for t in ticks] == [0, 1, 2]
    assert all((t.state.x, t.state.y, t.state.speed) == (1.0, -1.0, 0.0) for t in ticks)
    assert not r.stopped


# ------------------------------------------------------------------ ScheduledRobot: lockstep
def test_deferred_a_command_stamped_t_k_that_arrives_after_x_k_acts_from_t_k():
    """Lockstep: x(k) is reported at t_k and [t_k, t_k+1] integrated at t_k + 1 ns, so the
    command computed from x(k) (n = 0, stamped t_k, on time) acts from t_k, as offline."""
    r, eager = robot(deferred=True), robot()
    assert [t.k for t in r.advance(3 * T)] == [0, 1, 2, 3]  # x(0..3), x(3) not yet integrated
    assert r.next_tick_ns() == 3 * T + 1 and r.pending_step_ns == 3 * T + 1
    assert r.advance(3 * T) == []  # the same time again (a re-sent tick): nothing new
    r.schedule.receive(3 * T, 0.5, 2.0, received_ns=3 * T)  # on time: arrived at t_3
    assert r.advance(3 * T + 1) == [] and r.next_tick_ns() == 4 * T
    assert r.schedule.applied == 1 and r.schedule.late == 0
    (tick,) = r.advance(4 * T)
    eager.advance(3 * T)
    eager.schedule.receive(3 * T, 0.5, 2.0, received_ns=3 * T)
    eager.advance(4 * T)  # the timer-driven robot had integrated x(3) already: one tick later
    expected = (1.0 + 0.2 * math.cos(0.5), -1.0 + 0.2 * math.sin(0.5))
    assert (tick.state.x, tick.state.y) == pytest.approx(expected, abs=1e-12)
    assert (eager.state.x, eager.state.y) == pytest.approx(expected, abs=1e-12)  # x(5) there
    ticks = r.advance(7 * T)  # a jump: every tick in between integrated and reported in order
    assert [t.k for t in ticks] == [5, 6, 7] and r.pending_step_ns == 7 * T + 1
    r.restart(RobotKinematics((0.0, 0.0), 2.0))
    assert r.pending_step_ns is None and r.next_tick_ns() is None
