"""Unit tests for los_target_sim.core.sensor (noisy range-bearing sensor)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from los_interfaces_py.measurement import position_from_range_bearing, range_bearing, wrap_angle
from los_interfaces_py.scenario import SensorSpec
from los_target_sim.core.sensor import RangeBearingSensor, is_silent, silent_intervals

PI = math.pi
N_DRAWS = 20000


def _sensor(sigma_range=2.0, sigma_bearing=0.01, seed=7, period_steps=1, position=(1.0, -2.0)):
    return RangeBearingSensor("s", position, sigma_range, sigma_bearing, period_steps, seed)


def _draws(sensor, point, n):
    return np.array([sensor.measure(point) for _ in range(n)])


# --------------------------------------------------------------------------- reproducibility
def test_same_seed_gives_same_measurements():
    """Two sensors with the same seed produce identical measurement sequences."""
    a, b = _draws(_sensor(seed=11), (30.0, 40.0), 50), _draws(_sensor(seed=11), (30.0, 40.0), 50)
    np.testing.assert_array_equal(a, b)


def test_different_seed_gives_different_measurements():
    """Different seeds give different draws."""
    a, b = _draws(_sensor(seed=11), (30.0, 40.0), 50), _draws(_sensor(seed=12), (30.0, 40.0), 50)
    assert not np.any(np.all(a == b, axis=1))


def test_successive_measurements_differ():
    """Each call draws fresh noise (the generator advances)."""
    sensor = _sensor()
    assert not np.array_equal(sensor.measure((30.0, 40.0)), sensor.measure((30.0, 40.0)))


# --------------------------------------------------------------------------- statistics
def test_noise_statistics_match_sigmas():
    """Over 20000 seeded draws: mean ~ truth, std ~ sigma_range / sigma_bearing (within 3 %)."""
    sensor = _sensor(sigma_range=2.0, sigma_bearing=0.01, seed=2024)
    point = (101.0, 48.0)
    true_range, true_bearing = range_bearing(point, sensor.position)
    z = _draws(sensor, point, N_DRAWS)
    range_err = z[:, 0] - true_range
    bearing_err = wrap_angle(z[:, 1] - true_bearing)
    assert abs(range_err.mean()) < 4 * 2.0 / math.sqrt(N_DRAWS)
    assert abs(bearing_err.mean()) < 4 * 0.01 / math.sqrt(N_DRAWS)
    assert range_err.std() == pytest.approx(2.0, rel=0.03)
    assert bearing_err.std() == pytest.approx(0.01, rel=0.03)
    # range and bearing noise are independent
    assert abs(np.corrcoef(range_err, bearing_err)[0, 1]) < 0.03


def test_noise_covariance_is_diagonal_of_variances():
    """R_i = diag(sigma_range^2, sigma_bearing^2)."""
    np.testing.assert_allclose(
        _sensor(3.0, 0.02).noise_covariance, [[9.0, 0.0], [0.0, 4e-4]], rtol=1e-15
    )


@settings(max_examples=50)
@given(st.floats(-500.0, 500.0), st.floats(-500.0, 500.0))
def test_zero_noise_gives_exact_range_bearing(x, y):
    """Property: with zero sigmas the measurement is range_bearing (range exact, bearing to 1 ulp).

    The bearing goes through wrap_angle, whose remainder arithmetic may move it by one ulp.
    """
    sensor = _sensor(0.0, 0.0)
    z = sensor.measure((x, y))
    expected = range_bearing((x, y), sensor.position)
    assert z[0] == expected[0]
    assert abs(wrap_angle(z[1] - expected[1])) <= 1e-15


def test_zero_noise_hand_value():
    """Sensor at (1, -2), point (4, 2): range 5, bearing atan2(4, 3)."""
    z = _sensor(0.0, 0.0).measure((4.0, 2.0))
    assert z.shape == (2,)
    assert tuple(z) == pytest.approx((5.0, math.atan2(4.0, 3.0)), abs=1e-15)


# --------------------------------------------------------------------------- ranges
@settings(max_examples=50)
@given(
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
    st.one_of(st.just(0.0), st.floats(1e-18, 4.0)),
    st.integers(0, 2**32),
)
def test_bearing_in_half_open_interval_and_range_non_negative(x, y, sigma_bearing, seed):
    """Property: bearing in (-pi, pi] and range >= 0 even with large noise, and with
    sub-ulp bearing noise (see test_reflected_bearing_one_ulp_above_pi_is_not_reported_as_minus_pi)."""
    sensor = _sensor(sigma_range=10.0, sigma_bearing=sigma_bearing, seed=seed, position=(0.0, 0.0))
    for _ in range(20):
        rng, bearing = sensor.measure((x, y))
        assert rng >= 0.0
        assert -PI < bearing <= PI


def test_reflected_bearing_one_ulp_above_pi_is_not_reported_as_minus_pi():
    """Point at the sensor, sigma_range 10, tiny bearing noise (seed 0): no bearing may be -pi."""
    sensor = _sensor(
        sigma_range=10.0, sigma_bearing=7.616694822737307e-16, seed=0, position=(0.0, 0.0)
    )
    bearings = _draws(sensor, (0.0, 0.0), 20)[:, 1]
    assert np.all((bearings > -PI) & (bearings <= PI))


def test_bearing_near_pi_stays_in_range():
    """A target due west (bearing pi) with bearing noise never reports <= -pi or > pi."""
    z = _draws(_sensor(0.0, 0.5, seed=3, position=(0.0, 0.0)), (-10.0, 0.0), 5000)
    assert np.all(z[:, 1] > -PI) and np.all(z[:, 1] <= PI)
    assert np.any(z[:, 1] < 0) and np.any(z[:, 1] > 0)  # both sides of the cut occur


def test_negative_range_draw_is_reflected_through_the_sensor():
    """Point 0.01 m east, sigma_range 5: negative draws become |r| at bearing + pi, same point.

    The reconstructed points lie on the x-axis and their x is N(0.01, 5^2) -- i.e. the reflected
    measurement is the same point as the signed noisy range would give (plain |r| would bias x to ~+4).
    """
    sensor = _sensor(sigma_range=5.0, sigma_bearing=0.0, seed=99, position=(0.0, 0.0))
    z = _draws(sensor, (0.01, 0.0), N_DRAWS)
    assert np.all(z[:, 0] >= 0.0)
    reflected = np.isclose(z[:, 1], PI)
    assert 0.4 < reflected.mean() < 0.6  # about half the draws were negative
    assert np.all(reflected | (z[:, 1] == 0.0))  # the rest kept the true bearing 0
    points = np.array([position_from_range_bearing(m, sensor.position) for m in z])
    np.testing.assert_allclose(points[:, 1], 0.0, atol=1e-12)
    assert points[:, 0].mean() == pytest.approx(0.01, abs=4 * 5.0 / math.sqrt(N_DRAWS))
    assert points[:, 0].std() == pytest.approx(5.0, rel=0.03)


# --------------------------------------------------------------------------- reporting schedule
def test_reports_at_every_third_step():
    """period_steps 3: reports at steps 0, 3, 6, ... only."""
    sensor = _sensor(period_steps=3)
    assert [k for k in range(12) if sensor.reports_at(k)] == [0, 3, 6, 9]


def test_reports_at_every_step_by_default():
    """The default period is one sample step."""
    sensor = RangeBearingSensor("s", (0.0, 0.0), 1.0, 0.1)
    assert all(sensor.reports_at(k) for k in range(10))


# --------------------------------------------------------------------------- from_spec
SPEC = SensorSpec(
    name="radar", position=(40.0, -30.0), sigma_range=1.0, sigma_bearing=0.02, rate=5.0, seed=2
)


def test_from_spec_copies_the_spec():
    """from_spec takes name, position, sigmas and the period from the scenario's sensor."""
    sensor = RangeBearingSensor.from_spec(SPEC, period_steps=2)
    assert sensor.name == "radar"
    np.testing.assert_array_equal(sensor.position, [40.0, -30.0])
    assert (sensor.sigma_range, sensor.sigma_bearing, sensor.period_steps) == (1.0, 0.02, 2)
    assert sensor.reports_at(4) and not sensor.reports_at(3)


