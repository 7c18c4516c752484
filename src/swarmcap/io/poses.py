"""``poses.csv``: one row per frame, ``frame`` + the 26 named DOF (m, rad) [+ ``extra_<name>``].

The one reader and writer of this table, used for tracker runs (``RUN/poses.csv``), synthetic
truth (``truth/poses.csv``, with the renderer's extra DOF) and IK results.  Values are written
with full float precision; a missing value (NaN) is an empty cell.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import DOF_NAMES, N_DOF
from swarmcap.errors import InputError
from swarmcap.io.text import read_text

EXTRA_PREFIX = "extra_"


def format_cell(v: float) -> str:
    """A float in full precision for CSV; NaN/inf → empty cell."""
    return repr(float(v)) if np.isfinite(v) else ""


def poses_csv_text(poses: NDArray[np.float64], extra: NDArray[np.float64] | None = None,
                   extra_names: Sequence[str] = (),
                   frames: Sequence[int] | None = None) -> str:
    """CSV text of poses ``(T, 26)`` and optional extra columns ``(T, E)`` named ``extra_names``.

    ``frames`` (default ``0 … T−1``) fills the ``frame`` column.
    """
    q = np.asarray(poses, dtype=np.float64).reshape(-1, N_DOF)
    T = q.shape[0]
    ex = None if extra is None else np.asarray(extra, dtype=np.float64).reshape(T, -1)
    names = list(extra_names)
    if ex is not None and ex.shape[1] != len(names):
        raise ValueError(f"{ex.shape[1]} extra columns but {len(names)} extra names")
    fr = list(range(T)) if frames is None else [int(f) for f in frames]
    if len(fr) != T:
        raise ValueError(f"{len(fr)} frame numbers for {T} poses")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", *DOF_NAMES, *(EXTRA_PREFIX + n for n in names)])
    for t in range(T):
        row = [format_cell(v) for v in q[t]]
        if ex is not None:
            row += [format_cell(v) for v in ex[t]]
        w.writerow([str(fr[t]), *row])
    return buf.getvalue()


def write_poses_csv(path: str | os.PathLike[str], poses: NDArray[np.float64],
                    extra: NDArray[np.float64] | None = None, extra_names: Sequence[str] = (),
                    frames: Sequence[int] | None = None) -> None:
    """Write :func:`poses_csv_text` to ``path`` atomically."""
    from swarmcap.io.calibration import atomic_write_bytes

    atomic_write_bytes(path, poses_csv_text(poses, extra, extra_names, frames).encode("utf-8"))


def read_poses_csv(path: str | os.PathLike[str]) -> tuple[NDArray[np.int64],
                                                          NDArray[np.float64],
                                                          NDArray[np.float64] | None, list[str]]:
    """Read a ``poses.csv``.

    Returns
    -------
    frames : ndarray, shape (T,), int
    poses : ndarray, shape (T, 26)
        DOF order of :data:`swarmcap.body.DOF_NAMES` (columns found by name); NaN = empty.
    extra : ndarray, shape (T, E) or None
        The ``extra_*`` columns in file order.
    extra_names : list of str
        Their names without the prefix.

    Raises
    ------
    InputError
        Unreadable file, missing columns, a cell that is not a number (line given); no data
        row (a header alone); a frame listed twice or out of order (frames must increase).
    """
    p = Path(path)
    text = read_text(p, "poses", encoding="utf-8-sig")
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as exc:
        raise InputError(f"{p}: not a CSV file ({exc})") from None
    if not rows:
        raise InputError(f"{p}: empty poses file")
    header = [h.strip() for h in rows[0]]
    missing = [n for n in ("frame", *DOF_NAMES) if n not in header]
    if missing:
        raise InputError(f"{p}: missing columns {missing[:8]}"
                         f"{' ...' if len(missing) > 8 else ''}")
    vals = []
    for ln, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        if len(r) != len(header):
            raise InputError(f"{p}: line {ln}: {len(r)} values for {len(header)} columns")
        try:
            row = [float(v) if v.strip() else np.nan for v in r]
        except ValueError as exc:
            raise InputError(f"{p}: line {ln}: not a number ({exc})") from None
        bad = [header[j] for j, v in enumerate(row) if np.isinf(v)]
        if bad:
            raise InputError(f"{p}: line {ln}: column {bad[0]!r}: infinite value (leave the "
                             "cell empty for a missing value)")
        vals.append(row)
    a = np.array(vals, dtype=np.float64).reshape(-1, len(header))
    fcol = a[:, header.index("frame")]
    bad_f = np.flatnonzero(~np.isfinite(fcol) | (fcol != np.round(fcol)) | (np.abs(fcol) > 1e12))
    if bad_f.size:
        raise InputError(f"{p}: data row {int(bad_f[0]) + 1}: column 'frame' must be a whole "
                         f"number, got {fcol[bad_f[0]]!r}")
    frames = fcol.astype(np.int64)
    _check_frames(p, frames)
    poses = a[:, [header.index(n) for n in DOF_NAMES]]
    ex_cols = [i for i, h in enumerate(header) if h.startswith(EXTRA_PREFIX)]
    extra = a[:, ex_cols] if ex_cols else None
    return frames, poses, extra, [header[i][len(EXTRA_PREFIX):] for i in ex_cols]


def _check_frames(p: Path, frames: NDArray[np.int64]) -> None:
    """Refuse a table without rows, or whose ``frame`` column repeats or goes back.

    Every writer lists each frame once, in increasing order; a table that does otherwise was
    edited or pasted together, and its rows would be matched to the wrong frames.
    """
    if frames.size == 0:
        raise InputError(f"{p}: no data rows, only the header (expected one row per frame)")
    steps = np.diff(frames)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        what = "is listed twice" if steps[k - 1] == 0 else (
            f"comes after frame {int(frames[k - 1])} (frames must increase)")
        raise InputError(f"{p}: data row {k + 1}: frame {int(frames[k])} {what}")
