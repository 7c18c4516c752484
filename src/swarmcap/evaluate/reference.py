"""A run against what others made of the same footage: 3D keypoints (Pose2Sim's triangulation,
any TRC of OpenPose-named keypoints) and 2D detections (OpenPose JSON).

Correspondence
--------------
Our joint centres (:data:`swarmcap.body.markers.JOINT_NAMES`, the ones ``joints.trc`` holds) are
compared with the reference keypoints of the same name: ``LHip``/``RHip`` (our hip joint
centres, the thigh cuboids' proximal ends), ``LKnee``/``RKnee``, ``LAnkle``/``RAnkle`` (the
shin's distal end), ``LShoulder``/``RShoulder``, ``LElbow``/``RElbow``, ``LWrist``/``RWrist``
(the forearm's distal end), and ``Neck`` and ``Head`` where the reference has them.  The
summary figures are over the 12 limb joints :data:`LIMB_JOINTS` (hips, knees, ankles,
shoulders, elbows, wrists); ``Neck``/``Head`` are reported per joint only (OpenPose's head
keypoint is the top of the head, ours the head segment's centre).  Keypoint detectors place
hips and shoulders on the body's outline-derived landmarks, not on the joint centres a
skeleton has, so a few centimetres of the distance are a difference of definition, not of
tracking.

Frames
------
TRC rows: ``Frame#`` is 1-based as OpenSim and Pose2Sim write it, so row ``Frame# = k + 1`` is
capture frame ``k + offset``.  OpenPose JSON: the frame is the last number in the file name
(``cam01.0012.json``, ``video_000000000012_keypoints.json`` → 12), file ``k`` is capture frame
``k + offset``.  ``offset`` is 0 unless the reference was made from footage that starts
elsewhere, or is out of step with the videos: Pose2Sim's balancing trial is (its OpenPose
detections, and so its triangulation, of frame ``k`` match the videos' frame ``k + 1``:
``benchmarks/reference_sync.py``).
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.markers import JOINT_NAMES
from swarmcap.errors import InputError

FloatArray = NDArray[np.float64]

LIMB_JOINTS: tuple[str, ...] = ("LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle",
                                "LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist")
"""The 12 joints the summary figures are over."""

KEYPOINT_MODELS: dict[str, dict[str, int]] = {
    "body25b": {"Nose": 0, "LShoulder": 5, "RShoulder": 6, "LElbow": 7, "RElbow": 8,
                "LWrist": 9, "RWrist": 10, "LHip": 11, "RHip": 12, "LKnee": 13, "RKnee": 14,
                "LAnkle": 15, "RAnkle": 16, "Neck": 17, "Head": 18},
    "body25": {"Nose": 0, "Neck": 1, "RShoulder": 2, "RElbow": 3, "RWrist": 4, "LShoulder": 5,
               "LElbow": 6, "LWrist": 7, "RHip": 9, "RKnee": 10, "RAnkle": 11, "LHip": 12,
               "LKnee": 13, "LAnkle": 14},
    "halpe26": {"Nose": 0, "LShoulder": 5, "RShoulder": 6, "LElbow": 7, "RElbow": 8,
                "LWrist": 9, "RWrist": 10, "LHip": 11, "RHip": 12, "LKnee": 13, "RKnee": 14,
                "LAnkle": 15, "RAnkle": 16, "Head": 17, "Neck": 18},
    "coco17": {"Nose": 0, "LShoulder": 5, "RShoulder": 6, "LElbow": 7, "RElbow": 8,
               "LWrist": 9, "RWrist": 10, "LHip": 11, "RHip": 12, "LKnee": 13, "RKnee": 14,
               "LAnkle": 15, "RAnkle": 16},
}
"""Keypoint index of each joint name in the 2D models (BODY_25B is Pose2Sim's OpenPose
model, BODY_25 OpenPose's default, HALPE_26 RTMPose's, COCO_17 the COCO set)."""

_N_KEYPOINTS = {"body25b": 25, "body25": 25, "halpe26": 26, "coco17": 17}


def run_joints(run_dir: Path) -> tuple[NDArray[np.int64], FloatArray, Any]:
    """Frames ``(T,)``, joint centres ``(T, 14, 3)`` [m] (NaN for lost frames) and the
    capture of a run folder."""
    from swarmcap.body import joint_positions
    from swarmcap.evaluate.run_eval import _run_capture, run_shape
    from swarmcap.io.poses import read_poses_csv

    cap = _run_capture(run_dir)
    from swarmcap.io.text import given

    if not given(run_dir / "poses.csv"):  # what is there is read (and a pipe refused)
        raise InputError(f"{run_dir / 'poses.csv'}: missing (the run folder is incomplete)")
    frames, poses, _, _ = read_poses_csv(run_dir / "poses.csv")
    ok = np.all(np.isfinite(poses), axis=1)
    j = joint_positions(np.where(ok[:, None], poses, 0.0), run_shape(run_dir, cap))
    j[~ok] = np.nan
    return np.asarray(frames, np.int64), j, cap


def _summary(d: FloatArray) -> dict[str, Any]:
    """mean / median / p95 / max of finite values [mm], with their count."""
    v = d[np.isfinite(d)]
    if v.size == 0:
        return {"mean_mm": None, "median_mm": None, "p95_mm": None, "max_mm": None, "n": 0}
    return {"mean_mm": float(v.mean()), "median_mm": float(np.median(v)),
            "p95_mm": float(np.percentile(v, 95)), "max_mm": float(v.max()), "n": int(v.size)}


def compare_3d(run_dir: Path, reference: Path, offset: int = 0,
               joints: Sequence[str] = LIMB_JOINTS) -> dict[str, Any]:
    """3D distances of our joint centres to a reference TRC of keypoints (Pose2Sim names).

    Parameters
    ----------
    run_dir : Path
    reference : Path
        TRC file (Pose2Sim/OpenSim, Y up; read into the Z-up world).
    offset : int
        Capture frame of the reference's first ``Frame#`` minus ``Frame# − 1``.
    joints : sequence of str
        The joints of the summary (default the 12 limb joints).

    Returns
    -------
    dict
        ``mean_mm`` (mean over frames and the summary joints), ``per_joint`` (mean, median,
        p95, max per joint, also Neck/Head when present), ``frame_mean_mm`` (per frame, over
        the summary joints), ``frames``, ``frames_over_100mm``, ``worst_frame_mm``,
        ``joints``, ``reference``.
    """
    from swarmcap.io.markers import read_trc

    frames, ours, _ = run_joints(run_dir)
    ref = read_trc(reference)
    missing = [n for n in joints if n not in ref.names]
    if missing:
        raise InputError(f"{reference}: no keypoint {missing[0]!r} (it has {', '.join(ref.names)}"
                         "); expected OpenPose/Pose2Sim names")
    ref_frames = ref.first_frame - 1 + offset + np.arange(ref.n_frames)
    row_of = {int(f): k for k, f in enumerate(ref_frames)}
    rows = np.array([row_of.get(int(f), -1) for f in frames])
    if not np.any(rows >= 0):
        raise InputError(f"{reference}: its frames {int(ref_frames[0])}..{int(ref_frames[-1])} do "
                         f"not overlap the run's {int(frames[0])}..{int(frames[-1])} (see "
                         "--reference-offset)")
    names = [n for n in JOINT_NAMES if n in ref.names]
    r = np.full((len(frames), len(names), 3), np.nan)
    sel = rows >= 0
    r[sel] = ref.xyz[rows[sel]][:, [ref.names.index(n) for n in names]]
    o = ours[:, [JOINT_NAMES.index(n) for n in names]]
    d = np.linalg.norm(o - r, axis=-1) * 1000.0  # (T, J) mm
    js = [names.index(n) for n in joints]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fm = np.nanmean(d[:, js], axis=1)
    per = {n: _summary(d[:, i]) for i, n in enumerate(names)}
    finite = fm[np.isfinite(fm)]
    return {
        "mean_mm": float(np.nanmean(d[:, js])) if np.isfinite(d[:, js]).any() else None,
        "per_joint": per,
        "frame_mean_mm": [float(v) if np.isfinite(v) else None for v in fm],
        "frames": [int(f) for f in frames],
        "frames_over_100mm": int(np.sum(finite > 100.0)),
        "frames_over_150mm": int(np.sum(finite > 150.0)),
        "worst_frame_mm": float(finite.max()) if finite.size else None,
        "worst_joint": max(joints, key=lambda n: per[n]["mean_mm"] or 0.0),
        "joints": list(joints),
        "reference": str(reference),
        "offset": int(offset),
        "frames_compared": int(np.sum(np.isfinite(fm))),
    }


def _frame_number(path: Path) -> int | None:
    m = re.findall(r"(\d+)", path.name.replace("_keypoints", ""))
    return int(m[-1]) if m else None


def _json_folders(root: Path) -> list[Path]:
    """Per-camera JSON folders under ``root`` (``cam01_json/``, ``pose/cam01_json``...)."""
    if any(root.glob("*.json")):
        return [root]
    subs = [d for d in sorted(root.iterdir()) if d.is_dir() and any(d.glob("*.json"))]
    if subs:
        return subs
    for name in ("pose-associated", "pose", "pose_associated"):
        if (root / name).is_dir():
            return _json_folders(root / name)
    return []


def guess_keypoint_model(people: list[FloatArray]) -> str:
    """BODY_25B or BODY_25 for 25 keypoints (BODY_25B's keypoint 1 is an eye, beside the nose;
    BODY_25's is the neck, well below it), HALPE_26 for 26, COCO_17 for 17."""
    n = people[0].shape[0]
    if n == 26:
        return "halpe26"
    if n == 17:
        return "coco17"
    near = []
    for p in people:
        if p[0, 2] > 0.3 and p[1, 2] > 0.3 and p[11, 2] > 0.3 and p[15, 2] > 0.3:
            size = float(np.linalg.norm(p[0, :2] - p[15, :2]))
            near.append(float(np.linalg.norm(p[0, :2] - p[1, :2])) / max(size, 1.0))
    return "body25b" if near and float(np.median(near)) < 0.08 else "body25"


def compare_2d(run_dir: Path, detections: Path, threshold: float = 0.3,
               model: str = "auto", joints: Sequence[str] = LIMB_JOINTS,
               offset: int = 0) -> dict[str, Any]:
    """Image distances of our projected joint centres to 2D detections, per camera.

    Parameters
    ----------
    run_dir : Path
    detections : Path
        A folder of per-camera OpenPose JSON folders (Pose2Sim: ``pose/`` or
        ``pose-associated/`` with ``cam01_json/`` …), paired with the run's cameras as videos
        are (:func:`swarmcap.io.layouts.match_cameras`).
    threshold : float
        Detections with a confidence at or below it are left out.
    model : {"auto", "body25b", "body25", "halpe26", "coco17"}
    joints : sequence of str
    offset : int
        Capture frame of the JSON files' frame 0 (see the module docstring).

    Returns
    -------
    dict
        Per camera: ``median_px``, ``mean_px``, ``n`` (detections compared), ``folder``; and
        ``median_px`` over all cameras, ``threshold``, ``model``.
    """
    from swarmcap.io.layouts import match_cameras
    from swarmcap.io.openpose import read_openpose_json

    if not 0.0 <= threshold < 1.0:
        raise InputError(f"--confidence {threshold}: expected 0..1")
    if not detections.is_dir():
        raise InputError(f"{detections}: folder of OpenPose JSON files not found")
    frames, ours, cap = run_joints(run_dir)
    folders = _json_folders(detections)
    if not folders:
        raise InputError(f"{detections}: no OpenPose JSON files (expected <camera>_json/ "
                         "folders of per-frame .json files)")
    pairs, _ = match_cameras(cap.rig.names, folders, str(detections),
                             what="folder(s) of JSON files")
    frame_idx = {int(f): i for i, f in enumerate(frames)}
    out: dict[str, Any] = {"cameras": {}, "threshold": threshold}
    all_d: list[float] = []
    chosen = model
    for cam_name, folder in pairs:
        cam = cap.rig[cam_name]
        files = [(f, _frame_number(f)) for f in sorted(folder.glob("*.json"))]
        d_cam: list[float] = []
        for f, k in files:
            if k is None or k + offset not in frame_idx:
                continue
            j = ours[frame_idx[k + offset]]
            if not np.all(np.isfinite(j)):
                continue
            n_kp = _N_KEYPOINTS.get(chosen, 25)
            people = read_openpose_json(f, n_kp if chosen != "auto" else _count_keypoints(f))
            if not people:
                continue
            if chosen == "auto":
                chosen = guess_keypoint_model(people)
            idx = KEYPOINT_MODELS[chosen]
            names = [n for n in joints if n in idx]
            uv = cam.project(j[[JOINT_NAMES.index(n) for n in names]])
            best: list[float] | None = None
            for p in people:  # the detected person nearest to ours
                kp = p[[idx[n] for n in names]]
                ok = kp[:, 2] > threshold
                dd = list(np.linalg.norm(kp[ok, :2] - uv[ok], axis=1))
                if dd and (best is None or np.median(dd) < np.median(best)):
                    best = dd
            if best:
                d_cam += best
        arr = np.array(d_cam)
        out["cameras"][cam_name] = {"median_px": float(np.median(arr)) if arr.size else None,
                                    "mean_px": float(arr.mean()) if arr.size else None,
                                    "n": int(arr.size), "folder": str(folder)}
        all_d += d_cam
    out["median_px"] = float(np.median(all_d)) if all_d else None
    out["model"] = chosen
    out["joints"] = list(joints)
    out["detections"] = str(detections)
    out["offset"] = int(offset)
    return out


def _count_keypoints(path: Path) -> int:
    import json

    from swarmcap.io.text import read_text

    try:  # an unreadable file (InputError is a ValueError) is refused where it is read
        doc = json.loads(read_text(path, "OpenPose JSON", encoding="utf-8-sig"))
        for p in doc.get("people", []):
            kp = p.get("pose_keypoints_2d") or []
            if kp:
                return len(kp) // 3
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    return 25
