"""Reader for the Intel/PARSEC ``bodytrack`` data sets (e.g. ``sequenceB_2``).

The format is documented in ``docs/formats/PARSEC.md`` (a copy of the data set's FORMAT.md);
this module implements its sections 1–5:

- images ``CAMn/image%04d.bmp`` (grey 640×480, row 0 = top) and PARSEC's own foreground
  maps ``FGn/image%04d.bmp`` (0/255, any nonzero = foreground), ``n`` = 1…C;
- the calibration ``CALIB/Cameran.cal`` (Bouguet), read with
  :func:`swarmcap.io.calibration.load_rig` (translations converted from mm to **m**);
- the body model ``BodyShapeParameters.txt``: 10 truncated elliptic cones
  (:class:`ParsecBody`, converted to **m**);
- the 31-DOF pose vector (``InitialPose.txt``, the lines of ``poses.txt``): radians and
  **mm** as in the files; :func:`parsec_fk` gives the parts' drawing transforms in **m**;
- the tracker's edge map (:func:`parsec_edge_map`, docs/formats/PARSEC.md §2).

World frame: PARSEC's, z up, floor at z ≈ 0, in metres here (the files' mm / 1000).  It is
used unchanged as our world frame (Z up).

Pose vector layout (docs/formats/PARSEC.md §5; ``E(a, b, c) = Rz(c)·Rx(a)·Ry(b)``): 0–2 pelvis
rotation, 3–5 pelvis translation [mm], 6–8 left hip, 9 left knee, 10–12 right hip, 13 right knee,
14–15 left clavicle, 16–18 left shoulder, 19 left elbow, 20–21 right clavicle, 22–24 right
shoulder, 25 right elbow, 26–27 thorax, 28–30 head.  Joint rotations enter inverted.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.camera import Camera
from swarmcap.errors import InputError
from swarmcap.io.text import read_text
from swarmcap.rotations import axis_rotation, homogeneous

FloatArray = NDArray[np.float64]

N_DOF = 31
"""Length of the PARSEC pose vector."""

PART_NAMES = ("torso", "left_thigh", "left_shin", "right_thigh", "right_shin",
              "left_upper_arm", "left_lower_arm", "right_upper_arm", "right_lower_arm", "head")
"""The 10 body parts in the file's order ("left"/"right" as named in the PARSEC source)."""

# index into the lengths L0..L17 used as each part's cone length, and its sign
_PART_LENGTH = ((0, 1.0), (2, 1.0), (3, 1.0), (6, 1.0), (7, 1.0),
                (10, -1.0), (11, -1.0), (14, -1.0), (15, -1.0), (17, 1.0))

_X90 = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
_X180 = np.diag([1.0, -1.0, -1.0])
_X270 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
_Y90 = np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]])
_Y180 = np.diag([-1.0, 1.0, -1.0])
_Z180 = np.diag([-1.0, -1.0, 1.0])
_Q = _X90 @ _Z180 @ _Y90


@dataclass(frozen=True)
class ParsecBody:
    """The PARSEC body model: 10 truncated elliptic cones (``BodyShapeParameters.txt``).

    Attributes
    ----------
    radii : ndarray (10, 2) float64
        ``(r_bottom, r_top)`` per part [m], at local z = 0 and z = length.
    scale : ndarray (10, 2) float64
        ``(sx, sy)`` cross-section scale per part (semi-axes ``r·sx`` along local x and
        ``r·sy`` along local y); not inherited by child parts.
    lengths : ndarray (18,) float64
        ``L0 … L17`` [m] (docs/formats/PARSEC.md §4 table).
    """

    radii: FloatArray
    scale: FloatArray
    lengths: FloatArray

    def part_length(self, k: int) -> float:
        """Signed cone length of part ``k`` [m] (arms are negative: they extend along −z)."""
        i, s = _PART_LENGTH[k]
        return float(s * self.lengths[i])


def read_body(path: str | os.PathLike[str]) -> ParsecBody:
    """Read ``BodyShapeParameters.txt`` (58 numbers, mm) → :class:`ParsecBody` (m).

    Raises
    ------
    InputError
        Missing file or not 58 numbers.
    """
    v = _read_numbers(path, 58, "body shape")
    p = v[:40].reshape(10, 4)
    return ParsecBody(radii=p[:, :2] / 1000.0, scale=p[:, 2:4].copy(), lengths=v[40:] / 1000.0)


