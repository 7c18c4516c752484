"""BVH parsing, forward kinematics, unit detection, retargeting and its errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from swarmcap.errors import InputError
from swarmcap.io.bvh import BvhData, bvh_positions, detect_units, read_bvh, retarget_bvh

TINY = Path(__file__).parent / "data" / "markers" / "tiny.bvh"
SHARED_BVH = (Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap_bvh"
              / "PyMO_AV_8Walk_Meredith_HVHA_Rep1.bvh")


def test_tiny_bvh_parse_and_fk() -> None:
    b = read_bvh(TINY)
    assert b.names == ("Hips", "Chest", "Chest_End")
    assert b.n_frames == 2 and b.fps == pytest.approx(2.0)
    X = bvh_positions(b, units="cm")
    # frame 0: straight up the file's Y = world Z; root at file (1, 40, 2) cm -> world (2, 1, 40)
    np.testing.assert_allclose(X[0], [[0.02, 0.01, 0.40], [0.02, 0.01, 0.50],
                                      [0.02, 0.01, 0.55]], atol=1e-12)
    # frame 1: root Zrot 90 (file Y -> -X), chest Xrot 90 (then Y -> Z), channel order Z X Y
    np.testing.assert_allclose(X[1], [[0.02, 0.01, 0.40], [0.02, -0.09, 0.40],
                                      [0.07, -0.09, 0.40]], atol=1e-12)


def test_bad_bvh(tmp_path: Path) -> None:
    (tmp_path / "x.bvh").write_text("HIERARCHY\nROOT A\n{\n OFFSET 0 0\n")
    with pytest.raises(InputError, match="OFFSET"):
        read_bvh(tmp_path / "x.bvh")
    text = TINY.read_text().replace("Frames: 2", "Frames: 5")
    (tmp_path / "y.bvh").write_text(text)
    with pytest.raises(InputError, match="Frames says 5"):
        read_bvh(tmp_path / "y.bvh")


def test_unknown_joints_give_clear_message() -> None:
    b = read_bvh(TINY)
    with pytest.raises(InputError) as exc:
        retarget_bvh(b, units="cm")
    msg = str(exc.value)
    assert "LeftUpLeg (hip)" in msg and "RightHand (wrist)" in msg and "Chest" not in msg.split(
        "unrecognised")[0]


def _shared_bvh() -> BvhData:
    if not SHARED_BVH.exists():
        pytest.skip(f"shared data not available: {SHARED_BVH}")
    return read_bvh(SHARED_BVH)


def test_shared_bvh_units_and_size() -> None:
    b = _shared_bvh()
    assert b.n_frames == 1064 and b.fps == pytest.approx(120.0, rel=1e-3)
    assert detect_units(b) == "in"
    X = bvh_positions(b)
    hips = X[:, b.names.index("Hips")]
    assert 0.8 < float(np.median(hips[:, 2])) < 1.0  # 35.5 in
    assert float(np.ptp(X[..., 2].max(axis=1))) < 0.2  # the head stays at head height


def test_shared_bvh_retarget() -> None:
    b = _shared_bvh()
    short = BvhData(b.names, b.parents, b.offsets, b.channels, b.motion[:60], b.frame_time,
                    b.source)
    res = retarget_bvh(short, n_key=12, n_alt=4)
    assert res.poses.shape == (60, 26) and res.extra.shape == (60, 7)
    assert res.valid.all()
    assert res.report["rms_mm"] < 20.0
    assert np.all(np.abs(res.extra[:, :4]) < np.deg2rad(60))


def test_zero_offset_joints_and_sided_hips_map_where_they_sit() -> None:
    """CMU-style skeletons: ``LHipJoint`` and ``lowerneck`` sit at their parent (zero offset)
    and must not stand for the hip and the neck; ``LeftHip`` is the hip joint."""
    from swarmcap.body.shape import shape_from_height
    from swarmcap.ik.markersets import map_bvh_joint

    shape = shape_from_height(1.75)
    names = {"Hips", "LHipJoint", "LeftHip", "LeftKnee", "lowerneck", "Neck"}
    assert map_bvh_joint("LeftHip", names, shape).landmark == "JC_HIP"
    assert map_bvh_joint("LeftHip", names, shape).segment == "thigh_l"
    names2 = ("Hips", "LHipJoint", "LeftHip", "LeftKnee", "LeftAnkle", "RHipJoint", "RightHip",
              "RightKnee", "RightAnkle", "Chest", "lowerneck", "Neck", "Head", "LeftShoulder",
              "LeftElbow", "LeftWrist", "RightShoulder", "RightElbow", "RightWrist")
    parent = {"LHipJoint": "Hips", "LeftHip": "LHipJoint", "LeftKnee": "LeftHip",
              "LeftAnkle": "LeftKnee", "RHipJoint": "Hips", "RightHip": "RHipJoint",
              "RightKnee": "RightHip", "RightAnkle": "RightKnee", "Chest": "Hips",
              "lowerneck": "Chest", "Neck": "lowerneck", "Head": "Neck",
              "LeftShoulder": "lowerneck", "LeftElbow": "LeftShoulder",
              "LeftWrist": "LeftElbow", "RightShoulder": "lowerneck",
              "RightElbow": "RightShoulder", "RightWrist": "RightElbow"}
    off = {"LHipJoint": (0, 0, 0), "LeftHip": (0.09, -0.08, 0), "LeftKnee": (0, -0.42, 0),
           "LeftAnkle": (0, -0.42, 0), "RHipJoint": (0, 0, 0), "RightHip": (-0.09, -0.08, 0),
           "RightKnee": (0, -0.42, 0), "RightAnkle": (0, -0.42, 0), "Chest": (0, 0.3, 0),
           "lowerneck": (0, 0, 0), "Neck": (0, 0.2, 0), "Head": (0, 0.12, 0),
           "LeftShoulder": (0.18, 0.15, 0), "LeftElbow": (0, -0.28, 0),
           "LeftWrist": (0, -0.26, 0), "RightShoulder": (-0.18, 0.15, 0),
           "RightElbow": (0, -0.28, 0), "RightWrist": (0, -0.26, 0)}
    parents = np.array([-1] + [names2.index(parent[n]) for n in names2[1:]])
    offsets = np.array([(0, 0, 0)] + [off[n] for n in names2[1:]], dtype=float)
    chans = tuple(("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
                  if j == 0 else ("Zrotation", "Xrotation", "Yrotation")
                  for j in range(len(names2)))
    motion = np.zeros((30, 6 + 3 * (len(names2) - 1)))
    motion[:, 1] = 0.95
    motion[:, 6 + 3 * names2.index("LeftKnee") + 1] = np.linspace(0, 40, 30)  # knee bends
    b = BvhData(names2, parents, offsets, chans, motion, 1 / 30, "cmu-like")
    res = retarget_bvh(b, units="m", n_key=8, n_alt=3)
    used = res.report["markers_used"]
    for n in ("LHipJoint", "RHipJoint", "lowerneck"):
        assert used[n]["method"] != "joint", n          # no landmark of its own
    assert used["LeftHip"]["landmark"] == "JC_HIP" and used["Neck"]["landmark"] == "JC_NECK"
    assert res.report["rms_mm"] < 15.0


def test_cmu_hop_retarget_within_15mm() -> None:
    """A non-walking motion (a hop from the CMU database) through ``swarmcap ik`` as users run
    it: ≤ 15 mm RMS over the joints that have a place of their own."""
    import subprocess
    import sys
    import tempfile

    src = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap_bvh" / \
        "CMU_131_03_hop_scaled_m.bvh"
    if not src.exists():
        pytest.skip(f"shared data not available: {src}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ik"
        exe = Path(sys.executable).with_name("swarmcap")
        r = subprocess.run([str(exe), "ik", str(src), "--out", str(out)], capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        rep = json.loads((out / "ik.json").read_text())
    b = read_bvh(src)
    own = [n for j, n in enumerate(b.names)
           if b.parents[j] < 0 or np.linalg.norm(b.offsets[j]) > 1e-9]
    per = rep["per_marker"]
    rms = float(np.sqrt(np.mean([per[n] ** 2 for n in own if per.get(n) is not None])))
    assert rep["n_frames"] == b.n_frames and not rep["invalid_frames"]
    assert rms <= 15.0, rms
    assert per["LeftHip"] < 25.0 and per["Neck"] < 15.0
