"""Inverse kinematics: fit the 26-DOF body (plus ankle and wrist flexion) to marker trajectories.

Model
-----
The IK body is the tracker's 11-segment chain (:mod:`swarmcap.body.skeleton`, same frames, DOF
order and signs) plus four distal segments: ``foot_l``/``foot_r`` hang from the shins at the
ankle centre ``(0, 0, -shin)`` and turn by ankle flexion, ``hand_l``/``hand_r`` hang from the
forearms at the wrist centre ``(0, 0, -forearm)`` and turn by wrist flexion.  The IK pose vector
``q`` has 30 entries: the 26 tracker DOFs, then ``ankle_l_flexion``, ``ankle_r_flexion``,
``wrist_l_flexion``, ``wrist_r_flexion`` (the first four of ``EXTRA_DOFS``) [rad], each a
rotation ``Ry(-angle)`` of the distal segment: positive ankle flexion is dorsiflexion (toes
up), positive wrist flexion moves the hand towards the palm (forward in the anatomical pose).

Segment offsets are linear in 9 lengths (:data:`LENGTH_NAMES`, as in
:func:`swarmcap.body.shape_from_height`).  Every marker is rigid in one IK segment with an
offset in that segment's frame.

Fitting
-------
1. Labels are mapped to landmarks (:mod:`swarmcap.synth.markersets`); nominal offsets come
   from an anthropometric shape, the pelvis landmarks from Harrington et al. (2007) hip joint
   centre regression on the measured inter-ASIS width (J. Biomech. 40:595-602).
2. Calibration on up to ``n_key`` key frames (of the static trial too when given) by
   alternation: (a) per-frame pose fits (bounded Gauss-Newton/trust-region,
   ``scipy.optimize.least_squares`` with an analytic Jacobian), (b) the lengths and all marker
   offsets jointly by *linear* least squares (given the segment rotations, marker positions are
   linear in lengths and offsets) with weak priors towards the nominal values.  After the
   first pass, unmapped markers are attached to the segment they move most rigidly with.
3. Tracking: every frame is fitted warm-started from the previous one, with a weak pull
   (``reg``, m per rad) towards it so that unobserved DOFs stay put.  A frame with fewer than
   ``min(3, pelvis markers)`` visible pelvis markers, or fewer than
   ``max(4, 0.3 * used markers)`` visible markers, is invalid (NaN pose, not interpolated).

DOFs whose segment subtree carries no marker (e.g. the upper body of a lower-body marker set)
are not fitted and stay 0 (see ``IKResult.report["fixed_dofs"]``).
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy.optimize import least_squares

from swarmcap.body.kinematics import _rotate_axis_inplace
from swarmcap.body.shape import BodyShape, shape_from_height
from swarmcap.body.skeleton import (
    DOF_NAMES,
    LOWER,
    N_DOF,
    PARENTS,
    SEG_AXIS,
    SEG_DOF,
    SEG_SIGN,
    UPPER,
)
from swarmcap.errors import InputError
from swarmcap.io.markers import MarkerData
from swarmcap.synth.markersets import (
    IK_SEG,
    IK_SEGMENTS,
    JOINT_LANDMARKS,
    MarkerMap,
    map_label,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Progress = Callable[[str, int, int], None]

EXTRA_IK_DOFS: tuple[str, ...] = ("ankle_l_flexion", "ankle_r_flexion", "wrist_l_flexion",
                                  "wrist_r_flexion")
IK_DOF_NAMES: tuple[str, ...] = DOF_NAMES + EXTRA_IK_DOFS
N_Q = len(IK_DOF_NAMES)
_EXTRA_ORDER = ("ankle_l_flexion", "ankle_r_flexion", "wrist_l_flexion", "wrist_r_flexion",
                "spine_bend", "neck_bend")

LENGTH_NAMES: tuple[str, ...] = ("pelvis", "torso", "shoulder_drop", "shoulder_width",
                                 "upper_arm", "forearm", "hip_width", "thigh", "shin")
N_LEN = len(LENGTH_NAMES)
_LI = {n: i for i, n in enumerate(LENGTH_NAMES)}

S_IK = len(IK_SEGMENTS)
IK_PARENTS: IntArray = np.concatenate([PARENTS, [IK_SEG["shin_l"], IK_SEG["shin_r"],
                                                 IK_SEG["forearm_l"], IK_SEG["forearm_r"]]])
IK_SEG_DOF: IntArray = np.vstack([SEG_DOF, [[26, -1, -1], [27, -1, -1], [28, -1, -1],
                                            [29, -1, -1]]]).astype(np.int64)
IK_SEG_AXIS: IntArray = np.vstack([SEG_AXIS, np.tile([1, 0, 0], (4, 1))]).astype(np.int64)
IK_SEG_SIGN: FloatArray = np.vstack([SEG_SIGN, np.tile([-1.0, 0.0, 0.0], (4, 1))])
IK_LOWER: FloatArray = np.concatenate([LOWER, np.deg2rad([-40, -40, -80, -80])])
IK_UPPER: FloatArray = np.concatenate([UPPER, np.deg2rad([50, 50, 80, 80])])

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

_PELVIS_RIGID_JOINTS = ("JC_HIP",)


def lengths_of(shape: BodyShape) -> FloatArray:
    """The 9 IK lengths ``(9,)`` [m] of a body shape, order :data:`LENGTH_NAMES`."""
    return np.array([float(shape.lengths[n]) for n in LENGTH_NAMES])


# ------------------------------------------------------------------------------ kinematics
def _rot(axis: int, ang: FloatArray) -> FloatArray:
    """Rotations ``(P, 3, 3)`` by ``ang`` (P,) [rad] about coordinate axis 0/1/2."""
    c, s = np.cos(ang), np.sin(ang)
    R = np.zeros((ang.shape[0], 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[:, axis, axis] = 1.0
    R[:, i, i] = c
    R[:, i, j] = -s
    R[:, j, i] = s
    R[:, j, j] = c
    return R


@dataclass
class _FK:
    R: FloatArray      # (P, S, 3, 3) segment rotations (world)
    pos: FloatArray    # (P, S, 3) segment origins (world) [m]
    axes: FloatArray   # (P, 30, 3) world axis of each rotational DOF (signed); 0 for translations
    G: FloatArray      # (P, S, 3, NL) d pos / d lengths


def ik_fk(q: FloatArray, lengths: FloatArray) -> _FK:
    """Forward kinematics of the IK body.

    Parameters
    ----------
    q : ndarray, shape (P, 30)
        IK poses (m, rad), order :data:`IK_DOF_NAMES`.
    lengths : ndarray, shape (9,)
        [m], order :data:`LENGTH_NAMES`.

    Returns
    -------
    _FK
        Rotations ``R (P, 15, 3, 3)``, origins ``pos (P, 15, 3)`` [m], signed world DOF axes
        ``axes (P, 30, 3)`` and ``G (P, 15, 3, 9)`` = d pos / d lengths.
    """
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    P = q.shape[0]
    off = OFFSET_MAP @ lengths  # (S, 3)
    R = np.zeros((P, S_IK, 3, 3))
    pos = np.zeros((P, S_IK, 3))
    axes = np.zeros((P, N_Q, 3))
    G = np.zeros((P, S_IK, 3, N_LEN))
    eye = np.broadcast_to(np.eye(3), (P, 3, 3))
    for s in range(S_IK):
        par = int(IK_PARENTS[s])
        if par < 0:
            cur = eye.copy()
            pos[:, s] = q[:, 0:3]
        else:
            cur = R[:, par].copy()
            pos[:, s] = pos[:, par] + cur @ off[s]
            G[:, s] = G[:, par] + cur @ OFFSET_MAP[s]
        for k in range(3):
            d = int(IK_SEG_DOF[s, k])
            if d < 0:
                continue
            ax = int(IK_SEG_AXIS[s, k])
            sg = float(IK_SEG_SIGN[s, k])
            axes[:, d] = sg * cur[:, :, ax]
            cur = cur @ _rot(ax, sg * q[:, d])
        R[:, s] = cur
    return _FK(R, pos, axes, G)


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
    free : ndarray of bool, shape (30,)
        IK DOFs that are fitted; the others stay at their start value.
    """

    lengths: FloatArray
    names: tuple[str, ...]
    seg: IntArray
    offset: FloatArray
    free: NDArray[np.bool_] = field(default_factory=lambda: np.ones(N_Q, dtype=bool))

    def markers(self, q: FloatArray, fk: _FK | None = None) -> FloatArray:
        """World marker positions ``(P, M, 3)`` [m] for IK poses ``q (P, 30)``."""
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
    """DOFs ``(30,)`` whose segment subtree carries at least one of the markers ``seg (M,)``."""
    has = np.zeros(S_IK, dtype=bool)
    has[np.unique(seg[seg >= 0])] = True
    sub = (ANC.astype(np.int64) @ has.astype(np.int64)) > 0  # any marker in the subtree
    free = sub[DOF_SEGMENT].copy()
    free[0:3] = True
    return free