def read_poses(path: str | os.PathLike[str]) -> FloatArray:
    """Read a PARSEC pose file (``InitialPose.txt`` or ``poses.txt``).

    Returns
    -------
    ndarray (T, 31) float64
        One pose per frame, in the file's units (rad; translation 3–5 in **mm**).

    Raises
    ------
    InputError
        Missing file, or a count of numbers that is not a multiple of 31.
    """
    v = _read_numbers(path, None, "pose")
    if v.size == 0 or v.size % N_DOF:
        raise InputError(f"{path}: pose file holds {v.size} numbers, expected a multiple of "
                         f"{N_DOF}")
    return v.reshape(-1, N_DOF)


def _read_numbers(path: str | os.PathLike[str], n: int | None, what: str) -> FloatArray:
    p = Path(path)
    text = read_text(p, f"the {what} file", encoding="ascii")
    try:
        v = np.array([float(t) for t in text.split()], np.float64)
    except ValueError as exc:
        raise InputError(f"{p}: {what} file: not a list of numbers ({exc})") from exc
    if n is not None and v.size != n:
        raise InputError(f"{p}: {what} file holds {v.size} numbers, expected {n}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{p}: {what} file holds non-finite numbers")
    return v


# ---------------------------------------------------------------------------- kinematics
def euler_zxy(a: float, b: float, c: float) -> FloatArray:
    """PARSEC's ``E(a, b, c) = Rz(c)·Rx(a)·Ry(b)`` (angles about X, Y, Z [rad]) → (3, 3)."""
    return axis_rotation(2, c) @ axis_rotation(0, a) @ axis_rotation(1, b)



def parsec_fk(pose: np.ndarray, body: ParsecBody, scaled: bool = False) -> FloatArray:
    """Forward kinematics of the 31-DOF PARSEC body (docs/formats/PARSEC.md §5).

    Parameters
    ----------
    pose : ndarray (31,) or (P, 31)
        Pose vector(s) as in the files: rad, translation (3–5) in **mm**.
    body : ParsecBody
    scaled : bool
        Post-multiply each part by its ``diag(sx, sy, 1)`` (the C++ "drawing" transform);
        then the rotation block is no longer orthonormal.

    Returns
    -------
    ndarray (10, 4, 4) or (P, 10, 4, 4) float64
        Part local → world transforms (world z up, **m**); the cone of part ``k`` runs along
        local z from 0 to :meth:`ParsecBody.part_length`.
    """
    # Not swarmcap.body.kinematics.fk_pose_into: that chain is "offset in the parent frame, then
    # up to three axis rotations" per segment, while PARSEC's (docs/formats/PARSEC.md §5) puts
    # constant rotations between joints (_Y180, _X90, _X270, _Q), translates *after* some rotations
    # (thorax → neck), gives the clavicle and shoulder two Euler triples on one part and
    # enters every triple inverted; mapping it onto our tables would need fixed per-segment
    # rotations and virtual segments that our FK (and the fitness kernel using it) lack.
    q = np.asarray(pose, np.float64)
    if q.shape[-1] != N_DOF:
        raise ValueError(f"parsec_fk: pose must have {N_DOF} values, got shape {q.shape}")
    if q.ndim == 2:
        return np.stack([parsec_fk(p, body, scaled) for p in q])
    a = q.copy()
    a[3:6] /= 1000.0
    L = body.lengths

    def inv(x: float, y: float, z: float) -> FloatArray:
        return homogeneous(euler_zxy(x, y, z).T)

    def tr(x: float, y: float, z: float) -> FloatArray:
        return homogeneous(None, (x, y, z))

    P = tr(a[3], a[4], a[5]) @ homogeneous(euler_zxy(a[0], a[1], a[2]))
    lthigh = P @ homogeneous(_Y180) @ tr(0, L[1], 0) @ inv(a[6], a[7], a[8])
    lshin = lthigh @ tr(0, 0, L[2]) @ inv(0, a[9], 0)
    rthigh = P @ homogeneous(_Y180) @ tr(0, -L[5], 0) @ inv(a[10], a[11], a[12])
    rshin = rthigh @ tr(0, 0, L[6]) @ inv(0, a[13], 0)
    th = P @ homogeneous(_X180) @ inv(0, a[26], a[27]) @ tr(0, 0, -L[0])
    lup = (th @ homogeneous(_X90) @ inv(a[14], a[15], 0) @ tr(0, 0, -L[9]) @ homogeneous(_Q)
           @ inv(a[16], a[17], a[18]))
    llo = lup @ tr(0, 0, -L[10]) @ inv(0, a[19], 0)
    rup = (th @ homogeneous(_X270) @ inv(a[20], a[21], 0) @ tr(0, 0, -L[13]) @ homogeneous(_Q)
           @ inv(a[22], a[23], a[24]))
    rlo = rup @ tr(0, 0, -L[14]) @ inv(0, a[25], 0)
    head = th @ homogeneous(_X180) @ inv(a[28], a[29], a[30])
    out = np.stack([P, lthigh, lshin, rthigh, rshin, lup, llo, rup, rlo, head])
    if scaled:
        S = np.ones((10, 4))
        S[:, :2] = body.scale
        out = out * S[:, None, :]          # right-multiply by diag(sx, sy, 1, 1)
    return out


