"""One protocol for a tracker frame of any optimiser: ``step(objective, prev, prev2, rng)``.

The frame loop (:mod:`swarmcap.track.loop`) knows optimisers only through
:class:`FrameOptimizer`, made by :func:`make_optimizer` from an :class:`OptimiserSpec`:

- ``"glpso"``: :func:`~swarmcap.optim.glpso.glpso_frame` with the spec's budgets;
- ``"pso"``: :func:`~swarmcap.optim.glpso.pso_frame` with ``particles``;
- ``"apf"``: :func:`~swarmcap.optim.apf.apf_frame`, whose weighted particle set is carried
  from frame to frame (and saved in checkpoints: :meth:`FrameOptimizer.carried`).

Adding a fourth optimiser: write a class with these four methods, add it to
:func:`make_optimizer` and ``swarmcap.track.config.METHODS``, and copy
``tests/test_optim_frame.py`` (the protocol on an analytic objective).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from swarmcap.optim.apf import (
    APFState,
    apf_frame,
    apf_initial_state,
    apf_particles_for_budget,
)
from swarmcap.optim.config import APFConfig, GLPSOConfig, SigmaConfig
from swarmcap.optim.glpso import glpso_frame, pso_frame
from swarmcap.optim.pso import Objective

FloatArray = NDArray[np.float64]

__all__ = ["FrameOptimizer", "FrameResult", "OptimiserSpec", "make_optimizer"]


@dataclass(frozen=True)
class OptimiserSpec:
    """What :func:`make_optimizer` needs (``swarmcap.track.RunConfig.optimiser``).

    Attributes
    ----------
    method : {"glpso", "pso", "apf"}
    particles, iterations : int
        PSO swarm size and iterations per stage; APF spends ``particles × iterations``
        evaluations per frame.
    budgets : tuple of 3 int
        GLPSO (global, legs, arms) swarm sizes.
    apf_layers : int
        APF annealing layers.
    glpso, apf, sigma : GLPSOConfig, APFConfig, SigmaConfig
    """

    method: str
    particles: int
    iterations: int
    budgets: tuple[int, int, int]
    apf_layers: int
    glpso: GLPSOConfig = field(default_factory=GLPSOConfig)
    apf: APFConfig = field(default_factory=APFConfig)
    sigma: SigmaConfig = field(default_factory=SigmaConfig)


@dataclass(frozen=True)
class FrameResult:
    """What one frame of an optimiser found.

    Attributes
    ----------
    pose : ndarray, shape (26,)
        The estimate x̂_t [m, rad].
    fitness : dict of str to float
        Fitness per stage (``fitness.csv`` columns ``fitness_<key>``); always has ``"final"``,
        the full-mode fitness of ``pose``.
    valid : bool
        Some candidate scored above ``-inf``.
    """

    pose: FloatArray
    fitness: dict[str, float]
    valid: bool = True


class FrameOptimizer(Protocol):
    """One tracker frame of an optimiser (see the module docstring)."""

    def begin(self, pose: FloatArray, rng: np.random.Generator) -> None:
        """Start a run at ``pose`` (the initial pose); draws from ``rng`` only if it must."""

    def step(self, objective: Objective, prev: FloatArray, prev2: FloatArray | None,
             rng: np.random.Generator) -> FrameResult:
        """Optimise one frame from x̂_{t−1} (``prev``) and x̂_{t−2} (``prev2``, None at the
        start of a run)."""

    def carried(self) -> APFState | None:
        """The state carried to the next frame (a weighted particle set), for checkpoints."""

    def restore(self, state: APFState | None) -> None:
        """Continue from a checkpoint's :meth:`carried` state."""


def _final(objective: Objective, pose: FloatArray) -> float:
    return float(objective(pose[None], "full")[0])


