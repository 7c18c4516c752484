"""Calibration files → :class:`~swarmcap.camera.Rig` and back.

The one place where calibration units and conventions are converted.  Supported
(:func:`load_rig` picks the reader from the path's extension and content):

- Pose2Sim / anipose / FreeMoCap ``Calib.toml`` (read, write; ``size`` is [width, height];
  ``rotation`` a Rodrigues vector world → camera; ``translation`` in metres for Pose2Sim, but
  anipose/FreeMoCap write the unit of their calibration board, often mm — ``units="auto"``
  detects it, see :func:`length_scale`) — this module;
- EasyMocap ``intri.yml``/``extri.yml`` (read, write; m), Qualisys ``.qca.txt`` (read; mm),
  Bouguet ``.cal`` files of HumanEva / PARSEC bodytrack (read; mm) — in
  :mod:`swarmcap.io.calib_formats`, registered in :data:`READERS`.

Every error in a file raises :class:`~swarmcap.camera.CalibrationError` (an
:class:`~swarmcap.errors.InputError`) with a one-line message naming the file, the camera and
the field.
"""

from __future__ import annotations

import inspect
import math
import os
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from swarmcap.camera import CalibrationError, Camera, Rig, rodrigues_to_matrix
from swarmcap.errors import InputError
from swarmcap.io.text import parse_toml


class CalibrationWarning(UserWarning):
    """A calibration was accepted with an assumption worth knowing (units guessed, size off)."""


def _one_line(exc: BaseException | str) -> str:
    return " ".join(str(exc).split())[:300]


def _err(path: Path | str, camera: str | None, field: str, msg: str) -> CalibrationError:
    where = f"{path}"
    if camera is not None:
        where += f": camera {camera!r}"
    return CalibrationError(f"{where}: field {field!r}: {msg}")


def _numbers(path: Path | str, camera: str | None, field: str, value: Any,
             shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise _err(path, camera, field,
                   f"expected numbers of shape {shape}, got {value!r}") from exc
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


def read_toml(path: str | os.PathLike[str], *, units: str = "auto", **_: Any) -> Rig:
    """Read a Pose2Sim/anipose/FreeMoCap ``Calib.toml``.

    Each table other than ``[metadata]`` is a camera with ``name``, ``size`` ([w, h] px),
    ``matrix`` (3×3), ``distortions`` (4, 5 or 8 OpenCV coefficients; 8 only with zero
    rational terms), ``rotation`` (Rodrigues, world → camera) and ``translation``.  Fisheye
    cameras are refused.

    Parameters
    ----------
    path : path
    units : {"auto", "m", "mm"}
        Unit of ``translation``.  Pose2Sim writes metres; anipose and FreeMoCap write the unit of
        the board's square length (usually mm).  ``"auto"`` takes metres unless the rig is
        implausibly large for metres, then mm (with a :class:`CalibrationWarning`); see
        :func:`length_scale`.
    """
    path = Path(path)
    data = parse_toml(path, "calibration file", CalibrationError)
    cams = []
    for key, tbl in data.items():
        if key == "metadata" or not isinstance(tbl, dict):
            continue
        raw_name = tbl.get("name", key)
        if not isinstance(raw_name, str | int) or isinstance(raw_name, bool) \
                or not str(raw_name).strip():
            raise _err(path, key, "name", f"expected a camera name, got {raw_name!r}")
        name = str(raw_name)
        for fld in ("size", "matrix", "distortions", "rotation", "translation"):
            if fld not in tbl:
                raise _err(path, name, fld, "missing")
        fisheye = tbl.get("fisheye", False)
        if not isinstance(fisheye, bool):
            raise _err(path, name, "fisheye", f"expected true or false, got {fisheye!r}")
        if fisheye:
            raise _err(path, name, "fisheye", "fisheye cameras are not supported")
        size = _numbers(path, name, "size", tbl["size"], (2,))
        if np.any(size <= 0) or np.any(size != np.round(size)):
            raise _err(path, name, "size", f"expected positive whole [width, height], got {size}")
        K = _numbers(path, name, "matrix", tbl["matrix"], (3, 3))
        try:
            d = np.asarray(tbl["distortions"], dtype=object).ravel()
        except (TypeError, ValueError) as exc:
            raise _err(path, name, "distortions", f"expected 4, 5 or 8 numbers: "
                       f"{_one_line(exc)}") from None
        if d.size not in (4, 5, 8):
            raise _err(path, name, "distortions", f"expected 4, 5 or 8 values, got {d.size}")
        dist = _numbers(path, name, "distortions", list(d), (d.size,))
        rvec = _numbers(path, name, "rotation", tbl["rotation"], (3,))
        t = _numbers(path, name, "translation", tbl["translation"], (3,))
        cams.append(make_camera(path, name, (int(size[0]), int(size[1])), K, dist,
                                rodrigues_to_matrix(rvec), t))
    if not cams:
        raise CalibrationError(f"{path}: no camera tables found")
    rig = Rig(tuple(cams), str(path))
    return scale_rig_translation(rig, length_scale(rig, units, str(path)))


MM_SPREAD_THRESHOLD = 50.0
"""Rig size (largest distance between camera centres, or of the one centre from the origin)
above which ``units="auto"`` reads translations as mm: no capture volume is 50 m across, and no
rig in mm is as small as 50 mm."""


def length_scale(rig: Rig, units: str, source: str = "") -> float:
    """Factor that turns the rig's translations into metres.

    Parameters
    ----------
    rig : Rig
        As read from the file, translations in the file's unit.
    units : {"auto", "m", "mm"}
        ``"m"`` → 1, ``"mm"`` → 0.001; ``"auto"`` → 0.001 when the rig spans more than
        :data:`MM_SPREAD_THRESHOLD` (then a :class:`CalibrationWarning` says so), else 1.
    source : str
        File name for messages.
    """
    if units == "m":
        return 1.0
    if units == "mm":
        return 1e-3
    if units != "auto":
        raise _err(source or rig.source, None, "units",
                   f"expected 'auto', 'm' or 'mm', got {units!r}")
    c = rig.centers
    if len(c) > 1:
        spread = float(np.max(np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)))
    else:
        spread = float(np.linalg.norm(c[0]))
    if spread > MM_SPREAD_THRESHOLD:
        warnings.warn(f"{source or rig.source}: cameras span {spread:.0f} units; reading the "
                      "translations as mm (pass units='m' to override)", CalibrationWarning,
                      stacklevel=3)
        return 1e-3
    return 1.0


