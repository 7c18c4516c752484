"""The automatic initial pose searches the arms over their whole range (a static T-pose trial
held its arms out while the heading search left them at the side), on a stream of its own."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.body import DOF, shape_from_height, virtual_markers, zero_pose
from swarmcap.fitness import FitnessConfig, FitnessEngine
from swarmcap.track.init import ARM_DOFS, arm_postures, search_arms, side_stream
from synthetic_cues import demo_rig, model_cues

SHAPE = shape_from_height(1.75)


def _standing(abduction_deg: float) -> np.ndarray:
    q = zero_pose(SHAPE.standing_pelvis_height())
    q[DOF["pelvis_yaw"]] = np.deg2rad(30.0)
    for side in ("l", "r"):
        q[DOF[f"shoulder_{side}_abduction"]] = np.deg2rad(abduction_deg)
    return q


def _engine(truth: np.ndarray) -> FitnessEngine:
    rig = demo_rig((480, 270))
    eng = FitnessEngine(rig, SHAPE, FitnessConfig())
    eng.set_frame(model_cues(truth, rig, SHAPE))
    return eng


def _marker_error_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(1e3 * np.linalg.norm(virtual_markers(a[None], SHAPE)
                                      - virtual_markers(b[None], SHAPE), axis=-1).mean())


def test_side_stream_leaves_the_generator_as_it_was() -> None:
    rng, twin = np.random.default_rng(3), np.random.default_rng(3)
    a = side_stream(rng, "arms").random(5)
    np.testing.assert_array_equal(a, side_stream(rng, "arms").random(5))  # deterministic
    assert not np.allclose(a, side_stream(rng, "legs").random(5))  # the key matters
    assert not np.allclose(a, np.random.default_rng(3).random(5))  # not rng's own stream
    np.testing.assert_array_equal(rng.random(4), twin.random(4))  # rng did not move
    rng.random()
    assert not np.allclose(a, side_stream(rng, "arms").random(5))  # follows rng's state


def test_arm_postures_move_one_arm_only() -> None:
    q = _standing(0.0)
    left = arm_postures(q, ARM_DOFS[:4])
    others = np.setdiff1d(np.arange(q.size), ARM_DOFS[:4])
    assert left.shape[1] == q.size and len(left) >= 5
    np.testing.assert_array_equal(left[:, others], np.repeat(q[None, others], len(left), 0))


def test_arms_held_out_are_found_from_arms_at_the_side() -> None:
    truth = _standing(90.0)
    start = _standing(0.0)
    eng = _engine(truth)
    f0 = float(eng.evaluate(start[None])[0])
    pose, f, rep = search_arms(eng.evaluate, start, f0, np.random.default_rng(1),
                               particles=120, iterations=10)
    assert rep["adopted"]
    assert f == pytest.approx(float(eng.evaluate(pose[None])[0]))
    assert f > f0
    assert _marker_error_mm(start, truth) > 100.0
    assert _marker_error_mm(pose, truth) < 30.0, rep


def test_arms_at_the_side_are_kept_when_nothing_fits_clearly_better() -> None:
    truth = _standing(0.0)
    eng = _engine(truth)
    f0 = float(eng.evaluate(truth[None])[0])
    pose, f, rep = search_arms(eng.evaluate, truth, f0, np.random.default_rng(1),
                               particles=120, iterations=10)
    assert not rep["adopted"]
    np.testing.assert_array_equal(pose, truth)
    assert f == f0
