"""Fast fitness engine against the slow full-mask reference: identical pixel counts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarmcap.body import DOF, LOWER, SEG, UPPER, shape_from_height, zero_pose
from swarmcap.body.kinematics import cuboid_corners
from swarmcap.body.shape import CUBOID_EDGES
from swarmcap.camera.model import Rig
from swarmcap.errors import InputError
from swarmcap.fitness import (
    FitnessConfig,
    FitnessEngine,
    fitness_reference,
    raw_counts_reference,
)
from swarmcap.fitness.reference import project_hulls, rasterise_hull
from synthetic_cues import demo_rig, look_at_camera, model_cues

SHAPE = shape_from_height(1.75)


def true_pose() -> np.ndarray:
    q = zero_pose(SHAPE.standing_pelvis_height())
    q[DOF["pelvis_yaw"]] = 0.3
    q[DOF["hip_l_flexion"]] = 0.3
    q[DOF["knee_r_flexion"]] = 0.4
    q[DOF["shoulder_l_abduction"]] = 0.4
    q[DOF["elbow_r_flexion"]] = 0.6
    return q


def random_poses(rng: np.random.Generator, n: int, spread: float = 1.5) -> np.ndarray:
    """Random in-bounds poses in front of the demo cameras, some partly off-image."""
    lo = np.maximum(LOWER, -1.2)
    hi = np.minimum(UPPER, 1.2)
    q = rng.uniform(lo, hi, size=(n, LOWER.size))
    q[:, 0:2] = rng.uniform(-spread, spread, size=(n, 2))
    q[:, 2] = rng.uniform(0.6, 1.3, size=n)
    q[:, 3] = rng.uniform(-np.pi, np.pi, size=n)
    return q


def n_cut_by_border(poses: np.ndarray, rig: Rig) -> int:
    """Number of (pose, camera) pairs where a visible cuboid's hull crosses the image border."""
    n = 0
    for q in poses:
        for c, row in enumerate(project_hulls(q, rig, SHAPE, 0.05)):
            w, h = rig[c].size
            n += any(hl is not None and (hl.min(axis=0) < 0).any() | (hl[:, 0].max() > w - 1)
                     | (hl[:, 1].max() > h - 1) for hl in row)
    return n


def mixed_rig() -> Rig:
    """Four cameras of different sizes (cues padded to the largest)."""
    base = demo_rig((480, 270))
    sizes = [(480, 270), (320, 180), (400, 300), (160, 90)]
    return Rig(tuple(c.with_size(s) for c, s in zip(base, sizes, strict=True)))


