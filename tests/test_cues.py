"""Image cues on small constructed images: foreground, shadows, skin, legs, edges, extractor."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from swarmcap.body.labels import PartLabel
from swarmcap.cues import (
    CueConfig,
    CueExtractor,
    CueWarning,
    ForegroundConfig,
    FrameCues,
    SkinModel,
    classify,
    clean_mask,
    edge_distance,
    extract_foreground,
    grabcut_refine,
    label_parts,
    leg_mask,
    median_background,
    plate_model,
    subtractor_model,
)
from swarmcap.cues.background import (
    classify_levels,
    classify_levels_reference,
    fill_holes,
)


def toy_scene(W: int = 320, H: int = 180, seed: int = 0, dx: int = 0, noise: float = 2.5,
              shadow: float = 0.55):
    """Textured background, a person of cuboid-ish parts, a floor shadow, sensor noise.

    Returns frame, clean plate (noisy), truth mask, truth parts (0..3), truth shadow.
    """
    rng = np.random.default_rng(seed)
    bg = rng.integers(40, 200, size=(H // 8 + 1, W // 8 + 1, 3)).astype(np.uint8)
    bg = cv2.GaussianBlur(cv2.resize(bg, (W, H), interpolation=cv2.INTER_LINEAR), (0, 0), 2)
    img = bg.astype(np.float32)
    s = H / 540.0
    cx = W / 2 / s + dx
    mask = np.zeros((H, W), np.uint8)
    parts = np.zeros((H, W), np.uint8)
    sh = np.zeros((H, W), np.uint8)
    cv2.ellipse(sh, (int((cx + 90) * s), int(470 * s)), (int(90 * s), int(20 * s)), 0, 0, 360,
                1, -1)
    img[sh > 0] *= shadow

    def poly(lbl, colour, pts):
        m = np.zeros((H, W), np.uint8)
        p = np.array([(cx + x, y) for x, y in pts]) * s
        cv2.fillConvexPoly(m, np.round(p).astype(np.int32), 1)
        img[m > 0] = colour
        mask[m > 0] = 1
        parts[m > 0] = lbl

    shirt, trousers, skin = (150, 60, 40), (40, 40, 90), (120, 150, 210)
    poly(3, shirt, [(-40, 140), (40, 140), (35, 270), (-35, 270)])
    poly(1, trousers, [(-35, 270), (-5, 270), (-10, 480), (-35, 480)])
    poly(1, trousers, [(5, 270), (35, 270), (40, 480), (12, 480)])
    poly(3, shirt, [(-58, 145), (-40, 145), (-45, 215), (-63, 215)])
    poly(2, skin, [(-63, 215), (-45, 215), (-50, 285), (-68, 285)])
    poly(3, shirt, [(40, 145), (58, 145), (63, 215), (45, 215)])
    poly(2, skin, [(45, 215), (63, 215), (68, 285), (50, 285)])
    poly(2, (110, 140, 200), [(-18, 90), (18, 90), (18, 138), (-18, 138)])
    poly(3, (30, 40, 60), [(-19, 80), (19, 80), (19, 92), (-19, 92)])
    img += rng.normal(0, noise, img.shape).astype(np.float32)
    frame = np.clip(img, 0, 255).astype(np.uint8)
    plate = np.clip(bg + rng.normal(0, noise, bg.shape), 0, 255).astype(np.uint8)
    return frame, plate, mask.astype(bool), parts, (sh > 0) & (mask == 0)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


@pytest.fixture(scope="module")
def scene():
    return toy_scene()


# ---------------------------------------------------------------- foreground

def test_horprasert_shadow_is_not_foreground(scene):
    frame, plate, mask, _, shadow = scene
    model = plate_model(plate, [frame])
    assert 1.5 <= model.sigma < 6
    raw, sh = classify(frame, model, ForegroundConfig())
    assert (raw & shadow).sum() / shadow.sum() < 0.02
    assert (sh & shadow).sum() / shadow.sum() > 0.9
    fg, _ = extract_foreground(frame, model, ForegroundConfig())
    assert iou(fg, mask) > 0.95
    assert (fg & shadow).sum() / shadow.sum() < 0.05


@pytest.mark.parametrize("seed", [0, 3])
def test_horprasert_kernel_matches_numpy_reference(seed):
    """The numba colour test equals its NumPy reference pixel for pixel (both float32; the
    kernel's fastmath could only move pixels within ulps of a threshold, and none is here)."""
    frame, plate, *_ = toy_scene(seed=seed, shadow=0.5 + 0.08 * seed)
    rng = np.random.default_rng(seed)
    noise = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    near = np.clip(noise.astype(int) + rng.integers(-30, 31, noise.shape), 0, 255)
    cases = [(frame, plate_model(plate, [frame])),
             (noise, plate_model(near.astype(np.uint8), sigma=2.0))]
    cfgs = [ForegroundConfig(),
            ForegroundConfig(k_cand=0.5, k_cd=2.0, k_br=2.0, tan_cd=0.2, shadow_deep=0.95),
            ForegroundConfig(bright_tol=0.0, shadow_lo=0.3, sigma_min=4.0)]
    seen = set()
    for img, model in cases:
        for cfg in cfgs:
            for roi in (None, (37, 11, 150, 100)):
                fg, sh = classify_levels(img, model, cfg, roi)
                fg_ref, sh_ref = classify_levels_reference(img, model, cfg, roi)
                np.testing.assert_array_equal(fg, fg_ref)
                np.testing.assert_array_equal(sh, sh_ref)
                seen |= {f"fg{v}" for v in np.unique(fg)} | {f"sh{v}" for v in np.unique(sh)}
    assert seen == {"fg0", "fg1", "sh0", "sh1", "sh2"}     # every outcome was compared


def test_dark_object_is_foreground_not_shadow():
    plate = np.full((60, 80, 3), 150, np.uint8)
    frame = plate.copy()
    frame[20:40, 30:50] = 30                      # same chromaticity, alpha 0.2 < shadow_lo
    frame[5:15, 5:15] = 100                       # alpha 0.67: a shadow
    raw, sh = classify(frame, plate_model(plate, sigma=2.0), ForegroundConfig())
    assert raw[20:40, 30:50].all() and not raw[5:15, 5:15].any()
    assert sh[5:15, 5:15].all()


def test_clean_mask_blob_selection():
    raw = np.zeros((180, 320), bool)
    raw[40:150, 100:140] = True                   # person
    raw[60:72, 145:152] = True                    # detached hand, near
    raw[10:20, 290:300] = True                    # far blob
    raw[100:104, 10:14] = True                    # speck
    raw[90:95, 115:120] = False                   # small hole
    cfg = ForegroundConfig()
    out = clean_mask(raw, cfg)
    assert out[40:150, 100:140].all()             # hole filled
    assert out[62:68, 146:149].all()
    assert not out[10:20, 290:300].any() and not out[100:104, 10:14].any()
    prior = np.zeros_like(raw)
    prior[0:30, 280:320] = True                   # with a prior only the far blob survives
    out2 = clean_mask(raw, cfg, prior)
    assert out2[12:18, 292:298].all() and not out2[40:150, 100:140].any()


def test_fill_holes_keeps_large_holes():
    m = np.zeros((50, 50), bool)
    m[5:45, 5:45] = True
    m[10:30, 10:30] = False                        # 400 px hole
    m[35:37, 35:37] = False                        # 4 px hole
    out = fill_holes(m, 50)
    assert out[35:37, 35:37].all() and not out[10:30, 10:30].any()


def test_median_background_with_exclusion():
    H, W = 40, 50
    bg = np.full((H, W, 3), 100, np.uint8)
    frames, excl = [], []
    for k in range(5):
        f = bg.copy()
        f[10:30, 10:30] = 250                      # the person sits there in every frame...
        f[10:30, 10 + 4 * k:30 + 4 * k] = 250       # ...and moves
        e = np.zeros((H, W), bool)
        e[10:30, 10 + 4 * k:30 + 4 * k] = True
        e[10:30, 10:30] = True
        if k == 4:                                 # in the last frame the person left
            f = bg.copy()
            e[:] = False
        frames.append(f)
        excl.append(e)
    plain, _ = median_background(frames)
    assert (plain[15, 15] == 250).all()            # a plain median shows the person
    med, votes = median_background(frames, excl)
    assert (med[15, 15] == 100).all() and votes[15, 15] == 1
    assert (med[0, 0] == 100).all() and votes[0, 0] == 5


def test_grabcut_refine_recovers_eroded_mask(scene):
    frame, _, mask, _, _ = scene
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    shrunk = cv2.erode(mask.astype(np.uint8), k).astype(bool)
    out = grabcut_refine(frame, shrunk, iters=2, band_px=6)
    assert iou(out, mask) > iou(shrunk, mask) - 0.02
    assert out.shape == mask.shape


@pytest.mark.parametrize("method", ["mog2", "knn"])
def test_opencv_baselines_run(method):
    frames = [toy_scene(dx=8 * k, seed=k)[0] for k in range(6)]
    model = subtractor_model(method, frames[:5], history=50)
    fg, _ = extract_foreground(frames[5], model, ForegroundConfig(method=method))
    truth = toy_scene(dx=40, seed=5)[2]
    assert fg.shape == truth.shape and fg.any()


# ---------------------------------------------------------------- skin, legs, edges

def test_skin_precision_recall_and_roundtrip(scene, tmp_path):
    frame, _, mask, parts, _ = scene
    model = SkinModel.learn([frame], [parts == 2], [(parts == 1) | (parts == 3)])
    sk = model.detect(frame, mask)
    truth = parts == 2
    assert (sk & truth).sum() / max(sk.sum(), 1) > 0.9
    assert (sk & truth).sum() / truth.sum() > 0.9
    assert not (sk & ~mask).any()
    model.save(tmp_path / "skin_histogram.npy")
    back = SkinModel.load(tmp_path / "skin_histogram.npy")
    np.testing.assert_array_equal(back.prob, model.prob)
    assert back.prob.shape == (16, 16)


def test_leg_mask_fraction_rule():
    fg = np.zeros((100, 60), bool)
    fg[10:90, 20:40] = True
    legs = leg_mask(fg, leg_frac=0.5)
    assert legs[51:90, 20:40].all() and not legs[10:49].any()
    parts = label_parts(fg, np.zeros_like(fg), legs)
    assert set(np.unique(parts)) == {0, 1, 3}


def test_leg_mask_with_camera_and_pose():
    from swarmcap.body import shape_from_height, zero_pose
    from swarmcap.camera import Camera

    # camera 4 m in front of the subject (who faces +X), looking along -X, level
    R = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
    C = np.array([4.0, 0.0, 1.0])
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    cam = Camera("c", (320, 240), K, np.zeros(5), R, -R @ C)
    shape = shape_from_height(1.75)
    pose = zero_pose(1.75) if callable(zero_pose) else None
    hip_px = cam.project(np.asarray(pose[:3]))
    fg = np.zeros((240, 320), bool)
    fg[20:230, 140:180] = True
    legs = leg_mask(fg, cam, pose)
    v = int(round(hip_px[1]))
    assert legs[v + 2:230, 140:180].all() and not legs[20:v - 1].any()
    assert shape is not None


def test_edge_distance_exact_under_cap():
    rng = np.random.default_rng(1)
    gray = np.full((300, 700), 60, np.uint8)
    gray[100:200, 300:340] = 200
    gray = (gray + rng.integers(0, 3, gray.shape)).astype(np.uint8)
    fg = np.zeros(gray.shape, bool)
    fg[100:200, 300:340] = True
    edges, dist = edge_distance(gray, fg, (300, 100, 340, 200))
    assert edges.any() and dist.dtype == np.uint8
    assert dist[edges].max() == 0
    full = cv2.distanceTransform((~edges).astype(np.uint8) * 255, cv2.DIST_L2, 5)
    np.testing.assert_array_equal(dist, cv2.convertScaleAbs(full))
    assert dist[:, 0].max() == 255 and dist[150, 420] >= 79
    e2, d2 = edge_distance(gray, fg, None)
    assert not e2.any() and (d2 == 255).all()


# ---------------------------------------------------------------- extractor

def _extractor(scene, threads=1, **kw):
    frame, plate, _, parts, _ = scene
    small = cv2.resize(plate, (160, 90))
    skin = SkinModel.learn([frame], [parts == 2], [(parts == 1) | (parts == 3)])
    models = [plate_model(plate, [frame]), plate_model(small, sigma=2.5)]
    return CueExtractor(models, CueConfig(**kw), skin, threads=threads)


def test_extractor_shapes_padding_and_figures(scene):
    frame, _, mask, parts, shadow = scene
    ext = _extractor(scene)
    small_frame = cv2.resize(frame, (160, 90), interpolation=cv2.INTER_AREA)
    cues = ext(3, [frame, small_frame])
    assert cues.fg.shape == (2, 180, 320) and cues.parts.dtype == np.uint8
    assert cues.edge_dist.dtype == np.uint8 and cues.valid.all() and cues.frame == 3
    np.testing.assert_array_equal(cues.sizes, [[320, 180], [160, 90]])
    assert not cues.fg[1, 90:].any() and not cues.fg[1, :, 160:].any()
    assert (cues.edge_dist[1, 90:] == 255).all()
    assert iou(cues.fg[0], mask) > 0.95
    p = cues.parts[0]
    assert iou(p == PartLabel.LEGS, parts == 1) > 0.85
    sk, ts = p == PartLabel.SKIN, parts == 2
    assert (sk & ts).sum() / sk.sum() > 0.85 and (sk & ts).sum() / ts.sum() > 0.8
    assert set(ext.timing_summary()) >= {"foreground", "skin", "parts", "edges", "total"}


def test_extractor_threads_identical(scene):
    frame = scene[0]
    small = cv2.resize(frame, (160, 90), interpolation=cv2.INTER_AREA)
    a = _extractor(scene, threads=1)(0, [frame, small])
    b = _extractor(scene, threads=2)(0, [frame, small])
    for k in ("fg", "parts", "edge_dist", "valid"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_extractor_close_stops_its_threads(scene):
    import gc
    import threading

    gc.collect()
    before = set(threading.enumerate())

    def workers() -> list[threading.Thread]:
        return [t for t in threading.enumerate() if t.name.startswith("cues") and t not in before]

    frame = scene[0]
    small = cv2.resize(frame, (160, 90), interpolation=cv2.INTER_AREA)
    with _extractor(scene, threads=2) as ext:
        a = ext(0, [frame, small])
        assert workers()
    assert not workers()
    b = ext(0, [frame, small])                    # still usable after close: a new pool
    ext.close()
    ext.close()                                   # idempotent
    assert not workers()
    np.testing.assert_array_equal(a.fg, b.fg)
    forgotten = _extractor(scene, threads=2)      # never closed: collected, threads stop
    forgotten(0, [frame, small])
    assert workers()
    del forgotten
    gc.collect()
    for _ in range(200):
        if not workers():
            break
        threading.Event().wait(0.01)
    assert not workers()


def test_framecues_save_load(scene, tmp_path):
    frame = scene[0]
    cues = _extractor(scene)(0, [frame, None])
    cues.save(tmp_path / "000000.npz")
    back = FrameCues.load(tmp_path / "000000.npz")
    for k in ("fg", "parts", "edge_dist", "sizes", "valid", "skin", "edges"):
        np.testing.assert_array_equal(getattr(back, k), getattr(cues, k))


def test_cache_key_depends_on_settings(scene):
    assert _extractor(scene).key() == _extractor(scene).key()
    assert _extractor(scene).key() != _extractor(scene, leg_frac=0.4).key()


@pytest.mark.parametrize("case", ["none", "wrong_size", "black", "overexposed", "no_person",
                                  "grey"])
def test_bad_input_gives_empty_cue_and_warning(scene, case):
    frame, plate = scene[0], scene[1]
    ext = _extractor(scene)
    img = {"none": None, "wrong_size": frame[:100], "black": np.zeros_like(frame),
           "overexposed": np.full_like(frame, 255), "no_person": plate.copy(),
           "grey": cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)}[case]
    small = cv2.resize(frame, (160, 90), interpolation=cv2.INTER_AREA)
    if case == "grey":
        cues = ext(7, [img, small])                # a grey image is accepted, not an error
        assert cues.valid[0]
        return
    with pytest.warns(CueWarning, match=r"camera 'cam0' frame 7"):
        cues = ext(7, [img, small])
    assert not cues.valid[0] and cues.valid[1]
    assert not cues.fg[0].any() and (cues.edge_dist[0] == 255).all()


def test_camera_without_frames_is_empty(scene):
    frame = scene[0]
    ext = CueExtractor([None, plate_model(scene[1], [frame])], CueConfig(),
                       sizes=[(64, 48), (320, 180)])
    with pytest.warns(CueWarning, match="cam0.*no background model"):
        cues = ext(0, [None, frame])
    assert list(cues.valid) == [False, True]
    with warnings.catch_warnings():
        warnings.simplefilter("error", CueWarning)
        with pytest.raises(CueWarning):
            ext(1, [frame])                        # fewer images than cameras


def test_skin_cache_key_follows_the_initial_pose() -> None:
    """The skin model is learned at the initial pose: its cache key must change with it."""
    from types import SimpleNamespace

    from swarmcap.body import shape_from_height
    from swarmcap.cues import CueExtractor

    ext = CueExtractor([None], sizes=[(32, 24)])
    pose = np.zeros(26)
    a = SimpleNamespace(initial_pose=pose, shape=shape_from_height(1.75))
    b = SimpleNamespace(initial_pose=pose + 0.01, shape=shape_from_height(1.75))
    c = SimpleNamespace(initial_pose=pose, shape=shape_from_height(1.60))
    d = SimpleNamespace(initial_pose=None, shape=shape_from_height(1.75))
    keys = {ext.skin_key(x) for x in (a, b, c, d)}
    assert len(keys) == 4
    assert ext.skin_key(a) == ext.skin_key(SimpleNamespace(initial_pose=pose.copy(),
                                                           shape=shape_from_height(1.75)))
