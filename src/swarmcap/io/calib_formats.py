"""Calibration formats beside Pose2Sim's ``Calib.toml``: EasyMocap YAML, Qualisys, Bouguet.

Importing this module registers its readers with :func:`swarmcap.io.calibration.register_reader`
so that :func:`swarmcap.io.calibration.load_rig` finds them by sniffing the path.  Every reader
returns a :class:`~swarmcap.camera.Rig` in swarmcap's conventions: OpenCV cameras
``x_cam = R @ X + t`` (R, t world → camera), translations in **metres**, world Z up, pixel
origin at the centre of the top-left pixel, distortion ``(k1, k2, p1, p2, k3)``.

Formats and their units
-----------------------
EasyMocap ``intri.yml`` + ``extri.yml`` (OpenCV FileStorage YAML)
    ``names`` (list of camera names); ``K_<cam>`` (3×3 px), ``dist_<cam>`` (1×5 or 1×4),
    optional ``H_<cam>``/``W_<cam>`` (image height/width, px) in ``intri.yml``;
    ``R_<cam>`` (Rodrigues 3×1, rad) and/or ``Rot_<cam>`` (3×3), ``T_<cam>`` (3×1) in
    ``extri.yml``.  Translation in **metres** (EasyMocap's unit), read with ``units="auto"``
    (see :func:`swarmcap.io.calibration.length_scale`).  Image size: ``W_``/``H_`` when present,
    else the ``size`` argument, else ``(round(2 cx + 1), round(2 cy + 1))`` (the size whose
    centre is the principal point, as the pixel origin is the centre of the top-left pixel).
Qualisys ``.qca.txt`` (QTM XML export; read only)
    Camera position in **mm**; rotation rows are the camera axes in Qualisys's camera
    convention (y up, z backward); intrinsics in 1/64 px; see :func:`read_qca`.
Bouguet ``.cal`` (Caltech toolbox; HumanEva, PARSEC bodytrack)
    25 whitespace-separated numbers ``fc(2) cc(2) alpha_c kc(5) Rc(9, row-major) Tc(3) omc(3)``,
    ``Tc`` in **mm**; no image size in the file; see :func:`read_bouguet`.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from swarmcap.camera import CalibrationError, Camera, Rig, is_rotation, rodrigues_to_matrix
from swarmcap.io.calibration import (
    _err,
    _numbers,
    atomic_write_bytes,
    length_scale,
    make_camera,
    register_reader,
    scale_rig_translation,
)
from swarmcap.io.text import read_text
from swarmcap.paths import check_name

__all__ = [
    "BOUGUET_DEFAULT_SIZE",
    "read_bouguet",
    "read_bouguet_folder",
    "read_easymocap",
    "read_qca",
    "write_easymocap",
]

QcaDistortion = Literal["raw", "div64"]

BOUGUET_DEFAULT_SIZE = (640, 480)
"""Image size (w, h) px assumed for ``.cal`` files, which do not store it (PARSEC, HumanEva)."""


def _size_arg(size: Any, path: Path | str, camera: str | None) -> tuple[int, int] | None:
    if size is None:
        return None
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError) as exc:
        raise _err(path, camera, "size", f"expected (width, height), got {size!r}") from exc
    if w <= 0 or h <= 0:
        raise _err(path, camera, "size", f"expected positive (width, height), got {(w, h)}")
    return w, h


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _check_rotation(path: Path | str, camera: str, field: str, R: np.ndarray) -> None:
    if not is_rotation(R, 1e-5):
        err = float(np.abs(R @ R.T - np.eye(3)).max())
        raise _err(path, camera, field, f"not a rotation matrix (max |R R^T - I| = {err:.2e}, "
                   f"det = {np.linalg.det(R):.6f}): {R.tolist()}")


# ==================================================================== EasyMocap (OpenCV YAML)
def _cv_message(exc: BaseException) -> str:
    cause = exc.__cause__ if isinstance(exc, SystemError) and exc.__cause__ else exc
    msg = _one_line(str(cause))
    m = re.search(r"in function '\((\d+)\): (.*)'$", msg)
    if m:  # parser errors: "... in function '(15): Missing , between the elements'"
        return f"line {m.group(1)}: {m.group(2)}"
    m = re.search(r"error: \(-?\d+:([^)]*)\) (.*)$", msg)
    return f"{m.group(1)}: {m.group(2)}" if m else msg


def _open_fs(path: Path) -> Any:
    import cv2

    text = read_text(path, "calibration file", error=CalibrationError)
    if not text.strip():
        raise CalibrationError(f"{path}: empty file")
    if "\x00" in text:
        raise CalibrationError(f"{path}: not a text file (holds NUL bytes)")
    try:
        fs = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except (cv2.error, SystemError) as exc:
        raise CalibrationError(f"{path}: not a valid OpenCV YAML file: {_cv_message(exc)}") from exc
    if not fs.isOpened():
        raise CalibrationError(f"{path}: could not be parsed as OpenCV YAML")
    if not fs.root().isMap():  # getNode() on any other root raises cv2.error
        raise CalibrationError(f"{path}: expected OpenCV YAML with keys (names, K_<cam> ...) "
                               "at the top level")
    return fs


_FS_MAX_SIDE = 64
"""Largest rows/cols accepted in an EasyMocap matrix (they hold 3×3, 3×1 and 1×5)."""


def _fs_number(node: Any) -> float | None:
    """A numeric FileNode's value, or None when it is not a number."""
    if node.isInt() or node.isReal():
        return float(node.real())
    return None


