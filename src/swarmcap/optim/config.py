"""Frozen configuration dataclasses of the optimisers (PSO, GLPSO, APF, re-diversification σ).

Every config has ``to_dict()`` (plain ``str``/``int``/``float``/``bool``/``list`` values, so it
can be written to TOML; ``None`` values are left out, since TOML has no null) and
``from_dict(d)`` (unknown keys raise :class:`swarmcap.errors.InputError`; missing keys take the
defaults), so ``Cfg.from_dict(cfg.to_dict()) == cfg``.

Defaults and where they come from
---------------------------------
PSO, constriction (the default): χ = 0.7298, c1 = c2 = 2.05 — Clerc & Kennedy, "The particle
swarm — explosion, stability, and convergence in a multidimensional complex space", IEEE TEC
6(1):58-73, 2002 (φ = c1 + c2 = 4.1, χ = 2 / |2 − φ − √(φ² − 4φ)|).

PSO, inertia weight: w decreasing linearly 0.9 → 0.4 over the run, c1 = c2 = 2.0 — Shi &
Eberhart, "A modified particle swarm optimizer", IEEE ICEC 1998, and "Empirical study of
particle swarm optimization", CEC 1999.

Velocity clamp: ``|v_d| ≤ vmax_fraction · (upper_d − lower_d)``, default 0.5.  Eberhart & Shi
(CEC 2000) found that constriction works best with Vmax limited to the dynamic range
(Vmax = Xmax); half the range keeps a particle from crossing the whole box in one step, so at
most one reflection is ever needed.

Initial velocities: zero by default — Engelbrecht, "Particle swarm optimization: velocity
initialization", CEC 2012, found zero (or small random) initial velocities better than large
random ones, which make particles leave the feasible region; in tracking the initial positions
are already spread by eq. (1), so the first step is driven by the personal/global bests alone.

Re-diversification σ (:class:`SigmaConfig`): see its docstring (gait kinematics at 24 fps).

GLPSO budgets: paper Table 1 text (see :func:`swarmcap.optim.glpso.paper_budgets`).

APF: survival rate α = 0.5, noise std of layer m = σ·(√0.5)^m (Deutscher & Reid, "Articulated
body motion capture by stochastic search", IJCV 61(2):185-205, 2005; the PARSEC bodytrack
variant is available as ``schedule="parsec"``, see :mod:`swarmcap.optim.apf`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from swarmcap.config import UNIT, Range, check_fields, check_range
from swarmcap.config import DictMixin as _DictMixin

OPEN_UNIT = Range(0.0, 1.0, lo_open=True)
"""``(0, 1]``."""


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")


@dataclass(frozen=True)
class PSOConfig(_DictMixin):
    """Particle swarm settings.

    Attributes
    ----------
    coefficients : {"constriction", "inertia"}
        Velocity rule. ``"constriction"``: ``v ← χ (v + c1 r1 (p − x) + c2 r2 (g − x))``;
        ``"inertia"``: ``v ← w v + c1 r1 (p − x) + c2 r2 (g − x)`` with ``w`` linear from
        ``w_start`` to ``w_end`` over the run.
    chi : float
        Constriction factor χ (Clerc & Kennedy 2002: 0.7298).
    w_start, w_end : float
        Inertia weight at the first and last update (Shi & Eberhart 1998: 0.9 → 0.4).
    c1, c2 : float or None
        Cognitive and social acceleration; ``None`` = the scheme's default (2.05 for
        constriction, 2.0 for inertia). See :meth:`accelerations`.
    topology : {"global", "ring"}
        Neighbourhood best: the whole swarm, or the ``ring_k`` particles on each side (by
        index) plus the particle itself.
    ring_k : int
        Ring half-width.
    bounds : {"reflect", "clamp"}
        Out-of-bounds positions are mirrored back (velocity component reversed) or clamped to
        the bound (velocity component set to zero).
    vmax_fraction : float
        Velocity clamp ``|v_d| ≤ vmax_fraction · (upper_d − lower_d)``; 0 < value ≤ 1.
    init_velocity : {"zero", "uniform"}
        Initial velocities: zero, or uniform in ``±init_velocity_scale · vmax``.
    init_velocity_scale : float
        Scale of the uniform initial velocities.
    """

    coefficients: str = "constriction"
    chi: float = 0.7298
    w_start: float = 0.9
    w_end: float = 0.4
    c1: float | None = None
    c2: float | None = None
    topology: str = "global"
    ring_k: int = 1
    bounds: str = "reflect"
    vmax_fraction: float = 0.5
    init_velocity: str = "zero"
    init_velocity_scale: float = 0.1

    def __post_init__(self) -> None:
        _check_choice("coefficients", self.coefficients, ("constriction", "inertia"))
        _check_choice("topology", self.topology, ("global", "ring"))
        _check_choice("bounds", self.bounds, ("reflect", "clamp"))
        _check_choice("init_velocity", self.init_velocity, ("zero", "uniform"))
        check_fields(self, {"chi": OPEN_UNIT, "w_start": (0.0, 1.5), "w_end": (0.0, 1.5),
                            "vmax_fraction": OPEN_UNIT, "init_velocity_scale": UNIT})
        check_range("ring_k", self.ring_k, (1, 100_000), integer=True)
        for name in ("c1", "c2"):
            if getattr(self, name) is not None:  # None: the scheme's default
                check_range(name, getattr(self, name), (0.0, 5.0))

    def accelerations(self) -> tuple[float, float]:
        """``(c1, c2)`` with the scheme's defaults filled in."""
        d = 2.05 if self.coefficients == "constriction" else 2.0
        return (d if self.c1 is None else float(self.c1), d if self.c2 is None else float(self.c2))


