"""Ray-cast renderer of the synthetic body: exact masks, part labels and floor shadows.

Method
------
Every pixel of every camera is a ray from the camera centre through the *distorted* pixel
centre: the unit world directions are computed once per camera with the exact inverse of the
OpenCV model (:meth:`swarmcap.camera.Camera.rays`, iterated undistortion) and kept from frame
to frame by the caller's :class:`RenderCache`, so a body point seen at pixel ``(u, v)``
projects back to ``(u, v)`` with :meth:`Camera.project` (to about 1e-9 px).  Lens distortion
is therefore rendered exactly, at each camera's full resolution, with a z-buffer (nearest hit)
per pixel.

Per frame (:func:`render_frame`):

1. Screen bounding boxes: each primitive's end spheres are projected with their exact tangent
   cones, the rectangle in normalised coordinates is distorted (sampled along its edges, 2 px
   margin); pixels outside every box are never ray cast.
2. Body kernel (numba, ``prange`` over image rows of all cameras): nearest hit among the
   primitives whose box holds the pixel (closed-form ray / tapered-capsule and ray / ellipsoid
   intersections), Lambert shading ``ambient + (1 - ambient) max(0, n . l)``, per-part colour,
   a fixed cloth texture (hash of 12 mm cells in the primitive's own frame, so it moves with
   the body), written over the background.
3. Shadow kernel: for the remaining pixels whose ray meets the floor ``z = 0`` in front of the
   camera (and before any occluder), the floor point's ray toward the light is tested against
   the body (each primitive's shadow footprint is bounded by a floor circle first).  Those
   pixels form the truth ``shadow`` mask (a hard shadow); the image is darkened by
   ``shadow_strength`` times that mask blurred by ``shadow_softness`` px (a soft edge), never on
   body pixels.
4. Optics and sensor: Gaussian blur ``blur_sigma`` of the whole image (lens), then sensor noise
   of standard deviation ``noise_sigma`` grey levels (blur first, as in a camera, so the noise
   keeps its sd), rounding and clipping to uint8.  Per frame, 65536 Gaussian values are drawn
   from the passed ``rng`` and a per-row xorshift stream (seeded from the same ``rng``) picks
   one of them for every pixel channel: Gaussian values, independent across pixels to the
   quality of xorshift64*, 10× cheaper than drawing 6 million normals.

Not modelled: self-shadowing of the body (it is Lambert-shaded only), shadows cast by or onto
the occluder boxes, inter-reflections, motion blur.

The truth ``masks`` are the body pixels of the unblurred z-buffer: the rays that hit the body
before any occluder.  Blur spreads the body's colour about one pixel beyond them; that is what
a real camera does, and the truth stays the geometric silhouette.

The slow, obvious :func:`render_reference` (pure NumPy per-pixel ray casting, the tapered
capsule as a union of spheres searched numerically) is what tests hold the kernels to.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import cv2
import numba
import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from swarmcap.camera import Camera, Rig
from swarmcap.camera.model import distort_and_project
from swarmcap.synth.intersect import _hit
from swarmcap.synth.surface import KIND_CONE, Surface

FloatArray = NDArray[np.float64]
BGR = tuple[int, int, int]

# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class Box:
    """A static axis-aligned box in the scene (clutter that can hide the body).

    Attributes
    ----------
    lo, hi : tuple of float
        Opposite corners in the world [m], ``lo < hi`` per axis.
    color : tuple of int
        BGR colour.
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    color: BGR = (120, 140, 150)

    def __post_init__(self) -> None:
        lo = tuple(float(v) for v in self.lo)
        hi = tuple(float(v) for v in self.hi)
        if len(lo) != 3 or len(hi) != 3 or not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise ValueError(f"Box needs lo < hi on every axis, got lo={self.lo}, hi={self.hi}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "color", tuple(int(c) for c in self.color))


@dataclass(frozen=True)
class RenderSettings:
    """How a frame is rendered.

    Attributes
    ----------
    shadows : bool
        Cast the body's shadow on the floor ``z = 0``.
    noise_sigma : float
        Sensor noise standard deviation [grey levels]; 0 = none.
    blur_sigma : float
        Gaussian blur of the whole image [px]; 0 = none.
    ambient : float
        Ambient share of the lighting, in [0, 1].
    light_dir : tuple of float
        Direction from the scene toward the (distant) light, world frame; normalised here.
        Must point upwards (z > 0).
    shadow_strength : float
        Fraction of the light the shadow removes, in [0, 1].
    shadow_softness : float
        Gaussian sigma [px] of the shadow's soft edge (the truth mask stays hard).
    occluders : tuple of Box
        Static boxes in the scene (drawn, and hiding the body behind them).
    return_depth : bool
        Also return the body's depth map (distance along the ray [m]).
    """

    shadows: bool = True
    noise_sigma: float = 2.0
    blur_sigma: float = 0.6
    ambient: float = 0.35
    light_dir: tuple[float, float, float] = (0.25, 0.15, 0.956)
    shadow_strength: float = 0.45
    shadow_softness: float = 1.0
    occluders: tuple[Box, ...] = ()
    return_depth: bool = False

    def __post_init__(self) -> None:
        d = np.asarray(self.light_dir, dtype=np.float64)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or d[2] <= 0.05 * np.linalg.norm(d):
            raise ValueError(f"RenderSettings.light_dir must be a (3,) vector pointing up, "
                             f"got {self.light_dir}")
        d = d / np.linalg.norm(d)
        object.__setattr__(self, "light_dir", (float(d[0]), float(d[1]), float(d[2])))
        for name, lo, hi in (("noise_sigma", 0.0, 100.0), ("blur_sigma", 0.0, 20.0),
                             ("ambient", 0.0, 1.0), ("shadow_strength", 0.0, 1.0),
                             ("shadow_softness", 0.0, 20.0)):
            v = float(getattr(self, name))
            if not (lo <= v <= hi):
                raise ValueError(f"RenderSettings.{name} must be in [{lo}, {hi}], got {v}")
        object.__setattr__(self, "occluders", tuple(self.occluders))


@dataclass(frozen=True, eq=False)
class RenderedFrame:
    """One rendered frame of every camera, with exact truth.

    Attributes
    ----------
    images : list of ndarray, each (H_c, W_c, 3) uint8
        BGR images, camera order of the rig.
    masks : ndarray, shape (C, H, W), bool
        Body pixels (the unblurred z-buffer's rays that hit the body first); arrays are padded
        to the largest camera with False.
    parts : ndarray, shape (C, H, W), uint8
        0 background, 1 legs (thighs, shins, feet), 2 skin (face, neck, hands, bare arms),
        3 rest of the body (shirt, sleeves, pelvis, hair).  Non-zero exactly on ``masks``.
    shadow : ndarray, shape (C, H, W), bool
        Floor pixels (not body, not occluder) in the body's hard cast shadow.
    depth : ndarray, shape (C, H, W), float32, or None
        Distance from the camera centre along the ray to the body [m], inf elsewhere; only
        with ``RenderSettings.return_depth``.
    """

    images: list[NDArray[np.uint8]]
    masks: NDArray[np.bool_] = field(repr=False)
    parts: NDArray[np.uint8] = field(repr=False)
    shadow: NDArray[np.bool_] = field(repr=False)
    depth: NDArray[np.float32] | None = field(default=None, repr=False)


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _mix64(x: np.uint64) -> np.uint64:
    x ^= x >> np.uint64(33)
    x *= np.uint64(0xFF51AFD7ED558CCD)
    x ^= x >> np.uint64(33)
    x *= np.uint64(0xC4CEB9FE1A85EC53)
    x ^= x >> np.uint64(33)
    return x


@njit(cache=True, parallel=True)
def _body_kernel(rays: FloatArray, origins: FloatArray, prm: FloatArray, colors: FloatArray,
                 parts: NDArray[np.uint8], bbox: NDArray[np.int64], work: NDArray[np.int64],
                 light: FloatArray, ambient: float, occ_depth: NDArray[np.float32],
                 img: NDArray[np.uint8], mask: NDArray[np.bool_], part_out: NDArray[np.uint8],
                 depth: NDArray[np.float32]) -> None:
    """Ray cast the body on the rows of ``work`` (cam, v, u0, u1), z-buffered, shaded."""
    N = prm.shape[0]
    lx, ly, lz = light[0], light[1], light[2]
    cell = 1.0 / 0.012
    for w in prange(work.shape[0]):
        c = work[w, 0]
        v = work[w, 1]
        ox, oy, oz = origins[c, 0], origins[c, 1], origins[c, 2]
        # primitives whose box spans this row, and their joint column range
        active = np.empty(N, np.int64)
        na = 0
        ua = work[w, 3]
        ub = work[w, 2]
        for i in range(N):
            if v >= bbox[c, i, 2] and v < bbox[c, i, 3] and bbox[c, i, 1] > bbox[c, i, 0]:
                active[na] = i
                na += 1
                ua = min(ua, bbox[c, i, 0])
                ub = max(ub, bbox[c, i, 1])
        for u in range(max(ua, work[w, 2]), min(ub, work[w, 3])):
            dx, dy, dz = rays[c, v, u, 0], rays[c, v, u, 1], rays[c, v, u, 2]
            best = np.inf
            bi = -1
            bnx = 0.0
            bny = 0.0
            bnz = 0.0
            for j in range(na):
                i = active[j]
                if u < bbox[c, i, 0] or u >= bbox[c, i, 1]:
                    continue
                t, nx, ny, nz = _hit(prm, i, ox, oy, oz, dx, dy, dz)
                if t > 0.0 and t < best:
                    best = t
                    bi = i
                    bnx = nx
                    bny = ny
                    bnz = nz
            if bi < 0 or best >= occ_depth[c, v, u]:
                continue
            px = ox + best * dx
            py = oy + best * dy
            pz = oz + best * dz
            rx = px - prm[bi, 0]
            ry = py - prm[bi, 1]
            rz = pz - prm[bi, 2]
            side = 0
            if rx * prm[bi, 18] + ry * prm[bi, 19] + rz * prm[bi, 20] >= prm[bi, 21]:
                side = 1
            # cloth texture: hash of the 12 mm cell in the primitive's own frame
            l0 = rx * prm[bi, 9] + ry * prm[bi, 12] + rz * prm[bi, 15]
            l1 = rx * prm[bi, 10] + ry * prm[bi, 13] + rz * prm[bi, 16]
            l2 = rx * prm[bi, 11] + ry * prm[bi, 14] + rz * prm[bi, 17]
            key = (np.uint64(np.int64(np.floor(l0 * cell)) & 0xFFFFF)
                   | (np.uint64(np.int64(np.floor(l1 * cell)) & 0xFFFFF) << np.uint64(20))
                   | (np.uint64(np.int64(np.floor(l2 * cell)) & 0xFFFFF) << np.uint64(40))) \
                ^ (np.uint64(bi) << np.uint64(60))
            hv = _mix64(key)
            unit = np.float64(hv >> np.uint64(11)) * (1.0 / 9007199254740992.0)
            tex = 1.0 + prm[bi, 22] * (2.0 * unit - 1.0)
            lam = bnx * lx + bny * ly + bnz * lz
            if lam < 0.0:
                lam = 0.0
            shade = (ambient + (1.0 - ambient) * lam) * tex
            for k in range(3):
                val = colors[bi, side, k] * shade + 0.5
                if val > 255.0:
                    val = 255.0
                img[c, v, u, k] = np.uint8(val)
            mask[c, v, u] = True
            part_out[c, v, u] = parts[bi, side]
            depth[c, v, u] = best


@njit(cache=True, parallel=True)
def _shadow_kernel(rays: FloatArray, origins: FloatArray, prm: FloatArray,
                   foot: FloatArray, work: NDArray[np.int64], light: FloatArray,
                   occ_depth: NDArray[np.float32], mask: NDArray[np.bool_],
                   shadow: NDArray[np.bool_]) -> None:
    """Hard floor shadow on the rows of ``work``: floor point's ray to the light hits the body."""
    N = prm.shape[0]
    lx, ly, lz = light[0], light[1], light[2]
    for w in prange(work.shape[0]):
        c = work[w, 0]
        v = work[w, 1]
        ox, oy, oz = origins[c, 0], origins[c, 1], origins[c, 2]
        for u in range(work[w, 2], work[w, 3]):
            if mask[c, v, u]:
                continue
            dz = rays[c, v, u, 2]
            if dz >= -1e-12:
                continue
            tf = -oz / dz
            if tf <= 0.0 or tf >= occ_depth[c, v, u]:
                continue
            fx = ox + tf * rays[c, v, u, 0]
            fy = oy + tf * rays[c, v, u, 1]
            for i in range(N):
                ex = fx - foot[i, 0]
                ey = fy - foot[i, 1]
                if ex * ex + ey * ey > foot[i, 2]:
                    continue
                t, _, _, _ = _hit(prm, i, fx, fy, 0.0, lx, ly, lz)
                if t > 0.0 and t < np.inf:
                    shadow[c, v, u] = True
                    break


@njit(cache=True, parallel=True)
def _noise_kernel(img: NDArray[np.uint8], sizes: NDArray[np.int64], seed: np.uint64,
                  table: NDArray[np.int16]) -> None:
    """Add noise in place: per-row xorshift64* streams index a table of 65536 integer values.

    Adding ``round(n)`` to an integer grey level equals rounding ``level + n``, so the integer
    table gives the same bytes as float noise followed by rounding.
    """
    C = img.shape[0]
    H = img.shape[1]
    m16 = np.uint64(0xFFFF)
    for r in prange(C * H):
        c = r // H
        v = r % H
        if v >= sizes[c, 1]:
            continue
        s = _mix64(seed ^ _mix64(np.uint64(r) + np.uint64(0x9E3779B97F4A7C15)))
        if s == np.uint64(0):
            s = np.uint64(1)
        row = img[c, v]
        for u in range(sizes[c, 0]):
            s ^= s >> np.uint64(12)
            s ^= s << np.uint64(25)
            s ^= s >> np.uint64(27)
            x = s * np.uint64(0x2545F4914F6CDD1D)
            for k in range(3):
                idx = np.int64((x >> np.uint64(16 * k + 16)) & m16)
                val = np.int32(row[u, k]) + np.int32(table[idx])
                if val < 0:
                    val = np.int32(0)
                elif val > 255:
                    val = np.int32(255)
                row[u, k] = np.uint8(val)


# --------------------------------------------------------------------------- caches
CamKey = tuple[object, ...]
OccluderLayer = tuple[NDArray[np.uint8], NDArray[np.float32], NDArray[np.bool_]]


def _cam_key(cam: Camera) -> CamKey:
    return (cam.size, cam.K.tobytes(), cam.dist.tobytes(), cam.R.tobytes(), cam.t.tobytes())


def camera_rays(cam: Camera) -> FloatArray:
    """Unit world ray directions through every pixel centre, ``(H, W, 3)`` (read only).

    Computed on every call (iterated undistortion of every pixel); a :class:`RenderCache`
    keeps them per camera.
    """
    w, h = cam.size
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    r = np.ascontiguousarray(cam.rays(np.stack([uu, vv], axis=-1)))
    r.setflags(write=False)
    return r


class RenderCache:
    """What :func:`render_frame` reuses from frame to frame of one scene.

    Per camera (keyed by its size, intrinsics, distortion and pose) the pixel rays; per rig
    the rays of all cameras stacked; per camera and occluder set the shaded occluder layer;
    per image stack size the "no occluder" depth.  Everything held is read only, so the
    results never depend on whether a cache was passed (only the time does).  Each table
    is bounded (cleared when full).  A capture writer holds one for all its frames; a call
    without one uses a fresh cache.
    """

    def __init__(self) -> None:
        self._rays: dict[CamKey, FloatArray] = {}
        self._stacks: dict[tuple[CamKey, ...], FloatArray] = {}
        self._occluders: dict[tuple[object, ...], OccluderLayer] = {}
        self._no_occluder: dict[tuple[int, int, int], NDArray[np.float32]] = {}

    def rays(self, cam: Camera) -> FloatArray:
        """:func:`camera_rays` of ``cam``, computed once."""
        key = _cam_key(cam)
        r = self._rays.get(key)
        if r is None:
            r = camera_rays(cam)
            if len(self._rays) > 32:
                self._rays.clear()
            self._rays[key] = r
        return r

    def stacked_rays(self, rig: Rig) -> FloatArray:
        """Rays of every camera, ``(C, H, W, 3)`` padded to the largest image (+z beyond)."""
        key = tuple(_cam_key(c) for c in rig)
        r = self._stacks.get(key)
        if r is None:
            W = max(c.width for c in rig)
            H = max(c.height for c in rig)
            r = np.zeros((len(rig), H, W, 3))
            r[..., 2] = 1.0
            for k, cam in enumerate(rig):
                r[k, : cam.height, : cam.width] = self.rays(cam)
            r.setflags(write=False)
            if len(self._stacks) > 4:
                self._stacks.clear()
            self._stacks[key] = r
        return r

    def occluder_layer(self, cam: Camera, boxes: tuple[Box, ...], light: FloatArray,
                       ambient: float) -> OccluderLayer:
        """:func:`occluder_layer`, computed once per camera, boxes, light and ambient."""
        key = (_cam_key(cam), boxes, tuple(light), ambient)
        hit = self._occluders.get(key)
        if hit is None:
            hit = occluder_layer(cam, boxes, light, ambient, self.rays(cam))
            if len(self._occluders) > 16:
                self._occluders.clear()
            self._occluders[key] = hit
        return hit

    def no_occluder_depth(self, C: int, H: int, W: int) -> NDArray[np.float32]:
        """``(C, H, W)`` float32 of ``inf`` (read only): the depth of no occluder."""
        d = self._no_occluder.get((C, H, W))
        if d is None:
            d = np.full((C, H, W), np.inf, np.float32)
            d.setflags(write=False)
            self._no_occluder.clear()
            self._no_occluder[(C, H, W)] = d
        return d


def _box_hits(o: FloatArray, d: FloatArray, lo: FloatArray,
              hi: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
    """Slab test of rays ``d (..., 3)`` from ``o`` against one box: entry t (inf = miss), axis."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (lo - o) * inv
        t2 = (hi - o) * inv
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    tmin = np.where(np.isnan(tmin), -np.inf, tmin)
    tmax = np.where(np.isnan(tmax), np.inf, tmax)
    enter = tmin.max(axis=-1)
    axis = tmin.argmax(axis=-1)
    leave = tmax.min(axis=-1)
    hit = (enter <= leave) & (enter > 0.0)
    return np.where(hit, enter, np.inf), axis


def occluder_layer(cam: Camera, boxes: tuple[Box, ...], light: FloatArray, ambient: float,
                   rays: FloatArray | None = None) -> OccluderLayer:
    """Shaded colour (H, W, 3) uint8, depth (H, W) float32 [m] and coverage (H, W) bool of
    static boxes seen by ``cam`` (``rays``: its :func:`camera_rays`, computed when None)."""
    if rays is None:
        rays = camera_rays(cam)
    o = cam.center
    h, w = cam.height, cam.width
    depth = np.full((h, w), np.inf)
    col = np.zeros((h, w, 3))
    for b in boxes:
        lo, hi = np.asarray(b.lo), np.asarray(b.hi)
        t, axis = _box_hits(o, rays, lo, hi)
        near = t < depth
        depth = np.where(near, t, depth)
        normal = np.zeros((h, w, 3))
        sgn = -np.sign(np.take_along_axis(rays, axis[..., None], axis=-1)[..., 0])
        np.put_along_axis(normal, axis[..., None], sgn[..., None], axis=-1)
        lam = np.clip(normal @ light, 0.0, 1.0)
        shade = ambient + (1.0 - ambient) * lam
        col = np.where(near[..., None], np.asarray(b.color, float) * shade[..., None], col)
    return (np.clip(np.round(col), 0, 255).astype(np.uint8), depth.astype(np.float32),
            np.isfinite(depth))


# --------------------------------------------------------------------------- screen boxes
def _sphere_rects(cam: Camera, c: FloatArray, r: FloatArray) -> FloatArray:
    """Normalised-coordinate rectangles (K, 4) x0, x1, y0, y1 bounding spheres; NaN = unsafe."""
    pc = c @ cam.R.T + cam.t
    X, Y, Z = pc[:, 0], pc[:, 1], pc[:, 2]
    out = np.full((len(r), 4), np.nan)
    ok = Z - r > 1e-3
    with np.errstate(invalid="ignore"):
        ax = np.arctan2(X, Z)
        aw = np.arcsin(np.clip(r / np.hypot(X, Z), 0.0, 1.0))
        ay = np.arctan2(Y, Z)
        ah = np.arcsin(np.clip(r / np.hypot(Y, Z), 0.0, 1.0))
    out[ok, 0] = np.tan(ax - aw)[ok]
    out[ok, 1] = np.tan(ax + aw)[ok]
    out[ok, 2] = np.tan(ay - ah)[ok]
    out[ok, 3] = np.tan(ay + ah)[ok]
    return out


_EDGE = np.linspace(0.0, 1.0, 6)


def _rects_to_pixels(cam: Camera, rect: FloatArray, margin: float = 2.0) -> NDArray[np.int64]:
    """Distort normalised rectangles (K, 4) into pixel boxes (K, 4) u0, u1, v0, v1 (half-open)."""
    w, h = cam.size
    K = len(rect)
    out = np.zeros((K, 4), np.int64)
    bad = ~np.all(np.isfinite(rect), axis=1)
    x0, x1, y0, y1 = (rect[:, j, None] for j in range(4))
    s = _EDGE[None, :]
    xs = np.concatenate([x0 + (x1 - x0) * s, x0 + (x1 - x0) * s,
                         np.broadcast_to(x0, (K, 6)), np.broadcast_to(x1, (K, 6))], axis=1)
    ys = np.concatenate([np.broadcast_to(y0, (K, 6)), np.broadcast_to(y1, (K, 6)),
                         y0 + (y1 - y0) * s, y0 + (y1 - y0) * s], axis=1)
    pts = np.stack([xs, ys, np.ones_like(xs)], axis=-1)
    with np.errstate(invalid="ignore"):
        px = distort_and_project(pts, cam.K, cam.dist)
        u0 = np.floor(np.nanmin(px[..., 0], axis=1) - margin)
        u1 = np.ceil(np.nanmax(px[..., 0], axis=1) + margin) + 1
        v0 = np.floor(np.nanmin(px[..., 1], axis=1) - margin)
        v1 = np.ceil(np.nanmax(px[..., 1], axis=1) + margin) + 1
    # a strongly distorted lens can fold far off-axis points back: be safe, take the full image
    k = cam.dist
    wide = (np.abs(xs) > 1.5) | (np.abs(ys) > 1.5)
    if np.any(k != 0):
        bad |= np.any(wide, axis=1)
    bad |= ~(np.isfinite(u0) & np.isfinite(u1) & np.isfinite(v0) & np.isfinite(v1))
    out[:, 0] = np.where(bad, 0, np.clip(np.nan_to_num(u0), 0, w))
    out[:, 1] = np.where(bad, w, np.clip(np.nan_to_num(u1), 0, w))
    out[:, 2] = np.where(bad, 0, np.clip(np.nan_to_num(v0), 0, h))
    out[:, 3] = np.where(bad, h, np.clip(np.nan_to_num(v1), 0, h))
    return out


def _primitive_boxes(cam: Camera, surface: Surface) -> NDArray[np.int64]:
    """Pixel boxes (N, 4) holding each primitive's image (end spheres' tangent cones)."""
    cone = surface.kind == KIND_CONE
    ra = np.where(cone, surface.radii[:, 0], surface.radii.max(axis=1))
    rb = np.where(cone, surface.radii[:, 1], surface.radii.max(axis=1))
    ra_rect = _sphere_rects(cam, surface.p0, ra)
    rb_rect = _sphere_rects(cam, surface.p1, rb)
    rect = np.stack([np.minimum(ra_rect[:, 0], rb_rect[:, 0]),
                     np.maximum(ra_rect[:, 1], rb_rect[:, 1]),
                     np.minimum(ra_rect[:, 2], rb_rect[:, 2]),
                     np.maximum(ra_rect[:, 3], rb_rect[:, 3])], axis=1)
    return _rects_to_pixels(cam, rect)


def _footprints(surface: Surface, light: FloatArray) -> FloatArray:
    """Floor circles (N, 3) (x, y, radius²) holding each primitive's shadow on z = 0."""
    c, r = surface.bounding_spheres()
    f = c[:, :2] - (c[:, 2:3] / light[2]) * light[None, :2]
    rad = r / light[2] * 1.001 + 1e-4
    return np.ascontiguousarray(np.column_stack([f, rad * rad]))


_CIRCLE = np.exp(2j * np.pi * np.arange(16) / 16)


def _shadow_box(cam: Camera, foot: FloatArray) -> tuple[int, int, int, int]:
    """Pixel box u0, u1, v0, v1 of the union of the floor circles seen by ``cam``."""
    w, h = cam.size
    rad = np.sqrt(foot[:, 2]) / np.cos(np.pi / 16)
    z = foot[:, 0, None] + 1j * foot[:, 1, None] + rad[:, None] * _CIRCLE[None, :]
    pts = np.stack([z.real, z.imag, np.zeros(z.shape)], axis=-1).reshape(-1, 3)
    xc = cam.to_camera(pts)
    if np.any(xc[:, 2] <= 1e-3):
        return 0, w, 0, h
    xn = xc[:, :2] / xc[:, 2:3]
    if np.any(cam.dist != 0) and np.any(np.abs(xn) > 1.5):
        return 0, w, 0, h
    px = cam.project(pts)
    u0 = int(np.clip(np.floor(px[:, 0].min() - 3), 0, w))
    u1 = int(np.clip(np.ceil(px[:, 0].max() + 4), 0, w))
    v0 = int(np.clip(np.floor(px[:, 1].min() - 3), 0, h))
    v1 = int(np.clip(np.ceil(px[:, 1].max() + 4), 0, h))
    return u0, u1, v0, v1


def _work_rows(boxes: list[tuple[int, int, int, int]]) -> NDArray[np.int64]:
    rows = [np.column_stack([np.full(b[3] - b[2], c), np.arange(b[2], b[3]),
                             np.full(b[3] - b[2], b[0]), np.full(b[3] - b[2], b[1])])
            for c, b in enumerate(boxes) if b[1] > b[0] and b[3] > b[2]]
    if not rows:
        return np.zeros((0, 4), np.int64)
    return np.ascontiguousarray(np.concatenate(rows).astype(np.int64))


# --------------------------------------------------------------------------- render
def _check_inputs(rig: Rig, backgrounds: Sequence[NDArray[np.uint8]]) -> None:
    if len(backgrounds) != len(rig):
        raise ValueError(f"render_frame: {len(rig)} cameras but {len(backgrounds)} backgrounds")
    for cam, bg in zip(rig, backgrounds, strict=True):
        if bg.shape != (cam.height, cam.width, 3) or bg.dtype != np.uint8:
            raise ValueError(f"render_frame: background of camera {cam.name!r} must be "
                             f"({cam.height}, {cam.width}, 3) uint8, got {bg.shape} {bg.dtype}")


def render_frame(rig: Rig, surface: Surface, backgrounds: Sequence[NDArray[np.uint8]],
                 settings: RenderSettings, rng: np.random.Generator,
                 occluders: Sequence[Box] | None = None,
                 cache: RenderCache | None = None) -> RenderedFrame:
    """Render the body into every camera, with exact truth masks, parts and shadow.

    Parameters
    ----------
    rig : Rig
        Calibrated cameras (OpenCV model, distortion rendered exactly).
    surface : Surface
        The body at this instant (:func:`swarmcap.synth.surface.build_surface`).
    backgrounds : sequence of ndarray, each (H_c, W_c, 3) uint8
        BGR clean plates, one per camera (:func:`swarmcap.synth.background.make_backgrounds`).
    settings : RenderSettings
    rng : numpy.random.Generator
        Source of the sensor noise (one draw per frame); same state, same bytes.
    occluders : sequence of Box, optional
        Static boxes; default ``settings.occluders``.
    cache : RenderCache, optional
        Rays and occluder layers kept from earlier frames (pass the same one for every frame
        of a capture); default a fresh one.  The result does not depend on it.

    Returns
    -------
    RenderedFrame
    """
    _check_inputs(rig, backgrounds)
    if cache is None:
        cache = RenderCache()
    boxes = tuple(settings.occluders if occluders is None else occluders)
    C = len(rig)
    W = max(c.width for c in rig)
    H = max(c.height for c in rig)
    sizes = np.array([c.size for c in rig], dtype=np.int64)
    rays = cache.stacked_rays(rig)
    origins = np.stack([c.center for c in rig])
    light = np.asarray(settings.light_dir, dtype=np.float64)
    img = np.zeros((C, H, W, 3), np.uint8)
    for k, bg in enumerate(backgrounds):
        img[k, : bg.shape[0], : bg.shape[1]] = bg
    if boxes:
        occ_depth = np.full((C, H, W), np.inf, np.float32)
        for k, cam in enumerate(rig):
            ocol, odep, ocov = cache.occluder_layer(cam, boxes, light, settings.ambient)
            occ_depth[k, : cam.height, : cam.width] = odep
            view = img[k, : cam.height, : cam.width]
            view[ocov] = ocol[ocov]
    else:
        occ_depth = cache.no_occluder_depth(C, H, W)
    prm = surface.packed()
    colors = surface.color.astype(np.float64)
    bbox = np.zeros((C, len(surface), 4), np.int64)
    cam_boxes = []
    for k, cam in enumerate(rig):
        bbox[k] = _primitive_boxes(cam, surface)
        b = bbox[k]
        cam_boxes.append((int(b[:, 0].min()), int(b[:, 1].max()), int(b[:, 2].min()),
                          int(b[:, 3].max())))
    mask = np.zeros((C, H, W), bool)
    parts = np.zeros((C, H, W), np.uint8)
    depth = np.full((C, H, W), np.inf, np.float32)
    with numba.parallel_chunksize(8):     # rows differ in cost: balance them dynamically
        _body_kernel(rays, origins, prm, colors, surface.part, bbox, _work_rows(cam_boxes),
                     light, float(settings.ambient), occ_depth, img, mask, parts, depth)
    shadow = np.zeros((C, H, W), bool)
    if settings.shadows:
        foot = _footprints(surface, light)
        sboxes = [_shadow_box(cam, foot) for cam in rig]
        with numba.parallel_chunksize(8):
            _shadow_kernel(rays, origins, prm, foot, _work_rows(sboxes), light, occ_depth, mask,
                           shadow)
        _darken(img, shadow, mask, sboxes, settings)
    if settings.blur_sigma > 0.0:
        for k, cam in enumerate(rig):
            view = img[k, : cam.height, : cam.width]
            view[...] = cv2.GaussianBlur(view, (0, 0), settings.blur_sigma,
                                         borderType=cv2.BORDER_REFLECT)
    if settings.noise_sigma > 0.0:
        table = np.round(rng.standard_normal(65536) * settings.noise_sigma).astype(np.int16)
        seed = np.uint64(rng.integers(0, 2**63, dtype=np.int64))
        _noise_kernel(img, sizes, seed, table)
    images = [np.ascontiguousarray(img[k, : cam.height, : cam.width]) for k, cam in enumerate(rig)]
    return RenderedFrame(images=images, masks=mask, parts=parts, shadow=shadow,
                         depth=depth if settings.return_depth else None)


def _darken(img: NDArray[np.uint8], shadow: NDArray[np.bool_], mask: NDArray[np.bool_],
            sboxes: list[tuple[int, int, int, int]], settings: RenderSettings) -> None:
    """Darken the (soft-edged) shadow region of each camera's image, never the body."""
    pad = int(np.ceil(3 * settings.shadow_softness)) + 1
    for k, (u0, u1, v0, v1) in enumerate(sboxes):
        if u1 <= u0 or v1 <= v0:
            continue
        Hk, Wk = img.shape[1], img.shape[2]
        a0, a1 = max(0, u0 - pad), min(Wk, u1 + pad)
        b0, b1 = max(0, v0 - pad), min(Hk, v1 + pad)
        hard = shadow[k, b0:b1, a0:a1]
        if not hard.any():
            continue
        soft = hard.astype(np.float32)
        if settings.shadow_softness > 0.0:
            soft = np.asarray(cv2.GaussianBlur(soft, (0, 0), settings.shadow_softness,
                                               borderType=cv2.BORDER_CONSTANT), np.float32)
        factor = 1.0 - settings.shadow_strength * soft
        factor[mask[k, b0:b1, a0:a1]] = 1.0
        region = img[k, b0:b1, a0:a1]
        region[...] = np.clip(region * factor[..., None] + 0.5, 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- reference
def _ternary_min(f: Callable[[FloatArray], FloatArray], lo: FloatArray, hi: FloatArray,
                 iterations: int) -> tuple[FloatArray, FloatArray]:
    """Brackets ``[lo, hi]`` (P,) shrunk by ternary search towards the minimum of the convex
    functions ``f`` (evaluated for all P at once)."""
    for _ in range(iterations):
        m1 = lo + (hi - lo) / 3
        m2 = hi - (hi - lo) / 3
        left = f(m1) < f(m2)
        hi = np.where(left, m2, hi)
        lo = np.where(left, lo, m1)
    return lo, hi


def _ref_cone_t(o: FloatArray, d: FloatArray, a: FloatArray, b: FloatArray, ra: float,
                rb: float) -> FloatArray:
    """Entry distance (P,) of unit rays ``o, d`` (P, 3) into the hull of two spheres.

    The hull is the union of the spheres ``c(s) = a + s (b - a)``, ``r(s) = ra + s (rb - ra)``.
    A ray meets it iff ``min_s dist(half-line, c(s)) - r(s) <= 0`` (a convex function of s,
    minimised by ternary search); the entry is the least sphere-entry distance over s, found on
    a dense grid of s and refined by ternary search.
    """
    P = d.shape[0]

    def gap(s: FloatArray) -> FloatArray:
        c = a[None, :] + s[:, None] * (b - a)[None, :]
        oc = c - o
        tau = np.maximum(np.einsum("pk,pk->p", oc, d), 0.0)
        dist = np.linalg.norm(oc - tau[:, None] * d, axis=1)
        return dist - (ra + s * (rb - ra))

    def entry(s: FloatArray) -> FloatArray:
        c = a[None, :] + s[:, None] * (b - a)[None, :]
        oc = c - o
        tau = np.einsum("pk,pk->p", oc, d)
        r = ra + s * (rb - ra)
        h = r * r - (np.einsum("pk,pk->p", oc, oc) - tau * tau)
        return np.where(h >= 0.0, tau - np.sqrt(np.maximum(h, 0.0)), np.inf)

    lo, hi = _ternary_min(gap, np.zeros(P), np.ones(P), 80)
    hit = ((gap(0.5 * (lo + hi)) <= 0.0) | (gap(np.zeros(P)) <= 0.0)
           | (gap(np.ones(P)) <= 0.0))
    grid = np.linspace(0.0, 1.0, 257)
    vals = np.stack([entry(np.full(P, g)) for g in grid], axis=1)
    k = np.argmin(vals, axis=1)
    lo = grid[np.maximum(k - 1, 0)]
    hi = grid[np.minimum(k + 1, len(grid) - 1)]
    lo, hi = _ternary_min(entry, lo, hi, 60)
    t = np.minimum(entry(0.5 * (lo + hi)), vals.min(axis=1))
    return np.where(hit & np.isfinite(t), t, np.inf)


def _ref_ellipsoid_t(o: FloatArray, d: FloatArray, c: FloatArray, A: FloatArray,
                     r: FloatArray) -> FloatArray:
    """Entry distance (P,) of rays ``o, d`` (P, 3) into ``|diag(1/r) A^T (x - c)| = 1``."""
    lo = ((o - c) @ A) / r[None, :]
    ld = (d @ A) / r[None, :]
    qa = np.sum(ld * ld, axis=1)
    qb = np.sum(ld * lo, axis=1)
    qc = np.sum(lo * lo, axis=1) - 1.0
    disc = qb * qb - qa * qc
    with np.errstate(invalid="ignore"):
        t = (-qb - np.sqrt(disc)) / qa
    return np.where(disc >= 0.0, t, np.inf)


def _ref_hits(surface: Surface, o: FloatArray, d: FloatArray) -> FloatArray:
    """Entry distances (N, P) of unit rays ``o, d`` (P, 3) into every primitive (inf = miss).

    Rays that miss a primitive's bounding sphere miss the primitive (an exact pre-test).
    """
    centre, radius = surface.bounding_spheres()
    out = np.full((len(surface), d.shape[0]), np.inf)
    for i in range(len(surface)):
        oc = centre[i][None, :] - o
        tau = np.maximum(np.einsum("pk,pk->p", oc, d), 0.0)
        near = np.linalg.norm(oc - tau[:, None] * d, axis=1) <= radius[i] * 1.0001 + 1e-9
        sel = np.flatnonzero(near)
        if sel.size == 0:
            continue
        if surface.kind[i] == KIND_CONE:
            out[i, sel] = _ref_cone_t(o[sel], d[sel], surface.p0[i], surface.p1[i],
                                      surface.radii[i, 0], surface.radii[i, 1])
        else:
            out[i, sel] = _ref_ellipsoid_t(o[sel], d[sel], surface.p0[i], surface.axes[i],
                                           surface.radii[i])
    return out


def render_reference(rig: Rig, surface: Surface, settings: RenderSettings,
                     occluders: Sequence[Box] | None = None
                     ) -> tuple[NDArray[np.bool_], NDArray[np.uint8], NDArray[np.bool_],
                                NDArray[np.float64]]:
    """Slow, obvious truth: per-pixel ray casting in NumPy over every pixel (tiny images only).

    Parameters
    ----------
    rig, surface, settings, occluders
        As for :func:`render_frame` (noise, blur and colours are not modelled).

    Returns
    -------
    masks : ndarray, shape (C, H, W), bool
    parts : ndarray, shape (C, H, W), uint8
    shadow : ndarray, shape (C, H, W), bool
        Hard floor shadow (``settings.shadows`` honoured).
    depth : ndarray, shape (C, H, W)
        Body distance along the ray [m], inf elsewhere.
    """
    boxes = tuple(settings.occluders if occluders is None else occluders)
    light = np.asarray(settings.light_dir)
    C = len(rig)
    W = max(c.width for c in rig)
    H = max(c.height for c in rig)
    masks = np.zeros((C, H, W), bool)
    parts = np.zeros((C, H, W), np.uint8)
    shadow = np.zeros((C, H, W), bool)
    depth = np.full((C, H, W), np.inf)
    for k, cam in enumerate(rig):
        w, h = cam.size
        uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        d = cam.rays(np.stack([uu, vv], axis=-1)).reshape(-1, 3)
        o = np.broadcast_to(cam.center, d.shape)
        occ = np.full(d.shape[0], np.inf)
        for b in boxes:
            t_b, _ = _box_hits(cam.center, d, np.asarray(b.lo), np.asarray(b.hi))
            occ = np.minimum(occ, t_b)
        t_all = _ref_hits(surface, o, d)
        t_all[t_all <= 0.0] = np.inf
        best = t_all.min(axis=0)
        idx = t_all.argmin(axis=0)
        body = np.isfinite(best) & (best < occ)
        x = o + np.where(body, best, 0.0)[:, None] * d
        rel = x - surface.p0[idx]
        side = (np.einsum("pk,pk->p", rel, surface.split_dir[idx]) >= surface.split_off[idx])
        lab = surface.part[idx, side.astype(int)]
        masks[k, :h, :w] = body.reshape(h, w)
        parts[k, :h, :w] = np.where(body, lab, 0).reshape(h, w)
        depth[k, :h, :w] = np.where(body, best, np.inf).reshape(h, w)
        if settings.shadows:
            with np.errstate(divide="ignore", invalid="ignore"):
                tf = -cam.center[2] / d[:, 2]
            floor = np.flatnonzero((d[:, 2] < -1e-12) & (tf > 0) & (tf < occ) & ~body)
            fp = cam.center[None, :] + tf[floor, None] * d[floor]
            fp[:, 2] = 0.0
            t_l = _ref_hits(surface, fp, np.broadcast_to(light, fp.shape))
            lit = np.any((t_l > 0.0) & np.isfinite(t_l), axis=0)
            flat = np.zeros(d.shape[0], bool)
            flat[floor] = lit
            shadow[k, :h, :w] = flat.reshape(h, w)
    return masks, parts, shadow, depth
