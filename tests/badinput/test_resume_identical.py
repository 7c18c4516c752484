"""``swarmcap track --resume`` after SIGINT, SIGTERM or ``kill -9`` gives the poses of the run
that was never interrupted, bit for bit, on every route: a capture with a clean plate (one
pass), footage without one (passes on rebuilt plates, ``RUN/passes/<k>``), and a run that
finds its initial pose itself (interrupted while it does; the skin learned there is kept in
``RUN/cache``).

The signal is sent once the checkpoint (``checkpoint_every = 1``) holds ``k`` frames, so it
lands inside frame ``k + 1`` (made slow enough: 320×240, 600 particles; the signal waits 0.4
of a frame after the checkpoint, past the cues, so that it lands in the optimiser).  Also
here: checkpoints that must be refused (a NaN pose, frames outside the range) and the
:class:`~swarmcap.track.state.RunState` snapshot the checkpoint is written from.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from .conftest import run_cli, snapshot, swarmcap_command

TRACK = ["--particles", "600", "--iterations", "10", "--no-progress", "--overlay-every", "0",
         "--seed", "4"]
FRAMES = 8


@dataclass(frozen=True)
class Case:
    """A capture, the track arguments (without ``--out``) and its uninterrupted run."""

    capture: Path
    args: list[str]
    baseline: Path
    checkpoint: str  # where the checkpoint of the pass to interrupt lives, "{pass}" filled in
    frame_s: float  # the baseline's median time per frame

    @property
    def delay(self) -> float:
        """How long after a checkpoint the signal is sent: past the cues, in the optimiser
        (which draws from the generator)."""
        return 0.4 * self.frame_s


def _synth(out: Path, frames: int) -> None:
    r = run_cli(["synth", "--rig", "ring-3", "--size", "320x240", "--frames", str(frames),
                 "--seed", "3", "--no-progress", "--out", str(out)])
    assert r.rc == 0, r.text


def _case(root: Path, config: str, *, plate: bool, pose: bool, checkpoint: str,
          frames: int = FRAMES) -> Case:
    cap = root / "capture"
    _synth(cap, frames)
    if not plate:
        shutil.rmtree(cap / "background")
    if not pose:
        (cap / "initial_pose.toml").unlink()
    cfg = root / "config.toml"
    cfg.write_text(config)
    args = ["track", str(cap), *TRACK, "--config", str(cfg)]
    base = root / "baseline"
    r = run_cli([*args, "--out", str(base)], timeout=300)
    assert r.rc == 0, r.text
    frame_s = float(np.median([float(r["frame_s"]) for r in
                               csv.DictReader(io.StringIO((base / "fitness.csv").read_text()))]))
    return Case(cap, args, base, checkpoint, frame_s)


@pytest.fixture(scope="module")
def plate_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """A capture with clean plates and an initial pose: one pass."""
    return _case(tmp_path_factory.mktemp("plate"), "[tracker]\ncheckpoint_every = 1\n",
                 plate=True, pose=True, checkpoint="checkpoint.npz")


@pytest.fixture(scope="module")
def passes_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """The same footage without its background/: two passes on rebuilt plates."""
    return _case(tmp_path_factory.mktemp("passes"),
                 "[tracker]\ncheckpoint_every = 1\nbackground_passes = 2\n"
                 "background_tol_mm = 0.0\n",
                 plate=False, pose=True, checkpoint="passes/{pass}/checkpoint.npz")


@pytest.fixture(scope="module")
def auto_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """A capture with plates but no initial pose (found automatically, with the skin learned
    there and kept in RUN/cache)."""
    return _case(tmp_path_factory.mktemp("auto"),
                 "[tracker]\ncheckpoint_every = 1\nlearn_skin = true\n",
                 plate=True, pose=False, checkpoint="checkpoint.npz", frames=4)


def _frames_in(path: Path) -> int:
    """Frames held by a checkpoint, -1 while there is none (written by temp and rename)."""
    try:
        with np.load(path) as ck:
            return int(ck["frames"].shape[0])
    except (OSError, ValueError, KeyError, EOFError):
        return -1


def _pose_columns(path: Path) -> list[dict[str, str]]:
    """``fitness.csv`` without its timing columns (``*_s``), which no seed fixes."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [{k: v for k, v in r.items() if not k.endswith("_s")} for r in rows]