@dataclass(frozen=True)
class SigmaConfig(_DictMixin):
    """Per-DOF standard deviation Σ of the re-diversification, eq. (1), per frame.

    Values are given at ``reference_fps`` (24 fps, the paper's cameras) and scale as
    ``reference_fps / fps`` (the frame-to-frame change of a motion at a given speed is
    inversely proportional to the frame rate), then by ``scale``. Left and right share values.

    How the defaults were chosen: roughly the frame-to-frame change of normal walking at
    24 fps, from published gait kinematics (Winter, *Biomechanics and Motor Control of Human
    Movement*, 4th ed. 2009; Perry & Burnfield, *Gait Analysis*, 2010) and checked against
    ``swarmcap.synth.motion.procedural_gait(240, 24.0)`` (1.3 m/s, 110 steps/min), whose
    per-frame changes are (rms / 95th percentile): pelvis forward 5.4 / 5.4 cm, vertical
    0.55 / 1.25 cm; knee flexion 6.6 / 11.9°, hip flexion 4.3 / 8.3°, shoulder flexion
    2.7 / 3.8°, elbow 1.4 / 1.9°, hip abduction/rotation ≤ 1.0 / 1.7°, pelvis, trunk and head
    angles ≤ 1.1 / 1.5°. Chosen σ: about the 95th percentile for the fast joints (hips 8°,
    knees 10°, pelvis horizontal 5 cm — the same for x and y since the walking direction is
    arbitrary; the linear-motion half of the swarm removes most of it), and a floor of 3° (2 cm
    vertical) for the slow ones, since real subjects turn their head, lean and swing their arms
    more than the procedural walker (shoulder flexion 6°, elbow 4°, pelvis yaw 4° — turning
    90° in 2 s is ≈ 2°/frame). Larger for hips/knees/shoulders than for the head, as expected.
    The PSO iterations reach beyond the initial spread when a frame moves more.

    Attributes
    ----------
    pelvis_xy_m, pelvis_z_m : float
        Pelvis translation σ [m] (horizontal, vertical).
    pelvis_yaw_deg, pelvis_tilt_deg : float
        Pelvis yaw, and pitch/roll σ [deg].
    torso_deg, head_deg : float
        Torso and head flexion/twist σ [deg].
    shoulder_flexion_deg, shoulder_abduction_deg, shoulder_rotation_deg, elbow_deg : float
        Arm σ [deg].
    hip_flexion_deg, hip_abduction_deg, hip_rotation_deg, knee_deg : float
        Leg σ [deg].
    reference_fps : float
        Frame rate the values refer to.
    scale : float
        Overall multiplier.
    """

    pelvis_xy_m: float = 0.05
    pelvis_z_m: float = 0.02
    pelvis_yaw_deg: float = 4.0
    pelvis_tilt_deg: float = 3.0
    torso_deg: float = 3.0
    head_deg: float = 3.0
    shoulder_flexion_deg: float = 6.0
    shoulder_abduction_deg: float = 3.0
    shoulder_rotation_deg: float = 3.0
    elbow_deg: float = 4.0
    hip_flexion_deg: float = 8.0
    hip_abduction_deg: float = 3.0
    hip_rotation_deg: float = 3.0
    knee_deg: float = 10.0
    reference_fps: float = 24.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # σ of a metre or of 90° per frame is no tracking
            limit = 1.0 if f.name.endswith("_m") else 90.0
            check_range(f.name, getattr(self, f.name), (0.0, limit))
        check_range("reference_fps", self.reference_fps, Range(0.0, 1000.0, lo_open=True))
        check_range("scale", self.scale, (0.0, 100.0))

    def vector(self, fps: float | None = None) -> NDArray[np.float64]:
        """σ per DOF ``(26,)`` in SI units (m, rad), scaled to ``fps`` (``None`` = reference).

        Raises
        ------
        ValueError
            If ``fps`` is not a positive number.
        """
        if fps is None:
            fps = self.reference_fps
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be > 0, got {fps!r}")
        r = np.deg2rad
        per_side_arm = [r(self.shoulder_flexion_deg), r(self.shoulder_abduction_deg),
                        r(self.shoulder_rotation_deg), r(self.elbow_deg)]
        per_side_leg = [r(self.hip_flexion_deg), r(self.hip_abduction_deg),
                        r(self.hip_rotation_deg), r(self.knee_deg)]
        v = np.array(
            [self.pelvis_xy_m, self.pelvis_xy_m, self.pelvis_z_m,
             r(self.pelvis_yaw_deg), r(self.pelvis_tilt_deg), r(self.pelvis_tilt_deg),
             r(self.torso_deg), r(self.torso_deg), r(self.head_deg), r(self.head_deg),
             *per_side_arm, *per_side_arm, *per_side_leg, *per_side_leg],
            dtype=np.float64,
        )
        return v * (self.scale * self.reference_fps / float(fps))


