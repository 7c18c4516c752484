"""End-to-end at reduced size: synth → cues → GLPSO/PSO/APF → run files → evaluation → report."""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest

from swarmcap.cli import main
from swarmcap.errors import InputError, Interrupted
from swarmcap.io.poses import read_poses_csv
from swarmcap.track import TrackerConfig, track

FRAMES = 4


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    out = tmp_path_factory.mktemp("cap") / "capture"
    motion = build_motion("gait", FRAMES, 24.0, seed=3)
    write_capture(out, motion, paper_rig((240, 135)), seed=3, settings=RenderSettings())
    return out


def _cfg(**kw: object) -> TrackerConfig:
    base = dict(method="glpso", particles=30, iterations=3, seed=7, overlay_every=2,
                checkpoint_every=1)
    base.update(kw)
    return TrackerConfig(**base)  # type: ignore[arg-type]


def test_track_end_to_end(capture_dir: Path, tmp_path: Path) -> None:
    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.report.html import write_run_report

    cap = open_capture(capture_dir)
    run = tmp_path / "run"
    res = track(cap, _cfg(), run, progress=False)
    for name in ("poses.csv", "markers.trc", "markers.c3d", "joints.trc", "fitness.csv",
                 "run.toml"):
        assert (run / name).exists(), name
    assert sorted(p.name for p in (run / "overlays").glob("*.png")) == ["000000.png",
                                                                         "000002.png"]
    frames, poses, _, _ = read_poses_csv(run / "poses.csv")
    assert frames.tolist() == list(range(FRAMES))
    np.testing.assert_array_equal(poses, res.poses)
    assert np.all(np.isfinite(poses))
    ev = evaluate_run(run)
    # a tiny swarm on tiny images still stays on the person (starts at the true pose)
    assert ev["mean_error_mm"] < 150
    assert set(ev["groups"]) >= {"pelvis", "leg_l", "leg_r"}
    assert "leg_swaps" in ev
    assert (run / "plots" / "error_vs_frame.png").exists()
    html = write_run_report(run).read_text()
    assert "Accuracy" in html and "data:image/jpeg;base64," in html  # embedded: stands alone
    assert "pelvis_top_view" in html and "fitness" in html


def test_same_seed_same_poses_and_resume(capture_dir: Path, tmp_path: Path) -> None:
    from swarmcap.io.capture import open_capture

    cap = open_capture(capture_dir)
    a = track(cap, _cfg(overlay_every=0), tmp_path / "a", progress=False).poses
    before = numba.get_num_threads()
    b = track(cap, _cfg(overlay_every=0, threads=1), tmp_path / "b", progress=False).poses
    assert numba.get_num_threads() == before  # the run's thread count is restored
    np.testing.assert_array_equal(a, b)
    c = track(cap, _cfg(overlay_every=0, seed=8), tmp_path / "c", progress=False).poses
    assert not np.array_equal(a, c)

    def stop_at_2(t: int, pose: np.ndarray) -> None:
        if t == 2:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted, match="at frame 3 .*continue with --resume"):
        track(cap, _cfg(overlay_every=0), tmp_path / "r", progress=False, on_frame=stop_at_2)
    assert (tmp_path / "r" / "checkpoint.npz").exists()
    assert not (tmp_path / "r" / "run.toml").exists()  # not complete
    # another seed: refused, naming the setting; another thread count: accepted
    with pytest.raises(InputError, match=r"tracker\.seed: 7 → 8"):
        track(cap, _cfg(overlay_every=0, seed=8), tmp_path / "r", progress=False, resume=True)
    with pytest.raises(InputError, match="not empty"):
        track(cap, _cfg(overlay_every=0), tmp_path / "r", progress=False)
    r = track(cap, _cfg(overlay_every=0, threads=1), tmp_path / "r", progress=False,
              resume=True).poses
    np.testing.assert_array_equal(a, r)


@pytest.mark.parametrize("method", ["pso", "apf"])
def test_other_methods_run(capture_dir: Path, tmp_path: Path, method: str) -> None:
    from swarmcap.io.capture import open_capture

    cap = open_capture(capture_dir)
    res = track(cap, _cfg(method=method, overlay_every=0, stop=2), tmp_path / method,
                progress=False)
    assert res.poses.shape == (2, 26) and np.all(np.isfinite(res.poses))


def test_cli_track_and_bad_input(capture_dir: Path, tmp_path: Path) -> None:
    run = tmp_path / "cli"
    rc = main(["track", str(capture_dir), "--particles", "20", "--iterations", "2",
               "--frames", "0:2", "--out", str(run), "--no-progress", "--overlay-every", "0"])
    assert rc == 0
    assert (run / "report.html").exists()
    assert main(["evaluate", str(run), "--json", str(tmp_path / "e.json")]) == 0
    assert (tmp_path / "e.json").exists()
    assert main(["track", str(tmp_path / "nope"), "--out", str(run)]) == 2
    assert main(["track", str(capture_dir), "--method", "sgd", "--out", str(run)]) == 2
    assert main(["track", str(capture_dir), "--frames", "9:12", "--out", str(run)]) == 2
    assert main(["evaluate", str(tmp_path)]) == 2


