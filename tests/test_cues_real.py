"""Model-guided foreground (``method="prior"``) on real footage: PARSEC and Pose2Sim.

Skipped when ``../shared/data`` is absent.  The full figures are in
``benchmarks/bench_cues.py`` (``parsec`` and ``pose2sim`` sections).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmcap.cues import CueConfig, CueExtractor, CueWarning, ForegroundConfig
from swarmcap.cues.background import extract_foreground, median_background, prior_model
from swarmcap.cues.prior import PriorConfig, prior_foreground, skeleton_mask

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SEQ = DATA / "parsec-bodytrack" / "sequenceB_2"
P2S = DATA / "pose2sim_demo"


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(int((a | b).sum()), 1))


def test_prior_foreground_toy_no_plate():
    """A textured-free gradient scene: a person-shaped blob is found around a rough prior."""
    H, W = 240, 320
    yy, xx = np.mgrid[:H, :W]
    bg = (60 + 0.3 * xx + 0.2 * yy).astype(np.uint8)
    rng = np.random.default_rng(0)
    img = np.clip(bg + rng.normal(0, 2, bg.shape), 0, 255).astype(np.uint8)
    truth = np.zeros((H, W), np.uint8)
    cv2.ellipse(truth, (160, 120), (25, 70), 0, 0, 360, 1, -1)
    img[truth > 0] = 190
    model = np.zeros((H, W), np.uint8)
    cv2.ellipse(model, (163, 122), (22, 66), 3, 0, 360, 1, -1)     # pose error of a few px
    r = prior_foreground(img, model > 0, PriorConfig())
    assert iou(r.fg, truth > 0) > 0.9
    assert not r.fg[~r.hole].any()
    empty = prior_foreground(img, np.zeros((H, W), bool))
    assert not empty.fg.any()
    # downscaled path gives about the same answer
    big = cv2.resize(img, (W * 4, H * 4), interpolation=cv2.INTER_NEAREST)
    bm = cv2.resize(model, (W * 4, H * 4), interpolation=cv2.INTER_NEAREST) > 0
    rb = prior_foreground(big, bm, PriorConfig(max_rows=480))
    assert rb.fg.shape == big.shape
    assert iou(rb.fg, cv2.resize(truth, (W * 4, H * 4), interpolation=cv2.INTER_NEAREST) > 0) > 0.85


def test_prior_method_in_extractor_needs_pose():
    models = [prior_model((60, 80)), prior_model((60, 80))]
    ext = CueExtractor(models, CueConfig(fg=ForegroundConfig(method="prior")))
    img = np.full((60, 80, 3), 100, np.uint8)
    with pytest.warns(CueWarning, match="needs a pose"):
        cues = ext(0, [img, img])
    assert not cues.valid.any()
    fg, _ = extract_foreground(img, models[0], ForegroundConfig(method="prior"))
    assert not fg.any()


@pytest.mark.skipif(not SEQ.exists(), reason=f"PARSEC data not found at {SEQ}")
def test_parsec_prior_foreground_iou():
    """sequenceB_2, both frames, every camera: IoU vs PARSEC's FG maps >= 0.7 (acceptance)."""
    from swarmcap.io.parsec import open_parsec

    seq = open_parsec(SEQ)
    cfg = ForegroundConfig(method="prior")
    ious = {}
    for c in range(seq.n_cameras):
        sil = seq.silhouette(c)
        for i in range(seq.n_frames):
            fg, _ = extract_foreground(seq.image(c, i), prior_model((480, 640)), cfg,
                                       model_mask=sil)
            ious[(c + 1, i)] = iou(fg, seq.fg(c, i))
    assert min(ious.values()) >= 0.7, ious
    # a 2-frame median cannot work here (the person barely moves)
    med, _ = median_background([seq.image(0, 0), seq.image(0, 1)])
    assert np.abs(med.astype(int)[..., 0] - seq.image(0, 0)).mean() < 2


@pytest.mark.skipif(not P2S.exists(), reason=f"Pose2Sim demo not found at {P2S}")
def test_pose2sim_keypoints_inside_mask():
    """Balancing trial, 2 cameras, frames 0..40: background from person-free samples plus
    inpainting, prior = projected Pose2Sim skeleton; most keypoints fall in a small mask."""
    from swarmcap.io.calibration import load_rig
    from swarmcap.io.markers import read_trc

    rig = load_rig(P2S / "calibration" / "Calib_qualisys.toml")
    trc = read_trc(P2S / "balancing_trial" / "pose3d_pose2sim_triangulated" /
                   "S00_P00_T01_BalancingTrial_0-100.trc")
    raw = np.loadtxt(P2S / "balancing_trial" / "pose3d_pose2sim_triangulated" /
                     "S00_P00_T01_BalancingTrial_0-100.trc", skiprows=5, max_rows=1)
    assert np.allclose(trc.xyz[0], raw[2:].reshape(21, 3)[:, [2, 0, 1]])   # world = (Z, X, Y)
    frames = list(range(0, 41, 4))
    for c in (1, 3):                                   # cam02 (VP9, 1080 wide), cam04
        cap = cv2.VideoCapture(str(P2S / "balancing_trial" / "videos" / f"cam0{c + 1}.mp4"))
        imgs = []
        for k in range(frames[-1] + 1):
            ok, f = cap.read()
            assert ok
            if k in frames:
                imgs.append(cv2.resize(f, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA))
        cap.release()
        H, W = imgs[0].shape[:2]
        cam = rig[c].with_size((rig[c].size[0] // 2, rig[c].size[1] // 2))
        ex = [skeleton_mask(cam, trc.xyz[i], trc.names, radius=0.15, size=(W, H))
              for i in frames]
        med, votes = median_background(imgs, ex)
        model = prior_model((H, W), med, votes >= 3)
        hits = tot = 0
        area = []
        for k, i in enumerate(frames[::2]):
            mm = skeleton_mask(cam, trc.xyz[i], trc.names, radius=0.10, size=(W, H))
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                fg, _ = extract_foreground(imgs[2 * k], model, ForegroundConfig(method="prior"),
                                           model_mask=mm)
            px = cam.project(trc.xyz[i])
            u = np.clip(np.round(px[:, 0]).astype(int), 0, W - 1)
            v = np.clip(np.round(px[:, 1]).astype(int), 0, H - 1)
            hits += int(fg[v, u].sum())
            tot += len(u)
            area.append(fg.mean())
        assert hits / tot >= 0.85, (c, hits / tot)
        assert max(area) < 0.25, area                  # not a trivially huge mask