def scale_rig_translation(rig: Rig, scale: float) -> Rig:
    """The rig with every translation ``t`` multiplied by ``scale`` (unit change)."""
    if scale == 1.0:
        return rig
    return Rig(tuple(Camera(c.name, c.size, c.K, c.dist, c.R, c.t * scale) for c in rig),
               rig.source)


SIZE_TOLERANCE = 0.01
"""Relative footage/calibration size difference accepted with a warning by
:func:`check_image_size` (Pose2Sim's demo: 1080-wide videos, 1088-wide calibration)."""


def check_image_size(rig: Rig, camera_name: str, size: Sequence[int], source: str = "") -> Camera:
    """Check that footage of ``size`` (width, height) px fits the calibration of a camera.

    Equal sizes pass.  A difference of at most :data:`SIZE_TOLERANCE` (1 %) of the width and of
    the height passes with a :class:`CalibrationWarning` and the calibration used as it is: this
    is the Pose2Sim demo's case, where cam01/cam02 videos are 1080 wide while the calibration is
    for a 1088-wide sensor window and the 1080-wide videos reproject correctly unchanged (the
    encoder crops columns on the right).  Anything else raises.

    Parameters
    ----------
    rig : Rig
    camera_name : str
    size : (int, int)
        Footage ``(width, height)`` in pixels.
    source : str
        The footage file, for messages.

    Returns
    -------
    Camera
        The rig's camera (unchanged).

    Raises
    ------
    CalibrationError
        Unknown camera, or a size that disagrees by more than 1 %.
    """
    where = source or rig.source or "footage"
    try:
        cam = rig[camera_name]
    except KeyError as exc:
        raise _err(where, camera_name, "name", f"not in the calibration {rig.source or ''} "
                   f"(cameras: {rig.names})") from exc
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError) as exc:
        raise _err(where, camera_name, "size", f"expected (width, height), got {size!r}") from exc
    if (w, h) == cam.size:
        return cam
    ok = (abs(w - cam.width) <= SIZE_TOLERANCE * cam.width
          and abs(h - cam.height) <= SIZE_TOLERANCE * cam.height)
    msg = (f"footage is {w}×{h} px but the calibration ({rig.source or 'rig'}) is for "
           f"{cam.width}×{cam.height}")
    if not ok:
        raise _err(where, camera_name, "image size", msg)
    warnings.warn(f"{where}: camera {camera_name!r}: {msg}; within 1 %, calibration used as is",
                  CalibrationWarning, stacklevel=2)
    return cam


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
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except OSError as exc:  # a full disk, a quota: the message names the file and the cause
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise InputError(f"{path}: cannot write it ({exc.strerror or exc})") from None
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


Reader = Callable[..., Rig]
READERS: dict[str, Reader] = {}
"""Extra readers by format name; each takes a path (and optionally the keyword options of
:func:`load_rig`, which it may ignore with ``**_``) and returns a Rig."""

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


MAX_CAMERA_DISTANCE_M = 10_000.0
"""Farthest plausible camera centre from the world origin [m] (farther: a unit error)."""
MAX_DISTORTION_SQUEEZE = 4.0
"""Largest plausible ratio of the undistorted to the distorted radius at the image corner
(barrel distortion: a wide lens squeezes the periphery into the image)."""
MAX_DISTORTION_STRETCH = 2.0
"""Largest plausible ratio of the distorted to the undistorted radius at the image corner
(pincushion distortion is a few per cent in real lenses; a corner stretched more than 2× is a
broken calibration, not a lens the pinhole model with (k1, k2, p1, p2, k3) describes)."""