def _fs_mat(fs: Any, path: Path, camera: str, key: str, required: bool = True) -> Any:
    """An ``!!opencv-matrix`` (rows, cols, dt, data) or a list of numbers → ndarray.

    The matrix is decoded node by node rather than with ``FileNode.mat()``, which aborts the
    process (C++ ``std::terminate``) on some malformed matrices, e.g. a ``data`` list shorter
    than ``rows × cols``.
    """
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        if required:
            raise _err(path, camera, key, "missing")
        return None
    if node.isMap():
        parts = {k: node.getNode(k) for k in ("rows", "cols", "dt", "data")}
        if any(parts[k].empty() for k in ("rows", "cols", "data")):
            raise _err(path, camera, key, "malformed matrix: an !!opencv-matrix needs rows, "
                       "cols, dt and data")
        r, c = _fs_number(parts["rows"]), _fs_number(parts["cols"])
        if (r is None or c is None or not (0 < r <= _FS_MAX_SIDE and 0 < c <= _FS_MAX_SIDE)
                or r != int(r) or c != int(c)):
            raise _err(path, camera, key, f"malformed matrix: rows and cols must be whole "
                       f"numbers 1 to {_FS_MAX_SIDE}")
        dt = parts["dt"]
        if not dt.empty() and not (dt.isString() and dt.string().strip() in
                                   ("d", "f", "i", "u", "s", "w", "c", "1d", "1f")):
            raise _err(path, camera, key, "malformed matrix: dt must be a one-channel type "
                       "such as d")
        data = parts["data"]
        if not data.isSeq():
            raise _err(path, camera, key, "malformed matrix: data must be a list of numbers")
        n = int(data.size())
        if n != int(r) * int(c):
            raise _err(path, camera, key, f"malformed matrix: {n} data values for "
                       f"{int(r)}×{int(c)}")
        vals = [_fs_number(data.at(i)) for i in range(n)]
        if any(v is None for v in vals):
            raise _err(path, camera, key, "malformed matrix: data must be a list of numbers")
        return np.asarray(vals, dtype=np.float64).reshape(int(r), int(c))
    if node.isSeq():
        if node.size() > _FS_MAX_SIDE * _FS_MAX_SIDE:
            raise _err(path, camera, key, f"expected at most {_FS_MAX_SIDE ** 2} values")
        seq = [_fs_number(node.at(i)) for i in range(node.size())]
        if any(v is None for v in seq):
            raise _err(path, camera, key, "expected a list of numbers")
        return np.asarray(seq, dtype=np.float64)
    v = _fs_number(node)
    if v is None:
        raise _err(path, camera, key, "expected an !!opencv-matrix or a list of numbers")
    return np.asarray([v], dtype=np.float64)


def _fs_int(fs: Any, path: Path, camera: str, key: str) -> int | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        return None
    if not (node.isInt() or node.isReal()):
        raise _err(path, camera, key, "expected a whole number of pixels")
    val = node.real()
    if not math.isfinite(val) or val <= 0 or val != round(val):
        raise _err(path, camera, key, f"expected a positive whole number of pixels, got {val}")
    return int(val)


