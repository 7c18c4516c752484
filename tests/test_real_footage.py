"""Footage without a clean plate and as users have it: working resolution, rebuilt plates, passes,
plates of another trial, lost-person recovery, stature, comparisons with others' keypoints."""

from __future__ import annotations

import json
import shutil
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import gait_capture, pose2sim_session
from swarmcap.body import JOINT_NAMES, joint_positions
from swarmcap.io.capture import open_capture

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 frames of walking, 4 cameras at 320×180, with truth (and clean plates)."""
    return gait_capture(tmp_path_factory.mktemp("real") / "capture", 6, (320, 180), 5)


def _no_plates(capture_dir: Path, dst: Path) -> Path:
    shutil.copytree(capture_dir, dst)
    shutil.rmtree(dst / "background")
    return dst


def test_working_resolution_scales_rig_and_frames(capture_dir: Path) -> None:
    from swarmcap.io.scaled import ScaledCapture, auto_scale, working_capture

    cap = open_capture(capture_dir)
    assert auto_scale([(1080, 1920)]) == 0.5 and auto_scale([(960, 540)]) == 1.0
    assert auto_scale([(3840, 2160)]) == 0.25
    assert working_capture(cap) is cap
    half = ScaledCapture(cap, 0.5)
    assert half.frame(0, 1).shape == (90, 160, 3)
    assert half.background(0).shape == (90, 160, 3)
    assert half.truth_mask(0, 1).shape == (90, 160)
    p = np.array([[0.3, 0.2, 1.0]])
    full = cap.rig[0].project(p)[0]
    small = half.rig[0].project(p)[0]
    np.testing.assert_allclose((small + 0.5) * 2 - 0.5, full, atol=1e-9)


def test_rebuilt_plates_match_the_clean_plate(capture_dir: Path) -> None:
    """With the true poses, pixels the grown body never covers take the background's colour."""
    from swarmcap.cues.rebuild import RebuildConfig, exclusion_shape, plates_from_poses

    cap = open_capture(capture_dir)
    poses = cap.truth_poses()
    assert poses is not None
    big = exclusion_shape(cap.shape, 0.1, 0.2)
    assert np.all(big.box_hi - big.box_lo > cap.shape.box_hi - cap.shape.box_lo)
    wide = RebuildConfig(min_votes=2)
    narrow = wide.for_poses(on_rebuilt_plates=True)
    assert wide.for_poses(on_rebuilt_plates=False) == wide
    assert (narrow.margin, narrow.column) == (wide.refined_margin, wide.refined_column)
    assert narrow.margin < wide.margin and narrow.column < wide.column
    seen = {}
    for name, cfg in (("wide", wide), ("narrow", narrow)):
        plates = plates_from_poses(cap, list(range(6)), poses, cap.shape, cfg)
        seen[name] = [float(known.mean()) for _, known in plates]
        for c, (plate, known) in enumerate(plates):
            clean = cap.background(c).astype(int)
            assert known.mean() > 0.7
            err = np.abs(plate.astype(int) - clean).max(axis=2)
            # footage noise (sigma 2) and blur only, where it was seen
            assert np.median(err[known]) <= 6
            truth_any = np.zeros_like(known)
            for k in range(6):
                truth_any |= cap.truth_mask(c, k)
            assert not np.any(truth_any & known & (err > 60)), "the person leaked into a plate"
    # the narrow exclusion (for poses tracked on rebuilt plates) leaves fewer pixels unseen
    assert all(n > w for n, w in zip(seen["narrow"], seen["wide"], strict=True))


