"""The height of what the subject stands on, from the silhouettes: the floor, or a treadmill
belt, a stage, a force plate above the calibration's floor.

The floor prior (:mod:`swarmcap.fitness.priors`) keeps the soles from sinking below
``floor_z``; a subject standing on a treadmill belt 6-7 cm above the calibration's origin (as in
Pose2Sim's balancing trial) is free to sink that far, and does: the cuboid body's image terms
are best met a few centimetres low (the same effect the prior was made for).  The visual hull
of the feet says where they stand.

Method (:func:`support_height`), per frame: the cross-section ``n(z)`` of the visual hull (points
of a 2 cm grid inside every valid silhouette) on horizontal slices 1 cm apart, over a 1.4 m
square around the hull's centre.  The hull may reach a little below the soles (a point just
under a sole is hidden behind the foot from a camera above), but its cross-section there is
small; the
support is the lowest slice whose cross-section reaches ``fraction`` of the largest one within
``foot_span`` above the hull's lowest slice (the feet).  The estimate of a capture is the median
over a few frames spread over it (:func:`support_of_capture`); the tracker uses it only when it
is ``min_shift`` (3 cm) or more above the calibration's floor (a lab floor at the origin is
taken as it is; an estimate below it is not trusted).

Measured (``tests/test_support.py``, ``benchmarks/bench_real.py``): truth masks of synthetic
captures whose floor is at 0 give 0-1 cm; the balancing trial gives 4 cm on the tracker's
segmenter masks, 3 cm on rebuilt plates (its belt).  The tracker estimates it only for footage
without a clean plate of its own (:func:`swarmcap.track.loop.track`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from swarmcap.camera import Rig

if TYPE_CHECKING:
    from swarmcap.cues import CueConfig
    from swarmcap.io.protocols import CaptureLike
    from swarmcap.track.config import RunConfig

FloatArray = NDArray[np.float64]
BoolImage = NDArray[np.bool_]

__all__ = ["SupportConfig", "estimate_support", "hull_profile", "support_height",
           "support_of_capture", "with_estimated_floor"]


@dataclass(frozen=True)
class SupportConfig:
    """Settings of the support-height estimate.

    Attributes
    ----------
    z_min, z_max : float
        Slices searched [m], world z (the calibration's floor is 0).
    step : float
        Slice spacing [m].
    grid : float
        Horizontal grid step [m].
    half_width : float
        Half the side of the square searched around the hull's centre [m].
    fraction : float
        Share of the feet's largest cross-section that marks the support.
    foot_span : float
        Height above the hull's lowest slice that counts as the feet [m].
    min_points : int
        Fewest hull points on a slice for it to count (noise).
    min_shift : float
        The estimate replaces the calibration's floor only when it is this much or more above
        it [m].  Only upwards: on rebuilt plates the hull can reach into a shadow below the
        feet (seen: -4 cm on the balancing trial), while the common case is a subject on a
        treadmill or stage, above the floor.
    frames : int
        Frames used, spread evenly over the tracked range.
    """

    z_min: float = -0.3
    z_max: float = 0.6
    step: float = 0.01
    grid: float = 0.02
    half_width: float = 0.7
    fraction: float = 0.1
    foot_span: float = 0.15
    min_points: int = 3
    min_shift: float = 0.03
    frames: int = 5


def _inside_all(rig: Rig, masks: Sequence[BoolImage | None], pts: FloatArray) -> NDArray[np.bool_]:
    """Points ``(N, 3)`` inside every given silhouette (None = camera not used)."""
    inside = np.ones(pts.shape[0], bool)
    used = 0
    for cam, m in zip(rig, masks, strict=True):
        if m is None:
            continue
        used += 1
        uv = cam.project(pts)
        w, h = cam.size
        ok: NDArray[np.bool_] = np.asarray(np.isfinite(uv).all(axis=1)
                                           & (np.abs(uv) < 1e6).all(axis=1), bool)
        uv = np.where(ok[:, None], uv, -1.0)
        u = np.round(uv[:, 0]).astype(np.int64)
        v = np.round(uv[:, 1]).astype(np.int64)
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        hit = np.zeros(pts.shape[0], bool)
        hit[ok] = np.asarray(m)[v[ok], u[ok]]
        inside &= hit
    if used == 0:
        inside[:] = False
    return inside


def _counts(rig: Rig, masks: Sequence[BoolImage | None], centre: ArrayLike,
            half_width: float, grid: float, zs: FloatArray) -> NDArray[np.int64]:
    g = np.arange(-half_width, half_width + 1e-9, grid)
    cx, cy = (float(v) for v in np.asarray(centre, np.float64)[:2])
    gx, gy = np.meshgrid(g + cx, g + cy, indexing="ij")
    pts = np.stack([np.tile(gx.ravel(), zs.size), np.tile(gy.ravel(), zs.size),
                    np.repeat(zs, gx.size)], axis=1)
    return np.asarray(_inside_all(rig, masks, pts).reshape(zs.size, -1).sum(axis=1), np.int64)


def hull_profile(rig: Rig, masks: Sequence[BoolImage | None], centre: ArrayLike,
                 config: SupportConfig = SupportConfig()) -> tuple[FloatArray, NDArray[np.int64]]:
    """Slice heights ``(K,)`` [m] and the hull's cross-section on each (grid points inside
    every silhouette) around ``centre = (x, y)`` [m].

    Coarse to fine: slices 4 cm apart on a 4 cm grid find the hull's lowest slice; the fine
    slices (``config.step`` apart, ``config.grid`` grid) are counted from 5 cm below it to
    ``foot_span`` + 5 cm above it; the slices outside that band are reported empty below it
    and as the coarse count scaled to the fine grid above it.
    """
    c = config
    zs = np.round(np.arange(c.z_min, c.z_max + 1e-9, c.step), 6)
    coarse_z = np.round(np.arange(c.z_min, c.z_max + 1e-9, 0.04), 6)
    coarse = _counts(rig, masks, centre, c.half_width, 0.04, coarse_z)
    counts = np.zeros(zs.size, np.int64)
    occupied = np.flatnonzero(coarse > 0)
    if occupied.size == 0:
        return zs, counts
    low = coarse_z[occupied[0]]
    band = (zs >= low - 0.05) & (zs <= low + c.foot_span + 0.05)
    counts[band] = _counts(rig, masks, centre, c.half_width, c.grid, zs[band])
    above = zs > low + c.foot_span + 0.05
    if above.any():  # the coarse count per slice, in fine-grid points
        near = np.clip(np.round((zs[above] - c.z_min) / 0.04).astype(np.int64), 0,
                       coarse.size - 1)
        counts[above] = np.round(coarse[near] * (0.04 / c.grid) ** 2).astype(np.int64)
    return zs, counts


def support_height(zs: FloatArray, counts: NDArray[np.int64],
                   config: SupportConfig = SupportConfig()) -> float | None:
    """The support height [m] of one hull profile (:func:`hull_profile`), or None when the
    hull does not reach the searched slices (feet out of view)."""
    c = config
    occupied = np.flatnonzero(counts >= c.min_points)
    if occupied.size == 0:
        return None
    low = int(occupied[0])
    if low == 0:  # the hull reaches the lowest slice searched: the feet are not in it
        return None
    span = zs <= zs[low] + c.foot_span
    peak = int(counts[span].max())
    k = int(np.flatnonzero((counts >= c.fraction * peak) & (np.arange(zs.size) >= low))[0])
    return float(zs[k])


def estimate_support(rig: Rig, frames: Sequence[tuple[Sequence[BoolImage | None], FloatArray]],
                     config: SupportConfig = SupportConfig()) -> tuple[float | None,
                                                                      list[float | None]]:
    """The support height over frames (the lower quartile of the frames', see
    :func:`support_of_capture`), and each frame's.

    Frames whose hull reaches below the calibration's floor (0) are left out of the
    estimate: on footage without a clean plate the hull can run into a cast shadow below the
    feet (Pose2Sim's balancing trial on rebuilt plates: per frame 0.04, 0.03, −0.06, 0.03,
    −0.04 m, the belt at 0.03-0.04), while a subject stands on the floor or above it.

    Parameters
    ----------
    rig : Rig
    frames : sequence of (masks, centre)
        Per frame: one silhouette per camera (None = not used) and the hull's centre (x, y).

    Returns
    -------
    estimate : float or None
        [m]; None when no frame gave one.
    per_frame : list of float or None
    """
    each = [support_height(*hull_profile(rig, m, ctr, config), config) for m, ctr in frames]
    # a frame whose hull reaches below the calibration's floor has reached into a shadow:
    # it says nothing of the support, and the lower quartile would pick it
    got = [v for v in each if v is not None and v >= -1e-9]
    return (float(np.percentile(got, 25)) if got else None), each


def support_of_capture(capture: CaptureLike, cues: CueConfig, start: int, stop: int,
                       config: SupportConfig = SupportConfig()) -> dict[str, Any]:
    """The support height of a capture's frames ``start..stop-1``, from its own cues.

    ``config.frames`` frames spread evenly over the range; per frame the silhouettes of the
    cue extractor (``cues``) and the hull's centre (:func:`swarmcap.track.init.
    visual_hull_centre`; frames without a hull are left out).  The capture's estimate is the
    lower quartile of the frames' (a jump's flight, a foot raised, lifts single frames' values;
    the lower quartile ignores up to three quarters of such frames).

    Returns
    -------
    dict
        ``estimate_m`` (float or None), ``per_frame_m`` (list), ``frames`` (list of int).
    """
    from swarmcap.cues import CueExtractor
    from swarmcap.errors import InputError
    from swarmcap.track.init import visual_hull_centre

    n = max(1, min(config.frames, stop - start))
    frames = sorted({int(round(v)) for v in np.linspace(start, stop - 1, n)})
    extractor = CueExtractor.from_capture(capture, cues)
    views: list[tuple[Sequence[BoolImage | None], FloatArray]] = []
    try:
        for t in frames:
            fc = extractor(t, extractor.read_images(capture, t))
            try:
                centre, _ = visual_hull_centre(capture.rig, fc)
            except InputError:  # no hull: the frame gives no estimate
                views.append(([None] * len(capture.rig), np.zeros(2)))
                continue
            views.append(([np.asarray(fc.fg[c]) if fc.valid[c] else None
                           for c in range(len(capture.rig))], centre))
    finally:
        extractor.close()
    est, per = estimate_support(capture.rig, views, config)
    return {"estimate_m": est, "per_frame_m": per, "frames": frames}


def with_estimated_floor(capture: CaptureLike, run: RunConfig, start: int, stop: int,
                         config: SupportConfig = SupportConfig()
                         ) -> tuple[RunConfig, dict[str, Any] | None]:
    """``run`` with ``tracker.floor_z`` set to the support height of the footage when
    ``tracker.estimate_floor`` is on, no floor was stated (``floor_z`` 0) and the estimate
    is ``config.min_shift`` or more above 0; and the ``[floor]`` table of
    ``run.toml`` (None when nothing was estimated)."""
    from dataclasses import replace

    tr = run.tracker
    if not tr.estimate_floor or tr.floor_z != 0.0:
        return run, None
    rep = support_of_capture(capture, run.cues, start, stop, config)
    est = rep["estimate_m"]
    used = est if est is not None and est >= config.min_shift - 1e-9 else 0.0
    table: dict[str, Any] = {
        "method": "visual hull of the silhouettes: lowest slice with 10 % of the feet's "
                  "cross-section, lower quartile over frames",
        "estimate_m": est if est is not None else (
            "none (every frame's hull reaches below the calibration's floor)"
            if any(v is not None for v in rep["per_frame_m"]) else "none (no hull at the feet)"),
        "frames": rep["frames"],
        "per_frame_m": [v if v is not None else "none" for v in rep["per_frame_m"]],
        "used_m": used,
        "rule": f"used when {config.min_shift} m or more above the calibration's floor (0); "
                "frames whose hull reaches below it (into shadows) are left out"}
    if used == 0.0:
        return run, table
    return run.with_tracker(replace(tr, floor_z=float(used))), table
