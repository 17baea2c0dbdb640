"""The benchmarks' pure helpers (los_observer.benchmarks.stats): percentiles, the log-log growth
fit and the rate search. The benchmarks' figures themselves are printed, never asserted."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from los_observer.benchmarks import stats
from los_observer.benchmarks.probe import GroupArrivals, header_stamp_ns


# ------------------------------------------------------------------ percentiles
def test_percentile_by_hand():
    data = [4.0, 1.0, 3.0, 2.0]
    assert stats.percentile(data, 0) == 1.0
    assert stats.percentile(data, 100) == 4.0
    assert stats.percentile(data, 50) == 2.5  # between 2 and 3
    assert stats.percentile(data, 90) == pytest.approx(3.7)  # position 2.7: 3 + 0.7 (4 - 3)
    assert stats.percentile([7.0], 99) == 7.0
    assert math.isnan(stats.percentile([], 50))
    with pytest.raises(ValueError):
        stats.percentile(data, 101)


@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=60), st.floats(0, 100))
def test_percentile_equals_numpy_linear(values, q):
    assert stats.percentile(values, q) == pytest.approx(
        np.percentile(values, q), rel=1e-9, abs=1e-6
    )


def test_summary():
    s = stats.summarise(list(range(1, 101)))  # 1 .. 100
    assert (s.count, s.p50, s.max, s.mean) == (100, 50.5, 100.0, 50.5)
    assert s.p90 == pytest.approx(90.1) and s.p99 == pytest.approx(99.01)
    empty = stats.summarise([])
    assert empty.count == 0 and math.isnan(empty.p50) and math.isnan(empty.max)


# ------------------------------------------------------------------ growth exponent
@pytest.mark.parametrize("exponent", [0.0, 0.5, 1.0, 2.0, 2.7])
def test_growth_exponent_recovers_a_power_law(exponent):
    sizes = [1, 2, 4, 8, 16]
    assert stats.growth_exponent(sizes, [3e-4 * n**exponent for n in sizes]) == pytest.approx(
        exponent, abs=1e-12
    )


def test_growth_exponent_is_the_least_squares_slope():
    sizes, times = [1, 2, 4, 8], [1.0, 2.2, 3.9, 8.5]
    slope = np.polyfit(np.log(sizes), np.log(times), 1)[0]
    assert stats.growth_exponent(sizes, times) == pytest.approx(slope, rel=1e-12)


def test_growth_exponent_rejects_bad_input():
    for sizes, times in (
        ([1, 2], [1.0]),
        ([2, 2], [1.0, 2.0]),
        ([1, 2], [0.0, 1.0]),
        ([0, 2], [1.0, 2.0]),
    ):
        with pytest.raises(ValueError):
            stats.growth_exponent(sizes, times)


# ------------------------------------------------------------------ rate search
def drive(search: stats.RateSearch, threshold: float) -> list[float]:
    """Run the search against a graph that passes every rate <= threshold."""
    tried = []
    while (rate := search.next_rate()) is not None:
        tried.append(rate)
        search.record(rate, rate <= threshold)
    return tried


def test_rate_search_doubles_then_bisects():
    search = stats.RateSearch(start=4.0, max_rate=128.0, rel_tol=0.1, max_runs=20)
    tried = drive(search, threshold=19.0)
    assert tried[:4] == [4.0, 8.0, 16.0, 32.0]  # doubling until the first fail
    assert tried[4:] == [24.0, 20.0, 18.0, 19.0]  # bisection between 16 (pass) and 32 (fail)
    assert search.answer == 19.0
    assert search.lowest_fail == 20.0 and (20.0 - 19.0) <= 0.1 * 19.0


def test_rate_search_stops_at_max_rate_when_everything_passes():
    search = stats.RateSearch(start=2.0, max_rate=20.0)
    assert drive(search, threshold=1e9) == [2.0, 4.0, 8.0, 16.0, 20.0]
    assert search.answer == 20.0 and search.lowest_fail is None


def test_rate_search_halves_when_the_start_fails():
    search = stats.RateSearch(start=8.0, min_rate=0.5, rel_tol=0.1, max_runs=20)
    tried = drive(search, threshold=3.0)
    assert tried[:3] == [8.0, 4.0, 2.0]  # halving until a pass
    assert tried[3] == 3.0  # then bisection between 2 and 4
    assert search.answer == 3.0


def test_rate_search_reports_none_when_nothing_passes():
    search = stats.RateSearch(start=2.0, min_rate=0.5)
    assert drive(search, threshold=0.1) == [2.0, 1.0, 0.5]
    assert search.answer is None


def test_rate_search_respects_max_runs_and_bracket():
    search = stats.RateSearch(start=1.0, max_rate=1024.0, rel_tol=1e-6, max_runs=6)
    tried = drive(search, threshold=300.0)
    assert len(tried) == 6
    assert search.answer == max(r for r in tried if r <= 300.0)
    assert all(r > 300.0 for r in tried if r > search.answer)


def test_rate_search_answer_ignores_a_flaky_pass_above_a_fail():
    search = stats.RateSearch(start=4.0)
    for rate, ok in ((4.0, True), (8.0, False), (6.0, True), (10.0, True)):
        search.record(rate, ok)
    assert search.answer == 6.0  # the pass at 10 lies above the fail at 8
    assert search.next_rate() == 7.0


def test_rate_search_rejects_bad_settings():
    with pytest.raises(ValueError):
        stats.RateSearch(start=200.0, max_rate=128.0)
    with pytest.raises(ValueError):
        stats.RateSearch(rel_tol=0.0)


# ------------------------------------------------------------------ latency matching (pure parts of the probe)
def test_header_stamp_from_cdr_bytes():
    little = (
        bytes([0, 1, 0, 0]) + (12).to_bytes(4, "little", signed=True) + (345).to_bytes(4, "little")
    )
    big = bytes([0, 0, 0, 0]) + (12).to_bytes(4, "big", signed=True) + (345).to_bytes(4, "big")
    assert header_stamp_ns(little + b"\x00" * 8) == 12_000_000_345
    assert header_stamp_ns(big + b"\x00" * 8) == 12_000_000_345


def test_latencies_match_commands_to_detections_by_stamp():
    arrivals = GroupArrivals()
    for k in range(5):
        stamp = k * 100_000_000
        arrivals.detections[stamp] += [10.0 + k, 10.0 + k + 0.002]  # two sensors, 2 ms apart
        arrivals.observer_cmd[stamp] = 10.0 + k + 0.007
        if k != 3:
            arrivals.robot_cmd[stamp] = 10.0 + k + 0.009
    lat = arrivals.latencies(warmup=1)
    assert lat["e2e_last"] == pytest.approx([0.007] * 3)  # samples 1, 2, 4
    assert lat["e2e_first"] == pytest.approx([0.009] * 3)
    assert lat["observer"] == pytest.approx([0.005] * 4)
    assert lat["link"] == pytest.approx([0.002] * 3)
    assert arrivals.unanswered(warmup=1) == 1  # sample 3 got no robot/cmd


def _run(late="0", missing="0", achieved="8.0"):
    return {
        "robot": {"commands_late": late, "commands_applied": "49"},
        "observer": {"fused_with_missing_sensor": missing, "samples_fused": "49"},
        "clock": {"achieved_rate_factor": achieved, "slipped_steps": "0"},
        "captured": True,
        "capture_time": 23.84,
    }


def test_rate_judge_needs_no_late_command_no_missing_sensor_and_the_clock_at_the_rate():
    from los_observer.benchmarks.rate_bench import judge

    assert judge(_run(), 0, 23.84, rate=8.0)[0]
    assert not judge(_run(late="1"), 0, 23.84, rate=8.0)[0]
    assert not judge(_run(missing="2"), 0, 23.84, rate=8.0)[0]
    ok, counters = judge(_run(achieved="5.0"), 0, 23.84, rate=8.0)  # the clock slowed down: not x8
    assert not ok and counters["failure"] == "clock ran at x5.00"
    assert not judge(None, 1)[0]
