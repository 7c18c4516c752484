"""Skin colour: a 16×16 histogram in rg chromaticity, back-projected (paper §2.2).

``r = R / (R + G + B)``, ``g = G / (R + G + B)``, each in [0, 1] and quantised to 16 bins.
The model stores, per bin, the probability that a foreground pixel of that chromaticity is
skin: ``P = S / (S + N)`` from a skin histogram ``S`` and a non-skin histogram ``N`` (both
counted inside the foreground), or, without non-skin samples, ``S / max S``.  Bins holding
less than ``min_bin_frac`` of the skin samples are zeroed, which drops minority colours in
the skin sample (hair in the head box, a sleeve on a forearm).  Pixels darker than
``min_sum`` (R+G+B; at least 0.35 of the skin sample's median brightness) have no reliable
chromaticity, or are dark hair of skin-like hue, and are never skin.  Back-projection uses
``cv2.calcBackProject`` on the person's bounding box only; the result is thresholded at
``threshold``, masked by the foreground, and cleaned by a 3×3 closing and opening.
The chromaticity is taken after a 3×3 box filter (less noise in dark pixels).
Long sleeves put clothing into the forearm sample; :func:`decontaminated` subtracts the
clothing's histogram (the non-skin sample's, scaled to the sleeves' share) before the ratio.

Learning from the initial pose (:func:`skin_samples_from_pose`): the forearm cuboids (and
the head when the forearms are hidden) of the tracker's body are projected into each camera
(convex hull of the 8 corners) and intersected with the foreground (skin samples); pelvis,
torso and thighs (minus those hulls) give the non-skin samples.  Saved as
``skin_histogram.npy`` (16×16 float32, see :meth:`SkinModel.save`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import SEG, BodyShape, cuboid_corners
from swarmcap.camera import Camera
from swarmcap.cues.masks import region_of

BINS = 16
_SCALE = 256.0 / 1.0   # chromaticity [0, 1] → 8-bit code used for binning


def rg_codes(image: np.ndarray, min_sum: int = 60, smooth: int = 3,
             ) -> tuple[NDArray[np.uint8], NDArray[np.uint8], NDArray[np.bool_]]:
    """8-bit rg chromaticity codes of a BGR image.

    Parameters
    ----------
    image : ndarray (H, W, 3) uint8, BGR
    min_sum : int
        Pixels with R+G+B below this are flagged unreliable.
    smooth : int
        Box-filter size applied first (sensor noise makes the chromaticity of dark pixels
        noisy; 3×3 averaging cuts it by 3).

    Returns
    -------
    r8, g8 : ndarray (H, W) uint8
        ``floor(255.99 * r)`` and ``floor(255.99 * g)``.
    ok : ndarray (H, W) bool
        Pixels bright enough for a chromaticity.
    """
    img = np.asarray(image)
    if smooth > 1:
        img = cv2.blur(np.ascontiguousarray(img), (smooth, smooth))
    f = img.astype(np.float32)
    s = f[..., 0] + f[..., 1] + f[..., 2]
    inv = 255.99 / np.maximum(s, 1.0)
    r8 = (f[..., 2] * inv).astype(np.uint8)
    g8 = (f[..., 1] * inv).astype(np.uint8)
    return r8, g8, s >= min_sum


def as_sum(image: np.ndarray) -> NDArray[np.int32]:
    """R + G + B per pixel, ``(H, W)`` int32."""
    return np.asarray(image, np.int32).sum(axis=2)


def rg_histogram(image: np.ndarray, mask: np.ndarray, min_sum: int = 60) -> NDArray[np.float32]:
    """16×16 rg histogram (counts, float32) of the masked, bright-enough pixels of ``image``."""
    r8, g8, ok = rg_codes(image, min_sum)
    m = (np.asarray(mask, bool) & ok).astype(np.uint8)
    hist = cv2.calcHist([r8, g8], [0, 1], m, [BINS, BINS], [0, 256, 0, 256])
    return np.asarray(hist, np.float32)


@dataclass
class SkinModel:
    """Skin probability per rg bin, and how it is applied.

    Attributes
    ----------
    prob : ndarray (16, 16) float32
        P(skin | r bin, g bin) in [0, 1]; rows index r, columns g.
    threshold : float
        Back-projected probability above which a pixel is skin.
    min_sum : int
        Darkest R+G+B considered.
    clean_px : int
        Closing then opening of the skin mask with a square of this size (fills speckles
        inside a hand, removes the 1-px colour-mixing outline of the silhouette); ≤ 1 = off.
    """

    prob: NDArray[np.float32]
    threshold: float = 0.5
    min_sum: int = 60
    clean_px: int = 3

    def __post_init__(self) -> None:
        p = np.asarray(self.prob, np.float32)
        if p.shape != (BINS, BINS):
            raise ValueError(f"skin histogram must be ({BINS}, {BINS}), got {p.shape}")
        self.prob = np.clip(p, 0.0, 1.0)
        self._lut = (self.prob * 255.0).astype(np.float32)

    @classmethod
    def learn(cls, images: Sequence[np.ndarray], skin_masks: Sequence[np.ndarray],
              nonskin_masks: Sequence[np.ndarray | None] | None = None,
              min_bin_frac: float = 0.01, threshold: float = 0.5, min_sum: int = 60,
              prior_nonskin: float = 1.0, dark_frac: float = 0.35,
              decontaminate: bool = True, max_contrast: float = 0.4) -> SkinModel:
        """Learn from sample images with skin (and optionally non-skin) masks.

        Parameters
        ----------
        images : sequence of (H, W, 3) uint8 BGR
        skin_masks : sequence of (H, W) bool
        nonskin_masks : sequence of (H, W) bool or None, optional
        min_bin_frac : float
            Skin bins with less than this fraction of the skin samples are zeroed.
        threshold : float
        min_sum : int
        prior_nonskin : float
            Weight of the non-skin histogram (after normalising both to unit sum).
        dark_frac : float
            Pixels darker than this fraction of the skin sample's median R+G+B are never
            skin (dark hair shares skin's chromaticity); ``min_sum`` is raised to it.
        max_contrast : float
            Sample pixels whose 3×3 neighbourhood varies by more than this share of their
            brightness (:func:`uniform_pixels`) are left out: they mix two surfaces (a sleeve's
            hem, the arm's outline) and their chromaticity is neither's.  0 = keep all.
        decontaminate : bool
            Remove the clothing share of the skin sample (sleeves on the forearms) with
            :func:`decontaminated`, using the non-skin histogram as the clothing's.

        Returns
        -------
        SkinModel

        Raises
        ------
        ValueError
            When no skin pixel is given.
        """
        S = np.zeros((BINS, BINS), np.float32)
        N = np.zeros((BINS, BINS), np.float32)
        for k, (img, m) in enumerate(zip(images, skin_masks, strict=True)):
            flat = uniform_pixels(img, max_contrast) if max_contrast > 0 else True
            S += rg_histogram(img, np.asarray(m, bool) & flat, min_sum)
            if nonskin_masks is not None and nonskin_masks[k] is not None:
                N += rg_histogram(img, np.asarray(nonskin_masks[k], bool)
                                  & ~np.asarray(m, bool) & flat, min_sum)
        total = float(S.sum())
        if total <= 0:
            raise ValueError("SkinModel.learn: no skin sample pixels")
        if decontaminate and N.sum() > 0:
            S = decontaminated(S, N)
            total = float(S.sum())
        sums = np.concatenate([as_sum(img)[np.asarray(m, bool)] for img, m in
                               zip(images, skin_masks, strict=True)])
        min_sum = int(max(min_sum, dark_frac * float(np.median(sums))))
        S[S < min_bin_frac * total] = 0.0
        S /= max(float(S.sum()), 1.0)
        if N.sum() > 0:
            N /= float(N.sum())
            prob: Any = S / np.maximum(S + prior_nonskin * N, 1e-12)
            prob[S == 0] = 0.0
        else:
            prob = S / max(float(S.max()), 1e-12)
        return cls(prob.astype(np.float32), threshold, min_sum)

    def probability(self, image: np.ndarray) -> NDArray[np.float32]:
        """Back-projected skin probability ``(H, W)`` float32 in [0, 1] (0 where too dark)."""
        r8, g8, ok = rg_codes(image, self.min_sum)
        bp = cv2.calcBackProject([r8, g8], [0, 1], self._lut, [0, 256, 0, 256], 1.0 / 255.0)
        out = np.asarray(bp, np.float32)
        out[~ok] = 0.0
        return out

    def detect(self, image: np.ndarray, fg: np.ndarray,
               box: tuple[int, int, int, int] | None = None) -> NDArray[np.bool_]:
        """Skin mask ``(H, W)`` bool: back-projection ≥ threshold, inside the foreground.

        Parameters
        ----------
        image : ndarray (H, W, 3) uint8 BGR
        fg : ndarray (H, W) bool
        box : (x0, y0, x1, y1), optional
            Only this region is evaluated (the foreground's bounding box).
        """
        out = np.zeros(fg.shape, bool)
        region = region_of(fg, box)
        if region is None:
            return out
        x0, y0, x1, y1 = region
        p = self.probability(image[y0:y1, x0:x1])
        m = ((p >= self.threshold) & fg[y0:y1, x0:x1]).view(np.uint8)
        if self.clean_px > 1:
            k = np.ones((self.clean_px, self.clean_px), np.uint8)
            m = cv2.morphologyEx(cv2.morphologyEx(m, cv2.MORPH_CLOSE, k), cv2.MORPH_OPEN, k)
        out[y0:y1, x0:x1] = m.view(bool) & fg[y0:y1, x0:x1]
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write ``prob`` as a (16, 16) float32 ``.npy`` (threshold and min_sum in a sidecar
        JSON ``<path>.json``), atomically."""
        import io
        import json

        from swarmcap.io.calibration import atomic_write_bytes

        buf = io.BytesIO()
        np.save(buf, self.prob.astype(np.float32))
        meta = {"threshold": self.threshold, "min_sum": self.min_sum, "bins": BINS,
                "space": "rg chromaticity, rows r, cols g, P(skin | bin)"}
        # the sidecar first: a model file (what a cache looks for) always has its own
        # (an interrupt between the two must not leave a model read with the default min_sum)
        atomic_write_bytes(str(path) + ".json", json.dumps(meta, indent=1).encode())
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SkinModel:
        """Read a model written by :meth:`save`."""
        import json

        prob = np.load(Path(path))
        meta_path = Path(str(path) + ".json")
        meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
        return cls(prob, float(meta.get("threshold", 0.5)), int(meta.get("min_sum", 60)))


def uniform_pixels(image: np.ndarray, max_contrast: float = 0.4) -> NDArray[np.bool_]:
    """Pixels ``(H, W)`` bool whose 3×3 neighbourhood is nearly uniform in colour.

    Contrast = largest per-channel morphological gradient (max − min over 3×3) divided by the
    pixel's mean channel value; uniform where it is at most ``max_contrast``.
    """
    img = np.ascontiguousarray(np.asarray(image, np.uint8))
    grad = cv2.morphologyEx(img, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
    g = grad.max(axis=2).astype(np.float32)
    mean = img.astype(np.float32).sum(axis=2) / 3.0
    return g <= max_contrast * np.maximum(mean, 1.0)


def decontaminated(S: NDArray[np.float32], N: NDArray[np.float32], bulk: float = 0.8,
                   keep_min: float = 0.02, keep_min_px: float = 30.0) -> NDArray[np.float32]:
    """Skin-sample histogram with the clothing in it removed (counts, (16, 16) float32).

    The forearm boxes hold sleeves as well as skin: ``S = skin + beta * N`` where ``N`` is the
    histogram of the clothes on the trunk and thighs and ``beta`` the sleeves' share.  ``beta``
    is the median of ``S / N`` over the bins that hold the ``bulk`` of ``N``'s mass (where
    clothing dominates both samples); ``max(S - beta N, 0)`` is returned.  When that would
    leave less than ``keep_min`` of the sample or fewer than ``keep_min_px`` pixels (skin and
    clothes of the same chromaticity, which colour cannot separate), ``S`` is returned
    unchanged.
    """
    S = np.asarray(S, np.float32)
    N = np.asarray(N, np.float32)
    if N.sum() <= 0 or S.sum() <= 0:
        return S
    order = np.argsort(N, axis=None)[::-1]
    cum = np.cumsum(N.ravel()[order]) / float(N.sum())
    top = order[: int(np.searchsorted(cum, bulk)) + 1]
    beta = float(np.median(S.ravel()[top] / np.maximum(N.ravel()[top], 1e-12)))
    out = np.maximum(S - beta * N, 0.0).astype(np.float32)
    if out.sum() < max(keep_min * S.sum(), keep_min_px):
        return S
    return out


def default_skin_model() -> SkinModel:
    """A generic skin model (no sample): a Gaussian blob around r ≈ 0.44, g ≈ 0.31.

    Used only when nothing can be learned; typical human skin of many tones sits in
    0.36 < r < 0.55, 0.28 < g < 0.36 in rg chromaticity.
    """
    c = (np.arange(BINS) + 0.5) / BINS
    r, g = np.meshgrid(c, c, indexing="ij")
    p = np.exp(-0.5 * (((r - 0.45) / 0.05) ** 2 + ((g - 0.31) / 0.025) ** 2))
    return SkinModel(p.astype(np.float32), threshold=0.4)


SKIN_SEGMENTS = ("head", "forearm_l", "forearm_r")
NONSKIN_SEGMENTS = ("pelvis", "torso", "thigh_l", "thigh_r")
SKIN_REGION_SEGMENTS = ("head", "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r")
"""Cuboids near which skin can be seen (face, neck, bare arms, hands)."""


def project_cuboids(camera: Camera, pose: np.ndarray, shape: BodyShape) -> NDArray[np.float64]:
    """Projected corners of all cuboids of ``pose`` in one camera, ``(S, 8, 2)`` [px]
    (NaN where a corner cannot be projected)."""
    corners = cuboid_corners(np.asarray(pose, np.float64)[None], shape)[0]
    S = corners.shape[0]
    return np.asarray(camera.project(corners.reshape(-1, 3)), np.float64).reshape(S, 8, 2)


def segment_masks(camera: Camera, pose: np.ndarray | None, shape: BodyShape,
                  segments: Sequence[str],
                  projected: NDArray[np.float64] | None = None) -> NDArray[np.bool_]:
    """Union of the projected hulls of the named cuboids of ``pose`` in one camera.

    Parameters
    ----------
    camera : swarmcap.camera.Camera
    pose : ndarray (26,)
        Unused when ``projected`` is given.
    shape : swarmcap.body.BodyShape
    segments : names from :data:`swarmcap.body.SEGMENTS`
    projected : ndarray (S, 8, 2), optional
        :func:`project_cuboids` of the pose in this camera, when already computed.

    Returns
    -------
    ndarray (H, W) bool
    """
    if projected is None:
        assert pose is not None
        projected = project_cuboids(camera, pose, shape)
    w, h = camera.size
    out = np.zeros((h, w), np.uint8)
    pts = hull_points(projected, segments, (int(w), int(h)))
    for s in segments:  # one image for all hulls: no full-size temporaries per segment
        if s in pts:
            cv2.fillConvexPoly(out, cv2.convexHull(pts[s]), 1)
    return out.view(bool)


def hull_points(projected: NDArray[np.float64], segments: Sequence[str],
                size: tuple[int, int]) -> dict[str, NDArray[np.int32]]:
    """The integer corners ``(k, 2)`` [px] whose convex hull :func:`segment_masks` fills, per
    named cuboid: the finite projected corners, clipped to ±4 × the image size and rounded
    (cuboids with fewer than 3 finite corners left out).

    Parameters
    ----------
    projected : ndarray (S, 8, 2)
        :func:`project_cuboids` [px].
    segments : names from :data:`swarmcap.body.SEGMENTS`
    size : (W, H)
        Image size [px].
    """
    w, h = size
    lim = 4 * max(h, w)
    idx = [SEG[s] for s in segments]
    P = projected[idx]                                       # (k, 8, 2)
    finite = np.all(np.isfinite(P), axis=2)                  # (k, 8)
    with np.errstate(invalid="ignore"):                      # NaN corners are dropped below
        Q = np.round(np.clip(P, -lim, lim))
    n = np.count_nonzero(finite, axis=1)
    if bool(finite.all()):                                   # the usual case: one conversion
        Qi = Q.astype(np.int32)
        return {s: Qi[k] for k, s in enumerate(segments)}
    return {s: Q[k][finite[k]].astype(np.int32) for k, s in enumerate(segments) if n[k] >= 3}


def segment_masks_box(camera: Camera, shape: BodyShape, segments: Sequence[str],
                      projected: NDArray[np.float64],
                      points: dict[str, NDArray[np.int32]] | None = None,
                      ) -> tuple[tuple[int, int, int, int], NDArray[np.bool_]] | None:
    """:func:`segment_masks` drawn on the hulls' bounding box only.

    Parameters
    ----------
    camera : swarmcap.camera.Camera
    shape : swarmcap.body.BodyShape
        Unused (the corners are ``projected``); kept for symmetry with :func:`segment_masks`.
    segments : names from :data:`swarmcap.body.SEGMENTS`
    projected : ndarray (S, 8, 2)
        :func:`project_cuboids` of the pose in this camera [px].
    points : dict, optional
        :func:`hull_points` of ``projected`` (for these segments or more), when known.

    Returns
    -------
    (box, mask) or None
        ``box = (x0, y0, x1, y1)``: the hulls' bounding box grown by 1 px and clipped to the
        image; ``mask`` ``(y1 - y0, x1 - x0)`` bool, equal to ``segment_masks(...)`` there
        (False beyond).  None when no hull reaches into the image.

    Notes
    -----
    The corners are shifted by the box's corner, an integer translation (the hull of the
    shifted corners is the shifted hull); OpenCV's polygon filling walks every row of the
    polygon and clips each span to the image, and the box holds every pixel a hull can touch
    inside the image, so the pixels drawn are the same as on the whole image
    (``tests/test_cues.py`` holds it to :func:`segment_masks`).
    """
    w, h = (int(v) for v in camera.size)
    if points is None:
        points = hull_points(projected, segments, (w, h))
    pts = [points[s] for s in segments if s in points]
    if not pts:
        return None
    allp = np.concatenate(pts) if len(pts) > 1 else pts[0]
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    x0, y0 = max(0, int(lo[0]) - 1), max(0, int(lo[1]) - 1)
    x1, y1 = min(w, int(hi[0]) + 2), min(h, int(hi[1]) + 2)
    if x1 <= x0 or y1 <= y0:
        return None
    out = np.zeros((y1 - y0, x1 - x0), np.uint8)
    off = np.array([x0, y0], np.int32)
    for q in pts:
        cv2.fillConvexPoly(out, cv2.convexHull(q - off), 1)
    return (x0, y0, x1, y1), out.view(bool)


def skin_samples_from_pose(camera: Camera, pose: np.ndarray, shape: BodyShape,
                           fg: np.ndarray, min_arm_px: int = 200,
                           ) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Skin and non-skin sample masks for one camera from a known pose.

    The forearm cuboids (they end at the hands, which are bare) are the skin sample; the
    head is added only when the forearms give fewer than ``min_arm_px`` pixels, because
    the head box holds hair as much as face (and only hair from behind).

    Returns
    -------
    skin, nonskin : ndarray (H, W) bool
        Projected forearms (or forearms + head) ∩ fg, and projected pelvis + torso + thighs
        ∩ fg minus the skin hulls.
    """
    fgb = np.asarray(fg, bool)
    arms = segment_masks(camera, pose, shape, SKIN_SEGMENTS[1:])
    head = segment_masks(camera, pose, shape, SKIN_SEGMENTS[:1])
    ns = segment_masks(camera, pose, shape, NONSKIN_SEGMENTS) & ~(arms | head)
    sk = arms & fgb & ~ns
    if np.count_nonzero(sk) < min_arm_px:
        sk = (arms | head) & fgb & ~ns
    return sk, ns & fgb
