"""``swarmcap ik``: inverse kinematics of a marker trial → ``poses.csv`` and ``ik.json``."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    """Add the top-level ``ik`` command to ``app``."""

    @app.command("ik")
    def ik(
        markers: Path = typer.Argument(..., help="Marker trial (.c3d or .trc: skin "
                                     "markers, or triangulated keypoints as Pose2Sim writes "
                                     "them), or a skeleton motion (.bvh)."),
        out: Path = typer.Option(..., "--out", help="Output folder (poses.csv, ik.json; new or "
                                 "empty, see --force)."),
        force: bool = typer.Option(False, "--force", help="Replace an existing IK folder."),
        static: Path | None = typer.Option(None, "--static",
                                           help="Static trial of the same subject."),
        height: float | None = typer.Option(None, "--height", help="Subject stature [m], "
                                            "0.5..2.5 (default: from the markers)."),
        up_axis: str | None = typer.Option(None, "--up-axis",
                                           help="C3D lab up axis x|y|z (default: from file)."),
    ) -> None:
        """Fit the 26-DOF body (plus ankle/wrist flexion) to recorded markers, triangulated
        keypoints or a BVH skeleton's joints."""
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TaskID, TextColumn, TimeElapsedColumn

        from swarmcap.errors import InputError
        from swarmcap.ik import fit_markers, write_ik_outputs
        from swarmcap.io.bvh import read_bvh, retarget_bvh
        from swarmcap.io.frames import check_range
        from swarmcap.io.markers import read_markers
        from swarmcap.io.outdir import check_apart, check_writable, staged_folder

        if up_axis is not None and up_axis.lower() not in ("x", "y", "z"):
            raise InputError(f"--up-axis must be x, y or z, got {up_axis!r}")
        if height is not None:
            check_range("--height", height, 0.5, 2.5)
        check_apart(out, [markers, static])
        check_writable(out, folder=True, what="--out")
        is_bvh = markers.suffix.lower() == ".bvh"
        if is_bvh and static is not None:
            raise InputError(f"--static {static}: a BVH motion carries its own skeleton; "
                             "--static is for marker trials (.c3d/.trc)")
        c3d_up = up_axis.lower() if up_axis and markers.suffix.lower() == ".c3d" else None
        bvh = read_bvh(markers) if is_bvh else None
        data = None if is_bvh else read_markers(markers, up_axis=c3d_up)
        st = read_markers(static) if static is not None else None
        console = Console(stderr=True)
        with staged_folder(out, force=force, kind="IK folder") as folder:
            with Progress(TextColumn("{task.description}"), BarColumn(),
                          TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                          console=console, transient=False) as bar:
                tasks: dict[str, TaskID] = {}

                def progress(stage: str, done: int, total: int) -> None:
                    if stage not in tasks:
                        tasks[stage] = bar.add_task(stage, total=total)
                    bar.update(tasks[stage], completed=done)

                if bvh is not None:
                    res = retarget_bvh(bvh, height=height, progress=progress)
                else:
                    assert data is not None
                    res = fit_markers(data, static=st, height=height, progress=progress)
            write_ik_outputs(res, folder)
        p_csv, p_json = out / "poses.csv", out / "ik.json"
        rep = res.report
        console.print(f"IK RMS {rep['rms_mm']} mm over {res.valid.sum()}/{len(res.valid)} "
                      f"valid frames; wrote {p_csv} and {p_json}")
