"""Calibration files → :class:`~swarmcap.camera.Rig` and back.

The one place where calibration units and conventions are converted.  Supported:

- Pose2Sim / anipose / FreeMoCap ``Calib.toml`` (read, write; units: m; ``size`` is
  [width, height]; ``rotation`` a Rodrigues vector world → camera) — this module;
- further formats live beside this module and are registered in :data:`READERS`.
"""

from __future__ import annotations

import math
import os
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from swarmcap.camera import CalibrationError, Camera, Rig, rodrigues_to_matrix


def _err(path: Path | str, camera: str | None, field: str, msg: str) -> CalibrationError:
    where = f"{path}"
    if camera is not None:
        where += f": camera {camera!r}"
    return CalibrationError(f"{where}: field {field!r}: {msg}")


def _numbers(path: Path | str, camera: str | None, field: str, value: Any,
             shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _err(path, camera, field, f"expected numbers of shape {shape}, got {value!r}") from exc
    if arr.shape != shape:
        raise _err(path, camera, field, f"expected {int(np.prod(shape))} values of shape {shape}, "
                   f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise _err(path, camera, field, f"NaN or infinite value in {arr.tolist()}")
    return arr


def make_camera(path: Path | str, name: str, size: Any, K: Any, dist: Any, R: Any,
                t: Any) -> Camera:
    """Build a Camera, turning any validation failure into a message naming file and camera."""
    try:
        return Camera(name=name, size=size, K=K, dist=dist, R=R, t=t)
    except CalibrationError as exc:
        raise CalibrationError(f"{path}: {exc}") from exc


def read_toml(path: str | os.PathLike[str]) -> Rig:
    """Read a Pose2Sim/anipose ``Calib.toml``.

    Each table other than ``[metadata]`` is a camera with ``name``, ``size`` ([w, h] px),
    ``matrix`` (3×3), ``distortions`` (4 or 5 OpenCV coefficients), ``rotation`` (Rodrigues,
    world → camera) and ``translation`` (m).  Fisheye cameras are refused.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{path}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{path}: not a text file: {exc}") from exc
    cams = []
    for key, tbl in data.items():
        if key == "metadata" or not isinstance(tbl, dict):
            continue
        name = str(tbl.get("name", key))
        for fld in ("size", "matrix", "distortions", "rotation", "translation"):
            if fld not in tbl:
                raise _err(path, name, fld, "missing")
        if tbl.get("fisheye", False):
            raise _err(path, name, "fisheye", "fisheye cameras are not supported")
        size = _numbers(path, name, "size", tbl["size"], (2,))
        if np.any(size <= 0) or np.any(size != np.round(size)):
            raise _err(path, name, "size", f"expected positive whole [width, height], got {size}")
        K = _numbers(path, name, "matrix", tbl["matrix"], (3, 3))
        d = np.asarray(tbl["distortions"], dtype=object).ravel()
        if d.size not in (4, 5, 8):
            raise _err(path, name, "distortions", f"expected 4, 5 or 8 values, got {d.size}")
        dist = _numbers(path, name, "distortions", list(d), (d.size,))
        rvec = _numbers(path, name, "rotation", tbl["rotation"], (3,))
        t = _numbers(path, name, "translation", tbl["translation"], (3,))
        cams.append(make_camera(path, name, (int(size[0]), int(size[1])), K, dist,
                                rodrigues_to_matrix(rvec), t))
    if not cams:
        raise CalibrationError(f"{path}: no camera tables found")
    return Rig(tuple(cams), str(path))


def _fmt(x: float) -> float:
    return float(x) if math.isfinite(float(x)) else 0.0


def rig_to_toml_dict(rig: Rig) -> dict[str, Any]:
    """The Calib.toml tables of a rig (camera tables keyed by name, then ``metadata``)."""
    out: dict[str, Any] = {}
    for c in rig:
        out[c.name] = {
            "name": c.name,
            "size": [float(c.width), float(c.height)],
            "matrix": [[_fmt(v) for v in row] for row in c.K],
            "distortions": [_fmt(v) for v in c.dist],
            "rotation": [_fmt(v) for v in c.rvec],
            "translation": [_fmt(v) for v in c.t],
            "fisheye": False,
        }
    out["metadata"] = {"adjusted": False, "error": 0.0}
    return out


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_toml(rig: Rig, path: str | os.PathLike[str]) -> None:
    """Write a rig as a Pose2Sim ``Calib.toml`` (m, Rodrigues world → camera), atomically.

    The rotation is stored as a Rodrigues vector, so a read-back rotation equals the original
    to about 1e-15; every other number round-trips exactly.
    """
    atomic_write_bytes(path, tomli_w.dumps(rig_to_toml_dict(rig)).encode("utf-8"))


Reader = Callable[[Path], Rig]
READERS: dict[str, Reader] = {}
"""Extra readers by format name; each takes a path and returns a Rig (see :func:`load_rig`)."""

SNIFFERS: list[tuple[str, Callable[[Path], bool]]] = []
"""(format name, predicate on the path) in order; the first that matches picks the reader."""


def register_reader(name: str, sniff: Callable[[Path], bool], reader: Reader) -> None:
    """Add a calibration format to :func:`load_rig`."""
    READERS[name] = reader
    SNIFFERS.append((name, sniff))


def detect_format(path: Path) -> str:
    """Name of the calibration format of ``path``, or raise CalibrationError."""
    _load_plugins()
    for name, sniff in SNIFFERS:
        try:
            if sniff(path):
                return name
        except OSError:
            continue
    if path.suffix.lower() == ".toml":
        return "toml"
    raise CalibrationError(f"{path}: unknown calibration format (supported: "
                           f"{', '.join(['toml', *READERS])})")


def _load_plugins() -> None:
    # importing the format modules registers them; kept lazy to avoid import cycles
    import importlib

    for mod in ("swarmcap.io.calib_formats",):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def load_rig(path: str | os.PathLike[str]) -> Rig:
    """Read any supported calibration file → Rig (format picked from the file)."""
    path = Path(path)
    if not path.exists():
        raise CalibrationError(f"{path}: calibration file not found")
    fmt = detect_format(path)
    if fmt == "toml":
        return read_toml(path)
    return READERS[fmt](path)
