"""Configuration, cue protocol and term definitions shared by the fast and reference fitness.

The fitness (paper §2.3) is ``f = w1·f1 + w2·f2 + w3·f3`` per camera, averaged over the valid
cameras; larger is better.  Every quantity below is computed per camera ``c`` from the model
masks (union of the rasterised cuboids, see :mod:`swarmcap.fitness.reference` for the pixel
rule) and the cue masks of :class:`FrameCuesLike`:

Model masks ``M`` (all 11 cuboids), ``M_L`` (``FitnessConfig.leg_segments``) and ``M_S``
(``FitnessConfig.skin_segments``); cue masks ``F = fg``, ``L = fg ∧ (parts == LEGS)``
and ``S = fg ∧ (parts == SKIN)`` (:class:`~swarmcap.body.labels.PartLabel`), padding outside
each camera's ``sizes`` cleared.  With the symmetric overlap

    ``ov(A, B) = ½ (|A ∩ B| / |B| + |A ∩ B| / |A|)``     (a ratio with an empty denominator is 0)

(first part: the share of the segmented image the model explains, second part: the share of
the model that lies on the segmented image, the two components of the paper's f1):

- ``f1 = (1 − part_weight) · ov(M, F) + part_weight · ov(M_L, L)``  — silhouette and legs;
- ``f2 = Σ_samples (1 − min(d, d_max) / d_max) / n_samples``  — the cuboid outlines against
  the edge-distance map ``d = edge_dist`` (``d_max = edge_trunc``): every edge ``a → b`` of
  every visible cuboid's projected convex hull is sampled at
  ``n = max(1, ceil(len / edge_step))`` points ``a + k · ((b − a) / n)``, ``k = 0 … n − 1``
  (computed exactly so, per coordinate); a sample reads pixel
  ``(floor(u + ½), floor(v + ½))``; samples off the image count in ``n_samples`` with score 0;
  ``f2 = 0`` when a camera has no samples;
- ``f3 = ov(M_S, S)``  — the arm segments (default: the forearm cuboids, which include the
  hands) against skin.

Modes: ``"full"`` uses f1, f2, f3; ``"legs"`` (GLPSO leg refinement) drops f3, as the paper
says; ``"arms"`` (GLPSO arm refinement) uses f1, f2, f3 like ``"full"`` (the name lets the
optimiser say which stage it runs; the values equal ``"full"``).  ``use_f1/use_f2/use_f3``
switch a term off in every mode.

Invalid poses (a NaN/inf value, or any DOF outside ``LOWER``/``UPPER``) score ``-inf``; they
are never rasterised.  A cuboid with any corner at depth ``<= near`` in a camera, or with a
projected corner beyond ±1e6 px, is not visible in that camera (no pixels, no edge samples
there).  A frame whose cameras are all
invalid scores 0 for every valid pose, less the pose prior.

Pose prior (:mod:`swarmcap.fitness.priors`, beyond the paper): ``f`` is reduced by a floor
penalty (shin cuboids below the floor) and a weak pull of the hip rotations and the head
twist and the torso twist toward neutral, the DOF the silhouettes of cuboids barely
constrain.  Both are pure
functions of the pose, identical in the engine and the reference.

Default weights
---------------
``w1 = 1.0, w2 = 1.0, w3 = 0.3, part_weight = 0.3`` (``edge_trunc = 10 px``,
``edge_step = 2 px``), chosen in two steps.

1. Landscape margin (``tests/test_fitness_landscape.py``, reproducible with
   ``python benchmarks/bench_fitness.py --sweep-weights --out sweep.json``): three poses, 300
   random perturbations at 2.5 cm / 5° and 5 cm / 10° per DOF (480×270, 4 cameras), margin =
   (f(true) − 99th percentile) / (f(true) − median), worst case over poses and scales, on the
   grid w1 = 1, w2 ∈ {0, 0.25, 0.5, 1}, w3 ∈ {0, 0.3, 0.6}, part_weight ∈ {0, 0.3, 0.5}.  On
   frames rendered by ``swarmcap.synth`` with cues from ``swarmcap.cues`` the margin grows
   with w2 (0.227 → 0.254 from w2 = 0 to 1 on average over the grid), needs w3 > 0 (0.207 at
   w3 = 0, 0.257 at 0.3) and falls slightly with part_weight (0.260, 0.241, 0.222 at 0, 0.3,
   0.5); the margins of the top settings differ by less than the spread between poses.
2. Tracking error, because a local margin does not show what pulls a tracker off over many
   frames: GLPSO 300×20 on a development capture (48 frames of straight procedural walking,
   seed 0, 960×540 — not one of the benchmark captures), two tracker seeds each:
   part_weight = 0 gave d̄ = 31.9 / 33.1 mm (σ̄ 18.5 / 17.0), part_weight = 0.3 gave
   29.9 / 31.6 mm (σ̄ 13.9 / 15.0); w2 = 0.5 with part_weight = 0.3 gave 35.5 / 32.4 mm.  The
   leg labels keep the legs on the leg pixels (the paper's point about part segmentation), so
   part_weight = 0.3 is the default.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.skeleton import SEG
from swarmcap.config import UNIT, Range, check_fields

WEIGHT = Range(0.0, 100.0)
"""Allowed range of a fitness weight (0 switches the term off)."""

MODES = ("full", "legs", "arms")
"""Evaluation modes: which terms count (see the module docstring)."""

# cue groups, in the order of the kernel's bitset groups
GROUP_ALL, GROUP_LEGS, GROUP_SKIN = 0, 1, 2
N_GROUPS = 3
N_COUNTS = 7
"""Raw counts per (pose, camera): ``|M|, |M∩F|, |M_L|, |M_L∩L|, |M_S|, |M_S∩S|, n_samples``."""


@runtime_checkable
class FrameCuesLike(Protocol):
    """What the fitness reads from :class:`swarmcap.cues.FrameCues` (duck type).

    Attributes
    ----------
    fg : ndarray, shape (C, H, W), bool
        Foreground, padded to the largest image of the rig.
    parts : ndarray, shape (C, H, W), uint8
        Part labels: 0 background, 1 legs, 2 skin, 3 rest of the body.
    edge_dist : ndarray, shape (C, H, W), uint8
        Distance [px] to the nearest image edge, saturated at 255.
    sizes : ndarray, shape (C, 2), int
        ``(w, h)`` of each camera; pixels outside are padding and ignored.
    valid : ndarray, shape (C,), bool
        False for a camera whose cues are missing; it is left out of the average.
    """

    @property
    def fg(self) -> np.ndarray: ...

    @property
    def parts(self) -> np.ndarray: ...

    @property
    def edge_dist(self) -> np.ndarray: ...

    @property
    def sizes(self) -> np.ndarray: ...

    @property
    def valid(self) -> np.ndarray: ...


@dataclass(frozen=True)
class FitnessConfig:
    """Weights and switches of the fitness ``f = w1·f1 + w2·f2 + w3·f3``.

    Parameters
    ----------
    w1, w2, w3 : float
        Weights of the overlap, edge and skin terms (defaults: see the module docstring).
    part_weight : float
        Share of f1 given to the leg-part overlap ``ov(M_L, L)``; the rest goes to the
        silhouette overlap ``ov(M, F)``.  In [0, 1].
    edge_trunc : float
        ``d_max`` [px] of the edge term; distances at or beyond it score 0.
    edge_step : float
        Spacing [px] of the outline samples of f2 (at most; each edge is split evenly);
        at least 0.5.
    near : float
        Near-plane depth [m]: a cuboid with a corner at camera depth ``<= near`` is not
        visible in that camera.
    use_f1, use_f2, use_f3 : bool
        Switch a term off in every mode.
    leg_segments, skin_segments : tuple of str
        Segments whose union forms ``M_L`` (against leg labels) and ``M_S`` (against skin).
    floor_weight : float
        Floor prior (:mod:`swarmcap.fitness.priors`): fitness lost per metre that the shin
        cuboids reach below ``floor_z − floor_tolerance``; 0 switches it off.
    floor_tolerance, floor_z : float
        [m].
    neutral_weight : float
        Weight of the pull of ``neutral_dofs`` toward 0 (:mod:`swarmcap.fitness.priors`);
        0 switches it off.
    neutral_dofs : tuple of str
        DOF names the image barely constrains.
    neutral_sigma_deg : float
        Width of that pull [deg].
    """

    w1: float = 1.0
    w2: float = 1.0
    w3: float = 0.3
    part_weight: float = 0.3
    edge_trunc: float = 10.0
    edge_step: float = 2.0
    near: float = 0.05
    use_f1: bool = True
    use_f2: bool = True
    use_f3: bool = True
    leg_segments: tuple[str, ...] = field(
        default=("thigh_l", "shin_l", "thigh_r", "shin_r"))
    skin_segments: tuple[str, ...] = field(default=("forearm_l", "forearm_r"))
    floor_weight: float = 3.0
    floor_tolerance: float = 0.01
    floor_z: float = 0.0
    neutral_weight: float = 0.01
    neutral_dofs: tuple[str, ...] = field(
        default=("hip_l_rotation", "hip_r_rotation", "head_twist", "torso_twist"))
    neutral_sigma_deg: float = 25.0

    def __post_init__(self) -> None:
        check_fields(self, {"w1": WEIGHT, "w2": WEIGHT, "w3": WEIGHT, "part_weight": UNIT,
                            "edge_trunc": Range(0.0, 255.0, lo_open=True),
                            "edge_step": (0.5, 100.0), "near": Range(0.0, 10.0, lo_open=True),
                            "floor_weight": (0.0, 1000.0), "floor_tolerance": (0.0, 1.0),
                            "floor_z": (-5.0, 5.0), "neutral_weight": WEIGHT,
                            "neutral_sigma_deg": Range(0.0, 180.0, lo_open=True)})
        terms = (self.w1 * self.use_f1, self.w2 * self.use_f2, self.w3 * self.use_f3)
        if not any(terms):
            raise ValueError("w1, w2, w3 and use_f1, use_f2, use_f3: every term of the fitness "
                             "is off or weighs 0 (got w1 = {}, w2 = {}, w3 = {}, use_f1 = {}, "
                             "use_f2 = {}, use_f3 = {}); at least one of them must count".format(
                                 self.w1, self.w2, self.w3, *(str(u).lower() for u in (
                                     self.use_f1, self.use_f2, self.use_f3))))
        for name in ("leg_segments", "skin_segments"):
            segs = tuple(getattr(self, name))
            unknown = [s for s in segs if s not in SEG]
            if unknown:
                raise ValueError(f"FitnessConfig.{name}: unknown segments {unknown}")
            object.__setattr__(self, name, segs)
        from swarmcap.body.skeleton import DOF_NAMES

        bad = [d for d in self.neutral_dofs if d not in DOF_NAMES]
        if bad:
            raise ValueError(f"FitnessConfig.neutral_dofs: unknown DOF {bad}")
        object.__setattr__(self, "neutral_dofs", tuple(self.neutral_dofs))

    def terms(self, mode: str) -> tuple[bool, bool, bool]:
        """Which of (f1, f2, f3) count in ``mode`` ("full", "legs" or "arms")."""
        if mode not in MODES:
            raise ValueError(f"fitness mode must be one of {MODES}, got {mode!r}")
        return (self.use_f1, self.use_f2, self.use_f3 and mode != "legs")

    def segment_groups(self) -> NDArray[np.int64]:
        """Bit mask per segment (11,): bit 0 all, bit 1 leg group, bit 2 skin group."""
        g = np.ones(len(SEG), dtype=np.int64)
        for s in self.leg_segments:
            g[SEG[s]] |= 1 << GROUP_LEGS
        for s in self.skin_segments:
            g[SEG[s]] |= 1 << GROUP_SKIN
        return g


@dataclass(frozen=True)
class RawCounts:
    """Raw pixel and sample counts of a swarm (for tests and diagnostics).

    Attributes
    ----------
    pixels : ndarray, shape (P, C, 6), int64
        ``|M|, |M∩F|, |M_L|, |M_L∩L|, |M_S|, |M_S∩S|`` per pose and camera (0 for invalid
        poses and cameras; the skin pair is 0 in mode "legs").
    samples : ndarray, shape (P, C), int64
        Number of outline samples ``n_samples`` of f2 (0 when f2 is off).
    edge_score : ndarray, shape (P, C), float64
        Sum of the sample scores of f2.
    cue_pixels : ndarray, shape (C, 3), int64
        ``|F|, |L|, |S|`` per camera.
    """

    pixels: NDArray[np.int64]
    samples: NDArray[np.int64]
    edge_score: NDArray[np.float64]
    cue_pixels: NDArray[np.int64]


def edge_score_lut(edge_trunc: float) -> NDArray[np.float64]:
    """Score of an outline sample per edge distance ``d = 0 … 255`` [px].

    ``1 − min(d, d_max) / d_max`` as a (256,) float64 table.
    """
    return np.ascontiguousarray(1.0 - np.minimum(np.arange(256.0), edge_trunc) / edge_trunc)


def _ratio(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(np.broadcast(a, b).shape)
    np.divide(a, b, out=out, where=b > 0)
    return out


def fitness_from_counts(counts: RawCounts, valid_poses: NDArray[np.bool_],
                        valid_cams: NDArray[np.bool_], config: FitnessConfig,
                        mode: str) -> NDArray[np.float64]:
    """The fitness ``(P,)`` from raw counts (NumPy; the reference uses it).

    Parameters
    ----------
    counts : RawCounts
    valid_poses : ndarray, shape (P,), bool
        Poses that are finite and within bounds; the others get ``-inf``.
    valid_cams : ndarray, shape (C,), bool
    config : FitnessConfig
    mode : {"full", "legs", "arms"}

    Returns
    -------
    ndarray, shape (P,)
    """
    t1, t2, t3 = config.terms(mode)
    px = counts.pixels.astype(np.float64)
    cue = counts.cue_pixels.astype(np.float64)[None]
    ov = [0.5 * (_ratio(px[..., 2 * g + 1], cue[..., g])
                 + _ratio(px[..., 2 * g + 1], px[..., 2 * g])) for g in range(N_GROUPS)]
    f = np.zeros(px.shape[:2])
    if t1:
        f += config.w1 * ((1.0 - config.part_weight) * ov[0] + config.part_weight * ov[1])
    if t2:
        f += config.w2 * _ratio(counts.edge_score, counts.samples.astype(np.float64))
    if t3:
        f += config.w3 * ov[2]
    n_valid = int(np.count_nonzero(valid_cams))
    out = f[:, valid_cams].sum(axis=1) / n_valid if n_valid else np.zeros(px.shape[0])
    return np.where(valid_poses, out, -np.inf)