def _fs_names(fs: Any, path: Path) -> list[str]:
    node = fs.getNode("names")
    if node.empty() or node.isNone():
        raise _err(path, None, "names", "missing (EasyMocap files list the cameras in 'names')")
    if not node.isSeq() or node.size() == 0:
        raise _err(path, None, "names", "expected a non-empty list of camera names")
    names = []
    for i in range(node.size()):
        item = node.at(i)
        if item.isString():
            names.append(item.string())
        elif item.isInt():
            names.append(str(int(item.real())))
        else:
            raise _err(path, None, "names", f"item {i} is not a string")
        check_name(names[-1], f"{path}: names: camera")
    return names


def _easymocap_pair(path: Path) -> tuple[Path, Path]:
    """(intri.yml, extri.yml) for a folder or either file of an EasyMocap pair."""
    if path.is_dir():
        for ext in (".yml", ".yaml"):
            intri, extri = path / f"intri{ext}", path / f"extri{ext}"
            if intri.exists() and extri.exists():
                return intri, extri
        for ext in (".yml", ".yaml"):
            intri, extri = path / f"intri{ext}", path / f"extri{ext}"
            if intri.exists() or extri.exists():
                path = intri if intri.exists() else extri  # the pair check below names it
                break
        else:
            raise CalibrationError(f"{path}: folder has no intri.yml + extri.yml pair")
    name = path.name
    if "intri" in name:
        intri, extri = path, path.with_name(name.replace("intri", "extri"))
    elif "extri" in name:
        intri, extri = path.with_name(name.replace("extri", "intri")), path
    else:
        raise CalibrationError(f"{path}: EasyMocap files are named intri.yml and extri.yml")
    for p in (intri, extri):
        if not p.exists():
            raise CalibrationError(f"{p}: missing; EasyMocap needs both intri.yml and extri.yml "
                                   f"(given {path})")
    return intri, extri


def read_easymocap(path: str | os.PathLike[str], *, size: Sequence[int] | None = None,
                   units: str = "auto", **_: Any) -> Rig:
    """Read an EasyMocap ``intri.yml`` + ``extri.yml`` pair (OpenCV FileStorage YAML).

    Parameters
    ----------
    path : path
        ``intri.yml``, ``extri.yml`` (the other file is found beside it) or their folder.
    size : (int, int), optional
        Image ``(width, height)`` px for cameras without ``W_<cam>``/``H_<cam>`` keys.  Without
        it such a camera gets ``(round(2 cx + 1), round(2 cy + 1))``: EasyMocap does not store
        the image size, and the principal point is near the image centre ``((w-1)/2, (h-1)/2)``
        in the pixel-centre convention.  Check it against the footage with
        :func:`swarmcap.io.calibration.check_image_size`.
    units : {"auto", "m", "mm"}
        Unit of ``T_<cam>``.  EasyMocap uses metres; ``"auto"`` takes metres unless the rig is
        implausibly large for metres (see :func:`swarmcap.io.calibration.length_scale`).

    Returns
    -------
    Rig
        Cameras in the order of ``names`` (intri's list; extri must hold every camera).
        ``Rot_<cam>`` (3×3) is used when present and must agree with ``R_<cam>`` (Rodrigues)
        within 1e-6; otherwise ``R_<cam>`` is used.
    """
    intri_p, extri_p = _easymocap_pair(Path(path))
    fi, fe = _open_fs(intri_p), _open_fs(extri_p)
    names = _fs_names(fi, intri_p)
    enames = _fs_names(fe, extri_p)
    missing = [n for n in names if n not in enames]
    if missing:
        raise _err(extri_p, missing[0], "names", f"camera listed in {intri_p.name} is missing "
                   f"from {extri_p.name} (which lists {enames})")
    user_size = _size_arg(size, intri_p, None)
    cams = []
    for n in names:
        K = _numbers(intri_p, n, f"K_{n}", _fs_mat(fi, intri_p, n, f"K_{n}"), (3, 3))
        d = _fs_mat(fi, intri_p, n, f"dist_{n}").ravel()
        if d.size not in (4, 5, 8):
            raise _err(intri_p, n, f"dist_{n}", f"expected 4, 5 or 8 values, got {d.size}")
        dist = _numbers(intri_p, n, f"dist_{n}", d, (d.size,))
        w, h = _fs_int(fi, intri_p, n, f"W_{n}"), _fs_int(fi, intri_p, n, f"H_{n}")
        if (w is None) != (h is None):
            raise _err(intri_p, n, f"W_{n}" if w is None else f"H_{n}",
                       "missing (give both W_ and H_ or neither)")
        if w is not None and h is not None:
            cam_size = (w, h)
        elif user_size is not None:
            cam_size = user_size
        else:
            cam_size = (max(1, round(2 * K[0, 2] + 1)), max(1, round(2 * K[1, 2] + 1)))
        rot = _fs_mat(fe, extri_p, n, f"Rot_{n}", required=False)
        rv = _fs_mat(fe, extri_p, n, f"R_{n}", required=rot is None)
        R_from_rv = None
        if rv is not None:
            R_from_rv = rodrigues_to_matrix(_numbers(extri_p, n, f"R_{n}", rv.ravel(), (3,)))
        if rot is not None:
            R = _numbers(extri_p, n, f"Rot_{n}", rot, (3, 3))
            _check_rotation(extri_p, n, f"Rot_{n}", R)
            if R_from_rv is not None and np.abs(R - R_from_rv).max() > 1e-6:
                raise _err(extri_p, n, f"R_{n}", "Rodrigues vector disagrees with "
                           f"Rot_{n} by {np.abs(R - R_from_rv).max():.2e} (> 1e-6)")
        else:
            assert R_from_rv is not None
            R = R_from_rv
        t = _numbers(extri_p, n, f"T_{n}", _fs_mat(fe, extri_p, n, f"T_{n}").ravel(), (3,))
        cams.append(make_camera(extri_p, n, cam_size, K, dist, R, t))
    rig = Rig(tuple(cams), str(intri_p.parent))
    return scale_rig_translation(rig, length_scale(rig, units, str(extri_p)))