# ---------------------------------------------------------------------------- pose fitting
@njit(cache=True)
def _markers_jac_nb(q: FloatArray, off: FloatArray, parents: IntArray, seg_dof: IntArray,
                    seg_axis: IntArray, seg_sign: FloatArray, dof_seg: IntArray,
                    anc: NDArray[np.bool_], mseg: IntArray, moff: FloatArray, want_jac: bool,
                    X: FloatArray, J: FloatArray) -> None:
    """Markers ``X (M, 3)`` and, if asked, ``J (M, 3, 30)`` = dX/dq of one IK pose (numba)."""
    S = off.shape[0]
    R = np.zeros((S, 3, 3))
    pos = np.zeros((S, 3))
    axes = np.zeros((q.shape[0], 3))
    cur = np.empty((3, 3))
    for s in range(S):
        par = parents[s]
        if par < 0:
            for r in range(3):
                pos[s, r] = q[r]
                for c in range(3):
                    cur[r, c] = 1.0 if r == c else 0.0
        else:
            for r in range(3):
                acc = pos[par, r]
                for c in range(3):
                    acc += R[par, r, c] * off[s, c]
                    cur[r, c] = R[par, r, c]
                pos[s, r] = acc
        for k in range(3):
            d = seg_dof[s, k]
            if d < 0:
                continue
            ax = seg_axis[s, k]
            sg = seg_sign[s, k]
            for r in range(3):
                axes[d, r] = sg * cur[r, ax]
            _rotate_axis_inplace(cur, ax, sg * q[d])
        for r in range(3):
            for c in range(3):
                R[s, r, c] = cur[r, c]
    M = mseg.shape[0]
    for m in range(M):
        s = mseg[m]
        for r in range(3):
            acc = pos[s, r]
            for c in range(3):
                acc += R[s, r, c] * moff[m, c]
            X[m, r] = acc
    if not want_jac:
        return
    D = q.shape[0]
    for m in range(M):
        for r in range(3):
            for d in range(D):
                J[m, r, d] = 0.0
        for r in range(3):
            J[m, r, r] = 1.0
        for d in range(3, D):
            s = dof_seg[d]
            if not anc[s, mseg[m]]:
                continue
            vx = X[m, 0] - pos[s, 0]
            vy = X[m, 1] - pos[s, 1]
            vz = X[m, 2] - pos[s, 2]
            J[m, 0, d] = axes[d, 1] * vz - axes[d, 2] * vy
            J[m, 1, d] = axes[d, 2] * vx - axes[d, 0] * vz
            J[m, 2, d] = axes[d, 0] * vy - axes[d, 1] * vx


