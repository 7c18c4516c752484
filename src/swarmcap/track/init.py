"""Automatic initial pose for the first frame (beyond the paper, which assumes it is given).

1. Pelvis position from the silhouettes' visual hull: world points on a grid over the capture
   volume that project into the foreground of every valid view; the pelvis goes to the hull's
   median x, y at standing height.
2. Heading search: for 12 headings (30° apart) a short PSO over the torso/head DOF and the
   legs, started from a neutral standing pose at that heading; the best ``keep`` headings
   survive, each with its opposite (front and back look alike in silhouettes) — or, when
   the person walks (hull centres of a frame 0.25 s later), the best headings facing the
   direction of travel.
3. The survivors are refined with several GLPSO steps each; the fittest is the initial pose.
4. The arms anywhere (:func:`search_arms`): stages 2-3 start the arms hanging and move them
   by a few tens of degrees, so arms held out (a static T-pose, a raised arm) would stay at the
   side; a PSO over the arms' whole range, refined, replaces them when the result is clearly
   fitter (``ARM_MARGIN``).  It draws from a stream of its own, so when it changes nothing
   the tracker's random path is what it was without it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import DOF, LOWER, N_DOF, UPPER, BodyShape, zero_pose
from swarmcap.camera import Rig
from swarmcap.errors import InputError
from swarmcap.optim import PSO, SigmaConfig, glpso_frame, paper_budgets
from swarmcap.optim.pso import Objective

if TYPE_CHECKING:
    from swarmcap.cues import CueExtractor
    from swarmcap.fitness import FitnessEngine
    from swarmcap.fitness.config import FrameCuesLike
    from swarmcap.track.protocols import TrackCapture

FloatArray = NDArray[np.float64]


def visual_hull_centre(rig: Rig, cues: FrameCuesLike, extent: float = 6.0, step: float = 0.08,
                       min_views: int | None = None) -> tuple[FloatArray, int]:
    """Median (x, y) [m] of grid points at 0.6-1.4 m height inside every valid silhouette.

    Returns the centre (2,) and the number of hull points; raises InputError when there is
    no hull (nobody in view).
    """
    xs = np.arange(-extent, extent + 1e-9, step)
    zs = np.array([0.6, 0.9, 1.2, 1.4])
    X, Y, Z = np.meshgrid(xs, xs, zs, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    valid = np.flatnonzero(np.asarray(cues.valid))
    if valid.size == 0:
        raise InputError("automatic initial pose: no camera has a usable foreground")
    need = valid.size if min_views is None else min_views
    votes = np.zeros(pts.shape[0], np.int64)
    for c in valid:
        cam = rig[int(c)]
        uv = cam.project(pts)
        w, h = cam.size
        ok = np.asarray(np.isfinite(uv).all(axis=1) & (np.abs(uv) < 1e6).all(axis=1), bool)
        uv = np.where(ok[:, None], uv, -1.0)
        u = np.round(uv[:, 0]).astype(np.int64)
        v = np.round(uv[:, 1]).astype(np.int64)
        ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
        fg = np.asarray(cues.fg[c])
        inside = np.zeros(pts.shape[0], bool)
        inside[ok] = fg[v[ok], u[ok]]
        votes += inside
    hull = pts[votes >= need]
    if hull.shape[0] == 0:
        raise InputError("automatic initial pose: the silhouettes do not intersect (nobody "
                         "in view of every camera?); give initial_pose.toml")
    return np.median(hull[:, :2], axis=0), int(hull.shape[0])


def walking_direction(rig: Rig, cues_a: FrameCuesLike, cues_b: FrameCuesLike, dt: float,
                      min_speed: float = 0.4) -> float | None:
    """Direction of travel [rad, world x → y] between two frames ``dt`` s apart, from the
    visual hull centres; None when slower than ``min_speed`` m/s (standing, turning on the
    spot) or when either frame has no hull."""
    if not dt > 0:
        return None
    try:
        ca, _ = visual_hull_centre(rig, cues_a)
        cb, _ = visual_hull_centre(rig, cues_b)
    except InputError:
        return None
    d = cb - ca
    if float(np.hypot(d[0], d[1])) / dt < min_speed:
        return None
    return float(np.arctan2(d[1], d[0]))


def find_initial_pose(objective: Objective, rig: Rig, shape: BodyShape, cues: FrameCuesLike,
                      rng: np.random.Generator, headings: int = 12, keep: int = 2,
                      particles: int = 300, iterations: int = 20,
                      refine_steps: int = 4, walk_direction: float | None = None,
                      arm_search: bool = True,
                      ) -> tuple[FloatArray, dict[str, Any]]:
    """Initial pose (26,) for a frame whose cues are loaded in the objective's engine.

    Parameters
    ----------
    objective : callable
        ``objective(poses (P, 26), mode) -> (P,)``, already set to this frame.
    rig, shape, cues
        The capture's rig, body shape and this frame's FrameCues.
    rng : numpy.random.Generator
    walk_direction : float, optional
        Direction of travel [rad] (:func:`walking_direction`): when given, only headings
        facing within 90° of it are refined (people walk forwards; a silhouette alone looks
        much the same from the front and from the back).
    arm_search : bool
        Finish with :func:`search_arms` (the arms over their whole range).

    Returns
    -------
    pose : ndarray, shape (26,)
    info : dict
        ``fitness``, ``hull_points``, ``heading_scores`` (rad → fitness), ``arms``
        (:func:`search_arms`' report, when run).
    """
    centre, n_hull = visual_hull_centre(rig, cues)
    base = zero_pose(shape.standing_pelvis_height())
    base[DOF["pelvis_tx"]], base[DOF["pelvis_ty"]] = centre
    sigma = SigmaConfig().vector(24.0)
    free = np.zeros(N_DOF, bool)
    for name in ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_yaw", "hip_l_flexion",
                 "hip_r_flexion", "knee_l_flexion", "knee_r_flexion", "shoulder_l_flexion",
                 "shoulder_r_flexion", "torso_flexion"):
        free[DOF[name]] = True
    spread = np.zeros(N_DOF)
    spread[[DOF["pelvis_tx"], DOF["pelvis_ty"]]] = 0.15
    spread[DOF["pelvis_tz"]] = 0.05
    spread[DOF["pelvis_yaw"]] = np.deg2rad(15)
    for n in ("hip_l_flexion", "hip_r_flexion", "shoulder_l_flexion", "shoulder_r_flexion"):
        spread[DOF[n]] = np.deg2rad(20)
    for n in ("knee_l_flexion", "knee_r_flexion"):
        spread[DOF[n]] = np.deg2rad(20)
    spread[DOF["torso_flexion"]] = np.deg2rad(5)
    lo, hi = np.array(LOWER), np.array(UPPER)
    scores: list[tuple[float, FloatArray, float]] = []
    n_coarse = max(20, particles // 5)
    for k in range(headings):
        yaw = -np.pi + 2 * np.pi * k / headings
        x = base.copy()
        x[DOF["pelvis_yaw"]] = yaw
        x0 = np.clip(x + rng.standard_normal((n_coarse, N_DOF)) * spread, lo, hi)
        x0[0] = np.clip(x, lo, hi)
        pso = PSO(x0, lo, hi, mask=free, rng=rng)
        pso.run(objective, max(5, iterations // 2))
        scores.append((float(pso.best_f), pso.best_x, float(yaw)))
    # a silhouette looks much the same from the front and from the back: a walking person
    # faces the direction of travel; otherwise the best headings and, for each, the opposite
    # one are refined and the finer terms (skin of face and hands, the legs' bend) decide
    order = sorted(range(headings), key=lambda i: -scores[i][0])
    picked: list[int] = []
    if walk_direction is not None:
        picked = [i for i in order
                  if np.cos(scores[i][1][DOF["pelvis_yaw"]] - walk_direction) > 0.0][:2 * keep]
    if not picked:
        for i in order[:keep]:
            for j in (i, (i + headings // 2) % headings):
                if j not in picked:
                    picked.append(j)
    budgets = paper_budgets(particles)
    refined = [fittest_of_steps(objective, x, -np.inf, refine_steps, budgets, iterations,
                                sigma, rng) for _, x, _ in (scores[i] for i in picked)]
    refined.sort(key=lambda r: -r[0])
    best_f, best_x = refined[0]
    feet = foot_support(rig, shape, cues, best_x)
    flipped = False
    if walk_direction is None:
        # the feet point forwards: between a pose and one facing the other way that fits the
        # silhouettes about as well, the one whose feet lie on the foreground wins
        for f, x in refined[1:]:
            turn = abs(np.angle(np.exp(1j * (x[DOF["pelvis_yaw"]] - best_x[DOF["pelvis_yaw"]]))))
            if turn < np.deg2rad(120) or f < best_f - FLIP_MARGIN * abs(best_f):
                continue
            other = foot_support(rig, shape, cues, x)
            if other > feet + FOOT_GAIN:
                best_f, best_x, feet, flipped = f, x, other, True
            break
    out: dict[str, Any] = {"hull_points": n_hull, "walk_direction": walk_direction,
                           "heading_scores": {f"{s[2]:.3f}": s[0] for s in scores},
                           "foot_support": feet, "flipped_by_feet": flipped}
    if arm_search:
        best_x, best_f, out["arms"] = search_arms(objective, best_x, best_f,
                                                  side_stream(rng, "arms"), particles,
                                                  iterations, sigma)
    out["fitness"] = best_f
    return best_x, out


ARM_DOFS = tuple(DOF[f"{j}_{side}_{d}"] for side in ("l", "r")
                 for j, d in (("shoulder", "flexion"), ("shoulder", "abduction"),
                              ("shoulder", "rotation"), ("elbow", "flexion")))
"""The arms' eight DOF (shoulder flexion, abduction, rotation and elbow of each side)."""
ARM_MARGIN = 0.02
"""Share of the fitness by which the arms found anywhere must beat the arms at the side: the
search spends more evaluations than the refinement it competes with, and should win on a
different pose, not on the extra effort."""


def side_stream(rng: np.random.Generator, key: str) -> np.random.Generator:
    """A generator derived from ``rng``'s state and ``key`` without drawing from ``rng``.

    Same state and key give the same stream; ``rng`` goes on as if this had not been called,
    so an optional step that changes nothing leaves every later draw as it was.
    """
    words: list[int] = []
    stack: list[Any] = [rng.bit_generator.state]
    while stack:  # the state's numbers, dict keys in sorted order, depth first
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v[k] for k in sorted(v, reverse=True))
        elif isinstance(v, (int, np.integer)):
            words.append(int(v) % (1 << 128))
        elif isinstance(v, np.ndarray):
            words.extend(int(x) for x in v.ravel())
    words.extend(key.encode())
    return np.random.default_rng(np.random.SeedSequence(words))


