"""The IK body: the tracker's chain plus feet and hands, its forward kinematics and models.

The IK body is the tracker's 11-segment chain (:mod:`swarmcap.body.skeleton`, same frames, DOF
order and signs) plus four distal segments: ``foot_l``/``foot_r`` hang from the shins at the
ankle centre ``(0, 0, -shin)`` and turn by ankle flexion, ``hand_l``/``hand_r`` hang from the
forearms at the wrist centre ``(0, 0, -forearm)`` and turn by wrist flexion.  The IK pose vector
``q`` has 31 entries (:data:`N_Q`): the 26 tracker DOFs, then ``ankle_l_flexion``,
``ankle_r_flexion``, ``wrist_l_flexion``, ``wrist_r_flexion`` (the first four of
``EXTRA_DOFS``) [rad], each a rotation ``Ry(-angle)`` of the distal segment: positive ankle
flexion is dorsiflexion (toes up), positive wrist flexion moves the hand towards the palm
(forward in the anatomical pose); and ``spine_lateral_bend`` [rad], the torso's third rotation
after flexion and twist, about its anterior axis, positive to the subject's left: the 26-DOF
trunk cannot bend sideways (side-bends, throws, reaching), so marker trials that show it are
fitted with it, and a fit for the tracker's body (``fit_markers(..., lateral_bend=False)``,
what ``swarmcap synth`` renders) keeps it at 0.

Segment offsets are linear in 9 lengths (:data:`LENGTH_NAMES`, as in
:func:`swarmcap.body.shape_from_height`).  Every marker is rigid in one IK segment with an
offset in that segment's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from numpy.typing import NDArray

from swarmcap.body.kinematics import fk_pose_into
from swarmcap.body.shape import BodyShape
from swarmcap.body.skeleton import (
    DOF_NAMES,
    LOWER,
    N_DOF,
    PARENTS,
    PELVIS_TRANSLATION,
    SEG_AXIS,
    SEG_DOF,
    SEG_SIGN,
    UPPER,
)
from swarmcap.ik.markersets import IK_SEG, IK_SEGMENTS
from swarmcap.rotations import rotate_axis_inplace

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

EXTRA_IK_DOFS: tuple[str, ...] = ("ankle_l_flexion", "ankle_r_flexion", "wrist_l_flexion",
                                  "wrist_r_flexion", "spine_lateral_bend")
IK_DOF_NAMES: tuple[str, ...] = DOF_NAMES + EXTRA_IK_DOFS
N_Q = len(IK_DOF_NAMES)

LENGTH_NAMES: tuple[str, ...] = ("pelvis", "torso", "shoulder_drop", "shoulder_width",
                                 "upper_arm", "forearm", "hip_width", "thigh", "shin")
N_LEN = len(LENGTH_NAMES)
_LI = {n: i for i, n in enumerate(LENGTH_NAMES)}

S_IK = len(IK_SEGMENTS)
IK_PARENTS: IntArray = np.concatenate([PARENTS, [IK_SEG["shin_l"], IK_SEG["shin_r"],
                                                 IK_SEG["forearm_l"], IK_SEG["forearm_r"]]])
IK_SEG_DOF: IntArray = np.vstack([SEG_DOF, [[N_DOF + i, -1, -1] for i in range(4)]
                                 ]).astype(np.int64)
IK_SEG_AXIS: IntArray = np.vstack([SEG_AXIS, np.tile([1, 0, 0], (4, 1))]).astype(np.int64)
IK_SEG_SIGN: FloatArray = np.vstack([SEG_SIGN, np.tile([-1.0, 0.0, 0.0], (4, 1))])
# the torso's third rotation (after flexion and twist): lateral bend about its anterior axis,
# positive to the subject's left (Rx(-angle): the top of the torso moves to +y)
_T = IK_SEG["torso"]
assert IK_SEG_DOF[_T, 2] < 0
SPINE_LATERAL = IK_DOF_NAMES.index("spine_lateral_bend")
"""IK pose index of ``spine_lateral_bend``."""
IK_SEG_DOF[_T, 2] = SPINE_LATERAL
IK_SEG_AXIS[_T, 2] = 0
IK_SEG_SIGN[_T, 2] = -1.0
IK_LOWER: FloatArray = np.concatenate([LOWER, np.deg2rad([-40, -40, -80, -80, -40])])
IK_UPPER: FloatArray = np.concatenate([UPPER, np.deg2rad([50, 50, 80, 80, 40])])
"""Bounds of the 31 IK DOFs: the tracker's (:data:`swarmcap.body.LOWER`/``UPPER``), then ankle
flexion -40°..50°, wrist flexion ±80° and the trunk's lateral bend ±40°.  The ankle range is
deliberately wider than the AAOS normal one (20° dorsiflexion, 50° plantar flexion, the source
of the tracker's limits): an ankle angle also absorbs how the foot markers sit (their offsets
are fitted), so a clinical bound would pin gauge rather than anatomy; the wrist's ±80° is
AAOS's flexion range; lateral flexion of the thoracolumbar spine is 25-35° (AAOS), widened as
the tracker's limits are."""

