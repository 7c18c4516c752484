"""swarmcap.rotations: the shared rotation helpers against SciPy and OpenCV."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from swarmcap.rotations import (
    axis_rotation,
    homogeneous,
    intrinsic_zxy_deg,
    matrix_to_rodrigues,
    rodrigues_to_matrix,
    rotate_axis_inplace,
    ypr_from_matrix,
)


def test_axis_rotation_is_scipys_active_rotation_and_batches() -> None:
    ang = np.array([[-2.0, -0.3], [0.4, 1.7]])
    for axis, name in enumerate("xyz"):
        R = axis_rotation(axis, ang)
        assert R.shape == (2, 2, 3, 3)
        ref = Rotation.from_euler(name, ang.reshape(-1, 1)).as_matrix().reshape(2, 2, 3, 3)
        assert np.allclose(R, ref, atol=1e-15)
        assert axis_rotation(axis, 0.4).shape == (3, 3)


def test_rotate_axis_inplace_right_multiplies_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    M = Rotation.random(random_state=4).as_matrix()
    for axis in range(3):
        a = float(rng.uniform(-3, 3))
        R = M.copy()
        rotate_axis_inplace(R, axis, a)
        assert np.allclose(R, M @ axis_rotation(axis, a), atol=1e-15)


def test_ypr_round_trip_and_homogeneous() -> None:
    yaw, pitch, roll = 2.5, -0.7, 0.3
    R = axis_rotation(2, yaw) @ axis_rotation(1, pitch) @ axis_rotation(0, roll)
    assert np.allclose(ypr_from_matrix(R), (yaw, pitch, roll), atol=1e-12)
    T = homogeneous(R, (1.0, 2.0, 3.0))
    assert np.array_equal(T[:3, :3], R) and np.array_equal(T[:, 3], [1.0, 2.0, 3.0, 1.0])


def test_rodrigues_pair_matches_opencv() -> None:
    rv = np.array([0.3, -1.1, 0.6])
    assert np.allclose(rodrigues_to_matrix(rv), cv2.Rodrigues(rv)[0], atol=1e-14)
    assert np.allclose(matrix_to_rodrigues(rodrigues_to_matrix(rv)), rv, atol=1e-12)
    assert np.array_equal(rodrigues_to_matrix(np.zeros(3)), np.eye(3))


def test_intrinsic_zxy_angles_rebuild_the_matrix() -> None:
    a, b, c = 40.0, -25.0, 70.0
    R = (axis_rotation(2, np.deg2rad(a)) @ axis_rotation(0, np.deg2rad(b))
         @ axis_rotation(1, np.deg2rad(c)))
    assert np.allclose(intrinsic_zxy_deg(R[None])[0], (a, b, c), atol=1e-9)
