"""BVH parsing, forward kinematics, unit detection, retargeting and its errors."""

from __future__ import annotations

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
    assert res.poses.shape == (60, 26) and res.extra.shape == (60, 6)
    assert res.valid.all()
    assert res.report["rms_mm"] < 20.0
    assert np.all(np.abs(res.extra[:, :4]) < np.deg2rad(60))
