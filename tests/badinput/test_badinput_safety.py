"""Nothing of the user's is lost: through the installed ``swarmcap`` command.

- names read from files (cameras) never become paths outside the output;
- ``--force`` removes only what swarmcap wrote (the folder's manifest), never an input and
  never a file of the user's, whatever it is called;
- an output folder that is or holds an input is refused;
- one writer per output folder (a lock; a stale one is taken over);
- single-file outputs never overwrite the input, nor an existing file without ``--force``;
- reruns of ``batch`` and ``experiment`` with other settings are refused, never mixed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from .conftest import DATA, leftovers, run_cli, snapshot, swarmcap_command

TRACK = ["--particles", "6", "--iterations", "1", "--no-progress", "--overlay-every", "0"]
SYNTH = ["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "2", "--no-progress"]


def _one_error(res: object, *words: str) -> None:
    from .conftest import Result

    assert isinstance(res, Result)
    where = f"--- stdout\n{res.out}\n--- stderr\n{res.err}"
    assert "Traceback" not in res.text, where
    assert res.rc == 2, where
    lines = res.error_lines()
    assert len(lines) == 1, where
    for w in words:
        assert w.lower() in lines[0].lower(), f"{w!r} not named\n{where}"


def _tree(root: Path) -> dict[str, tuple[bool, int, int]]:
    """Every entry under ``root`` (not following links): kind, size, a file's mtime (a
    folder's changes with the write test of an output check, which leaves nothing)."""
    out = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        d = p.is_dir() and not p.is_symlink()
        out[p.relative_to(root).as_posix()] = (d, 0 if d else st.st_size,
                                               0 if d else st.st_mtime_ns)
    return out


# --------------------------------------------------------------------------- names → paths
def _rename_camera(cap: Path, old: str, new: str) -> None:
    cal = cap / "calibration.toml"
    text = cal.read_text()
    assert f'name = "{old}"' in text
    cal.write_text(text.replace(f'name = "{old}"', f"name = {json.dumps(new)}"))


BAD_NAMES = ["../../x", "../x", "/abs/x", "..", ".", "a/b", "a\\b", "C:x", "cam\x01"]


@pytest.mark.parametrize("name", BAD_NAMES, ids=[repr(n) for n in BAD_NAMES])
def test_camera_name_from_a_calibration_never_becomes_a_path(name: str, tmp_path: Path,
                                                             tiny_capture: Path) -> None:
    work = tmp_path / "deep" / "er"
    cap = work / "cap"
    shutil.copytree(tiny_capture, cap)
    _rename_camera(cap, "cam02", name)
    before = _tree(tmp_path)
    every = name in ("../../x", "/abs/x")  # every command for two of them
    for args in (["track", str(cap), *TRACK, "--out", str(work / "run")],
                 ["cues", str(cap), "--out", str(work / "cues")],
                 [*SYNTH[:1], "--rig", str(cap / "calibration.toml"), "--frames", "2",
                  "--no-progress", "--out", str(work / "syn")],
                 ["calib", "show", str(cap / "calibration.toml"), "--png",
                  str(work / "rig.png")],
                 ["calib", "convert", str(cap / "calibration.toml"), str(work / "em")]
                 )[:5 if every else 1]:
        res = run_cli(args, cwd=work)
        _one_error(res, "calibration.toml", "camera")
        assert _tree(tmp_path) == before, f"something was written: swarmcap {args}"


def test_easymocap_camera_names_are_checked(tmp_path: Path) -> None:
    em = tmp_path / "em"
    r = run_cli(["calib", "convert", str(DATA / "calib" / "Calib.toml"), str(em)])
    assert r.rc == 0, r.text
    for name in ("intri.yml", "extri.yml"):
        text = (em / name).read_text()
        first = text.split("names:")[1].split("- ")[1].split()[0]
        (em / name).write_text(text.replace(f"- {first}", '- "../../evil"', 1))
    before = _tree(tmp_path)
    res = run_cli(["calib", "show", str(em / "intri.yml"), "--png", str(tmp_path / "r.png")])
    _one_error(res, "../../evil", "path separator")
    assert _tree(tmp_path) == before


