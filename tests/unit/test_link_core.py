"""Unit tests for los_robot_sim.core.link.DelayLine (the command link's delay queue)."""

import numpy as np
import pytest

from los_robot_sim.core.link import DelayLine

MS = 1_000_000
S = 1_000_000_000


# --------------------------------------------------------------------------- fixed delay
def test_fixed_delay_is_exact_and_nothing_leaves_early():
    line = DelayLine(0.2)
    assert line.push(b"a", 1 * S) == 1 * S + 200 * MS
    assert line.pop_due(1 * S + 200 * MS - 1) == []  # 1 ns before its time: still held
    assert line.pending == 1
    released = line.pop_due(1 * S + 200 * MS)
    assert [(p, a, r) for p, a, r in released] == [(b"a", 1 * S, 1 * S + 200 * MS)]
    assert line.pending == 0 and line.pop_due(10 * S) == []
    stats = line.stats()
    assert (stats.count, stats.mean_ns, stats.min_ns, stats.max_ns, stats.last_ns) == (
        1,
        200 * MS,
        200 * MS,
        200 * MS,
        200 * MS,
    )
    assert (line.received, line.dropped, line.released) == (1, 0, 1)


def test_zero_delay_releases_at_arrival():
    line = DelayLine(0.0)
    assert line.push("x", 5 * S) == 5 * S
    assert [r.payload for r in line.pop_due(5 * S)] == ["x"]


def test_payload_is_returned_unchanged():
    payload = bytes(range(256))
    line = DelayLine(0.05)
    line.push(payload, 0)
    (out,) = line.pop_due(S)
    assert out.payload is payload


def test_applied_delay_is_measured_at_the_pop():
    """A pop later than the release time (the node's check period) shows in the applied delay."""
    line = DelayLine(0.1)
    line.push(1, 0)
    line.push(2, 10 * MS)
    line.pop_due(113 * MS)  # both due (100 and 110 ms), popped at 113 ms
    stats = line.stats()
    assert (stats.count, stats.min_ns, stats.max_ns, stats.last_ns) == (
        2,
        103 * MS,
        113 * MS,
        103 * MS,
    )
    assert stats.mean_ns == pytest.approx(108 * MS)
    assert line.max_release_lateness_ns == 13 * MS


def test_stats_before_any_release():
    stats = DelayLine(0.1).stats()
    assert (
        stats.count == 0
        and np.isnan(stats.mean_ns)
        and stats.min_ns is None
        and stats.max_ns is None
    )


# --------------------------------------------------------------------------- order
def test_release_order_is_fifo_for_equal_delays():
    line = DelayLine(0.1)
    for i in range(10):
        line.push(i, 1 * S + i * MS)
    assert [r.payload for r in line.pop_due(1 * S + 105 * MS)] == [0, 1, 2, 3, 4, 5]
    assert [r.payload for r in line.pop_due(2 * S)] == [6, 7, 8, 9]


def test_equal_release_times_keep_arrival_order():
    line = DelayLine(0.0)
    for i in range(5):
        line.push(i, S)
    assert [r.payload for r in line.pop_due(S)] == [0, 1, 2, 3, 4]


def test_jitter_can_reorder_and_pop_is_in_release_order():
    line = DelayLine(0.1, jitter_s=0.09, seed=3)
    releases = [line.push(i, i * MS) for i in range(200)]  # 1 ms apart, jitter +-90 ms
    out = line.pop_due(10 * S)
    assert [r.release_ns for r in out] == sorted(releases)
    assert [r.payload for r in out] != list(range(200))  # the jitter did reorder some
    assert sorted(r.payload for r in out) == list(range(200))
    for r in out:
        assert r.release_ns == releases[r.payload] and r.arrival_ns == r.payload * MS


# --------------------------------------------------------------------------- jitter
def test_jitter_stays_in_bounds_and_fills_them():
    line = DelayLine(0.1, jitter_s=0.05, seed=11)
    delays = np.array([line.push(None, i * S) - i * S for i in range(5000)])
    assert delays.min() >= 50 * MS and delays.max() <= 150 * MS
    assert delays.min() < 51 * MS and delays.max() > 149 * MS  # uniform: reaches both ends
    assert delays.mean() == pytest.approx(100 * MS, abs=2 * MS)  # sd of the mean 0.4 ms
    assert np.std(delays) == pytest.approx(0.1 / np.sqrt(12) * S, rel=0.05)


