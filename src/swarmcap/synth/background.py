"""Clean plates for synthetic captures: real photos, or a procedural room seen by each camera.

Two sources, neither containing a person:

- **photos** (``photos_dir`` given and holding usable images, e.g. indoor photos):
  each camera gets one photo (cameras take different photos while there are enough), scaled to
  cover the camera's image by a random factor of 1 to 1.35, a random crop and a random mirror,
  so every camera's plate differs.  Files known to show people (:data:`PHOTOS_WITH_PEOPLE`) are
  never used; do not put photos of people in that folder.
- **procedural room** (otherwise): each pixel's ray (the camera model's exact rays, lens
  distortion included) is cast against the floor ``z = 0`` and the walls and ceiling of a box
  room around the rig.  Floor tiles (0.5 m, grout lines, per-tile tone), painted walls with a
  skirting board, doors and posters, and fine and coarse texture are all functions of the
  *world* point, so the views agree with each other and with the renderer's floor shadows.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.camera import Camera, Rig
from swarmcap.synth.render import RenderCache

FloatArray = NDArray[np.float64]

PHOTOS_WITH_PEOPLE: frozenset[str] = frozenset({"basketball1.png"})
"""File names of photos that show people (one of the shared real backgrounds), never used as
plates."""

_IMAGE_EXT = (".png", ".jpg", ".jpeg", ".bmp")


def list_photos(photos_dir: Path | str | None) -> list[Path]:
    """Usable background photos in ``photos_dir`` (sorted; people-free); [] when absent."""
    if photos_dir is None:
        return []
    root = Path(photos_dir)
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir()
                  if p.is_file() and p.suffix.lower() in _IMAGE_EXT
                  and p.name not in PHOTOS_WITH_PEOPLE)


def check_photos(photos_dir: Path) -> None:
    """Refuse a ``--backgrounds`` folder with an image the user gave that cannot be used.

    Every image file of the folder (:func:`list_photos`) must decode as a colour image of at
    least 16×16 px: one that does not (empty, damaged, not an image) is named rather than
    skipped without a word.

    Raises
    ------
    InputError
        No image file in the folder, or the first unusable one (its name and why).
    """
    from swarmcap.errors import InputError
    from swarmcap.io.images import read_image

    photos = list_photos(photos_dir)
    if not photos:
        raise InputError(f"--backgrounds {photos_dir}: no readable image in it (no "
                         f"{', '.join(_IMAGE_EXT)} file); give a folder of photos, or 'none' "
                         "for the procedural room")
    for p in photos:
        try:
            im = read_image(p)
        except InputError as exc:
            raise InputError(f"--backgrounds: {exc} (every image in the folder is used as a "
                             "background: remove or replace it)") from None
        if min(im.shape[:2]) < 16:
            raise InputError(f"--backgrounds: {p}: a readable image of at least 16×16 px was "
                             f"expected, it is {im.shape[1]}×{im.shape[0]}")


def readable_photos(photos_dir: Path | str | None) -> list[NDArray[np.uint8]]:
    """The photos of ``photos_dir`` that decode as colour images of at least 16×16 px."""
    images: list[NDArray[np.uint8]] = []
    for p in list_photos(photos_dir):
        im = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if im is not None and im.ndim == 3 and min(im.shape[:2]) >= 16:
            images.append(np.asarray(im, dtype=np.uint8))
    return images


def make_backgrounds(rig: Rig, rng: np.random.Generator,
                     photos_dir: Path | str | None = None,
                     cache: RenderCache | None = None) -> list[NDArray[np.uint8]]:
    """One clean plate per camera.

    Parameters
    ----------
    rig : Rig
    rng : numpy.random.Generator
        Choice of photos and crops, or the room's colours and texture.
    photos_dir : path, optional
        Folder of real photos; when absent, missing or without usable images, a procedural room
        is rendered instead.
    cache : swarmcap.synth.render.RenderCache, optional
        Where the room's camera rays are taken from and kept (the renderer needs the same).

    Returns
    -------
    list of ndarray, each (H_c, W_c, 3) uint8
        BGR images in rig order, each of its camera's size.
    """
    images = readable_photos(photos_dir)
    if images:
        return _photo_plates(rig, rng, images)
    return room_backgrounds(rig, rng, cache)


def _photo_plates(rig: Rig, rng: np.random.Generator,
                  images: list[NDArray[np.uint8]]) -> list[NDArray[np.uint8]]:
    order = rng.permutation(len(images))
    out: list[NDArray[np.uint8]] = []
    for k, cam in enumerate(rig):
        im = images[int(order[k % len(images)])]
        w, h = cam.size
        cover = max(w / im.shape[1], h / im.shape[0])
        s = cover * rng.uniform(1.0, 1.35)
        nw = max(w, int(np.ceil(im.shape[1] * s)))
        nh = max(h, int(np.ceil(im.shape[0] * s)))
        interp = cv2.INTER_AREA if s < 1.0 else cv2.INTER_CUBIC
        big = cv2.resize(im, (nw, nh), interpolation=interp)
        x0 = int(rng.integers(0, nw - w + 1))
        y0 = int(rng.integers(0, nh - h + 1))
        crop = big[y0:y0 + h, x0:x0 + w]
        if rng.random() < 0.5:
            crop = crop[:, ::-1]
        out.append(np.ascontiguousarray(crop))
    return out


# --------------------------------------------------------------------------- room
def _hash01(*ints: NDArray[np.int64] | np.int64) -> FloatArray:
    """Uniform [0, 1) hash of integer arrays (splitmix64 mixing)."""
    x = np.zeros(np.broadcast(*ints).shape, np.uint64)
    with np.errstate(over="ignore"):
        for k, a in enumerate(ints):
            x ^= (np.asarray(a).astype(np.int64).astype(np.uint64)
                  + np.uint64(0x9E3779B97F4A7C15) * np.uint64(k + 1))
            x ^= x >> np.uint64(30)
            x *= np.uint64(0xBF58476D1CE4E5B9)
            x ^= x >> np.uint64(27)
            x *= np.uint64(0x94D049BB133111EB)
            x ^= x >> np.uint64(31)
    return (x >> np.uint64(11)).astype(np.float64) / float(2**53)


def _value_noise(a: FloatArray, b: FloatArray, cell: float, salt: int) -> FloatArray:
    """Smooth value noise in [0, 1) of world coordinates (a, b) with the given cell size [m]."""
    fa, fb = a / cell, b / cell
    ia, ib = np.floor(fa).astype(np.int64), np.floor(fb).astype(np.int64)
    ta, tb = fa - ia, fb - ib
    ta = ta * ta * (3 - 2 * ta)
    tb = tb * tb * (3 - 2 * tb)
    s = np.int64(salt)
    v00 = _hash01(ia, ib, s)
    v10 = _hash01(ia + 1, ib, s)
    v01 = _hash01(ia, ib + 1, s)
    v11 = _hash01(ia + 1, ib + 1, s)
    return (v00 * (1 - ta) + v10 * ta) * (1 - tb) + (v01 * (1 - ta) + v11 * ta) * tb


def room_box(rig: Rig) -> tuple[FloatArray, FloatArray]:
    """Room ``lo, hi`` (3,) [m]: the cameras' extent plus 1.2 m, at least 8 × 7 × 3 m."""
    c = rig.centers
    lo = np.minimum(c.min(axis=0) - 1.2, [-4.0, -3.5, 0.0])
    hi = np.maximum(c.max(axis=0) + 1.2, [4.0, 3.5, 3.0])
    lo[2] = 0.0
    hi[2] = max(hi[2], c[:, 2].max() + 0.6)
    return lo, hi


