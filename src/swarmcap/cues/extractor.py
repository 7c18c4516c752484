"""All cues of one frame in every camera: :class:`FrameCues` and :class:`CueExtractor`.

A :class:`CueExtractor` is built once per capture (background models, skin histogram) and
called per frame with the camera images.  Per camera it runs

1. foreground (:mod:`swarmcap.cues.background`), with a prior region when a pose is given
   (method ``"prior"``, :mod:`swarmcap.cues.prior`: no clean plate and too few frames for a
   median; the foreground is found around the projected pose, which is then required), or
   the capture's own masks (method ``"given"``: :meth:`CueExtractor.given_mask` asks
   ``capture.given_foreground(cam, frame)``, set up by :meth:`CueExtractor.from_capture`);
2. skin (:mod:`swarmcap.cues.skin`) inside the foreground's bounding box;
3. part labels (:mod:`swarmcap.cues.parts`);
4. Canny edges + truncated distance map (:mod:`swarmcap.cues.edges`).

With a pose and a plate/median model (the tracker's case) every stage runs on boxes around
the person only (:attr:`CueExtractor.crop`): the foreground on the region of interest
(:meth:`CueExtractor.roi`), skin and parts inside it, edges on the person's box grown by the
edge dilation and the distances on that grown by the cap; the priors are drawn on their own
boxes.  The cues are bit for bit those of the whole-image computation (``crop = False``, the
reference ``tests/test_cues_crop.py`` holds the boxes to), at a cost that follows the
person's size in pixels rather than the image's.

Bad input never raises: a missing camera model, a missing image, an image of the wrong
size, a black or overexposed frame, or a frame without a person gives a :class:`CueWarning`
naming the camera and the frame, and an empty cue for that camera (``valid`` False, all
foreground False, edge distance 255).

Cache: :meth:`CueExtractor.cached` stores each frame as ``<cache_dir>/NNNNNN.npz``
(uncompressed; boolean images bit-packed), where ``cache_dir`` is
``<capture>/cache/cues/<key>`` and ``key`` hashes the settings, the background models and the
skin histogram (:meth:`CueExtractor.key`).  Frames computed with an explicit pose are not
cached (they depend on it).
"""

from __future__ import annotations

import hashlib
import json
import threading
import time
import warnings
import weakref
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import JOINT_NAMES, SEGMENTS, BodyShape, joint_positions
from swarmcap.camera import Rig
from swarmcap.config import UNIT, Range, RangeError, check_fields
from swarmcap.cues.background import (
    KERNEL_PX,
    BackgroundModel,
    ForegroundConfig,
    as_bgr,
    classify_levels,
    clean_mask,
    extract_foreground,
    finish_foreground,
    given_model,
    median_background,
    plate_model,
    prior_model,
    subtractor_model,
)
from swarmcap.cues.edges import CAP, dilate_disk, dilate_disk_box, edge_box, edge_distance_box
from swarmcap.cues.floor import FloorMaps, confirm_floor_shadows
from swarmcap.cues.masks import Box, bbox, crop_of, px_at_rows
from swarmcap.cues.parts import below_knees, label_parts, leg_mask
from swarmcap.cues.skin import (
    SKIN_REGION_SEGMENTS,
    SkinModel,
    default_skin_model,
    hull_points,
    project_cuboids,
    segment_masks,
    segment_masks_box,
    skin_samples_from_pose,
)
from swarmcap.errors import InputError
from swarmcap.io.protocols import CaptureLike, GivenForeground

_T = TypeVar("_T")
_R = TypeVar("_R")


class CueWarning(UserWarning):
    """A camera's cue for a frame is empty (bad or missing input); names camera and frame."""


Crop = tuple[Box, NDArray[np.bool_]]
"""A mask known on a box of a camera image: ``((x0, y0, x1, y1), mask (y1 - y0, x1 - x0))``,
False beyond the box."""


@dataclass
class _CameraCues:
    """One camera's cues on the boxes they occupy (:meth:`CueExtractor._camera`): ``fg``,
    ``skin``, ``parts`` on ``box``; ``edges`` on ``ebox`` and ``dist`` on ``dbox`` (None: no
    edge pixel, the distance is the cap everywhere)."""

    box: Box
    fg: NDArray[np.bool_]
    skin: NDArray[np.bool_]
    parts: NDArray[np.uint8]
    ebox: Box = (0, 0, 0, 0)
    edges: NDArray[np.bool_] | None = None
    dbox: Box = (0, 0, 0, 0)
    dist: NDArray[np.uint8] = field(default_factory=lambda: np.zeros((0, 0), np.uint8))


PARALLEL_MIN_PX = 250_000
"""Default :attr:`CueExtractor.parallel_min_px`: on two cores, four 960×540 regions of
interest (≈ 0.5 Mpx) gain from two threads, four 480×270 ones (≈ 0.13 Mpx) do not."""


def _sl(box: Box) -> tuple[slice, slice]:
    """Row and column slices of a box ``(x0, y0, x1, y1)``."""
    return slice(box[1], box[3]), slice(box[0], box[2])


