"""The synthetic subject's body surface: tapered capsules and ellipsoids, not the tracker's cuboids.

The renderer must not see the tracker's own model (no "inverse crime"), so the synthetic body
is made of smooth primitives with its own radii, and it has more freedom than the tracker:

- the 26 tracker DOF drive the base skeleton through :func:`swarmcap.body.forward_kinematics`
  (same segment lengths, from the subject's :class:`~swarmcap.body.BodyShape`);
- seven extra angles :data:`EXTRA_DOFS` (radians) bend the ankles, wrists, spine (forward and
  sideways) and neck on top of that skeleton.

Primitives
----------
``KIND_CONE`` (0)
    A *tapered capsule* (round cone): the convex hull of a sphere of radius ``ra`` at ``p0`` and
    a sphere of radius ``rb`` at ``p1``, i.e. the union of the spheres centred on the segment
    ``p0 + s (p1 - p0)`` with radius ``ra + s (rb - ra)``, ``s`` in [0, 1].
``KIND_ELLIPSOID`` (1)
    ``{x : |diag(1/r) A^T (x - p0)| <= 1}`` with semi-axes ``r`` along the columns of ``A``.

Pieces (name: segment it rides on, kind)
----------------------------------------
pelvis (pelvis, ellipsoid); abdomen and chest (torso, ellipsoids: the torso is split at 45 % of
its length so that ``spine_bend`` bends the surface); shoulders (a capsule across the upper
chest); neck (capsule, from the chest to the head); head and hair (ellipsoids); per side:
upper arm, forearm (capsules), hand (ellipsoid), thigh, shin (capsules), instep and foot
(capsules).  Radii are this module's own fractions of stature, thickened like the cuboids when
the shape was built with a mass.

Extra DOF conventions (radians, positive as named)
---------------------------------------------------
- ``ankle_<side>_flexion``: rotation of the foot about the shin's +y axis at the ankle joint
  (``shin`` frame, ``z = -lengths["shin"]``); positive = dorsiflexion (toes up).
- ``wrist_<side>_flexion``: rotation of the hand about the forearm's +y axis at the wrist
  (``forearm`` frame, ``z = -lengths["forearm"]``); positive = palmar flexion (the palm faces
  anterior in the zero pose, so the fingers swing forward).
- ``spine_bend``: extra trunk flexion (about +y), half at the lumbar joint and half at the
  lower/upper torso split; the head and arms ride on the upper torso.
- ``neck_bend``: extra head flexion (about +y) at the neck joint (C7, the head's origin).
- ``spine_lateral_bend``: the trunk's side bend, positive to the subject's left, exactly as the
  IK body has it (:mod:`swarmcap.ik.model`): the torso's third rotation ``Rx(-angle)`` at the
  lumbar joint, after flexion and twist and before ``spine_bend``; the 26-DOF trunk cannot bend
  sideways, marker trials that do are rendered with it.

All positions are world metres (Z up, floor z = 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import (
    MARKER_NAMES,
    N_DOF,
    SEG,
    BodyShape,
    forward_kinematics,
    shape_from_height,
)
from swarmcap.body.labels import PartLabel
from swarmcap.synth.intersect import intersect_primitive
from swarmcap.synth.motion_record import EXTRA, EXTRA_DOFS, N_EXTRA

__all__ = ["EXTRA", "EXTRA_DOFS", "KIND_CONE", "KIND_ELLIPSOID", "N_EXTRA", "Appearance",
           "Surface", "build_surface",
           "piece_frames", "random_appearance", "surface_markers"]

FloatArray = NDArray[np.float64]


KIND_CONE = 0
KIND_ELLIPSOID = 1


BGR = tuple[int, int, int]


# --------------------------------------------------------------------------- appearance
@dataclass(frozen=True)
class Appearance:
    """Colours of the synthetic subject.

    Attributes
    ----------
    shirt, trousers, shoes, skin, hair : tuple of int
        BGR colours, each channel 0..255.
    sleeve : float
        Fraction of the arm (upper arm + forearm) covered by the shirt's sleeves, in [0, 1]:
        0 = bare arms, 0.5 = short sleeves covering the upper arm only, 1 = long sleeves
        (down to the wrist).  From 0 to 0.5 the sleeve covers ``2 * sleeve`` of the upper arm,
        from 0.5 to 1 the whole upper arm and ``2 * sleeve - 1`` of the forearm.
    """

    shirt: BGR = (60, 60, 170)
    trousers: BGR = (90, 50, 30)
    shoes: BGR = (30, 30, 30)
    skin: BGR = (120, 160, 215)
    hair: BGR = (30, 40, 50)
    sleeve: float = 0.5

    def __post_init__(self) -> None:
        for name in ("shirt", "trousers", "shoes", "skin", "hair"):
            col = tuple(int(c) for c in getattr(self, name))
            if len(col) != 3 or not all(0 <= c <= 255 for c in col):
                raise ValueError(f"Appearance.{name} must be a BGR triple in 0..255, got "
                                 f"{getattr(self, name)!r}")
            object.__setattr__(self, name, col)
        if not (0.0 <= float(self.sleeve) <= 1.0):
            raise ValueError(f"Appearance.sleeve must be in [0, 1], got {self.sleeve}")
        object.__setattr__(self, "sleeve", float(self.sleeve))


# Real skin tones, BGR: the ten swatches of the Monk Skin Tone scale (E. Monk, Google 2022;
# sRGB #f6ede4 #f3e7db #f7ead0 #eadaba #d7bd96 #a07e56 #825c43 #604134 #3a312a #292420).
_SKIN_TONES: tuple[BGR, ...] = (
    (228, 237, 246), (219, 231, 243), (208, 234, 247), (186, 218, 234), (150, 189, 215),
    (86, 126, 160), (67, 92, 130), (52, 65, 96), (42, 49, 58), (32, 36, 41),
)
_HAIR: tuple[BGR, ...] = ((20, 20, 25), (25, 35, 55), (30, 60, 100), (60, 110, 170),
                          (150, 150, 160), (40, 45, 60))
_SHOES: tuple[BGR, ...] = ((25, 25, 25), (240, 240, 240), (40, 60, 90), (120, 120, 120),
                           (30, 30, 120))


def random_appearance(rng: np.random.Generator) -> Appearance:
    """Plausible random clothing and a real skin tone.

    Parameters
    ----------
    rng : numpy.random.Generator

    Returns
    -------
    Appearance
        Skin: one of ten real skin tones (Monk Skin Tone scale), slightly jittered; hair from
        natural colours; shirt any saturated or muted colour; trousers from denim, khaki, black,
        grey and dark colours; sleeve length 0 (sleeveless), short or long.
    """
    def jitter(col: BGR, amount: float) -> BGR:
        c = np.asarray(col, float) * rng.uniform(1.0 - amount, 1.0 + amount)
        c = c + rng.normal(0.0, 2.0, 3)
        b, g, r = (int(v) for v in np.clip(np.round(c), 0, 255))
        return (b, g, r)

    skin = jitter(_SKIN_TONES[int(rng.integers(len(_SKIN_TONES)))], 0.05)
    hair = jitter(_HAIR[int(rng.integers(len(_HAIR)))], 0.1)
    # shirt: random hue, moderate saturation and value (HSV → BGR via a tiny conversion)
    hue = rng.uniform(0.0, 1.0)
    sat = rng.uniform(0.2, 0.85)
    val = rng.uniform(0.35, 0.95)
    shirt = _hsv_to_bgr(hue, sat, val)
    trousers_pool: list[BGR] = [(120, 80, 50), (150, 105, 70), (120, 160, 180), (30, 30, 30),
                                (90, 90, 90), (60, 45, 35), (50, 70, 60)]
    trousers = jitter(trousers_pool[int(rng.integers(len(trousers_pool)))], 0.1)
    shoes = jitter(_SHOES[int(rng.integers(len(_SHOES)))], 0.05)
    sleeve = float(rng.choice([0.0, 0.15, 0.5, 0.5, 0.9, 1.0, 1.0]))
    return Appearance(shirt=shirt, trousers=trousers, shoes=shoes, skin=skin, hair=hair,
                      sleeve=sleeve)


def _hsv_to_bgr(h: float, s: float, v: float) -> BGR:
    i = int(h * 6.0) % 6
    f = h * 6.0 - int(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return (int(round(b * 255)), int(round(g * 255)), int(round(r * 255)))


# --------------------------------------------------------------------------- surface
@dataclass(frozen=True, eq=False)
class Surface:
    """World-frame primitives of the synthetic body at one instant.

    Attributes
    ----------
    names : tuple of str
        Piece name of each of the N primitives (``"thigh_l"``, ``"hair"``, ...).
    kind : ndarray, shape (N,), int64
        ``KIND_CONE`` (tapered capsule) or ``KIND_ELLIPSOID``.
    p0, p1 : ndarray, shape (N, 3)
        Capsule end centres [m, world]; for an ellipsoid ``p0 = p1 =`` its centre.
    radii : ndarray, shape (N, 3)
        Capsule ``(ra, rb, 0)`` at ``p0`` and ``p1`` [m]; ellipsoid semi-axes [m].
    axes : ndarray, shape (N, 3, 3)
        Local frame of each primitive, columns = local x, y, z in the world (the ellipsoid's
        semi-axis directions; for capsules the frame of the segment, used for the texture).
    split_dir : ndarray, shape (N, 3)
        Unit world direction; a surface point ``x`` takes colour/part A when
        ``(x - p0) . split_dir < split_off``, else B (sleeves, shirt hem).
    split_off : ndarray, shape (N,)
        Split distance [m]; ``+inf`` = all A.
    color : ndarray, shape (N, 2, 3), uint8
        BGR colour A and B.
    part : ndarray, shape (N, 2), uint8
        :class:`~swarmcap.body.labels.PartLabel` of A and B (legs, skin or rest).
    texture : ndarray, shape (N,)
        Relative amplitude of the fixed cloth texture (0 = flat).
    segment : ndarray, shape (N,), int64
        Tracker segment (index into :data:`swarmcap.body.SEGMENTS`) the piece rides on.
    """

    names: tuple[str, ...]
    kind: NDArray[np.int64] = field(repr=False)
    p0: FloatArray = field(repr=False)
    p1: FloatArray = field(repr=False)
    radii: FloatArray = field(repr=False)
    axes: FloatArray = field(repr=False)
    split_dir: FloatArray = field(repr=False)
    split_off: FloatArray = field(repr=False)
    color: NDArray[np.uint8] = field(repr=False)
    part: NDArray[np.uint8] = field(repr=False)
    texture: FloatArray = field(repr=False)
    segment: NDArray[np.int64] = field(repr=False)

    def __post_init__(self) -> None:
        n = len(self.names)
        spec: dict[str, tuple[tuple[int, ...], type]] = {
            "kind": ((n,), np.int64), "p0": ((n, 3), np.float64), "p1": ((n, 3), np.float64),
            "radii": ((n, 3), np.float64), "axes": ((n, 3, 3), np.float64),
            "split_dir": ((n, 3), np.float64), "split_off": ((n,), np.float64),
            "color": ((n, 2, 3), np.uint8), "part": ((n, 2), np.uint8),
            "texture": ((n,), np.float64), "segment": ((n,), np.int64),
        }
        for key, (shp, dt) in spec.items():
            arr: NDArray[Any] = np.ascontiguousarray(np.asarray(getattr(self, key), dtype=dt))
            if arr.shape != shp:
                raise ValueError(f"Surface.{key} must have shape {shp}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "names", tuple(self.names))

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the primitive called ``name``."""
        return self.names.index(name)

    def bounding_spheres(self) -> tuple[FloatArray, FloatArray]:
        """Centre ``(N, 3)`` and radius ``(N,)`` [m] of a sphere enclosing each primitive."""
        c = 0.5 * (self.p0 + self.p1)
        half = 0.5 * np.linalg.norm(self.p1 - self.p0, axis=1)
        r = np.where(self.kind == KIND_CONE, half + np.max(self.radii[:, :2], axis=1),
                     np.max(self.radii, axis=1))
        return c, r

    def packed(self) -> FloatArray:
        """Geometry for the numba kernels, ``(N, 24)`` float64.

        Columns: 0-2 ``p0``, 3-5 ``p1``, 6-8 ``radii``, 9-17 ``axes`` (row-major), 18-20
        ``split_dir``, 21 ``split_off``, 22 ``texture``, 23 ``kind``.
        """
        n = len(self)
        out = np.zeros((n, 24))
        out[:, 0:3] = self.p0
        out[:, 3:6] = self.p1
        out[:, 6:9] = self.radii
        out[:, 9:18] = self.axes.reshape(n, 9)
        out[:, 18:21] = self.split_dir
        out[:, 21] = self.split_off
        out[:, 22] = self.texture
        out[:, 23] = self.kind
        return out