# segment owning each DOF (translations: pelvis)
DOF_SEGMENT: IntArray = np.zeros(N_Q, dtype=np.int64)
for _s in range(S_IK):
    for _k in range(3):
        if IK_SEG_DOF[_s, _k] >= 0:
            DOF_SEGMENT[IK_SEG_DOF[_s, _k]] = _s

# ancestor-or-self table: ANC[a, s] is True when a is s or one of its ancestors
ANC = np.zeros((S_IK, S_IK), dtype=bool)
for _s in range(S_IK):
    _a = _s
    while _a >= 0:
        ANC[_a, _s] = True
        _a = int(IK_PARENTS[_a])

# offsets (S, 3) = OFFSET_MAP (S, 3, NL) @ lengths
OFFSET_MAP = np.zeros((S_IK, 3, N_LEN))
OFFSET_MAP[IK_SEG["torso"], 2, _LI["pelvis"]] = 1.0
OFFSET_MAP[IK_SEG["head"], 2, _LI["torso"]] = 1.0
for _side, _sg in (("l", 1.0), ("r", -1.0)):
    _ua = IK_SEG[f"upper_arm_{_side}"]
    OFFSET_MAP[_ua, 1, _LI["shoulder_width"]] = 0.5 * _sg
    OFFSET_MAP[_ua, 2, _LI["torso"]] = 1.0
    OFFSET_MAP[_ua, 2, _LI["shoulder_drop"]] = -1.0
    OFFSET_MAP[IK_SEG[f"forearm_{_side}"], 2, _LI["upper_arm"]] = -1.0
    OFFSET_MAP[IK_SEG[f"hand_{_side}"], 2, _LI["forearm"]] = -1.0
    OFFSET_MAP[IK_SEG[f"thigh_{_side}"], 1, _LI["hip_width"]] = 0.5 * _sg
    OFFSET_MAP[IK_SEG[f"shin_{_side}"], 2, _LI["thigh"]] = -1.0
    OFFSET_MAP[IK_SEG[f"foot_{_side}"], 2, _LI["shin"]] = -1.0

def lengths_of(shape: BodyShape) -> FloatArray:
    """The 9 IK lengths ``(9,)`` [m] of a body shape, order :data:`LENGTH_NAMES`."""
    return np.array([float(shape.lengths[n]) for n in LENGTH_NAMES])


# ------------------------------------------------------------------------------ kinematics
@dataclass
class _FK:
    R: FloatArray      # (P, S, 3, 3) segment rotations (world)
    pos: FloatArray    # (P, S, 3) segment origins (world) [m]
    axes: FloatArray   # (P, 31, 3) world axis of each rotational DOF (signed); 0 for translations
    G: FloatArray      # (P, S, 3, NL) d pos / d lengths


def ik_fk(q: FloatArray, lengths: FloatArray) -> _FK:
    """Forward kinematics of the IK body.

    Parameters
    ----------
    q : ndarray, shape (P, 31)
        IK poses (m, rad), order :data:`IK_DOF_NAMES`.
    lengths : ndarray, shape (9,)
        [m], order :data:`LENGTH_NAMES`.

    Returns
    -------
    _FK
        Rotations ``R (P, 15, 3, 3)``, origins ``pos (P, 15, 3)`` [m], signed world DOF axes
        ``axes (P, 31, 3)`` and ``G (P, 15, 3, 9)`` = d pos / d lengths.
    """
    q = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=np.float64)))
    P = q.shape[0]
    off = np.ascontiguousarray(OFFSET_MAP @ lengths)  # (S, 3)
    R = np.zeros((P, S_IK, 3, 3))
    pos = np.zeros((P, S_IK, 3))
    axes = np.zeros((P, N_Q, 3))
    G = np.zeros((P, S_IK, 3, N_LEN))
    _ik_fk_batch(q, off, IK_PARENTS, IK_SEG_DOF, IK_SEG_AXIS, IK_SEG_SIGN, R, pos, axes)
    for s in range(S_IK):
        par = int(IK_PARENTS[s])
        if par >= 0:
            G[:, s] = G[:, par] + R[:, par] @ OFFSET_MAP[s]
    return _FK(R, pos, axes, G)