def cone_points(pose: np.ndarray, body: ParsecBody, n: int = 24) -> FloatArray:
    """World points on the rims of every part's two end ellipses.

    Parameters
    ----------
    pose : ndarray (31,)
        rad / mm.
    body : ParsecBody
    n : int
        Points per rim.

    Returns
    -------
    ndarray (10, 2 n, 3) float64
        World points [m]; the convex hull of a part's points is its cone.
    """
    T = parsec_fk(pose, body, scaled=True)
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    cs = np.stack([np.cos(th), np.sin(th)], axis=1)                 # (n, 2)
    out = np.empty((10, 2 * n, 3))
    for k in range(10):
        rb, rt = body.radii[k]
        ln = body.part_length(k)
        loc = np.concatenate([
            np.column_stack([rb * cs, np.zeros(n), np.ones(n)]),
            np.column_stack([rt * cs, np.full(n, ln), np.ones(n)])])    # (2n, 4)
        out[k] = (loc @ T[k].T)[:, :3]
    return out


def part_masks(camera: Camera, pose: np.ndarray, body: ParsecBody,
               n: int = 24) -> NDArray[np.bool_]:
    """Projected silhouette of each part in one camera (convex hull of its projected rims).

    Parameters
    ----------
    camera : swarmcap.camera.Camera
    pose : ndarray (31,)
        rad / mm.
    body : ParsecBody
    n : int
        Rim points per end.

    Returns
    -------
    ndarray (10, H, W) bool
        (H, W) = the camera's image size.  A part partly behind the camera uses its points
        in front only.
    """
    w, h = camera.size
    pts = cone_points(pose, body, n)
    px = camera.project(pts)                                        # (10, 2n, 2)
    out = np.zeros((10, h, w), bool)
    for k in range(10):
        p = px[k][np.all(np.isfinite(px[k]), axis=1)]
        if len(p) < 3:
            continue
        p = np.clip(p, -4 * max(h, w), 4 * max(h, w))
        m = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(m, cv2.convexHull(np.round(p).astype(np.int32)), 1)
        out[k] = m > 0
    return out


def silhouette(camera: Camera, pose: np.ndarray, body: ParsecBody,
               n: int = 24) -> NDArray[np.bool_]:
    """Union of :func:`part_masks`: the body's projected silhouette, (H, W) bool."""
    return np.asarray(part_masks(camera, pose, body, n).any(axis=0))


# ---------------------------------------------------------------------------- edge map
_EDGE_BLUR = np.array([0.12149, 0.14204, 0.15600, 0.16095, 0.15600, 0.14204, 0.12149])


