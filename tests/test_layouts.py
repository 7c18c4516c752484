"""Folders as users have them (swarmcap.io.layouts): Pose2Sim, FreeMoCap, anipose, read in place."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import pytest

from conftest import pose2sim_session
from swarmcap.errors import InputError
from swarmcap.io.capture import open_capture
from swarmcap.io.layouts import LayoutWarning, find_layout, match_cameras

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
P2S = SHARED / "pose2sim_demo"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3-camera synthetic capture with video footage (96×64, 3 frames)."""
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import procedural_gait
    from swarmcap.synth.rigs import ring_rig

    out = tmp_path_factory.mktemp("lay") / "cap"
    write_capture(out, procedural_gait(3, 24.0), ring_rig(3, size=(96, 64)), seed=1, video=True)
    return out


def _read_only_tree(root: Path) -> dict[str, float]:
    return {str(p.relative_to(root)): p.stat().st_mtime for p in root.rglob("*")}


def test_match_cameras_rules(tmp_path: Path) -> None:
    files = [tmp_path / f"{n}.mp4" for n in ("cam01", "cam02", "cam03")]
    pairs, note = match_cameras(["cam01", "cam02", "cam03"], files, "x")
    assert note is None and [p.name for _, p in pairs] == ["cam01.mp4", "cam02.mp4", "cam03.mp4"]
    pairs, note = match_cameras(["cam_03", "cam_01", "cam_02"], files, "x")
    assert [(n, p.name) for n, p in pairs] == [("cam_03", "cam03.mp4"), ("cam_01", "cam01.mp4"),
                                               ("cam_02", "cam02.mp4")]
    assert note is not None and "by name" in note and "cam03.mp4 → cam_03" in note
    pairs, note = match_cameras(["A", "B", "C"], files, "x")  # names say nothing: sorted order
    assert [p.name for _, p in pairs] == ["cam01.mp4", "cam02.mp4", "cam03.mp4"]
    assert note is not None and "sorted order" in note
    fm = [tmp_path / f"Camera_00{i}_synchronized.mp4" for i in range(3)]
    pairs, note = match_cameras(["Camera_000", "Camera_001", "Camera_002"], fm, "x")
    assert [p.name for _, p in pairs] == [f.name for f in fm]
    with pytest.raises(InputError, match="2 video"):
        match_cameras(["a", "b", "c"], files[:2], "x")
    pairs, _ = match_cameras(["A", "B", "C"], [tmp_path / f"vid-cam{x}.avi" for x in "CAB"], "x",
                             regex=r"cam([A-Z])")
    assert [(n, p.name) for n, p in pairs] == [("A", "vid-camA.avi"), ("B", "vid-camB.avi"),
                                               ("C", "vid-camC.avi")]


def _pose2sim_session(tiny: Path, root: Path, calib_name: str = "Calib_board.toml") -> Path:
    """Session/calibration/<calib> + Session/Trial/videos/camNN.mp4 (names differ)."""
    (root / "calibration").mkdir(parents=True)
    text = (tiny / "calibration.toml").read_text()
    for i in (1, 2, 3):
        text = text.replace(f"cam0{i}", f"cam_0{i}")
    (root / "calibration" / calib_name).write_text(text)
    trial = root / "Trial_1"
    (trial / "videos").mkdir(parents=True)
    for v in sorted((tiny / "videos").iterdir()):
        shutil.copy(v, trial / "videos" / v.name)
    (root / "Config.toml").write_text("[project]\nframe_rate = 30\nparticipant_height = 1.62\n")
    return trial


def test_pose2sim_session_read_in_place(tiny: Path, tmp_path: Path) -> None:
    trial = _pose2sim_session(tiny, tmp_path / "S")
    before = _read_only_tree(tmp_path / "S")
    with pytest.warns(LayoutWarning, match="cam01.mp4 → cam_01"):
        cap = open_capture(trial)
    assert cap.layout.kind == "pose2sim"
    assert cap.rig.names == ["cam_01", "cam_02", "cam_03"]
    assert cap.n_frames == 3 and cap.info.fps == 30.0 and cap.info.height == 1.62
    assert cap.frame("cam_02", 2).shape == (64, 96, 3)
    assert _read_only_tree(tmp_path / "S") == before  # nothing written or renamed
    # a session folder is not a trial: say which trials it holds
    with pytest.raises(InputError, match="Trial_1"):
        open_capture(tmp_path / "S")
    # several calibrations: ask for --calibration, which then decides
    shutil.copy(tmp_path / "S" / "calibration" / "Calib_board.toml",
                tmp_path / "S" / "calibration" / "Calib_scene.toml")
    with pytest.raises(InputError, match="--calibration"):
        open_capture(trial)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LayoutWarning)
        cap = open_capture(trial, tmp_path / "S" / "calibration" / "Calib_scene.toml")
    assert cap.layout.calibration.name == "Calib_scene.toml"


