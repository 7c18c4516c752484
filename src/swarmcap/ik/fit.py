"""Inverse kinematics: fit the 26-DOF body (plus ankle and wrist flexion) to marker trajectories.

Model (:mod:`swarmcap.ik.model`)
--------------------------------
The IK body is the tracker's 11-segment chain (:mod:`swarmcap.body.skeleton`, same frames, DOF
order and signs) plus four distal segments: ``foot_l``/``foot_r`` hang from the shins at the
ankle centre ``(0, 0, -shin)`` and turn by ankle flexion, ``hand_l``/``hand_r`` hang from the
forearms at the wrist centre ``(0, 0, -forearm)`` and turn by wrist flexion.  The IK pose vector
``q`` has 31 entries: the 26 tracker DOFs, then ``ankle_l_flexion``, ``ankle_r_flexion``,
``wrist_l_flexion``, ``wrist_r_flexion`` (the first four of ``EXTRA_DOFS``) [rad], each a
rotation ``Ry(-angle)`` of the distal segment: positive ankle flexion is dorsiflexion (toes
up), positive wrist flexion moves the hand towards the palm (forward in the anatomical pose);
then ``spine_lateral_bend``, the trunk's side bend (see :mod:`swarmcap.ik.model`), which
``poses.csv`` of ``swarmcap ik`` carries as its last column.

Segment offsets are linear in 9 lengths (:data:`LENGTH_NAMES`, as in
:func:`swarmcap.body.shape_from_height`).  Every marker is rigid in one IK segment with an
offset in that segment's frame.

Fitting
-------
1. Labels are mapped to landmarks (:mod:`swarmcap.ik.markersets`); nominal offsets come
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.shape import DE_LEVA, BodyShape, shape_from_height
from swarmcap.body.skeleton import DOF, N_DOF
from swarmcap.errors import InputError
from swarmcap.ik.calibration import (
    _assign_rigid,
    _Calib,
    _estimate_height,
    _harrington,
    _observed_lengths,
    _regauge,
    _shape_step,
)
from swarmcap.ik.markersets import (
    IK_SEG,
    IK_SEGMENTS,
    JOINT_LANDMARKS,
    MarkerMap,
    is_keypoint_set,
    map_keypoint,
    map_label,
)
from swarmcap.ik.model import (
    _LI,
    IK_DOF_NAMES,
    LENGTH_NAMES,
    N_LEN,
    N_Q,
    S_IK,
    SPINE_LATERAL,
    IKModel,
    lengths_of,
    observable_dofs,
)
from swarmcap.ik.solve import _fit_cold, _pelvis_points, solve_frame
from swarmcap.io.markers import MarkerData
from swarmcap.synth.motion_record import EXTRA, EXTRA_DOFS, N_EXTRA

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Progress = Callable[[str, int, int], None]



@dataclass(frozen=True)
class IKResult:
    """Result of :func:`fit_markers`.

    Attributes
    ----------
    q : ndarray, shape (T, 31)
        IK poses (26 tracker DOFs, then ankle/wrist flexion) [m, rad]; NaN rows = invalid.
    poses : ndarray, shape (T, 26)
        Tracker DOFs (NaN rows = invalid frames).
    extra : ndarray, shape (T, 7)
        :data:`swarmcap.synth.motion_record.EXTRA_DOFS` [rad]: ankle/wrist flexion where
        markers allow, else 0; spine/neck bend 0; ``spine_lateral_bend`` as fitted (0 when
        not fitted).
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