def _residual_and_jac(q: FloatArray, model: IKModel, obs: FloatArray, vis: NDArray[np.bool_],
                      free_idx: IntArray, want_jac: bool) -> tuple[FloatArray, FloatArray | None]:
    M = len(model.names)
    X = np.empty((M, 3))
    J = np.empty((M, 3, N_Q)) if want_jac else np.empty((1, 1, 1))
    _markers_jac_nb(np.ascontiguousarray(q), np.ascontiguousarray(OFFSET_MAP @ model.lengths),
                    IK_PARENTS, IK_SEG_DOF, IK_SEG_AXIS, IK_SEG_SIGN, DOF_SEGMENT, ANC,
                    np.ascontiguousarray(model.seg), np.ascontiguousarray(model.offset),
                    want_jac, X, J)
    r = (X - obs)[vis].ravel()
    if not want_jac:
        return r, None
    return r, J[vis][:, :, free_idx].reshape(-1, free_idx.size)


def solve_frame(obs: FloatArray, model: IKModel, q0: FloatArray, q_ref: FloatArray | None = None,
                reg: float = 1e-3, max_nfev: int = 50, free: NDArray[np.bool_] | None = None
                ) -> tuple[FloatArray, float]:
    """Fit one IK pose to one frame of markers.

    Parameters
    ----------
    obs : ndarray, shape (M, 3)
        Observed marker positions [m], NaN = missing.
    model : IKModel
    q0 : ndarray, shape (30,)
        Start pose (also the value of DOFs that are not fitted).
    q_ref : ndarray, shape (30,), optional
        Pose the fitted angles are weakly pulled towards (default ``q0``).
    reg : float
        Weight of that pull [m/rad] (1e-3: a 1° change costs 0.017 mm of residual).
    max_nfev : int
        Iteration limit of the trust-region solver.
    free : ndarray of bool, shape (30,), optional
        DOFs to fit (default ``model.free``).

    Returns
    -------
    q : ndarray, shape (30,)
    rms : float
        RMS 3D marker residual [m] over the visible markers.
    """
    vis = np.all(np.isfinite(obs), axis=1)
    fr = model.free if free is None else free
    free_idx = np.flatnonzero(fr)
    qs = np.asarray(q0, dtype=np.float64).copy()
    ref = qs.copy() if q_ref is None else np.asarray(q_ref, dtype=np.float64)
    lo = IK_LOWER[free_idx]
    hi = IK_UPPER[free_idx]
    eps = 1e-9
    x0 = np.clip(qs[free_idx], lo + eps, hi - eps)
    rot = free_idx >= 3
    w = np.where(rot, reg, 0.0)

    def fun(x: FloatArray) -> FloatArray:
        qq = qs.copy()
        qq[free_idx] = x
        r, _ = _residual_and_jac(qq, model, obs, vis, free_idx, False)
        return np.concatenate([r, w * (x - ref[free_idx])])

    def jac(x: FloatArray) -> FloatArray:
        qq = qs.copy()
        qq[free_idx] = x
        _, J = _residual_and_jac(qq, model, obs, vis, free_idx, True)
        assert J is not None
        return np.vstack([J, np.diag(w)])

    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                        max_nfev=max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)
    qs[free_idx] = sol.x
    r, _ = _residual_and_jac(qs, model, obs, vis, free_idx, False)
    rms = float(np.sqrt(np.mean(r.reshape(-1, 3) ** 2) * 3)) if r.size else float("nan")
    return qs, rms


def _rot_to_ypr(R: FloatArray) -> tuple[float, float, float]:
    """Yaw, pitch, roll of ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    return yaw, pitch, roll


def _kabsch(local: FloatArray, world: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rotation R and translation t with ``world ≈ R @ local + t`` (≥ 3 points)."""
    cl, cw = local.mean(0), world.mean(0)
    H = (local - cl).T @ (world - cw)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(Vt.T @ U.T)))])
    R = Vt.T @ D @ U.T
    return R, cw - R @ cl


