"""Foreground extraction: background models, shadow-robust colour tests, blob cleaning.

Background models (``method``)
------------------------------
``"plate"``
    The expected colour of each pixel is a clean plate (an image of the empty scene).
``"median"``
    The expected colour is the per-pixel temporal median of a sample of the footage itself
    (:func:`median_background`); pixels can be excluded per frame (e.g. where the person is
    known to be), so that only frames in which a pixel is *not* covered vote for it.
``"prior"``
    No clean plate and too few frames for a median: the person is found around the
    projected approximate pose (the tracker's prediction), the background inside that
    region being taken from a partial plate where one is known and inpainted from the
    surroundings elsewhere (:mod:`swarmcap.cues.prior`, :func:`prior_model`).  Needs a
    pose per frame; ``ForegroundConfig.prior`` holds its settings.
``"mog2"``, ``"knn"``
    OpenCV's adaptive Gaussian-mixture (Zivkovic 2004) and KNN subtractors, as baselines.
    They are warmed up on the training frames and then updated with every frame they see,
    so their output depends on the order of the calls (documented; use them as baselines).
``"given"``
    No background model at all: the capture supplies the foreground masks itself, through
    ``capture.given_foreground(cam, frame) -> (H, W) bool`` (e.g. PARSEC bodytrack's own
    ``FGn`` maps, :class:`swarmcap.io.parsec_capture.ParsecCapture`).  The masks are used as
    they are (no colour test, no cleaning; a mask of another size is resized nearest-
    neighbour); skin, part labels and edges are computed from the images as for the other
    methods (:class:`swarmcap.cues.CueExtractor`).

Colour test (plate and median): Horprasert, Harwood & Davis (1999), with one noise level
``sigma`` per model instead of per-pixel normalisers.  For a pixel ``I`` with expected colour
``E`` (both BGR vectors):

- brightness distortion ``alpha = (I . E) / (E . E)`` (1 = same brightness, < 1 darker);
- chromaticity distortion ``CD = |I - alpha E|`` (grey levels), the distance of ``I`` from the
  line through the origin and ``E``.

A pixel is *foreground* if ``CD > k_cd sigma + tan_cd |alpha E|`` (a colour change beyond
noise and beyond a small hue tolerance), or if it is much darker (``alpha < shadow_lo``) or
brighter (``alpha > 1 + k_br sigma / |E| + bright_tol``) than expected.  A darker pixel with
the same chromaticity (``shadow_lo <= alpha < 1``) is *shadow*, not foreground.  Only pixels
whose largest channel difference exceeds ``min(k_cd, k_br) sigma / sqrt(3)`` are tested
at all (a lossless pre-test), which keeps the
test cheap (usually < 20 % of the image).

Cleaning (:func:`clean_mask`): opening (removes specks), closing (joins gaps), connected
components, then hole filling.  Component selection:

- with a *prior* mask (the projected predicted or initial person, dilated): keep every
  component that overlaps the prior by at least ``min_prior_overlap`` of its area or
  ``min_prior_px`` pixels;
- without one: keep the largest component and every component of at least ``min_blob_frac``
  of its area whose bounding box lies within ``near_frac`` × (height of the largest box) of the
  largest box (a detached hand or foot is kept, a distant stranger usually is not).

Holes (background components not touching the image border) smaller than ``hole_frac`` of
the kept area are filled.  Optional graph-cut refinement (:func:`grabcut_refine`, the
paper's ref. [7] family) runs OpenCV ``grabCut`` initialised from the mask; off by default.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numba import njit
from numpy.typing import NDArray

from swarmcap.config import NONNEG, UNIT, Range, check_fields, check_range
from swarmcap.cues.masks import BoolImage, U8Image, bbox, fill_holes, grabcut, px_at_rows
from swarmcap.cues.prior import PriorConfig, prior_foreground

GAIN = Range(0.0, 100.0, lo_open=True)
"""Allowed range of a threshold in units of the noise level."""
KERNEL_PX = Range(0, 200)
"""Allowed range of a morphology kernel or a dilation [px at 540 rows]."""

METHODS = ("plate", "median", "mog2", "knn", "prior", "given", "segment")


@dataclass(frozen=True)
class ForegroundConfig:
    """Settings of the foreground extraction (all thresholds in grey levels or ratios).

    Attributes
    ----------
    method : {"plate", "median", "mog2", "knn", "prior", "given", "segment"}
        Background model (see module docstring); ``"segment"``: no background, a learned
        person segmenter (:mod:`swarmcap.cues.segment`, optional MediaPipe).
    k_cand : float
        Candidate test: max over channels of |I - E| > ``k_cand * sigma`` (raised to the
        lossless ``min(k_cd, k_br) / sqrt(3)`` when lower).
    k_cd : float
        Chromaticity distortion threshold in units of ``sigma``.
    tan_cd : float
        Hue tolerance: CD allowed per grey level of ``|alpha E|`` (≈ angle in rad).
    k_br : float
        Brightness threshold in units of ``sigma / |E|``.
    bright_tol : float
        Extra relative brightening tolerated as background.
    shadow_lo : float
        Darkest brightness ratio still taken for a shadow (darker = foreground).
    shadow_deep : float
        Shadow pixels darker than this ratio are *deep*: with ``floor_shadows`` they must be
        confirmed as floor shadows by the other views (:mod:`swarmcap.cues.floor`).
    floor_shadows : bool
        Multi-view floor-shadow check (needs the rig and ≥ 2 cameras; plate/median only).
    floor_z : float
        Height of the floor plane [m] for that check.
    floor_open_px : int
        Opening [px at 540 rows, scaled] of the pixels that check turns into foreground.
    sigma_min : float
        Floor of the noise level [grey levels].
    open_px, close_px : int
        Opening / closing kernel sizes [px] at 540 image rows (scaled with image height).
    min_area_frac : float
        A mask with fewer pixels than this fraction of the image means "no person".
    min_blob_frac, near_frac : float
        Component selection without prior (see module docstring).
    min_prior_overlap : float
        Component selection with prior: fraction of the component inside the prior.
    min_prior_px : int
        Or at least this many of its pixels inside the prior.
    hole_frac : float
        Fill enclosed holes smaller than this fraction of the kept area.
    grabcut : bool
        Refine with graph cut (slow: about 0.1–0.5 s per view).
    grabcut_iters : int
        grabCut iterations.
    median_frames : int
        Frames sampled (evenly) for the ``"median"`` model.
    mog_history : int
        History length of the MOG2/KNN baselines.
    prior : PriorConfig
        Settings of the ``"prior"`` (model-guided) method.
    segment_threshold : float
        ``"segment"``: person probability above which a pixel is foreground.
    segment_complexity : {0, 1}
        ``"segment"``: BlazePose model, 0 lite, 1 full.
    segment_dilate_px : int
        ``"segment"``: the mask grown by this many pixels (a 3×3 square each).  The
        segmenter's outline runs just inside thin extremities (toes, heels, fingers, the top
        of the head): on Pose2Sim's balancing trial at half resolution 92 % of OpenPose's
        keypoints (confidence > 0.3) lie inside the 0.5 mask, 95 % after 1 px, 97 % after 2.
    auto_segment : bool
        Footage without a clean plate is segmented with ``"segment"`` when the segmenter is
        installed (:func:`swarmcap.cues.segment.segmenter_available`) instead of tracked in
        background passes (:mod:`swarmcap.track.passes`).
    """

    method: str = "plate"
    k_cand: float = 2.0
    k_cd: float = 4.5
    tan_cd: float = 0.06
    k_br: float = 4.5
    bright_tol: float = 0.06
    shadow_lo: float = 0.5
    shadow_deep: float = 0.85
    floor_shadows: bool = True
    floor_z: float = 0.0
    floor_open_px: int = 3
    sigma_min: float = 1.5
    open_px: int = 3
    close_px: int = 7
    min_area_frac: float = 0.0005
    min_blob_frac: float = 0.01
    near_frac: float = 0.3
    min_prior_overlap: float = 0.3
    min_prior_px: int = 50
    hole_frac: float = 0.02
    grabcut: bool = False
    grabcut_iters: int = 3
    median_frames: int = 25
    mog_history: int = 200
    prior: PriorConfig = field(default_factory=PriorConfig)
    segment_threshold: float = 0.5
    segment_complexity: int = 1
    segment_dilate_px: int = 1
    auto_segment: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"foreground method must be one of {METHODS}, got {self.method!r}")
        check_fields(self, {
            "k_cand": GAIN, "k_cd": GAIN, "k_br": GAIN, "tan_cd": (0.0, 10.0),
            "bright_tol": (0.0, 10.0), "shadow_lo": UNIT, "shadow_deep": UNIT,
            "floor_z": (-5.0, 5.0), "floor_open_px": KERNEL_PX, "sigma_min": (0.0, 255.0),
            "open_px": KERNEL_PX, "close_px": KERNEL_PX, "min_area_frac": UNIT,
            "min_blob_frac": UNIT, "near_frac": (0.0, 100.0), "min_prior_overlap": UNIT,
            "min_prior_px": NONNEG, "hole_frac": UNIT, "grabcut_iters": (1, 100),
            "median_frames": (1, 10_000), "mog_history": (1, 1_000_000),
            "segment_threshold": Range(0.0, 1.0, lo_open=True, hi_open=True)})
        if self.segment_complexity not in (0, 1):
            raise ValueError(f"segment_complexity must be 0 or 1, got {self.segment_complexity}")
        check_range("segment_dilate_px", self.segment_dilate_px, (0, 16), integer=True)


@dataclass
class BackgroundModel:
    """Expected background colour of one camera and its noise level.

    Attributes
    ----------
    mean : ndarray, shape (H, W, 3), uint8
        Expected BGR colour (plate or median); unused by MOG2/KNN.
    sigma : float
        Image noise level [grey levels] (robust estimate, see :func:`estimate_noise`).
    method : str
        Which model built it.
    subtractor : cv2.BackgroundSubtractor or None
        The OpenCV subtractor for ``"mog2"``/``"knn"``.
    known : ndarray (H, W) bool or None
        ``"prior"`` models: where ``mean`` is a valid background colour (elsewhere it is
        inpainted per frame); None = nowhere.  ``"given"`` models: the capture's given mask
        of the first frame, which enters only the :meth:`fingerprint` (cache keys).
    """

    mean: U8Image
    sigma: float
    method: str = "plate"
    subtractor: cv2.BackgroundSubtractor | None = None
    known: BoolImage | None = None
    _inv: tuple[NDArray[np.float32], NDArray[np.float32]] | None = field(default=None,
                                                                          repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Image ``(height, width)``."""
        return int(self.mean.shape[0]), int(self.mean.shape[1])

    def norms(self) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """``1 / |E|^2`` and ``1 / |E|`` per pixel, ``(H, W)`` float32 (|E| ≥ 1; cached)."""
        if self._inv is None:
            f = self.mean.astype(np.float32)
            n2 = np.maximum(np.einsum("ijk,ijk->ij", f, f), np.float32(1.0))
            self._inv = ((1.0 / n2).astype(np.float32), (1.0 / np.sqrt(n2)).astype(np.float32))
        return self._inv

    def fingerprint(self) -> str:
        """Short hash of the model (for cache keys)."""
        h = hashlib.sha1(self.method.encode())
        h.update(np.ascontiguousarray(self.mean[::7, ::7]).tobytes())
        h.update(f"{self.sigma:.4f}".encode())
        if self.known is not None:
            h.update(np.packbits(self.known[::7, ::7]).tobytes())
        return h.hexdigest()[:16]


