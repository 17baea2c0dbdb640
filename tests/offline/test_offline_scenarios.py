"""The offline simulator on the paper's scenarios: capture, fusion gain, predictor gain.

Numbers are printed (run pytest with -s to see them); the assertions are the issue's checks.
"""

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import simulate_batch
from los_observer.simulation.offline import run_result, simulate

MONTE_CARLO_RUNS = 20


@pytest.mark.parametrize("name", scenarios.list_bundled())
def test_robot_captures_the_target_in_every_paper_scenario(name):
    scenario = scenarios.load(name)
    result = simulate(scenario)
    print(
        f"\n{name}: captured={result.captured} t={result.capture_time} "
        f"miss={result.miss_distance:.3f} m LOS dev rms={result.los_deviation_rms:.3f} m"
    )
    assert result.captured
    assert result.miss_distance <= scenario.capture_radius
    assert result.saturated_steps == 0
    # The branch matches the sign of v_R: the robot moved outward (r_R grew) on average.
    h = result.history
    observer = np.asarray(scenario.observer)
    r_robot = np.hypot(h.robot_true[:, 0] - observer[0], h.robot_true[:, 2] - observer[1])
    assert r_robot[-1] > r_robot[0]


@pytest.mark.parametrize("name", ["6.3a", "6.3b"])
def test_fused_rmse_beats_each_single_sensor_over_monte_carlo(name):
    scenario = scenarios.load(name)
    # batched: the same runs as simulate's one at a time (tests/unit/test_batch.py)
    batch = simulate_batch(scenario, range(MONTE_CARLO_RUNS))
    results = [run_result(batch, m) for m in range(MONTE_CARLO_RUNS)]
    assert all(r.captured for r in results)

    def pooled(key):
        return float(np.sqrt(np.mean([r.target_rmse[key] ** 2 for r in results])))

    fused = pooled("fused")
    locals_ = {s.name: pooled(s.name) for s in scenario.sensors}
    central = pooled("centralised")
    print(
        f"\n{name}: target position RMSE over {MONTE_CARLO_RUNS} runs: fused {fused:.3f} m, "
        f"centralised {central:.3f} m, " + ", ".join(f"{k} {v:.3f} m" for k, v in locals_.items())
    )
    for value in locals_.values():
        assert fused < value
    # Per run, too: the fusion is below the best local filter in most runs.
    wins = sum(r.target_rmse["fused"] < min(r.target_rmse[s] for s in locals_) for r in results)
    assert wins >= 0.8 * MONTE_CARLO_RUNS


def test_predictor_gives_smaller_los_deviation_than_no_compensation_in_6_4():
    scenario = scenarios.load("6.4")
    assert scenario.delay.steps == 2
    with_predictor, without = (
        [run_result(batch, m, with_centralised=False) for m in range(MONTE_CARLO_RUNS)]
        for batch in (
            simulate_batch(scenario, range(MONTE_CARLO_RUNS), predictor=on, with_centralised=False)
            for on in (True, False)
        )
    )
    dev_on = np.mean([r.los_deviation_rms for r in with_predictor])
    dev_off = np.mean([r.los_deviation_rms for r in without])
    t_on = np.mean([r.capture_time for r in with_predictor if r.captured])
    t_off = np.mean([r.capture_time for r in without if r.captured])
    print(
        f"\n6.4 over {MONTE_CARLO_RUNS} runs: LOS deviation rms {dev_on:.3f} m with the "
        f"predictor, {dev_off:.3f} m without; capture time {t_on:.2f} s vs {t_off:.2f} s; "
        f"captured {sum(r.captured for r in with_predictor)} vs {sum(r.captured for r in without)}"
    )
    assert all(r.captured for r in with_predictor)
    assert dev_on < dev_off
    assert (
        sum(a.los_deviation_rms < b.los_deviation_rms for a, b in zip(with_predictor, without))
        >= 0.8 * MONTE_CARLO_RUNS
    )


def test_same_seed_same_run_and_different_seed_different_noise():
    scenario = scenarios.load("6.3a")
    a, b, c = (
        simulate(scenario, run_seed=1),
        simulate(scenario, run_seed=1),
        simulate(scenario, run_seed=2),
    )
    np.testing.assert_array_equal(a.history.target.fused, b.history.target.fused)
    assert not np.array_equal(a.history.target.fused[:10], c.history.target.fused[:10])


def test_command_delay_is_applied_n_steps_late():
    scenario = scenarios.load("6.4")
    result = simulate(scenario, predictor=True, with_centralised=False)
    h = result.history
    n = scenario.delay.steps
    assert np.all(np.isnan(h.applied_heading[:n]))  # nothing has arrived yet: the robot waits
    np.testing.assert_array_equal(
        h.robot_true[: n + 1, [0, 2]], np.repeat(h.robot_true[:1, [0, 2]], n + 1, axis=0)
    )
    np.testing.assert_allclose(h.applied_heading[n:], h.commanded_heading[:-n])


def test_paper_law_without_correction_drifts_more_than_with_it():
    """k = 0 is the paper's law; in discrete time its LOS deviation grows (reported, not
    hidden)."""
    scenario = scenarios.load("6.2a")
    corrected = simulate(
        scenario.with_overrides(guidance=scenarios.GuidanceSpec("truth", 0.5)),
        with_centralised=False,
    )
    assert corrected.captured
    # The same time span for both: k = 0 never captures and would run to the duration.
    paper = simulate(
        scenario.with_overrides(
            guidance=scenarios.GuidanceSpec("truth", 0.0), duration=corrected.capture_time
        ),
        with_centralised=False,
    )
    print(
        f"\n6.2a ideal state feedback: LOS deviation max {paper.los_deviation_max:.3f} m "
        f"with k = 0, {corrected.los_deviation_max:.3f} m with k = 0.5"
    )
    assert corrected.los_deviation_max < paper.los_deviation_max


@pytest.mark.parametrize("n_sensors", [1, 3, 4])
def test_any_number_of_sensors_works(n_sensors):
    """The scenario's sensor list may hold any number of sensors, at different rates."""
    import yaml

    raw = yaml.safe_load(scenarios.bundled_path("6.3a").read_text())
    base = raw["sensors"]
    raw["sensors"] = [
        dict(
            base[i % 2],
            name=f"s{i}",
            position=[base[i % 2]["position"][0] + 15.0 * i, base[i % 2]["position"][1]],
            seed=10 + i,
            rate=10.0 if i % 2 == 0 else 5.0,
        )
        for i in range(n_sensors)
    ]
    raw["provenance"] = {}
    scenario = scenarios.from_mapping(raw)
    results = [simulate(scenario, run_seed=s, with_centralised=False) for s in range(5)]
    assert all(r.captured for r in results)
    h = results[0].history
    assert h.target.local.shape[1] == n_sensors
    np.testing.assert_allclose(np.nansum(h.target.weights, axis=1)[1:], 1.0)
    if n_sensors > 1:
        fused = np.sqrt(np.mean([r.target_rmse["fused"] ** 2 for r in results]))
        best = min(
            np.sqrt(np.mean([r.target_rmse[f"s{i}"] ** 2 for r in results]))
            for i in range(n_sensors)
        )
        assert fused < best
