"""Annealed particle filter (APF) of Deutscher & Reid, the classic baseline, on the same objective.

References: Deutscher, Blake & Reid, "Articulated body motion capture by annealed particle
filtering", CVPR 2000; Deutscher & Reid, "Articulated body motion capture by stochastic
search", IJCV 61(2):185-205, 2005; the PARSEC ``bodytrack`` implementation
(``docs/formats/PARSEC.md`` §7).

Per frame, for each layer m = 0..L−1:

1. resample the N particles by their weights (systematic resampling: one uniform draw, low
   variance; deterministic given the generator);
2. add Gaussian noise with the layer's std vector (``schedule``, see :class:`APFConfig`;
   default σ·(√0.5)^m, i.e. broad first, then narrower), reflected into the joint limits;
3. re-score every particle: ``f = objective(x, mode)`` (larger is better, ``-inf`` invalid);
4. weights ``w = exp(β (f − max f))`` with β ≥ 0 found by bisection so that the survival
   rate ``D(β) = (Σw)² / (N Σw²)`` equals α. (PARSEC writes ``exp(β (score − min score))``
   for a score that is a negative log-likelihood; the normalised weights are the same, and
   subtracting the maximum cannot overflow.) ``D`` falls monotonically from 1 at β = 0 to
   (number of maximisers)/N as β → ∞; β's bracket is grown by doubling from 1 until
   ``D < α`` (at most 2⁶⁰), so no fitness scale is assumed. If α cannot be reached (all
   valid scores equal, or ties at the maximum keep D ≥ α) the largest β tried is used.
   Invalid particles get weight 0; if all are invalid the weights stay uniform.

Output: the weighted mean of the last layer's particles (angles averaged linearly, fine at
these spreads, as in PARSEC) and the weighted set, which the next frame starts from.
Cost: ``N × L`` evaluations per frame; to compare with PSO at equal cost use
:func:`apf_particles_for_budget`.
"""

from __future__ import annotations

import time
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarmcap.body.skeleton import LOWER, N_DOF, UPPER
from swarmcap.optim.config import APFConfig
from swarmcap.optim.pso import Objective, reflect_into


class APFState(NamedTuple):
    """Weighted particle set carried from frame to frame.

    Attributes
    ----------
    particles : ndarray, shape (N, 26)
        States [m, rad].
    weights : ndarray, shape (N,)
        Normalised weights (sum 1).
    """

    particles: NDArray[np.float64]
    weights: NDArray[np.float64]


def survival_rate(w: ArrayLike) -> float:
    """``(Σw)² / (N Σw²)`` of non-negative weights ``(N,)`` (1 = uniform; 1/N = one survivor)."""
    a = np.asarray(w, dtype=np.float64)
    s2 = float(np.sum(a * a))
    if s2 == 0.0:
        return 0.0
    return float(np.sum(a)) ** 2 / (a.size * s2)


def _weights(f: NDArray[np.float64], beta: float) -> NDArray[np.float64]:
    fmax = np.max(f)
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(f), np.exp(beta * (f - fmax)), 0.0)


def beta_for_survival(
    f: ArrayLike, alpha: float, tol: float = 1e-6, max_iter: int = 200
) -> float:
    """β ≥ 0 such that ``w = exp(β (f − max f))`` has survival rate α (bisection).

    Parameters
    ----------
    f : array_like, shape (N,)
        Scores, larger is better; ``-inf`` (or NaN) entries get weight 0 and count in N.
    alpha : float
        Target survival rate in (0, 1].
    tol : float
        Stop when ``|D(β) − α| ≤ tol``.
    max_iter : int
        Bisection steps at most.

    Returns
    -------
    float
        β; 0 if no score is valid; the largest β tried if α cannot be reached.
    """
    a = np.asarray(f, dtype=np.float64)
    a = np.where(np.isnan(a), -np.inf, a)
    if not np.any(np.isfinite(a)):
        return 0.0
    if alpha >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while survival_rate(_weights(a, hi)) > alpha and hi < 2.0**60:
        lo, hi = hi, hi * 2.0
    if survival_rate(_weights(a, hi)) > alpha:
        return hi
    for _ in range(max_iter):
        mid = 0.5 * (lo + hi)
        d = survival_rate(_weights(a, mid))
        if abs(d - alpha) <= tol:
            return mid
        if d > alpha:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def layer_stds(sigma: ArrayLike, layers: int, cfg: APFConfig | None = None) -> NDArray[np.float64]:
    """Noise std vector of each layer, shape (L, D), in the order the layers run.

    ``"geometric"``: ``σ·decay^(m/2)``, m = 0..L−1. ``"parsec"``: ``σ·decay^((m+1)/2)`` for
    m = 0..L−2, then σ in the last layer (PARSEC bodytrack's order, docs/formats/PARSEC.md §7).
    """
    cfg = cfg if cfg is not None else APFConfig()
    s = np.asarray(sigma, dtype=np.float64)
    m = np.arange(layers, dtype=np.float64)
    if cfg.schedule == "geometric":
        fac = cfg.decay ** (m / 2.0)
    else:
        fac = cfg.decay ** ((m + 1.0) / 2.0)
        fac[-1] = 1.0
    return fac[:, None] * s[None, :]


