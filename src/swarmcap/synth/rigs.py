"""Camera rigs for synthetic captures: the paper's 4-camera lab, rings of N cameras, files.

The one home of generated rigs: :func:`paper_rig` (the lab the captures and the demo use),
:func:`corner_rig` (a symmetric four-corner room, the fitness tests' and benchmark's scene),
:func:`ring_rig` and :func:`rig_from_spec` (the ``--rig`` option).

All cameras are built by :func:`look_at`, which gives proper OpenCV rotations (x right,
y down, z forward; ``x_cam = R @ X + t``) for a world with Z up.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarmcap.camera import Rig, look_at
from swarmcap.errors import InputError

FloatArray = NDArray[np.float64]

CAPTURE_CENTRE: tuple[float, float, float] = (0.0, 0.0, 1.0)
"""The point every generated rig looks at [m]: 1 m above the floor at the origin."""

PAPER_ROOM: tuple[float, float] = (7.0, 5.0)
"""Floor size (x, y) [m] of the lab room of :func:`paper_rig`."""


def paper_rig(size: tuple[int, int] = (960, 540)) -> Rig:
    """Four cameras near the corners of a 7 × 5 m lab, like the paper's (Fig. 2).

    Cameras ``cam01``-``cam04`` hang about 2.5 m high, 0.3-0.5 m in from the walls, each
    aimed at :data:`CAPTURE_CENTRE`; f = 0.6 × width px (≈ 80° horizontal, 49° vertical field of
    view: a walking subject stays fully in view from every corner),
    mild barrel distortion (k1 ≈ -0.1, k2 ≈ 0.05), 16:9 images.  The paper's cameras ran at
    24 fps, which the capture's fps (not the rig) records.
    """
    w, h = int(size[0]), int(size[1])
    hx, hy = PAPER_ROOM[0] / 2.0, PAPER_ROOM[1] / 2.0
    spots = [  # (x, y, z, small aim offset) — slightly irregular, like a real lab
        (hx - 0.35, -(hy - 0.30), 2.55, (0.00, 0.05)),
        (hx - 0.45, hy - 0.35, 2.45, (0.05, -0.05)),
        (-(hx - 0.40), hy - 0.30, 2.50, (-0.05, 0.00)),
        (-(hx - 0.30), -(hy - 0.40), 2.60, (0.00, -0.05)),
    ]
    k1s = (-0.10, -0.095, -0.105, -0.10)
    cams = []
    for i, ((x, y, z, (ax, ay)), k1) in enumerate(zip(spots, k1s, strict=True)):
        target = np.array(CAPTURE_CENTRE) + np.array([ax, ay, 0.0])
        cams.append(look_at(f"cam{i + 1:02d}", np.array([x, y, z]), target, (w, h), 0.6 * w,
                            dist=np.array([k1, 0.05, 0.0, 0.0, 0.0])))
    return Rig(tuple(cams), "paper")


def corner_rig(size: tuple[int, int] = (960, 540), half: float = 3.0, height: float = 2.5,
               target: tuple[float, float, float] = (0.0, 0.0, 1.0), f_at_960: float = 1000.0,
               dist: tuple[float, ...] = (-0.12, 0.05, 0.0, 0.0, 0.0)) -> Rig:
    """Four cameras ``cam1``-``cam4`` at the corners ``(±half, ±half, height)`` [m] of a room,
    each aimed at ``target`` [m].

    ``f_at_960`` is the focal length [px] at 960 px image width (scaled with ``size``);
    ``dist`` the OpenCV distortion (default mild barrel, k1 = -0.12, k2 = 0.05).  A symmetric
    stand-in for :func:`paper_rig` with a longer lens (the body fills more of the image).
    """
    corners = [(half, half), (-half, half), (-half, -half), (half, -half)]
    return Rig(tuple(look_at(f"cam{i + 1}", np.asarray((x, y, height), np.float64),
                             np.asarray(target, np.float64), size, f_at_960 * size[0] / 960.0,
                             np.asarray(dist, np.float64))
                     for i, (x, y) in enumerate(corners)))


def ring_rig(n: int, radius: float = 4.0, height: float = 2.2,
             size: tuple[int, int] = (960, 540), f_factor: float = 1.1) -> Rig:
    """``n`` cameras evenly on a horizontal circle around the origin, aimed at its centre.

    Parameters
    ----------
    n : int
        Number of cameras, 1 to 64.
    radius, height : float
        Circle radius and camera height [m].
    size : (int, int)
        Image (width, height) [px].
    f_factor : float
        Focal length as a multiple of the image width.
    """
    if not (1 <= int(n) <= 64):
        raise InputError(f"ring rig: number of cameras must be 1 to 64, got {n}")
    if not (radius > 0.5 and height > 0.0):
        raise InputError(f"ring rig: radius must be > 0.5 m and height > 0, got {radius}, {height}")
    w = int(size[0])
    cams = []
    for i in range(int(n)):
        a = 2.0 * np.pi * i / int(n) + np.pi / 4.0
        C = np.array([radius * np.cos(a), radius * np.sin(a), height])
        cams.append(look_at(f"cam{i + 1:02d}", C, np.array(CAPTURE_CENTRE), size,
                            f_factor * w))
    return Rig(tuple(cams), f"ring-{int(n)}")


MAX_SIDE = 8192
"""Largest image side [px] ``--size`` accepts (8K video is 7680 wide)."""
MAX_CAMERA_PIXELS = 7680 * 4320
"""Largest image [px] of one camera ``synth`` renders (8K; the renderer holds some 350 bytes
per pixel of the camera it draws: about 12 GB at this size)."""
MAX_FRAME_PIXELS = 64_000_000
"""Largest sum over the cameras of their image sizes [px]: one frame of every camera is held
(images, masks, part labels, shadows) while it is written."""


def check_render_size(rig: Rig, what: str) -> None:
    """Refuse a rig whose images ``synth`` cannot render within bounded memory.

    Parameters
    ----------
    rig : Rig
    what : str
        Where the sizes came from, for the message (``"--size"``, ``"--rig FILE"``).

    Raises
    ------
    InputError
        A camera larger than :data:`MAX_CAMERA_PIXELS`, or all cameras together larger than
        :data:`MAX_FRAME_PIXELS` (the message gives the sizes and the limit).
    """
    for cam in rig:
        if cam.width * cam.height > MAX_CAMERA_PIXELS:
            raise InputError(f"{what}: camera {cam.name!r} is {cam.width}×{cam.height} = "
                             f"{cam.width * cam.height / 1e6:.1f} Mpx; synth renders at most "
                             f"{MAX_CAMERA_PIXELS / 1e6:.1f} Mpx per camera (7680×4320)")
    total = sum(cam.width * cam.height for cam in rig)
    if total > MAX_FRAME_PIXELS:
        raise InputError(f"{what}: {len(rig)} cameras of {total / 1e6:.1f} Mpx together; synth "
                         f"renders at most {MAX_FRAME_PIXELS / 1e6:.1f} Mpx per frame (all "
                         "cameras; e.g. 30 at 1920×1080): use fewer cameras or a smaller "
                         "--size")


def parse_size(text: str) -> tuple[int, int]:
    """``"960x540"`` → ``(960, 540)``; raises InputError otherwise (sides 8..8192 px)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", text)
    if not m or not (8 <= int(m.group(1)) <= MAX_SIDE and 8 <= int(m.group(2)) <= MAX_SIDE):
        raise InputError(f"--size: expected WIDTHxHEIGHT with both sides 8..{MAX_SIDE} px, "
                         f"e.g. 960x540, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def rig_from_spec(spec: str, size: tuple[int, int] | None = None) -> Rig:
    """A rig from a command-line spec.

    Parameters
    ----------
    spec : str
        ``"paper"``, ``"ring-N"`` (N cameras) or the path of a calibration file (any format
        :func:`swarmcap.io.calibration.load_rig` reads).
    size : (int, int), optional
        Image size; generated rigs default to 960 × 540, a file's rig is rescaled
        (:meth:`Rig.with_size`) only when given.
    """
    s = spec.strip()
    if s.lower() == "paper":
        return paper_rig(size or (960, 540))
    m = re.fullmatch(r"ring-(\d+)", s.lower())
    if m:
        n = int(m.group(1))
        if not 1 <= n <= 64:
            raise InputError(f"--rig {spec!r}: a ring of 1..64 cameras, got {n}")
        return ring_rig(n, size=size or (960, 540))
    p = Path(s)
    if not p.exists():
        raise InputError(f"--rig {spec!r}: neither 'paper', 'ring-N' nor an existing "
                         "calibration file")
    from swarmcap.io.calibration import load_rig

    rig = load_rig(p)
    return rig.with_size(size) if size is not None else rig
