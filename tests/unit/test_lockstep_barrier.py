"""The lockstep barrier's pure core (``los_interfaces_py.lockstep``): the counting test for
quiescence, the deadlines, restarts, and who holds the clock."""

import pytest

from los_interfaces_py.lockstep import (
    Barrier,
    LockstepError,
    StepReport,
    from_values,
    to_values,
)

TRUTH, DETECTIONS, CMD = "/target/truth", "/sensor_1/detections", "/observer/cmd"
NODES = ["/target_sim", "/sensor_1", "/observer"]
T0, T1 = 0, 100_000_000  # 0 s and 0.1 s


def rep(node, done, next_ns=None, sent=None, taken=None, incarnation="a"):
    return StepReport(node, incarnation, done, next_ns, sent or {}, taken or {})


def chain(barrier, truths, detections, taken_detections, done=T0):
    """target_sim -> sensor_1 -> observer, with the given cumulative counts."""
    barrier.report(rep("/target_sim", done, T1, sent={TRUTH: truths}))
    barrier.report(
        rep("/sensor_1", done, None, sent={DETECTIONS: detections}, taken={TRUTH: truths})
    )
    barrier.report(
        rep("/observer", done, None, sent={CMD: 0}, taken={DETECTIONS: taken_detections})
    )


def test_a_report_survives_its_diagnostic_key_values():
    report = rep("/observer", 5, 7, sent={CMD: 3}, taken={DETECTIONS: 4, TRUTH: 0})
    assert from_values("/observer", to_values(report)) == report
    idle = rep("/sensor_1", 5, None)
    assert from_values("/sensor_1", to_values(idle)) == idle


@pytest.mark.parametrize(
    "values, key",
    [
        ([("incarnation", "a"), ("done_ns", "1")], "next_ns"),
        ([("incarnation", "a"), ("done_ns", "x"), ("next_ns", "")], "done_ns"),
        ([("incarnation", "a"), ("done_ns", "1"), ("next_ns", "-3")], "next_ns"),
        ([("incarnation", "a"), ("done_ns", "1"), ("next_ns", ""), ("sent:/a", "1.5")], "sent:/a"),
    ],
)
def test_a_bad_report_is_one_error_naming_the_node_and_the_key(values, key):
    with pytest.raises(LockstepError, match=f"/observer: {key}"):
        from_values("/observer", values)


def test_the_clock_waits_for_every_expected_node_before_the_first_step():
    barrier = Barrier(NODES)
    barrier.report(rep("/target_sim", -1, T0))
    assert barrier.reasons(-1) == [
        ("/sensor_1", "has not reported"),
        ("/observer", "has not reported"),
    ]
    barrier.report(rep("/sensor_1", -1, None, taken={TRUTH: 0}))
    barrier.report(rep("/observer", -1, None, taken={DETECTIONS: 0}))
    assert barrier.may_advance(-1)


def test_time_advances_only_when_every_message_sent_has_been_taken():
    barrier = Barrier(NODES)
    chain(barrier, truths=0, detections=0, taken_detections=0, done=-1)
    # t = 0: the target publishes its truth; the sensor has not taken it yet
    barrier.report(rep("/target_sim", T0, T1, sent={TRUTH: 1}))
    assert not barrier.may_advance(T0)
    assert ("/sensor_1", "has not finished 0.000000 s") in barrier.reasons(T0)
    assert ("/sensor_1", f"1 message(s) on {TRUTH} not yet taken") in barrier.reasons(T0)
    # the sensor took it and published a detection, which the observer has not taken
    barrier.report(rep("/sensor_1", T0, None, sent={DETECTIONS: 1}, taken={TRUTH: 1}))
    assert barrier.reasons(T0) == [
        ("/observer", "has not finished 0.000000 s"),
        ("/observer", f"1 message(s) on {DETECTIONS} not yet taken"),
    ]
    barrier.report(rep("/observer", T0, None, sent={CMD: 1}, taken={DETECTIONS: 1}))
    assert barrier.may_advance(T0)


