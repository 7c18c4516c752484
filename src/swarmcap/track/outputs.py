"""Run-folder files: ``markers.trc/.c3d``, ``joints.trc``, ``fitness.csv``.

``poses.csv`` is :mod:`swarmcap.io.poses`.

Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, joint_positions, virtual_markers
from swarmcap.body.markers import JOINT_NAMES, MARKER_NAMES
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.poses import format_cell

_INT_COLUMNS = ("frame", "evaluations", "valid")


def write_fitness_csv(path: Path, rows: Sequence[Mapping[str, float]]) -> None:
    """Per-frame fitness and timing by stage (columns are the union of the row keys)."""
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow([("" if k not in r else str(int(r[k])) if k in _INT_COLUMNS
                     and np.isfinite(r[k]) else format_cell(float(r[k]))) for k in keys])
    atomic_write_bytes(path, buf.getvalue().encode())


KEYPOINT_NAMES: tuple[str, ...] = ("Nose", "LBigToe", "LSmallToe", "LHeel", "RBigToe",
                                   "RSmallToe", "RHeel")
"""Keypoints ``joints.trc`` adds to the joint centres, so that it holds the 21 markers of
Pose2Sim's OpenSim setup (BODY_25B names) that its kinematics and marker augmentation need."""


def keypoints(poses: NDArray[np.float64], shape: BodyShape) -> NDArray[np.float64]:
    """World positions ``(P, 7, 3)`` [m] of :data:`KEYPOINT_NAMES`, estimated from the segments.

    The cuboid body has no feet and no face, so these are placed by proportion in the segment
    frames (which follow the tracked segments exactly): the nose 55 % up the head segment
    (C7 to vertex) on the head cuboid's front face; per foot, with the foot rigidly square to
    the shin (the body has no ankle DOF) and its length ``lengths["foot"]`` (15.2 % of the
    stature): the heel 20 % of a foot behind the ankle and 40 % of the ankle height above the
    sole, the big toe 75 % of a foot in front, 2 cm to the midline, the small toe 65 % in front,
    3.5 cm outwards, both 20 % of the ankle height above the sole.
    """
    from swarmcap.body import SEG, forward_kinematics

    T = forward_kinematics(np.asarray(poses, np.float64), shape)
    L = shape.lengths
    Lf, ah = L["foot"], L["ankle_height"]
    front = float(shape.box_hi[SEG["head"], 0])
    local = {"Nose": ("head", (front, 0.0, 0.55 * L["head"]))}
    for side, s in (("L", "shin_l"), ("R", "shin_r")):
        med = -1.0 if side == "L" else 1.0  # towards the midline: -y on the left, +y on the right
        z_sole = -(L["shin"] + ah)
        local[f"{side}Heel"] = (s, (-0.2 * Lf, 0.0, z_sole + 0.4 * ah))
        local[f"{side}BigToe"] = (s, (0.75 * Lf, 0.02 * med, z_sole + 0.2 * ah))
        local[f"{side}SmallToe"] = (s, (0.65 * Lf, -0.035 * med, z_sole + 0.2 * ah))
    out = np.empty((T.shape[0], len(KEYPOINT_NAMES), 3))
    for j, name in enumerate(KEYPOINT_NAMES):
        seg, off = local[name]
        Ts = T[:, SEG[seg]]
        out[:, j] = Ts[:, :3, 3] + np.einsum("pij,j->pi", Ts[:, :3, :3], np.asarray(off))
    return out


def write_marker_files(run_dir: Path, poses: NDArray[np.float64], shape: BodyShape,
                       fps: float, first_frame: int = 0, prefix: str = "",
                       formats: Sequence[str] = ("trc", "c3d")) -> list[Path]:
    """``markers.trc``, ``markers.c3d`` (39 virtual markers) and ``joints.trc`` (the 14 joint
    centres and the 7 keypoints of :func:`keypoints`: Pose2Sim's 21 BODY_25B markers).

    Frames with a NaN pose give NaN markers (missing in the files).  ``first_frame`` is the
    capture frame of the first pose: every file keeps the capture's frame numbers and times
    (:mod:`swarmcap.io.exports`).  ``prefix`` goes before the file names; ``formats`` chooses
    which of ``trc`` (markers and joints) and ``c3d`` are written.  Returns the files written.
    """
    from swarmcap.io.markers import write_c3d, write_trc

    ok = np.all(np.isfinite(poses), axis=1)
    safe = np.where(ok[:, None], poses, 0.0)
    markers = virtual_markers(safe, shape)
    markers[~ok] = np.nan
    joints = np.concatenate([joint_positions(safe, shape), keypoints(safe, shape)], axis=1)
    joints[~ok] = np.nan
    run_dir = Path(run_dir)
    written = []
    if "trc" in formats:
        write_trc(run_dir / f"{prefix}markers.trc", MARKER_NAMES, markers, fps,
                  first_frame=first_frame + 1)
        write_trc(run_dir / f"{prefix}joints.trc", [*JOINT_NAMES, *KEYPOINT_NAMES], joints,
                  fps, first_frame=first_frame + 1)
        written += [run_dir / f"{prefix}markers.trc", run_dir / f"{prefix}joints.trc"]
    if "c3d" in formats:
        write_c3d(run_dir / f"{prefix}markers.c3d", MARKER_NAMES, markers, fps,
                  first_frame=first_frame)
        written.append(run_dir / f"{prefix}markers.c3d")
    return written
