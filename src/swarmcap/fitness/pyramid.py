# numba kernels: numpy-scalar arithmetic that mypy cannot follow
# mypy: disable-error-code="assignment, call-arg, arg-type, return-value"
"""Coarse level of the fitness: one frame's cues binned 2 × 2, for a rig binned alike.

Coarse to fine (issue "real time"): the first iterations of a PSO stage are scored on cues at
half the resolution (about half the time per pose at 960×540), the last ones at full
resolution (:func:`swarmcap.optim.glpso.glpso_frame`, ``GLPSOConfig.coarse_fraction``).

The binning rule (:func:`half_cues`): a coarse pixel is foreground, leg or skin where at least
2 of its 4 fine pixels are (ties count in: a thin limb two pixels wide survives the binning),
leg before skin where both reach 2; its edge distance is the smallest of its 4 fine pixels',
**kept in fine pixels** so that the edge term's scores (``FitnessConfig.edge_trunc`` and its
table are in pixels of the footage) mean the same on both levels.  The coarse fitness is
therefore on the scale of the fine one, but not equal to it: a stage's personal bests are
re-scored on the fine level before its fine iterations.

:func:`half_cues` runs in numba (parallel over cameras and rows);
:func:`half_cues_reference` is the slow numpy statement of the same rule that the tests hold
it to.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from swarmcap.fitness.config import FrameCuesLike

LEGS, SKIN, REST = 1, 2, 3
"""Part labels (:class:`swarmcap.fitness.config.PartLabel`)."""


@dataclass(frozen=True)
class CoarseCues:
    """One frame's cues binned 2 × 2 (a :class:`~swarmcap.fitness.config.FrameCuesLike`).

    Attributes
    ----------
    fg : ndarray, shape (C, H // 2, W // 2), bool
    parts : ndarray, shape (C, H // 2, W // 2), uint8
        0 background, 1 legs, 2 skin, 3 the rest of the body.
    edge_dist : ndarray, shape (C, H // 2, W // 2), uint8
        Distance to the nearest edge in **fine** pixels (the smallest of the 4).
    sizes : ndarray, shape (C, 2), int64
        ``(w // 2, h // 2)`` per camera.
    valid : ndarray, shape (C,), bool
    """

    fg: NDArray[np.bool_]
    parts: NDArray[np.uint8]
    edge_dist: NDArray[np.uint8]
    sizes: NDArray[np.int64]
    valid: NDArray[np.bool_]


def _inputs(cues: FrameCuesLike) -> tuple[NDArray[np.bool_], NDArray[np.uint8],
                                          NDArray[np.uint8], NDArray[np.int64]]:
    fg = np.ascontiguousarray(cues.fg, dtype=bool)
    parts = np.ascontiguousarray(cues.parts, dtype=np.uint8)
    edge = np.ascontiguousarray(cues.edge_dist, dtype=np.uint8)
    sizes = np.asarray(cues.sizes, dtype=np.int64).reshape(-1, 2)
    if fg.ndim != 3 or parts.shape != fg.shape or edge.shape != fg.shape:
        raise ValueError(f"half_cues: fg, parts and edge_dist must be (C, H, W) alike, got "
                         f"{fg.shape}, {parts.shape}, {edge.shape}")
    return fg, parts, edge, sizes


@njit(cache=True, parallel=True)
def _bin_kernel(fg: NDArray[np.bool_], parts: NDArray[np.uint8], edge: NDArray[np.uint8],
                sizes: NDArray[np.int64], ofg: NDArray[np.bool_], oparts: NDArray[np.uint8],
                oedge: NDArray[np.uint8]) -> None:
    C, h2, w2 = ofg.shape
    for k in prange(C * h2):
        c = k // h2
        y = k % h2
        wc = sizes[c, 0] // 2 if y < sizes[c, 1] // 2 else 0
        ya = 2 * y
        yb = ya + 1
        for x in range(wc):
            xa = 2 * x
            xb = xa + 1
            f0 = fg[c, ya, xa]
            f1 = fg[c, ya, xb]
            f2 = fg[c, yb, xa]
            f3 = fg[c, yb, xb]
            nf = np.int64(f0) + np.int64(f1) + np.int64(f2) + np.int64(f3)
            p0 = parts[c, ya, xa]
            p1 = parts[c, ya, xb]
            p2 = parts[c, yb, xa]
            p3 = parts[c, yb, xb]
            nl = (np.int64(f0 and p0 == LEGS) + np.int64(f1 and p1 == LEGS)
                  + np.int64(f2 and p2 == LEGS) + np.int64(f3 and p3 == LEGS))
            ns = (np.int64(f0 and p0 == SKIN) + np.int64(f1 and p1 == SKIN)
                  + np.int64(f2 and p2 == SKIN) + np.int64(f3 and p3 == SKIN))
            ofg[c, y, x] = nf >= 2
            lab = 0
            if nf >= 2:
                lab = LEGS if nl >= 2 else (SKIN if ns >= 2 else REST)
            oparts[c, y, x] = lab
            oedge[c, y, x] = min(min(edge[c, ya, xa], edge[c, ya, xb]),
                                 min(edge[c, yb, xa], edge[c, yb, xb]))
        for x in range(wc, w2):  # padding
            ofg[c, y, x] = False
            oparts[c, y, x] = 0
            oedge[c, y, x] = 255


def half_cues(cues: FrameCuesLike) -> CoarseCues:
    """``cues`` binned 2 × 2 by the rule of the module docstring (numba).

    Parameters
    ----------
    cues : FrameCuesLike
        ``fg`` (C, H, W) bool, ``parts`` and ``edge_dist`` (C, H, W) uint8, ``sizes``
        (C, 2) ``(w, h)``, ``valid`` (C,).  Only foreground pixels' part labels count
        (the fitness reads legs and skin as ``fg & (parts == label)``).

    Returns
    -------
    CoarseCues
        Arrays (C, H // 2, W // 2); pixels outside a camera's ``(w // 2, h // 2)`` are
        padding (background, edge distance 255).
    """
    fg, parts, edge, sizes = _inputs(cues)
    C, H, W = fg.shape
    shape = (C, H // 2, W // 2)
    ofg = np.empty(shape, dtype=np.bool_)
    oparts = np.empty(shape, dtype=np.uint8)
    oedge = np.empty(shape, dtype=np.uint8)
    _bin_kernel(fg, parts, edge, sizes, ofg, oparts, oedge)
    return CoarseCues(ofg, oparts, oedge, sizes // 2,
                      np.asarray(cues.valid, dtype=bool).reshape(-1).copy())


def half_cues_reference(cues: FrameCuesLike) -> CoarseCues:
    """The slow numpy statement of :func:`half_cues` (for tests)."""
    fg, parts, edge, sizes = _inputs(cues)
    C, H, W = fg.shape
    h2, w2 = H // 2, W // 2

    def blocks(a: NDArray[np.generic]) -> NDArray[np.generic]:  # (C, h2, w2, 4)
        b = a[:, : 2 * h2, : 2 * w2].reshape(C, h2, 2, w2, 2)
        return b.transpose(0, 1, 3, 2, 4).reshape(C, h2, w2, 4)

    f = blocks(fg)
    p = blocks(parts)
    nf = f.sum(axis=-1)
    nl = (f & (p == LEGS)).sum(axis=-1)
    ns = (f & (p == SKIN)).sum(axis=-1)
    ofg = nf >= 2
    oparts = np.where(~ofg, 0, np.where(nl >= 2, LEGS, np.where(ns >= 2, SKIN, REST)))
    oedge = blocks(edge).min(axis=-1)
    for c in range(C):
        wc, hc = int(sizes[c, 0]) // 2, int(sizes[c, 1]) // 2
        for a, v in ((ofg, False), (oparts, 0), (oedge, 255)):
            a[c, hc:, :] = v
            a[c, :, wc:] = v
    return CoarseCues(ofg.astype(bool), oparts.astype(np.uint8), oedge.astype(np.uint8),
                      sizes // 2, np.asarray(cues.valid, dtype=bool).reshape(-1).copy())
