"""Batched forward kinematics of the 26-DOF body.

Two implementations of the same chain:

- :func:`forward_kinematics_reference`: plain NumPy, one 4×4 matrix product per joint
  rotation, kept obvious on purpose (tests hold the fast one to it);
- :func:`forward_kinematics`: the numba kernel (``prange`` over poses), also callable from
  other numba kernels through :func:`fk_pose_into`.

Each segment transform maps segment-frame points to world points: ``X_w = T[:3,:3] @ x + T[:3,3]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from swarmcap.body.shape import BodyShape, local_corners
from swarmcap.body.skeleton import (
    N_SEGMENTS,
    PARENTS,
    PELVIS_TRANSLATION,
    SEG_AXIS,
    SEG_DOF,
    SEG_SIGN,
    check_poses,
)
from swarmcap.rotations import axis_rotation, homogeneous, rotate_axis_inplace

FloatArray = NDArray[np.float64]


def _axis_rotation(axis: int, angle: float) -> FloatArray:
    """4×4 homogeneous rotation by ``angle`` [rad] about coordinate axis 0/1/2 (x/y/z)."""
    return homogeneous(axis_rotation(axis, angle))


def forward_kinematics_reference(poses: FloatArray, shape: BodyShape) -> FloatArray:
    """Segment transforms, slow and obvious.

    Parameters
    ----------
    poses : ndarray, shape (P, 26) or (26,)
        Pose vectors (m, rad), DOF order of :data:`swarmcap.body.skeleton.DOFS`.
    shape : BodyShape

    Returns
    -------
    ndarray, shape (P, 11, 4, 4)
        Segment-to-world transforms [m].
    """
    q = check_poses(poses)
    out = np.zeros((q.shape[0], N_SEGMENTS, 4, 4))
    for p in range(q.shape[0]):
        for s in range(N_SEGMENTS):
            local = np.eye(4)
            if s == 0:
                local[:3, 3] = q[p, PELVIS_TRANSLATION]
            else:
                local[:3, 3] = shape.offsets[s]
            for k in range(3):
                d = SEG_DOF[s, k]
                if d >= 0:
                    local = local @ _axis_rotation(int(SEG_AXIS[s, k]), SEG_SIGN[s, k] * q[p, d])
            parent = PARENTS[s]
            out[p, s] = local if parent < 0 else out[p, parent] @ local
    return out


@njit(cache=True)
def fk_pose_into(q: FloatArray, offsets: FloatArray, parents: NDArray[np.int64],
                 seg_dof: NDArray[np.int64], seg_axis: NDArray[np.int64],
                 seg_sign: FloatArray, rot: FloatArray, pos: FloatArray) -> None:
    """FK of one pose into preallocated ``rot`` (S, 3, 3) and ``pos`` (S, 3) (numba).

    ``rot[s]`` and ``pos[s]`` are segment ``s``'s rotation and origin in the world [m].
    """
    S = offsets.shape[0]
    local = np.empty((3, 3))
    for s in range(S):
        for r in range(3):
            for c in range(3):
                local[r, c] = 1.0 if r == c else 0.0
        for k in range(3):
            d = seg_dof[s, k]
            if d >= 0:
                rotate_axis_inplace(local, seg_axis[s, k], seg_sign[s, k] * q[d])
        par = parents[s]
        if par < 0:
            for r in range(3):
                pos[s, r] = q[r]
                for c in range(3):
                    rot[s, r, c] = local[r, c]
        else:
            for r in range(3):
                acc = pos[par, r]
                for c in range(3):
                    acc += rot[par, r, c] * offsets[s, c]
                pos[s, r] = acc
                for c in range(3):
                    v = 0.0
                    for m in range(3):
                        v += rot[par, r, m] * local[m, c]
                    rot[s, r, c] = v


@njit(cache=True)
def _fk_into(q: FloatArray, p: int, offsets: FloatArray, parents: NDArray[np.int64],
             seg_dof: NDArray[np.int64], seg_axis: NDArray[np.int64],
             seg_sign: FloatArray, out: FloatArray) -> None:
    """Transforms ``out[p]`` (S, 4, 4) of pose ``q[p]``."""
    S = offsets.shape[0]
    rot = np.empty((S, 3, 3))
    pos = np.empty((S, 3))
    fk_pose_into(q[p], offsets, parents, seg_dof, seg_axis, seg_sign, rot, pos)
    for s in range(S):
        for r in range(3):
            for c in range(3):
                out[p, s, r, c] = rot[s, r, c]
            out[p, s, r, 3] = pos[s, r]
            out[p, s, 3, r] = 0.0
        out[p, s, 3, 3] = 1.0


@njit(cache=True, parallel=True)
def _fk_batch(q: FloatArray, offsets: FloatArray, parents: NDArray[np.int64],
              seg_dof: NDArray[np.int64], seg_axis: NDArray[np.int64],
              seg_sign: FloatArray, out: FloatArray) -> None:
    for p in prange(q.shape[0]):
        _fk_into(q, p, offsets, parents, seg_dof, seg_axis, seg_sign, out)


@njit(cache=True)
def _fk_serial(q: FloatArray, offsets: FloatArray, parents: NDArray[np.int64],
               seg_dof: NDArray[np.int64], seg_axis: NDArray[np.int64],
               seg_sign: FloatArray, out: FloatArray) -> None:
    for p in range(q.shape[0]):
        _fk_into(q, p, offsets, parents, seg_dof, seg_axis, seg_sign, out)


PARALLEL_FK_MIN = 64
"""Fewer poses than this are solved serially: a parallel launch costs more than it saves,
and a parallel region started from a worker thread (the cue extractor's cameras) makes
OpenMP start another team whose spinning threads slow the fitness kernel down."""


def kinematic_tables() -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64],
                                FloatArray]:
    """Chain tables for numba kernels.

    Returns parents (S,), seg_dof (S, 3), seg_axis (S, 3) and seg_sign (S, 3).
    """
    return (np.ascontiguousarray(PARENTS), np.ascontiguousarray(SEG_DOF),
            np.ascontiguousarray(SEG_AXIS), np.ascontiguousarray(SEG_SIGN))


def forward_kinematics(poses: FloatArray, shape: BodyShape) -> FloatArray:
    """Segment transforms ``(P, 11, 4, 4)`` for poses ``(P, 26)`` (numba; parallel from
    :data:`PARALLEL_FK_MIN` poses on).

    Same result as :func:`forward_kinematics_reference` to rounding (≤ 1e-12 m).
    """
    q = np.ascontiguousarray(check_poses(poses))
    out = np.empty((q.shape[0], N_SEGMENTS, 4, 4))
    parents, seg_dof, seg_axis, seg_sign = kinematic_tables()
    fk = _fk_batch if q.shape[0] >= PARALLEL_FK_MIN else _fk_serial
    fk(q, np.ascontiguousarray(shape.offsets), parents, seg_dof, seg_axis, seg_sign, out)
    return out


def transform_points(T: FloatArray, local: FloatArray) -> FloatArray:
    """Apply segment transforms to segment-frame points.

    Parameters
    ----------
    T : ndarray, shape (P, S, 4, 4)
    local : ndarray, shape (S, K, 3)
        K points per segment in the segment frame [m].

    Returns
    -------
    ndarray, shape (P, S, K, 3)
        World points [m].
    """
    return np.einsum("psij,skj->pski", T[..., :3, :3], local) + T[:, :, None, :3, 3]


def cuboid_corners(poses: FloatArray, shape: BodyShape) -> FloatArray:
    """World corners of every cuboid, ``(P, 11, 8, 3)`` [m] (corner order: CORNER_SIGNS)."""
    return transform_points(forward_kinematics(poses, shape), local_corners(shape))


def joint_centers(poses: FloatArray, shape: BodyShape) -> FloatArray:
    """World origin of every segment (its proximal joint centre), ``(P, 11, 3)`` [m]."""
    return forward_kinematics(poses, shape)[:, :, :3, 3]
