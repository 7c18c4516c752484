"""Cue extraction: speed (ms per stage, 4 views of 960×540) and accuracy on synthetic and real data.

Run as ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_cues.py [--quick] --out FILE.json``.

Sections (each skipped, with the reason in the JSON, when its data are absent):

- ``speed``: all cues of one frame of 4 views at 960×540, per stage, threads 1 and 2
  (median and min over repeats). Uses ``--synth`` when it exists, else a procedural scene.
- ``synthetic``: a capture of ``swarmcap synth`` (``--synth``, default /tmp/cap_cues):
  foreground IoU vs truth masks, share of cast-shadow pixels labelled foreground, skin
  precision/recall vs truth parts == 2, leg IoU vs truth parts == 1 (with the truth pose as
  the "prediction", and without a pose), per camera.
- ``parsec``: PARSEC bodytrack sequenceB_2 vs PARSEC's FG maps, IoU per camera, for the
  methods tried (2-frame median, projected-pelvis prior region, grabCut in that region).
- ``vtest``: opencv_vtest.avi, median background vs MOG2 on the same frames: foreground
  fraction and agreement (IoU between the two); previews written beside the JSON.
- ``pose2sim`` (not with ``--quick``): balancing trial, background = per-pixel median of
  balancing + static-trial frames where the person (projected Pose2Sim keypoints, dilated)
  is absent; pixels never free are taken as foreground when they touch the detected
  person; share of projected keypoints inside the mask.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings
from pathlib import Path

import cv2
import numpy as np

from swarmcap.cues import (
    CueConfig,
    CueExtractor,
    CueWarning,
    ForegroundConfig,
    SkinModel,
    extract_foreground,
    median_background,
    plate_model,
    subtractor_model,
)
from swarmcap.cues.background import clean_mask, grabcut_refine
from swarmcap.cues.skin import hull_mask

DATA = Path(os.environ.get("SWARMCAP_DATA",
                           Path(__file__).resolve().parents[2] / "shared" / "data"))


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(int((a | b).sum()), 1))


def toy_frames(W: int = 960, H: int = 540, C: int = 4):
    """A procedural 4-view scene (person of boxes, floor shadow, noise) for the speed test."""
    rng = np.random.default_rng(0)
    out = []
    for c in range(C):
        bg = rng.integers(40, 200, size=(H // 8 + 1, W // 8 + 1, 3)).astype(np.uint8)
        bg = cv2.GaussianBlur(cv2.resize(bg, (W, H)), (0, 0), 2)
        img = bg.astype(np.float32)
        cx = W // 2 + 40 * c
        cv2.ellipse(img, (cx + 80, 480), (90, 18), 0, 0, 360, (0, 0, 0), -1)
        img = np.where(img == 0, bg * 0.55, img)
        cv2.rectangle(img, (cx - 40, 140), (cx + 40, 270), (150, 60, 40), -1)
        cv2.rectangle(img, (cx - 35, 270), (cx + 35, 480), (40, 40, 90), -1)
        cv2.rectangle(img, (cx - 65, 145), (cx - 45, 285), (120, 150, 210), -1)
        cv2.rectangle(img, (cx + 45, 145), (cx + 65, 285), (120, 150, 210), -1)
        cv2.rectangle(img, (cx - 18, 90), (cx + 18, 138), (110, 140, 200), -1)
        frame = np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)
        out.append((frame, bg))
    return out


def bench_speed(synth: Path | None, repeats: int) -> dict:
    from swarmcap.io.capture import open_capture

    if synth is not None and (synth / "capture.toml").exists():
        cap = open_capture(synth)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CueWarning)
            ext = CueExtractor.from_capture(cap, CueConfig(), cache=False)
        i = cap.n_frames // 2
        images = ext.read_images(cap, i)
        src = str(synth)
    else:
        frames = toy_frames()
        models = [plate_model(bg, [f]) for f, bg in frames]
        ext = CueExtractor(models, CueConfig())
        images = [f for f, _ in frames]
        src = "procedural scene"
    out: dict = {"source": src, "size": "x".join(str(v) for v in ext.sizes[0]),
                 "cameras": len(images)}
    for threads in (1, 2):
        ext.threads = threads
        ext(0, images)                                     # warm-up (numba compile, pools)
        ext.timings.clear()
        for _ in range(repeats):
            ext(0, images)
        stages = {}
        for k, v in ext.timings.items():
            per = 1.0 if k == "total" else len(images)     # stage timings are per camera
            arr = np.asarray(v).reshape(repeats, -1).sum(axis=1) if per > 1 else np.asarray(v)
            stages[k] = {"median_ms": round(float(np.median(arr)), 2),
                         "min_ms": round(float(np.min(arr)), 2)}
        out[f"threads_{threads}"] = {"ms_per_frame_4_views": stages}
    return out


def bench_synthetic(synth: Path, step: int) -> dict:
    from swarmcap.io.capture import open_capture

    cap = open_capture(synth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        ext = CueExtractor.from_capture(cap, CueConfig(), cache=False)
    truth = cap.truth_poses()
    names = ext.names
    res: dict = {"capture": str(synth), "frames": list(range(0, cap.n_frames, step))}
    for mode in ("pose", "no_pose"):
        per: dict[str, list] = {n: [] for n in names}
        for i in res["frames"]:
            pose = truth[i] if (mode == "pose" and truth is not None) else None
            cues = ext(i, ext.read_images(cap, i), pose=pose)
            for c, n in enumerate(names):
                tm, tp, ts = cap.truth_mask(c, i), cap.truth_parts(c, i), cap.truth_shadow(c, i)
                if tm is None or not tm.any():
                    continue
                fg, p = cues.fg[c, :tm.shape[0], :tm.shape[1]], cues.parts[c, :tm.shape[0],
                                                                          :tm.shape[1]]
                sk, tsk, lg, tl = p == 2, tp == 2, p == 1, tp == 1
                per[n].append([iou(fg, tm),
                               float((fg & ts).sum() / max(int(ts.sum()), 1)) if ts is not None
                               else float("nan"),
                               float((sk & tsk).sum() / max(int(sk.sum()), 1)),
                               float((sk & tsk).sum() / max(int(tsk.sum()), 1)),
                               iou(lg, tl)])
        keys = ["fg_iou", "shadow_as_fg", "skin_precision", "skin_recall", "legs_iou"]
        table = {n: dict(zip(keys, np.round(np.mean(v, axis=0), 4).tolist(), strict=True))
                 for n, v in per.items() if v}
        allv = np.concatenate([np.asarray(v) for v in per.values() if v])
        table["all_mean"] = dict(zip(keys, np.round(allv.mean(axis=0), 4).tolist(), strict=True))
        table["all_min"] = dict(zip(keys, np.round(allv.min(axis=0), 4).tolist(), strict=True))
        res[mode] = table
    return res


def bench_parsec() -> dict:
    from swarmcap.io.calibration import load_rig

    root = DATA / "parsec-bodytrack" / "sequenceB_2"
    if not root.exists():
        return {"skipped": f"{root} not found"}
    pose = np.loadtxt(root / "InitialPose.txt")
    P = pose[3:6] / 1000.0
    out: dict = {"note": "IoU of our foreground vs PARSEC FGn (which has spurious blobs)"}
    for c in range(1, 5):
        cam = load_rig(root / "CALIB" / f"Camera{c}.cal")[0]
        f0 = cv2.imread(str(root / f"CAM{c}" / "image0000.bmp"))
        f1 = cv2.imread(str(root / f"CAM{c}" / "image0001.bmp"))
        gt = cv2.imread(str(root / f"FG{c}" / "image0000.bmp"), 0) > 0
        r = 0.55
        corners = np.array([[P[0] + sx * r, P[1] + sy * r, z] for sx in (-1, 1)
                            for sy in (-1, 1) for z in (0.0, 1.9)])
        prior = hull_mask(cam.project(corners), gt.shape)
        med, _ = median_background([f0, f1])
        fg_med, _ = extract_foreground(f0, plate_model(med, [f0]), ForegroundConfig())
        motion = (cv2.absdiff(f0, f1)[..., 0] > 20) & prior
        gc = grabcut_refine(f0, motion, iters=5, band_px=40, prior=prior)
        gc = clean_mask(gc, ForegroundConfig(), prior)
        out[f"Camera{c}"] = {"median_2frames": round(iou(fg_med, gt), 3),
                             "prior_box": round(iou(prior, gt), 3),
                             "prior_grabcut": round(iou(gc, gt), 3),
                             "truth_inside_prior": round(float((gt & prior).sum() / gt.sum()), 3)}
    return out


def _read_video(path: Path, frames: list[int]) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out, k, want = [], 0, set(frames)
    while k <= max(frames):
        ok, f = cap.read()
        if not ok:
            break
        if k in want:
            out.append(f)
        k += 1
    cap.release()
    return out


def bench_vtest(out_dir: Path, n: int) -> dict:
    path = DATA / "single_view_people_walking" / "opencv_vtest.avi"
    if not path.exists():
        return {"skipped": f"{path} not found"}
    frames = _read_video(path, list(range(n)))
    med, _ = median_background(frames[:: max(1, len(frames) // 25)])
    pm = plate_model(med, frames[:3])
    mog = subtractor_model("mog2", frames[: n // 2])
    cfg = ForegroundConfig(min_blob_frac=0.0, near_frac=10.0, min_area_frac=0.0)
    rows, fr_med, fr_mog, agree = [], [], [], []
    for f in frames[n // 2:]:
        raw_med, _ = extract_foreground(f, pm, cfg)
        raw_mog, _ = extract_foreground(f, mog, ForegroundConfig(method="mog2",
                                                                 min_blob_frac=0.0,
                                                                 near_frac=10.0))
        fr_med.append(raw_med.mean())
        fr_mog.append(raw_mog.mean())
        agree.append(iou(raw_med, raw_mog))
        if len(rows) < 1:
            rows.append(np.hstack([f, cv2.cvtColor(raw_med.astype(np.uint8) * 255,
                                                   cv2.COLOR_GRAY2BGR),
                                   cv2.cvtColor(raw_mog.astype(np.uint8) * 255,
                                                cv2.COLOR_GRAY2BGR)]))
    out_dir.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_dir / "vtest_preview.png"), cv2.resize(rows[0], None, fx=0.5, fy=0.5))
    return {"frames": n, "median_fg_fraction": round(float(np.mean(fr_med)), 4),
            "mog2_fg_fraction": round(float(np.mean(fr_mog)), 4),
            "iou_median_vs_mog2": round(float(np.mean(agree)), 3),
            "preview": str(out_dir / "vtest_preview.png"),
            "note": "no ground truth; keeps every blob (several pedestrians)"}


def bench_pose2sim(out_dir: Path, step: int) -> dict:
    from swarmcap.io.calibration import load_rig
    from swarmcap.io.markers import read_trc

    root = DATA / "pose2sim_demo"
    if not root.exists():
        return {"skipped": f"{root} not found"}
    rig = load_rig(root / "calibration" / "Calib_qualisys.toml")
    trc = read_trc(root / "balancing_trial" / "pose3d_pose2sim_triangulated" /
                   "S00_P00_T01_BalancingTrial_0-100.trc")
    xyz = trc.xyz                                       # (T, 21, 3) world, m
    out: dict = {}
    frames = list(range(0, 100, step))
    for c, cam in enumerate(rig):
        name = f"cam0{c + 1}"
        bal = _read_video(root / "balancing_trial" / "videos" / f"{name}.mp4", frames)
        sta = _read_video(root / "static_tpose_trial" / "videos" / f"{name}.mp4",
                          list(range(11)))
        H, W = bal[0].shape[:2]
        sta = [cv2.resize(s, (W, H)) if s.shape[:2] != (H, W) else s for s in sta]
        cam_s = cam.with_size((W, H)) if cam.size != (W, H) else cam
        excl = []
        for i in frames:
            px = cam_s.project(xyz[i])
            m = hull_mask(px, (H, W)).astype(np.uint8)
            excl.append(cv2.dilate(m, np.ones((121, 121), np.uint8)) > 0)
        med, votes = median_background(bal + sta, excl + [None] * len(sta))
        model = plate_model(med, bal[:2])
        hits = tot = 0
        ious = []
        for k, i in enumerate(frames):
            fg, _ = extract_foreground(bal[k], model, ForegroundConfig())
            px = cam_s.project(xyz[i])
            ok = np.all(np.isfinite(px), axis=1)
            u = np.clip(np.round(px[ok, 0]).astype(int), 0, W - 1)
            v = np.clip(np.round(px[ok, 1]).astype(int), 0, H - 1)
            hits += int(fg[v, u].sum())
            tot += int(ok.sum())
            ious.append(float(fg.mean()))
            if k == 0:
                cv2.imwrite(str(out_dir / f"pose2sim_{name}.png"),
                            cv2.resize(np.hstack([bal[k], cv2.cvtColor(fg.astype(np.uint8) * 255,
                                                                       cv2.COLOR_GRAY2BGR)]),
                                       None, fx=0.25, fy=0.25))
        out[name] = {"keypoints_inside": round(hits / max(tot, 1), 4), "keypoints": tot,
                     "fg_fraction": round(float(np.mean(ious)), 4),
                     "never_free_px_fraction": round(float((votes == 0).mean()), 4)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--synth", type=Path, default=Path("/tmp/cap_cues"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    res: dict = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                             "cpus": os.cpu_count(), "opencv": cv2.__version__,
                             "load_avg": os.getloadavg()}}
    synth = args.synth if (args.synth / "capture.toml").exists() else None
    res["speed"] = bench_speed(synth, 5 if args.quick else 20)
    res["synthetic"] = (bench_synthetic(synth, 6 if args.quick else 2) if synth is not None
                        else {"skipped": f"{args.synth} has no capture (run swarmcap synth)"})
    res["parsec"] = bench_parsec()
    res["vtest"] = bench_vtest(args.out.parent, 20 if args.quick else 80)
    if not args.quick:
        res["pose2sim"] = bench_pose2sim(args.out.parent, 10)
    res["seconds"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    _ = SkinModel
    main()