@dataclass(frozen=True)
class FrameCues:
    """Cues of one frame, all cameras, padded to the largest image (top-left aligned).

    Attributes
    ----------
    fg : ndarray (C, H, W) bool
        Foreground (person) mask.
    parts : ndarray (C, H, W) uint8
        Part labels: 0 background, 1 legs, 2 skin, 3 rest.
    edge_dist : ndarray (C, H, W) uint8
        Distance [px] to the nearest edge pixel, capped at ``CueConfig.edge_cap_px`` (255 in
        an empty cue).
    sizes : ndarray (C, 2) int64
        ``(w, h)`` of each camera's image; pixels beyond it are padding.
    valid : ndarray (C,) bool
        False where the camera's cue is empty (bad or missing frame).
    skin : ndarray (C, H, W) bool or None
        Skin mask (inside the foreground).
    edges : ndarray (C, H, W) bool or None
        Canny edge pixels (inside the dilated foreground).
    frame : int
        Frame index (-1 when unknown).
    """

    fg: NDArray[np.bool_]
    parts: NDArray[np.uint8]
    edge_dist: NDArray[np.uint8]
    sizes: NDArray[np.int64]
    valid: NDArray[np.bool_]
    skin: NDArray[np.bool_] | None = None
    edges: NDArray[np.bool_] | None = None
    frame: int = -1

    def __post_init__(self) -> None:
        C, H, W = self.fg.shape
        for name in ("parts", "edge_dist", "skin", "edges"):
            a = getattr(self, name)
            if a is not None and a.shape != (C, H, W):
                raise ValueError(f"FrameCues.{name} must be {(C, H, W)}, got {a.shape}")
        if self.sizes.shape != (C, 2) or self.valid.shape != (C,):
            raise ValueError(f"FrameCues: sizes {self.sizes.shape} / valid {self.valid.shape} "
                             f"do not match {C} cameras")

    @property
    def n_cameras(self) -> int:
        """Number of cameras C."""
        return int(self.fg.shape[0])

    def save(self, path: str | Path) -> None:
        """Write as an uncompressed ``.npz`` (bool images bit-packed), atomically."""
        import io

        from swarmcap.io.calibration import atomic_write_bytes

        arrs: dict[str, np.ndarray] = {
            "fg": np.packbits(self.fg, axis=-1), "parts": self.parts,
            "edge_dist": self.edge_dist, "sizes": self.sizes, "valid": self.valid,
            "shape": np.array(self.fg.shape), "frame": np.array(self.frame)}
        if self.skin is not None:
            arrs["skin"] = np.packbits(self.skin, axis=-1)
        if self.edges is not None:
            arrs["edges"] = np.packbits(self.edges, axis=-1)
        buf = io.BytesIO()
        np.savez(buf, allow_pickle=False, **arrs)
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> FrameCues:
        """Read a file written by :meth:`save`."""
        with np.load(Path(path)) as z:
            C, H, W = (int(v) for v in z["shape"])

            def unpack(key: str) -> NDArray[np.bool_] | None:
                if key not in z:
                    return None
                return np.unpackbits(z[key], axis=-1, count=W).astype(bool)

            fg = unpack("fg")
            assert fg is not None
            return cls(fg=fg, parts=z["parts"], edge_dist=z["edge_dist"], sizes=z["sizes"],
                       valid=z["valid"], skin=unpack("skin"), edges=unpack("edges"),
                       frame=int(z["frame"]))


CANNY = Range(0.0, 2040.0)
"""Allowed Canny thresholds: the largest 3×3 Sobel L1 gradient of 8-bit images is 2040."""


