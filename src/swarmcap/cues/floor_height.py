"""The height of the floor the subject stands on, from the clean plates (a plane sweep).

Calibrations put z = 0 on the lab floor, but people are filmed on treadmills, force plates and
stages (Pose2Sim's demo: a treadmill belt about 10 cm up).  The cuboid body has no feet, and
the image terms alone like to sink the shins into the floor; the floor prior of the fitness
stops them at the floor's height, so that height must be the one under the feet.

:func:`floor_height` sweeps horizontal planes ``z = z_f`` through a square of floor around
the subject: for each candidate height it samples every camera's plate (the background
without the person) at the same grid of points on that plane, and scores the agreement of
the views' samples (mean normalised cross-correlation over camera pairs).  At the true
height, the belt's stripes, the tape and the plate edges line up in all views; off it they
slide apart.  A floor without texture gives no clear peak, and the calibration's z = 0 is
kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FloorConfig:
    """Settings of :func:`floor_height`.

    Attributes
    ----------
    half : float
        Half side [m] of the square of floor around the subject that is compared.
    step : float
        Grid spacing on the plane [m].
    z_min, z_max, z_step : float
        Candidate heights [m].
    min_score : float
        Mean correlation the best height needs; below it the floor is z = 0.
    min_gain : float
        How much better than the score at z = 0 it must be to move the floor.
    """

    half: float = 0.5
    step: float = 0.01
    z_min: float = -0.2
    z_max: float = 0.6
    z_step: float = 0.005
    min_score: float = 0.3
    min_gain: float = 0.05


def _samples(cam: Any, grey: NDArray[np.float32], pts: FloatArray, n: int) -> FloatArray:
    uv = cam.project(pts).astype(np.float32)
    w, h = cam.size
    ok = np.isfinite(uv).all(axis=1) & (uv[:, 0] >= 1) & (uv[:, 1] >= 1) & (
        uv[:, 0] < w - 2) & (uv[:, 1] < h - 2)
    uv = np.where(ok[:, None], uv, -10.0).reshape(n, n, 2)
    val = cv2.remap(grey, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    return np.where(ok.reshape(n, n), val, np.nan).astype(np.float64)


def _ncc(a: FloatArray, b: FloatArray) -> float:
    m = np.isfinite(a) & np.isfinite(b)
    if m.sum() < 50:
        return np.nan
    x, y = a[m] - a[m].mean(), b[m] - b[m].mean()
    d = float(np.sqrt((x * x).sum() * (y * y).sum()))
    return float((x * y).sum() / d) if d > 1e-9 else np.nan


def floor_height(rig: Any, plates: Sequence[NDArray[np.uint8]], centre_xy: Sequence[float],
                 cfg: FloorConfig | None = None,
                 known: Sequence[NDArray[np.bool_] | None] | None = None,
                 ) -> tuple[float, dict[str, Any]]:
    """Height [m] of the floor around ``centre_xy`` from the cameras' clean plates.

    Parameters
    ----------
    rig : Rig
    plates : sequence of (H, W, 3) uint8
        The background of every camera without the person, rig order.
    centre_xy : (x, y)
        Where the subject stands [m, world].
    cfg : FloorConfig, optional
    known : sequence of (H, W) bool, optional
        Where each plate was seen (inpainted pixels carry no texture to compare).

    Returns
    -------
    z : float
        The floor's height (0.0 when the plates show no clear answer).
    report : dict
        ``best_z``, ``score`` (mean NCC at the best height), ``score_at_0``, ``curve``
        (height → score, every 2 cm), ``accepted``.
    """
    cfg = cfg or FloorConfig()
    greys = [cv2.cvtColor(np.asarray(p, np.uint8), cv2.COLOR_BGR2GRAY).astype(np.float32)
             for p in plates]
    if known is not None:
        for gr, kn in zip(greys, known, strict=True):
            if kn is not None:
                gr[~np.asarray(kn, bool)] = np.nan
    g = np.arange(-cfg.half, cfg.half + 1e-9, cfg.step)
    n = len(g)
    X, Y = np.meshgrid(g + float(centre_xy[0]), g + float(centre_xy[1]), indexing="ij")
    zs = np.round(np.arange(cfg.z_min, cfg.z_max + 1e-9, cfg.z_step), 4)
    scores = []
    for z in zs:
        pts = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
        s = [_samples(cam, gr, pts, n) for cam, gr in zip(rig, greys, strict=True)]
        pair = [_ncc(s[i], s[j]) for i in range(len(s)) for j in range(i + 1, len(s))]
        pair = [v for v in pair if np.isfinite(v)]
        scores.append(float(np.mean(pair)) if pair else np.nan)
    sc = np.array(scores)
    if not np.isfinite(sc).any():
        return 0.0, {"accepted": False, "reason": "the floor is not seen by two cameras"}
    k = int(np.nanargmax(sc))
    at0 = float(sc[int(np.argmin(np.abs(zs)))])
    best = float(sc[k])
    ok = best >= cfg.min_score and (not np.isfinite(at0) or best - at0 >= cfg.min_gain)
    report = {"best_z": float(zs[k]), "score": best, "score_at_0": at0, "accepted": bool(ok),
              "curve": {f"{z:.2f}": float(v) for z, v in zip(zs[::4], sc[::4], strict=True)}}
    return (float(zs[k]) if ok else 0.0), report
