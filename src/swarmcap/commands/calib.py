"""``swarmcap calib show|convert``: inspect and convert calibration files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import typer

from swarmcap.camera import CalibrationError, Rig

app = typer.Typer(help="Inspect and convert calibration files.", no_args_is_help=True)

_FORMATS_HELP = ("Calibration file or folder: Calib.toml, EasyMocap intri.yml/extri.yml (or their "
                 "folder), Qualisys .qca.txt, Bouguet .cal (or a folder of them, e.g. PARSEC "
                 "CALIB/).")


def _parse_size(size: str | None) -> tuple[int, int] | None:
    if size is None:
        return None
    parts = size.lower().replace("×", "x").split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError as exc:
        raise CalibrationError(
            f"--size: expected WIDTHxHEIGHT (e.g. 640x480), got {size!r}") from exc
    if w <= 0 or h <= 0:
        raise CalibrationError(f"--size: expected positive WIDTHxHEIGHT, got {size!r}")
    return w, h


def _load(path: Path, size: str | None, qca_distortion: str, units: str) -> Rig:
    from swarmcap.io.calibration import load_rig

    if qca_distortion not in ("raw", "div64"):
        raise CalibrationError(f"--qca-distortion: expected raw or div64, got {qca_distortion!r}")
    if units not in ("auto", "m", "mm"):
        raise CalibrationError(f"--units: expected auto, m or mm, got {units!r}")
    return load_rig(path, size=_parse_size(size), qca_distortion=qca_distortion, units=units)


_SIZE_OPT = typer.Option(None, "--size", metavar="WxH",
                         help="Image size for formats without one (.cal: default 640x480; "
                              "EasyMocap without W_/H_: default 2*c+1).")
_QCA_OPT = typer.Option("raw", "--qca-distortion",
                        help="Qualisys distortion: raw (default, matches a checkerboard "
                             "calibration) or div64 (Pose2Sim's reading).")
_UNITS_OPT = typer.Option("auto", "--units",
                          help="Translation unit of toml/EasyMocap files: auto, m or mm.")


def default_png_path(path: Path) -> Path:
    """Where ``calib show`` writes its plot without ``--png``: ``./<input stem>_rig.png``.

    The current directory, never next to the input: calibration files often sit in shared,
    read-only or version-controlled data folders.  For a folder input the stem is the folder's
    name (``CALIB_rig.png``); ``Calib.qca.txt`` gives ``Calib_rig.png``.
    """
    stem = path.name.split(".")[0] if path.is_file() else path.resolve().name
    return Path.cwd() / f"{stem or 'calibration'}_rig.png"


def plot_rig_top(rig: Rig, out: Path, title: str = "") -> None:
    """PNG of the rig seen from above: the world X-Y plane (Z up), metres.

    Each camera is a dot at its centre with its name and an arrow along its optical axis
    projected on the floor (arrow length ∝ the horizontal part of the axis, so a camera looking
    straight down gets a short arrow); the world origin is drawn with its X (red) and Y (green)
    axes.  Written atomically.
    """
    import io

    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    from swarmcap.io.calibration import atomic_write_bytes

    centres = rig.centers
    span = float(np.ptp(np.vstack([centres[:, :2], np.zeros((1, 2))]), axis=0).max()) or 1.0
    arrow = 0.18 * span
    fig = Figure(figsize=(7, 7), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot([0, 0.1 * span], [0, 0], color="tab:red", lw=2)
    ax.plot([0, 0], [0, 0.1 * span], color="tab:green", lw=2)
    ax.plot([0], [0], "k+", ms=12, mew=2)
    ax.annotate("origin", (0, 0), textcoords="offset points", xytext=(6, -14), fontsize=9)
    for cam, c in zip(rig, centres, strict=True):
        d = cam.optical_axis
        ax.plot(c[0], c[1], "o", color="tab:blue", ms=8)
        ax.annotate("", xy=(c[0] + arrow * d[0], c[1] + arrow * d[1]), xytext=(c[0], c[1]),
                    arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 1.8})
        back = -d[:2] / (float(np.linalg.norm(d[:2])) or 1.0)  # label behind the camera
        ax.annotate(f"{cam.name}\nz={c[2]:.2f} m", (c[0], c[1]), textcoords="offset points",
                    xytext=(30 * back[0], 22 * back[1]), fontsize=9, ha="center", va="center")
    lo = np.minimum(centres[:, :2].min(axis=0), 0) - 0.25 * span
    hi = np.maximum(centres[:, :2].max(axis=0), 0) + 0.25 * span
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("world X [m]")
    ax.set_ylabel("world Y [m]")
    ax.set_title(title or f"{len(rig)} cameras, top view (Z up)", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight", metadata={"Software": PNG_SOFTWARE})
    atomic_write_bytes(out, buf.getvalue())


PNG_SOFTWARE = "swarmcap calib show"
"""The PNG ``Software`` text of the rig plot: an existing file with it may be replaced."""


def is_rig_plot(path: Path) -> bool:
    """Whether ``path`` is a rig plot an earlier ``calib show`` wrote (a PNG whose text chunks,
    before the image data, name :data:`PNG_SOFTWARE`)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(64 * 1024)
    except OSError:
        return False
    end = head.find(b"IDAT")
    return head.startswith(b"\x89PNG\r\n\x1a\n") and PNG_SOFTWARE.encode() in head[:end]