def test_from_spec_without_run_seed_uses_spec_seed():
    """run_seed None: the spec's seed alone, same as constructing with seed=spec.seed."""
    a = _draws(RangeBearingSensor.from_spec(SPEC, 1), (0.0, 0.0), 20)
    b = _draws(RangeBearingSensor("radar", SPEC.position, 1.0, 0.02, 1, seed=2), (0.0, 0.0), 20)
    np.testing.assert_array_equal(a, b)


def test_from_spec_run_seed_differs_and_is_reproducible():
    """A run_seed changes the draws, the same run_seed repeats them, another run_seed differs again."""
    base = _draws(RangeBearingSensor.from_spec(SPEC, 1), (0.0, 0.0), 20)
    run5 = _draws(RangeBearingSensor.from_spec(SPEC, 1, run_seed=5), (0.0, 0.0), 20)
    run5_again = _draws(RangeBearingSensor.from_spec(SPEC, 1, run_seed=5), (0.0, 0.0), 20)
    run6 = _draws(RangeBearingSensor.from_spec(SPEC, 1, run_seed=6), (0.0, 0.0), 20)
    np.testing.assert_array_equal(run5, run5_again)
    assert not np.any(np.all(run5 == base, axis=1))
    assert not np.any(np.all(run5 == run6, axis=1))


