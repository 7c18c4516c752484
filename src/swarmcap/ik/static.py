"""Is a static trial of the same subject and marker set as the trial it calibrates?

``swarmcap ik TRIAL --static STATIC`` adds the static trial's frames to the calibration's key
frames, markers matched by name.  A static trial of another session's marker set (few names in
common) or of another subject (the distances between markers on one segment differ) would
calibrate a body that does not fit the trial, silently: :func:`check_static_trial` refuses it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.markers import MarkerData

MIN_SHARED_FRACTION = 0.5
"""Share of the trial's marker names the static trial must hold too (and at least 3)."""
MAX_DISTANCE_RATIO = 1.25
"""Largest ratio (either way) of the static to the trial's typical distance between two
markers on one segment: the same subject's differ by a few per cent (skin, re-taping); a
quarter more or less is another subject or another unit."""
_MIN_PAIR_M = 0.01
"""Marker pairs closer than this [m] are left out of the ratio (too noisy)."""


def _pair_distances(xyz: NDArray[np.float64], pairs: NDArray[np.int64]) -> NDArray[np.float64]:
    """Median distance over the frames [m] of each marker pair ``(P, 2)`` of ``xyz (T, M, 3)``;
    NaN where the two are never seen together."""
    d = np.linalg.norm(xyz[:, pairs[:, 0]] - xyz[:, pairs[:, 1]], axis=2)
    out = np.full(len(pairs), np.nan)
    seen = np.isfinite(d).any(axis=0)
    if seen.any():
        out[seen] = np.nanmedian(d[:, seen], axis=0)
    return out


def check_static_trial(data: MarkerData, static: MarkerData,
                       seg: Sequence[int] | NDArray[np.integer]) -> None:
    """Refuse a static trial whose markers do not belong with the trial's.

    Parameters
    ----------
    data : MarkerData
        The trial.
    static : MarkerData
        The static trial given for it.
    seg : sequence or ndarray of int
        IK segment of every marker of ``data.names`` followed by the static trial's own
        (the order of :func:`swarmcap.ik.fit._merge_static`); -1 = unmapped.

    Raises
    ------
    InputError
        Naming both files: fewer than 3, or fewer than :data:`MIN_SHARED_FRACTION` of the
        trial's, marker names in common; or the typical distance between markers on one
        segment differing by more than :data:`MAX_DISTANCE_RATIO` either way.
    """
    shared = [n for n in data.names if n in static.names]
    need = max(3, math.ceil(MIN_SHARED_FRACTION * len(data.names)))
    if len(shared) < need:
        only = [n for n in static.names if n not in data.names]
        raise InputError(
            f"{static.source or 'static trial'}: shares {len(shared)} of its "
            f"{len(static.names)} marker names with the trial {data.source or ''} "
            f"({len(data.names)} markers; at least {need} in common were expected): another "
            f"marker set? Static only: {only[:6]}{' ...' if len(only) > 6 else ''}; trial: "
            f"{list(data.names)[:6]}{' ...' if len(data.names) > 6 else ''}")
    merged = [*data.names, *(n for n in static.names if n not in data.names)]
    seg_of = dict(zip(merged, (int(s) for s in seg), strict=True))
    idx = [(data.names.index(n), static.names.index(n), seg_of[n]) for n in shared
           if seg_of[n] >= 0]
    pairs = [(a, b) for a in range(len(idx)) for b in range(a + 1, len(idx))
             if idx[a][2] == idx[b][2]]
    if not pairs:
        return
    pa = np.array(pairs, np.int64)
    idx_arr = np.array(idx, np.int64)
    d_trial = _pair_distances(np.asarray(data.xyz, np.float64), idx_arr[pa, 0])
    d_static = _pair_distances(np.asarray(static.xyz, np.float64), idx_arr[pa, 1])
    ok = (np.isfinite(d_trial) & np.isfinite(d_static) & (d_trial > _MIN_PAIR_M)
          & (d_static > _MIN_PAIR_M))
    if ok.sum() < 3:
        return
    ratio = d_static[ok] / d_trial[ok]
    typical = float(np.median(ratio))
    if 1.0 / MAX_DISTANCE_RATIO <= typical <= MAX_DISTANCE_RATIO:
        return
    k = int(np.flatnonzero(ok)[np.argmin(np.abs(ratio - typical))])
    a, b = (data.names[idx[i][0]] for i in pairs[k])
    raise InputError(
        f"{static.source or 'static trial'}: its markers are {typical:.2f}× as far apart as "
        f"in the trial {data.source or ''} (median over {int(ok.sum())} pairs of markers on "
        f"one segment, e.g. {a}–{b}: {d_static[k] * 1000:.0f} mm vs {d_trial[k] * 1000:.0f} "
        f"mm; the same subject's agree within {MAX_DISTANCE_RATIO - 1:.0%}): another subject, "
        "or another unit?")

