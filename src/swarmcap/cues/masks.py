"""Mask helpers shared by the cue stages (the bottom of :mod:`swarmcap.cues`).

- :func:`px_at_rows`: the "pixels at 540 rows" rule.  Every kernel size, dilation radius and
  blur of the cue settings is stated for an image of :data:`REFERENCE_ROWS` rows and scaled
  with the image height, so one configuration serves every resolution.
- :func:`bbox`, :func:`fill_holes`, :func:`disk`: bounding boxes, hole filling, disc kernels.
- :func:`crop_of`: a mask known on one box, read on another (the cropped cue stages of
  :class:`swarmcap.cues.CueExtractor` keep each mask on a box of the image, not all of it).
- :func:`grabcut`: the one call of OpenCV's ``grabCut`` (graph-cut segmentation), used by
  :func:`swarmcap.cues.background.grabcut_refine` and the model-guided foreground of
  :mod:`swarmcap.cues.prior`.

This module imports no other cue module, so every stage may import it.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

BoolImage = NDArray[np.bool_]
U8Image = NDArray[np.uint8]

REFERENCE_ROWS = 540
"""Image height [rows] at which the cue settings' pixel sizes are stated."""


def px_at_rows(px: float, rows: int) -> int:
    """A size given in pixels at :data:`REFERENCE_ROWS` rows, in an image of ``rows`` rows.

    Parameters
    ----------
    px : float
        Size [px] at 540 rows.
    rows : int
        Height of the image it is used in [px].

    Returns
    -------
    int
        ``max(1, round(px * rows / 540))`` [px].
    """
    return max(1, int(round(px * rows / float(REFERENCE_ROWS))))


def disk(r: int) -> U8Image:
    """Elliptic structuring element of radius ``r`` [px], ``(2r + 1, 2r + 1)`` uint8 0/1."""
    return np.asarray(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)),
                      np.uint8)


def bbox(mask: BoolImage, pad: int = 0) -> tuple[int, int, int, int] | None:
    """Bounding box ``(x0, y0, x1, y1)`` (exclusive ends) of a mask, padded and clipped."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask[rows[0]:rows[-1] + 1].any(axis=0))
    H, W = mask.shape
    return (max(0, int(cols[0]) - pad), max(0, int(rows[0]) - pad),
            min(W, int(cols[-1]) + 1 + pad), min(H, int(rows[-1]) + 1 + pad))


Box = tuple[int, int, int, int]
"""``(x0, y0, x1, y1)`` [px], exclusive ends, in full-image coordinates."""


def crop_of(src: np.ndarray, src_box: Box, box: Box, fill: int = 0) -> np.ndarray:
    """The image ``src``, known on ``src_box``, read on ``box``: ``(y1 - y0, x1 - x0)``, of
    ``src``'s dtype, ``fill`` where ``box`` reaches beyond ``src_box`` (a new array).

    Parameters
    ----------
    src : ndarray (h, w)
        Values on ``src_box`` (``h = src_box[3] - src_box[1]``, ``w = src_box[2] - src_box[0]``).
    src_box, box : (x0, y0, x1, y1)
        Full-image boxes [px].
    fill : int
        Value outside ``src_box``.
    """
    x0, y0, x1, y1 = box
    if tuple(src_box) == tuple(box):
        return src.copy()
    out = np.full((y1 - y0, x1 - x0), fill, src.dtype)
    sx0, sy0, sx1, sy1 = src_box
    ix0, iy0, ix1, iy1 = max(x0, sx0), max(y0, sy0), min(x1, sx1), min(y1, sy1)
    if ix1 > ix0 and iy1 > iy0:
        out[iy0 - y0:iy1 - y0, ix0 - x0:ix1 - x0] = src[iy0 - sy0:iy1 - sy0, ix0 - sx0:ix1 - sx0]
    return out


def region_of(fg: NDArray[np.bool_], box: tuple[int, int, int, int] | None = None
              ) -> tuple[int, int, int, int] | None:
    """``box`` (x0, y0, x1, y1), or the bounding box of ``fg`` when None; None when that
    region is empty (no foreground, or a box without area)."""
    if box is None:
        box = bbox(fg)
    if box is None or box[2] <= box[0] or box[3] <= box[1]:
        return None
    return box


def fill_holes(mask: BoolImage, max_area: float) -> BoolImage:
    """Fill background components that do not touch the border and are ≤ ``max_area`` px."""
    box = bbox(mask)
    if box is None or max_area <= 0:
        return mask
    x0, y0, x1, y1 = box
    sub = mask[y0:y1, x0:x1]
    inv = np.ascontiguousarray(~sub).view(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(inv, connectivity=4)
    if n <= 1:
        return mask
    h, w = sub.shape
    sx, sy, sw, sh, area = (stats[:, i] for i in range(5))
    border = (sx == 0) | (sy == 0) | (sx + sw == w) | (sy + sh == h)
    fill = (~border) & (area <= max_area)
    fill[0] = False
    if not fill.any():
        return mask
    out = mask.copy()
    out[y0:y1, x0:x1] |= fill[lab]
    return out


def grabcut(image: U8Image, labels: U8Image, iters: int) -> BoolImage | None:
    """OpenCV ``grabCut`` initialised from a label image; the foreground it settles on.

    ``grabCut`` initialises its two colour Gaussian mixtures by k-means, whose centres are
    drawn from OpenCV's *global* random generator (``cv::theRNG``).  For results that do not
    depend on what else used that generator, it is reseeded to 0 right before the call: this
    is the only place in swarmcap that touches OpenCV's random state.

    Parameters
    ----------
    image : ndarray (h, w, 3) uint8
        Three-channel image (BGR, or any three features).
    labels : ndarray (h, w) uint8
        ``cv2.GC_BGD``, ``GC_FGD``, ``GC_PR_BGD`` or ``GC_PR_FGD`` per pixel; overwritten.
    iters : int
        Iterations.

    Returns
    -------
    ndarray (h, w) bool or None
        Pixels labelled (probable) foreground after the cut; None when OpenCV refuses (e.g.
        one of the two classes has no pixel).
    """
    bgd = np.zeros((1, 65), np.float64)
    fgd = np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)
    try:
        # the rectangle is read only by GC_INIT_WITH_RECT
        cv2.grabCut(np.ascontiguousarray(image), labels, (0, 0, 0, 0), bgd, fgd, int(iters),
                    cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return None
    return np.asarray((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD))
