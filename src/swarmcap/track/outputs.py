"""Run-folder files: ``poses.csv``, ``markers.trc/.c3d``, ``joints.trc``, ``fitness.csv``.

Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import DOF_NAMES, BodyShape, joint_positions, virtual_markers
from swarmcap.body.markers import JOINT_NAMES, MARKER_NAMES
from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes


def write_poses_csv(path: Path, frames: Sequence[int], poses: NDArray[np.float64],
                    extra: Mapping[str, NDArray[np.float64]] | None = None) -> None:
    """``frame`` + the 26 named DOF (m, rad), one row per frame; NaN written as empty."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    extra = dict(extra or {})
    w.writerow(["frame", *DOF_NAMES, *extra])
    for k, f in enumerate(frames):
        row = [str(int(f))] + [_fmt(v) for v in poses[k]]
        row += [_fmt(v[k]) for v in extra.values()]
        w.writerow(row)
    atomic_write_bytes(path, buf.getvalue().encode())


def _fmt(v: float) -> str:
    return "" if not np.isfinite(v) else repr(float(v))


def read_poses_csv(path: Path) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Read a ``poses.csv`` → frames (T,), poses (T, 26) (m, rad; NaN for empty cells)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read poses: {exc}") from exc
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise InputError(f"{path}: empty poses file")
    header = rows[0]
    missing = [n for n in ("frame", *DOF_NAMES) if n not in header]
    if missing:
        raise InputError(f"{path}: missing columns {missing}")
    idx = [header.index(n) for n in DOF_NAMES]
    fi = header.index("frame")
    frames, poses = [], []
    for ln, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        try:
            frames.append(int(r[fi]))
            poses.append([float(r[i]) if r[i] != "" else np.nan for i in idx])
        except (ValueError, IndexError) as exc:
            raise InputError(f"{path}: line {ln}: expected a frame number and 26 numbers "
                             f"({exc})") from exc
    return np.array(frames, dtype=np.int64), np.array(poses, dtype=np.float64).reshape(-1, 26)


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
                     and np.isfinite(r[k]) else _fmt(float(r[k]))) for k in keys])
    atomic_write_bytes(path, buf.getvalue().encode())


def write_marker_files(run_dir: Path, poses: NDArray[np.float64], shape: BodyShape,
                       fps: float) -> None:
    """``markers.trc``, ``markers.c3d`` (39 virtual markers) and ``joints.trc`` (joint centres).

    Frames with a NaN pose give NaN markers (missing in the files).
    """
    from swarmcap.io.markers import write_c3d, write_trc

    ok = np.all(np.isfinite(poses), axis=1)
    safe = np.where(ok[:, None], poses, 0.0)
    markers = virtual_markers(safe, shape)
    markers[~ok] = np.nan
    joints = joint_positions(safe, shape)
    joints[~ok] = np.nan
    write_trc(run_dir / "markers.trc", MARKER_NAMES, markers, fps)
    write_c3d(run_dir / "markers.c3d", MARKER_NAMES, markers, fps)
    write_trc(run_dir / "joints.trc", JOINT_NAMES, joints, fps)
