"""Virtual markers: the 39 Vicon Plug-in Gait full-body markers, and named joint centres.

Each marker is fixed in one segment's frame, placed where the Plug-in Gait guide (Vicon,
"Plug-in Gait Reference Guide", 2017) puts it on the skin: 4 head, 5 torso, 4 pelvis,
7 per arm, 6 per leg — the set the paper counts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.kinematics import forward_kinematics, transform_points
from swarmcap.body.shape import BodyShape
from swarmcap.body.skeleton import SEG

MARKER_NAMES: tuple[str, ...] = (
    "LFHD", "RFHD", "LBHD", "RBHD",
    "C7", "T10", "CLAV", "STRN", "RBAK",
    "LASI", "RASI", "LPSI", "RPSI",
    "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN",
    "RSHO", "RUPA", "RELB", "RFRM", "RWRA", "RWRB", "RFIN",
    "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
    "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE",
)
"""The 39 Plug-in Gait marker names, in output order."""

N_MARKERS = len(MARKER_NAMES)
MARKER = {n: i for i, n in enumerate(MARKER_NAMES)}

MARKER_GROUPS: dict[str, tuple[str, ...]] = {
    "head": MARKER_NAMES[0:4],
    "torso": MARKER_NAMES[4:9],
    "pelvis": MARKER_NAMES[9:13],
    "arm_l": MARKER_NAMES[13:20],
    "arm_r": MARKER_NAMES[20:27],
    "leg_l": MARKER_NAMES[27:33],
    "leg_r": MARKER_NAMES[33:39],
}


def marker_layout(shape: BodyShape) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Segment index ``(39,)`` and segment-frame offset ``(39, 3)`` [m] of every marker.

    Markers sit on the skin over their anatomical landmark, not on the cuboid faces (the
    cuboids are a coarse volume; a real marker sits on the skin).  Landmark heights come from
    the segment lengths of the shape; skin depths in front of/behind/beside the joint axis
    are typical adult values as fractions of stature H (e.g. the ASIS ≈ 0.037 H in front of
    and 0.064 H beside the hip-centre line, the lateral femoral epicondyle ≈ 0.03 H beside the
    knee centre; after the anthropometric landmark tables of Bell et al. 1990 and the Plug-in
    Gait guide's marker descriptions).
    """
    L = shape.lengths
    H = shape.height
    seg: list[int] = []
    off: list[tuple[float, float, float]] = []

    def put(name: str, segment: str, x: float, y: float, z: float) -> None:
        assert MARKER_NAMES[len(seg)] == name, name
        seg.append(SEG[segment])
        off.append((x, y, z))

    zf = 0.67 * L["head"]
    put("LFHD", "head", 0.055 * H, 0.027 * H, zf)
    put("RFHD", "head", 0.055 * H, -0.027 * H, zf)
    put("LBHD", "head", -0.040 * H, 0.032 * H, zf)
    put("RBHD", "head", -0.040 * H, -0.032 * H, zf)
    Lt = L["torso"]
    put("C7", "torso", -0.025 * H, 0.0, 1.02 * Lt)
    put("T10", "torso", -0.045 * H, 0.0, 0.45 * Lt)
    put("CLAV", "torso", 0.045 * H, 0.0, 0.93 * Lt)
    put("STRN", "torso", 0.057 * H, 0.0, 0.55 * Lt)
    put("RBAK", "torso", -0.053 * H, -0.050 * H, 0.70 * Lt)
    za = 0.45 * L["pelvis"]
    put("LASI", "pelvis", 0.037 * H, 0.064 * H, za)
    put("RASI", "pelvis", 0.037 * H, -0.064 * H, za)
    put("LPSI", "pelvis", -0.059 * H, 0.025 * H, za)
    put("RPSI", "pelvis", -0.059 * H, -0.025 * H, za)
    for side, sg in (("L", 1.0), ("R", -1.0)):
        s = side.lower()
        put(f"{side}SHO", f"upper_arm_{s}", 0.0, sg * 0.010 * H, 0.033 * H)
        put(f"{side}UPA", f"upper_arm_{s}", 0.0, sg * 0.030 * H, -0.5 * L["upper_arm"])
        put(f"{side}ELB", f"upper_arm_{s}", 0.0, sg * 0.027 * H, -L["upper_arm"])
        put(f"{side}FRM", f"forearm_{s}", 0.0, sg * 0.022 * H, -0.5 * L["forearm"])
        put(f"{side}WRA", f"forearm_{s}", 0.0, sg * 0.019 * H, -L["forearm"])
        put(f"{side}WRB", f"forearm_{s}", 0.0, -sg * 0.019 * H, -L["forearm"])
        put(f"{side}FIN", f"forearm_{s}", -0.012 * H, sg * 0.007 * H,
            -(L["forearm"] + L["hand"]))
    for side, sg in (("L", 1.0), ("R", -1.0)):
        s = side.lower()
        put(f"{side}THI", f"thigh_{s}", 0.0, sg * 0.038 * H, -0.55 * L["thigh"])
        put(f"{side}KNE", f"thigh_{s}", 0.0, sg * 0.031 * H, -L["thigh"])
        put(f"{side}TIB", f"shin_{s}", 0.0, sg * 0.025 * H, -0.55 * L["shin"])
        put(f"{side}ANK", f"shin_{s}", 0.0, sg * 0.020 * H, -L["shin"])
        put(f"{side}HEE", f"shin_{s}", -0.030 * H, 0.0, -(L["shin"] + 0.55 * L["ankle_height"]))
        put(f"{side}TOE", f"shin_{s}", 0.52 * L["foot"] - 0.012 * H, 0.0,
            -(L["shin"] + L["ankle_height"]) + 0.025 * H)
    return np.array(seg, dtype=np.int64), np.array(off, dtype=np.float64)


