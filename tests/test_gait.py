"""Procedural gait: periodicity, antiphase, joint ranges, floor contact, speed; rigs."""

from __future__ import annotations

import numpy as np
import pytest

from swarmcap.body import DOF, SEG, forward_kinematics
from swarmcap.camera import is_rotation
from swarmcap.synth.motion import (
    GAIT_KEYPOINTS,
    Motion,
    _contact_points,
    gait_curve,
    procedural_gait,
    resample,
)
from swarmcap.synth.rigs import CAPTURE_CENTRE, paper_rig, rig_from_spec, ring_rig

FPS = 100.0
CADENCE = 110.0
STRIDE_FRAMES = FPS * 120.0 / CADENCE   # ≈ 109 frames per stride


@pytest.fixture(scope="module")
def gait() -> Motion:
    return procedural_gait(330, FPS, cadence=CADENCE, speed=1.3)


def test_fourier_reproduces_published_keypoints() -> None:
    for name, pts in GAIT_KEYPOINTS.items():
        p = np.array(pts, dtype=float)
        assert np.max(np.abs(gait_curve(name, p[:, 0] / 100.0) - p[:, 1])) < 0.8, name


def test_periodic_at_cadence(gait: Motion) -> None:
    k = np.rad2deg(gait.poses[:, DOF["knee_r_flexion"]])
    lag = int(round(STRIDE_FRAMES))
    assert np.max(np.abs(k[lag:2 * lag] - k[:lag])) < 1.5
    # autocorrelation peaks at one stride
    x = k - k.mean()
    ac = [np.dot(x[:-L], x[L:]) / (len(x) - L) for L in range(60, 160)]
    assert abs(60 + int(np.argmax(ac)) - STRIDE_FRAMES) <= 2


def test_left_right_antiphase(gait: Motion) -> None:
    half = int(round(STRIDE_FRAMES / 2))
    hl = gait.poses[:, DOF["hip_l_flexion"]]
    hr = gait.poses[:, DOF["hip_r_flexion"]]
    assert np.max(np.abs(hl[half:half + 100] - hr[:100])) < np.deg2rad(1.5)
    assert np.corrcoef(hl, hr)[0, 1] < -0.5
    # arms swing opposite to the same-side leg
    sr = gait.poses[:, DOF["shoulder_r_flexion"]]
    assert np.corrcoef(sr, hr)[0, 1] < -0.5


def test_joint_ranges(gait: Motion) -> None:
    knee = np.rad2deg(gait.poses[:, DOF["knee_r_flexion"]])
    assert -1 < knee.min() < 8 and 55 < knee.max() < 68
    hip = np.rad2deg(gait.poses[:, DOF["hip_r_flexion"]])
    assert 25 < hip.max() < 45 and -25 < hip.min() < -5
    ankle = np.rad2deg(gait.extra[:, 1])
    assert ankle.min() < -10 and ankle.max() > 5
    elbow = np.rad2deg(gait.poses[:, DOF["elbow_r_flexion"]])
    assert 10 < elbow.mean() < 35


def test_pelvis_height_oscillation(gait: Motion) -> None:
    z = gait.poses[:, DOF["pelvis_tz"]]
    assert 0.015 < z.max() - z.min() < 0.06
    # twice per stride: the dominant period of z is half a stride
    x = z - z.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    f = np.fft.rfftfreq(len(x), 1 / FPS)
    assert abs(f[np.argmax(spec[1:]) + 1] - 2 * CADENCE / 120.0) < 0.35


def test_feet_on_floor_and_little_sliding(gait: Motion) -> None:
    pts = _contact_points(gait.poses, gait.extra[:, :2], gait.shape)      # (T, 2, 6, 3)
    foot = pts[:, :, :2]                                                  # heel, toe
    assert foot[..., 2].min() > -1e-9                                     # never below floor
    assert pts[..., 2].min() > -0.02                                      # shin box ≤ 2 cm
    step = int(round(STRIDE_FRAMES))
    for side in range(2):
        for s0 in range(0, gait.n_frames - step, step):
            assert foot[s0:s0 + step, side, :, 2].min() < 0.03           # touches every stride
    # sliding of each heel/toe while it is on the floor (≤ 5 mm) — slow on average
    for side in range(2):
        for k in range(2):
            p = foot[:, side, k]
            on = (p[:-1, 2] < 0.005) & (p[1:, 2] < 0.005)
            v = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) * FPS
            assert on.sum() > 30
            assert np.median(v[on]) < 0.15