def test_config_file_wins_over_defaults_and_options_over_file(capture_dir: Path,
                                                              tmp_path: Path) -> None:
    """Only the options typed on the command line override the --config file; run.toml shows
    what ran (and no unused particle counts of the optimiser tables)."""
    import tomllib

    cfg = tmp_path / "t.toml"
    cfg.write_text("[tracker]\nmethod = 'pso'\nparticles = 10\niterations = 2\nseed = 5\n"
                   "overlay_every = 0\n[cues]\ncanny_low = 35.0\n[fitness]\nw2 = 0.5\n")
    run = tmp_path / "r1"
    assert main(["track", str(capture_dir), "--config", str(cfg), "--frames", "0:2",
                 "--no-progress", "--out", str(run)]) == 0
    doc = tomllib.loads((run / "run.toml").read_text())
    tr = doc["tracker"]
    assert (tr["method"], tr["particles"], tr["iterations"], tr["seed"]) == ("pso", 10, 2, 5)
    assert "particles" not in tr["glpso"] and "iterations" not in tr["glpso"]
    assert "particles" not in tr["apf"] and "layers" not in tr["apf"]
    assert doc["cues"]["canny_low"] == 35.0 and doc["fitness"]["w2"] == 0.5
    run2 = tmp_path / "r2"
    assert main(["track", str(capture_dir), "--config", str(cfg), "--seed", "6",
                 "--frames", "0:2", "--no-progress", "--out", str(run2)]) == 0
    tr2 = tomllib.loads((run2 / "run.toml").read_text())["tracker"]
    assert (tr2["method"], tr2["particles"], tr2["seed"]) == ("pso", 10, 6)
    bad = tmp_path / "bad.toml"
    bad.write_text("[tracker]\nseed = 1\n[cuess]\ncanny_low = 1.0\n")
    assert main(["track", str(capture_dir), "--config", str(bad), "--out",
                 str(tmp_path / "r3")]) == 2
    assert not (tmp_path / "r3").exists()


def test_run_config_is_one_tree_in_run_toml_and_in_the_fingerprint(capture_dir: Path,
                                                                      tmp_path: Path) -> None:
    """run.toml holds the whole RunConfig (it reads back equal); the checkpoint's fingerprint
    covers the cue and fitness settings too."""
    from swarmcap.cues import CueConfig
    from swarmcap.io.capture import open_capture
    from swarmcap.track import RunConfig

    cap = open_capture(capture_dir)
    run = RunConfig.of(_cfg(overlay_every=0, floor_z=0.01), CueConfig(canny_low=35.0))
    assert run.cues.fg.floor_z == run.fitness.floor_z == 0.01  # one source: the tracker's

    def stop_at_1(t: int, pose: np.ndarray) -> None:
        if t == 1:
            raise KeyboardInterrupt

    with pytest.raises(Interrupted):
        track(cap, run, tmp_path / "r", progress=False, on_frame=stop_at_1)
    other = RunConfig.of(run.tracker)
    with pytest.raises(InputError, match=r"cues\.canny_low: 35\.0 → 40\.0"):
        track(cap, other, tmp_path / "r", progress=False, resume=True)
    with pytest.raises(InputError, match="in the RunConfig"):
        track(cap, run, tmp_path / "x", cue_config=CueConfig())
    track(cap, run, tmp_path / "r", progress=False, resume=True)
    assert RunConfig.from_file(tmp_path / "r" / "run.toml") == run
    (tmp_path / "c.toml").write_text("")
    run.write_toml(tmp_path / "c.toml")
    assert RunConfig.from_file(tmp_path / "c.toml") == run


def test_tracker_config_round_trips_through_run_toml(tmp_path: Path) -> None:
    import tomllib

    import tomli_w

    cfg = TrackerConfig(method="apf", particles=50, iterations=4, legs_particles=7, seed=3,
                        threads=2, stop=9)
    p = tmp_path / "c.toml"
    p.write_text(tomli_w.dumps({"tracker": cfg.to_dict()}))
    assert TrackerConfig.from_file(p) == cfg
    assert TrackerConfig.from_dict(tomllib.loads(p.read_text())["tracker"]) == cfg
    with pytest.raises(InputError, match=r"c\.toml: \[tracker\] particles: expected an "
                                         r"integer, got 'many'"):
        p.write_text("[tracker]\nparticles = 'many'\n")
        TrackerConfig.from_file(p)
    with pytest.raises(InputError, match=r"background_choose must be one of fitness, last, "
                                         r"got 'best'"):
        TrackerConfig(background_choose="best")


def test_evaluation_json_is_strict_with_missing_markers(capture_dir: Path,
                                                        tmp_path: Path) -> None:
    """A truth with a marker missing throughout gives null, not a bare NaN token."""
    import json

    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.io.markers import write_trc

    cap = open_capture(capture_dir)
    run = tmp_path / "run"
    track(cap, _cfg(overlay_every=0, stop=2), run, progress=False)
    md = cap.truth_markers()
    assert md is not None
    xyz = np.array(md.xyz)
    xyz[:, 0] = np.nan
    write_trc(tmp_path / "t.trc", md.names, xyz, md.fps)
    evaluate_run(run, tmp_path / "t.trc", plots=False)
    text = (run / "evaluation.json").read_text()
    assert "NaN" not in text
    doc = json.loads(text)
    assert doc["per_marker"][md.names[0]]["mean_error_mm"] is None
