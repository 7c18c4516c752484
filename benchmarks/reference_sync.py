"""Are Pose2Sim's reference keypoints in step with the videos?  Measured without our tracker.

``../shared/data/PROVENANCE.md`` says that row ``k`` of Pose2Sim's triangulation of the
balancing trial (and so its OpenPose JSON ``cam0N.000k.json``, from which it was triangulated)
matches video frame ``k``.  This checks it with a third, independent detector: MediaPipe
BlazePose (the optional ``[segment]`` extra) finds the 12 limb joints (shoulders, elbows,
wrists, hips, knees, ankles) on every decoded video frame ``k`` of every camera; for each lag
``L`` the median image distance to OpenPose's joints of JSON ``k + L`` (both confident) is
taken.  The two detectors disagree by some pixels at every lag (they define joints
differently); the lag where they agree best is the one where the images are the same
instant.  A sub-frame estimate comes from a parabola through the best lag and its neighbours.

Run: ``python benchmarks/reference_sync.py --out bench/reference_sync.json`` (needs
``pip install 'swarmcap[segment]'`` and ``../shared/data``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import SHARED, machine, write_json  # noqa: E402

TRIAL = SHARED / "pose2sim_demo" / "balancing_trial"
OPENPOSE_LIMBS = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
"""BODY_25B indices of L/R shoulder, elbow, wrist, hip, knee, ankle (the COCO order)."""
MEDIAPIPE_LIMBS = [11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28]
"""BlazePose landmark indices of the same joints, in the same order."""


def blazepose_joints(video: Path, complexity: int = 1) -> list[np.ndarray | None]:
    """Per decoded frame: the 12 limb joints ``(12, 3)`` (u, v [px], visibility) or None."""
    import cv2
    import mediapipe as mp

    pose = mp.solutions.pose.Pose(static_image_mode=True, model_complexity=complexity)
    cap = cv2.VideoCapture(str(video))
    out: list[np.ndarray | None] = []
    try:
        while True:
            ok, img = cap.read()
            if not ok:
                break
            h, w = img.shape[:2]
            r = pose.process(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
            if r.pose_landmarks is None:
                out.append(None)
                continue
            a = np.array([[p.x * w, p.y * h, p.visibility] for p in r.pose_landmarks.landmark])
            out.append(a[MEDIAPIPE_LIMBS])
    finally:
        cap.release()
        pose.close()
    return out


def openpose_joints(folder: Path, n: int) -> list[np.ndarray | None]:
    """Per JSON frame ``0..n-1``: the most confident person's 12 limb joints, or None."""
    from swarmcap.io.openpose import read_openpose_json

    files = sorted(folder.glob("*.json"))
    out: list[np.ndarray | None] = []
    for f in files[:n]:
        people = read_openpose_json(f)
        out.append(max(people, key=lambda p: float(p[:, 2].sum()))[OPENPOSE_LIMBS]
                   if people else None)
    return out


def lag_profile(ours: list[np.ndarray | None], theirs: list[np.ndarray | None],
                lags: range, visibility: float = 0.5, confidence: float = 0.3
                ) -> dict[int, list[float]]:
    """Distances [px] between ``ours[k]`` and ``theirs[k + lag]`` for each lag."""
    res: dict[int, list[float]] = {}
    for lag in lags:
        d: list[float] = []
        for k, a in enumerate(ours):
            j = k + lag
            if a is None or not 0 <= j < len(theirs) or theirs[j] is None:
                continue
            b = theirs[j]
            assert b is not None
            m = (a[:, 2] > visibility) & (b[:, 2] > confidence)
            d.extend(np.linalg.norm(a[m, :2] - b[m, :2], axis=1).tolist())
        res[lag] = d
    return res


def best_lag(medians: dict[int, float]) -> tuple[int, float]:
    """The lag of the smallest median, and a parabola's sub-frame refinement of it."""
    lags = sorted(medians)
    k = min(lags, key=lambda x: medians[x])
    if k - 1 in medians and k + 1 in medians:
        a, b, c = medians[k - 1], medians[k], medians[k + 1]
        den = a - 2 * b + c
        return k, float(k + (0.5 * (a - c) / den if den > 0 else 0.0))
    return k, float(k)


def measure(trial: Path = TRIAL, frames: int | None = None,
            cameras: list[str] | None = None) -> dict[str, Any]:
    """The lag profile per camera and over all cameras."""
    vids = sorted((trial / "videos").glob("*.mp4"))
    if cameras:
        vids = [v for v in vids if v.stem in cameras]
    lags = range(-3, 4)
    per: dict[str, Any] = {}
    pooled: dict[int, list[float]] = {lag: [] for lag in lags}
    for v in vids:
        ours = blazepose_joints(v)
        if frames is not None:
            ours = ours[:frames]
        theirs = openpose_joints(trial / "pose2d_openpose_body25b" / f"{v.stem}_json",
                                 len(ours) + 3)
        prof = lag_profile(ours, theirs, lags)
        med = {lag: float(np.median(d)) for lag, d in prof.items() if d}
        k, sub = best_lag(med)
        per[v.stem] = {"median_px_by_lag": med, "best_lag": k, "subframe_lag": sub,
                       "frames": len(ours)}
        for lag, d in prof.items():
            pooled[lag] += d
    med = {lag: float(np.median(d)) for lag, d in pooled.items() if d}
    k, sub = best_lag(med)
    return {"cameras": per, "median_px_by_lag": med, "best_lag": k, "subframe_lag": sub,
            "meaning": "lag L: BlazePose on video frame k against OpenPose JSON k + L; the "
                       "best L = -1 means JSON k (and the TRC's Frame# k + 1) is video frame "
                       "k + 1"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench/reference_sync.json"))
    ap.add_argument("--frames", type=int, default=None)
    args = ap.parse_args()
    doc = {"machine": machine(), "command": " ".join(sys.argv), "trial": str(TRIAL),
           **measure(frames=args.frames)}
    write_json(args.out, doc)
    print({k: doc[k] for k in ("median_px_by_lag", "best_lag", "subframe_lag")})


if __name__ == "__main__":
    main()
