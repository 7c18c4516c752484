"""The OpenCV lens model in one place: camera-frame point → distorted pixel (numba).

:func:`distorted_pixel` is the one implementation of the ``(k1, k2, p1, p2, k3)`` polynomial;
the fitness kernel (:mod:`swarmcap.fitness.kernel`), the floor-shadow kernel
(:mod:`swarmcap.cues.floor`) and :meth:`swarmcap.camera.Camera.project` (through
:func:`distort_and_project`) all call it, so they agree to the last bit.  Kernels that call it
get it inlined (``inline="always"``: numba splices its IR into the caller).

Frames: camera frame as in :mod:`swarmcap.camera.model` (OpenCV, +z forward); pixel origin at
the centre of the top-left pixel.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@njit(cache=True, inline="always")
def distorted_pixel(xc: float, yc: float, zc: float, K: FloatArray,
                    dist: FloatArray) -> tuple[float, float]:
    """Pixel ``(u, v)`` of the camera-frame point ``(xc, yc, zc)`` [m] (``zc`` > 0).

    ``K`` (3, 3) intrinsics (skew ``K[0, 1]`` applied as ``u += K[0, 1] · yd``), ``dist`` (5,)
    OpenCV ``(k1, k2, p1, p2, k3)``.  The caller tests the depth (a point at ``zc <= 0`` has no
    image).  The operation order is part of the contract: every caller relies on it.
    """
    x = xc / zc
    y = yc / zc
    k1 = dist[0]
    k2 = dist[1]
    p1 = dist[2]
    p2 = dist[3]
    k3 = dist[4]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]


@njit(cache=True)
def _project_points(xc: FloatArray, K: FloatArray, dist: FloatArray, out: FloatArray) -> None:
    """``out[i] = distorted_pixel(xc[i])`` for points ``xc`` (N, 3); NaN where depth <= 0."""
    for i in range(xc.shape[0]):
        z = xc[i, 2]
        if z <= 0.0:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
        else:
            u, v = distorted_pixel(xc[i, 0], xc[i, 1], z, K, dist)
            out[i, 0] = u
            out[i, 1] = v


def distort_and_project(xc: FloatArray, K: FloatArray, dist: FloatArray) -> FloatArray:
    """OpenCV pinhole projection with ``(k1, k2, p1, p2, k3)`` distortion.

    Parameters
    ----------
    xc : ndarray, shape (..., 3)
        Points in the camera frame [m] (computed in float64).
    K : ndarray, shape (3, 3)
    dist : ndarray, shape (5,)

    Returns
    -------
    ndarray, shape (..., 2), float64
        Pixels; NaN for points with depth <= 0 (and where a coordinate is NaN).
    """
    pts = np.asarray(xc, dtype=np.float64)
    if pts.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {pts.shape}")
    flat = np.ascontiguousarray(pts.reshape(-1, 3))
    out = np.empty((flat.shape[0], 2))
    _project_points(flat, np.ascontiguousarray(K, dtype=np.float64),
                    np.ascontiguousarray(dist, dtype=np.float64), out)
    return out.reshape(pts.shape[:-1] + (2,))
