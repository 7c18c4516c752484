"""Camera model: projection vs OpenCV, Rodrigues, centres, rays, rigs, validation."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmcap.camera import (
    CalibrationError,
    Camera,
    Rig,
    is_rotation,
    matrix_to_rodrigues,
    rodrigues_to_matrix,
)
from swarmcap.camera.projection import distort_and_project
from swarmcap.errors import InputError

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)


def random_camera(rng: np.random.Generator, name: str = "c", skew: bool = False) -> Camera:
    """A random camera with moderate distortion (and a skew if asked), near a 3 m rig."""
    rvec = rng.normal(size=3)
    rvec *= rng.uniform(0, np.pi * 0.99) / np.linalg.norm(rvec)
    R = rodrigues_to_matrix(rvec)
    C = rng.uniform(-4, 4, 3)
    f = rng.uniform(400, 2500)
    w, h = int(rng.integers(320, 2000)), int(rng.integers(240, 2000))
    K = np.array([[f, rng.uniform(-2, 2) if skew else 0.0, rng.uniform(0.4, 0.6) * w],
                  [0, f * rng.uniform(0.98, 1.02), rng.uniform(0.4, 0.6) * h], [0, 0, 1]])
    scale = np.array([0.3, 0.1, 0.005, 0.005, 0.02])
    dist = rng.uniform(-1, 1, 5) * scale
    return Camera(name, (w, h), K, dist, R, -R @ C)


def points_in_front(rng: np.random.Generator, cam: Camera, n: int,
                    half_fov: float = 0.6) -> np.ndarray:
    """World points (n, 3) in front of ``cam`` within ``half_fov`` (normalised coordinates)."""
    xy = rng.uniform(-half_fov, half_fov, (n, 2))
    z = rng.uniform(0.5, 10.0, n)
    xc = np.column_stack([xy * z[:, None], z])
    return (xc - cam.t) @ cam.R  # R^T (xc - t)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_project_matches_cv2_projectPoints(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cam = random_camera(rng)
    X = points_in_front(rng, cam, 50)
    ours = cam.project(X)
    ref, _ = cv2.projectPoints(X.reshape(-1, 1, 3), cam.rvec, cam.t, cam.K, cam.dist)
    np.testing.assert_allclose(ours, ref.reshape(-1, 2), atol=1e-6, rtol=0)


def distort_and_project_reference(xc: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """The lens polynomial in plain NumPy, in the operation order of the numba projection."""
    z = xc[..., 2]
    k1, k2, p1, p2, k3 = dist
    with np.errstate(all="ignore"):
        x = xc[..., 0] / z
        y = xc[..., 1] / z
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        out = np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=-1)
    out[z <= 0] = np.nan
    return out


def test_projection_is_bit_identical_to_the_numpy_polynomial() -> None:
    rng = np.random.default_rng(7)
    cam = random_camera(rng, skew=True)
    xc = rng.normal(size=(4, 50, 3)) * [1.0, 1.0, 3.0]      # some behind the camera
    xc[0, :5, 2] = 0.0
    xc[1, :3] = np.nan
    got = distort_and_project(xc, cam.K, cam.dist)
    want = distort_and_project_reference(xc, cam.K, cam.dist)
    assert got.shape == (4, 50, 2)
    np.testing.assert_array_equal(got, want)
    assert np.isnan(got[0, :5]).all() and np.isnan(got[1, :3]).all()
    assert distort_and_project(np.zeros((0, 3)), cam.K, cam.dist).shape == (0, 2)


@SETTINGS
@given(st.integers(0, 2**32 - 1))
def test_rodrigues_roundtrip_and_cv2(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rvec = rng.normal(size=3)
    rvec *= rng.uniform(1e-9, np.pi - 1e-3) / np.linalg.norm(rvec)
    R = rodrigues_to_matrix(rvec)
    assert is_rotation(R, 1e-12)
    np.testing.assert_allclose(R, cv2.Rodrigues(rvec)[0], atol=1e-12)
    np.testing.assert_allclose(matrix_to_rodrigues(R), rvec, atol=1e-9)
    np.testing.assert_array_equal(rodrigues_to_matrix(np.zeros(3)), np.eye(3))


def test_skew_follows_bouguet() -> None:
    """u = fx (xd + alpha_c yd) + cx with K[0, 1] = alpha_c fx (cv2.projectPoints has no skew)."""
    rng = np.random.default_rng(7)
    cam = random_camera(rng, skew=True)
    X = points_in_front(rng, cam, 20)
    no_skew = Camera(cam.name, cam.size, cam.K * [[1, 0, 1], [1, 1, 1], [1, 1, 1]], cam.dist,
                     cam.R, cam.t)
    uv0 = no_skew.project(X)
    yd = (uv0[:, 1] - cam.K[1, 2]) / cam.K[1, 1]
    np.testing.assert_allclose(cam.project(X)[:, 0], uv0[:, 0] + cam.K[0, 1] * yd, atol=1e-9)
    np.testing.assert_allclose(cam.project(X)[:, 1], uv0[:, 1], atol=0)


def test_center_optical_axis_and_in_front() -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        cam = random_camera(rng)
        np.testing.assert_allclose(cam.center, -cam.R.T @ cam.t, atol=0)
        np.testing.assert_allclose(cam.to_camera(cam.center), 0, atol=1e-12)
        ahead = cam.center + 2.0 * cam.optical_axis
        np.testing.assert_allclose(cam.project(ahead), cam.K[:2, 2], atol=1e-9)
        behind = cam.center - 2.0 * cam.optical_axis
        assert cam.in_front(ahead) and not cam.in_front(behind)
        assert np.all(np.isnan(cam.project(behind)))
        X = np.stack([ahead, behind, cam.center])
        np.testing.assert_array_equal(cam.in_front(X), [True, False, False])


@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1))
def test_rays_through_projections_point_at_the_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cam = random_camera(rng, skew=bool(seed % 2))
    X = points_in_front(rng, cam, 30, half_fov=0.5)
    d = cam.rays(cam.project(X))
    want = X - cam.center
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(d, want, atol=1e-7)


def test_rig_project_shape_and_order() -> None:
    rng = np.random.default_rng(4)
    rig = Rig(tuple(random_camera(rng, f"c{i}") for i in range(3)))
    X = rng.uniform(-1, 1, (5, 7, 3))
    uv = rig.project(X)
    assert uv.shape == (3, 5, 7, 2)
    for i, cam in enumerate(rig):
        np.testing.assert_array_equal(uv[i], cam.project(X))
    assert rig.project(np.zeros(3)).shape == (3, 2)
    assert rig.names == ["c0", "c1", "c2"] and rig["c1"] is rig[1]
    K, d, R, t, s = rig.packed()
    assert K.shape == (3, 3, 3) and d.shape == (3, 5) and R.shape == (3, 3, 3)
    assert t.shape == (3, 3) and s.shape == (3, 2) and s.dtype == np.int64
    with pytest.raises(ValueError, match="shape"):
        rig.project(np.zeros((4, 2)))
    with pytest.raises(CalibrationError, match="duplicate"):
        Rig((rig[0], rig[0]))


def test_with_size_keeps_pixel_centres() -> None:
    rng = np.random.default_rng(5)
    cam = random_camera(rng)
    X = points_in_front(rng, cam, 20)
    half = cam.with_size((cam.width // 2, cam.height // 2))
    sx, sy = half.width / cam.width, half.height / cam.height
    uv = cam.project(X)
    want = np.column_stack([(uv[:, 0] + 0.5) * sx - 0.5, (uv[:, 1] + 0.5) * sy - 0.5])
    np.testing.assert_allclose(half.project(X), want, atol=1e-9)


def _good() -> dict[str, object]:
    return {"name": "cam", "size": (640, 480),
            "K": np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]),
            "dist": np.zeros(5), "R": np.eye(3), "t": np.array([0.0, 0, 3])}


@pytest.mark.parametrize("field, value, words", [
    ("R", np.diag([1.0, 1.0, 2.0]), "rotation"),
    ("R", np.diag([1.0, 1.0, -1.0]), "rotation"),          # reflection, det -1
    ("R", np.eye(3)[:2], "rotation R"),
    ("R", [[1, 0, 0], [0, 1], [0, 0, 1]], "rotation R"),     # ragged
    ("t", [0.0, np.nan, 3.0], "NaN"),
    ("t", [0.0, 1.0], "translation"),
    ("t", ["a", "b", "c"], "translation"),
    ("K", np.eye(2), "matrix K"),
    ("K", np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, np.inf]]), "NaN or infinite"),
    ("K", np.array([[-500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), "intrinsic"),
    ("dist", [0.1, np.nan, 0, 0, 0], "NaN"),
    ("dist", [0.1, 0, 0, 0, 0, 0.5], "coefficients"),
    ("dist", "abc", "distortion"),
    ("size", (640,), "size"),
    ("size", (0, 480), "positive"),
    ("size", (640.5, 480), "whole"),
    ("size", (float("nan"), 480), "size"),
])
def test_camera_rejects_bad_values(field: str, value: object, words: str) -> None:
    kw = _good()
    kw[field] = value
    with pytest.raises(CalibrationError, match=words) as info:
        Camera(**kw)  # type: ignore[arg-type]
    assert isinstance(info.value, InputError) and "'cam'" in str(info.value)
    assert "\n" not in str(info.value)


def test_camera_accepts_and_freezes() -> None:
    kw = _good()
    kw["dist"] = [0.1, 0.01, 0, 0]  # 4 coefficients are zero-padded
    cam = Camera(**kw)  # type: ignore[arg-type]
    assert cam.dist.shape == (5,) and cam.dist[4] == 0
    with pytest.raises(ValueError):
        cam.K[0, 0] = 1.0  # read-only arrays


def test_binned_camera_maps_pixel_centres_onto_the_binned_grid() -> None:
    """A world point seen at ``(u, v)`` by a camera is seen at ``((u + 0.5)/2 − 0.5, …)`` by
    the camera binned 2 × 2; the size is floor-divided."""
    from swarmcap.camera import look_at

    cam = look_at("c", np.array([3.0, -2.0, 1.5]), np.array([0.0, 0.0, 1.0]), (961, 541),
                  900.0, dist=np.array([-0.1, 0.03, 0.0, 0.0, 0.0]))
    half = cam.binned(2)
    assert half.size == (480, 270)
    pts = np.random.default_rng(0).uniform([-0.5, -0.5, 0.2], [0.5, 0.5, 1.8], (50, 3))
    full, bin2 = cam.project(pts), half.project(pts)
    np.testing.assert_allclose(bin2, (full + 0.5) / 2 - 0.5, atol=1e-9)
    with pytest.raises(ValueError):
        cam.binned(0)
