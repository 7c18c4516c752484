"""PARSEC sequenceB_2 tracked by swarmcap: pose and body conversion, the "given" foreground
hook, a tracked frame against the original bodytrack's output, overlays."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from swarmcap.body import LOWER, UPPER, joint_positions
from swarmcap.body.markers import JOINT_NAMES
from swarmcap.cues import METHODS, CueExtractor
from swarmcap.cues.background import ForegroundConfig
from swarmcap.cues.extractor import build_model
from swarmcap.errors import InputError

SEQ = Path(__file__).resolve().parents[2] / "shared" / "data" / "parsec-bodytrack" / "sequenceB_2"
needs_data = pytest.mark.skipif(not SEQ.exists(), reason=f"PARSEC data not found at {SEQ}")


@pytest.fixture(scope="module")
def cap():
    from swarmcap.io.parsec_capture import open_parsec_capture

    return open_parsec_capture(SEQ)


def test_given_method_listed_and_needs_a_capture_that_gives_masks():
    assert "given" in METHODS
    ForegroundConfig(method="given")

    class NoMasks:
        rig = None

    with pytest.raises(InputError, match="given_foreground"):
        build_model(NoMasks(), 0, "cam0", ForegroundConfig(method="given"), [0])


@needs_data
def test_joint_definitions_and_left_right(cap):
    from swarmcap.io.parsec import parsec_fk
    from swarmcap.io.parsec_capture import parsec_joints

    body, q = cap.body, cap.seq.initial_pose
    J = dict(zip(JOINT_NAMES, parsec_joints(q, body, cap.shape), strict=True))
    T = parsec_fk(q, body)
    L = body.lengths
    assert np.allclose(J["LHip"], T[1, :3, 3]) and np.allclose(J["RHip"], T[3, :3, 3])
    assert np.allclose(J["LKnee"], T[2, :3, 3]) and np.allclose(J["RKnee"], T[4, :3, 3])
    assert np.allclose(J["LElbow"], T[6, :3, 3]) and np.allclose(J["RElbow"], T[8, :3, 3])
    assert np.allclose(J["Neck"], T[9, :3, 3])
    assert math.isclose(np.linalg.norm(J["LWrist"] - J["LElbow"]), L[11])
    # the lower-leg cones end at the sole: the ankle is ankle_height above the cone's end
    sole = T[2, :3, :3] @ [0, 0, L[3]] + T[2, :3, 3]
    assert sole[2] < 0.04
    assert math.isclose(np.linalg.norm(sole - J["LAnkle"]), cap.shape.lengths["ankle_height"])
    # "left" is +y of the pelvis frame; with x anterior (the person faces +x: Camera1 sees the
    # front, Camera3 the back) that is the subject's anatomical left
    P = T[0]
    assert (J["LHip"] - J["RHip"]) @ P[:3, 1] > 0.2
    pelvis = P[:3, 3]
    facing = P[:3, 0]
    towards = [c.center - pelvis for c in cap.rig]
    assert facing @ towards[0] / np.linalg.norm(towards[0]) > 0.8     # Camera1: the front
    assert facing @ towards[2] / np.linalg.norm(towards[2]) < -0.9    # Camera3: the back


@needs_data
def test_body_lengths_as_documented(cap):
    L = cap.body.lengths
    s = cap.shape
    H = ((L[2] + L[3]) + (L[6] + L[7])) / 2 + L[0] + L[17]
    assert math.isclose(s.height, H) and 1.70 < H < 1.72
    lg = s.lengths
    assert math.isclose(lg["thigh"], (L[2] + L[6]) / 2)
    assert math.isclose(lg["shin"] + lg["ankle_height"], (L[3] + L[7]) / 2)
    assert math.isclose(lg["ankle_height"], 0.039 * H)
    assert math.isclose(lg["upper_arm"], (L[10] + L[14]) / 2)
    assert math.isclose(lg["forearm"], (L[11] + L[15]) / 2)
    assert math.isclose(lg["pelvis"] + lg["torso"], L[0])
    assert math.isclose(lg["head"], L[17])
    assert math.isclose(lg["hip_width"], L[1] + L[5])
    assert 0.35 < lg["shoulder_width"] < 0.39 and 0.05 < lg["shoulder_drop"] < 0.09
    # standing straight, our body is as tall as PARSEC's (sole → hip → neck → vertex)
    assert math.isclose(s.standing_pelvis_height() + lg["pelvis"] + lg["torso"] + lg["head"], H)
    dims = s.dims()
    q = math.pi / 4
    assert math.isclose(dims["thigh_l"][1], q * 0.170)            # radii 90 / 80 mm
    assert math.isclose(dims["shin_r"][0], q * 0.160)
    assert math.isclose(dims["torso"][0], q * 0.320 * 0.8838, rel_tol=1e-4)   # depth: sx
    assert math.isclose(dims["torso"][1], q * 0.320)
    lr = cap.sizing.left_right_mm
    assert lr["thigh"][0] - lr["thigh"][1] > 30                   # PARSEC's left thigh is longer
    assert lr["upper_arm"][1] - lr["upper_arm"][0] > 30           # and its right upper arm


@needs_data
def test_conversion_residual_small(cap):
    f = cap.initial_fit
    assert np.all(f.pose >= LOWER) and np.all(f.pose <= UPPER)
    # the fit is limited by the two bodies: PARSEC's shoulders are 57 mm behind its neck and
    # its clavicles differ by 64 mm; the limbs' joints fit within 20 mm
    assert f.rms_mm < 20.0
    assert max(f.residual_mm[n] for n in JOINT_NAMES) < 45.0
    for n in ("LElbow", "LWrist", "RElbow", "RWrist", "LHip", "LKnee", "LAnkle", "RHip",
              "RKnee", "RAnkle", "Head"):
        assert f.residual_mm[n] < 20.0, n
    assert abs(f.pose[3] - cap.seq.initial_pose[2]) < 0.02      # heading ≈ PARSEC's yaw


@needs_data
def test_given_foreground_returns_parsec_masks(cap):
    import warnings

    from swarmcap.cues import CueWarning
    from swarmcap.io.parsec_capture import cue_config

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CueWarning)
        ext = CueExtractor.from_capture(cap, cue_config())
    assert [m.method for m in ext.models] == ["given"] * 4
    for t in range(cap.n_frames):
        cues = ext(t, ext.read_images(cap, t), cap.initial_pose)
        assert cues.valid.all()
        for c in range(4):
            assert np.array_equal(cues.fg[c], cap.seq.fg(c, t))
        assert cues.skin is not None and not cues.skin.any()     # grey images: no skin
        assert (cues.parts == 1).any() and not (cues.parts == 2).any()
        assert (cues.edge_dist[cues.fg] < 10).mean() > 0.3       # our edges, near the person
    assert cap.frame(0, 0).shape == (480, 640, 3)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    from swarmcap.evaluate.parsec_compare import parsec_benchmark

    out = tmp_path_factory.mktemp("parsec")
    return parsec_benchmark(SEQ, out, seeds=(0,), particles=60, iterations=5)


@needs_data
def test_benchmark_tracks_near_the_reference(bench):
    json.dumps(bench)                                             # plain JSON-able
    spread = bench["reference_spread_mm"]
    assert spread["2000x5 vs 4000x5"]["0"]["mean"] < 5.0          # PARSEC's own spread
    floor = bench["initial_vs_reference_frame0_mm"]["2000x5"]
    assert floor["ours_converted_initial_vs_reference"]["mean"] < 20.0
    # Limit: the floor (our body at the converted InitialPose vs the 2000x5 reference, 16.4
    # mm) plus how far PARSEC's own filter lands from 2000x5 with a small budget (its 5x1
    # test run: 20.9 mm) ≈ 37 mm → 40 mm; measured at 60x5 over 5 seeds: 20.5-23.5 mm
    # (frame 0), 22.6-30.5 mm (frame 1).  No joint beyond 100 mm (no swapped limb).
    run = bench["runs"]["glpso-60x5-seed0"]
    for t in ("0", "1"):
        d = run["frames"][t]["vs_reference_mm"]["2000x5"]
        assert d["mean"] < 40.0, (t, d)
        assert d["max"] < 100.0, (t, d)
        assert set(d["per_joint"]) == set(JOINT_NAMES)
    assert set(bench["summary"]["vs_reference_mm"]["1"]) == {"2000x5", "4000x5"}
    # the body is PARSEC's own (BodyShapeParameters.txt): no stature search replaced it
    doc = tomllib.loads((Path(run["run_dir"]) / "run.toml").read_text())
    assert "body_estimate" not in doc, doc.get("body_estimate")


@needs_data
def test_overlays_written(bench):
    paths = [Path(f["overlay"]) for f in bench["runs"]["glpso-60x5-seed0"]["frames"].values()]
    paths.append(Path(bench["conversion"]["initial_pose"]["overlay"]))
    for p in paths:
        img = cv2.imread(str(p))
        assert img is not None and img.shape[1] == 1280 and img.shape[0] > 900
        red = (img[..., 2] > 150) & (img[..., 1] < 100) & (img[..., 0] < 100)
        assert red.sum() > 500, p                                 # the PARSEC body is drawn


@needs_data
def test_run_folder_holds_the_tracked_poses(bench, cap):
    from swarmcap.io.poses import read_poses_csv

    run = bench["runs"]["glpso-60x5-seed0"]
    frames, poses, _, _ = read_poses_csv(Path(run["run_dir"]) / "poses.csv")
    assert list(frames) == [0, 1]
    assert np.allclose(poses[1], run["frames"]["1"]["pose"])
    assert joint_positions(poses, cap.shape).shape == (2, 14, 3)