def test_from_spec_run_seed_keeps_sensors_independent():
    """With the same run_seed, sensors with different spec seeds still draw differently."""
    other = SensorSpec(
        name="radar", position=SPEC.position, sigma_range=1.0, sigma_bearing=0.02, rate=5.0, seed=3
    )
    a = _draws(RangeBearingSensor.from_spec(SPEC, 1, run_seed=5), (0.0, 0.0), 20)
    b = _draws(RangeBearingSensor.from_spec(other, 1, run_seed=5), (0.0, 0.0), 20)
    assert not np.any(np.all(a == b, axis=1))


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "sigma_range, sigma_bearing",
    [(-1.0, 0.1), (1.0, -0.1), (math.nan, 0.1), (1.0, math.nan), (math.inf, 0.1), (1.0, math.inf)],
)
def test_invalid_sigma_raises(sigma_range, sigma_bearing):
    """Negative or non-finite noise std raises ValueError."""
    with pytest.raises(ValueError):
        RangeBearingSensor("s", (0.0, 0.0), sigma_range, sigma_bearing)


@pytest.mark.parametrize("period_steps", [0, -3])
def test_invalid_period_raises(period_steps):
    """period_steps must be >= 1."""
    with pytest.raises(ValueError):
        RangeBearingSensor("s", (0.0, 0.0), 1.0, 0.1, period_steps=period_steps)


def test_silent_intervals_are_ordered_half_open_pairs_and_bad_ones_are_named():
    intervals = silent_intervals([20.0, 25.0, 5.0, 10.0])
    assert intervals == [(5.0, 10.0), (20.0, 25.0)]
    assert [is_silent(intervals, t) for t in (4.99, 5.0, 9.99, 10.0, 22.0, 25.0)] == [
        False,
        True,
        True,
        False,
        True,
        False,
    ]
    assert silent_intervals([]) == [] and not is_silent([], 1.0)
    for flat, words in (
        ([1.0], "even count"),
        ([3.0, 2.0], "start < end"),
        ([-1.0, 2.0], "0 <= start"),
        ([0.0, float("nan")], "finite"),
    ):
        with pytest.raises(ValueError, match=words):
            silent_intervals(flat)