def parsec_edge_map(gray: np.ndarray) -> NDArray[np.uint8]:
    """PARSEC's edge map of a grey image (docs/formats/PARSEC.md §2): thresholded Sobel, blurred.

    Parameters
    ----------
    gray : ndarray (H, W) uint8

    Returns
    -------
    ndarray (H, W) uint8
        255-scaled edge strength (blurred binary edges).
    """
    g = np.asarray(gray, np.float64)
    H, W = g.shape
    gx = np.zeros_like(g)
    gy = np.zeros_like(g)
    gx[1:-1, 1:-1] = ((g[:-2, 2:] - g[:-2, :-2]) + 2 * (g[1:-1, 2:] - g[1:-1, :-2])
                      + (g[2:, 2:] - g[2:, :-2])) / 8.0
    gy[1:-1, 1:-1] = ((g[2:, :-2] - g[:-2, :-2]) + 2 * (g[2:, 1:-1] - g[:-2, 1:-1])
                      + (g[2:, 2:] - g[:-2, 2:])) / 8.0
    e = np.where(gx * gx + gy * gy >= 16.0, 255.0, 0.0)
    e[0, :] = e[-1, :] = 0
    e[:, 0] = e[:, -1] = 0
    r = np.zeros_like(e)
    for k, wk in enumerate(_EDGE_BLUR):
        r[:, 3:W - 3] += wk * e[:, k:W - 6 + k]
    r = np.floor(r)
    o = np.zeros_like(r)
    for k, wk in enumerate(_EDGE_BLUR):
        o[3:H - 3, :] += wk * r[k:H - 6 + k, :]
    return np.floor(o).clip(0, 255).astype(np.uint8)


# ---------------------------------------------------------------------------- data set
class ParsecSequence:
    """A PARSEC bodytrack data set folder (``CALIB/``, ``CAMn/``, ``FGn/``, body, pose).

    Parameters
    ----------
    root : path
        The folder (e.g. ``.../parsec-bodytrack/sequenceB_2``).

    Attributes
    ----------
    root : Path
    rig : swarmcap.camera.Rig
        One camera per ``CALIB/Cameran.cal``, 640×480, translations in m.
    body : ParsecBody
    initial_pose : ndarray (31,)
        ``InitialPose.txt`` (rad / mm).
    n_cameras, n_frames : int
        ``n_frames`` = number of ``CAM1/image%04d.bmp`` files counted from 0.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        from swarmcap.io.calibration import load_rig

        self.root = Path(root)
        if not (self.root / "CALIB").is_dir():
            raise InputError(f"{self.root}: not a PARSEC bodytrack folder (no CALIB/)")
        self.rig = load_rig(self.root / "CALIB")
        self.n_cameras = len(self.rig)
        self.body = read_body(self.root / "BodyShapeParameters.txt")
        self.initial_pose = read_poses(self.root / "InitialPose.txt")[0]
        n = 0
        while (self.root / "CAM1" / f"image{n:04d}.bmp").exists():
            n += 1
        self.n_frames = n

    def _path(self, kind: str, cam: int, i: int) -> Path:
        if not 0 <= cam < self.n_cameras:
            raise InputError(f"{self.root}: camera index {cam} out of range "
                             f"0..{self.n_cameras - 1}")
        return self.root / f"{kind}{cam + 1}" / f"image{i:04d}.bmp"

    def _read(self, kind: str, cam: int, i: int) -> NDArray[np.uint8]:
        p = self._path(kind, cam, i)
        from swarmcap.io.images import read_image

        try:
            img = read_image(p, grey=True)
        except InputError as exc:
            raise InputError(f"camera {cam + 1} frame {i}: cannot read the image: {exc}"
                             ) from None
        w, h = self.rig[cam].size
        if img.shape != (h, w):
            raise InputError(f"{p}: camera {cam + 1} frame {i}: image is {img.shape[1]}x"
                             f"{img.shape[0]}, calibration is {w}x{h}")
        return np.asarray(img, np.uint8)

    def image(self, cam: int, i: int) -> NDArray[np.uint8]:
        """Grey image ``CAM{cam+1}/image{i:04d}.bmp``, (H, W) uint8, row 0 = top."""
        return self._read("CAM", cam, i)

    def fg(self, cam: int, i: int) -> NDArray[np.bool_]:
        """PARSEC's foreground map ``FG{cam+1}/image{i:04d}.bmp``, (H, W) bool (nonzero)."""
        return np.asarray(self._read("FG", cam, i) > 0)

    def silhouette(self, cam: int, pose: np.ndarray | None = None) -> NDArray[np.bool_]:
        """Projected body of ``pose`` (default the initial pose) in camera ``cam``, (H, W)."""
        return silhouette(self.rig[cam], self.initial_pose if pose is None else pose,
                          self.body)

    def reference_poses(self, name: str) -> FloatArray:
        """A ``reference-output/<name>`` poses file, (T, 31) rad / mm."""
        return read_poses(self.root / "reference-output" / name)


def open_parsec(root: str | os.PathLike[str]) -> ParsecSequence:
    """Open a PARSEC bodytrack folder (see :class:`ParsecSequence`)."""
    return ParsecSequence(root)