def _interrupt_and_resume(case: Case, out: Path, sig: signal.Signals, frames: int,
                          in_pass: int = 1, wait: float | None = None) -> str:
    """Track into ``out``, send ``sig`` ``wait`` seconds (default :attr:`Case.delay`) after
    the checkpoint of pass ``in_pass`` holds ``frames`` frames, check the exit, resume, and
    compare with the baseline; returns what the interrupted run printed on stderr."""
    ck = out / case.checkpoint.format(**{"pass": in_pass})
    p = subprocess.Popen([swarmcap_command(), *case.args, "--out", str(out)], text=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         stdin=subprocess.DEVNULL)
    deadline = time.time() + 240
    while p.poll() is None and time.time() < deadline:
        if _frames_in(ck) >= frames:
            time.sleep(case.delay if wait is None else wait)
            break
        time.sleep(0.005)
    if p.poll() is not None:
        _, err = p.communicate()
        pytest.fail(f"the run ended (exit {p.returncode}) before the signal was sent: {err}")
    p.send_signal(sig)
    _, err = p.communicate(timeout=240)
    if sig == signal.SIGKILL:
        assert p.returncode == -signal.SIGKILL, err
    else:
        assert p.returncode == 130, err
        assert "Traceback" not in err, err
        assert any(ln.startswith("interrupted") and "--resume" in ln
                   for ln in err.splitlines()), err
    assert not (out / "run.toml").exists()
    res = run_cli([*case.args, "--out", str(out), "--resume"], timeout=300)
    assert res.rc == 0, res.text
    assert (out / "poses.csv").read_text() == (case.baseline / "poses.csv").read_text(), (
        f"{sig.name} after {frames} frames (pass {in_pass}): other poses after --resume")
    assert _pose_columns(out / "fitness.csv") == _pose_columns(case.baseline / "fitness.csv")
    return err


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "frames"), [(signal.SIGINT, 0), (signal.SIGTERM, 3),
                                              (signal.SIGKILL, 5)],
                         ids=["sigint-frame0", "sigterm-frame3", "kill9-frame5"])
def test_resume_with_plate_is_identical(plate_case: Case, tmp_path: Path,
                                        sig: signal.Signals, frames: int) -> None:
    """One pass: --resume after the signal gives the uninterrupted run's files."""
    _interrupt_and_resume(plate_case, tmp_path / "run", sig, frames)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "in_pass", "frames"),
                         [(signal.SIGINT, 1, 4), (signal.SIGTERM, 2, 0),
                          (signal.SIGKILL, 2, 4)],
                         ids=["sigint-pass1-frame4", "sigterm-pass2-frame0",
                              "kill9-pass2-frame4"])
def test_resume_in_passes_is_identical(passes_case: Case, tmp_path: Path,
                                       sig: signal.Signals, in_pass: int,
                                       frames: int) -> None:
    """Passes on rebuilt plates: interrupted in pass 1 or 2, --resume gives the same files."""
    _interrupt_and_resume(passes_case, tmp_path / "run", sig, frames, in_pass)


@pytest.mark.slow
def test_resume_after_automatic_initial_pose_is_identical(auto_case: Case,
                                                          tmp_path: Path) -> None:
    """No initial pose: SIGINT while the run sets up and finds it (before frame 0 is done);
    --resume starts over from the generator as seeded and gives the same files."""
    err = _interrupt_and_resume(auto_case, tmp_path / "run", signal.SIGINT, 0, wait=1.5)
    assert "no frame finished" in err, err