def test_check_name_and_inside_keep_every_accepted_name_inside(tmp_path: Path) -> None:
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from swarmcap.errors import InputError
    from swarmcap.paths import check_name, inside, name_problem

    root = tmp_path / "out"
    root.mkdir()

    @settings(max_examples=300, deadline=None)
    @given(st.text(min_size=0, max_size=40))
    def prop(name: str) -> None:
        if name_problem(name) is None:
            p = inside(root, name)
            assert os.path.commonpath([os.path.realpath(root), os.path.realpath(p)]) == \
                os.path.realpath(root)
            assert p.parent == root
        else:
            with pytest.raises(InputError):
                check_name(name, "camera")

    prop()
    (root / "link").symlink_to(tmp_path)
    with pytest.raises(InputError, match="outside"):
        inside(root, "link", "x")


# --------------------------------------------------------------------------- --force
def _user_file(folder: Path, rel: str = "notes.txt") -> Path:
    """A file of the user's at ``folder/rel``; returns the outermost path the user made (the
    file, or the first folder on its way that did not exist)."""
    p = folder / rel
    made = next((q for q in reversed(p.parents) if folder in q.parents and not q.exists()), p)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("the user's own analysis")
    return made


Maker = Callable[[Path, Path, Path], list[str]]


def _track_args(cap: Path, out: Path, tmp: Path) -> list[str]:
    return ["track", str(cap), *TRACK, "--out", str(out)]


def _synth_args(cap: Path, out: Path, tmp: Path) -> list[str]:
    return [*SYNTH, "--out", str(out)]


def _cues_args(cap: Path, out: Path, tmp: Path) -> list[str]:
    return ["cues", str(cap), "--frames", "0:1", "--out", str(out)]


def _ik_args(cap: Path, out: Path, tmp: Path) -> list[str]:
    trc = tmp / "inputs" / "m.trc"
    trc.parent.mkdir(exist_ok=True)
    shutil.copy(cap / "truth" / "markers.trc", trc)  # the capture's 39 Plug-in Gait markers
    return ["ik", str(trc), "--out", str(out)]


MAKERS: dict[str, Maker] = {"track": _track_args, "synth": _synth_args, "cues": _cues_args,
                            "ik": _ik_args}


@pytest.mark.parametrize("cmd", list(MAKERS))
@pytest.mark.parametrize("where", ["notes.txt", "plots/mine.png", "cache/keep/me.csv"])
def test_force_never_removes_a_file_it_did_not_write(cmd: str, where: str, tmp_path: Path,
                                                     tiny_capture: Path) -> None:
    out = tmp_path / "out"
    args = MAKERS[cmd](tiny_capture, out, tmp_path)
    first = run_cli(args)
    assert first.rc == 0, first.text
    made = _user_file(out, where)
    before = snapshot(out)
    res = run_cli([*args, "--force"])
    _one_error(res, str(out), made.relative_to(out).as_posix())
    assert snapshot(out) == before
    assert leftovers(out.parent) == []
    if made.is_dir():  # once the user's things are gone, --force replaces the folder
        shutil.rmtree(made)
    else:
        made.unlink()
    again = run_cli([*args, "--force"])
    assert again.rc == 0, again.text


@pytest.mark.parametrize("cmd", list(MAKERS))
def test_force_refuses_a_changed_file_of_its_own(cmd: str, tmp_path: Path,
                                                 tiny_capture: Path) -> None:
    """A file swarmcap wrote, then rewritten by the user (another size), is the user's now."""
    out = tmp_path / "out"
    args = MAKERS[cmd](tiny_capture, out, tmp_path)
    assert run_cli(args).rc == 0
    own = sorted(p for p in out.rglob("*") if p.is_file() and not p.name.startswith("."))[0]
    own.write_bytes(own.read_bytes() + b"\n# edited by the user\n")
    before = snapshot(out)
    res = run_cli([*args, "--force"])
    _one_error(res, own.name)
    assert snapshot(out) == before


GENERIC = ["poses.csv", "fitness.csv", "run.toml", "checkpoint.npz", "timing.json",
           "calibration.toml", "capture.toml", "ik.json", "run/", "capture/", "passes/"]


_CMDS = [*MAKERS, "demo"]
# every name with one command (in turn), every command with two of the names
_PAIRS = sorted({(_CMDS[k % len(_CMDS)], n) for k, n in enumerate(GENERIC)}
                | {(c, n) for c in _CMDS for n in ("poses.csv", "run/")})


