"""Pose priors of the fitness (swarmcap.fitness.priors): floor and neutral pulls."""

from __future__ import annotations

import numpy as np

from swarmcap.body import DOF, LOWER, SEG, UPPER, shape_from_height, zero_pose
from swarmcap.body.kinematics import cuboid_corners
from swarmcap.fitness import FitnessConfig, FitnessEngine, fitness_reference
from swarmcap.fitness.priors import floor_penalty, lowest_foot_z, neutral_penalty, pose_penalty
from synthetic_cues import demo_rig, model_cues

SHAPE = shape_from_height(1.75)


def test_lowest_foot_z_is_the_lowest_shin_corner():
    rng = np.random.default_rng(0)
    q = np.tile(zero_pose(1.75), (20, 1))
    q[:, 2] += rng.uniform(-0.1, 0.1, 20)
    q[:, DOF["knee_l_flexion"]] = rng.uniform(0, 1.2, 20)
    c = cuboid_corners(q, SHAPE)[:, [SEG["shin_l"], SEG["shin_r"]]][..., 2]    # (P, 2, 8)
    assert np.allclose(lowest_foot_z(q, SHAPE), c.reshape(20, -1).min(axis=1), atol=1e-12)


def test_floor_penalty_only_below_the_tolerance_and_linear():
    q0 = zero_pose(1.75)
    z0 = float(lowest_foot_z(q0[None], SHAPE)[0])
    tol, w = 0.01, 3.0
    q = np.tile(q0, (4, 1))
    q[:, 2] += -z0 + np.array([0.2, 0.0, -0.03, -0.06])      # lifted, on the floor, below
    pen = floor_penalty(q, SHAPE, w, tol)
    assert pen[0] == 0.0 and pen[1] == 0.0
    assert np.isclose(pen[2], w * 0.02) and np.isclose(pen[3], w * 0.05)
    assert floor_penalty(q, SHAPE, 0.0, tol).sum() == 0.0
    q[1, 5] = np.nan
    assert floor_penalty(q, SHAPE, w, tol)[1] == 0.0


def test_neutral_penalty_is_quadratic_in_the_named_dofs():
    q = np.tile(zero_pose(1.75), (3, 1))
    q[1, DOF["hip_l_rotation"]] = np.deg2rad(25.0)
    q[2, DOF["hip_l_rotation"]] = np.deg2rad(50.0)
    q[2, DOF["knee_l_flexion"]] = 1.0                          # not a neutral DOF
    pen = neutral_penalty(q, ("hip_l_rotation",), np.deg2rad(25.0), 0.01)
    assert np.allclose(pen, [0.0, 0.01, 0.04])


def test_engine_applies_the_same_prior_as_the_reference():
    rng = np.random.default_rng(5)
    rig = demo_rig((160, 90))
    cfg = FitnessConfig()
    q0 = zero_pose(1.75)
    q0[2] -= lowest_foot_z(q0[None], SHAPE)[0]                 # standing on the floor
    cues = model_cues(q0, rig, SHAPE, rng, flip=0.02)
    q = np.tile(q0, (8, 1))
    q[:, 2] += rng.uniform(-0.12, 0.05, 8)                     # some through the floor
    for d in cfg.neutral_dofs:
        q[:, DOF[d]] += rng.uniform(-0.5, 0.5, 8)
    q = np.clip(q, LOWER, UPPER)
    assert np.all((q > LOWER - 1e-12) & (q < UPPER + 1e-12))
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    ref = fitness_reference(q, rig, SHAPE, cues, cfg)
    assert np.allclose(eng.evaluate(q), ref, atol=1e-9)
    bare = FitnessConfig(floor_weight=0.0, neutral_weight=0.0)
    eng2 = FitnessEngine(rig, SHAPE, bare)
    eng2.set_frame(cues)
    assert np.allclose(eng2.evaluate(q) - eng.evaluate(q), pose_penalty(q, SHAPE, cfg),
                       atol=1e-9)
    assert pose_penalty(q, SHAPE, cfg).max() > 0.05
