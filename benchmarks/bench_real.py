"""Real footage, tracked as users run ``swarmcap track``, against what others made of it.

Run as ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_real.py --out bench/real.json
[--seeds 0 1 2] [--work DIR] [--quick] [--resume]``.

Sections (each skipped, with the reason in the JSON, when its data are absent):

- ``pose2sim``: a Pose2Sim session made of ``pose2sim_demo/calibration/Calib_qualisys.toml``
  and ``balancing_trial/videos/`` exactly as Pose2Sim lays them out (``Session/calibration/``,
  ``Session/balancing_trial/videos/cam01.mp4`` …, the calibration naming them ``cam_01`` …),
  tracked by the installed ``swarmcap track Session/balancing_trial`` with its defaults (GLPSO
  300×20, no initial pose, no clean plate) per seed, then ``swarmcap evaluate --reference``
  (Pose2Sim's triangulation) and ``--reference-2d`` (the OpenPose BODY_25B detections,
  confidence > 0.3).  Also: Pose2Sim's own 2D figures (its triangulation projected through
  the same calibration), the share of the OpenPose keypoints inside the masks the tracker
  itself used (``--save-masks``; nothing of Pose2Sim's 3D involved), the body the tracker
  estimated against the medians of Pose2Sim's hip–knee, knee–ankle, shoulder–elbow and
  elbow–wrist distances.
- ``tpose``: the session's static T-pose trial (11 frames of a person standing still: no
  background can come from its own footage), tracked as it is when the person segmenter is
  installed (``pip install 'swarmcap[segment]'``), else with the balancing run's rebuilt plates
  as clean plates (``--background-from``).

Which foreground a run used (the segmenter, background passes) is in each seed's
``foreground``; run it once in each environment (``--out bench/real_segment.json`` with the
segmenter) to compare.  Without the segmenter the passes refine the calibration from the
silhouettes (``swarmcap track``'s default): the 2D figures and ``silhouette_shift`` are then
through the refined calibration, and each seed records the shifts (``cameras_refined``);
``--track-arg=--no-refine-cameras`` (``--out bench/real_norefine.json --sections pose2sim``)
tracks with the calibration as it is.
- ``parsec``: PARSEC bodytrack sequenceB_2
  (:func:`swarmcap.evaluate.parsec_compare.parsec_benchmark`).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import SHARED, machine, write_json  # noqa: E402

P2S = SHARED / "pose2sim_demo"
TRC = P2S / "balancing_trial" / "pose3d_pose2sim_triangulated" / \
    "S00_P00_T01_BalancingTrial_0-100.trc"
OPENPOSE = P2S / "balancing_trial" / "pose2d_openpose_body25b"
REFERENCE_OFFSET = 1
"""The videos' frame of Pose2Sim's frame 0 (its OpenPose JSON ``cam0N.0000.json`` and its TRC's
``Frame# 1``): ``PROVENANCE.md`` says 0, but the detections are one frame out of step with the
videos as they decode.  Measured without our tracker by ``benchmarks/reference_sync.py``
(``bench/reference_sync.json``): MediaPipe BlazePose's joints on video frame ``k`` lie nearest
to OpenPose's of JSON ``k - 1`` in all four cameras.  The figures are given at both offsets;
the acceptance is judged at the measured one."""


def swarmcap(*args: str, log: Path | None = None) -> subprocess.CompletedProcess[str]:
    """The installed command, as a user runs it."""
    exe = Path(sys.executable).parent / "swarmcap"
    cmd = [str(exe) if exe.exists() else "swarmcap", *args]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if log is not None:
        log.write_text(f"$ {' '.join(cmd)}\n{p.stdout}\n{p.stderr}")
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return p


def make_session(work: Path) -> Path:
    """``work/Session`` laid out as Pose2Sim lays out a session (files copied, never renamed)."""
    s = work / "Session"
    if (s / "balancing_trial" / "videos").is_dir():
        return s
    (s / "calibration").mkdir(parents=True, exist_ok=True)
    shutil.copy(P2S / "calibration" / "Calib_qualisys.toml", s / "calibration")
    for trial in ("balancing_trial", "static_tpose_trial"):
        (s / trial / "videos").mkdir(parents=True, exist_ok=True)
        for v in sorted((P2S / trial / "videos").glob("*.mp4")):
            shutil.copy(v, s / trial / "videos" / v.name)
    return s


def pose2sim_own_2d() -> dict[str, float]:
    """Median px per camera of Pose2Sim's triangulation projected onto the OpenPose detections."""
    return {cam: float(np.median(np.linalg.norm(r, axis=1)))
            for cam, r in _pose2sim_residuals().items()}


def pose2sim_own_2d_bias() -> dict[str, list[float]]:
    """Mean (du, dv) [px] per camera of OpenPose's detections minus Pose2Sim's triangulation
    projected: a camera whose calibration (or timing) disagrees with its detections shows a
    shift that no 3D estimate consistent with all four cameras can remove."""
    return {cam: [round(float(v), 1) for v in np.mean(r, axis=0)]
            for cam, r in _pose2sim_residuals().items()}


def _pose2sim_residuals() -> dict[str, np.ndarray]:
    """Per camera: detection − projection ``(N, 2)`` [px] of the 12 limb joints, confidence
    > 0.3, the detected person nearest to the projection."""
    import warnings

    from swarmcap.evaluate.reference import KEYPOINT_MODELS, LIMB_JOINTS
    from swarmcap.io.calibration import load_rig
    from swarmcap.io.markers import read_trc
    from swarmcap.io.openpose import read_openpose_json

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rig = load_rig(P2S / "calibration" / "Calib_qualisys.toml")
    ref = read_trc(TRC)
    idx = KEYPOINT_MODELS["body25b"]
    out: dict[str, np.ndarray] = {}
    for c, cam in enumerate(rig):
        d: list[np.ndarray] = []
        for k in range(ref.n_frames):
            f = OPENPOSE / f"cam0{c + 1}_json" / f"cam0{c + 1}.{k:04d}.json"
            if not f.is_file():
                continue
            people = read_openpose_json(f)
            if not people:
                continue
            uv = cam.project(ref.xyz[k, [ref.names.index(n) for n in LIMB_JOINTS]])
            best = None
            for p in people:
                kp = p[[idx[n] for n in LIMB_JOINTS]]
                ok = kp[:, 2] > 0.3
                r = kp[ok, :2] - uv[ok]
                if len(r) and (best is None or np.median(np.linalg.norm(r, axis=1))
                               < np.median(np.linalg.norm(best, axis=1))):
                    best = r
            if best is not None:
                d.append(best)
        out[cam.name] = np.concatenate(d) if d else np.zeros((0, 2))
    return out


def our_2d_bias(run: Path, offset: int = REFERENCE_OFFSET) -> dict[str, list[float]]:
    """Mean (du, dv) [px] per camera of OpenPose's detections minus our projected joints
    (confidence > 0.3; JSON ``k`` against capture frame ``k + offset``)."""
    from swarmcap.body import JOINT_NAMES
    from swarmcap.evaluate.reference import KEYPOINT_MODELS, LIMB_JOINTS, run_joints
    from swarmcap.io.openpose import read_openpose_json

    frames, joints, cap = run_joints(run)
    row = {int(f): i for i, f in enumerate(frames)}
    idx = KEYPOINT_MODELS["body25b"]
    out = {}
    for c, cam in enumerate(cap.rig):
        res = []
        for k in range(len(frames)):
            f = OPENPOSE / f"cam0{c + 1}_json" / f"cam0{c + 1}.{k:04d}.json"
            if k + offset not in row or not f.is_file():
                continue
            people = read_openpose_json(f)
            j = joints[row[k + offset]]
            if not people or not np.all(np.isfinite(j)):
                continue
            kp = max(people, key=lambda p: float(p[:, 2].sum()))[[idx[n] for n in LIMB_JOINTS]]
            uv = cam.project(j[[JOINT_NAMES.index(n) for n in LIMB_JOINTS]])
            ok = kp[:, 2] > 0.3
            res.append(kp[ok, :2] - uv[ok])
        out[cam.name] = [round(float(v), 1) for v in np.mean(np.concatenate(res), axis=0)]
    return out


def silhouette_shift(run: Path, every: int = 5, reach: int = 30) -> dict[str, Any]:
    """Per camera: the image shift (du, dv) [px of the footage] that best aligns our tracked
    body's silhouette with the run's own masks (``--save-masks``), median over every
    ``every``-th frame, with the IoU at that shift and unshifted.  Nothing of Pose2Sim's or
    OpenPose's is used: a camera whose shift is far from 0 in every frame is one where no body
    consistent with all cameras lies on the person (a calibration that disagrees with the
    others), the same sign as the keypoints' residual there tells that both see it."""
    import cv2

    from swarmcap.body import SEGMENTS
    from swarmcap.cues.skin import segment_masks
    from swarmcap.evaluate.run_eval import _run_capture, run_shape
    from swarmcap.io.poses import read_poses_csv
    from swarmcap.io.scaled import working_capture

    doc = tomllib.loads((run / "run.toml").read_text())
    full = _run_capture(run)
    cap = working_capture(full, float(doc["capture"].get("work_scale", 1.0)))
    shape = run_shape(run, full)
    frames, poses, _, _ = read_poses_csv(run / "poses.csv")
    step = 2 if cap.scale < 1 else 1
    out: dict[str, Any] = {}
    for cam in cap.rig:
        rows = []
        for k in range(0, len(frames), every):
            f = run / "masks" / cam.name / f"{int(frames[k]):06d}.png"
            if not f.is_file() or not np.all(np.isfinite(poses[k])):
                continue
            mask = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE) > 127
            model = np.zeros(mask.shape, bool)
            model[:cam.height, :cam.width] = segment_masks(cam, poses[k], shape, SEGMENTS)
            best = (-1.0, 0, 0)
            iou0 = 0.0
            for du in range(-reach, reach + 1, step):
                for dv in range(-reach, reach + 1, step):
                    m = np.roll(model, (dv, du), axis=(0, 1))
                    iou = float((m & mask).sum() / max(1, (m | mask).sum()))
                    best = max(best, (iou, du, dv))
                    if du == 0 and dv == 0:
                        iou0 = iou
            rows.append((best[1], best[2], best[0], iou0))
        if rows:
            r = np.array(rows)
            out[cam.name] = {"shift_px": [round(float(v) / cap.scale, 1)
                                          for v in np.median(r[:, :2], axis=0)],
                             "iou_shifted": round(float(np.median(r[:, 2])), 3),
                             "iou_unshifted": round(float(np.median(r[:, 3])), 3),
                             "frames": len(rows)}
    return out