def _pelvis_points(model: IKModel) -> tuple[IntArray, FloatArray]:
    """Markers rigid with the pelvis (its markers, hip centres), pelvis-frame offsets."""
    idx: list[int] = []
    loc: list[FloatArray] = []
    off = OFFSET_MAP @ model.lengths
    for m in range(len(model.names)):
        s = int(model.seg[m])
        if s == IK_SEG["pelvis"]:
            idx.append(m)
            loc.append(model.offset[m])
        elif s in (IK_SEG["thigh_l"], IK_SEG["thigh_r"]) and np.linalg.norm(model.offset[m]) < 1e-3:
            idx.append(m)
            loc.append(off[s])
    return np.array(idx, dtype=np.int64), np.array(loc).reshape(-1, 3)


def initial_pose(obs: FloatArray, model: IKModel, yaw_hint: float | None = None) -> FloatArray:
    """Start pose ``(30,)``: pelvis from a rigid fit of the pelvis points, every joint at 0.

    Raises
    ------
    ValueError
        With fewer than 3 visible pelvis points.
    """
    idx, loc = _pelvis_points(model)
    ok = np.all(np.isfinite(obs[idx]), axis=1)
    q = np.zeros(N_Q)
    if ok.sum() < 3:
        vis = np.all(np.isfinite(obs), axis=1)
        if not np.any(vis):
            raise ValueError("no visible markers")
        q[0:3] = np.nanmean(obs[vis], axis=0)
        q[2] = float(np.clip(q[2], IK_LOWER[2] + 0.01, IK_UPPER[2] - 0.01))
        return q
    R, t = _kabsch(loc[ok], obs[idx][ok])
    yaw, pitch, roll = _rot_to_ypr(R)
    if yaw_hint is not None:
        yaw += 2 * np.pi * round((yaw_hint - yaw) / (2 * np.pi))
    q[0:3] = t
    q[3:6] = (yaw, pitch, roll)
    q[:N_DOF] = np.clip(q[:N_DOF], IK_LOWER[:N_DOF] + 1e-6, IK_UPPER[:N_DOF] - 1e-6)
    return q


def _fit_cold(obs: FloatArray, model: IKModel, yaw_hint: float | None = None
              ) -> tuple[FloatArray, float]:
    """Fit a frame without a previous pose: pelvis first, then everything."""
    q0 = initial_pose(obs, model, yaw_hint)
    pel = np.zeros(N_Q, dtype=bool)
    pel[:6] = True
    q1, _ = solve_frame(obs, model, q0, reg=1e-3, free=pel & model.free)
    return solve_frame(obs, model, q1, reg=1e-3, max_nfev=100)


# ------------------------------------------------------------------------------- calibration
@dataclass
class _Calib:
    model: IKModel
    prior_off: FloatArray      # (M, 3) nominal offsets
    w_off: FloatArray          # (M,) prior weights [-]
    prior_len: FloatArray      # (9,)
    w_len: FloatArray          # (9,)


def _shape_step(cal: _Calib, qs: FloatArray, obs: FloatArray) -> IKModel:
    """Lengths and marker offsets by linear least squares, given key-frame poses ``qs (K, 30)``."""
    model = cal.model
    M = len(model.names)
    f = ik_fk(qs, model.lengths)
    nz = 3 * M + N_LEN
    kk, mm = np.nonzero(np.all(np.isfinite(obs), axis=2))
    ss = model.seg[mm]
    A = np.zeros((kk.size, 3, nz))
    cols = 3 * mm[:, None] + np.arange(3)[None, :]  # (N, 3)
    Rk = f.R[kk, ss]  # (N, 3, 3)
    for c in range(3):
        A[np.arange(kk.size), :, cols[:, c]] = Rk[:, :, c]
    A[:, :, 3 * M:] = f.G[kk, ss]
    rows_A: list[FloatArray] = [A.reshape(-1, nz)]
    rows_b: list[FloatArray] = [(obs[kk, mm] - qs[kk, 0:3]).ravel()]
    for m in range(M):
        A = np.zeros((3, nz))
        A[:, 3 * m:3 * m + 3] = np.eye(3) * cal.w_off[m]
        rows_A.append(A)
        rows_b.append(cal.w_off[m] * cal.prior_off[m])
    A = np.zeros((N_LEN, nz))
    A[:, 3 * M:] = np.diag(cal.w_len)
    rows_A.append(A)
    rows_b.append(cal.w_len * cal.prior_len)
    Am = np.vstack(rows_A)
    bm = np.concatenate(rows_b)
    z: FloatArray = np.asarray(np.linalg.solve(Am.T @ Am, Am.T @ bm), dtype=np.float64)
    # well posed: every unknown has a prior row
    lengths = np.clip(z[3 * M:], 0.02, 1.2)
    return replace(model, offset=z[:3 * M].reshape(M, 3), lengths=lengths)


