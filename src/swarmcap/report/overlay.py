"""Overlays of the fitted cuboid model on every camera view (like the paper's Fig. 2)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, cuboid_corners
from swarmcap.body.shape import CUBOID_EDGES
from swarmcap.body.skeleton import SEGMENTS
from swarmcap.camera import Rig
from swarmcap.paths import inside

# BGR colours: left side cyan-ish, right side yellow-ish, trunk magenta (PARSEC/paper style)
_COLOURS = {
    "pelvis": (200, 60, 200), "torso": (200, 60, 200), "head": (200, 60, 200),
    "upper_arm_l": (230, 200, 40), "forearm_l": (230, 200, 40),
    "thigh_l": (230, 200, 40), "shin_l": (230, 200, 40),
    "upper_arm_r": (40, 210, 240), "forearm_r": (40, 210, 240),
    "thigh_r": (40, 210, 240), "shin_r": (40, 210, 240),
}


def draw_model(image: NDArray[np.uint8], corners_px: NDArray[np.float64],
               thickness: int = 2, colour: tuple[int, int, int] | None = None) -> NDArray[np.uint8]:
    """Draw the 12 edges of each projected cuboid on a copy of ``image``.

    Parameters
    ----------
    image : ndarray, shape (H, W, 3) uint8 BGR
    corners_px : ndarray, shape (11, 8, 2)
        Projected cuboid corners [px]; NaN corners (behind the camera) are skipped.
    """
    out = image.copy()
    for s, name in enumerate(SEGMENTS):
        col = colour or _COLOURS[name]
        for a, b in CUBOID_EDGES:
            p, q = corners_px[s, a], corners_px[s, b]
            if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
                continue
            if np.max(np.abs(np.concatenate([p, q]))) > 1e5:
                continue
            cv2.line(out, (int(round(p[0] * 4)), int(round(p[1] * 4))),
                     (int(round(q[0] * 4)), int(round(q[1] * 4))), col, thickness,
                     cv2.LINE_AA, shift=2)
    return out


def _crop_box(px: NDArray[np.float64], w: int, h: int, aspect: float,
              margin: float = 0.25) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) around finite pixels ``(N, 2)`` with a margin, of the tile's aspect."""
    px = px[np.all(np.isfinite(px), axis=1)]
    px = px[(px[:, 0] > -w) & (px[:, 0] < 2 * w) & (px[:, 1] > -h) & (px[:, 1] < 2 * h)]
    if len(px) < 2:
        return None
    (x0, y0), (x1, y1) = px.min(axis=0), px.max(axis=0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    bh = max(y1 - y0, (x1 - x0) / aspect) * (1 + 2 * margin)
    bh = min(max(bh, 64.0), float(h))
    bw = min(bh * aspect, float(w))
    bh = bw / aspect
    xa = int(round(min(max(cx - bw / 2, 0), w - bw)))
    ya = int(round(min(max(cy - bh / 2, 0), h - bh)))
    return xa, ya, xa + int(round(bw)), ya + int(round(bh))


def overlay_views(images: Sequence[NDArray[np.uint8]], rig: Rig, shape: BodyShape,
                  pose: NDArray[np.float64], truth_pose: NDArray[np.float64] | None = None,
                  tile_width: int = 480, label: str = "", crop: bool = True) -> NDArray[np.uint8]:
    """A mosaic (2 columns) of every view with the model at ``pose`` drawn on it.

    ``truth_pose``, when given, is drawn thin in white underneath.  With ``crop`` each view is
    cut to the region around the projected model (so the fit can be seen), keeping the image's
    aspect ratio; otherwise whole views are shown.
    """
    C = cuboid_corners(pose[None], shape)[0]
    Ct = cuboid_corners(truth_pose[None], shape)[0] if truth_pose is not None else None
    tiles = []
    for cam, img in zip(rig, images, strict=True):
        if img.ndim == 2:
            img = np.asarray(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
        if Ct is not None:
            img = draw_model(img, cam.project(Ct), thickness=1, colour=(255, 255, 255))
        proj = cam.project(C)
        img = draw_model(img, proj, thickness=2)
        if crop:
            box = _crop_box(proj.reshape(-1, 2), img.shape[1], img.shape[0],
                            img.shape[1] / img.shape[0])
            if box is not None:
                x0, y0, x1, y1 = box
                img = np.ascontiguousarray(img[y0:y1, x0:x1])
        s = tile_width / img.shape[1]
        tile = cv2.resize(img, (tile_width, int(round(img.shape[0] * s))),
                          interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
        cv2.putText(tile, cam.name + (f"  {label}" if label else ""), (8, 22),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
        tiles.append(tile)
    h = max(t.shape[0] for t in tiles)
    tiles = [np.pad(t, ((0, h - t.shape[0]), (0, 0), (0, 0))) for t in tiles]
    if len(tiles) % 2:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.concatenate(tiles[i:i + 2], axis=1) for i in range(0, len(tiles), 2)]
    return np.concatenate(rows, axis=0)


def write_overlays(capture: Any, frames: Sequence[int], poses: NDArray[np.float64],
                   out_dir: Path, every: int = 1, videos: bool = False,
                   progress: Callable[[int, int], None] | None = None) -> list[Path]:
    """Overlays of tracked poses on the footage.

    Writes ``out_dir/NNNNNN.png`` (the :func:`overlay_views` mosaic) for every ``every``-th
    frame, and with ``videos`` one ``out_dir/<cam>.mp4`` per camera of every frame (whole
    view, model drawn, at the capture's frame rate).  Frames with a NaN pose show the footage
    alone.  Unreadable frames are skipped.

    Returns
    -------
    list of Path
        The files written.
    """
    from swarmcap.io.calibration import atomic_write_bytes
    from swarmcap.io.images import VideoWriter

    out = Path(out_dir)
    rig, shape = capture.rig, capture.shape
    truth = capture.truth_poses() if hasattr(capture, "truth_poses") else None
    writers = ([VideoWriter(inside(out, f"{cam.name}.mp4", what="camera"),
                            float(capture.info.fps), cam.size)
                for cam in rig] if videos else [])
    written: list[Path] = []
    try:
        for k, t in enumerate(frames):
            mosaic_due = every > 0 and k % every == 0
            if not (mosaic_due or videos):
                continue
            imgs = []
            for c, cam in enumerate(rig):
                try:
                    imgs.append(capture.frame(c, int(t)))
                except Exception:  # noqa: BLE001 - an unreadable frame shows black
                    imgs.append(np.zeros((cam.height, cam.width, 3), np.uint8))
            pose = poses[k]
            ok = bool(np.all(np.isfinite(pose)))
            if mosaic_due and ok:
                tp = truth[t] if truth is not None and t < len(truth) else None
                mosaic = overlay_views(imgs, rig, shape, pose, tp, label=f"#{t}")
                okk, enc = cv2.imencode(".png", mosaic)
                if okk:
                    p = out / f"{int(t):06d}.png"
                    atomic_write_bytes(p, enc.tobytes())
                    written.append(p)
            if videos:
                C = cuboid_corners(pose[None], shape)[0] if ok else None
                for c, cam in enumerate(rig):
                    img = imgs[c] if C is None else draw_model(imgs[c], cam.project(C))
                    cv2.putText(img, f"{cam.name} #{t}", (8, 24), cv2.FONT_HERSHEY_SIMPLEX,
                                0.7, (255, 255, 255), 2, cv2.LINE_AA)
                    writers[c].write(img)
            if progress is not None:
                progress(k + 1, len(frames))
    except BaseException:
        for w in writers:
            w.abort()
        raise
    for w in writers:
        w.close()
        written.append(w.path)
    return written
