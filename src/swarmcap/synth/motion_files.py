"""Motions from files: BVH (retargeted), C3D and TRC markers (inverse kinematics).

:func:`load_motion_file` returns a :class:`swarmcap.synth.motion.Motion` at the file's own
frame rate (``swarmcap.synth.motion.motion_from_file`` resamples it), with finite poses on
every frame.  Frames the IK cannot solve (too few markers, see :mod:`swarmcap.ik`) are
handled by :func:`fill_ik_gaps`: cut at the start and end of the trial, interpolated in joint
space across gaps of at most :data:`MAX_GAP_S` inside it (one warning each), and refused
(:class:`~swarmcap.errors.InputError`) across longer gaps.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError

if TYPE_CHECKING:
    from swarmcap.body import BodyShape
    from swarmcap.io.markers import MarkerData
    from swarmcap.synth.motion_record import Motion


def load_motion_file(path: str | os.PathLike[str], *, static: str | os.PathLike[str] | None = None,
                     height: float | None = None, units: str = "auto",
                     up_axis: str | None = None, **ik_kw: Any) -> Motion:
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
        Passed to :func:`swarmcap.ik.fit_markers`.

    Returns
    -------
    Motion
        ``poses (T, 26)``, ``extra (T, 7)`` (ankle/wrist flexion and the trunk's lateral bend
        as the IK fitted them, pass ``lateral_bend=False`` for a trunk that cannot bend
        sideways; spine bend from C7/T8/sacrum markers where present, see
        :func:`spine_bend_from_markers`; neck bend 0, as head flexion carries it), ``fps`` of
        the file, ``shape`` = the cuboid body with the fitted lengths,
        ``markers`` = the recorded markers (c3d/trc) or None (bvh), ``source`` = the path.

    Raises
    ------
    InputError
        Unknown extension, unknown marker set or BVH skeleton, or a gap of unsolvable frames
        longer than :data:`MAX_GAP_S` inside the trial (see :func:`fill_ik_gaps`).
    """
    from swarmcap.synth.motion_record import Motion

    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".bvh":
        from swarmcap.io.bvh import retarget_bvh

        res = retarget_bvh(p, units=units, height=height, **ik_kw)
        poses, extra, _ = fill_ik_gaps(res.poses, res.extra, res.markers.fps, str(p))
        return Motion(poses=poses, extra=extra, fps=res.markers.fps, shape=res.shape,
                      markers=None, source=str(p))
    if ext in (".c3d", ".trc"):
        from swarmcap.ik import fit_markers
        from swarmcap.io.markers import MarkerData, read_markers

        data = read_markers(p, up_axis=up_axis if ext == ".c3d" else None)
        st = read_markers(static) if static is not None else None
        res = fit_markers(data, static=st, height=height, **ik_kw)
        poses, extra = spine_bend_from_markers(data, res.poses, res.extra, res.shape)
        poses, extra, (lo, hi) = fill_ik_gaps(poses, extra, data.fps, str(p))
        if (lo, hi) != (0, data.n_frames - 1):
            data = MarkerData(data.names, data.xyz[lo:hi + 1], data.fps, data.source,
                              data.first_frame + lo)
        return Motion(poses=poses, extra=extra, fps=data.fps, shape=res.shape,
                      markers=data, source=str(p))
    raise InputError(f"{p}: unknown motion file type {ext!r} (expected .bvh, .c3d or .trc)")


MAX_GAP_S = 0.25
"""Longest run of unsolvable IK frames [s] inside a trial that is interpolated (in joint space);
a longer one is refused."""


def _ranges(idx: list[int]) -> str:
    from swarmcap.io.frames import ranges_text

    return ranges_text(idx)