@dataclass(frozen=True)
class CueConfig:
    """Settings of all cues.

    Attributes
    ----------
    fg : ForegroundConfig
    skin : bool
        Detect skin (off for grey footage, which has no chromaticity: no pixel is skin).
    skin_threshold : float
        Back-projected skin probability threshold, in [0, 1].
    skin_min_bin_frac : float
        Skin bins with less of the sample are dropped (see :mod:`swarmcap.cues.skin`).
    leg_frac : float
        Legs' share of the silhouette's extent without a pose.
    skin_above_knees : bool
        Skin-coloured pixels below the higher knee are not skin (:func:`below_knees`).
    knee_frac : float
        Without a pose: knee height as a share of the silhouette's extent.
    skin_near_model : bool
        With a pose: skin only near the projected head and arms
        (:meth:`CueExtractor.skin_region`).
    hip_offset : float
        With a pose, the leg split is this far below the pelvis origin [m].
    canny_low, canny_high : float
        Canny thresholds.
    edge_dilate_px : int
        Silhouette dilation for the edge mask [px] at 540 rows (scaled).
    edge_cap_px : int
        Largest stored edge distance [px] (≤ 255; must exceed the fitness's ``edge_trunc``).
    prior_px : int
        Dilation of the projected pose for the foreground prior [px] at 540 rows (scaled).
    roi_pad : float
        With a pose, the foreground is searched only in the prior's bounding box grown by
        this share of its larger side (:meth:`CueExtractor.roi`); < 0 = whole image.
    black_level : float
        Mean grey below which a frame is "black".
    saturated_frac : float
        Fraction of saturated (all channels ≥ 250) pixels above which a frame is
        "overexposed".
    keep_edges : bool
        Store the edge images in :class:`FrameCues`.
    """

    fg: ForegroundConfig = field(default_factory=ForegroundConfig)
    skin: bool = True
    skin_threshold: float = 0.5
    skin_min_bin_frac: float = 0.01
    leg_frac: float = 0.5
    skin_above_knees: bool = True
    knee_frac: float = 0.285
    skin_near_model: bool = True
    hip_offset: float = 0.03
    canny_low: float = 40.0
    canny_high: float = 100.0
    edge_dilate_px: int = 6
    edge_cap_px: int = 64
    prior_px: int = 25
    roi_pad: float = 0.25
    black_level: float = 8.0
    saturated_frac: float = 0.6
    keep_edges: bool = True

    def __post_init__(self) -> None:
        check_fields(self, {
            "skin_threshold": UNIT, "skin_min_bin_frac": Range(0.0, 1.0, hi_open=True),
            "leg_frac": UNIT, "knee_frac": UNIT, "hip_offset": (-0.5, 0.5),
            "canny_low": CANNY, "canny_high": CANNY, "edge_dilate_px": KERNEL_PX,
            "edge_cap_px": (1, CAP), "prior_px": KERNEL_PX, "roi_pad": (-1.0, 10.0),
            "black_level": (0.0, 255.0), "saturated_frac": UNIT})
        if self.canny_high < self.canny_low:
            raise RangeError("canny_high", self.canny_high,
                             f">= canny_low ({self.canny_low:g})")

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (JSON-able)."""
        return asdict(self)


class CueExtractor:
    """Per-frame cue extraction for one capture (see module docstring).

    Parameters
    ----------
    models : sequence of BackgroundModel or None
        One per camera, rig order; None = camera without a model (always empty cues).
    config : CueConfig, optional
    skin : SkinModel, optional
        Default: :func:`swarmcap.cues.skin.default_skin_model`.
    rig : swarmcap.camera.Rig, optional
        Needed for the view-dependent leg rule and pose priors.
    shape : swarmcap.body.BodyShape, optional
        Needed for pose priors.
    names : sequence of str, optional
        Camera names for messages (default: the rig's, else ``cam0``...).
    sizes : sequence of (w, h), optional
        Image sizes of cameras without a model (default: the rig's).
    cache_dir : path, optional
        Where :meth:`cached` keeps frames.
    threads : int
        Cameras processed concurrently (OpenCV and the numba kernels release the GIL);
        results do not depend on it.  A frame with a pose whose cameras hold fewer than
        :attr:`parallel_min_px` pixels of work is processed in turn all the same (see
        :meth:`_map`).
    """

    def __init__(self, models: Sequence[BackgroundModel | None],
                 config: CueConfig | None = None, skin: SkinModel | None = None,
                 rig: Rig | None = None, shape: BodyShape | None = None,
                 names: Sequence[str] | None = None,
                 sizes: Sequence[tuple[int, int]] | None = None,
                 cache_dir: str | Path | None = None, threads: int = 1) -> None:
        self.models = list(models)
        self.threads = max(1, int(threads))
        self._pool: ThreadPoolExecutor | None = None
        self._pool_size = 0
        self._pool_finalizer: weakref.finalize[..., CueExtractor] | None = None
        self._floor: FloorMaps | None = None
        self._knees: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._proj: tuple[NDArray[np.float64], list[NDArray[np.float64] | None]] | None = None
        self._hulls: dict[int, tuple[NDArray[np.float64], dict[str, NDArray[np.int32]]]] = {}
        self.config = config or CueConfig()
        self.skin = skin if skin is not None else default_skin_model()
        self.skin.threshold = self.config.skin_threshold
        self.rig = rig
        self.shape = shape
        C = len(self.models)
        if rig is not None and len(rig) != C:
            raise ValueError(f"CueExtractor: {C} models for a rig of {len(rig)} cameras")
        self.names = list(names) if names is not None else (
            list(rig.names) if rig is not None else [f"cam{c}" for c in range(C)])
        sz: list[tuple[int, int]] = []
        for c, m in enumerate(self.models):
            if m is not None:
                sz.append((m.shape[1], m.shape[0]))
            elif sizes is not None:
                sz.append((int(sizes[c][0]), int(sizes[c][1])))
            elif rig is not None:
                w, h = rig[c].size
                sz.append((int(w), int(h)))
            else:
                raise ValueError(f"CueExtractor: camera {self.names[c]} has no model and no size")
        self.sizes = np.array(sz, np.int64).reshape(C, 2)
        self.H = int(self.sizes[:, 1].max()) if C else 0
        self.W = int(self.sizes[:, 0].max()) if C else 0
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self._segmenters: dict[int, Any] = {}
        self._segmenters_lock = threading.Lock()
        self.given: GivenForeground | None = None
        """``"given"`` models: ``callable(cam, frame) -> (H, W) bool`` (the capture's
        ``given_foreground``); set by :meth:`from_capture`."""
        self.timings: dict[str, list[float]] = defaultdict(list)
        self._unreadable: dict[tuple[int, int], str] = {}
        self.skin_region_segments: tuple[str, ...] = tuple(SKIN_REGION_SEGMENTS)
        self.crop = True
        """With a pose (a region of interest) and a plate/median model, compute every stage
        on the boxes around the person only (:meth:`cropped`); the cues are the same as with
        False (every stage after the ROI-restricted foreground on the whole image, the
        reference ``tests/test_cues_crop.py`` holds the boxes to)."""
        self.parallel_min_px = PARALLEL_MIN_PX
        """Fewest pixels of work in a frame with a pose (the cameras' regions of interest,
        whole images where there is none) for the cameras to run in the pool: below it the
        threads cost more (the GIL taken by many small NumPy calls) than they save.  Frames
        without a pose always use the pool (when ``threads`` > 1)."""
        self._parallel = True  # this frame's choice (set in __call__)

    # ------------------------------------------------------------------ building
    @classmethod
    def from_capture(cls, capture: CaptureLike, config: CueConfig | None = None,
                     skin: SkinModel | None = None, train_frames: Sequence[int] | None = None,
                     cache_dir: str | Path | None = None) -> CueExtractor:
        """Build background models and the skin model for a capture.

        Parameters
        ----------
        capture : CaptureLike
            E.g. :class:`swarmcap.io.capture.Capture`.
        config : CueConfig, optional
        skin : SkinModel, optional
            Default: loaded from the cache dir (``skin_histogram.npy``) when present, else
            learned from the initial pose in frame 0, else the generic model (warning).
        train_frames : sequence of int, optional
            Frames for the median / MOG2 / KNN models (default: ``median_frames`` evenly
            spaced over the capture).
        cache_dir : path, optional
            Folder for the skin model and :meth:`cached` frames (``<cache_dir>/cues/<key>/``);
            None = no cache.  Never inside the capture: source folders are read only (a run
            keeps its cache in ``RUN/cache``).
        """
        cfg = config or CueConfig()
        rig = capture.rig
        n = int(capture.n_frames)
        names = list(rig.names)
        if train_frames is None:
            k = max(1, min(cfg.fg.median_frames, n))
            train_frames = sorted({int(round(v)) for v in np.linspace(0, max(n - 1, 0), k)})
        models: list[BackgroundModel | None] = []
        for c, name in enumerate(names):
            models.append(build_model(capture, c, name, cfg.fg, train_frames))
        ext = cls(models, cfg, None, rig, getattr(capture, "shape", None), names)
        if cfg.fg.method == "given":
            ext.given = getattr(capture, "given_foreground", None)
        root = Path(getattr(capture, "root", "."))
        cache = Path(cache_dir) / "cues" if cache_dir is not None else None
        skin_path = (cache / f"skin_{ext.skin_key(capture)}.npy") if cache else None
        if skin is None and skin_path is not None and skin_path.exists():
            try:
                skin = SkinModel.load(skin_path)
            except (OSError, ValueError, KeyError):
                skin = None  # a damaged cache entry is rebuilt
        if skin is None:
            skin = learn_skin_from_capture(ext, capture, cfg)
            if skin is not None and skin_path is not None:
                try:
                    skin.save(skin_path)
                except OSError:
                    pass
        if skin is None:
            why = ("no skin visible at the initial pose in frame 0"
                   if getattr(capture, "initial_pose", None) is not None else
                   "no initial pose (initial_pose.toml) to learn the skin colour at")
            warnings.warn(CueWarning(f"{root}: {why}; using the generic skin model"),
                          stacklevel=2)
            skin = default_skin_model()
        ext.skin = skin
        ext.skin.threshold = cfg.skin_threshold
        if cache is not None:
            ext.cache_dir = cache / ext.key()
        return ext

    def _base_key(self) -> str:
        h = hashlib.sha1(json.dumps(self.config.to_dict(), sort_keys=True).encode())
        for m in self.models:
            h.update(b"none" if m is None else m.fingerprint().encode())
        return h.hexdigest()[:12]

    def skin_key(self, capture: CaptureLike) -> str:
        """Hash of what a skin model learned from ``capture`` is made of: the cue settings,
        the background models, the initial pose it is learned at and the body shape."""
        h = hashlib.sha1(self._base_key().encode())
        pose = getattr(capture, "initial_pose", None)
        h.update(b"no pose" if pose is None else
                 np.ascontiguousarray(pose, dtype=np.float64).tobytes())
        shape = getattr(capture, "shape", None)
        if shape is None:
            h.update(b"no shape")
        else:
            for arr in (shape.offsets, shape.box_lo, shape.box_hi):
                h.update(np.ascontiguousarray(arr, dtype=np.float64).tobytes())
        return h.hexdigest()[:12]

    def key(self) -> str:
        """Hash of settings, background models and skin histogram (the cache key)."""
        h = hashlib.sha1(self._base_key().encode())
        h.update(np.ascontiguousarray(self.skin.prob).tobytes())
        return h.hexdigest()[:12]

    # ------------------------------------------------------------------ per frame
    def _warn(self, c: int, frame: int, msg: str) -> None:
        warnings.warn(CueWarning(f"camera {self.names[c]!r} frame {frame}: {msg}; "
                                 "empty cue"), stacklevel=3)

    def check_image(self, c: int, frame: int, image: np.ndarray | None) -> np.ndarray | None:
        """The image as BGR if usable, else None (after a :class:`CueWarning`)."""
        m = self.models[c]
        if m is None:
            self._warn(c, frame, "no background model (no frames could be read)")
            return None
        if image is None:
            why = self._unreadable.pop((c, int(frame)), None)
            self._warn(c, frame, f"cannot read ({why})" if why else "no image")
            return None
        try:
            img = as_bgr(np.asarray(image))
        except ValueError as exc:
            self._warn(c, frame, f"unusable image ({exc})")
            return None
        if img.shape[:2] != m.shape:
            self._warn(c, frame, f"image is {img.shape[1]}x{img.shape[0]}, expected "
                       f"{m.shape[1]}x{m.shape[0]}")
            return None
        sub = np.ascontiguousarray(img[::8, ::8])  # (sums of integers: exact in any order)
        if float(sub.mean()) < self.config.black_level:
            self._warn(c, frame, f"black frame (mean {float(sub.mean()):.1f})")
            return None
        sat = float(np.mean(np.all(sub >= 250, axis=2)))
        if sat > self.config.saturated_frac:
            self._warn(c, frame, f"overexposed frame ({100 * sat:.0f}% saturated)")
            return None
        return img

    def model_mask(self, c: int, pose: np.ndarray | None) -> NDArray[np.bool_] | None:
        """Projected pose (union of all cuboids), (H_c, W_c) bool; None without pose/rig/shape."""
        if pose is None or self.rig is None or self.shape is None:
            return None
        return segment_masks(self.rig[c], pose, self.shape, SEGMENTS, self.projected(c, pose))

    def projected(self, c: int, pose: np.ndarray) -> NDArray[np.float64]:
        """:func:`~swarmcap.cues.skin.project_cuboids` of ``pose`` in camera ``c``, (S, 8, 2)
        [px] (kept for the last pose: the prior, skin region and leg split all ask).

        Raises
        ------
        ValueError
            If the extractor has no rig or no body shape.
        """
        if self.rig is None or self.shape is None:
            raise ValueError("CueExtractor.projected needs a rig and a body shape")
        p = np.asarray(pose, np.float64)
        cached = self._proj
        if cached is None or not np.array_equal(cached[0], p):
            cached = (p.copy(), [None] * len(self.models))
            self._proj = cached
        got = cached[1][c]
        if got is None:
            got = project_cuboids(self.rig[c], p, self.shape)
            cached[1][c] = got
        return got

    def _hull_points(self, c: int, pose: np.ndarray) -> dict[str, NDArray[np.int32]]:
        """:func:`~swarmcap.cues.skin.hull_points` of every cuboid of ``pose`` in camera
        ``c`` (kept with :meth:`projected`'s cache: the prior and the skin region both ask)."""
        proj = self.projected(c, pose)
        got = self._hulls.get(c)
        if got is None or got[0] is not proj:
            size = (int(self.sizes[c, 0]), int(self.sizes[c, 1]))
            got = (proj, hull_points(proj, SEGMENTS, size))
            self._hulls[c] = got
        return got[1]

    def knees(self, pose: np.ndarray | None) -> NDArray[np.float64] | None:
        """World knee centres ``(2, 3)`` [m] of a pose (None without pose or body shape;
        cached for the last pose, since every camera asks)."""
        if pose is None or self.shape is None:
            return None
        p = np.asarray(pose, np.float64)
        cached = self._knees
        if cached is not None and np.array_equal(cached[0], p):
            return cached[1]
        j = joint_positions(p[None], self.shape)[0]
        k = j[[JOINT_NAMES.index("LKnee"), JOINT_NAMES.index("RKnee")]]
        self._knees = (p.copy(), k)
        return k

    def prior(self, c: int, pose: np.ndarray | None) -> NDArray[np.bool_] | None:
        """Projected pose (all cuboids), dilated by ``prior_px``; None without pose/rig/shape."""
        return self._dilated(c, self.model_mask(c, pose))

    def prior_box(self, c: int, pose: np.ndarray | None) -> Crop | None:
        """:meth:`prior` on the box it covers: ``(box, mask)`` (:data:`Crop`; an empty box
        when the prior misses the image); None without pose/rig/shape."""
        return self._region_box(c, pose, SEGMENTS)

    def skin_region(self, c: int, pose: np.ndarray | None) -> Crop | None:
        """Where skin can be: the projected head, upper arms and forearms of ``pose``
        (:attr:`skin_region_segments`; the torso too for a bare-chested subject), dilated by
        ``prior_px``, on the box it covers (:data:`Crop`); None without pose/rig/shape."""
        return self._region_box(c, pose, self.skin_region_segments)

    def _region_box(self, c: int, pose: np.ndarray | None, segments: Sequence[str]
                    ) -> Crop | None:
        """The named cuboids of ``pose`` projected and dilated by ``prior_px``
        (:meth:`_dilated`) on the box they cover; None without pose/rig/shape."""
        if pose is None or self.rig is None or self.shape is None:
            return None
        got = segment_masks_box(self.rig[c], self.shape, segments, self.projected(c, pose),
                                self._hull_points(c, pose))
        if got is not None:
            size = (int(self.sizes[c, 0]), int(self.sizes[c, 1]))
            got = dilate_disk_box(got[1], got[0][:2], size,
                                  px_at_rows(self.config.prior_px, size[1]))
        return got if got is not None else ((0, 0, 0, 0), np.zeros((0, 0), bool))

    def _dilated(self, c: int, m: NDArray[np.bool_] | None) -> NDArray[np.bool_] | None:
        if m is None:
            return None
        h = int(self.sizes[c, 1])
        return dilate_disk(m, px_at_rows(self.config.prior_px, h))

    def uses_floor_check(self) -> bool:
        """Whether frames get the multi-view floor-shadow check (:mod:`swarmcap.cues.floor`)."""
        return bool(self.config.fg.floor_shadows and self.rig is not None
                    and len(self.models) >= 2
                    and any(m is not None and m.method in ("plate", "median")
                            for m in self.models))

    def roi(self, c: int, prior: NDArray[np.bool_] | None) -> tuple[int, int, int, int] | None:
        """Region ``(x0, y0, x1, y1)`` the foreground is searched in: the prior's bounding box
        grown by ``roi_pad`` × its larger side (None: the whole image, also when
        ``roi_pad < 0`` or there is no prior)."""
        if prior is None or self.config.roi_pad < 0:
            return None
        return self._roi_around(c, bbox(prior))

    def roi_box(self, c: int, prior: Crop | None) -> tuple[int, int, int, int] | None:
        """:meth:`roi` of a prior given as :meth:`prior_box`."""
        if prior is None or self.config.roi_pad < 0:
            return None
        b = bbox(prior[1])
        x0, y0 = prior[0][:2]
        return self._roi_around(c, None if b is None else
                                (b[0] + x0, b[1] + y0, b[2] + x0, b[3] + y0))

    def _roi_around(self, c: int, box: tuple[int, int, int, int] | None
                    ) -> tuple[int, int, int, int] | None:
        if box is None:
            return None
        x0, y0, x1, y1 = box
        pad = int(np.ceil(self.config.roi_pad * max(x1 - x0, y1 - y0)))
        w, h = int(self.sizes[c, 0]), int(self.sizes[c, 1])
        return max(0, x0 - pad), max(0, y0 - pad), min(w, x1 + pad), min(h, y1 + pad)

    def cropped(self, c: int, roi: tuple[int, int, int, int] | None) -> bool:
        """Whether camera ``c``'s cues are computed on boxes around the person (see
        :attr:`crop`): a ``roi``, a plate/median model, no grabCut."""
        return bool(self.crop and roi is not None and self._raw_capable(c)
                    and not self.config.fg.grabcut)

    def raw_foreground(self, c: int, frame: int, image: np.ndarray | None,
                       roi: tuple[int, int, int, int] | None = None, crop: bool = False
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Checked BGR image, raw foreground (uint8 0/1) and shadow levels (0/1/2) of one
        camera (plate/median models; only inside ``roi`` when given, and only that box with
        ``crop``), or None (unusable image: a warning was issued, or another method)."""
        model = self.models[c]
        if model is None or model.method not in ("plate", "median"):
            return None
        img = self.check_image(c, frame, image)
        if img is None:
            return None
        t0 = time.perf_counter()
        fg, sh = classify_levels(img, model, self.config.fg, roi, crop=crop and roi is not None)
        self.timings["classify"].append(1e3 * (time.perf_counter() - t0))
        return img, fg, sh

    def camera_cues(self, c: int, frame: int, image: np.ndarray | None,
                    pose: np.ndarray | None = None,
                    raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                    prior: NDArray[np.bool_] | None = None
                    ) -> dict[str, np.ndarray] | None:
        """Cues of one camera: dict of ``fg, skin, parts, edges, edge_dist`` (H_c, W_c), or
        None for an empty cue (a :class:`CueWarning` was issued).

        ``raw`` is this camera's :meth:`raw_foreground` of the whole image (possibly after the
        floor-shadow check); without it the image is classified here.  ``prior`` is
        :meth:`prior` of ``pose`` when already computed."""
        W, H = int(self.sizes[c, 0]), int(self.sizes[c, 1])
        full = (0, 0, W, H)
        pc = (full, prior) if prior is not None else self.prior_box(c, pose)
        res = self._camera(c, frame, image, pose, raw, pc,
                           crop=raw is None and self.cropped(c, self.roi_box(c, pc)))
        if res is None:
            return None
        cap = int(min(max(self.config.edge_cap_px, 1), CAP))
        edges = np.zeros((H, W), bool)
        dist = np.full((H, W), cap, np.uint8)
        if res.edges is not None:
            edges[_sl(res.ebox)] = res.edges
            dist[_sl(res.dbox)] = res.dist
        return {"fg": crop_of(res.fg, res.box, full), "skin": crop_of(res.skin, res.box, full),
                "parts": crop_of(res.parts, res.box, full), "edges": edges, "edge_dist": dist}

    def _camera(self, c: int, frame: int, image: np.ndarray | None, pose: np.ndarray | None,
                raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None, prior: Crop | None,
                crop: bool) -> _CameraCues | None:
        """Cues of one camera on the boxes they occupy (None: empty cue, after a warning).

        With ``crop`` (:meth:`cropped`) the foreground is classified and cleaned on the
        region of interest only (``raw``, if given, holds that box: :meth:`raw_foreground`
        with ``crop``), and every later stage runs on that box or on the boxes around the
        person it needs (edges: the person's box grown by the edge dilation; distances: that
        grown by the cap), with the same pixels as on the whole image.  Without it, today's
        whole-image computation (``raw`` of the whole image); its later stages are the same
        code on the box of the whole image."""
        cfg = self.config
        model = self.models[c]
        W, H = int(self.sizes[c, 0]), int(self.sizes[c, 1])
        roi = self.roi_box(c, prior)
        if raw is None and self._raw_capable(c):
            raw = self.raw_foreground(c, frame, image, roi, crop=crop)
            if raw is None:
                return None
        t0 = time.perf_counter()
        if raw is not None:
            img = raw[0]
        else:
            checked = self.check_image(c, frame, image)
            if checked is None:
                return None
            img = checked
        assert model is not None
        win = (0, 0, W, H)
        if crop:
            assert raw is not None and roi is not None and prior is not None
            # finish_foreground's cleaning of the ROI (no grabCut here: see cropped())
            win = roi
            fg = clean_mask(raw[1].view(bool), cfg.fg, crop_of(prior[1], prior[0], roi),
                            rows=H)
        else:
            pfull = None if prior is None else crop_of(prior[1], prior[0], win)
            whole = self._whole_image_foreground(c, frame, img, pose, raw, pfull, roi)
            if whole is None:
                return None
            fg = whole
        box = bbox(fg)
        t1 = time.perf_counter()
        self.timings["foreground"].append(1e3 * (t1 - t0))
        if box is None or int(np.count_nonzero(fg)) < cfg.fg.min_area_frac * H * W:
            self._warn(c, frame, "no person in view (foreground empty)")
            return None
        org = win[:2]
        X0, Y0, X1, Y1 = win
        img_w = img[Y0:Y1, X0:X1]
        skin = (self.skin.detect(img_w, fg, box) if cfg.skin
                else np.zeros(fg.shape, bool))
        cam = self.rig[c] if self.rig is not None else None
        if cfg.skin_above_knees and skin.any():
            skin &= ~below_knees(fg, cam, self.knees(pose), cfg.knee_frac, box, org)
        if cfg.skin_near_model and skin.any():
            region = self.skin_region(c, pose)
            if region is not None:
                skin &= crop_of(region[1], region[0], win)
        t2 = time.perf_counter()
        legs = leg_mask(fg, cam, pose, cfg.leg_frac, cfg.hip_offset, box, org)
        parts = label_parts(fg, skin, legs, box)
        t3 = time.perf_counter()
        dpx = px_at_rows(cfg.edge_dilate_px, H)
        gx0, gy0, gx1, gy1 = gbox = edge_box((box[0] + X0, box[1] + Y0, box[2] + X0,
                                              box[3] + Y0), (W, H), dpx)
        gray = cv2.cvtColor(np.ascontiguousarray(img[gy0:gy1, gx0:gx1]), cv2.COLOR_BGR2GRAY)
        got = edge_distance_box(np.ascontiguousarray(gray), crop_of(fg, win, gbox), gbox,
                                (W, H), cfg.canny_low, cfg.canny_high, dpx,
                                int(min(max(cfg.edge_cap_px, 1), CAP)))
        t4 = time.perf_counter()
        self.timings["skin"].append(1e3 * (t2 - t1))
        self.timings["parts"].append(1e3 * (t3 - t2))
        self.timings["edges"].append(1e3 * (t4 - t3))
        res = _CameraCues(win, fg, skin, parts)
        if got is not None:
            res.ebox, res.edges = gbox, got[0]
            res.dbox, res.dist = got[1], got[2]
        return res

    def _whole_image_foreground(self, c: int, frame: int, img: np.ndarray,
                                pose: np.ndarray | None,
                                raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
                                prior: NDArray[np.bool_] | None,
                                roi: tuple[int, int, int, int] | None
                                ) -> NDArray[np.bool_] | None:
        """Foreground ``(H_c, W_c)`` of one camera by its model's method (None: empty cue,
        after a warning)."""
        cfg, model = self.config, self.models[c]
        assert model is not None
        if raw is not None:
            return finish_foreground(img, raw[1].view(bool), cfg.fg, prior, roi)
        if model.method == "given":
            return self.given_mask(c, frame)
        if model.method == "segment":
            return self.segment_mask(c, img, roi)
        if model.method == "prior":
            mm = self.model_mask(c, pose)
            if mm is None:
                self._warn(c, frame, "foreground method 'prior' needs a pose (and a rig and "
                           "body shape)")
                return None
            return extract_foreground(img, model, cfg.fg, model_mask=mm)[0]
        return extract_foreground(img, model, cfg.fg, prior)[0]

    def segment_mask(self, c: int, image: np.ndarray,
                     roi: tuple[int, int, int, int] | None) -> NDArray[np.bool_]:
        """Foreground of method ``"segment"``: the person segmenter's probability of camera
        ``c``'s image above ``segment_threshold``, inside ``roi``, grown by
        ``segment_dilate_px`` (:mod:`swarmcap.cues.segment`; one segmenter per camera, made on
        first use)."""
        from swarmcap.cues.segment import PersonSegmenter

        with self._segmenters_lock:
            seg = self._segmenters.get(c)
            if seg is None:
                seg = self._segmenters[c] = PersonSegmenter(self.config.fg.segment_complexity)
        fg = seg.probability(image, roi) > float(self.config.fg.segment_threshold)
        k = int(self.config.fg.segment_dilate_px)
        if k > 0 and fg.any():
            fg = cv2.dilate(fg.view(np.uint8), np.ones((3, 3), np.uint8), iterations=k) > 0
        return np.asarray(fg, bool)

    def given_mask(self, c: int, frame: int) -> NDArray[np.bool_] | None:
        """The capture's given foreground of camera ``c`` in ``frame`` (method ``"given"``),
        ``(H_c, W_c)`` bool, resized nearest-neighbour when its size differs; None (after a
        :class:`CueWarning`) when there is none or it cannot be read."""
        if self.given is None:
            self._warn(c, frame, "foreground method 'given' needs a capture that gives its "
                       "masks (given_foreground)")
            return None
        try:
            m = self.given(c, int(frame))
        except Exception as exc:  # noqa: BLE001 - an unreadable mask → empty cue
            why = " ".join(str(exc).split())
            self._warn(c, frame, f"cannot read the given foreground ({why})")
            return None
        if m is None:
            self._warn(c, frame, "no given foreground")
            return None
        m = np.asarray(m)
        if m.ndim != 2:
            self._warn(c, frame, f"given foreground must be (H, W), got shape {m.shape}")
            return None
        w, h = int(self.sizes[c, 0]), int(self.sizes[c, 1])
        m = m != 0
        if m.shape != (h, w):
            m = cv2.resize(m.view(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST) > 0
        return np.ascontiguousarray(m)

    def empty(self, frame: int = -1, fill_dist: bool = True) -> FrameCues:
        """All-empty cues (every camera invalid); ``fill_dist`` False leaves ``edge_dist``
        unset (the caller fills it)."""
        C = len(self.models)
        shape = (C, self.H, self.W)
        return FrameCues(fg=np.zeros(shape, bool), parts=np.zeros(shape, np.uint8),
                         edge_dist=(np.full(shape, CAP, np.uint8) if fill_dist
                                    else np.empty(shape, np.uint8)),
                         sizes=self.sizes.copy(), valid=np.zeros(C, bool),
                         skin=np.zeros(shape, bool),
                         edges=np.zeros(shape, bool) if self.config.keep_edges else None,
                         frame=frame)

    def __call__(self, frame_index: int, images: Sequence[np.ndarray | None],
                 pose: np.ndarray | None = None) -> FrameCues:
        """Cues of one frame.

        Parameters
        ----------
        frame_index : int
            For messages and the result's ``frame``.
        images : sequence of ndarray (H_c, W_c, 3) uint8 BGR, or None
            One per camera, rig order (grey (H, W) accepted).
        pose : ndarray (26,), optional
            Predicted pose of this frame: seeds the foreground prior and the leg split
            (required by the ``"prior"`` foreground method).

        Returns
        -------
        FrameCues
        """
        t0 = time.perf_counter()
        out = self.empty(frame_index, fill_dist=False)
        imgs = list(images)
        if len(imgs) != len(self.models):
            warnings.warn(CueWarning(f"frame {frame_index}: {len(imgs)} images for "
                                     f"{len(self.models)} cameras; missing ones are empty"),
                          stacklevel=2)
            imgs = (imgs + [None] * len(self.models))[:len(self.models)]
        C = len(imgs)
        priors = [self.prior_box(c, pose) for c in range(C)]
        rois = [self.roi_box(c, priors[c]) for c in range(C)]
        crops = [self.cropped(c, rois[c]) for c in range(C)]
        work = sum((r[2] - r[0]) * (r[3] - r[1]) if r is not None
                   else int(self.sizes[c, 0] * self.sizes[c, 1]) for c, r in enumerate(rois))
        # without any ROI (no pose) the whole images are worked on, in the pool as ever
        self._parallel = all(r is None for r in rois) or work >= self.parallel_min_px
        raws: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * C
        floor = self.uses_floor_check()
        if floor and self.rig is not None:          # (uses_floor_check implies a rig)
            raws = self._map(lambda ci: self.raw_foreground(ci[0], frame_index, ci[1],
                                                            rois[ci[0]], crops[ci[0]]),
                             list(enumerate(imgs)))
            t1 = time.perf_counter()
            usable = [r is not None for r in raws]
            if sum(usable) >= 2:
                if self._floor is None:
                    self._floor = FloorMaps(self.rig, self.config.fg.floor_z)
                # a cropped camera's masks hold its ROI; the others' (no ROI) the whole image
                fgs = [r[1] if r is not None else None for r in raws]
                shs = [r[2] if r is not None else None for r in raws]
                confirm_floor_shadows(self._floor, fgs, shs,
                                      px_at_rows(self.config.fg.floor_open_px, self.H), rois,
                                      cropped=any(crops), map_fn=self._map)
            self.timings["floor"].append(1e3 * (time.perf_counter() - t1))
        results = self._map(
            lambda ci: (None if floor and raws[ci[0]] is None
                        and self._raw_capable(ci[0])
                        else self._camera(ci[0], frame_index, ci[1], pose, raws[ci[0]],
                                          priors[ci[0]], crops[ci[0]])),
            list(enumerate(imgs)))
        assert out.skin is not None
        cap = int(min(max(self.config.edge_cap_px, 1), CAP))
        for c, res in enumerate(results):
            h, w = int(self.sizes[c, 1]), int(self.sizes[c, 0])
            if res is None or (h, w) != (self.H, self.W):
                out.edge_dist[c] = CAP
            if res is None:
                continue
            sl = (c, *_sl(res.box))
            out.fg[sl] = res.fg
            out.parts[sl] = res.parts
            out.skin[sl] = res.skin
            out.edge_dist[c, :h, :w] = cap
            if res.edges is not None:
                out.edge_dist[(c, *_sl(res.dbox))] = res.dist
                if out.edges is not None:
                    out.edges[(c, *_sl(res.ebox))] = res.edges
            out.valid[c] = True
        self.timings["total"].append(1e3 * (time.perf_counter() - t0))
        return out

    def _raw_capable(self, c: int) -> bool:
        m = self.models[c]
        return m is not None and m.method in ("plate", "median")

    def close(self) -> None:
        """Stop the worker threads of the cameras (idempotent).

        The extractor stays usable: a later threaded call starts a new pool.  An extractor
        that is never closed has its pool shut down when it is garbage collected (or at
        interpreter exit); use it as a context manager (``with CueExtractor(...) as ext:``) or
        call this in a ``finally`` to release the threads at a known point.
        """
        pool, fin = self._pool, self._pool_finalizer
        self._pool, self._pool_finalizer = None, None
        if fin is not None:
            fin.detach()
        if pool is not None:
            pool.shutdown(wait=True)
        with self._segmenters_lock:
            segs, self._segmenters = list(self._segmenters.values()), {}
        for seg in segs:
            seg.close()

    def __enter__(self) -> CueExtractor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _executor(self) -> ThreadPoolExecutor:
        """The pool of ``threads`` workers (started on first use; see :meth:`close`)."""
        if self._pool is None or self._pool_size != self.threads:
            self.close()
            pool = ThreadPoolExecutor(self.threads, thread_name_prefix="cues")
            # the finalizer holds the pool, not the extractor: a forgotten extractor is
            # still collected, and its threads are stopped then
            self._pool_finalizer = weakref.finalize(self, pool.shutdown, False)
            self._pool, self._pool_size = pool, self.threads
        return self._pool

    def _map(self, fn: Callable[[_T], _R], items: list[_T]) -> list[_R]:
        """``fn`` over ``items``, in ``threads`` threads (CueWarnings re-issued here), or in
        turn for a frame with little work (:attr:`parallel_min_px`)."""
        if self.threads > 1 and len(items) > 1 and self._parallel:
            pool = self._executor()
            # (OpenCV's own thread count is left alone: cv2.setNumThreads restarts its
            # workers, which costs more per frame than the oversubscription it avoids)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", CueWarning)
                results = list(pool.map(fn, items))
            for w in caught:
                warnings.warn(w.message, stacklevel=3)
            return results
        return [fn(x) for x in items]

    def read_images(self, capture: CaptureLike, i: int) -> list[np.ndarray | None]:
        """Frame ``i`` of every camera of a capture; None (and a warning) where unreadable."""
        imgs: list[np.ndarray | None] = []
        for c in range(len(self.models)):
            try:
                imgs.append(capture.frame(c, i))
            except Exception as exc:  # noqa: BLE001 - any reader failure → empty cue
                # said once, when the cues of this frame are made (check_image)
                self._unreadable[(c, int(i))] = " ".join(str(exc).split())
                imgs.append(None)
        return imgs

    def cached(self, capture: CaptureLike, i: int, pose: np.ndarray | None = None) -> FrameCues:
        """Cues of frame ``i`` of ``capture``, from the cache when there (see module doc)."""
        path = None if (self.cache_dir is None or pose is not None) else (
            self.cache_dir / f"{i:06d}.npz")
        if path is not None and path.exists():
            try:
                return FrameCues.load(path)
            except (OSError, ValueError, KeyError):
                pass
        cues = self(i, self.read_images(capture, i), pose)
        if path is not None:
            try:
                cues.save(path)
            except OSError:
                pass
        return cues

    def timing_summary(self) -> dict[str, float]:
        """Mean milliseconds per call of each stage (classify/foreground/skin/parts/edges per
        camera; floor check and total per frame)."""
        return {k: float(np.mean(v)) for k, v in self.timings.items() if v}


def build_model(capture: CaptureLike, c: int, name: str, cfg: ForegroundConfig,
                train_frames: Sequence[int]) -> BackgroundModel | None:
    """Background model of camera ``c`` of a capture (None when no frame can be read)."""
    frames: list[np.ndarray] = []
    for i in train_frames:
        try:
            f = capture.frame(c, int(i))
        except Exception:  # noqa: BLE001 - unreadable frame: skip it
            continue
        if f is not None and np.asarray(f).size:
            frames.append(as_bgr(np.asarray(f)))
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        common = max(shapes, key=lambda s: sum(f.shape == s for f in frames))
        frames = [f for f in frames if f.shape == common]
    method = cfg.method
    plate = None
    if method == "segment":
        from swarmcap.cues.segment import segmenter_available

        if not segmenter_available():
            raise InputError(f"camera {name!r}: foreground method 'segment' needs the person "
                             "segmenter: pip install 'swarmcap[segment]' (MediaPipe)")
        w, h = capture.rig[c].size
        return BackgroundModel(mean=np.zeros((int(h), int(w), 3), np.uint8), sigma=0.0,
                               method="segment")
    if method == "given":
        given: GivenForeground | None = getattr(capture, "given_foreground", None)
        if given is None or not callable(given):
            raise InputError(f"camera {name!r}: foreground method 'given' needs a capture "
                             "that gives its own masks (given_foreground(cam, frame)); "
                             f"{type(capture).__name__} does not")
        w, h = capture.rig[c].size
        try:
            first = given(c, int(train_frames[0]) if train_frames else 0)
        except Exception:  # noqa: BLE001 - said per frame by the extractor
            first = None
        return given_model((h, w), first)
    if method == "prior":
        try:
            plate = capture.background(c)
        except Exception:  # noqa: BLE001
            plate = None
        if plate is not None:
            return prior_model(np.asarray(plate).shape[:2], plate)
        if not frames:
            warnings.warn(CueWarning(f"camera {name!r}: no frames could be read; its cues will "
                                     "be empty"), stacklevel=3)
            return None
        return prior_model(frames[0].shape[:2])
    if method == "plate":
        why = "no clean plate"
        try:
            plate = capture.background(c)
        except Exception as exc:  # noqa: BLE001 - an unreadable plate is reported, not fatal
            plate = None
            why = f"clean plate unusable ({' '.join(str(exc).split())})"
        if plate is None:
            warnings.warn(CueWarning(f"camera {name!r}: {why}; using the temporal "
                                     "median of the footage"), stacklevel=3)
            method = "median"
    if method == "plate":
        assert plate is not None
        return plate_model(plate, frames[:3], sigma_min=cfg.sigma_min)
    if not frames:
        warnings.warn(CueWarning(f"camera {name!r}: no frames could be read; its cues will be "
                                 "empty"), stacklevel=3)
        return None
    if method == "median":
        med, _ = median_background(frames)
        return plate_model(med, frames[:3], sigma_min=cfg.sigma_min, method="median")
    return subtractor_model(method, frames, cfg.mog_history)


def learn_skin_from_capture(ext: CueExtractor, capture: CaptureLike, cfg: CueConfig,
                            pose: np.ndarray | None = None, frame: int = 0) -> SkinModel | None:
    """Skin model from a known pose in one frame: the capture's initial pose in frame 0 by
    default, or ``pose`` in ``frame`` (e.g. the automatic initial pose: the subject's own
    skin, a bare torso included).  None without pose, rig/shape or visible skin."""
    if pose is None:
        pose = getattr(capture, "initial_pose", None)
    if pose is None or ext.rig is None or ext.shape is None:
        return None
    imgs, sk, ns = [], [], []
    for c, img, fg in _views_at(ext, capture, pose, frame, cfg):
        s, n = skin_samples_from_pose(ext.rig[c], pose, ext.shape, fg)
        imgs.append(img)
        sk.append(s)
        ns.append(n)
    try:
        return SkinModel.learn(imgs, sk, ns, cfg.skin_min_bin_frac, cfg.skin_threshold)
    except ValueError:
        return None


BARE_SEGMENTS = ("torso", "upper_arm_l", "upper_arm_r")
"""Segments that may be bare skin (a bare torso, short sleeves) besides the forearms."""
BARE_SHARE = 0.1
"""A segment is bare when at least this share of its foreground pixels is skin-coloured."""


def bare_segments(ext: CueExtractor, capture: CaptureLike, pose: np.ndarray | None, frame: int,
                  ) -> tuple[str, ...]:
    """Which of :data:`BARE_SEGMENTS` show skin at ``pose`` in ``frame``: the share of the
    segment's projected pixels on the foreground whose back-projected skin probability reaches
    the model's threshold, pooled over the cameras, is at least :data:`BARE_SHARE`."""
    if ext.rig is None or ext.shape is None or pose is None or not ext.config.skin:
        return ()
    hits = dict.fromkeys(BARE_SEGMENTS, 0)
    tots = dict.fromkeys(BARE_SEGMENTS, 0)
    for c, img, fg in _views_at(ext, capture, pose, frame, ext.config):
        skin = ext.skin.probability(img) >= ext.skin.threshold
        for seg in BARE_SEGMENTS:
            sm = segment_masks(ext.rig[c], pose, ext.shape, (seg,), ext.projected(c, pose))
            on = sm & fg
            tots[seg] += int(on.sum())
            hits[seg] += int((on & skin).sum())
    return tuple(s for s in BARE_SEGMENTS if tots[s] > 50 and hits[s] >= BARE_SHARE * tots[s])


def _views_at(ext: CueExtractor, capture: CaptureLike, pose: np.ndarray, frame: int,
              cfg: CueConfig,
              ) -> Iterator[tuple[int, NDArray[np.uint8], NDArray[np.bool_]]]:
    """``(camera, image, foreground)`` of every readable view of ``frame``, the foreground
    segmented with the pose's prior (all ones for MOG2/KNN, whose state must not change;
    the given mask for the ``"given"`` method, the person segmenter's for ``"segment"``).  The
    cue warnings of these side reads are silenced: the tracking loop reports the same
    frames."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        for c, m in enumerate(ext.models):
            if m is None:
                continue
            try:
                img = ext.check_image(c, frame, capture.frame(c, frame))
            except Exception:  # noqa: BLE001 - an unreadable frame tells nothing
                continue
            if img is None:
                continue
            if m.subtractor is not None:
                fg = np.ones(m.shape, bool)
            elif m.method == "given":
                g = ext.given_mask(c, frame)
                if g is None:
                    continue
                fg = g
            elif m.method == "segment":
                fg = ext.segment_mask(c, img, ext.roi(c, ext.prior(c, pose)))
            else:
                fg, _ = extract_foreground(img, m, cfg.fg, ext.prior(c, pose),
                                           model_mask=ext.model_mask(c, pose))
            yield c, img, fg
