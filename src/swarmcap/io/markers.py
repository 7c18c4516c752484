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
- TRC missing values are written as ``NaN`` (OpenSim refuses rows ending in blank cells) and
  read back from ``NaN`` or blank cells.

Damaged files
-------------
Every reader raises only :class:`~swarmcap.errors.InputError`, with one line naming the file
and the line, header word or parameter that is wrong.  A **truncated** file is an error, not
a shorter trial: a C3D file holding fewer frames than its header promises
(``last_frame - first_frame + 1``, or ``POINT:FRAMES``), or a TRC file with fewer rows than its
``NumFrames``.  Before ezc3d reads a C3D file, its header and parameter section are checked by
:func:`_c3d_layout` (ezc3d 1.7 crashes the process on some malformed parameter sections).
"""

from __future__ import annotations

import io
import math
import os
import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.text import check_regular_file, read_text_lenient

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


def _float_cell(cell: str, where: str) -> float:
    """A TRC number: empty or NaN → NaN; text, inf and overflow → InputError."""
    c = cell.strip()
    if not c or c.lower() in ("nan", "-nan", "+nan"):
        return math.nan
    try:
        v = float(c)
    except ValueError:
        raise InputError(f"{where}: {c[:40]!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: {c[:40]!r} is not a finite number (write NaN or leave "
                         "the cell empty for a missing marker)")
    return v


def read_trc(path: str | os.PathLike[str]) -> MarkerData:
    """Read an OpenSim / Pose2Sim TRC file.

    Parameters
    ----------
    path : path-like
        TRC: line 1 ``PathFileType ...``, line 2 the keys (``DataRate``, ``NumFrames``,
        ``NumMarkers``, ``Units`` ...), line 3 their values (keys and values are single
        tokens, separated by any run of tabs or spaces, as OpenSim reads them), line 4
        ``Frame#  Time  name1 ...`` (tab-separated; empty cells between names are skipped, so
        names may contain spaces), line 5 ``X1 Y1 Z1 ...``, then one tab-separated row per
        frame with ``2 + 3 M`` cells (a trailing empty cell is allowed).  Empty and ``NaN``
        cells are missing (NaN).

    Returns
    -------
    MarkerData
        World Z-up metres (world = ``(Z, X, Y)`` of the Y-up file).

    Raises
    ------
    InputError
        On an unreadable file, a malformed header or data row, a non-finite number, or fewer
        rows than ``NumFrames`` promises (truncated file); the message names the file and line.
    """
    p = Path(path)
    lines = read_text_lenient(p, "TRC").splitlines()
    if not lines or not lines[0].lstrip("\ufeff").startswith("PathFileType"):
        raise InputError(f"{p}: line 1: not a TRC file (expected 'PathFileType ...')")
    if len(lines) < 5:
        raise InputError(f"{p}: not a TRC file (fewer than 5 header lines)")
    keys = lines[1].split()
    vals = lines[2].split()
    if len(keys) != len(vals):
        raise InputError(f"{p}: line 3 holds {len(vals)} values for the {len(keys)} keys of "
                         f"line 2 (expected one value per key)")
    header = dict(zip(keys, vals, strict=True))
    rate = header.get("DataRate") or header.get("CameraRate")
    try:
        fps = float(rate) if rate is not None else math.nan
    except ValueError:
        fps = math.nan
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{p}: line 3: DataRate must be a positive number, got {rate!r}")
    units = header.get("Units", "m").strip().lower()
    if units not in _UNIT_SCALE:
        raise InputError(f"{p}: line 3: Units must be mm, cm or m, got {units[:40]!r}")
    scale = _UNIT_SCALE[units]
    counts: dict[str, int] = {}
    for key in ("NumMarkers", "NumFrames"):
        v = header.get(key)
        if v is not None:
            if not re.fullmatch(r"[0-9]{1,9}", v):
                raise InputError(f"{p}: line 3: {key} must be a whole number, got {v[:40]!r}")
            counts[key] = int(v)
    cells = lines[3].split("\t")
    names = [c.strip() for c in cells[2:] if c.strip()]
    if "NumMarkers" in counts and counts["NumMarkers"] != len(names):
        raise InputError(f"{p}: line 4 lists {len(names)} marker names but NumMarkers is "
                         f"{counts['NumMarkers']}")
    if not names:
        raise InputError(f"{p}: line 4: no marker names")
    M = len(names)
    n_cells = 2 + 3 * M
    rows: list[list[float]] = []
    frames: list[int] = []
    for ln, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        parts = line.rstrip("\r").split("\t")
        if len(parts) > n_cells and not any(c.strip() for c in parts[n_cells:]):
            parts = parts[:n_cells]  # trailing tabs (OpenSim's writer ends rows with one)
        if len(parts) != n_cells:
            raise InputError(f"{p}: line {ln}: {len(parts)} tab-separated cells, expected "
                             f"{n_cells} (Frame#, Time and X, Y, Z of {M} markers)")
        where = f"{p}: line {ln}"
        frame = _float_cell(parts[0], f"{where}: Frame#")
        if math.isnan(frame) or frame != round(frame) or abs(frame) > 1e9:
            raise InputError(f"{where}: Frame# must be a whole number, got {parts[0][:40]!r}")
        _float_cell(parts[1], f"{where}: Time")
        frames.append(int(frame))
        rows.append([_float_cell(c, f"{where}: column {j + 3}")
                     for j, c in enumerate(parts[2:])])
    if not rows:
        raise InputError(f"{p}: no data rows")
    if "NumFrames" in counts and len(rows) < counts["NumFrames"]:
        raise InputError(f"{p}: NumFrames promises {counts['NumFrames']} frames, file holds "
                         f"{len(rows)} (truncated?)")
    xyz = np.asarray(rows, dtype=np.float64).reshape(len(rows), M, 3) * scale
    return MarkerData(tuple(names), _y_up_to_world(xyz), fps, str(p), first_frame=frames[0])


def _fmt(v: float) -> str:
    return "NaN" if not math.isfinite(v) else f"{v:.6f}"


def trc_text(names: Sequence[str], xyz: FloatArray, fps: float, first_frame: int = 1,
             file_name: str = "markers.trc") -> str:
    """TRC file contents for world Z-up marker positions (see :func:`write_trc`)."""
    arr = _check_xyz(names, xyz)
    T, M = arr.shape[:2]
    for n in names:
        if not str(n).strip() or any(ch in str(n) for ch in "\t\r\n"):
            raise ValueError(f"TRC marker names must be non-empty without tabs or line breaks, "
                             f"got {str(n)!r}")
    buf = io.StringIO()
    buf.write(f"PathFileType\t4\t(X/Y/Z)\t{file_name}\n")
    buf.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
              "OrigDataStartFrame\tOrigNumFrames\n")
    buf.write(f"{fps:g}\t{fps:g}\t{T}\t{M}\tm\t{fps:g}\t{first_frame}\t{T}\n")
    # every name followed by three tabs, as OpenSim and Pose2Sim write it (Pose2Sim's marker
    # augmenter counts the cells of this line)
    buf.write("Frame#\tTime\t" + "".join(f"{n}\t\t\t" for n in names) + "\n")
    buf.write("\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, M + 1)) + "\n")
    buf.write("\n")
    f = _world_to_y_up(arr)
    for t in range(T):
        vals = "\t".join(_fmt(float(v)) for v in f[t].ravel())
        buf.write(f"{first_frame + t}\t{(first_frame - 1 + t) / fps:.6f}\t{vals}\n")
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
        World Z-up positions [m]; a missing value (NaN, or any non-finite value) is written as
        ``NaN``.
    fps : float
        Frame rate [Hz].
    first_frame : int
        Number written in the ``Frame#`` column of the first row: 1-based, as OpenSim and
        Pose2Sim write it, so capture frame ``k`` is ``Frame# k + 1`` and its ``Time`` is
        ``k / fps`` (``(Frame# − 1) / fps``).

    Notes
    -----
    Metres, Y up: the file's ``(X, Y, Z)`` are the world's ``(Y, Z, X)``; 6 decimals (1 µm).
    Every data row has exactly ``2 + 3 M`` tab-separated cells.  Missing values are ``NaN``
    rather than empty cells because OpenSim's TRC reader tokenises a row on tabs and demands
    exactly ``2 + 3 M`` tokens, which a row ending in a blank cell does not give; ``NaN`` is
    read as a missing value by OpenSim (``std::stod``), pandas and :func:`read_trc` (which
    also still reads empty cells as missing).
    """
    if not (math.isfinite(float(fps)) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    text = trc_text(names, xyz, float(fps), first_frame, Path(path).name)
    atomic_write_bytes(path, text.encode("utf-8"))
    _default_mode(Path(path))


# ----------------------------------------------------------------------------------------- C3D
_C3D_BLOCK = 512
_C3D_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
# parameters that ezc3d reads as "the first value" without checking that there is one
_C3D_SCALARS = {"POINT": ("USED", "FRAMES", "RATE", "SCALE", "DATA_START"),
                "ANALOG": ("USED", "RATE", "GEN_SCALE"),
                "ROTATION": ("USED", "RATE", "DATA_START", "RATIO")}


@dataclass(frozen=True)
class _C3dLayout:
    """What the header and parameter section of a C3D file say (checked before ezc3d runs)."""

    first_frame: int   # header word 4 (1-based; 0 in some writers)
    last_frame: int    # header word 5
    promised: int      # frames the header promises
    n_points: int      # POINT:USED (what ezc3d reads), else 0
    frame_bytes: int   # bytes of one frame of point and analog data
    data_offset: int   # byte offset of the data section
    size: int          # file size [bytes]
    params: dict[tuple[str, str], tuple[int, list[Any]]]


def _c3d_float(raw: bytes, proc: int) -> float:
    """A 4-byte float in the file's processor format (Intel IEEE LE or DEC)."""
    import struct

    if proc == 85:  # DEC: word-swapped, exponent biased by 2 more (as ezc3d converts it)
        b = bytes((raw[2], raw[3], raw[0], (raw[1] - 1) & 0xFF if raw[1] else 0))
        return float(struct.unpack("<f", b)[0])
    return float(struct.unpack("<f", raw)[0])


def _c3d_layout(p: Path) -> _C3dLayout:
    """Check the header and walk the parameter section of a C3D file, as ezc3d will.

    ezc3d (1.7) reads past the end of its buffers, and can crash the process, on some
    malformed files: a parameter section whose records do not chain, a character parameter
    without dimensions, a negative description length, an empty ``POINT:USED``...  This
    walk finds those first (and truncated data), so that ezc3d only sees files it can read.

    Raises
    ------
    InputError
        Naming the file and the header word, parameter or byte offset that is wrong.
    """
    import struct

    check_regular_file(p, "C3D file")
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            head = fh.read(_C3D_BLOCK)
            if len(head) < _C3D_BLOCK:
                raise InputError(f"{p}: not a C3D file ({len(head)} bytes; a C3D header alone "
                                 f"is {_C3D_BLOCK})")
            if head[1] != 0x50 or head[0] < 2:
                raise InputError(f"{p}: not a C3D file (header bytes 1-2 are {head[0]}, "
                                 f"0x{head[1]:02x}; expected the parameter block number ≥ 2 "
                                 "and 0x50)")
            start = (head[0] - 1) * _C3D_BLOCK
            fh.seek(start)
            sec = fh.read(255 * _C3D_BLOCK + 4)
    except OSError as exc:
        raise InputError(f"{p}: cannot read C3D file ({exc.strerror or exc})") from None
    if len(sec) < 4:
        raise InputError(f"{p}: C3D parameter section (block {head[0]}) lies beyond the end "
                         f"of the file ({size} bytes; truncated?)")
    proc = sec[3]
    if proc not in _C3D_PROCESSORS:
        raise InputError(f"{p}: C3D parameter section: processor type byte is {proc} "
                         "(expected 84 Intel, 85 DEC or 86 MIPS)")
    if proc == 86:
        raise InputError(f"{p}: big-endian (MIPS) C3D files are not supported (ezc3d cannot "
                         "read them); convert the file to Intel format")
    words = struct.unpack("<10H", head[2:22])
    n_points_hdr, first, last = words[0], words[2], words[3]
    scale_hdr = _c3d_float(head[12:16], proc)
    data_start = words[7]
    where = f"{p}: C3D parameter section"
    params: dict[tuple[str, str], tuple[int, list[Any]]] = {}
    groups: dict[int, str] = {}
    pos = 4
    n_sec = len(sec)
    fmt = {1: "b", 2: "<h", 4: None}
    for _record in range(100_000):
        if pos + 2 > n_sec:
            raise InputError(f"{where}: ends at byte {start + pos} without a terminating record "
                             "(truncated?)")
        nchar = struct.unpack("b", sec[pos:pos + 1])[0]
        if nchar == 0:
            break
        gid = struct.unpack("b", sec[pos + 1:pos + 2])[0]
        if gid == 0:
            raise InputError(f"{where}: record at byte {start + pos} has group id 0")
        name_end = pos + 2 + abs(nchar)
        field = name_end
        if field + (3 if gid < 0 else 4) > n_sec:
            raise InputError(f"{where}: record at byte {start + pos} runs past the end")
        name = sec[pos + 2:name_end].decode("latin-1").strip().upper()
        offset = struct.unpack("<H", sec[field:field + 2])[0]
        nxt = field + offset if offset else 0
        if gid < 0:
            desc_len = struct.unpack("b", sec[field + 2:field + 3])[0]
            end = field + 3 + desc_len
            groups[-gid] = name
        else:
            ptype = struct.unpack("b", sec[field + 2:field + 3])[0]
            if ptype not in (-1, 1, 2, 4):
                raise InputError(f"{where}: parameter {name!r}: data type {ptype} (expected "
                                 "-1 char, 1 byte, 2 int16 or 4 float)")
            ndims = struct.unpack("b", sec[field + 3:field + 4])[0]
            if not 0 <= ndims <= 7 or (ndims == 0 and ptype == -1):
                raise InputError(f"{where}: parameter {name!r}: {ndims} dimensions")
            dpos = field + 4 + ndims
            if dpos > n_sec:
                raise InputError(f"{where}: parameter {name!r} runs past the end")
            dims = list(sec[field + 4:dpos])
            count = int(np.prod(dims)) if ndims else 1
            width = abs(ptype)
            vend = dpos + count * width
            if vend + 1 > n_sec:
                raise InputError(f"{where}: parameter {name!r} ({dims} × {width} bytes) runs "
                                 "past the end of the section (truncated?)")
            raw = sec[dpos:vend]
            values: list[Any]
            if ptype == -1:
                n_str = count // dims[0] if dims[0] else 0
                values = [raw[i * dims[0]:(i + 1) * dims[0]].decode("latin-1").rstrip(" \x00")
                          for i in range(n_str)] if dims[0] else []
            elif ptype == 4:
                values = [_c3d_float(raw[i:i + 4], proc) for i in range(0, len(raw), 4)]
            else:
                f = fmt[ptype]
                assert f is not None
                values = [v[0] for v in struct.iter_unpack(f, raw)]
            desc_len = struct.unpack("b", sec[vend:vend + 1])[0]
            end = vend + 1 + desc_len
            params[(str(gid), name)] = (ptype, values)
        if desc_len < 0:
            raise InputError(f"{where}: record {name!r}: negative description length")
        if end > n_sec:
            raise InputError(f"{where}: record {name!r} runs past the end of the file "
                             "(truncated?)")
        if nxt and nxt != end:
            raise InputError(f"{where}: record {name!r} at byte {start + pos}: its offset "
                             f"points to byte {start + nxt}, but it ends at byte {start + end}")
        if not nxt:
            break
        pos = end
    else:
        raise InputError(f"{where}: too many records")
    named = {(groups.get(int(g), ""), n): v for (g, n), v in params.items()}
    for grp, names in _C3D_SCALARS.items():
        for nm in names:
            if (grp, nm) in named:
                ptype, values = named[(grp, nm)]
                if not values or ptype == -1:
                    raise InputError(f"{p}: C3D parameter {grp}:{nm} is "
                                     f"{'text' if ptype == -1 else 'empty'} (expected a "
                                     "number)")
                if not all(math.isfinite(v) for v in values):
                    raise InputError(f"{p}: C3D parameter {grp}:{nm} is not finite")
    def whole(grp: str, nm: str, default: int, hi: int = 0xFFFF) -> int:
        if (grp, nm) not in named:
            return default
        v = named[(grp, nm)][1][0]
        if not (0 <= v <= hi and v == int(v)):
            raise InputError(f"{p}: C3D parameter {grp}:{nm} is {v} (expected a whole number "
                             f"0 to {hi})")
        return int(v)

    n_analog = whole("ANALOG", "USED", 0)
    if n_analog:
        for nm in ("SCALE", "OFFSET"):
            have = sum(len(v) for (g, n), (_, v) in named.items()
                       if g == "ANALOG" and re.fullmatch(rf"{nm}\d*", n))
            if have < n_analog:
                raise InputError(f"{p}: C3D parameter ANALOG:{nm} has {have} values for "
                                 f"ANALOG:USED = {n_analog} channels")
    rates = {g: named[(g, "RATE")][1][0] for g in ("POINT", "ANALOG", "ROTATION")
             if (g, "RATE") in named}
    for g, r in rates.items():
        if not 0 <= r <= 1e6:
            raise InputError(f"{p}: C3D parameter {g}:RATE is {r} (expected 0 to 1e6 Hz)")
    sub = words[8]  # analog samples per point frame (header word 10)
    if rates.get("POINT", 0) > 0:
        sub = int(rates.get("ANALOG", 0) / rates["POINT"])
        if sub > 0xFFFF:
            raise InputError(f"{p}: C3D parameters ANALOG:RATE / POINT:RATE = {sub} analog "
                             "samples per frame (expected at most 65535)")
    analog_words = n_analog * sub
    whole("ROTATION", "RATIO", 0)
    if whole("ROTATION", "USED", 0):
        rot_start = whole("ROTATION", "DATA_START", 0)
        if not 2 <= rot_start <= size // _C3D_BLOCK:
            raise InputError(f"{p}: C3D parameter ROTATION:DATA_START is block {rot_start}, "
                             f"outside the file ({size} bytes)")
    n_points = whole("POINT", "USED", 0)
    if n_points == 0:
        raise InputError(f"{p}: C3D file holds no 3D points (POINT:USED is "
                         f"{'0' if ('POINT', 'USED') in named else 'missing'}; header says "
                         f"{n_points_hdr})")
    if first == 0:
        promised = last + 1
    elif last < first:
        raise InputError(f"{p}: C3D header: last frame {last} is before first frame {first}")
    else:
        promised = last - first + 1
    n_eff = promised
    if ("POINT", "FRAMES") in named:
        ptype, values = named[("POINT", "FRAMES")]
        nf = int(values[0]) & 0xFFFF if ptype != 4 and values[0] < 0 else int(values[0])
        if nf > 0:
            n_eff = nf
    word = 4 if scale_hdr < 0 else 2
    frame_bytes = n_points * 4 * word + analog_words * word
    if data_start < 2:
        raise InputError(f"{p}: C3D header: data start block is {data_start} (expected ≥ 2)")
    data_offset = (data_start - 1) * _C3D_BLOCK
    avail = max(0, size - data_offset)
    held = avail // frame_bytes
    for what, n in (("header", promised if last != 0xFFFF else 0),
                    ("POINT:FRAMES", n_eff)):
        if n > held:
            raise InputError(f"{p}: {what} promises {n} frames, file holds {held} "
                             "(truncated?)")
    return _C3dLayout(first, last, promised, n_points, frame_bytes, data_offset, size, named)


def _param(params: Mapping[str, Any], group: str, name: str) -> Any:
    try:
        return params[group][name]["value"]
    except (KeyError, TypeError):
        return None


def _first_number(v: Any) -> float | None:
    """The first value of a numeric parameter, or None."""
    try:
        a = np.asarray(v, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        return None
    return float(a[0]) if a.size else None


def _strings(v: Any) -> list[str]:
    """A text parameter's values (a list of str; [] for None or numbers)."""
    if v is None:
        return []
    if isinstance(v, str):
        return [v.strip()]
    try:
        return [str(s).strip() for s in v if isinstance(s, str)]
    except TypeError:
        return []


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
        If the file is missing or not a C3D file, its header or parameter section is malformed
        (checked before ezc3d reads it, since ezc3d can crash on such files), it holds no 3D
        points, its units are unknown, or it is **truncated**: a file that holds fewer frames
        than its header promises (``last_frame - first_frame + 1``, or ``POINT:FRAMES``) is an
        error ("header promises N frames, file holds M (truncated?)"), not a shorter trial.
    """
    import ezc3d

    if up_axis is not None and str(up_axis).lower() not in ("x", "y", "z"):
        raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {up_axis!r}")
    p = Path(path)
    layout = _c3d_layout(p)
    try:
        c = ezc3d.c3d(str(p))
    except Exception as exc:  # noqa: BLE001 - ezc3d raises RuntimeError/OSError/ValueError...
        raise InputError(f"{p}: cannot read C3D ({' '.join(str(exc).split())[:200]})") from None
    try:
        return _c3d_markers(p, c, layout, up_axis, markers_only)
    except InputError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{p}: malformed C3D content ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())[:200]})") from None


def _c3d_markers(p: Path, c: Any, layout: _C3dLayout, up_axis: str | None,
                 markers_only: bool) -> MarkerData:
    params = c["parameters"]
    labels = _strings(_param(params, "POINT", "LABELS"))
    # long label lists continue in LABELS2, LABELS3 ...
    k = 2
    while _param(params, "POINT", f"LABELS{k}") is not None:
        labels += _strings(_param(params, "POINT", f"LABELS{k}"))
        k += 1
    pts = np.asarray(c["data"]["points"], dtype=np.float64)  # (4, N, T)
    if pts.ndim != 3 or pts.shape[0] < 3:
        raise InputError(f"{p}: C3D point data has shape {pts.shape}, expected (4, N, T)")
    n = pts.shape[1]
    used = _first_number(_param(params, "POINT", "USED"))
    if used is not None:
        n = min(n, max(0, int(used)))
    if n == 0:
        raise InputError(f"{p}: C3D file holds no 3D points")
    n_read = pts.shape[2]
    if layout.last_frame != 0xFFFF and n_read < layout.promised:
        raise InputError(f"{p}: header promises {layout.promised} frames, file holds {n_read} "
                         "(truncated?)")
    labels = (labels + [""] * n)[:n]
    rate = _first_number(_param(params, "POINT", "RATE"))
    if rate is None or rate <= 0:
        rate = _first_number(c["header"]["points"]["frame_rate"])
    fps = float(rate) if rate is not None else math.nan
    if not (math.isfinite(fps) and fps > 0):
        raise InputError(f"{p}: POINT:RATE must be positive, got {fps}")
    units_v = _strings(_param(params, "POINT", "UNITS"))
    units = (units_v[0] if units_v else "mm").strip().lower() or "mm"
    if units not in _UNIT_SCALE:
        raise InputError(f"{p}: POINT:UNITS must be mm, cm or m, got {units[:40]!r}")
    if up_axis is None:
        ys = _strings(_param(params, "POINT", "Y_SCREEN"))
        letter = ys[0].lower()[-1:] if ys else "z"
        up_axis = letter if letter in ("x", "y", "z") else "z"
    up = up_axis.lower()
    with np.errstate(over="ignore", invalid="ignore"):
        xyz = pts[:3, :n].transpose(2, 1, 0) * _UNIT_SCALE[units]  # (T, N, 3)
    try:
        res = np.asarray(c["data"]["meta_points"]["residuals"], dtype=np.float64)[0, :n].T
    except (KeyError, IndexError, TypeError, ValueError):
        res = np.zeros(xyz.shape[:2])
    if res.shape != xyz.shape[:2]:
        res = np.zeros(xyz.shape[:2])
    with np.errstate(invalid="ignore"):
        zero = np.all(xyz == 0.0, axis=2)
        missing = (res < 0) | (zero & (res <= 0)) | ~np.all(np.isfinite(xyz), axis=2)
    xyz[missing] = np.nan
    keep = list(range(n))
    if markers_only:
        skip: set[str] = set()
        for g in _NON_MARKER_GROUPS:
            skip.update(_strings(_param(params, "POINT", g)))
        keep = [i for i in keep if labels[i] and labels[i] not in skip
                and not _PIG_BONE.match(labels[i])]
    first = int(c["header"]["points"]["first_frame"])
    return MarkerData(tuple(labels[i] for i in keep), _up_to_world(xyz[:, keep], up), fps,
                      str(p), first_frame=first)


def write_c3d(path: str | os.PathLike[str], names: Sequence[str], xyz: FloatArray,
              fps: float, first_frame: int = 0) -> None:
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
    first_frame : int
        Capture frame (0-based) of the first sample: the header's first frame is
        ``first_frame + 1`` (C3D numbers frames from 1), as is ``TRIAL:ACTUAL_START_FIELD``.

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
    c["header"]["points"]["first_frame"] = int(first_frame)  # ezc3d: 0-based here
    c.add_parameter("TRIAL", "ACTUAL_START_FIELD", [int(first_frame) + 1, 0])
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
def read_markers(path: str | os.PathLike[str], up_axis: str | None = None,
                 markers_only: bool = True) -> MarkerData:
    """Read a ``.trc`` or ``.c3d`` marker file (by extension).

    ``up_axis`` and ``markers_only`` are those of :func:`read_c3d` (a TRC file ignores them:
    its axes are fixed, Y up).
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".trc":
        return read_trc(p)
    if ext == ".c3d":
        return read_c3d(p, up_axis=up_axis, markers_only=markers_only)
    raise InputError(f"{p}: unknown marker file type {ext!r} (expected .trc or .c3d)")
