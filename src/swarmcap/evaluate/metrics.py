"""Marker errors as in the paper (§3, eq. 2 and 3), per-frame curves and leg-swap counts.

All inputs in metres; every figure returned in millimetres (keys end in ``_mm``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarmcap.body.markers import JOINT_NAMES

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MarkerErrors:
    """Errors of estimated vs reference markers.

    Attributes
    ----------
    names : tuple of str
        M marker names.
    per_frame : ndarray, shape (T, M)
        Euclidean distance per frame and marker [mm]; NaN where either side is missing.
    mean_mm : ndarray, shape (M,)
        d̄_i, eq. (2): mean over frames of each marker's distance [mm].
    sigma_mm : ndarray, shape (M,)
        σ_i, eq. (3): standard deviation over frames (T − 1 in the denominator) [mm].
    """

    names: tuple[str, ...]
    per_frame: FloatArray
    mean_mm: FloatArray
    sigma_mm: FloatArray

    @property
    def mean_error_mm(self) -> float:
        """d̄: the average of d̄_i over markers (Table 1) [mm]."""
        return float(np.nanmean(self.mean_mm))

    @property
    def sigma_bar_mm(self) -> float:
        """σ̄: the average of σ_i over markers (Table 1) [mm]."""
        return float(np.nanmean(self.sigma_mm))

    @property
    def frame_mean_mm(self) -> FloatArray:
        """Mean over markers per frame (T,) [mm] (the curve of Fig. 5 for all markers)."""
        with np.errstate(all="ignore"):
            return np.asarray(np.nanmean(self.per_frame, axis=1), dtype=np.float64)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary: ``mean_error_mm``, ``sigma_mm``, ``rms_mm``, ``per_marker``."""
        with np.errstate(all="ignore"):
            rms = float(np.sqrt(np.nanmean(self.per_frame**2)))
        return {
            "mean_error_mm": self.mean_error_mm,
            "sigma_mm": self.sigma_bar_mm,
            "rms_mm": rms,
            "max_frame_mean_mm": float(np.nanmax(self.frame_mean_mm)),
            "n_frames": int(self.per_frame.shape[0]),
            "per_marker": {
                n: {"mean_error_mm": _f(m), "sigma_mm": _f(s)}
                for n, m, s in zip(self.names, self.mean_mm, self.sigma_mm, strict=True)
            },
        }


def _f(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def marker_errors(estimated: FloatArray, reference: FloatArray,
                  names: Sequence[str]) -> MarkerErrors:
    """Paper eq. (2) and (3) for every marker.

    Parameters
    ----------
    estimated, reference : ndarray, shape (T, M, 3)
        Marker positions [m] in the same world frame; NaN = missing (left out).
    names : sequence of str
        M marker names.
    """
    est = np.asarray(estimated, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    if est.shape != ref.shape or est.ndim != 3 or est.shape[2] != 3:
        raise ValueError(f"estimated and reference must both be (T, M, 3); got {est.shape} "
                         f"and {ref.shape}")
    if len(names) != est.shape[1]:
        raise ValueError(f"{len(names)} names for {est.shape[1]} markers")
    d = 1e3 * np.linalg.norm(est - ref, axis=-1)
    with np.errstate(all="ignore"):
        mean = np.nanmean(d, axis=0)
        n = np.sum(np.isfinite(d), axis=0)
        sq = np.nansum((d - mean) ** 2, axis=0)
        sigma = np.where(n > 1, np.sqrt(sq / np.maximum(n - 1, 1)), np.nan)
    return MarkerErrors(tuple(names), d, np.asarray(mean), np.asarray(sigma))


def leg_swaps(est_joints: FloatArray, true_joints: FloatArray,
              min_run: int = 3) -> dict[str, object]:
    """Count left/right leg swaps.

    A swap is a run of at least ``min_run`` consecutive frames in which the estimated left
    knee is nearer to the true right knee than to the true left knee (or vice versa).

    Parameters
    ----------
    est_joints, true_joints : ndarray, shape (T, 14, 3)
        Joint centres in :data:`swarmcap.body.markers.JOINT_NAMES` order [m].

    Returns
    -------
    dict
        ``{"swaps": n, "frames": [first frames of each run], "swapped_frames": count}``.
    """
    li, ri = JOINT_NAMES.index("LKnee"), JOINT_NAMES.index("RKnee")
    e, t = np.asarray(est_joints), np.asarray(true_joints)
    dl_l = np.linalg.norm(e[:, li] - t[:, li], axis=-1)
    dl_r = np.linalg.norm(e[:, li] - t[:, ri], axis=-1)
    dr_r = np.linalg.norm(e[:, ri] - t[:, ri], axis=-1)
    dr_l = np.linalg.norm(e[:, ri] - t[:, li], axis=-1)
    swapped = (dl_r < dl_l) | (dr_l < dr_r)
    runs: list[int] = []
    start = None
    for i, s in enumerate(np.append(swapped, False)):
        if s and start is None:
            start = i
        elif not s and start is not None:
            if i - start >= min_run:
                runs.append(start)
            start = None
    return {"swaps": len(runs), "frames": runs, "swapped_frames": int(swapped.sum())}


def aggregate(values: Sequence[float]) -> dict[str, float]:
    """Mean and sample standard deviation over seeds."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=np.float64)
    if v.size == 0:
        return {"mean": float("nan"), "sd": float("nan"), "n": 0}
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if v.size > 1 else 0.0,
            "n": int(v.size)}