def as_bgr(image: np.ndarray) -> U8Image:
    """Any uint8 image (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) → contiguous BGR (H, W, 3)."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"image must be uint8, got {img.dtype}")
    if img.ndim == 2:
        return np.asarray(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR), np.uint8)
    if img.ndim == 3 and img.shape[2] == 1:
        return np.asarray(cv2.cvtColor(img[:, :, 0], cv2.COLOR_GRAY2BGR), np.uint8)
    if img.ndim == 3 and img.shape[2] == 4:
        return np.asarray(cv2.cvtColor(img, cv2.COLOR_BGRA2BGR), np.uint8)
    if img.ndim == 3 and img.shape[2] == 3:
        return np.ascontiguousarray(img)
    raise ValueError(f"image must be (H, W) or (H, W, 3) uint8, got shape {img.shape}")


def estimate_noise(images: Iterable[np.ndarray], mean: U8Image, sigma_min: float = 1.5) -> float:
    """Robust image-noise level [grey levels] of frames against an expected background.

    ``sigma = 1.4826 * median |I - E|`` over every 3rd pixel and channel of each frame; the
    person (a minority of pixels) does not move the median much.

    Parameters
    ----------
    images : iterable of ndarray (H, W, 3) uint8
    mean : ndarray (H, W, 3) uint8
    sigma_min : float
        Lower bound of the result.

    Returns
    -------
    float
    """
    vals = []
    ref = mean[::3, ::3].astype(np.int16)
    for img in images:
        d = np.abs(as_bgr(img)[::3, ::3].astype(np.int16) - ref)
        vals.append(float(np.median(d)))
    if not vals:
        return float(sigma_min)
    return max(float(sigma_min), 1.4826 * float(np.median(vals)))


def median_background(frames: Sequence[np.ndarray],
                      exclude: Sequence[np.ndarray | None] | None = None,
                      strip: int = 64) -> tuple[U8Image, NDArray[np.int32]]:
    """Per-pixel temporal median of frames, ignoring excluded pixels.

    Parameters
    ----------
    frames : sequence of ndarray (H, W, 3) uint8
        Frames of one static camera.
    exclude : sequence of (H, W) bool or None, optional
        Per frame, pixels that must not vote (e.g. where the person is known to be).
    strip : int
        Rows processed at a time (bounds memory).

    Returns
    -------
    plate : ndarray (H, W, 3) uint8
        Median of the votes; where no frame votes, the median of all frames.
    votes : ndarray (H, W) int32
        Number of frames that voted for each pixel.
    """
    if len(frames) == 0:
        raise ValueError("median_background: no frames")
    imgs = [as_bgr(f) for f in frames]
    H, W = imgs[0].shape[:2]
    for k, f in enumerate(imgs):
        if f.shape[:2] != (H, W):
            raise ValueError(f"median_background: frame {k} has shape {f.shape}, expected "
                             f"{(H, W, 3)}")
    plate = np.empty((H, W, 3), np.uint8)
    votes = np.zeros((H, W), np.int32)
    n = len(imgs)
    for r0 in range(0, H, strip):
        r1 = min(H, r0 + strip)
        stack = np.stack([f[r0:r1] for f in imgs]).astype(np.uint16)      # (n, h, W, 3)
        full = np.sort(stack, axis=0)[n // 2].astype(np.uint8)
        if exclude is None:
            plate[r0:r1] = full
            votes[r0:r1] = n
            continue
        ex = np.zeros(stack.shape[:3], bool)
        for k, m in enumerate(exclude):
            if m is not None:
                ex[k] = np.asarray(m, bool)[r0:r1]
        stack[ex] = 1000                               # sorts after every real value
        cnt = (~ex).sum(axis=0)                        # (h, W)
        srt = np.sort(stack, axis=0)
        idx = np.clip(cnt // 2, 0, n - 1)
        med = np.take_along_axis(srt, idx[None, :, :, None].repeat(3, axis=3), axis=0)[0]
        blk = np.where((cnt > 0)[:, :, None], med, full).astype(np.uint8)
        plate[r0:r1] = blk
        votes[r0:r1] = cnt
    return plate, votes


def plate_model(plate: np.ndarray, noise_frames: Iterable[np.ndarray] = (),
                sigma: float | None = None, sigma_min: float = 1.5,
                method: str = "plate") -> BackgroundModel:
    """A background model from a clean plate (or a median image).

    Parameters
    ----------
    plate : ndarray (H, W, 3) or (H, W) uint8
    noise_frames : iterable of frames
        Used to estimate the noise level when ``sigma`` is not given.
    sigma : float, optional
        Noise level [grey levels].
    """
    mean = as_bgr(plate)
    if sigma is None:
        sigma = estimate_noise(noise_frames, mean, sigma_min)
    return BackgroundModel(mean=mean, sigma=max(float(sigma), sigma_min), method=method)


def prior_model(shape: tuple[int, int], plate: np.ndarray | None = None,
                known: np.ndarray | None = None, sigma: float = 0.0) -> BackgroundModel:
    """A ``"prior"`` (model-guided) background model: an optional partial plate.

    Parameters
    ----------
    shape : (H, W)
        Image size [px].
    plate : ndarray (H, W, 3) or (H, W) uint8, optional
        Background colours, valid where ``known`` (e.g. a :func:`median_background` of frames
        with the person excluded).
    known : ndarray (H, W) bool, optional
        Where ``plate`` is valid (default: everywhere when ``plate`` is given, else nowhere).
    sigma : float
        Noise level [grey levels] (informative only; the method measures its own).

    Returns
    -------
    BackgroundModel
        ``method == "prior"``.
    """
    H, W = int(shape[0]), int(shape[1])
    if plate is None:
        return BackgroundModel(mean=np.zeros((H, W, 3), np.uint8), sigma=float(sigma),
                               method="prior", known=np.zeros((H, W), bool))
    mean = as_bgr(plate)
    if mean.shape[:2] != (H, W):
        raise ValueError(f"prior_model: plate is {mean.shape[:2]}, expected {(H, W)}")
    kn = np.ones((H, W), bool) if known is None else np.asarray(known, bool)
    if kn.shape != (H, W):
        raise ValueError(f"prior_model: known mask is {kn.shape}, expected {(H, W)}")
    return BackgroundModel(mean=mean, sigma=float(sigma), method="prior", known=kn)


def given_model(shape: tuple[int, int], first: np.ndarray | None = None) -> BackgroundModel:
    """A ``"given"`` model: no background; the capture supplies the foreground masks.

    Parameters
    ----------
    shape : (H, W)
        Image size [px].
    first : ndarray (H, W) bool, optional
        The given mask of the first frame (kept in ``known``, for the fingerprint only).

    Returns
    -------
    BackgroundModel
        ``method == "given"``, ``mean`` all zeros.
    """
    H, W = int(shape[0]), int(shape[1])
    known = None
    if first is not None:
        known = np.asarray(first, bool)
        if known.shape != (H, W):
            known = cv2.resize(known.view(np.uint8), (W, H),
                               interpolation=cv2.INTER_NEAREST).astype(bool)
    return BackgroundModel(mean=np.zeros((H, W, 3), np.uint8), sigma=0.0, method="given",
                           known=known)


def subtractor_model(method: str, frames: Sequence[np.ndarray], history: int = 200,
                     shape: tuple[int, int] | None = None) -> BackgroundModel:
    """OpenCV MOG2 / KNN baseline, warmed up on ``frames`` (shadow detection on)."""
    if method == "mog2":
        sub: cv2.BackgroundSubtractor = cv2.createBackgroundSubtractorMOG2(
            history=history, detectShadows=True)
    elif method == "knn":
        sub = cv2.createBackgroundSubtractorKNN(history=history, detectShadows=True)
    else:
        raise ValueError(f"not a subtractor method: {method!r}")
    imgs = [as_bgr(f) for f in frames]
    for f in imgs:
        sub.apply(f)
    if imgs:
        mean = as_bgr(np.asarray(sub.getBackgroundImage()))
    elif shape is not None:
        mean = np.zeros((*shape, 3), np.uint8)
    else:
        raise ValueError("subtractor_model: need frames or a shape")
    return BackgroundModel(mean=mean, sigma=0.0, method=method, subtractor=sub)


def classify(image: np.ndarray, model: BackgroundModel,
             cfg: ForegroundConfig) -> tuple[BoolImage, BoolImage]:
    """Raw per-pixel foreground and shadow masks of the whole image (no cleaning).

    Parameters
    ----------
    image : ndarray (H, W, 3) uint8
        BGR frame of the model's size.
    model : BackgroundModel
    cfg : ForegroundConfig

    Returns
    -------
    fg, shadow : ndarray (H, W) bool
    """
    fg, sh = classify_levels(image, model, cfg)
    return fg.view(bool), sh > 0


def classify_levels(image: np.ndarray, model: BackgroundModel, cfg: ForegroundConfig,
                    roi: tuple[int, int, int, int] | None = None, crop: bool = False
                    ) -> tuple[U8Image, U8Image]:
    """Raw foreground (0/1) and shadow levels (0 none, 1 shallow, 2 deep), uint8 (H, W).

    *Deep* shadow pixels have a brightness ratio below ``cfg.shadow_deep``; the MOG2/KNN
    baselines mark all their shadows shallow.  With ``roi = (x0, y0, x1, y1)`` only that box
    is tested (plate/median; 0 elsewhere), and with ``crop`` only that box is returned
    (``(y1 - y0, x1 - x0)``, the box clipped to the image; plate/median only).
    """
    img = as_bgr(image)
    H, W = img.shape[:2]
    if model.subtractor is not None:
        if crop:
            raise ValueError("classify_levels: crop needs a plate/median model")
        out = np.asarray(model.subtractor.apply(img))
        return (out == 255).view(np.uint8), (out == 127).view(np.uint8)
    inv_n2, inv_n = model.norms()
    y0, y1, x0, x1 = _rows_cols(roi, H, W)
    oy, ox = (y0, x0) if crop else (0, 0)
    shape = (max(0, y1 - y0), max(0, x1 - x0)) if crop else (H, W)
    fg = np.zeros(shape, np.uint8)
    sh = np.zeros(shape, np.uint8)
    th = _thresholds(model, cfg)
    cand = _candidates(img, model.mean, th[0], y0, y1, x0, x1)
    if cand.size:
        _horprasert(img, model.mean, inv_n2, inv_n, *th, fg, sh, cand, y0, x0, x1 - x0,
                    oy, ox)
    return fg, sh


def _candidates(img: U8Image, mean: U8Image, thr: F32, y0: int, y1: int, x0: int, x1: int
                ) -> NDArray[np.intp]:
    """Flat indices into the box ``y0:y1, x0:x1`` (row-major, box width) of the pixels that
    pass the candidate pre-test: ``max_c |I_c - E_c| > thr``.

    The channel differences are integers, so the test is ``max |I - E| > floor(thr)`` in
    8-bit arithmetic (OpenCV, vectorised), exactly what the float test decides.
    """
    if y1 <= y0 or x1 <= x0 or not thr < 255:
        return np.zeros(0, np.intp)
    d = cv2.absdiff(img[y0:y1, x0:x1], mean[y0:y1, x0:x1])
    c0, c1, c2 = cv2.split(d)
    dmax = cv2.max(cv2.max(c0, c1), c2)
    return np.flatnonzero(dmax > np.uint8(int(np.floor(thr))))


F32 = np.float32
_Thresholds = tuple[F32, F32, F32, F32, F32, F32, F32]


def _thresholds(model: BackgroundModel, cfg: ForegroundConfig) -> _Thresholds:
    """The colour test's thresholds, float32: ``thr, cd_abs, tan_cd, br_abs, bright_tol,
    shadow_lo, shadow_deep`` (the parameters of :func:`_horprasert`)."""
    sigma = max(model.sigma, cfg.sigma_min)
    thr = max(cfg.k_cand, min(cfg.k_cd, cfg.k_br) / np.sqrt(3.0)) * sigma
    return (F32(thr), F32(cfg.k_cd * sigma), F32(cfg.tan_cd), F32(cfg.k_br * sigma),
            F32(cfg.bright_tol), F32(cfg.shadow_lo), F32(cfg.shadow_deep))


def _rows_cols(roi: tuple[int, int, int, int] | None, H: int, W: int
               ) -> tuple[int, int, int, int]:
    """``y0, y1, x0, x1`` of ``roi = (x0, y0, x1, y1)`` clipped to the image (all of it: None)."""
    x0, y0, x1, y1 = (0, 0, W, H) if roi is None else roi
    return max(0, int(y0)), min(H, int(y1)), max(0, int(x0)), min(W, int(x1))


def classify_levels_reference(image: np.ndarray, model: BackgroundModel, cfg: ForegroundConfig,
                              roi: tuple[int, int, int, int] | None = None
                              ) -> tuple[U8Image, U8Image]:
    """Slow, obvious NumPy form of :func:`classify_levels` for plate/median models.

    The colour test of the module docstring written with whole-image arrays, in float32 as
    the kernel :func:`_horprasert` computes it.  The kernel is compiled with ``fastmath``
    (its sums may be reassociated, products fused), so a pixel whose brightness or
    chromaticity distortion lies within a few float32 ulps of a threshold may fall on the
    other side; every other pixel agrees exactly (``tests/test_cues.py`` holds the kernel to
    this).

    Returns
    -------
    fg, shadow : ndarray (H, W) uint8
        Foreground 0/1 and shadow levels (0 none, 1 shallow, 2 deep); 0 outside ``roi``.
    """
    img = as_bgr(image)
    H, W = img.shape[:2]
    if model.subtractor is not None:
        raise ValueError("classify_levels_reference: plate/median models only")
    inv_n2, inv_n = model.norms()
    thr, cd_abs, tan_cd, br_abs, bright_tol, shadow_lo, shadow_deep = _thresholds(model, cfg)
    one = np.float32(1.0)
    i = img.astype(np.float32)
    e = model.mean.astype(np.float32)
    tested = np.abs(i - e).max(axis=2) > thr                 # the candidate pre-test
    alpha = (i[..., 0] * e[..., 0] + i[..., 1] * e[..., 1] + i[..., 2] * e[..., 2]) * inv_n2
    r = i - alpha[..., None] * e
    cd = np.sqrt(r[..., 0] * r[..., 0] + r[..., 1] * r[..., 1] + r[..., 2] * r[..., 2])
    enorm = one / inv_n                                      # |E|
    rel = br_abs * inv_n                                     # k_br sigma / |E|
    fg = tested & ((cd > cd_abs + tan_cd * np.abs(alpha) * enorm) | (alpha < shadow_lo)
                   | (alpha > one + rel + bright_tol))
    shadow = tested & ~fg & (alpha < one - rel)
    level = np.where(shadow, np.where(alpha < shadow_deep, 2, 1), 0).astype(np.uint8)
    inside = np.zeros((H, W), bool)
    y0, y1, x0, x1 = _rows_cols(roi, H, W)
    inside[y0:y1, x0:x1] = True
    return (fg & inside).astype(np.uint8), np.where(inside, level, 0).astype(np.uint8)


@njit(cache=True, nogil=True, fastmath=True)
def _horprasert(img: np.ndarray, mean: np.ndarray, inv_n2: np.ndarray, inv_n: np.ndarray,
                thr: F32, cd_abs: F32, tan_cd: F32, br_abs: F32, bright_tol: F32,
                shadow_lo: F32, shadow_deep: F32, fg: np.ndarray, sh: np.ndarray,
                cand: np.ndarray, y0: int, x0: int, w: int, oy: int, ox: int) -> None:
    """Numba kernel of :func:`classify` at the candidate pixels ``cand`` (flat indices into
    the box of width ``w`` at ``(x0, y0)``, :func:`_candidates`; releases the GIL, so cameras
    can run in threads); pixel ``(y, x)`` of the image is written to ``fg[y - oy, x - ox]``
    (and ``sh``).  Reference: :func:`classify_levels_reference`."""
    row = 0
    start = 0                            # flat index of the box row ``row``
    for k in range(cand.shape[0]):
        while cand[k] >= start + w:      # (the indices ascend: walk the rows)
            row += 1
            start += w
        y = y0 + row
        x = x0 + (cand[k] - start)
        i0 = np.float32(img[y, x, 0])
        i1 = np.float32(img[y, x, 1])
        i2 = np.float32(img[y, x, 2])
        e0 = np.float32(mean[y, x, 0])
        e1 = np.float32(mean[y, x, 1])
        e2 = np.float32(mean[y, x, 2])
        d = max(abs(i0 - e0), abs(i1 - e1), abs(i2 - e2))
        if d <= thr:  # (never: the candidates passed this test)
            continue
        alpha = (i0 * e0 + i1 * e1 + i2 * e2) * inv_n2[y, x]
        r0 = i0 - alpha * e0
        r1 = i1 - alpha * e1
        r2 = i2 - alpha * e2
        cd = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        enorm = np.float32(1.0) / inv_n[y, x]
        rel = br_abs * inv_n[y, x]
        if (cd > cd_abs + tan_cd * abs(alpha) * enorm or alpha < shadow_lo
                or alpha > np.float32(1.0) + rel + bright_tol):
            fg[y - oy, x - ox] = 1
        elif alpha < np.float32(1.0) - rel:
            sh[y - oy, x - ox] = 2 if alpha < shadow_deep else 1


def _kernel(px: int, rows: int) -> np.ndarray | None:
    """Elliptic kernel of ``px`` pixels at 540 rows (:func:`px_at_rows`); None below 2 px."""
    k = px_at_rows(px, rows)
    if k < 2:
        return None
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k | 1, k | 1))


def clean_mask(raw: BoolImage, cfg: ForegroundConfig,
               prior: BoolImage | None = None, rows: int | None = None) -> BoolImage:
    """Morphology, connected components and hole filling (see module docstring).

    Parameters
    ----------
    raw : ndarray (H, W) bool
        Raw foreground.
    cfg : ForegroundConfig
    prior : ndarray (H, W) bool, optional
        Where the person is expected (projected prediction, dilated).
    rows : int, optional
        Height of the full image when ``raw`` is a crop of it (kernel sizes scale with it);
        default ``raw``'s own height.

    Returns
    -------
    ndarray (H, W) bool
        The person's pixels; all False when nothing qualifies.
    """
    H, W = raw.shape
    R = int(rows) if rows is not None else H
    m: Any = raw.view(np.uint8) if raw.dtype == np.bool_ else (raw > 0).astype(np.uint8)
    ko = _kernel(cfg.open_px, R)
    if ko is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, ko)
    kc = _kernel(cfg.close_px, R)
    if kc is not None:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kc)
    # components on a max-pooled copy (factor f ≈ rows / 135): 16x fewer pixels; a
    # full-resolution component always lies inside one pooled component
    f = max(1, R // 135)
    if f > 1:
        hs, ws = -(-H // f), -(-W // f)
        small: Any = (cv2.resize(m * np.uint8(255), (ws, hs),
                                 interpolation=cv2.INTER_AREA) > 0).view(np.uint8)
    else:
        small = m
    n, lab, stats, _ = cv2.connectedComponentsWithStats(small, connectivity=8)
    if n <= 1:
        return np.zeros((H, W), bool)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.zeros(n, bool)
    if prior is not None:
        pr = np.asarray(prior, bool)
        if f > 1:
            pr = cv2.resize(pr.view(np.uint8) * np.uint8(255), (ws, hs),
                            interpolation=cv2.INTER_AREA) > 127
        inside = np.bincount(lab[pr].ravel(), minlength=n)[1:]
        ok = (inside >= cfg.min_prior_overlap * areas) | (inside * f * f >= cfg.min_prior_px)
        keep[1:] = ok
    else:
        big = int(np.argmax(areas))
        x, y, w, h = stats[1 + big, :4]
        margin = cfg.near_frac * max(h, w)
        bx0, by0, bx1, by1 = x - margin, y - margin, x + w + margin, y + h + margin
        sx, sy, sw, sh = (stats[1:, i] for i in range(4))
        near = (sx < bx1) & (sx + sw > bx0) & (sy < by1) & (sy + sh > by0)
        keep[1:] = near & (areas >= cfg.min_blob_frac * areas[big])
        keep[1 + big] = True
    if not keep.any():
        return np.zeros((H, W), bool)
    ksmall: Any = keep.view(np.uint8)[lab]
    if f > 1:
        ksmall = cv2.dilate(ksmall, np.ones((3, 3), np.uint8))
        up = cv2.resize(ksmall, (W, H), interpolation=cv2.INTER_NEAREST)
        out = cv2.bitwise_and(m, up).view(bool)
    else:
        out = ksmall.view(bool) & (m > 0)
    if cfg.hole_frac > 0:
        out = fill_holes(out, cfg.hole_frac * float(np.count_nonzero(out)))
    return out


def grabcut_refine(image: np.ndarray, mask: BoolImage, iters: int = 3,
                   band_px: int = 15, prior: BoolImage | None = None,
                   sure_fg: BoolImage | None = None) -> BoolImage:
    """Graph-cut refinement of a foreground mask (OpenCV ``grabCut`` with mask init).

    Inside the eroded mask (and ``sure_fg``) the label is sure foreground, in the rest of the
    mask probable foreground, in a band of ``band_px`` around it probable background (and in
    ``prior`` probable foreground where not in the mask), beyond it sure background.  Runs
    on the padded bounding box only.

    Parameters
    ----------
    image : ndarray (H, W, 3) uint8
    mask : ndarray (H, W) bool
        Initial foreground.
    iters : int
    band_px : int
        Width of the uncertain band [px].
    prior : ndarray (H, W) bool, optional
        Region where the person may be (probable foreground).
    sure_fg : ndarray (H, W) bool, optional
        Pixels known to be the person.

    Returns
    -------
    ndarray (H, W) bool
    """
    img = as_bgr(image)
    H, W = mask.shape
    region = mask if prior is None else (mask | prior)
    box = bbox(region, pad=2 * band_px)
    if box is None:
        return mask
    x0, y0, x1, y1 = box
    m = mask[y0:y1, x0:x1].astype(np.uint8)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band_px + 1, 2 * band_px + 1))
    gc = np.full(m.shape, cv2.GC_BGD, np.uint8)
    gc[cv2.dilate(m, k) > 0] = cv2.GC_PR_BGD
    if prior is not None:
        gc[prior[y0:y1, x0:x1]] = cv2.GC_PR_FGD
    gc[m > 0] = cv2.GC_PR_FGD
    gc[cv2.erode(m, k) > 0] = cv2.GC_FGD
    if sure_fg is not None:
        gc[sure_fg[y0:y1, x0:x1]] = cv2.GC_FGD
    if not (gc == cv2.GC_BGD).any() or not np.isin(gc, (cv2.GC_FGD, cv2.GC_PR_FGD)).any():
        return mask
    cut = grabcut(img[y0:y1, x0:x1], gc, iters)
    if cut is None:
        return mask
    out = np.zeros((H, W), bool)
    out[y0:y1, x0:x1] = cut
    return out


def extract_foreground(image: np.ndarray, model: BackgroundModel, cfg: ForegroundConfig,
                       prior: BoolImage | None = None,
                       model_mask: BoolImage | None = None) -> tuple[BoolImage, BoolImage]:
    """Foreground of one frame: :func:`classify`, :func:`clean_mask`, optional grabCut.

    For a ``"prior"`` model it is :func:`swarmcap.cues.prior.prior_foreground` instead.

    Parameters
    ----------
    image : ndarray (H, W, 3) uint8
    model : BackgroundModel
    cfg : ForegroundConfig
    prior : ndarray (H, W) bool, optional
        Where the person is expected (projected pose, dilated): component selection.
    model_mask : ndarray (H, W) bool, optional
        ``"prior"`` models: the projected body, not dilated (default ``prior``).  Without
        either the result is empty.

    Returns
    -------
    fg, shadow : ndarray (H, W) bool
        Cleaned person mask and the raw shadow mask (all False for ``"prior"``).
    """
    if model.method == "prior":
        img = as_bgr(image)
        mm = model_mask if model_mask is not None else prior
        none = np.zeros(img.shape[:2], bool)
        if mm is None:
            return none, none
        known = model.known
        res = prior_foreground(img, mm, cfg.prior,
                               background=model.mean if known is not None and known.any()
                               else None, known=known)
        return res.fg, none
    raw, shadow = classify(image, model, cfg)
    return finish_foreground(image, raw, cfg, prior), shadow


def finish_foreground(image: np.ndarray, raw: BoolImage, cfg: ForegroundConfig,
                      prior: BoolImage | None = None,
                      roi: tuple[int, int, int, int] | None = None) -> BoolImage:
    """Raw foreground → person mask: :func:`clean_mask`, then optional grabCut.

    With ``roi = (x0, y0, x1, y1)`` (``raw`` is 0 outside it) the cleaning runs on that box
    only, with the kernel sizes of the full image.
    """
    if roi is not None and not cfg.grabcut:
        x0, y0, x1, y1 = roi
        out = np.zeros(raw.shape, bool)
        out[y0:y1, x0:x1] = clean_mask(
            np.ascontiguousarray(raw[y0:y1, x0:x1]), cfg,
            None if prior is None else np.ascontiguousarray(prior[y0:y1, x0:x1]),
            rows=raw.shape[0])
        return out
    fg = clean_mask(raw, cfg, prior)
    if cfg.grabcut and fg.any():
        fg = grabcut_refine(image, fg, cfg.grabcut_iters, prior=prior)
        fg = clean_mask(fg, cfg, prior)
    return fg
