"""Model-guided foreground: the person's pixels without a clean plate, given an approximate pose.

Use case: a capture without an image of the empty scene and with too few frames (or too
little motion) for a temporal median, but with an approximate pose of the person (the
tracker's prediction, an initial pose, or triangulated keypoints).

Method (per camera image, :func:`prior_foreground`):

1. The *model mask* ``M`` is the projected body at the approximate pose (any body model:
   our cuboids, PARSEC's cones, or a keypoint skeleton, :func:`skeleton_mask`).
2. The *hole* ``P = M ⊕ r`` (dilated by ``dilate_px``) is where the person may be; every
   pixel outside it is taken as background.
3. The background inside the hole is *estimated*: where a (partial) background image is
   known (e.g. a median of frames in which the pixel was free of the person) it is used,
   the rest is inpainted from the surrounding background (OpenCV ``inpaint``, Telea 2004).
4. The difference ``D = max_channel |I - B|``, blurred by ``blur_px``, is thresholded at
   ``max(k_ring · 1.4826 · median(D | ring), k_noise · sigma)``: the *ring*
   ``P − (M ⊕ r/2)`` is the outer part of the hole, expected to be background, so its
   residual measures how well the background was predicted in this very image (no
   per-data-set tuning); ``sigma`` is the image noise level (Laplacian MAD).
5. Cleaning: opening/closing, keep the components that overlap ``M`` (at least
   ``min_model_overlap`` of their area, or the largest), fill enclosed holes up to
   ``hole_frac`` of the kept area.
6. Optional graph cut (``grabcut``): OpenCV ``grabCut`` on the 3-channel image
   ``(grey, D, blurred grey)``, initialised sure-background outside ``P ⊕ r``,
   probable-background in the rest, probable-foreground where step 4 fired.

Pixel sizes (``dilate_px``, ``blur_px``, ...) are given at 540 image rows and scaled with
the image height.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from swarmcap.camera import Camera
from swarmcap.config import UNIT, Range, check_fields
from swarmcap.cues.masks import BoolImage, U8Image, disk, fill_holes, grabcut, px_at_rows

SKELETON_EDGES_BODY25B = (
    ("RHip", "RKnee"), ("RKnee", "RAnkle"), ("RAnkle", "RHeel"), ("RAnkle", "RBigToe"),
    ("RBigToe", "RSmallToe"), ("RHeel", "RBigToe"),
    ("LHip", "LKnee"), ("LKnee", "LAnkle"), ("LAnkle", "LHeel"), ("LAnkle", "LBigToe"),
    ("LBigToe", "LSmallToe"), ("LHeel", "LBigToe"),
    ("RHip", "LHip"), ("Neck", "RShoulder"), ("Neck", "LShoulder"), ("RShoulder", "RElbow"),
    ("RElbow", "RWrist"), ("LShoulder", "LElbow"), ("LElbow", "LWrist"), ("Neck", "Head"),
    ("Head", "Nose"), ("Neck", "Nose"))
"""Bones between Pose2Sim's 21 BODY_25B-derived 3D keypoint names."""

TORSO_BODY25B = ("RShoulder", "LShoulder", "LHip", "RHip")
"""Keypoints whose projected polygon is filled as the torso."""


@dataclass(frozen=True)
class PriorConfig:
    """Settings of the model-guided foreground (pixel sizes at 540 image rows).

    Attributes
    ----------
    dilate_px : int
        Hole radius around the model mask [px]: the pose error the prior must absorb.
    blur_px : int
        Gaussian blur (kernel size) of the difference image [px].
    inpaint_px : int
        Neighbourhood radius of ``cv2.inpaint`` [px].
    k_ring : float
        Threshold in robust standard deviations of the ring residual.
    k_noise : float
        Lower bound of the threshold in image-noise standard deviations.
    open_px, close_px : int
        Opening / closing kernel sizes [px].
    min_model_overlap : float
        Keep a component when at least this fraction of it lies inside the model mask.
    hole_frac : float
        Fill enclosed background holes smaller than this fraction of the kept area.
    grabcut : bool
        Refine with ``grabCut`` (step 6).
    grabcut_iters : int
    max_rows : int
        Images taller than this are processed downscaled to this height (the mask is
        upsampled back); 0 = always full resolution.
    """

    dilate_px: int = 17
    blur_px: int = 5
    inpaint_px: int = 5
    k_ring: float = 3.0
    k_noise: float = 3.0
    open_px: int = 3
    close_px: int = 7
    min_model_overlap: float = 0.1
    hole_frac: float = 0.2
    grabcut: bool = False
    grabcut_iters: int = 5
    max_rows: int = 720

    def __post_init__(self) -> None:
        px = (0, 200)
        check_fields(self, {"dilate_px": px, "blur_px": px, "inpaint_px": px,
                            "k_ring": Range(0.0, 100.0, lo_open=True), "k_noise": (0.0, 100.0),
                            "open_px": px, "close_px": px, "min_model_overlap": UNIT,
                            "hole_frac": UNIT, "grabcut_iters": (1, 100),
                            "max_rows": (0, 100_000)})