def _yaml_text(fs_write: Any) -> bytes:
    text: str = fs_write.releaseAndGetString()
    # EasyMocap and OpenCV 4 expect the classic header; OpenCV 5 writes "%YAML 1.2".
    text = re.sub(r"\A%YAML[ :]1\.\d", "%YAML:1.0", text)
    return text.encode("utf-8")


def write_easymocap(rig: Rig, folder: str | os.PathLike[str]) -> tuple[Path, Path]:
    """Write ``folder/intri.yml`` and ``folder/extri.yml`` in EasyMocap's layout, atomically.

    ``intri.yml``: ``names``, ``K_<cam>`` (3×3 px), ``dist_<cam>`` (1×5), ``H_<cam>``,
    ``W_<cam>`` (px).  ``extri.yml``: ``names``, ``R_<cam>`` (Rodrigues 3×1, rad), ``Rot_<cam>``
    (3×3), ``T_<cam>`` (3×1, **m**), all world → camera.  Doubles are written with 17
    significant digits, so reading back gives the same K, dist, R (from ``Rot_``) and t.

    Returns
    -------
    (Path, Path)
        The intri and extri paths.
    """
    import cv2

    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise CalibrationError(f"{folder}: exists and is not a folder")
    for c in rig:
        if not re.fullmatch(r"[A-Za-z0-9_\-]+", c.name):
            raise _err(folder, c.name, "name", "EasyMocap keys (K_<name>) need a name of "
                       "letters, digits, '_' or '-'")
    flags = cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY
    fi = cv2.FileStorage("intri.yml", flags)
    fe = cv2.FileStorage("extri.yml", flags)
    for fs in (fi, fe):
        fs.startWriteStruct("names", cv2.FileNode_SEQ)
        for c in rig:
            fs.write("", c.name)
        fs.endWriteStruct()
    for c in rig:
        fi.write(f"K_{c.name}", np.ascontiguousarray(c.K))
        fi.write(f"dist_{c.name}", np.ascontiguousarray(c.dist.reshape(1, 5)))
        fi.write(f"H_{c.name}", int(c.height))
        fi.write(f"W_{c.name}", int(c.width))
        fe.write(f"R_{c.name}", np.ascontiguousarray(c.rvec.reshape(3, 1)))
        fe.write(f"Rot_{c.name}", np.ascontiguousarray(c.R))
        fe.write(f"T_{c.name}", np.ascontiguousarray(c.t.reshape(3, 1)))
    intri, extri = folder / "intri.yml", folder / "extri.yml"
    atomic_write_bytes(intri, _yaml_text(fi))
    atomic_write_bytes(extri, _yaml_text(fe))
    return intri, extri


