"""Calibration of a subject's IK body: lengths and marker offsets from key-frame poses."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.skeleton import PELVIS_TRANSLATION
from swarmcap.ik.markersets import IK_SEG, MarkerMap
from swarmcap.ik.model import (
    _LI,
    ANC,
    IK_DOF_NAMES,
    IK_SEG_AXIS,
    IK_SEG_DOF,
    IK_SEG_SIGN,
    LENGTH_NAMES,
    N_LEN,
    OFFSET_MAP,
    S_IK,
    IKModel,
    ik_fk,
)
from swarmcap.rotations import axis_rotation

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass
class _Calib:
    model: IKModel
    prior_off: FloatArray      # (M, 3) nominal offsets
    w_off: FloatArray          # (M,) prior weights [-]
    prior_len: FloatArray      # (9,)
    w_len: FloatArray          # (9,)


def _shape_step(cal: _Calib, qs: FloatArray, obs: FloatArray) -> IKModel:
    """Lengths and marker offsets by linear least squares, given key-frame poses ``qs (K, 31)``."""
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
    rows_b: list[FloatArray] = [(obs[kk, mm] - qs[kk, PELVIS_TRANSLATION]).ravel()]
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


RIGID_DISTANCE_PENALTY = 0.05
"""[m/m] Added to an unmapped marker's rigidity spread per metre of its distance from a
segment's origin, so that of two segments it moves equally rigidly with (the thigh and the
pelvis for a marker near the hip) the nearer one wins (our choice)."""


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
                spread += RIGID_DISTANCE_PENALTY * float(np.linalg.norm(loc.mean(0)))
                if spread < best[2]:
                    best = (int(s), loc.mean(0), spread)
        out.append(best)
    return out


def _harrington(names: Sequence[str], maps: Sequence[MarkerMap], xyz: FloatArray
                ) -> dict[str, Any] | None:
    """Pelvis landmark offsets from the inter-ASIS width (Harrington 2007), or None.

    Harrington et al. (2007, J. Biomech. 40:595-602) regress the hip joint centre on the
    pelvis width ``PW`` (ASIS-ASIS) and depth ``PD`` (mid-ASIS to mid-PSIS) [m]: the hip centre
    lies ``0.24 PD + 9.9 mm`` behind, ``0.30 PW + 10.9 mm`` below and ``0.33 PW + 7.3 mm``
    lateral of the mid-ASIS point; the ASIS/PSIS/sacrum offsets in our pelvis frame (origin
    between the hip centres) follow by inverting that.  Our own fallbacks, used where markers
    are missing: ``PD = 0.6 PW`` without posterior markers, a PSIS half-distance of 45 mm
    without both PSIS; widths outside 0.12-0.45 m or depths outside 0.05-0.35 m are taken as a
    mislabelled set (None).
    """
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


HEAD_MARKER_HEIGHT = 0.97
"""Highest head marker (forehead/back-of-head/vertex) over stature, standing: our rough
estimate (the vertex is at 1.0, the head markers of Plug-in Gait at ~0.95 of stature)."""

PELVIS_MARKER_HEIGHT = (0.531, 0.06)
"""Pelvis markers' mean height = ``a * stature + b`` [m], standing: ``a`` close to the greater
trochanter's 0.530 of stature (Drillis & Contini 1966, in Winter 2009 Fig. 4.1, the source of
:mod:`swarmcap.body.shape`'s breadths), ``b`` the ASIS/PSIS a few cm above it (our estimate)."""


def _estimate_height(xyz: FloatArray, maps: Sequence[MarkerMap]) -> float:
    """Rough stature [m] from marker heights (head top, else pelvis markers), 1.3..2.1 m.

    Only a starting point: :func:`swarmcap.ik.fit.fit_markers` states the stature from the
    fitted leg length afterwards.
    """
    head = [i for i, m in enumerate(maps) if m.segment == "head"]
    pel = [i for i, m in enumerate(maps) if m.segment == "pelvis"]
    h = float("nan")
    if head:
        h = float(np.nanmedian(np.nanmax(xyz[:, head, 2], axis=1))) / HEAD_MARKER_HEIGHT
    elif pel:
        a, b = PELVIS_MARKER_HEIGHT
        h = (float(np.nanmedian(xyz[:, pel, 2])) - b) / a
    if not math.isfinite(h):
        h = 1.75
    return float(np.clip(h, 1.3, 2.1))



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
            C = C @ axis_rotation(int(IK_SEG_AXIS[s, k]), np.array([ang]))[0]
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
