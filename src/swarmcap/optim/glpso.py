"""One tracker frame of plain PSO or global-local PSO (GLPSO), paper §2.3 and Fig. 1.

Both take the objective as a callable ``objective(poses (P, 26), mode) -> (P,)`` (larger is
better, ``-inf`` invalid), e.g. ``FitnessEngine.evaluate``, with modes ``"full"``, ``"legs"``
and ``"arms"``; they need no images and are tested on analytic functions.

Re-diversification, eq. (1): ``x ~ N(x̂_{t−1}, Σ)`` with diagonal Σ = diag(σ²), reflected into
the joint limits (reflection rather than clamping, so no probability mass piles up on a
limit). Half of every initial swarm (the first ``ceil(P/2)`` particles) is drawn this way; when
two previous estimates exist, the other half gets the pelvis position (DOFs 0..2) from linear
motion, ``x̂_{t−1} + (x̂_{t−1} − x̂_{t−2})``, plus N(0, (s·σ_pelvis)²) with
``s = GLPSOConfig.predicted_sigma_scale``, and every other DOF from N(x̂_{t−1}, Σ).

GLPSO (``glpso_frame``), with budgets ``(n_g, n_l, n_a)`` and the same ``iterations`` in
every stage:

a) initial swarm of ``n_g`` particles as above;
b) PSO over all 26 DOF, mode ``"full"`` → global estimate x̂ᵍ;
c) ``n_l`` states: torso/head and arms from x̂ᵍ, legs ~ N(x̂_{t−1}^legs, Σ_legs) (the paper's
   arrow from t−1); with ``seed_with_current`` one of them carries the global-best legs
   unperturbed, so the refinement never loses what stage b) found;
d) PSO over the legs only (mask ``GROUPS["legs"]``), mode ``"legs"``;
e) the refined legs replace x̂ᵍ's legs — if ``accept_if_not_worse``, only when the pose's
   ``"full"`` fitness does not drop (one extra evaluation);
then the arms the same way (mode ``"arms"``, mask ``GROUPS["arms"]``; torso/legs from the
current estimate, arms ~ N(x̂_{t−1}^arms, Σ_arms), one particle with the current arms).

Budgets are counted in particles, as in the paper: plain PSO with P particles is compared with
GLPSO with ``paper_budgets(P)``; the total evaluations are then equal (``P × iterations``),
plus at most two ``"full"`` evaluations for the accept rule.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarmcap.body.skeleton import GROUPS, LOWER, N_DOF, PELVIS_TRANSLATION, UPPER
from swarmcap.optim.config import GLPSOConfig
from swarmcap.optim.pso import PSO, Objective, reflect_into

PELVIS_POSITION = np.arange(N_DOF, dtype=np.int64)[PELVIS_TRANSLATION]
"""DOF indices of the pelvis translation (the "location of the pelvis" of §2.3)."""

_PAPER_BUDGETS: dict[int, tuple[int, int, int]] = {
    100: (60, 20, 20),
    200: (100, 50, 50),
    300: (200, 50, 50),
}


def paper_budgets(n: int) -> tuple[int, int, int]:
    """GLPSO swarm sizes ``(global, legs, arms)`` equivalent to a PSO of ``n`` particles.

    The paper's three settings (§3, text under Table 1) are returned exactly: 100 → (60, 20,
    20), 200 → (100, 50, 50), 300 → (200, 50, 50). Any other ``n`` is split in proportion to
    the nearest of those settings (by ``|log n − log n_paper|``; 100 below 150, 200 up to 250,
    300 above), legs and arms rounded to the nearest integer (half up) and the remainder going
    to the global stage, so that the three always sum to ``n``. ``n < 3`` gives ``(n, 0, 0)``
    (no local stages).

    Raises
    ------
    ValueError
        If ``n < 1``.
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"particles must be >= 1, got {n}")
    if n in _PAPER_BUDGETS:
        return _PAPER_BUDGETS[n]
    if n < 3:
        return (n, 0, 0)
    ref = min(_PAPER_BUDGETS, key=lambda k: abs(np.log(n) - np.log(k)))
    g, legs, arms = _PAPER_BUDGETS[ref]
    nl = max(1, int(np.floor(n * legs / ref + 0.5)))
    na = max(1, int(np.floor(n * arms / ref + 0.5)))
    return (n - nl - na, nl, na)


