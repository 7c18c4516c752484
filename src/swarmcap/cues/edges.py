"""Edges near the person and their distance map (paper §2.2, DESIGN.md "Cues").

Canny runs on the grey image inside the silhouette dilated by ``dilate_px`` (only on the
padded bounding box).  The distance map holds, per pixel, the Euclidean distance [px] to the
nearest edge pixel, rounded and capped at 255, as uint8 (OpenCV ``distanceTransform``,
``DIST_L2`` with the 5×5 mask: within about 2 % of the exact distance).  It is computed on the
box padded by 255 px, so the cap makes it exact against a full-image transform: every pixel
outside that region is at least 255 px away from any edge.  Without edges it is 255
everywhere.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

CAP = 255


def edge_distance(gray: NDArray[np.uint8], fg: NDArray[np.bool_],
                  box: tuple[int, int, int, int] | None, low: float = 40.0,
                  high: float = 100.0, dilate_px: int = 6,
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

    Returns
    -------
    edges : ndarray (H, W) bool
    dist : ndarray (H, W) uint8
        Distance to the nearest edge [px], ≤ 255.
    """
    H, W = gray.shape
    edges = np.zeros((H, W), bool)
    dist = np.full((H, W), CAP, np.uint8)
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
    X0, Y0 = max(0, x0 - CAP), max(0, y0 - CAP)
    X1, Y1 = min(W, x1 + CAP), min(H, y1 + CAP)
    src = np.full((Y1 - Y0, X1 - X0), 255, np.uint8)
    src[y0 - Y0:y1 - Y0, x0 - X0:x1 - X0][e > 0] = 0
    d = cv2.distanceTransform(src, cv2.DIST_L2, 5)
    dist[Y0:Y1, X0:X1] = cv2.convertScaleAbs(d)
    return edges, dist
