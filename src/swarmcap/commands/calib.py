"""``swarmcap calib show|convert``: inspect and convert calibration files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

app = typer.Typer(help="Inspect and convert calibration files.", no_args_is_help=True)


@app.command("show")
def show(path: Path = typer.Argument(..., help="Calibration file (any supported format).")) -> None:
    """Print a table of the rig's cameras."""
    from rich.console import Console
    from rich.table import Table

    from swarmcap.io.calibration import load_rig

    rig = load_rig(path)
    centroid = rig.centers.mean(axis=0)
    table = Table(title=f"{path} — {len(rig)} cameras")
    for col in ("camera", "size", "fx, fy [px]", "centre [m]", "to centroid [m]"):
        table.add_column(col)
    for c in rig:
        ctr = c.center
        table.add_row(c.name, f"{c.width}×{c.height}", f"{c.K[0, 0]:.1f}, {c.K[1, 1]:.1f}",
                      "(" + ", ".join(f"{v:.3f}" for v in ctr) + ")",
                      f"{float(np.linalg.norm(ctr - centroid)):.3f}")
    Console().print(table)


@app.command("convert")
def convert(src: Path = typer.Argument(..., help="Input calibration file."),
            dst: Path = typer.Argument(..., help="Output file (.toml).")) -> None:
    """Convert a calibration file to Pose2Sim Calib.toml."""
    from swarmcap.io.calibration import load_rig, write_toml

    write_toml(load_rig(src), dst)
    typer.echo(f"wrote {dst}")
