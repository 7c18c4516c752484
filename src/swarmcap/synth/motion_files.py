"""Motions from files: BVH (retargeted), C3D and TRC markers (inverse kinematics).

:func:`load_motion_file` returns a :class:`swarmcap.synth.motion.Motion` at the file's own
frame rate (``swarmcap.synth.motion.motion_from_file`` resamples it).  Invalid IK frames
(too few markers) are NaN rows in ``poses``/``extra``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from swarmcap.errors import InputError


def load_motion_file(path: str | os.PathLike[str], *, static: str | os.PathLike[str] | None = None,
                     height: float | None = None, units: str = "auto",
                     up_axis: str | None = None, **ik_kw: Any) -> Any:
    """Load a motion from a ``.bvh``, ``.c3d`` or ``.trc`` file.

    Parameters
    ----------
    path : path-like
    static : path-like, optional
        Static trial (.c3d/.trc) for the marker-based calibration.
    height : float, optional
        Subject stature [m] (default: estimated).
    units : str
        BVH length unit (``"auto"``, ``"in"``, ``"cm"``, ``"mm"``, ``"m"``).
    up_axis : {"x", "y", "z"}, optional
        C3D lab up axis (default: from the file, else Z).
    **ik_kw
        Passed to :func:`swarmcap.synth.ik.fit_markers`.

    Returns
    -------
    Motion
        ``poses (T, 26)``, ``extra (T, 6)`` (ankle/wrist flexion from the data; spine bend
        from C7/T8/sacrum markers where present, see :func:`spine_bend_from_markers`; neck
        bend 0, as head flexion carries it), ``fps`` of the file, ``shape`` = the cuboid body
        with the fitted lengths,
        ``markers`` = the recorded markers (c3d/trc) or None (bvh), ``source`` = the path.

    Raises
    ------
    InputError
        Unknown extension, unknown marker set or BVH skeleton.
    """
    from swarmcap.synth.motion import Motion  # owned by the synth engineer

    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".bvh":
        from swarmcap.io.bvh import retarget_bvh

        res = retarget_bvh(p, units=units, height=height, **ik_kw)
        return Motion(poses=res.poses, extra=res.extra, fps=res.markers.fps, shape=res.shape,
                      markers=None, source=str(p))
    if ext in (".c3d", ".trc"):
        from swarmcap.io.markers import read_markers
        from swarmcap.synth.ik import fit_markers

        kw: dict[str, Any] = {"up_axis": up_axis} if ext == ".c3d" else {}
        data = read_markers(p, **kw)
        st = read_markers(static) if static is not None else None
        res = fit_markers(data, static=st, height=height, **ik_kw)
        poses, extra = spine_bend_from_markers(data, res.poses, res.extra, res.shape)
        return Motion(poses=poses, extra=extra, fps=data.fps, shape=res.shape,
                      markers=data, source=str(p))
    raise InputError(f"{p}: unknown motion file type {ext!r} (expected .bvh, .c3d or .trc)")


_C7 = ("C7", "CV7", "C_7")
_MIDBACK = ("T8", "TV8", "T10", "TV10", "T_8", "T_10")
_SACRUM = ("SACR", "V.SACRAL", "V_SACRAL", "SACRUM", "IPS", "S1")
_PSIS = (("LPSI", "RPSI"), ("L_IPS", "R_IPS"), ("L.PSIS", "R.PSIS"), ("LPSIS", "RPSIS"))
# Share of a spine bend b by which the C7 end of the renderer's two-piece torso turns (half of
# b at the lumbar joint, the other half at 45 % of the torso's length): 0.5 + 0.5·0.55.
_BEND_AT_C7 = 0.775


def _find(data: Any, names: tuple[str, ...]) -> Any:
    upper = {n.upper(): i for i, n in enumerate(data.names)}
    for n in names:
        if n.upper() in upper:
            return data.xyz[:, upper[n.upper()]]
    return None


def spine_bend_from_markers(data: Any, poses: np.ndarray, extra: np.ndarray,
                            shape: Any) -> tuple[np.ndarray, np.ndarray]:
    """The recorded trunk bend, where a marker set has C7, a mid-back (T8/T10) and a sacral
    (or both PSIS) marker.

    The bend is the sagittal angle (in the fitted torso frame, positive = forward) between
    sacrum → mid-back and mid-back → C7, minus its median over the trial (the markers' static
    offsets).  It goes to ``extra[:, spine_bend]``; the fitted ``torso_flexion`` is reduced by
    the share of the bend that turns the renderer's C7 (:data:`_BEND_AT_C7`), so the rendered
    C7 stays where the IK put it.  Neck bend stays 0: it pivots at C7 exactly like the tracker's
    ``head_flexion``, which the IK already fits from the head markers.

    Parameters
    ----------
    data : MarkerData
        Recorded markers (T, M, 3), world Z-up [m].
    poses : ndarray, shape (T, 26)
    extra : ndarray, shape (T, 6)
    shape : BodyShape

    Returns
    -------
    poses, extra : new arrays (unchanged copies when the markers are missing).
    """
    from swarmcap.body import DOF, SEG, forward_kinematics
    from swarmcap.synth.surface import EXTRA_DOFS

    poses, extra = poses.copy(), extra.copy()
    c7, mid = _find(data, _C7), _find(data, _MIDBACK)
    sac = _find(data, _SACRUM)
    if sac is None:
        for lname, rname in _PSIS:
            lp, rp = _find(data, (lname,)), _find(data, (rname,))
            if lp is not None and rp is not None:
                sac = 0.5 * (lp + rp)
                break
    if c7 is None or mid is None or sac is None:
        return poses, extra
    ok = np.all(np.isfinite(poses), axis=1)
    T = forward_kinematics(np.where(ok[:, None], poses, 0.0), shape)[:, SEG["torso"], :3, :3]
    lower = np.einsum("tji,tj->ti", T, mid - sac)  # in the torso frame
    upper = np.einsum("tji,tj->ti", T, c7 - mid)
    bend = np.arctan2(upper[:, 0], upper[:, 2]) - np.arctan2(lower[:, 0], lower[:, 2])
    bend = np.where(ok & np.isfinite(bend), bend, np.nan)
    if not np.any(np.isfinite(bend)):
        return poses, extra
    bend = np.nan_to_num(bend - np.nanmedian(bend), nan=0.0)
    k = EXTRA_DOFS.index("spine_bend")
    extra[:, k] = np.where(ok, bend, extra[:, k])
    poses[ok, DOF["torso_flexion"]] -= _BEND_AT_C7 * bend[ok]
    return poses, extra