def _assign_rigid(names: Sequence[str], obs: FloatArray, qs: FloatArray, model: IKModel,
                  allowed: NDArray[np.bool_]) -> list[tuple[int, FloatArray, float]]:
    """Segment, mean local offset and rigidity RMS [m] of each unmapped marker (key frames)."""
    f = ik_fk(qs, model.lengths)
    out = []
    for j in range(len(names)):
        p = obs[:, j]
        ok = np.all(np.isfinite(p), axis=1)
        best = (-1, np.full(3, np.nan), float("inf"))
        if ok.sum() >= 3:
            for s in np.flatnonzero(allowed):
                loc = np.einsum("kji,kj->ki", f.R[ok, s], p[ok] - f.pos[ok, s])
                spread = float(np.sqrt(np.mean(np.sum((loc - loc.mean(0)) ** 2, axis=1))))
                spread += 0.05 * float(np.linalg.norm(loc.mean(0)))  # prefer nearby segments
                if spread < best[2]:
                    best = (int(s), loc.mean(0), spread)
        out.append(best)
    return out


def _harrington(names: Sequence[str], maps: Sequence[MarkerMap], xyz: FloatArray
                ) -> dict[str, Any] | None:
    """Pelvis landmark offsets from the inter-ASIS width (Harrington 2007), or None."""
    idx = {(mp.landmark, mp.side): i for i, mp in enumerate(maps) if mp.landmark}
    if ("ASIS", "l") not in idx or ("ASIS", "r") not in idx:
        return None
    la, ra = xyz[:, idx[("ASIS", "l")]], xyz[:, idx[("ASIS", "r")]]
    pw = float(np.nanmedian(np.linalg.norm(la - ra, axis=1)))
    mid_a = 0.5 * (la + ra)
    back = [xyz[:, idx[k]] for k in (("PSIS", "l"), ("PSIS", "r"), ("SACRUM", "")) if k in idx]
    if back:
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            mid_p = np.nanmean(np.stack(back), axis=0)
        pd = float(np.nanmedian(np.linalg.norm(mid_a - mid_p, axis=1)))
    else:
        pd = 0.6 * pw
    if not (0.12 < pw < 0.45 and math.isfinite(pd) and 0.05 < pd < 0.35):
        return None
    ax = 0.24 * pd + 0.0099
    az = 0.30 * pw + 0.0109
    res: dict[str, Any] = {"pw": pw, "pd": pd, "hip_width": 2 * (0.33 * pw + 0.0073),
                           "offsets": {}}
    psis_half = 0.0
    if ("PSIS", "l") in idx and ("PSIS", "r") in idx:
        psis_half = 0.5 * float(np.nanmedian(np.linalg.norm(
            xyz[:, idx[("PSIS", "l")]] - xyz[:, idx[("PSIS", "r")]], axis=1)))
    for (lm, side), i in idx.items():
        sg = 1.0 if side == "l" else -1.0
        if lm == "ASIS":
            res["offsets"][i] = np.array([ax, sg * pw / 2, az])
        elif lm == "PSIS":
            res["offsets"][i] = np.array([ax - pd, sg * (psis_half or 0.045), az])
        elif lm == "SACRUM":
            res["offsets"][i] = np.array([ax - pd, 0.0, az])
    return res


