"""The tracker's articulated body: 11 segments, 26 degrees of freedom (paper §2.1).

Frames
------
Every segment has its own frame.  In the zero pose all segment frames are parallel to the
pelvis frame: +x anterior (forward), +y to the subject's left, +z up.  The pelvis frame's
origin is the midpoint of the two hip-joint centres; each other segment's origin is its
proximal joint centre (lumbar joint, C7/neck, shoulder, elbow, hip, knee).  With yaw = 0 the
subject faces world +X.

DOF conventions (angles in radians, positive as named)
-------------------------------------------------------
- pelvis: translation (x, y, z) of the pelvis origin in the world [m]; rotation
  ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``: yaw turns the subject to its left, positive pitch
  tilts the trunk forward, positive roll tilts the top to the subject's right.
- torso and head: flexion about +y (bending forward), twist about +z (turning to the left).
- shoulder and hip, each side: ``R = R_flex @ R_abd @ R_rot`` (flexion, then abduction about
  the flexed axis, then rotation about the limb's long axis), the order of the
  flexion/abduction/rotation convention of Grood & Suntay (1983).  Positive flexion swings
  the limb forward, positive abduction swings it away from the midline, positive rotation is
  internal (medial) rotation.
- elbow: positive flexion brings the hand forward/up; knee: positive flexion moves the
  ankle backwards.

Joint limits are the normal active ranges of motion of the American Academy of Orthopaedic
Surgeons (Greene & Heckman, *The Clinical Measurement of Joint Motion*, AAOS 1994; summarised
in Soucie et al., Haemophilia 17:500-507, 2011), widened by 5-10° so that a tracker is not
pinned at a clinical limit; trunk and neck ranges from the same source.  The pelvis
translation bounds are those of a generous capture volume; pelvis yaw is unbounded (±2π).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

SEGMENTS: tuple[str, ...] = (
    "pelvis",
    "torso",
    "head",
    "upper_arm_l",
    "forearm_l",
    "upper_arm_r",
    "forearm_r",
    "thigh_l",
    "shin_l",
    "thigh_r",
    "shin_r",
)
"""Segment names, in kinematic order (every parent comes before its children)."""

PARENTS: NDArray[np.int64] = np.array([-1, 0, 1, 1, 3, 1, 5, 0, 7, 0, 9], dtype=np.int64)
"""Parent segment index of each segment (-1 for the root)."""

SEG = {name: i for i, name in enumerate(SEGMENTS)}
N_SEGMENTS = len(SEGMENTS)


@dataclass(frozen=True)
class Dof:
    """One degree of freedom.

    Attributes
    ----------
    name : str
        Column name in ``poses.csv``.
    unit : str
        ``"m"`` or ``"rad"``.
    lower, upper : float
        Bounds in SI units.
    group : str
        GLPSO group: ``"torso"`` (torso/head incl. pelvis), ``"arms"`` or ``"legs"``.
    segment : str
        Segment whose joint this DOF moves.
    """

    name: str
    unit: str
    lower: float
    upper: float
    group: str
    segment: str


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return float(np.deg2rad(lo)), float(np.deg2rad(hi))


_TWO_PI = 2.0 * np.pi

DOFS: tuple[Dof, ...] = (
    Dof("pelvis_tx", "m", -20.0, 20.0, "torso", "pelvis"),
    Dof("pelvis_ty", "m", -20.0, 20.0, "torso", "pelvis"),
    Dof("pelvis_tz", "m", 0.3, 1.6, "torso", "pelvis"),
    Dof("pelvis_yaw", "rad", -_TWO_PI, _TWO_PI, "torso", "pelvis"),
    Dof("pelvis_pitch", "rad", *_deg(-45, 90), "torso", "pelvis"),
    Dof("pelvis_roll", "rad", *_deg(-45, 45), "torso", "pelvis"),
    Dof("torso_flexion", "rad", *_deg(-35, 90), "torso", "torso"),
    Dof("torso_twist", "rad", *_deg(-50, 50), "torso", "torso"),
    Dof("head_flexion", "rad", *_deg(-70, 80), "torso", "head"),
    Dof("head_twist", "rad", *_deg(-85, 85), "torso", "head"),
    Dof("shoulder_l_flexion", "rad", *_deg(-70, 185), "arms", "upper_arm_l"),
    Dof("shoulder_l_abduction", "rad", *_deg(-40, 185), "arms", "upper_arm_l"),
    Dof("shoulder_l_rotation", "rad", *_deg(-95, 95), "arms", "upper_arm_l"),
    Dof("elbow_l_flexion", "rad", *_deg(-5, 155), "arms", "forearm_l"),
    Dof("shoulder_r_flexion", "rad", *_deg(-70, 185), "arms", "upper_arm_r"),
    Dof("shoulder_r_abduction", "rad", *_deg(-40, 185), "arms", "upper_arm_r"),
    Dof("shoulder_r_rotation", "rad", *_deg(-95, 95), "arms", "upper_arm_r"),
    Dof("elbow_r_flexion", "rad", *_deg(-5, 155), "arms", "forearm_r"),
    Dof("hip_l_flexion", "rad", *_deg(-35, 130), "legs", "thigh_l"),
    Dof("hip_l_abduction", "rad", *_deg(-35, 55), "legs", "thigh_l"),
    Dof("hip_l_rotation", "rad", *_deg(-50, 50), "legs", "thigh_l"),
    Dof("knee_l_flexion", "rad", *_deg(-5, 150), "legs", "shin_l"),
    Dof("hip_r_flexion", "rad", *_deg(-35, 130), "legs", "thigh_r"),
    Dof("hip_r_abduction", "rad", *_deg(-35, 55), "legs", "thigh_r"),
    Dof("hip_r_rotation", "rad", *_deg(-50, 50), "legs", "thigh_r"),
    Dof("knee_r_flexion", "rad", *_deg(-5, 150), "legs", "shin_r"),
)
"""The 26 DOF in pose-vector order."""

N_DOF = len(DOFS)
DOF_NAMES: tuple[str, ...] = tuple(d.name for d in DOFS)
DOF = {name: i for i, name in enumerate(DOF_NAMES)}
LOWER: NDArray[np.float64] = np.array([d.lower for d in DOFS])
UPPER: NDArray[np.float64] = np.array([d.upper for d in DOFS])
LOWER.setflags(write=False)
UPPER.setflags(write=False)


def _dof_slice(first: str, last: str) -> slice:
    """The pose-vector slice ``first..last`` (inclusive) of DOFs that are adjacent."""
    return slice(DOF[first], DOF[last] + 1)


PELVIS_TRANSLATION = _dof_slice("pelvis_tx", "pelvis_tz")
"""Pose-vector slice of the pelvis translation (x, y, z) [m]: ``pose[PELVIS_TRANSLATION]``."""
PELVIS_ROTATION = _dof_slice("pelvis_yaw", "pelvis_roll")
"""Pose-vector slice of the pelvis rotation (yaw, pitch, roll) [rad]."""
PELVIS_DOFS = _dof_slice("pelvis_tx", "pelvis_roll")
"""Pose-vector slice of all six pelvis DOFs (translation, then rotation)."""
PELVIS_XY = _dof_slice("pelvis_tx", "pelvis_ty")
"""Pose-vector slice of the pelvis's floor position (x, y) [m]."""