# ------------------------------------------------------------------ refused checkpoints


def _rewrite_checkpoint(path: Path, **changes: object) -> None:
    with np.load(path) as ck:
        data = {k: ck[k] for k in ck.files}
    data.update({k: np.asarray(v) for k, v in changes.items()})
    buf = io.BytesIO()
    np.savez(buf, **data)
    path.write_bytes(buf.getvalue())


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str], Path]:
    """A finished 4-frame run (96×64) whose run.toml is removed: a checkpoint to resume."""
    root = tmp_path_factory.mktemp("small")
    cap = root / "capture"
    r = run_cli(["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "4", "--seed", "2",
                 "--no-progress", "--out", str(cap)])
    assert r.rc == 0, r.text
    args = ["track", str(cap), "--particles", "6", "--iterations", "1", "--no-progress",
            "--overlay-every", "0"]
    run = root / "run"
    r = run_cli([*args, "--out", str(run)])
    assert r.rc == 0, r.text
    (run / "run.toml").unlink()
    return cap, args, run


def _refused(small_run: tuple[Path, list[str], Path], tmp_path: Path, expect: str,
             **changes: object) -> None:
    _, args, run = small_run
    out = tmp_path / "run"
    shutil.copytree(run, out)
    _rewrite_checkpoint(out / "checkpoint.npz", **changes)
    before = snapshot(out)
    res = run_cli([*args, "--out", str(out), "--resume"])
    assert res.rc == 2, res.text
    lines = res.error_lines()
    assert len(lines) == 1 and "Traceback" not in res.text, res.text
    assert str(out / "checkpoint.npz") in lines[0] and expect in lines[0], lines[0]
    assert snapshot(out) == before, "the run folder changed"


@pytest.mark.parametrize("bad", [np.nan, np.inf])
@pytest.mark.parametrize("where", [-1, 0])
def test_checkpoint_with_a_nonfinite_pose_is_refused(small_run: tuple[Path, list[str], Path],
                                                     tmp_path: Path, bad: float,
                                                     where: int) -> None:
    """A NaN or inf in the last (or the first) pose: exit 2 naming the file, nothing written."""
    with np.load(small_run[2] / "checkpoint.npz") as ck:
        poses = np.array(ck["poses"])
    poses[where, 3] = bad
    _refused(small_run, tmp_path, "finite", poses=poses)


@pytest.mark.parametrize("frames", [[10, 11, 12, 13], [2, 3, 4, 5], [-4, -3, -2, -1]],
                         ids=["beyond-capture", "shifted", "negative"])
def test_checkpoint_outside_the_frame_range_is_refused(
        small_run: tuple[Path, list[str], Path], tmp_path: Path, frames: list[int]) -> None:
    """Checkpoint frames outside the capture's 0..3: exit 2 naming the file, nothing written
    (before: poses.csv, the marker files and run.toml were rewritten with them)."""
    _refused(small_run, tmp_path, "frames", frames=np.array(frames, np.int64))


def test_checkpoint_outside_the_requested_frames_is_refused(
        small_run: tuple[Path, list[str], Path], tmp_path: Path) -> None:
    """A checkpoint of frames 0..3 resumed with --frames 0:2: refused (the settings differ, or
    the frames lie outside the range), nothing written."""
    cap, args, run = small_run
    out = tmp_path / "run"
    shutil.copytree(run, out)
    before = snapshot(out)
    res = run_cli([*args, "--frames", "0:2", "--out", str(out), "--resume"])
    assert res.rc == 2, res.text
    lines = res.error_lines()
    assert len(lines) == 1 and str(out / "checkpoint.npz") in lines[0], res.text
    assert snapshot(out) == before, "the run folder changed"


# ------------------------------------------------------------------ the snapshot