def test_a_message_taken_before_its_publishers_report_arrived_holds_the_clock():
    """The sensor's report (sent 1) is still on its way while the observer's (took 1) is in:
    the counts do not balance, so the clock waits rather than advance past a message."""
    barrier = Barrier(NODES)
    chain(barrier, truths=1, detections=0, taken_detections=1)
    assert barrier.reasons(T0) == [
        ("/observer", f"took 1 message(s) on {DETECTIONS} not yet reported sent")
    ]


def test_the_clock_steps_to_the_earliest_deadline_but_never_past_one_step():
    barrier = Barrier(NODES, step_ns=T1)
    barrier.report(rep("/target_sim", T0, 50_000_000))
    barrier.report(rep("/sensor_1", T0, 70_000_000))
    barrier.report(rep("/observer", T0, None))
    assert barrier.next_time(T0) == 50_000_000
    assert barrier.next_time(60_000_000) == 70_000_000
    assert barrier.next_time(80_000_000) == 80_000_000 + T1  # no deadline left: one step
    with pytest.raises(LockstepError, match="no participant has a deadline"):
        Barrier(NODES).next_time(T0)


def test_a_restarted_subscriber_does_not_await_what_was_sent_while_it_was_gone():
    barrier = Barrier(NODES)
    chain(barrier, truths=5, detections=5, taken_detections=5)
    barrier.report(rep("/sensor_1", T0, None, sent={DETECTIONS: 7}, taken={TRUTH: 5}))
    # the observer died after taking 5; a new one reports, having taken none
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 0}, incarnation="b"))
    assert barrier.restarts == {"/observer": 1}
    assert barrier.may_advance(T0)
    # from now on it is awaited as before
    barrier.report(rep("/sensor_1", T0, None, sent={DETECTIONS: 8}, taken={TRUTH: 5}))
    assert barrier.reasons(T0) == [("/observer", f"1 message(s) on {DETECTIONS} not yet taken")]
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 1}, incarnation="b"))
    assert barrier.may_advance(T0)


def test_a_restarted_publisher_keeps_what_it_sent_counted_also_after_its_last_report():
    barrier = Barrier(NODES)
    chain(barrier, truths=3, detections=3, taken_detections=3)
    # the sensor sent a 4th detection, the observer took it, the sensor died before reporting
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 4}))
    assert not barrier.may_advance(T0)
    barrier.report(
        rep("/sensor_1", T0, None, sent={DETECTIONS: 0}, taken={TRUTH: 0}, incarnation="b")
    )
    assert barrier.sent_total(DETECTIONS) == 4
    assert barrier.may_advance(T0)
    barrier.report(
        rep("/sensor_1", T0, None, sent={DETECTIONS: 1}, taken={TRUTH: 0}, incarnation="b")
    )
    assert barrier.reasons(T0) == [("/observer", f"1 message(s) on {DETECTIONS} not yet taken")]


def test_a_node_started_by_hand_joins_by_reporting():
    barrier = Barrier(["/target_sim"])
    barrier.report(rep("/target_sim", T0, T1, sent={TRUTH: 1}))
    assert barrier.may_advance(T0)
    barrier.start()
    barrier.report(rep("/target_sim", T1, 2 * T1, sent={TRUTH: 2}))
    barrier.report(rep("/my_sensor", -1, None, taken={TRUTH: 0}))  # joins: 2 truths unseen
    assert barrier.participants == ["/target_sim", "/my_sensor"]
    assert barrier.reasons(T1) == [("/my_sensor", "has not finished 0.100000 s")]
    barrier.report(rep("/my_sensor", T1, None, taken={TRUTH: 0}))
    assert barrier.may_advance(T1)


