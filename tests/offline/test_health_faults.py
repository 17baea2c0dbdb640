"""Issue 11, item 4: one sensor's detections replaced for 20 s by plausible wrong values, in the
offline simulator (the range_sensor node's Corruptor, the observer's health monitor): on a
scenario whose other sensors can carry the fusion, the fused RMSE stays within 10 % of the
clean run and the capture within 0.5 s, for every kind of corruption; the sensor is left out
at its first corrupted report and taken back W reports after the corruption ends.

Numbers are printed (pytest -s)."""

import numpy as np
import pytest
from support import REDUNDANT_SCENARIO

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import simulate_batch
from los_observer.simulation.offline import run_result, simulate
from los_target_sim.core.corruption import CORRUPTION_KINDS, CorruptionSpec

START, END = 5.0, 25.0


@pytest.fixture(scope="module")
def redundant():
    scenario = scenarios.load(REDUNDANT_SCENARIO)
    return scenario, simulate(scenario, with_centralised=False)


@pytest.fixture(scope="module")
def corrupted(redundant):
    """kind -> the batched run (as ``simulate`` runs it) with sensor_2 corrupted that way."""
    scenario, _ = redundant
    return {
        kind: simulate_batch(
            scenario,
            [None],
            with_centralised=False,
            corruptions={"sensor_2": CorruptionSpec(((START, END),), kind)},
        )
        for kind in CORRUPTION_KINDS
    }


def out_steps(history, track, sensor):
    """The times [s] at which ``sensor`` (index) was out of the track's fusion."""
    return history.t[getattr(history, track).in_fusion[:, sensor] == 0]


@pytest.mark.parametrize("kind", CORRUPTION_KINDS)
def test_one_of_four_sensors_corrupted_for_20_s_costs_under_10_percent(
    redundant, corrupted, kind
):
    scenario, clean = redundant
    assert scenario.estimation.health_window == scenarios.HEALTH_WINDOW
    result = run_result(corrupted[kind], 0, with_centralised=False)
    h = result.history
    ratio = result.target_rmse["fused"] / clean.target_rmse["fused"]
    out = out_steps(h, "target", 1)
    print(
        f"\n{kind}: fused RMSE {result.target_rmse['fused']:.4f} m "
        f"(clean {clean.target_rmse['fused']:.4f}, x{ratio:.3f}); capture "
        f"{result.capture_time:.2f} s (clean {clean.capture_time:.2f}); "
        f"sensor_2 out {out.min():.1f}-{out.max():.1f} s"
    )
    assert result.captured and abs(result.capture_time - clean.capture_time) <= 0.5
    assert ratio <= 1.10
    # Out from its first corrupted report until 20 consistent reports (10 s) followed the fault.
    sample_time = scenario.sample_time
    expected = np.arange(START, END + (scenarios.HEALTH_WINDOW - 1) * sample_time, sample_time)
    for track in ("target", "robot"):
        np.testing.assert_allclose(out_steps(h, track, 1), expected)
        for other in (0, 2, 3):
            assert not len(out_steps(h, track, other)), (track, other)
    assert result.target_rmse["sensor_2"] > 5.0  # its own filter, out of the fusion, drifted


def test_without_the_monitor_the_gate_alone_lets_the_spoofed_values_in(redundant):
    scenario, clean = redundant
    gate_only = simulate(
        scenario.with_estimation(health_window=0),
        with_centralised=False,
        corruptions={"sensor_2": CorruptionSpec(((START, END),), "random")},
    )
    print(
        f"\ngate only: fused RMSE {gate_only.target_rmse['fused']:.3f} m, "
        f"capture {gate_only.capture_time}"
    )
    assert gate_only.target_rmse["fused"] > 2.0 * clean.target_rmse["fused"]


def test_the_evaluation_counts_the_reports_a_sensor_was_left_out(corrupted):
    """``estimation.left_out_fractions``: the corrupted sensor's share of reports out of the
    fusion is what the history says; the healthy ones' is 0 (the goals table's column)."""
    from los_observer.evaluation.estimation import estimation_metrics

    result = corrupted["offset"]
    track = estimation_metrics(result).tracks["target"]
    h = result.history
    active = np.asarray(h.active, dtype=bool)
    out = active & (h.target.in_fusion[..., 1] == 0)
    assert track.left_out["sensor_2"] == pytest.approx(out.sum() / active.sum())
    assert track.left_out["sensor_2"] > 0.1
    assert [track.left_out[s] for s in ("sensor_1", "sensor_3", "sensor_4")] == [0.0] * 3
    assert estimation_metrics(result).summary().target.left_out == track.left_out
