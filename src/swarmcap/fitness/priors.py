"""Pose priors subtracted from the image fitness: feet above the floor, unobservable DOF
near neutral.

Floor
-----

The 11-cuboid body has no feet: the shin cuboid reaches the sole, and the rendered or real
foot (a shoe some 25 cm long, pointing forward) covers image area below and in front of it.
The image terms alone are then best matched by sinking the whole body a few centimetres into
the floor (measured on the gait benchmark capture: pelvis height −29 mm on average with
GLPSO 300×20, and the image fitness of that sunk estimate was higher than the truth's in
every frame checked).  The prior removes that freedom:

``penalty = floor_weight · max(0, floor_z − floor_tolerance − z_min)``

where ``z_min`` [m] is the lowest of the 8 corners of both shin cuboids (world Z-up) and the
penalty is subtracted from the fitness (in fitness units per metre of penetration).  The
tolerance allows the sole cuboid's corner to dip a little when the foot rolls (heel strike,
toe off).  Only penetration counts: feet in the air (swing, running, jumping) cost nothing.

Neutral
-------
Some DOF barely change the silhouettes of cuboids: the rotation of a thigh about its own axis
while the knee is straight, the twist of the (nearly square) head box.  The image terms are
flat in them, so the swarm lets them drift (measured: hip rotation errors of 24–34° on the
Qualisys-driven benchmark capture with GLPSO 300×20, where flexion errors were 4°).  The
pelvis yaw is weakly seen too (a 19 × 11 cm box): in a turn its estimate lagged 20–40° while
the torso twist compensated (+25°) and kept the shoulders right, and with the hips beside a
pelvis turned that far the legs swapped; pulling the torso twist toward 0 makes the pelvis
follow the shoulders (GLPSO 200×20, gait capture, seed 1: 74.9 mm with a leg swap → 44.1 mm
without).  A weak Gaussian pull toward the neutral angle 0 fixes the flat directions and
barely moves the observable ones:

``penalty = neutral_weight · Σ_k (q_k / neutral_sigma)²``  over ``neutral_dofs``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.kinematics import forward_kinematics
from swarmcap.body.shape import BodyShape, local_corners
from swarmcap.body.skeleton import SEG
from swarmcap.fitness.config import FitnessConfig

FloatArray = NDArray[np.float64]

FOOT_SEGMENTS = ("shin_l", "shin_r")


def neutral_penalty(poses: FloatArray, dofs: tuple[str, ...], sigma: float,
                    weight: float) -> FloatArray:
    """``weight · Σ (q_k / sigma)²`` over the named DOF, per pose ``(P,)`` (sigma in the DOF's
    unit, rad for angles); 0 where a pose is not finite."""
    from swarmcap.body.skeleton import DOF_NAMES

    q = np.atleast_2d(np.asarray(poses, np.float64))
    if weight == 0.0 or not dofs or len(q) == 0:
        return np.zeros(len(q))
    idx = [DOF_NAMES.index(d) for d in dofs]
    v = weight * np.sum((q[:, idx] / sigma) ** 2, axis=1)
    return np.where(np.isfinite(v), v, 0.0)


def pose_penalty(poses: FloatArray, shape: BodyShape, cfg: FitnessConfig) -> FloatArray:
    """Sum of the floor and neutral penalties of ``cfg``, per pose ``(P,)``."""
    out = floor_penalty(poses, shape, cfg.floor_weight, cfg.floor_tolerance, cfg.floor_z)
    out += neutral_penalty(poses, cfg.neutral_dofs, float(np.deg2rad(cfg.neutral_sigma_deg)),
                           cfg.neutral_weight)
    return out


def lowest_foot_z(poses: FloatArray, shape: BodyShape) -> FloatArray:
    """Lowest world z [m] of the shin cuboids' corners, per pose ``(P,)`` (poses ``(P, 26)``)."""
    q = np.atleast_2d(np.asarray(poses, np.float64))
    idx = [SEG[s] for s in FOOT_SEGMENTS]
    T = forward_kinematics(q, shape)[:, idx]                       # (P, 2, 4, 4)
    loc = local_corners(shape)[idx]                                # (2, 8, 3)
    z = np.einsum("psj,skj->psk", T[:, :, 2, :3], loc) + T[:, :, 2, 3][:, :, None]
    return z.reshape(len(q), -1).min(axis=1)


def floor_penalty(poses: FloatArray, shape: BodyShape, weight: float, tolerance: float,
                  floor_z: float = 0.0) -> FloatArray:
    """The penalty ``(P,)`` of the module docstring (0 where a pose is not finite)."""
    q = np.atleast_2d(np.asarray(poses, np.float64))
    out = np.zeros(len(q))
    if weight == 0.0 or len(q) == 0:
        return out
    ok = np.all(np.isfinite(q), axis=1)
    if ok.any():
        z = lowest_foot_z(q[ok], shape)
        out[ok] = weight * np.maximum(0.0, floor_z - tolerance - z)
    return out