def _at_offset_0(run: Path) -> dict[str, Any]:
    """The figures with the references taken as ``PROVENANCE.md`` aligns them (offset 0)."""
    from swarmcap.evaluate.reference import compare_2d, compare_3d

    r3 = compare_3d(run, TRC, 0)
    r2 = compare_2d(run, OPENPOSE, 0.3, offset=0)
    return {"mean_mm": r3["mean_mm"], "worst_frame_mm": r3["worst_frame_mm"],
            "per_joint_mean_mm": {k: v["mean_mm"] for k, v in r3["per_joint"].items()},
            "median_px": {k: v["median_px"] for k, v in r2["cameras"].items()},
            "keypoints_in_masks": keypoints_in_masks(run, offset=0)["all"]}


def keypoints_in_masks(run: Path, threshold: float = 0.3, offset: int = 0) -> dict[str, Any]:
    """Share of OpenPose keypoints (confidence > threshold) inside the tracker's own masks;
    JSON ``k`` is compared with the mask of capture frame ``k + offset``."""
    import cv2

    from swarmcap.io.openpose import read_openpose_json

    doc = tomllib.loads((run / "run.toml").read_text())
    scale = float(doc["capture"].get("work_scale", 1.0))
    names = doc["capture"]["cameras"]
    res: dict[str, Any] = {}
    hit_all = tot_all = 0
    for c, name in enumerate(names):
        hit = tot = 0
        for mfile in sorted((run / "masks" / name).glob("*.png")):
            k = int(mfile.stem) - offset
            f = OPENPOSE / f"cam0{c + 1}_json" / f"cam0{c + 1}.{k:04d}.json"
            if not f.is_file():
                continue
            people = read_openpose_json(f)
            if not people:
                continue
            m = cv2.imread(str(mfile), cv2.IMREAD_GRAYSCALE) > 127
            kp = max(people, key=lambda p: float(p[:, 2].sum()))
            for u, v, conf in kp:
                if conf <= threshold:
                    continue
                x, y = int(round((u + 0.5) * scale - 0.5)), int(round((v + 0.5) * scale - 0.5))
                tot += 1
                if 0 <= y < m.shape[0] and 0 <= x < m.shape[1] and m[y, x]:
                    hit += 1
        res[name] = {"inside": hit / max(tot, 1), "keypoints": tot}
        hit_all += hit
        tot_all += tot
    res["all"] = hit_all / max(tot_all, 1)
    return res