def test_no_plate_means_passes_on_rebuilt_plates(capture_dir: Path, tmp_path: Path) -> None:
    from swarmcap.track import TrackerConfig, track

    cap = open_capture(_no_plates(capture_dir, tmp_path / "cap"))
    from swarmcap.track import RunConfig

    cfg = TrackerConfig(particles=24, iterations=2, overlay_every=0, background_passes=4,
                        background_tol_mm=0.0, seed=3)
    run = RunConfig.of(cfg, None, None)  # the passes even where the segmenter is installed
    run = replace(run, cues=replace(run.cues, fg=replace(run.cues.fg, auto_segment=False)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = track(cap, run, tmp_path / "run", progress=False)
    doc = tomllib.loads((tmp_path / "run" / "run.toml").read_text())
    passes = doc["background"]["passes"]
    assert [p["pass"] for p in passes] == [1, 2, 3, 4]
    # the result is the pass on narrow plates (3 or 4) with the higher mean fitness
    from swarmcap.track.passes import mean_fitness

    fit = {k: mean_fitness(tmp_path / "run" / "passes" / str(k)) for k in (3, 4)}
    assert [p["mean_fitness"] for p in passes[2:]] == pytest.approx([fit[3], fit[4]])
    chosen = max((3, 4), key=lambda k: (fit[k], -k))
    assert doc["background"]["final_pass"] == chosen
    assert (tmp_path / "run" / "poses.csv").read_bytes() == (
        tmp_path / "run" / "passes" / str(chosen) / "poses.csv").read_bytes()
    assert "change_mm" in passes[1] and "unknown_background" in passes[1]
    # plates after the median pass exclude widely, after a pass on rebuilt plates narrowly
    from swarmcap.cues.rebuild import RebuildConfig

    rb = RebuildConfig()
    assert passes[1]["exclusion_m"] == {"margin": rb.margin, "column": rb.column}
    assert passes[2]["exclusion_m"] == {"margin": rb.refined_margin,
                                        "column": rb.refined_column}
    assert passes[3]["exclusion_m"] == passes[2]["exclusion_m"]
    for name in cap.rig.names:
        for k in (2, 3, 4):
            assert (tmp_path / "run" / "background" / f"pass{k}" / f"{name}.png").is_file()
    assert (tmp_path / "run" / "poses.csv").is_file() and res.poses.shape == (6, 26)
    assert doc["body"]["height"] == pytest.approx(cap.shape.height)
    # resuming a finished run gives the same poses without tracking again
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = track(cap, run, tmp_path / "run", progress=False, resume=True)
    np.testing.assert_array_equal(again.poses, res.poses)


def test_choose_pass_keeps_the_fittest_narrow_pass() -> None:
    """Of the passes on narrowly excluded plates (3 and later) the one with the highest mean
    fitness; the earlier on a tie; the last pass when asked, or when none is narrow."""
    from swarmcap.track.passes import choose_pass

    def h(*fits: float) -> list[dict[str, float]]:
        return [{"pass": k + 1, "mean_fitness": f} for k, f in enumerate(fits)]

    assert choose_pass(h(1.0, 1.2, 1.5, 1.4), "fitness") == 3
    assert choose_pass(h(1.0, 1.2, 1.4, 1.5), "fitness") == 4
    assert choose_pass(h(1.0, 1.2, 1.4, 1.4), "fitness") == 3
    assert choose_pass(h(1.0, 1.9, 1.4, 1.3), "fitness") == 3  # pass 2 (wide) is not kept
    assert choose_pass(h(1.0, 1.2, 1.5, 1.4), "last") == 4
    assert choose_pass(h(1.0, 1.2), "fitness") == 2
    assert choose_pass(h(1.0, 1.2, float("nan"), 1.1), "fitness") == 4
    assert choose_pass(h(1.0, 1.2, 1.5, 1.4, 1.6), "fitness") == 5


def test_plates_of_another_trial_are_aligned(capture_dir: Path, tmp_path: Path) -> None:
    """A plate framed a few pixels off is shifted back onto the footage."""
    import cv2

    from swarmcap.cues.rebuild import align_plate, plates_from_other_run

    cap = open_capture(capture_dir)
    plate = cap.background(1)
    shifted = cv2.warpAffine(plate, np.array([[1, 0, 3.0], [0, 1, -2.0]], np.float32),
                             (plate.shape[1], plate.shape[0]), borderMode=cv2.BORDER_REPLICATE)
    frames = [cap.frame(1, k) for k in range(6)]
    back, (dx, dy) = align_plate(shifted, frames)
    assert dx == pytest.approx(-3.0, abs=0.6) and dy == pytest.approx(2.0, abs=0.6)
    src = tmp_path / "plates"
    src.mkdir()
    for c, name in enumerate(cap.rig.names):
        cv2.imwrite(str(src / f"{name}.png"), cap.background(c))
    plates, rep = plates_from_other_run(cap, src)
    assert len(plates) == 4 and set(rep["shift_px"]) == set(cap.rig.names)
    from swarmcap.errors import InputError

    (src / "cam02.png").unlink()
    with pytest.raises(InputError, match="cam02"):
        plates_from_other_run(cap, src)


def test_foot_support_tells_front_from_back(capture_dir: Path) -> None:
    from types import SimpleNamespace

    from swarmcap.track.init import foot_support

    cap = open_capture(capture_dir)
    poses = cap.truth_poses()
    assert poses is not None
    cues = SimpleNamespace(fg=[cap.truth_mask(c, 3) for c in range(4)], valid=np.ones(4, bool))
    right = foot_support(cap.rig, cap.shape, cues, poses[3])
    back = poses[3].copy()
    back[3] += np.pi
    assert right > foot_support(cap.rig, cap.shape, cues, back) + 0.1


def test_lost_person_detection(capture_dir: Path) -> None:
    from types import SimpleNamespace

    from swarmcap.track.lost import is_lost

    cap = open_capture(capture_dir)
    poses = cap.truth_poses()
    assert poses is not None
    cues = SimpleNamespace(fg=[cap.truth_mask(c, 2) for c in range(4)], valid=np.ones(4, bool))
    assert is_lost(poses[2], 1.3, [1.3, 1.31, 1.29], cap.rig, cap.shape, cues) == ""
    assert is_lost(poses[2], 0.5, [1.3, 1.31, 1.29], cap.rig, cap.shape, cues) == "collapse"
    up = poses[2].copy()
    up[2] += 0.6  # the model floats 60 cm up while the silhouettes reach the floor
    assert is_lost(up, 1.3, [1.3, 1.31, 1.29], cap.rig, cap.shape, cues) == "floating"


def _trc_of_joints(path: Path, xyz: np.ndarray, fps: float) -> None:
    from swarmcap.io.markers import write_trc

    write_trc(path, list(JOINT_NAMES), xyz, fps)


def test_evaluate_against_keypoints(capture_dir: Path, tmp_path: Path) -> None:
    """--reference: distances to a keypoint TRC; --reference-2d: to OpenPose JSON files."""
    from swarmcap.cli import main

    cap = open_capture(capture_dir)
    truth = cap.truth_poses()
    assert truth is not None
    run = tmp_path / "run"
    assert main(["track", str(capture_dir), "--particles", "30", "--iterations", "3",
                 "--no-progress", "--overlay-every", "0", "--out", str(run)]) == 0
    tj = joint_positions(truth, cap.shape)
    _trc_of_joints(tmp_path / "ref.trc", tj, cap.info.fps)
    # OpenPose BODY_25 JSON of the true joints, one folder per camera, names as Pose2Sim's
    from swarmcap.evaluate.reference import KEYPOINT_MODELS

    idx = KEYPOINT_MODELS["body25"]
    for cam in cap.rig:
        d = tmp_path / "pose" / f"{cam.name}_json"
        d.mkdir(parents=True)
        for k in range(6):
            kp = np.zeros((25, 3))
            uv = cam.project(tj[k])
            for n, i in idx.items():
                if n in JOINT_NAMES:
                    kp[i] = (*uv[JOINT_NAMES.index(n)], 0.9)
            (d / f"{cam.name}_{k:012d}_keypoints.json").write_text(json.dumps(
                {"people": [{"pose_keypoints_2d": kp.ravel().tolist()}]}))
    assert main(["evaluate", str(run), "--reference", str(tmp_path / "ref.trc"),
                 "--reference-2d", str(tmp_path / "pose"), "--keypoints", "body25"]) == 0
    doc = json.loads((run / "reference.json").read_text())
    d3, d2 = doc["3d"], doc["2d"]
    assert d3["frames_compared"] == 6 and 0 < d3["mean_mm"] < 120
    assert set(d3["per_joint"]) >= {"LHip", "RKnee", "LWrist"}
    assert set(d2["cameras"]) == set(cap.rig.names)
    assert all(v["n"] > 0 and v["median_px"] < 20 for v in d2["cameras"].values())
    # the run's own joints as reference: zero
    from swarmcap.evaluate.reference import run_joints

    _, oj, _ = run_joints(run)
    _trc_of_joints(tmp_path / "self.trc", oj, cap.info.fps)
    assert main(["evaluate", str(run), "--reference", str(tmp_path / "self.trc")]) == 0
    assert json.loads((run / "reference.json").read_text())["3d"]["mean_mm"] < 0.01
    # references one frame out of step (their frame k is capture frame k + 1): --reference-offset
    _trc_of_joints(tmp_path / "late.trc", oj[1:], cap.info.fps)
    late2d = tmp_path / "late2d"
    for cam in cap.rig:
        d = late2d / f"{cam.name}_json"
        d.mkdir(parents=True)
        for k in range(5):
            kp = np.zeros((25, 3))
            uv = cam.project(oj[k + 1])
            for n, i in idx.items():
                if n in JOINT_NAMES:
                    kp[i] = (*uv[JOINT_NAMES.index(n)], 0.9)
            (d / f"{cam.name}_{k:012d}_keypoints.json").write_text(json.dumps(
                {"people": [{"pose_keypoints_2d": kp.ravel().tolist()}]}))
    for off, zero in ((0, False), (1, True)):
        assert main(["evaluate", str(run), "--reference", str(tmp_path / "late.trc"),
                     "--reference-2d", str(late2d), "--keypoints", "body25",
                     "--reference-offset", str(off)]) == 0
        doc = json.loads((run / "reference.json").read_text())
        assert doc["3d"]["offset"] == doc["2d"]["offset"] == off
        assert doc["3d"]["frames_compared"] == 5
        assert (doc["3d"]["mean_mm"] < 0.01) == zero
        assert all((v["median_px"] < 0.01) == zero for v in doc["2d"]["cameras"].values())


@pytest.mark.skipif(not (SHARED / "pose2sim_demo" / "balancing_trial").is_dir(),
                    reason="needs ../shared/data/pose2sim_demo")
def test_pose2sim_detections_are_one_frame_behind_the_videos() -> None:
    """Pose2Sim's OpenPose JSON k shows the balancing trial's video frame k + 1 (PROVENANCE.md
    says k): an independent detector (MediaPipe BlazePose) agrees best at that lag."""
    pytest.importorskip("mediapipe", reason="needs the [segment] extra (MediaPipe)")
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from reference_sync import measure

    res = measure(cameras=["cam01", "cam03"])
    assert res["best_lag"] == -1, res["median_px_by_lag"]
    assert all(c["best_lag"] == -1 for c in res["cameras"].values())


def test_pose2sim_trial_from_its_folder_reaches_the_tracker(tmp_path: Path) -> None:
    """The acceptance layout opens, works at half resolution, and its first frame's cues hold
    the person (the rest is benchmarks/bench_real.py)."""
    from swarmcap.io.scaled import working_capture

    trial = pose2sim_session(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cap = working_capture(open_capture(trial))
    assert cap.scale == 0.5 and [c.size for c in cap.rig][2] == (544, 960)
    assert cap.frame(0, 5).shape == (960, 540, 3)
    assert cap.info.height_source == "default"


def test_pose2sim_trial_tracked_at_reduced_size(tmp_path: Path) -> None:
    """`swarmcap track Session/balancing_trial` as a user runs it, at a reduced budget and 5
    frames: passes on rebuilt plates, then `evaluate --reference/--reference-2d`."""
    import subprocess
    import sys

    p2s = SHARED / "pose2sim_demo"
    if not p2s.is_dir():
        pytest.skip(f"shared data not available: {p2s}")
    session = tmp_path / "Session"
    (session / "calibration").mkdir(parents=True)
    shutil.copy(p2s / "calibration" / "Calib_qualisys.toml", session / "calibration")
    (session / "balancing_trial").mkdir()
    (session / "balancing_trial" / "videos").symlink_to(p2s / "balancing_trial" / "videos")
    exe = str(Path(sys.executable).parent / "swarmcap")
    run = tmp_path / "run"
    cfg = tmp_path / "quick.toml"  # the stature search is tested on a synthetic capture
    # the passes on rebuilt plates (also where the optional segmenter is installed)
    cfg.write_text("[tracker]\nestimate_body = false\nbackground_passes = 2\n"
                   "[cues.fg]\nauto_segment = false\n")
    p = subprocess.run([exe, "track", str(session / "balancing_trial"), "--frames", "0:5",
                        "--particles", "40", "--iterations", "3", "--no-progress",
                        "--config", str(cfg), "--overlay-every", "2", "--save-masks",
                        "--out", str(run)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "cam01.mp4 → cam_01" in p.stderr  # the pairing is said once
    doc = tomllib.loads((run / "run.toml").read_text())
    assert doc["capture"]["work_scale"] == 0.5
    assert len(doc["background"]["passes"]) == 2
    assert len(list((run / "masks" / "cam_01").glob("*.png"))) == 5
    assert (run / "overlays" / "000000.png").is_file()
    trc = p2s / "balancing_trial" / "pose3d_pose2sim_triangulated" / \
        "S00_P00_T01_BalancingTrial_0-100.trc"
    p = subprocess.run([exe, "evaluate", str(run), "--reference", str(trc), "--reference-2d",
                        str(p2s / "balancing_trial" / "pose2d_openpose_body25b")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ref = json.loads((run / "reference.json").read_text())
    assert ref["3d"]["frames_compared"] == 5 and ref["2d"]["model"] == "body25b"
    # a tiny budget on 5 frames: not accurate (it may face the wrong way), but on the person:
    # the hips, midway between Pose2Sim's, within 15 cm of them
    hips = [ref["3d"]["per_joint"][n]["median_mm"] for n in ("LHip", "RHip")]
    from swarmcap.evaluate.reference import run_joints
    from swarmcap.io.markers import read_trc

    frames, ours, _ = run_joints(run)
    r = read_trc(trc)
    mid_ref = (r.xyz[frames, r.names.index("LHip")] + r.xyz[frames, r.names.index("RHip")]) / 2
    mid_ours = (ours[:, JOINT_NAMES.index("LHip")] + ours[:, JOINT_NAMES.index("RHip")]) / 2
    assert np.median(np.linalg.norm(mid_ref - mid_ours, axis=1)) < 0.15, hips


def test_static_tpose_trial_is_tracked_with_the_arms_out(tmp_path: Path) -> None:
    """Pose2Sim's static T-pose trial through `swarmcap track` as it is (the person segmenter
    picked for footage without a plate): the automatic initial pose finds the arms held out
    (they were fitted hanging before the arms were searched over their whole range)."""
    pytest.importorskip("mediapipe", reason="needs the [segment] extra (MediaPipe)")
    import csv
    import subprocess
    import sys

    from swarmcap.body import shape_from_height
    from swarmcap.io.poses import read_poses_csv

    trial = pose2sim_session(tmp_path, trial_name="static_tpose_trial")
    cfg = tmp_path / "quick.toml"  # the stature search is tested on a synthetic capture
    cfg.write_text("[tracker]\nestimate_body = false\n")
    run = tmp_path / "run"
    p = subprocess.run([str(Path(sys.executable).parent / "swarmcap"), "track", str(trial),
                        "--frames", "5:6", "--no-progress", "--config", str(cfg),
                        "--overlay-every", "0", "--out", str(run)], capture_output=True,
                       text=True)
    assert p.returncode == 0, p.stderr
    row = next(csv.DictReader((run / "fitness.csv").open()))
    assert float(row["auto_init_arms_moved"]) == 1.0
    pose = read_poses_csv(run / "poses.csv")[1][:1]
    doc = tomllib.loads((run / "run.toml").read_text())
    joints = joint_positions(pose, shape_from_height(float(doc["body"]["height"])))[0]
    span = np.linalg.norm(joints[JOINT_NAMES.index("LWrist")]
                          - joints[JOINT_NAMES.index("RWrist")])
    assert span > 1.1, span  # hanging arms put the wrists about 0.5 m apart


def test_stature_search_by_tracking(capture_dir: Path, tmp_path: Path) -> None:
    """Re-tracking the first frames with each candidate stature: the subject's wins."""
    from swarmcap.track import TrackerConfig
    from swarmcap.track.body_size import stature_by_tracking

    cap = open_capture(capture_dir)  # truth stature 1.75 m
    cfg = TrackerConfig(particles=60, iterations=6, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        h, rep = stature_by_tracking(cap, cfg, tmp_path / "body", frames=4,
                                     heights=(1.55, 1.75, 1.95))
    assert set(rep["scores"]) >= {"1.550", "1.750", "1.950"}
    assert abs(h - 1.75) <= 0.05, rep


def test_skin_learned_at_a_pose_in_a_later_frame(capture_dir: Path) -> None:
    """The skin model learned at the true pose of frame 3 (as the tracker learns it at its
    automatic initial pose) finds the subject's true skin pixels, far better than the generic
    model and than one learned at a pose 40 cm off, and few of the clothes."""
    from swarmcap.cues.extractor import CueConfig, CueExtractor, learn_skin_from_capture
    from swarmcap.cues.skin import SkinModel, default_skin_model

    cap = open_capture(capture_dir)
    poses = cap.truth_poses()
    assert poses is not None
    ext = CueExtractor.from_capture(cap, CueConfig())

    def rates(model: SkinModel) -> tuple[float, float]:
        hit, miss = [], []
        for c in range(len(cap.rig)):
            parts = cap.truth_parts(c, 3)
            assert parts is not None
            p = model.probability(cap.frame(c, 3)) >= CueConfig().skin_threshold
            hit.append(p[parts == 2].mean())
            miss.append(p[(parts == 1) | (parts == 3)].mean())
        return float(np.mean(hit)), float(np.mean(miss))

    learned = learn_skin_from_capture(ext, cap, CueConfig(), pose=poses[3], frame=3)
    off = poses[3].copy()
    off[0] += 0.4
    shifted = learn_skin_from_capture(ext, cap, CueConfig(), pose=off, frame=3)
    assert learned is not None and shifted is not None
    hit, miss = rates(learned)
    assert hit > 0.7 and miss < 0.3, (hit, miss)
    for other in (default_skin_model(), shifted):
        h, m = rates(other)
        assert hit - miss > h - m + 0.1, (hit, miss, h, m)


def test_segmenter_suggested_without_a_plate(capture_dir: Path, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Footage without a clean plate and no segmenter installed: `swarmcap track` says that
    the plates are rebuilt and how to install the segmenter; not with a plate, not when the
    segmenter is there, not when auto_segment is off."""
    from conftest import swarmcap_cli
    from swarmcap.cues import segment
    from swarmcap.track import RunConfig
    from swarmcap.track.passes import segmenter_hint

    bare_dir = _no_plates(capture_dir, tmp_path / "cap")
    plain, bare = open_capture(capture_dir), open_capture(bare_dir)
    installed = segment.segmenter_available()
    monkeypatch.setattr(segment, "segmenter_available", lambda: False)
    run = RunConfig()
    assert segmenter_hint(plain, run) is None
    hint = segmenter_hint(bare, run)
    assert hint is not None and "pip install 'swarmcap[segment]'" in hint
    assert f"(up to {run.tracker.background_passes} passes)" in hint
    off = replace(run, cues=replace(run.cues, fg=replace(run.cues.fg, auto_segment=False)))
    assert segmenter_hint(bare, off) is None
    monkeypatch.setattr(segment, "segmenter_available", lambda: True)
    assert segmenter_hint(bare, run) is None
    # as users run it (the segmenter is used instead where it is installed)
    cfg = tmp_path / "quick.toml"
    cfg.write_text("[tracker]\nestimate_body = false\nbackground_passes = 2\n"
                   "background_tol_mm = 1e9\n")
    p = swarmcap_cli("track", str(bare_dir), "--frames", "0:2", "--particles", "12",
                     "--iterations", "1", "--overlay-every", "0", "--no-progress",
                     "--config", str(cfg), "--out", str(tmp_path / "run"))
    assert p.returncode == 0, p.stderr
    assert ("pip install 'swarmcap[segment]'" in p.stderr) == (not installed), p.stderr
