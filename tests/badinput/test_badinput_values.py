"""Values out of range, through the installed ``swarmcap`` command (README, "Errors").

Every field of the settings tree that ``--config`` reads (``[tracker]`` with its ``glpso``,
``glpso.pso``, ``apf`` and ``sigma`` tables, ``[cues]`` with ``fg`` and ``fg.prior``,
``[fitness]``) is range-checked where it is parsed: exit 2, one ``error:`` line naming the
file, the table and the key, the value and the allowed range.  Calibrations with an absurd
lens or camera position are refused naming the file and the camera; and a few options and
layouts whose messages were unclear.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from swarmcap.errors import Interrupted

from .conftest import DATA, run_cli
from .test_badinput_cli import Case, Ctx, _pose2sim_trial, _track, check_case


def _cfg_case(id: str, text: str, *mention: str, cmd: str = "track") -> Case:
    """``swarmcap track|batch … --config tracker.toml`` with ``text``: refused naming the file
    and ``mention``."""
    def args(c: Ctx) -> list[str]:
        cfg = str(c.write("tracker.toml", text))
        if cmd == "batch":
            return ["batch", str(c.tmp), "--config", cfg, "--out", str(c.out)]
        return _track(c, "--config", cfg)
    return Case(id, args, ("tracker.toml", *mention))


CONFIG_CASES = [
    # [cues]
    _cfg_case("cues-canny-low-neg", "[cues]\ncanny_low = -5\n", "[cues]", "canny_low", "-5",
              "2040"),
    _cfg_case("cues-canny-high-huge", "[cues]\ncanny_high = 1e6\n", "canny_high", "2040"),
    _cfg_case("cues-canny-high-below-low", "[cues]\ncanny_low = 90\ncanny_high = 20\n",
              "canny_high", "canny_low"),
    _cfg_case("cues-edge-dilate-neg", "[cues]\nedge_dilate_px = -1\n", "edge_dilate_px", "-1",
              "0..200"),
    _cfg_case("cues-edge-cap-300", "[cues]\nedge_cap_px = 300\n", "edge_cap_px", "1..255"),
    _cfg_case("cues-edge-cap-below-trunc", "[cues]\nedge_cap_px = 8\n", "edge_cap_px",
              "edge_trunc"),
    _cfg_case("cues-skin-threshold-7", "[cues]\nskin_threshold = 7\n", "skin_threshold", "7",
              "[0, 1]"),
    _cfg_case("cues-knee-frac-neg", "[cues]\nknee_frac = -0.2\n", "knee_frac"),
    _cfg_case("cues-black-level-300", "[cues]\nblack_level = 300\n", "black_level", "255"),
    _cfg_case("cues-prior-px-neg", "[cues]\nprior_px = -25\n", "prior_px"),
    _cfg_case("cues-roi-pad-huge", "[cues]\nroi_pad = 1e9\n", "roi_pad"),
    # [cues.fg], [cues.fg.prior]
    _cfg_case("fg-median-frames-0", "[cues.fg]\nmedian_frames = 0\n", "[cues.fg]",
              "median_frames", "0", "1..10000"),
    _cfg_case("fg-open-px-neg", "[cues.fg]\nopen_px = -3\n", "open_px", "-3"),
    _cfg_case("fg-close-px-neg", "[cues.fg]\nclose_px = -7\n", "close_px"),
    _cfg_case("fg-k-cd-0", "[cues.fg]\nk_cd = 0\n", "k_cd", "(0, 100]"),
    _cfg_case("fg-shadow-lo-2", "[cues.fg]\nshadow_lo = 2\n", "shadow_lo", "[0, 1]"),
    _cfg_case("fg-mog-history-0", "[cues.fg]\nmog_history = 0\n", "mog_history"),
    _cfg_case("fg-grabcut-iters-0", "[cues.fg]\ngrabcut_iters = 0\n", "grabcut_iters"),
    _cfg_case("fg-hole-frac-neg", "[cues.fg]\nhole_frac = -1\n", "hole_frac"),
    _cfg_case("fg-min-prior-px-neg", "[cues.fg]\nmin_prior_px = -50\n", "min_prior_px"),
    _cfg_case("fg-prior-k-ring-0", "[cues.fg.prior]\nk_ring = 0\n", "[cues.fg.prior]",
              "k_ring"),
    _cfg_case("fg-prior-dilate-neg", "[cues.fg.prior]\ndilate_px = -17\n", "dilate_px"),
    # [fitness]
    _cfg_case("fitness-w1-neg", "[fitness]\nw1 = -1\n", "[fitness]", "w1", "-1", "[0, 100]"),
    _cfg_case("fitness-w3-huge", "[fitness]\nw3 = 1e9\n", "w3"),
    _cfg_case("fitness-weights-all-0", "[fitness]\nw1 = 0\nw2 = 0\nw3 = 0\n", "[fitness]",
              "every term"),
    _cfg_case("fitness-terms-all-off", "[fitness]\nuse_f1 = false\nuse_f2 = false\n"
              "use_f3 = false\n", "use_f1", "every term"),
    _cfg_case("fitness-on-terms-weigh-0", "[fitness]\nw1 = 0\nuse_f2 = false\nw3 = 0\n",
              "every term"),
    _cfg_case("fitness-near-0", "[fitness]\nnear = 0\n", "near"),
    _cfg_case("fitness-edge-trunc-1000", "[fitness]\nedge_trunc = 1000\n", "edge_trunc"),
    _cfg_case("fitness-floor-weight-neg", "[fitness]\nfloor_weight = -3\n", "floor_weight"),
    _cfg_case("fitness-neutral-sigma-0", "[fitness]\nneutral_sigma_deg = 0\n",
              "neutral_sigma_deg"),
    # [tracker.glpso.pso], [tracker.glpso], [tracker.apf], [tracker.sigma]
    _cfg_case("pso-chi-neg", "[tracker.glpso.pso]\nchi = -1\n", "[tracker.glpso.pso]", "chi",
              "-1", "(0, 1]"),
    _cfg_case("pso-c1-neg", "[tracker.glpso.pso]\nc1 = -2\n", "c1"),
    _cfg_case("pso-w-start-9", "[tracker.glpso.pso]\nw_start = 9\n", "w_start"),
    _cfg_case("pso-ring-k-0", "[tracker.glpso.pso]\nring_k = 0\n", "ring_k"),
    _cfg_case("pso-init-velocity-scale-neg", "[tracker.glpso.pso]\ninit_velocity_scale = -1\n",
              "init_velocity_scale"),
    _cfg_case("glpso-predicted-sigma-neg", "[tracker.glpso]\npredicted_sigma_scale = -1\n",
              "[tracker.glpso]", "predicted_sigma_scale"),
    _cfg_case("apf-survival-0", "[tracker.apf]\nsurvival = 0\n", "[tracker.apf]", "survival"),
    _cfg_case("apf-beta-tol-neg", "[tracker.apf]\nbeta_tol = -1\n", "beta_tol"),
    _cfg_case("apf-mode", "[tracker.apf]\nmode = 'torso'\n", "mode", "torso"),
    _cfg_case("sigma-knee-1e6", "[tracker.sigma]\nknee_deg = 1e6\n", "[tracker.sigma]",
              "knee_deg", "[0, 90]"),
    _cfg_case("sigma-pelvis-neg", "[tracker.sigma]\npelvis_xy_m = -0.05\n", "pelvis_xy_m"),
    _cfg_case("sigma-reference-fps-0", "[tracker.sigma]\nreference_fps = 0\n", "reference_fps"),
    # [tracker]: named by file and key (and the option with the same rule, where there is one)
    _cfg_case("tracker-checkpoint-every-0", "[tracker]\ncheckpoint_every = 0\n", "[tracker]",
              "checkpoint_every", "1..2147483648"),
    _cfg_case("tracker-background-passes-0", "[tracker]\nbackground_passes = 0\n",
              "background_passes", "1..10"),
    _cfg_case("tracker-background-passes-99", "[tracker]\nbackground_passes = 99\n",
              "background_passes"),
    _cfg_case("tracker-threads-0", "[tracker]\nthreads = 0\n", "[tracker]", "threads", "--threads"),
    _cfg_case("tracker-start-neg", "[tracker]\nstart = -1\n", "start", "-1"),
    _cfg_case("tracker-particles-2", "[tracker]\nparticles = 2\n", "[tracker]", "particles",
              "--particles", "3..100000"),
    _cfg_case("tracker-iterations-0", "[tracker]\niterations = 0\n", "iterations"),
    _cfg_case("tracker-seed-neg", "[tracker]\nseed = -1\n", "seed", "--seed"),
    _cfg_case("tracker-overlay-every-neg", "[tracker]\noverlay_every = -1\n", "overlay_every"),
    _cfg_case("tracker-work-scale-3", "[tracker]\nwork_scale = 3\n", "work_scale"),
    _cfg_case("tracker-floor-z-9", "[tracker]\nfloor_z = 9\n", "floor_z"),
    _cfg_case("tracker-tol-neg", "[tracker]\nbackground_tol_mm = -1\n", "background_tol_mm"),
    _cfg_case("tracker-method", "[tracker]\nmethod = 'sgd'\n", "[tracker]", "sgd"),
    _cfg_case("tracker-keys-only-file", "checkpoint_every = 0\n", "checkpoint_every"),
    _cfg_case("batch-config-checkpoint", "[tracker]\ncheckpoint_every = -3\n",
              "checkpoint_every", cmd="batch"),
    _cfg_case("batch-config-chi", "[tracker.glpso.pso]\nchi = 5\n", "chi", cmd="batch"),
]

def _calib_case(id: str, field: str, value: list[float], *mention: str) -> Case:
    """``track`` on the tiny capture with ``cam01``'s ``field`` of calibration.toml set to
    ``value``: refused naming the file and the camera."""
    def args(c: Ctx) -> list[str]:
        import tomllib

        import tomli_w

        cap = c.copy_capture()
        p = cap / "calibration.toml"
        doc = tomllib.loads(p.read_text())
        doc["cam01"][field] = value
        p.write_text(tomli_w.dumps(doc))
        return _track(c, cap=cap)
    return Case(id, args, ("calibration.toml", "cam01", *mention))


def _golden_calib(c: Ctx, old: str, new: str) -> list[str]:
    p = c.write("Calib.toml", (DATA / "calib" / "Calib.toml").read_text().replace(old, new, 1))
    return ["calib", "show", str(p), "--no-png"]


def _intri_only(c: Ctx) -> Path:
    d = c.tmp / "em"
    d.mkdir()
    shutil.copy(DATA / "calib" / "intri.yml", d / "intri.yml")
    return d


def _pose2sim_intri_only(c: Ctx) -> list[str]:
    trial = _pose2sim_trial(c)
    calib = trial.parent / "calibration"
    (calib / "Calib_board.toml").unlink()
    shutil.copy(DATA / "calib" / "intri.yml", calib / "intri.yml")
    return _track(c, cap=trial)


def _empty(c: Ctx) -> Path:
    d = c.tmp / "notruth"
    d.mkdir()
    return d


def _two_calibration_session(c: Ctx) -> list[str]:
    trial = _pose2sim_trial(c, two=True, config="[project]\nframe_rate = 24\n")
    return ["batch", str(trial.parent), "--out", str(c.out)]


CALIB_CASES = [
    _calib_case("calib-k1-1e6", "distortions", [1e6, 0, 0, 0, 0], "distortion", "1e+06"),
    _calib_case("calib-k1-fold", "distortions", [-2.0, 0, 0, 0, 0], "distortion", "monotonic"),
    _calib_case("calib-k2-fold", "distortions", [0, -30.0, 0, 0, 0], "distortion",
                "monotonic"),
    _calib_case("calib-k3-huge", "distortions", [0, 0, 0, 0, 1e4], "distortion"),
    _calib_case("calib-p1-3", "distortions", [0, 0, 3.0, 0, 0], "tangential"),
    _calib_case("calib-t-1e30", "translation", [1e30, 0.0, 0.0], "translation",
                "m from the world origin"),
    _calib_case("calib-t-1e9", "translation", [0.0, 1e9, 4.0], "translation"),
    Case("calib-show-k1-1e6", lambda c: _golden_calib(
        c, "distortions = [ -0.1,", "distortions = [ 1e6,"), ("Calib.toml", "camA", "1e+06")),
    Case("calib-show-t-far", lambda c: _golden_calib(
        c, "translation = [ 0.0, 0.98", "translation = [ 1e12, 0.98"),
        ("Calib.toml", "camA", "translation")),
    Case("calib-show-intri-only-folder", lambda c: ["calib", "show", str(_intri_only(c)),
                                                    "--no-png"], ("extri.yml", "missing")),
    Case("calib-show-intri-only-file", lambda c: ["calib", "show", str(
        _intri_only(c) / "intri.yml"), "--no-png"], ("extri.yml", "missing")),
    Case("pose2sim-intri-only", _pose2sim_intri_only, ("extri.yml", "missing")),
]

OPTION_CASES = [
    Case("evaluate-truth-dir-without-truth", lambda c: ["evaluate", str(c.copy_run()),
                                                        "--truth", str(_empty(c))],
         ("--truth", "notruth", "truth/"), out=lambda c: c.tmp / "run"),
    Case("track-live-70000", lambda c: _track(c, "--live", "70000"), ("--live", "65535")),
    Case("track-live-neg", lambda c: _track(c, "--live=-80"), ("--live", "-80")),
    Case("track-live-neg-space", lambda c: _track(c, "--live", "-1"), ("--live",)),
    Case("batch-scheduler-refused", lambda c: ["batch", str(c.tmp), "--scheduler",
                                               "tcp://127.0.0.1:1", "--out", str(c.out)],
         ("--scheduler", "tcp://127.0.0.1:1", "cannot reach")),
    Case("batch-scheduler-bad-port", lambda c: ["batch", str(c.tmp), "--scheduler",
                                                "tcp://127.0.0.1:99999", "--out", str(c.out)],
         ("--scheduler",)),
    Case("batch-two-calibrations", _two_calibration_session, ("--calibration",)),
]

CASES = CONFIG_CASES + CALIB_CASES + OPTION_CASES


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_value(case: Case, tmp_path: Path, tiny_capture: Path, tiny_run: Path) -> None:
    t0 = time.monotonic()
    check_case(case, Ctx(tmp_path, tiny_capture, tiny_run))
    if case.id.startswith("batch-scheduler"):  # not Dask's 30 s connect timeout
        assert time.monotonic() - t0 < 20


FAST = ("[tracker]\nbackground_passes = 1\nrefine_cameras = false\nestimate_body = false\n"
        "estimate_floor = false\ninit_refine = false\n")


def _videos(cap: Path, folder: Path) -> None:
    import cv2

    folder.mkdir(parents=True)
    for cam in ("cam01", "cam02", "cam03"):
        w = cv2.VideoWriter(str(folder / f"{cam}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 24.0,
                            (96, 64))
        for k in range(3):
            w.write(cv2.imread(str(cap / "images" / cam / f"{k:06d}.png")))
        w.release()


def test_batch_anipose_session_on_dask(tmp_path: Path, tiny_capture: Path) -> None:
    """An anipose session (``calibration/calibration.toml`` beside trial folders with
    ``videos-raw/``): ``calibration/`` is not a trial, the trial is tracked as ``track``
    opens it, and the Dask workers' warnings reach the terminal in our one-line form."""
    pytest.importorskip("distributed")
    session = tmp_path / "session"
    (session / "calibration").mkdir(parents=True)
    shutil.copy(tiny_capture / "calibration.toml", session / "calibration" / "calibration.toml")
    _videos(tiny_capture, session / "trial1" / "videos-raw")
    cfg = tmp_path / "fast.toml"
    cfg.write_text(FAST)
    res = run_cli(["batch", str(session), "--config", str(cfg), "--particles", "6",
                   "--iterations", "1", "--overlay-every", "0", "--scheduler", "dask-local:1",
                   "--out", str(tmp_path / "out")], timeout=300)
    assert res.rc == 0, res.text
    rows = (tmp_path / "out" / "summary.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[1].startswith("trial1"), rows
    raw = [ln for ln in res.err.splitlines() if ln.strip() and not ln.startswith("warning:")
           and not ln.startswith("trial1:")]
    assert raw == [], res.err


def test_find_trials_pose2sim_session(tmp_path: Path, tiny_capture: Path) -> None:
    """Pose2Sim's session layout (``Config.toml``, ``calibration/`` with several
    calibrations, trial folders with ``videos/``): every trial is found with
    ``--calibration``, as ``track --calibration`` opens it; the session itself when it is
    the one trial (Pose2Sim's single-trial demo)."""
    from swarmcap.batch.session import find_trials

    session = tmp_path / "S"
    (session / "calibration").mkdir(parents=True)
    for name in ("Calib_board.toml", "Calib_scene.toml"):
        shutil.copy(tiny_capture / "calibration.toml", session / "calibration" / name)
    (session / "Config.toml").write_text("[project]\nframe_rate = 24\n")
    for trial in ("Trial_1", "Trial_2"):
        (session / trial / "videos").mkdir(parents=True)
        for cam in ("cam01", "cam02", "cam03"):
            (session / trial / "videos" / f"{cam}.mp4").write_bytes(b"")
    calib = session / "calibration" / "Calib_scene.toml"
    assert [t.name for t in find_trials(session, calib)] == ["Trial_1", "Trial_2"]
    single = tmp_path / "Demo"
    shutil.copytree(session / "calibration", single / "calibration")
    shutil.copytree(session / "Trial_1" / "videos", single / "videos")
    assert find_trials(single, calib) == [single]


def test_interrupt_message_of_commands_without_resume() -> None:
    """``batch`` and ``demo`` have no ``--resume``: their interruption says what works."""
    exc = Interrupted("at frame 3 (frames 0..2 saved in R/checkpoint.npz); continue with "
                      "--resume")
    text = str(exc.instead("run the same command again"))
    assert text == "at frame 3 (frames 0..2 saved in R/checkpoint.npz); run the same command again"
    assert "--resume" not in str(Interrupted("after the last frame (9), while writing the run "
                                             "files; continue with --resume to write them"
                                             ).instead("x"))
