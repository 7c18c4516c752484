"""Losing the person, and finding them again.

A frame is *lost* when its fitness collapses (below ``collapse`` × the median of the last
``window`` frames: the model no longer lies on the silhouettes) or when the pose is
implausible: both soles more than ``float_m`` above the floor while the silhouettes reach
down to it (grid points just above the floor around the pelvis lie inside every valid
silhouette), i.e. the model floats above a person who stands.  A lost frame is re-initialised
from the visual hull (:func:`swarmcap.track.init.find_initial_pose`, a reduced budget, without
its search of the arms over their whole range: a lost track is most often a leg or the
pelvis), and the new pose replaces the tracked one when it fits better.  Both are marked in
``fitness.csv``: ``lost`` (1 when detected) and ``recovered`` (1 when the new pose was taken).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape
from swarmcap.body.skeleton import PELVIS_XY
from swarmcap.camera import Rig
from swarmcap.optim.pso import Objective

if TYPE_CHECKING:
    from swarmcap.fitness.config import FrameCuesLike

FloatArray = NDArray[np.float64]

COLLAPSE = 0.6
"""A fitness below this share of the recent median is a collapse."""
WINDOW = 10
"""Frames of recent fitness the median is taken over."""
FLOAT_M = 0.30
"""Both soles higher than this above the floor, while the silhouettes reach it: floating."""


def soles_height(pose: FloatArray, shape: BodyShape) -> float:
    """Height [m] of the lower sole (bottom of the lower shin cuboid) of a pose."""
    from swarmcap.body import SEG, cuboid_corners

    C = cuboid_corners(np.asarray(pose, np.float64)[None], shape)[0]
    return float(C[[SEG["shin_l"], SEG["shin_r"]], :, 2].min())


def silhouettes_reach_floor(rig: Rig, cues: FrameCuesLike, xy: Sequence[float], floor_z: float,
                            radius: float = 0.6) -> bool:
    """Whether points 2–15 cm above the floor near ``xy`` lie inside every valid silhouette."""

    g = _grid(np.array([xy[0], xy[1], 0.0]), radius, floor_z + 0.02, floor_z + 0.15, 0.04,
              0.04)
    return bool(_occupied(rig, cues, g).any())


def is_lost(pose: FloatArray, fitness: float, recent: Sequence[float], rig: Rig, shape: BodyShape,
            cues: FrameCuesLike, floor_z: float = 0.0) -> str:
    """Why the frame is lost (``"collapse"``, ``"floating"``), or ``""``."""
    hist = [f for f in recent[-WINDOW:] if np.isfinite(f)]
    if len(hist) >= 3:
        med = float(np.median(hist))
        if med > 0 and (not np.isfinite(fitness) or fitness < COLLAPSE * med):
            return "collapse"
    if soles_height(pose, shape) > floor_z + FLOAT_M and silhouettes_reach_floor(
            rig, cues, (float(pose[PELVIS_XY][0]), float(pose[PELVIS_XY][1])), floor_z):
        return "floating"
    return ""


def check_and_recover(pose: FloatArray, fitness: float, recent: Sequence[float], rig: Rig,
                      shape: BodyShape, cues: FrameCuesLike, objective: Objective,
                      rng: np.random.Generator, floor_z: float = 0.0,
                      ) -> tuple[FloatArray, dict[str, float]]:
    """The frame's pose, re-initialised when the person was lost; and the row fields
    ``lost``, ``recovered`` (0/1) and, after a recovery, ``fitness_recovered``."""
    why = is_lost(pose, fitness, recent, rig, shape, cues, floor_z)
    if not why:
        return pose, {"lost": 0.0, "recovered": 0.0}
    from swarmcap.errors import InputError
    from swarmcap.track.init import find_initial_pose

    try:
        new, info = find_initial_pose(objective, rig, shape, cues, rng, headings=8, keep=2,
                                      particles=200, iterations=10, refine_steps=2,
                                      arm_search=False)
    except InputError:  # nobody in view: nothing to recover from
        return pose, {"lost": 1.0, "recovered": 0.0}
    f_new = float(info["fitness"])
    if np.isfinite(f_new) and f_new > fitness:
        return new, {"lost": 1.0, "recovered": 1.0, "fitness_recovered": f_new}
    return pose, {"lost": 1.0, "recovered": 0.0}


LIMB_SEGMENTS = {"arm_l": ("forearm_l", "upper_arm_l"), "arm_r": ("forearm_r", "upper_arm_r"),
                 "leg_l": ("shin_l", "thigh_l"), "leg_r": ("shin_r", "thigh_r")}
"""Each limb and its (distal, proximal) cuboids."""
LIMB_DOFS = {"arm_l": ("shoulder_l_flexion", "shoulder_l_abduction", "shoulder_l_rotation",
                       "elbow_l_flexion"),
             "arm_r": ("shoulder_r_flexion", "shoulder_r_abduction", "shoulder_r_rotation",
                       "elbow_r_flexion"),
             "leg_l": ("hip_l_flexion", "hip_l_abduction", "hip_l_rotation", "knee_l_flexion"),
             "leg_r": ("hip_r_flexion", "hip_r_abduction", "hip_r_rotation", "knee_r_flexion")}
LIMB_SUPPORT = 0.35
"""A limb whose distal cuboid has less of its pixels on the foreground than this (mean over
the valid views) is lost."""


def limb_support(rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                 pose: FloatArray) -> dict[str, float]:
    """Per limb: the share of its distal cuboid's projected pixels (forearm with the hand,
    shin with the foot's height) that lie on the foreground, averaged over valid views."""
    from swarmcap.cues.skin import project_cuboids, segment_masks_box

    out: dict[str, float] = {}
    valid = np.flatnonzero(np.asarray(cues.valid))
    proj = {int(c): project_cuboids(rig[int(c)], pose, shape) for c in valid}
    for limb, (distal, _) in LIMB_SEGMENTS.items():
        vals = []
        for c in valid:  # drawn and counted on the cuboid's bounding box only
            got = segment_masks_box(rig[int(c)], shape, (distal,), proj[int(c)])
            if got is None:
                continue
            (x0, y0, x1, y1), m = got
            area = int(np.count_nonzero(m))
            if area >= 9:
                fg = np.asarray(cues.fg[int(c)])[y0:y1, x0:x1]
                vals.append(float(np.count_nonzero(fg & m)) / area)
        out[limb] = float(np.mean(vals)) if vals else 1.0
    return out


