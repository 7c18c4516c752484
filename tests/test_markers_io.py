"""Marker file IO: golden TRC/C3D files, round trips, the real files of ../shared/data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.errors import InputError
from swarmcap.io.markers import (
    MarkerData,
    read_c3d,
    read_markers,
    read_trc,
    trc_text,
    write_c3d,
    write_trc,
)

GOLDEN = Path(__file__).parent / "data" / "markers"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
NAMES = ("LASI", "C7")
XYZ = np.array([[[0.1, 0.2, 0.3], [1.0, -0.5, 0.02]],
                [[0.11, 0.21, 0.31], [np.nan, np.nan, np.nan]],
                [[0.12, 0.22, 0.33], [1.02, -0.5, 0.0]]])


def _shared(rel: str) -> Path:
    p = SHARED / rel
    if not p.exists():
        pytest.skip(f"shared data not available: {p}")
    return p


def test_trc_writer_matches_golden_file() -> None:
    expected = (GOLDEN / "tiny.trc").read_text(encoding="utf-8")
    assert trc_text(NAMES, XYZ, 100.0, first_frame=1, file_name="tiny.trc") == expected


def test_golden_trc_reads_back() -> None:
    m = read_trc(GOLDEN / "tiny.trc")
    assert m.names == NAMES and m.fps == 100.0 and m.first_frame == 1
    np.testing.assert_allclose(m.xyz, XYZ, atol=1e-6, equal_nan=True)


def test_golden_c3d_reads_back() -> None:
    m = read_c3d(GOLDEN / "tiny.c3d")
    assert m.names == NAMES and m.fps == 100.0
    np.testing.assert_allclose(m.xyz, XYZ, atol=1e-4, equal_nan=True)


def test_trc_round_trip_with_nan(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    xyz = rng.uniform(-5, 5, size=(7, 4, 3))
    xyz[2, 1] = np.nan
    xyz[5, :] = np.nan
    write_trc(tmp_path / "a.trc", ["A", "B", "C", "D"], xyz, 60.0, first_frame=5)
    m = read_markers(tmp_path / "a.trc")
    assert m.first_frame == 5 and m.fps == 60.0 and m.xyz.shape == (7, 4, 3)
    np.testing.assert_array_equal(np.isnan(m.xyz), np.isnan(xyz))
    np.testing.assert_allclose(m.xyz, xyz, atol=1e-6, equal_nan=True)


def test_c3d_round_trip_with_nan(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    xyz = rng.uniform(-5, 5, size=(6, 3, 3))
    xyz[1, 2] = np.nan
    write_c3d(tmp_path / "a.c3d", ["A", "B", "C"], xyz, 200.0)
    m = read_markers(tmp_path / "a.c3d")
    assert m.names == ("A", "B", "C") and m.fps == 200.0
    np.testing.assert_array_equal(np.isnan(m.xyz), np.isnan(xyz))
    np.testing.assert_allclose(m.xyz, xyz, atol=1e-4, equal_nan=True)


def test_trc_millimetres_and_y_up(tmp_path: Path) -> None:
    text = (GOLDEN / "tiny.trc").read_text().replace("\tm\t", "\tmm\t")
    (tmp_path / "mm.trc").write_text(text)
    m = read_trc(tmp_path / "mm.trc")
    np.testing.assert_allclose(m.xyz, XYZ * 1e-3, atol=1e-9, equal_nan=True)
    # file (X, Y, Z) = world (Y, Z, X): line 1's first triple is world (0.1, 0.2, 0.3)
    first = text.splitlines()[6].split("\t")[2:5]
    assert [float(v) for v in first] == [0.2, 0.3, 0.1]


def test_c3d_y_up_option(tmp_path: Path) -> None:
    write_c3d(tmp_path / "a.c3d", NAMES, XYZ, 100.0)
    m = read_c3d(tmp_path / "a.c3d", up_axis="y")
    np.testing.assert_allclose(m.xyz, XYZ[..., [2, 0, 1]], atol=1e-4, equal_nan=True)


def test_bad_marker_inputs(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="unknown marker file type"):
        read_markers(tmp_path / "x.csv")
    (tmp_path / "bad.trc").write_text(
        "PathFileType\t4\nDataRate\tUnits\nabc\tm\nFrame#\tTime\tA\n\t\tX1\n")
    with pytest.raises(InputError, match="DataRate"):
        read_trc(tmp_path / "bad.trc")
    with pytest.raises(ValueError, match="xyz"):
        MarkerData(("A",), np.zeros((2, 2, 3)), 10.0)


@pytest.mark.parametrize("rel, n_markers, n_frames, fps", [
    ("mocap_c3d/ezc3d_Qualisys_fullbody_walk.c3d", 55, 340, 200.0),
    ("mocap_c3d/ktk_vicon_nexus_PiG_lowerbody_walk.c3d", 18, 221, 100.0),
    ("mocap_c3d/ezc3d_BTS_davis_walk.c3d", 22, 675, 100.0),
    ("mocap_c3d/c3dorg_sample01_Eb015pi_walk.c3d", 26, 450, 50.0),
    ("mocap_trc_opensim/Gait2354_Simbody__subject01_walk1.trc", 41, 151, 60.0),
    ("mocap_trc_opensim/Gait2354_Simbody__subject01_static.trc", 49, 300, 60.0),
])
def test_real_marker_files(rel: str, n_markers: int, n_frames: int, fps: float) -> None:
    m = read_markers(_shared(rel))
    assert len(m.names) == n_markers and m.n_frames == n_frames and m.fps == fps
    # Z up in metres: the median marker is between 0.2 and 1.3 m above the floor
    assert 0.2 < float(np.nanmedian(m.xyz[..., 2])) < 1.3


def test_real_file_labels() -> None:
    q = read_markers(_shared("mocap_c3d/ezc3d_Qualisys_fullbody_walk.c3d"))
    assert {"L_IAS", "R_IPS", "SNJ", "CV7", "L_HDF", "R_FCC", "L_SAJ"} <= set(q.names)
    assert q.first_frame == 704
    v = read_markers(_shared("mocap_c3d/ktk_vicon_nexus_PiG_lowerbody_walk.c3d"))
    assert v.names[:4] == ("LASI", "RASI", "LPSI", "RPSI") and "LKJC" not in v.names
    t = read_markers(_shared("mocap_trc_opensim/Gait2354_Simbody__subject01_walk1.trc"))
    assert t.names[0] == "R.ASIS" and t.names[-1] == "Top.Head"