def test_holders_keep_the_wall_time_they_began_to_hold_the_clock():
    barrier = Barrier(NODES)
    chain(barrier, truths=1, detections=1, taken_detections=0)
    first = barrier.holders(T0, now=10.0)
    assert [(h.node, h.since) for h in first] == [("/observer", 10.0)]
    assert [(h.node, h.since) for h in barrier.holders(T0, now=12.5)] == [("/observer", 10.0)]
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 1}))
    assert barrier.holders(T0, now=13.0) == []
    chain(barrier, truths=2, detections=2, taken_detections=1)
    assert [h.since for h in barrier.holders(T0, now=20.0)] == [20.0]


def test_a_left_report_survives_its_key_values_and_retires_the_node():
    from los_interfaces_py.lockstep import DepartureWatch, left_report

    assert from_values("/observer", to_values(left_report("/observer"))) == left_report(
        "/observer"
    )
    barrier = Barrier(NODES)
    chain(barrier, truths=2, detections=2, taken_detections=1)
    assert not barrier.may_advance(T0)
    barrier.report(left_report("/observer"))  # stopped on purpose: no longer awaited
    assert barrier.participants == ["/target_sim", "/sensor_1"]
    assert barrier.may_advance(T0)
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 1}))  # a late report: ignored
    assert barrier.participants == ["/target_sim", "/sensor_1"]
    watch = DepartureWatch()
    assert watch.gone(["/a", "/b"], ["/b"], now=1.0) == [("/a", 0.0)]
    assert watch.gone(["/a", "/b"], [], now=3.0) == [("/a", 2.0), ("/b", 0.0)]
    assert watch.gone(["/a"], ["/a"], now=4.0) == []
    assert watch.gone(["/a"], [], now=5.0) == [("/a", 0.0)]


def test_a_node_that_has_not_ticked_yet_announces_itself_with_done_minus_one():
    from los_interfaces_py.lockstep import NOT_STARTED

    hello = rep("/observer", NOT_STARTED, None, taken={DETECTIONS: 0})
    assert from_values("/observer", to_values(hello)) == hello
    with pytest.raises(LockstepError, match="done_ns: must be >= 0"):
        from_values("/observer", [("incarnation", "a"), ("done_ns", "-2"), ("next_ns", "")])


def test_what_a_killed_publisher_reported_sent_and_nobody_took_is_not_awaited():
    """The observer reported 4 commands sent, the link took 3 and the 4th was lost with the
    process: its successor's first report retires it and the link is not held for ever."""
    link = "/command_link"
    barrier = Barrier(["/observer", link])
    barrier.report(rep("/observer", T0, None, sent={CMD: 4}))
    barrier.report(rep(link, T0, None, taken={CMD: 3}))
    assert barrier.reasons(T0) == [(link, f"1 message(s) on {CMD} not yet taken")]
    barrier.report(rep("/observer", T0, None, incarnation="b"))
    assert barrier.may_advance(T0)
    barrier.report(rep("/observer", T0, None, sent={CMD: 1}, incarnation="b"))
    assert barrier.reasons(T0) == [(link, f"1 message(s) on {CMD} not yet taken")]
    barrier.report(rep(link, T0, None, taken={CMD: 4}))  # the successor's first command
    assert barrier.may_advance(T0)


def test_a_late_report_of_a_restarted_nodes_old_incarnation_is_ignored():
    """A killed process's last report can reach the clock after its successor's first one: it
    must not retire the successor (its counts would be counted twice and awaited for ever)."""
    barrier = Barrier(NODES)
    chain(barrier, truths=5, detections=5, taken_detections=5)
    late = rep("/observer", T0, None, sent={CMD: 3}, taken={DETECTIONS: 5})
    barrier.report(rep("/observer", T0, None, taken={DETECTIONS: 0}, incarnation="b"))
    total = barrier.sent_total(CMD)
    barrier.report(late)  # incarnation "a", already retired
    assert barrier.latest["/observer"].incarnation == "b"
    assert barrier.restarts == {"/observer": 1}
    assert barrier.sent_total(CMD) == total
    assert barrier.may_advance(T0)
