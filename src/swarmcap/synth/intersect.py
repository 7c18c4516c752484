"""Ray / body-primitive intersections in closed form, shared by the renderer and the markers.

The primitives are the rows of :meth:`swarmcap.synth.surface.Surface.packed`: tapered
capsules (round cones, ``kind`` 0) and ellipsoids (``kind`` 1).  :func:`_hit` is the numba
form the render kernels inline; :func:`intersect_primitive` is the same for one ray, from
Python (:func:`swarmcap.synth.surface.surface_markers`, tests).  This module imports neither
the renderer nor the surface, so both may import it.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_KIND = 23
"""Column of :meth:`~swarmcap.synth.surface.Surface.packed` that holds the primitive kind."""


@njit(cache=True, inline="always")
def _hit(prm: FloatArray, i: int, ox: float, oy: float, oz: float,
         dx: float, dy: float, dz: float) -> tuple[float, float, float, float]:
    """Entry distance and outward unit normal of unit ray (o, d) on primitive ``i``; inf = miss."""
    inf = np.inf
    if prm[i, _KIND] == 0.0:
        # tapered capsule (round cone); closed form after I. Quilez, "Intersectors" (2018)
        ax, ay, az = prm[i, 0], prm[i, 1], prm[i, 2]
        bax = prm[i, 3] - ax
        bay = prm[i, 4] - ay
        baz = prm[i, 5] - az
        ra = prm[i, 6]
        rb = prm[i, 7]
        oax = ox - ax
        oay = oy - ay
        oaz = oz - az
        obx = ox - prm[i, 3]
        oby = oy - prm[i, 4]
        obz = oz - prm[i, 5]
        rr = ra - rb
        m0 = bax * bax + bay * bay + baz * baz
        m1 = bax * oax + bay * oay + baz * oaz
        m2 = bax * dx + bay * dy + baz * dz
        m3 = dx * oax + dy * oay + dz * oaz
        m5 = oax * oax + oay * oay + oaz * oaz
        m6 = obx * dx + oby * dy + obz * dz
        m7 = obx * obx + oby * oby + obz * obz
        d2 = m0 - rr * rr
        k2 = d2 - m2 * m2
        k1 = d2 * m3 - m1 * m2 + m2 * rr * ra
        k0 = d2 * m5 - m1 * m1 + m1 * rr * ra * 2.0 - m0 * ra * ra
        h = k1 * k1 - k0 * k2
        if h < 0.0:
            return inf, 0.0, 0.0, 0.0
        if k2 != 0.0:
            t = (-np.sqrt(h) - k1) / k2
            y = m1 - ra * rr + t * m2
            if y > 0.0 and y < d2:
                nx = d2 * (oax + t * dx) - bax * y
                ny = d2 * (oay + t * dy) - bay * y
                nz = d2 * (oaz + t * dz) - baz * y
                nn = np.sqrt(nx * nx + ny * ny + nz * nz)
                return t, nx / nn, ny / nn, nz / nn
        h1 = m3 * m3 - m5 + ra * ra
        h2 = m6 * m6 - m7 + rb * rb
        if h1 <= 0.0 and h2 <= 0.0:
            return inf, 0.0, 0.0, 0.0
        best = inf
        nx = 0.0
        ny = 0.0
        nz = 0.0
        if h1 > 0.0:
            t = -m3 - np.sqrt(h1)
            best = t
            nx = (oax + t * dx) / ra
            ny = (oay + t * dy) / ra
            nz = (oaz + t * dz) / ra
        if h2 > 0.0:
            t = -m6 - np.sqrt(h2)
            if t < best:
                best = t
                nx = (obx + t * dx) / rb
                ny = (oby + t * dy) / rb
                nz = (obz + t * dz) / rb
        return best, nx, ny, nz
    # ellipsoid: |diag(1/r) A^T (x - c)| = 1
    cx = ox - prm[i, 0]
    cy = oy - prm[i, 1]
    cz = oz - prm[i, 2]
    r0 = prm[i, 6]
    r1 = prm[i, 7]
    r2 = prm[i, 8]
    # A is row-major at 9..17 with columns = local axes: local_k = sum_j A[j, k] * v_j
    lo0 = (prm[i, 9] * cx + prm[i, 12] * cy + prm[i, 15] * cz) / r0
    lo1 = (prm[i, 10] * cx + prm[i, 13] * cy + prm[i, 16] * cz) / r1
    lo2 = (prm[i, 11] * cx + prm[i, 14] * cy + prm[i, 17] * cz) / r2
    ld0 = (prm[i, 9] * dx + prm[i, 12] * dy + prm[i, 15] * dz) / r0
    ld1 = (prm[i, 10] * dx + prm[i, 13] * dy + prm[i, 16] * dz) / r1
    ld2 = (prm[i, 11] * dx + prm[i, 14] * dy + prm[i, 17] * dz) / r2
    a = ld0 * ld0 + ld1 * ld1 + ld2 * ld2
    b = lo0 * ld0 + lo1 * ld1 + lo2 * ld2
    c = lo0 * lo0 + lo1 * lo1 + lo2 * lo2 - 1.0
    disc = b * b - a * c
    if disc < 0.0:
        return inf, 0.0, 0.0, 0.0
    t = (-b - np.sqrt(disc)) / a
    g0 = (lo0 + t * ld0) / r0
    g1 = (lo1 + t * ld1) / r1
    g2 = (lo2 + t * ld2) / r2
    nx = prm[i, 9] * g0 + prm[i, 10] * g1 + prm[i, 11] * g2
    ny = prm[i, 12] * g0 + prm[i, 13] * g1 + prm[i, 14] * g2
    nz = prm[i, 15] * g0 + prm[i, 16] * g1 + prm[i, 17] * g2
    nn = np.sqrt(nx * nx + ny * ny + nz * nz)
    return t, nx / nn, ny / nn, nz / nn


@njit(cache=True)
def _hit_one(prm_row: FloatArray, ro: FloatArray,
             rd: FloatArray) -> tuple[float, float, float, float]:
    return _hit(prm_row.reshape(1, prm_row.shape[0]), 0, ro[0], ro[1], ro[2],
                rd[0], rd[1], rd[2])


def intersect_primitive(prm_row: FloatArray, ro: FloatArray,
                        rd: FloatArray) -> tuple[float, float, float, float]:
    """Ray / primitive intersection (the kernels' closed forms), for one ray.

    Parameters
    ----------
    prm_row : ndarray, shape (24,)
        One row of :meth:`Surface.packed`.
    ro : ndarray, shape (3,)
        Ray origin [m, world].
    rd : ndarray, shape (3,)
        Ray direction (normalised here).

    Returns
    -------
    t, nx, ny, nz : float
        Entry distance [m] along the unit ray (``inf`` when the ray misses; it may be negative
        when the origin is inside) and the outward unit normal there.
    """
    d = np.asarray(rd, dtype=np.float64)
    d = d / np.linalg.norm(d)
    return _hit_one(np.ascontiguousarray(prm_row, dtype=np.float64),
                    np.asarray(ro, dtype=np.float64), d)
