"""The observer's checkpoint (``observer/core/checkpoint.py``): an observer restored from a
checkpoint continues exactly as the one that wrote it (every later estimate and command equal),
the file round trip, and the bounds that refuse a checkpoint."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_interfaces_py.measurement import range_bearing
from los_observer.observer.core import checkpoint as checkpoints
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer

ORIGIN = 1_000_000_000


def measurements(config: ObserverConfig, t: float, rng: np.random.Generator):
    """Noisy range-bearing of a target on a line and a robot on another, from each sensor."""
    target = np.array([100.0 + 3.0 * t, 50.0 + 1.0 * t])
    robot = np.array([10.0 + 2.0 * t, -5.0 + 1.5 * t])
    out = []
    for position in (target, robot):
        out.append(
            {
                i: range_bearing(position, s.position)
                + rng.normal(0.0, [s.sigma_range, s.sigma_bearing])
                for i, s in enumerate(config.sensors)
            }
        )
    return out


def run(observer: Observer, config: ObserverConfig, steps, seed: int):
    rng = np.random.default_rng(seed)
    outputs = []
    for k in steps:
        t = k * config.sample_time
        target, robot = measurements(config, t, rng)
        step = observer.step_one(t, target, robot)
        outputs.append((step.target.fused.state, step.robot.fused.state, step.command.heading))
    return outputs


@pytest.mark.parametrize("name", ["6.4", "6.2a"])
def test_a_restored_observer_continues_exactly_as_the_one_that_wrote_it(tmp_path, name):
    scenario = scenarios.load(name).with_default_estimator()  # IMM, health monitor, matrix
    config = ObserverConfig.from_scenario(scenario)
    original = Observer(config, with_centralised=False)
    run(original, config, range(0, 20), seed=1)
    path = tmp_path / "observer_checkpoint.npz"
    stamp = ORIGIN + int(19 * config.sample_time * 1e9)
    checkpoints.write(path, checkpoints.capture(original, ORIGIN, stamp))
    restored = Observer(config, with_centralised=False)
    loaded = checkpoints.read(path)
    assert (loaded.origin_ns, loaded.stamp_ns) == (ORIGIN, stamp)
    checkpoints.restore(restored, loaded)
    expected = run(original, config, range(20, 30), seed=2)
    got = run(restored, config, range(20, 30), seed=2)
    for (a_t, a_r, a_h), (b_t, b_r, b_h) in zip(expected, got):
        np.testing.assert_array_equal(a_t, b_t)
        np.testing.assert_array_equal(a_r, b_r)
        assert a_h == b_h


def test_a_checkpoint_is_refused_for_another_configuration_an_older_first_stamp_an_age_or_origin():
    config = ObserverConfig.from_scenario(scenarios.load("6.4"))
    observer = Observer(config, with_centralised=False)
    cp = checkpoints.capture(observer, ORIGIN, ORIGIN + 10**10)
    max_age = 5 * 10**9
    assert checkpoints.resume_problem(cp, config, ORIGIN + 10**10 + 5 * 10**8, max_age) is None
    other = replace(config, robot_speed=config.robot_speed + 1.0)
    assert "another configuration" in checkpoints.resume_problem(
        cp, other, ORIGIN + 2 * 10**10, max_age
    )
    assert "not before the first" in checkpoints.resume_problem(cp, config, ORIGIN, max_age)
    late = ORIGIN + 10**10 + 6 * 10**9
    assert "more than 5 s" in checkpoints.resume_problem(cp, config, late, max_age)
    # An observer whose time origin is fixed already resumes only a checkpoint of that origin.
    first = ORIGIN + 10**10 + 5 * 10**8
    assert checkpoints.resume_problem(cp, config, first, max_age, ORIGIN) is None
    assert "time_origin differs" in checkpoints.resume_problem(
        cp, config, first, max_age, ORIGIN + 1
    )


def test_a_file_that_is_no_checkpoint_is_a_checkpoint_error(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(b"not a zip file")
    with pytest.raises(checkpoints.CheckpointError):
        checkpoints.read(path)
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(checkpoints.CheckpointError):
        checkpoints.read(tmp_path / "other.npz")


def test_restoring_into_an_observer_of_other_shapes_is_a_checkpoint_error():
    four = ObserverConfig.from_scenario(scenarios.load("6.4"))
    cp = checkpoints.capture(Observer(four, with_centralised=False), ORIGIN, ORIGIN)
    fewer = replace(four, sensors=four.sensors[:1])
    with pytest.raises(checkpoints.CheckpointError, match="another shape"):
        checkpoints.restore(Observer(fewer, with_centralised=False), cp)
