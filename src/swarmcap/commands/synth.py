"""``swarmcap synth``: make a synthetic capture with exact ground truth."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from swarmcap.errors import InputError
from swarmcap.io.frames import check_range

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray


def register(app: typer.Typer) -> None:
    """Add the ``synth`` command to the top-level app."""
    app.command("synth")(synth)


def synth(
    motion: str = typer.Option("gait", "--motion", help="'gait' (procedural walking), an exercise "
                               "(squat, jump, arms, turn: on the spot) or a "
                               "motion file: .bvh, .c3d or .trc (markers, solved by IK)."),
    rig: str = typer.Option("paper", "--rig", help="'paper' (4 lab cameras), 'ring-N' or a "
                            "calibration file."),
    frames: int = typer.Option(48, "--frames", min=1, max=100_000, help="Number of frames."),
    fps: float = typer.Option(24.0, "--fps", help="Frame rate [Hz] (the paper's cameras: 24)."),
    seed: int = typer.Option(0, "--seed", min=0, help="Random seed, >= 0 (appearance, scene, "
                             "noise, gait)."),
    size: str = typer.Option("", "--size", help="Image size WxH, e.g. 960x540 (default: "
                             "960x540, or the calibration file's own)."),
    out: Path = typer.Option(..., "--out", help="Capture folder to write."),
    shadows: bool = typer.Option(True, "--shadows/--no-shadows", help="Cast the body's shadow."),
    noise: float = typer.Option(2.0, "--noise", help="Sensor noise sigma [grey levels]."),
    blur: float = typer.Option(0.6, "--blur", help="Optical blur sigma [px]."),
    video: bool = typer.Option(False, "--video", help="Write videos/<cam>.mp4 (lossy mp4v) "
                               "instead of lossless images/<cam>/NNNNNN.png."),
    height: float = typer.Option(0.0, "--height", help="Subject stature [m] (gait default "
                                 "1.75; motion files: their own unless given)."),
    start: float = typer.Option(0.0, "--start", help="Motion files: seconds into the file to "
                                "start from."),
    speed: float = typer.Option(1.3, "--speed", help="Gait walking speed [m/s]."),
    turn: float = typer.Option(0.0, "--turn", help="Gait total heading change [deg]."),
    backgrounds: str = typer.Option("none", "--backgrounds", help="Folder of background photos "
                                    "to composite, or 'none' for the procedural room."),
    occluders: int = typer.Option(0, "--occluders", min=0, help="Static boxes (clutter), at "
                                  "most 50, placed around the capture area that can hide the "
                                  "body; they are in the clean plates too."),
    force: bool = typer.Option(False, "--force", help="Replace an existing capture in --out "
                               "(the old one is kept until the new one is complete)."),
    threads: int = typer.Option(2, "--threads", min=1, max=256, help="PNG writer threads."),
    png_level: int = typer.Option(1, "--png-level", min=0, max=9,
                                  help="PNG compression of the footage: 1 (default) is "
                                       "small; 0 stores it uncompressed (1.5 MB per 960×540 "
                                       "image) and decodes about 4× faster (3.6 vs 15 ms)."),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
) -> None:
    """Render a motion into calibrated views and write a capture folder with ground truth
    (truth/poses.csv, markers.trc/.c3d, masks, parts, shadow, visibility)."""
    import numpy as np
    from rich.console import Console

    from swarmcap.io.outdir import check_apart, check_writable, staged_folder
    from swarmcap.synth.background import check_photos
    from swarmcap.synth.capture_writer import in_view, random_occluders, write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import check_render_size, parse_size, rig_from_spec

    console = Console(stderr=True)
    check_range("--fps", fps, 1.0, 1000.0)
    check_range("--noise", noise, 0.0, 100.0)
    check_range("--blur", blur, 0.0, 20.0)
    check_range("--speed", speed, 0.0, 10.0)
    check_range("--start", start, 0.0, 1e6)
    check_range("--turn", turn, -3600.0, 3600.0)
    if height != 0.0:
        check_range("--height", height, 0.5, 2.5)
    check_apart(out, [Path(p) for p in (motion, rig, backgrounds) if p and Path(p).exists()])
    check_writable(out, folder=True, what="--out")
    wh = parse_size(size) if size else None
    the_rig = rig_from_spec(rig, wh)
    check_render_size(the_rig, "--size" if wh is not None else f"--rig {rig}")
    boxes = random_occluders(occluders, np.random.default_rng([seed, 7])) if occluders else ()
    bg_dir: Path | None = None
    if backgrounds.strip().lower() not in ("", "none"):
        bg_dir = Path(backgrounds)
        if not bg_dir.is_dir():
            raise InputError(f"--backgrounds {backgrounds!r}: not a folder")
        check_photos(bg_dir)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mot = build_motion(motion, frames, fps, height=height if height > 0 else None,
                           speed=speed, turn=turn, seed=seed, start=start)
        if start > 0:
            mot = dataclasses.replace(mot, source=f"{mot.source} from {start:g} s")
    for w in caught:
        console.print(f"[yellow]warning:[/yellow] {w.message}")
    # early warning: where the person leaves the view (also recorded in truth/visibility.csv)
    vis = np.array([in_view(the_rig, mot, None, i) for i in range(mot.n_frames)])
    for ci, name in enumerate(the_rig.names):
        bad = np.flatnonzero(~vis[:, ci])
        if bad.size:
            console.print(f"[yellow]warning:[/yellow] camera {name!r}: the person is not fully "
                          f"in view in {bad.size} of {mot.n_frames} frames "
                          f"({_ranges(bad)}); see truth/visibility.csv")
    settings = RenderSettings(shadows=shadows, noise_sigma=noise, blur_sigma=blur,
                              occluders=boxes)
    from swarmcap.progress import progress_bar

    with staged_folder(out, force=force, kind="capture folder") as stage, \
            progress_bar("synth", console=console, disable=not progress) as bar:
        task = bar.add_task("", total=mot.n_frames)

        def tick(done: int, total: int) -> None:
            bar.update(task, completed=done)

        summary = write_capture(stage, mot, the_rig, seed=seed, settings=settings,
                                backgrounds_dir=bg_dir, video=video, requested_frames=frames,
                                overwrite=True, threads=threads, progress=tick,
                                png_level=png_level)
    console.print(f"wrote {out}: {summary.n_frames} frames × {len(summary.cameras)} "
                  f"cameras in {summary.seconds:.1f} s ({summary.frames_per_second:.1f} frames/s)")


def _ranges(idx: Sequence[int] | NDArray[np.integer]) -> str:
    """'3-7, 12' style text of sorted frame indices (at most six runs)."""
    from swarmcap.io.frames import ranges_text

    return ranges_text([int(v) for v in idx], most=6)
