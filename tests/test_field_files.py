"""Field files that broke the readers: multi-tab TRC headers, TRC missing values as NaN,
truncated C3D, C3D with marker gaps, unknown --motion specs, typos in capture.toml and
initial_pose.toml.  Each test reproduces a reported failure (see the module docstrings of
swarmcap.io.markers, swarmcap.synth.motion_files and swarmcap.io.capture)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import DOF_NAMES, LOWER, UPPER
from swarmcap.errors import InputError
from swarmcap.io.capture import (
    CaptureInfo,
    _read_info,
    capture_toml_text,
    initial_pose_text,
    read_initial_pose,
)
from swarmcap.io.markers import read_c3d, read_markers, read_trc, trc_text, write_c3d, write_trc

GOLDEN = Path(__file__).parent / "data" / "markers"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


def _shared(rel: str) -> Path:
    p = SHARED / rel
    if not p.exists():
        pytest.skip(f"shared data not available: {p}")
    return p


# ------------------------------------------------------------------------------------- TRC
def test_trc_header_values_separated_by_several_tabs_and_spaces() -> None:
    # keys single-tab separated, values padded with tabs and spaces (OpenSim example style);
    # the old reader paired them cell by cell: "Units must be mm, cm or m, got '3'"
    m = read_trc(GOLDEN / "multitab.trc")
    assert m.names == ("R.ASIS", "L ASIS")  # a name line split on tabs keeps the space
    assert m.fps == 60.0 and m.first_frame == 1 and m.xyz.shape == (3, 2, 3)
    # mm, Y up: file (100, 1000, 50) mm → world (Z, X, Y) = (0.05, 0.1, 1.0) m
    np.testing.assert_allclose(m.xyz[0, 0], [0.05, 0.1, 1.0])
    np.testing.assert_allclose(m.xyz[2, 0], [0.052, 0.102, 1.002])
    # blank cells (row 2) and nan/NaN cells (row 3, with a trailing tab) are missing
    assert np.isnan(m.xyz[1:, 1]).all() and np.isfinite(m.xyz[:, 0]).all()


def test_real_opensim_trc_reads() -> None:
    m = read_trc(_shared("mocap_trc_opensim/Gait2354_Simbody__subject01_walk1.trc"))
    assert len(m.names) == 41 and m.n_frames == 151 and m.fps == 60.0


def test_trc_writes_missing_values_as_nan(tmp_path: Path) -> None:
    xyz = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) / 10
    xyz[0, 2] = np.nan          # the last marker of a row: its cells end the line
    xyz[1, 0, 1] = np.nan
    write_trc(tmp_path / "a.trc", ["A", "B", "C"], xyz, 50.0)
    lines = (tmp_path / "a.trc").read_text().splitlines()
    for row in lines[6:]:
        # OpenSim's TRCFileAdapter: tokens split on tabs, exactly 2 + 3 M, none empty
        cells = row.split("\t")
        assert len(cells) == 2 + 3 * 3 and all(cells)
    assert lines[6].endswith("\tNaN\tNaN\tNaN")
    assert all(math.isnan(float(c)) for c in lines[6].split("\t")[-3:])  # as std::stod
    back = read_trc(tmp_path / "a.trc")
    np.testing.assert_array_equal(np.isnan(back.xyz), np.isnan(xyz))
    np.testing.assert_allclose(back.xyz, xyz, atol=1e-6, equal_nan=True)


def test_golden_trc_uses_nan_cells() -> None:
    text = (GOLDEN / "tiny.trc").read_text()
    assert "\tNaN\tNaN\tNaN\n" in text and "\t\t\n" not in text.split("\n", 5)[5]


def test_trc_text_refuses_names_with_tabs() -> None:
    with pytest.raises(ValueError, match="tabs"):
        trc_text(["A\tB"], np.zeros((1, 1, 3)), 10.0)


def test_trc_short_row_and_truncated_file(tmp_path: Path) -> None:
    text = (GOLDEN / "tiny.trc").read_text()
    lines = text.splitlines()
    (tmp_path / "short.trc").write_text("\n".join(lines[:-1] + ["3\t0.02\t0.1\t0.2"]) + "\n")
    with pytest.raises(InputError, match=r"line 9: 4 tab-separated cells, expected 8"):
        read_trc(tmp_path / "short.trc")
    (tmp_path / "cut.trc").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(InputError, match=r"NumFrames promises 3 frames, file holds 2 "
                                         r"\(truncated\?\)"):
        read_trc(tmp_path / "cut.trc")


@pytest.mark.parametrize("cell, match", [("inf", "not a finite number"),
                                         ("1e999", "not a finite number"),
                                         ("abc", "'abc' is not a number")])
def test_trc_bad_cells(tmp_path: Path, cell: str, match: str) -> None:
    lines = (GOLDEN / "tiny.trc").read_text().splitlines()
    cells = lines[6].split("\t")
    cells[3] = cell
    lines[6] = "\t".join(cells)
    (tmp_path / "bad.trc").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=match):
        read_trc(tmp_path / "bad.trc")


@pytest.mark.parametrize("make", ["missing", "folder", "binary"])
def test_trc_unreadable(tmp_path: Path, make: str) -> None:
    p = tmp_path / "x.trc"
    if make == "folder":
        p.mkdir()
    elif make == "binary":
        p.write_bytes(b"\x00\xff\x10" * 50)
    with pytest.raises(InputError, match="x.trc"):
        read_markers(p)


# ------------------------------------------------------------------------------------- C3D
def _c3d(tmp_path: Path, frames: int = 40) -> Path:
    rng = np.random.default_rng(1)
    xyz = rng.uniform(-1, 1, size=(frames, 4, 3)) + [0.0, 0.0, 1.0]
    p = tmp_path / "full.c3d"
    write_c3d(p, ["A", "B", "C", "D"], xyz, 100.0)
    return p


def test_truncated_c3d_is_an_error(tmp_path: Path) -> None:
    full = _c3d(tmp_path)
    assert read_c3d(full).n_frames == 40
    data = full.read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[:len(data) - 1000])  # about 15 frames of 64 bytes gone
    with pytest.raises(InputError, match=r"header promises 40 frames, file holds \d+ "
                                         r"\(truncated\?\)"):
        read_c3d(cut)


def test_truncated_real_c3d_is_an_error(tmp_path: Path) -> None:
    src = _shared("mocap_c3d/ezc3d_Qualisys_fullbody_walk.c3d").read_bytes()
    cut = tmp_path / "q.c3d"
    cut.write_bytes(src[:14336 + 23 * 3640 + 100])  # parameters + 23 of 340 frames
    with pytest.raises(InputError, match=r"header promises 340 frames, file holds 23 "
                                         r"\(truncated\?\)"):
        read_c3d(cut)


def test_tiny_c3d_cut_into_its_data(tmp_path: Path) -> None:
    data = (GOLDEN / "tiny.c3d").read_bytes()
    p = tmp_path / "t.c3d"
    p.write_bytes(data[:1536 + 50])  # 3 frames × 2 points × 16 bytes = 96 bytes of data
    with pytest.raises(InputError, match=r"header promises 3 frames, file holds 1"):
        read_c3d(p)


@pytest.mark.parametrize("blob, match", [
    (b"", "not a C3D file"),
    (b"hello world" * 100, "not a C3D file"),
    (bytes([2, 0x50]) + bytes(510), "parameter section .* beyond the end"),
    (bytes([2, 0x50]) + bytes(510) + bytes([1, 0x50, 1, 99]) + bytes(508), "processor type"),
])
def test_c3d_garbage(tmp_path: Path, blob: bytes, match: str) -> None:
    p = tmp_path / "g.c3d"
    p.write_bytes(blob)
    with pytest.raises(InputError, match=match):
        read_c3d(p)


def test_c3d_folder_and_missing(tmp_path: Path) -> None:
    (tmp_path / "d.c3d").mkdir()
    with pytest.raises(InputError, match="cannot read C3D"):
        read_c3d(tmp_path / "d.c3d")
    with pytest.raises(InputError, match="cannot read C3D"):
        read_c3d(tmp_path / "none.c3d")


def test_c3d_broken_parameter_chain(tmp_path: Path) -> None:
    # ezc3d segfaults on a negative dimension count; it must never see such a file
    data = bytearray((GOLDEN / "tiny.c3d").read_bytes())
    i = data.find(b"USED") + 4 + 2 + 1  # name, offset to next, data type → dimensions
    data[i] = 0xED                      # -19 dimensions
    p = tmp_path / "neg.c3d"
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match="-19 dimensions"):
        read_c3d(p)


# ------------------------------------------------------------------------ motion with gaps
def test_fill_ik_gaps_cuts_ends_and_bridges_short_gaps() -> None:
    from swarmcap.synth.motion_files import fill_ik_gaps

    T = 30
    q = np.zeros((T, 26)) + np.arange(T)[:, None] * 0.01
    e = np.zeros((T, 7))
    q[:3] = np.nan
    e[:3] = np.nan
    q[10:13] = np.nan      # 3 frames = 0.03 s at 100 Hz: bridged
    q[-2:] = np.nan
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        q2, e2, (lo, hi) = fill_ik_gaps(q, e, 100.0, "walk.c3d")
    msgs = [str(w.message) for w in got]
    assert (lo, hi) == (3, 27) and q2.shape == (25, 26) and np.isfinite(q2).all()
    assert len(msgs) == 2 and all("\n" not in m for m in msgs)
    assert "frames 0-2, 28-29" in msgs[0] and "cut to frames 3-27" in msgs[0]
    assert "frames 10-12" in msgs[1] and "interpolated" in msgs[1]
    np.testing.assert_allclose(q2[10 - 3:13 - 3, 0], [0.10, 0.11, 0.12])  # linear in joints


def test_fill_ik_gaps_yaw_takes_the_short_way() -> None:
    from swarmcap.body import DOF
    from swarmcap.synth.motion_files import fill_ik_gaps

    q = np.zeros((3, 26))
    q[0, DOF["pelvis_yaw"]] = math.pi - 0.1
    q[2, DOF["pelvis_yaw"]] = -math.pi + 0.1
    q[1] = np.nan
    with pytest.warns(UserWarning, match="frames 1 "):
        q2, _, _ = fill_ik_gaps(q, np.zeros((3, 7)), 100.0)
    assert abs(q2[1, DOF["pelvis_yaw"]] - math.pi) < 1e-9


def test_fill_ik_gaps_refuses_long_gaps() -> None:
    from swarmcap.synth.motion_files import fill_ik_gaps

    q = np.zeros((100, 26))
    q[20:50] = np.nan  # 0.3 s at 100 Hz
    with pytest.raises(InputError, match=r"frames 20-49 \(0-based; 0.30 s\).*longer than 0.25 s"):
        fill_ik_gaps(q, np.zeros((100, 7)), 100.0, "x.trc")
    with pytest.raises(InputError, match="solved none"):
        fill_ik_gaps(np.full((5, 26), np.nan), np.zeros((5, 7)), 100.0)


def test_marker_file_with_gaps_gives_a_finite_motion(tmp_path: Path) -> None:
    from swarmcap.body import MARKER_NAMES, virtual_markers
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.motion_files import load_motion_file

    gait = procedural_gait(36, 100.0)
    xyz = virtual_markers(gait.poses, gait.shape)
    xyz[:2] = np.nan          # no markers at the start: cut
    xyz[15:18] = np.nan       # 0.03 s without markers: interpolated
    write_trc(tmp_path / "g.trc", MARKER_NAMES, xyz, 100.0)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        mot = load_motion_file(tmp_path / "g.trc", n_key=8, n_alt=2)
    msgs = [str(w.message) for w in got if "inverse kinematics" in str(w.message)]
    assert len(msgs) == 2
    assert mot.n_frames == 34 and np.isfinite(mot.poses).all() and np.isfinite(mot.extra).all()
    assert mot.markers is not None and mot.markers.n_frames == 34
    assert mot.markers.first_frame == 3


def test_c3d_with_gaps_drives_synth(tmp_path: Path) -> None:
    from swarmcap.synth.motion import build_motion

    src = _shared("mocap_c3d/ezc3d_BTS_davis_walk.c3d")
    with pytest.warns(UserWarning, match=r"frames 0-311, 595-674 \(0-based, of 675\)"):
        mot = build_motion(str(src), 10, 25.0)
    assert mot.n_frames == 10 and np.isfinite(mot.poses).all() and np.isfinite(mot.extra).all()


@pytest.mark.parametrize("spec, match", [
    ("walkk", r"--motion 'walkk': not 'gait' or an exercise \(squat, jump, arms, turn\) and "
              r"not a file \(expected one of those or a \.bvh, \.c3d or \.trc file\)"),
    ("nope.bvh", r"--motion 'nope.bvh': file not found"),
])
def test_build_motion_unknown_spec(spec: str, match: str) -> None:
    from swarmcap.synth.motion import build_motion

    with pytest.raises(InputError, match=match):
        build_motion(spec, 10, 24.0)


# ---------------------------------------------------------------------------- capture.toml
def _info_dir(tmp_path: Path, text: str) -> Path:
    (tmp_path / "capture.toml").write_text(text)
    return tmp_path


def test_capture_toml_as_synth_writes_it_is_accepted(tmp_path: Path) -> None:
    info = CaptureInfo(height=1.62, mass=58.0, sex="female",
                       shape_overrides={"thigh": 0.41, "torso_breadth": 0.3}, fps=50.0,
                       cameras=("cam01", "cam02"), n_frames=12, footage="videos", seed=7,
                       generator="swarmcap synth", version="1.2.3", motion_source="gait")
    sections = {"motion": {"source": "gait", "n_frames": 12, "fps": 50.0,
                           "requested_frames": 20, "clipped": True},
                "render": {"shadows": True, "noise_sigma": 2.0, "blur_sigma": 0.5,
                           "backgrounds": "procedural"},
                "not_in_view": {"cam02": [0, 1, 2]}}
    got = _read_info(_info_dir(tmp_path, capture_toml_text(info, sections)))
    assert got is not None
    assert (got.height, got.mass, got.sex, got.fps, got.cameras, got.n_frames, got.footage,
            got.seed, got.generator, got.version, got.motion_source) == (
        1.62, 58.0, "female", 50.0, ("cam01", "cam02"), 12, "videos", 7, "swarmcap synth",
        "1.2.3", "gait")
    assert dict(got.shape_overrides) == {"thigh": 0.41, "torso_breadth": 0.3}


@pytest.mark.parametrize("text, match", [
    ("[subject]\nheigth = 1.55\n",
     r"capture.toml: \[subject\] unknown key 'heigth' \(did you mean 'height'\?\)"),
    ("[capture]\nfsp = 24\n", r"\[capture\] unknown key 'fsp' \(did you mean 'fps'\?\)"),
    ("[subjcet]\nheight = 1.6\n",
     r"unknown table \[subjcet\] at the top level \(did you mean 'subject'\?\)"),
    ("fps = 24\n", r"unknown key 'fps' at the top level"),
    ("subject = 3\n", r"\[subject\] must be a table"),
    ("[subject]\nheight = '1.7'\n", r"\[subject\] height: expected a number in m, got '1.7'"),
    ("[subject]\nheight = true\n", r"height: expected a number"),
    ("[subject]\nheight = -1.7\n", r"height must be between 0.5 and 2.5 m, got -1.7"),
    ("[subject]\nheight = 0.0\n", r"height must be between 0.5 and 2.5 m"),
    ("[subject]\nheight = 175\n", r"height must be between 0.5 and 2.5 m, got 175"),
    ("[subject]\nheight = nan\n", r"height: expected a finite number"),
    ("[subject]\nmass = -3\n", r"mass must be between 10 and 300 kg"),
    ("[subject]\nmass = 0\n", r"mass must be between 10 and 300 kg"),
    ("[subject]\nsex = 'm'\n", r"sex must be 'male' or 'female', got 'm'"),
    ("[subject]\nsex = 1\n", r"\[subject\] sex: expected text"),
    ("[subject.shape]\nthihg = 0.4\n",
     r"\[subject.shape\] unknown key 'thihg' \(did you mean 'thigh'\?\)"),
    ("[subject.shape]\nthigh = 4.0\n", r"thigh must be a length in m"),
    ("[capture]\nfps = 0\n", r"\[capture\] fps must be between"),
    ("[capture]\nfps = '24'\n", r"\[capture\] fps: expected a number in Hz"),
    ("[capture]\nn_frames = 2.5\n", r"n_frames: expected a whole number"),
    ("[capture]\nn_frames = 0\n", r"n_frames must be at least 1"),
    ("[capture]\ncameras = 'cam01'\n", r"cameras: expected a list of names"),
    ("[capture]\ncameras = ['a', 'a']\n", r"'a' is listed twice"),
    ("[capture]\nfootage = 'image'\n", r"footage must be 'images' or 'videos'.*did you mean"),
    ("[capture]\nseed = 1.5\n", r"seed: expected a whole number"),
    ("[capture\n", r"not valid TOML"),
])
def test_capture_toml_errors(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(InputError, match=match):
        _read_info(_info_dir(tmp_path, text))


def test_capture_toml_tables_of_other_modules_pass(tmp_path: Path) -> None:
    text = ("[capture]\nfps = 30\n[tracker]\nparticles = 100\nanything = 'x'\n"
            "[motion]\nsource = 'walk.c3d'\n[render]\nfoo = 1\n[not_in_view]\ncam01 = [1]\n")
    info = _read_info(_info_dir(tmp_path, text))
    assert info is not None and info.fps == 30.0 and info.motion_source == "walk.c3d"
    assert info.tables["tracker"]["particles"] == 100


def test_capture_toml_not_utf8(tmp_path: Path) -> None:
    (tmp_path / "capture.toml").write_bytes(b"[subject]\nsex = '\xff'\n")
    with pytest.raises(InputError, match="not UTF-8"):
        _read_info(tmp_path)


# ----------------------------------------------------------------------- initial_pose.toml
def _mid_pose() -> np.ndarray:
    return (LOWER + UPPER) / 2.0


def test_initial_pose_round_trip(tmp_path: Path) -> None:
    q = _mid_pose()
    (tmp_path / "p.toml").write_text(initial_pose_text(q, "test"))
    np.testing.assert_array_equal(read_initial_pose(tmp_path / "p.toml"), q)


def _pose_file(tmp_path: Path, **changes: str) -> Path:
    lines = ["[pose]"] + [f"{n} = {float(v)!r}" for n, v in zip(DOF_NAMES, _mid_pose(),
                                                                  strict=True)]
    for name, value in changes.items():
        lines = [ln for ln in lines if not ln.startswith(f"{name} =")]
        if value != "<drop>":
            lines.append(f"{name} = {value}")
    p = tmp_path / "initial_pose.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize("changes, match", [
    ({"pelvis_tx": "1e300"},
     r"\[pose\] pelvis_tx = 1e\+300 m is outside its bounds -20 to 20 m"),
    ({"knee_l_flexion": "3.5"}, r"knee_l_flexion = 3.5 rad is outside its bounds "
                                r"-0.0872665 to 2.61799 rad \(-5° to 150°\)"),
    ({"pelvis_tz": "inf"}, r"pelvis_tz: expected a finite number in m"),
    ({"pelvis_tz": "nan"}, r"pelvis_tz: expected a finite number in m"),
    ({"pelvis_tz": "true"}, r"pelvis_tz: expected a number in m, got True"),
    ({"pelvis_tz": "'1.0'"}, r"pelvis_tz: expected a number in m, got '1.0'"),
    ({"pelvis_tz": "[1.0]"}, r"pelvis_tz: expected a number"),
    ({"knee_l_flxion": "0.1"},
     r"unknown DOF 'knee_l_flxion' \(did you mean 'knee_l_flexion'\?\)"),
    ({"head_twist": "<drop>"}, r"missing DOF head_twist"),
])
def test_initial_pose_errors(tmp_path: Path, changes: dict[str, str], match: str) -> None:
    with pytest.raises(InputError, match=match):
        read_initial_pose(_pose_file(tmp_path, **changes))


def test_initial_pose_tolerance_clips_onto_the_bound(tmp_path: Path) -> None:
    hi = float(UPPER[DOF_NAMES.index("knee_l_flexion")])
    q = read_initial_pose(_pose_file(tmp_path, knee_l_flexion=repr(hi + 5e-7)))
    assert q[DOF_NAMES.index("knee_l_flexion")] == hi
    with pytest.raises(InputError, match="outside its bounds"):
        read_initial_pose(_pose_file(tmp_path, knee_l_flexion=repr(hi + 1e-5)))


def test_initial_pose_unknown_table_and_bad_files(tmp_path: Path) -> None:
    p = _pose_file(tmp_path)
    p.write_text(p.read_text() + "[poses]\nx = 1\n")
    with pytest.raises(InputError, match=r"unknown top-level key 'poses'.*did you mean 'pose'"):
        read_initial_pose(p)
    p.write_text("[pose]\npelvis_tx = \n")
    with pytest.raises(InputError, match="not valid TOML"):
        read_initial_pose(p)
    with pytest.raises(InputError, match="cannot read"):
        read_initial_pose(tmp_path)


def test_side_bend_of_a_marker_trial_is_rendered(tmp_path: Path) -> None:
    """A trial whose trunk bends sideways: the IK's lateral bend reaches the renderer's
    ``spine_lateral_bend`` (and a fit without it leaves the renderer's at 0)."""
    from swarmcap.body import MARKER_NAMES
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.motion_files import load_motion_file
    from swarmcap.synth.motion_record import EXTRA
    from swarmcap.synth.surface import surface_markers

    gait = procedural_gait(24, 60.0)
    k = EXTRA["spine_lateral_bend"]
    extra = gait.extra.copy()
    extra[:, k] = 0.35 * np.sin(np.linspace(0.0, np.pi, 24))
    xyz = np.stack([surface_markers(gait.shape, q, e) for q, e in zip(gait.poses, extra,
                                                                        strict=True)])
    write_trc(tmp_path / "bend.trc", MARKER_NAMES, xyz, 60.0)
    mot = load_motion_file(tmp_path / "bend.trc", n_key=8, n_alt=2)
    assert mot.extra.shape == (24, 7)
    err = np.rad2deg(np.abs(mot.extra[:, k] - extra[:, k]))
    assert np.median(err) < 3.0 and err.max() < 6.0, err
    flat = load_motion_file(tmp_path / "bend.trc", n_key=8, n_alt=2, lateral_bend=False)
    assert not flat.extra[:, k].any()