def _inputs(path: Path) -> list[Path]:
    """The files a calibration is read from (a folder's files, an EasyMocap pair)."""
    if path.is_dir():
        return [p for p in path.rglob("*") if p.is_file()]
    if path.name.lower() in ("intri.yml", "extri.yml", "intri.yaml", "extri.yaml"):
        return [path.with_name("intri.yml"), path.with_name("extri.yml")]
    return [path]


@app.command("show")
def show(
    path: Path = typer.Argument(..., help=_FORMATS_HELP),
    png: Path | None = typer.Option(
        None, "--png", metavar="OUT.png",
        help="Top-view plot of the rig (X-Y plane, Z up). Default: ./<input stem>_rig.png "
             "in the current directory (never next to the input, which may be shared data)."),
    no_png: bool = typer.Option(False, "--no-png", help="Only print the table."),
    size: str | None = _SIZE_OPT,
    qca_distortion: str = _QCA_OPT,
    units: str = _UNITS_OPT,
    force: bool = typer.Option(False, help="Replace an existing --png file that is not an "
                               "earlier rig plot (never the calibration itself)."),
) -> None:
    """Print a table of the rig's cameras and write a top-view PNG of the rig."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from swarmcap.io.outdir import check_new_file

    out = None if no_png else (png if png is not None else default_png_path(path))
    if out is not None:
        check_new_file(out, what="--png", force=force, inputs=_inputs(path),
                       ours=is_rig_plot(out))
    rig = _load(path, size, qca_distortion, units)
    centroid = rig.centers.mean(axis=0)
    table = Table(title=escape(f"{path} — {len(rig)} cameras (world Z up, m)"))
    for col in ("camera", "size [px]", "fx, fy [px]", "centre x, y, z [m]", "to centroid [m]"):
        table.add_column(escape(col))
    for c in rig:
        ctr = c.center
        table.add_row(escape(c.name), f"{c.width}×{c.height}",
                      f"{c.K[0, 0]:.1f}, {c.K[1, 1]:.1f}",
                      "(" + ", ".join(f"{v:.3f}" for v in ctr) + ")",
                      f"{float(np.linalg.norm(ctr - centroid)):.3f}")
    console = Console()
    console.print(table)
    if out is not None:
        plot_rig_top(rig, out, title=f"{path.name}: {len(rig)} cameras, top view (Z up)")
        console.print(escape(f"wrote {out}"))


def _output_kind(dst: Path) -> str:
    name = dst.name.lower()
    if name.endswith(".toml"):
        return "toml"
    if name in ("intri.yml", "extri.yml", "intri.yaml", "extri.yaml"):
        return "easymocap-file"
    if dst.is_dir() or dst.suffix == "":
        return "easymocap-dir"
    raise CalibrationError(f"{dst}: unknown output format (use a .toml file, or a folder or "
                           "intri.yml/extri.yml path for EasyMocap)")


@app.command("convert")
def convert(
    src: Path = typer.Argument(..., help=_FORMATS_HELP),
    dst: Path = typer.Argument(..., help="Output: NAME.toml (Pose2Sim Calib.toml), or a folder "
                               "or .../intri.yml (EasyMocap intri.yml + extri.yml)."),
    size: str | None = _SIZE_OPT,
    qca_distortion: str = _QCA_OPT,
    units: str = _UNITS_OPT,
    force: bool = typer.Option(False, help="Replace an existing output file (never the "
                               "input)."),
) -> None:
    """Convert a calibration to Pose2Sim Calib.toml or EasyMocap intri/extri.yml (metres)."""
    from swarmcap.io.calib_formats import write_easymocap
    from swarmcap.io.calibration import write_toml
    from swarmcap.io.outdir import check_new_file, check_writable

    kind = _output_kind(dst)
    check_writable(dst, folder=kind == "easymocap-dir", what="output")
    folder = dst.parent if kind == "easymocap-file" else dst
    targets = [dst] if kind == "toml" else [folder / "intri.yml", folder / "extri.yml"]
    for t in targets:
        check_new_file(t, what="output", force=force, inputs=_inputs(src))
    rig = _load(src, size, qca_distortion, units)
    written: Any
    if kind == "toml":
        write_toml(rig, dst)
        written = dst
    else:
        written = " and ".join(str(p) for p in write_easymocap(rig, folder))
    typer.echo(f"wrote {written} ({len(rig)} cameras)")