@pytest.mark.parametrize(("cmd", "name"), _PAIRS, ids=[f"{c}-{n}" for c, n in _PAIRS])
def test_force_never_clears_a_folder_swarmcap_did_not_make(cmd: str, name: str, tmp_path: Path,
                                                           tiny_capture: Path) -> None:
    """A folder of the user's that holds files with swarmcap's names is not swarmcap's."""
    out = tmp_path / "out"
    out.mkdir()
    if name.endswith("/"):
        _user_file(out, name + "data.txt")
    else:
        _user_file(out, name)
    _user_file(out, "thesis.docx")
    before = snapshot(out)
    args = (["demo", "--frames", "2", "--size", "96x64", "--particles", "6", "--iterations",
             "1", "--out", str(out)] if cmd == "demo" else MAKERS[cmd](tiny_capture, out,
                                                                        tmp_path))
    res = run_cli([*args, "--force"])
    _one_error(res, str(out))
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


def test_force_after_evaluate_report_export_still_knows_its_files(tmp_path: Path,
                                                                  tiny_capture: Path) -> None:
    out = tmp_path / "run"
    args = _track_args(tiny_capture, out, tmp_path)
    assert run_cli(args).rc == 0
    for more in (["evaluate", str(out)], ["report", str(out)],
                 ["export", str(out), "--format", "bvh"]):
        r = run_cli(more)
        assert r.rc == 0, r.text
    res = run_cli([*args, "--force"])
    assert res.rc == 0, res.text


def _slow_track(tmp: Path, frames: int) -> list[str]:
    """``swarmcap track`` of a new 320×240 capture of ``frames`` frames into ``tmp/run`` at a
    budget slow enough (about a second a frame) to act while it runs."""
    cap = tmp / "cap"
    assert run_cli([*SYNTH[:4], "320x240", "--frames", str(frames), "--no-progress", "--out",
                    str(cap)]).rc == 0
    return ["track", str(cap), "--particles", "200", "--iterations", "5", "--no-progress",
            "--overlay-every", "0", "--out", str(tmp / "run")]


