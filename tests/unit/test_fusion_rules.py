"""Sun & Deng's three fusion rules (fusion.scalar_rule, diagonal_rule, matrix_rule): the
matrix rule by hand for two sensors, the order of the three (the matrix rule's P_0 below the
others in the Loewner order; the diagonal rule's trace below the scalar rule's), and the
behaviour every rule shares (unbiased weights, failure falls back to the best local)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from support import fuse_one

from los_observer.observer.core.fusion import FUSION_RULES, fuse_batch


def random_blocks(seed: int, sensors: int, dim: int):
    """States and a random positive definite joint covariance [P_ij] of ``sensors`` estimates."""
    rng = np.random.default_rng(seed)
    b = rng.standard_normal((sensors * dim, sensors * dim))
    scale = np.repeat(rng.uniform(0.2, 5.0, sensors * dim), 1)
    big = (b @ b.T + 0.5 * np.eye(sensors * dim)) * np.outer(scale, scale)
    blocks = big.reshape(sensors, dim, sensors, dim).transpose(0, 2, 1, 3)
    return rng.standard_normal((sensors, dim)), blocks


def test_matrix_rule_for_two_sensors_by_hand():
    """Bar-Shalom & Campo: X_0 = X_1 + (P_1 - P_12) S^-1 (X_2 - X_1), S = P_1 + P_2 - P_12 - P_21,
    P_0 = P_1 - (P_1 - P_12) S^-1 (P_1 - P_21): the matrix rule for N = 2."""
    states, blocks = random_blocks(3, 2, 4)
    p1, p2, p12 = blocks[0, 0], blocks[1, 1], blocks[0, 1]
    s = p1 + p2 - p12 - p12.T
    gain = (p1 - p12) @ np.linalg.inv(s)
    fused = fuse_one(states, blocks, "matrix")
    np.testing.assert_allclose(
        fused.state, states[0] + gain @ (states[1] - states[0]), rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(fused.covariance, p1 - gain @ (p1 - p12.T), rtol=1e-10, atol=1e-12)


def test_matrix_rule_without_correlation_is_the_information_filter():
    states, blocks = random_blocks(5, 3, 2)
    for i in range(3):
        for j in range(3):
            if i != j:
                blocks[i, j] = 0.0
    info = [np.linalg.inv(blocks[i, i]) for i in range(3)]
    p0 = np.linalg.inv(sum(info))
    fused = fuse_one(states, blocks, "matrix")
    np.testing.assert_allclose(fused.covariance, p0, rtol=1e-10)
    np.testing.assert_allclose(
        fused.state, p0 @ sum(f @ x for f, x in zip(info, states)), rtol=1e-10
    )


@given(seed=st.integers(0, 2**31 - 1), sensors=st.integers(2, 4), dim=st.integers(1, 5))
def test_the_matrix_rule_is_below_the_other_two_in_the_loewner_order(seed, sensors, dim):
    states, blocks = random_blocks(seed, sensors, dim)
    p = {rule: fuse_one(states, blocks, rule).covariance for rule in FUSION_RULES}
    for other in ("scalar", "diagonal"):
        assert np.linalg.eigvalsh(p[other] - p["matrix"]).min() >= -1e-9 * np.abs(p[other]).max()
    assert np.trace(p["diagonal"]) <= np.trace(p["scalar"]) * (1 + 1e-12)
    for i in range(sensors):  # every rule is at least as good as each local estimate in trace
        assert (
            np.linalg.eigvalsh(blocks[i, i] - p["matrix"]).min()
            >= -1e-9 * np.abs(blocks[i, i]).max()
        )


@pytest.mark.parametrize("rule", FUSION_RULES)
def test_equal_estimates_fuse_to_themselves(rule):
    """Unbiased weights (they sum to the identity): equal local states give that state."""
    _, blocks = random_blocks(11, 3, 4)
    state = np.array([1.0, -2.0, 3.0, 0.5])
    fused = fuse_one(np.tile(state, (3, 1)), blocks, rule)
    np.testing.assert_allclose(fused.state, state, rtol=1e-10)
    assert fused.weights.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("rule", FUSION_RULES)
def test_batched_runs_equal_one_run_at_a_time(rule):
    cases = [random_blocks(seed, 3, 4) for seed in range(5)]
    batch = fuse_batch(np.stack([c[0] for c in cases]), np.stack([c[1] for c in cases]), rule)
    for m, (states, blocks) in enumerate(cases):
        one = fuse_one(states, blocks, rule)
        np.testing.assert_allclose(batch.state[m], one.state, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(batch.covariance[m], one.covariance, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("rule", FUSION_RULES)
def test_a_run_that_cannot_be_fused_falls_back_to_the_best_local(rule):
    states, blocks = random_blocks(2, 2, 4)
    bad = blocks.copy()
    bad[0, 1] = np.nan
    batch = fuse_batch(np.stack([states, states]), np.stack([blocks, bad]), rule)
    assert batch.failed.tolist() == [False, True]
    best = int(np.argmin([np.trace(blocks[0, 0]), np.trace(blocks[1, 1])]))
    np.testing.assert_array_equal(batch.state[1], states[best])
    assert batch.weights[1, best] == 1.0
    assert fuse_one(states, bad, rule).failed


def test_unknown_rule_is_refused():
    states, blocks = random_blocks(1, 2, 2)
    with pytest.raises(ValueError, match="fusion rule must be one of scalar, diagonal, matrix"):
        fuse_batch(states[None], blocks[None], "median")
