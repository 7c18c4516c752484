"""Fitness landscape around a true pose (synthetic cues rasterised from the cuboid model).

This is an inverse crime (model and cues come from the same cuboids); the boundary jitter,
2 px shifts and 3 % pixel flips of the cues soften it.  A landscape test on the renderer's
synthetic captures (``swarmcap synth`` + ``swarmcap.cues``) belongs beside this one.

Perturbation of scale ``s``: every DOF independently ``+ u · s · (5 cm | 10°)`` with
``u ~ U(−1, 1)`` (random sign and magnitude up to the bound), then clipped to the joint limits.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.body import DOF, LOWER, UPPER, shape_from_height, zero_pose
from swarmcap.fitness import FitnessConfig, FitnessEngine
from synthetic_cues import demo_rig, model_cues

SHAPE = shape_from_height(1.75)
STEP = np.where(np.arange(26) < 3, 0.05, np.deg2rad(10.0))


def pose(kind: int) -> np.ndarray:
    q = zero_pose(SHAPE.standing_pelvis_height())
    if kind == 0:  # mid-stride
        q[DOF["pelvis_yaw"]] = 0.4
        q[DOF["hip_l_flexion"]] = 0.35
        q[DOF["hip_r_flexion"]] = -0.25
        q[DOF["knee_r_flexion"]] = 0.45
        q[DOF["shoulder_l_flexion"]] = -0.3
        q[DOF["shoulder_r_flexion"]] = 0.3
        q[DOF["elbow_r_flexion"]] = 0.5
    else:  # turned, off-centre, arms and a knee bent
        q[0:2] = (0.6, -0.4)
        q[DOF["pelvis_yaw"]] = 2.2
        q[DOF["torso_flexion"]] = 0.3
        q[DOF["shoulder_r_abduction"]] = 0.8
        q[DOF["elbow_l_flexion"]] = 1.2
        q[DOF["hip_r_flexion"]] = 0.5
        q[DOF["knee_r_flexion"]] = 0.9
    return q


def perturb(q: np.ndarray, scale: float, n: int, rng: np.random.Generator) -> np.ndarray:
    return np.clip(q + rng.uniform(-1.0, 1.0, (n, q.size)) * STEP * scale, LOWER, UPPER)


@pytest.mark.parametrize("kind", [0, 1])
@pytest.mark.parametrize("mode", ["full", "legs"])
def test_true_pose_beats_perturbations(kind: int, mode: str) -> None:
    rng = np.random.default_rng(100 + kind)
    rig = demo_rig((480, 270))
    q = pose(kind)
    eng = FitnessEngine(rig, SHAPE, FitnessConfig())
    eng.set_frame(model_cues(q, rig, SHAPE, rng, jitter=1, shift=2, flip=0.03))
    f_true = eng.evaluate(q, mode)[0]
    means = []
    for s in (0.25, 0.5, 1.0, 2.0, 4.0):
        f = eng.evaluate(perturb(q, s, 200, rng), mode)
        if s == 1.0:
            assert np.mean(f < f_true) >= 0.99
        means.append(float(np.mean(f)))
    assert all(a > b for a, b in zip(means, means[1:], strict=False)), means


def rendered_cues(q: np.ndarray, seed: int):  # type: ignore[no-untyped-def]
    """Cues extracted (swarmcap.cues) from a frame rendered by swarmcap.synth at pose q."""
    import swarmcap.cues as cues_mod
    import swarmcap.synth.background as background
    import swarmcap.synth.render as render
    import swarmcap.synth.rigs as rigs
    import swarmcap.synth.surface as surface
    rig = rigs.paper_rig((480, 270))
    rng = np.random.default_rng(seed)
    bgs = background.room_backgrounds(rig, rng)
    look = surface.Appearance(shirt=(60, 60, 170), trousers=(120, 80, 50), shoes=(30, 30, 30),
                              skin=(120, 160, 215), hair=(30, 40, 50), sleeve=0.5)
    frame = render.render_frame(rig, surface.build_surface(SHAPE, q, None, look), bgs,
                                render.RenderSettings(), rng)
    truth = [frame.parts[c, : cam.height, : cam.width] for c, cam in enumerate(rig)]
    skin = cues_mod.SkinModel.learn(frame.images, [t == 2 for t in truth],
                                    [(t == 1) | (t == 3) for t in truth])
    ext = cues_mod.CueExtractor([cues_mod.plate_model(b) for b in bgs], skin=skin, rig=rig,
                                shape=SHAPE)
    return rig, ext(0, frame.images)


@pytest.mark.parametrize("kind", [0, 1])
def test_true_pose_beats_perturbations_on_rendered_frame(kind: int) -> None:
    """Same landscape on a rendered frame (smooth body surface, shading, noise, shadows) with
    cues from the cue extractor: no inverse crime (skin model learned from the frame's truth).
    """
    q = pose(kind)
    rig, cues = rendered_cues(q, 3 + kind)
    assert cues.valid.all()
    eng = FitnessEngine(rig, SHAPE, FitnessConfig())
    eng.set_frame(cues)
    rng = np.random.default_rng(7)
    for mode in ("full", "legs"):
        f_true = eng.evaluate(q, mode)[0]
        means = []
        for s in (0.25, 0.5, 1.0, 2.0, 4.0):
            f = eng.evaluate(perturb(q, s, 200, rng), mode)
            if s == 1.0:
                assert np.mean(f < f_true) >= 0.99
            means.append(float(np.mean(f)))
        assert all(a > b for a, b in zip(means, means[1:], strict=False)), means
