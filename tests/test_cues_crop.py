"""The cropped cue stages equal the whole-image ones, bit for bit.

With a pose, :class:`swarmcap.cues.CueExtractor` computes every stage on boxes around the
person (``CueExtractor.crop``); the whole-image computation (``crop = False``) is the
reference.  The box forms of the stage functions are held to their whole-image forms here.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import gait_capture
from swarmcap.body import SEGMENTS
from swarmcap.cues import CueConfig, CueExtractor, ForegroundConfig, plate_model
from swarmcap.cues.background import classify_levels, classify_levels_reference
from swarmcap.cues.edges import dilate_disk, dilate_disk_box
from swarmcap.cues.floor import FloorMaps, confirm_floor_shadows
from swarmcap.cues.masks import crop_of
from swarmcap.cues.skin import SKIN_REGION_SEGMENTS, segment_masks, segment_masks_box


@pytest.fixture(scope="module")
def capture(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    from swarmcap.io.capture import open_capture

    return open_capture(gait_capture(tmp_path_factory.mktemp("crop") / "capture", 6,
                                     (320, 180), 4))


def _paste(box: tuple[int, int, int, int], sub: np.ndarray, shape: tuple[int, int]
           ) -> np.ndarray:
    return crop_of(sub, box, (0, 0, shape[1], shape[0]))


def test_crop_of_reads_any_box() -> None:
    src = np.arange(12, dtype=np.uint8).reshape(3, 4) + 1
    out = crop_of(src, (2, 1, 6, 4), (0, 0, 5, 3), fill=0)
    want = np.zeros((3, 5), np.uint8)
    want[1:3, 2:5] = src[0:2, 0:3]
    np.testing.assert_array_equal(out, want)
    assert crop_of(src, (0, 0, 4, 3), (10, 10, 12, 11)).sum() == 0


@pytest.mark.parametrize("r", [1, 3, 8, 9, 12, 25, 40])
def test_dilate_disk_box_equals_dilate_disk(r: int) -> None:
    rng = np.random.default_rng(r)
    H, W = 120, 170
    for _ in range(4):
        mask = np.zeros((H, W), bool)
        y, x = rng.integers(-10, H), rng.integers(-10, W)   # also at / beyond the border
        mask[max(0, y):y + rng.integers(1, 40), max(0, x):x + rng.integers(1, 50)] = True
        mask &= rng.random((H, W)) < 0.7
        want = dilate_disk(mask, r)
        # given on a box holding the mask (its bounding box, or more)
        ys, xs = np.nonzero(mask)
        if ys.size == 0:
            assert dilate_disk_box(mask, (0, 0), (W, H), r) is None
            continue
        grow = int(rng.integers(0, 5))
        box = (max(0, xs.min() - grow), max(0, ys.min() - grow),
               min(W, xs.max() + 1 + grow), min(H, ys.max() + 1 + grow))
        got = dilate_disk_box(mask[box[1]:box[3], box[0]:box[2]], box[:2], (W, H), r)
        assert got is not None
        np.testing.assert_array_equal(_paste(got[0], got[1], (H, W)), want)


def test_segment_masks_box_equals_segment_masks(capture) -> None:  # type: ignore[no-untyped-def]
    from swarmcap.cues.skin import project_cuboids

    rng = np.random.default_rng(0)
    poses = capture.truth_poses()
    for cam in capture.rig:
        for k, pose in enumerate(poses):
            p = np.array(pose, np.float64)
            if k % 2:   # pushed towards / beyond the image border
                p[:2] += rng.normal(0, 1.5, 2)
            proj = project_cuboids(cam, p, capture.shape)
            for segs in (SEGMENTS, SKIN_REGION_SEGMENTS):
                want = segment_masks(cam, p, capture.shape, segs, proj)
                got = segment_masks_box(cam, capture.shape, segs, proj)
                if got is None:
                    assert not want.any()
                    continue
                np.testing.assert_array_equal(_paste(got[0], got[1], want.shape), want)


def test_classify_crop_equals_whole_image(capture) -> None:  # type: ignore[no-untyped-def]
    img = capture.frame(1, 3)
    model = plate_model(capture.background(1), [capture.frame(1, 0)])
    cfg = ForegroundConfig()
    H, W = img.shape[:2]
    for roi in [(0, 0, W, H), (40, 10, 200, 170), (150, 0, 320, 60)]:
        fg, sh = classify_levels(img, model, cfg, roi)
        cf, cs = classify_levels(img, model, cfg, roi, crop=True)
        x0, y0, x1, y1 = roi
        np.testing.assert_array_equal(cf, fg[y0:y1, x0:x1])
        np.testing.assert_array_equal(cs, sh[y0:y1, x0:x1])
        assert not fg.sum() - cf.sum() and not (sh > 0).sum() - (cs > 0).sum()
        rf, rs = classify_levels_reference(img, model, cfg, roi)
        assert (rf != fg).mean() < 1e-3 and (rs != sh).mean() < 1e-3


def test_floor_check_on_crops_equals_whole_images(capture) -> None:  # type: ignore[no-untyped-def]
    cfg = ForegroundConfig()
    rig = capture.rig
    ext = CueExtractor.from_capture(capture, CueConfig(fg=cfg))
    pose = capture.truth_poses()[2]
    rois = [ext.roi_box(c, ext.prior_box(c, pose)) for c in range(len(rig))]
    rng = np.random.default_rng(1)
    full, crops = [], []
    for c in range(len(rig)):
        img = capture.frame(c, 2)
        m = ext.models[c]
        assert m is not None
        f, sh = classify_levels(img, m, cfg, rois[c])
        cf, cs = classify_levels(img, m, cfg, rois[c], crop=True)
        roi = rois[c]
        assert roi is not None
        x0, y0, x1, y1 = roi
        np.testing.assert_array_equal(cf, f[y0:y1, x0:x1])
        np.testing.assert_array_equal(cs, sh[y0:y1, x0:x1])
        h, w = cs.shape                            # deep shadow blobs (4 × 4), some vote
        r = np.kron(rng.random((h // 4 + 1, w // 4 + 1)), np.ones((4, 4)))[:h, :w]
        cs[(r < 0.1) & (cf == 0)] = 2
        cs[(r > 0.1) & (r < 0.3) & (cf == 0)] = 0
        sh[y0:y1, x0:x1] = cs
        full.append((f, sh))
        crops.append((cf, cs))
    n1 = confirm_floor_shadows(FloorMaps(rig), [f for f, _ in full], [s for _, s in full], 3,
                               rois)
    n2 = confirm_floor_shadows(FloorMaps(rig), [f for f, _ in crops], [s for _, s in crops],
                               3, rois, cropped=True,
                               map_fn=lambda fn, cs: [fn(c) for c in reversed(cs)][::-1])
    assert n1 == n2 and sum(n1) > 0
    for c, roi in enumerate(rois):
        assert roi is not None
        x0, y0, x1, y1 = roi
        np.testing.assert_array_equal(crops[c][0], full[c][0][y0:y1, x0:x1])
        np.testing.assert_array_equal(crops[c][1], full[c][1][y0:y1, x0:x1])


@pytest.mark.parametrize("threads", [1, 2])
def test_extractor_crops_equal_whole_images(capture, threads: int) -> None:  # type: ignore[no-untyped-def]
    """The default (cropped) path against ``crop = False``: every cue, every camera."""
    ext = CueExtractor.from_capture(capture, CueConfig())
    ref = CueExtractor.from_capture(capture, CueConfig())
    ref.crop = False
    ext.threads = threads
    ext.parallel_min_px = 0                        # the pool, even for these small images
    poses = capture.truth_poses()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, pose in enumerate(poses):
            p = np.array(pose, np.float64)
            if i >= 4:                             # a poor prediction: the prior off the
                p[:2] += 0.4 * (i - 3)             # person, out of some views
            a = ext(i, [capture.frame(c, i) for c in range(len(capture.rig))], p)
            b = ref(i, [capture.frame(c, i) for c in range(len(capture.rig))], p)
            assert a.valid.any() or i >= 4
            for k in ("fg", "parts", "skin", "edges", "edge_dist", "valid", "sizes"):
                np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
            one = ext.camera_cues(0, i, capture.frame(0, i), p)   # (no floor check)
            two = ref.camera_cues(0, i, capture.frame(0, i), p)
            assert (one is None) == (two is None)
            if one is not None and two is not None:
                for k in one:
                    np.testing.assert_array_equal(one[k], two[k], err_msg=k)


def test_extractor_crops_equal_no_roi_on_a_clean_scene(capture) -> None:  # type: ignore[no-untyped-def]
    """On this synthetic scene nothing but the person differs from the plates, so the ROI
    changes nothing: the cropped path equals the whole-image one without ROI
    (``roi_pad < 0``) on the person's cues."""
    ext = CueExtractor.from_capture(capture, CueConfig())
    ref = CueExtractor.from_capture(capture, CueConfig(roi_pad=-1.0))
    i = 3
    pose = capture.truth_poses()[i]
    imgs = [capture.frame(c, i) for c in range(len(capture.rig))]
    a, b = ext(i, imgs, pose), ref(i, imgs, pose)
    assert a.valid.all() and b.valid.all()
    for k in ("fg", "parts", "skin", "edges", "edge_dist"):
        same = (getattr(a, k) == getattr(b, k)).mean()
        assert same > 0.999, (k, same)


def test_extractor_without_pose_is_unchanged_by_crop(capture) -> None:  # type: ignore[no-untyped-def]
    ext = CueExtractor.from_capture(capture, CueConfig())
    ref = CueExtractor.from_capture(capture, CueConfig())
    ref.crop = False
    imgs = [capture.frame(c, 1) for c in range(len(capture.rig))]
    a, b = ext(1, imgs), ref(1, imgs)
    for k in ("fg", "parts", "skin", "edges", "edge_dist", "valid"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
