"""``swarmcap cues CAPTURE``: compute and write the image cues of a capture.

Writes ``DIR/<cam>/{foreground,skin,parts,edges}/NNNNNN.png`` (foreground and skin 0/255,
parts the label values 0..3, edges the uint8 distance map), ``DIR/<cam>/preview.png``
(image, mask, parts in colour and distance map side by side, of the first frame written)
and ``DIR/timing.json`` (mean milliseconds per camera and stage, per frame in total and for
the multi-view floor-shadow check).
"""

from __future__ import annotations

import json
import platform
import warnings
from pathlib import Path

import numpy as np
import typer

from swarmcap.errors import InputError
from swarmcap.io.frames import parse_range, resolve_range
from swarmcap.paths import inside


def preview(image: np.ndarray, fg: np.ndarray, parts: np.ndarray,
            dist: np.ndarray, max_width: int = 1600) -> np.ndarray:
    """Side-by-side BGR preview: image, mask over the image, parts in colour, distance map."""
    import cv2

    from swarmcap.cues import PART_COLOURS
    from swarmcap.cues.background import as_bgr

    img = as_bgr(image)
    over = img.copy()
    over[~fg] = (over[~fg] * 0.3).astype(np.uint8)
    col = PART_COLOURS[parts]
    d = cv2.applyColorMap(255 - dist, cv2.COLORMAP_INFERNO)
    tile = np.hstack([img, over, col, d])
    if tile.shape[1] > max_width:
        s = max_width / tile.shape[1]
        tile = cv2.resize(tile, None, fx=s, fy=s, interpolation=cv2.INTER_AREA)
    return tile


def _png(path: Path, img: np.ndarray) -> None:
    import cv2

    from swarmcap.io.calibration import atomic_write_bytes

    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise OSError(f"cannot encode {path}")
    atomic_write_bytes(path, buf.tobytes())


def cues_command(
    capture: Path = typer.Argument(..., help="Capture folder."),
    frames: str = typer.Option(None, "--frames", help="Frames A:B (B exclusive), default all."),
    method: str = typer.Option("plate", "--method",
                               help="Background model: plate|median|mog2|knn (plate falls back "
                                    "to median where a camera has no clean plate)."),
    out: Path = typer.Option(None, "--out", help="Output folder (default CAPTURE/cues; new "
                             "or empty, see --force)."),
    force: bool = typer.Option(False, "--force", help="Replace an existing cue folder (the "
                               "old one is kept until the new one is complete)."),
    grabcut: bool = typer.Option(False, "--grabcut/--no-grabcut",
                                 help="Graph-cut refinement of the foreground (slow)."),
    poses: Path = typer.Option(None, "--poses", help="A run's poses.csv: per-frame pose prior "
                               "(blob selection, leg split; needed by --method prior). Default: "
                               "the capture's initial pose for frame 0 only."),
    calibration: Path = typer.Option(None, "--calibration", help="Calibration file to use "
                                     "(when the folder has several, or none of its own)."),
    threads: int = typer.Option(2, "--threads", min=1, max=256,
                                help="Cameras processed concurrently."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Progress bar."),
) -> None:
    """Foreground, skin, part labels and edge distance maps of every camera and frame."""
    from dataclasses import replace

    from rich.progress import Progress

    from swarmcap.cues import METHODS, CueConfig, CueExtractor, CueWarning
    from swarmcap.io.capture import open_capture
    from swarmcap.io.outdir import check_apart, check_writable, staged_folder

    if method not in METHODS:
        raise InputError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    out = Path(out) if out is not None else Path(capture) / "cues"
    check_apart(out, [capture, calibration, poses])
    check_writable(out, folder=True, what="--out")
    cap = open_capture(capture, calibration)
    cfg = CueConfig()
    cfg = replace(cfg, fg=replace(cfg.fg, method=method, grabcut=grabcut))
    rng = resolve_range(*parse_range(frames), int(cap.n_frames), f"capture {capture}")
    prior_poses: dict[int, np.ndarray] = {}
    if poses is not None:
        from swarmcap.io.poses import read_poses_csv

        pf, pp, _, _ = read_poses_csv(poses)
        prior_poses = {int(f): p for f, p in zip(pf, pp, strict=True) if np.all(np.isfinite(p))}
    elif cap.initial_pose is not None:
        prior_poses = {0: np.asarray(cap.initial_pose, np.float64)}
    n_warn = 0
    with staged_folder(out, force=force, kind="cue folder") as stage, \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CueWarning)
        ext = CueExtractor.from_capture(cap, cfg)
        ext.threads = max(1, threads)
        names = ext.names
        first: dict[int, bool] = {}
        with Progress(disable=not progress, transient=True) as bar:
            task = bar.add_task("cues", total=len(rng))
            for i in rng:
                c_images = ext.read_images(cap, i)
                cues = ext(i, c_images, prior_poses.get(i))
                for c, name in enumerate(names):
                    w, h = (int(v) for v in cues.sizes[c])
                    fg = cues.fg[c, :h, :w]
                    parts = cues.parts[c, :h, :w]
                    dist = cues.edge_dist[c, :h, :w]
                    skin = cues.skin[c, :h, :w] if cues.skin is not None else fg & False
                    base = inside(stage, name, what="camera")
                    _png(base / "foreground" / f"{i:06d}.png", fg.astype(np.uint8) * 255)
                    _png(base / "skin" / f"{i:06d}.png", skin.astype(np.uint8) * 255)
                    _png(base / "parts" / f"{i:06d}.png", parts)
                    _png(base / "edges" / f"{i:06d}.png", dist)
                    img = c_images[c]
                    if c not in first and img is not None and cues.valid[c]:
                        first[c] = True
                        _png(base / "preview.png", preview(img, fg, parts, dist))
                bar.advance(task)
        for wm in caught:
            n_warn += 1
            typer.echo(f"warning: {wm.message}", err=True)
        summ = ext.timing_summary()
        timing = {"ms_per_camera": {k: v for k, v in summ.items()
                                    if k not in ("total", "floor")},
                  "ms_per_frame": summ.get("total", float("nan")),
                  "floor_check_ms_per_frame": summ.get("floor", 0.0),
                  "frames": [rng.start, rng.stop], "cameras": names, "method": method,
                  "threads": ext.threads, "warnings": n_warn, "machine": platform.processor()
                  or platform.machine(), "cache_key": ext.key()}
        from swarmcap.io.calibration import atomic_write_bytes

        atomic_write_bytes(stage / "timing.json", json.dumps(timing, indent=1).encode())
    typer.echo(f"wrote cues of {len(rng)} frames × {len(names)} cameras to {out} "
               f"({timing['ms_per_frame']:.1f} ms/frame, {n_warn} warnings)")


def register(app: typer.Typer) -> None:
    """Add the top-level ``cues`` command to ``app``."""
    app.command("cues")(cues_command)