def body_vs_pose2sim(run: Path) -> dict[str, Any]:
    """The estimated body's limb lengths against medians of Pose2Sim's keypoint distances."""
    from swarmcap.body import shape_from_height
    from swarmcap.io.markers import read_trc

    doc = tomllib.loads((run / "run.toml").read_text())
    body = doc.get("body", {})
    shape = shape_from_height(float(body.get("height", 1.75)), body.get("mass"),
                              str(body.get("sex", "male")), dict(body.get("overrides", {})))
    ref = read_trc(TRC)
    n = list(ref.names)

    def med(a: str, b: str) -> float:
        return float(np.median(np.linalg.norm(ref.xyz[:, n.index(a)] - ref.xyz[:, n.index(b)],
                                              axis=1)))

    pairs = {"thigh": [("LHip", "LKnee"), ("RHip", "RKnee")],
             "shin": [("LKnee", "LAnkle"), ("RKnee", "RAnkle")],
             "upper_arm": [("LShoulder", "LElbow"), ("RShoulder", "RElbow")],
             "forearm": [("LElbow", "LWrist"), ("RElbow", "RWrist")]}
    out: dict[str, Any] = {"height_m": float(shape.height), "body": body}
    for seg, pp in pairs.items():
        ours = float(shape.lengths[seg])
        refs = [med(a, b) for a, b in pp]
        out[seg] = {"ours_m": ours, "pose2sim_median_m": refs,
                    "rel_diff": [ours / r - 1.0 for r in refs],
                    "within_5pct": bool(all(abs(ours / r - 1.0) <= 0.05 for r in refs))}
    return out