def arm_postures(pose: FloatArray, side: tuple[int, ...]) -> FloatArray:
    """Poses (K, 26): ``pose`` with one arm (``side``: its four ``ARM_DOFS``) straight and
    held sideways at 45°, 90° and 135°, forwards at 90°, and overhead: the held postures of
    static trials and exercises, as starting particles of :func:`search_arms`."""
    flex, abd, rot, elbow = side
    out = []
    for f, a in ((0, 45), (0, 90), (0, 135), (90, 0), (170, 0), (90, 90)):
        x = np.asarray(pose, np.float64).copy()
        x[flex], x[abd], x[rot], x[elbow] = np.deg2rad(f), np.deg2rad(a), 0.0, 0.0
        out.append(x)
    return np.array(out)


def search_arms(objective: Objective, pose: FloatArray, fitness: float,
                rng: np.random.Generator, particles: int = 300, iterations: int = 20,
                sigma: FloatArray | None = None, refine_steps: int = 2,
                margin: float = ARM_MARGIN) -> tuple[FloatArray, float, dict[str, Any]]:
    """The arms over their whole range, everything else as in ``pose``.

    One arm after the other, a PSO (half of ``particles``) over its four DOF (``ARM_DOFS``)
    whose particles start uniformly over the joint limits and at the held postures of
    :func:`arm_postures` (not at ``pose``: the arms at the side would draw the swarm back),
    then ``refine_steps`` GLPSO steps from the result (all DOF, to settle the trunk under the
    arms); the result replaces ``pose`` when its
    fitness exceeds ``fitness`` by ``margin · |fitness|``.

    Parameters
    ----------
    objective : callable
        ``objective(poses (P, 26), mode) -> (P,)``, set to the frame.
    pose : ndarray, shape (26,)
        The initial pose so far; ``fitness`` its score.
    rng : numpy.random.Generator
        The search's own stream (:func:`side_stream`).
    sigma : ndarray, shape (26,), optional
        Σ per DOF for the GLPSO steps (default: 24 fps).

    Returns
    -------
    pose : ndarray, shape (26,)
        ``pose`` or the one found.
    fitness : float
    report : dict
        ``fitness_found``, ``adopted``, the arm DOF found [deg].
    """
    lo, hi = np.array(LOWER), np.array(UPPER)
    n = max(20, int(particles) // 2)
    best_x = np.asarray(pose, np.float64).copy()
    for side in (ARM_DOFS[:4], ARM_DOFS[4:]):  # one arm at a time: four DOF each
        dofs = list(side)
        free = np.zeros(N_DOF, bool)
        free[dofs] = True
        x0 = np.repeat(best_x[None], n, axis=0)
        x0[:, dofs] = lo[dofs] + rng.random((n, len(dofs))) * (hi[dofs] - lo[dofs])
        seeds = arm_postures(best_x, side)
        x0[:len(seeds)] = seeds
        pso = PSO(np.clip(x0, lo, hi), lo, hi, mask=free, rng=rng)
        pso.run(objective, max(5, int(iterations)), mode="arms")  # "arms" scores as "full"
        best_x = pso.best_x
    sig = SigmaConfig().vector(24.0) if sigma is None else np.asarray(sigma, np.float64)
    best_f, best_x = fittest_of_steps(objective, best_x, float(pso.best_f), refine_steps,
                                      paper_budgets(int(particles)), int(iterations), sig, rng)
    adopted = bool(best_f > fitness + margin * abs(fitness))
    report = {"fitness_found": best_f, "adopted": adopted,
              "arms_deg": [round(float(np.rad2deg(best_x[i])), 1) for i in ARM_DOFS]}
    if adopted:
        return best_x, best_f, report
    return np.asarray(pose, np.float64), float(fitness), report


def fittest_of_steps(objective: Objective, x: FloatArray, fitness: float, steps: int,
                     budgets: tuple[int, int, int], iterations: int, sigma: FloatArray,
                     rng: np.random.Generator) -> tuple[float, FloatArray]:
    """``steps`` GLPSO steps from ``x`` (fitness ``fitness``, -inf when not scored); a step
    re-spreads its swarm around the last estimate and need not improve on it, so the fittest
    of ``x`` and all steps is returned as ``(fitness, pose)``."""
    best, prev = (float(fitness), x), x
    for _ in range(steps):
        prev, info = glpso_frame(objective, prev, None, budgets, iterations, sigma, rng)
        f = float(info["fitness"]["final"])
        if f > best[0]:
            best = (f, prev)
    return best


FLIP_MARGIN = 0.02
"""A pose facing the other way may be up to this share less fit and still win on its feet."""
FOOT_GAIN = 0.04
"""How much more of its feet must lie on the foreground for it to win."""


def foot_support(rig: Rig, shape: BodyShape, cues: FrameCuesLike, pose: FloatArray) -> float:
    """Share of the feet's projected pixels on the foreground, averaged over valid views.

    The cuboid body has no feet; a foot is modelled here only to tell front from back: a box
    from 5 cm behind the shin's bottom to a foot's length in front of it (along the shin's
    forward axis, levelled), 9 cm wide, from the sole to 7 cm above it.
    """
    import cv2

    from swarmcap.body import SEG, forward_kinematics

    T = forward_kinematics(np.asarray(pose, np.float64)[None], shape)[0]
    L = shape.lengths
    total, n = 0.0, 0
    for s in ("shin_l", "shin_r"):
        R, o = T[SEG[s], :3, :3], T[SEG[s], :3, 3]
        sole = o + R @ np.array([0.0, 0.0, -(L["shin"] + L["ankle_height"])])
        fwd = R[:, 0].copy()
        fwd[2] = 0.0
        if np.linalg.norm(fwd) < 1e-6:
            continue
        fwd /= np.linalg.norm(fwd)
        side = np.array([-fwd[1], fwd[0], 0.0])
        pts = np.array([sole + a * fwd + b * side + np.array([0.0, 0.0, c])
                        for a in (-0.05, 0.8 * L["foot"]) for b in (-0.045, 0.045)
                        for c in (0.0, 0.07)])
        for c in np.flatnonzero(np.asarray(cues.valid)):
            cam = rig[int(c)]
            uv = cam.project(pts)
            if not np.isfinite(uv).all():
                continue
            w, h = cam.size
            poly = np.zeros((h, w), np.uint8)
            hull = cv2.convexHull(np.round(uv).astype(np.int32))
            cv2.fillConvexPoly(poly, hull, 1)
            area = int(poly.sum())
            if area < 4:
                continue
            fg = np.asarray(cues.fg[int(c)])[:h, :w]
            total += float((fg & (poly > 0)).sum()) / area
            n += 1
    return total / n if n else 0.0


def initial_pose_from_capture(capture: TrackCapture, extractor: CueExtractor,
                              engine: FitnessEngine, objective: Objective,
                              start: int, stop: int, rng: np.random.Generator,
                              lookahead_s: float = 0.25) -> tuple[FloatArray, dict[str, Any]]:
    """:func:`find_initial_pose` for frame ``start`` of a capture, with the direction of
    travel from the frame ``lookahead_s`` later (when the range has it).

    ``engine`` gets frame ``start``'s cues (left set on return); ``objective`` scores with
    it.  Returns the pose (26,) and :func:`find_initial_pose`'s info dict.
    """
    cues0 = extractor(start, extractor.read_images(capture, start))
    walk = None
    k = max(1, int(round(lookahead_s * float(capture.info.fps))))
    if start + k < stop:
        cues1 = extractor(start + k, extractor.read_images(capture, start + k))
        walk = walking_direction(capture.rig, cues0, cues1, k / float(capture.info.fps))
    engine.set_frame(cues0)
    pose, info = find_initial_pose(objective, capture.rig, capture.shape, cues0, rng,
                                   walk_direction=walk)
    return pose, info
