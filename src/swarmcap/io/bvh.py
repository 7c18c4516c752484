"""BVH motion files: parse, forward kinematics to world joint positions, retarget to 26 DOF.

Conventions
-----------
- Each joint's local transform is ``translate(offset) @ R``, with ``R`` the product of its
  rotation channels *in the order listed* (``Zrotation Xrotation Yrotation`` → ``Rz @ Rx @ Ry``,
  angles in degrees).  A joint with position channels (normally the root) is translated by
  those values instead of its offset (they are absolute, as most exporters write them).
- End sites are named ``<joint>_End`` (or ``<joint>_End2`` ... when taken).
- BVH files are Y-up; world positions are turned into our Z-up world by the same proper
  rotation as TRC files (world = ``(Z, X, Y)`` of the file) and scaled to metres.
- Units: ``units="in"|"cm"|"mm"|"m"`` or ``"auto"``: the rest-pose height of the skeleton
  (end sites included) is read in each unit and the one closest to a 1.65 m person wins
  (the shared PyMO file, about 62 units tall, is inches).

Retargeting (:func:`retarget_bvh`) fits the IK body of :mod:`swarmcap.ik` to the BVH joint
centres (treated as markers, joint centres with a strong prior on a zero offset in their
segment), rather than converting Euler angles between different rest poses.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.text import read_text_lenient
from swarmcap.rotations import axis_rotation

FloatArray = NDArray[np.float64]

UNIT_SCALE = {"in": 0.0254, "inch": 0.0254, "inches": 0.0254, "cm": 0.01, "mm": 0.001, "m": 1.0}


@dataclass(frozen=True)
class BvhData:
    """A parsed BVH file.

    Attributes
    ----------
    names : tuple of str
        J joints (end sites included), parents before children.
    parents : ndarray of int, shape (J,)
        Parent index (-1 for the root).
    offsets : ndarray, shape (J, 3)
        Offsets in the parent frame, file units, file axes (Y up).
    channels : tuple of tuple of str
        Channel names per joint (empty for end sites).
    motion : ndarray, shape (T, C)
        Channel values per frame (degrees, file units).
    frame_time : float
        Seconds per frame.
    source : str
    """

    names: tuple[str, ...]
    parents: NDArray[np.int64]
    offsets: FloatArray
    channels: tuple[tuple[str, ...], ...]
    motion: FloatArray
    frame_time: float
    source: str = ""

    @property
    def fps(self) -> float:
        """Frame rate [Hz]."""
        return 1.0 / self.frame_time

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.motion.shape[0])


_CHANNELS = {"xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"}


_MAX_ABS = 1e7
"""Largest magnitude accepted for an offset or channel value (file units or degrees)."""


def _bvh_number(tok: str, where: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise InputError(f"{where}: {tok[:40]!r} is not a number") from None
    if not (math.isfinite(v) and abs(v) <= _MAX_ABS):
        raise InputError(f"{where}: {tok[:40]!r} is not a finite number of at most "
                         f"{_MAX_ABS:g} in magnitude")
    return v


def read_bvh(path: str | os.PathLike[str]) -> BvhData:
    """Parse a BVH file (hierarchy and motion).

    Raises
    ------
    InputError
        On an unreadable or malformed file (the message names the file and line): unbalanced
        braces, a joint without ``{``, bad ``OFFSET``/``CHANNELS``, a motion row with the wrong
        number of values, non-finite numbers, fewer rows than ``Frames:`` says.
    """
    p = Path(path)
    lines = read_text_lenient(p, "BVH").splitlines()
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[tuple[str, ...]] = []
    stack: list[int] = []
    pending: int | None = None
    i = 0

    def err(msg: str) -> InputError:
        return InputError(f"{p}: line {i + 1}: {msg}")

    if not lines or lines[0].strip().lstrip("\ufeff").upper() != "HIERARCHY":
        raise InputError(f"{p}: line 1: a BVH file starts with HIERARCHY")
    i = 1
    while i < len(lines):
        tok = lines[i].split()
        if not tok:
            i += 1
            continue
        key = tok[0].upper()
        if key in ("ROOT", "JOINT", "END"):
            if pending is not None:
                raise err(f"expected '{{' after {names[pending]!r}, got {tok[0][:40]!r}")
            if key == "ROOT" and stack:
                raise err("ROOT inside another joint (missing '}'?)")
            if key != "ROOT" and not stack:
                raise err(f"{tok[0]} outside a ROOT joint")
        if key in ("ROOT", "JOINT"):
            name = " ".join(tok[1:]) or f"joint{len(names)}"
            pending = len(names)
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(())
        elif key == "END":
            par = stack[-1]
            base = f"{names[par]}_End"
            name, k = base, 2
            while name in names:
                name, k = f"{base}{k}", k + 1
            pending = len(names)
            names.append(name)
            parents.append(par)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(())
        elif key == "{":
            if pending is None:
                raise err("'{' without a joint")
            stack.append(pending)
            pending = None
        elif key == "}":
            if not stack or pending is not None:
                raise err("unbalanced '}'")
            stack.pop()
        elif key == "OFFSET":
            if not stack or pending is not None:
                raise err("OFFSET outside a joint's braces")
            if len(tok) != 4:
                raise err(f"bad OFFSET {' '.join(tok[1:])[:80]!r} (expected 3 numbers)")
            offsets[stack[-1]] = [_bvh_number(v, f"{p}: line {i + 1}: OFFSET")
                                  for v in tok[1:4]]
        elif key == "CHANNELS":
            if not stack or pending is not None:
                raise err("CHANNELS outside a joint's braces")
            if len(tok) < 2 or not re.fullmatch(r"[0-6]", tok[1]):
                raise err("bad CHANNELS line (expected 'CHANNELS n' with n ≤ 6 names)")
            n = int(tok[1])
            ch = tuple(tok[2:])
            if len(ch) != n or any(c.lower() not in _CHANNELS for c in ch):
                raise err(f"bad channels {' '.join(ch)[:80]!r} (expected {n} of Xposition, "
                          "Yposition, Zposition, Xrotation, Yrotation, Zrotation)")
            if channels[stack[-1]]:
                raise err(f"second CHANNELS line for {names[stack[-1]]!r}")
            channels[stack[-1]] = ch
        elif key == "MOTION":
            break
        else:
            raise err(f"unexpected {tok[0][:40]!r}")
        i += 1
    if not names:
        raise InputError(f"{p}: no joints in HIERARCHY")
    if i >= len(lines):
        raise InputError(f"{p}: no MOTION section")
    if stack or pending is not None:
        raise InputError(f"{p}: line {i + 1}: MOTION before the hierarchy is closed "
                         f"({len(stack)} '{{' without '}}')")
    head = [ln for ln in range(i + 1, len(lines)) if lines[ln].strip()][:2]
    m1 = re.fullmatch(r"\s*frames\s*:\s*([0-9]{1,9})\s*", lines[head[0]], re.I) if head else None
    m2 = (re.fullmatch(r"\s*frame\s+time\s*:\s*(\S+)\s*", lines[head[1]], re.I)
          if len(head) > 1 else None)
    if m1 is None or m2 is None:
        raise InputError(f"{p}: line {i + 2}: expected 'Frames: N' and 'Frame Time: dt' "
                         "after MOTION")
    n_frames = int(m1.group(1))
    try:
        frame_time = float(m2.group(1))
    except ValueError:
        frame_time = math.nan
    if not (math.isfinite(frame_time) and 1e-6 <= frame_time <= 1e3):
        raise InputError(f"{p}: line {head[1] + 1}: Frame Time must be a positive number of "
                         f"seconds, got {m2.group(1)[:40]!r}")
    if n_frames < 1:
        raise InputError(f"{p}: line {head[0] + 1}: Frames must be at least 1")
    n_ch = sum(len(c) for c in channels)
    rows: list[list[float]] = []
    for ln in range(head[1] + 1, len(lines)):
        if not lines[ln].strip():
            continue
        if len(rows) == n_frames:
            break
        where = f"{p}: line {ln + 1}"
        vals = [_bvh_number(v, where) for v in lines[ln].split()]
        if len(vals) != n_ch:
            raise InputError(f"{where}: {len(vals)} values, expected {n_ch} channels")
        rows.append(vals)
    if len(rows) < n_frames:
        raise InputError(f"{p}: Frames says {n_frames} but only {len(rows)} motion rows "
                         "(truncated?)")
    motion = np.asarray(rows, dtype=np.float64).reshape(n_frames, n_ch)
    return BvhData(tuple(names), np.asarray(parents, dtype=np.int64),
                   np.asarray(offsets, dtype=np.float64), tuple(channels), motion,
                   frame_time, str(p))


def _axis_rot(axis: str, deg: FloatArray) -> FloatArray:
    """Rotations ``(..., 3, 3)`` about axis ``"x"``/``"y"``/``"z"`` by ``deg`` [degrees]."""
    return axis_rotation("xyz".index(axis), np.deg2rad(deg))


def detect_units(bvh: BvhData) -> str:
    """Guess the length unit from the rest-pose height of the skeleton (see module notes)."""
    J = len(bvh.names)
    rest = np.zeros((J, 3))
    for j in range(J):
        par = int(bvh.parents[j])
        rest[j] = bvh.offsets[j] + (rest[par] if par >= 0 else 0.0)
    extent = float(np.ptp(rest[:, 1])) or float(np.max(np.ptp(rest, axis=0)))
    if extent <= 0:
        return "m"
    best = min(("in", "cm", "mm", "m"),
               key=lambda u: abs(np.log(extent * UNIT_SCALE[u] / 1.65)))
    return best


def bvh_positions(bvh: BvhData, units: str = "auto") -> FloatArray:
    """World positions of every joint and end site.

    Parameters
    ----------
    bvh : BvhData
    units : {"auto", "in", "cm", "mm", "m"}

    Returns
    -------
    ndarray, shape (T, J, 3)
        Positions in the Z-up world [m] (world = ``(Z, X, Y)`` of the Y-up file).
    """
    u = detect_units(bvh) if units == "auto" else units
    if u not in UNIT_SCALE:
        raise ValueError(f"units must be auto, in, cm, mm or m, got {units!r}")
    T, J = bvh.n_frames, len(bvh.names)
    R = np.zeros((T, J, 3, 3))
    P = np.zeros((T, J, 3))
    col = 0
    for j in range(J):
        par = int(bvh.parents[j])
        loc = np.broadcast_to(np.eye(3), (T, 3, 3)).copy()
        trans = np.broadcast_to(bvh.offsets[j], (T, 3)).copy()
        has_pos = False
        for ch in bvh.channels[j]:
            v = bvh.motion[:, col]
            col += 1
            c = ch.lower()
            if c.endswith("position"):
                if not has_pos:
                    trans[:] = 0.0
                    has_pos = True
                trans[:, "xyz".index(c[0])] = v
            else:
                loc = loc @ _axis_rot(c[0], v)
        if par < 0:
            R[:, j] = loc
            P[:, j] = trans
        else:
            R[:, j] = R[:, par] @ loc
            P[:, j] = P[:, par] + np.einsum("tij,tj->ti", R[:, par], trans)
    return P[..., [2, 0, 1]] * UNIT_SCALE[u]


_REQUIRED = [("JC_PELVIS", ""), ("JC_HIP", "l"), ("JC_HIP", "r"), ("JC_KNEE", "l"),
             ("JC_KNEE", "r"), ("JC_ANKLE", "l"), ("JC_ANKLE", "r"), ("JC_SHOULDER", "l"),
             ("JC_SHOULDER", "r"), ("JC_ELBOW", "l"), ("JC_ELBOW", "r"), ("JC_WRIST", "l"),
             ("JC_WRIST", "r")]
_REQ_LABEL = {"JC_PELVIS": "Hips (pelvis)", "JC_HIP": "UpLeg (hip)", "JC_KNEE": "Leg (knee)",
              "JC_ANKLE": "Foot (ankle)", "JC_SHOULDER": "Arm (shoulder)",
              "JC_ELBOW": "ForeArm (elbow)", "JC_WRIST": "Hand (wrist)"}


def retarget_bvh(path_or_bvh: str | os.PathLike[str] | BvhData, units: str = "auto",
                 height: float | None = None, **ik_kw: Any) -> Any:
    """Fit the 26-DOF body (and ankle/wrist flexion) to a BVH motion.

    Parameters
    ----------
    path_or_bvh : path-like or BvhData
    units : {"auto", "in", "cm", "mm", "m"}
    height : float, optional
        Subject stature [m] for the nominal shape (default: estimated from the joints).
    **ik_kw
        Passed to :func:`swarmcap.ik.fit_markers`.

    Returns
    -------
    swarmcap.ik.IKResult
        ``result.markers`` holds the BVH joint positions (names as in the file).

    Raises
    ------
    InputError
        When joints needed for a segment are missing or unknown (the message lists them).
    """
    from swarmcap.body.shape import shape_from_height
    from swarmcap.ik import fit_markers
    from swarmcap.ik.markersets import MarkerMap, map_bvh_joint
    from swarmcap.io.markers import MarkerData

    bvh = path_or_bvh if isinstance(path_or_bvh, BvhData) else read_bvh(path_or_bvh)
    X = bvh_positions(bvh, units)
    if height is None:
        h = float(np.nanmedian(np.ptp(X[..., 2], axis=1))) * 1.03
        height = float(np.clip(h, 1.3, 2.1)) if np.isfinite(h) else 1.75
    shape = shape_from_height(height)
    names = set(bvh.names)
    maps = [map_bvh_joint(n, names, shape) for n in bvh.names]
    # A joint at zero offset from its parent sits where the parent does (CMU's LHipJoint at the
    # root, lowerneck and the collars at the upper chest, lhand at the wrist): its name says what
    # its segment reaches, not where the joint is, so it gives no landmark of its own.
    for j, m in enumerate(maps):
        if (bvh.parents[j] >= 0 and m.method != "unmapped"
                and not any(c.upper().endswith("POSITION") for c in bvh.channels[j])
                and float(np.linalg.norm(bvh.offsets[j])) <= 1e-9):
            maps[j] = MarkerMap(m.name, "", "", "", np.full(3, np.nan), "unmapped")
    have = {(m.landmark, m.side) for m in maps}
    has_torso = any(m.segment in ("torso", "head") for m in maps)
    missing = [f"{'Left' if s == 'l' else 'Right' if s == 'r' else ''}"
               f"{_REQ_LABEL[lm]}" for lm, s in _REQUIRED if (lm, s) not in have]
    if not has_torso:
        missing.append("Spine/Neck/Head (torso and head)")
    if missing:
        unknown = [m.name for m in maps if m.method == "unmapped" and not
                   re.search(r"_End\d*$", m.name)]
        raise InputError(f"{bvh.source or 'BVH'}: cannot retarget: no joint found for "
                         f"{', '.join(missing)}; unrecognised joints: {unknown or 'none'} "
                         f"(expected names like Hips, Spine, Neck, Head, LeftArm, "
                         f"LeftForeArm, LeftHand, LeftUpLeg, LeftLeg, LeftFoot and Right...)")
    data = MarkerData(bvh.names, X, bvh.fps, bvh.source, first_frame=0)
    return fit_markers(data, height=height, maps=maps, shape=shape, **ik_kw)
