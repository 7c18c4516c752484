"""Ask/tell particle swarm optimiser with a dimension mask and bounds (paper §2.3, ref. [8]).

Maximises: larger fitness is better; ``-inf`` (and NaN, which is read as ``-inf``) marks an
invalid candidate.

One *iteration* is one ``ask()``/``tell()`` round, i.e. one evaluation of the whole swarm.
The first ``ask()`` returns the initial positions unchanged, so ``run(objective, n)`` costs
exactly ``P × n`` evaluations and performs ``n − 1`` velocity/position updates.

Update (per particle i and dimension d, ``r1, r2 ~ U(0, 1)`` drawn afresh each time)::

    constriction:  v ← χ (v + c1 r1 (p_i − x) + c2 r2 (n_i − x))       (Clerc & Kennedy 2002)
    inertia:       v ← w v + c1 r1 (p_i − x) + c2 r2 (n_i − x)         (Shi & Eberhart 1998)
    v ← clip(v, −vmax, vmax);  x ← x + v;  then the bounds rule

with ``p_i`` the personal best and ``n_i`` the neighbourhood best (the global best, or the
best personal best in a ring of ``2k + 1`` particles). A particle whose personal best is still
``-inf`` (it has never seen a valid pose) uses ``n_i`` in place of ``p_i``, so it is drawn
towards the valid region instead of its own invalid start.

Bounds: ``"reflect"`` mirrors an out-of-range coordinate at the bound it crossed and reverses
that velocity component; ``"clamp"`` puts the coordinate on the bound and zeroes that velocity
component. Positions of masked DOFs are inside ``[lower, upper]`` after every step; DOFs
outside the mask never move and keep the values of the initial positions bit for bit.

Personal bests: a new fitness replaces the personal best only when strictly larger, so an
invalid (``-inf``) evaluation never replaces a valid one; the first evaluation is the initial
personal best even when it is ``-inf``. ``best_f`` is ``-inf`` only if every evaluation so far
was invalid, and then ``best_x`` is the first particle's initial position.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from swarmcap.optim.config import PSOConfig

Objective = Callable[[NDArray[np.float64], str], NDArray[np.float64]]
"""``objective(poses (P, D), mode) -> (P,)`` fitness, larger is better, ``-inf`` invalid."""


def reflect_into(
    x: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Mirror coordinates into ``[lower, upper]`` (a triangle wave, so any overshoot works).

    Parameters
    ----------
    x : ndarray, shape (..., D)
        Coordinates.
    lower, upper : ndarray, shape (D,)
        Finite bounds, ``lower <= upper``; where they are equal the result is ``lower``.

    Returns
    -------
    ndarray, shape (..., D)
        Coordinates inside the bounds (values inside are returned unchanged).
    """
    span = upper - lower
    safe = np.where(span > 0, span, 1.0)
    y = np.mod(x - lower, 2.0 * safe)
    y = np.where(y > safe, 2.0 * safe - y, y)
    out = np.where(span > 0, lower + y, lower)
    inside = (x >= lower) & (x <= upper)
    return np.where(inside, x, out)


