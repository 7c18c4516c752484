"""Tests of the per-frame PSO / GLPSO schedules (swarmcap.optim.glpso)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from swarmcap.body.skeleton import GROUPS, LOWER, UPPER, zero_pose
from swarmcap.optim import (
    GLPSOConfig,
    SigmaConfig,
    glpso_frame,
    initial_swarm,
    paper_budgets,
    predict_pelvis,
    pso_frame,
    rediversify,
)

SIG = SigmaConfig().vector(24.0)
Obj = Callable[[np.ndarray, str], np.ndarray]


def separable_problem(seed: int, legs_weight: float = 0.05) -> tuple[
        np.ndarray, np.ndarray, np.ndarray, Obj]:
    """Walking-like frame: truth, x̂_{t−1}, x̂_{t−2} and a 26-D separable objective.

    f_full = −(|z_torso|² + |z_arms|² + w_legs |z_legs|²) with z = (x − x*)/σ: the legs
    barely matter in "full" mode (hard for one swarm), while the "legs" ("arms") mode scores
    torso + legs (torso + arms) only, ignoring the other limbs.
    """
    rng = np.random.default_rng(1000 + seed)
    truth = zero_pose(0.95)
    truth[[10, 18, 21, 22, 25]] = [0.2, 0.3, 0.5, -0.2, 0.2]
    prev = truth - 1.5 * SIG * rng.standard_normal(26)
    vel = np.zeros(26)
    vel[0] = 0.05
    prev[:3] = truth[:3] - vel[:3] + 0.005 * rng.standard_normal(3)
    prev2 = prev - vel
    t, a, lg = GROUPS["torso"], GROUPS["arms"], GROUPS["legs"]

    def obj(x: np.ndarray, mode: str) -> np.ndarray:
        z = ((x - truth) / SIG) ** 2
        zt, za, zl = z[:, t].sum(1), z[:, a].sum(1), z[:, lg].sum(1)
        if mode == "full":
            return -(zt + za + legs_weight * zl)
        if mode == "legs":
            return -(zt + zl)
        if mode == "arms":
            return -(zt + za)
        raise ValueError(mode)

    return truth, prev, prev2, obj


def mid_pose() -> np.ndarray:
    """Standing pose with knees and elbows bent (away from their limits)."""
    q = zero_pose(0.95)
    q[[13, 17, 21, 25]] = 0.4
    return q


def rms(x: np.ndarray, truth: np.ndarray, group: str) -> float:
    g = GROUPS[group]
    return float(np.sqrt(np.mean(((x - truth) / SIG)[g] ** 2)))


def test_paper_budgets_table() -> None:
    assert paper_budgets(100) == (60, 20, 20)
    assert paper_budgets(200) == (100, 50, 50)
    assert paper_budgets(300) == (200, 50, 50)
    assert paper_budgets(50) == (30, 10, 10)
    assert paper_budgets(600) == (400, 100, 100)
    for n in (3, 7, 99, 150, 251, 1000):
        b = paper_budgets(n)
        assert sum(b) == n and min(b) >= 1
    assert paper_budgets(2) == (2, 0, 0)
    with pytest.raises(ValueError):
        paper_budgets(0)


def test_predict_pelvis_linear_motion() -> None:
    prev, prev2 = zero_pose(0.9), zero_pose(0.92)
    prev[0], prev2[0] = 1.05, 1.0
    prev[3], prev2[3] = 0.2, 0.1  # yaw is not extrapolated
    p = predict_pelvis(prev, prev2)
    np.testing.assert_allclose(p[:3], [1.10, 0.0, 0.88])
    assert p[3] == 0.2
    np.testing.assert_array_equal(predict_pelvis(prev, None), prev)


def test_rediversify_statistics_and_bounds() -> None:
    rng = np.random.default_rng(0)
    mean = mid_pose()
    x = rediversify(mean, SIG, 20000, rng)
    assert x.shape == (20000, 26)
    assert np.all(x >= LOWER) and np.all(x <= UPPER)
    np.testing.assert_allclose(x.std(0), SIG, rtol=0.05)
    mid = np.abs(mean - LOWER) > 5 * SIG  # far from limits: unbiased
    np.testing.assert_allclose(x.mean(0)[mid], mean[mid], atol=0.05 * SIG.max())
    # at a limit, reflection keeps everything inside
    near = mean.copy()
    near[21] = LOWER[21]
    y = rediversify(near, SIG, 1000, rng)
    assert np.all(y[:, 21] >= LOWER[21])


def test_sigma_defaults_scale_with_fps() -> None:
    s = SigmaConfig()
    np.testing.assert_allclose(s.vector(48.0), s.vector(24.0) / 2)
    v = s.vector()
    assert v.shape == (26,) and np.all(v > 0)
    assert v[21] > v[8] and v[18] > v[8] and v[10] > v[8]  # knee, hip, shoulder > head
    assert 0.03 <= v[0] <= 0.05 and np.rad2deg(v[3:]).min() >= 3 - 1e-9


def test_initial_swarm_halves() -> None:
    rng = np.random.default_rng(1)
    prev, prev2 = mid_pose(), mid_pose()
    prev[0], prev2[0] = 1.0, 0.5  # 0.5 m per frame: the halves separate clearly
    x = initial_swarm(prev, prev2, 201, SIG, rng, predicted_sigma_scale=0.5)
    first, second = x[:101], x[101:]
    assert abs(first[:, 0].mean() - 1.0) < 0.02
    assert abs(second[:, 0].mean() - 1.5) < 0.02
    assert second[:, 0].std() < 0.7 * first[:, 0].std()
    np.testing.assert_allclose(second[:, 3:].std(0), SIG[3:], rtol=0.25)
    y = initial_swarm(prev, None, 200, SIG, rng)
    assert abs(y[:, 0].mean() - 1.0) < 0.02


def test_initial_swarm_predicts_joints_when_asked() -> None:
    """``predict_joints = k``: the predicted half of every DOF is centred on
    x̂_{t−1} + k (x̂_{t−1} − x̂_{t−2}); k = 0 draws exactly what the paper's rule draws."""
    from swarmcap.body import DOF

    prev, prev2 = mid_pose(), mid_pose()
    d = DOF["knee_l_flexion"]
    prev[d], prev2[d] = 0.9, 0.7                       # 0.2 rad a frame
    a = initial_swarm(prev, prev2, 201, SIG, np.random.default_rng(4), 0.5)
    b = initial_swarm(prev, prev2, 201, SIG, np.random.default_rng(4), 0.5, predict_joints=0.0)
    assert np.array_equal(a, b)
    x = initial_swarm(prev, prev2, 401, SIG, np.random.default_rng(4), 0.5, predict_joints=1.0)
    assert abs(x[:201, d].mean() - 0.9) < 0.02        # eq. (1) half: around x̂_{t−1}
    assert abs(x[201:, d].mean() - 1.1) < 0.02        # predicted half: one step further
    assert np.all((x >= LOWER) & (x <= UPPER))
    with pytest.raises(ValueError, match="predict_joints"):
        GLPSOConfig(predict_joints=1.5)


