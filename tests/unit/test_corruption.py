"""Fault injection by corrupted detections (los_target_sim/core/corruption.py): each kind's
values, the seeding (one run alone draws what it draws among many), the intervals, and the
batched simulator taking a corruption through the same Corruptor."""

import math

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import simulate_batch
from los_target_sim.core.corruption import (
    CorruptionError,
    CorruptionSpec,
    Corruptor,
    corrupted_values,
)
from los_target_sim.core.sensor import sensor_seed

CLEAN = np.array([[[100.0, 0.5], [20.0, -3.0]]])  # (1 run, target and robot, [range, bearing])


def test_offset_adds_to_range_and_bearing_and_wraps():
    spec = CorruptionSpec(((0.0, 1.0),), "offset", offset=(10.0, 0.2))
    out = corrupted_values(spec, CLEAN, None, None)
    np.testing.assert_allclose(out[0, 0], [110.0, 0.7])
    assert out[0, 1, 0] == 30.0 and out[0, 1, 1] == pytest.approx(-3.0 + 0.2)
    assert (
        corrupted_values(
            CorruptionSpec(((0.0, 1.0),), "offset", offset=(-500.0, 0.0)), CLEAN, None, None
        )[0, 0, 0]
        == 0.0
    )  # a range stays >= 0


def test_random_values_are_finite_within_the_range_limit_and_any_bearing():
    spec = CorruptionSpec(((0.0, 1000.0),), "random", max_range=300.0)
    corruptor = Corruptor(spec, 0.5, [sensor_seed(2, None)])
    draws = np.concatenate([corruptor.apply(k, CLEAN) for k in range(500)])
    assert (
        np.all(np.isfinite(draws)) and draws[..., 0].min() >= 0.0 and draws[..., 0].max() < 300.0
    )
    assert (
        draws[..., 1].min() < -3.0
        and draws[..., 1].max() > 3.0
        and np.all(np.abs(draws[..., 1]) <= math.pi)
    )
    assert corruptor.corrupted == 500


def test_stale_replays_the_clean_detections_of_the_delay_before():
    corruptor = Corruptor(CorruptionSpec(((5.0, 10.0),), "stale", stale_delay=2.0), 0.5, [1])
    published = [corruptor.apply(k, CLEAN + k) for k in range(20)]
    for k in range(20):
        source = k - 4 if 10 <= k < 20 else k  # 2 s = 4 steps back, in [5, 10) s
        np.testing.assert_allclose(published[k][..., 0], CLEAN[..., 0] + source)
        np.testing.assert_allclose(np.cos(published[k][..., 1]), np.cos(CLEAN[..., 1] + source))


def test_outside_its_intervals_the_stream_is_unchanged():
    corruptor = Corruptor(CorruptionSpec(((1.0, 2.0), (3.0, 3.5)), "random"), 0.5, [1])
    changed = [not np.array_equal(corruptor.apply(k, CLEAN), CLEAN) for k in range(10)]
    assert changed == [False, False, True, True, False, False, True, False, False, False]


def test_one_run_draws_the_same_alone_as_among_many():
    """The node (one run) and the batched simulator (M runs) see the same values per run."""
    spec = CorruptionSpec(((0.0, 10.0),), "random", seed=3)
    many = Corruptor(spec, 0.1, [sensor_seed(2, s) for s in (4, 5, 6)])
    alone = Corruptor(spec, 0.1, [sensor_seed(2, 5)])
    clean3 = np.repeat(CLEAN, 3, axis=0)
    for k in range(20):
        np.testing.assert_array_equal(many.apply(k, clean3)[1], alone.apply(k, CLEAN)[0])
    other_seed = Corruptor(
        CorruptionSpec(((0.0, 10.0),), "random", seed=4), 0.1, [sensor_seed(2, 5)]
    )
    assert not np.array_equal(other_seed.apply(3, CLEAN), alone.apply(3, CLEAN))


@pytest.mark.parametrize(
    "changes, named",
    [
        (dict(kind="jam"), "corruption"),
        (dict(intervals=((2.0, 1.0),)), "corrupt_intervals"),
        (dict(offset=(1.0, math.nan)), "corrupt_offset"),
        (dict(max_range=0.0), "corrupt_max_range"),
        (dict(stale_delay=-1.0), "corrupt_stale_delay"),
        (dict(seed=-1), "corrupt_seed"),
    ],
)
def test_invalid_settings_name_the_setting(changes, named):
    with pytest.raises(CorruptionError, match=f"^{named}:"):
        CorruptionSpec(**{"intervals": ((0.0, 1.0),), **changes})


def test_the_batched_simulator_corrupts_through_the_corruptor_and_the_monitor_leaves_it_out():
    """6.4 with the default estimator, sensor_2 spoofed in [5, 20) s: the monitor leaves it out
    of both tracks at its first corrupted report, the fused target error stays within twice the
    clean run's and the capture within 0.5 s. (With the default estimator's noise chosen for
    6.4, the gate alone also holds here: measured worst fused error 0.65 m gate only, 0.68 m
    with the monitor, 0.60 m clean; the monitor's own test is the synthetic bias.)"""
    scenario = scenarios.load("6.4").with_default_estimator()
    corrupt = {"sensor_2": CorruptionSpec(((5.0, 20.0),), "random")}
    clean = simulate_batch(scenario, [None], with_centralised=False)
    spoofed = simulate_batch(scenario, [None], with_centralised=False, corruptions=corrupt)
    gate_only = simulate_batch(
        scenario.with_estimation(health_window=0),
        [None],
        with_centralised=False,
        corruptions=corrupt,
    )
    h = spoofed.history
    assert h.t[np.flatnonzero(h.target.in_fusion[0, :, 1] == 0)[0]] == 5.0
    assert (h.robot.in_fusion[0, 10:30, 1] == 0).all() and (h.target.in_fusion[0, :, 0] == 1).all()

    def worst_error(result):
        return np.nanmax(
            np.hypot(*(result.history.target.fused[0] - result.history.target_true)[:, [0, 2]].T)
        )

    assert worst_error(spoofed) < 2.0 * worst_error(clean)
    assert abs(spoofed.capture_time[0] - clean.capture_time[0]) < 0.5
    assert gate_only.captured[0]
    with pytest.raises(CorruptionError, match="no sensor 'sensor_9'"):
        simulate_batch(scenario, [None], corruptions={"sensor_9": corrupt["sensor_2"]})
