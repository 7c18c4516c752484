"""Refining a calibration from the tracker's own silhouettes (``--refine-cameras``).

A camera whose calibration disagrees with the others shows it in every frame: no body that
agrees with all views lies on the person in that view, and the tracked body's outline sits
beside the foreground there by the same few pixels throughout the trial.  Per camera, the
image shift ``(du, dv)`` that lays the projected body best on the tracker's foreground masks
is measured at every ``every``-th frame of a pass (the largest overlap, which for a shift of
a fixed silhouette is also the largest IoU; sub-pixel by a parabola through the peak), and its
median over the frames is applied as a shift of the principal point, which moves every
projection of that camera by exactly ``(du, dv)`` (a rotation of the camera by about
``du / fx`` rad).  A camera is left as it is unless most frames agree on the shift (within
``agree_px``), the shift is at least ``min_shift_px`` (3 px at the working resolution), the
body lies on the foreground at it (median IoU ``min_iou``) and the frames' peaks lie inside
the search.

Only relative errors can be seen this way: the body moves with the cameras (the world frame is
the calibration's, up to what the shifts imply).  Nothing of any reference is used.

Written by hand: OpenCV's ``matchTemplate`` gives the overlap at every shift of one frame; the
choice of frames, the agreement test and the principal-point update are ours.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import SEGMENTS, BodyShape
from swarmcap.camera import Camera, Rig
from swarmcap.track.protocols import TrackCapture

BoolImage = NDArray[np.bool_]


@dataclass(frozen=True)
class ShiftConfig:
    """How the per-camera shifts are measured and when one is applied.

    Attributes
    ----------
    every : int
        Measure at every ``every``-th frame of the pass.
    reach_px : int
        Largest shift searched, each way [px at the working resolution].
    agree_px : float
        A frame agrees when its best shift is within this of the median [working px].
    min_agree : float
        Share of the frames that must agree for the shift to be applied.
    min_shift_px : float
        Shorter median shifts are not applied [working px].  The cuboid model's own outline
        error is of that order: on a synthetic capture with an exact calibration, the true
        poses and the true silhouettes at 960×540, the shifts measure 0.4-1.4 px.
    min_iou : float
        The median silhouette IoU at the frames' best shifts must reach this for the shift
        to be applied: a body that does not lie on the foreground (a lost track, masks of
        something else) says nothing about the camera.  Pose2Sim's balancing trial: 0.75-0.77.
    min_frames : int
        Fewest frames measured for the shift to be applied.  A frame whose best shift is at
        the edge of the search (``reach_px``) has no peak inside it and is not counted.
    """

    every: int = 5
    reach_px: int = 24
    agree_px: float = 3.0
    min_agree: float = 0.6
    min_shift_px: float = 3.0
    min_iou: float = 0.4
    min_frames: int = 2


@dataclass(frozen=True)
class CameraShift:
    """The measured shift of one camera.

    Attributes
    ----------
    name : str
    shift_px : (float, float)
        Median ``(du, dv)`` over the frames, in px of the footage (full resolution): the
        person lies this far right / down of where the calibration projects the body.
    frames : int
        Frames measured.
    agree : float
        Share of them whose shift is within ``agree_px`` of the median.
    iou_before, iou_after : float
        Median silhouette IoU unshifted and at each frame's best whole-pixel shift.
    applied : bool
        Whether the principal point was moved.
    """

    name: str
    shift_px: tuple[float, float]
    frames: int
    agree: float
    iou_before: float
    iou_after: float
    applied: bool

    def to_dict(self) -> dict[str, Any]:
        return {"shift_px": [round(v, 2) for v in self.shift_px], "frames": self.frames,
                "agree": round(self.agree, 3), "iou_before": round(self.iou_before, 4),
                "iou_after": round(self.iou_after, 4), "applied": self.applied}


def _peak(r: NDArray[np.float32], i: int, j: int) -> tuple[float, float]:
    """Sub-pixel offsets (di, dj) of a parabola through the peak and its neighbours."""
    def one(lo: float, mid: float, hi: float) -> float:
        den = lo - 2 * mid + hi
        return 0.0 if den >= 0 else float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5))

    di = one(r[i - 1, j], r[i, j], r[i + 1, j]) if 0 < i < r.shape[0] - 1 else 0.0
    dj = one(r[i, j - 1], r[i, j], r[i, j + 1]) if 0 < j < r.shape[1] - 1 else 0.0
    return di, dj


def best_shift(model: BoolImage, mask: BoolImage, reach: int,
               ) -> tuple[float, float, float, float] | None:
    """The shift of ``model`` that overlaps ``mask`` most.

    Parameters
    ----------
    model, mask : ndarray (H, W) bool
        The projected body and the foreground of one view (same size).
    reach : int
        Largest shift searched each way [px].

    Returns
    -------
    (du, dv, iou_before, iou_after) or None
        The sub-pixel shift [px] (right, down), the IoU unshifted and at the best whole-pixel
        shift (from the overlaps: the shifted body counted whole, also where it would leave the
        image); None when the model is empty.
    """
    ys, xs = np.nonzero(model)
    if ys.size == 0:
        return None
    y0, y1, x0, x1 = int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1
    tmpl = model[y0:y1, x0:x1].astype(np.float32)
    h, w = mask.shape
    img = np.zeros((y1 - y0 + 2 * reach, x1 - x0 + 2 * reach), np.float32)
    sy0, sy1 = max(0, y0 - reach), min(h, y1 + reach)
    sx0, sx1 = max(0, x0 - reach), min(w, x1 + reach)
    img[sy0 - (y0 - reach):sy1 - (y0 - reach), sx0 - (x0 - reach):sx1 - (x0 - reach)] = \
        mask[sy0:sy1, sx0:sx1]
    r = np.asarray(cv2.matchTemplate(img, tmpl, cv2.TM_CCORR), np.float32)  # (2r+1, 2r+1)
    i, j = np.unravel_index(int(np.argmax(r)), r.shape)
    di, dj = _peak(r, int(i), int(j))
    areas = float(ys.size) + float(mask.sum())

    def iou(overlap: float) -> float:  # |A ∩ B| / (|A| + |B| − |A ∩ B|)
        o = float(np.rint(overlap))
        return o / max(1.0, areas - o)

    return (int(j) - reach + dj, int(i) - reach + di, iou(r[reach, reach]), iou(r[i, j]))


def best_shift_reference(model: BoolImage, mask: BoolImage, reach: int,
                         ) -> tuple[int, int, float]:
    """Slow, obvious :func:`best_shift` (whole pixels): every shift tried, the overlap counted;
    returns ``(du, dv, overlap)`` of the first largest in (dv, du) order."""
    h, w = mask.shape
    best = (-1.0, 0, 0)
    for dv in range(-reach, reach + 1):
        for du in range(-reach, reach + 1):
            moved = np.zeros_like(model)
            src = model[max(0, -dv):h - max(0, dv), max(0, -du):w - max(0, du)]
            moved[max(0, dv):max(0, dv) + src.shape[0], max(0, du):max(0, du) + src.shape[1]] = src
            overlap = float((moved & mask).sum())
            if overlap > best[0]:
                best = (overlap, du, dv)
    return best[1], best[2], best[0]


def measure_shifts(rig: Rig, shape: BodyShape, frames: Sequence[int], poses: np.ndarray,
                   mask_of: Callable[[int, int], BoolImage | None], scale: float = 1.0,
                   config: ShiftConfig | None = None) -> list[CameraShift]:
    """Per camera, the median shift of the tracked body onto the foreground.

    Parameters
    ----------
    rig : Rig
        The cameras the poses were tracked with, at the working resolution.
    shape : BodyShape
    frames : sequence of int
        Capture frames of ``poses``.
    poses : ndarray (T, 26)
        Tracked poses (NaN rows are skipped).
    mask_of : callable
        ``mask_of(c, frame)``: camera ``c``'s foreground at the working resolution, or None.
    scale : float
        Working resolution / footage resolution (the shifts are returned in footage px).
    config : ShiftConfig, optional

    Returns
    -------
    list of CameraShift
        One per camera of ``rig``, in its order.
    """
    from swarmcap.cues.skin import segment_masks

    cfg = config or ShiftConfig()
    out: list[CameraShift] = []
    for c, cam in enumerate(rig):
        rows = []
        for k in range(0, len(frames), max(1, cfg.every)):
            if not np.all(np.isfinite(poses[k])):
                continue
            mask = mask_of(c, int(frames[k]))
            if mask is None:
                continue
            model = np.zeros(mask.shape, bool)
            h, w = min(cam.height, mask.shape[0]), min(cam.width, mask.shape[1])
            model[:h, :w] = segment_masks(cam, poses[k], shape, SEGMENTS)[:h, :w]
            res = best_shift(model, mask, cfg.reach_px)
            if res is not None and max(abs(res[0]), abs(res[1])) < cfg.reach_px - 0.5:
                rows.append(res)  # a peak inside the search
        if not rows:
            out.append(CameraShift(cam.name, (0.0, 0.0), 0, 0.0, 0.0, 0.0, False))
            continue
        r = np.array(rows)
        med = np.median(r[:, :2], axis=0)
        agree = float(np.mean(np.hypot(*(r[:, :2] - med).T) <= cfg.agree_px))
        iou_after = float(np.median(r[:, 3]))
        applied = bool(agree >= cfg.min_agree and np.hypot(*med) >= cfg.min_shift_px
                       and iou_after >= cfg.min_iou and len(rows) >= cfg.min_frames)
        out.append(CameraShift(cam.name, (float(med[0] / scale), float(med[1] / scale)),
                               len(rows), agree, float(np.median(r[:, 2])), iou_after,
                               applied))
    return out


def shifted_rig(rig: Rig, shifts: Sequence[CameraShift]) -> Rig:
    """``rig`` (footage resolution) with each applied shift added to its camera's principal
    point: every projection of that camera moves by ``shift_px``."""
    by_name = {s.name: s for s in shifts}
    cams: list[Camera] = []
    for cam in rig:
        s = by_name.get(cam.name)
        if s is None or not s.applied:
            cams.append(cam)
            continue
        K = np.array(cam.K, float)
        K[0, 2] += s.shift_px[0]
        K[1, 2] += s.shift_px[1]
        cams.append(replace(cam, K=K))
    return Rig(tuple(cams), rig.source)


class RigCapture:
    """``capture`` seen through another rig (same cameras, refined calibration)."""

    def __init__(self, capture: TrackCapture, rig: Rig) -> None:
        if rig.names != capture.rig.names:
            raise ValueError(f"RigCapture: cameras {rig.names} for {capture.rig.names}")
        self.base = capture
        self.rig = rig

    def __getattr__(self, name: str) -> Any:
        return getattr(self.base, name)
