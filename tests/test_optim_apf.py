"""Tests of the annealed particle filter (swarmcap.optim.apf)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.body.skeleton import LOWER, UPPER, zero_pose
from swarmcap.optim import (
    APFConfig,
    SigmaConfig,
    apf_frame,
    apf_initial_state,
    apf_particles_for_budget,
    beta_for_survival,
    layer_stds,
    survival_rate,
)
from swarmcap.optim.apf import systematic_resample
from swarmcap.optim.pso import Objective

SIG = SigmaConfig().vector(24.0)


@pytest.mark.parametrize("alpha", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e4])
def test_beta_bisection_hits_survival_rate(alpha: float, scale: float) -> None:
    rng = np.random.default_rng(0)
    f = scale * rng.normal(size=500)
    f[:20] = -np.inf  # invalid particles get weight 0 but count in N
    beta = beta_for_survival(f, alpha)
    w = np.where(np.isfinite(f), np.exp(beta * (f - f.max())), 0.0)
    assert abs(survival_rate(w) - alpha) < 1e-3


def test_beta_degenerate_cases() -> None:
    assert beta_for_survival(np.full(10, -np.inf), 0.5) == 0.0
    assert beta_for_survival(np.arange(5.0), 1.0) == 0.0
    b = beta_for_survival(np.ones(10), 0.5)  # unreachable: all equal
    assert b > 0 and survival_rate(np.exp(b * (np.ones(10) - 1))) == 1.0
    assert survival_rate(np.ones(4)) == 1.0
    assert survival_rate(np.array([1.0, 0, 0, 0])) == 0.25


def test_layer_schedules() -> None:
    s = np.ones(2)
    g = layer_stds(s, 4, APFConfig())
    np.testing.assert_allclose(g[:, 0], [1, np.sqrt(0.5), 0.5, np.sqrt(0.125)])
    p = layer_stds(s, 4, APFConfig(schedule="parsec"))
    np.testing.assert_allclose(p[:, 0], [np.sqrt(0.5), 0.5, np.sqrt(0.125), 1.0])


def test_systematic_resample() -> None:
    rng = np.random.default_rng(0)
    w = np.array([0.5, 0.25, 0.25, 0.0])
    idx = systematic_resample(w, rng)
    assert sorted(np.bincount(idx, minlength=4).tolist()) == [0, 1, 1, 2]
    assert np.bincount(idx, minlength=4)[3] == 0


def _gaussian_problem() -> tuple[np.ndarray, Objective]:
    truth = zero_pose(0.95)
    truth[[13, 17, 18, 21, 25]] = [0.4, 0.4, 0.2, 0.5, 0.4]
    scale = 0.5 * SIG

    def obj(x: np.ndarray, mode: str) -> np.ndarray:
        return -0.5 * np.sum(((x - truth) / scale) ** 2, axis=1)

    return truth, obj


def test_apf_converges_on_gaussian_objective() -> None:
    truth, obj = _gaussian_problem()
    rng = np.random.default_rng(1)
    start = truth + 2.0 * SIG * np.random.default_rng(9).standard_normal(26)
    state = apf_initial_state(start, 400, SIG, rng)
    err0 = np.sqrt(np.mean(((start - truth) / SIG) ** 2))
    for _ in range(3):  # a static target over three frames
        est, state, info = apf_frame(obj, state.particles, state.weights, 8, 0.5, SIG, rng)
        assert info["evaluations"] == 400 * 8
        assert len(info["betas"]) == 8
        np.testing.assert_allclose(info["survival"], 0.5, atol=1e-3)
    err = np.sqrt(np.mean(((est - truth) / SIG) ** 2))
    # a filter, not an optimiser: it settles at about the width of the likelihood (0.5 σ)
    assert err < 0.4 * err0 and err < 0.8
    assert np.all(est >= LOWER) and np.all(est <= UPPER)
    np.testing.assert_allclose(state.weights.sum(), 1.0)


def test_apf_deterministic_and_invalid() -> None:
    truth, obj = _gaussian_problem()
    st = apf_initial_state(truth, 50, SIG, np.random.default_rng(2))
    a = apf_frame(obj, st.particles, st.weights, 3, 0.5, SIG, np.random.default_rng(4))
    b = apf_frame(obj, st.particles, st.weights, 3, 0.5, SIG, np.random.default_rng(4))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1].weights, b[1].weights)
    est, state, info = apf_frame(lambda x, m: np.full(x.shape[0], -np.inf), st.particles,
                                 st.weights, 2, 0.5, SIG, np.random.default_rng(0))
    np.testing.assert_allclose(state.weights, 1 / 50)
    assert info["fitness"] == -np.inf
    with pytest.raises(ValueError):
        apf_frame(obj, st.particles, np.zeros(50), 2, 0.5, SIG, np.random.default_rng(0))


def test_apf_budget_helper() -> None:
    assert apf_particles_for_budget(300, 20, 10) == 600
    assert apf_particles_for_budget(100, 10, 5) == 200
