"""Marker trajectory files: TRC (OpenSim / Pose2Sim) and C3D (via ezc3d).

Frames and units
----------------
Inside swarmcap every marker array is ``(T, M, 3)`` in the world frame: metres, right-handed,
**Z up**, NaN where a marker is missing.  Conversions happen only here:

- TRC files are Y-up (OpenSim, Pose2Sim).  Reading maps the file's ``(X, Y, Z)`` to the world's
  ``(Y, Z, X)``, i.e. world = ``(Z, X, Y)`` of the file — a cyclic permutation, so a proper
  rotation (det +1) and no mirror.  Writing is the inverse: file ``(X, Y, Z)`` = world
  ``(Y, Z, X)``, metres, as Pose2Sim writes them.  ``Units`` mm or m (also cm) is honoured.
- C3D files keep their lab frame, which is Z-up for most systems; ``POINT:UNITS`` (mm, cm, m)
  is honoured.  The up axis can be given (``up_axis="y"``) or is read from ``POINT:Y_SCREEN``
  (the axis that points up on the lab's screen; only its letter is used, e.g. ``+Y``/``-Y``
  → Y up as in BTS files).  When the file says nothing, Z up is assumed.  A Y-up file is
  turned into Z-up by the same cyclic permutation as TRC (world = ``(Z, X, Y)``); an X-up file
  by world = ``(Y, Z, X)``.
- A C3D sample is missing (NaN) when its residual is negative, or when its coordinates are all
  exactly zero while its residual is not positive (writers that flag gaps that way).
"""

from __future__ import annotations

import io
import math
import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes

FloatArray = NDArray[np.float64]

_UNIT_SCALE = {"mm": 1e-3, "millimeters": 1e-3, "millimetres": 1e-3, "cm": 1e-2, "m": 1.0,
               "meters": 1.0, "metres": 1.0}

# Plug-in Gait model outputs stored as POINTs that are not markers: segment origin / anterior /
# lateral / proximal points ("bones", e.g. PELO, LFEA, RTOP).
_PIG_BONE = re.compile(r"^(PEL|HED|TRX|CSP|SAC|[LR](FE|TI|FO|TO|HU|RA|HN|CL))[OALP]$")
_NON_MARKER_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "REACTIONS", "SCALARS",
                      "MODELED_MARKERS")


