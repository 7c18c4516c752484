"""Exports of a tracked run for the tools users take results to: Blender (BVH), OpenSim and
Pose2Sim (TRC, MOT), C3D readers, and plain JSON / CSV.

Axes
----
Inside, the world is Z up (metres); a subject at yaw 0 faces +X.  Y-up files (BVH, TRC, MOT's
pelvis translation) use the same proper rotation (a cyclic permutation, no mirror):
file ``(X, Y, Z)`` = world ``(Y, Z, X)``.  So in a BVH file Y is up and a subject at yaw 0
faces +Z; Blender's BVH importer with its defaults (forward −Z, up Y) shows it upright, moving
the way it faces.

Frames and time
---------------
Every file keeps the capture's frame numbers: a run of ``--frames 10:14`` starts at capture
frame 10, time ``10 / fps``.  TRC ``Frame#`` is 1-based as OpenSim writes it (capture frame
``k`` is ``Frame# k + 1``), its ``Time`` column ``k / fps``; C3D's header first frame is
``k + 1`` (C3D numbers frames from 1); MOT, JSON and CSV carry ``time = k / fps`` and
the frame number ``k``.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import DOFS, SEGMENTS, BodyShape, forward_kinematics
from swarmcap.body.skeleton import PARENTS, SEG
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.rotations import intrinsic_zxy_deg

FloatArray = NDArray[np.float64]

WORLD_TO_Y_UP = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
"""``v_file = WORLD_TO_Y_UP @ v_world``: file (X, Y, Z) = world (Y, Z, X) (det +1)."""

FORMATS = ("bvh", "c3d", "trc", "mot", "json", "csv")
_FIXED_UNITS = {"c3d": "mm", "trc": "metres (its Units header says m)",
                "mot": "metres and degrees", "json": "metres and radians",
                "csv": "metres and radians"}
"""The length units of the formats that do not take ``--units`` (what the message says)."""


@dataclass(frozen=True)
class RunData:
    """What a run tracked, for the exporters.

    Attributes
    ----------
    frames : ndarray (T,) int
        Capture frame numbers.
    poses : ndarray (T, 26)
        Poses [m, rad]; NaN rows for lost frames.
    shape : BodyShape
    fps : float
    name : str
        The capture's name (for file headers).
    """

    frames: NDArray[np.int64]
    poses: FloatArray
    shape: BodyShape
    fps: float
    name: str = "swarmcap"

    @property
    def times(self) -> FloatArray:
        """Time of every frame [s]: capture frame / fps."""
        return np.asarray(self.frames, np.float64) / self.fps


def load_run(run_dir: Path) -> RunData:
    """Frames, poses, body and frame rate of a run folder (``run.toml`` + ``poses.csv``)."""
    from swarmcap.errors import InputError
    from swarmcap.evaluate.run_eval import run_shape
    from swarmcap.io.poses import read_poses_csv
    from swarmcap.io.runfiles import read_toml_file

    run_dir = Path(run_dir)
    if not (run_dir / "run.toml").is_file():
        raise InputError(f"{run_dir}: not a run folder, or an unfinished run (no run.toml)")
    doc = read_toml_file(run_dir / "run.toml", "run.toml")
    cap = doc.get("capture", {})
    try:
        fps = float(cap["fps"])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{run_dir / 'run.toml'}: field capture.fps missing") from None
    frames, poses, _, _ = read_poses_csv(run_dir / "poses.csv")

    class _Cap:  # run_shape needs only .shape for a run without [body]
        shape = None

    body = doc.get("body")
    if not isinstance(body, dict):
        from swarmcap.evaluate.run_eval import _run_capture

        shape = _run_capture(run_dir).shape
    else:
        shape = run_shape(run_dir, _Cap())
    name = Path(str(cap.get("path", "swarmcap"))).name or "swarmcap"
    return RunData(np.asarray(frames, np.int64), np.asarray(poses, np.float64), shape, fps,
                   name)


# ------------------------------------------------------------------------------------- BVH
_BVH_END = {"head": ("head", 0.95), "forearm_l": ("forearm", 1.0), "forearm_r": ("forearm", 1.0),
            "shin_l": ("shin", 1.0), "shin_r": ("shin", 1.0)}
"""End sites: segment → (length name, share of it) along the segment's −z (limbs) or +z
(head): the head's top (as ``joints.trc``'s Head), the wrists and the ankles."""


def _bvh_joint_name(seg: str) -> str:
    return {"pelvis": "Hips", "torso": "Spine", "head": "Head", "upper_arm_l": "LeftArm",
            "forearm_l": "LeftForeArm", "upper_arm_r": "RightArm", "forearm_r": "RightForeArm",
            "thigh_l": "LeftUpLeg", "shin_l": "LeftLeg", "thigh_r": "RightUpLeg",
            "shin_r": "RightLeg"}[seg]


def bvh_text(data: RunData, scale: float = 1.0) -> str:
    """The run as BVH text: our 11 segments as joints, Y up (see the module docstring).

    Parameters
    ----------
    data : RunData
    scale : float
        Length unit: 1 = metres, 100 = centimetres.

    Notes
    -----
    Rotation channels are ``Zrotation Xrotation Yrotation`` (applied in that order, intrinsic,
    in degrees) of each segment relative to its parent, in the file's axes; the rest pose
    (all angles zero) is our zero pose: standing, arms down, facing +Z.  The root carries
    the pelvis position.  Lost frames (NaN poses) repeat the last tracked pose.
    """
    P = WORLD_TO_Y_UP
    sh = data.shape
    L = sh.lengths
    q = np.array(data.poses, np.float64)
    ok = np.all(np.isfinite(q), axis=1)
    if not ok.any():
        raise ValueError("bvh_text: the run has no tracked frame")
    last = q[np.flatnonzero(ok)[0]]
    for k in range(len(q)):  # lost frames hold the last pose (BVH has no gaps)
        if ok[k]:
            last = q[k]
        else:
            q[k] = last
    T = forward_kinematics(q, sh)  # (T, 11, 4, 4)
    children: dict[int, list[int]] = {i: [] for i in range(len(SEGMENTS))}
    for i, p in enumerate(PARENTS):
        if p >= 0:
            children[int(p)].append(i)
    out = io.StringIO()
    out.write("HIERARCHY\n")

    def vec(v: FloatArray) -> str:
        w = P @ np.asarray(v, np.float64) * scale
        return " ".join(f"{x:.6f}" for x in w)

    def write(s: int, depth: int) -> None:
        pad = "  " * depth
        name = _bvh_joint_name(SEGMENTS[s])
        if s == 0:
            out.write(f"ROOT {name}\n{pad}{{\n{pad}  OFFSET 0.000000 0.000000 0.000000\n"
                      f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
                      "Yrotation\n")
        else:
            out.write(f"{pad}JOINT {name}\n{pad}{{\n{pad}  OFFSET {vec(sh.offsets[s])}\n"
                      f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation\n")
        for c in children[s]:
            write(c, depth + 1)
        if SEGMENTS[s] in _BVH_END:
            length, share = _BVH_END[SEGMENTS[s]]
            sign = 1.0 if SEGMENTS[s] == "head" else -1.0
            end = np.array([0.0, 0.0, sign * share * L[length]])
            out.write(f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {vec(end)}\n{pad}  }}\n")
        out.write(f"{pad}}}\n")

    write(0, 0)
    n = len(q)
    out.write(f"MOTION\nFrames: {n}\nFrame Time: {1.0 / data.fps:.8f}\n")
    R_world = T[:, :, :3, :3]
    R_local = np.empty_like(R_world)
    for s, p in enumerate(PARENTS):
        R_local[:, s] = R_world[:, s] if p < 0 else np.einsum(
            "tji,tjk->tik", R_world[:, int(p)], R_world[:, s])
    R_file = np.einsum("ij,tsjk,lk->tsil", P, R_local, P)  # P R P^T
    ang = intrinsic_zxy_deg(R_file)  # (T, 11, 3)
    order: list[int] = []

    def walk(s: int) -> None:
        order.append(s)
        for c in children[s]:
            walk(c)

    walk(0)
    for k in range(n):
        root = (P @ T[k, 0, :3, 3]) * scale
        vals = [*root, *(ang[k, s] for s in order)]
        flat: list[float] = []
        for v in vals:
            flat.extend(np.atleast_1d(v).tolist())
        out.write(" ".join(f"{v:.6f}" for v in flat) + "\n")
    return out.getvalue()


def bvh_joint_positions(data: RunData) -> dict[str, FloatArray]:
    """World positions (Z up, m) ``(T, 3)`` of the BVH joints and end sites, by the names
    :func:`bvh_text` gives them (end sites as ``<joint>_end``) — what a BVH reader should
    reconstruct."""
    T = forward_kinematics(np.nan_to_num(data.poses), data.shape)
    out = {_bvh_joint_name(s): T[:, i, :3, 3] for i, s in enumerate(SEGMENTS)}
    L = data.shape.lengths
    for s, (length, share) in _BVH_END.items():
        sign = 1.0 if s == "head" else -1.0
        i = SEG[s]
        out[f"{_bvh_joint_name(s)}_end"] = T[:, i, :3, 3] + sign * share * L[length] * \
            T[:, i, :3, 2]
    return out


# ------------------------------------------------------------------------------------- MOT
ANGLE_COLUMNS: tuple[tuple[str, str, float], ...] = (
    ("pelvis_tilt", "pelvis_pitch", 1.0), ("pelvis_list", "pelvis_roll", 1.0),
    ("pelvis_rotation", "pelvis_yaw", 1.0), ("pelvis_tx", "pelvis_tx", 1.0),
    ("pelvis_ty", "pelvis_ty", 1.0), ("pelvis_tz", "pelvis_tz", 1.0),
    ("lumbar_extension", "torso_flexion", -1.0), ("lumbar_rotation", "torso_twist", 1.0),
    ("hip_flexion_r", "hip_r_flexion", 1.0), ("hip_adduction_r", "hip_r_abduction", -1.0),
    ("hip_rotation_r", "hip_r_rotation", 1.0), ("knee_angle_r", "knee_r_flexion", -1.0),
    ("hip_flexion_l", "hip_l_flexion", 1.0), ("hip_adduction_l", "hip_l_abduction", -1.0),
    ("hip_rotation_l", "hip_l_rotation", 1.0), ("knee_angle_l", "knee_l_flexion", -1.0),
    ("arm_flex_r", "shoulder_r_flexion", 1.0), ("arm_add_r", "shoulder_r_abduction", -1.0),
    ("arm_rot_r", "shoulder_r_rotation", 1.0), ("elbow_flex_r", "elbow_r_flexion", 1.0),
    ("arm_flex_l", "shoulder_l_flexion", 1.0), ("arm_add_l", "shoulder_l_abduction", -1.0),
    ("arm_rot_l", "shoulder_l_rotation", 1.0), ("elbow_flex_l", "elbow_l_flexion", 1.0),
)
"""Joint angles under the names and signs of OpenSim's gait models (Rajagopal 2016, gait2392):
``(column, our DOF, sign)``.  Definitions: hip flexion +, adduction + (our abduction −),
internal rotation +; knee angle: extension 0, flexion negative (OpenSim's ``knee_angle``);
lumbar extension + (our trunk flexion −); shoulder flexion +, adduction +; elbow flexion +.
Our pelvis angles are Z-Y-X (yaw, pitch, roll) about the world's axes, OpenSim's pelvis
tilt/list/rotation are about its own (Y up) axes, so they agree only to first order.  Our
body has no ankle, subtalar or wrist DOF: those angles are not exported.  Translations are
the world's (Z up, metres); the angles are in degrees."""


def mot_text(data: RunData, angles: bool = False) -> str:
    """OpenSim storage (``.mot``) of the run: ``time`` and our 26 DOF (degrees, metres), or
    with ``angles`` the columns of :data:`ANGLE_COLUMNS`.  Lost frames are NaN."""
    names_idx = {d.name: i for i, d in enumerate(DOFS)}
    if angles:
        cols = [(c, names_idx[d], s) for c, d, s in ANGLE_COLUMNS]
    else:
        cols = [(d.name, i, 1.0) for i, d in enumerate(DOFS)]
    q = data.poses
    rows = []
    for k in range(len(q)):
        vals = [f"{data.times[k]:.6f}"]
        for _, i, s in cols:
            v = float(q[k, i]) * s
            if DOFS[i].unit == "rad":
                v = math.degrees(v)
            vals.append("NaN" if not math.isfinite(v) else f"{v:.6f}")
        rows.append("\t".join(vals))
    head = (f"{data.name}\nversion=1\nnRows={len(q)}\nnColumns={len(cols) + 1}\n"
            "inDegrees=yes\n\nUnits are S.I. units (second, meters, Newtons, ...)\n"
            "Angles are in degrees.\n\nendheader\n")
    return head + "\t".join(["time", *(c for c, _, _ in cols)]) + "\n" + "\n".join(rows) + "\n"


# ----------------------------------------------------------------------------- JSON / CSV
def json_text(data: RunData) -> str:
    """The run as JSON: ``fps``, ``frames``, ``time``, ``dof_names``, ``poses`` (m, rad; null
    for lost frames), and the joint centres by name (world, Z up, m)."""
    from swarmcap.body import JOINT_NAMES, joint_positions
    from swarmcap.io.runfiles import json_text as strict

    ok = np.all(np.isfinite(data.poses), axis=1)
    J = joint_positions(np.where(ok[:, None], data.poses, 0.0), data.shape)
    J[~ok] = np.nan
    doc: dict[str, Any] = {
        "fps": data.fps, "frames": [int(f) for f in data.frames],
        "time": [float(t) for t in data.times], "units": {"length": "m", "angle": "rad"},
        "world": "Z up, right-handed; a subject at yaw 0 faces +X",
        "dof_names": [d.name for d in DOFS], "poses": data.poses.tolist(),
        "joints": {n: J[:, i].tolist() for i, n in enumerate(JOINT_NAMES)},
        "body": {"height_m": float(data.shape.height),
                 "lengths_m": {k: float(v) for k, v in data.shape.lengths.items()}}}
    return strict(doc, indent=1)


def csv_text(data: RunData) -> str:
    """``frame,time`` and the 26 DOF (m, rad) per row; lost frames are empty cells."""
    from swarmcap.io.poses import format_cell

    lines = [",".join(["frame", "time", *(d.name for d in DOFS)])]
    for k in range(len(data.frames)):
        lines.append(",".join([str(int(data.frames[k])), f"{data.times[k]:.6f}",
                               *(format_cell(float(v)) for v in data.poses[k])]))
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------- dispatch
def check_export_options(fmt: str, units: str) -> None:
    """Refuse a format not in :data:`FORMATS`, or a unit the format does not take.

    Raises
    ------
    InputError
        ``fmt`` unknown; ``units`` not ``m`` or ``cm``; ``cm`` for a format other than BVH
        (whose units are fixed, :data:`_FIXED_UNITS`): refused rather than ignored.
    """
    from swarmcap.errors import InputError

    if fmt not in FORMATS:
        raise InputError(f"--format: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    if units not in ("m", "cm"):
        raise InputError(f"--units: expected m or cm, got {units!r}")
    if units != "m" and fmt != "bvh":
        raise InputError(f"--units {units}: only BVH takes a length unit; {fmt} files are "
                         f"written in {_FIXED_UNITS[fmt]} (leave --units out)")


def export_targets(run_dir: Path, fmt: str, out: Path | None = None) -> list[Path]:
    """The files :func:`export` writes for ``fmt`` and ``out`` (checked before it writes)."""
    target = (Path(out) if out is not None
              else Path(run_dir) / "export" / f"{load_run(run_dir).name}.{fmt}")
    stem = target.with_suffix("")
    return {"mot": [target, target.with_name(target.stem + "_angles.mot")],
            "trc": [stem.with_name(stem.name + "_markers.trc"),
                    stem.with_name(stem.name + "_joints.trc")],
            "c3d": [stem.with_name(stem.name + "_markers.c3d")]}.get(fmt, [target])


def export(run_dir: Path, fmt: str, out: Path | None = None, units: str = "m",
           ) -> list[Path]:
    """Write the run in ``fmt`` (one of :data:`FORMATS`); returns the files written.

    ``units`` (``m`` or ``cm``) is BVH's length unit; the other formats have a fixed one
    (:data:`_FIXED_UNITS`), and ``units="cm"`` with them is refused rather than ignored.
    ``out`` defaults to ``RUN/export/<capture>.<ext>``; TRC writes the markers and the joints
    (``<out stem>_markers.trc``, ``<out stem>_joints.trc``), MOT the DOF and the joint angles
    (``<out stem>.mot``, ``<out stem>_angles.mot``).
    """
    check_export_options(fmt, units)
    data = load_run(run_dir)
    target = Path(out) if out is not None else Path(run_dir) / "export" / f"{data.name}.{fmt}"
    written: list[Path] = []
    if fmt == "bvh":
        atomic_write_bytes(target, bvh_text(data, 100.0 if units == "cm" else 1.0).encode())
        written.append(target)
    elif fmt == "mot":
        atomic_write_bytes(target, mot_text(data).encode())
        ang = target.with_name(target.stem + "_angles.mot")
        atomic_write_bytes(ang, mot_text(data, angles=True).encode())
        written += [target, ang]
    elif fmt == "json":
        atomic_write_bytes(target, json_text(data).encode())
        written.append(target)
    elif fmt == "csv":
        atomic_write_bytes(target, csv_text(data).encode())
        written.append(target)
    else:
        from swarmcap.track.outputs import write_marker_files

        stem = target.with_suffix("")
        written += write_marker_files(stem.parent, data.poses, data.shape, data.fps,
                                      first_frame=int(data.frames[0]) if len(data.frames) else 0,
                                      prefix=stem.name + "_", formats=(fmt,))
    return written

