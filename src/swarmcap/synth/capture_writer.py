"""Render a motion into a synthetic capture folder with exact ground truth.

The layout is :mod:`swarmcap.io.capture`'s; :func:`write_capture` writes, in this order,
``calibration.toml``, ``background/<cam>.png`` (clean plates: the background with its own
blur and sensor noise, without the person), the footage (``images/<cam>/NNNNNN.png``, or
``videos/<cam>.mp4`` with ``video=True``), ``truth/`` (``poses.csv``, ``markers.trc``,
``markers.c3d``, ``masks/``, ``parts/``, ``shadow/``, ``visibility.csv``, and
``recorded_markers.trc`` for marker-driven motions), ``initial_pose.toml``,
``contact_sheet.png`` and last ``capture.toml``.

Every file is written atomically.  PNGs are encoded by OpenCV at a fixed compression level,
so the same motion, rig and seed give byte-identical PNG files whatever the number of writer
threads (each frame's noise comes from its own generator ``default_rng([seed, 1, frame])``).
MP4 footage is lossy and not byte-stable across OpenCV builds.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap import __version__
from swarmcap.body import MARKER_NAMES, cuboid_corners
from swarmcap.camera import Rig
from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes, write_toml
from swarmcap.io.capture import (
    CALIBRATION_TOML,
    CAPTURE_TOML,
    INITIAL_POSE_TOML,
    CaptureInfo,
    initial_pose_text,
    shape_overrides,
    write_capture_toml,
)
from swarmcap.io.images import VideoWriter, encode_png, frame_name, write_png
from swarmcap.io.poses import poses_csv_text
from swarmcap.paths import inside
from swarmcap.synth.motion_record import EXTRA_DOFS, Motion

if TYPE_CHECKING:  # the renderer pulls in numba kernels: imported where it is used
    from swarmcap.synth.render import Box, RenderSettings

U8 = NDArray[np.uint8]


@dataclass(frozen=True)
class CaptureSummary:
    """What :func:`write_capture` did."""

    root: Path
    n_frames: int
    cameras: tuple[str, ...]
    visibility: NDArray[np.bool_]          # (T, C) person fully in view
    seconds: float
    frames_per_second: float


def prepare_folder(out: Path, overwrite: bool) -> None:
    """Make ``out`` ready: refuse a non-empty folder unless ``overwrite``, and then remove
    only what swarmcap wrote there (:func:`swarmcap.io.outdir.clear_ours`: a folder holding
    anything else is refused)."""
    from swarmcap.io.outdir import clear_ours

    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise InputError(f"{out}: folder is not empty (use --force to overwrite a capture)")
        clear_ours(out, what="capture", kind="capture folder")
    out.mkdir(parents=True, exist_ok=True)


def in_view(rig: Rig, motion: Motion, masks: list[NDArray[np.bool_]] | None = None,
            frame: int = 0) -> NDArray[np.bool_]:
    """Per camera ``(C,)``: is the person fully in view at ``frame``?

    True when every corner of the tracker's cuboids projects inside the image in front of the
    camera and (when ``masks`` are given) the true body mask touches no image border.
    """
    corners = cuboid_corners(motion.poses[frame:frame + 1], motion.shape)[0].reshape(-1, 3)
    out = np.zeros(len(rig), dtype=bool)
    for c, cam in enumerate(rig):
        uv = cam.project(corners)
        ok = bool(np.all(np.isfinite(uv)) and np.all(uv[:, 0] >= 0) and np.all(uv[:, 1] >= 0)
                  and np.all(uv[:, 0] <= cam.width - 1) and np.all(uv[:, 1] <= cam.height - 1))
        if ok and masks is not None:
            m = masks[c][: cam.height, : cam.width]
            ok = bool(m.any()) and not (m[0].any() or m[-1].any() or m[:, 0].any()
                                        or m[:, -1].any())
        out[c] = ok
    return out


MAX_OCCLUDERS = 50
"""Most static boxes :func:`random_occluders` places: some 40 of them (0.2 m² each on
average) already cover the 8.5 m² ring they stand in, and each costs render time in every
camera."""


def random_occluders(n: int, rng: np.random.Generator, inner: float = 1.3,
                     outer: float = 2.1) -> tuple[Box, ...]:
    """``n`` static boxes (clutter that can hide the body) on the floor around the capture area.

    Each box is 0.3-0.6 m wide and deep and 0.4-1.1 m high, centred ``inner``-``outer`` m from
    the capture centre (between the walking area and the cameras), in a grey-brown colour.

    Raises
    ------
    InputError
        ``n`` outside 0..:data:`MAX_OCCLUDERS`.
    """
    if not 0 <= int(n) <= MAX_OCCLUDERS:
        raise InputError(f"--occluders: expected 0..{MAX_OCCLUDERS} boxes, got {n}")
    from swarmcap.synth.render import Box
    from swarmcap.synth.rigs import CAPTURE_CENTRE

    out = []
    for _ in range(int(n)):
        r = rng.uniform(inner, outer)
        a = rng.uniform(-np.pi, np.pi)
        cx, cy = CAPTURE_CENTRE[0] + r * np.cos(a), CAPTURE_CENTRE[1] + r * np.sin(a)
        sx, sy = rng.uniform(0.3, 0.6, 2) / 2
        h = rng.uniform(0.4, 1.1)
        b, g, r_ = (int(v) for v in rng.integers(60, 170, 3))
        out.append(Box((cx - sx, cy - sy, 0.0), (cx + sx, cy + sy, h), (b, g, r_)))
    return tuple(out)


def _plates(backgrounds: list[U8], blur: float, noise: float, rng: np.random.Generator,
            ) -> list[U8]:
    """Clean plates: each background blurred and given its own sensor noise."""
    out = []
    for bg in backgrounds:
        img = np.asarray(bg, dtype=np.float64)
        if blur > 0:
            img = np.asarray(cv2.GaussianBlur(bg, (0, 0), blur, borderType=cv2.BORDER_REFLECT),
                             dtype=np.float64)
        if noise > 0:
            img = img + rng.normal(0.0, noise, img.shape)
        out.append(np.ascontiguousarray(np.clip(img + 0.5, 0, 255).astype(np.uint8)))
    return out


def contact_sheet(tiles: dict[tuple[int, int], U8], names: list[str], frames: list[int],
                  tile_w: int = 240) -> U8:
    """A grid image: one row per camera, one column per frame, labelled."""
    first = next(iter(tiles.values()))
    tile_h = max(1, int(round(first.shape[0] * tile_w / first.shape[1])))
    sheet = np.full((tile_h * len(names), tile_w * len(frames), 3), 32, np.uint8)
    for (c, j), img in tiles.items():
        small = cv2.resize(img, (tile_w, tile_h), interpolation=cv2.INTER_AREA)
        label = f"{names[c]}  frame {frames[j]}"
        (tw, th), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)
        cv2.rectangle(small, (2, 2), (10 + tw, 10 + th), (0, 0, 0), -1)
        cv2.putText(small, label, (6, 6 + th), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
        sheet[c * tile_h:(c + 1) * tile_h, j * tile_w:(j + 1) * tile_w] = small
    return sheet


def write_capture(
    out: str | Path,
    motion: Motion,
    rig: Rig,
    *,
    seed: int = 0,
    settings: RenderSettings | None = None,
    backgrounds_dir: Path | None = None,
    video: bool = False,
    requested_frames: int | None = None,
    overwrite: bool = False,
    threads: int = 2,
    png_level: int = 1,
    sex: str = "male",
    mass: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> CaptureSummary:
    """Render ``motion`` in ``rig`` and write a capture folder with ground truth.

    Parameters
    ----------
    out : path
        Capture folder (created; must be empty unless ``overwrite``).
    motion : Motion
        Poses (T, 26), extra (T, 7) and the subject's shape.
    rig : Rig
    seed : int
        Seeds the appearance, backgrounds, clean-plate noise and every frame's sensor noise.
    settings : swarmcap.synth.render.RenderSettings, optional
    backgrounds_dir : Path, optional
        Folder of background photos for :func:`swarmcap.synth.background.make_backgrounds`;
        None = procedural room.
    video : bool
        Footage as ``videos/<cam>.mp4`` (mp4v, lossy) instead of PNG sequences.
    requested_frames : int, optional
        Frames the user asked for (recorded when the motion was shorter).
    overwrite : bool
        Replace an existing capture's files in ``out``.
    threads : int
        PNG writer threads (output does not depend on it).
    png_level : int
        PNG zlib compression level (1 = fast).
    sex, mass
        Subject record for ``capture.toml`` (the shape itself comes from ``motion.shape``).
    progress : callable(done, total), optional

    Returns
    -------
    CaptureSummary
    """
    import time

    from swarmcap.synth.render import RenderCache, RenderSettings, render_frame
    from swarmcap.synth.surface import build_surface, random_appearance, surface_markers

    t_start = time.perf_counter()
    root = Path(out)
    cfg = settings if settings is not None else RenderSettings()
    if not isinstance(cfg, RenderSettings):
        raise TypeError(f"settings must be RenderSettings, got {type(cfg).__name__}")
    try:
        overrides = shape_overrides(motion.shape, sex, mass)
    except ValueError as exc:
        raise InputError(f"{motion.source or 'motion'}: {exc}") from exc
    prepare_folder(root, overwrite)
    T, names = motion.n_frames, rig.names
    ss = np.random.SeedSequence(int(seed))
    rng_app, rng_bg, rng_plate = (np.random.default_rng(s) for s in ss.spawn(3))
    appearance = random_appearance(rng_app)
    from swarmcap.synth.background import make_backgrounds

    render_cache = RenderCache()
    backgrounds = [np.ascontiguousarray(b, dtype=np.uint8)
                   for b in make_backgrounds(rig, rng_bg, backgrounds_dir, render_cache)]
    if cfg.occluders:
        # static boxes are part of the scene: they stand in the clean plates too
        for k, cam in enumerate(rig):
            col, _, cov = render_cache.occluder_layer(
                cam, tuple(cfg.occluders), np.asarray(cfg.light_dir, np.float64), cfg.ambient)
            backgrounds[k] = backgrounds[k].copy()
            backgrounds[k][cov] = col[cov]

    write_toml(rig, root / CALIBRATION_TOML)
    for cam, plate in zip(rig, _plates(backgrounds, cfg.blur_sigma, cfg.noise_sigma, rng_plate),
                          strict=True):
        write_png(inside(root / "background", f"{cam.name}.png", what="camera"), plate,
                  png_level)

    sheet_frames = sorted({int(round(v)) for v in np.linspace(0, T - 1, min(4, T))})
    tiles: dict[tuple[int, int], U8] = {}
    vis = np.zeros((T, len(rig)), dtype=bool)
    markers = np.empty((T, len(MARKER_NAMES), 3))
    writers = ([VideoWriter(inside(root / "videos", f"{c.name}.mp4", what="camera"),
                            motion.fps, c.size) for c in rig]
               if video else [])
    pending: list[Future[None]] = []

    def put(path: Path, img: U8) -> None:
        atomic_write_bytes(path, encode_png(img, png_level))

    try:
        with ThreadPoolExecutor(max_workers=max(1, int(threads))) as pool:
            for i in range(T):
                pose, extra = motion.poses[i], motion.extra[i]
                surf = build_surface(motion.shape, pose, extra, appearance)
                rf = render_frame(rig, surf, backgrounds, cfg,
                                  np.random.default_rng([int(seed), 1, i]), cache=render_cache)
                markers[i] = surface_markers(motion.shape, pose, extra)
                fname = frame_name(i)
                for c, cam in enumerate(rig):
                    h, w = cam.height, cam.width
                    if video:
                        writers[c].write(rf.images[c])
                    else:
                        pending.append(pool.submit(put, root / "images" / cam.name / fname,
                                                   rf.images[c]))
                    mask = rf.masks[c, :h, :w]
                    pending.append(pool.submit(put, root / "truth" / "masks" / cam.name / fname,
                                               mask.astype(np.uint8) * 255))
                    pending.append(pool.submit(put, root / "truth" / "parts" / cam.name / fname,
                                               np.ascontiguousarray(rf.parts[c, :h, :w])))
                    pending.append(pool.submit(put, root / "truth" / "shadow" / cam.name / fname,
                                               rf.shadow[c, :h, :w].astype(np.uint8) * 255))
                    if i in sheet_frames:
                        tiles[(c, sheet_frames.index(i))] = rf.images[c]
                vis[i] = in_view(rig, motion, [rf.masks[c] for c in range(len(rig))], i)
                if len(pending) > 16 * len(rig):
                    for f in pending:
                        f.result()
                    pending.clear()
                if progress is not None:
                    progress(i + 1, T)
            for f in pending:
                f.result()
    except BaseException:
        for wr in writers:
            wr.abort()
        raise
    for wr in writers:
        wr.close()

    truth = root / "truth"
    atomic_write_bytes(truth / "poses.csv",
                       poses_csv_text(motion.poses, motion.extra, EXTRA_DOFS).encode("utf-8"))
    from swarmcap.io.markers import write_c3d, write_trc

    write_trc(truth / "markers.trc", MARKER_NAMES, markers, motion.fps, first_frame=1)
    write_c3d(truth / "markers.c3d", MARKER_NAMES, markers, motion.fps)
    if motion.markers is not None:
        write_trc(truth / "recorded_markers.trc", motion.markers.names, motion.markers.xyz,
                  motion.fps, first_frame=1)
    lines = [",".join(["frame", *names])]
    lines += [",".join([str(i), *("1" if v else "0" for v in vis[i])]) for i in range(T)]
    atomic_write_bytes(truth / "visibility.csv", ("\n".join(lines) + "\n").encode("utf-8"))
    atomic_write_bytes(root / INITIAL_POSE_TOML,
                       initial_pose_text(motion.poses[0], "truth at frame 0").encode("utf-8"))
    write_png(root / "contact_sheet.png",
              contact_sheet(tiles, names, sheet_frames), 3)

    not_in_view = [(names[c], [int(i) for i in np.flatnonzero(~vis[:, c])])
                   for c in range(len(rig)) if not vis[:, c].all()]
    motion_tbl: dict[str, object] = {"source": motion.source or "unknown",
                                     "n_frames": T, "fps": motion.fps}
    if requested_frames is not None:
        motion_tbl["requested_frames"] = int(requested_frames)
        motion_tbl["clipped"] = bool(T < int(requested_frames))
    render_tbl: dict[str, object] = {"shadows": bool(cfg.shadows),
                                     "noise_sigma": float(cfg.noise_sigma),
                                     "blur_sigma": float(cfg.blur_sigma),
                                     "backgrounds": str(backgrounds_dir) if backgrounds_dir
                                     else "procedural"}
    vis_tbl = {n: frames for n, frames in not_in_view}
    info = CaptureInfo(height=motion.shape.height, mass=mass, sex=sex,
                       shape_overrides=overrides, fps=motion.fps, cameras=tuple(names),
                       n_frames=T, footage="videos" if video else "images", seed=int(seed),
                       generator="swarmcap synth", version=__version__,
                       motion_source=motion.source)
    sections: dict[str, dict[str, object]] = {"motion": motion_tbl, "render": render_tbl}
    if vis_tbl:
        sections["not_in_view"] = {k: v for k, v in vis_tbl.items()}
    write_capture_toml(root / CAPTURE_TOML, info, sections)
    dt = time.perf_counter() - t_start
    return CaptureSummary(root=root, n_frames=T, cameras=tuple(names), visibility=vis,
                          seconds=dt, frames_per_second=T / dt if dt > 0 else float("inf"))
