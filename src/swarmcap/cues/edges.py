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
:func:`edge_distance_box` and :func:`dilate_disk_box` are the same computations on the boxes
they touch only (the cropped stages of :class:`swarmcap.cues.CueExtractor`).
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
    x0, y0, x1, y1 = gbox = edge_box(box, (W, H), dilate_px)
    got = edge_distance_box(np.ascontiguousarray(gray[y0:y1, x0:x1]), fg[y0:y1, x0:x1], gbox,
                            (W, H), low, high, dilate_px, cap)
    if got is None:
        return edges, dist
    e, (X0, Y0, X1, Y1), d = got
    edges[y0:y1, x0:x1] = e
    dist[Y0:Y1, X0:X1] = d
    return edges, dist


def edge_box(box: tuple[int, int, int, int], size: tuple[int, int], dilate_px: int
             ) -> tuple[int, int, int, int]:
    """Where :func:`edge_distance` looks for edges: the person's box ``(x0, y0, x1, y1)`` grown
    by ``dilate_px + 2`` and clipped to the image ``size = (W, H)`` [px]."""
    W, H = size
    pad = dilate_px + 2
    return (max(0, box[0] - pad), max(0, box[1] - pad), min(W, box[2] + pad),
            min(H, box[3] + pad))


def edge_distance_box(gray: NDArray[np.uint8], fg: NDArray[np.bool_],
                      gbox: tuple[int, int, int, int], size: tuple[int, int],
                      low: float = 40.0, high: float = 100.0, dilate_px: int = 6,
                      cap: int = CAP,
                      ) -> tuple[NDArray[np.bool_], tuple[int, int, int, int],
                                 NDArray[np.uint8]] | None:
    """:func:`edge_distance` on the boxes it touches only (what it computes, not pasted).

    Parameters
    ----------
    gray : ndarray (h, w) uint8, C-contiguous
        Grey image on ``gbox``.
    fg : ndarray (h, w) bool
        Person mask on ``gbox``.
    gbox : (x0, y0, x1, y1)
        :func:`edge_box` of the person's bounding box [px].
    size : (W, H)
        Image size [px].
    low, high, dilate_px, cap
        As :func:`edge_distance` (``cap`` already in 1–255).

    Returns
    -------
    (edges, dbox, dist) or None
        Edges ``(h, w)`` bool on ``gbox``; the distance map ``dist`` uint8 on ``dbox`` =
        ``gbox`` grown by ``cap`` (clipped), ``cap`` everywhere beyond it; None without any
        edge pixel (distance ``cap`` everywhere).
    """
    W, H = size
    x0, y0, x1, y1 = gbox
    e = cv2.Canny(gray, low, high, L2gradient=False)
    m: Any = np.ascontiguousarray(fg).view(np.uint8)
    if dilate_px > 0:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate_px + 1, 2 * dilate_px + 1))
        m = cv2.dilate(m, k)
    e = cv2.bitwise_and(e, e, mask=m)
    on = e > 0
    if not on.any():
        return None
    # distance region: box padded by the cap (exact under truncation)
    X0, Y0 = max(0, x0 - cap), max(0, y0 - cap)
    X1, Y1 = min(W, x1 + cap), min(H, y1 + cap)
    src = np.full((Y1 - Y0, X1 - X0), 255, np.uint8)
    src[y0 - Y0:y1 - Y0, x0 - X0:x1 - X0][on] = 0
    d = cv2.distanceTransform(src, cv2.DIST_L2, 5)
    return on, (X0, Y0, X1, Y1), np.minimum(cv2.convertScaleAbs(d), np.uint8(cap))


def dilate_disk(mask: NDArray[np.bool_], r: int) -> NDArray[np.bool_]:
    """Dilation of a mask by a disk of radius ``r`` px, ``(H, W)`` bool, fast for large ``r``.

    Up to ``r = 8`` it is exact (OpenCV ``dilate`` with an elliptic kernel on the bounding box
    grown by ``r``).  Beyond, the box is max-pooled by ``f = r // 6``, dilated there by a disk
    of ``ceil(r / f) + 1`` cells and upsampled: a superset of the exact dilation by at most
    about ``2 f`` px (the pose priors it serves are tolerances, not measurements), some 10×
    faster for ``r = 25``.  (:func:`dilate_disk_box` on the whole image, pasted.)
    """
    H, W = mask.shape
    out = np.zeros((H, W), bool)
    if r <= 0:
        out[:] = mask
        return out
    got = dilate_disk_box(mask, (0, 0), (W, H), r)
    if got is not None:
        (x0, y0, x1, y1), sub = got
        out[y0:y1, x0:x1] = sub
    return out


def dilate_disk_box(mask: NDArray[np.bool_], origin: tuple[int, int], size: tuple[int, int],
                    r: int) -> tuple[tuple[int, int, int, int], NDArray[np.bool_]] | None:
    """:func:`dilate_disk` of a mask known on a box of the image (False elsewhere), on the box
    it can reach only.

    Parameters
    ----------
    mask : ndarray (h, w) bool
        The mask on the box whose top-left corner is ``origin = (x, y)`` [px].
    origin : (x, y)
        Full-image position of ``mask[0, 0]``.
    size : (W, H)
        Image size [px].
    r : int
        Radius [px], ≥ 1.

    Returns
    -------
    (box, dilated) or None
        ``box = (x0, y0, x1, y1)``: the mask's bounding box grown by the dilation's reach,
        clipped to the image; ``dilated`` ``(y1 - y0, x1 - x0)`` bool, the dilation there (all
        False outside ``box``).  None for an empty mask.
    """
    W, H = size
    ox, oy = origin
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask[rows[0]:rows[-1] + 1].any(axis=0))
    f = 1 if r <= 8 else max(1, r // 6)
    R = r if f == 1 else int(np.ceil(r / f)) + 1
    pad = R * f
    x0, y0 = max(0, ox + int(cols[0]) - pad), max(0, oy + int(rows[0]) - pad)
    x1, y1 = min(W, ox + int(cols[-1]) + 1 + pad), min(H, oy + int(rows[-1]) + 1 + pad)
    box = (x0, y0, x1, y1)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * R + 1, 2 * R + 1))
    h, w = y1 - y0, x1 - x0
    hs, ws = -(-h // f), -(-w // f)
    # the mask on the box, in a buffer of whole f × f cells (zeros beyond the box)
    big = np.zeros((hs * f, ws * f), np.uint8)
    sx0, sy0 = max(x0, ox), max(y0, oy)
    sx1, sy1 = min(x1, ox + mask.shape[1]), min(y1, oy + mask.shape[0])
    big[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = mask[sy0 - oy:sy1 - oy, sx0 - ox:sx1 - ox]
    if f == 1:
        return box, cv2.dilate(big, k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    small = big[0::f, 0::f].copy()  # max-pool by f: f² strided maxima (a 4-D reduce is slow)
    for a in range(f):
        for b in range(f):
            if a or b:
                np.maximum(small, big[a::f, b::f], out=small)
    on = cv2.dilate(small, k, borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    return box, np.repeat(np.repeat(on, f, axis=0), f, axis=1)[:h, :w]
