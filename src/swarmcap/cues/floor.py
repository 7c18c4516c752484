"""Multi-view check of cast shadows: a shadow on the floor is dark in every view of that floor.

The colour test of :mod:`swarmcap.cues.background` calls a pixel *shadow* when it is darker
than the background with the same chromaticity.  That is also what a dark garment in front
of a lighter wall of similar hue looks like (camouflage), so on its own the test cuts holes in
the person.  Cast shadows, however, lie on the floor (the plane ``z = floor_z`` of the Z-up
world), and the floor is seen by the other cameras.  For each *deep* shadow pixel (brightness
ratio ``alpha < shadow_deep``; shallower ones are penumbra and mixed boundary pixels and stay
background) of camera ``c``:

1. intersect its viewing ray with the floor plane: ``X``; a ray that never reaches the floor
   in front of the camera cannot show a floor shadow → foreground;
2. project ``X`` into every other camera with a usable classification; count the cameras that
   see it (in front, inside the image) and those that show plain background there (neither
   foreground nor shadow: the floor there is lit, so ``c``'s dark pixel is not its shadow);
3. the pixel stays a shadow only when at least one other camera sees ``X`` and fewer than half
   of those that do show plain background; otherwise it becomes foreground, provided it lies
   in a region of such pixels at least ``open_px`` wide (an opening): the one-pixel ring of
   mixed pixels along a dark garment's outline is as dark as a shadow, but it is neither
   shadow nor (mostly) person, and stays background.

A camera that sees ``X`` covered by the person (foreground) or in shadow supports the shadow
hypothesis, so self-occlusion does not break it.  Floor points that no other camera sees
(beyond the shared volume) are not trusted as shadows: the person is tracked where several
cameras see them, and shadows there are seen by several cameras too.

Cost: the floor point of every pixel is computed once per camera (:class:`FloorMaps`, one
``(H, W, 2)`` float32 map each, interpolated from exact rays on a 4-px grid); per frame a numba
kernel projects the deep-shadow pixels (a few thousand), 2–4 ms for 4 views of 960×540.

Not handled (documented limits): shadows on walls or furniture (they become foreground
candidates; component selection and the pose prior usually drop them), and a floor that is not
the plane ``z = floor_z``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import cv2
import numpy as np
from numba import njit
from numpy.typing import NDArray

from swarmcap.camera import Camera, Rig
from swarmcap.camera.projection import distorted_pixel


class FloorMaps:
    """Floor point of every pixel of every camera of a rig (computed lazily, cached).

    Parameters
    ----------
    rig : swarmcap.camera.Rig
        Calibrated cameras (world frame Z-up, metres).
    floor_z : float
        Height of the floor plane [m].
    """

    def __init__(self, rig: Rig, floor_z: float = 0.0) -> None:
        self.rig = rig
        self.floor_z = float(floor_z)
        self._maps: dict[int, NDArray[np.float32]] = {}
        self._packed: tuple[Any, ...] | None = None

    def __len__(self) -> int:
        return len(self.rig)

    def packed(self) -> tuple[NDArray[np.float64], ...]:
        """The rig's ``K, dist, R, t, size`` arrays (cached) for the numba kernel."""
        if self._packed is None:
            K, d, R, t, s = self.rig.packed()
            self._packed = (np.ascontiguousarray(K), np.ascontiguousarray(d),
                            np.ascontiguousarray(R), np.ascontiguousarray(t),
                            np.ascontiguousarray(s))
        return self._packed

    def floor_map(self, c: int, step: int = 4) -> NDArray[np.float32]:
        """``(H, W, 2)`` float32 world ``(x, y)`` [m] of the floor point seen by each pixel of
        camera ``c``; NaN where the ray does not meet the floor in front of the camera.

        Exact rays (OpenCV's iterative undistortion) are computed on a grid of every
        ``step``-th pixel and interpolated bilinearly in between (the floor point varies
        smoothly with the pixel; 16× fewer undistortions: ≈ 0.05 instead of 0.75 s per
        960×540 camera).  Without lens distortion every pixel is exact.
        """
        m = self._maps.get(c)
        if m is None:
            cam = self.rig[c]
            W, H = int(cam.size[0]), int(cam.size[1])
            if not np.any(cam.dist) or step <= 1:
                ys, xs = np.mgrid[0:H, 0:W]
                px = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64)
                m = floor_points(cam, px, self.floor_z).reshape(H, W, 2).astype(np.float32)
            else:
                gx = np.arange(0, W + step, step, dtype=np.float64)
                gy = np.arange(0, H + step, step, dtype=np.float64)
                xs, ys = np.meshgrid(gx, gy)
                px = np.stack([xs.ravel(), ys.ravel()], axis=1)
                g = floor_points(cam, px, self.floor_z).reshape(len(gy), len(gx), 2)
                # bilinear interpolation at the integer pixels (grid node k = pixel k*step)
                fy = np.arange(H) / step
                fx = np.arange(W) / step
                y0 = np.minimum(fy.astype(np.int64), len(gy) - 2)
                x0 = np.minimum(fx.astype(np.int64), len(gx) - 2)
                wy = (fy - y0)[:, None, None]
                wx = (fx - x0)[None, :, None]
                a = g[y0][:, x0]
                b = g[y0][:, x0 + 1]
                cc = g[y0 + 1][:, x0]
                d = g[y0 + 1][:, x0 + 1]
                m = ((1 - wy) * ((1 - wx) * a + wx * b) + wy * ((1 - wx) * cc + wx * d)
                     ).astype(np.float32)
            self._maps[c] = m
        return m


