"""Rotation helpers shared by the body, IK, camera, file readers and renderer.

One home for the elementary rotations so that every module builds them the same way (the
same matrix entries, hence bit-identical products wherever they are used).  Conventions
(``docs/CONVENTIONS.md``): right-handed frames, angles in radians, active rotations
(``R @ x`` turns the vector ``x``), axis ids 0/1/2 = x/y/z, and a positive angle turns the
next axis towards the one after (``Rz(+θ)`` turns +x towards +y).

This module sits at the bottom of the import graph: it imports NumPy and numba only (and
OpenCV inside :func:`matrix_to_rodrigues`).  The numba chain kernels
(:func:`swarmcap.body.kinematics.fk_pose_into`, hence the fitness kernel, and the IK
Jacobian) use :func:`rotate_axis_inplace`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "axis_rotation", "homogeneous", "intrinsic_zxy_deg", "matrix_to_rodrigues",
    "rodrigues_to_matrix", "rotate_axis_inplace", "ypr_from_matrix",
]

_PLANE = ((1, 2), (2, 0), (0, 1))
"""For axis 0/1/2, the two coordinates its rotation mixes, in right-handed order."""


def axis_rotation(axis: int, angle: ArrayLike) -> FloatArray:
    """Rotations about a coordinate axis.

    Parameters
    ----------
    axis : int
        0, 1 or 2 (x, y, z).
    angle : float or ndarray, shape (...)
        [rad]; positive turns the next axis towards the one after (right-hand rule).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``Rx``/``Ry``/``Rz`` of every angle (a single angle gives a ``(3, 3)`` matrix).
    """
    a = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    i, j = _PLANE[axis]
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    R[..., j, j] = c
    return R


def homogeneous(R: FloatArray | None = None, t: ArrayLike | None = None) -> FloatArray:
    """4×4 rigid transform ``[[R, t], [0, 1]]`` (identity rotation / zero translation if None)."""
    M = np.eye(4)
    if R is not None:
        M[:3, :3] = R
    if t is not None:
        M[:3, 3] = t
    return M


def ypr_from_matrix(R: FloatArray) -> tuple[float, float, float]:
    """Yaw, pitch, roll [rad] of ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (3, 3).

    The pelvis convention of :mod:`swarmcap.body.skeleton`; pitch in [-π/2, π/2].
    """
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    roll = float(np.arctan2(R[2, 1], R[2, 2]))
    return yaw, pitch, roll


def intrinsic_zxy_deg(R: FloatArray) -> FloatArray:
    """Intrinsic Z, X, Y angles [deg] ``(..., 3)`` of rotations ``(..., 3, 3)``:
    ``R = Rz(a) @ Rx(b) @ Ry(c)`` (BVH's ``Zrotation Xrotation Yrotation`` channels)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler("ZXY", degrees=True)
                      ).reshape(R.shape[:-2] + (3,))


def rodrigues_to_matrix(rvec: FloatArray) -> FloatArray:
    """Rotation matrix (3, 3) from a Rodrigues vector (3,) in radians (same as cv2.Rodrigues)."""
    rvec = np.asarray(rvec, dtype=np.float64).reshape(3)
    theta = float(np.linalg.norm(rvec))
    if theta < 1e-15:
        return np.eye(3)
    k = rvec / theta
    Kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(theta) * Kx + (1.0 - np.cos(theta)) * (Kx @ Kx)


def matrix_to_rodrigues(R: FloatArray) -> FloatArray:
    """Rodrigues vector (3,) in radians of a rotation matrix (3, 3) (same as cv2.Rodrigues)."""
    import cv2

    rvec, _ = cv2.Rodrigues(np.asarray(R, dtype=np.float64))
    return np.asarray(rvec, dtype=np.float64).reshape(3)


@njit(cache=True, inline="always")
def rotate_axis_inplace(R: FloatArray, axis: int, angle: float) -> None:
    """``R ← R @ axis_rotation(axis, angle)`` for a 3×3 block ``R``, in place (numba)."""
    c = np.cos(angle)
    s = np.sin(angle)
    if axis == 0:
        i, j = 1, 2
    elif axis == 1:
        i, j = 2, 0
    else:
        i, j = 0, 1
    for r in range(3):
        a = R[r, i]
        b = R[r, j]
        R[r, i] = a * c + b * s
        R[r, j] = -a * s + b * c