def bench_pose2sim(work: Path, seeds: list[int], resume: bool,
                   track_args: Sequence[str] = ()) -> dict[str, Any]:
    session = make_session(work)
    out: dict[str, Any] = {"session": str(session), "seeds": {},
                           "pose2sim_own_2d_px": pose2sim_own_2d(),
                           "pose2sim_own_2d_bias_px": pose2sim_own_2d_bias()}
    for s in seeds:
        run = work / f"balancing_seed{s}"
        if not (resume and (run / "reference.json").is_file()):
            if run.exists():
                shutil.rmtree(run)
            t0 = time.perf_counter()
            swarmcap("track", str(session / "balancing_trial"), "--seed", str(s), "--out",
                     str(run), "--save-masks", "--overlay-every", "1", "--overlay-videos",
                     "--no-progress", *track_args,
                     log=work / f"balancing_seed{s}.log")
            wall = time.perf_counter() - t0
            swarmcap("evaluate", str(run), "--reference", str(TRC), "--reference-2d",
                     str(OPENPOSE), "--confidence", "0.3", "--reference-offset",
                     str(REFERENCE_OFFSET))
            swarmcap("report", str(run))  # now with the comparison
            (run / "wall_s.txt").write_text(f"{wall:.1f}\n")
        ref = json.loads((run / "reference.json").read_text())
        r3, r2 = ref["3d"], ref["2d"]
        doc = tomllib.loads((run / "run.toml").read_text())
        out["seeds"][str(s)] = {
            "mean_mm": r3["mean_mm"], "worst_frame_mm": r3["worst_frame_mm"],
            "frames_over_100mm": r3["frames_over_100mm"],
            "per_joint_mean_mm": {k: v["mean_mm"] for k, v in r3["per_joint"].items()},
            "worst_joint": r3["worst_joint"],
            "median_px": {k: v["median_px"] for k, v in r2["cameras"].items()},
            "keypoints_in_masks": keypoints_in_masks(run, offset=REFERENCE_OFFSET),
            "reference_offset": REFERENCE_OFFSET,
            "mean_2d_residual_px": our_2d_bias(run),
            "silhouette_shift": silhouette_shift(run),
            "at_offset_0": _at_offset_0(run),
            "body": body_vs_pose2sim(run),
            "wall_s": float((run / "wall_s.txt").read_text()),
            "floor_m": float(doc["tracker"].get("floor_z", 0.0)),
            "foreground": _foreground(run),
            "background_passes": _passes(run, doc),
            "cameras_refined": doc.get("cameras_refined", {}).get("cameras"),
            "run": str(run),
        }
    means = [v["mean_mm"] for v in out["seeds"].values()]
    out["seed_spread_mm"] = float(max(means) - min(means)) if means else None
    own = out["pose2sim_own_2d_px"]
    limits = {cam: max(20.0, own[cam] + 5.0) for cam in own}
    out["limits_px"] = limits
    out["acceptance"] = {
        str(s): {
            "mean_le_50": v["mean_mm"] <= 50.0,
            "no_frame_over_100": v["frames_over_100mm"] == 0,
            "no_joint_over_80": max(v["per_joint_mean_mm"][j] for j in ref["3d"]["joints"])
            <= 80.0,
            "px_ok": {cam: (px is not None and px <= limits[cam])
                      for cam, px in v["median_px"].items()},
            "masks_95_all_90_each": v["keypoints_in_masks"]["all"] >= 0.95 and all(
                m["inside"] >= 0.90 for k, m in v["keypoints_in_masks"].items() if k != "all"),
            "limb_lengths_within_5pct": all(v["body"][seg]["within_5pct"] for seg in
                                            ("thigh", "shin", "upper_arm", "forearm")),
        } for s, v in out["seeds"].items()}
    out["acceptance"]["seeds_within_10mm"] = (out["seed_spread_mm"] or 0.0) <= 10.0
    return out