def fill_ik_gaps(poses: np.ndarray, extra: np.ndarray, fps: float, source: str = "",
                 max_gap_s: float = MAX_GAP_S) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Make every frame of an IK motion finite: cut unsolved ends, bridge short inner gaps.

    A frame is unsolved when any of its pose or extra values is NaN (IK found too few
    markers).  Unsolved frames before the first and after the last solved frame are cut (one
    :class:`UserWarning` naming them).  Runs of unsolved frames between solved ones of at most
    ``max_gap_s`` seconds are filled by linear interpolation in joint space between their two
    solved neighbours (``pelvis_yaw`` along the shorter way round; one warning naming them).

    Parameters
    ----------
    poses : ndarray, shape (T, 26)
        [m, rad]; NaN rows = unsolved.
    extra : ndarray, shape (T, 7)
        [rad]; NaN rows = unsolved.
    fps : float
        Frame rate [Hz].
    source : str
        The file, for messages.
    max_gap_s : float
        Longest inner gap that is interpolated [s].

    Returns
    -------
    poses : ndarray, shape (T', 26)
    extra : ndarray, shape (T', 7)
    (first, last) : tuple of int
        The kept frames ``first..last`` (0-based, inclusive) of the input.

    Raises
    ------
    InputError
        No frame was solved, or an inner gap is longer than ``max_gap_s``.
    """
    from swarmcap.body import DOF

    q = np.array(poses, dtype=np.float64)
    e = np.array(extra, dtype=np.float64)
    if q.ndim != 2 or e.ndim != 2 or q.shape[0] != e.shape[0]:
        raise ValueError(f"poses (T, 26) and extra (T, 7) must have the same T, got {q.shape} "
                         f"and {e.shape}")
    T = q.shape[0]
    where = source or "motion"
    ok = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(e), axis=1)
    good = np.flatnonzero(ok)
    if good.size == 0:
        raise InputError(f"{where}: inverse kinematics solved none of the {T} frames (too few "
                         "markers on every frame)")
    lo, hi = int(good[0]), int(good[-1])
    if lo > 0 or hi < T - 1:
        cut = [*range(lo), *range(hi + 1, T)]
        warnings.warn(f"{where}: frames {_ranges(cut)} (0-based, of {T}) have too few markers "
                      f"for inverse kinematics; the motion is cut to frames {lo}-{hi} "
                      f"({hi - lo + 1} frames, {(hi - lo + 1) / fps:.2f} s)", stacklevel=3)
    q, e, ok = q[lo:hi + 1], e[lo:hi + 1], ok[lo:hi + 1]
    bad = np.flatnonzero(~ok)
    if bad.size:
        runs: list[tuple[int, int]] = []
        for i in bad:
            if runs and i == runs[-1][1] + 1:
                runs[-1] = (runs[-1][0], int(i))
            else:
                runs.append((int(i), int(i)))
        long = [(a, b) for a, b in runs if (b - a + 1) / fps > max_gap_s + 1e-9]
        if long:
            a, b = max(long, key=lambda r: r[1] - r[0])
            raise InputError(
                f"{where}: frames {a + lo}-{b + lo} (0-based; {(b - a + 1) / fps:.2f} s) have "
                f"too few markers for inverse kinematics: a gap longer than {max_gap_s:g} s "
                f"cannot be interpolated ({len(long)} such gap{'s' if len(long) > 1 else ''}); "
                "fill the gaps in the marker file or cut the trial")
        yaw = DOF["pelvis_yaw"]
        for a, b in runs:
            w = (np.arange(a, b + 1) - (a - 1))[:, None] / float(b - a + 2)
            for arr in (q, e):
                d = arr[b + 1] - arr[a - 1]
                if arr is q:
                    d[yaw] = math.remainder(float(d[yaw]), 2.0 * math.pi)
                arr[a:b + 1] = arr[a - 1] + w * d
        warnings.warn(f"{where}: frames {_ranges([int(i) + lo for i in bad])} (0-based) have "
                      f"too few markers for inverse kinematics; interpolated in joint space "
                      f"({len(runs)} gap{'s' if len(runs) > 1 else ''} of at most "
                      f"{max(b - a + 1 for a, b in runs) / fps:.2f} s)", stacklevel=3)
    return q, e, (lo, hi)


_C7 = ("C7", "CV7", "C_7")
_MIDBACK = ("T8", "TV8", "T10", "TV10", "T_8", "T_10")
_SACRUM = ("SACR", "V.SACRAL", "V_SACRAL", "SACRUM", "IPS", "S1")
_PSIS = (("LPSI", "RPSI"), ("L_IPS", "R_IPS"), ("L.PSIS", "R.PSIS"), ("LPSIS", "RPSIS"))
# Share of a spine bend b by which the C7 end of the renderer's two-piece torso turns (half of
# b at the lumbar joint, the other half at 45 % of the torso's length): 0.5 + 0.5·0.55.
_BEND_AT_C7 = 0.775


def _find(data: MarkerData, names: tuple[str, ...]) -> NDArray[np.float64] | None:
    upper = {n.upper(): i for i, n in enumerate(data.names)}
    for n in names:
        if n.upper() in upper:
            return data.xyz[:, upper[n.upper()]]
    return None


def spine_bend_from_markers(data: MarkerData, poses: np.ndarray, extra: np.ndarray,
                            shape: BodyShape) -> tuple[np.ndarray, np.ndarray]:
    """The recorded trunk bend, where a marker set has C7, a mid-back (T8/T10) and a sacral
    (or both PSIS) marker.

    The bend is the sagittal angle (in the fitted torso frame, its lateral bend included,
    positive = forward) between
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
    extra : ndarray, shape (T, 7)
    shape : BodyShape

    Returns
    -------
    poses, extra : new arrays (unchanged copies when the markers are missing).
    """
    from swarmcap.body import DOF, SEG, forward_kinematics
    from swarmcap.rotations import axis_rotation
    from swarmcap.synth.motion_record import EXTRA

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
    lat = np.nan_to_num(extra[:, EXTRA["spine_lateral_bend"]], nan=0.0)
    T = T @ axis_rotation(0, -lat)  # the renderer's torso frame (T, 3, 3)
    lower = np.einsum("tji,tj->ti", T, mid - sac)  # in the torso frame
    upper = np.einsum("tji,tj->ti", T, c7 - mid)
    bend = np.arctan2(upper[:, 0], upper[:, 2]) - np.arctan2(lower[:, 0], lower[:, 2])
    bend = np.where(ok & np.isfinite(bend), bend, np.nan)
    if not np.any(np.isfinite(bend)):
        return poses, extra
    bend = np.nan_to_num(bend - np.nanmedian(bend), nan=0.0)
    k = EXTRA["spine_bend"]
    extra[:, k] = np.where(ok, bend, extra[:, k])
    poses[ok, DOF["torso_flexion"]] -= _BEND_AT_C7 * bend[ok]
    return poses, extra
