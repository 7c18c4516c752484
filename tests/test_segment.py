"""Foreground method "segment" (a learned person segmenter for footage without a clean plate):
configuration, the extractor's use of it, its automatic choice in track(); the real MediaPipe
model where it is installed (``pip install 'swarmcap[segment]'``)."""

from __future__ import annotations

import json
import shutil
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import swarmcap.cues.segment as segment
from swarmcap.cues.background import ForegroundConfig
from swarmcap.io.capture import open_capture

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


class _FakeGraph:
    """Stands for MediaPipe's Pose graph: the 'person' is every pixel brighter than 60 in the
    red channel of the crop it is given (RGB), with probability 0.9."""

    calls: list[tuple[int, int]] = []

    def __init__(self, **kw: Any) -> None:
        assert kw["static_image_mode"] is True and kw["enable_segmentation"] is True

    def process(self, rgb: np.ndarray) -> SimpleNamespace:
        _FakeGraph.calls.append(rgb.shape[:2])
        return SimpleNamespace(segmentation_mask=np.where(rgb[..., 0] > 60, 0.9, 0.05)
                               .astype(np.float32))

    def close(self) -> None:
        pass


@pytest.fixture()
def fake_mediapipe(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(segment, "_pose_module", lambda: SimpleNamespace(Pose=_FakeGraph))
    _FakeGraph.calls = []


def test_config_is_checked() -> None:
    assert ForegroundConfig(method="segment").segment_threshold == 0.5
    with pytest.raises(ValueError, match="segment_threshold"):
        ForegroundConfig(method="segment", segment_threshold=1.0)
    with pytest.raises(ValueError, match="segment_complexity"):
        ForegroundConfig(segment_complexity=2)


def test_without_mediapipe_a_clear_message(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(segment, "_pose_module", lambda: None)
    assert not segment.segmenter_available()
    with pytest.raises(RuntimeError, match=r"swarmcap\[segment\]"):
        segment.PersonSegmenter()
    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.errors import InputError
    from swarmcap.synth.rigs import paper_rig

    class _Cap:
        rig = paper_rig((64, 36))
        n_frames = 1

        def frame(self, c: int, t: int) -> np.ndarray:
            return np.zeros((36, 64, 3), np.uint8)

        def background(self, c: int) -> None:
            return None

    with pytest.raises(InputError, match="needs the person segmenter"):
        CueExtractor.from_capture(_Cap(), CueConfig(fg=ForegroundConfig(method="segment")))


def test_probability_inside_the_roi_only(fake_mediapipe: None) -> None:
    img = np.zeros((40, 60, 3), np.uint8)
    img[10:30, 5:55, 2] = 200          # red (BGR) everywhere in that band
    seg = segment.PersonSegmenter()
    p = seg.probability(img, (20, 0, 40, 40))
    assert _FakeGraph.calls[-1] == (40, 20)          # only the crop was segmented
    assert np.all(p[:, :20] == 0) and np.all(p[:, 40:] == 0)
    assert np.allclose(p[10:30, 20:40], 0.9) and np.allclose(p[:10, 20:40], 0.05)
    assert seg.probability(img, (0, 0, 4, 4)).max() == 0.0   # too small a region
    seg.close()
    seg.close()


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """4 frames of walking, 4 cameras at 320×180, without clean plates."""
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    out = tmp_path_factory.mktemp("seg") / "capture"
    write_capture(out, build_motion("gait", 4, 24.0, seed=2), paper_rig((320, 180)), seed=2,
                  settings=RenderSettings())
    shutil.rmtree(out / "background")
    return out


def test_track_chooses_the_segmenter_without_a_plate(fake_mediapipe: None, capture_dir: Path,
                                                     tmp_path: Path) -> None:
    """No clean plate + the segmenter installed: one pass on its masks, said in run.toml; the
    extractor's foreground is the thresholded probability (here the fake's rule)."""
    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.track import TrackerConfig, track

    cap = open_capture(capture_dir)
    cfg = TrackerConfig(particles=16, iterations=2, overlay_every=0, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track(cap, cfg, tmp_path / "run", progress=False)
    doc = tomllib.loads((tmp_path / "run" / "run.toml").read_text())
    assert "person segmentation" in doc["background"]["method"]
    # the calibration is refined from the masks: here nothing moves, so pass 1 is the result
    assert [q["pass"] for q in doc["background"]["passes"]] == [1]
    assert doc["background"]["final_pass"] == 1 and not doc["cameras_refined"]["used_by_result"]
    assert not (tmp_path / "run" / "calibration.toml").exists()
    assert "file" not in doc["cameras_refined"] and not (tmp_path / "run" / "passes" / "2").exists()
    from swarmcap.report.html import write_run_report

    assert "no camera moved" in write_run_report(tmp_path / "run").read_text()
    assert doc["cues"]["fg"]["method"] == "segment"
    assert res.poses.shape == (4, 26) and _FakeGraph.calls
    import cv2

    img = cap.frame(0, 1)
    for grow in (0, 1, 2):
        ext = CueExtractor.from_capture(cap, CueConfig(fg=ForegroundConfig(
            method="segment", segment_dilate_px=grow)))
        cues = ext.camera_cues(0, 1, img, None)
        want = img[..., 2] > 60
        if grow:                                       # grown by a 3×3 square per pixel
            want = cv2.dilate(want.view(np.uint8), np.ones((3, 3), np.uint8),
                              iterations=grow) > 0
        if cues is None:                               # nothing red enough in this view
            assert not want.any()
        else:
            assert np.array_equal(cues["fg"], want)
        ext.close()
    with pytest.raises(ValueError, match="segment_dilate_px"):
        ForegroundConfig(segment_dilate_px=-1)
    # with auto_segment off the passes run as before
    off = TrackerConfig(particles=16, iterations=2, overlay_every=0, seed=1,
                        background_passes=2)
    from swarmcap.track import RunConfig

    run = RunConfig.of(off, CueConfig(fg=ForegroundConfig(auto_segment=False)), None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track(cap, run, tmp_path / "run2", progress=False)
    doc2 = tomllib.loads((tmp_path / "run2" / "run.toml").read_text())
    assert len(doc2["background"]["passes"]) == 2


def test_segmenter_pass_then_the_refined_calibration(fake_mediapipe: None, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """With the segmenter, pass 1 is its one pass as it runs alone (the same poses); a camera
    off by (+8, -5) px is found from its masks and pass 2 is tracked with the refined
    calibration, which is the run's only when pass 2 is kept.  The segmenter's masks stand
    in as the difference with the scene's true plate (moved out of the capture)."""
    from swarmcap.cues import CueExtractor
    from swarmcap.io.calibration import read_toml, write_toml
    from swarmcap.io.images import read_image
    from swarmcap.io.poses import read_poses_csv
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig
    from swarmcap.track import TrackerConfig, track
    from swarmcap.track.camera_refine import CameraShift, shifted_rig

    src = tmp_path / "cap"
    write_capture(src, build_motion("gait", 8, 24.0, seed=3), paper_rig((320, 180)), seed=3,
                  settings=RenderSettings())
    given = open_capture(src).rig
    plates = [read_image(src / "background" / f"{n}.png").astype(np.int16)
              for n in given.names]
    shutil.rmtree(src / "background")

    def person(self: CueExtractor, c: int, image: np.ndarray,
               roi: tuple[int, int, int, int] | None) -> np.ndarray:
        assert image.shape == plates[c].shape
        return np.asarray(np.abs(image.astype(np.int16) - plates[c]).max(axis=2) > 25)

    monkeypatch.setattr(CueExtractor, "segment_mask", person)
    name = given.names[2]
    write_toml(shifted_rig(given, [CameraShift(name, (8.0, -5.0), 1, 1, 0, 0, True)]),
               src / "calibration.toml")
    cap = open_capture(src)
    cfg = TrackerConfig(particles=16, iterations=2, overlay_every=0, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track(cap, cfg, tmp_path / "run", progress=False)
        track(cap, replace(cfg, refine_cameras=False), tmp_path / "alone", progress=False)
    run = tmp_path / "run"
    doc = tomllib.loads((run / "run.toml").read_text())
    assert "cameras_refined" not in tomllib.loads((tmp_path / "alone" / "run.toml").read_text())
    _, alone, _, _ = read_poses_csv(tmp_path / "alone" / "poses.csv")
    _, first, _, _ = read_poses_csv(run / "passes" / "1" / "poses.csv")
    np.testing.assert_array_equal(first, alone)
    rec = doc["cameras_refined"]
    assert rec["after_pass"] == 1 and rec["cameras"][name]["applied"]
    du, dv = rec["cameras"][name]["shift_px"]
    assert du < -3 and dv > 2                         # back towards the true camera
    hist = doc["background"]["passes"]
    assert [q["pass"] for q in hist] == [1, 2]
    final = doc["background"]["final_pass"]
    assert final == (2 if hist[1]["mean_fitness"] > hist[0]["mean_fitness"] else 1)
    assert rec["used_by_result"] == (final == 2)
    assert (run / "calibration.toml").is_file() == (final == 2)
    refined = read_toml(run / rec["file"])
    want = np.array(given[name].K, float)
    want[:2, 2] += (8.0 + du, -5.0 + dv)
    np.testing.assert_allclose(refined[name].K, want, atol=0.011)
    _, kept, _, _ = read_poses_csv(run / "poses.csv")
    _, of_final, _, _ = read_poses_csv(run / "passes" / str(final) / "poses.csv")
    np.testing.assert_array_equal(kept, of_final)
    # resumed when finished, or after losing pass 2 (stopped in it): the same result
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = track(cap, cfg, run, progress=False, resume=True)
        np.testing.assert_array_equal(again.poses, kept)
        shutil.rmtree(run / "passes" / "2")
        (run / "run.toml").unlink()
        again = track(cap, cfg, run, progress=False, resume=True)
    np.testing.assert_array_equal(again.poses, kept)
    assert tomllib.loads((run / "run.toml").read_text())["background"]["final_pass"] == final


@pytest.mark.skipif(not segment.segmenter_available(),
                    reason="MediaPipe not installed (pip install 'swarmcap[segment]')")
def test_real_segmenter_on_the_pose2sim_trial() -> None:
    """MediaPipe's mask of a real frame holds most of OpenPose's confident keypoints."""
    import cv2

    trial = SHARED / "pose2sim_demo" / "balancing_trial"
    if not trial.is_dir():
        pytest.skip(f"shared data not available: {trial}")
    cap = cv2.VideoCapture(str(trial / "videos" / "cam02.mp4"))
    ok, img = cap.read()
    assert ok
    seg = segment.PersonSegmenter()
    m = seg.probability(img) > 0.5
    kp = json.loads((trial / "pose2d_openpose_body25b" / "cam02_json" / "cam02.0000.json")
                    .read_text())["people"][0]["pose_keypoints_2d"]
    xy = np.array(kp).reshape(-1, 3)
    xy = xy[xy[:, 2] > 0.3]
    inside = m[xy[:, 1].astype(int), xy[:, 0].astype(int)]
    assert inside.mean() > 0.8
    assert m.mean() < 0.2          # the person, not the room