def test_pose2sim_qca_calibration(tmp_path: Path) -> None:
    """A Qualisys .qca.txt in the session's calibration/ is converted on the fly."""
    trial = pose2sim_session(tmp_path, "Calib.qca.txt")
    lay = find_layout(trial)
    assert lay.kind == "pose2sim" and lay.calibration.name == "Calib.qca.txt"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        cap = open_capture(trial)
    assert cap.n_frames == 100 and cap.info.fps == pytest.approx(60.0)
    # 1080-wide videos, 1088-wide calibration: accepted with one warning each, size adopted
    size_warnings = [w for w in caught if "within 1 %" in str(w.message)]
    assert len(size_warnings) == 2
    assert [c.size for c in cap.rig][:2] == [(1080, 1920), (1080, 1920)]


def test_the_acceptance_session_layout(tmp_path: Path) -> None:
    """Calib_qualisys.toml + balancing_trial/videos exactly as Pose2Sim lays them out."""
    trial = pose2sim_session(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cap = open_capture(trial)
    assert cap.rig.names == ["cam_01", "cam_02", "cam_03", "cam_04"]
    assert cap.n_frames == 100


def test_freemocap_recording(tiny: Path, tmp_path: Path) -> None:
    rec = tmp_path / "session_2024" / "recording_1"
    (rec / "synchronized_videos").mkdir(parents=True)
    text = (tiny / "calibration.toml").read_text()
    for i in (1, 2, 3):
        text = text.replace(f'"cam0{i}"', f'"Camera_00{i - 1}"').replace(
            f"[cam0{i}]", f"[cam_{i - 1}]")
    (rec / "recording_1_camera_calibration.toml").write_text(text)
    for i in (1, 2, 3):
        shutil.copy(tiny / "videos" / f"cam0{i}.mp4",
                    rec / "synchronized_videos" / f"Camera_00{i - 1}_synchronized.mp4")
    with pytest.warns(LayoutWarning, match="Camera_000_synchronized.mp4 → Camera_000"):
        cap = open_capture(rec)
    assert cap.layout.kind == "freemocap" and cap.n_frames == 3
    assert cap.rig.names == ["Camera_000", "Camera_001", "Camera_002"]


def test_anipose_session(tiny: Path, tmp_path: Path) -> None:
    proj = tmp_path / "proj"
    sess = proj / "session1"
    (sess / "videos-raw").mkdir(parents=True)
    (proj / "calibration").mkdir(parents=True)
    text = (tiny / "calibration.toml").read_text()
    for i, x in zip((1, 2, 3), "ABC", strict=True):
        text = text.replace(f'"cam0{i}"', f'"{x}"')
    (proj / "calibration" / "calibration.toml").write_text(text)
    (proj / "config.toml").write_text('[triangulation]\ncam_regex = "-cam([A-Z])$"\n')
    for x in "CAB":  # names shuffled against the sorted order
        shutil.copy(tiny / "videos" / f"cam0{'ABC'.index(x) + 1}.mp4",
                    sess / "videos-raw" / f"trial-cam{x}.mp4")
    with warnings.catch_warnings():
        warnings.simplefilter("error", LayoutWarning)  # the regex pairs them: no warning
        cap = open_capture(sess)
    assert cap.layout.kind == "anipose" and cap.rig.names == ["A", "B", "C"]
    assert dict((n, p.name) for n, p in cap.layout.footage)["C"] == "trial-camC.mp4"


def test_not_a_capture(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not a capture folder"):
        find_layout(tmp_path)
    with pytest.raises(InputError, match="not found"):
        find_layout(tmp_path / "nope")
