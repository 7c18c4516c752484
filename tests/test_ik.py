"""Inverse kinematics: known-pose recovery, pipeline on synthetic markers, real trials, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import DOF, DOF_NAMES, LOWER, UPPER, shape_from_height, virtual_markers
from swarmcap.body.markers import MARKER_NAMES
from swarmcap.errors import InputError
from swarmcap.ik import IK_DOF_NAMES, N_Q, fit_markers, model_from_layout, solve_frame
from swarmcap.io.markers import MarkerData, read_markers, write_trc

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


def _shared(rel: str) -> Path:
    p = SHARED / rel
    if not p.exists():
        pytest.skip(f"shared data not available: {p}")
    return p


def _random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """Poses within the joint limits, away from gimbal lock (|abduction| < 60°) and with
    elbows/knees bent ≥ 15° so that every DOF is observable from the markers."""
    lo, hi = LOWER.copy(), UPPER.copy()
    lo[:3], hi[:3] = [-2.0, -2.0, 0.85], [2.0, 2.0, 1.0]
    lo[3], hi[3] = -np.pi, np.pi
    for n_ in ("shoulder_l_abduction", "shoulder_r_abduction"):
        lo[DOF[n_]], hi[DOF[n_]] = np.deg2rad(-20), np.deg2rad(60)
    for n_ in ("elbow_l_flexion", "elbow_r_flexion", "knee_l_flexion", "knee_r_flexion"):
        lo[DOF[n_]] = np.deg2rad(15)
    lo[4:], hi[4:] = np.maximum(lo[4:], -0.6), np.minimum(hi[4:], 1.2)
    return rng.uniform(lo, hi, size=(n, 26))


def test_known_pose_recovered_within_1_degree() -> None:
    rng = np.random.default_rng(7)
    shape = shape_from_height(1.75)
    model = model_from_layout(shape)
    poses = _random_poses(rng, 8)
    X = virtual_markers(poses, shape)
    for q, x in zip(poses, X, strict=True):
        qt = np.zeros(N_Q)
        qt[:26] = q
        q0 = qt + np.r_[rng.normal(0, 0.03, 3), rng.normal(0, np.deg2rad(10), 27),
                        np.zeros(N_Q - 30)]
        q0[26:] = 0.0
        qf, rms = solve_frame(x, model, q0, reg=1e-6)
        assert rms < 1e-6
        assert np.max(np.abs(np.rad2deg(qf[3:26] - q[3:26]))) < 1.0
        assert np.max(np.abs(qf[:3] - q[:3])) < 1e-3


def test_marker_jacobian_matches_finite_differences() -> None:
    """The analytic Jacobian of the solver (``_residual_and_jac``) against central differences
    of the marker positions, in every one of the 31 IK DOFs (ankle/wrist flexion, trunk lateral
    bend included)."""
    from swarmcap.ik.solve import _residual_and_jac

    rng = np.random.default_rng(11)
    model = model_from_layout(shape_from_height(1.7))
    M = len(model.names)
    obs = np.zeros((M, 3))
    vis = np.ones(M, dtype=bool)
    all_dofs = np.arange(N_Q)
    for q26 in _random_poses(rng, 4):
        q = np.r_[q26, rng.uniform(-0.5, 0.5, N_Q - q26.size)]
        r, J = _residual_and_jac(q, model, obs, vis, all_dofs, True)
        assert J is not None and J.shape == (3 * M, N_Q)
        assert np.allclose(r.reshape(M, 3), model.markers(q[None])[0], atol=1e-12)
        h = 1e-6
        for d in range(N_Q):
            dq = np.zeros(N_Q)
            dq[d] = h
            rp, _ = _residual_and_jac(q + dq, model, obs, vis, all_dofs, False)
            rm, _ = _residual_and_jac(q - dq, model, obs, vis, all_dofs, False)
            fd = (rp - rm) / (2 * h)
            assert np.max(np.abs(J[:, d] - fd)) < 1e-7, IK_DOF_NAMES[d]


def _walk(T: int = 30) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, T)
    q = np.zeros((T, 26))
    q[:, DOF["pelvis_tx"]] = 0.5 * t / np.pi
    q[:, DOF["pelvis_tz"]] = 0.93 + 0.01 * np.cos(2 * t)
    q[:, DOF["pelvis_yaw"]] = 0.3
    q[:, DOF["torso_twist"]] = 0.1 * np.sin(t)
    for side, ph in (("l", 0.0), ("r", np.pi)):
        q[:, DOF[f"hip_{side}_flexion"]] = 0.35 * np.sin(t + ph)
        q[:, DOF[f"hip_{side}_abduction"]] = 0.05 + 0.03 * np.sin(t + ph)
        q[:, DOF[f"knee_{side}_flexion"]] = 0.4 + 0.35 * np.sin(t + ph + 1.0)
        q[:, DOF[f"shoulder_{side}_flexion"]] = -0.3 * np.sin(t + ph)
        q[:, DOF[f"shoulder_{side}_abduction"]] = 0.15 + 0.05 * np.cos(t)
        q[:, DOF[f"shoulder_{side}_rotation"]] = 0.2 * np.sin(t)
        q[:, DOF[f"elbow_{side}_flexion"]] = 0.5 + 0.2 * np.sin(t + ph)
    return q


def test_pipeline_on_virtual_markers() -> None:
    """Full calibration + tracking on our own 39 markers: small residual, angles within 2°."""
    shape = shape_from_height(1.75)
    q = _walk()
    data = MarkerData(MARKER_NAMES, virtual_markers(q, shape), 100.0, "virtual")
    res = fit_markers(data, height=1.75, n_key=15, n_alt=5, anatomical_priors=False)
    assert res.valid.all()
    assert res.report["rms_mm"] < 2.0
    err = np.rad2deg(np.abs(res.poses[:, 3:] - q[:, 3:]))
    assert float(np.max(err)) < 2.0, dict(zip(DOF_NAMES[3:], err.max(0).round(2), strict=True))
    assert abs(res.report["segment_lengths_m"]["thigh"] - shape.lengths["thigh"]) < 0.01


def test_invalid_frames_and_unknown_markers() -> None:
    shape = shape_from_height(1.75)
    q = _walk(20)
    X = virtual_markers(q, shape)
    X[5:8, 9:13] = np.nan  # all four pelvis markers gone in frames 5-7
    data = MarkerData(MARKER_NAMES, X, 100.0, "virtual")
    res = fit_markers(data, height=1.75, n_key=8, n_alt=2)
    assert list(np.flatnonzero(~res.valid)) == [5, 6, 7]
    assert np.all(np.isnan(res.poses[5:8])) and np.all(np.isfinite(res.poses[8:]))
    assert res.report["invalid_frames"] == [5, 6, 7]
    bad = MarkerData(("PV1", "PV2", "PV3", "TH1"), X[:, :4], 100.0, "weird.c3d")
    with pytest.raises(InputError, match="unknown marker set"):
        fit_markers(bad)


def test_cli_ik(tmp_path: Path) -> None:
    from swarmcap.cli import main

    shape = shape_from_height(1.75)
    q = _walk(12)
    write_trc(tmp_path / "m.trc", MARKER_NAMES, virtual_markers(q, shape), 100.0)
    assert main(["ik", str(tmp_path / "m.trc"), "--height", "1.75", "--out",
                 str(tmp_path / "out")]) == 0
    lines = (tmp_path / "out" / "poses.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[0] == "frame" and tuple(head[1:27]) == DOF_NAMES
    assert head[27:] == ["extra_ankle_l_flexion", "extra_ankle_r_flexion",
                         "extra_wrist_l_flexion", "extra_wrist_r_flexion", "extra_spine_bend",
                         "extra_neck_bend", "extra_spine_lateral_bend"]
    assert len(lines) == 13
    rep = json.loads((tmp_path / "out" / "ik.json").read_text())
    assert rep["rms_mm"] < 5.0 and set(rep["per_marker"]) == set(MARKER_NAMES)
    assert rep["markers_used"]["LASI"]["method"] == "exact"
    (tmp_path / "bad.trc").write_text("nonsense\n")
    assert main(["ik", str(tmp_path / "bad.trc"), "--out", str(tmp_path / "o2")]) == 2


def test_vicon_pig_lowerbody_rms() -> None:
    data = read_markers(_shared("mocap_c3d/ktk_vicon_nexus_PiG_lowerbody_walk.c3d"))
    res = fit_markers(data)
    assert res.valid.all()
    assert res.report["rms_mm"] <= 15.0
    assert "torso_flexion" in res.report["fixed_dofs"]
    # walking along the lab's +Y: pelvis yaw about +90°
    assert abs(np.rad2deg(np.nanmedian(res.poses[:, DOF["pelvis_yaw"]])) - 90) < 20


def test_qualisys_fullbody_rms() -> None:
    data = read_markers(_shared("mocap_c3d/ezc3d_Qualisys_fullbody_walk.c3d"))
    res = fit_markers(data, n_key=20, n_alt=5)
    assert res.valid.all()
    assert res.report["rms_mm"] <= 20.0
    used = res.report["markers_used"]
    assert used["L_IAS"]["method"] == "exact" and used["L_WAND1"]["method"] == "rigid"
    assert used["L_WAND1"]["segment"] == "thigh_l"


def test_spine_bend_from_markers() -> None:
    """The trunk bend between sacrum→T8 and T8→C7 is recovered (relative to its median)."""
    from swarmcap.body import DOF, shape_from_height, zero_pose
    from swarmcap.io.markers import MarkerData
    from swarmcap.synth.motion_files import _BEND_AT_C7, spine_bend_from_markers

    T = 9
    b = np.deg2rad(np.linspace(-6, 6, T))
    sac = np.tile([0.0, 0.0, 1.0], (T, 1))
    mid = sac + [0.0, 0.0, 0.25]
    c7 = mid + 0.25 * np.stack([np.sin(b), np.zeros(T), np.cos(b)], axis=1)
    xyz = np.stack([c7, mid, sac], axis=1)
    data = MarkerData(("C7", "T10", "SACR"), xyz, 100.0)
    shape = shape_from_height(1.75)
    poses = np.tile(zero_pose(0.93), (T, 1))
    extra = np.zeros((T, 7))
    p2, e2 = spine_bend_from_markers(data, poses, extra, shape)
    np.testing.assert_allclose(e2[:, 4], b - np.median(b), atol=1e-9)
    np.testing.assert_allclose(p2[:, DOF["torso_flexion"]], -_BEND_AT_C7 * (b - np.median(b)),
                               atol=1e-9)
    # without a mid-back marker nothing changes
    p3, e3 = spine_bend_from_markers(MarkerData(("C7", "SACR"), xyz[:, [0, 2]], 100.0), poses,
                                     extra, shape)
    assert np.array_equal(p3, poses) and np.array_equal(e3, extra)


def test_keypoint_sets_are_recognised() -> None:
    from swarmcap.ik.markersets import is_keypoint_set, map_keypoint

    p2s = ["RHip", "RKnee", "RAnkle", "RBigToe", "RSmallToe", "RHeel", "LHip", "LKnee",
           "LAnkle", "LBigToe", "LSmallToe", "LHeel", "Neck", "Head", "Nose", "RShoulder",
           "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist"]
    assert is_keypoint_set(p2s)
    assert not is_keypoint_set(["LASI", "RASI", "LKNE", "RKNE", "LHip", "RHip"])
    assert not is_keypoint_set(p2s + ["LASI"])
    shape = shape_from_height(1.75)
    m = map_keypoint("LHip", shape)
    assert (m.landmark, m.segment) == ("JC_HIP", "thigh_l")
    assert np.allclose(m.offset, 0.0)
    assert map_keypoint("Head", shape).landmark == "JC_HEADTOP"


def test_pose2sim_keypoints_ik_non_walking() -> None:
    """Pose2Sim's triangulated keypoints of the balancing trial (a non-walking motion: one leg
    raised behind, trunk forward, an arm overhead) fitted through ``swarmcap ik``.  Keypoints are
    not rigid on bones (their bone lengths vary by 15-37 mm sd over the trial), so the bound is
    looser than for skin markers."""
    src = _shared("pose2sim_demo/balancing_trial/pose3d_pose2sim_triangulated/"
                  "S00_P00_T01_BalancingTrial_0-100.trc")
    data = read_markers(src)
    res = fit_markers(data, n_key=15, n_alt=4)
    assert res.valid.all()
    assert res.report["rms_mm"] <= 25.0
    used = res.report["markers_used"]
    assert used["LHip"]["landmark"] == "JC_HIP" and used["Neck"]["segment"] == "torso"
    # the trunk leans far forward in this trial: the keypoints' neck is up to ~49° from above
    # the mid-hip, and the fit follows (pelvis pitch + torso flexion)
    x = {n: data.xyz[:, data.names.index(n)] for n in ("Neck", "LHip", "RHip")}
    v = x["Neck"] - 0.5 * (x["LHip"] + x["RHip"])
    incl = np.rad2deg(np.arccos(v[:, 2] / np.linalg.norm(v, axis=1)))
    lean = np.rad2deg(res.poses[:, DOF["pelvis_pitch"]] + res.poses[:, DOF["torso_flexion"]])
    assert incl.max() > 45.0 and np.nanmax(lean) > 30.0


def test_trunk_lateral_bend_recovered_and_optional() -> None:
    """The IK trunk bends sideways (a freedom the 26-DOF body lacks): a side-bent pose with the
    arms overhead is recovered from its markers; ``lateral_bend=False`` keeps it at 0."""
    from swarmcap.ik.model import SPINE_LATERAL

    shape = shape_from_height(1.75)
    model = model_from_layout(shape)
    q = np.zeros(N_Q)
    q[:3] = [0.0, 0.0, 0.95]
    q[DOF["shoulder_l_flexion"]] = q[DOF["shoulder_r_flexion"]] = np.deg2rad(160)
    q[DOF["elbow_l_flexion"]] = q[DOF["elbow_r_flexion"]] = np.deg2rad(20)
    q[DOF["knee_l_flexion"]] = q[DOF["knee_r_flexion"]] = np.deg2rad(15)
    q[DOF["torso_twist"]] = np.deg2rad(20)
    q[SPINE_LATERAL] = np.deg2rad(25)
    x = model.markers(q[None])[0]
    q0 = q.copy()
    q0[SPINE_LATERAL] = 0.0
    q0[DOF["torso_twist"]] = 0.0
    qf, rms = solve_frame(x, model, q0, reg=1e-6)
    assert rms < 1e-5
    assert abs(np.rad2deg(qf[SPINE_LATERAL]) - 25.0) < 0.5
    # the bend moves the upper trunk to the subject's left (+y of the pelvis, yaw 0)
    up = model.markers(q[None])[0][list(MARKER_NAMES).index("C7")]
    q[SPINE_LATERAL] = 0.0
    assert up[1] > model.markers(q[None])[0][list(MARKER_NAMES).index("C7")][1] + 0.05
    T = 10
    poses = np.tile(q[:26], (T, 1))
    data = MarkerData(MARKER_NAMES, virtual_markers(poses, shape), 100.0, "virtual")
    res = fit_markers(data, height=1.75, n_key=4, n_alt=2, lateral_bend=False)
    assert "spine_lateral_bend" in res.report["fixed_dofs"]
    assert np.all(res.q[:, SPINE_LATERAL] == 0.0)