class _Stateless:
    """Base of the optimisers that carry nothing between frames (GLPSO and PSO)."""

    def __init__(self, spec: OptimiserSpec, sigma: FloatArray) -> None:
        self.spec, self.sigma = spec, sigma

    def begin(self, pose: FloatArray, rng: np.random.Generator) -> None:
        return None

    def carried(self) -> APFState | None:
        return None

    def restore(self, state: APFState | None) -> None:
        return None

    frame_function: Callable[..., tuple[FloatArray, dict[str, Any]]]
    """``glpso_frame`` or ``pso_frame``: (objective, prev, prev2, swarm, iterations, sigma,
    rng, config, coarse objective or None) → (estimate, info)."""

    def swarm(self) -> tuple[int, int, int] | int:
        """The swarm size argument of :attr:`frame_function`."""
        raise NotImplementedError

    def step(self, objective: Objective, prev: FloatArray, prev2: FloatArray | None,
             rng: np.random.Generator) -> FrameResult:
        s = self.spec
        # an objective with a coarse level (``objective.coarse``, e.g. the tracker's) scores
        # the first iterations of every stage there (none when ``glpso.coarse_fraction`` is 0)
        coarse = getattr(objective, "coarse", None)
        est, info = type(self).frame_function(objective, prev, prev2, self.swarm(),
                                              s.iterations, self.sigma, rng, s.glpso,
                                              coarse)
        return FrameResult(est, {k: float(v) for k, v in info["fitness"].items()},
                           bool(info.get("valid", True)))


class GLPSOFrame(_Stateless):
    """Global-local PSO (paper §2.3): :func:`~swarmcap.optim.glpso.glpso_frame`."""

    frame_function = staticmethod(glpso_frame)

    def swarm(self) -> tuple[int, int, int]:
        return self.spec.budgets


class PSOFrame(_Stateless):
    """The paper's plain PSO baseline: :func:`~swarmcap.optim.glpso.pso_frame`."""

    frame_function = staticmethod(pso_frame)

    def swarm(self) -> int:
        return self.spec.particles


class APFFrame:
    """The annealed particle filter: :func:`~swarmcap.optim.apf.apf_frame` on a particle set
    carried from frame to frame (``prev``/``prev2`` are not used: the set is the memory)."""

    def __init__(self, spec: OptimiserSpec, sigma: FloatArray) -> None:
        self.spec, self.sigma = spec, sigma
        self.state: APFState | None = None

    def begin(self, pose: FloatArray, rng: np.random.Generator) -> None:
        s = self.spec
        n = apf_particles_for_budget(s.particles, s.iterations, s.apf_layers)
        self.state = apf_initial_state(pose, n, self.sigma, rng)

    def step(self, objective: Objective, prev: FloatArray, prev2: FloatArray | None,
             rng: np.random.Generator) -> FrameResult:
        if self.state is None:
            raise RuntimeError("APFFrame.step before begin() or restore()")
        s = self.spec
        est, self.state, info = apf_frame(objective, self.state.particles, self.state.weights,
                                          s.apf_layers, s.apf.survival, self.sigma, rng, s.apf)
        # the best particle of the last layer, then the full-mode fitness of the estimate
        fit = {"best_particle": float(info["fitness"]), "final": _final(objective, est)}
        return FrameResult(est, fit, bool(info.get("valid", True)))

    def carried(self) -> APFState | None:
        return self.state

    def restore(self, state: APFState | None) -> None:
        self.state = state


def make_optimizer(spec: OptimiserSpec, sigma: FloatArray) -> FrameOptimizer:
    """The :class:`FrameOptimizer` of ``spec.method``.

    Parameters
    ----------
    spec : OptimiserSpec
    sigma : ndarray, shape (26,)
        Re-diversification σ per DOF at the capture's frame rate [m, rad]
        (``spec.sigma.vector(fps)``).

    Raises
    ------
    ValueError
        For an unknown method.
    """
    makers: dict[str, type[GLPSOFrame] | type[PSOFrame] | type[APFFrame]] = {
        "glpso": GLPSOFrame, "pso": PSOFrame, "apf": APFFrame}
    if spec.method not in makers:
        raise ValueError(f"unknown optimiser {spec.method!r}; expected one of "
                         f"{', '.join(makers)}")
    return makers[spec.method](spec, np.asarray(sigma, np.float64))