@dataclass(frozen=True)
class MarkerData:
    """Marker trajectories.

    Attributes
    ----------
    names : tuple of str
        M marker names, as in the file.
    xyz : ndarray, shape (T, M, 3)
        Positions in the world frame (Z up) [m]; NaN where missing.
    fps : float
        Frame rate [Hz].
    source : str
        File the data came from (for messages).
    first_frame : int
        Number of the first frame in the file (TRC ``Frame#``, C3D header first frame).
    """

    names: tuple[str, ...]
    xyz: FloatArray
    fps: float
    source: str = ""
    first_frame: int = 1

    def __post_init__(self) -> None:
        xyz = np.asarray(self.xyz, dtype=np.float64)
        names = tuple(str(n) for n in self.names)
        if xyz.ndim != 3 or xyz.shape[2] != 3 or xyz.shape[1] != len(names):
            raise ValueError(f"MarkerData.xyz must be (T, {len(names)}, 3), got {xyz.shape}")
        if not (math.isfinite(float(self.fps)) and float(self.fps) > 0):
            raise ValueError(f"MarkerData.fps must be positive, got {self.fps}")
        xyz = xyz.copy()
        xyz.setflags(write=False)
        object.__setattr__(self, "xyz", xyz)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "fps", float(self.fps))

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.xyz.shape[0])

    @property
    def time(self) -> FloatArray:
        """Time of every frame, ``(T,)`` [s], zero at the first frame."""
        return np.arange(self.n_frames) / self.fps

    def index(self, name: str) -> int:
        """Column of marker ``name`` (exact match)."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"{self.source or 'markers'}: no marker {name!r}") from None

    def subset(self, names: Sequence[str]) -> MarkerData:
        """The same data restricted to ``names`` (in that order)."""
        idx = [self.index(n) for n in names]
        return MarkerData(tuple(names), self.xyz[:, idx], self.fps, self.source,
                          self.first_frame)


def _check_xyz(names: Sequence[str], xyz: FloatArray) -> FloatArray:
    arr = np.asarray(xyz, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[1] != len(names):
        raise ValueError(f"xyz must be (T, M={len(names)}, 3) [m], got {arr.shape}")
    return arr


# ----------------------------------------------------------------------------------------- TRC
def _y_up_to_world(v: FloatArray) -> FloatArray:
    """File (X, Y, Z) with Y up → world (Z, X, Y): proper rotation."""
    return v[..., [2, 0, 1]]


def _world_to_y_up(v: FloatArray) -> FloatArray:
    """World (X, Y, Z) → file (Y, Z, X) (inverse of :func:`_y_up_to_world`)."""
    return v[..., [1, 2, 0]]


def read_trc(path: str | os.PathLike[str]) -> MarkerData:
    """Read an OpenSim / Pose2Sim TRC file.

    Parameters
    ----------
    path : path-like
        Tab-separated TRC: line 1 ``PathFileType``, line 2 the keys (``DataRate``,
        ``NumFrames``, ``NumMarkers``, ``Units`` ...), line 3 their values, line 4
        ``Frame#  Time  name1 ...`` (each name followed by two empty cells), line 5
        ``X1 Y1 Z1 ...``, then one row per frame.  Empty cells are missing (NaN).

    Returns
    -------
    MarkerData
        World Z-up metres (world = ``(Z, X, Y)`` of the Y-up file).

    Raises
    ------
    InputError
        On a malformed header or data row (the message names the file and line).
    """
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise FileNotFoundError(f"{p}: cannot read TRC file ({exc})") from exc
    if len(lines) < 5:
        raise InputError(f"{p}: not a TRC file (fewer than 5 header lines)")
    keys = lines[1].split("\t")
    vals = lines[2].split("\t")
    header = {k.strip(): v.strip() for k, v in zip(keys, vals, strict=False)}
    try:
        fps = float(header.get("DataRate") or header.get("CameraRate") or "nan")
    except ValueError:
        fps = float("nan")
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{p}: line 3: DataRate must be a positive number, got "
                         f"{header.get('DataRate')!r}")
    units = header.get("Units", "m").strip().lower()
    if units not in _UNIT_SCALE:
        raise InputError(f"{p}: line 3: Units must be mm, cm or m, got {units!r}")
    scale = _UNIT_SCALE[units]
    cells = lines[3].split("\t")
    names = [c.strip() for c in cells[2:] if c.strip()]
    n_declared = header.get("NumMarkers")
    if n_declared and n_declared.isdigit() and int(n_declared) != len(names):
        raise InputError(f"{p}: line 4 lists {len(names)} marker names but NumMarkers is "
                         f"{n_declared}")
    if not names:
        raise InputError(f"{p}: line 4: no marker names")
    M = len(names)
    rows: list[list[float]] = []
    frames: list[int] = []
    for ln, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        parts = line.split("\t")
        vec = np.full(3 * M, np.nan)
        try:
            frames.append(int(float(parts[0])))
            for j, c in enumerate(parts[2:2 + 3 * M]):
                c = c.strip()
                if c and c.lower() != "nan":
                    vec[j] = float(c)
        except (ValueError, IndexError) as exc:
            raise InputError(f"{p}: line {ln}: bad number ({exc})") from None
        rows.append(list(vec))
    if not rows:
        raise InputError(f"{p}: no data rows")
    xyz = np.asarray(rows, dtype=np.float64).reshape(len(rows), M, 3) * scale
    return MarkerData(tuple(names), _y_up_to_world(xyz), fps, str(p),
                      first_frame=frames[0] if frames else 1)


def _fmt(v: float) -> str:
    return "" if not math.isfinite(v) else f"{v:.6f}"


def trc_text(names: Sequence[str], xyz: FloatArray, fps: float, first_frame: int = 1,
             file_name: str = "markers.trc") -> str:
    """TRC file contents for world Z-up marker positions (see :func:`write_trc`)."""
    arr = _check_xyz(names, xyz)
    T, M = arr.shape[:2]
    buf = io.StringIO()
    buf.write(f"PathFileType\t4\t(X/Y/Z)\t{file_name}\n")
    buf.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
              "OrigDataStartFrame\tOrigNumFrames\n")
    buf.write(f"{fps:g}\t{fps:g}\t{T}\t{M}\tm\t{fps:g}\t{first_frame}\t{T}\n")
    buf.write("Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t\n")
    buf.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, M + 1)) + "\n")
    buf.write("\n")
    f = _world_to_y_up(arr)
    for t in range(T):
        vals = "\t".join(_fmt(float(v)) for v in f[t].ravel())
        buf.write(f"{first_frame + t}\t{t / fps:.6f}\t{vals}\n")
    return buf.getvalue()


def write_trc(path: str | os.PathLike[str], names: Sequence[str], xyz: FloatArray, fps: float,
              first_frame: int = 1) -> None:
    """Write marker positions as a Pose2Sim-style TRC file, atomically.

    Parameters
    ----------
    path : path-like
    names : sequence of str
        M marker names.
    xyz : ndarray, shape (T, M, 3)
        World Z-up positions [m]; NaN is written as an empty cell.
    fps : float
        Frame rate [Hz].
    first_frame : int
        Number written in the ``Frame#`` column of the first row.

    Notes
    -----
    Metres, Y up: the file's ``(X, Y, Z)`` are the world's ``(Y, Z, X)``; 6 decimals (1 µm).
    """
    if not (math.isfinite(float(fps)) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    text = trc_text(names, xyz, float(fps), first_frame, Path(path).name)
    atomic_write_bytes(path, text.encode("utf-8"))
    _default_mode(Path(path))


# ----------------------------------------------------------------------------------------- C3D
def _param(params: dict, group: str, name: str) -> Any:  # type: ignore[type-arg]
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return None


def _up_to_world(xyz: FloatArray, up: str) -> FloatArray:
    if up == "z":
        return xyz
    if up == "y":
        return xyz[..., [2, 0, 1]]
    return xyz[..., [1, 2, 0]]  # x up: world (Y, Z, X) of the file


def read_c3d(path: str | os.PathLike[str], up_axis: str | None = None,
             markers_only: bool = True) -> MarkerData:
    """Read the marker points of a C3D file with ezc3d.

    Parameters
    ----------
    path : path-like
    up_axis : {"x", "y", "z"}, optional
        The lab's vertical axis.  Default: the letter of ``POINT:Y_SCREEN`` when present,
        else ``"z"``.  Non-Z-up labs are rotated into the Z-up world (see module notes).
    markers_only : bool
        Leave out points that are model outputs, not markers: labels listed in
        ``POINT:ANGLES/FORCES/MOMENTS/POWERS/REACTIONS/SCALARS/MODELED_MARKERS``, Plug-in Gait
        segment points (``PELO``, ``LFEA`` ...), and empty labels.  Only the first
        ``POINT:USED`` points are read.

    Returns
    -------
    MarkerData
        World Z-up metres, NaN where missing; ``first_frame`` is the header's first frame.

    Raises
    ------
    InputError
        If the file cannot be parsed or has unknown units.
    """
    import ezc3d

    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such C3D file")
    try:
        c = ezc3d.c3d(str(p))
    except Exception as exc:  # noqa: BLE001 - ezc3d raises plain RuntimeError/IOError
        raise InputError(f"{p}: cannot read C3D ({exc})") from None
    params = c["parameters"]
    labels = [str(s).strip() for s in (_param(params, "POINT", "LABELS") or [])]
    # long label lists continue in LABELS2, LABELS3 ...
    k = 2
    while _param(params, "POINT", f"LABELS{k}") is not None:
        labels += [str(s).strip() for s in _param(params, "POINT", f"LABELS{k}")]
        k += 1
    pts = np.asarray(c["data"]["points"], dtype=np.float64)  # (4, N, T)
    n = pts.shape[1]
    used = _param(params, "POINT", "USED")
    if used is not None:
        n = min(n, int(np.asarray(used).ravel()[0]))
    labels = (labels + [""] * n)[:n]
    rate = _param(params, "POINT", "RATE")
    fps = float(np.asarray(rate).ravel()[0]) if rate is not None else float(
        c["header"]["points"]["frame_rate"])
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{p}: POINT:RATE must be positive, got {fps}")
    units_v = _param(params, "POINT", "UNITS")
    units = (str(units_v[0]) if units_v else "mm").strip().lower()
    if units not in _UNIT_SCALE:
        raise InputError(f"{p}: POINT:UNITS must be mm, cm or m, got {units!r}")
    if up_axis is None:
        ys = _param(params, "POINT", "Y_SCREEN")
        letter = str(ys[0]).strip().lower()[-1:] if ys else "z"
        up_axis = letter if letter in ("x", "y", "z") else "z"
    up = up_axis.lower()
    if up not in ("x", "y", "z"):
        raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {up_axis!r}")
    xyz = pts[:3, :n].transpose(2, 1, 0) * _UNIT_SCALE[units]  # (T, N, 3)
    try:
        res = np.asarray(c["data"]["meta_points"]["residuals"], dtype=np.float64)[0, :n].T
    except (KeyError, IndexError):
        res = np.zeros(xyz.shape[:2])
    zero = np.all(xyz == 0.0, axis=2)
    missing = (res < 0) | (zero & (res <= 0)) | ~np.all(np.isfinite(xyz), axis=2)
    xyz[missing] = np.nan
    keep = list(range(n))
    if markers_only:
        skip: set[str] = set()
        for g in _NON_MARKER_GROUPS:
            v = _param(params, "POINT", g)
            if v:
                skip.update(str(s).strip() for s in v)
        keep = [i for i in keep if labels[i] and labels[i] not in skip
                and not _PIG_BONE.match(labels[i])]
    first = int(c["header"]["points"]["first_frame"])
    return MarkerData(tuple(labels[i] for i in keep), _up_to_world(xyz[:, keep], up), fps,
                      str(p), first_frame=first)


def write_c3d(path: str | os.PathLike[str], names: Sequence[str], xyz: FloatArray,
              fps: float) -> None:
    """Write marker positions as a C3D file (mm, Z up) with ezc3d, atomically.

    Parameters
    ----------
    path : path-like
    names : sequence of str
        M marker labels.
    xyz : ndarray, shape (T, M, 3)
        World Z-up positions [m]; NaN samples are stored as zeros with residual -1.
    fps : float
        Frame rate [Hz].

    Notes
    -----
    C3D stores float32: a round trip keeps positions to about 1e-4 m at lab scale (tens of m).
    """
    import ezc3d

    arr = _check_xyz(names, xyz)
    if not (math.isfinite(float(fps)) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    T, M = arr.shape[:2]
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [float(fps)]
    c["parameters"]["POINT"]["LABELS"]["value"] = [str(n) for n in names]
    c.add_parameter("POINT", "UNITS", ["mm"])
    c.add_parameter("POINT", "X_SCREEN", ["+X"])
    c.add_parameter("POINT", "Y_SCREEN", ["+Z"])
    pts = np.ones((4, M, T))
    mm = arr.transpose(2, 1, 0) * 1000.0
    miss = ~np.all(np.isfinite(mm), axis=0)  # (M, T)
    pts[:3] = np.where(miss[None], 0.0, mm)
    res = np.where(miss, -1.0, 0.0)[None]
    c["data"]["points"] = pts
    c["data"]["meta_points"]["residuals"] = res
    c["data"]["meta_points"]["camera_masks"] = np.zeros((7, M, T), dtype=bool)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".c3d", dir=p.parent)
    os.close(fd)
    try:
        c.write(tmp)
        os.replace(tmp, p)
        _default_mode(p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _default_mode(p: Path) -> None:
    """Give a file written via ``mkstemp`` (mode 0600) the usual ``0666 & ~umask`` mode."""
    mask = os.umask(0)
    os.umask(mask)
    try:
        os.chmod(p, 0o666 & ~mask)
    except OSError:
        pass


# -------------------------------------------------------------------------------------- general
def read_markers(path: str | os.PathLike[str], **kw: object) -> MarkerData:
    """Read a ``.trc`` or ``.c3d`` marker file (by extension); ``kw`` go to :func:`read_c3d`."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".trc":
        return read_trc(p)
    if ext == ".c3d":
        return read_c3d(p, **kw)  # type: ignore[arg-type]
    raise InputError(f"{p}: unknown marker file type {ext!r} (expected .trc or .c3d)")