def room_backgrounds(rig: Rig, rng: np.random.Generator,
                     cache: RenderCache | None = None) -> list[NDArray[np.uint8]]:
    """Procedural textured room seen by every camera (see module doc); BGR uint8 per camera
    (``cache``: as for :func:`make_backgrounds`)."""
    rays = cache if cache is not None else RenderCache()
    lo, hi = room_box(rig)
    # one room: colours and decorations drawn once, shared by all cameras
    floor_a = rng.uniform(90, 200, 3)
    floor_b = floor_a * rng.uniform(0.7, 0.9)
    wall = rng.uniform(120, 230, 3)
    ceiling = np.full(3, rng.uniform(200, 240))
    grout = floor_a * 0.55
    salt = int(rng.integers(1, 2**31))
    decos = []   # (wall axis, wall side, centre along wall, width, z0, z1, colour)
    for _ in range(int(rng.integers(3, 7))):
        axis = int(rng.integers(0, 2))
        side = int(rng.integers(0, 2))
        span = (lo[1 - axis], hi[1 - axis])
        width = rng.uniform(0.5, 1.4)
        centre = rng.uniform(span[0] + width, span[1] - width)
        if rng.random() < 0.4:      # a door
            z0, z1 = 0.0, 2.05
        else:                       # a poster / picture / shelf
            z0 = rng.uniform(0.9, 1.5)
            z1 = z0 + rng.uniform(0.4, 0.9)
        decos.append((axis, side, centre, width, z0, z1, rng.uniform(30, 220, 3)))
    out = []
    for cam in rig:
        out.append(_room_view(cam, rays.rays(cam), lo, hi, floor_a, floor_b, grout, wall,
                              ceiling, decos, salt))
    return out