@dataclass(frozen=True)
class GLPSOConfig(_DictMixin):
    """Per-frame schedule of PSO and GLPSO (paper §2.3).

    The swarm sizes and iterations are the run's (``swarmcap.track.TrackerConfig``:
    ``particles``, ``iterations`` and the three stage budgets), passed to
    :func:`~swarmcap.optim.glpso.glpso_frame` as arguments.

    Attributes
    ----------
    accept_if_not_worse : bool
        Keep a legs/arms refinement only if the full-mode fitness of the pose does not drop
        (costs one extra full evaluation per local stage). The paper does not say; True is
        the safer choice.
    seed_with_current : bool
        Make one particle of each local swarm the current estimate's limbs unperturbed
        (the global-best legs, then the current arms), so a local stage can only improve on
        its own mode's fitness.
    recovery_seeds : bool
        Four particles of each local swarm (of 6 or more) start from hypotheses the swarm
        around the last estimate would not reach: the limbs of the current estimate and of
        x̂_{t−1} exchanged left for right (a leg or arm swap), and each side at rest (all its
        angles 0: a lost limb).  Beyond the paper.
    predicted_sigma_scale : float
        The linear-motion half of the swarm gets pelvis position noise
        ``predicted_sigma_scale · σ_pelvis`` around the prediction (the paper: "perturbed by
        normally distributed random motion"; the prediction has already removed the
        velocity, so less noise is needed).
    predict_joints : float
        Beyond the paper: the linear-motion half of the swarm (and of each local swarm) is
        drawn around ``x̂_{t−1} + k (x̂_{t−1} − x̂_{t−2})`` for every DOF, ``k = predict_joints``
        (0, the default: the paper's, only the pelvis position is predicted).  An optimisation
        that stops short of the optimum is otherwise biased towards the last frame (on
        Pose2Sim's balancing trial our joints match Pose2Sim's one frame earlier best).
        Measured with k = 1, GLPSO 300×20: that trial 52.3 → 51.4 mm (seed 0), but the
        synthetic accuracy captures worse by 3-12 mm (gait 35.9/33.3/35.6 → 48.1/38.6/40.6,
        qualisys 22.8/22.8/22.8 → 26.0/25.9/26.7 mm, seeds 0-2): velocities of noisy
        estimates extrapolated into joint reversals; hence off.
    linear_half_in_pso : bool
        Plain PSO also initialises half its swarm from the linear-motion prediction, as GLPSO
        stage (a) does, so that the comparison isolates the decomposition (fairness). False
        = all particles from eq. (1).
    coarse_fraction : float
        Beyond the paper (issue "real time"): the first ``floor(coarse_fraction ×
        iterations)`` iterations of every stage (at most ``iterations − 1``) are scored on
        the coarse objective (cues binned 2 × 2: :mod:`swarmcap.fitness.pyramid`), when the
        caller gives one; the stage's personal bests are then re-scored on the full
        objective (one more swarm evaluation) and the remaining iterations run on it.  0
        (the default): every evaluation at full resolution, the paper's.
    pso : PSOConfig
        Swarm settings of every stage.
    """

    accept_if_not_worse: bool = True
    seed_with_current: bool = True
    recovery_seeds: bool = True
    predicted_sigma_scale: float = 0.5
    predict_joints: float = 0.0
    linear_half_in_pso: bool = True
    coarse_fraction: float = 0.0
    pso: PSOConfig = field(default_factory=PSOConfig)

    def coarse_iterations(self, iterations: int) -> int:
        """How many of a stage's ``iterations`` are scored on the coarse objective."""
        n = int(np.floor(self.coarse_fraction * int(iterations) + 1e-9))
        return max(0, min(n, int(iterations) - 1))

    def __post_init__(self) -> None:
        check_fields(self, {"coarse_fraction": Range(0.0, 1.0, hi_open=True),
                            "predicted_sigma_scale": (0.0, 10.0), "predict_joints": UNIT})