def _passes(run: Path, doc: dict[str, Any]) -> dict[str, Any] | None:
    """The passes on rebuilt plates of a run (``doc``: its ``run.toml``): each one's mean
    fitness and 3D distance to Pose2Sim, and the one kept (``final_pass``); None for a run in
    one pass."""
    bg = doc.get("background", {})
    if "passes" not in bg:
        return None
    rows = {}
    for p in bg["passes"]:
        k = int(p["pass"])
        pdir = run / "passes" / str(k)
        if not (pdir / "reference.json").is_file():
            swarmcap("evaluate", str(pdir), "--reference", str(TRC),
                     "--reference-offset", str(REFERENCE_OFFSET))
        r3 = json.loads((pdir / "reference.json").read_text())["3d"]
        rows[str(k)] = {"mean_fitness": p.get("mean_fitness"), "mean_mm": r3["mean_mm"],
                        "worst_joint_mm": max(r3["per_joint"][j]["mean_mm"]
                                              for j in r3["joints"])}
    return {"passes": rows, "final_pass": bg.get("final_pass")}


def _foreground(run: Path) -> str:
    """How the run found the person: ``run.toml``'s ``[background] method``, or the passes."""
    bg = tomllib.loads((run / "run.toml").read_text()).get("background", {})
    if "method" in bg:
        return str(bg["method"])
    return f"{len(bg.get('passes', []))} background passes" if bg else "clean plates"