def virtual_markers(poses: NDArray[np.float64], shape: BodyShape,
                    transforms: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """World positions of the 39 virtual markers.

    Parameters
    ----------
    poses : ndarray, shape (P, 26)
    shape : BodyShape
    transforms : ndarray, shape (P, 11, 4, 4), optional
        Precomputed FK of ``poses``.

    Returns
    -------
    ndarray, shape (P, 39, 3)
        Marker positions in the world frame [m].
    """
    T = forward_kinematics(poses, shape) if transforms is None else transforms
    seg, off = marker_layout(shape)
    R = T[:, seg, :3, :3]
    return np.einsum("pmij,mj->pmi", R, off) + T[:, seg][..., :3, 3]


JOINT_NAMES: tuple[str, ...] = (
    "Neck", "Head", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist",
    "LHip", "LKnee", "LAnkle", "RHip", "RKnee", "RAnkle",
)
"""Joint centres written to ``joints.trc``, named as OpenPose/Pose2Sim name them."""


def joint_layout(shape: BodyShape) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Segment index ``(14,)`` and segment-frame offset ``(14, 3)`` [m] of each named joint."""
    L = shape.lengths
    rows = [
        ("head", (0.0, 0.0, 0.0)),
        ("head", (0.0, 0.0, 0.95 * L["head"])),
        ("upper_arm_l", (0.0, 0.0, 0.0)),
        ("forearm_l", (0.0, 0.0, 0.0)),
        ("forearm_l", (0.0, 0.0, -L["forearm"])),
        ("upper_arm_r", (0.0, 0.0, 0.0)),
        ("forearm_r", (0.0, 0.0, 0.0)),
        ("forearm_r", (0.0, 0.0, -L["forearm"])),
        ("thigh_l", (0.0, 0.0, 0.0)),
        ("shin_l", (0.0, 0.0, 0.0)),
        ("shin_l", (0.0, 0.0, -L["shin"])),
        ("thigh_r", (0.0, 0.0, 0.0)),
        ("shin_r", (0.0, 0.0, 0.0)),
        ("shin_r", (0.0, 0.0, -L["shin"])),
    ]
    return (np.array([SEG[s] for s, _ in rows], dtype=np.int64),
            np.array([o for _, o in rows], dtype=np.float64))


def joint_positions(poses: NDArray[np.float64], shape: BodyShape) -> NDArray[np.float64]:
    """World positions ``(P, 14, 3)`` [m] of the joints of :data:`JOINT_NAMES`."""
    T = forward_kinematics(poses, shape)
    seg, off = joint_layout(shape)
    pts = transform_points(T[:, seg], off[:, None, :])
    return pts[:, :, 0, :]