@dataclass(frozen=True)
class IKWeights:
    """Weights and thresholds of the calibration (engineering choices, not literature values).

    The shape step (:func:`swarmcap.ik.calibration._shape_step`) solves the linear least
    squares problem

    ``Σ_k,m |x_km − obs_km|² + Σ_m w_m² |o_m − o⁰_m|² + Σ_l w_l² (L_l − L⁰_l)²``

    over all marker offsets ``o_m`` and lengths ``L_l`` [m], where the first sum runs over the
    key frames ``k`` in which marker ``m`` is seen.  A prior weight ``w`` [-] therefore makes
    the nominal value count like ``w²`` observations of one key frame: with the default 40 key
    frames a weight of 0.3 (0.09 observations) only decides what the data leave open, a weight
    of 30 (900 observations) pins the value.  The defaults were tuned on the shared marker
    trials (Plug-in Gait, Qualisys, OpenSim gait2354, BTS/Davis) and on synthetic markers.

    Attributes
    ----------
    offset_exact : float
        Offset prior of a marker whose label is a known landmark.
    offset_pattern : float
        Offset prior of a label known only after stripping digits (a less certain guess).
    offset_joint : float
        Offset prior of a joint position named by a motion file (BVH joints, ``"joint"``).
    offset_joint_centre : float
        Offset prior of a landmark that *is* a segment origin (:data:`JOINT_LANDMARKS`, e.g. a
        hip joint centre exported by another solver): its zero offset is a definition.
    offset_rigid : float
        Offset prior of an unmapped marker attached to a segment by rigidity (its prior is its
        own mean local position, so the weight only regularises).
    length : float
        Prior of every length towards the nominal (de Leva) shape.
    hip_width_harrington : float
        Prior of the hip width towards Harrington et al.'s regression (more reliable than the
        stature-scaled value when the ASIS markers are seen).
    calib_reg_factor : float
        Key-frame pose fits use ``reg * calib_reg_factor`` (the shape step, not the previous
        frame, is what keeps them consistent).
    rigid_spread_max : float
        [m] Largest rigidity spread (RMS of an unmapped marker's local positions over the key
        frames, see :func:`swarmcap.ik.calibration._assign_rigid`) for it to be attached.
    """

    offset_exact: float = 0.3
    offset_pattern: float = 0.05
    offset_joint: float = 0.3
    offset_joint_centre: float = 30.0
    offset_rigid: float = 1e-3
    length: float = 1.0
    hip_width_harrington: float = 3.0
    calib_reg_factor: float = 0.1
    rigid_spread_max: float = 0.08

    def offset_weight(self, m: MarkerMap) -> float:
        """Offset prior weight of a mapped marker (0 for an unmapped one)."""
        if m.landmark in JOINT_LANDMARKS:
            return self.offset_joint_centre
        return {"exact": self.offset_exact, "pattern": self.offset_pattern,
                "joint": self.offset_joint}.get(m.method, 0.0)


DEFAULT_WEIGHTS = IKWeights()

NOMINAL_HEIGHT = 1.75
"""[m] Stature of the nominal shape used to map labels before the stature is estimated."""


def _valid_frames(xyz: FloatArray, seg: IntArray, use: NDArray[np.bool_]) -> NDArray[np.bool_]:
    vis = np.all(np.isfinite(xyz), axis=2) & use[None, :]
    pel = use & (seg == IK_SEG["pelvis"])
    need_pel = min(3, int(pel.sum()))
    n_used = int(use.sum())
    return (vis[:, pel].sum(1) >= need_pel) & (vis.sum(1) >= max(4, math.ceil(0.3 * n_used)))


def _merge_static(data: MarkerData, static: MarkerData | None
                  ) -> tuple[list[str], FloatArray, FloatArray]:
    """Marker names of ``data ∪ static``, the trial ``(T, M, 3)`` and static ``(Ts, M, 3)`` [m].

    Markers missing from one of the two trials are NaN there.
    """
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
    return names, xyz, sxyz


def _map_markers(names: Sequence[str], allxyz: FloatArray, height: float | None,
                 shape: BodyShape | None, maps: Sequence[MarkerMap] | None
                 ) -> tuple[list[MarkerMap], BodyShape]:
    """Label maps and the nominal shape (stature given, or estimated from the markers)."""
    M = len(names)
    H0 = float(height) if height is not None else None
    nominal_h = H0 if H0 is not None else NOMINAL_HEIGHT
    nominal = shape if shape is not None else shape_from_height(nominal_h)
    keypoints = maps is None and is_keypoint_set(names)
    mapper = map_keypoint if keypoints else map_label
    mp = list(maps) if maps is not None else [mapper(n, nominal) for n in names]
    if len(mp) != M:
        raise ValueError(f"maps must have {M} entries, got {len(mp)}")
    if H0 is None and shape is None:
        H0 = _estimate_height(allxyz, mp)
        nominal = shape_from_height(H0)
        mp = [mapper(n, nominal) if keypoints or m.method in ("exact", "pattern") else m
              for n, m in zip(names, mp, strict=True)]
    return mp, nominal


@dataclass
class _Priors:
    """Nominal values and weights of the calibration (see :class:`IKWeights`)."""

    seg: IntArray              # (M,) IK segment of each mapped marker, -1 = unmapped
    offset: FloatArray         # (M, 3) nominal offsets [m]
    w_off: FloatArray          # (M,)
    lengths: FloatArray        # (9,) nominal lengths [m]
    w_len: FloatArray          # (9,)
    harrington: dict[str, Any] | None


