"""Reference fitness: obvious, slow, full-frame masks (NumPy).

Pixel rule
----------
Pixel coordinates put the centre of the top-left pixel at (0, 0), u to the right, v down
(the convention of :mod:`swarmcap.camera.model`).  Pixel ``(u, v)`` (integers) belongs to a
cuboid's image when its centre ``(u, v)`` lies in the *closed* convex hull of the cuboid's 8
projected corners: ``cross(b − a, (u, v) − a) >= 0`` for every hull edge ``a → b`` (hull
counter-clockwise in the algebraic sense).  Per image row ``v`` that is the span
``u ∈ [ceil(x_left(v)), floor(x_right(v))]``, which is what the fast kernel fills; both agree
except where a pixel centre lies within rounding (≈1e-9 px) of a hull edge.

Straight edges
--------------
Lens distortion is applied to the 8 corners only; the hull between projected corners is
straight.  The true image of a cuboid edge is slightly curved; for the lenses of the
benchmark rig (k1 = −0.12, k2 = 0.05 at f = 1000 px, 960×540) the largest distance between
the curved image of a cuboid edge and the straight chord was measured below 0.25 px over
random in-view poses (``tests/test_fitness_reference.py::test_straight_edge_error``), well
under the 1 px the rasteriser resolves.

Visibility
----------
A cuboid with any corner at camera depth ``<= near``, or with a projected corner beyond
±1e6 px (``kernel.MAX_PX``: only just in front of the camera plane, or where the distortion
polynomial runs away far outside the field of view), is not visible in that camera: it adds
no pixels and no outline samples there.  (The guard also keeps every float → int64
conversion of the kernel in range.)  Self-occlusion is not modelled (each cuboid is
rasterised whole, the masks are unions), as in the paper's rasterised model image.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.kinematics import forward_kinematics_reference, transform_points
from swarmcap.body.labels import PartLabel
from swarmcap.body.shape import BodyShape, local_corners
from swarmcap.body.skeleton import LOWER, N_SEGMENTS, UPPER, check_poses
from swarmcap.camera.model import Rig
from swarmcap.fitness.config import (
    N_GROUPS,
    FitnessConfig,
    FrameCuesLike,
    RawCounts,
    edge_score_lut,
    fitness_from_counts,
)
from swarmcap.fitness.kernel import MAX_PX
from swarmcap.fitness.priors import pose_penalty

FloatArray = NDArray[np.float64]


def valid_poses(poses: FloatArray) -> NDArray[np.bool_]:
    """True for poses ``(P, 26)`` that are finite and inside ``LOWER``/``UPPER``."""
    q = check_poses(poses)
    with np.errstate(invalid="ignore"):
        return np.all((q >= LOWER) & (q <= UPPER), axis=1)


def convex_hull(points: FloatArray) -> FloatArray:
    """Convex hull ``(n, 2)`` of ``points (k, 2)``: Andrew's monotone chain, collinear dropped.

    Counter-clockwise in the algebraic sense (``cross(b − a, c − b) > 0``), starting at the
    point with the smallest (x, y); identical algorithm and tie rules to the kernel's.
    """
    pts = [tuple(p) for p in np.asarray(points, dtype=np.float64)]
    pts.sort()
    if len(pts) < 3:
        return np.array(pts, dtype=np.float64).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    hull: list[tuple[float, float]] = []
    for p in pts:
        while len(hull) >= 2 and cross(hull[-2], hull[-1], p) <= 0.0:
            hull.pop()
        hull.append(p)
    lo = len(hull) + 1
    for p in reversed(pts[:-1]):
        while len(hull) >= lo and cross(hull[-2], hull[-1], p) <= 0.0:
            hull.pop()
        hull.append(p)
    return np.array(hull[:-1], dtype=np.float64)


def rasterise_hull(hull: FloatArray, size: tuple[int, int]) -> NDArray[np.bool_]:
    """Full ``(h, w)`` mask of the pixels whose centres lie in the closed convex polygon.

    Parameters
    ----------
    hull : ndarray, shape (n, 2)
        Convex polygon, counter-clockwise (algebraic), pixels.
    size : tuple of int
        ``(w, h)``.
    """
    w, h = size
    mask = np.zeros((h, w), dtype=bool)
    if hull.shape[0] < 3:
        return mask
    # only the bounding box can hold covered centres; test every pixel centre in it
    u0 = max(0, int(np.ceil(hull[:, 0].min())))
    u1 = min(w - 1, int(np.floor(hull[:, 0].max())))
    v0 = max(0, int(np.ceil(hull[:, 1].min())))
    v1 = min(h - 1, int(np.floor(hull[:, 1].max())))
    if u0 > u1 or v0 > v1:
        return mask
    v, u = np.mgrid[v0:v1 + 1, u0:u1 + 1].astype(np.float64)
    inside = np.ones(u.shape, dtype=bool)
    for i in range(hull.shape[0]):
        a = hull[i]
        b = hull[(i + 1) % hull.shape[0]]
        inside &= (b[0] - a[0]) * (v - a[1]) - (b[1] - a[1]) * (u - a[0]) >= 0.0
    mask[v0:v1 + 1, u0:u1 + 1] = inside
    return mask


def outline_samples(hull: FloatArray, size: tuple[int, int], edge_dist: NDArray[np.uint8],
                    step: float, dmax: float) -> tuple[int, float]:
    """The f2 samples of one hull outline: ``(n_samples, sum of scores)``.

    Each edge ``a → b`` gives ``n = max(1, ceil(|b − a| / step))`` samples
    ``a + k · ((b − a) / n)``, ``k = 0 … n − 1``; a sample reads pixel
    ``(floor(u + ½), floor(v + ½))`` and scores ``1 − min(d, dmax) / dmax``; off-image
    samples score 0 (but count).
    """
    w, h = size
    lut = edge_score_lut(dmax)
    n_tot, s_tot = 0, 0.0
    nh = hull.shape[0]
    for i in range(nh):
        a = hull[i]
        b = hull[(i + 1) % nh]
        dx, dy = b[0] - a[0], b[1] - a[1]
        n = max(1, int(np.ceil(np.sqrt(dx * dx + dy * dy) / step)))
        n_tot += n
        k = np.arange(n, dtype=np.float64)
        ix = np.floor(a[0] + k * (dx / n) + 0.5).astype(np.int64)
        iy = np.floor(a[1] + k * (dy / n) + 0.5).astype(np.int64)
        ok = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        s_tot += float(np.sum(lut[edge_dist[iy[ok], ix[ok]]]))
    return n_tot, s_tot


def project_hulls(pose: FloatArray, rig: Rig, shape: BodyShape,
                  near: float) -> list[list[FloatArray | None]]:
    """Hull ``(n, 2)`` of every cuboid in every camera, or None where not visible.

    Parameters
    ----------
    pose : ndarray, shape (26,)
    rig : Rig
    shape : BodyShape
    near : float
        Near-plane depth [m].

    Returns
    -------
    list (C) of list (11) of ndarray (n, 2) or None
    """
    T = forward_kinematics_reference(pose[None], shape)
    corners = transform_points(T, local_corners(shape))[0]  # (11, 8, 3) world
    out: list[list[FloatArray | None]] = []
    for cam in rig:
        depth = cam.to_camera(corners)[..., 2]
        uv = cam.project(corners)
        row: list[FloatArray | None] = []
        for s in range(N_SEGMENTS):
            ok = np.all(depth[s] > near) and np.all(np.abs(uv[s]) <= MAX_PX)
            row.append(convex_hull(uv[s]) if ok else None)
        out.append(row)
    return out


def cue_masks(cues: FrameCuesLike) -> NDArray[np.bool_]:
    """Cue masks ``(C, 3, H, W)``: foreground, leg labels, skin labels, padding cleared."""
    fg = np.asarray(cues.fg, dtype=bool)
    parts = np.asarray(cues.parts)
    masks = np.stack([fg, fg & (parts == PartLabel.LEGS),
                      fg & (parts == PartLabel.SKIN)], axis=1)
    sizes = np.asarray(cues.sizes, dtype=np.int64)
    for c in range(masks.shape[0]):
        w, h = int(sizes[c, 0]), int(sizes[c, 1])
        masks[c, :, h:, :] = False
        masks[c, :, :, w:] = False
    return masks


def raw_counts_reference(poses: FloatArray, rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                         config: FitnessConfig, mode: str = "full") -> RawCounts:
    """Raw pixel/sample counts of every pose and camera, from full masks (slow).

    Invalid poses and invalid cameras get zeros; see :class:`RawCounts`.
    """
    q = check_poses(poses)
    t1, t2, t3 = config.terms(mode)
    groups = config.segment_groups()
    if not t3:
        groups = groups & 3
    cm = cue_masks(cues)
    valid_cams = np.asarray(cues.valid, dtype=bool)
    ok = valid_poses(q)
    P, C = q.shape[0], len(rig)
    pixels = np.zeros((P, C, 2 * N_GROUPS), dtype=np.int64)
    samples = np.zeros((P, C), dtype=np.int64)
    escore = np.zeros((P, C))
    for p in range(P):
        if not ok[p]:
            continue
        hulls = project_hulls(q[p], rig, shape, config.near)
        for c, cam in enumerate(rig):
            if not valid_cams[c]:
                continue
            size = (cam.width, cam.height)
            model = np.zeros((N_GROUPS, cam.height, cam.width), dtype=bool)
            for s in range(N_SEGMENTS):
                hull = hulls[c][s]
                if hull is None:
                    continue
                if t2:
                    n, sc = outline_samples(hull, size, np.asarray(cues.edge_dist[c]),
                                            config.edge_step, config.edge_trunc)
                    samples[p, c] += n
                    escore[p, c] += sc
                m = rasterise_hull(hull, size)
                for g in range(N_GROUPS):
                    if (groups[s] >> g) & 1:
                        model[g] |= m
            for g in range(N_GROUPS):
                img = cm[c, g, :cam.height, :cam.width]
                pixels[p, c, 2 * g] = np.count_nonzero(model[g])
                pixels[p, c, 2 * g + 1] = np.count_nonzero(model[g] & img)
    cue_pixels = cm.reshape(C, N_GROUPS, -1).sum(axis=2).astype(np.int64)
    return RawCounts(pixels=pixels, samples=samples, edge_score=escore, cue_pixels=cue_pixels)


def fitness_reference(poses: FloatArray, rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                      config: FitnessConfig | None = None, mode: str = "full") -> FloatArray:
    """The fitness of every pose, slow and obvious (same definition as the engine).

    Parameters
    ----------
    poses : ndarray, shape (P, 26) or (26,)
    rig : Rig
    shape : BodyShape
    cues : FrameCuesLike
    config : FitnessConfig, optional
    mode : {"full", "legs", "arms"}

    Returns
    -------
    ndarray, shape (P,)
        Larger is better; ``-inf`` for invalid poses.
    """
    config = config or FitnessConfig()
    q = check_poses(poses)
    counts = raw_counts_reference(q, rig, shape, cues, config, mode)
    f = fitness_from_counts(counts, valid_poses(q), np.asarray(cues.valid, dtype=bool),
                            config, mode)
    return f - pose_penalty(q, shape, config)