def _vec(a: ArrayLike, what: str) -> NDArray[np.float64]:
    v = np.asarray(a, dtype=np.float64)
    if v.shape != (N_DOF,):
        raise ValueError(f"{what} must have shape ({N_DOF},), got {v.shape}")
    return v


def rediversify(
    mean: ArrayLike,
    sigma: ArrayLike,
    n: int,
    rng: np.random.Generator,
    lower: ArrayLike = LOWER,
    upper: ArrayLike = UPPER,
) -> NDArray[np.float64]:
    """Eq. (1): ``n`` states ``x ~ N(mean, diag(σ²))``, reflected into ``[lower, upper]``.

    Parameters
    ----------
    mean : array_like, shape (D,)
        x̂_{t−1} (SI units).
    sigma : array_like, shape (D,)
        Per-DOF standard deviation, ≥ 0 (e.g. ``SigmaConfig.vector(fps)``).
    n : int
        Number of states.
    rng : numpy.random.Generator
        Randomness.
    lower, upper : array_like, shape (D,)
        Bounds (default: the joint limits).

    Returns
    -------
    ndarray, shape (n, D)
    """
    mu = np.asarray(mean, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    if mu.ndim != 1 or s.shape != mu.shape or np.any(s < 0):
        raise ValueError(f"mean and sigma must be (D,) with sigma >= 0, got {mu.shape}, {s.shape}")
    x = mu + s * rng.standard_normal((int(n), mu.shape[0]))
    lo = np.asarray(lower, dtype=np.float64)
    hi = np.asarray(upper, dtype=np.float64)
    return reflect_into(x, lo, hi)


def predict_pelvis(prev: ArrayLike, prev2: ArrayLike | None) -> NDArray[np.float64]:
    """Linear-motion prediction of the pelvis position (DOFs 0..2).

    Returns ``prev`` with ``x̂^pelvis = x̂_{t−1} + (x̂_{t−1} − x̂_{t−2})`` (a copy), or ``prev``
    unchanged when ``prev2`` is None. Other DOFs are not predicted (the paper predicts only
    the pelvis location).
    """
    p = _vec(prev, "prev").copy()
    if prev2 is not None:
        q = _vec(prev2, "prev2")
        p[PELVIS_POSITION] = 2.0 * p[PELVIS_POSITION] - q[PELVIS_POSITION]
    return p


def joint_step(prev: NDArray[np.float64], prev2: ArrayLike | None,
               k: float) -> NDArray[np.float64] | None:
    """``k (x̂_{t−1} − x̂_{t−2})`` with the pelvis position left out (it has its own
    prediction), or None when ``k`` is 0 or there is no ``x̂_{t−2}`` (``predict_joints``)."""
    if not k or prev2 is None:
        return None
    step = float(k) * (prev - _vec(prev2, "prev2"))
    step[PELVIS_POSITION] = 0.0
    return step


def initial_swarm(
    prev: ArrayLike,
    prev2: ArrayLike | None,
    n: int,
    sigma: ArrayLike,
    rng: np.random.Generator,
    predicted_sigma_scale: float = 0.5,
    predict_joints: float = 0.0,
) -> NDArray[np.float64]:
    """Stage a): the first ``ceil(n/2)`` states from eq. (1), the rest with predicted pelvis.

    Parameters
    ----------
    prev, prev2 : array_like, shape (26,)
        x̂_{t−1} and x̂_{t−2} (``prev2`` None: all ``n`` states from eq. (1)).
    n : int
        Swarm size.
    sigma : array_like, shape (26,)
        Σ per DOF [m, rad].
    rng : numpy.random.Generator
        Randomness.
    predicted_sigma_scale : float
        Pelvis position noise of the predicted half, as a fraction of σ_pelvis.
    predict_joints : float
        The predicted half's other DOFs are drawn around ``x̂_{t−1} + k (x̂_{t−1} − x̂_{t−2})``
        with ``k = predict_joints`` (0: around x̂_{t−1}, the paper).

    Returns
    -------
    ndarray, shape (n, 26)
        Inside the joint limits.
    """
    p = _vec(prev, "prev")
    s = _vec(sigma, "sigma")
    x = rediversify(p, s, n, rng)
    if prev2 is not None and n > 1:
        half = (n + 1) // 2
        pred = predict_pelvis(p, prev2)
        s2 = s.copy()
        s2[PELVIS_POSITION] *= predicted_sigma_scale
        mean2 = p.copy()
        mean2[PELVIS_POSITION] = pred[PELVIS_POSITION]
        step = joint_step(p, prev2, predict_joints)
        if step is not None:
            x[half:] = reflect_into(x[half:] + step, LOWER, UPPER)
        # redraw the pelvis position of the second half around the prediction
        k = n - half
        sub = mean2[PELVIS_POSITION] + s2[PELVIS_POSITION] * rng.standard_normal((k, 3))
        x[half:, PELVIS_POSITION] = reflect_into(sub, LOWER[PELVIS_POSITION],
                                                 UPPER[PELVIS_POSITION])
    return x


def _local_swarm(
    current: NDArray[np.float64],
    prev: NDArray[np.float64],
    group: NDArray[np.int64],
    n: int,
    sigma: NDArray[np.float64],
    rng: np.random.Generator,
    seed_current: bool,
    recovery: bool = False,
    step: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    x = np.repeat(current[None, :], n, axis=0)
    draw = rediversify(prev[group], sigma[group], n, rng, LOWER[group], UPPER[group])
    if step is not None:  # the second half around the predicted limb (predict_joints)
        h = (n + 1) // 2
        draw[h:] = reflect_into(draw[h:] + step[group], LOWER[group], UPPER[group])
    x[:, group] = draw
    if seed_current:
        x[0, group] = current[group]
    if recovery and n >= 6:
        # hypotheses a swarm around the last estimate would not reach when that estimate has
        # gone wrong: the limbs left and right exchanged (a leg swap), and each side at rest
        # (a limb that was lost, e.g. a standing leg folded up); the swarm follows them only
        # if they fit better
        half = len(group) // 2
        left, right = group[:half], group[half:]
        for k, base in ((1, current), (2, prev)):
            x[k] = current
            x[k, left], x[k, right] = base[right], base[left]
        x[3] = current
        x[3, left] = np.clip(0.0, LOWER[left], UPPER[left])
        x[4] = current
        x[4, right] = np.clip(0.0, LOWER[right], UPPER[right])
    return x


def _run_stage(
    objective: Objective,
    x0: NDArray[np.float64],
    mask: NDArray[np.bool_],
    iterations: int,
    mode: str,
    rng: np.random.Generator,
    cfg: GLPSOConfig,
    coarse: Objective | None = None,
) -> tuple[PSO, int]:
    """One PSO stage; with a ``coarse`` objective its first ``cfg.coarse_iterations``
    iterations are scored on it, the personal bests re-scored on ``objective``, the rest on
    ``objective``.  Returns the swarm and the full-objective evaluations spent."""
    pso = PSO(x0, LOWER, UPPER, mask, rng, cfg.pso, max_iterations=iterations)
    k = cfg.coarse_iterations(iterations) if coarse is not None else 0
    if k == 0:
        pso.run(objective, iterations, mode)
        return pso, pso.evaluations
    assert coarse is not None
    pso.run(coarse, k, mode)
    pso.rescore(objective(pso.pbest_x.copy(), mode))
    pso.run(objective, iterations - k, mode)
    return pso, pso.n_particles * (iterations - k + 1)


def _eval1(objective: Objective, x: NDArray[np.float64], mode: str) -> float:
    f = np.asarray(objective(x[None, :], mode), dtype=np.float64).reshape(-1)
    if f.shape != (1,):
        raise ValueError(f"objective returned shape {f.shape} for one pose")
    v = float(f[0])
    return -np.inf if np.isnan(v) else v


def pso_frame(
    objective: Objective,
    prev: ArrayLike,
    prev2: ArrayLike | None,
    particles: int,
    iterations: int,
    sigma: ArrayLike,
    rng: np.random.Generator,
    cfg: GLPSOConfig | None = None,
    coarse: Objective | None = None,
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """One frame of the paper's plain PSO baseline: one swarm over all 26 DOF, mode "full".

    The swarm is initialised like GLPSO stage a) (half eq. (1), half linear-motion pelvis)
    when ``cfg.linear_half_in_pso`` (default, for a fair comparison), else all from eq. (1).

    Parameters
    ----------
    objective : callable
        ``objective(poses (P, 26), mode) -> (P,)``.
    prev, prev2 : array_like, shape (26,)
        x̂_{t−1}, x̂_{t−2} (None on the second frame of a sequence).
    particles, iterations : int
        Swarm size and iterations (swarm evaluations, the first one being the initial swarm).
    sigma : array_like, shape (26,)
        Σ per DOF [m, rad] for this frame rate.
    rng : numpy.random.Generator
        Randomness.
    cfg : GLPSOConfig, optional
        Swarm settings (``cfg.pso``) and initialisation options.
    coarse : callable, optional
        The objective at the coarse level, for the first ``cfg.coarse_fraction`` of the
        iterations (:func:`_run_stage`); None: all on ``objective``.

    Returns
    -------
    best : ndarray, shape (26,)
        The estimate x̂_t; ``prev`` (clipped into the limits) if every candidate was invalid.
    info : dict
        ``fitness`` {"global": f}, ``evaluations`` (int), ``time`` {"global": s},
        ``valid`` (bool: some candidate scored > -inf).
    """
    cfg = cfg if cfg is not None else GLPSOConfig()
    p = _vec(prev, "prev")
    s = _vec(sigma, "sigma")
    t0 = time.perf_counter()
    x0 = initial_swarm(p, prev2 if cfg.linear_half_in_pso else None, particles, s, rng,
                       cfg.predicted_sigma_scale, cfg.predict_joints)
    pso, n_eval = _run_stage(objective, x0, np.ones(N_DOF, dtype=bool), iterations, "full",
                             rng, cfg, coarse)
    valid = bool(pso.best_f > -np.inf)
    best = pso.best_x if valid else np.clip(p, LOWER, UPPER)
    info: dict[str, Any] = {
        "fitness": {"global": pso.best_f, "final": pso.best_f},
        "evaluations": n_eval,
        "time": {"global": time.perf_counter() - t0},
        "valid": valid,
    }
    return best, info


def glpso_frame(
    objective: Objective,
    prev: ArrayLike,
    prev2: ArrayLike | None,
    budgets: tuple[int, int, int],
    iterations: int,
    sigma: ArrayLike,
    rng: np.random.Generator,
    cfg: GLPSOConfig | None = None,
    coarse: Objective | None = None,
) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """One frame of global-local PSO (paper §2.3, Fig. 1), stages a)-e) then the arms.

    Parameters
    ----------
    objective : callable
        ``objective(poses (P, 26), mode) -> (P,)`` with modes "full", "legs", "arms".
    prev, prev2 : array_like, shape (26,)
        x̂_{t−1}, x̂_{t−2} (None when only one previous estimate exists).
    budgets : tuple of 3 int
        Swarm sizes (global ≥ 1, legs ≥ 0, arms ≥ 0); 0 skips that local stage. See
        :func:`paper_budgets`.
    iterations : int
        Iterations of every stage.
    sigma : array_like, shape (26,)
        Σ per DOF [m, rad] for this frame rate.
    rng : numpy.random.Generator
        Randomness.
    cfg : GLPSOConfig, optional
        Accept rule, seeding, swarm settings.
    coarse : callable, optional
        The objective at the coarse level, for the first ``cfg.coarse_fraction`` of every
        stage's iterations (:func:`_run_stage`); the accept checks and the final fitness
        are on ``objective``.  None: all on ``objective``.

    Returns
    -------
    best : ndarray, shape (26,)
        The estimate x̂_t; ``prev`` (clipped into the limits) if the global stage found no
        valid pose (the local stages are then skipped).
    info : dict
        ``fitness``: {"global": full-mode f after b), "legs": legs-mode f of the legs swarm's
        best, "arms": arms-mode f, "final": full-mode f of the returned pose}; ``accepted``:
        {"legs": bool, "arms": bool}; ``evaluations``: total evaluations of ``objective``
        (int, accept checks and the re-scoring after coarse iterations included; the coarse
        objective's are not counted); ``stage_evaluations``: per stage; ``time``: seconds per
        stage {"global", "legs", "arms"}; ``valid``: bool.
    """
    cfg = cfg if cfg is not None else GLPSOConfig()
    p = _vec(prev, "prev")
    s = _vec(sigma, "sigma")
    b = tuple(int(v) for v in budgets)
    if len(b) != 3 or b[0] < 1 or min(b) < 0:
        raise ValueError(f"budgets must be (global >= 1, legs >= 0, arms >= 0), got {budgets}")
    n_g, n_l, n_a = b
    fit: dict[str, float] = {}
    times: dict[str, float] = {}
    evals: dict[str, int] = {}
    accepted: dict[str, bool] = {}

    t0 = time.perf_counter()
    x0 = initial_swarm(p, prev2, n_g, s, rng, cfg.predicted_sigma_scale, cfg.predict_joints)
    step = joint_step(p, prev2, cfg.predict_joints)
    pso, evals["global"] = _run_stage(objective, x0, np.ones(N_DOF, dtype=bool), iterations,
                                      "full", rng, cfg, coarse)
    current, f_full = pso.best_x, pso.best_f
    fit["global"] = f_full
    times["global"] = time.perf_counter() - t0
    valid = f_full > -np.inf
    if not valid:
        current = np.clip(p, LOWER, UPPER)

    for name, n_loc in (("legs", n_l), ("arms", n_a)):
        if n_loc < 1 or not valid:
            continue
        t0 = time.perf_counter()
        group = GROUPS[name]
        mask = np.zeros(N_DOF, dtype=bool)
        mask[group] = True
        x0 = _local_swarm(current, p, group, n_loc, s, rng, cfg.seed_with_current,
                          cfg.recovery_seeds, step)
        loc, evals[name] = _run_stage(objective, x0, mask, iterations, name, rng, cfg, coarse)
        fit[name] = loc.best_f
        cand = current.copy()
        cand[group] = loc.best_x[group]
        ok = bool(loc.best_f > -np.inf)
        if ok and cfg.accept_if_not_worse:
            f_cand = _eval1(objective, cand, "full")
            evals[name] += 1
            ok = f_cand >= f_full
            if ok:
                f_full = f_cand
        elif ok:
            f_full = np.nan  # unknown until evaluated at the end
        if ok:
            current = cand
        accepted[name] = bool(ok)
        times[name] = time.perf_counter() - t0
    if np.isnan(f_full):
        f_full = _eval1(objective, current, "full")
        evals["final"] = 1
    fit["final"] = f_full
    info: dict[str, Any] = {
        "fitness": fit,
        "accepted": accepted,
        "evaluations": int(sum(evals.values())),
        "stage_evaluations": evals,
        "time": times,
        "valid": bool(valid),
    }
    return current, info