def _sniff_easymocap(path: Path) -> bool:
    if path.is_dir():  # one of the pair is enough: the reader names the missing one
        return any((path / f"{n}{e}").exists() for n in ("intri", "extri")
                   for e in (".yml", ".yaml"))
    if path.suffix.lower() not in (".yml", ".yaml"):
        return False
    if "intri" in path.name or "extri" in path.name:
        return True
    head = path.read_text(encoding="utf-8", errors="replace")[:4096]
    return head.startswith("%YAML") and re.search(r"^(K|Rot|T)_\S+:", head, re.M) is not None


# ==================================================================== Qualisys .qca.txt
_QCA_DIST_KEYS = ("radialDistortion1", "radialDistortion2", "tangentalDistortion1",
                  "tangentalDistortion2", "radialDistortion3")


def read_qca(path: str | os.PathLike[str], *, qca_distortion: QcaDistortion = "raw",
             **_: Any) -> Rig:
    """Read a Qualisys QTM calibration export (``.qca.txt``, XML).

    Conversion (as Pose2Sim converts it: reproduces the K, R, t of its
    ``Calib_qualisys.toml`` for its demo trial to ~1e-15):

    - ``<transform>`` ``x, y, z`` is the camera centre C in **mm** in the lab frame (Z up)
      → metres; ``r11..r33`` is a matrix M whose rows are the camera axes in the world in
      Qualisys's camera convention (y up, z backward).  Hence ``R = diag(1, -1, -1) @ M``
      (world → OpenCV camera) and ``t = -R @ C``.
    - ``<intrinsic>`` is in 1/64 px: ``fx = focalLengthU / 64``, ``fy = focalLengthV / 64``,
      ``cx = centerPointU / 64 - fov_video.left``, ``cy = centerPointV / 64 - fov_video.top``.
    - Image size from ``fov_video``: ``(right - left + 1, bottom - top + 1)``.
    - Distortion ``(k1, k2, p1, p2, k3)`` = ``radialDistortion1, radialDistortion2,
      tangentalDistortion1, tangentalDistortion2, radialDistortion3``.

    Parameters
    ----------
    path : path
        The ``.qca.txt`` file.
    qca_distortion : {"raw", "div64"}
        ``"raw"`` (default) takes the distortion values as they are; ``"div64"`` divides them by
        64 as Pose2Sim's converter does.  Raw is the default because distortion coefficients are
        dimensionless (they act on normalised image coordinates, not on pixels), so the 1/64 px
        unit of the focal length and centre does not apply to them, and because an independent
        checkerboard calibration of the same cameras (``Calib_scene.toml``) gives k1 ≈ -0.05,
        k2 ≈ 0.15 like the raw values, where div64 gives k1 ≈ -0.0007 (almost no distortion).
        On the Pose2Sim demo the choice moves points by < 1 px near the image centre and by
        3-10 px in the image corners; reprojecting Pose2Sim's own triangulation (made with the
        div64 reading) cannot tell them apart (medians within 0.25 px).

    Returns
    -------
    Rig
        Active cameras (``active != "0"``) in file order, named by their ``serial``.
    """
    path = Path(path)
    if qca_distortion not in ("raw", "div64"):
        raise _err(path, None, "qca_distortion",
                   f"expected 'raw' or 'div64', got {qca_distortion!r}")
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except ET.ParseError as exc:
        raise CalibrationError(f"{path}: not valid XML: {_one_line(str(exc))}") from exc
    except RecursionError:
        raise CalibrationError(f"{path}: not valid XML: nested too deeply") from None
    except (LookupError, ValueError) as exc:  # e.g. an unknown encoding in <?xml ...?>
        raise CalibrationError(f"{path}: not valid XML: {_one_line(str(exc))}") from None
    if root.tag != "calibration":
        raise CalibrationError(f"{path}: root element is <{root.tag}>, expected <calibration> "
                               "(Qualisys .qca.txt)")
    cams = []
    elems = root.findall("./cameras/camera")
    if not elems:
        raise CalibrationError(f"{path}: no <cameras><camera> elements")
    for i, el in enumerate(elems):
        name = el.get("serial") or f"camera{i + 1}"
        if el.get("active", "1").strip() == "0":
            continue

        def num(elem_name: str, attr: str, el: ET.Element = el, name: str = name) -> float:
            sub = el.find(elem_name)
            if sub is None:
                raise _err(path, name, elem_name, "missing element")
            raw = sub.get(attr)
            if raw is None:
                raise _err(path, name, f"{elem_name}.{attr}", "missing attribute")
            try:
                val = float(raw)
            except ValueError as exc:
                raise _err(path, name, f"{elem_name}.{attr}", f"not a number: {raw!r}") from exc
            if not math.isfinite(val):
                raise _err(path, name, f"{elem_name}.{attr}", f"NaN or infinite: {raw!r}")
            return val

        rot = el.get("viewrotation", "0").strip()
        if rot not in ("0", ""):
            raise _err(path, name, "viewrotation",
                       f"rotated camera views ({rot}°) are not supported")
        left, top = num("fov_video", "left"), num("fov_video", "top")
        right, bottom = num("fov_video", "right"), num("fov_video", "bottom")
        w, h = right - left + 1, bottom - top + 1
        if w <= 0 or h <= 0 or w != round(w) or h != round(h):
            raise _err(path, name, "fov_video", f"bad window {left}..{right} × {top}..{bottom}")
        intr = el.find("intrinsic")
        if intr is None:
            raise _err(path, name, "intrinsic", "missing element")
        if intr.get("skew") is not None and num("intrinsic", "skew") != 0.0:
            raise _err(path, name, "intrinsic.skew", "non-zero skew is not supported")
        fx, fy = num("intrinsic", "focalLengthU") / 64, num("intrinsic", "focalLengthV") / 64
        cx = num("intrinsic", "centerPointU") / 64 - left
        cy = num("intrinsic", "centerPointV") / 64 - top
        K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        dvals = [num("intrinsic", k) if (k != "radialDistortion3" or intr.get(k) is not None)
                 else 0.0 for k in _QCA_DIST_KEYS]
        k1, k2, p1, p2, k3 = dvals
        dist = np.array([k1, k2, p1, p2, k3])
        if qca_distortion == "div64":
            dist = dist / 64
        M = np.array([[num("transform", f"r{a}{b}") for b in (1, 2, 3)] for a in (1, 2, 3)])
        C = np.array([num("transform", k) for k in ("x", "y", "z")]) / 1000.0
        R = np.diag([1.0, -1.0, -1.0]) @ M
        _check_rotation(path, name, "transform.r11..r33", M)
        cams.append(make_camera(path, name, (int(w), int(h)), K, dist, R, -R @ C))
    if not cams:
        raise CalibrationError(f"{path}: no active cameras")
    return Rig(tuple(cams), str(path))


