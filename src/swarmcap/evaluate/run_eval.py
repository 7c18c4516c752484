"""Evaluate a run folder against ground truth (a synthetic capture's truth or mocap markers).

Estimated virtual markers (from the run's ``poses.csv`` and the capture's body shape) are
compared with the reference markers of the same names: on synthetic captures the 39 truth
Plug-in Gait markers that sit on the rendered body's surface (``truth/markers.trc``), or any
TRC/C3D given with ``--truth`` whose marker names match.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from swarmcap.body import joint_positions, virtual_markers
from swarmcap.body.markers import MARKER_GROUPS, MARKER_NAMES
from swarmcap.errors import InputError
from swarmcap.evaluate.metrics import leg_swaps, marker_errors
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.poses import read_poses_csv
from swarmcap.io.runfiles import json_text, read_toml_file


def run_shape(run_dir: Path, capture: Any) -> Any:
    """The body a run tracked with: ``run.toml``'s ``[body]`` (stature and shape overrides,
    e.g. estimated from the footage) when present, else the capture's."""
    from swarmcap.body import shape_from_height

    rt = Path(run_dir) / "run.toml"
    body = read_toml_file(rt, "run.toml").get("body") if rt.is_file() else None
    if not isinstance(body, dict) or "height" not in body:
        return capture.shape
    try:
        return shape_from_height(float(body["height"]), body.get("mass"),
                                 str(body.get("sex", "male")),
                                 {str(k): float(v) for k, v in
                                  dict(body.get("overrides", {})).items()})
    except (TypeError, ValueError) as exc:
        raise InputError(f"{rt}: [body]: {exc}") from None


def _run_capture(run_dir: Path) -> Any:
    from swarmcap.io.capture import open_capture

    rt = run_dir / "run.toml"
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    if not rt.exists():
        raise InputError(f"{run_dir}: not a run folder, or an unfinished run (no run.toml)")
    doc = read_toml_file(rt, "run.toml")
    cap = doc.get("capture")
    path = cap.get("path") if isinstance(cap, dict) else None
    if not isinstance(path, str) or not path:
        raise InputError(f"{rt}: field capture.path missing (expected the capture folder)")
    if not Path(path).exists():
        raise InputError(f"{rt}: capture folder {path} not found")
    capture = open_capture(path)
    refined = run_dir / "calibration.toml"
    rec = doc.get("cameras_refined")
    if isinstance(rec, dict) and rec.get("used_by_result", True) and refined.is_file():
        # the calibration the tracker refined (``--refine-cameras``), when the kept pass was
        # tracked with it
        from swarmcap.io.calibration import read_toml
        from swarmcap.track.camera_refine import RigCapture

        rig = read_toml(refined)
        if rig.names != capture.rig.names:
            raise InputError(f"{refined}: cameras {', '.join(rig.names)}, the capture has "
                             f"{', '.join(capture.rig.names)}")
        return RigCapture(capture, rig)
    return capture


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
    with warnings.catch_warnings():  # all-NaN markers are handled (null in the JSON)
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
        warnings.filterwarnings("ignore", "Degrees of freedom", RuntimeWarning)
        warnings.filterwarnings("ignore", "All-NaN slice", RuntimeWarning)
        return _evaluate_run(Path(run_dir), truth, json_out, plots)


def _evaluate_run(run_dir: Path, truth: Path | None, json_out: Path | None,
                  plots: bool) -> dict[str, Any]:
    if json_out is not None:
        from swarmcap.io.outdir import check_writable

        check_writable(json_out, folder=False, what="--json")
    cap = _run_capture(run_dir)
    from swarmcap.io.text import given

    if not given(run_dir / "poses.csv"):  # what is there is read (and a pipe refused)
        raise InputError(f"{run_dir / 'poses.csv'}: missing (the run folder is incomplete)")
    frames, poses, _, _ = read_poses_csv(run_dir / "poses.csv")
    shape = run_shape(run_dir, cap)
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
    elif truth.is_dir():
        raise InputError(f"--truth {truth}: a folder without truth/ (give a marker file "
                         ".trc|.c3d, or a capture folder with truth/markers.trc)")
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
    if not np.any(np.isfinite(ref)):
        raise InputError(f"{md.source}: no valid marker position in the run's frames "
                         f"{int(frames.min())}..{int(frames.max())} (all missing/NaN)")
    if not np.any(ok):
        raise InputError(f"{run_dir / 'poses.csv'}: no valid pose (all NaN)")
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
    text = json_text(res)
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
