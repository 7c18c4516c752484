"""swarmcap.optim: ask/tell PSO, the per-frame PSO/GLPSO schedules, the annealed particle filter,
and the one protocol the tracker uses for all of them (:mod:`swarmcap.optim.frame`).

Everything works on an objective callable ``objective(poses (P, 26), mode) -> (P,)`` (larger
is better, ``-inf`` invalid; modes ``"full"``, ``"legs"``, ``"arms"``), so no image is needed.
"""

from swarmcap.optim.apf import (
    APFState,
    apf_frame,
    apf_initial_state,
    apf_particles_for_budget,
    beta_for_survival,
    layer_stds,
    survival_rate,
)
from swarmcap.optim.config import APFConfig, GLPSOConfig, PSOConfig, SigmaConfig
from swarmcap.optim.frame import (
    FrameOptimizer,
    FrameResult,
    OptimiserSpec,
    make_optimizer,
)
from swarmcap.optim.glpso import (
    PELVIS_POSITION,
    glpso_frame,
    initial_swarm,
    paper_budgets,
    predict_pelvis,
    pso_frame,
    rediversify,
)
from swarmcap.optim.pso import PSO, Objective, reflect_into

__all__ = [
    "APFConfig",
    "APFState",
    "FrameOptimizer",
    "FrameResult",
    "GLPSOConfig",
    "Objective",
    "OptimiserSpec",
    "PELVIS_POSITION",
    "PSO",
    "PSOConfig",
    "SigmaConfig",
    "apf_frame",
    "apf_initial_state",
    "apf_particles_for_budget",
    "beta_for_survival",
    "glpso_frame",
    "initial_swarm",
    "layer_stds",
    "make_optimizer",
    "paper_budgets",
    "predict_pelvis",
    "pso_frame",
    "rediversify",
    "reflect_into",
    "survival_rate",
]