def assert_same_counts(eng: FitnessEngine, poses: np.ndarray, rig: Rig, cues: object,
                       cfg: FitnessConfig, mode: str = "full") -> None:
    fast = eng.raw_counts(poses, mode)
    ref = raw_counts_reference(poses, rig, SHAPE, cues, cfg, mode)  # type: ignore[arg-type]
    np.testing.assert_array_equal(fast.pixels, ref.pixels)
    np.testing.assert_array_equal(fast.samples, ref.samples)
    np.testing.assert_allclose(fast.edge_score, ref.edge_score, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(fast.cue_pixels, ref.cue_pixels)
    f = eng.evaluate(poses, mode)
    fr = fitness_reference(poses, rig, SHAPE, cues, cfg, mode)  # type: ignore[arg-type]
    np.testing.assert_allclose(f, fr, rtol=0, atol=1e-9)


@pytest.mark.parametrize("mode", ["full", "legs"])
def test_fast_equals_reference_480x270(mode: str) -> None:
    rng = np.random.default_rng(10)
    rig = demo_rig((480, 270))
    cfg = FitnessConfig(part_weight=0.3)
    cues = model_cues(true_pose(), rig, SHAPE, rng, jitter=1, shift=2, flip=0.05)
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    poses = np.concatenate([true_pose()[None], random_poses(rng, 24, spread=2.0)])
    assert n_cut_by_border(poses, rig) >= 5
    assert_same_counts(eng, poses, rig, cues, cfg, mode)


def test_fast_equals_reference_mixed_sizes_and_small() -> None:
    rng = np.random.default_rng(11)
    rig = mixed_rig()
    cfg = FitnessConfig(edge_step=3.0, edge_trunc=6.0, part_weight=0.4,
                        skin_segments=("forearm_l", "forearm_r", "shin_l"))
    cues = model_cues(true_pose(), rig, SHAPE, rng, jitter=1, flip=0.05)
    assert cues.fg.shape == (4, 300, 480)
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    assert_same_counts(eng, random_poses(rng, 30), rig, cues, cfg)


def test_fast_equals_reference_960x540_few_poses() -> None:
    rng = np.random.default_rng(12)
    rig = demo_rig((960, 540))
    cfg = FitnessConfig()
    cues = model_cues(true_pose(), rig, SHAPE, rng, jitter=1, flip=0.02)
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    poses = np.concatenate([true_pose()[None], random_poses(rng, 3, spread=1.0)])
    assert_same_counts(eng, poses, rig, cues, cfg)


def test_threads_and_batch_size_do_not_change_results() -> None:
    rng = np.random.default_rng(13)
    rig = demo_rig((480, 270))
    cues = model_cues(true_pose(), rig, SHAPE, rng, jitter=1, flip=0.02)
    poses = random_poses(rng, 17)
    one = FitnessEngine(rig, SHAPE, threads=1)
    one.set_frame(cues)
    two = FitnessEngine(rig, SHAPE)
    two.set_frame(cues)
    f1 = one.evaluate(poses)
    np.testing.assert_array_equal(f1, two.evaluate(poses))
    np.testing.assert_array_equal(f1[5:6], two.evaluate(poses[5]))
    np.testing.assert_array_equal(f1, two.evaluate(poses))  # scratch left clean
    assert two.evaluate(np.zeros((0, 26))).shape == (0,)


def test_chunks_and_workers_do_not_change_results() -> None:
    """The kernel's workers take chunks of particles from an atomic counter: any chunk size
    and worker count gives the same scores, and every particle is scored once."""
    from swarmcap.fitness.kernel import Outputs, evaluate_swarm, fetch_add

    counter = np.zeros(1, dtype=np.int64)
    assert [fetch_add(counter, 3) for _ in range(3)] == [0, 3, 6] and counter[0] == 9
    rng = np.random.default_rng(21)
    rig = demo_rig((480, 270))
    eng = FitnessEngine(rig, SHAPE)
    eng.set_frame(model_cues(true_pose(), rig, SHAPE, rng, jitter=1, flip=0.02))
    poses = random_poses(rng, 23)
    want = eng.evaluate(poses)
    params = eng._params["full"]
    no = eng._no_counts
    for workers, chunk in [(1, 1), (2, 1), (2, 5), (2, 23), (2, 100), (1, 0), (2, 0)]:
        out = np.full(23, np.nan)
        evaluate_swarm(poses, eng._body, eng._cams, eng._frame, params, eng._get_scratch(),
                       eng._shared, Outputs(out, no[0], no[1], False), workers, chunk,
                       counter)
        np.testing.assert_array_equal(out, want, err_msg=f"{workers} workers, chunk {chunk}")
    np.testing.assert_array_equal(eng.evaluate(poses), want)  # scratch left clean


def test_evaluate_leaves_numba_thread_settings_as_found() -> None:
    import numba

    from swarmcap.threads import numba_threads

    rig = demo_rig((480, 270))
    eng = FitnessEngine(rig, SHAPE, threads=1)
    eng.set_frame(model_cues(true_pose(), rig, SHAPE, np.random.default_rng(2)))
    before = (numba.get_num_threads(), numba.get_parallel_chunksize())
    eng.evaluate(random_poses(np.random.default_rng(3), 5))
    assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == before
    with pytest.raises(ZeroDivisionError), numba_threads(1, chunksize=3):
        assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == (1, 3)
        _ = 1 / 0
    assert (numba.get_num_threads(), numba.get_parallel_chunksize()) == before


@pytest.mark.parametrize("mode,group", [("legs", "legs"), ("arms", "arms"), ("full", "torso")])
def test_swarm_sharing_cuboids_is_bit_identical(mode: str, group: str) -> None:
    """A local-stage swarm (only one DOF group moves) draws the shared cuboids once per
    call; fitness and counts equal those of the poses scored one by one, and the reference."""
    from swarmcap.body import GROUPS
    from swarmcap.body.kinematics import kinematic_tables
    from swarmcap.fitness.kernel import shared_segments

    rng = np.random.default_rng(14)
    rig = mixed_rig()
    cfg = FitnessConfig()
    cues = model_cues(true_pose(), rig, SHAPE, rng, jitter=1, shift=2, flip=0.05)
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    idx = GROUPS[group]
    poses = np.repeat(true_pose()[None], 13, axis=0)
    poses[1:, idx] += rng.normal(0.0, 0.3, size=(12, idx.size))
    poses = np.clip(poses, LOWER, UPPER)
    poses[4, 0] = np.nan  # an invalid pose does not spoil the sharing
    fixed = np.zeros(len(SEG), dtype=np.bool_)
    parents, seg_dof, _, _ = kinematic_tables()
    assert shared_segments(poses, LOWER, UPPER, parents, seg_dof, fixed) == 0
    moving = {"legs": {"thigh_l", "thigh_r", "shin_l", "shin_r"},
              "arms": {"upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r"},
              "torso": set(SEG)}[group]
    assert {s for s in SEG if not fixed[SEG[s]]} == moving
    batch = eng.evaluate(poses, mode)
    single = np.array([eng.evaluate(q, mode)[0] for q in poses])
    np.testing.assert_array_equal(batch, single)
    np.testing.assert_array_equal(eng.evaluate(poses, mode), batch)  # scratch left clean
    assert_same_counts(eng, poses, rig, cues, cfg, mode)


def test_invalid_poses_score_minus_inf() -> None:
    rng = np.random.default_rng(14)
    rig = demo_rig((160, 90))
    cues = model_cues(true_pose(), rig, SHAPE, rng)
    eng = FitnessEngine(rig, SHAPE)
    eng.set_frame(cues)
    q = np.repeat(true_pose()[None], 5, axis=0)
    q[1, 7] = np.nan
    q[2, DOF["knee_l_flexion"]] = UPPER[DOF["knee_l_flexion"]] + 1e-9
    q[3, 2] = np.inf
    f = eng.evaluate(q)
    assert np.isfinite(f[[0, 4]]).all() and np.all(f[1:4] == -np.inf)
    np.testing.assert_allclose(f, fitness_reference(q, rig, SHAPE, cues), rtol=0, atol=1e-12)
    assert np.all(eng.raw_counts(q).pixels[1:4] == 0)


def test_segments_behind_a_camera_are_not_visible() -> None:
    rng = np.random.default_rng(15)
    # camera 1 sits at the subject's shoulder looking down the body: some cuboids are behind
    q = true_pose()
    cam = look_at_camera("close", (0.0, 0.0, 1.3), (0.8, 0.0, 0.0), (320, 180))
    rig = Rig((cam, *demo_rig((320, 180)).cameras[1:]))
    cues = model_cues(q, rig, SHAPE, rng, flip=0.02)
    cfg = FitnessConfig(near=0.05)
    eng = FitnessEngine(rig, SHAPE, cfg)
    eng.set_frame(cues)
    poses = np.concatenate([q[None], q[None] + rng.normal(0, 0.05, (8, 26))])
    poses = np.clip(poses, LOWER, UPPER)
    corners = cuboid_corners(poses, SHAPE)
    depth = cam.to_camera(corners)[..., 2]
    assert np.any(np.all(depth > 0.05, axis=2)) and np.any(np.any(depth <= 0.05, axis=2))
    far = max(float(np.abs(h).max()) for p in poses for h in project_hulls(p, rig, SHAPE, 0.05)[0]
              if h is not None)
    assert far > 5000.0  # visible hulls reaching far outside the 320×180 image: clipping paths
    assert_same_counts(eng, poses, rig, cues, cfg)
    # a pose whose whole body is behind the camera scores nothing in it
    back = q.copy()
    back[0] = -2.0
    back[3] = 0.0
    alone = FitnessEngine(Rig((look_at_camera("c", (0.0, 0, 1.0), (3.0, 0, 1.0), (320, 180)),)),
                          SHAPE, cfg)
    alone.set_frame(dataclasses.replace(cues, fg=cues.fg[:1], parts=cues.parts[:1],
                                        edge_dist=cues.edge_dist[:1], sizes=cues.sizes[:1],
                                        valid=cues.valid[:1]))
    c = alone.raw_counts(back)
    assert c.pixels.sum() == 0 and c.samples.sum() == 0


def test_invalid_cameras_are_left_out_of_the_average() -> None:
    rng = np.random.default_rng(16)
    rig = demo_rig((160, 90))
    cues = model_cues(true_pose(), rig, SHAPE, rng, flip=0.02)
    poses = random_poses(rng, 6, spread=0.5)
    eng = FitnessEngine(rig, SHAPE)
    eng.set_frame(cues)
    per_cam = []
    for c in range(4):
        valid = np.zeros(4, dtype=bool)
        valid[c] = True
        eng.set_frame(dataclasses.replace(cues, valid=valid))
        per_cam.append(eng.evaluate(poses))
    cues2 = dataclasses.replace(cues, valid=np.array([True, False, True, False]))
    eng.set_frame(cues2)
    np.testing.assert_allclose(eng.evaluate(poses), 0.5 * (per_cam[0] + per_cam[2]), atol=1e-12)
    np.testing.assert_allclose(eng.evaluate(poses),
                               fitness_reference(poses, rig, SHAPE, cues2), atol=1e-9)
    eng.set_frame(dataclasses.replace(cues, valid=np.zeros(4, dtype=bool)))
    # no camera: only the pose prior is left (0 with the priors off)
    from swarmcap.fitness.priors import pose_penalty

    np.testing.assert_allclose(eng.evaluate(poses), -pose_penalty(poses, SHAPE, eng.config),
                               atol=1e-12)
    bare = FitnessEngine(rig, SHAPE, FitnessConfig(floor_weight=0.0, neutral_weight=0.0))
    bare.set_frame(dataclasses.replace(cues, valid=np.zeros(4, dtype=bool)))
    np.testing.assert_array_equal(bare.evaluate(poses), 0.0)


def test_modes_terms_and_config() -> None:
    rng = np.random.default_rng(17)
    rig = demo_rig((160, 90))
    cues = model_cues(true_pose(), rig, SHAPE, rng, flip=0.02)
    poses = random_poses(rng, 5, spread=0.3)
    full = FitnessEngine(rig, SHAPE, FitnessConfig())
    no3 = FitnessEngine(rig, SHAPE, FitnessConfig(use_f3=False))
    for e in (full, no3):
        e.set_frame(cues)
    np.testing.assert_allclose(full.evaluate(poses, "legs"), no3.evaluate(poses, "full"),
                               atol=1e-12)
    np.testing.assert_array_equal(full.evaluate(poses, "arms"), full.evaluate(poses, "full"))
    with pytest.raises(ValueError):
        full.evaluate(poses, "torso")
    with pytest.raises(ValueError):
        FitnessConfig(part_weight=2.0)
    with pytest.raises(ValueError):
        FitnessConfig(edge_step=0.1)
    with pytest.raises(ValueError):
        FitnessConfig(skin_segments=("hand_l",))
    with pytest.raises(RuntimeError):
        FitnessEngine(rig, SHAPE).evaluate(poses)
    with pytest.raises(InputError):
        full.set_frame(dataclasses.replace(cues, sizes=cues.sizes + 1))
    with pytest.raises(InputError):
        full.set_frame(dataclasses.replace(cues, fg=cues.fg[:, :10]))


def test_pixel_centre_rule_on_a_known_polygon() -> None:
    # square with corners at (1.5, 0.5) … (4.5, 2.0): centres u = 2, 3, 4 and v = 1, 2
    hull = np.array([[1.5, 0.5], [4.5, 0.5], [4.5, 2.0], [1.5, 2.0]])
    m = rasterise_hull(hull, (6, 4))
    want = np.zeros((4, 6), dtype=bool)
    want[1:3, 2:5] = True
    np.testing.assert_array_equal(m, want)
    # closed rule: centres exactly on an edge are inside
    m2 = rasterise_hull(np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [1.0, 2.0]]), (6, 4))
    assert m2.sum() == 6


