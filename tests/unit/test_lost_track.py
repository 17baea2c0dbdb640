"""The "lost track" measure of the evaluation (``evaluation.lost_track``): a run whose fused
target estimate stays more than 5 sqrt(tr P_pos) or 10 m off for more than 2 s."""

import dataclasses

import numpy as np

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import lost_track
from los_observer.simulation.batch import simulate_batch


def test_the_longest_spell_counts_consecutive_steps_per_run():
    off = np.array([[0, 1, 1, 0, 1, 1, 1, 0], [0, 0, 0, 0, 0, 0, 0, 0], [1] * 8], dtype=bool)
    np.testing.assert_array_equal(lost_track.longest_spell(off), [3, 0, 8])


def shifted(result, run, start, stop, metres):
    """The result with run ``run``'s fused target estimate moved ``metres`` east over the
    steps start .. stop - 1."""
    fused = result.history.target.fused.copy()
    fused[run, start:stop, 0] += metres
    target = dataclasses.replace(result.history.target, fused=fused)
    return dataclasses.replace(result, history=dataclasses.replace(result.history, target=target))


def test_a_run_is_lost_only_when_its_estimate_stays_off_for_more_than_two_seconds():
    scenario = scenarios.load("6.3a").with_default_estimator()
    result = simulate_batch(scenario, [0, 1, 2])
    skip = int(round(2.0 / scenario.sample_time))
    assert lost_track.lost_runs(result, skip) == 0  # the default estimator keeps 6.3a
    steps = int(round(lost_track.LOST_SECONDS / scenario.sample_time))
    # 30 m off (above 10 m) for 2 s exactly: not lost; for a step more: lost
    assert lost_track.lost_runs(shifted(result, 1, 50, 50 + steps, 30.0), skip) == 0
    assert lost_track.lost_runs(shifted(result, 1, 50, 51 + steps, 30.0), skip) == 1
    # before the skip it does not count
    assert lost_track.lost_runs(shifted(result, 2, 0, skip, 30.0), skip) == 0
