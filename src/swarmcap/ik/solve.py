"""Fitting one frame: the marker Jacobian, the bounded least-squares pose fit, cold starts."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy.optimize import least_squares

from swarmcap.body.kinematics import fk_pose_into
from swarmcap.body.skeleton import (
    DOF,
    N_DOF,
    PELVIS_DOFS,
    PELVIS_ROTATION,
    PELVIS_TRANSLATION,
)
from swarmcap.ik.markersets import IK_SEG
from swarmcap.ik.model import (
    ANC,
    DOF_SEGMENT,
    IK_LOWER,
    IK_PARENTS,
    IK_SEG_AXIS,
    IK_SEG_DOF,
    IK_SEG_SIGN,
    IK_UPPER,
    N_Q,
    OFFSET_MAP,
    IKModel,
    dof_axes_into,
)
from swarmcap.rotations import ypr_from_matrix

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@njit(cache=True)
def _markers_jac_nb(q: FloatArray, off: FloatArray, parents: IntArray, seg_dof: IntArray,
                    seg_axis: IntArray, seg_sign: FloatArray, dof_seg: IntArray,
                    anc: NDArray[np.bool_], mseg: IntArray, moff: FloatArray, want_jac: bool,
                    X: FloatArray, J: FloatArray) -> None:
    """Markers ``X (M, 3)`` and, if asked, ``J (M, 3, 31)`` = dX/dq of one IK pose (numba)."""
    S = off.shape[0]
    R = np.zeros((S, 3, 3))
    pos = np.zeros((S, 3))
    axes = np.zeros((q.shape[0], 3))
    fk_pose_into(q, off, parents, seg_dof, seg_axis, seg_sign, R, pos)
    if want_jac:
        dof_axes_into(q, R, parents, seg_dof, seg_axis, seg_sign, axes)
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
    q0 : ndarray, shape (31,)
        Start pose (also the value of DOFs that are not fitted).
    q_ref : ndarray, shape (31,), optional
        Pose the fitted angles are weakly pulled towards (default ``q0``).
    reg : float
        Weight of that pull [m/rad] (1e-3: a 1° change costs 0.017 mm of residual).
    max_nfev : int
        Iteration limit of the trust-region solver.
    free : ndarray of bool, shape (31,), optional
        DOFs to fit (default ``model.free``).

    Returns
    -------
    q : ndarray, shape (31,)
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


def _kabsch(local: FloatArray, world: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rotation R and translation t with ``world ≈ R @ local + t`` (≥ 3 points)."""
    cl, cw = local.mean(0), world.mean(0)
    H = (local - cl).T @ (world - cw)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(Vt.T @ U.T)))])
    R = Vt.T @ D @ U.T
    return R, cw - R @ cl


def _pelvis_points(model: IKModel) -> tuple[IntArray, FloatArray]:
    """Markers rigid with the pelvis (its markers, hip centres), pelvis-frame offsets; with
    fewer than 3 of those, the torso's markers as they sit at zero torso flexion and twist."""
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
    if len(idx) < 3:
        # only the hip centres (triangulated keypoints): the torso's markers at zero torso
        # flexion and twist (a start for the pelvis; the fit frees the torso after it)
        t = IK_SEG["torso"]
        for m in range(len(model.names)):
            if int(model.seg[m]) == t:
                idx.append(m)
                loc.append(off[t] + model.offset[m])
    return np.array(idx, dtype=np.int64), np.array(loc).reshape(-1, 3)


def initial_pose(obs: FloatArray, model: IKModel, yaw_hint: float | None = None) -> FloatArray:
    """Start pose ``(31,)``: pelvis from a rigid fit of the pelvis points, every joint at 0.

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
        q[PELVIS_TRANSLATION] = np.nanmean(obs[vis], axis=0)
        z = DOF["pelvis_tz"]
        q[z] = float(np.clip(q[z], IK_LOWER[z] + 0.01, IK_UPPER[z] - 0.01))
        return q
    R, t = _kabsch(loc[ok], obs[idx][ok])
    yaw, pitch, roll = ypr_from_matrix(R)
    if yaw_hint is not None:
        yaw += 2 * np.pi * round((yaw_hint - yaw) / (2 * np.pi))
    q[PELVIS_TRANSLATION] = t
    q[PELVIS_ROTATION] = (yaw, pitch, roll)
    q[:N_DOF] = np.clip(q[:N_DOF], IK_LOWER[:N_DOF] + 1e-6, IK_UPPER[:N_DOF] - 1e-6)
    return q


def _fit_cold(obs: FloatArray, model: IKModel, yaw_hint: float | None = None
              ) -> tuple[FloatArray, float]:
    """Fit a frame without a previous pose: pelvis first, then everything."""
    q0 = initial_pose(obs, model, yaw_hint)
    pel = np.zeros(N_Q, dtype=bool)
    pel[PELVIS_DOFS] = True
    q1, _ = solve_frame(obs, model, q0, reg=1e-3, free=pel & model.free)
    return solve_frame(obs, model, q1, reg=1e-3, max_nfev=100)
