"""Rough body-part labels: legs from the person's height, skin, rest (paper §2.2).

Labels (truth and cue part images alike, :class:`swarmcap.body.labels.PartLabel`):
``BACKGROUND`` 0, ``LEGS`` 1 (thighs, shins, feet), ``SKIN`` 2 (face, hands, bare forearms),
``REST`` 3.

The legs rule is view dependent.  In each camera we find the image direction ``d`` of world
"down" (−Z) at the person, and a split point ``p``; a foreground pixel ``x`` is a leg pixel
when ``(x − p) · d > 0`` — i.e. it lies below the straight image line through ``p`` that is
perpendicular to ``d``.

- With a pose (predicted or initial): ``p`` is the projection of the pelvis origin (the
  midpoint of the hip joints, pose[0:3]) lowered by ``hip_offset`` metres, and ``d`` the image
  direction from ``p`` to the projection of a point 0.3 m lower.
- Without one: ``d`` is the image direction of world down at the point where the ray through
  the silhouette's centroid meets the plane ``z = 1 m`` (``(0, 1)`` without a camera or when
  the ray misses the plane), and ``p`` splits the silhouette's extent along ``d`` at
  ``1 − leg_frac`` from the top (``leg_frac`` 0.5 ≈ hip height / stature, de Leva 1996).

Skin pixels take label 2 wherever they are above the knees, also below the hip split (hands
hang below the hips when walking); skin-coloured pixels below the higher knee
(:func:`below_knees`: shoes, socks, bare shins and feet) are not skin.  Every other
foreground pixel is 3.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.labels import PartLabel
from swarmcap.camera import Camera
from swarmcap.cues.masks import region_of


def down_direction(camera: Camera | None, point: np.ndarray | None = None,
                   pixel: tuple[float, float] | None = None,
                   plane_z: float = 1.0) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Image direction of world down (−Z) at a world point or at the ray through a pixel.

    Parameters
    ----------
    camera : swarmcap.camera.Camera or None
    point : ndarray (3,), optional
        World point [m].
    pixel : (u, v), optional
        Used when ``point`` is None: the point is where its ray meets ``z = plane_z``.
    plane_z : float

    Returns
    -------
    d : ndarray (2,)
        Unit image vector; ``(0, 1)`` when it cannot be computed.
    p : ndarray (2,) or None
        The projected point (pixels), when known.
    """
    fallback = np.array([0.0, 1.0])
    if camera is None:
        return fallback, None
    X = None if point is None else np.asarray(point, np.float64)
    if X is None and pixel is not None:
        ray = camera.rays(np.asarray(pixel, np.float64))
        c = camera.center
        if abs(ray[2]) > 1e-9:
            lam = (plane_z - c[2]) / ray[2]
            if lam > 0:
                X = c + lam * ray
    if X is None:
        return fallback, None
    pts = camera.project(np.stack([X, X - np.array([0.0, 0.0, 0.3])]))
    if not np.all(np.isfinite(pts)):
        return fallback, None
    v = pts[1] - pts[0]
    n = float(np.hypot(*v))
    if n < 1e-9:
        return fallback, pts[0]
    return v / n, pts[0]


def leg_mask(fg: NDArray[np.bool_], camera: Camera | None = None,
             pose: np.ndarray | None = None, leg_frac: float = 0.5,
             hip_offset: float = 0.0,
             box: tuple[int, int, int, int] | None = None,
             origin: tuple[int, int] = (0, 0)) -> NDArray[np.bool_]:
    """Leg pixels ``(H, W)`` bool of a foreground mask (rule in the module docstring).

    Parameters
    ----------
    fg : ndarray (H, W) bool
    camera : Camera, optional
    pose : ndarray (26,), optional
        Tracker pose (m, rad) of this frame (prediction or estimate).
    leg_frac : float
        Without a pose: fraction of the silhouette's extent (from the bottom) that is legs.
    hip_offset : float
        With a pose: the split is this many metres below the pelvis origin.
    box : (x0, y0, x1, y1), optional
        Bounding box of ``fg`` (computed when absent), in ``fg``'s coordinates.
    origin : (x, y)
        Image position [px] of ``fg[0, 0]`` when ``fg`` is a crop of the camera image.
    """
    from swarmcap.body.skeleton import PELVIS_TRANSLATION

    point = None
    if pose is not None and np.all(np.isfinite(pose[PELVIS_TRANSLATION])):
        point = np.asarray(pose[PELVIS_TRANSLATION], np.float64) - np.array([0.0, 0.0, hip_offset])
    return below_split(fg, camera, point, leg_frac, box, origin)