def bench_tpose(work: Path, balancing_run: Path, resume: bool) -> dict[str, Any]:
    """The static trial: as it is when the person segmenter is installed (it needs no
    background), else on the balancing run's rebuilt plates (``--background-from``)."""
    from swarmcap.cues.segment import segmenter_available

    session = make_session(work)
    run = work / "tpose"
    if not (resume and (run / "run.toml").is_file()):
        if run.exists():
            shutil.rmtree(run)
        plates = [] if segmenter_available() else ["--background-from", str(balancing_run)]
        swarmcap("track", str(session / "static_tpose_trial"), "--out", str(run), *plates,
                 "--overlay-every", "1", "--save-masks", "--no-progress", log=work / "tpose.log")
    doc = tomllib.loads((run / "run.toml").read_text())
    return {"run": str(run), "frames": int(doc["timing"]["frames"]), "body": doc.get("body"),
            "background": doc.get("background"), "foreground": _foreground(run),
            "body_vs_pose2sim": body_vs_pose2sim(run),
            "iou_median": _median_iou(run)}


def _median_iou(run: Path) -> dict[str, float]:
    """Median per-camera silhouette agreement (``fitness.csv`` ``iou_<cam>``) of a run."""
    import csv

    rows = list(csv.DictReader((run / "fitness.csv").open()))
    cols = [k for k in (rows[0] if rows else {}) if k.startswith("iou_")]
    return {k[4:]: float(np.nanmedian([float(r[k] or "nan") for r in rows])) for k in cols}


def parsec_reports(res: dict[str, Any]) -> list[str]:
    """Each PARSEC run's report, with the overlays of both bodies (ours and bodytrack's)."""
    from swarmcap.report.html import write_run_report

    out = []
    for run in res.get("runs", {}).values():
        rdir = Path(run["run_dir"])
        for t, fr in run.get("frames", {}).items():
            ov = fr.get("overlay")
            if ov and Path(ov).is_file():
                (rdir / "overlays").mkdir(exist_ok=True)
                shutil.copy(ov, rdir / "overlays" / f"{int(t):06d}.png")
        out.append(str(write_run_report(rdir)))
    return out