@dataclass(frozen=True)
class APFConfig(_DictMixin):
    """Annealed particle filter settings (Deutscher & Reid 2005).

    The particle count and the number of layers are the run's (``swarmcap.track.TrackerConfig``:
    ``apf_layers`` and a particle count that spends ``particles × iterations`` evaluations).

    Attributes
    ----------
    survival : float
        Target survival rate α = (Σw)²/(N Σw²) of every layer, in (0, 1] (0.5: Deutscher &
        Reid; PARSEC bodytrack).
    schedule : {"geometric", "parsec"}
        Noise std of layer m = 0..L−1: ``"geometric"``: σ·decay^(m/2) (σ, 0.71σ, 0.5σ, …);
        ``"parsec"``: σ·decay^((m+1)/2) for the first L−1 layers and σ in the last one
        (PARSEC's quirk, see ``docs/formats/PARSEC.md`` §7).
    decay : float
        Variance decay per layer (0.5, i.e. std × √0.5).
    mode : str
        Objective mode used to score the particles.
    beta_tol : float
        Bisection stops when the survival rate is within this of α.
    """

    survival: float = 0.5
    schedule: str = "geometric"
    decay: float = 0.5
    mode: str = "full"
    beta_tol: float = 1e-6

    def __post_init__(self) -> None:
        _check_choice("schedule", self.schedule, ("geometric", "parsec"))
        _check_choice("mode", self.mode, ("full", "legs", "arms"))
        check_fields(self, {"survival": OPEN_UNIT, "decay": OPEN_UNIT,
                            "beta_tol": Range(0.0, 0.1, lo_open=True)})
