"""Multi-view floor-shadow check (swarmcap.cues.floor) and the skin-above-knees rule."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.camera import Rig, look_at
from swarmcap.cues.floor import FloorMaps, confirm_floor_shadows, floor_points
from swarmcap.cues.parts import below_knees

W, H = 200, 150


@pytest.fixture(scope="module")
def rig() -> Rig:
    cams = tuple(look_at(f"c{k}", (3.0 * np.cos(a), 3.0 * np.sin(a), 2.0), (0.0, 0.0, 0.5),
                         (W, H), 150.0, dist=np.array([-0.05, 0.01, 0.0, 0.0, 0.0]))
                 for k, a in enumerate(np.deg2rad([0.0, 100.0, 220.0])))
    return Rig(cams)


def _disc_mask(cam, centre, r: float) -> np.ndarray:
    """Pixels of camera ``cam`` whose floor point lies within ``r`` of ``centre`` (x, y)."""
    ys, xs = np.mgrid[0:H, 0:W]
    X = floor_points(cam, np.stack([xs.ravel(), ys.ravel()], 1).astype(float))
    d = np.hypot(X[:, 0] - centre[0], X[:, 1] - centre[1])
    return (d < r).reshape(H, W)


def test_floor_points_round_trip(rig):
    rng = np.random.default_rng(0)
    for cam in rig:
        P = np.column_stack([rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50), np.zeros(50)])
        uv = cam.project(P)
        back = floor_points(cam, uv)
        assert np.allclose(back, P[:, :2], atol=1e-6)
    # a pixel looking above the horizon never meets the floor
    up = look_at("up", (0.0, 0.0, 1.0), (5.0, 0.0, 2.0), (W, H), 150.0)
    assert np.isnan(floor_points(up, np.array([[W / 2, 10.0]]))).all()


def test_floor_map_matches_floor_points(rig):
    maps = FloorMaps(rig)
    m = maps.floor_map(1, step=1)                      # exact at every pixel
    assert m.shape == (H, W, 2) and m.dtype == np.float32
    px = np.array([[17.0, 120.0], [150.0, 99.0]])
    ref = floor_points(rig[1], px)
    got = m[px[:, 1].astype(int), px[:, 0].astype(int)]
    assert np.allclose(got, ref, atol=1e-4)


def _scene(rig):
    """Deep shadow: a floor disc seen by all cameras, plus in camera 0 a dark patch of
    garment (its floor points are lit floor in the others) and a thin ring."""
    fg = [np.zeros((H, W), np.uint8) for _ in rig]
    sh = [np.zeros((H, W), np.uint8) for _ in rig]
    for c, cam in enumerate(rig):
        sh[c][_disc_mask(cam, (0.4, -0.2), 0.35)] = 2
    patch = np.zeros((H, W), bool)
    patch[20:45, 60:90] = True                      # upper image: floor far behind
    patch &= sh[0] == 0
    sh[0][patch] = 2
    ring = np.zeros((H, W), bool)
    ring[100, 20:60] = True                         # one pixel wide, far from the disc
    ring &= sh[0] == 0
    sh[0][ring] = 2
    return fg, sh, patch, ring


def test_confirm_floor_shadows_keeps_floor_shadow_and_frees_garment(rig):
    fg, sh, patch, ring = _scene(rig)
    disc0 = sh[0].copy() == 2
    disc0 &= ~patch & ~ring
    moved = confirm_floor_shadows(FloorMaps(rig), fg, sh, open_px=3)
    # the floor shadow seen by every camera stays shadow (all but a few rounding pixels)
    kept = (sh[0] == 2) & disc0
    assert kept.sum() >= 0.97 * disc0.sum()
    for c in (1, 2):
        assert (fg[c] == 0).all()
    # the garment patch (lit floor behind it in the other views) becomes foreground
    inner = patch.copy()
    inner[:1] = inner[-1:] = False
    assert fg[0][patch].mean() > 0.95 and (sh[0][patch] == 0).mean() > 0.95
    # a one-pixel ring is left alone by the opening
    assert (fg[0][ring] == 0).all() and (sh[0][ring] == 2).all()
    assert moved[0] == int(fg[0].sum()) and moved[1] == moved[2] == 0


def test_confirm_floor_shadows_without_opening_takes_the_ring(rig):
    fg, sh, patch, ring = _scene(rig)
    confirm_floor_shadows(FloorMaps(rig), fg, sh, open_px=1)
    assert fg[0][ring].all()


def test_confirm_floor_shadows_occlusion_supports_the_shadow(rig):
    """Where another camera sees the floor point covered by the person (foreground), that
    counts for the shadow, not against it."""
    fg, sh, _, _ = _scene(rig)
    disc1 = _disc_mask(rig[1], (0.4, -0.2), 0.35)
    sh[1][disc1] = 0
    fg[1][disc1] = 1                                 # camera 1: person in front of the shadow
    disc0 = _disc_mask(rig[0], (0.4, -0.2), 0.35)
    confirm_floor_shadows(FloorMaps(rig), fg, sh, open_px=3)
    assert (sh[0][disc0] == 2).mean() > 0.97


def test_confirm_floor_shadows_is_order_independent(rig):
    fg, sh, _, _ = _scene(rig)
    fg2, sh2 = [f.copy() for f in fg], [s.copy() for s in sh]
    confirm_floor_shadows(FloorMaps(rig), fg, sh)
    order = [2, 0, 1]
    rig2 = Rig(tuple(rig[k] for k in order))
    f3, s3 = [fg2[k] for k in order], [sh2[k] for k in order]
    confirm_floor_shadows(FloorMaps(rig2), f3, s3)
    for j, k in enumerate(order):
        assert np.array_equal(f3[j], fg[k]) and np.array_equal(s3[j], sh[k])


def test_unusable_camera_is_skipped(rig):
    fg, sh, patch, _ = _scene(rig)
    fg[1] = sh[1] = None                             # type: ignore[call-overload]
    confirm_floor_shadows(FloorMaps(rig), fg, sh)
    assert fg[0][patch].mean() > 0.95                 # camera 2 alone still decides


def test_below_knees_with_pose_and_without():
    from swarmcap.body import shape_from_height, zero_pose
    from swarmcap.body.markers import JOINT_NAMES, joint_positions

    cam = look_at("c", (4.0, 0.0, 1.0), (0.0, 0.0, 1.0), (320, 240), 100.0)
    shape = shape_from_height(1.75)
    pose = zero_pose(1.75)
    j = joint_positions(pose[None], shape)[0]
    knees = j[[JOINT_NAMES.index("LKnee"), JOINT_NAMES.index("RKnee")]]
    kv = cam.project(knees)[:, 1].min()
    fg = np.zeros((240, 320), bool)
    fg[20:230, 140:180] = True
    low = below_knees(fg, cam, knees)
    v = int(round(kv))
    assert low[v + 1:230, 140:180].all() and not low[:v - 1].any()
    # without knees: the lowest 28.5 % of the silhouette
    low2 = below_knees(fg, None, None, knee_frac=0.285)
    cut = 20 + int(np.ceil((1 - 0.285) * 209))
    assert low2[cut + 1:230, 140:180].all() and not low2[:cut - 1].any()


def test_kernel_matches_reference(rig):
    from swarmcap.cues.floor import confirm_floor_shadows_reference

    rng = np.random.default_rng(3)
    for trial in range(3):
        fg, sh, _, _ = _scene(rig)
        for c in range(len(rig)):                    # random speckle of every class
            r = rng.random((H, W))
            fg[c][r < 0.05] = 1
            sh[c][(r > 0.05) & (r < 0.15)] = 2
            sh[c][(r > 0.15) & (r < 0.2)] = 1
            sh[c][fg[c] == 1] = 0
        f2, s2 = [f.copy() for f in fg], [s.copy() for s in sh]
        m1 = confirm_floor_shadows(FloorMaps(rig), fg, sh, open_px=1 + trial)
        m2 = confirm_floor_shadows_reference(FloorMaps(rig), f2, s2, open_px=1 + trial)
        assert m1 == m2
        for c in range(len(rig)):
            assert np.array_equal(fg[c], f2[c]) and np.array_equal(sh[c], s2[c])


def test_interpolated_floor_map_is_close_to_exact(rig):
    maps = FloorMaps(rig)
    fine = maps.floor_map(0)                     # distorted rig: grid + interpolation
    ys, xs = np.mgrid[0:H, 0:W]
    exact = floor_points(rig[0], np.stack([xs.ravel(), ys.ravel()], 1).astype(float))
    exact = exact.reshape(H, W, 2)
    ok = np.isfinite(exact[..., 0]) & np.isfinite(fine[..., 0])
    near = ok & (np.hypot(exact[..., 0], exact[..., 1]) < 6.0)   # within the room
    assert near.sum() > 0.3 * H * W
    # the interpolated floor points reproject onto their own pixels within a fifth of a pixel
    X = np.column_stack([fine[near].astype(float), np.zeros(int(near.sum()))])
    uv = rig[0].project(X)
    px = np.column_stack([xs[near], ys[near]]).astype(float)
    assert np.nanmax(np.hypot(*(uv - px).T)) < 0.2