def _killed_run(tmp: Path) -> tuple[list[str], Path]:
    """``swarmcap track`` killed (SIGKILL) a few frames in: its arguments and run folder."""
    args = _slow_track(tmp, 8)
    out = tmp / "run"
    p = subprocess.Popen([swarmcap_command(), *args], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (out / "fitness.csv").exists() and time.time() < deadline and p.poll() is None:
        time.sleep(0.02)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    assert (out / ".swarmcap-files.json").is_file()
    return args, out


def test_force_after_kill_9_replaces_the_unfinished_run(tmp_path: Path) -> None:
    """A run killed before it could list its files: what it wrote is still known as its own
    (new since it claimed the folder, not there before, written while it was alive)."""
    args, out = _killed_run(tmp_path)
    res = run_cli([*args, "--force", "--frames", "0:2"])
    assert res.rc == 0, res.text
    assert (out / "run.toml").is_file()


def test_force_after_kill_9_keeps_what_the_user_put_there_later(tmp_path: Path) -> None:
    """A file the user writes into a killed run's folder a while after the kill (here: its
    mtime two minutes after the run's last sign of life) is the user's."""
    from swarmcap.io.outdir import HEARTBEAT_SLACK_S, MANIFEST

    args, out = _killed_run(tmp_path)
    later = (out / MANIFEST).stat().st_mtime + 2 * HEARTBEAT_SLACK_S
    for rel in ("notes.txt", "plots/mine.png"):
        _user_file(out, rel)
        os.utime(out / rel, (later, later))
    before = snapshot(out)
    res = run_cli([*args, "--force"])
    _one_error(res, "notes.txt", "plots/mine.png")
    assert snapshot(out) == before
    res = run_cli([*args, "--resume"])  # and the run itself goes on
    assert res.rc == 0, res.text
    assert (out / "notes.txt").read_text() == "the user's own analysis"


def test_force_through_a_symlink_keeps_the_link(tmp_path: Path) -> None:
    real = tmp_path / "real"
    assert run_cli([*SYNTH, "--out", str(real)]).rc == 0
    link = tmp_path / "link"
    link.symlink_to(real)
    res = run_cli([*SYNTH, "--seed", "3", "--out", str(link), "--force"])
    assert res.rc == 0, res.text
    assert link.is_symlink() and (link / "calibration.toml").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_interrupted_synth_force_leaves_the_old_capture_as_it_was(tmp_path: Path) -> None:
    out = tmp_path / "cap"
    assert run_cli([*SYNTH, "--out", str(out)]).rc == 0
    before = snapshot(out)
    p = subprocess.Popen([swarmcap_command(), "synth", "--rig", "ring-3", "--size", "640x480",
                          "--frames", "40", "--no-progress", "--seed", "5", "--force",
                          "--out", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(".partial-" in q.name for q in tmp_path.iterdir()):
        time.sleep(0.02)
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("synth finished before the interrupt")
    assert p.returncode == 130, err
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


# --------------------------------------------------------------------------- inputs
def test_track_out_holding_the_capture_is_refused(tmp_path: Path, tiny_capture: Path) -> None:
    data = tmp_path / "data"
    shutil.copytree(tiny_capture, data / "c")
    _user_file(data, "poses.csv")
    before = _tree(data)
    for extra in ([], ["--force"], ["--resume"]):
        res = run_cli(["track", str(data / "c"), *TRACK, "--out", str(data), *extra])
        _one_error(res, "input")
        assert _tree(data) == before
    res = run_cli(["track", str(data / "c"), *TRACK, "--out", str(data / "c"), "--force"])
    _one_error(res, "input")
    assert _tree(data) == before


def test_batch_out_the_session_is_refused(tmp_path: Path, tiny_capture: Path) -> None:
    session = tmp_path / "session"
    shutil.copytree(tiny_capture, session / "trial1")
    before = snapshot(session)
    res = run_cli(["batch", str(session), "--out", str(session), "--particles", "6",
                   "--iterations", "1"])
    _one_error(res, "input")
    assert snapshot(session) == before


def test_batch_never_clears_a_users_folder_named_like_a_trial(tmp_path: Path,
                                                              tiny_capture: Path) -> None:
    session = tmp_path / "session"
    shutil.copytree(tiny_capture, session / "trial1")
    out = tmp_path / "out"
    _user_file(out / "trial1", "my_notes.txt")
    before = snapshot(out)
    res = run_cli(["batch", str(session), "--out", str(out), "--particles", "6",
                   "--iterations", "1", "--overlay-every", "0"])
    _one_error(res, "my_notes.txt")
    assert snapshot(out) == before


@pytest.mark.parametrize("cmd", ["ik", "synth"])
def test_force_into_the_folder_of_the_input_is_refused(cmd: str, tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    folder.mkdir()
    if cmd == "ik":
        src = folder / "walk.trc"
        shutil.copy(DATA / "markers" / "tiny.trc", src)
        args = ["ik", str(src), "--force", "--out", str(folder)]
    else:
        src = folder / "motion.trc"
        shutil.copy(DATA / "markers" / "tiny.trc", src)
        args = [*SYNTH, "--motion", str(src), "--force", "--out", str(folder)]
    before = snapshot(folder)
    res = run_cli(args)
    _one_error(res, str(folder))
    assert snapshot(folder) == before


# --------------------------------------------------------------------------- single files
def test_calib_show_never_overwrites_the_calibration(tmp_path: Path) -> None:
    cal = tmp_path / "Calib.toml"
    shutil.copy(DATA / "calib" / "Calib.toml", cal)
    before = snapshot(tmp_path)
    for png in (cal, tmp_path / "." / "Calib.toml"):
        _one_error(run_cli(["calib", "show", str(cal), "--png", str(png), "--force"]),
                   "input")
    assert snapshot(tmp_path) == before
    mine = tmp_path / "holiday.png"
    mine.write_bytes(b"\x89PNG\r\n\x1a\n" + b"not a rig plot")
    _one_error(run_cli(["calib", "show", str(cal), "--png", str(mine)]), "exists")
    assert mine.read_bytes().endswith(b"not a rig plot")
    # its own plot, from an earlier show, is replaced (the default name, run twice)
    for _ in range(2):
        r = run_cli(["calib", "show", str(cal)], cwd=tmp_path)
        assert r.rc == 0, r.text
    assert (tmp_path / "Calib_rig.png").is_file()


def test_calib_convert_never_overwrites_without_force(tmp_path: Path) -> None:
    cal = tmp_path / "Calib.toml"
    shutil.copy(DATA / "calib" / "Calib.toml", cal)
    em = tmp_path / "em"
    assert run_cli(["calib", "convert", str(cal), str(em)]).rc == 0
    before = _tree(tmp_path)
    # arguments swapped: the destination is the user's calibration
    _one_error(run_cli(["calib", "convert", str(em / "intri.yml"), str(cal)]), "exists")
    # a folder's own intri.yml
    _one_error(run_cli(["calib", "convert", str(cal), str(em)]), "intri.yml", "exists")
    _one_error(run_cli(["calib", "convert", str(cal), str(cal), "--force"]), "input")
    _one_error(run_cli(["calib", "convert", str(em / "intri.yml"), str(em / "extri.yml"),
                        "--force"]), "input")
    assert _tree(tmp_path) == before
    assert run_cli(["calib", "convert", str(em / "intri.yml"), str(cal), "--force"]).rc == 0


def test_export_never_overwrites_the_run_or_a_users_file(tmp_path: Path, tiny_run: Path) -> None:
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    before = snapshot(run)
    _one_error(run_cli(["export", str(run), "--format", "csv", "--out", str(run / "poses.csv"),
                        "--force"]), "input")
    assert snapshot(run) == before
    mine = tmp_path / "mine.bvh"
    mine.write_text("my own BVH")
    _one_error(run_cli(["export", str(run), "--format", "bvh", "--out", str(mine)]), "exists")
    assert mine.read_text() == "my own BVH"


# --------------------------------------------------------------------------- one writer
def _held_lock(lock: Path) -> subprocess.Popen[bytes]:
    """A live process whose lock ``lock`` is (as a swarmcap command writes it)."""
    import socket

    holder = subprocess.Popen(["sleep", "60"])
    start = Path(f"/proc/{holder.pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    lock.write_text(json.dumps({"pid": holder.pid, "host": socket.gethostname(),
                                "start": start, "since": "now"}))
    return holder


@pytest.mark.parametrize("cmd", [*MAKERS, "batch", "evaluate"])
def test_one_writer_per_folder(cmd: str, tmp_path: Path, tiny_capture: Path,
                               tiny_run: Path) -> None:
    """While another live swarmcap writes a folder, every command into it stops (exit 2,
    naming the process) and changes nothing."""
    out = tmp_path / "out"
    if cmd == "batch":
        shutil.copytree(tiny_capture, tmp_path / "session" / "t1")
        args = ["batch", str(tmp_path / "session"), "--out", str(out), "--particles", "6",
                "--iterations", "1"]
    elif cmd == "evaluate":
        shutil.copytree(tiny_run, out)
        args = ["evaluate", str(out)]
    else:
        args = MAKERS[cmd](tiny_capture, out, tmp_path)
    lock = tmp_path / ".out.swarmcap-lock"
    holder = _held_lock(lock)
    try:
        before = snapshot(out)
        for extra in ([], ["--force"]) if cmd in MAKERS else ([],):
            _one_error(run_cli([*args, *extra]), "another swarmcap", str(holder.pid))
            assert snapshot(out) == before
    finally:
        holder.kill()
        holder.wait()
    assert lock.exists()  # the other's lock is not ours to remove while it lives


def test_two_runs_into_one_folder_at_once(tmp_path: Path) -> None:
    """Two real commands: the second into the folder the first is writing stops."""
    args = _slow_track(tmp_path, 60)
    p = subprocess.Popen([swarmcap_command(), *args], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        lock = tmp_path / ".run.swarmcap-lock"
        while not lock.exists() and time.time() < deadline and p.poll() is None:
            time.sleep(0.01)
        assert lock.exists(), "the run ended before it could be joined"
        for extra in (["--seed", "3"], ["--resume"]):
            res = run_cli([*args, *extra])
            _one_error(res, "another swarmcap", str(p.pid))
    finally:
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=300)
    assert p.returncode in (0, 130), err
    assert not (tmp_path / ".run.swarmcap-lock").exists()


def test_a_stale_lock_is_taken_over(tmp_path: Path, tiny_capture: Path) -> None:
    import socket

    out = tmp_path / "run"
    dead = subprocess.Popen(["true"])
    dead.wait()
    (tmp_path / ".run.swarmcap-lock").write_text(json.dumps(
        {"pid": dead.pid, "host": socket.gethostname(), "start": "1", "since": "then"}))
    res = run_cli(_track_args(tiny_capture, out, tmp_path))
    assert res.rc == 0, res.text
    assert not (tmp_path / ".run.swarmcap-lock").exists()


# --------------------------------------------------------------------------- reruns
def test_batch_rerun_with_other_settings_is_refused(tmp_path: Path, tiny_capture: Path) -> None:
    session = tmp_path / "session"
    shutil.copytree(tiny_capture, session / "trial1")
    out = tmp_path / "out"
    base = ["batch", str(session), "--out", str(out), "--iterations", "1", "--overlay-every",
            "0"]
    assert run_cli([*base, "--particles", "6"]).rc == 0
    summary = (out / "summary.csv").read_text()
    for extra in (["--particles", "9"], ["--particles", "6", "--frames", "0:2"],
                  ["--particles", "6", "--seed", "4"]):
        res = run_cli([*base, *extra])
        _one_error(res, "trial1", "other settings")
        assert (out / "summary.csv").read_text() == summary
    again = run_cli([*base, "--particles", "6"])  # the same settings: reused
    assert again.rc == 0, again.text


def test_experiment_rerun_with_other_frames_is_refused(tmp_path: Path,
                                                       tiny_capture: Path) -> None:
    out = tmp_path / "exp"
    base = ["experiment", "paper", "--captures", str(tiny_capture), "--seeds", "1",
            "--particles", "6", "--iterations", "1", "--methods", "glpso", "--out", str(out)]
    assert run_cli([*base, "--frames", "0:2"]).rc == 0
    tables = snapshot(out / "tables")
    res = run_cli([*base, "--frames", "0:3"])
    _one_error(res, "other settings", "stop")
    assert snapshot(out / "tables") == tables


# --------------------------------------------------------------------------- links, disks
@pytest.mark.parametrize("kind", ["loop", "dangling", "loop-parent"])
@pytest.mark.parametrize("cmd", ["track", "synth", "cues", "ik"])
def test_output_through_a_broken_link_names_it(kind: str, cmd: str, tmp_path: Path,
                                               tiny_capture: Path) -> None:
    link = tmp_path / "link"
    if kind == "dangling":
        link.symlink_to(tmp_path / "nowhere")
    else:
        link.symlink_to(link)
    out = link / "run" if kind == "loop-parent" else link
    args = MAKERS[cmd](tiny_capture, out, tmp_path)
    before = _tree(tmp_path)
    res = run_cli(args)
    _one_error(res, str(out), "loop of symbolic links" if "loop" in kind else "does not exist")
    assert _tree(tmp_path) == before


def test_demo_replaces_its_own_folder_only(tmp_path: Path) -> None:
    """The README's first command, at reduced size: it runs, ``--force`` replaces it (the run
    inside it has its own manifest; evaluate and report wrote there), a user's file in it
    stops ``--force``."""
    out = tmp_path / "demo"
    args = ["demo", "--frames", "4", "--size", "192x108", "--particles", "20", "--iterations",
            "2", "--out", str(out)]
    first = run_cli(args)
    assert first.rc == 0, first.text
    assert (out / "run" / "report.html").is_file() and "report:" in first.out
    again = run_cli([*args, "--force"])
    assert again.rc == 0, again.text
    made = _user_file(out, "run/mine.txt")
    before = snapshot(out)
    _one_error(run_cli([*args, "--force"]), made.relative_to(out).as_posix())
    assert snapshot(out) == before


def test_export_checks_every_file_it_writes(tmp_path: Path, tiny_run: Path) -> None:
    """The default RUN/export/ files are replaced while they are swarmcap's; once the user
    edits one, only --force replaces it; TRC's two files (``<out>_markers.trc``,
    ``<out>_joints.trc``) are each checked."""
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    for _ in range(2):
        r = run_cli(["export", str(run), "--format", "bvh"])
        assert r.rc == 0, r.text
    bvh = next((run / "export").glob("*.bvh"))
    bvh.write_text(bvh.read_text() + "\n# my edit\n")
    before = _tree(run)
    _one_error(run_cli(["export", str(run), "--format", "bvh"]), bvh.name, "exists")
    assert _tree(run) == before
    assert run_cli(["export", str(run), "--format", "bvh", "--force"]).rc == 0
    mine = tmp_path / "walk_joints.trc"
    mine.write_text("the user's own joints")
    _one_error(run_cli(["export", str(run), "--format", "trc", "--out",
                        str(tmp_path / "walk.trc")]), "walk_joints.trc", "exists")
    assert mine.read_text() == "the user's own joints"
    assert not (tmp_path / "walk_markers.trc").exists()
