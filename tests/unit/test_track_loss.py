"""Track loss and recovery (``track_loss``): after a sharp corner a gated filter with a low
process noise rejects every detection and never recovers; with ``track_reset_after`` it starts
again from the detections, counted per filter and for the centralised reference. A straight
track is never reset."""

import numpy as np
from support import track_one

from los_interfaces_py.measurement import range_bearing
from los_interfaces_py.scenario import RECOMMENDED_INNOVATION_GATE as GATE
from los_observer.observer.core import track_loss
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.tracker import FusionTracker

SENSORS = [SensorModel((0.0, 0.0), 0.1, 0.001), SensorModel((80.0, -40.0), 0.2, 0.002)]
DT, SPEED, CORNER = 0.1, 10.0, 10.0  # [s], [m/s], the time of the 90 degree turn [s]


def position(t: float, corner: bool) -> np.ndarray:
    """East at SPEED from (100, 50); from CORNER on (with ``corner``) north instead."""
    if not corner or t <= CORNER:
        return np.array([100.0 + SPEED * t, 50.0])
    return np.array([100.0 + SPEED * CORNER, 50.0 + SPEED * (t - CORNER)])


def track(reset_after: int, corner: bool = True, steps: int = 200):
    """The tracker (NCV, 0.05 m/s^2: a user's low guess of the manoeuvres, the gate on) and
    its last step's fused position error [m]."""
    tracker = FusionTracker(
        SENSORS, 0.05, 10.0, innovation_gate=GATE, track_reset_after=reset_after
    )
    rng = np.random.default_rng(11)
    for k in range(steps):
        t = k * DT
        truth = position(t, corner)
        z = {
            i: range_bearing(truth, s.position)
            + rng.standard_normal(2) * [s.sigma_range, s.sigma_bearing]
            for i, s in enumerate(SENSORS)
        }
        step = track_one(tracker, t, z)
    return tracker, float(np.hypot(*(step.fused.state[[0, 2]] - truth)))


def test_a_gated_filter_loses_the_corner_for_good_and_the_reset_recovers_it():
    lost, lost_error = track(reset_after=0)
    assert lost_error > 50.0  # it still predicts east, 10 s after the corner
    assert int(lost.gated[0]) > 150  # every detection after the corner was gated out
    assert lost.track_resets.tolist() == [[0, 0, 0]]
    found, found_error = track(reset_after=3)
    assert found_error < 1.0
    resets = found.track_resets[0]
    assert resets.tolist()[:2] == [1, 1] and resets[2] >= 1  # each local filter, the reference
    centralised = found.centralised.combined()[0][0]
    assert np.hypot(*(centralised[[0, 2]] - position(19.9, True))) < 1.0


def test_a_straight_track_is_never_reset():
    tracker, error = track(reset_after=3, corner=False)
    assert error < 1.0 and tracker.track_resets.tolist() == [[0, 0, 0]]


def test_the_row_of_rejections_counts_ends_and_resets():
    misses = np.array([0, 1, 2, 2])
    judged = np.array([True, True, True, False])
    rejected = np.array([True, False, True, False])
    row, lost = track_loss.rows_of_misses(misses, judged, rejected, 3)
    assert row.tolist() == [1, 0, 0, 2] and lost.tolist() == [False, False, True, False]
    _, never = track_loss.rows_of_misses(np.array([99]), np.array([True]), np.array([True]), 0)
    assert never.tolist() == [False]


def test_in_a_batch_only_the_lost_run_starts_again_and_each_run_is_its_one_run_self():
    """Run 0 turns the corner, run 1 goes straight: one batch of both gives each run what it
    gets alone (the reset is per run)."""

    def detections(corner: bool, rng, k: int) -> np.ndarray:
        truth = position(k * DT, corner)
        return np.array(
            [
                range_bearing(truth, s.position)
                + rng.standard_normal(2) * [s.sigma_range, s.sigma_bearing]
                for s in SENSORS
            ]
        )

    def run(corners: list[bool]):
        tracker = FusionTracker(
            SENSORS, 0.05, 10.0, innovation_gate=GATE, track_reset_after=3, runs=len(corners)
        )
        rngs = [np.random.default_rng(11 + c) for c in corners]
        for k in range(200):
            z = np.stack([detections(c, rng, k) for c, rng in zip(corners, rngs)])
            step = tracker.step(k * DT, z, np.ones(len(SENSORS), dtype=bool))
        return tracker, step

    batch, both = run([True, False])
    assert batch.track_resets.tolist() == [[1, 1, 1], [0, 0, 0]]
    for m, corner in enumerate([True, False]):
        alone, one = run([corner])
        assert alone.track_resets.tolist() == [batch.track_resets[m].tolist()]
        np.testing.assert_allclose(one.fused_state[0], both.fused_state[m], rtol=0, atol=1e-9)
