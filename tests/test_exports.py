"""Exports read back by independent readers: BVH (bvhio), C3D (ezc3d), TRC (a strict reader of
OpenSim's format, written here from its specification), MOT columns and time; and the run's own
files keeping the capture's frame numbers."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import JOINT_NAMES
from swarmcap.cli import main
from swarmcap.io.exports import WORLD_TO_Y_UP, bvh_joint_positions, load_run

FRAMES = "10:14"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of frames 10..13 of a 16-frame synthetic walk."""
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    root = tmp_path_factory.mktemp("exp")
    cap = root / "walk"
    write_capture(cap, build_motion("gait", 16, 24.0, seed=2), paper_rig((240, 135)), seed=2,
                  settings=RenderSettings())
    run = root / "run"
    assert main(["track", str(cap), "--particles", "30", "--iterations", "3", "--frames",
                 FRAMES, "--no-progress", "--overlay-every", "0", "--out", str(run)]) == 0
    return run


def strict_trc(path: Path) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Read a TRC as OpenSim's TRCFileAdapter does: tab-separated, 8 metadata keys, the name line
    (empty cells dropped) giving NumMarkers + 2 labels, X1..Zn labels, rows of exactly
    2 + 3·NumMarkers cells; returns names, Frame#, Time, xyz (file axes)."""
    lines = path.read_text().split("\n")
    assert lines[0].split("\t")[0] == "PathFileType"
    keys = [k for k in lines[1].split("\t") if k]
    assert keys == ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                    "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"]
    vals = [v for v in lines[2].split("\t") if v]
    meta = dict(zip(keys, vals, strict=True))
    n = int(meta["NumMarkers"])
    labels = [c for c in lines[3].split("\t") if c]
    assert labels[:2] == ["Frame#", "Time"] and len(labels) == n + 2
    assert lines[3].endswith("\t\t\t"), "each name is followed by three tabs"
    xyz_labels = [c for c in lines[4].split("\t") if c]
    assert xyz_labels == [f"{a}{i}" for i in range(1, n + 1) for a in "XYZ"]
    rows = [ln for ln in lines[5:] if ln.strip()]
    assert len(rows) == int(meta["NumFrames"])
    fr, tm, data = [], [], []
    for r in rows:
        cells = r.split("\t")
        assert len(cells) == 2 + 3 * n, "OpenSim demands 2 + 3 N cells per row"
        fr.append(int(cells[0]))
        tm.append(float(cells[1]))
        data.append([float(c) for c in cells[2:]])  # float("NaN") is what std::stod reads too
    return labels[2:], np.array(fr), np.array(tm), np.array(data).reshape(len(rows), n, 3)


def test_run_files_keep_the_capture_frames(run_dir: Path) -> None:
    names, fr, tm, xyz = strict_trc(run_dir / "joints.trc")
    assert fr.tolist() == [11, 12, 13, 14]  # capture frames 10..13, Frame# 1-based
    np.testing.assert_allclose(tm, np.arange(10, 14) / 24.0, atol=1e-6)
    assert names == [*JOINT_NAMES, "Nose", "LBigToe", "LSmallToe", "LHeel", "RBigToe",
                     "RSmallToe", "RHeel"]
    names_m, fr_m, tm_m, _ = strict_trc(run_dir / "markers.trc")
    assert fr_m.tolist() == fr.tolist() and len(names_m) == 39
    import ezc3d

    c = ezc3d.c3d(str(run_dir / "markers.c3d"))
    assert c["header"]["points"]["first_frame"] == 10  # ezc3d counts from 0: header word 11
    assert c["parameters"]["TRIAL"]["ACTUAL_START_FIELD"]["value"][0] == 11