def recover_limbs(pose: FloatArray, fitness: float, rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                  objective: Objective, rng: np.random.Generator, particles: int = 60,
                  iterations: int = 10) -> tuple[FloatArray, float, list[str]]:
    """Search again, over their whole joint ranges, the limbs that lie off the silhouettes.

    For each limb below :data:`LIMB_SUPPORT`: a PSO over its 4 DOF, the swarm drawn uniformly
    in the joint limits (the current pose kept as one particle), scored in full mode; the
    result replaces the limb when the full fitness improves.  Returns the pose, its fitness
    and the limbs that were replaced.
    """
    from swarmcap.body import DOF, LOWER, UPPER
    from swarmcap.optim import PSO

    support = limb_support(rig, shape, cues, pose)
    fixed: list[str] = []
    for limb, s in support.items():
        if s >= LIMB_SUPPORT:
            continue
        idx = np.array([DOF[n] for n in LIMB_DOFS[limb]])
        mask = np.zeros(len(pose), bool)
        mask[idx] = True
        x0 = np.repeat(np.asarray(pose, np.float64)[None], particles, axis=0)
        x0[1:, idx] = rng.uniform(LOWER[idx], UPPER[idx], (particles - 1, len(idx)))
        pso = PSO(x0, LOWER, UPPER, mask=mask, rng=rng)
        pso.run(objective, iterations, "full")
        if float(pso.best_f) > fitness:
            pose, fitness = np.asarray(pso.best_x, np.float64), float(pso.best_f)
            fixed.append(limb)
    return pose, fitness, fixed


def silhouette_agreement(rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                         pose: FloatArray) -> list[float]:
    """Per camera: intersection over union of the projected body and the foreground (NaN for
    a camera without a valid cue)."""
    from swarmcap.body import SEGMENTS
    from swarmcap.cues.skin import project_cuboids, segment_masks_box

    out = []
    valid = np.asarray(cues.valid)
    for c, cam in enumerate(rig):
        if not valid[c] or not np.all(np.isfinite(pose)):
            out.append(float("nan"))
            continue
        w, h = (int(v) for v in cues.sizes[c])
        fg = np.asarray(cues.fg[c])[:h, :w]
        n_fg = int(np.count_nonzero(fg))
        # the body drawn on its bounding box only: |M ∪ F| = |M| + |F| − |M ∩ F|
        got = segment_masks_box(cam, shape, SEGMENTS, project_cuboids(cam, pose, shape))
        n_m = n_both = 0
        if got is not None:
            (x0, y0, x1, y1), m = got
            m = m[: max(0, h - y0), : max(0, w - x0)]
            n_m = int(np.count_nonzero(m))
            n_both = int(np.count_nonzero(m & fg[y0:y0 + m.shape[0], x0:x0 + m.shape[1]]))
        union = n_m + n_fg - n_both
        out.append(float(n_both) / union if union else float("nan"))
    return out


def _occupied(rig: Rig, cues: FrameCuesLike, pts: FloatArray) -> NDArray[np.bool_]:
    """Points ``(N, 3)`` inside the foreground of every valid camera."""
    inside = np.ones(len(pts), bool)
    valid = np.flatnonzero(np.asarray(cues.valid))
    if valid.size < 2:
        return np.zeros(len(pts), bool)
    for c in valid:
        cam = rig[int(c)]
        uv = cam.project(pts)
        w, h = cam.size
        ok = np.isfinite(uv).all(axis=1)
        u = np.where(ok, np.round(uv[:, 0]), -1).astype(np.int64)
        v = np.where(ok, np.round(uv[:, 1]), -1).astype(np.int64)
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        hit = np.zeros(len(pts), bool)
        fg = np.asarray(cues.fg[c])
        hit[ok] = fg[v[ok], u[ok]]
        inside &= hit
    return inside


def _grid(centre: FloatArray, half_xy: float, z0: float, z1: float, step_xy: float,
          step_z: float) -> FloatArray:
    xs = np.arange(-half_xy, half_xy + 1e-9, step_xy) + centre[0]
    ys = np.arange(-half_xy, half_xy + 1e-9, step_xy) + centre[1]
    zs = np.arange(z0, z1 + 1e-9, step_z)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