def _estimate_height(xyz: FloatArray, maps: Sequence[MarkerMap]) -> float:
    """Rough stature [m] from marker heights (head top, else pelvis markers)."""
    head = [i for i, m in enumerate(maps) if m.segment == "head"]
    pel = [i for i, m in enumerate(maps) if m.segment == "pelvis"]
    h = float("nan")
    if head:
        h = float(np.nanmedian(np.nanmax(xyz[:, head, 2], axis=1))) / 0.97
    elif pel:
        h = (float(np.nanmedian(xyz[:, pel, 2])) - 0.06) / 0.531
    if not math.isfinite(h):
        h = 1.75
    return float(np.clip(h, 1.3, 2.1))


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`fit_markers`.

    Attributes
    ----------
    q : ndarray, shape (T, 30)
        IK poses (26 tracker DOFs, then ankle/wrist flexion) [m, rad]; NaN rows = invalid.
    poses : ndarray, shape (T, 26)
        Tracker DOFs (NaN rows = invalid frames).
    extra : ndarray, shape (T, 6)
        ``EXTRA_DOFS`` [rad]: ankle/wrist flexion where markers allow, else 0; spine/neck bend 0.
    valid : ndarray of bool, shape (T,)
    residual : ndarray, shape (T, M)
        3D distance fitted − recorded per marker [m] (NaN where missing / invalid).
    model : IKModel
    shape : BodyShape
        Cuboid-model shape with the fitted lengths.
    markers : MarkerData
        The recorded markers (as given).
    report : dict
        The contents of ``ik.json``.
    """

    q: FloatArray
    poses: FloatArray
    extra: FloatArray
    valid: NDArray[np.bool_]
    residual: FloatArray
    model: IKModel
    shape: BodyShape
    markers: MarkerData
    report: dict[str, Any]


def _valid_frames(xyz: FloatArray, seg: IntArray, use: NDArray[np.bool_]) -> NDArray[np.bool_]:
    vis = np.all(np.isfinite(xyz), axis=2) & use[None, :]
    pel = use & (seg == IK_SEG["pelvis"])
    need_pel = min(3, int(pel.sum()))
    n_used = int(use.sum())
    return (vis[:, pel].sum(1) >= need_pel) & (vis.sum(1) >= max(4, math.ceil(0.3 * n_used)))


def fit_markers(data: MarkerData, static: MarkerData | None = None, height: float | None = None,
                maps: Sequence[MarkerMap] | None = None, n_key: int = 40, n_alt: int = 8,
                reg: float = 1e-3, progress: Progress | None = None,
                shape: BodyShape | None = None, anatomical_priors: bool = True) -> IKResult:
    """Fit the body to a marker trial (calibration, then frame-by-frame tracking).

    Parameters
    ----------
    data : MarkerData
        The trial (world Z-up metres).
    static : MarkerData, optional
        A static trial of the same subject; its frames join the calibration key frames
        (markers matched by name; markers only in the static trial help the lengths).
    height : float, optional
        Stature [m]; default: estimated from the markers, then from the fitted leg length.
    maps : sequence of MarkerMap, optional
        Label mapping of the ``data ∪ static`` markers (default :func:`map_label` on each name).
    n_key : int
        Number of calibration key frames (evenly spread over the valid frames).
    n_alt : int
        Alternations of pose and shape steps.
    reg : float
        Pull of each frame towards the previous one [m/rad].
    progress : callable, optional
        ``progress(stage, done, total)``.
    shape : BodyShape, optional
        Nominal shape (default ``shape_from_height(height)``).
    anatomical_priors : bool
        Use the Harrington hip-centre regression for the pelvis landmarks (default).  With
        False the nominal offsets are those of our own virtual markers, which makes IK of
        :func:`swarmcap.body.virtual_markers` gauge-exact.

    Returns
    -------
    IKResult

    Raises
    ------
    InputError
        If fewer than 3 markers can be placed on the pelvis (or its hip centres) from their
        names, i.e. an unknown marker set.
    """
    t_start = time.perf_counter()
    names = list(data.names)
    xyz = np.asarray(data.xyz, dtype=np.float64)
    if static is not None:
        extra_names = [n for n in static.names if n not in names]
        names += extra_names
        xyz = np.concatenate([xyz, np.full((xyz.shape[0], len(extra_names), 3), np.nan)],
                             axis=1)
        sxyz = np.full((static.n_frames, len(names), 3), np.nan)
        for j, n in enumerate(names):
            if n in static.names:
                sxyz[:, j] = static.xyz[:, static.names.index(n)]
    else:
        sxyz = np.zeros((0, len(names), 3))
    allxyz = np.concatenate([xyz, sxyz], axis=0)
    M = len(names)
    H0 = float(height) if height is not None else None
    nominal_h = H0 if H0 is not None else 1.75
    nominal = shape if shape is not None else shape_from_height(nominal_h)
    mp = list(maps) if maps is not None else [map_label(n, nominal) for n in names]
    if len(mp) != M:
        raise ValueError(f"maps must have {M} entries, got {len(mp)}")
    if H0 is None and shape is None:
        H0 = _estimate_height(allxyz, mp)
        nominal = shape_from_height(H0)
        mp = [map_label(n, nominal) if m.method in ("exact", "pattern") else m
              for n, m in zip(names, mp, strict=True)]
    mapped = np.array([m.method != "unmapped" for m in mp])
    seg = np.array([IK_SEG[m.segment] if m.segment else -1 for m in mp], dtype=np.int64)
    prior_off = np.array([m.offset if m.segment else np.zeros(3) for m in mp]).reshape(M, 3)
    w_off = np.array([{"exact": 0.3, "pattern": 0.05, "joint": 0.3}.get(m.method, 0.0)
                      for m in mp])
    for i, m in enumerate(mp):
        if m.landmark in JOINT_LANDMARKS:
            w_off[i] = 30.0
    prior_len = lengths_of(nominal)
    w_len = np.full(N_LEN, 1.0)
    harr = _harrington(names, mp, allxyz) if anatomical_priors else None
    if harr is not None:
        for i, o in harr["offsets"].items():
            prior_off[i] = o
        prior_len[_LI["hip_width"]] = harr["hip_width"]
        w_len[_LI["hip_width"]] = 3.0
    model0 = IKModel(prior_len.copy(), tuple(names), seg, prior_off.copy())
    pel_idx, _ = _pelvis_points(replace(model0, seg=np.where(mapped, seg, -1)))
    if pel_idx.size < 3:
        found = [f"{m.name}→{m.landmark}({m.segment})" for m in mp if m.method != "unmapped"]
        raise InputError(
            f"{data.source or 'markers'}: unknown marker set: only {pel_idx.size} of the "
            f"{M} markers can be placed on the pelvis (need 3, e.g. L/R ASIS + L/R PSIS or "
            f"sacrum, or both hip joint centres); mapped: {found or 'none'}; labels: "
            f"{names[:20]}{' ...' if M > 20 else ''}")

    use = mapped.copy()
    valid_all = _valid_frames(allxyz, seg, use)
    key = np.flatnonzero(valid_all)
    if key.size == 0:
        raise InputError(f"{data.source or 'markers'}: no frame has enough visible markers "
                         f"(≥ 3 on the pelvis and ≥ 30 % of the mapped markers)")
    # key frames: evenly over the trial's valid frames, plus a few of the static trial
    T = xyz.shape[0]
    kt = key[key < T]
    ks = key[key >= T]
    n_static = min(ks.size, max(5, n_key // 4)) if ks.size else 0
    sel = list(kt[np.linspace(0, kt.size - 1, min(n_key, kt.size)).round().astype(int)]) \
        if kt.size else []
    if n_static:
        sel += list(ks[np.linspace(0, ks.size - 1, n_static).round().astype(int)])
    key = np.array(sorted(set(sel)), dtype=np.int64)
    kobs = allxyz[key]

    model = replace(model0, seg=np.where(use, seg, 0), free=observable_dofs(seg[use]))
    cal = _Calib(model, prior_off, np.where(use, w_off, 1.0), prior_len, w_len)
    n_steps = n_alt + 1
    qs = np.zeros((key.size, N_Q))
    prev_yaw: float | None = None

    def key_obs() -> FloatArray:
        o = kobs.copy()
        o[:, ~use] = np.nan
        return o

    # first pass: mapped markers only, cold starts
    ko = key_obs()
    for k in range(key.size):
        qs[k], _ = _fit_cold(ko[k], model, prev_yaw)
        prev_yaw = float(qs[k, 3])
    assigned: dict[int, tuple[int, float]] = {}
    for it in range(n_steps):
        if progress:
            progress("calibrate", it, n_steps)
        model = _shape_step(cal, qs, key_obs())
        cal.model = model
        if it == 0 and not np.all(use):
            # attach unmapped markers to the segment they move with most rigidly
            has = np.zeros(S_IK, dtype=bool)
            has[np.unique(model.seg[use])] = True
            um = np.flatnonzero(~use)
            for jj, (sj, o, spread) in zip(um, _assign_rigid(
                    [names[i] for i in um], kobs[:, um], qs, model, has), strict=True):
                if sj >= 0 and spread < 0.08:
                    seg[jj] = sj
                    prior_off[jj] = o
                    use[jj] = True
                    assigned[int(jj)] = (int(sj), float(spread))
            cal.model = model = replace(model, seg=np.where(use, seg, 0))
            cal.prior_off = prior_off
            cal.w_off = np.where(use, np.where(mapped, w_off, 1e-3), 1.0)
            model = _shape_step(cal, qs, key_obs())
            cal.model = model
        ko = key_obs()
        for k in range(key.size):
            qs[k], _ = solve_frame(ko[k], model, qs[k], reg=reg * 0.1)
    # leaf segments (head, feet, hands) have an unobservable constant rotation (their marker
    # offsets are free): choose it so that the median angle over the reference frames is 0
    ref = key >= T if np.any(key >= T) else np.ones(key.size, dtype=bool)
    model = _regauge(model, qs[ref])
    cal.model = model
    ko = key_obs()
    for k in range(key.size):
        qs[k], _ = solve_frame(ko[k], model, qs[k], reg=reg * 0.1)
    if progress:
        progress("calibrate", n_steps, n_steps)

    # tracking over the trial
    valid = _valid_frames(xyz, seg, use)
    obs_all = xyz.copy()
    obs_all[:, ~use] = np.nan
    q = np.full((T, N_Q), np.nan)
    prev: FloatArray | None = None
    t_track = time.perf_counter()
    for t in range(T):
        if progress:
            progress("track", t, T)
        if not valid[t]:
            prev = None
            continue
        if prev is None:
            yaw_hint = float(qs[int(np.argmin(np.abs(key - t))), 3]) if key.size else None
            qt, _ = _fit_cold(obs_all[t], model, yaw_hint)
            qt, _ = solve_frame(obs_all[t], model, qt, reg=reg)
        else:
            qt, _ = solve_frame(obs_all[t], model, prev, reg=reg)
        q[t] = qt
        prev = qt
    if progress:
        progress("track", T, T)
    track_s = time.perf_counter() - t_track

    X = np.full((T, M, 3), np.nan)
    if valid.any():
        X[valid] = model.markers(q[valid])
    res = np.linalg.norm(X - xyz, axis=2)
    res[:, ~use] = np.nan
    # shape of the tracker's cuboid body from the fitted lengths
    L = {n: float(v) for n, v in zip(LENGTH_NAMES, model.lengths, strict=True)}
    leg = L["thigh"] + L["shin"]
    h_fit = float(height) if height is not None else float(np.clip(
        leg / ((422.2 + 434.0) / 1741.0), 1.0, 2.3))
    observed_len = _observed_lengths(model)
    overrides = {n: v for n, v in L.items() if observed_len[n]}
    fitted_shape = shape_from_height(h_fit, overrides=overrides)
    poses = q[:, :N_DOF].copy()
    extra = np.zeros((T, 6))
    extra[:, :4] = np.nan_to_num(q[:, N_DOF:], nan=0.0)
    extra[~valid] = np.nan
    per_marker = {}
    for j, n in enumerate(names):
        if use[j]:
            v = res[:, j][np.isfinite(res[:, j])]
            per_marker[n] = round(float(np.sqrt(np.mean(v ** 2))) * 1e3, 3) if v.size else None
    allr = res[np.isfinite(res)]
    used_info = {}
    for j, n in enumerate(names):
        m = mp[j]
        if j in assigned:
            how, segname = "rigid", IK_SEGMENTS[assigned[j][0]]
        elif use[j]:
            how, segname = m.method, m.segment
        else:
            how, segname = "unused", ""
        used_info[n] = {"method": how, "segment": segname, "landmark": m.landmark,
                        "offset_m": [round(float(v), 5) for v in model.offset[j]]
                        if use[j] else None}
    report: dict[str, Any] = {
        "source": data.source,
        "static": static.source if static is not None else None,
        "n_frames": T,
        "fps": data.fps,
        "rms_mm": round(float(np.sqrt(np.mean(allr ** 2))) * 1e3, 3) if allr.size else None,
        "per_marker": per_marker,
        "invalid_frames": [int(t) for t in np.flatnonzero(~valid)],
        "markers_used": used_info,
        "segment_lengths_m": {n: round(v, 5) for n, v in L.items()},
        "lengths_observed": {n: bool(v) for n, v in observed_len.items()},
        "height_m": round(h_fit, 4),
        "fixed_dofs": [IK_DOF_NAMES[d] for d in np.flatnonzero(~model.free)],
        "harrington": None if harr is None else {"inter_asis_m": round(harr["pw"], 4),
                                                 "asis_psis_m": round(harr["pd"], 4)},
        "key_frames": int(key.size),
        "seconds": {"total": round(time.perf_counter() - t_start, 3),
                    "track": round(track_s, 3),
                    "per_frame_ms": round(1e3 * track_s / max(1, int(valid.sum())), 3)},
    }
    return IKResult(q, poses, extra, valid, res, model, fitted_shape, data, report)


_LEAF_DOFS = (("head", ("head_flexion", "head_twist")),
              ("foot_l", ("ankle_l_flexion",)), ("foot_r", ("ankle_r_flexion",)),
              ("hand_l", ("wrist_l_flexion",)), ("hand_r", ("wrist_r_flexion",)))


def _regauge(model: IKModel, qs: FloatArray) -> IKModel:
    """Rotate leaf-segment marker offsets so that the median leaf angles of ``qs`` become 0."""
    off = model.offset.copy()
    for segname, dofs in _LEAF_DOFS:
        s = IK_SEG[segname]
        on = model.seg == s
        idx = [IK_DOF_NAMES.index(d) for d in dofs]
        if not np.any(on) or not all(model.free[i] for i in idx):
            continue
        C = np.eye(3)
        for k in range(3):
            d = int(IK_SEG_DOF[s, k])
            if d < 0:
                continue
            ang = float(np.median(qs[:, d])) * float(IK_SEG_SIGN[s, k])
            C = C @ _rot(int(IK_SEG_AXIS[s, k]), np.array([ang]))[0]
        off[on] = off[on] @ C.T
    return replace(model, offset=off)


def _observed_lengths(model: IKModel) -> dict[str, bool]:
    """Whether each length is determined by markers (some marker below that offset)."""
    has = np.zeros(S_IK, dtype=bool)
    has[np.unique(model.seg)] = True
    below = (ANC.astype(np.int64) @ has.astype(np.int64)) > 0
    out = {}
    for n in LENGTH_NAMES:
        segs = np.flatnonzero(np.any(OFFSET_MAP[:, :, _LI[n]] != 0, axis=1))
        out[n] = bool(np.any(below[segs]))
    return out


def solve_poses(obs: FloatArray, model: IKModel, q0: FloatArray | None = None,
                reg: float = 1e-3) -> tuple[FloatArray, FloatArray]:
    """Track IK poses over frames for a fixed model.

    Parameters
    ----------
    obs : ndarray, shape (T, M, 3)
        Markers [m] in ``model.names`` order, NaN = missing.
    model : IKModel
    q0 : ndarray, shape (30,), optional
        Start pose of the first frame (default: a cold start from the pelvis markers).
    reg : float
        Pull towards the previous frame [m/rad].

    Returns
    -------
    q : ndarray, shape (T, 30)
    rms : ndarray, shape (T,)
        RMS marker residual per frame [m].
    """
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim != 3 or obs.shape[1:] != (len(model.names), 3):
        raise ValueError(f"obs must be (T, {len(model.names)}, 3), got {obs.shape}")
    T = obs.shape[0]
    q = np.zeros((T, N_Q))
    rms = np.zeros(T)
    prev = None if q0 is None else np.asarray(q0, dtype=np.float64)
    for t in range(T):
        if prev is None:
            q[t], rms[t] = _fit_cold(obs[t], model)
        else:
            q[t], rms[t] = solve_frame(obs[t], model, prev, reg=reg)
        prev = q[t]
    return q, rms


# ----------------------------------------------------------------------------------- output
def write_ik_outputs(result: IKResult, out_dir: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``poses.csv`` and ``ik.json`` into ``out_dir`` (atomically); returns both paths."""
    from swarmcap.io.calibration import atomic_write_bytes
    from swarmcap.io.poses import write_poses_csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p_csv = out / "poses.csv"
    p_json = out / "ik.json"
    write_poses_csv(p_csv, result.poses, result.extra, _EXTRA_ORDER)
    atomic_write_bytes(p_json, (json.dumps(result.report, indent=2) + "\n").encode("utf-8"))
    return p_csv, p_json