@njit(cache=True)
def dof_axes_into(q: FloatArray, rot: FloatArray, parents: IntArray, seg_dof: IntArray,
                  seg_axis: IntArray, seg_sign: FloatArray, axes: FloatArray) -> None:
    """World axis ``axes[d]`` (signed, unit) of every rotational DOF of one pose (numba).

    ``rot (S, 3, 3)`` are the segment rotations of :func:`fk_pose_into`; DOF ``k`` of segment
    ``s`` turns about ``R_parent @ Rot_1 ... Rot_{k-1} @ e_axis`` (the rotations before it).
    Translations keep their entries.
    """
    cur = np.empty((3, 3))
    for s in range(rot.shape[0]):
        par = parents[s]
        for r in range(3):
            for c in range(3):
                cur[r, c] = rot[par, r, c] if par >= 0 else (1.0 if r == c else 0.0)
        for k in range(3):
            d = seg_dof[s, k]
            if d < 0:
                continue
            ax = seg_axis[s, k]
            sg = seg_sign[s, k]
            for r in range(3):
                axes[d, r] = sg * cur[r, ax]
            rotate_axis_inplace(cur, ax, sg * q[d])


@njit(cache=True)
def _ik_fk_batch(q: FloatArray, off: FloatArray, parents: IntArray, seg_dof: IntArray,
                 seg_axis: IntArray, seg_sign: FloatArray, R: FloatArray, pos: FloatArray,
                 axes: FloatArray) -> None:
    """:func:`fk_pose_into` and :func:`dof_axes_into` of every pose ``q[p]`` (numba)."""
    for p in range(q.shape[0]):
        fk_pose_into(q[p], off, parents, seg_dof, seg_axis, seg_sign, R[p], pos[p])
        dof_axes_into(q[p], R[p], parents, seg_dof, seg_axis, seg_sign, axes[p])


@dataclass(frozen=True)
class IKModel:
    """A subject's IK body: lengths and marker attachments.

    Attributes
    ----------
    lengths : ndarray, shape (9,)
        Segment lengths [m], order :data:`LENGTH_NAMES`.
    names : tuple of str
        M marker names.
    seg : ndarray of int, shape (M,)
        IK segment of each marker (index into :data:`IK_SEGMENTS`).
    offset : ndarray, shape (M, 3)
        Marker positions in their segment frames [m].
    free : ndarray of bool, shape (31,)
        IK DOFs that are fitted; the others stay at their start value.
    """

    lengths: FloatArray
    names: tuple[str, ...]
    seg: IntArray
    offset: FloatArray
    free: NDArray[np.bool_] = field(default_factory=lambda: np.ones(N_Q, dtype=bool))

    def markers(self, q: FloatArray, fk: _FK | None = None) -> FloatArray:
        """World marker positions ``(P, M, 3)`` [m] for IK poses ``q (P, 31)``."""
        f = ik_fk(q, self.lengths) if fk is None else fk
        return np.einsum("pmij,mj->pmi", f.R[:, self.seg], self.offset) + f.pos[:, self.seg]


def model_from_layout(shape: BodyShape) -> IKModel:
    """IK model carrying exactly the 39 Plug-in Gait virtual markers of ``shape``.

    HEE/TOE and FIN move to the foot/hand segments (same world positions at zero
    ankle/wrist flexion), so IK of :func:`swarmcap.body.virtual_markers` is exact.
    """
    from swarmcap.body.markers import MARKER_NAMES, marker_layout

    seg, off = marker_layout(shape)
    seg = seg.astype(np.int64).copy()
    off = off.copy()
    for i, n in enumerate(MARKER_NAMES):
        side = n[0].lower()
        if n[1:] in ("HEE", "TOE"):
            seg[i] = IK_SEG[f"foot_{side}"]
            off[i, 2] += shape.lengths["shin"]
        elif n[1:] == "FIN":
            seg[i] = IK_SEG[f"hand_{side}"]
            off[i, 2] += shape.lengths["forearm"]
    model = IKModel(lengths_of(shape), MARKER_NAMES, seg, off)
    return replace(model, free=observable_dofs(model.seg))


def observable_dofs(seg: IntArray) -> NDArray[np.bool_]:
    """DOFs ``(31,)`` whose segment subtree carries at least one of the markers ``seg (M,)``."""
    has = np.zeros(S_IK, dtype=bool)
    has[np.unique(seg[seg >= 0])] = True
    sub = (ANC.astype(np.int64) @ has.astype(np.int64)) > 0  # any marker in the subtree
    free = sub[DOF_SEGMENT].copy()
    free[PELVIS_TRANSLATION] = True
    return free
