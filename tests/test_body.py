"""Body model: skeleton tables, shape, forward kinematics, virtual markers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcap.body import (
    DOF,
    DOFS,
    GROUPS,
    LOWER,
    MARKER_NAMES,
    N_DOF,
    SEG,
    SEGMENTS,
    UPPER,
    clip_to_bounds,
    cuboid_corners,
    forward_kinematics,
    forward_kinematics_reference,
    joint_positions,
    local_corners,
    marker_layout,
    shape_from_height,
    virtual_markers,
    within_bounds,
    zero_pose,
)
from swarmcap.body.markers import MARKER_GROUPS
from swarmcap.body.skeleton import PARENTS

SHAPE = shape_from_height(1.75)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.uniform(LOWER, UPPER, size=(n, N_DOF))
    q[:, DOF["pelvis_tx"]] = rng.uniform(-3, 3, n)
    q[:, DOF["pelvis_ty"]] = rng.uniform(-3, 3, n)
    return q


def test_tables() -> None:
    assert len(SEGMENTS) == 11
    assert len(DOFS) == 26
    assert [len(GROUPS[g]) for g in ("torso", "arms", "legs")] == [10, 8, 8]
    assert sorted(np.concatenate(list(GROUPS.values())).tolist()) == list(range(26))
    assert all(PARENTS[s] < s for s in range(1, 11))
    assert np.all(LOWER < UPPER)
    assert {d.unit for d in DOFS} == {"m", "rad"}
    assert len(MARKER_NAMES) == 39
    counts = {k: len(v) for k, v in MARKER_GROUPS.items()}
    assert counts == {"head": 4, "torso": 5, "pelvis": 4, "arm_l": 7, "arm_r": 7,
                      "leg_l": 6, "leg_r": 6}


def test_fk_numba_matches_reference() -> None:
    q = random_poses(np.random.default_rng(1), 200)
    a = forward_kinematics(q, SHAPE)
    b = forward_kinematics_reference(q, SHAPE)
    assert a.shape == (200, 11, 4, 4)
    assert np.max(np.abs(a - b)) < 1e-10


def test_fk_shape_errors() -> None:
    with pytest.raises(ValueError, match=r"\(P, 26\)"):
        forward_kinematics(np.zeros((3, 25)), SHAPE)


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_segment_lengths_preserved(seed: int) -> None:
    """Distances between joints and the cuboid edge lengths do not depend on the pose."""
    q = random_poses(np.random.default_rng(seed), 4)
    T = forward_kinematics(q, SHAPE)
    T0 = forward_kinematics(zero_pose(1.0), SHAPE)
    for s in range(1, 11):
        p = PARENTS[s]
        d = np.linalg.norm(T[:, s, :3, 3] - T[:, p, :3, 3], axis=-1)
        d0 = np.linalg.norm(T0[:, s, :3, 3] - T0[:, p, :3, 3], axis=-1)
        np.testing.assert_allclose(d, np.broadcast_to(d0, d.shape), atol=1e-12)
    R = T[..., :3, :3]
    np.testing.assert_allclose(np.einsum("psij,pskj->psik", R, R),
                               np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    C = cuboid_corners(q, SHAPE)
    ext = SHAPE.box_hi - SHAPE.box_lo
    np.testing.assert_allclose(np.linalg.norm(C[:, :, 1] - C[:, :, 0], axis=-1),
                               np.broadcast_to(ext[:, 0], (4, 11)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(C[:, :, 4] - C[:, :, 0], axis=-1),
                               np.broadcast_to(ext[:, 2], (4, 11)), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_markers_move_rigidly(seed: int) -> None:
    """Each marker keeps its offset in its segment's frame under any pose."""
    q = random_poses(np.random.default_rng(seed), 3)
    T = forward_kinematics(q, SHAPE)
    m = virtual_markers(q, SHAPE, transforms=T)
    seg, off = marker_layout(SHAPE)
    for p in range(3):
        for i in range(39):
            R, t = T[p, seg[i], :3, :3], T[p, seg[i], :3, 3]
            np.testing.assert_allclose(R.T @ (m[p, i] - t), off[i], atol=1e-12)


def test_bounds_helpers() -> None:
    q = random_poses(np.random.default_rng(3), 10)
    assert within_bounds(q).all()
    bad = q.copy()
    bad[0, DOF["knee_l_flexion"]] = np.deg2rad(200)
    bad[1, 5] = np.nan
    ok = within_bounds(bad)
    assert not ok[0] and not ok[1] and ok[2:].all()
    assert within_bounds(clip_to_bounds(bad[:1])).all()


def _joint(q: np.ndarray, name: str) -> np.ndarray:
    from swarmcap.body import JOINT_NAMES

    return joint_positions(q, SHAPE)[0, JOINT_NAMES.index(name)]


def _pose(**angles_deg: float) -> np.ndarray:
    q = zero_pose(1.0)
    for k, v in angles_deg.items():
        q[DOF[k]] = np.deg2rad(v)
    return q[None]


