"""``swarmcap cues`` on a tiny synthetic capture, the cue cache, and a real-footage check."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture(scope="module")
def tiny_capture(tmp_path_factory):
    import swarmcap.synth.capture_writer as synth
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.rigs import rig_from_spec

    out = tmp_path_factory.mktemp("cap") / "capture"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        synth.write_capture(out, procedural_gait(3, 24.0), rig_from_spec("paper", (320, 180)),
                            seed=1, threads=1)
    return out


def test_cues_command_writes_images_preview_timing(tiny_capture, tmp_path):
    from swarmcap.cli import main

    out = tmp_path / "cues"
    rc = main(["cues", str(tiny_capture), "--frames", "0:2", "--out", str(out),
               "--no-progress", "--threads", "1"])
    assert rc == 0
    cams = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert len(cams) == 4
    for kind in ("foreground", "skin", "parts", "edges"):
        assert (out / cams[0] / kind / "000001.png").exists()
    parts = cv2.imread(str(out / cams[0] / "parts" / "000000.png"), cv2.IMREAD_UNCHANGED)
    assert parts.dtype == np.uint8 and parts.max() <= 3
    timing = json.loads((out / "timing.json").read_text())
    assert {"foreground", "skin", "parts", "edges"} <= set(timing["ms_per_camera"])
    assert any((out / c / "preview.png").exists() for c in cams)


def test_cues_command_bad_method_exit_2(tiny_capture):
    from swarmcap.cli import main

    assert main(["cues", str(tiny_capture), "--method", "nope", "--no-progress"]) == 2


def test_extractor_from_capture_accuracy_and_cache(tiny_capture, tmp_path):
    from swarmcap.cues import CueExtractor, CueWarning
    from swarmcap.io.capture import open_capture

    cap = open_capture(tiny_capture)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        ext = CueExtractor.from_capture(cap, cache_dir=tmp_path / "cache")
    assert ext.cache_dir is not None and ext.models[0] is not None
    a = ext.cached(cap, 1)
    assert (ext.cache_dir / "000001.npz").exists()
    b = ext.cached(cap, 1)
    np.testing.assert_array_equal(a.fg, b.fg)
    ious = []
    for c in range(len(cap.rig)):
        tm = cap.truth_mask(c, 1)
        if tm is not None and tm.sum() > 50:
            ious.append((a.fg[c] & tm).sum() / (a.fg[c] | tm).sum())
    assert ious and min(ious) > 0.8           # 320×180: thin limbs, blurred outline


def _ext(cap, **kw):
    from dataclasses import replace

    from swarmcap.cues import CueConfig, CueExtractor, CueWarning

    cfg = CueConfig(**{k: v for k, v in kw.items() if k != "fg"})
    if "fg" in kw:
        cfg = replace(cfg, fg=replace(cfg.fg, **kw["fg"]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        return CueExtractor.from_capture(cap, cfg)


def test_floor_check_roi_and_threads_on_a_rendered_capture(tiny_capture):
    """The multi-view floor-shadow check runs (with a rig), keeps the cast shadow out, and
    the region of interest and threads do not change the result."""
    from swarmcap.io.capture import open_capture

    cap = open_capture(tiny_capture)
    pose = cap.truth_poses()[1]
    imgs = [cap.frame(c, 1) for c in range(len(cap.rig))]
    on = _ext(cap)
    assert on.uses_floor_check()
    a = on(1, imgs, pose)
    assert on.timings["floor"]
    full = _ext(cap, roi_pad=-1.0)(1, imgs, pose)
    np.testing.assert_array_equal(a.fg, full.fg)
    on.threads = 2
    np.testing.assert_array_equal(on(1, imgs, pose).fg, a.fg)
    off = _ext(cap, fg={"floor_shadows": False})
    assert not off.uses_floor_check()
    b = off(1, imgs, pose)
    for c in range(len(cap.rig)):
        tm, ts = cap.truth_mask(c, 1), cap.truth_shadow(c, 1)
        if tm is None or tm.sum() < 50:
            continue
        iou_on = (a.fg[c] & tm).sum() / (a.fg[c] | tm).sum()
        iou_off = (b.fg[c] & tm).sum() / (b.fg[c] | tm).sum()
        assert iou_on >= iou_off - 0.02
        if ts is not None and ts.sum():
            assert (a.fg[c] & ts).sum() <= 0.05 * ts.sum()


def test_floor_path_bad_input_gives_warning_and_empty_cue(tiny_capture):
    from swarmcap.cues import CueWarning
    from swarmcap.io.capture import open_capture

    cap = open_capture(tiny_capture)
    ext = _ext(cap)
    imgs = [cap.frame(c, 1) for c in range(len(cap.rig))]
    imgs[2] = np.zeros_like(imgs[2])                      # a black frame
    imgs[3] = imgs[3][:50]                                # the wrong size
    name2, name3 = cap.rig.names[2], cap.rig.names[3]
    with pytest.warns(CueWarning) as rec:
        cues = ext(1, imgs, cap.truth_poses()[1])
    text = " ".join(str(w.message) for w in rec)
    assert f"camera '{name2}' frame 1" in text and "black" in text
    assert f"camera '{name3}' frame 1" in text and "expected" in text
    assert cues.valid.tolist() == [True, True, False, False]
    assert not cues.fg[2].any() and not cues.fg[3].any()


@pytest.mark.skipif(not (DATA / "single_view_people_walking" / "opencv_vtest.avi").exists(),
                    reason="../shared/data/single_view_people_walking absent")
def test_median_and_mog2_on_real_street_footage():
    from swarmcap.cues import (
        ForegroundConfig,
        extract_foreground,
        median_background,
        plate_model,
        subtractor_model,
    )

    cap = cv2.VideoCapture(str(DATA / "single_view_people_walking" / "opencv_vtest.avi"))
    frames = [cap.read()[1] for _ in range(24)][::2]
    cap.release()
    med, _ = median_background(frames)
    cfg = ForegroundConfig(min_blob_frac=0.0, near_frac=10.0)
    fg_med, _ = extract_foreground(frames[-1], plate_model(med, frames[:2]), cfg)
    mog = subtractor_model("mog2", frames[:-1])
    fg_mog, _ = extract_foreground(frames[-1], mog, ForegroundConfig(method="mog2"))
    assert 0.002 < fg_med.mean() < 0.1 and fg_mog.shape == fg_med.shape