def _room_view(cam: Camera, d: FloatArray, lo: FloatArray, hi: FloatArray,
               floor_a: FloatArray, floor_b: FloatArray, grout: FloatArray, wall: FloatArray,
               ceiling: FloatArray,
               decos: list[tuple[int, int, float, float, float, float, FloatArray]],
               salt: int) -> NDArray[np.uint8]:
    o = cam.center
    if np.any(o <= lo) or np.any(o >= hi):
        raise ValueError(f"camera {cam.name!r} at {o.round(2).tolist()} is outside the room")
    with np.errstate(divide="ignore", invalid="ignore"):
        t_axes = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
    axis = np.argmin(t_axes, axis=-1)
    t = np.take_along_axis(t_axes, axis[..., None], axis=-1)[..., 0]
    p = o + t[..., None] * d
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    h, w = t.shape
    col = np.zeros((h, w, 3))
    # floor: 0.5 m tiles, checker tones, per-tile variation, grout lines, stains, speckle
    fl = (axis == 2) & (d[..., 2] < 0)
    tile = 0.5
    ix, iy = np.floor(x / tile).astype(np.int64), np.floor(y / tile).astype(np.int64)
    checker = ((ix + iy) & 1).astype(bool)
    base = np.where(checker[..., None], floor_a, floor_b)
    base = base * (0.92 + 0.16 * _hash01(ix, iy, np.int64(salt)))[..., None]
    fx, fy = x / tile - ix, y / tile - iy
    line = (np.minimum(np.minimum(fx, 1 - fx), np.minimum(fy, 1 - fy)) * tile) < 0.008
    base = np.where(line[..., None], grout, base)
    stain = 0.85 + 0.3 * _value_noise(x, y, 0.7, salt + 1)
    speck = 0.94 + 0.12 * _hash01(np.floor(x / 0.01).astype(np.int64),
                                  np.floor(y / 0.01).astype(np.int64), np.int64(salt + 2))
    col = np.where(fl[..., None], base * (stain * speck)[..., None], col)
    # walls
    wl = axis < 2
    along = np.where(axis == 0, y, x)
    wbase = np.broadcast_to(wall, (h, w, 3)).copy()
    for ax, side, centre, width, z0, z1, dcol in decos:
        on = (wl & (axis == ax) & ((d[..., ax] > 0) == bool(side))
              & (np.abs(along - centre) < width / 2) & (z >= z0) & (z <= z1))
        frame = on & ((np.abs(np.abs(along - centre) - width / 2) < 0.03)
                      | (np.abs(z - z1) < 0.03))
        wbase[on] = dcol
        wbase[frame] = dcol * 0.6
    skirting = wl & (z < 0.10)
    wbase[skirting] = wall * 0.55
    shade_w = 0.80 + 0.2 * _value_noise(along, z, 1.3, salt + 3)
    speck_w = 0.95 + 0.10 * _hash01(np.floor(along / 0.015).astype(np.int64),
                                    np.floor(z / 0.015).astype(np.int64),
                                    np.int64(salt + 4))
    # walls facing different ways are lit differently
    facing = np.where(axis == 0, np.where(d[..., 0] > 0, 0.92, 1.0),
                      np.where(d[..., 1] > 0, 0.84, 0.97))
    col = np.where(wl[..., None], wbase * (shade_w * speck_w * facing)[..., None], col)
    ce = (axis == 2) & (d[..., 2] > 0)
    col = np.where(ce[..., None], ceiling * (0.9 + 0.1 * _value_noise(x, y, 1.0, salt + 5))
                   [..., None], col)
    # light falls off a little with distance from the room centre
    mid = 0.5 * (lo + hi)
    fall = 1.0 - 0.15 * np.clip(np.hypot(x - mid[0], y - mid[1])
                                / np.hypot(*(hi - lo)[:2]) * 2, 0, 1)
    col = col * fall[..., None]
    return np.clip(np.round(col), 0, 255).astype(np.uint8)