def test_glpso_converges_on_separable_objective() -> None:
    truth, prev, prev2, obj = separable_problem(0)
    best, info = glpso_frame(obj, prev, prev2, paper_budgets(300), 20, SIG,
                             np.random.default_rng(0))
    for g in ("torso", "arms", "legs"):
        assert rms(best, truth, g) < 0.3
    assert info["fitness"]["final"] >= info["fitness"]["global"]
    assert info["fitness"]["final"] == obj(best[None], "full")[0]


def test_glpso_beats_pso_at_equal_evaluations() -> None:
    """The decomposition: legs that barely affect the full fitness are found by GLPSO.

    (The full-mode fitness itself is *not* asserted: with 60 instead of 100 particles on the
    whole body, GLPSO's torso is a little worse and, the legs weighing 0.05, its full fitness
    is about equal to PSO's; the pose error over all 26 DOF is what it improves.)
    """
    pso_legs, gl_legs, pso_all, gl_all = [], [], [], []
    for seed in range(4):
        truth, prev, prev2, obj = separable_problem(seed)
        bp, ip = pso_frame(obj, prev, prev2, 100, 10, SIG, np.random.default_rng(seed))
        bg, ig = glpso_frame(obj, prev, prev2, paper_budgets(100), 10, SIG,
                             np.random.default_rng(seed))
        assert ip["evaluations"] == 100 * 10
        assert ig["evaluations"] <= 100 * 10 + 2  # + the two accept checks
        pso_legs.append(rms(bp, truth, "legs"))
        gl_legs.append(rms(bg, truth, "legs"))
        pso_all.append(float(np.sqrt(np.mean(((bp - truth) / SIG) ** 2))))
        gl_all.append(float(np.sqrt(np.mean(((bg - truth) / SIG) ** 2))))
    assert np.mean(gl_legs) < 0.5 * np.mean(pso_legs)
    assert np.mean(gl_all) < 0.7 * np.mean(pso_all)