def floor_points(cam: Camera, pixels: NDArray[np.float64], floor_z: float = 0.0
                 ) -> NDArray[np.float64]:
    """Floor points ``(N, 2)`` [m] (world x, y) seen through distorted pixels ``(N, 2)``.

    NaN rows where the ray is parallel to the floor or meets it behind the camera.
    """
    d = cam.rays(pixels)
    o = cam.center
    dz = d[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (floor_z - o[2]) / dz
    ok = np.isfinite(lam) & (lam > 0)
    out = np.full((len(pixels), 2), np.nan)
    out[ok] = o[:2] + lam[ok, None] * d[ok, :2]
    return out


Votes = tuple[int, NDArray[np.uint8] | None]
"""One camera's outcome in :func:`confirm_floor_shadows`: the camera and its opened pixels
to turn into foreground (None: none)."""


def confirm_floor_shadows(maps: FloorMaps, fg: Sequence[NDArray[np.uint8] | None],
                          shadow: Sequence[NDArray[np.uint8] | None],
                          open_px: int = 3,
                          rois: Sequence[tuple[int, int, int, int] | None] | None = None,
                          cropped: bool = False,
                          map_fn: Callable[[Callable[[int], Votes], list[int]], list[Votes]]
                          | None = None) -> list[int]:
    """Re-label deep shadow pixels that are not floor shadows as foreground, in place.

    Parameters
    ----------
    maps : FloorMaps
    fg : sequence of ndarray (H_c, W_c) uint8 or None
        Raw foreground (1) per camera, rig order; None = camera unusable this frame.
    shadow : sequence of ndarray (H_c, W_c) uint8 or None
        Raw shadow levels: 0 none, 1 shallow, 2 deep (``alpha < shadow_deep``).
    open_px : int
        Opening applied to the pixels found not to be floor shadows before they become
        foreground [px] (< 2: none).
    rois : sequence of (x0, y0, x1, y1) or None, optional
        Per camera, the box its masks were classified in (None: the whole image); a floor
        point projecting outside another camera's box is not seen by that camera.
    cropped : bool
        The masks of a camera with a box hold that box only (``(y1 - y0, x1 - x0)``, as
        :func:`swarmcap.cues.background.classify_levels` with ``crop``), not the whole image.
    map_fn : callable, optional
        ``map_fn(fn, cameras) -> [fn(c) for c in cameras]``, e.g. over a thread pool: each
        camera's votes read the masks as they came (changes are applied after all), so the
        result does not depend on it.  Default: in turn.

    Returns
    -------
    list of int
        Pixels moved from shadow to foreground, per camera.

    Notes
    -----
    The votes run in a numba kernel (:func:`_floor_flips`);
    :func:`confirm_floor_shadows_reference` is the NumPy reference the tests hold it to.
    """
    C = len(fg)
    moved = [0] * C
    usable = np.array([fg[c] is not None and shadow[c] is not None for c in range(C)])
    if usable.sum() < 1:
        return moved
    Hm = max(int(m.shape[0]) for m in fg if m is not None)
    Wm = max(int(m.shape[1]) for m in fg if m is not None)
    F = np.zeros((C, Hm, Wm), np.uint8)
    S = np.zeros((C, Hm, Wm), np.uint8)
    for c in range(C):
        fc, sc = fg[c], shadow[c]
        if fc is not None and sc is not None:
            F[c, :fc.shape[0], :fc.shape[1]] = fc
            S[c, :sc.shape[0], :sc.shape[1]] = sc
    K, dist, R, t, size = maps.packed()
    box = np.zeros((C, 4), np.int64)
    org = np.zeros((C, 2), np.int64)   # image position of each mask's [0, 0]
    for c in range(C):
        r = None if rois is None else rois[c]
        box[c] = (0, 0, size[c, 0], size[c, 1]) if r is None else r
        if cropped and r is not None:
            org[c] = (max(0, r[0]), max(0, r[1]))
            box[c, 0], box[c, 1] = org[c]
            box[c, 2] = min(box[c, 2], size[c, 0])
            box[c, 3] = min(box[c, 3], size[c, 1])
    def votes(c: int) -> Votes:
        sc = shadow[c]
        assert sc is not None
        flip = np.zeros(sc.shape, np.uint8)
        fb = np.zeros(4, np.int64)
        n = _floor_flips(np.ascontiguousarray(sc), maps.floor_map(int(c)), maps.floor_z,
                         int(c), usable, K, dist, R, t, box, org, F, S, flip, fb)
        return c, (_opened_image(flip, open_px, (int(fb[0]), int(fb[1]), int(fb[2]),
                                                 int(fb[3]))) if n else None)

    cams = [int(v) for v in np.flatnonzero(usable)]
    for c in cams:
        maps.floor_map(c)               # built once, before any thread asks
    got = map_fn(votes, cams) if map_fn is not None else [votes(c) for c in cams]
    flips = [(c, f) for c, f in got if f is not None]
    for c, flip in flips:
        fc, sc = fg[c], shadow[c]
        assert fc is not None and sc is not None
        m = flip.view(bool)
        fc[m] = 1
        sc[m] = 0
        moved[c] = int(np.count_nonzero(flip))
    return moved


def _opened_image(flip: NDArray[np.uint8], open_px: int,
                  rows_cols: tuple[int, int, int, int] | None = None) -> NDArray[np.uint8]:
    """``flip`` (0/1 uint8) opened by an ``open_px`` square on its bounding box (< 2: as is);
    ``rows_cols = (y0, y1, x0, x1)`` is that box when known (exclusive ends)."""
    if open_px < 2:
        return flip
    if rows_cols is None:
        rows = np.flatnonzero(flip.any(axis=1))
        cols = np.flatnonzero(flip.any(axis=0))
        rows_cols = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    y0, y1, x0, x1 = rows_cols
    out = np.zeros_like(flip)
    sub = np.ascontiguousarray(flip[y0:y1, x0:x1])
    k = np.ones((open_px, open_px), np.uint8)
    opened: Any = cv2.morphologyEx(sub, cv2.MORPH_OPEN, k)
    out[y0:y1, x0:x1] = opened & sub
    return out


def _opened(ry: NDArray[np.intp], rx: NDArray[np.intp], open_px: int
            ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The pixels ``(ry, rx)`` that survive an opening by an ``open_px`` square (only regions
    at least that wide: a thin ring of mixed pixels along a dark garment's outline is
    dropped)."""
    if open_px < 2 or ry.size == 0:
        return ry, rx
    y0, y1, x0, x1 = int(ry.min()), int(ry.max()) + 1, int(rx.min()), int(rx.max()) + 1
    m = np.zeros((y1 - y0, x1 - x0), np.uint8)
    m[ry - y0, rx - x0] = 1
    k = np.ones((open_px, open_px), np.uint8)
    opened: Any = cv2.morphologyEx(m, cv2.MORPH_OPEN, k)
    m = opened & m
    oy, ox = np.nonzero(m)
    return oy + y0, ox + x0


@njit(cache=True, nogil=True)
def _floor_flips(sc, fmap, floor_z, c, usable, K, dist, R, t, box, org, F, S,
                 flip, fb):  # type: ignore[no-untyped-def]
    """Numba kernel: ``flip[y, x] = 1`` for every deep shadow pixel (``sc == 2``) of camera
    ``c`` inside its box that is *not* confirmed as a floor shadow (rule in the module
    docstring; ``box[e] = (x0, y0, x1, y1)``, where camera ``e`` was classified); returns
    their number.  The masks of camera ``e`` (``sc``, ``flip``, ``F[e]``, ``S[e]``) start at
    image pixel ``org[e] = (x, y)``: image pixel ``(y, x)`` is ``[y - org[e, 1], x - org[e, 0]]``
    there.  ``fb`` receives the flipped pixels' bounding box in ``flip``, ``(y0, y1, x0, x1)``
    (exclusive ends; untouched when there are none)."""
    C = K.shape[0]
    n = 0
    by0, by1, bx0, bx1 = flip.shape[0], 0, flip.shape[1], 0
    for yy in range(box[c, 1], box[c, 3]):
        for xx in range(box[c, 0], box[c, 2]):
            if sc[yy - org[c, 1], xx - org[c, 0]] != 2:
                continue
            X = fmap[yy, xx, 0]
            Y = fmap[yy, xx, 1]
            seen = 0
            lit = 0
            if np.isfinite(X) and np.isfinite(Y):
                for e in range(C):
                    if e == c or not usable[e]:
                        continue
                    xc = R[e, 0, 0] * X + R[e, 0, 1] * Y + R[e, 0, 2] * floor_z + t[e, 0]
                    yc = R[e, 1, 0] * X + R[e, 1, 1] * Y + R[e, 1, 2] * floor_z + t[e, 1]
                    zc = R[e, 2, 0] * X + R[e, 2, 1] * Y + R[e, 2, 2] * floor_z + t[e, 2]
                    if zc <= 1e-6:
                        continue
                    ue, ve = distorted_pixel(xc, yc, zc, K[e], dist[e])
                    u = np.floor(ue + 0.5)
                    v = np.floor(ve + 0.5)
                    if not (u >= box[e, 0] and v >= box[e, 1] and u < box[e, 2]
                            and v < box[e, 3]):
                        continue
                    seen += 1
                    iv, iu = int(v) - org[e, 1], int(u) - org[e, 0]
                    if F[e, iv, iu] == 0 and S[e, iv, iu] == 0:
                        lit += 1
            if not (seen >= 1 and 2 * lit < seen):
                fy, fx = yy - org[c, 1], xx - org[c, 0]
                flip[fy, fx] = 1
                n += 1
                by0, by1 = min(by0, fy), max(by1, fy + 1)
                bx0, bx1 = min(bx0, fx), max(bx1, fx + 1)
    if n:
        fb[0], fb[1], fb[2], fb[3] = by0, by1, bx0, bx1
    return n


def confirm_floor_shadows_reference(maps: FloorMaps,
                                    fg: Sequence[NDArray[np.uint8] | None],
                                    shadow: Sequence[NDArray[np.uint8] | None],
                                    open_px: int = 3) -> list[int]:
    """Slow, obvious NumPy version of :func:`confirm_floor_shadows` (whole images, no ROI):
    same parameters, same result, what the tests hold the kernel to."""
    C = len(fg)
    moved = [0] * C
    usable = [c for c in range(C) if fg[c] is not None and shadow[c] is not None]
    # decide every camera from the unmodified masks first (order-independent), then apply
    changes: list[tuple[int, NDArray[np.intp], NDArray[np.intp]]] = []
    for c in usable:
        sc = shadow[c]
        assert sc is not None
        ys, xs = np.nonzero(sc == 2)
        if ys.size == 0:
            continue
        X2 = maps.floor_map(c)[ys, xs].astype(np.float64)
        hit = np.isfinite(X2[:, 0])
        X = np.column_stack([X2, np.full(len(X2), maps.floor_z)])
        seen = np.zeros(len(X), np.int32)
        lit = np.zeros(len(X), np.int32)
        for e in usable:
            if e == c:
                continue
            cam = maps.rig[e]
            fe, se = fg[e], shadow[e]
            assert fe is not None and se is not None
            idx = np.flatnonzero(hit)
            if idx.size == 0:
                break
            front = cam.in_front(X[idx])
            idx = idx[front]
            uv = cam.project(X[idx])
            u = np.floor(uv[:, 0] + 0.5)
            v = np.floor(uv[:, 1] + 0.5)
            H, W = fe.shape
            inside = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (v >= 0) & (u < W) & (v < H)
            idx, u, v = idx[inside], u[inside].astype(np.intp), v[inside].astype(np.intp)
            seen[idx] += 1
            lit[idx] += ((fe[v, u] == 0) & (se[v, u] == 0)).astype(np.int32)
        keep = hit & (seen >= 1) & (2 * lit < seen)
        ry, rx = _opened(ys[~keep], xs[~keep], open_px)
        changes.append((c, ry, rx))
    for c, ry, rx in changes:
        fc, sc = fg[c], shadow[c]
        assert fc is not None and sc is not None
        fc[ry, rx] = 1
        sc[ry, rx] = 0
        moved[c] = int(ry.size)
    return moved