def _priors(names: Sequence[str], mp: Sequence[MarkerMap], allxyz: FloatArray,
            nominal: BodyShape, weights: IKWeights, anatomical: bool) -> _Priors:
    """Segments, nominal offsets/lengths and their weights; Harrington's pelvis if asked."""
    M = len(names)
    seg = np.array([IK_SEG[m.segment] if m.segment else -1 for m in mp], dtype=np.int64)
    prior_off = np.array([m.offset if m.segment else np.zeros(3) for m in mp]).reshape(M, 3)
    w_off = np.array([weights.offset_weight(m) for m in mp])
    prior_len = lengths_of(nominal)
    w_len = np.full(N_LEN, weights.length)
    harr = _harrington(names, mp, allxyz) if anatomical else None
    if harr is not None:
        for i, o in harr["offsets"].items():
            prior_off[i] = o
        prior_len[_LI["hip_width"]] = harr["hip_width"]
        w_len[_LI["hip_width"]] = weights.hip_width_harrington
    return _Priors(seg, prior_off, w_off, prior_len, w_len, harr)


def _check_pelvis(model0: IKModel, mapped: NDArray[np.bool_], mp: Sequence[MarkerMap],
                  names: Sequence[str], source: str | None) -> None:
    """Raise InputError unless ≥ 3 mapped markers are rigid with the pelvis."""
    M = len(names)
    pel_idx, _ = _pelvis_points(replace(model0, seg=np.where(mapped, model0.seg, -1)))
    if pel_idx.size < 3:
        found = [f"{m.name}→{m.landmark}({m.segment})" for m in mp if m.method != "unmapped"]
        raise InputError(
            f"{source or 'markers'}: unknown marker set: only {pel_idx.size} of the "
            f"{M} markers can be placed on the pelvis (need 3, e.g. L/R ASIS + L/R PSIS or "
            f"sacrum, or both hip joint centres); mapped: {found or 'none'}; labels: "
            f"{list(names)[:20]}{' ...' if M > 20 else ''}")


def _key_frames(valid_all: NDArray[np.bool_], T: int, n_key: int, source: str | None
                ) -> IntArray:
    """Calibration frames: up to ``n_key`` evenly over the trial's valid frames, plus a few
    (a quarter, at least 5) of the static trial (rows ``T...`` of ``valid_all``)."""
    key = np.flatnonzero(valid_all)
    if key.size == 0:
        raise InputError(f"{source or 'markers'}: no frame has enough visible markers "
                         f"(≥ 3 on the pelvis and ≥ 30 % of the mapped markers)")
    kt = key[key < T]
    ks = key[key >= T]
    n_static = min(ks.size, max(5, n_key // 4)) if ks.size else 0
    sel = list(kt[np.linspace(0, kt.size - 1, min(n_key, kt.size)).round().astype(int)]) \
        if kt.size else []
    if n_static:
        sel += list(ks[np.linspace(0, ks.size - 1, n_static).round().astype(int)])
    return np.array(sorted(set(sel)), dtype=np.int64)


@dataclass
class _Calibrated:
    model: IKModel
    qs: FloatArray                          # (K, 31) key-frame poses
    use: NDArray[np.bool_]                  # (M,) markers used (mapped or attached)
    seg: IntArray                           # (M,) their segments
    assigned: dict[int, tuple[int, float]]  # attached marker → (segment, spread [m])


def _calibrate(names: Sequence[str], kobs: FloatArray, key: IntArray, T: int, pri: _Priors,
               mapped: NDArray[np.bool_], model0: IKModel, n_alt: int, reg: float,
               weights: IKWeights, progress: Progress | None,
               lateral_bend: bool = True) -> _Calibrated:
    """Alternate key-frame pose fits and shape steps; attach unmapped markers; regauge."""
    seg = pri.seg.copy()
    prior_off = pri.offset.copy()
    use = mapped.copy()
    free = observable_dofs(seg[use])
    if not lateral_bend:
        free[SPINE_LATERAL] = False
    model = replace(model0, seg=np.where(use, seg, 0), free=free)
    cal = _Calib(model, prior_off, np.where(use, pri.w_off, 1.0), pri.lengths, pri.w_len)
    n_steps = n_alt + 1
    qs = np.zeros((key.size, N_Q))
    reg_key = reg * weights.calib_reg_factor
    prev_yaw: float | None = None

    def key_obs() -> FloatArray:
        o = kobs.copy()
        o[:, ~use] = np.nan
        return o

    # first pass: mapped markers only, cold starts
    ko = key_obs()
    for k in range(key.size):
        qs[k], _ = _fit_cold(ko[k], model, prev_yaw)
        prev_yaw = float(qs[k, DOF["pelvis_yaw"]])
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
                    [names[int(i)] for i in um], kobs[:, um], qs, model, has), strict=True):
                if sj >= 0 and spread < weights.rigid_spread_max:
                    seg[jj] = sj
                    prior_off[jj] = o
                    use[jj] = True
                    assigned[int(jj)] = (int(sj), float(spread))
            cal.model = model = replace(model, seg=np.where(use, seg, 0))
            cal.prior_off = prior_off
            cal.w_off = np.where(use, np.where(mapped, pri.w_off, weights.offset_rigid), 1.0)
            model = _shape_step(cal, qs, key_obs())
            cal.model = model
        ko = key_obs()
        for k in range(key.size):
            qs[k], _ = solve_frame(ko[k], model, qs[k], reg=reg_key)
    # leaf segments (head, feet, hands) have an unobservable constant rotation (their marker
    # offsets are free): choose it so that the median angle over the reference frames is 0
    ref = key >= T if np.any(key >= T) else np.ones(key.size, dtype=bool)
    model = _regauge(model, qs[ref])
    cal.model = model
    ko = key_obs()
    for k in range(key.size):
        qs[k], _ = solve_frame(ko[k], model, qs[k], reg=reg_key)
    if progress:
        progress("calibrate", n_steps, n_steps)
    return _Calibrated(model, qs, use, seg, assigned)