def test_glpso_info_and_determinism() -> None:
    _, prev, prev2, obj = separable_problem(1)
    a, ia = glpso_frame(obj, prev, prev2, (30, 10, 10), 5, SIG, np.random.default_rng(3))
    b, ib = glpso_frame(obj, prev, prev2, (30, 10, 10), 5, SIG, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert set(ia["fitness"]) == {"global", "legs", "arms", "final"}
    assert set(ia["time"]) == {"global", "legs", "arms"}
    assert ia["evaluations"] == sum(ia["stage_evaluations"].values())
    assert ia["stage_evaluations"]["global"] == 150
    assert ia["valid"] is True
    assert np.all(a >= LOWER) and np.all(a <= UPPER)
    # local stages move only their own group
    c, ic = glpso_frame(obj, prev, prev2, (30, 0, 0), 5, SIG, np.random.default_rng(3))
    assert ic["accepted"] == {} and ic["evaluations"] == 150
    assert not np.array_equal(a[GROUPS["legs"]], c[GROUPS["legs"]])


def test_accept_rule() -> None:
    """A "legs" mode that disagrees with "full": the flag keeps the full fitness from dropping."""
    truth, prev, prev2, obj = separable_problem(2, legs_weight=1.0)
    wrong = truth.copy()
    wrong[GROUPS["legs"]] += 4 * SIG[GROUPS["legs"]]

    def misleading(x: np.ndarray, mode: str) -> np.ndarray:
        if mode == "legs":
            return -np.sum(((x - wrong) / SIG)[:, GROUPS["legs"]] ** 2, axis=1)
        return obj(x, mode)

    _, safe = glpso_frame(misleading, prev, prev2, (60, 20, 20), 10, SIG,
                          np.random.default_rng(0), GLPSOConfig(accept_if_not_worse=True))
    _, loose = glpso_frame(misleading, prev, prev2, (60, 20, 20), 10, SIG,
                           np.random.default_rng(0), GLPSOConfig(accept_if_not_worse=False))
    assert safe["accepted"]["legs"] is False
    assert safe["fitness"]["final"] >= safe["fitness"]["global"]
    assert loose["accepted"]["legs"] is True
    assert loose["fitness"]["final"] < loose["fitness"]["global"]


def test_all_invalid_returns_previous() -> None:
    prev = zero_pose(0.95)

    def invalid(x: np.ndarray, mode: str) -> np.ndarray:
        return np.full(x.shape[0], -np.inf)

    runs = [
        glpso_frame(invalid, prev, None, (20, 5, 5), 3, SIG, np.random.default_rng(0)),
        pso_frame(invalid, prev, None, 30, 3, SIG, np.random.default_rng(0)),
    ]
    for best, info in runs:
        np.testing.assert_array_equal(best, prev)
        assert info["valid"] is False


def test_coarse_to_fine_stages_score_the_first_iterations_on_the_coarse_objective() -> None:
    """``coarse_fraction``: the first floor(f × iterations) iterations of every stage go to the
    coarse objective, the personal bests are re-scored on the full one, the rest run there;
    the accept checks and the final fitness are full."""
    truth, prev, prev2, obj = separable_problem(2)
    calls: dict[str, int] = {"fine": 0, "coarse": 0}

    def counted(name: str, f: Obj) -> Obj:
        def g(x: np.ndarray, mode: str) -> np.ndarray:
            calls[name] += x.shape[0]
            return f(x, mode)
        return g

    def blurred(x: np.ndarray, mode: str) -> np.ndarray:  # a coarser, biased landscape
        return obj(np.round(x, 3), mode) - 0.5

    cfg = GLPSOConfig(coarse_fraction=0.6)
    assert cfg.coarse_iterations(10) == 6 and cfg.coarse_iterations(1) == 0
    best, info = glpso_frame(counted("fine", obj), prev, prev2, (60, 20, 20), 10, SIG,
                             np.random.default_rng(0), cfg, counted("coarse", blurred))
    assert calls["coarse"] == 100 * 6
    assert calls["fine"] == 100 * (10 - 6 + 1) + 2 == info["evaluations"]
    assert info["fitness"]["final"] == obj(best[None], "full")[0]
    for g in ("torso", "arms", "legs"):
        assert rms(best, truth, g) < 0.5
    # no coarse objective, or a fraction of 0: the paper's schedule, bit for bit
    a, _ = glpso_frame(obj, prev, prev2, (60, 20, 20), 10, SIG, np.random.default_rng(0))
    b, _ = glpso_frame(obj, prev, prev2, (60, 20, 20), 10, SIG, np.random.default_rng(0),
                       GLPSOConfig(coarse_fraction=0.6), None)
    np.testing.assert_array_equal(a, b)
    p, ip = pso_frame(counted("fine", obj), prev, prev2, 50, 10, SIG, np.random.default_rng(0),
                      cfg, blurred)
    assert ip["evaluations"] == 50 * 5
    with pytest.raises(ValueError, match="coarse_fraction"):
        GLPSOConfig(coarse_fraction=1.0)