def _sniff_qca(path: Path) -> bool:
    if not path.is_file():
        return False
    name = path.name.lower()
    if name.endswith(".qca.txt") or name.endswith(".qca"):
        return True
    if path.suffix.lower() not in (".txt", ".xml"):
        return False
    with path.open("rb") as fh:
        head = fh.read(2048).lower()
    return b"<calibration" in head


# ==================================================================== Bouguet .cal
_BOUGUET_FIELDS: tuple[tuple[str, int], ...] = (
    ("fc", 2), ("cc", 2), ("alpha_c", 1), ("kc", 5), ("Rc_ext", 9), ("Tc_ext", 3),
    ("omc_ext", 3))


def read_bouguet(path: str | os.PathLike[str], *, size: Sequence[int] | None = None,
                 name: str | None = None, **_: Any) -> Camera:
    """Read one Bouguet (Caltech toolbox) ``.cal`` file → :class:`Camera`.

    The file holds 25 whitespace-separated numbers: ``fc`` (fx, fy px), ``cc`` (cx, cy px),
    ``alpha_c`` (skew, K[0, 1] = alpha_c·fx), ``kc`` (k1, k2, p1, p2, k3 — OpenCV's order),
    ``Rc_ext`` (3×3 world → camera, row-major), ``Tc_ext`` (world → camera, **mm** → converted
    to metres) and ``omc_ext`` (Rodrigues vector of Rc_ext, which must agree within 1e-6).
    Bouguet's pixel origin is the centre of the top-left pixel, the same as swarmcap's, so
    ``cc`` is used unchanged.

    Parameters
    ----------
    path : path
        The ``.cal`` file (HumanEva, PARSEC bodytrack ``CALIB/CameraN.cal``).
    size : (int, int), optional
        Image ``(width, height)`` px; the file does not store it.  Default
        :data:`BOUGUET_DEFAULT_SIZE` = (640, 480), the size of PARSEC bodytrack and HumanEva
        footage.
    name : str, optional
        Camera name; default the file stem (``Camera1``).
    """
    path = Path(path)
    name = name or path.stem
    tokens = read_text(path, f"camera {name!r}", encoding="ascii",
                       error=CalibrationError).split()
    n_expected = sum(n for _, n in _BOUGUET_FIELDS)
    if len(tokens) != n_expected:
        raise _err(path, name, "values", f"expected {n_expected} numbers "
                   "(fc 2, cc 2, alpha_c 1, kc 5, Rc_ext 9, Tc_ext 3, omc_ext 3), "
                   f"got {len(tokens)}")
    vals: dict[str, np.ndarray] = {}
    pos = 0
    for fld, n in _BOUGUET_FIELDS:
        chunk = tokens[pos:pos + n]
        try:
            arr = np.array([float(x) for x in chunk])
        except ValueError as exc:
            raise _err(path, name, fld, f"not a number in {chunk}") from exc
        vals[fld] = _numbers(path, name, fld, arr, (n,))
        pos += n
    fx, fy = vals["fc"]
    cx, cy = vals["cc"]
    K = np.array([[fx, vals["alpha_c"][0] * fx, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    R = vals["Rc_ext"].reshape(3, 3)
    _check_rotation(path, name, "Rc_ext", R)
    cam_size = _size_arg(size, path, name) or BOUGUET_DEFAULT_SIZE
    cam = make_camera(path, name, cam_size, K, vals["kc"], R, vals["Tc_ext"] / 1000.0)
    R_om = rodrigues_to_matrix(vals["omc_ext"])
    err = float(np.abs(R_om - R).max())
    if err > 1e-6:
        raise _err(path, name, "omc_ext", f"Rodrigues vector disagrees with Rc_ext by {err:.2e} "
                   "(> 1e-6)")
    return cam


def _natural_key(p: Path) -> list[Any]:
    return [int(s) if s.isdigit() else s.lower() for s in re.split(r"(\d+)", p.stem)]


def _cal_folder(path: Path) -> Path | None:
    for d in (path, path / "CALIB", path / "calib"):
        if d.is_dir() and any(d.glob("*.cal")):
            return d
    return None


def read_bouguet_folder(path: str | os.PathLike[str], *, size: Sequence[int] | None = None,
                        **_: Any) -> Rig:
    """Read a folder of Bouguet ``.cal`` files (e.g. PARSEC ``CALIB/``) → :class:`Rig`.

    ``path`` may be the folder of ``.cal`` files, a dataset folder holding ``CALIB/``, or one
    ``.cal`` file (a one-camera rig).  Cameras are named by their file stems, in natural order
    (``Camera2`` before ``Camera10``); all get ``size`` (default (640, 480)); see
    :func:`read_bouguet`.
    """
    path = Path(path)
    if path.is_file():
        return Rig((read_bouguet(path, size=size),), str(path))
    folder = _cal_folder(path)
    if folder is None:
        raise CalibrationError(f"{path}: no .cal files")
    files = sorted(folder.glob("*.cal"), key=_natural_key)
    return Rig(tuple(read_bouguet(f, size=size) for f in files), str(folder))


def _sniff_bouguet(path: Path) -> bool:
    if path.is_dir():
        return _cal_folder(path) is not None
    return path.suffix.lower() == ".cal"


# ==================================================================== registration
register_reader("qualisys", _sniff_qca, read_qca)
register_reader("easymocap", _sniff_easymocap, read_easymocap)
register_reader("bouguet", _sniff_bouguet, read_bouguet_folder)

