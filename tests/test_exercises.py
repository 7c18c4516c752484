"""Procedural exercises (squat, jump, arm raises, turning): limits, feet, determinism, CLI."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import DOF, LOWER, UPPER
from swarmcap.errors import InputError
from swarmcap.synth.contact import _contact_points
from swarmcap.synth.exercises import EXERCISES, procedural_exercise
from swarmcap.synth.motion import build_motion


def _lowest(m) -> np.ndarray:  # type: ignore[no-untyped-def]
    pts = _contact_points(m.poses, m.extra[:, :2], m.shape)
    return pts[:, :, :2, 2].reshape(m.poses.shape[0], -1).min(axis=1)


@pytest.mark.parametrize("name", EXERCISES)
def test_exercise_limits_feet_and_determinism(name: str) -> None:
    m = procedural_exercise(name, 90, 30.0, rng=np.random.default_rng(3))
    q = m.poses
    assert q.shape == (90, 26) and m.extra.shape == (90, 7)
    assert np.all((q >= LOWER) & (q <= UPPER))
    z = _lowest(m)
    if name == "jump":
        ground = z < 1e-6
        assert ground.sum() > 45 and z.max() > 0.08          # a flight of several cm
    else:
        np.testing.assert_allclose(z, 0.0, atol=1e-9)        # a foot always on the floor
    again = procedural_exercise(name, 90, 30.0, rng=np.random.default_rng(3))
    assert np.array_equal(again.poses, q)
    other = procedural_exercise(name, 90, 30.0, rng=np.random.default_rng(4))
    assert not np.array_equal(other.poses, q)


def test_exercise_shapes_of_movement() -> None:
    sq = procedural_exercise("squat", 72, 30.0)
    hip = np.rad2deg(sq.poses[:, DOF["hip_l_flexion"]])
    assert hip[0] < 1.0 and hip.max() > 100.0                # from standing to a deep squat
    assert np.ptp(sq.poses[:, DOF["pelvis_tz"]]) > 0.3
    arms = procedural_exercise("arms", 360, 30.0)
    assert np.rad2deg(arms.poses[:, DOF["shoulder_l_abduction"]]).max() > 160.0
    assert np.rad2deg(arms.poses[:, DOF["shoulder_r_flexion"]]).max() > 160.0
    turn = procedural_exercise("turn", 96, 30.0)
    assert np.rad2deg(np.ptp(turn.poses[:, DOF["pelvis_yaw"]])) > 150.0
    assert np.ptp(turn.poses[:, DOF["pelvis_tx"]]) == 0.0   # on the spot


def test_build_motion_names_exercises_and_start(tmp_path: Path) -> None:
    m = build_motion("squat", 24, 24.0, seed=1)
    assert m.poses.shape == (24, 26)
    with pytest.raises(InputError, match="squat, jump, arms, turn"):
        build_motion("squatt", 24, 24.0)
    with pytest.raises(InputError, match="unknown exercise"):
        procedural_exercise("walk", 10, 24.0)


def test_synth_cli_exercise_and_start(tmp_path: Path) -> None:
    import subprocess
    import sys
    import tomllib

    exe = str(Path(sys.executable).with_name("swarmcap"))
    r = subprocess.run([exe, "synth", "--motion", "jump", "--frames", "3", "--size", "160x90",
                        "--no-progress", "--out", str(tmp_path / "jump")], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "procedural jump" in tomllib.loads((tmp_path / "jump" / "capture.toml").read_text()
                                              )["motion"]["source"]
    bvh = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap_bvh" / \
        "CMU_131_03_hop_scaled_m.bvh"
    if not bvh.exists():
        pytest.skip(f"shared data not available: {bvh}")
    r = subprocess.run([exe, "synth", "--motion", str(bvh), "--start", "99", "--frames", "3",
                        "--size", "160x90", "--no-progress", "--out", str(tmp_path / "late")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "past the motion's end" in r.stderr
    assert not (tmp_path / "late").exists()
