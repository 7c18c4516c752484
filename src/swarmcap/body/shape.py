"""Segment dimensions of the cuboid body, scaled from subject height.

Lengths follow de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", J. Biomech. 29(9):1223-1230, Table 1 (segment lengths as a fraction of stature,
male and female).  Breadths and depths, which de Leva does not give, follow the body-segment
proportions of Drillis & Contini (1966) as reproduced in Winter, *Biomechanics and Motor
Control of Human Movement* (4th ed., 2009), Fig. 4.1 (shoulder breadth 0.259 H, hip
breadth 0.191 H, ankle height 0.039 H, foot length 0.152 H) and, for limb girths, typical
adult ratios of the ANSUR II survey (Gordon et al. 2014) divided by π.  These are body
diameters; the cuboid sides are π/4 of them (equal mean projected width, see
:func:`shape_from_height`).  Mass, when given, thickens the breadth and depth of every cuboid
by sqrt(BMI / 22.5) (volume grows with mass at fixed height).

All dimensions are in metres, in segment frames (see :mod:`swarmcap.body.skeleton`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.skeleton import N_SEGMENTS, SEG, SEGMENTS

DE_LEVA: Mapping[str, Mapping[str, float]] = {
    "male": dict(stature=1741.0, head=242.9, upper_trunk=242.1, mid_trunk=215.5,
                 lower_trunk=145.7, upper_arm=281.7, forearm=268.9, hand=86.2,
                 thigh=422.2, shank=434.0, foot=258.1),
    "female": dict(stature=1735.0, head=243.7, upper_trunk=228.0, mid_trunk=205.3,
                   lower_trunk=181.5, upper_arm=275.1, forearm=264.3, hand=78.0,
                   thigh=368.5, shank=432.3, foot=228.3),
}
"""de Leva (1996) Table 1: segment lengths and stature [mm], ``"male"`` and ``"female"``."""

# Breadths (y extent) and depths (x extent) as fractions of stature.
_BREADTH = dict(pelvis=0.191, torso=0.180, head=0.090, upper_arm=0.055, forearm=0.045,
                thigh=0.090, shin=0.062)
_DEPTH = dict(pelvis=0.115, torso=0.120, head=0.110, upper_arm=0.055, forearm=0.042,
              thigh=0.095, shin=0.068)


@dataclass(frozen=True, eq=False)
class BodyShape:
    """Dimensions of the 11-cuboid body.

    Attributes
    ----------
    height : float
        Subject stature [m].
    lengths : dict
        Named lengths [m]: ``pelvis`` (hip centres → lumbar joint), ``torso`` (lumbar → C7),
        ``head`` (C7 → vertex), ``upper_arm``, ``forearm``, ``hand``, ``thigh``, ``shin``
        (knee → ankle), ``ankle_height``, ``foot``, ``hip_width`` (between hip centres),
        ``shoulder_width`` (between shoulder centres), ``shoulder_drop`` (C7 → shoulder centre,
        downwards).
    offsets : ndarray, shape (11, 3)
        Each segment's joint centre in its parent's frame [m] (pelvis: zeros).
    box_lo, box_hi : ndarray, shape (11, 3)
        Cuboid corners, min and max, in each segment's own frame [m].
    """

    height: float
    lengths: Mapping[str, float]
    offsets: NDArray[np.float64] = field(repr=False)
    box_lo: NDArray[np.float64] = field(repr=False)
    box_hi: NDArray[np.float64] = field(repr=False)

    def __post_init__(self) -> None:
        for name in ("offsets", "box_lo", "box_hi"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (N_SEGMENTS, 3):
                raise ValueError(f"BodyShape.{name} must be (11, 3), got {arr.shape}")
            arr = arr.copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if np.any(self.box_hi <= self.box_lo):
            raise ValueError("BodyShape: every cuboid needs box_hi > box_lo")

    def dims(self) -> dict[str, tuple[float, float, float]]:
        """Cuboid (depth x, breadth y, length z) per segment [m]."""
        ext = self.box_hi - self.box_lo
        return {s: (float(ext[i, 0]), float(ext[i, 1]), float(ext[i, 2]))
                for i, s in enumerate(SEGMENTS)}

    def standing_pelvis_height(self) -> float:
        """Height of the pelvis origin above the floor when standing straight [m]."""
        return self.lengths["thigh"] + self.lengths["shin"] + self.lengths["ankle_height"]


def shape_from_height(
    height: float = 1.75,
    mass: float | None = None,
    sex: str = "male",
    overrides: Mapping[str, float] | None = None,
) -> BodyShape:
    """Anthropometric cuboid body for a subject of the given stature.

    Parameters
    ----------
    height : float
        Stature [m], 0.5 to 2.5.
    mass : float, optional
        Body mass [kg]; scales breadth and depth by sqrt(BMI / 22.5).
    sex : {"male", "female"}
        Which column of de Leva (1996) to use.
    overrides : mapping, optional
        Replace any named length of :attr:`BodyShape.lengths` [m], or a cuboid breadth/depth
        with keys ``"<segment kind>_breadth"`` / ``"<segment kind>_depth"`` (kinds: pelvis,
        torso, head, upper_arm, forearm, thigh, shin).

    Returns
    -------
    BodyShape
    """
    if not (0.5 <= float(height) <= 2.5):
        raise ValueError(f"subject height must be in metres between 0.5 and 2.5, got {height}")
    if sex not in DE_LEVA:
        raise ValueError(f"sex must be 'male' or 'female', got {sex!r}")
    H = float(height)
    dl = DE_LEVA[sex]
    r = {k: v / dl["stature"] for k, v in dl.items() if k != "stature"}
    L: dict[str, float] = {
        "pelvis": r["lower_trunk"] * H,
        "torso": (r["upper_trunk"] + r["mid_trunk"]) * H,
        "head": r["head"] * H,
        "upper_arm": r["upper_arm"] * H,
        "forearm": r["forearm"] * H,
        "hand": r["hand"] * H,
        "thigh": r["thigh"] * H,
        "shin": r["shank"] * H,
        "ankle_height": 0.039 * H,
        "foot": 0.152 * H,
        "hip_width": 0.100 * H,
        "shoulder_width": 0.200 * H,
        "shoulder_drop": 0.045 * H,
    }
    thick = 1.0
    if mass is not None:
        if not (10.0 <= float(mass) <= 300.0):
            raise ValueError(f"subject mass must be in kg between 10 and 300, got {mass}")
        thick = float(np.sqrt((float(mass) / H**2) / 22.5))
    # A cuboid stands for a rounded limb: by Cauchy's formula the mean projected width of a
    # convex body is its perimeter / π, so a rectangle matches an ellipse of the same
    # diameters (seen from all directions on average) when its sides are π/4 of them.
    cube = np.pi / 4.0
    breadth = {k: v * H * thick * cube for k, v in _BREADTH.items()}
    depth = {k: v * H * thick * cube for k, v in _DEPTH.items()}
    for key, val in (overrides or {}).items():
        val = float(val)
        if not (0.0 < val < 2.5):
            raise ValueError(f"shape override {key!r} must be a length in metres, got {val}")
        if key in L:
            L[key] = val
        elif key.endswith("_breadth") and key[: -len("_breadth")] in breadth:
            breadth[key[: -len("_breadth")]] = val
        elif key.endswith("_depth") and key[: -len("_depth")] in depth:
            depth[key[: -len("_depth")]] = val
        else:
            raise ValueError(f"unknown shape override {key!r}; known: {sorted(L)} and "
                             "<kind>_breadth / <kind>_depth")
    return _build(H, L, breadth, depth)


def _build(H: float, L: dict[str, float], breadth: dict[str, float],
           depth: dict[str, float]) -> BodyShape:
    off = np.zeros((N_SEGMENTS, 3))
    lo = np.zeros((N_SEGMENTS, 3))
    hi = np.zeros((N_SEGMENTS, 3))

    def box(seg: str, kind: str, z0: float, z1: float, x_shift: float = 0.0) -> None:
        i = SEG[seg]
        lo[i] = (-depth[kind] / 2 + x_shift, -breadth[kind] / 2, z0)
        hi[i] = (depth[kind] / 2 + x_shift, breadth[kind] / 2, z1)

    off[SEG["torso"]] = (0.0, 0.0, L["pelvis"])
    off[SEG["head"]] = (0.0, 0.0, L["torso"])
    sh_z = L["torso"] - L["shoulder_drop"]
    off[SEG["upper_arm_l"]] = (0.0, L["shoulder_width"] / 2, sh_z)
    off[SEG["upper_arm_r"]] = (0.0, -L["shoulder_width"] / 2, sh_z)
    off[SEG["forearm_l"]] = (0.0, 0.0, -L["upper_arm"])
    off[SEG["forearm_r"]] = (0.0, 0.0, -L["upper_arm"])
    off[SEG["thigh_l"]] = (0.0, L["hip_width"] / 2, 0.0)
    off[SEG["thigh_r"]] = (0.0, -L["hip_width"] / 2, 0.0)
    off[SEG["shin_l"]] = (0.0, 0.0, -L["thigh"])
    off[SEG["shin_r"]] = (0.0, 0.0, -L["thigh"])

    box("pelvis", "pelvis", -0.035 * H, L["pelvis"])
    # the torso cuboid stops at the shoulders' top; the head cuboid includes the neck
    box("torso", "torso", 0.0, L["torso"])
    box("head", "head", 0.0, L["head"], x_shift=0.01 * H)
    for side in ("l", "r"):
        box(f"upper_arm_{side}", "upper_arm", -L["upper_arm"], 0.02 * H)
        box(f"forearm_{side}", "forearm", -(L["forearm"] + L["hand"]), 0.0)
        box(f"thigh_{side}", "thigh", -L["thigh"], 0.02 * H)
        # the shin reaches the floor: it stands for the lower leg and the foot's height
        box(f"shin_{side}", "shin", -(L["shin"] + L["ankle_height"]), 0.0)
    return BodyShape(height=H, lengths=dict(L), offsets=off, box_lo=lo, box_hi=hi)


CORNER_SIGNS: NDArray[np.int64] = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    dtype=np.int64,
)
"""Corner order of a cuboid: bit pattern (x, y, z) choosing lo (0) or hi (1) per axis;
corners 0-3 are the z-low face counter-clockwise seen from +z, 4-7 the z-high face."""

CUBOID_EDGES: NDArray[np.int64] = np.array(
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
     [0, 4], [1, 5], [2, 6], [3, 7]], dtype=np.int64)
"""The 12 edges of a cuboid as pairs of corner indices."""


def local_corners(shape: BodyShape) -> NDArray[np.float64]:
    """Cuboid corners in each segment's frame, ``(11, 8, 3)`` [m], order of CORNER_SIGNS."""
    sel = CORNER_SIGNS[None, :, :].astype(bool)
    return np.where(sel, shape.box_hi[:, None, :], shape.box_lo[:, None, :])