def systematic_resample(w: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices ``(N,)`` drawn by systematic resampling of normalised weights ``w (N,)``."""
    n = w.size
    c = np.cumsum(w)
    c[-1] = 1.0
    u = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(c, u, side="right"), n - 1).astype(np.int64)


def apf_initial_state(
    pose: ArrayLike,
    n: int,
    sigma: ArrayLike,
    rng: np.random.Generator,
) -> APFState:
    """N particles drawn around the initial pose with noise σ, uniform weights (no scoring).

    Parameters
    ----------
    pose : array_like, shape (26,)
        Initial pose [m, rad].
    n : int
        Number of particles.
    sigma : array_like, shape (26,)
        Std per DOF.
    rng : numpy.random.Generator
        Randomness.
    """
    p = np.asarray(pose, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    if p.shape != (N_DOF,) or s.shape != (N_DOF,):
        raise ValueError(f"pose and sigma must have shape ({N_DOF},), got {p.shape}, {s.shape}")
    x = reflect_into(p + s * rng.standard_normal((int(n), N_DOF)), LOWER, UPPER)
    return APFState(x, np.full(int(n), 1.0 / int(n)))


def apf_particles_for_budget(particles: int, iterations: int, layers: int) -> int:
    """APF particle count N with ``N × layers ≈ particles × iterations`` evaluations."""
    return max(1, int(round(particles * iterations / layers)))


def apf_frame(
    objective: Objective,
    particles: ArrayLike,
    weights: ArrayLike,
    layers: int,
    alpha: float = 0.5,
    sigma: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    cfg: APFConfig | None = None,
) -> tuple[NDArray[np.float64], APFState, dict[str, Any]]:
    """One frame of the annealed particle filter.

    Parameters
    ----------
    objective : callable
        ``objective(poses (N, 26), mode) -> (N,)``, larger is better (a log-likelihood up to
        scale: β absorbs the scale).
    particles : array_like, shape (N, 26)
        Particle set from the previous frame (or :func:`apf_initial_state`).
    weights : array_like, shape (N,)
        Their weights (≥ 0, normalised here).
    layers : int
        L annealing layers.
    alpha : float
        Target survival rate per layer.
    sigma : array_like, shape (26,)
        Base noise std per DOF [m, rad] (required).
    rng : numpy.random.Generator
        Randomness (required).
    cfg : APFConfig, optional
        Schedule, decay, mode, β tolerance (its ``survival`` is not read here: ``alpha``
        is; :class:`swarmcap.optim.frame.APFFrame` passes ``cfg.survival``).

    Returns
    -------
    estimate : ndarray, shape (26,)
        Weighted mean of the final particles.
    state : APFState
        Final particles and normalised weights, for the next frame.
    info : dict
        ``fitness`` (best score of the last layer), ``fitness_mean`` (weighted mean score),
        ``betas`` (list per layer), ``survival`` (list per layer), ``evaluations`` (N × L),
        ``time`` (s).
    """
    if sigma is None or rng is None:
        raise ValueError("sigma and rng are required")
    cfg = cfg if cfg is not None else APFConfig()
    x = np.array(particles, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != N_DOF or x.shape[0] < 1:
        raise ValueError(f"particles must have shape (N, {N_DOF}), got {x.shape}")
    n = x.shape[0]
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (n,) or np.any(~np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ValueError(f"weights must be ({n},) finite, >= 0, not all 0; got {w.shape}")
    if layers < 1:
        raise ValueError(f"layers must be >= 1, got {layers}")
    w = w / w.sum()
    stds = layer_stds(np.asarray(sigma, dtype=np.float64), layers, cfg)
    t0 = time.perf_counter()
    betas: list[float] = []
    surv: list[float] = []
    f = np.full(n, -np.inf)
    for m in range(layers):
        idx = systematic_resample(w, rng)
        x = reflect_into(x[idx] + stds[m] * rng.standard_normal((n, N_DOF)), LOWER, UPPER)
        f = np.asarray(objective(x, cfg.mode), dtype=np.float64).reshape(n)
        f = np.where(np.isnan(f), -np.inf, f)
        if not np.any(np.isfinite(f)):
            w = np.full(n, 1.0 / n)
            betas.append(0.0)
            surv.append(1.0)
            continue
        beta = 1.0 if layers == 1 and cfg.schedule == "parsec" else beta_for_survival(
            f, alpha, cfg.beta_tol)
        wu = _weights(f, beta)
        w = wu / wu.sum()
        betas.append(float(beta))
        surv.append(survival_rate(w))
    estimate = np.sum(w[:, None] * x, axis=0)
    finite = np.isfinite(f)
    info: dict[str, Any] = {
        "fitness": float(np.max(f)) if finite.any() else -np.inf,
        "fitness_mean": float(np.sum(w[finite] * f[finite])) if finite.any() else -np.inf,
        "betas": betas,
        "survival": surv,
        "evaluations": n * layers,
        "time": time.perf_counter() - t0,
    }
    return estimate, APFState(x, w), info
