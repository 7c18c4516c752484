"""Pinhole cameras with OpenCV lens distortion, and rigs of several cameras.

Frames and units
----------------
World: right-handed, Z up, metres.  Camera: OpenCV, ``x_cam = R @ X + t``, +x right, +y down,
+z forward (optical axis); pixel origin at the centre of the top-left pixel, u to the right,
v downwards.  Distortion coefficients follow OpenCV's order ``(k1, k2, p1, p2, k3)``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarmcap.camera.projection import distort_and_project
from swarmcap.errors import InputError
from swarmcap.paths import name_problem
from swarmcap.rotations import axis_rotation, matrix_to_rodrigues
from swarmcap.rotations import rodrigues_to_matrix as rodrigues_to_matrix  # re-exported

FloatArray = NDArray[np.float64]


MAX_IMAGE_SIDE = 100_000
"""Largest image width or height [px] a :class:`Camera` accepts (larger is a corrupt file)."""


class CalibrationError(InputError):
    """A calibration value is malformed; the message names the file, camera and field."""


def _to_float(value: object, what: str) -> FloatArray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise CalibrationError(f"{what}: expected numbers, got {value!r}") from exc


def _as_float_array(value: object, shape: tuple[int, ...], what: str) -> FloatArray:
    arr = _to_float(value, what)
    if arr.shape != shape:
        raise CalibrationError(f"{what}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{what}: contains NaN or infinite values: {arr.tolist()}")
    return arr


def is_rotation(R: FloatArray, tol: float = 1e-6) -> bool:
    """True when ``R`` (3, 3) is orthonormal with determinant +1 within ``tol``."""
    R = np.asarray(R, dtype=np.float64)
    return bool(
        R.shape == (3, 3)
        and np.allclose(R @ R.T, np.eye(3), atol=tol)
        and abs(np.linalg.det(R) - 1.0) < tol
    )


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera.

    Parameters
    ----------
    name : str
        Camera name as used in the capture folder (``videos/<name>.mp4``).
    size : tuple of int
        Image ``(width, height)`` in pixels.
    K : ndarray, shape (3, 3)
        Intrinsic matrix in pixels.
    dist : ndarray, shape (5,)
        OpenCV distortion ``(k1, k2, p1, p2, k3)``; shorter input is zero-padded.
    R : ndarray, shape (3, 3)
        Rotation world → camera.
    t : ndarray, shape (3,)
        Translation world → camera in metres, ``x_cam = R @ X + t``.
    """

    name: str
    size: tuple[int, int]
    K: FloatArray
    dist: FloatArray
    R: FloatArray
    t: FloatArray

    def __post_init__(self) -> None:
        where = f"camera {self.name!r}"
        if (problem := name_problem(self.name)) is not None:
            raise CalibrationError(f"{where}: {problem}; camera names become file names "
                                   "(videos/NAME.mp4, overlays/NAME.mp4), so such a name would "
                                   "write outside the output (rename the camera)")
        try:
            fw, fh = (float(v) for v in self.size)
            w, h = int(fw), int(fh)
        except (TypeError, ValueError, OverflowError) as exc:
            raise CalibrationError(
                f"{where}: size must be (width, height), got {self.size!r}") from exc
        if (w, h) != (fw, fh):
            raise CalibrationError(f"{where}: size must be whole pixels, got {self.size!r}")
        if w <= 0 or h <= 0:
            raise CalibrationError(f"{where}: size must be positive, got {(w, h)}")
        if w > MAX_IMAGE_SIDE or h > MAX_IMAGE_SIDE:
            raise CalibrationError(f"{where}: size {(w, h)} px is implausible (at most "
                                   f"{MAX_IMAGE_SIDE} px a side)")
        K = _as_float_array(self.K, (3, 3), f"{where}: matrix K")
        if K[0, 0] <= 0 or K[1, 1] <= 0 or not np.allclose(K[2], [0, 0, 1]):
            raise CalibrationError(f"{where}: matrix K is not an intrinsic matrix: {K.tolist()}")
        d = _to_float(self.dist, f"{where}: distortion").ravel()
        if d.size > 5:
            if np.any(d[5:] != 0):
                raise CalibrationError(
                    f"{where}: distortion has {d.size} coefficients; only (k1, k2, p1, p2, k3) "
                    "are supported"
                )
            d = d[:5]
        d = np.concatenate([d, np.zeros(5 - d.size)])
        dist = _as_float_array(d, (5,), f"{where}: distortion")
        R = _as_float_array(self.R, (3, 3), f"{where}: rotation R")
        if not is_rotation(R, 1e-5):
            raise CalibrationError(
                f"{where}: rotation is not a rotation matrix (R R^T != I or det != 1): {R.tolist()}"
            )
        t = _as_float_array(_to_float(self.t, f"{where}: translation t").ravel(), (3,),
                            f"{where}: translation t")
        for key, val in (("K", K), ("dist", dist), ("R", R), ("t", t)):
            val.setflags(write=False)
            object.__setattr__(self, key, val)
        object.__setattr__(self, "size", (w, h))

    # ------------------------------------------------------------------ geometry
    @property
    def width(self) -> int:
        return self.size[0]

    @property
    def height(self) -> int:
        return self.size[1]

    @property
    def center(self) -> FloatArray:
        """Camera centre in world coordinates (3,), metres: ``-R^T t``."""
        return -self.R.T @ self.t

    @property
    def rvec(self) -> FloatArray:
        """Rodrigues vector (3,) of ``R``."""
        return matrix_to_rodrigues(self.R)

    @property
    def optical_axis(self) -> FloatArray:
        """Unit viewing direction (3,) in the world frame (camera +z)."""
        return self.R[2].copy()

    def to_camera(self, points: FloatArray) -> FloatArray:
        """World points ``(..., 3)`` [m] → camera-frame points ``(..., 3)`` [m]."""
        points = np.asarray(points, dtype=np.float64)
        if points.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {points.shape}")
        return points @ self.R.T + self.t

    def in_front(self, points: FloatArray, min_depth: float = 1e-6) -> NDArray[np.bool_]:
        """True for world points ``(..., 3)`` in front of the camera (depth > min_depth)."""
        return self.to_camera(points)[..., 2] > min_depth

    def project(self, points: FloatArray) -> FloatArray:
        """Project world points ``(..., 3)`` [m] to distorted pixels ``(..., 2)``.

        Points behind the camera give NaN.  Equal to ``cv2.projectPoints`` for zero skew;
        a skew ``K[0, 1]`` (Bouguet's ``alpha_c * fx``) is applied as ``u += K[0, 1] * yd``,
        which ``cv2.projectPoints`` ignores.
        """
        return distort_and_project(self.to_camera(points), self.K, self.dist)

    def rays(self, pixels: FloatArray) -> FloatArray:
        """Unit viewing rays ``(..., 3)`` in the world frame through distorted pixels ``(..., 2)``.

        Inverse of :meth:`project` (skew included): OpenCV's iterative undistortion, up to 100
        iterations or a 1e-14 step in normalised coordinates (moderate distortion: ~1e-8 rad).
        """
        import cv2

        px = np.asarray(pixels, dtype=np.float64)
        if px.shape[-1] != 2:
            raise ValueError(f"pixels must have shape (..., 2), got {px.shape}")
        flat = px.reshape(-1, 2)
        # normalised distorted coordinates, skew included (OpenCV's undistort ignores K[0, 1])
        yd = (flat[:, 1] - self.K[1, 2]) / self.K[1, 1]
        xd = (flat[:, 0] - self.K[0, 2] - self.K[0, 1] * yd) / self.K[0, 0]
        if not np.any(self.dist):              # no distortion: nothing to invert
            und = np.column_stack([xd, yd])
        else:
            nd = np.ascontiguousarray(np.column_stack([xd, yd]).reshape(-1, 1, 2))
            crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
            if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
                und = cv2.undistortPointsIter(nd, np.eye(3), self.dist, None, None, crit)
            else:  # OpenCV 5: criteria is an argument of undistortPoints
                und = cv2.undistortPoints(nd, np.eye(3), self.dist, None, None, None, crit)
            und = np.asarray(und, dtype=np.float64).reshape(-1, 2)
        d = np.concatenate([und, np.ones((und.shape[0], 1))], axis=1) @ self.R
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return d.reshape(px.shape[:-1] + (3,))

    def with_size(self, size: tuple[int, int]) -> Camera:
        """The same camera resampled to another image size (K scaled, distortion kept)."""
        sx = size[0] / self.width
        sy = size[1] / self.height
        K = self.K.copy()
        K[0, 0] *= sx
        K[0, 1] *= sx
        K[1, 1] *= sy
        # pixel centres: u' + 0.5 = (u + 0.5) * s
        K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
        return Camera(self.name, size, K, self.dist, self.R, self.t)

    def binned(self, factor: int = 2) -> Camera:
        """The camera of the image binned ``factor`` × ``factor`` (pixel ``(u, v)`` of the
        binned image covers pixels ``factor·u … factor·u + factor − 1`` of this one; size
        floor-divided, a last odd row or column dropped; K scaled by exactly ``1/factor``
        with pixel centres kept: ``u' + 0.5 = (u + 0.5) / factor``)."""
        f = int(factor)
        if f < 1:
            raise ValueError(f"binning factor must be >= 1, got {factor}")
        K = self.K.copy()
        K[0, 0] /= f
        K[0, 1] /= f
        K[1, 1] /= f
        K[0, 2] = (K[0, 2] + 0.5) / f - 0.5
        K[1, 2] = (K[1, 2] + 0.5) / f - 0.5
        return Camera(self.name, (self.width // f, self.height // f), K, self.dist, self.R,
                      self.t)


@dataclass(frozen=True, eq=False)
class Rig:
    """An ordered set of synchronized cameras.

    Parameters
    ----------
    cameras : tuple of Camera
        Camera order is the capture's order; names must be unique.
    source : str
        Where the rig was read from (for messages), or ``""``.
    """

    cameras: tuple[Camera, ...]
    source: str = ""

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if not cams:
            raise CalibrationError(f"{self.source or 'rig'}: no cameras")
        names = [c.name for c in cams]
        if len(set(names)) != len(names):
            raise CalibrationError(f"{self.source or 'rig'}: duplicate camera names {names}")
        object.__setattr__(self, "cameras", cams)

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self) -> Iterator[Camera]:
        return iter(self.cameras)

    def __getitem__(self, key: int | str) -> Camera:
        if isinstance(key, str):
            for c in self.cameras:
                if c.name == key:
                    return c
            raise KeyError(f"no camera named {key!r}; cameras are {self.names}")
        return self.cameras[key]

    @property
    def names(self) -> list[str]:
        """Camera names in rig order."""
        return [c.name for c in self.cameras]

    @property
    def centers(self) -> FloatArray:
        """Camera centres ``(C, 3)`` in the world frame, metres."""
        return np.stack([c.center for c in self.cameras])

    def project(self, points: FloatArray) -> FloatArray:
        """Project world points ``(..., 3)`` [m] into every camera → ``(C, ..., 2)`` pixels."""
        points = np.asarray(points, dtype=np.float64)
        if points.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {points.shape}")
        return np.stack([c.project(points) for c in self.cameras])

    def subset(self, names: Sequence[str]) -> Rig:
        """A rig with only the named cameras, in the given order."""
        return Rig(tuple(self[n] for n in names), self.source)

    def with_size(self, size: tuple[int, int]) -> Rig:
        """Every camera rescaled to ``size`` (width, height)."""
        return Rig(tuple(c.with_size(size) for c in self.cameras), self.source)

    def binned(self, factor: int = 2) -> Rig:
        """Every camera binned ``factor`` × ``factor`` (:meth:`Camera.binned`)."""
        return Rig(tuple(c.binned(factor) for c in self.cameras), self.source)

    def packed(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """Arrays for numba kernels: K (C,3,3), dist (C,5), R (C,3,3), t (C,3), size (C,2)."""
        K = np.stack([c.K for c in self.cameras])
        d = np.stack([c.dist for c in self.cameras])
        R = np.stack([c.R for c in self.cameras])
        t = np.stack([c.t for c in self.cameras])
        s = np.array([c.size for c in self.cameras], dtype=np.int64)
        return K, d, R, t, s


def look_at(name: str, center: FloatArray, target: FloatArray, size: tuple[int, int],
            f_px: float, dist: FloatArray | None = None, roll: float = 0.0) -> Camera:
    """A camera at ``center`` looking at ``target`` with the image's up towards world +Z.

    Parameters
    ----------
    name : str
    center, target : array_like, shape (3,)
        Camera centre and aim point in the world [m].
    size : (int, int)
        Image (width, height) [px]; the principal point is the image centre.
    f_px : float
        Focal length [px] (square pixels).
    dist : array_like, shape (5,), optional
        OpenCV distortion (k1, k2, p1, p2, k3).
    roll : float
        Rotation about the optical axis [rad] (positive turns the image clockwise).
    """
    C = np.asarray(center, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - C
    nz = float(np.linalg.norm(z))
    if nz < 1e-9:
        raise ValueError(f"camera {name!r}: target equals the camera centre {C.tolist()}")
    z /= nz
    up = np.array([0.0, 0.0, 1.0])
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:            # looking straight up or down
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    if roll:
        R = axis_rotation(2, roll) @ R
    w, h = int(size[0]), int(size[1])
    K = np.array([[f_px, 0.0, (w - 1) / 2.0], [0.0, f_px, (h - 1) / 2.0], [0.0, 0.0, 1.0]])
    return Camera(name, (w, h), K, np.zeros(5) if dist is None else np.asarray(dist), R, -R @ C)
