"""Body size from the footage: stature and limb lengths that fit the silhouettes best.

When a capture does not state the subject's stature (a Pose2Sim trial whose ``Config.toml``
says ``participant_height = 'auto'``, a folder without ``capture.toml``), the body built
from the default 1.75 m is off by several per cent for most people, and every joint with it.
After a tracking pass, :func:`estimate_body` searches the body that explains a sample of the
tracked frames best:

1. ``frames`` frames are taken evenly from the pass, each with the cues computed at its
   tracked pose;
2. a body is scored by refining the pose of every sampled frame from its tracked pose with a
   small GLPSO (common random numbers: the same generator per frame for every body) and
   averaging the final fitness (:mod:`swarmcap.fitness`);
3. the stature is searched first (every cuboid scales with it, de Leva 1996 proportions),
   then the lengths of the thighs, shanks, upper arms and forearms one at a time, as
   factors of their de Leva lengths, in two rounds of coordinate descent.

The result (stature and the limb lengths as shape overrides) is written to ``run.toml``
(``[body]``) and used by the following passes and by ``swarmcap evaluate``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, shape_from_height

FloatArray = NDArray[np.float64]

LIMBS: tuple[str, ...] = ("thigh", "shin", "upper_arm", "forearm")
"""The limb lengths fitted after the stature (shape override names)."""


@dataclass(frozen=True)
class BodySizeConfig:
    """Settings of :func:`estimate_body`.

    Attributes
    ----------
    frames : int
        Frames sampled from the pass.
    height_min, height_max, height_step : float
        Stature grid [m].
    limb_factors : tuple of float
        Factors of the de Leva length tried for each limb in a round.
    rounds : int
        Rounds of coordinate descent over the limbs.
    particles, iterations : int
        GLPSO budget of the per-frame refinement (global stage; the legs and arms stages get
        half as many particles).
    sigma_scale : float
        Spread of the refinement's initial swarm, as a share of the tracker's Σ.
    """

    frames: int = 12
    height_min: float = 1.45
    height_max: float = 2.05
    height_step: float = 0.025
    limb_factors: tuple[float, ...] = (0.92, 0.96, 1.0, 1.04, 1.08)
    rounds: int = 2
    particles: int = 60
    iterations: int = 6
    sigma_scale: float = 0.5


def body_from(height: float, factors: dict[str, float], sex: str = "male",
              mass: float | None = None) -> tuple[BodyShape, dict[str, float]]:
    """The body of stature ``height`` with limb lengths scaled by ``factors``; also the
    shape overrides [m] that rebuild it with :func:`shape_from_height`."""
    base = shape_from_height(height, mass, sex)
    over = {k: float(base.lengths[k] * f) for k, f in factors.items() if f != 1.0}
    return shape_from_height(height, mass, sex, over), over


def estimate_body(capture: Any, frames: Sequence[int], poses: FloatArray,
                  fitness_rows: Sequence[dict[str, float]] | None = None,
                  cue_config: Any = None, fitness_config: Any = None,
                  sigma: FloatArray | None = None, seed: int = 0, sex: str = "male",
                  mass: float | None = None, cfg: BodySizeConfig | None = None,
                  progress: Callable[[int, int], None] | None = None,
                  ) -> tuple[BodyShape, dict[str, Any]]:
    """Stature and limb lengths that fit the tracked frames best (see the module docstring).

    Parameters
    ----------
    capture : Capture
        At the tracker's working resolution, with the background the pass used.
    frames, poses : tracked frames ``(T,)`` and poses ``(T, 26)`` [m, rad]
    fitness_rows : sequence of dict, optional
        The pass's per-frame rows (``fitness_final``): the sample avoids the worst frames.
    sigma : ndarray (26,), optional
        The tracker's Σ at this frame rate (default: :class:`~swarmcap.optim.SigmaConfig`).

    Returns
    -------
    shape : BodyShape
    report : dict
        ``height_m``, ``overrides`` (limb lengths [m]), ``factors``, ``score`` (mean fitness
        of the sample), ``frames`` (the sample), ``height_scores`` (stature → score).
    """
    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.fitness import FitnessConfig, FitnessEngine
    from swarmcap.optim import SigmaConfig, glpso_frame

    cfg = cfg or BodySizeConfig()
    fcfg = fitness_config or FitnessConfig()
    sig = (np.asarray(sigma, np.float64) if sigma is not None
           else SigmaConfig().vector(float(capture.info.fps))) * cfg.sigma_scale
    ok = [k for k in range(len(frames)) if np.all(np.isfinite(poses[k]))]
    if not ok:
        raise ValueError("estimate_body: no tracked frame")
    cand = sorted({ok[int(round(v))] for v in np.linspace(0, len(ok) - 1,
                                                         min(len(ok), 3 * cfg.frames))})
    if fitness_rows is not None and len(fitness_rows) == len(frames):
        fit = np.array([float(fitness_rows[k].get("fitness_final", 0.0)) for k in cand])
        keep = np.argsort(-fit)[: cfg.frames]
        sample = sorted(cand[i] for i in keep)
    else:
        sample = cand[:: max(1, len(cand) // cfg.frames)][: cfg.frames]
    ext = CueExtractor.from_capture(capture, cue_config or CueConfig())
    cues = []
    for k in sample:
        cues.append(ext(int(frames[k]), ext.read_images(capture, int(frames[k])), poses[k]))
    b = (cfg.particles, cfg.particles // 2, cfg.particles // 2)
    n_scores = 0
    total_scores = (int(round((cfg.height_max - cfg.height_min) / cfg.height_step)) + 1
                    + cfg.rounds * len(LIMBS) * len(cfg.limb_factors))

    def score(shape: BodyShape) -> float:
        nonlocal n_scores
        engine = FitnessEngine(capture.rig, shape, fcfg)
        total = 0.0
        for j, (k, cu) in enumerate(zip(sample, cues, strict=True)):
            engine.set_frame(cu)

            def obj(p: FloatArray, mode: str) -> FloatArray:
                return np.asarray(engine.evaluate(p, mode), np.float64)

            rng = np.random.default_rng([int(seed), 77, j])
            _, info = glpso_frame(obj, poses[k], None, b, cfg.iterations, sig, rng)
            total += float(info["fitness"]["final"])
        n_scores += 1
        if progress is not None:
            progress(n_scores, total_scores)
        return total / len(sample)

    heights = np.round(np.arange(cfg.height_min, cfg.height_max + 1e-9, cfg.height_step), 4)
    h_scores = {float(h): score(body_from(float(h), {}, sex, mass)[0]) for h in heights}
    height = max(h_scores, key=lambda h: h_scores[h])
    factors = dict.fromkeys(LIMBS, 1.0)
    best = h_scores[height]
    for _ in range(cfg.rounds):
        for limb in LIMBS:
            here = factors[limb]
            for f in cfg.limb_factors:
                trial = dict(factors)
                trial[limb] = round(here * f, 4)
                if trial[limb] == here:
                    continue
                s = score(body_from(height, trial, sex, mass)[0])
                if s > best:
                    best, factors = s, trial
    shape, over = body_from(height, factors, sex, mass)
    return shape, {"height_m": float(height), "overrides": over, "factors": factors,
                   "score": float(best), "frames": [int(frames[k]) for k in sample],
                   "height_scores": {f"{h:.3f}": v for h, v in h_scores.items()}}


def _occupied(rig: Any, cues: Any, pts: FloatArray) -> NDArray[np.bool_]:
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


def stature_from_silhouettes(capture: Any, frames: Sequence[int], poses: FloatArray,
                             shape: BodyShape, cues: Sequence[Any],
                             ) -> tuple[float | None, dict[str, Any]]:
    """The subject's stature measured on the visual hull of tracked frames.

    In each frame the top of the head is the highest point, near the tracked head, that
    projects into every valid silhouette (cameras at head height and above bound it within a
    centimetre or so).  Its height above the tracked pelvis origin (the hip joints' midpoint:
    the pelvis and trunk are the parts the silhouettes place best), over the model's own
    head-top height above the pelvis at that pose, times the model's stature, is that frame's
    stature: a model too tall pokes its head out of the silhouettes, one too short stays below
    their top.  Only the head and trunk are measured; the legs follow at de Leva's proportions.
    The feet do not enter: cameras that look down on them do not bound the soles, and people
    stand on treadmills and force plates above the calibration's floor.  Frames where a hand
    is above the head are left out; the median over the rest is returned (None when fewer than
    3 frames qualify).

    Returns
    -------
    stature : float or None
        [m].
    report : dict
        ``per_frame`` (frame → stature [m]), ``frames_used``.
    """
    from swarmcap.body import SEG, cuboid_corners

    P = np.asarray(poses, np.float64)
    C = cuboid_corners(P, shape)  # (T, 11, 8, 3)
    tops = C[:, SEG["head"], 4:8].mean(axis=1)                  # head cuboid's top face
    hands = C[:, [SEG["forearm_l"], SEG["forearm_r"]]][..., 2].max(axis=(1, 2))  # (T,)
    pelvis_z = P[:, 2]
    per: dict[int, float] = {}
    for k, cu in enumerate(cues):
        top = tops[k]
        if hands[k] > top[2] - 0.05:
            continue
        g = _grid(top, 0.18, top[2] - 0.25, top[2] + 0.30, 0.012, 0.005)
        occ = _occupied(capture.rig, cu, g)
        if not occ.any():
            continue
        z_top = float(g[occ, 2].max())
        model_h = float(top[2] - pelvis_z[k])
        if model_h > 0.3:
            per[int(frames[k])] = float(shape.height * (z_top - pelvis_z[k]) / model_h)
    report: dict[str, Any] = {"per_frame": per, "frames_used": len(per)}
    if len(per) < 3:
        return None, report
    return float(np.median(list(per.values()))), report


def floor_from_feet(capture: Any, frames: Sequence[int], poses: FloatArray, shape: BodyShape,
                    cues: Sequence[Any], static_m: float = 0.03,
                    ) -> tuple[float | None, dict[str, Any]]:
    """Height [m] of the floor under the standing foot, from where the foot's silhouette ends.

    For each sampled frame, the standing foot is the one whose shin reaches lowest and moves
    least (its sole moved less than ``static_m`` since the previous sample).  In every valid
    camera, the lowest foreground pixel near that foot is where the sole meets the floor on
    the camera's side of the foot; its ray, taken at the depth of the tracked ankle, gives a
    floor height.  The median over cameras and frames is returned (None with fewer than 5
    measures).  The near edge of the foot is a few centimetres in front of the ankle, so for
    cameras looking down the value errs low by about that distance times the tangent of the
    viewing angle; the estimate is corrected for it with the foot's half-breadth (4 cm).

    Returns
    -------
    floor : float or None
    report : dict
        ``measures`` (count), ``per_camera`` (median per camera), ``spread`` (IQR [m]).
    """
    from swarmcap.body import SEG, cuboid_corners

    C = cuboid_corners(np.asarray(poses, np.float64), shape)
    sole_pts = [C[:, SEG[s], :4].mean(axis=1) for s in ("shin_l", "shin_r")]  # (T, 3) bottoms
    vals: list[float] = []
    per_cam: dict[str, list[float]] = {}
    prev: FloatArray | None = None
    for k, cu in enumerate(cues):
        feet = np.stack([sole_pts[0][k], sole_pts[1][k]])
        moved = (np.linalg.norm(feet - prev, axis=1) if prev is not None
                 else np.zeros(2))
        prev = feet
        f = int(np.argmin(feet[:, 2]))
        if moved[f] > static_m:
            continue
        ankle = feet[f]
        for c in np.flatnonzero(np.asarray(cu.valid)):
            cam = capture.rig[int(c)]
            box = np.array([[ankle[0] + a, ankle[1] + b, z] for a in (-0.2, 0.2)
                            for b in (-0.2, 0.2) for z in (ankle[2] - 0.25, ankle[2] + 0.12)])
            uv = cam.project(box)
            if not np.isfinite(uv).all():
                continue
            w, h = cam.size
            x0, y0 = (int(max(0, np.floor(v))) for v in uv.min(axis=0))
            x1, y1 = (int(min(m - 1, np.ceil(v))) for v, m in zip(uv.max(axis=0), (w, h),
                                                                    strict=True))
            if x1 <= x0 or y1 <= y0:
                continue
            fg = np.asarray(cu.fg[int(c)])[y0:y1 + 1, x0:x1 + 1]
            ys, xs = np.nonzero(fg)
            if ys.size < 20:
                continue
            i = int(np.argmax(ys))
            ray = cam.rays(np.array([[xs[i] + x0, ys[i] + y0]], np.float64))[0]
            o = cam.center
            horiz = np.array([ray[0], ray[1], 0.0])
            nh = float(np.linalg.norm(horiz))
            if nh < 1e-6 or ray[2] >= 0:
                continue
            horiz /= nh
            # the plane through the ankle facing the camera; then half a foot towards it
            s = float(np.dot(ankle - o, horiz) - 0.04) / float(np.dot(ray, horiz))
            z = float(o[2] + s * ray[2])
            vals.append(z)
            per_cam.setdefault(cam.name, []).append(z)
    if len(vals) < 5:
        return None, {"measures": len(vals)}
    q1, q3 = np.percentile(vals, [25, 75])
    return float(np.median(vals)), {"measures": len(vals), "spread": float(q3 - q1),
                                    "per_camera": {k: float(np.median(v))
                                                   for k, v in per_cam.items()}}


HEIGHT_GRID = (1.50, 1.55, 1.60, 1.65, 1.70, 1.75, 1.80, 1.85, 1.90, 1.95)
"""Statures [m] :func:`stature_by_tracking` tries."""


def stature_by_tracking(capture: Any, config: Any, out_dir: Any, frames: int = 12,
                        heights: Sequence[float] = HEIGHT_GRID, cue_config: Any = None,
                        fitness_config: Any = None, progress: bool = False,
                        ) -> tuple[float, dict[str, Any]]:
    """The stature whose body the tracker fits best over the first ``frames`` frames.

    For every candidate stature the body is built at de Leva's proportions, and the frames
    are tracked from scratch with it (automatic initial pose, the run's tracker settings, one
    pass on the capture's plates); the stature is the peak of a parabola fitted to the mean
    fitness of the candidates within 10 cm of the best one (one short track per candidate is
    noisy).  Re-tracking matters: refining poses tracked with one body
    favours that body (the poses have adapted to it), while a fresh track lets every body find
    its own poses.  Runs are kept in ``out_dir/<height>/``.

    Returns
    -------
    height : float
        [m].
    report : dict
        ``scores`` (stature → mean fitness), ``frames``.
    """
    from dataclasses import replace
    from pathlib import Path

    from swarmcap.cues.rebuild import PlateCapture
    from swarmcap.track.loop import track

    out = Path(out_dir)
    start = int(config.start)
    stop = min(int(capture.n_frames), start + int(frames))
    cfg = replace(config, start=start, stop=stop, overlay_every=0, overlay_videos=False,
                  background_passes=1, save_masks=False, work_scale=1.0)
    scores: dict[float, float] = {}
    info = capture.info

    def score(h: float) -> float:
        h = round(float(h), 4)
        if h in scores:
            return scores[h]
        shape = shape_from_height(h, info.mass, info.sex)
        run = out / f"{h:.3f}"
        res = track(PlateCapture(capture, None, shape), cfg, run, progress=progress,
                    resume=(run / "checkpoint.npz").exists(), force=run.exists(),
                    cue_config=cue_config, fitness_config=fitness_config,
                    label=f"stature {h:.3f} m")
        f = [r.get("fitness_final", np.nan) for r in res.fitness_rows]
        scores[h] = float(np.nanmean(f)) if f else -np.inf
        return scores[h]

    for h in heights:
        score(h)
    best = max(scores, key=lambda h: scores[h])
    # a short track with one random start per stature is noisy: the peak of a parabola
    # fitted to the scores within 10 cm of the best stature, when it opens downwards
    near = sorted(h for h in scores if abs(h - best) <= 0.1 + 1e-9 and np.isfinite(scores[h]))
    chosen = best
    if len(near) >= 3:
        a, b, _ = np.polyfit(near, [scores[h] for h in near], 2)
        if a < 0:
            chosen = float(np.clip(-b / (2 * a), near[0], near[-1]))
    chosen = round(chosen, 3)
    return chosen, {"scores": {f"{h:.3f}": v for h, v in sorted(scores.items())},
                    "best_tried": float(best), "frames": [start, stop],
                    "choice": "peak of a parabola through the scores within 10 cm of the best"}