GROUPS: dict[str, NDArray[np.int64]] = {
    g: np.array([i for i, d in enumerate(DOFS) if d.group == g], dtype=np.int64)
    for g in ("torso", "arms", "legs")
}
"""GLPSO groups as index arrays into the pose vector: torso/head 10, arms 8, legs 8."""

# Rotational DOFs of each segment, applied in order: (dof index, axis id 0/1/2 = x/y/z, sign).
# Pelvis rotation is Rz(yaw) Ry(pitch) Rx(roll); translation is handled separately.
_SEG_ROT: dict[str, list[tuple[str, int, float]]] = {
    "pelvis": [("pelvis_yaw", 2, 1.0), ("pelvis_pitch", 1, 1.0), ("pelvis_roll", 0, 1.0)],
    "torso": [("torso_flexion", 1, 1.0), ("torso_twist", 2, 1.0)],
    "head": [("head_flexion", 1, 1.0), ("head_twist", 2, 1.0)],
    "upper_arm_l": [
        ("shoulder_l_flexion", 1, -1.0),
        ("shoulder_l_abduction", 0, 1.0),
        ("shoulder_l_rotation", 2, -1.0),
    ],
    "forearm_l": [("elbow_l_flexion", 1, -1.0)],
    "upper_arm_r": [
        ("shoulder_r_flexion", 1, -1.0),
        ("shoulder_r_abduction", 0, -1.0),
        ("shoulder_r_rotation", 2, 1.0),
    ],
    "forearm_r": [("elbow_r_flexion", 1, -1.0)],
    "thigh_l": [
        ("hip_l_flexion", 1, -1.0),
        ("hip_l_abduction", 0, 1.0),
        ("hip_l_rotation", 2, -1.0),
    ],
    "shin_l": [("knee_l_flexion", 1, 1.0)],
    "thigh_r": [
        ("hip_r_flexion", 1, -1.0),
        ("hip_r_abduction", 0, -1.0),
        ("hip_r_rotation", 2, 1.0),
    ],
    "shin_r": [("knee_r_flexion", 1, 1.0)],
}