def markdown_table(pose2sim: dict[str, Any]) -> str:
    """The README's table of a ``pose2sim`` section (seeds as columns)."""
    from swarmcap.evaluate.reference import LIMB_JOINTS

    seeds = pose2sim["seeds"]
    lim = pose2sim["limits_px"]
    cams = list(lim)
    joints = LIMB_JOINTS

    def row(name: str, cells: list[str], goal: str) -> str:
        return f"| {name} | " + " | ".join(cells) + f" | {goal} |"

    cols = list(seeds)
    lines = ["| | " + " | ".join(f"seed {s}" for s in cols) + " | goal |",
             "|---|" + "---|" * len(cols) + "---|"]
    v = [seeds[s] for s in cols]
    lines.append(row("mean 3D distance to Pose2Sim [mm]", [f"{x['mean_mm']:.1f}" for x in v],
                     "≤ 50"))
    lines.append(row("worst frame [mm] / frames above 100 mm",
                     [f"{x['worst_frame_mm']:.1f} / {x['frames_over_100mm']}" for x in v],
                     "0 above 100"))
    lines.append(row("worst joint (mean) [mm]", [
        "{} {:.0f}".format(*max(((j, x["per_joint_mean_mm"][j]) for j in joints),
                                key=lambda t: t[1])) for x in v], "≤ 80"))
    lines.append(row(f"median 2D distance to OpenPose, {' / '.join(cams)} [px]",
                     [" / ".join(f"{x['median_px'][c]:.1f}" for c in cams) for x in v],
                     " / ".join(f"{lim[c]:.1f}" for c in cams)))
    lines.append(row("OpenPose keypoints inside our own masks, all (worst camera)", [
        "{:.1f} % ({:.1f} %)".format(100 * x["keypoints_in_masks"]["all"], 100 * min(
            m["inside"] for k, m in x["keypoints_in_masks"].items() if k != "all"))
        for x in v], "≥ 95 % (≥ 90 %)"))
    lines.append(row("at offset 0 (as PROVENANCE.md aligns them): mean 3D [mm], cam01 2D [px], "
                     "masks", [f"{x['at_offset_0']['mean_mm']:.1f}, "
                               f"{x['at_offset_0']['median_px'][cams[0]]:.1f}, "
                               f"{100 * x['at_offset_0']['keypoints_in_masks']:.1f} %"
                               for x in v], ""))
    lines.append(row("floor found [m] / stature found [m]", [
        f"{x.get('floor_m', 0.0):.2f} / {x['body']['height_m']:.3f}" for x in v], ""))
    lines.append(row("time [s]", [f"{x['wall_s']:.0f}" for x in v], ""))
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench/real.json"))
    ap.add_argument("--work", type=Path, default=Path("/tmp/bench_real"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--quick", action="store_true", help="one seed, no T-pose, PARSEC 1 seed")
    ap.add_argument("--resume", action="store_true", help="keep finished runs in --work")
    ap.add_argument("--sections", nargs="+", default=["pose2sim", "tpose", "parsec"])
    ap.add_argument("--track-arg", action="append", default=[],
                    help="an option added to every `swarmcap track` of the pose2sim section "
                    "(e.g. --track-arg=--no-refine-cameras)")
    ap.add_argument("--table", type=Path, default=None,
                    help="only print the README table of this JSON's pose2sim section")
    args = ap.parse_args()
    if args.table is not None:
        print(markdown_table(json.loads(args.table.read_text())["pose2sim"]))
        return
    seeds = args.seeds[:1] if args.quick else args.seeds
    args.work.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {"machine": machine(), "command": " ".join(sys.argv)}
    if args.out.is_file() and set(args.sections) != {"pose2sim", "tpose", "parsec"}:
        # a partial re-run keeps the other sections of the file (and says so)
        old = json.loads(args.out.read_text())
        doc = {**old, "machine": machine(),
               "commands": [*old.get("commands", [old.get("command", "")]), doc["command"]]}
        doc.pop("command", None)
    t0 = time.perf_counter()
    if not P2S.is_dir():
        doc["pose2sim"] = {"skipped": f"no data at {P2S}"}
    else:
        if "pose2sim" in args.sections:
            doc["pose2sim"] = bench_pose2sim(args.work, seeds, args.resume, args.track_arg)
        if "tpose" in args.sections and not args.quick:
            doc["tpose"] = bench_tpose(args.work, args.work / f"balancing_seed{seeds[0]}",
                                       args.resume)
    parsec = SHARED / "parsec-bodytrack" / "sequenceB_2"
    if "parsec" in args.sections:
        if parsec.is_dir():
            from swarmcap.evaluate.parsec_compare import parsec_benchmark

            doc["parsec"] = parsec_benchmark(parsec, args.work / "parsec",
                                             seeds=(0,) if args.quick else (0, 1, 2))
            doc["parsec"]["reports"] = parsec_reports(doc["parsec"])
        else:
            doc["parsec"] = {"skipped": f"no data at {parsec}"}
    doc[f"total_s_{'_'.join(args.sections)}"] = time.perf_counter() - t0
    write_json(args.out, doc)
    print(json.dumps({k: v for k, v in doc.get("pose2sim", {}).items()
                      if k in ("seed_spread_mm", "acceptance")}, indent=1))


if __name__ == "__main__":
    main()