def image_noise(gray: np.ndarray, where: np.ndarray | None = None) -> float:
    """Noise level [grey levels] from the median absolute Laplacian.

    Parameters
    ----------
    gray : ndarray (H, W) uint8
    where : ndarray (H, W) bool, optional
        Pixels to use (default all).

    Returns
    -------
    float
        ``1.4826 · median|∇²I| / √20`` (the 4-neighbour Laplacian's noise gain is √20).
    """
    lap = np.abs(cv2.Laplacian(np.asarray(gray), cv2.CV_32F))
    v = lap[where] if where is not None else lap
    if v.size == 0:
        return 1.0
    return float(1.4826 * np.median(v) / np.sqrt(20.0))


@dataclass(frozen=True)
class PriorResult:
    """Intermediate images of :func:`prior_foreground` (for inspection and tests).

    Attributes
    ----------
    fg : ndarray (H, W) bool
        Final foreground.
    raw : ndarray (H, W) bool
        Thresholded difference before cleaning.
    hole : ndarray (H, W) bool
        Region where the person may be (model mask dilated).
    background : ndarray (H, W) or (H, W, 3) uint8
        Estimated background (known or inpainted inside the hole, the image outside).
    diff : ndarray (H, W) uint8
        Blurred difference image.
    threshold : float
        Threshold applied to ``diff`` [grey levels].
    """

    fg: BoolImage
    raw: BoolImage
    hole: BoolImage
    background: U8Image
    diff: U8Image
    threshold: float