def test_forward_speed(gait: Motion) -> None:
    q = gait.poses
    n = int(round(2 * STRIDE_FRAMES))
    v = (q[n, DOF["pelvis_tx"]] - q[0, DOF["pelvis_tx"]]) / (n / FPS)
    assert abs(v - 1.3) < 0.03
    assert np.all(np.abs(q[:, DOF["pelvis_ty"]]) < 0.03)


def test_heading_turn_and_rng() -> None:
    m = procedural_gait(120, 24.0, heading=np.pi / 2, start=(1.0, 2.0), turn_deg=90.0,
                        rng=np.random.default_rng(1))
    q = m.poses
    assert np.allclose(q[0, :2], (1.0, 2.0), atol=0.02)
    assert q[20, DOF["pelvis_ty"]] > q[0, DOF["pelvis_ty"]] + 0.5      # walking along +y first
    yaw = q[:, DOF["pelvis_yaw"]]
    assert abs((yaw[-5:].mean() - yaw[:5].mean()) - np.pi / 2) < np.deg2rad(8)
    m2 = procedural_gait(120, 24.0, heading=np.pi / 2, start=(1.0, 2.0), turn_deg=90.0,
                         rng=np.random.default_rng(1))
    assert np.array_equal(m.poses, m2.poses)


def test_resample() -> None:
    m = procedural_gait(101, 100.0)
    r = resample(m, 25.0)
    assert r.n_frames == 26 and r.fps == 25.0
    assert np.allclose(r.poses, m.poses[::4])


def test_foot_frame_consistent_with_fk(gait: Motion) -> None:
    T = forward_kinematics(gait.poses[:1], gait.shape)
    R, o = T[0, SEG["shin_r"], :3, :3], T[0, SEG["shin_r"], :3, 3]
    ankle = o + R @ [0.0, 0.0, -gait.shape.lengths["shin"]]
    pts = _contact_points(gait.poses[:1], gait.extra[:1, :2], gait.shape)
    assert np.linalg.norm(pts[0, 1, 0] - ankle) < 0.15


@pytest.mark.parametrize("rig", [paper_rig(), ring_rig(3, size=(96, 64)), ring_rig(8)])
def test_rigs_see_centre(rig) -> None:  # type: ignore[no-untyped-def]
    for cam in rig:
        assert is_rotation(cam.R)
        uv = cam.project(np.array(CAPTURE_CENTRE))
        assert abs(uv[0] - (cam.width - 1) / 2) < 0.1 * cam.width
        assert abs(uv[1] - (cam.height - 1) / 2) < 0.1 * cam.height
        # image up is world up: a point above the centre projects higher (smaller v)
        up = cam.project(np.array(CAPTURE_CENTRE) + [0, 0, 0.5])
        assert up[1] < uv[1]


def test_paper_rig_like_the_lab() -> None:
    rig = paper_rig()
    assert rig.names == ["cam01", "cam02", "cam03", "cam04"]
    for cam in rig:
        assert cam.size == (960, 540)
        assert abs(cam.K[0, 0] - 0.6 * 960) < 1
        assert 2.3 < cam.center[2] < 2.7 and -0.12 < cam.dist[0] < -0.08
        assert abs(cam.center[0]) < 3.5 and abs(cam.center[1]) < 2.5


def test_rig_from_spec(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from swarmcap.errors import InputError
    from swarmcap.io.calibration import write_toml

    assert len(rig_from_spec("ring-5", (64, 48))) == 5
    write_toml(paper_rig(), tmp_path / "c.toml")
    r = rig_from_spec(str(tmp_path / "c.toml"), (480, 270))
    assert r[0].size == (480, 270)
    with pytest.raises(InputError):
        rig_from_spec("nonsense")
