"""Feet on the floor: the contact points of a pose sequence and the pelvis height and no-slip
displacement they give (used by :func:`swarmcap.synth.motion.procedural_gait` and
:mod:`swarmcap.synth.exercises`; see the gait notes in :mod:`swarmcap.synth.motion`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, forward_kinematics
from swarmcap.body.skeleton import SEG

FloatArray = NDArray[np.float64]

__all__ = ["_contact_points", "_foot_points", "_noslip_steps", "pelvis_path"]


def _foot_points(shape: BodyShape) -> tuple[FloatArray, FloatArray]:
    """Points of one foot: ``(heel and toe (2, 3) relative to the ankle joint in the foot
    frame, shin box bottom corners (4, 3) in the shin frame)``."""
    L = shape.lengths
    ah, F = L["ankle_height"], L["foot"]
    foot = np.array([[-0.2 * F, 0.0, -ah], [0.65 * F, 0.0, -ah]])
    s = SEG["shin_l"]
    lo, hi = shape.box_lo[s], shape.box_hi[s]
    box = np.array([[x, y, lo[2]] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    return foot, box


def _contact_points(poses: FloatArray, ankle: FloatArray, shape: BodyShape) -> FloatArray:
    """World positions ``(T, 2 sides, 6, 3)`` of the contact candidates (left, right)."""
    T = forward_kinematics(poses, shape)
    foot, box = _foot_points(shape)
    shin_len = shape.lengths["shin"]
    out = np.empty((poses.shape[0], 2, 6, 3))
    for k, seg in enumerate(("shin_l", "shin_r")):
        R = T[:, SEG[seg], :3, :3]
        o = T[:, SEG[seg], :3, 3]
        th = -ankle[:, k]                        # dorsiflexion = toes up = Ry(-θ)
        c, s = np.cos(th), np.sin(th)
        fx = c[:, None] * foot[None, :, 0] + s[:, None] * foot[None, :, 2]
        fz = -s[:, None] * foot[None, :, 0] + c[:, None] * foot[None, :, 2] - shin_len
        local = np.stack([fx, np.zeros_like(fx), fz], axis=-1)          # (T, 2, 3) shin frame
        out[:, k, :2] = np.einsum("tij,tkj->tki", R, local) + o[:, None, :]
        out[:, k, 2:] = np.einsum("tij,kj->tki", R, box) + o[:, None, :]
    return out


def _noslip_steps(pts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Pelvis height ``(T,)`` putting the lowest heel/toe point on the floor, and the
    per-interval displacement ``(T-1, 2)`` of the pelvis (body frame) keeping it from sliding.

    ``pts`` are the contact candidates of :func:`_contact_points` (T, 2, 6, 3) computed with
    the pelvis at height 0."""
    T = pts.shape[0]
    flat = pts[:, :, :2].reshape(T, -1, 3)          # heel and toe of both feet
    z_min = flat[:, :, 2].min(axis=1)
    pelvis_z = -z_min
    if T < 2:
        return pelvis_z, np.zeros((0, 2))
    zz = flat[:-1, :, 2] + flat[1:, :, 2]
    idx = np.argmin(zz, axis=1)
    r = np.arange(T - 1)
    d = flat[1:][r, idx, :2] - flat[:-1][r, idx, :2]
    return pelvis_z, -d


def pelvis_path(start: tuple[float, float] | NDArray[np.float64], heading: FloatArray,
                steps: FloatArray) -> FloatArray:
    """Pelvis positions ``(T, 2)`` [m, world] from ``start`` and per-interval displacements
    ``steps (T-1, 2)`` in the body frame, turned by the mean ``heading (T,)`` [rad] of each
    interval (the walk of :func:`_noslip_steps`)."""
    n = heading.shape[0]
    xy = np.zeros((n, 2))
    xy[0] = np.asarray(start, dtype=np.float64)
    if n > 1:
        hm = 0.5 * (heading[:-1] + heading[1:])
        c, s = np.cos(hm), np.sin(hm)
        dw = np.stack([c * steps[:, 0] - s * steps[:, 1], s * steps[:, 0] + c * steps[:, 1]],
                      axis=1)
        xy[1:] = xy[0] + np.cumsum(dw, axis=0)
    return xy