def test_run_state_saves_the_end_of_the_last_finished_frame(tmp_path: Path) -> None:
    """What the generator and the optimiser drew in an unfinished frame is not saved: the
    checkpoint holds the state as of the last :meth:`RunState.add` (or as opened)."""
    from swarmcap.optim.apf import APFState
    from swarmcap.track.state import CHECKPOINT, RunState, load_checkpoint

    state = RunState.open(tmp_path, "fp", seed=7, resume=False)
    fresh = json.dumps(np.random.default_rng(7).bit_generator.state)
    state.rng.random(5)  # frame 0 (or the automatic initial pose) started, then interrupted
    state.save()
    ck = load_checkpoint(tmp_path / CHECKPOINT)
    assert ck.frames == [] and ck.carried is None
    assert json.dumps(ck.rng.bit_generator.state) == fresh

    carried = APFState(np.ones((4, 26)), np.full(4, 0.25))
    state.add(0, np.zeros(26), {"frame": 0.0, "fitness_final": 1.0}, carried)
    after0 = json.dumps(state.rng.bit_generator.state)
    carried.particles[:] = 5.0  # the optimiser works on in frame 1 ...
    state.rng.random(3)  # ... and draws
    state.frames.append(1)  # an interrupt between the appends of add()
    state.save()
    ck = load_checkpoint(tmp_path / CHECKPOINT)
    assert ck.frames == [0] and len(ck.poses) == 1 and len(ck.rows) == 1
    assert json.dumps(ck.rng.bit_generator.state) == after0
    assert ck.carried is not None and np.all(ck.carried.particles == 1.0)
    assert np.all(ck.carried.weights == 0.25)
    # a resumed state saves what it loaded until a frame is added
    ck.rng.random(2)
    ck.save()
    again = load_checkpoint(tmp_path / CHECKPOINT)
    assert json.dumps(again.rng.bit_generator.state) == after0 and again.frames == [0]


@pytest.fixture(scope="module")
def stature_case(tmp_path_factory: pytest.TempPathFactory) -> Case:
    """A capture of unknown stature (no height in capture.toml): the stature search tracks
    the first frames at several heights in RUN/body/<height>/ before the run itself."""
    root = tmp_path_factory.mktemp("stature")
    cap = root / "capture"
    _synth(cap, FRAMES)
    toml = cap / "capture.toml"
    toml.write_text("".join(ln for ln in toml.read_text().splitlines(keepends=True)
                            if not ln.startswith("height = ")))
    cfg = root / "config.toml"
    cfg.write_text("[tracker]\ncheckpoint_every = 1\n")
    args = ["track", str(cap), "--particles", "60", "--iterations", "3", "--no-progress",
            "--overlay-every", "0", "--seed", "4", "--config", str(cfg)]
    base = root / "baseline"
    r = run_cli([*args, "--out", str(base)], timeout=300)
    assert r.rc == 0, r.text
    assert (base / "body").is_dir(), "no stature search ran"
    return Case(cap, args, base, "", 0.0)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "candidate", "frames"),
                         [(signal.SIGINT, 1, 3), (signal.SIGKILL, 3, 5)],
                         ids=["sigint-candidate1", "kill9-candidate3"])
def test_resume_in_the_stature_search_is_identical(stature_case: Case, tmp_path: Path,
                                                   sig: signal.Signals, candidate: int,
                                                   frames: int) -> None:
    """Interrupted while the ``candidate``-th stature is tracked (after ``frames`` of its
    frames): the resumed run picks the same stature and gives the same poses."""
    heights = sorted(p.name for p in (stature_case.baseline / "body").iterdir())
    sub = heights[candidate]
    case = Case(stature_case.capture, stature_case.args, stature_case.baseline,
                f"body/{sub}/checkpoint.npz", 0.0)
    _interrupt_and_resume(case, tmp_path / "run", sig, frames, wait=0.0)
    assert (tmp_path / "run" / "run.toml").read_text().split("[body_estimate]")[1].split(
        "[")[0] == (stature_case.baseline / "run.toml").read_text().split(
        "[body_estimate]")[1].split("[")[0]