# --------------------------------------------------------------------------- geometry
def _ry(angle: float) -> FloatArray:
    """4×4 rotation about +y (positive turns +z toward +x)."""
    from swarmcap.rotations import axis_rotation, homogeneous

    return homogeneous(axis_rotation(1, angle))


def _rx(angle: float) -> FloatArray:
    """4×4 rotation about +x (positive turns +y toward +z)."""
    from swarmcap.rotations import axis_rotation, homogeneous

    return homogeneous(axis_rotation(0, angle))


def _tr(x: float, y: float, z: float) -> FloatArray:
    M = np.eye(4)
    M[:3, 3] = (x, y, z)
    return M


_SPLIT = 0.45  # lower/upper torso split, fraction of lengths["torso"] above the lumbar joint


def _check_pose_extra(pose: FloatArray, extra: FloatArray | None) -> tuple[FloatArray, FloatArray]:
    q = np.asarray(pose, dtype=np.float64)
    if q.shape != (N_DOF,):
        raise ValueError(f"pose must have shape ({N_DOF},), got {q.shape}")
    e = np.zeros(N_EXTRA) if extra is None else np.asarray(extra, dtype=np.float64)
    if e.shape != (N_EXTRA,):
        raise ValueError(f"extra must have shape ({N_EXTRA},) (EXTRA_DOFS), got {e.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(e))):
        raise ValueError("pose and extra must be finite")
    return q, e


def piece_frames(shape: BodyShape, pose: FloatArray,
                 extra: FloatArray | None = None) -> dict[str, FloatArray]:
    """Frames of the synthetic body's pieces, tracker FK plus the extra joints.

    Parameters
    ----------
    shape : BodyShape
    pose : ndarray, shape (26,)
        Tracker DOF (m, rad).
    extra : ndarray, shape (7,), optional
        :data:`EXTRA_DOFS` (rad); zeros when omitted.

    Returns
    -------
    dict of str to ndarray (4, 4)
        Piece-to-world transforms [m]: ``pelvis``, ``torso_low`` (lumbar joint),
        ``torso_up`` (the torso split point), ``head``, ``upper_arm_<s>``, ``forearm_<s>``,
        ``hand_<s>`` (wrist joint), ``thigh_<s>``, ``shin_<s>``, ``foot_<s>`` (ankle joint).
    """
    q, e = _check_pose_extra(pose, extra)
    T = forward_kinematics(q[None], shape)[0]
    L = shape.lengths
    z_s = _SPLIT * L["torso"]
    bend = e[EXTRA["spine_bend"]]
    torso = T[SEG["torso"]] @ _rx(-e[EXTRA["spine_lateral_bend"]])
    low = torso @ _ry(0.5 * bend)
    up = low @ _tr(0.0, 0.0, z_s) @ _ry(0.5 * bend)
    # moves everything above the split from the tracker's torso to the bent one
    delta = up @ np.linalg.inv(T[SEG["torso"]] @ _tr(0.0, 0.0, z_s))
    F: dict[str, FloatArray] = {"pelvis": T[SEG["pelvis"]], "torso_low": low, "torso_up": up}
    F["head"] = delta @ T[SEG["head"]] @ _ry(e[EXTRA["neck_bend"]])
    for s in ("l", "r"):
        F[f"upper_arm_{s}"] = delta @ T[SEG[f"upper_arm_{s}"]]
        F[f"forearm_{s}"] = delta @ T[SEG[f"forearm_{s}"]]
        F[f"hand_{s}"] = (F[f"forearm_{s}"] @ _tr(0.0, 0.0, -L["forearm"])
                          @ _ry(-e[EXTRA[f"wrist_{s}_flexion"]]))
        F[f"thigh_{s}"] = T[SEG[f"thigh_{s}"]]
        F[f"shin_{s}"] = T[SEG[f"shin_{s}"]]
        F[f"foot_{s}"] = (F[f"shin_{s}"] @ _tr(0.0, 0.0, -L["shin"])
                          @ _ry(-e[EXTRA[f"ankle_{s}_flexion"]]))
    return F


def _thickness(shape: BodyShape) -> float:
    """Girth factor of ``shape`` relative to the default shape of its height (mass effect)."""
    ref = shape_from_height(shape.height)
    ext = (shape.box_hi - shape.box_lo)[:, :2]
    ref_ext = (ref.box_hi - ref.box_lo)[:, :2]
    return float(np.clip(np.median(ext / ref_ext), 0.6, 1.8))


@dataclass(frozen=True)
class _Piece:
    name: str
    frame: str                 # key of piece_frames
    segment: str               # tracker segment
    kind: int
    a: tuple[float, float, float]     # p0 (cone) or centre (ellipsoid), piece frame [m]
    b: tuple[float, float, float]     # p1 (cone); unused for ellipsoids
    radii: tuple[float, float, float]
    look: str                  # colour key: shirt, trousers, shoes, skin, hair, sleeve_*, hem
    b_frame: str = ""          # frame of ``b`` when it differs (the neck spans two frames)


def _pieces(shape: BodyShape) -> list[_Piece]:
    """The body's primitives in piece frames (own radii, fractions of stature)."""
    H = shape.height
    k = _thickness(shape)
    L = shape.lengths
    Lt, Lp, Lh = L["torso"], L["pelvis"], L["head"]
    z_s = _SPLIT * Lt
    sh_z = Lt - L["shoulder_drop"]          # shoulder height above the lumbar joint
    hw = 0.5 * L["shoulder_width"]
    foot, ha = L["foot"], L["ankle_height"]
    r_heel, r_toe = 0.021 * H * k, 0.016 * H * k
    E, C = KIND_ELLIPSOID, KIND_CONE
    o = (0.0, 0.0, 0.0)
    P: list[_Piece] = [
        _Piece("pelvis", "pelvis", "pelvis", E, (-0.004 * H, 0.0, 0.30 * Lp), o,
               (0.058 * H * k, 0.093 * H * k, 0.075 * H), "hem"),
        _Piece("abdomen", "torso_low", "torso", E, (0.002 * H, 0.0, 0.25 * Lt), o,
               (0.051 * H * k, 0.077 * H * k, 0.29 * Lt), "shirt"),
        _Piece("chest", "torso_up", "torso", E, (0.0, 0.0, 0.24 * Lt), o,
               (0.062 * H * k, 0.094 * H * k, 0.34 * Lt), "shirt"),
        _Piece("shoulders", "torso_up", "torso", C, (0.0, hw - 0.030 * H, sh_z - z_s),
               (0.0, -hw + 0.030 * H, sh_z - z_s), (0.038 * H * k, 0.038 * H * k, 0.0),
               "shirt"),
        _Piece("neck", "torso_up", "head", C, (0.004 * H, 0.0, Lt - z_s - 0.02 * H),
               (0.010 * H, 0.0, 0.050 * H), (0.030 * H * k, 0.027 * H * k, 0.0), "skin",
               b_frame="head"),
        _Piece("head", "head", "head", E, (0.012 * H, 0.0, Lh - 0.066 * H), o,
               (0.057 * H, 0.046 * H, 0.066 * H), "skin"),
        _Piece("hair", "head", "head", E, (-0.002 * H, 0.0, Lh - 0.058 * H), o,
               (0.054 * H, 0.0485 * H, 0.061 * H), "hair"),
    ]
    for s in ("l", "r"):
        P += [
            _Piece(f"upper_arm_{s}", f"upper_arm_{s}", f"upper_arm_{s}", C, o,
                   (0.0, 0.0, -L["upper_arm"]), (0.034 * H * k, 0.027 * H * k, 0.0),
                   "sleeve_upper"),
            _Piece(f"forearm_{s}", f"forearm_{s}", f"forearm_{s}", C, o,
                   (0.0, 0.0, -L["forearm"]), (0.025 * H * k, 0.018 * H * k, 0.0),
                   "sleeve_fore"),
            _Piece(f"hand_{s}", f"hand_{s}", f"forearm_{s}", E, (0.0, 0.0, -1.0 * L["hand"]), o,
                   (0.0125 * H * k, 0.025 * H * k, 1.1 * L["hand"]), "skin"),
            _Piece(f"thigh_{s}", f"thigh_{s}", f"thigh_{s}", C, o, (0.0, 0.0, -L["thigh"]),
                   (0.047 * H * k, 0.031 * H * k, 0.0), "trousers"),
            _Piece(f"shin_{s}", f"shin_{s}", f"shin_{s}", C, o, (0.0, 0.0, -L["shin"]),
                   (0.031 * H * k, 0.020 * H * k, 0.0), "trousers"),
            _Piece(f"instep_{s}", f"foot_{s}", f"shin_{s}", C, (0.0, 0.0, -0.005 * H),
                   (0.40 * foot, 0.0, -ha + 0.017 * H * k), (0.020 * H * k, 0.017 * H * k, 0.0),
                   "shoes"),
            _Piece(f"foot_{s}", f"foot_{s}", f"shin_{s}", C,
                   (-0.20 * foot + r_heel, 0.0, -ha + r_heel),
                   (0.80 * foot - r_toe, 0.0, -ha + r_toe), (r_heel, r_toe, 0.0), "shoes"),
        ]
    return P


_LOOK_TEXTURE = {"shirt": 0.06, "trousers": 0.07, "shoes": 0.03, "skin": 0.015, "hair": 0.10,
                 "hem": 0.06, "sleeve_upper": 0.06, "sleeve_fore": 0.06}


def build_surface(shape: BodyShape, pose: FloatArray, extra: FloatArray | None,
                  appearance: Appearance) -> Surface:
    """World-frame primitives of the synthetic body in one pose.

    Parameters
    ----------
    shape : BodyShape
        The subject (segment lengths; girth follows the shape's thickness).
    pose : ndarray, shape (26,)
        Tracker DOF (m, rad).
    extra : ndarray, shape (7,) or None
        :data:`EXTRA_DOFS` (rad); ``None`` = zeros.
    appearance : Appearance

    Returns
    -------
    Surface
    """
    F = piece_frames(shape, pose, extra)
    pieces = _pieces(shape)
    L = shape.lengths
    sl = appearance.sleeve
    cover_upper = min(1.0, 2.0 * sl) * L["upper_arm"]       # sleeve length on each piece [m]
    cover_fore = max(0.0, 2.0 * sl - 1.0) * L["forearm"]
    n = len(pieces)
    kind = np.zeros(n, np.int64)
    p0 = np.zeros((n, 3))
    p1 = np.zeros((n, 3))
    radii = np.zeros((n, 3))
    axes = np.zeros((n, 3, 3))
    sdir = np.zeros((n, 3))
    soff = np.full(n, np.inf)
    color = np.zeros((n, 2, 3), np.uint8)
    part = np.zeros((n, 2), np.uint8)
    tex = np.zeros(n)
    seg = np.zeros(n, np.int64)
    ap = appearance
    for i, pc in enumerate(pieces):
        M = F[pc.frame]
        Mb = F[pc.b_frame] if pc.b_frame else M
        kind[i] = pc.kind
        p0[i] = M[:3, :3] @ np.asarray(pc.a) + M[:3, 3]
        p1[i] = (Mb[:3, :3] @ np.asarray(pc.b) + Mb[:3, 3]) if pc.kind == KIND_CONE else p0[i]
        radii[i] = pc.radii
        axes[i] = M[:3, :3]
        seg[i] = SEG[pc.segment]
        tex[i] = _LOOK_TEXTURE[pc.look]
        look = pc.look
        a_col, b_col = ap.shirt, ap.skin
        a_part, b_part = PartLabel.REST, PartLabel.SKIN
        if look == "sleeve_upper" or look == "sleeve_fore":
            cover = cover_upper if look == "sleeve_upper" else cover_fore
            axis = p1[i] - p0[i]
            sdir[i] = axis / np.linalg.norm(axis)
            # a bare arm (cover 0) is skin up to the shoulder cap; a full sleeve covers the cap
            soff[i] = cover if cover > 0.0 else -np.inf
            if (look == "sleeve_fore" and sl >= 1.0) or (look == "sleeve_upper" and sl > 0.5):
                soff[i] = np.inf     # the sleeve covers the end cap too
        elif look == "hem":
            # trousers up to 55 % of the pelvis height, the shirt above
            a_col, b_col = ap.trousers, ap.shirt
            a_part, b_part = PartLabel.REST, PartLabel.REST
            sdir[i] = M[:3, 2]
            soff[i] = 0.55 * L["pelvis"] - pc.a[2]
        else:
            a_col = {"shirt": ap.shirt, "trousers": ap.trousers, "shoes": ap.shoes,
                     "skin": ap.skin, "hair": ap.hair}[look]
            a_part = {"shirt": PartLabel.REST, "trousers": PartLabel.LEGS,
                      "shoes": PartLabel.LEGS, "skin": PartLabel.SKIN,
                      "hair": PartLabel.REST}[look]
            b_col, b_part = a_col, a_part
            sdir[i] = M[:3, 2]
        color[i, 0], color[i, 1] = a_col, b_col
        part[i] = (a_part, b_part)
    return Surface(names=tuple(p.name for p in pieces), kind=kind, p0=p0, p1=p1, radii=radii,
                   axes=axes, split_dir=sdir, split_off=soff, color=color, part=part,
                   texture=tex, segment=seg)


# --------------------------------------------------------------------------- markers
# name: (piece frame, anchor in that frame [fractions resolved below], direction, pieces hit)
def _marker_specs(shape: BodyShape) -> list[tuple[str, str, FloatArray, FloatArray,
                                                   tuple[str, ...]]]:
    H = shape.height
    L = shape.lengths
    Lt, Lp = L["torso"], L["pelvis"]
    z_s = _SPLIT * Lt
    head_c = (0.01 * H, 0.0, L["head"] - 0.066 * H)
    head_group = ("head", "hair")
    trunk = ("pelvis", "abdomen", "chest", "shoulders", "neck")
    foot, ha = L["foot"], L["ankle_height"]
    out: list[tuple[str, str, FloatArray, FloatArray, tuple[str, ...]]] = []

    def put(name: str, frame: str, anchor: Sequence[float], direction: Sequence[float],
            pieces: tuple[str, ...]) -> None:
        assert MARKER_NAMES[len(out)] == name, name
        d = np.asarray(direction, float)
        out.append((name, frame, np.asarray(anchor, float), d / np.linalg.norm(d), pieces))

    put("LFHD", "head", head_c, (0.8, 0.5, 0.35), head_group)
    put("RFHD", "head", head_c, (0.8, -0.5, 0.35), head_group)
    put("LBHD", "head", head_c, (-0.8, 0.5, 0.35), head_group)
    put("RBHD", "head", head_c, (-0.8, -0.5, 0.35), head_group)
    put("C7", "torso_up", (0.0, 0.0, Lt - z_s), (-1.0, 0.0, 0.25), trunk)
    put("T10", "torso_up", (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), trunk)
    put("CLAV", "torso_up", (0.0, 0.0, 0.93 * Lt - z_s), (1.0, 0.0, 0.0), trunk)
    put("STRN", "torso_up", (0.0, 0.0, 0.55 * Lt - z_s), (1.0, 0.0, 0.0), trunk)
    put("RBAK", "torso_up", (0.0, -0.05 * H, 0.70 * Lt - z_s), (-1.0, 0.0, 0.0), trunk)
    put("LASI", "pelvis", (0.0, 0.055 * H, 0.45 * Lp), (1.0, 0.25, 0.0), trunk)
    put("RASI", "pelvis", (0.0, -0.055 * H, 0.45 * Lp), (1.0, -0.25, 0.0), trunk)
    put("LPSI", "pelvis", (0.0, 0.025 * H, 0.45 * Lp), (-1.0, 0.0, 0.0), trunk)
    put("RPSI", "pelvis", (0.0, -0.025 * H, 0.45 * Lp), (-1.0, 0.0, 0.0), trunk)
    for side, sg in (("L", 1.0), ("R", -1.0)):
        s = side.lower()
        arm = (f"upper_arm_{s}", f"forearm_{s}", f"hand_{s}")
        put(f"{side}SHO", f"upper_arm_{s}", (0.0, 0.0, 0.0), (0.0, 0.3 * sg, 1.0),
            arm + ("shoulders", "chest"))
        put(f"{side}UPA", f"upper_arm_{s}", (0.0, 0.0, -0.5 * L["upper_arm"]), (0.0, sg, 0.0),
            arm)
        put(f"{side}ELB", f"upper_arm_{s}", (0.0, 0.0, -L["upper_arm"]), (0.0, sg, 0.0), arm)
        put(f"{side}FRM", f"forearm_{s}", (0.0, 0.0, -0.5 * L["forearm"]), (0.0, sg, 0.0), arm)
        put(f"{side}WRA", f"forearm_{s}", (0.0, 0.0, -L["forearm"]), (0.0, sg, 0.0), arm)
        put(f"{side}WRB", f"forearm_{s}", (0.0, 0.0, -L["forearm"]), (0.0, -sg, 0.0), arm)
        put(f"{side}FIN", f"hand_{s}", (0.0, 0.3 * sg * 0.025 * H, -L["hand"]),
            (-1.0, 0.0, 0.0), arm)
    for side, sg in (("L", 1.0), ("R", -1.0)):
        s = side.lower()
        # each ray meets only the pieces around its own landmark, so another limb that happens
        # to lie on the ray (the thigh above the toes in mid-stance) is never hit
        knee = (f"thigh_{s}", f"shin_{s}")
        foot_pieces = (f"instep_{s}", f"foot_{s}")
        put(f"{side}THI", f"thigh_{s}", (0.0, 0.0, -0.55 * L["thigh"]), (0.0, sg, 0.0),
            (f"thigh_{s}",))
        put(f"{side}KNE", f"thigh_{s}", (0.0, 0.0, -L["thigh"]), (0.0, sg, 0.0), knee)
        put(f"{side}TIB", f"shin_{s}", (0.0, 0.0, -0.55 * L["shin"]), (0.0, sg, 0.0),
            (f"shin_{s}",))
        put(f"{side}ANK", f"shin_{s}", (0.0, 0.0, -L["shin"]), (0.0, sg, 0.0),
            (f"shin_{s}",) + foot_pieces)
        leg = foot_pieces
        r_heel = 0.021 * H * _thickness(shape)
        put(f"{side}HEE", f"foot_{s}", (-0.20 * foot + r_heel, 0.0, -ha + r_heel),
            (-1.0, 0.0, 0.15), leg)
        put(f"{side}TOE", f"foot_{s}", (0.52 * foot, 0.0, -ha + 0.015 * H), (0.0, 0.0, 1.0),
            leg)
    return out


def surface_markers(shape: BodyShape, pose: FloatArray,
                    extra: FloatArray | None = None) -> FloatArray:
    """The 39 Plug-in Gait markers on this body's skin/clothes surface.

    Each marker has an anchor inside its body part and an outward direction (both fixed in a
    piece frame, following the Plug-in Gait guide: ``?ASI`` on the front of the pelvis,
    ``?ANK`` on the lateral malleolus, ``?HEE`` on the back of the heel, ``?TOE`` on top of the
    forefoot, ``?FIN`` on the back of the hand, ...).  The marker is the point where a ray from
    outside along that direction first meets the surface of the part's pieces, so it lies
    exactly on the visible surface (the marker ball's own radius is not added).

    Parameters
    ----------
    shape : BodyShape
    pose : ndarray, shape (26,)
        Tracker DOF (m, rad).
    extra : ndarray, shape (7,), optional
        :data:`EXTRA_DOFS` (rad).

    Returns
    -------
    ndarray, shape (39, 3)
        World positions [m], order of :data:`swarmcap.body.MARKER_NAMES`.
    """
    F = piece_frames(shape, pose, extra)
    surf = build_surface(shape, pose, extra, Appearance())
    prm = surf.packed()
    out = np.empty((len(MARKER_NAMES), 3))
    reach = 1.0
    for m, (name, frame, anchor, direction, pieces) in enumerate(_marker_specs(shape)):
        M = F[frame]
        a = M[:3, :3] @ anchor + M[:3, 3]
        d = M[:3, :3] @ direction
        ro = a + reach * d
        rd = -d
        best = np.inf
        for pname in pieces:
            t, _, _, _ = intersect_primitive(prm[surf.index(pname)], ro, rd)
            if 0.0 <= t < best:
                best = t
        if not np.isfinite(best) or best > reach:
            raise RuntimeError(f"surface_markers: marker {name} missed its surface")
        out[m] = ro + best * rd
    return out