def test_jitter_below_zero_is_clipped_at_zero():
    """delay 10 ms, jitter 50 ms: P(delay + u < 0) = 0.4, and those are released at arrival."""
    line = DelayLine(0.01, jitter_s=0.05, seed=5)
    delays = np.array([line.push(None, S) - S for _ in range(5000)])
    assert delays.min() == 0 and delays.max() <= 60 * MS
    assert np.mean(delays == 0) == pytest.approx(0.4, abs=0.03)


def test_same_seed_same_decisions_other_seed_other_decisions():
    def run(seed):
        line = DelayLine(0.1, jitter_s=0.02, drop_probability=0.2, seed=seed)
        return [line.push(i, i * MS) for i in range(300)]

    assert run(42) == run(42)
    assert run(42) != run(43)


def test_drop_decisions_do_not_depend_on_the_jitter_setting():
    """Each push draws (drop, jitter) whatever the settings: the same seed drops the same messages."""
    a, b = DelayLine(0.1, 0.0, 0.3, seed=9), DelayLine(0.1, 0.05, 0.3, seed=9)
    dropped_a = [a.push(i, 0) is None for i in range(500)]
    dropped_b = [b.push(i, 0) is None for i in range(500)]
    assert dropped_a == dropped_b and any(dropped_a)


# --------------------------------------------------------------------------- drops
@pytest.mark.parametrize("p", [0.05, 0.3, 0.7])
def test_drop_rate_is_close_to_p(p):
    n = 20000
    line = DelayLine(0.0, drop_probability=p, seed=2024)
    kept = sum(line.push(i, 0) is not None for i in range(n))
    sigma = np.sqrt(p * (1 - p) / n)
    assert line.dropped / n == pytest.approx(p, abs=4 * sigma)
    assert line.dropped + kept == line.received == n
    assert len(line.pop_due(0)) == kept == line.released


def test_drop_probability_zero_and_one():
    never, always = (
        DelayLine(0.0, drop_probability=0.0, seed=1),
        DelayLine(0.0, drop_probability=1.0, seed=1),
    )
    assert all(never.push(i, 0) is not None for i in range(1000))
    assert all(always.push(i, 0) is None for i in range(1000))
    assert always.dropped == 1000 and always.pop_due(10 * S) == [] and always.stats().count == 0


# --------------------------------------------------------------------------- limits and bad input
def test_full_queue_refuses_and_counts():
    line = DelayLine(1.0, max_pending=3)
    assert [line.push(i, 0) for i in range(5)] == [S, S, S, None, None]
    assert (line.overflowed, line.dropped, line.pending) == (2, 0, 3)
    assert line.next_release_ns() == S
    line.pop_due(S)
    assert line.push(9, S) == 2 * S and line.next_release_ns() == 2 * S


@pytest.mark.parametrize(
    "kwargs",
    [
        {"delay_s": -0.1},
        {"delay_s": float("nan")},
        {"delay_s": float("inf")},
        {"delay_s": 0.1, "jitter_s": -1e-3},
        {"delay_s": 0.1, "drop_probability": 1.5},
        {"delay_s": 0.1, "drop_probability": float("nan")},
        {"delay_s": 0.1, "max_pending": 0},
    ],
)
def test_invalid_configuration_is_refused(kwargs):
    with pytest.raises(ValueError):
        DelayLine(**kwargs)


def test_flush_drops_what_waits_and_reseeded_draws_repeat():
    """Time went back: the waiting payloads are dropped (counted) and, seeded again, the link
    drops and delays the new run's payloads exactly as it did the first run's."""
    line = DelayLine(0.5, jitter_s=0.2, drop_probability=0.3, seed=4)
    first = [line.push(i, i * 100 * MS) for i in range(20)]
    waiting = line.pending
    assert waiting > 0
    assert line.flush(seed=4) == waiting and line.pending == 0 and line.flushed == waiting
    again = [line.push(i, i * 100 * MS) for i in range(20)]
    assert again == first and line.received == 40
