"""A PARSEC bodytrack data set (``sequenceB_2``) as a capture the tracker uses as is.

Three conversions from PARSEC's 10-cone, 31-DOF body (:mod:`swarmcap.io.parsec`,
``docs/formats/PARSEC.md``) to our 11-cuboid, 26-DOF body:

1. **Joints of the PARSEC body** (:func:`parsec_joints`), named as
   :data:`swarmcap.body.markers.JOINT_NAMES`.  Each is a point of one part's cone frame
   (:func:`~swarmcap.io.parsec.parsec_fk`, unscaled; a cone runs along its local z from 0 to
   its signed length):

   ========== ====================================================================
   Neck       origin of the head frame = the thorax frame's origin (where the clavicles
              and the head hang; the torso cone's top before the thorax rotation)
   Head       head cone (part 9) at z = 0.95·L17 (our ``Head`` is 0.95 head lengths
              above the neck; the cone's top, z = L17, is the vertex)
   L/RShoulder  upper-arm cone (part 5 / 7) at z = 0
   L/RElbow   upper-arm cone at its far end z = −L10 / −L14 (= the lower arm's z = 0)
   L/RWrist   lower-arm cone (part 6 / 8) at its far end z = −L11 / −L15 (the cones have
              no hands: they are 220 / 248 mm long, an elbow-to-wrist length)
   L/RHip     thigh cone (part 1 / 3) at z = 0 (the pelvis frame's (0, +L1, 0) and
              (0, −L5, 0))
   L/RKnee    thigh cone at z = L2 / L6 (= the lower leg's z = 0)
   L/RAnkle   lower-leg cone (part 2 / 4) at z = L3 − a / L7 − a, where a is our
              ``ankle_height``: the lower-leg cones end at the sole (9 and 28 mm above the
              floor in ``InitialPose.txt``), our ankle is ``ankle_height`` above it
   ========== ====================================================================

   Two more points fix what the 14 joints leave free, and are used only by the fit:
   ``Lumbar`` (the pelvis frame's (0, (L1 − L5)/2, our pelvis length): the pelvis tilt) and
   ``HeadFront`` (the head frame's (0.1 m, 0, L17/2): the head's twist).

   **Left and right** are the PARSEC source's names, and they are anatomical: with
   ``InitialPose.txt`` the pelvis frame's +y (where the "left" hip sits, L1 along +y) points
   to the subject's left.  Checked on the images of frame 0: the pelvis +x (yaw 0.958 rad,
   55°) points the way the person faces — Camera1, 24° off that direction, sees the shirt's
   buttons and collar; Camera3, 177° off, sees only the back of the head; Camera2, 90° to
   the left, sees the face in profile with the "left" arm (hanging, open hand) in front of
   the body.  So PARSEC's pelvis frame is ours (x anterior, y left, z up) and "left" = our
   ``_l``.

2. **Body size** (:func:`parsec_shape`): our lengths from the PARSEC lengths, one per limb
   pair (the mean of left and right), breadths from the cone radii; see that function.

3. **Pose** (:func:`convert_pose`): our 26 DOF fitted by least squares to the PARSEC joints
   (the 14 joints and the two extra points, all weight 1), within
   :data:`~swarmcap.body.LOWER` / :data:`~swarmcap.body.UPPER`, from several starts.

:class:`ParsecCapture` puts it together: the rig from ``CALIB/``, the grey images as BGR,
PARSEC's ``FGn`` maps as the foreground (:meth:`ParsecCapture.given_foreground`, for the cue
extractor's ``"given"`` method), the body of (2) and the initial pose of (3).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import (
    DOF,
    LOWER,
    N_DOF,
    PELVIS_TRANSLATION,
    SEG,
    UPPER,
    BodyShape,
    forward_kinematics,
    shape_from_height,
)
from swarmcap.body.markers import JOINT_NAMES, joint_layout
from swarmcap.errors import InputError
from swarmcap.io.parsec import ParsecBody, ParsecSequence, open_parsec, parsec_fk

FloatArray = NDArray[np.float64]

FIT_EXTRA = ("Lumbar", "HeadFront")
"""Points beyond :data:`JOINT_NAMES` used by the pose fit (see the module docstring)."""
FIT_POINTS = (*JOINT_NAMES, *FIT_EXTRA)
HEAD_FRONT_M = 0.10
"""How far in front of the head axis the ``HeadFront`` point lies [m]."""

DEFAULT_FPS = 60.0
"""Frame rate assumed for the PARSEC sequence [Hz] (it is stated nowhere; see
:class:`ParsecCapture`)."""

# de Leva (1996), male: lower trunk / (lower + middle + upper trunk); splits L0 into our
# pelvis (hip centres → lumbar joint) and torso (lumbar → C7) lengths
_PELVIS_SHARE = 145.7 / (145.7 + 215.5 + 242.1)
_ANKLE_SHARE = 0.039          # ankle height / stature, as in shape_from_height


# ---------------------------------------------------------------------------- joints
def _part_point(T: FloatArray, z: float, x: float = 0.0, y: float = 0.0) -> FloatArray:
    """Point (x, y, z) [m] of a part frame ``(..., 4, 4)`` in the world, ``(..., 3)``."""
    return np.asarray(T[..., :3, :3] @ np.array([x, y, z]) + T[..., :3, 3])


def parsec_joints(pose: np.ndarray, body: ParsecBody, shape: BodyShape,
                  extra: bool = False) -> FloatArray:
    """Joint centres of the PARSEC body (definitions in the module docstring).

    Parameters
    ----------
    pose : ndarray (31,) or (P, 31)
        PARSEC pose(s): rad, translation in **mm**.
    body : ParsecBody
    shape : BodyShape
        Our body (its ``ankle_height`` and ``pelvis`` lengths place ``LAnkle``/``RAnkle``
        and ``Lumbar``).
    extra : bool
        Append the fit-only points :data:`FIT_EXTRA`.

    Returns
    -------
    ndarray (14, 3) or (P, 14, 3) (16 with ``extra``) float64
        World positions [m], in :data:`JOINT_NAMES` order (then :data:`FIT_EXTRA`).
    """
    q = np.asarray(pose, np.float64)
    if q.shape[-1] != 31 or q.ndim not in (1, 2):
        raise ValueError(f"parsec_joints: pose must be (31,) or (P, 31), got {q.shape}")
    T = parsec_fk(q, body)                                   # (..., 10, 4, 4)
    L = body.lengths
    a = float(shape.lengths["ankle_height"])
    pts = {
        "Neck": _part_point(T[..., 9, :, :], 0.0),
        "Head": _part_point(T[..., 9, :, :], 0.95 * L[17]),
        "LShoulder": _part_point(T[..., 5, :, :], 0.0),
        "LElbow": _part_point(T[..., 5, :, :], -L[10]),
        "LWrist": _part_point(T[..., 6, :, :], -L[11]),
        "RShoulder": _part_point(T[..., 7, :, :], 0.0),
        "RElbow": _part_point(T[..., 7, :, :], -L[14]),
        "RWrist": _part_point(T[..., 8, :, :], -L[15]),
        "LHip": _part_point(T[..., 1, :, :], 0.0),
        "LKnee": _part_point(T[..., 1, :, :], L[2]),
        "LAnkle": _part_point(T[..., 2, :, :], L[3] - a),
        "RHip": _part_point(T[..., 3, :, :], 0.0),
        "RKnee": _part_point(T[..., 3, :, :], L[6]),
        "RAnkle": _part_point(T[..., 4, :, :], L[7] - a),
        "Lumbar": _part_point(T[..., 0, :, :], float(shape.lengths["pelvis"]),
                              y=(L[1] - L[5]) / 2),
        "HeadFront": _part_point(T[..., 9, :, :], L[17] / 2, x=HEAD_FRONT_M),
    }
    names = FIT_POINTS if extra else JOINT_NAMES
    return np.stack([pts[n] for n in names], axis=-2)


def our_fit_points(poses: np.ndarray, shape: BodyShape) -> FloatArray:
    """Our body's :data:`FIT_POINTS` for poses ``(P, 26)`` → ``(P, 16, 3)`` [m]: the 14
    joint centres of :func:`swarmcap.body.joint_positions`, the lumbar joint (the torso's
    origin) and ``HeadFront`` (the head frame's (0.1 m, 0, head/2))."""
    T = forward_kinematics(np.asarray(poses, np.float64).reshape(-1, N_DOF), shape)
    seg, off = joint_layout(shape)
    segs = np.concatenate([seg, [SEG["torso"], SEG["head"]]])
    offs = np.concatenate([off, [[0.0, 0.0, 0.0],
                                 [HEAD_FRONT_M, 0.0, shape.lengths["head"] / 2]]])
    Ts = T[:, segs]                                          # (P, 16, 4, 4)
    return np.asarray(np.einsum("pkij,kj->pki", Ts[..., :3, :3], offs) + Ts[..., :3, 3])


# ---------------------------------------------------------------------------- body size
@dataclass(frozen=True)
class ParsecShape:
    """Our body sized from ``BodyShapeParameters.txt`` (:func:`parsec_shape`).

    Attributes
    ----------
    shape : BodyShape
    height : float
        Stature [m].
    overrides : dict
        The named lengths / breadths given to :func:`~swarmcap.body.shape_from_height` [m].
    left_right_mm : dict
        PARSEC's left and right values of every length our body has once per pair
        (``{"thigh": (left, right), ...}``, mm).
    thorax : dict
        The shoulder geometry of the initial pose in the upright thorax frame [mm]:
        ``width``, ``drop``, ``forward`` (of the shoulders' midpoint, which our body cannot
        have: its shoulders lie in the torso's frontal plane), ``lateral`` (the midpoint's
        offset from the neck toward the left).
    """

    shape: BodyShape
    height: float
    overrides: dict[str, float]
    left_right_mm: dict[str, tuple[float, float]]
    thorax: dict[str, float]


def _shoulder_geometry(body: ParsecBody, pose: np.ndarray) -> dict[str, float]:
    """Shoulder positions relative to the neck, in the upright thorax frame (x anterior,
    y left, z up: the thorax frame times X180), at ``pose`` [mm]."""
    T = parsec_fk(pose, body)
    # the head frame at zero head angles (Th·X180) is the upright thorax frame
    q0 = np.asarray(pose, np.float64).copy()
    q0[28:31] = 0.0
    R = parsec_fk(q0, body)[9, :3, :3]
    neck = T[9, :3, 3]
    ls = R.T @ (T[5, :3, 3] - neck)
    rs = R.T @ (T[7, :3, 3] - neck)
    mid = (ls + rs) / 2
    return {"width": 1000 * float(ls[1] - rs[1]), "drop": -1000 * float(mid[2]),
            "forward": 1000 * float(mid[0]), "lateral": 1000 * float(mid[1]),
            "width_3d": 1000 * float(np.linalg.norm(ls - rs))}


def parsec_shape(body: ParsecBody, initial_pose: np.ndarray, sex: str = "male") -> ParsecShape:
    """Our cuboid body sized from the PARSEC body model.

    Lengths (one per limb pair: the mean of PARSEC's left and right, which differ, see
    :attr:`ParsecShape.left_right_mm`):

    - ``thigh`` = mean(L2, L6); ``shin`` = mean(L3, L7) − ``ankle_height`` (the lower-leg
      cones reach the sole, our shin ends at the ankle and its cuboid goes on to the floor);
    - ``upper_arm`` = mean(|L10|, |L14|); ``forearm`` = mean(|L11|, |L15|) (``hand`` stays
      de Leva's 0.0495 H: the cones have no hands);
    - ``pelvis`` + ``torso`` = L0 (pelvis origin → neck), split as de Leva's lower trunk
      vs middle + upper trunk (0.2415 / 0.7585); ``head`` = L17;
    - ``hip_width`` = L1 + L5 (the hip offsets from the pelvis origin);
    - ``shoulder_width`` and ``shoulder_drop``: the lateral distance of the two shoulders
      and their midpoint's drop below the neck in the upright thorax frame at
      ``initial_pose`` (the clavicle angles are pose DOF in PARSEC, 14–15 and 20–21, but
      they barely move: σ 0.2–0.3°).

    Breadths and depths: the cone diameters (the mean of the two end radii, ×2, times the
    part's cross-section scale ``sx`` for the depth, along local x = anterior, and ``sy``
    for the breadth), and our cuboid sides are π/4 of them, as in
    :func:`~swarmcap.body.shape_from_height` (equal mean projected width); the pelvis and
    torso both take the torso cone's, the head the head cone's.

    Stature ``H`` = sole-to-hip (mean of L2 + L3 and L6 + L7) + L0 + L17: the height of the
    PARSEC body standing straight, from its soles to the top of its head cone.  With
    ``ankle_height`` = 0.039 H as in ``shape_from_height`` our standing body then has the
    same sole-to-hip, hip-to-neck and neck-to-vertex lengths.  What H still decides alone:
    the hand, the foot and the virtual markers' skin offsets.

    Parameters
    ----------
    body : ParsecBody
    initial_pose : ndarray (31,)
        For the shoulder geometry (rad / mm).
    sex : {"male", "female"}

    Returns
    -------
    ParsecShape
    """
    L = body.lengths
    sole_hip = ((L[2] + L[3]) + (L[6] + L[7])) / 2
    H = float(sole_hip + L[0] + L[17])
    geo = _shoulder_geometry(body, initial_pose)
    cube = math.pi / 4

    def diam(k: int, axis: int) -> float:
        return float((body.radii[k, 0] + body.radii[k, 1]) * body.scale[k, axis])

    thigh = diam(1, 0), diam(3, 0)
    shin = diam(2, 0), diam(4, 0)
    upper = diam(5, 0), diam(7, 0)
    fore = diam(6, 0), diam(8, 0)
    ov = {
        "thigh": float((L[2] + L[6]) / 2),
        "shin": float((L[3] + L[7]) / 2 - _ANKLE_SHARE * H),
        "upper_arm": float((abs(L[10]) + abs(L[14])) / 2),
        "forearm": float((abs(L[11]) + abs(L[15])) / 2),
        "pelvis": float(_PELVIS_SHARE * L[0]),
        "torso": float((1 - _PELVIS_SHARE) * L[0]),
        "head": float(L[17]),
        "hip_width": float(L[1] + L[5]),
        "shoulder_width": geo["width"] / 1000,
        "shoulder_drop": geo["drop"] / 1000,
        "pelvis_breadth": cube * diam(0, 1), "pelvis_depth": cube * diam(0, 0),
        "torso_breadth": cube * diam(0, 1), "torso_depth": cube * diam(0, 0),
        "head_breadth": cube * diam(9, 1), "head_depth": cube * diam(9, 0),
        "thigh_breadth": cube * float(np.mean(thigh)), "thigh_depth": cube * float(np.mean(thigh)),
        "shin_breadth": cube * float(np.mean(shin)), "shin_depth": cube * float(np.mean(shin)),
        "upper_arm_breadth": cube * float(np.mean(upper)),
        "upper_arm_depth": cube * float(np.mean(upper)),
        "forearm_breadth": cube * float(np.mean(fore)),
        "forearm_depth": cube * float(np.mean(fore)),
    }
    shape = shape_from_height(H, None, sex, ov)
    mm = 1000.0
    lr = {"hip_offset": (L[1] * mm, L[5] * mm), "thigh": (L[2] * mm, L[6] * mm),
          "shin_cone": (L[3] * mm, L[7] * mm),
          "sole_to_hip": ((L[2] + L[3]) * mm, (L[6] + L[7]) * mm),
          "clavicle": (L[9] * mm, L[13] * mm), "upper_arm": (abs(L[10]) * mm, abs(L[14]) * mm),
          "forearm": (abs(L[11]) * mm, abs(L[15]) * mm),
          "thigh_diameter": (thigh[0] * mm, thigh[1] * mm),
          "shin_diameter": (shin[0] * mm, shin[1] * mm),
          "upper_arm_diameter": (upper[0] * mm, upper[1] * mm),
          "forearm_diameter": (fore[0] * mm, fore[1] * mm)}
    lr = {k: (float(a), float(b)) for k, (a, b) in lr.items()}
    return ParsecShape(shape=shape, height=H, overrides=ov, left_right_mm=lr, thorax=geo)


# ---------------------------------------------------------------------------- pose fit
_ROT_REG = ("hip_l_rotation", "hip_r_rotation")
_ROT_REG_M_PER_RAD = 0.005
"""Weak pull of the hip rotations toward 0 [m of residual per rad]: with the knees almost
straight (as in ``InitialPose.txt``) the three leg joints do not fix the thigh's rotation."""


@dataclass(frozen=True)
class PoseFit:
    """Result of :func:`convert_pose`.

    Attributes
    ----------
    pose : ndarray (26,)
        Our pose (m, rad).
    residual_mm : dict
        Distance of each fitted point (:data:`FIT_POINTS`) to its PARSEC target [mm].
    rms_mm : float
        RMS over the 14 joints [mm].
    starts : int
        Starts tried; ``best_start`` the one kept.
    """

    pose: FloatArray
    residual_mm: dict[str, float]
    rms_mm: float
    starts: int
    best_start: int


def _starts(target: FloatArray) -> list[FloatArray]:
    """Neutral poses at the PARSEC hip midpoint, heading from the hip line, with a few arm
    and leg variants."""
    names = FIT_POINTS
    lh, rh = target[names.index("LHip")], target[names.index("RHip")]
    mid = (lh + rh) / 2
    lat = lh - rh
    yaw = math.atan2(-lat[0], lat[1])        # x = y × z for the frame (x fwd, y left, z up)
    base = np.zeros(N_DOF)
    base[PELVIS_TRANSLATION] = mid
    base[DOF["pelvis_yaw"]] = yaw
    out = []
    for flex, abd, elbow in ((0.0, 0.2, 0.3), (1.2, 0.2, 1.0), (-0.5, 0.3, 0.5),
                             (0.3, 1.3, 0.5), (1.5, 1.0, 1.5)):
        for knee in (0.1, 0.6):
            q = base.copy()
            for s in ("l", "r"):
                q[DOF[f"shoulder_{s}_flexion"]] = flex
                q[DOF[f"shoulder_{s}_abduction"]] = abd
                q[DOF[f"elbow_{s}_flexion"]] = elbow
                q[DOF[f"knee_{s}_flexion"]] = knee
                q[DOF[f"hip_{s}_flexion"]] = knee / 2
            out.append(np.clip(q, LOWER, UPPER))
    return out


def convert_pose(pose: np.ndarray, body: ParsecBody, shape: BodyShape) -> PoseFit:
    """Our 26 DOF fitted to a PARSEC 31-DOF pose (module docstring, item 3).

    ``scipy.optimize.least_squares`` (trust region reflective, within
    :data:`~swarmcap.body.LOWER` / :data:`~swarmcap.body.UPPER`) on the 16 points of
    :data:`FIT_POINTS` (all weight 1) and a weak pull of the hip rotations toward 0
    (``_ROT_REG_M_PER_RAD``), from the 10 starts of ``_starts`` (neutral at the PARSEC hip
    midpoint, heading from the hip line, arm and knee variants); the lowest cost wins.

    Parameters
    ----------
    pose : ndarray (31,)
        rad / mm.
    body : ParsecBody
    shape : BodyShape
        Our body (e.g. :attr:`ParsecShape.shape`).

    Returns
    -------
    PoseFit
    """
    from scipy.optimize import least_squares

    target = parsec_joints(pose, body, shape, extra=True)          # (16, 3)
    reg_idx = np.array([DOF[n] for n in _ROT_REG])
    n_pts = len(FIT_POINTS)
    h = 1e-6

    def resid(q: FloatArray) -> FloatArray:
        p = our_fit_points(q[None], shape)[0]
        return np.concatenate([(p - target).ravel(), _ROT_REG_M_PER_RAD * q[reg_idx]])

    def jac(q: FloatArray) -> FloatArray:
        Q = np.repeat(q[None], N_DOF + 1, axis=0)
        step = np.where(q + h <= UPPER, h, -h)
        Q[1:][np.arange(N_DOF), np.arange(N_DOF)] += step
        P = our_fit_points(Q, shape).reshape(N_DOF + 1, -1)
        J = np.zeros((3 * n_pts + len(reg_idx), N_DOF))
        J[:3 * n_pts] = ((P[1:] - P[0]) / step[:, None]).T
        J[3 * n_pts + np.arange(len(reg_idx)), reg_idx] = _ROT_REG_M_PER_RAD
        return J

    best: Any = None
    best_k = -1
    starts = _starts(target)
    for k, q0 in enumerate(starts):
        r = least_squares(resid, q0, jac=jac, bounds=(LOWER, UPPER), method="trf",
                          x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=400)
        if best is None or r.cost < best.cost - 1e-12:
            best, best_k = r, k
    q = np.clip(np.asarray(best.x, np.float64), LOWER, UPPER)
    d = np.linalg.norm(our_fit_points(q[None], shape)[0] - target, axis=1) * 1000.0
    res = {n: float(v) for n, v in zip(FIT_POINTS, d, strict=True)}
    rms = float(np.sqrt(np.mean(d[:len(JOINT_NAMES)] ** 2)))
    return PoseFit(pose=q, residual_mm=res, rms_mm=rms, starts=len(starts), best_start=best_k)


# ---------------------------------------------------------------------------- capture
class ParsecCapture:
    """A PARSEC bodytrack folder as a capture for :func:`swarmcap.track.track`.

    - ``rig``: ``CALIB/Camera1.cal`` … (Bouguet; named ``Camera1`` …), 640×480;
    - ``frame(cam, i)``: the grey ``CAMn/image%04d.bmp`` as BGR (H, W, 3) uint8 — the three
      channels are equal, so there is no colour and **no skin cue**: track with
      :func:`cue_config` and :func:`fitness_config` (skin off);
    - ``given_foreground(cam, i)``: PARSEC's own ``FGn/image%04d.bmp`` (any nonzero pixel),
      for the cue extractor's ``"given"`` foreground method; the edges are ours (Canny
      distance map of the grey image, computed by the cue extractor);
    - ``shape``: :func:`parsec_shape`; ``initial_pose``: ``InitialPose.txt`` converted by
      :func:`convert_pose`; ``n_frames``: the number of frames in ``CAM1/`` (2);
    - ``info.fps``: not stated anywhere in the data or the source; ``fps`` (default 60 Hz)
      is what we assume.  It matters only through the re-diversification σ of eq. (1),
      which scales as 24 / fps (:class:`~swarmcap.optim.SigmaConfig`).  At 60 Hz our σ is
      0.4 × its 24-fps values: pelvis horizontal 20 mm, knees 4°, hips 3.2°, pelvis yaw
      1.6°, elbows 1.6°, about PARSEC's own per-frame noise (``PoseParameters.txt``:
      pelvis 13.7 / 17.2 mm, knees 5.3 / 4.3°, hips 1.3–2.7°, yaw 3.3°, elbows 2.9 / 2.6°)
      and the pelvis's 14 mm from frame 0 to frame 1 in PARSEC's output.  At 24 Hz the
      swarm would start 2.5 times as wide.  Measured (GLPSO 300×20, 5 seeds, mean joint
      distance to PARSEC's 2000×5 output in frame 0 / 1): 27.5 / 31.9 mm at 24 Hz,
      23.6 / 27.0 mm at 60 Hz, 22.6 / 24.7 mm at 120 Hz.
    """

    def __init__(self, root: str | os.PathLike[str], fps: float = DEFAULT_FPS,
                 sex: str = "male") -> None:
        from swarmcap.io.capture import CaptureInfo

        self.seq: ParsecSequence = open_parsec(root)
        self.root = self.seq.root
        self.rig = self.seq.rig
        self.n_frames = int(self.seq.n_frames)
        if self.n_frames < 1:
            raise InputError(f"{self.root}: no CAM1/image0000.bmp")
        if not (math.isfinite(fps) and fps > 0):
            raise InputError(f"PARSEC capture: fps must be > 0, got {fps}")
        self.body = self.seq.body
        self.sizing = parsec_shape(self.body, self.seq.initial_pose, sex)
        self.info = CaptureInfo(height=self.sizing.height, sex=sex,
                                shape_overrides=dict(self.sizing.overrides), fps=float(fps),
                                cameras=tuple(self.rig.names), n_frames=self.n_frames,
                                footage="images", generator="PARSEC bodytrack (Intel)",
                                height_source="BodyShapeParameters.txt")
        self.shape = self.info.shape()
        self.layout: Any = None

    def _cam(self, cam: int | str) -> int:
        if isinstance(cam, str):
            if cam not in self.rig.names:
                raise InputError(f"{self.root}: no camera {cam!r}; cameras are "
                                 f"{self.rig.names}")
            return self.rig.names.index(cam)
        c = int(cam)
        if not 0 <= c < len(self.rig):
            raise InputError(f"{self.root}: camera index {c} out of range "
                             f"0..{len(self.rig) - 1}")
        return c

    def _frame_index(self, i: int) -> int:
        if not 0 <= int(i) < self.n_frames:
            raise InputError(f"{self.root}: frame {i} out of range 0..{self.n_frames - 1}")
        return int(i)

    def frame(self, cam: int | str, i: int) -> NDArray[np.uint8]:
        """Grey ``CAMn/image%04d.bmp`` as BGR ``(H, W, 3)`` uint8 (equal channels)."""
        g = self.seq.image(self._cam(cam), self._frame_index(i))
        return np.asarray(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR), np.uint8)

    def frames(self, i: int) -> list[NDArray[np.uint8]]:
        """Frame ``i`` of every camera, rig order."""
        return [self.frame(c, i) for c in range(len(self.rig))]

    def given_foreground(self, cam: int | str, i: int) -> NDArray[np.bool_]:
        """PARSEC's foreground map ``FGn/image%04d.bmp``, ``(H, W)`` bool (nonzero)."""
        return self.seq.fg(self._cam(cam), self._frame_index(i))

    def background(self, cam: int | str) -> None:
        """No clean plates in a PARSEC set."""
        self._cam(cam)
        return None

    @cached_property
    def initial_fit(self) -> PoseFit:
        """``InitialPose.txt`` converted to our 26 DOF (:func:`convert_pose`)."""
        return convert_pose(self.seq.initial_pose, self.body, self.shape)

    @property
    def initial_pose(self) -> FloatArray:
        """Our 26-DOF pose at frame 0 (m, rad), from ``InitialPose.txt``."""
        return self.initial_fit.pose.copy()

    def truth_poses(self) -> None:
        """No ground truth (PARSEC's poses.txt is a tracker's output, see
        :mod:`swarmcap.evaluate.parsec_compare`)."""
        return None

    def truth_extra(self) -> None:
        return None

    def truth_markers(self) -> None:
        return None

    def truth_mask(self, cam: int | str, i: int) -> None:
        return None

    def truth_parts(self, cam: int | str, i: int) -> None:
        return None

    def truth_shadow(self, cam: int | str, i: int) -> None:
        return None

    def truth_visibility(self) -> None:
        return None

    def close(self) -> None:
        """Nothing to close (images are read per call)."""

    def __repr__(self) -> str:
        return (f"ParsecCapture({str(self.root)!r}, cameras={self.rig.names}, "
                f"n_frames={self.n_frames}, fps={self.info.fps:g})")


def open_parsec_capture(root: str | os.PathLike[str], fps: float = DEFAULT_FPS,
                        sex: str = "male") -> ParsecCapture:
    """Open a PARSEC bodytrack folder as a :class:`ParsecCapture`."""
    return ParsecCapture(Path(root), fps=fps, sex=sex)


def cue_config() -> Any:
    """Cue settings for a :class:`ParsecCapture`: foreground ``"given"`` (PARSEC's FG maps),
    and no skin (``skin = False``: grey images have no chromaticity, and a skin label would
    take pixels from the leg label, see :func:`swarmcap.cues.parts.label_parts`)."""
    from swarmcap.cues import CueConfig
    from swarmcap.cues.background import ForegroundConfig

    return CueConfig(fg=ForegroundConfig(method="given"), skin=False)


def fitness_config() -> Any:
    """Fitness settings for a :class:`ParsecCapture`: the defaults without the skin term
    (``use_f3=False``)."""
    from swarmcap.fitness import FitnessConfig

    return FitnessConfig(use_f3=False)
