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
