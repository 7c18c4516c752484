"""Edges near the person and their distance map (paper §2.2, ``docs/CONVENTIONS.md`` "Cues").

Canny runs on the grey image inside the silhouette dilated by ``dilate_px`` (only on the
padded bounding box).  The distance map holds, per pixel, the Euclidean distance [px] to the
nearest edge pixel, rounded and capped at ``cap`` (≤ 255; the extractor uses
``CueConfig.edge_cap_px`` = 64, well above the fitness's ``edge_trunc``), as uint8 (OpenCV
``distanceTransform``, ``DIST_L2`` with the 5×5 mask: within about 2 % of the exact
distance).  It is computed on the box padded by ``cap`` px, so the cap makes it exact
against a full-image transform: every pixel outside that region is at least ``cap`` px away
from any edge.  Without edges it is ``cap`` everywhere.

:func:`dilate_disk` is the fast, slightly generous disk dilation used for the pose priors.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

CAP = 255


def edge_distance(gray: NDArray[np.uint8], fg: NDArray[np.bool_],
                  box: tuple[int, int, int, int] | None, low: float = 40.0,
                  high: float = 100.0, dilate_px: int = 6, cap: int = CAP,
                  ) -> tuple[NDArray[np.bool_], NDArray[np.uint8]]:
    """Canny edges inside the dilated silhouette and the truncated distance map.

    Parameters
    ----------
    gray : ndarray (H, W) uint8
        Grey image.
    fg : ndarray (H, W) bool
        Person mask.
    box : (x0, y0, x1, y1) or None
        Bounding box of ``fg``; None → no person, no edges.
    low, high : float
        Canny hysteresis thresholds.
    dilate_px : int
        Silhouette dilation radius [px].
    cap : int
        Largest stored distance [px], 1–255.

    Returns
    -------
    edges : ndarray (H, W) bool
    dist : ndarray (H, W) uint8
        Distance to the nearest edge [px], ≤ ``cap``.
    """
    H, W = gray.shape
    cap = int(min(max(cap, 1), CAP))
    edges = np.zeros((H, W), bool)
    dist = np.full((H, W), cap, np.uint8)
    if box is None:
        return edges, dist
    pad = dilate_px + 2
    x0, y0 = max(0, box[0] - pad), max(0, box[1] - pad)
    x1, y1 = min(W, box[2] + pad), min(H, box[3] + pad)
    g = np.ascontiguousarray(gray[y0:y1, x0:x1])
    e = cv2.Canny(g, low, high, L2gradient=False)
    m: Any = fg[y0:y1, x0:x1].view(np.uint8)
    if dilate_px > 0:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate_px + 1, 2 * dilate_px + 1))
        m = cv2.dilate(m, k)
    e = cv2.bitwise_and(e, e, mask=m)
    if not e.any():
        return edges, dist
    edges[y0:y1, x0:x1] = e > 0
    # distance region: box padded by the cap (exact under truncation)
    X0, Y0 = max(0, x0 - cap), max(0, y0 - cap)
    X1, Y1 = min(W, x1 + cap), min(H, y1 + cap)
    src = np.full((Y1 - Y0, X1 - X0), 255, np.uint8)
    src[y0 - Y0:y1 - Y0, x0 - X0:x1 - X0][e > 0] = 0
    d = cv2.distanceTransform(src, cv2.DIST_L2, 5)
    dist[Y0:Y1, X0:X1] = np.minimum(cv2.convertScaleAbs(d), np.uint8(cap))
    return edges, dist


def dilate_disk(mask: NDArray[np.bool_], r: int) -> NDArray[np.bool_]:
    """Dilation of a mask by a disk of radius ``r`` px, ``(H, W)`` bool, fast for large ``r``.

    Up to ``r = 8`` it is exact (OpenCV ``dilate`` with an elliptic kernel on the bounding box
    grown by ``r``).  Beyond, the box is max-pooled by ``f = r // 6``, dilated there by a disk
    of ``ceil(r / f) + 1`` cells and upsampled: a superset of the exact dilation by at most
    about ``2 f`` px (the pose priors it serves are tolerances, not measurements), some 10×
    faster for ``r = 25``.
    """
    H, W = mask.shape
    out = np.zeros((H, W), bool)
    if r <= 0:
        out[:] = mask
        return out
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return out
    cols = np.flatnonzero(mask[rows[0]:rows[-1] + 1].any(axis=0))
    f = 1 if r <= 8 else max(1, r // 6)
    R = r if f == 1 else int(np.ceil(r / f)) + 1
    pad = R * f
    x0, y0 = max(0, int(cols[0]) - pad), max(0, int(rows[0]) - pad)
    x1, y1 = min(W, int(cols[-1]) + 1 + pad), min(H, int(rows[-1]) + 1 + pad)
    crop: Any = np.ascontiguousarray(mask[y0:y1, x0:x1]).view(np.uint8)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * R + 1, 2 * R + 1))
    if f == 1:
        out[y0:y1, x0:x1] = cv2.dilate(crop, k, borderType=cv2.BORDER_CONSTANT,
                                       borderValue=0) > 0
        return out
    h, w = crop.shape
    hs, ws = -(-h // f), -(-w // f)
    big = np.zeros((hs * f, ws * f), np.uint8)
    big[:h, :w] = crop
    small = big[0::f, 0::f].copy()  # max-pool by f: f² strided maxima (a 4-D reduce is slow)
    for a in range(f):
        for b in range(f):
            if a or b:
                np.maximum(small, big[a::f, b::f], out=small)
    small = cv2.dilate(small, k, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    up = np.repeat(np.repeat(small, f, axis=0), f, axis=1)[:h, :w]
    out[y0:y1, x0:x1] = up > 0
    return out
