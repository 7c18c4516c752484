"""The one optimiser protocol (swarmcap.optim.frame): each method through make_optimizer gives
what its own frame function gives, with the same draws.

Copy this file's pattern for a fourth optimiser: an analytic objective, the factory, and the
equality with the optimiser's own function (or its own reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.body.skeleton import zero_pose
from swarmcap.optim import (
    APFConfig,
    GLPSOConfig,
    SigmaConfig,
    apf_frame,
    apf_initial_state,
    apf_particles_for_budget,
    glpso_frame,
    paper_budgets,
    pso_frame,
)
from swarmcap.optim.frame import FrameResult, OptimiserSpec, make_optimizer

SIG = SigmaConfig().vector(24.0)
TRUTH = zero_pose(0.95)
TRUTH[[10, 18, 21]] = [0.2, 0.3, 0.5]


def objective(x: np.ndarray, mode: str) -> np.ndarray:
    """A quadratic bowl around TRUTH (all modes alike)."""
    return -(((x - TRUTH) / SIG) ** 2).sum(axis=1)


def _spec(method: str, particles: int = 30, iterations: int = 4) -> OptimiserSpec:
    return OptimiserSpec(method=method, particles=particles, iterations=iterations,
                         budgets=paper_budgets(particles), apf_layers=3)


PREV = TRUTH + 0.5 * SIG
PREV2 = TRUTH + 0.8 * SIG


@pytest.mark.parametrize("method", ["glpso", "pso"])
def test_swarm_methods_match_their_frame_functions(method: str) -> None:
    opt = make_optimizer(_spec(method), SIG)
    opt.begin(PREV, np.random.default_rng(0))  # draws nothing
    res = opt.step(objective, PREV, PREV2, np.random.default_rng(1))
    if method == "glpso":
        est, info = glpso_frame(objective, PREV, PREV2, paper_budgets(30), 4, SIG,
                                np.random.default_rng(1), GLPSOConfig())
    else:
        est, info = pso_frame(objective, PREV, PREV2, 30, 4, SIG, np.random.default_rng(1),
                              GLPSOConfig())
    assert isinstance(res, FrameResult)
    np.testing.assert_array_equal(res.pose, est)
    assert res.fitness == {k: float(v) for k, v in info["fitness"].items()}
    assert "final" in res.fitness and res.valid
    assert opt.carried() is None


def test_apf_carries_its_particle_set_and_restores_it() -> None:
    spec = _spec("apf")
    opt = make_optimizer(spec, SIG)
    rng = np.random.default_rng(3)
    opt.begin(PREV, rng)
    res = opt.step(objective, PREV, None, rng)
    ref_rng = np.random.default_rng(3)
    n = apf_particles_for_budget(30, 4, 3)
    st = apf_initial_state(PREV, n, SIG, ref_rng)
    est, st, info = apf_frame(objective, st.particles, st.weights, 3, 0.5, SIG, ref_rng,
                              APFConfig())
    np.testing.assert_array_equal(res.pose, est)
    assert res.fitness["best_particle"] == info["fitness"]
    assert res.fitness["final"] == float(objective(est[None], "full")[0])
    carried = opt.carried()
    assert carried is not None
    np.testing.assert_array_equal(carried.particles, st.particles)
    other = make_optimizer(spec, SIG)
    with pytest.raises(RuntimeError, match="before begin"):
        other.step(objective, PREV, None, rng)
    other.restore(carried)
    a = opt.step(objective, res.pose, PREV, np.random.default_rng(9))
    b = other.step(objective, res.pose, PREV, np.random.default_rng(9))
    np.testing.assert_array_equal(a.pose, b.pose)


def test_unknown_method_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown optimiser 'sgd'"):
        make_optimizer(_spec("sgd"), SIG)