SEG_DOF: NDArray[np.int64] = np.full((N_SEGMENTS, 3), -1, dtype=np.int64)
"""(S, 3) DOF index of each segment's rotations, in application order; -1 = none."""
SEG_AXIS: NDArray[np.int64] = np.zeros((N_SEGMENTS, 3), dtype=np.int64)
"""(S, 3) axis id (0 = x, 1 = y, 2 = z) of each rotation in the segment's frame."""
SEG_SIGN: NDArray[np.float64] = np.zeros((N_SEGMENTS, 3), dtype=np.float64)
"""(S, 3) sign (+1/-1) multiplying each DOF angle."""
for _s, _name in enumerate(SEGMENTS):
    for _k, (_dof, _axis, _sign) in enumerate(_SEG_ROT[_name]):
        SEG_DOF[_s, _k] = DOF[_dof]
        SEG_AXIS[_s, _k] = _axis
        SEG_SIGN[_s, _k] = _sign
for _arr in (SEG_DOF, SEG_AXIS, SEG_SIGN, PARENTS):
    _arr.setflags(write=False)

LEFT_RIGHT_SEGMENTS = (("upper_arm_l", "upper_arm_r"), ("forearm_l", "forearm_r"),
                       ("thigh_l", "thigh_r"), ("shin_l", "shin_r"))

LEG_SEGMENTS = np.array([SEG[s] for s in ("thigh_l", "shin_l", "thigh_r", "shin_r")])
ARM_SEGMENTS = np.array([SEG[s] for s in ("upper_arm_l", "forearm_l", "upper_arm_r", "forearm_r")])
TORSO_SEGMENTS = np.array([SEG[s] for s in ("pelvis", "torso", "head")])


def zero_pose(height_m: float = 0.93) -> NDArray[np.float64]:
    """Neutral standing pose (26,): pelvis at ``(0, 0, height_m)``, every angle 0."""
    q = np.zeros(N_DOF)
    q[DOF["pelvis_tz"]] = height_m
    return q


def check_poses(poses: NDArray[np.float64], what: str = "poses") -> NDArray[np.float64]:
    """Return ``poses`` as a float64 ``(P, 26)`` array; a single ``(26,)`` pose becomes (1, 26).

    Raises
    ------
    ValueError
        If the last axis is not 26 long.
    """
    q = np.asarray(poses, dtype=np.float64)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != N_DOF:
        raise ValueError(f"{what} must have shape (P, {N_DOF}), got {np.shape(poses)}")
    return q


def within_bounds(poses: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True for each pose ``(P, 26)`` that is finite and inside the joint limits."""
    q = check_poses(poses)
    return np.all(np.isfinite(q) & (q >= LOWER) & (q <= UPPER), axis=1)


def clip_to_bounds(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses ``(P, 26)`` clamped into the joint limits."""
    return np.clip(check_poses(poses), LOWER, UPPER)
