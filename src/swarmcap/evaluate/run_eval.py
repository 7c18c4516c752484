"""Evaluate a run folder against ground truth (a synthetic capture's truth or mocap markers).

Estimated virtual markers (from the run's ``poses.csv`` and the capture's body shape) are
compared with the reference markers of the same names: on synthetic captures the 39 truth
Plug-in Gait markers that sit on the rendered body's surface (``truth/markers.trc``), or any
TRC/C3D given with ``--truth`` whose marker names match.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from swarmcap.body import joint_positions, virtual_markers
from swarmcap.body.markers import MARKER_GROUPS, MARKER_NAMES
from swarmcap.errors import InputError
from swarmcap.evaluate.metrics import leg_swaps, marker_errors
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.poses import read_poses_csv


def _run_capture(run_dir: Path) -> Any:
    from swarmcap.io.capture import open_capture

    rt = run_dir / "run.toml"
    if not rt.exists():
        raise InputError(f"{run_dir}: not a run folder (no run.toml)")
    doc = tomllib.loads(rt.read_text())
    path = Path(doc.get("capture", {}).get("path", ""))
    if not path.exists():
        raise InputError(f"{rt}: capture folder {path} not found")
    return open_capture(path)


def evaluate_run(run_dir: Path, truth: Path | None = None, json_out: Path | None = None,
                 plots: bool = True) -> dict[str, Any]:
    """Marker errors (eq. 2, 3), groups, per-frame curve, leg swaps; writes evaluation.json.

    Parameters
    ----------
    run_dir : Path
        A folder written by ``swarmcap track``.
    truth : Path, optional
        Reference markers (TRC/C3D, or a capture folder); default the run's capture truth.
    json_out : Path, optional
        Extra copy of the JSON (``evaluate --json FILE``).

    Returns
    -------
    dict
        ``mean_error_mm``, ``sigma_mm``, ``rms_mm``, ``per_marker``, ``groups``,
        ``frame_mean_mm``, ``leg_swaps`` (synthetic truth only), ``frames_over_150mm``.
    """
    run_dir = Path(run_dir)
    frames, poses, _, _ = read_poses_csv(run_dir / "poses.csv")
    cap = _run_capture(run_dir)
    shape = cap.shape
    ok = np.all(np.isfinite(poses), axis=1)
    est = virtual_markers(np.where(ok[:, None], poses, 0.0), shape)
    est[~ok] = np.nan
    truth_poses = None
    if truth is None or (truth.is_dir() and (truth / "truth").exists()):
        from swarmcap.io.capture import open_capture

        src = cap if truth is None else open_capture(truth)
        md = src.truth_markers()
        truth_poses = src.truth_poses()
        if md is None:
            raise InputError(f"{src.root}: the capture has no truth/markers.trc; give --truth "
                             "MARKERS.trc|.c3d")
    else:
        from swarmcap.io.markers import read_markers

        md = read_markers(truth)
    names = [n for n in MARKER_NAMES if n in md.names]
    if not names:
        raise InputError(f"{md.source}: no marker names in common with the 39 Plug-in Gait "
                         f"virtual markers ({', '.join(MARKER_NAMES[:6])}, ...)")
    idx_est = [MARKER_NAMES.index(n) for n in names]
    idx_ref = [list(md.names).index(n) for n in names]
    if frames.max(initial=0) >= md.xyz.shape[0]:
        raise InputError(f"{md.source}: has {md.xyz.shape[0]} frames, the run reaches frame "
                         f"{int(frames.max())}")
    ref = md.xyz[frames][:, idx_ref]
    errs = marker_errors(est[:, idx_est], ref, names)
    res: dict[str, Any] = errs.to_dict()
    groups: dict[str, Any] = {}
    for g, members in MARKER_GROUPS.items():
        sel = [i for i, n in enumerate(names) if n in members]
        if sel:
            sub = marker_errors(est[:, idx_est][:, sel], ref[:, sel], [names[i] for i in sel])
            d = sub.to_dict()
            d.pop("per_marker")
            groups[g] = d
    res["groups"] = groups
    fm = errs.frame_mean_mm
    res["frame_mean_mm"] = [None if not np.isfinite(v) else float(v) for v in fm]
    res["frames"] = [int(f) for f in frames]
    res["frames_over_150mm"] = int(np.sum(fm > 150.0))
    if truth_poses is not None:
        tj = joint_positions(truth_poses[frames], shape)
        ej = joint_positions(np.where(ok[:, None], poses, 0.0), shape)
        res["leg_swaps"] = leg_swaps(ej, tj)
    res["truth"] = str(md.source)
    text = json.dumps(res, indent=2)
    atomic_write_bytes(run_dir / "evaluation.json", text.encode())
    if json_out is not None:
        atomic_write_bytes(Path(json_out), text.encode())
    if plots:
        from swarmcap.report.plots import plot_error_curves, plot_marker_bars

        curves = {}
        for g in ("torso", "pelvis", "leg_l", "leg_r", "arm_l", "arm_r", "head"):
            sel = [i for i, n in enumerate(names) if n in MARKER_GROUPS[g]]
            if sel:
                with np.errstate(all="ignore"):
                    curves[g] = np.nanmean(errs.per_frame[:, sel], axis=1)
        plot_error_curves(curves, run_dir / "plots" / "error_vs_frame.png",
                          fps=float(cap.info.fps))
        plot_marker_bars(list(names), errs.mean_mm, errs.sigma_mm,
                         run_dir / "plots" / "per_marker.png")
    return res
