"""The batched Monte Carlo simulator (the one core, M runs at once) equals, run by run and on
the same seeds, the independent per-run reference on filterpy (tests/reference: the observer
as written before the core was unified), and the offline simulator of one run.

Tolerance 1e-9 absolute, or relative for values above 1 (np.allclose with rtol = atol = 1e-9),
on every recorded array and on the capture numbers. One exception, stated: in 6.2b the robot
starts on sensor_1 (a range-0 detection; the bearing Jacobian is clamped at 1e6 1/m), so the
robot's centralised estimate, a reference that guidance does not use, amplifies rounding
differences between two implementations (here numpy's batched linear algebra and filterpy's)
to about 1e-4 relative; against the reference it is compared at 1e-3, and between the batched
and the one-run simulator (the same code) at 1e-6.
"""

import dataclasses
from operator import attrgetter

import numpy as np
import pytest
from reference.offline import simulate as reference_simulate

from los_interfaces_py import family
from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import effect_steps, simulate_batch
from los_observer.simulation.offline import simulate

FIELDS = [
    "robot_true",
    "target.local",
    "target.local_cov",
    "target.fused",
    "target.fused_cov",
    "target.centralised",
    "target.centralised_cov",
    "robot.local",
    "robot.fused",
    "robot.centralised",
    "commanded_heading",
    "los_deviation",
    "distance",
    "saturated",
    "target.weights",
    "applied_heading",
]


def assert_equal_to_per_run(
    batch, scenario, seeds, rtol=1e-9, overrides=None, reference_overrides=None, **kwargs
):
    """Each run of ``batch`` against the filterpy reference and against the one-run simulator."""
    for simulator, tolerances in (
        (reference_simulate, reference_overrides or overrides),
        (simulate, overrides),
    ):
        _assert_runs_equal(batch, scenario, seeds, simulator, rtol, tolerances, **kwargs)


def _assert_runs_equal(batch, scenario, seeds, simulator, rtol, overrides, **kwargs):
    for m, seed in enumerate(seeds):
        single = simulator(scenario, run_seed=seed, **kwargs)
        steps = len(single.history.t)
        assert batch.history.active[m].sum() == steps and batch.history.active[m, :steps].all()
        for name in FIELDS:
            tol = (overrides or {}).get(name, rtol)
            got, want = (
                attrgetter(name)(batch.history)[m, :steps],
                attrgetter(name)(single.history),
            )
            assert np.allclose(got, want, rtol=tol, atol=tol, equal_nan=True), (
                scenario.name,
                seed,
                name,
            )
        assert bool(batch.captured[m]) == single.captured
        for got, want in (
            (batch.capture_time[m], single.capture_time),
            (batch.miss_distance[m], single.miss_distance),
            (batch.los_deviation_rms[m], single.los_deviation_rms),
            (batch.los_deviation_max[m], single.los_deviation_max),
        ):
            assert np.isclose(
                got, np.nan if want is None else want, rtol=rtol, atol=rtol, equal_nan=True
            )


@pytest.mark.parametrize("name", ["6.1ccw", "6.1cw", "6.2a", "6.3a", "6.3b", "6.4"])
def test_batch_equals_the_per_run_simulator(name):
    scenario = scenarios.load(name)
    seeds = [0, 7]
    assert_equal_to_per_run(simulate_batch(scenario, seeds), scenario, seeds)


def test_batch_equals_the_per_run_simulator_with_the_robot_starting_on_a_sensor():
    scenario = scenarios.load("6.2b")
    seeds = [0, 3]
    assert_equal_to_per_run(
        simulate_batch(scenario, seeds),
        scenario,
        seeds,
        overrides={"robot.centralised": 1e-6},
        reference_overrides={"robot.centralised": 1e-3},
    )


@pytest.mark.parametrize("delay_steps, predictor", [(1, False), (5, True), (5, False)])
def test_batch_equals_the_per_run_simulator_with_delay_overrides(delay_steps, predictor):
    scenario = scenarios.load("6.4")
    seeds = [2, 5]
    batch = simulate_batch(scenario, seeds, delay_steps=delay_steps, predictor=predictor)
    assert batch.scenario.delay.steps == delay_steps
    assert_equal_to_per_run(batch, scenario, seeds, delay_steps=delay_steps, predictor=predictor)


def test_batch_equals_the_per_run_simulator_with_truth_guidance_a_slow_sensor_and_a_turn_limit():
    base = scenarios.load("6.3a")
    scenario = dataclasses.replace(
        base,
        guidance=dataclasses.replace(base.guidance, source="truth"),
        robot=dataclasses.replace(base.robot, max_turn_rate=0.5),
        sensors=(base.sensors[0], dataclasses.replace(base.sensors[1], rate=5.0)),
    )
    seeds = [0, 4]
    assert_equal_to_per_run(simulate_batch(scenario, seeds), scenario, seeds)


def test_history_steps_truncates_the_record_but_not_the_runs():
    scenario = scenarios.load("6.3a")
    full = simulate_batch(scenario, [0, 1])
    short = simulate_batch(scenario, [0, 1], history_steps=50)
    assert short.history.t.shape == (50,) and short.history.target.fused.shape[:2] == (2, 50)
    np.testing.assert_array_equal(short.capture_time, full.capture_time)
    np.testing.assert_array_equal(short.los_deviation_rms, full.los_deviation_rms)
    np.testing.assert_array_equal(short.history.target.fused, full.history.target.fused[:, :50])