@njit(cache=True)
def _move(x: NDArray[np.float64], v: NDArray[np.float64], pbest_x: NDArray[np.float64],
          pbest_f: NDArray[np.float64], nbest: NDArray[np.float64], r1: NDArray[np.float64],
          r2: NDArray[np.float64], c1: float, c2: float, constriction: bool, coef: float,
          vmax: NDArray[np.float64], mask: NDArray[np.bool_], lower: NDArray[np.float64],
          upper: NDArray[np.float64], x0: NDArray[np.float64], reflect: bool,
          x_out: NDArray[np.float64], v_out: NDArray[np.float64]) -> None:  # pragma: no cover
    """The PSO update of :meth:`PSO._step_reference`, element by element in the same
    floating-point order (so bit-identical): ``coef`` is χ (``constriction``) or the inertia
    weight; ``nbest`` (P, D) the neighbourhood bests; results into ``x_out``, ``v_out``."""
    P, D = x.shape
    for i in range(P):
        no_pbest = pbest_f[i] == -np.inf
        for j in range(D):
            xi = x[i, j]
            nb = nbest[i, j]
            pb = nb if no_pbest else pbest_x[i, j]
            acc = c1 * r1[i, j] * (pb - xi) + c2 * r2[i, j] * (nb - xi)
            if constriction:
                vv = coef * (v[i, j] + acc)
            else:
                vv = coef * v[i, j] + acc
            vv = min(max(vv, -vmax[j]), vmax[j])
            if not mask[j]:
                vv = 0.0
            xn = xi + vv
            lo = lower[j]
            hi = upper[j]
            out = xn < lo or xn > hi
            if out:
                if reflect:
                    span = hi - lo
                    if span > 0:
                        y = (xn - lo) % (2.0 * span)
                        if y > span:
                            y = 2.0 * span - y
                        xn = lo + y
                    else:
                        xn = lo
                    vv = -vv
                else:
                    xn = min(max(xn, lo), hi)
                    vv = 0.0
            x_out[i, j] = xn if mask[j] else x0[i, j]
            v_out[i, j] = vv


def _as_fitness(f: ArrayLike, n: int) -> NDArray[np.float64]:
    a = np.asarray(f, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"fitness must have shape ({n},), got {a.shape}")
    return np.where(np.isnan(a), -np.inf, a)