@pytest.mark.parametrize("side", ["l", "r"])
def test_dof_signs_legs(side: str) -> None:
    S = side.upper()
    base_ank = _joint(_pose(), f"{S}Ankle")
    base_knee = _joint(_pose(), f"{S}Knee")
    # positive knee flexion moves the ankle backwards (-x) and up
    a = _joint(_pose(**{f"knee_{side}_flexion": 40}), f"{S}Ankle")
    assert a[0] < base_ank[0] - 0.1 and a[2] > base_ank[2]
    # positive hip flexion moves the knee forward (+x) and up
    k = _joint(_pose(**{f"hip_{side}_flexion": 40}), f"{S}Knee")
    assert k[0] > base_knee[0] + 0.1 and k[2] > base_knee[2]
    # positive abduction moves the knee away from the midline
    k = _joint(_pose(**{f"hip_{side}_abduction": 30}), f"{S}Knee")
    sgn = 1.0 if side == "l" else -1.0
    assert sgn * k[1] > sgn * base_knee[1] + 0.1
    # positive (internal) hip rotation with a flexed knee swings the ankle outwards
    flexed = {f"knee_{side}_flexion": 90}
    a0 = _joint(_pose(**flexed), f"{S}Ankle")
    a1 = _joint(_pose(**flexed, **{f"hip_{side}_rotation": 30}), f"{S}Ankle")
    assert sgn * a1[1] > sgn * a0[1] + 0.05


@pytest.mark.parametrize("side", ["l", "r"])
def test_dof_signs_arms(side: str) -> None:
    S = side.upper()
    sgn = 1.0 if side == "l" else -1.0
    w0 = _joint(_pose(), f"{S}Wrist")
    e0 = _joint(_pose(), f"{S}Elbow")
    w = _joint(_pose(**{f"elbow_{side}_flexion": 90}), f"{S}Wrist")
    assert w[0] > w0[0] + 0.15  # forearm forward
    e = _joint(_pose(**{f"shoulder_{side}_flexion": 90}), f"{S}Elbow")
    assert e[0] > e0[0] + 0.2  # arm forward
    e = _joint(_pose(**{f"shoulder_{side}_abduction": 90}), f"{S}Elbow")
    assert sgn * e[1] > sgn * e0[1] + 0.2  # arm sideways
    # internal rotation with a flexed elbow brings the hand towards the midline
    f = {f"elbow_{side}_flexion": 90}
    w1 = _joint(_pose(**f), f"{S}Wrist")
    w2 = _joint(_pose(**f, **{f"shoulder_{side}_rotation": 45}), f"{S}Wrist")
    assert sgn * w2[1] < sgn * w1[1] - 0.1


def test_dof_signs_trunk() -> None:
    h0 = _joint(_pose(), "Head")
    assert _joint(_pose(torso_flexion=30), "Head")[0] > h0[0] + 0.2
    assert _joint(_pose(pelvis_pitch=30), "Head")[0] > h0[0] + 0.2
    assert _joint(_pose(pelvis_roll=20), "Head")[1] < h0[1] - 0.1  # top to the right (-y)
    # yaw 90° turns the subject to face +Y: the left shoulder goes to -X
    ls = _joint(_pose(pelvis_yaw=90), "LShoulder")
    assert ls[0] < -0.1
    # torso twist to the left moves the right shoulder forward
    rs0 = _joint(_pose(), "RShoulder")
    assert _joint(_pose(torso_twist=30), "RShoulder")[0] > rs0[0] + 0.05
    # head flexion moves the head top forward
    assert _joint(_pose(head_flexion=30), "Head")[0] > h0[0] + 0.05


def test_standing_pose_on_floor() -> None:
    q = zero_pose(SHAPE.standing_pelvis_height())
    C = cuboid_corners(q, SHAPE)[0]
    assert abs(C[SEG["shin_l"], :, 2].min()) < 1e-9
    m = virtual_markers(q, SHAPE)[0]
    assert np.all(m[:, 2] >= -1e-9)
    head_top = C[SEG["head"], :, 2].max()
    assert 1.65 < head_top < 1.85


def test_shape_scaling_and_overrides() -> None:
    s2 = shape_from_height(1.5)
    np.testing.assert_allclose(s2.offsets, SHAPE.offsets * 1.5 / 1.75)
    s3 = shape_from_height(1.75, overrides={"thigh": 0.5, "torso_breadth": 0.4})
    assert s3.lengths["thigh"] == 0.5
    assert s3.dims()["torso"][1] == pytest.approx(0.4)
    heavy = shape_from_height(1.75, mass=95)
    assert heavy.dims()["thigh_l"][0] > SHAPE.dims()["thigh_l"][0]
    with pytest.raises(ValueError, match="unknown shape override"):
        shape_from_height(1.75, overrides={"tail": 0.3})
    with pytest.raises(ValueError, match="height"):
        shape_from_height(175)
    assert local_corners(SHAPE).shape == (11, 8, 3)
