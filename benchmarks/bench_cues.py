"""Cue extraction: speed (ms per stage, 4 views of 960×540) and accuracy on synthetic and real data.

Run as ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_cues.py [--quick] --out FILE.json``.

Sections (each skipped, with the reason in the JSON, when its data are absent):

- ``speed``: all cues of one frame of 4 views at 960×540, per stage, threads 1 and 2
  (median and min over repeats; with 2 threads the per-camera stages overlap, so their sum
  exceeds the total).  Uses the first ``--synth`` capture when it exists, else a procedural
  scene.
- ``synthetic``: captures of ``swarmcap synth`` (``--synth``, default /tmp/cap_cues), and
  ``synthetic_holdout``: three more 24-frame procedural captures (``--holdout-seeds``: other
  subjects, skin tones, clothes and rooms), each:
  foreground IoU vs truth masks, share of cast-shadow pixels labelled foreground, skin
  precision/recall vs truth parts == 2, leg IoU vs truth parts == 1 (with the truth pose as
  the "prediction", and without a pose), per camera.
- ``parsec``: PARSEC bodytrack sequenceB_2 vs PARSEC's FG maps, IoU per camera and frame:
  the model-guided ``method="prior"`` (PARSEC's cone body at the initial pose as the prior),
  with and without grabCut, against the 2-frame median and the projected model alone; and
  the sensitivity to the prior's hole radius.
- ``vtest``: opencv_vtest.avi, median background vs MOG2 on the same frames: foreground
  fraction and agreement (IoU between the two); previews written beside the JSON.
- ``pose2sim`` (every 10th frame with ``--quick``, all 100 otherwise): balancing trial,
  partial background = per-pixel median of balancing frames where the person (projected
  Pose2Sim skeleton) is absent, the rest inpainted per frame by ``method="prior"`` with the
  projected skeleton as the pose prior; share of projected keypoints inside the mask, mask
  area fraction, IoU against the projected skeleton (limbs 0.10 m radius).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from swarmcap.cues import (
    CueConfig,
    CueExtractor,
    CueWarning,
    ForegroundConfig,
    extract_foreground,
    median_background,
    plate_model,
    subtractor_model,
)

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
            ext = CueExtractor.from_capture(cap, CueConfig())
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
    # as in tracking: the predicted pose is the prior (here the truth pose stands in for it)
    pose = None
    if synth is not None:
        tp = cap.truth_poses()
        pose = None if tp is None else tp[i]
    out["with_pose_prior"] = pose is not None
    for crop in (True, False):  # False: every stage on the whole image (the reference path)
        ext.crop = crop
        for threads in (1, 2):
            ext.threads = threads
            ext(0, images, pose)                               # warm-up (numba, pools)
            ext.timings.clear()
            for _ in range(repeats):
                ext(0, images, pose)
            stages = {}
            for k, v in ext.timings.items():
                per = 1.0 if k in ("total", "floor") else len(images)  # others: per camera
                a = np.asarray(v)
                arr = a.reshape(repeats, -1).sum(axis=1) if per > 1 and a.size % repeats == 0 \
                    else a
                stages[k] = {"median_ms": round(float(np.median(arr)), 2),
                             "min_ms": round(float(np.min(arr)), 2)}
            key = f"threads_{threads}" + ("" if crop else "_whole_image")
            out[key] = {"ms_per_frame_4_views": stages}
    ext.crop = True
    return out


def bench_synthetic(synth: Path, step: int) -> dict:
    from swarmcap.io.capture import open_capture

    cap = open_capture(synth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        ext = CueExtractor.from_capture(cap, CueConfig())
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


def _largest(m: np.ndarray) -> np.ndarray:
    n, lab, st, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
    return m if n <= 1 else lab == 1 + int(np.argmax(st[1:, cv2.CC_STAT_AREA]))


def bench_parsec() -> dict:
    """PARSEC sequenceB_2: model-guided foreground (``method="prior"``) vs PARSEC's FG maps.

    The prior is PARSEC's own 31-DOF cone body at ``InitialPose.txt`` (used for both frames;
    the person barely moves).  Baselines: the 2-frame median, the projected model itself.
    """
    from swarmcap.cues.background import prior_model
    from swarmcap.cues.prior import PriorConfig
    from swarmcap.io.parsec import open_parsec

    root = DATA / "parsec-bodytrack" / "sequenceB_2"
    if not root.exists():
        return {"skipped": f"{root} not found"}
    seq = open_parsec(root)
    out: dict = {"note": "IoU of our foreground vs PARSEC FGn. FGn holds spurious blobs "
                         "(desk objects, a mouse, monitor speckle); 'vs_gt_largest_cc' "
                         "compares with FGn's largest connected component only (extra "
                         "figure).", "acceptance": "IoU >= 0.7 per camera and frame"}
    cfg = ForegroundConfig(method="prior")
    t_ms = []
    for c in range(seq.n_cameras):
        sil = seq.silhouette(c)
        f = [seq.image(c, i) for i in range(seq.n_frames)]
        med, _ = median_background(f)
        row: dict = {}
        for i in range(seq.n_frames):
            gt = seq.fg(c, i)
            t0 = time.perf_counter()
            fg, _ = extract_foreground(f[i], prior_model(gt.shape), cfg, model_mask=sil)
            t_ms.append(1e3 * (time.perf_counter() - t0))
            gc, _ = extract_foreground(f[i], prior_model(gt.shape),
                                       replace(cfg, prior=PriorConfig(grabcut=True)),
                                       model_mask=sil)
            fg_med, _ = extract_foreground(f[i], plate_model(med, [f[i]]), ForegroundConfig())
            row[f"frame{i}"] = {"prior": round(iou(fg, gt), 3),
                                "prior_vs_gt_largest_cc": round(iou(fg, _largest(gt)), 3),
                                "prior_grabcut": round(iou(gc, gt), 3),
                                "model_silhouette_only": round(iou(sil, gt), 3),
                                "median_2frames": round(iou(fg_med, gt), 3),
                                "gt_fg_fraction": round(float(gt.mean()), 4)}
        out[f"Camera{c + 1}"] = row
    vals = [v["prior"] for k, r in out.items() if k.startswith("Camera") for v in r.values()]
    out["prior_min"] = min(vals)
    out["prior_mean"] = round(float(np.mean(vals)), 3)
    out["pass"] = bool(min(vals) >= 0.7)
    out["ms_per_view"] = round(float(np.median(t_ms)), 1)
    # sensitivity to the one size parameter (hole radius), reported, not tuned
    sens = {}
    for r in (12, 17, 22, 28):
        pc = replace(cfg, prior=PriorConfig(dilate_px=r))
        v = [iou(extract_foreground(seq.image(c, i), prior_model((480, 640)), pc,
                                    model_mask=seq.silhouette(c))[0], seq.fg(c, i))
             for c in range(seq.n_cameras) for i in range(seq.n_frames)]
        sens[f"dilate_px={r}"] = {"min": round(min(v), 3), "mean": round(float(np.mean(v)), 3)}
    out["sensitivity_dilate_px"] = sens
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


def pose2sim_camera(bal: list[np.ndarray], frames: list[int], sta: list[np.ndarray],
                    cam, xyz: np.ndarray, names, bg_every: int = 2, min_votes: int = 3,
                    exclude_radius: float = 0.15, model_radius: float = 0.10,
                    skel_radius: float = 0.10, use_static: bool = False,
                    op_name: str = "") -> dict:
    """One Pose2Sim camera: background from person-free samples, then ``method="prior"``.

    Background: per-pixel median of the balancing frames (every ``bg_every``-th given one)
    with the projected Pose2Sim skeleton (limb radius ``exclude_radius`` m) excluded; pixels
    with fewer than ``min_votes`` free samples are unknown and inpainted per frame.  The
    static-trial frames are *not* used by default: the T-posed person stands on the same
    spot, so they would vote the person into the never-free region.  Foreground: the prior
    method with the skeleton (radius ``model_radius`` m) as the model mask.
    """
    from swarmcap.cues.background import prior_model
    from swarmcap.cues.prior import skeleton_mask

    H, W = bal[0].shape[:2]
    samples = [bal[k] for k in range(0, len(bal), bg_every)]
    from swarmcap.io.openpose import BODY25B, read_openpose_json

    op_dir = DATA / "pose2sim_demo" / "balancing_trial" / "pose2d_openpose_body25b" / (
        f"{op_name}_json")
    op_ids = [BODY25B.get(n) for n in names]
    op_hits = op_tot = 0
    miss_2d_in = miss_2d_out = 0
    excl = [skeleton_mask(cam, xyz[frames[k]], names, radius=exclude_radius, size=(W, H))
            for k in range(0, len(bal), bg_every)]
    if use_static:
        for s in sta:
            g = np.zeros((H, W, 3), np.uint8)
            w = min(W, s.shape[1])
            g[:, :w] = s[:, :w]
            e = np.zeros((H, W), bool)
            e[:, w:] = True
            samples.append(g)
            excl.append(e)
    med, votes = median_background(samples, excl)
    model = prior_model((H, W), med, votes >= min_votes)
    cfg = ForegroundConfig(method="prior")
    hits = tot = 0
    area, ious, ms, per_kp = [], [], [], np.zeros(len(names))
    first = None
    for k, i in enumerate(frames):
        mm = skeleton_mask(cam, xyz[i], names, radius=model_radius, size=(W, H))
        t0 = time.perf_counter()
        fg, _ = extract_foreground(bal[k], model, cfg, model_mask=mm)
        ms.append(1e3 * (time.perf_counter() - t0))
        px = cam.project(xyz[i])
        ok = np.all(np.isfinite(px), axis=1)
        u = np.clip(np.round(px[:, 0]).astype(int), 0, W - 1)
        v = np.clip(np.round(px[:, 1]).astype(int), 0, H - 1)
        inside = fg[v, u] & ok
        hits += int(inside.sum())
        tot += int(ok.sum())
        per_kp += ok & ~inside
        area.append(float(fg.mean()))
        f_op = op_dir / f"{op_name}.{i:04d}.json"
        if f_op.is_file():
            people = read_openpose_json(f_op)
            if people:
                for j, oid in enumerate(op_ids):
                    if oid is None or people[0][oid, 2] <= 0.3:
                        continue
                    a, b = int(round(people[0][oid, 0])), int(round(people[0][oid, 1]))
                    if 0 <= a < W and 0 <= b < H:
                        op_tot += 1
                        op_hits += int(fg[b, a])
                        if ok[j] and not inside[j]:
                            miss_2d_in += int(fg[b, a])
                            miss_2d_out += int(not fg[b, a])
        sk = skeleton_mask(cam, xyz[i], names, radius=skel_radius, size=(W, H))
        ious.append(iou(fg, sk))
        if first is None:
            first = (bal[k], fg, u[ok], v[ok])
    return {"keypoints_inside": round(hits / max(tot, 1), 4), "keypoints": tot,
            "openpose_2d_inside": round(op_hits / max(op_tot, 1), 4),
            "openpose_2d_keypoints": op_tot,
            "projected_misses_whose_2d_detection_is_inside": miss_2d_in,
            "projected_misses_whose_2d_detection_is_outside": miss_2d_out,
            "mask_area_fraction": round(float(np.mean(area)), 4),
            "mask_area_fraction_max": round(float(np.max(area)), 4),
            f"iou_vs_skeleton_r{skel_radius:.2f}m": round(float(np.mean(ious)), 3),
            "unknown_background_fraction": round(float((votes < min_votes).mean()), 4),
            "ms_per_view": round(float(np.median(ms)), 1),
            "misses_by_keypoint": {n: int(c) for n, c in zip(names, per_kp, strict=True) if c},
            "_first": first}


def bench_pose2sim(out_dir: Path, step: int) -> dict:
    """Pose2Sim balancing trial: share of Pose2Sim's projected 3D keypoints inside our mask."""
    from swarmcap.io.calibration import check_image_size, load_rig
    from swarmcap.io.markers import read_trc

    root = DATA / "pose2sim_demo"
    if not root.exists():
        return {"skipped": f"{root} not found"}
    rig = load_rig(root / "calibration" / "Calib_qualisys.toml")
    trc = read_trc(root / "balancing_trial" / "pose3d_pose2sim_triangulated" /
                   "S00_P00_T01_BalancingTrial_0-100.trc")
    xyz = trc.xyz                                       # (T, 21, 3) world Z-up, m
    out: dict = {"frames_step": step, "acceptance": ">= 0.95 of projected keypoints inside",
                 "calibration": "Calib_qualisys.toml used as is (1080-wide videos: right "
                                "columns cropped, check_image_size)"}
    frames = list(range(0, min(100, len(xyz)), step))
    hits = tot = 0
    for c, cam in enumerate(rig):
        name = f"cam0{c + 1}"
        bal = _read_video(root / "balancing_trial" / "videos" / f"{name}.mp4", frames)
        H, W = bal[0].shape[:2]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            check_image_size(rig, cam.name, (W, H), name)
        r = pose2sim_camera(bal, frames, [], cam, xyz, trc.names, op_name=name)
        img, fg, u, v = r.pop("_first")
        vis = img.copy()
        vis[fg] = (0.5 * vis[fg] + np.array([0, 0, 128])).astype(np.uint8)
        for a, b in zip(u, v, strict=True):
            cv2.circle(vis, (int(a), int(b)), 8, (0, 255, 0), -1)
        out_dir.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(out_dir / f"pose2sim_{name}.png"), cv2.resize(vis, None, fx=0.25,
                                                                      fy=0.25))
        hits += round(r["keypoints_inside"] * r["keypoints"])
        tot += r["keypoints"]
        out[name] = r
        del bal
    out["keypoints_inside_all"] = round(hits / max(tot, 1), 4)
    oh = sum(round(out[f"cam0{c + 1}"]["openpose_2d_inside"]
                   * out[f"cam0{c + 1}"]["openpose_2d_keypoints"]) for c in range(len(rig)))
    ot = sum(out[f"cam0{c + 1}"]["openpose_2d_keypoints"] for c in range(len(rig)))
    out["openpose_2d_inside_all"] = round(oh / max(ot, 1), 4)
    out["note_openpose"] = ("the same keypoints as OpenPose detected them in the images "
                            "(confidence > 0.3): no calibration or triangulation in between; "
                            "the projected 3D keypoints sit 8-17 px (median per camera) from "
                            "these, cam03 the most")
    out["pass"] = bool(hits / max(tot, 1) >= 0.95)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--synth", type=Path, nargs="*", default=[Path("/tmp/cap_cues")],
                    help="Captures for the synthetic section (the first also times the cues).")
    ap.add_argument("--holdout-seeds", type=int, nargs="*", default=[7, 8, 9],
                    help="Extra 24-frame procedural captures (other subjects, clothes, rooms) "
                         "made in --work to show the spread over appearances.")
    ap.add_argument("--work", type=Path, default=Path("/tmp/bench_cues_work"))
    ap.add_argument("--speed-only", type=Path, nargs="*", default=None,
                    help="Only the speed section, on each of these captures (e.g. the 480x270 "
                         "and 960x540 captures of bench_track.py's --work), interleaved "
                         "with the whole-image path.")
    args = ap.parse_args()
    t0 = time.perf_counter()
    res: dict = {"machine": {"platform": platform.platform(), "processor": platform.processor(),
                             "cpus": os.cpu_count(), "opencv": cv2.__version__,
                             "load_avg": os.getloadavg()}}
    if args.speed_only is not None:
        res["speed"] = {}
        for p in args.speed_only:
            got = bench_speed(p, 5 if args.quick else 20)
            res["speed"][got["size"]] = got
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(res, indent=1))
        print(json.dumps(res, indent=1))
        return
    caps = [p for p in args.synth if (p / "capture.toml").exists()]
    synth = caps[0] if caps else None
    res["speed"] = bench_speed(synth, 5 if args.quick else 20)
    res["synthetic"] = ({p.name: bench_synthetic(p, 6 if args.quick else 2) for p in caps}
                        if caps else {"skipped": f"{args.synth} hold no capture (run "
                                                 "swarmcap synth)"})
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import make_capture

    hold = {}
    for s in args.holdout_seeds:
        p = make_capture(args.work / f"holdout_{s}", "gait", 24, (960, 540), s)
        hold[f"seed_{s}"] = bench_synthetic(p, 6 if args.quick else 3)
    res["synthetic_holdout"] = hold
    res["parsec"] = bench_parsec()
    res["vtest"] = bench_vtest(args.out.parent, 20 if args.quick else 80)
    res["pose2sim"] = bench_pose2sim(args.out.parent, 10 if args.quick else 1)
    res["seconds"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(res, indent=1))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    import swarmcap

    swarmcap.tune_openmp()  # libgomp's spin policy, before numba starts its threads
    main()