def below_knees(fg: NDArray[np.bool_], camera: Camera | None = None,
                knees: np.ndarray | None = None, knee_frac: float = 0.285,
                box: tuple[int, int, int, int] | None = None,
                origin: tuple[int, int] = (0, 0)) -> NDArray[np.bool_]:
    """Foreground pixels below the higher knee, ``(H, W)`` bool (same line rule as the legs).

    With the knee centres (world, ``(2, 3)`` m) the line passes through the knee that is
    higher along the image's down direction; without them it splits the silhouette's extent at
    ``knee_frac`` from the bottom (knee height ≈ 0.285 × stature, Drillis & Contini 1966).
    Skin found there is not skin (shoes, socks, bare feet and shins are legs in the part
    labels; hands do not hang below the knees in walking or standing).  ``box`` and
    ``origin`` as in :func:`leg_mask`.
    """
    point = None
    if knees is not None and camera is not None and np.all(np.isfinite(knees)):
        k = np.asarray(knees, np.float64).reshape(-1, 3)
        d, _ = down_direction(camera, point=k.mean(axis=0))
        pts = camera.project(k)
        if np.all(np.isfinite(pts)):
            point = k[int(np.argmin(pts @ d))]
    return below_split(fg, camera, point, knee_frac, box, origin)


def below_split(fg: NDArray[np.bool_], camera: Camera | None, point: np.ndarray | None,
                frac: float, box: tuple[int, int, int, int] | None = None,
                origin: tuple[int, int] = (0, 0)) -> NDArray[np.bool_]:
    """Foreground pixels below the image line through the projection of a world ``point``,
    perpendicular to the image direction of world down there (module docstring); without a
    point (or camera), below ``frac`` of the silhouette's extent along that direction,
    counted from the bottom.  ``fg`` may be a crop of the image whose ``[0, 0]`` is at
    ``origin = (x, y)`` [px]; ``box`` is in ``fg``'s coordinates; the result is ``fg``'s
    shape."""
    out = np.zeros(fg.shape, bool)
    region = region_of(fg, box)
    if region is None:
        return out
    x0, y0, x1, y1 = region
    sub = fg[y0:y1, x0:x1]
    if not sub.any():
        return out
    X0, Y0 = x0 + int(origin[0]), y0 + int(origin[1])   # the region's corner in the image
    p = None
    d = np.array([0.0, 1.0])
    if point is not None and camera is not None:
        d, p = down_direction(camera, point=point)
    if p is None:
        ys, xs = np.nonzero(sub)
        if camera is not None:
            d, _ = down_direction(camera, pixel=(float(xs.mean() + X0), float(ys.mean() + Y0)))
        s = (xs + X0) * d[0] + (ys + Y0) * d[1]
        lo, hi = float(s.min()), float(s.max())
        split = lo + (1.0 - frac) * (hi - lo)
    else:
        split = float(p[0] * d[0] + p[1] * d[1])
    cols = np.arange(X0, X0 + (x1 - x0), dtype=np.float32) * np.float32(d[0])
    rows = np.arange(Y0, Y0 + (y1 - y0), dtype=np.float32) * np.float32(d[1])
    below = (rows[:, None] + cols[None, :]) > np.float32(split)
    out[y0:y1, x0:x1] = sub & below
    return out


def label_parts(fg: NDArray[np.bool_], skin: NDArray[np.bool_] | None,
                legs: NDArray[np.bool_] | None,
                box: tuple[int, int, int, int] | None = None) -> NDArray[np.uint8]:
    """Part label image ``(H, W)`` uint8: 0 bg, 1 legs, 2 skin, 3 rest (skin wins).

    ``box`` (x0, y0, x1, y1), when given, must contain every foreground pixel; only it is
    labelled.
    """
    H, W = fg.shape
    out = np.zeros((H, W), np.uint8)
    x0, y0, x1, y1 = box if box is not None else (0, 0, W, H)
    f = fg[y0:y1, x0:x1]
    sub = f.astype(np.uint8) * np.uint8(PartLabel.REST)
    if legs is not None:
        sub[legs[y0:y1, x0:x1] & f] = PartLabel.LEGS
    if skin is not None:
        sub[skin[y0:y1, x0:x1] & f] = PartLabel.SKIN
    out[y0:y1, x0:x1] = sub
    return out


PART_COLOURS = np.array([[0, 0, 0], [255, 128, 0], [80, 160, 255], [60, 200, 60]], np.uint8)
"""BGR preview colour of each :class:`~swarmcap.body.labels.PartLabel` (row = label: background
black, legs blue, skin orange, rest green)."""
