"""Marker-to-segment maps for inverse kinematics: Plug-in Gait, Qualisys, OpenSim, BVH joints.

A marker label is mapped to an anatomical *landmark* (e.g. ``ASIS`` left) with a segment of the
IK body and a nominal offset in that segment's frame, computed from a :class:`BodyShape`.
Nominal offsets are only the initial guess and a weak prior: :mod:`swarmcap.ik` estimates
every marker's offset from the data.

IK segments are the 11 tracker segments plus ``foot_l``, ``foot_r`` (origin at the ankle centre,
rotated by ankle flexion) and ``hand_l``, ``hand_r`` (origin at the wrist centre, rotated by
wrist flexion).  Segment frames as in :mod:`swarmcap.body.skeleton` (zero pose: +x forward, +y
to the subject's left, +z up).  "Lateral" below is +y on the left side and -y on the right.

Labels are matched (case-insensitive) after removing a ``Subject:`` prefix, a side (prefix or
suffix ``L``/``R``/``Left``/``Right``, with ``.``, ``_``, space, ``-`` or nothing in between) and
separators.  Known words of Plug-in Gait (LASI, LKNE ...), the Qualisys/ISB landmark names
(L_IAS, R_FLE, HM2 ...), OpenSim gait2354 (R.ASIS, L.Thigh.Front, Top.Head ...), Davis/BTS
("r asis", "l should") and common spellings (heel, toe, knee, elbow, wrist, temple ...) are
recognised; with trailing digits stripped as a fallback ("pattern").  Unknown labels are left
to :mod:`swarmcap.ik`, which attaches them to the segment they move most rigidly with.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.markers import MARKER, marker_layout
from swarmcap.body.shape import BodyShape
from swarmcap.body.skeleton import SEG

IK_SEGMENTS: tuple[str, ...] = (
    "pelvis", "torso", "head", "upper_arm_l", "forearm_l", "upper_arm_r", "forearm_r",
    "thigh_l", "shin_l", "thigh_r", "shin_r", "foot_l", "foot_r", "hand_l", "hand_r",
)
"""IK body segments: the 11 tracker segments, then feet and hands."""
IK_SEG = {n: i for i, n in enumerate(IK_SEGMENTS)}


@dataclass(frozen=True)
class MarkerMap:
    """How one marker label is attached to the body.

    Attributes
    ----------
    name : str
        Label as in the file.
    landmark : str
        Landmark key (e.g. ``"ASIS"``) or ``""`` when unknown.
    side : str
        ``"l"``, ``"r"`` or ``""`` (midline).
    segment : str
        IK segment name (``""`` when unknown).
    offset : ndarray, shape (3,)
        Nominal position in the segment frame [m] (NaN when unknown).
    method : str
        ``"exact"`` (known label), ``"pattern"`` (known after stripping digits), ``"joint"``
        (a joint centre, e.g. from BVH) or ``"unmapped"``.
    """

    name: str
    landmark: str
    side: str
    segment: str
    offset: NDArray[np.float64]
    method: str


# landmark -> (segment kind, function(shape, lateral_sign) -> offset in the segment frame)
OffsetFn = Callable[[BodyShape, float], tuple[float, float, float]]


def _pig(name: str) -> OffsetFn:
    """Offset of a Plug-in Gait virtual marker (left name), mirrored for the right side."""
    def fn(shape: BodyShape, lat: float) -> tuple[float, float, float]:
        seg, off = marker_layout(shape)
        key = name if lat >= 0 or name not in _SIDED_PIG else "R" + name[1:]
        o = off[MARKER[key]].copy()
        if _SEGMENT_OF_PIG.get(name[1:], "").startswith(("foot", "hand")):
            o = _to_distal(shape, name[1:], o)
        return float(o[0]), float(o[1]), float(o[2])
    return fn


_SIDED_PIG = {"LFHD", "LBHD", "LASI", "LPSI", "LSHO", "LUPA", "LELB", "LFRM", "LWRA", "LWRB",
              "LFIN", "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE"}
_SEGMENT_OF_PIG = {"FIN": "hand", "HEE": "foot", "TOE": "foot"}


def _to_distal(shape: BodyShape, key: str, o: NDArray[np.float64]) -> NDArray[np.float64]:
    """Shin/forearm-frame offset → foot/hand frame (origin at the ankle/wrist centre)."""
    L = shape.lengths
    out = o.copy()
    out[2] += L["shin"] if key in ("HEE", "TOE") else L["forearm"]
    return out


def _lm(kind: str, fx: Callable[[BodyShape], float], fy: Callable[[BodyShape], float],
        fz: Callable[[BodyShape], float]) -> OffsetFn:
    """Offset from functions of the shape; fy is the lateral half (multiplied by the side)."""
    def fn(shape: BodyShape, lat: float) -> tuple[float, float, float]:
        return float(fx(shape)), float(lat * fy(shape)), float(fz(shape))
    return fn


def _si(kind: str) -> int:
    return SEG[kind] if kind in SEG else SEG[kind + "_l"]


def _half(kind: str) -> Callable[[BodyShape], float]:
    return lambda s: float(s.box_hi[_si(kind), 1])


def _front(kind: str) -> Callable[[BodyShape], float]:
    return lambda s: float(s.box_hi[_si(kind), 0])


def _back(kind: str) -> Callable[[BodyShape], float]:
    return lambda s: float(s.box_lo[_si(kind), 0])


def _z(key: str, frac: float, add: float = 0.0) -> Callable[[BodyShape], float]:
    return lambda s: frac * s.lengths[key] + add


def _zero(_s: BodyShape) -> float:
    return 0.0


# (segment kind, offset function); kind "pelvis"/"torso"/"head" are midline segments, the others
# get the side suffix.
LANDMARKS: dict[str, tuple[str, OffsetFn]] = {
    # pelvis
    "ASIS": ("pelvis", _pig("LASI")),
    "PSIS": ("pelvis", _pig("LPSI")),
    "SACRUM": ("pelvis", _lm("pelvis", _back("pelvis"), _zero, _z("pelvis", 0.45))),
    "ILIAC": ("pelvis", _lm("pelvis", _zero, _half("pelvis"), _z("pelvis", 0.7))),
    # torso
    "C7": ("torso", _pig("C7")),
    "T10": ("torso", _pig("T10")),
    "T8": ("torso", _lm("torso", _back("torso"), _zero, _z("torso", 0.6))),
    "CLAV": ("torso", _pig("CLAV")),
    "STRN": ("torso", _pig("STRN")),
    "BACK": ("torso", _lm("torso", _back("torso"), lambda s: 0.55 * _half("torso")(s),
                          _z("torso", 0.7))),
    # head
    "FHD": ("head", _pig("LFHD")),
    "BHD": ("head", _pig("LBHD")),
    "TOPHEAD": ("head", _lm("head", _zero, _zero, _z("head", 1.0))),
    "TEMPLE": ("head", _lm("head", lambda s: 0.5 * _front("head")(s), _half("head"),
                           _z("head", 0.75))),
    # upper arm
    "SHO": ("upper_arm", _pig("LSHO")),
    "UPA": ("upper_arm", _pig("LUPA")),
    "BICEP": ("upper_arm", _lm("upper_arm", _front("upper_arm"), _zero, _z("upper_arm", -0.5))),
    "ELB": ("upper_arm", _pig("LELB")),
    "ELBM": ("upper_arm", _lm("upper_arm", _zero, lambda s: -_half("upper_arm")(s),
                              _z("upper_arm", -1.0))),
    # forearm
    "FRM": ("forearm", _pig("LFRM")),
    "WRA": ("forearm", _pig("LWRA")),
    "WRB": ("forearm", _pig("LWRB")),
    # hand (origin: wrist centre)
    "FIN": ("hand", _pig("LFIN")),
    "MC2": ("hand", _lm("hand", _zero, lambda s: 0.6 * _half("forearm")(s), _z("hand", -0.8))),
    "MC5": ("hand", _lm("hand", _zero, lambda s: -0.6 * _half("forearm")(s), _z("hand", -0.8))),
    # thigh
    "THI": ("thigh", _pig("LTHI")),
    "TROCH": ("thigh", _lm("thigh", _zero, lambda s: _half("thigh")(s) + 0.02,
                           _z("thigh", -0.05))),
    "THIGH_UPPER": ("thigh", _lm("thigh", _zero, _half("thigh"), _z("thigh", -0.35))),
    "THIGH_FRONT": ("thigh", _lm("thigh", _front("thigh"), _zero, _z("thigh", -0.6))),
    "THIGH_REAR": ("thigh", _lm("thigh", _back("thigh"), _zero, _z("thigh", -0.6))),
    "KNE": ("thigh", _pig("LKNE")),
    "KNEM": ("thigh", _lm("thigh", _zero, lambda s: -_half("thigh")(s), _z("thigh", -1.0))),
    # shin
    "TIB": ("shin", _pig("LTIB")),
    "FIBHEAD": ("shin", _lm("shin", _zero, _half("shin"), _z("shin", -0.08))),
    "TIBTUB": ("shin", _lm("shin", _front("shin"), _zero, _z("shin", -0.1))),
    "SHANK_UPPER": ("shin", _lm("shin", _zero, _half("shin"), _z("shin", -0.35))),
    "SHANK_FRONT": ("shin", _lm("shin", _front("shin"), _zero, _z("shin", -0.6))),
    "SHANK_REAR": ("shin", _lm("shin", _back("shin"), _zero, _z("shin", -0.6))),
    "ANK": ("shin", _pig("LANK")),
    "ANKM": ("shin", _lm("shin", _zero, lambda s: -_half("shin")(s), _z("shin", -1.0))),
    # foot (origin: ankle centre)
    "HEE": ("foot", _pig("LHEE")),
    "TOE": ("foot", _pig("LTOE")),
    "TOETIP": ("foot", _lm("foot", lambda s: _back("shin")(s) + 1.0 * s.lengths["foot"], _zero,
                           lambda s: -0.8 * s.lengths["ankle_height"])),
    "MT1": ("foot", _lm("foot", lambda s: _back("shin")(s) + 0.7 * s.lengths["foot"],
                        lambda s: -0.6 * _half("shin")(s),
                        lambda s: -0.8 * s.lengths["ankle_height"])),
    "MT5": ("foot", _lm("foot", lambda s: _back("shin")(s) + 0.65 * s.lengths["foot"],
                        lambda s: 0.7 * _half("shin")(s),
                        lambda s: -0.8 * s.lengths["ankle_height"])),
    "MIDFOOT_SUP": ("foot", _lm("foot", lambda s: _back("shin")(s) + 0.45 * s.lengths["foot"],
                                _zero, lambda s: -0.2 * s.lengths["ankle_height"])),
    "MIDFOOT_LAT": ("foot", _lm("foot", lambda s: _back("shin")(s) + 0.45 * s.lengths["foot"],
                                lambda s: 0.8 * _half("shin")(s),
                                lambda s: -0.7 * s.lengths["ankle_height"])),
    # joint centres (BVH joints, computed joint centres): origin of the named segment
    "JC_HIP": ("thigh", _lm("thigh", _zero, _zero, _zero)),
    "JC_KNEE": ("shin", _lm("shin", _zero, _zero, _zero)),
    "JC_ANKLE": ("foot", _lm("foot", _zero, _zero, _zero)),
    "JC_SHOULDER": ("upper_arm", _lm("upper_arm", _zero, _zero, _zero)),
    "JC_ELBOW": ("forearm", _lm("forearm", _zero, _zero, _zero)),
    "JC_WRIST": ("hand", _lm("hand", _zero, _zero, _zero)),
    "JC_NECK": ("head", _lm("head", _zero, _zero, _zero)),
    "JC_LUMBAR": ("torso", _lm("torso", _zero, _zero, _zero)),
    # BVH joints that are not our joint centres (nominal places, estimated from the data)
    "JC_PELVIS": ("pelvis", _lm("pelvis", _zero, _zero, _z("pelvis", 0.3))),
    "JC_SPINE": ("torso", _lm("torso", _zero, _zero, _z("torso", 0.3))),
    "JC_CHEST": ("torso", _lm("torso", _zero, _zero, _z("torso", 0.7))),
    "JC_HEAD": ("head", _lm("head", _zero, _zero, _z("head", 0.4))),
    "JC_HEADTOP": ("head", _lm("head", _zero, _zero, _z("head", 1.0))),
    "JC_CLAVICLE": ("torso", _lm("torso", _zero, lambda s: 0.05 * s.height,
                                 lambda s: s.lengths["torso"] - s.lengths["shoulder_drop"])),
    "JC_HANDEND": ("hand", _lm("hand", _zero, _zero, _z("hand", -1.0))),
    "JC_TOE": ("foot", _lm("foot", lambda s: 0.6 * s.lengths["foot"], _zero,
                           lambda s: -0.7 * s.lengths["ankle_height"])),
    "JC_TOEEND": ("foot", _lm("foot", lambda s: 0.8 * s.lengths["foot"], _zero,
                              lambda s: -0.8 * s.lengths["ankle_height"])),
    # keypoints of 2D detectors triangulated (Pose2Sim, OpenPose names) that are not joints
    "KP_NECK": ("torso", _lm("torso", _zero, _zero,
                             lambda s: s.lengths["torso"] - s.lengths["shoulder_drop"])),
    "KP_NOSE": ("head", _lm("head", _front("head"), _zero, _z("head", 0.45))),
    "KP_EYE": ("head", _lm("head", lambda s: 0.8 * _front("head")(s),
                           lambda s: 0.35 * _half("head")(s), _z("head", 0.55))),
    "KP_EAR": ("head", _lm("head", _zero, _half("head"), _z("head", 0.5))),
}
"""Landmark key → (segment kind, nominal offset function of (shape, lateral sign))."""

JOINT_LANDMARKS = frozenset(k for k in LANDMARKS if k.startswith("JC_") and k not in (
    "JC_PELVIS", "JC_SPINE", "JC_CHEST", "JC_HEAD", "JC_HEADTOP", "JC_CLAVICLE", "JC_HANDEND",
    "JC_TOE", "JC_TOEEND"))
"""Landmarks that are exactly a segment origin (strong prior on a zero offset)."""

_MIDLINE = ("pelvis", "torso", "head")

# label words (upper case, separators removed, side removed) -> landmark
WORDS: dict[str, str] = {}


def _words(landmark: str, *words: str) -> None:
    for w in words:
        WORDS[w] = landmark


_words("ASIS", "ASI", "ASIS", "IAS", "ILIACSPINEANTERIOR")
_words("PSIS", "PSI", "PSIS", "IPS")
_words("SACRUM", "SACR", "SACRUM", "SACRAL", "VSACRAL", "SAC", "SACRUMMARKER")
_words("ILIAC", "ILIACCREST", "IC", "CREST")
_words("C7", "C7", "CV7", "VC7")
_words("T10", "T10", "TV10")
_words("T8", "T8", "TV8")
_words("CLAV", "CLAV", "SNJ", "IJ", "JUGULAR", "CLAVICLE", "STERNUMTOP", "JN")
_words("STRN", "STRN", "SXS", "PX", "XIPHOID", "STERNUM")
_words("BACK", "BAK", "SCAP", "SCAPULA", "BACK")
_words("FHD", "FHD", "HDF", "HEADFRONT", "FOREHEAD")
_words("BHD", "BHD", "HDB", "HEADBACK")
_words("TOPHEAD", "TOPHEAD", "HEADTOP", "VERTEX", "HEAD")
_words("TEMPLE", "TEMPLE")
_words("SHO", "SHO", "SHOULDER", "SHOULD", "SAJ", "ACROMION", "ACROMIUM", "ACR", "AC")
_words("UPA", "UPA", "UPPERARM", "ARM")
_words("BICEP", "BICEP", "BICEPS")
_words("ELB", "ELB", "ELBOW", "HLE", "ELBOWLAT", "LEL", "ELBLAT")
_words("ELBM", "HME", "ELBOWMED", "MEL", "ELBMED")
_words("FRM", "FRM", "FOREARM")
_words("WRA", "WRA", "RSP", "WRISTLAT", "RS", "RADIUS", "WRIST", "WRI", "WRT")
_words("WRB", "WRB", "UHE", "WRISTMED", "US", "ULNA")
_words("FIN", "FIN", "HAND", "FINGER")
_words("MC2", "HM2", "MCP2", "MC2", "MH2")
_words("MC5", "HM5", "MCP5", "MC5", "MH5")
_words("THI", "THI", "THIGH")
_words("TROCH", "FTC", "TROCH", "GTR", "TROCHANTER", "GT")
_words("THIGH_UPPER", "THIGHUPPER")
_words("THIGH_FRONT", "THIGHFRONT")
_words("THIGH_REAR", "THIGHREAR")
_words("KNE", "KNE", "KNEE", "FLE", "KNEELAT", "LFC", "KNEL")
_words("KNEM", "FME", "KNEEMED", "MFC", "KNEM")
_words("TIB", "TIB", "SHANK", "SHIN", "TIBIA", "TIBIALAT")
_words("FIBHEAD", "FAX", "FIBULA", "FIBHEAD", "FH")
_words("TIBTUB", "TTC", "TIBTUB", "TT")
_words("SHANK_UPPER", "SHANKUPPER")
_words("SHANK_FRONT", "SHANKFRONT")
_words("SHANK_REAR", "SHANKREAR")
_words("ANK", "ANK", "ANKLE", "FAL", "LMAL", "ANKLELAT", "MAL", "LATMAL")
_words("ANKM", "TAM", "MMAL", "ANKLEMED", "MEDMAL", "ANKMED")
_words("HEE", "HEE", "HEEL", "FCC", "CAL", "CALC", "CALCANEUS")
_words("TOE", "TOE", "MET", "TOES", "MT2", "FM2")
_words("TOETIP", "TOETIP", "HALLUX")
_words("MT1", "FM1", "MT1", "MET1", "TOEMED", "MH1", "MTH1")
_words("MT5", "FM5", "MT5", "MET5", "TOELAT", "MH5", "MTH5")
_words("MIDFOOT_SUP", "MIDFOOTSUP")
_words("MIDFOOT_LAT", "MIDFOOTLAT")

_SIDE_PREFIX = re.compile(r"^(LEFT|RIGHT|L|R)[\s._\-]*(.+)$", re.IGNORECASE)
_SIDE_SUFFIX = re.compile(r"^(.+?)[\s._\-]+(LEFT|RIGHT|L|R)$", re.IGNORECASE)


def _clean(s: str) -> str:
    return re.sub(r"[\s._\-]+", "", s).upper()


def split_label(label: str) -> list[tuple[str, str]]:
    """Candidate ``(side, word)`` readings of a label, most likely first.

    ``side`` is ``"l"``, ``"r"`` or ``""``; ``word`` is upper case without separators.
    """
    name = label.split(":")[-1].strip()
    out: list[tuple[str, str]] = [("", _clean(name))]
    m = _SIDE_PREFIX.match(name)
    if m:
        out.insert(0, (m.group(1)[0].lower(), _clean(m.group(2))))
    m = _SIDE_SUFFIX.match(name)
    if m:
        out.insert(1, (m.group(2)[0].lower(), _clean(m.group(1))))
    return out


def map_label(label: str, shape: BodyShape) -> MarkerMap:
    """Map one marker label to a landmark (see module notes); ``method="unmapped"`` if unknown."""
    readings = split_label(label)
    for attempt in ("exact", "pattern"):
        for side, word in readings:
            w = word if attempt == "exact" else re.sub(r"\d+$", "", word)
            lm = WORDS.get(w, "") if w else ""
            if not lm:
                continue
            kind = LANDMARKS[lm][0]
            needs_side = kind not in _MIDLINE or lm in _SIDED_MIDLINE
            if needs_side != bool(side):
                continue
            return landmark_map(label, lm, side, shape, method=attempt)
    return MarkerMap(label, "", "", "", np.full(3, np.nan), "unmapped")


_SIDED_MIDLINE = frozenset({"ASIS", "PSIS", "ILIAC", "BACK", "FHD", "BHD", "TEMPLE",
                            "JC_CLAVICLE", "KP_EYE", "KP_EAR"})


def landmark_map(label: str, landmark: str, side: str, shape: BodyShape,
                 method: str = "exact") -> MarkerMap:
    """A :class:`MarkerMap` for a given landmark and side (``"l"``, ``"r"`` or ``""``)."""
    kind, fn = LANDMARKS[landmark]
    if kind in _MIDLINE:
        seg = kind
        lat = 1.0 if side != "r" else -1.0
        if landmark in ("SACRUM", "C7", "T10", "T8", "CLAV", "STRN", "TOPHEAD") or \
                landmark.startswith("JC_") and not side:
            lat = 1.0
    else:
        if side not in ("l", "r"):
            raise ValueError(f"landmark {landmark} needs a side, label {label!r}")
        seg = f"{kind}_{side}"
        lat = 1.0 if side == "l" else -1.0
    off = np.array(fn(shape, lat), dtype=np.float64)
    return MarkerMap(label, landmark, side, seg, off, method)


# ------------------------------------------------------------------ keypoints (Pose2Sim, OpenPose)

_KEYPOINT_WORDS: dict[str, str] = {
    "HIP": "JC_HIP", "KNEE": "JC_KNEE", "ANKLE": "JC_ANKLE", "SHOULDER": "JC_SHOULDER",
    "ELBOW": "JC_ELBOW", "WRIST": "JC_WRIST", "HEEL": "HEE", "BIGTOE": "TOETIP",
    "SMALLTOE": "MT5", "NECK": "KP_NECK", "HEAD": "JC_HEADTOP", "NOSE": "KP_NOSE",
    "EYE": "KP_EYE", "EAR": "KP_EAR",
}
"""Keypoint word (side removed) → landmark.  The correspondence is the one
:mod:`swarmcap.evaluate.reference` scores with: hips, knees, ankles, shoulders, elbows and wrists
are our joint centres; ``Neck`` the top of the torso between the shoulders; ``Head`` the top of
the head (BODY_25B's and HALPE_26's head keypoint)."""


def is_keypoint_set(names: Sequence[str]) -> bool:
    """Whether marker labels are triangulated 2D keypoints (Pose2Sim/OpenPose names, e.g.
    ``RHip``, ``LKnee``, ``RBigToe``) rather than skin markers: both hips and both knees by
    their keypoint names, and every other label a keypoint name too."""
    readings = [split_label(n)[0] for n in names]
    have = {(side, word) for side, word in readings}
    if not {("l", "HIP"), ("r", "HIP"), ("l", "KNEE"), ("r", "KNEE")} <= have:
        return False
    return all(w in _KEYPOINT_WORDS and (bool(side) == (w not in ("NECK", "HEAD", "NOSE")))
               for side, w in readings)


def map_keypoint(label: str, shape: BodyShape) -> MarkerMap:
    """Map a keypoint label (see :func:`is_keypoint_set`) to its landmark."""
    side, word = split_label(label)[0]
    lm = _KEYPOINT_WORDS.get(word, "")
    if not lm:
        return MarkerMap(label, "", "", "", np.full(3, np.nan), "unmapped")
    return landmark_map(label, lm, side, shape, method="joint")


# ---------------------------------------------------------------------------------- BVH joints
_BVH_WORDS: dict[str, str] = {
    "HIPS": "JC_PELVIS", "PELVIS": "JC_PELVIS", "ROOT": "JC_PELVIS", "HIP": "JC_PELVIS",
    "SPINE": "JC_SPINE", "LOWERBACK": "JC_SPINE", "ABDOMEN": "JC_SPINE", "SPINE1": "JC_CHEST",
    "SPINE2": "JC_CHEST", "SPINE3": "JC_CHEST", "CHEST": "JC_CHEST", "CHEST2": "JC_CHEST",
    "UPPERBACK": "JC_CHEST", "THORAX": "JC_CHEST", "UPPERCHEST": "JC_CHEST",
    "NECK": "JC_NECK", "NECK1": "JC_NECK", "LOWERNECK": "JC_NECK", "UPPERNECK": "JC_HEAD",
    "HEAD": "JC_HEAD", "HEADEND": "JC_HEADTOP", "HEADTOP": "JC_HEADTOP",
    "UPLEG": "JC_HIP", "UPPERLEG": "JC_HIP", "THIGH": "JC_HIP", "HIPJOINT": "JC_HIP",
    "FEMUR": "JC_HIP", "LEG": "JC_KNEE", "LOWLEG": "JC_KNEE", "LOWERLEG": "JC_KNEE",
    "KNEE": "JC_KNEE", "SHIN": "JC_KNEE", "TIBIA": "JC_KNEE", "FOOT": "JC_ANKLE",
    "ANKLE": "JC_ANKLE", "TOEBASE": "JC_TOE", "TOE": "JC_TOE", "TOES": "JC_TOE",
    "TOEBASEEND": "JC_TOEEND", "TOEEND": "JC_TOEEND", "TOESEND": "JC_TOEEND",
    "COLLAR": "JC_CLAVICLE", "CLAVICLE": "JC_CLAVICLE", "ARM": "JC_SHOULDER",
    "UPARM": "JC_SHOULDER", "UPPERARM": "JC_SHOULDER", "HUMERUS": "JC_SHOULDER",
    "FOREARM": "JC_ELBOW", "LOWARM": "JC_ELBOW", "LOWERARM": "JC_ELBOW", "ELBOW": "JC_ELBOW",
    "RADIUS": "JC_ELBOW", "HAND": "JC_WRIST", "WRIST": "JC_WRIST", "HANDEND": "JC_HANDEND",
}


def map_bvh_joint(name: str, all_names: set[str], shape: BodyShape) -> MarkerMap:
    """Map a BVH joint (or ``<joint>_End`` end site) to a joint-centre landmark.

    ``LeftShoulder`` is the clavicle joint when the skeleton also has ``LeftArm`` /
    ``LeftUpArm``, else the shoulder (gleno-humeral) joint.  Fingers and thumbs go to the hand.
    """
    base = name.split(":")[-1]
    for side, word in split_label(base):
        if word.endswith("END") and word not in _BVH_WORDS:
            word_end = word
        else:
            word_end = ""
        lm = _BVH_WORDS.get(word, "")
        if not lm and word_end:
            stem = word_end[:-3]
            lm = {"JC_WRIST": "JC_HANDEND", "JC_TOE": "JC_TOEEND", "JC_HEAD": "JC_HEADTOP",
                  "JC_ANKLE": "JC_TOEEND"}.get(_BVH_WORDS.get(stem, ""), "")
        if not lm and side and re.match(r"^(HAND)?(THUMB|INDEX|MIDDLE|RING|PINKY|FINGER)", word):
            lm = "JC_HANDEND"
        if word == "HIP" and side:  # LeftHip / RightHip: the hip joint, not the pelvis
            lm = "JC_HIP"
        if word == "SHOULDER" and side:
            up = {_clean(n.split(":")[-1]) for n in all_names}
            pre = "LEFT" if side == "l" else "RIGHT"
            has_arm = any(x in up for x in (pre + "ARM", pre + "UPARM", side.upper() + "ARM",
                                            pre + "UPPERARM", side.upper() + "UPPERARM"))
            lm = "JC_CLAVICLE" if has_arm else "JC_SHOULDER"
        if not lm:
            continue
        kind = LANDMARKS[lm][0]
        if kind in _MIDLINE and side and lm not in ("JC_CLAVICLE",):
            continue
        if kind not in _MIDLINE and not side:
            continue
        return landmark_map(name, lm, side, shape, method="joint")
    return MarkerMap(name, "", "", "", np.full(3, np.nan), "unmapped")