def test_straight_edge_error() -> None:
    """Distortion applied to corners only: curved edge images stay well within 1 px of chords.

    Measured (200 poses): max 0.20 px at 960×540 for the demo lens (k1 = −0.12, k2 = 0.05),
    0.41 px for k1 = −0.25, k2 = 0.1; median 0.002 px.
    """
    rng = np.random.default_rng(18)
    rig = demo_rig((960, 540))
    poses = random_poses(rng, 40, spread=1.0)
    corners = cuboid_corners(poses, SHAPE)  # (P, 11, 8, 3)
    t = np.linspace(0.0, 1.0, 21)
    a = corners[:, :, CUBOID_EDGES[:, 0]]
    b = corners[:, :, CUBOID_EDGES[:, 1]]
    pts = a[..., None, :] + t[:, None] * (b - a)[..., None, :]  # (P, 11, 12, 21, 3)
    worst = 0.0
    for cam in rig:
        uv = cam.project(pts)
        ua, ub = uv[..., :1, :], uv[..., -1:, :]
        inside = np.all((uv >= 0) & (uv < [cam.width, cam.height]), axis=(-1, -2))
        d = ub - ua
        s = np.clip(np.sum((uv - ua) * d, -1, keepdims=True)
                    / np.maximum(np.sum(d * d, -1, keepdims=True), 1e-12), 0.0, 1.0)
        err = np.linalg.norm(uv - (ua + s * d), axis=-1).max(axis=-1)  # distance to the chord
        worst = max(worst, float(np.max(np.where(inside, err, 0.0))))
    assert 0.0 < worst < 0.25, worst


def test_segment_groups() -> None:
    g = FitnessConfig().segment_groups()
    assert g[SEG["thigh_l"]] == 3 and g[SEG["forearm_r"]] == 5 and g[SEG["torso"]] == 1