def test_effect_steps_with_jitter():
    ts = 0.5
    u = np.array([0.0, 0.2, 0.49, 0.5, 0.7, -0.3])
    # n = 2: the link delays by T_s + u; the robot acts at its first tick after arrival,
    # never before t_{k+2}.
    assert effect_steps(10, 2, True, u, ts).tolist() == [12, 12, 12, 13, 13, 12]
    # without the predictor the stamp is t_k: an early arrival acts at the tick after it arrived
    assert effect_steps(10, 2, False, np.array([-0.3, -0.6]), ts).tolist() == [11, 11]
    assert effect_steps(10, 0, True, u, ts).tolist() == [10] * 6  # n = 0: no link


def test_jitter_is_seeded_and_changes_only_what_it_should():
    scenario = scenarios.load("6.4")
    plain = simulate_batch(scenario, [0, 1])
    jittered = simulate_batch(scenario, [0, 1], jitter=0.25)  # half of (n - 1) T_s = 0.5 s
    assert np.allclose(
        jittered.capture_time, plain.capture_time, atol=1e-12
    )  # within a tick: no effect
    a = simulate_batch(scenario, [0, 1], jitter=0.9, link_seed=3)
    b = simulate_batch(scenario, [0, 1], jitter=0.9, link_seed=3)
    np.testing.assert_array_equal(a.capture_time, b.capture_time)
    assert not np.allclose(
        a.history.robot_true[:, 20], plain.history.robot_true[:, 20], equal_nan=True
    )
    with pytest.raises(ValueError, match="jitter"):
        simulate_batch(scenario, [0], jitter=-1.0)


@pytest.mark.parametrize(
    "name, fusion",
    [
        ("6.3a", "matrix"),
        ("6.4", "diagonal"),
        ("hard_zigzag", "adaptive"),
        ("hard_unequal_sensors", None),
        ("hard_long_delay", None),
    ],
)
def test_batch_equals_one_run_at_a_time_with_the_default_estimators(name, fusion):
    """Beyond the paper's estimator (the reference covers that): IMM, commanded robot, gate,
    health monitor, each fusion rule and the adaptive process noise give, run by run, what
    the one-run simulator gives."""
    scenario = scenarios.load(name)
    if name.startswith("6."):
        scenario = scenario.with_default_estimator().with_estimation(fusion=fusion)
    if fusion == "adaptive":
        scenario = scenario.with_estimation(noise_window=4)
    seeds = [0, 5]
    batch = simulate_batch(scenario, seeds)
    _assert_runs_equal(batch, scenario, seeds, simulate, 1e-9, None)


def test_batch_equals_one_run_at_a_time_with_the_converted_update_near_a_sensor(tmp_path):
    """A generated file (mixed, seed 7, file 4) whose robot passes close to a range-poor
    sensor: the converted update (``estimation.converted_within``) takes some runs' detections
    and not others', and each run is still what the one-run simulator gives."""
    generated = family.generate("mixed", 7, 4)
    path = tmp_path / generated.file_name
    path.write_text(generated.text)
    scenario = scenarios.load(str(path))
    seeds = [0, 5]
    batch = simulate_batch(scenario, seeds)
    near = simulate_batch(scenario.with_estimation(converted_within=0.0), seeds)
    assert not np.allclose(batch.history.robot.fused, near.history.robot.fused, equal_nan=True)
    _assert_runs_equal(batch, scenario, seeds, simulate, 1e-9, None)


@pytest.mark.parametrize("name", ["6.3a", "6.4"])
def test_paired_runs_are_the_same_bit_for_bit_whatever_batch_they_share(name):
    """``paired``: a run alone (with its twin), in a batch of two, or of all the seeds gets the
    same numbers bit for bit, with the default estimator, a delay with the predictor and the
    link's jitter; the twin and passenger rows are left out of the result. (Unpaired, a run
    computed alone goes through numpy's single-row BLAS path: here 6.3a seed 9 alone differs
    from seed 9 in this batch in the last bits of its robot track and path.)"""
    scenario = scenarios.load(name).with_default_estimator()
    seeds = [9, 4, 5, 6, 7]
    options = dict(delay_steps=2, predictor=True, jitter=0.1, history_steps=250, paired=True)
    whole = simulate_batch(scenario, seeds, **options)
    assert whole.runs == len(seeds) and whole.history.active.shape[0] == len(seeds)
    start = 0
    for part in ([9], [4, 5], [6, 7]):
        alone = simulate_batch(scenario, part, **options)
        steps = alone.history.active.shape[1]
        assert not whole.history.active[start : start + len(part), steps:].any()
        for name_ in [*FIELDS, "active", "target.fused_cov", "robot.fused_cov"]:
            np.testing.assert_array_equal(
                attrgetter(name_)(alone.history),
                attrgetter(name_)(whole.history)[start : start + len(part), :steps],
                err_msg=name_,
            )
        for field in ("captured", "capture_time", "miss_distance", "los_deviation_rms"):
            np.testing.assert_array_equal(
                getattr(alone, field), getattr(whole, field)[start : start + len(part)]
            )
        start += len(part)