def distortion_problem(cam: Camera) -> str | None:
    """Why the camera's distortion is implausible over its image (None: it is plausible).

    The radial model ``r_d = r (1 + k1 r² + k2 r⁴ + k3 r⁶)`` must grow monotonically from the
    centre until it reaches the image's farthest corner (normalised radius ``r_c``), and the
    ray that lands on that corner must lie within :data:`MAX_DISTORTION_SQUEEZE` (inside)
    and :data:`MAX_DISTORTION_STRETCH` (outside) of it.
    """
    k1, k2, p1, p2, k3 = (float(v) for v in cam.dist)
    if max(abs(p1), abs(p2)) > 0.5:
        return f"tangential coefficients (p1, p2) = ({p1:g}, {p2:g}) are implausible (|p| > 0.5)"
    (fx, _, cx), (_, fy, cy) = cam.K[0], cam.K[1]
    w, h = cam.size
    corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]])
    rc = float(np.max(np.hypot((corners[:, 0] - cx) / fx, (corners[:, 1] - cy) / fy)))
    r = np.linspace(0.0, MAX_DISTORTION_SQUEEZE * rc, 4001)
    r2 = r * r
    rd = r * (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3)))
    reach = np.flatnonzero(rd >= rc)
    end = int(reach[0]) if reach.size else len(r)
    coeffs = f"(k1, k2, k3) = ({k1:g}, {k2:g}, {k3:g})"
    if np.any(np.diff(rd[:end]) <= 0) or not reach.size:
        return (f"radial distortion {coeffs} is not monotonic over the image (it folds back "
                f"before the image corner, normalised radius {rc:.3g})")
    if rc > MAX_DISTORTION_STRETCH * r[end]:
        return (f"radial distortion {coeffs} is implausible: it maps a ray at normalised "
                f"radius {r[end]:.3g} to the image corner at {rc:.3g} (more than "
                f"{MAX_DISTORTION_STRETCH:g}× stretched)")
    return None


def check_plausible(cam: Camera, path: Path | str) -> None:
    """Refuse a camera whose distortion is absurd over its image or which stands farther than
    :data:`MAX_CAMERA_DISTANCE_M` from the world origin (translations in metres).

    Raises
    ------
    CalibrationError
        Naming the file and the camera.
    """
    problem = distortion_problem(cam)
    if problem is not None:
        raise _err(path, cam.name, "distortions", problem)
    far = float(np.linalg.norm(cam.center))
    if not far <= MAX_CAMERA_DISTANCE_M:
        raise _err(path, cam.name, "translation",
                   f"the camera centre is {far:.3g} m from the world origin (at most "
                   f"{MAX_CAMERA_DISTANCE_M:g} m is plausible: a wrong unit or a broken "
                   "calibration)")


def _call_reader(reader: Reader, path: Path, options: dict[str, Any]) -> Rig:
    params = inspect.signature(reader).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return reader(path, **options)
    names = {p.name for p in params}
    return reader(path, **{k: v for k, v in options.items() if k in names})


def load_rig(path: str | os.PathLike[str], *, size: Sequence[int] | None = None,
             qca_distortion: str = "raw", units: str = "auto") -> Rig:
    """Read any supported calibration file → Rig (format picked from the path).

    Sniffing: ``*.toml`` → Calib.toml; ``*.qca.txt`` or XML with ``<calibration>`` → Qualisys;
    ``intri.yml``/``extri.yml`` (or their folder, or OpenCV YAML with ``K_``/``Rot_`` keys) →
    EasyMocap; ``*.cal`` or a folder of them (or holding ``CALIB/``) → Bouguet.

    Parameters
    ----------
    path : path
        Calibration file or folder.
    size : (int, int), optional
        Image (width, height) px for formats that do not store it (Bouguet ``.cal``: default
        640×480; EasyMocap without ``W_``/``H_``: default ``2c + 1``); ignored otherwise.
    qca_distortion : {"raw", "div64"}
        Qualisys distortion reading (see :func:`swarmcap.io.calib_formats.read_qca`).
    units : {"auto", "m", "mm"}
        Translation unit of the metre formats (toml, EasyMocap); see :func:`length_scale`.
        Qualisys and Bouguet files are always mm.

    Returns
    -------
    Rig
        Translations in metres, OpenCV cameras, world as in the file (Z up expected).
    """
    path = Path(path)
    if not path.exists():
        raise CalibrationError(f"{path}: calibration file not found")
    if not path.is_dir():  # a named pipe or a device is refused before a sniffer opens it
        from swarmcap.io.text import check_regular_file

        check_regular_file(path, "calibration file", CalibrationError)
    fmt = detect_format(path)
    options: dict[str, Any] = {"size": size, "qca_distortion": qca_distortion, "units": units}
    if fmt == "toml":
        rig = read_toml(path, units=units)
    else:
        rig = _call_reader(READERS[fmt], path, options)
    for cam in rig:
        check_plausible(cam, path)
    return rig
