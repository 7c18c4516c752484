"""Synthetic cues rasterised from the cuboid model, and a paper-like demo rig.

Test fixtures (here, outside the package): the fitness tests and ``benchmarks/bench_fitness.py``
use them where cues must come from the tracker's own model (the rendered captures of
``swarmcap.synth`` and the cues of ``swarmcap.cues`` are the realistic path).
Scoring the cuboid model against cues rasterised from the same model is an *inverse crime*:
the landscape it gives is cleaner than the one of real (or rendered) images; the noise options
(boundary jitter, shifts, pixel flips) soften that but do not remove it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body.shape import BodyShape
from swarmcap.body.skeleton import SEG
from swarmcap.camera.model import Camera, Rig
from swarmcap.fitness.reference import project_hulls, rasterise_hull

# label of each segment, and the drawing order (later wins where cuboids overlap)
SEGMENT_LABELS = {"pelvis": 3, "torso": 3, "head": 2, "thigh_l": 1, "shin_l": 1, "thigh_r": 1,
                  "shin_r": 1, "upper_arm_l": 3, "upper_arm_r": 3, "forearm_l": 2,
                  "forearm_r": 2}
DRAW_ORDER = ("pelvis", "torso", "head", "thigh_l", "shin_l", "thigh_r", "shin_r",
              "upper_arm_l", "forearm_l", "upper_arm_r", "forearm_r")


@dataclass(frozen=True)
class SimpleCues:
    """A stand-in with the fields of ``swarmcap.cues.FrameCues`` (see FrameCuesLike)."""

    fg: np.ndarray
    parts: np.ndarray
    edge_dist: np.ndarray
    sizes: np.ndarray
    valid: np.ndarray


def look_at_camera(name: str, center: tuple[float, float, float],
                   target: tuple[float, float, float], size: tuple[int, int] = (960, 540),
                   f: float = 1000.0, dist: tuple[float, ...] = (-0.12, 0.05, 0.0, 0.0, 0.0)
                   ) -> Camera:
    """An OpenCV camera at ``center`` [m] looking at ``target`` [m], world Z up.

    ``f`` is the focal length [px] at 960 px width (scaled with ``size``).
    """
    from swarmcap.camera import look_at

    return look_at(name, np.asarray(center, np.float64), np.asarray(target, np.float64), size,
                   f * size[0] / 960.0, np.asarray(dist, np.float64))


def demo_rig(size: tuple[int, int] = (960, 540), half: float = 3.0, height: float = 2.5,
             target: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> Rig:
    """Four cameras near the corners of a room (±half, ±half, height) [m], looking at target.

    f = 1000 px at 960 px width, k1 = −0.12, k2 = 0.05 (a paper-like 960×540 set-up).
    """
    from swarmcap.synth.rigs import corner_rig

    return corner_rig(size, half, height, target)


def model_labels(pose: NDArray[np.float64], rig: Rig, shape: BodyShape,
                 near: float = 0.05) -> NDArray[np.uint8]:
    """Part-label images ``(C, H, W)`` of the cuboid model at ``pose`` (padded to the largest).

    Labels as in ``swarmcap.cues``: 1 legs, 2 skin (head, forearms incl. hands), 3 rest;
    cuboids painted in :data:`DRAW_ORDER` (no depth test).
    """
    W = max(c.width for c in rig)
    H = max(c.height for c in rig)
    out = np.zeros((len(rig), H, W), dtype=np.uint8)
    hulls = project_hulls(np.asarray(pose, dtype=np.float64), rig, shape, near)
    for c, cam in enumerate(rig):
        for name in DRAW_ORDER:
            hull = hulls[c][SEG[name]]
            if hull is None:
                continue
            m = rasterise_hull(hull, (cam.width, cam.height))
            out[c, : cam.height, : cam.width][m] = SEGMENT_LABELS[name]
    return out


def edge_distance(labels: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """Distance [px] to the nearest label boundary ``(H, W)`` uint8 (saturated at 255)."""
    lab = labels.astype(np.int16)
    edge = np.zeros(lab.shape, dtype=bool)
    edge[:, 1:] |= lab[:, 1:] != lab[:, :-1]
    edge[1:, :] |= lab[1:, :] != lab[:-1, :]
    if not edge.any():
        return np.full(lab.shape, 255, dtype=np.uint8)
    d = cv2.distanceTransform((~edge).astype(np.uint8), cv2.DIST_L2, 3)
    return np.minimum(np.rint(d), 255).astype(np.uint8)


def cues_from_labels(labels: NDArray[np.uint8], sizes: NDArray[np.int64],
                     valid: NDArray[np.bool_] | None = None) -> SimpleCues:
    """Cues from part-label images ``(C, H, W)``: fg = label > 0, edges from label boundaries."""
    C = labels.shape[0]
    ed = np.stack([edge_distance(labels[c]) for c in range(C)])
    return SimpleCues(fg=labels > 0, parts=labels.copy(), edge_dist=ed,
                      sizes=np.asarray(sizes, dtype=np.int64).copy(),
                      valid=np.ones(C, dtype=bool) if valid is None else np.asarray(valid, bool))


def model_cues(pose: NDArray[np.float64], rig: Rig, shape: BodyShape,
               rng: np.random.Generator | None = None, jitter: int = 0, shift: int = 0,
               flip: float = 0.0) -> SimpleCues:
    """Noisy cues of the cuboid model at ``pose``.

    Parameters
    ----------
    pose : ndarray, shape (26,)
    rig : Rig
    shape : BodyShape
    rng : numpy.random.Generator, optional
        Needed when any noise is asked for.
    jitter : int
        Per camera, the label image is randomly dilated or eroded by up to ``jitter`` px.
    shift : int
        Per camera, the label image is shifted by a random integer offset in
        ``[−shift, shift]`` px on each axis (a calibration/segmentation misfit).
    flip : float
        Fraction of pixels in the body's bounding box flipped (fg ↔ bg, new fg labelled 3).
    """
    labels = model_labels(pose, rig, shape)
    sizes = np.array([c.size for c in rig], dtype=np.int64)
    if jitter or shift or flip:
        if rng is None:
            raise ValueError("model_cues: noise needs an rng")
        k3 = np.ones((3, 3), np.uint8)
        for c in range(labels.shape[0]):
            lab = labels[c]
            n = int(rng.integers(-jitter, jitter + 1)) if jitter else 0
            if n > 0:
                lab = cv2.dilate(lab, k3, iterations=n)
            elif n < 0:
                keep = cv2.erode((lab > 0).astype(np.uint8), k3, iterations=-n)
                lab = np.where(keep > 0, lab, 0).astype(np.uint8)
            if shift:
                dx, dy = (int(v) for v in rng.integers(-shift, shift + 1, size=2))
                lab = np.roll(lab, (dy, dx), axis=(0, 1))
            if flip > 0:
                ys, xs = np.nonzero(lab)
                if ys.size:
                    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
                    box = lab[y0:y1, x0:x1]
                    f = rng.random(box.shape) < flip
                    body = box > 0
                    box[f & body] = 0
                    box[f & ~body] = 3
            w, h = sizes[c]
            lab[h:, :] = 0
            lab[:, w:] = 0
            labels[c] = lab
    return cues_from_labels(labels, sizes)