def prior_foreground(image: np.ndarray, model_mask: np.ndarray,
                     cfg: PriorConfig | None = None, background: np.ndarray | None = None,
                     known: np.ndarray | None = None) -> PriorResult:
    """Foreground of one image from an approximate projected body (see module docstring).

    Parameters
    ----------
    image : ndarray (H, W) or (H, W, 3) uint8
        Grey or BGR image.
    model_mask : ndarray (H, W) bool
        Projected body at the approximate pose (not dilated).
    cfg : PriorConfig, optional
    background : ndarray like ``image``, optional
        A partial background image, valid where ``known``.
    known : ndarray (H, W) bool, optional
        Where ``background`` is valid (default: everywhere when ``background`` is given).

    Returns
    -------
    PriorResult
        ``fg`` is all False when ``model_mask`` is empty.
    """
    cfg = cfg or PriorConfig()
    img = np.ascontiguousarray(np.asarray(image))
    if img.dtype != np.uint8:
        raise ValueError(f"prior_foreground: image must be uint8, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    H, W = img.shape[:2]
    M = np.asarray(model_mask, bool)
    if M.shape != (H, W):
        raise ValueError(f"prior_foreground: model mask {M.shape} does not match image {(H, W)}")
    empty = np.zeros((H, W), bool)
    if cfg.max_rows and H > cfg.max_rows and M.any():
        return _downscaled(img, M, cfg, background, known)
    if not M.any():
        return PriorResult(empty, empty, empty, img.copy(), np.zeros((H, W), np.uint8), 0.0)
    r = px_at_rows(cfg.dilate_px, H)
    m8 = M.view(np.uint8)
    hole = cv2.dilate(m8, disk(r)) > 0
    # work on the bounding box of the hole, padded (inpainting and blur need context)
    ys, xs = np.nonzero(hole)
    pad = 2 * r + px_at_rows(cfg.inpaint_px, H) + cfg.blur_px
    y0, y1 = max(0, int(ys.min()) - pad), min(H, int(ys.max()) + 1 + pad)
    x0, x1 = max(0, int(xs.min()) - pad), min(W, int(xs.max()) + 1 + pad)
    sub = img[y0:y1, x0:x1]
    hs = hole[y0:y1, x0:x1]
    bg: Any = sub.copy()
    fill = hs.copy()
    if background is not None:
        b = np.asarray(background, np.uint8)[y0:y1, x0:x1]
        if b.shape != sub.shape:
            raise ValueError(f"prior_foreground: background {np.shape(background)} does not "
                             f"match image {img.shape}")
        kn = np.ones(hs.shape, bool) if known is None else np.asarray(known, bool)[y0:y1, x0:x1]
        use = hs & kn
        bg[use] = b[use]
        fill = hs & ~kn
    if fill.any():
        bg = cv2.inpaint(bg, fill.view(np.uint8), px_at_rows(cfg.inpaint_px, H),
                         cv2.INPAINT_TELEA)
    d: Any = cv2.absdiff(sub, bg)
    if d.ndim == 3:
        d = d.max(axis=2)
    k = cfg.blur_px | 1
    if k > 1:
        d = cv2.GaussianBlur(d, (k, k), 0)
    gray: Any = sub if sub.ndim == 2 else cv2.cvtColor(sub, cv2.COLOR_BGR2GRAY)
    inner = cv2.dilate(m8[y0:y1, x0:x1], disk(max(1, r // 2))) > 0
    ring = hs & ~inner
    sigma = image_noise(gray, ~hs)
    ring_sd = 1.4826 * float(np.median(d[ring])) if ring.any() else 0.0
    thr = max(cfg.k_ring * ring_sd, cfg.k_noise * sigma)
    raw_s = (d > thr) & hs
    fg_s = _clean(raw_s, M[y0:y1, x0:x1], cfg, H)
    if cfg.grabcut and fg_s.any():
        fg_s = _grabcut(gray, d, fg_s, hs, r, cfg)
        fg_s = _clean(fg_s, M[y0:y1, x0:x1], cfg, H)
    fg = empty.copy()
    fg[y0:y1, x0:x1] = fg_s
    raw = empty.copy()
    raw[y0:y1, x0:x1] = raw_s
    bg_full = img.copy()
    bg_full[y0:y1, x0:x1] = bg
    diff = np.zeros((H, W), np.uint8)
    diff[y0:y1, x0:x1] = d
    return PriorResult(fg=fg, raw=raw, hole=hole, background=bg_full, diff=diff,
                       threshold=float(thr))


def _downscaled(img: np.ndarray, M: BoolImage, cfg: PriorConfig,
                background: np.ndarray | None, known: np.ndarray | None) -> PriorResult:
    """:func:`prior_foreground` at ``cfg.max_rows`` rows, masks upsampled to full size."""
    from dataclasses import replace

    H, W = img.shape[:2]
    s = cfg.max_rows / H
    w, h = max(1, int(round(W * s))), cfg.max_rows

    def down(a: np.ndarray, interp: int = cv2.INTER_AREA) -> np.ndarray:
        return np.asarray(cv2.resize(np.ascontiguousarray(a), (w, h), interpolation=interp))

    def up(m: np.ndarray) -> BoolImage:
        u = cv2.resize(m.astype(np.uint8) * np.uint8(255), (W, H),
                       interpolation=cv2.INTER_LINEAR)
        return np.asarray(u > 127)

    kn = None if known is None else down(np.asarray(known, np.uint8) * 255) > 254
    r = prior_foreground(down(img), down(M.view(np.uint8) * 255) > 127,
                         replace(cfg, max_rows=0),
                         None if background is None else down(np.asarray(background, np.uint8)),
                         kn)
    bg = cv2.resize(r.background, (W, H), interpolation=cv2.INTER_LINEAR)
    diff = cv2.resize(r.diff, (W, H), interpolation=cv2.INTER_LINEAR)
    return PriorResult(fg=up(r.fg), raw=up(r.raw), hole=up(r.hole),
                       background=np.asarray(bg, np.uint8), diff=np.asarray(diff, np.uint8),
                       threshold=r.threshold)


def _clean(raw: BoolImage, model: BoolImage, cfg: PriorConfig, rows: int) -> BoolImage:
    m: Any = raw.astype(np.uint8)
    ko = px_at_rows(cfg.open_px, rows) // 2
    if ko >= 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, disk(ko))
    kc = px_at_rows(cfg.close_px, rows) // 2
    if kc >= 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, disk(kc))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return np.zeros(raw.shape, bool)
    areas = stats[1:, cv2.CC_STAT_AREA]
    inside = np.bincount(lab[model].ravel(), minlength=n)[1:]
    keep = np.zeros(n, bool)
    keep[1:] = inside >= cfg.min_model_overlap * areas
    keep[1 + int(np.argmax(areas))] = True
    out = keep[lab]
    if cfg.hole_frac > 0:
        out = fill_holes(out, cfg.hole_frac * float(np.count_nonzero(out)))
    return np.asarray(out, bool)


def _grabcut(gray: U8Image, d: U8Image, fg: BoolImage, hole: BoolImage, r: int,
             cfg: PriorConfig) -> BoolImage:
    gc = np.full(gray.shape, cv2.GC_BGD, np.uint8)
    gc[cv2.dilate(hole.view(np.uint8), disk(r)) > 0] = cv2.GC_PR_BGD
    gc[fg] = cv2.GC_PR_FGD
    im3 = np.asarray(cv2.merge([gray, d, cv2.GaussianBlur(gray, (0, 0), 2)]), np.uint8)
    cut = grabcut(im3, gc, cfg.grabcut_iters)
    return fg if cut is None else cut


def skeleton_mask(camera: Camera, points: np.ndarray, names: Sequence[str],
                  edges: Sequence[tuple[str, str]] = SKELETON_EDGES_BODY25B,
                  radius: float = 0.06, torso: Sequence[str] | None = TORSO_BODY25B,
                  size: tuple[int, int] | None = None) -> BoolImage:
    """Projected keypoint skeleton: a body prior from 3D keypoints.

    Each bone is drawn as a thick line whose width is the projected ``2 · radius`` at the
    bone's mean depth, each joint as a disc; the torso polygon is filled.

    Parameters
    ----------
    camera : swarmcap.camera.Camera
    points : ndarray (K, 3)
        World keypoints [m]; NaN = missing (its bones are skipped).
    names : sequence of str, length K
        Keypoint names.
    edges : sequence of (str, str)
        Bones (pairs of names; pairs with unknown names are skipped).
    radius : float
        Limb radius [m].
    torso : sequence of str, optional
        Keypoints of the filled torso polygon.
    size : (w, h), optional
        Image size (default the camera's).

    Returns
    -------
    ndarray (H, W) bool
    """
    w, h = size if size is not None else camera.size
    X = np.asarray(points, np.float64).reshape(-1, 3)
    idx = {n: i for i, n in enumerate(names)}
    px = camera.project(X)                                        # (K, 2), NaN behind
    xc = X @ np.asarray(camera.R).T + np.asarray(camera.t)        # camera frame [m]
    f = float(np.asarray(camera.K)[0, 0])
    rad = f * radius / np.where(xc[:, 2] > 1e-6, xc[:, 2], np.nan)  # (K,) px
    ok = np.all(np.isfinite(px), axis=1) & np.isfinite(rad)
    out = np.zeros((h, w), np.uint8)
    lim = 4 * max(h, w)
    P = np.clip(np.nan_to_num(px), -lim, lim)
    for a, b in edges:
        i, j = idx.get(a), idx.get(b)
        if i is None or j is None or not (ok[i] and ok[j]):
            continue
        t = max(1, int(round(rad[i] + rad[j])))
        cv2.line(out, (int(round(P[i, 0])), int(round(P[i, 1]))),
                 (int(round(P[j, 0])), int(round(P[j, 1]))), 1, t, cv2.LINE_8)
    for n in np.flatnonzero(ok).tolist():
        cv2.circle(out, (int(round(float(P[n, 0]))), int(round(float(P[n, 1])))),
                   max(1, int(round(float(rad[n])))), 1, -1)
    if torso is not None:
        ti = [idx[n] for n in torso if n in idx and ok[idx[n]]]
        if len(ti) >= 3:
            cv2.fillConvexPoly(out, cv2.convexHull(np.round(P[ti]).astype(np.int32)), 1)
    return out > 0