def test_bvh_read_by_bvhio(run_dir: Path, tmp_path: Path) -> None:
    bvhio = pytest.importorskip("bvhio", reason="bvhio is in the test extras")
    assert main(["export", str(run_dir), "--format", "bvh", "--out", str(tmp_path / "a.bvh")]) == 0
    root = bvhio.readAsHierarchy(str(tmp_path / "a.bvh"))
    data = load_run(run_dir)
    truth = bvh_joint_positions(data)
    import glm

    names = {j.Name: j for j, _, _ in root.layout()}
    assert set(names) == {"Hips", "Spine", "Head", "LeftArm", "LeftForeArm", "RightArm",
                          "RightForeArm", "LeftUpLeg", "LeftLeg", "RightUpLeg", "RightLeg"}
    # end sites: bvhio re-orients its joints, so a joint's BVH rotation is its world rotation
    # relative to the rest pose's
    ends = {j.Name: j.EndSite for j, _, _ in bvhio.readAsBvh(str(tmp_path / "a.bvh")).Root.layout()
            if j.Name in ("Head", "LeftForeArm", "RightForeArm", "LeftLeg", "RightLeg")}
    root.loadRestPose()
    rest = {n: glm.quat(names[n].RotationWorld) for n in ends}
    worst, n_cmp = 0.0, 0
    for k in range(len(data.frames)):
        root.loadPose(k)
        for name, joint in names.items():
            p = np.array(joint.PositionWorld)
            worst = max(worst, float(np.linalg.norm(p - WORLD_TO_Y_UP @ truth[name][k])))
            n_cmp += 1
        for name, off in ends.items():
            j = names[name]
            tip = j.PositionWorld + (j.RotationWorld * glm.inverse(rest[name])) * off
            want = WORLD_TO_Y_UP @ truth[f"{name}_end"][k]
            worst = max(worst, float(np.linalg.norm(np.array(tip) - want)))
            n_cmp += 1
    assert n_cmp == 16 * len(data.frames)
    assert worst < 1e-3, worst  # within 1 mm
    # and joints.trc (both Y up in the same axes): every one of its 14 joint centres is a BVH
    # joint or end site
    as_bvh = {"Neck": "Head", "Head": "Head_end", "LShoulder": "LeftArm",
              "LElbow": "LeftForeArm", "LWrist": "LeftForeArm_end", "RShoulder": "RightArm",
              "RElbow": "RightForeArm", "RWrist": "RightForeArm_end", "LHip": "LeftUpLeg",
              "LKnee": "LeftLeg", "LAnkle": "LeftLeg_end", "RHip": "RightUpLeg",
              "RKnee": "RightLeg", "RAnkle": "RightLeg_end"}
    tnames, _, _, txyz = strict_trc(run_dir / "joints.trc")
    for k in range(len(data.frames)):
        root.loadPose(k)
        for jn, bn in as_bvh.items():
            if bn.endswith("_end"):
                j = names[bn[:-4]]
                p = j.PositionWorld + (j.RotationWorld * glm.inverse(rest[bn[:-4]])) * ends[
                    bn[:-4]]
            else:
                p = names[bn].PositionWorld
            d = np.linalg.norm(np.array(p) - txyz[k, tnames.index(jn)])
            assert d < 1e-3, (jn, k, d)
    # joint centres of joints.trc: the knees and ankles are BVH joints and end sites
    _, _, _, xyz = strict_trc(run_dir / "joints.trc")
    root.loadPose(2)
    knee = np.array(names["LeftLeg"].PositionWorld)
    np.testing.assert_allclose(knee, xyz[2, JOINT_NAMES.index("LKnee")], atol=1e-3)
    # upright: the head above the hips in every frame (Y up)
    for k in range(len(data.frames)):
        root.loadPose(k)
        assert names["Head"].PositionWorld[1] > names["Hips"].PositionWorld[1] + 0.3


def test_bvh_in_centimetres(run_dir: Path, tmp_path: Path) -> None:
    assert main(["export", str(run_dir), "--format", "bvh", "--units", "cm", "--out",
                 str(tmp_path / "c.bvh")]) == 0
    text = (tmp_path / "c.bvh").read_text()
    first = text.split("Frame Time:")[1].split("\n")[1].split()
    assert 50 < float(first[1]) < 150  # the pelvis height in cm


def test_mot_columns_and_time(run_dir: Path, tmp_path: Path) -> None:
    assert main(["export", str(run_dir), "--format", "mot", "--out", str(tmp_path / "r.mot")]) == 0
    for f in ("r.mot", "r_angles.mot"):
        text = (tmp_path / f).read_text().split("\n")
        head = {ln.split("=")[0]: ln.split("=")[1] for ln in text if "=" in ln}
        i = text.index("endheader")
        cols = text[i + 1].split("\t")
        rows = [r.split("\t") for r in text[i + 2:] if r.strip()]
        assert head["inDegrees"] == "yes" and int(head["nRows"]) == len(rows) == 4
        assert int(head["nColumns"]) == len(cols) and cols[0] == "time"
        np.testing.assert_allclose([float(r[0]) for r in rows], np.arange(10, 14) / 24.0,
                                   atol=1e-6)
    data = load_run(run_dir)
    cols = (tmp_path / "r_angles.mot").read_text().split("endheader\n")[1].split("\n")[0]
    assert "knee_angle_r" in cols.split("\t") and "hip_adduction_l" in cols.split("\t")
    rows = (tmp_path / "r.mot").read_text().split("endheader\n")[1].split("\n")
    knee = float(rows[1].split("\t")[rows[0].split("\t").index("knee_l_flexion")])
    assert math.isclose(knee, math.degrees(data.poses[0, 21]), abs_tol=1e-4)


@pytest.mark.parametrize("fmt", ["json", "csv", "trc", "c3d"])
def test_other_formats(run_dir: Path, tmp_path: Path, fmt: str) -> None:
    assert main(["export", str(run_dir), "--format", fmt, "--out",
                 str(tmp_path / f"x.{fmt}")]) == 0
    if fmt == "json":
        import json

        d = json.loads((tmp_path / "x.json").read_text())
        assert d["frames"] == [10, 11, 12, 13] and len(d["poses"]) == 4
    elif fmt == "csv":
        lines = (tmp_path / "x.csv").read_text().splitlines()
        assert lines[0].startswith("frame,time,pelvis_tx") and lines[1].startswith("10,")
    elif fmt == "trc":
        strict_trc(tmp_path / "x_joints.trc")
        strict_trc(tmp_path / "x_markers.trc")
    else:
        import ezc3d

        assert ezc3d.c3d(str(tmp_path / "x_markers.c3d"))["header"]["points"]["first_frame"] \
            == 10


def test_export_bad_input(run_dir: Path, tmp_path: Path) -> None:
    assert main(["export", str(run_dir), "--format", "fbx"]) == 2
    assert main(["export", str(tmp_path), "--format", "bvh"]) == 2
    assert main(["export", str(run_dir), "--format", "bvh", "--units", "km"]) == 2
    doc = tomllib.loads((run_dir / "run.toml").read_text())
    assert doc["tracker"]["start"] == 10
