"""Tests of the ask/tell PSO (swarmcap.optim.pso)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.optim import PSO, PSOConfig, reflect_into

C5 = np.array([0.3, -0.2, 0.5, 0.1, 0.7, -0.4])


def sphere(x: np.ndarray, mode: str = "full") -> np.ndarray:
    return -np.sum((x - C5[: x.shape[1]]) ** 2, axis=1)


def rastrigin(x: np.ndarray, mode: str = "full") -> np.ndarray:
    z = x - C5[: x.shape[1]]
    return -(10.0 * z.shape[1] + np.sum(z * z - 10.0 * np.cos(2.0 * np.pi * z), axis=1))


def _swarm(seed: int, p: int, d: int, half: float = 1.0, cfg: PSOConfig | None = None,
           mask: np.ndarray | None = None) -> PSO:
    rng = np.random.default_rng(seed)
    lo, hi = -half * np.ones(d), half * np.ones(d)
    return PSO(rng.uniform(lo, hi, (p, d)), lo, hi, mask, rng, cfg)


@pytest.mark.parametrize(
    "cfg",
    [PSOConfig(), PSOConfig(coefficients="inertia"), PSOConfig(topology="ring"),
     PSOConfig(bounds="clamp", init_velocity="uniform")],
    ids=["constriction", "inertia", "ring", "clamp-uniform-v0"],
)
def test_shifted_sphere_converges(cfg: PSOConfig) -> None:
    pso = _swarm(0, 30, 5, cfg=cfg).run(sphere, 120)
    np.testing.assert_allclose(pso.best_x, C5[:5], atol=2e-3)
    assert pso.best_f > -1e-5
    assert pso.iteration == 120 and pso.evaluations == 30 * 120


def test_shifted_rastrigin_3d() -> None:
    hits = 0
    for seed in range(5):
        pso = _swarm(seed, 30, 3, half=5.12).run(rastrigin, 150)
        hits += int(np.max(np.abs(pso.best_x - C5[:3])) < 1e-2)
    assert hits >= 4  # multimodal: most seeds reach the global minimum


def test_defaults_are_documented_values() -> None:
    assert PSOConfig().accelerations() == (2.05, 2.05)
    assert PSOConfig().chi == 0.7298
    cfg = PSOConfig(coefficients="inertia")
    assert cfg.accelerations() == (2.0, 2.0) and (cfg.w_start, cfg.w_end) == (0.9, 0.4)


def test_first_ask_is_x0_and_ask_is_idempotent() -> None:
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-1, 1, (7, 4))
    pso = PSO(x0, -np.ones(4), np.ones(4), None, rng)
    np.testing.assert_array_equal(pso.ask(), x0)
    pso.tell(sphere(x0))
    a = pso.ask()
    np.testing.assert_array_equal(a, pso.ask())
    assert not np.array_equal(a, x0)


def test_mask_keeps_frozen_dofs_exactly() -> None:
    rng = np.random.default_rng(2)
    d = 6
    mask = np.array([True, False, True, False, False, True])
    x0 = rng.uniform(-1, 1, (10, d))
    x0[:, 3] = 7.0  # even outside the bounds, an unmasked DOF is left alone
    pso = PSO(x0, -np.ones(d), np.ones(d), mask, rng)
    for _ in range(25):
        x = pso.ask()
        np.testing.assert_array_equal(x[:, ~mask], x0[:, ~mask])
        pso.tell(sphere(np.where(mask, x, 0.0)))
    np.testing.assert_array_equal(pso.best_x[~mask], x0[np.argmax(pso.pbest_f), ~mask])
    assert np.all(pso.v[:, ~mask] == 0.0)


@pytest.mark.parametrize("rule", ["reflect", "clamp"])
@pytest.mark.parametrize("coeff", ["constriction", "inertia"])
def test_bounds_hold_every_particle_every_iteration(rule: str, coeff: str) -> None:
    rng = np.random.default_rng(3)
    d = 4
    lo, hi = np.array([-1.0, 0.0, 2.0, -0.1]), np.array([1.0, 0.5, 9.0, 0.1])
    x0 = rng.uniform(lo - 1.0, hi + 1.0, (20, d))  # starts partly outside
    cfg = PSOConfig(bounds=rule, coefficients=coeff, vmax_fraction=1.0, init_velocity="uniform",
                    init_velocity_scale=1.0)
    pso = PSO(x0, lo, hi, None, rng, cfg, max_iterations=40)
    target = hi + 3.0  # optimum outside the box pushes particles against the bounds
    for _ in range(40):
        x = pso.ask()
        assert np.all(x >= lo) and np.all(x <= hi)
        assert np.all(np.abs(pso.v) <= pso.vmax + 1e-15)
        pso.tell(-np.sum((x - target) ** 2, axis=1))
    np.testing.assert_allclose(pso.best_x, hi, atol=5e-2)


def test_same_seed_identical_different_seed_differs() -> None:
    a = _swarm(5, 15, 5).run(rastrigin, 30)
    b = _swarm(5, 15, 5).run(rastrigin, 30)
    c = _swarm(6, 15, 5).run(rastrigin, 30)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, c.x)


def test_minus_inf_never_becomes_personal_best() -> None:
    rng = np.random.default_rng(7)
    x0 = rng.uniform(-1, 1, (20, 3))

    def half_invalid(x: np.ndarray, mode: str = "full") -> np.ndarray:
        f = sphere(x)
        f[x[:, 0] > 0.2] = -np.inf
        f[x[:, 1] > 0.9] = np.nan  # NaN counts as -inf
        return f

    pso = PSO(x0, -np.ones(3), np.ones(3), None, rng)
    for _ in range(40):
        x = pso.ask()
        f = half_invalid(x)
        old_f = pso.pbest_f.copy()
        pso.tell(f)
        had = np.isfinite(old_f)
        assert np.all(np.isfinite(pso.pbest_f[had]))  # a valid best is never lost
        assert np.all(pso.pbest_f >= old_f)
    assert np.isfinite(pso.best_f)
    assert pso.best_x[0] <= 0.2
    np.testing.assert_allclose(pso.best_x, [0.2, -0.2, 0.5], atol=5e-2)


def test_all_minus_inf() -> None:
    rng = np.random.default_rng(8)
    x0 = rng.uniform(-1, 1, (5, 2))
    pso = PSO(x0, -np.ones(2), np.ones(2), None, rng)
    pso.run(lambda x, m: np.full(x.shape[0], -np.inf), 5)
    assert pso.best_f == -np.inf
    np.testing.assert_array_equal(pso.best_x, x0[0])


def test_errors() -> None:
    rng = np.random.default_rng(0)
    x0 = np.zeros((3, 2))
    with pytest.raises(ValueError):
        PSO(np.zeros(3), -np.ones(2), np.ones(2), None, rng)
    with pytest.raises(ValueError):
        PSO(x0, np.ones(2), -np.ones(2), None, rng)
    with pytest.raises(ValueError):
        PSO(x0, -np.ones(2), np.ones(2), np.zeros(2, dtype=bool), rng)
    pso = PSO(x0, -np.ones(2), np.ones(2), None, rng)
    with pytest.raises(RuntimeError):
        pso.tell(np.zeros(3))
    pso.ask()
    with pytest.raises(ValueError):
        pso.tell(np.zeros(4))
    inert = PSO(x0, -np.ones(2), np.ones(2), None, rng, PSOConfig(coefficients="inertia"))
    inert.ask()
    inert.tell(np.zeros(3))
    with pytest.raises(RuntimeError):
        inert.ask()  # the inertia schedule needs max_iterations
    with pytest.raises(ValueError):
        PSOConfig(bounds="wrap")


def test_reflect_into() -> None:
    lo, hi = np.array([0.0, -1.0, 2.0]), np.array([1.0, 1.0, 2.0])
    x = np.array([[1.25, -1.5, 5.0], [-0.25, 3.5, 2.0], [0.5, 0.0, -3.0]])
    np.testing.assert_allclose(reflect_into(x, lo, hi),
                               [[0.75, -0.5, 2.0], [0.25, -0.5, 2.0], [0.5, 0.0, 2.0]])


def test_numba_update_is_bit_identical_to_the_numpy_statement() -> None:
    """``PSO._step`` (numba) against ``_step_reference`` (numpy): positions, velocities and
    the signs of zero velocities equal over random problems, every rule and topology, with
    frozen DOFs, degenerate bounds and invalid personal bests."""
    meta = np.random.default_rng(1)
    for trial in range(120):
        P, D = int(meta.integers(1, 30)), int(meta.integers(1, 10))
        lo = meta.uniform(-2, 0, D)
        hi = lo + meta.uniform(0, 3, D)
        if meta.random() < 0.2:
            hi[0] = lo[0]
        mask = meta.random(D) < 0.8
        mask[0] = True
        cfg = PSOConfig(coefficients=str(meta.choice(["constriction", "inertia"])),
                        topology=str(meta.choice(["global", "ring"])),
                        bounds=str(meta.choice(["reflect", "clamp"])),
                        init_velocity=str(meta.choice(["zero", "uniform"])))
        x0 = meta.uniform(-3, 3, (P, D))
        fast = PSO(x0, lo, hi, mask, np.random.default_rng(trial), cfg, max_iterations=6)
        ref = PSO(x0, lo, hi, mask, np.random.default_rng(trial), cfg, max_iterations=6)
        ref._step = ref._step_reference  # type: ignore[method-assign]
        for _ in range(6):
            xa, xb = fast.ask(), ref.ask()
            np.testing.assert_array_equal(xa, xb)
            np.testing.assert_array_equal(fast.v, ref.v)
            np.testing.assert_array_equal(np.signbit(fast.v), np.signbit(ref.v))
            f = -np.sum(xa ** 2, axis=1)
            f[meta.random(P) < 0.2] = -np.inf
            fast.tell(f)
            ref.tell(f)


def test_rescore_replaces_the_personal_bests_fitness() -> None:
    x0 = np.array([[0.0], [1.0], [2.0]])
    pso = PSO(x0, [-5.0], [5.0], rng=np.random.default_rng(0))
    with pytest.raises(RuntimeError):
        pso.rescore([0.0, 0.0, 0.0])
    pso.ask()
    pso.tell(np.array([3.0, 2.0, 1.0]))
    assert pso.best_f == 3.0 and pso.best_x[0] == 0.0
    pso.rescore([1.0, np.nan, 5.0])
    assert pso.best_f == 5.0 and pso.best_x[0] == 2.0
    np.testing.assert_array_equal(pso.pbest_f, [1.0, -np.inf, 5.0])
    with pytest.raises(ValueError):
        pso.rescore([1.0])