def _track(xyz: FloatArray, cb: _Calibrated, key: IntArray, reg: float,
           progress: Progress | None) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Poses ``(T, 31)`` (NaN rows = invalid) and validity ``(T,)`` over the trial: each
    frame warm-started from the previous valid one, cold after a gap."""
    model, use = cb.model, cb.use
    T = xyz.shape[0]
    valid = _valid_frames(xyz, cb.seg, use)
    obs_all = xyz.copy()
    obs_all[:, ~use] = np.nan
    q = np.full((T, N_Q), np.nan)
    prev: FloatArray | None = None
    for t in range(T):
        if progress:
            progress("track", t, T)
        if not valid[t]:
            prev = None
            continue
        if prev is None:
            near = int(np.argmin(np.abs(key - t))) if key.size else -1
            yaw_hint = float(cb.qs[near, DOF["pelvis_yaw"]]) if key.size else None
            qt, _ = _fit_cold(obs_all[t], model, yaw_hint)
            qt, _ = solve_frame(obs_all[t], model, qt, reg=reg)
        else:
            qt, _ = solve_frame(obs_all[t], model, prev, reg=reg)
        q[t] = qt
        prev = qt
    if progress:
        progress("track", T, T)
    return q, valid


def _leg_stature_ratio() -> float:
    """(thigh + shank) / stature of de Leva (1996), male (:data:`swarmcap.body.shape.DE_LEVA`)."""
    t = DE_LEVA["male"]
    return (t["thigh"] + t["shank"]) / t["stature"]


def _fitted_shape(model: IKModel, height: float | None) -> tuple[BodyShape, float,
                                                                   dict[str, bool]]:
    """The tracker's cuboid body with the fitted lengths that markers determine.

    Stature: as given, else the fitted leg length over de Leva's leg/stature ratio
    (clipped to 1.0..2.3 m).
    """
    L = {n: float(v) for n, v in zip(LENGTH_NAMES, model.lengths, strict=True)}
    leg = L["thigh"] + L["shin"]
    h_fit = float(height) if height is not None else float(np.clip(
        leg / _leg_stature_ratio(), 1.0, 2.3))
    observed_len = _observed_lengths(model)
    overrides = {n: v for n, v in L.items() if observed_len[n]}
    return shape_from_height(h_fit, overrides=overrides), h_fit, observed_len


def _report(data: MarkerData, static: MarkerData | None, names: Sequence[str],
            mp: Sequence[MarkerMap], cb: _Calibrated, res: FloatArray,
            valid: NDArray[np.bool_], h_fit: float, observed_len: dict[str, bool],
            harr: dict[str, Any] | None, key: IntArray) -> dict[str, Any]:
    """The contents of ``ik.json`` (timings added by the caller)."""
    model, use, assigned = cb.model, cb.use, cb.assigned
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
    L = {n: float(v) for n, v in zip(LENGTH_NAMES, model.lengths, strict=True)}
    return {
        "source": data.source,
        "static": static.source if static is not None else None,
        "n_frames": int(valid.size),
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
    }


def fit_markers(data: MarkerData, static: MarkerData | None = None, height: float | None = None,
                maps: Sequence[MarkerMap] | None = None, n_key: int = 40, n_alt: int = 8,
                reg: float = 1e-3, progress: Progress | None = None,
                shape: BodyShape | None = None, anatomical_priors: bool = True,
                weights: IKWeights = DEFAULT_WEIGHTS, lateral_bend: bool = True) -> IKResult:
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
    weights : IKWeights
        Prior weights and thresholds of the calibration.
    lateral_bend : bool
        Fit the trunk's lateral bend (``spine_lateral_bend``, ``q[:, 30]``) where trunk markers
        see it (default); False keeps it at 0, the best fit of the tracker's 26-DOF body alone
        (what a synthetic capture renders).

    Returns
    -------
    IKResult

    Raises
    ------
    InputError
        If fewer than 3 markers can be placed on the pelvis (or its hip centres) from their
        names, i.e. an unknown marker set; a ``static`` trial of another marker set or subject
        (:func:`swarmcap.ik.static.check_static_trial`).
    """
    t_start = time.perf_counter()
    names, xyz, sxyz = _merge_static(data, static)
    allxyz = np.concatenate([xyz, sxyz], axis=0)
    M = len(names)
    T = xyz.shape[0]
    mp, nominal = _map_markers(names, allxyz, height, shape, maps)
    mapped = np.array([m.method != "unmapped" for m in mp])
    pri = _priors(names, mp, allxyz, nominal, weights, anatomical_priors)
    if static is not None:
        from swarmcap.ik.static import check_static_trial

        check_static_trial(data, static, np.where(mapped, pri.seg, -1))
    model0 = IKModel(pri.lengths.copy(), tuple(names), pri.seg, pri.offset.copy())
    _check_pelvis(model0, mapped, mp, names, data.source)
    key = _key_frames(_valid_frames(allxyz, pri.seg, mapped), T, n_key, data.source)
    cb = _calibrate(names, allxyz[key], key, T, pri, mapped, model0, n_alt, reg, weights,
                    progress, lateral_bend)

    t_track = time.perf_counter()
    q, valid = _track(xyz, cb, key, reg, progress)
    track_s = time.perf_counter() - t_track

    model = cb.model
    X = np.full((T, M, 3), np.nan)
    if valid.any():
        X[valid] = model.markers(q[valid])
    res = np.linalg.norm(X - xyz, axis=2)
    res[:, ~cb.use] = np.nan
    fitted_shape, h_fit, observed_len = _fitted_shape(model, height)
    poses = q[:, :N_DOF].copy()
    extra = np.zeros((T, N_EXTRA))
    extra[:, :4] = np.nan_to_num(q[:, N_DOF:N_DOF + 4], nan=0.0)  # ankles, wrists
    extra[:, EXTRA["spine_lateral_bend"]] = np.nan_to_num(q[:, SPINE_LATERAL], nan=0.0)
    extra[~valid] = np.nan
    report = _report(data, static, names, mp, cb, res, valid, h_fit, observed_len,
                     pri.harrington, key)
    report["seconds"] = {"total": round(time.perf_counter() - t_start, 3),
                         "track": round(track_s, 3),
                         "per_frame_ms": round(1e3 * track_s / max(1, int(valid.sum())), 3)}
    return IKResult(q, poses, extra, valid, res, model, fitted_shape, data, report)


def write_ik_outputs(result: IKResult, out_dir: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``poses.csv`` and ``ik.json`` into ``out_dir`` (atomically); returns both paths."""
    from swarmcap.io.calibration import atomic_write_bytes
    from swarmcap.io.poses import write_poses_csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p_csv = out / "poses.csv"
    p_json = out / "ik.json"
    write_poses_csv(p_csv, result.poses, result.extra, EXTRA_DOFS)
    atomic_write_bytes(p_json, (json.dumps(result.report, indent=2) + "\n").encode("utf-8"))
    return p_csv, p_json