class PSO:
    """Particle swarm optimiser, ask/tell, vectorised over particles.

    Parameters
    ----------
    x0 : array_like, shape (P, D)
        Initial positions (e.g. from eq. (1)). Masked DOFs are brought into the bounds by the
        bounds rule; unmasked DOFs are kept exactly, whatever their value.
    lower, upper : array_like, shape (D,)
        Finite per-DOF bounds (SI units), ``lower <= upper``.
    mask : array_like of bool, shape (D,), optional
        DOFs that move; default all.
    rng : numpy.random.Generator
        The only source of randomness.
    config : PSOConfig, optional
        Coefficients, topology, bounds rule, velocity clamp and initial velocities.
    max_iterations : int, optional
        Length of the run, needed by the inertia-weight schedule (``run`` sets it).
    vmax : array_like, shape (D,), optional
        Per-DOF velocity clamp overriding ``config.vmax_fraction · (upper − lower)``.

    Attributes
    ----------
    iteration : int
        Number of ``tell`` calls so far (swarm evaluations).
    evaluations : int
        ``iteration × P``.

    Raises
    ------
    ValueError
        On bad shapes, non-finite or crossed bounds, an empty mask, or P < 1.
    """

    def __init__(
        self,
        x0: ArrayLike,
        lower: ArrayLike,
        upper: ArrayLike,
        mask: ArrayLike | None = None,
        rng: np.random.Generator | None = None,
        config: PSOConfig | None = None,
        *,
        max_iterations: int | None = None,
        vmax: ArrayLike | None = None,
    ) -> None:
        x = np.array(x0, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
            raise ValueError(f"x0 must have shape (P, D) with P, D >= 1, got {np.shape(x0)}")
        p, d = x.shape
        lo = np.asarray(lower, dtype=np.float64)
        hi = np.asarray(upper, dtype=np.float64)
        if lo.shape != (d,) or hi.shape != (d,):
            raise ValueError(f"lower/upper must have shape ({d},), got {lo.shape}, {hi.shape}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
            raise ValueError("bounds must be finite with lower <= upper")
        m = np.ones(d, dtype=bool) if mask is None else np.asarray(mask)
        if m.shape != (d,) or m.dtype != np.bool_:
            raise ValueError(f"mask must be a bool array of shape ({d},), got {m.dtype} {m.shape}")
        if not m.any():
            raise ValueError("mask selects no DOF")
        if rng is None:
            raise ValueError("rng (numpy.random.Generator) is required")
        self.config = config if config is not None else PSOConfig()
        self.rng = rng
        self.lower, self.upper, self.mask = lo.copy(), hi.copy(), m.copy()
        self.max_iterations = max_iterations
        self.c1, self.c2 = self.config.accelerations()
        if vmax is None:
            self.vmax = self.config.vmax_fraction * (hi - lo)
        else:
            self.vmax = np.asarray(vmax, dtype=np.float64).copy()
            if self.vmax.shape != (d,) or np.any(self.vmax < 0):
                raise ValueError(f"vmax must be >= 0 with shape ({d},), got {self.vmax.shape}")
        self.vmax = np.where(m, self.vmax, 0.0)
        # Bring masked DOFs into the bounds; unmasked ones stay exactly as given.
        xin = self._bound_positions(x)[0]
        self.x = np.where(m, xin, x)
        self.x0_frozen = x.copy()
        if self.config.init_velocity == "zero":
            self.v = np.zeros((p, d))
        else:
            u = rng.uniform(-1.0, 1.0, size=(p, d))
            self.v = u * (self.config.init_velocity_scale * self.vmax)
        self.pbest_x = self.x.copy()
        self.pbest_f = np.full(p, -np.inf)
        self.iteration = 0
        self._asked = False
        self._gbest_i = 0

    # -- properties -------------------------------------------------------------------
    @property
    def n_particles(self) -> int:
        """Swarm size P."""
        return int(self.x.shape[0])

    @property
    def evaluations(self) -> int:
        """Fitness evaluations told so far (``iteration × P``)."""
        return self.iteration * self.n_particles

    @property
    def best_x(self) -> NDArray[np.float64]:
        """Best position found so far, shape (D,) (a copy)."""
        return self.pbest_x[self._gbest_i].copy()

    @property
    def best_f(self) -> float:
        """Best fitness found so far (``-inf`` before any valid evaluation)."""
        return float(self.pbest_f[self._gbest_i])

    # -- internals --------------------------------------------------------------------
    def _bound_positions(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        out = (x < self.lower) | (x > self.upper)
        if self.config.bounds == "reflect":
            y = reflect_into(x, self.lower, self.upper)
        else:
            y = np.clip(x, self.lower, self.upper)
        return y, out

    def _neighbourhood_best(self) -> NDArray[np.float64]:
        if self.config.topology == "global":
            return np.broadcast_to(self.pbest_x[self._gbest_i], self.x.shape)
        k = min(self.config.ring_k, (self.n_particles - 1) // 2)
        if k == 0:
            return np.broadcast_to(self.pbest_x[self._gbest_i], self.x.shape)
        idx = np.arange(self.n_particles)
        shifts = np.arange(-k, k + 1)
        nb = (idx[:, None] + shifts[None, :]) % self.n_particles  # (P, 2k+1)
        best = nb[idx, np.argmax(self.pbest_f[nb], axis=1)]
        return self.pbest_x[best]

    def _inertia(self) -> float:
        """The inertia weight of this update (inertia-weight coefficients)."""
        cfg = self.config
        if self.max_iterations is None:
            raise RuntimeError("inertia-weight PSO needs max_iterations (or use run())")
        n_upd = max(self.max_iterations - 1, 1)
        k = min(self.iteration - 1, n_upd - 1)  # 0 at the first update
        frac = k / (n_upd - 1) if n_upd > 1 else 0.0
        return float(cfg.w_start + (cfg.w_end - cfg.w_start) * frac)

    def _step(self) -> None:
        """One velocity/position update (numba, :func:`_move`; bit-identical to
        :meth:`_step_reference`)."""
        cfg = self.config
        p, d = self.x.shape
        nbest = np.ascontiguousarray(self._neighbourhood_best())
        r1 = self.rng.random((p, d))
        r2 = self.rng.random((p, d))
        constriction = cfg.coefficients == "constriction"
        coef = float(cfg.chi) if constriction else self._inertia()
        x, v = np.empty_like(self.x), np.empty_like(self.v)
        _move(self.x, self.v, self.pbest_x, self.pbest_f, nbest, r1, r2, float(self.c1),
              float(self.c2), constriction, coef, self.vmax, self.mask, self.lower, self.upper,
              self.x0_frozen, cfg.bounds == "reflect", x, v)
        self.x, self.v = x, v

    def _step_reference(self) -> None:
        """:meth:`_step` in numpy (the statement of the update; tests hold ``_step`` to it)."""
        cfg = self.config
        p, d = self.x.shape
        nbest = self._neighbourhood_best()
        pb = np.where(np.isneginf(self.pbest_f)[:, None], nbest, self.pbest_x)
        r1 = self.rng.random((p, d))
        r2 = self.rng.random((p, d))
        acc = self.c1 * r1 * (pb - self.x) + self.c2 * r2 * (nbest - self.x)
        if cfg.coefficients == "constriction":
            v = cfg.chi * (self.v + acc)
        else:
            v = self._inertia() * self.v + acc
        v = np.clip(v, -self.vmax, self.vmax)
        v = np.where(self.mask, v, 0.0)
        xn, out = self._bound_positions(self.x + v)
        if cfg.bounds == "reflect":
            v = np.where(out, -v, v)
        else:
            v = np.where(out, 0.0, v)
        self.x = np.where(self.mask, xn, self.x0_frozen)
        self.v = v

    # -- public API -------------------------------------------------------------------
    def ask(self) -> NDArray[np.float64]:
        """Positions to evaluate next, shape (P, D) (a copy).

        The first call returns the initial positions; later calls move the swarm once per
        ``tell``. Calling ``ask`` twice without ``tell`` returns the same positions.
        """
        if not self._asked:
            if self.iteration > 0:
                self._step()
            self._asked = True
        return self.x.copy()

    def tell(self, fitness: ArrayLike) -> None:
        """Report the fitness ``(P,)`` of the positions from the last ``ask`` (NaN = -inf).

        Raises
        ------
        RuntimeError
            If ``ask`` was not called first.
        ValueError
            If the shape is not (P,).
        """
        if not self._asked:
            raise RuntimeError("tell() without ask()")
        f = _as_fitness(fitness, self.n_particles)
        if self.iteration == 0:
            self.pbest_f = f.copy()
            self.pbest_x = self.x.copy()
        else:
            better = f > self.pbest_f
            self.pbest_f = np.where(better, f, self.pbest_f)
            self.pbest_x = np.where(better[:, None], self.x, self.pbest_x)
        if np.any(self.pbest_f > -np.inf):
            self._gbest_i = int(np.argmax(self.pbest_f))
        self.iteration += 1
        self._asked = False

    def rescore(self, fitness: ArrayLike) -> None:
        """Replace the personal bests' fitness with ``fitness`` ``(P,)`` of ``pbest_x``
        scored again (NaN = -inf), e.g. by a finer objective after coarse iterations; the
        global best is chosen again.  Positions, velocities and the iteration count stay.

        Raises
        ------
        RuntimeError
            Before the first ``tell`` or between ``ask`` and ``tell``.
        ValueError
            If the shape is not (P,).
        """
        if self.iteration == 0 or self._asked:
            raise RuntimeError("rescore() needs told personal bests and no pending ask()")
        self.pbest_f = _as_fitness(fitness, self.n_particles).copy()
        self._gbest_i = int(np.argmax(self.pbest_f)) if np.any(self.pbest_f > -np.inf) else 0

    def run(self, objective: Objective, iterations: int, mode: str = "full") -> PSO:
        """Run ``iterations`` ask/tell rounds with ``objective(x, mode)``; returns ``self``.

        Raises
        ------
        ValueError
            If ``iterations < 1``.
        """
        if iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {iterations}")
        if self.max_iterations is None:
            self.max_iterations = self.iteration + iterations
        for _ in range(iterations):
            x = self.ask()
            self.tell(objective(x, mode))
        return self
