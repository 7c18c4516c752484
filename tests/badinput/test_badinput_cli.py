"""Bad input through the installed ``swarmcap`` command: every command, every input format.

Each case builds its inputs in a fresh folder, runs ``swarmcap ARGS`` in a subprocess and checks:

- the exit code (2 for bad input and usage; the README's "Errors" section);
- no traceback, and exactly one error line, which names the file, camera, frame or option
  (the case lists the words it must contain);
- nothing created, changed or left half-made at the output location, and the shared tiny
  capture and run untouched.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from .conftest import DATA, leftovers, run_cli, snapshot


@dataclass
class Ctx:
    """Paths a case may use: ``tmp`` (its own), the shared tiny capture and run (read only)."""

    tmp: Path
    cap: Path
    run: Path

    def copy_capture(self, name: str = "cap") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.cap, dst)
        return dst

    def copy_run(self, name: str = "run") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.run, dst)
        return dst

    def write(self, name: str, text: str | bytes) -> Path:
        p = self.tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            p.write_bytes(text)
        else:
            p.write_text(text)
        return p

    @property
    def out(self) -> Path:
        return self.tmp / "out"


@dataclass
class Case:
    id: str
    args: Callable[[Ctx], list[str]]
    mention: tuple[str, ...]
    rc: int = 2
    out: Callable[[Ctx], Path] = field(default=lambda c: c.out)
    usage: bool = False  # typer's usage message instead of our one-line "error:"
    timeout: float = 120  # seconds: a case that would hang (a pipe nobody writes) fails


def _nonempty(c: Ctx) -> Path:
    d = c.tmp / "out"
    d.mkdir()
    (d / "notes.txt").write_text("the user's own file")
    return d


def _file(c: Ctx) -> Path:
    return c.write("out", "a file, not a folder")


def _cfg(c: Ctx, text: str) -> str:
    return str(c.write("tracker.toml", text))


def _track(c: Ctx, *extra: str, cap: Path | None = None) -> list[str]:
    return ["track", str(cap or c.cap), "--particles", "6", "--iterations", "1",
            "--no-progress", "--out", str(c.out), *extra]


def _cap_with(c: Ctx, rel: str, text: str | bytes | None) -> Path:
    cap = c.copy_capture()
    p = cap / rel
    if text is None:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()
    elif isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return cap


def _append(c: Ctx, rel: str, text: str) -> Path:
    cap = c.copy_capture()
    p = cap / rel
    p.write_text(p.read_text() + text)
    return cap


def _replace(c: Ctx, rel: str, old: str, new: str) -> Path:
    cap = c.copy_capture()
    p = cap / rel
    s = p.read_text()
    assert old in s, (rel, old)
    p.write_text(s.replace(old, new))
    return cap


def _tiny_trc(c: Ctx, name: str = "m.trc") -> Path:
    p = c.tmp / name
    shutil.copy(DATA / "markers" / "tiny.trc", p)
    return p


def _truncated_c3d(c: Ctx) -> Path:
    from swarmcap.io.markers import write_c3d

    p = c.tmp / "long.c3d"
    xyz = np.random.default_rng(0).uniform(0, 1, (200, 3, 3))
    write_c3d(p, ["A", "B", "C"], xyz, 100.0)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) * 2 // 3])
    return p


def _allnan_trc(c: Ctx) -> Path:
    from swarmcap.body.markers import MARKER_NAMES
    from swarmcap.io.markers import write_trc

    p = c.tmp / "nan.trc"
    write_trc(p, MARKER_NAMES, np.full((3, len(MARKER_NAMES), 3), np.nan), 24.0)
    return p


def _foreign_trc(c: Ctx) -> Path:
    from swarmcap.io.markers import write_trc

    p = c.tmp / "foo.trc"
    write_trc(p, ["FOO", "BAR"], np.zeros((3, 2, 3)), 24.0)
    return p


def _bad_checkpoint(c: Ctx) -> list[str]:
    run = c.tmp / "out"
    run.mkdir()
    (run / "checkpoint.npz").write_bytes(b"PK\x03\x04 this is not a zip")
    return _track(c, "--resume")


def _other_seed_checkpoint(c: Ctx) -> list[str]:
    run = c.tmp / "out"
    r = run_cli(["track", str(c.cap), "--particles", "6", "--iterations", "1", "--no-progress",
                 "--overlay-every", "0", "--frames", "0:1", "--out", str(run)])
    assert r.rc == 0, r.text
    (run / "run.toml").unlink()  # as if it had been interrupted
    return _track(c, "--resume", "--seed", "5", "--frames", "0:1")


def _existing_run(c: Ctx) -> list[str]:
    c.copy_run("out")
    return _track(c)


def _images_of(cap: Path, cam: str = "cam02") -> Path:
    return cap / "images" / cam


def _corrupt_first_frame(c: Ctx) -> list[str]:
    cap = c.copy_capture()
    (_images_of(cap) / "000000.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage")
    return _track(c, cap=cap)


def _missing_footage(c: Ctx) -> list[str]:
    cap = c.copy_capture()
    shutil.rmtree(_images_of(cap))
    return _track(c, cap=cap)


def _frame_count_differs(c: Ctx) -> list[str]:
    cap = c.copy_capture()
    (_images_of(cap) / "000002.png").unlink()
    return _track(c, cap=cap)


def _wrong_size(c: Ctx) -> list[str]:
    cap = c.copy_capture()
    s = (cap / "calibration.toml").read_text()
    (cap / "calibration.toml").write_text(s.replace("size = [\n    96.0,\n    64.0,\n]",
                                                    "size = [\n    192.0,\n    128.0,\n]", 1))
    assert (cap / "calibration.toml").read_text() != s
    return _track(c, cap=cap)


def _bad_backgrounds(c: Ctx) -> list[str]:
    d = c.tmp / "photos"
    d.mkdir()
    (d / "a.png").write_bytes(b"not a png")
    (d / "b.jpg").write_bytes(b"")
    return ["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "2", "--no-progress",
            "--backgrounds", str(d), "--out", str(c.out)]


SYNTH = ["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "2", "--no-progress"]


def _synth(c: Ctx, *extra: str) -> list[str]:
    return [*SYNTH, "--out", str(c.out), *extra]


CASES: list[Case] = [
    # ---------------------------------------------------------------- usage (typer)
    Case("no-command", lambda c: [], ("Usage",), usage=True),
    Case("unknown-command", lambda c: ["frobnicate"], ("frobnicate",), usage=True),
    Case("unknown-option", lambda c: ["track", str(c.cap), "--bogus", "1"], ("--bogus",),
         usage=True),
    Case("track-no-args", lambda c: ["track"], ("capture",), usage=True),
    Case("track-no-out", lambda c: ["track", str(c.cap)], ("--out",), usage=True),
    Case("track-particles-abc", lambda c: _track(c, "--particles", "abc"), ("--particles",),
         usage=True),
    Case("synth-frames-0", lambda c: _synth(c, "--frames", "0"), ("--frames",), usage=True),
    Case("synth-seed-neg", lambda c: _synth(c, "--seed", "-1"), ("--seed",), usage=True),
    Case("calib-no-sub", lambda c: ["calib", "frob"], ("frob",), usage=True),
    Case("cues-threads-0", lambda c: ["cues", str(c.cap), "--threads", "0", "--out",
                                      str(c.out)], ("--threads",), usage=True),
    # ---------------------------------------------------------------- synth
    Case("synth-turn-inf", lambda c: _synth(c, "--turn", "inf"), ("--turn", "inf")),
    Case("synth-turn-nan", lambda c: _synth(c, "--turn", "nan"), ("--turn",)),
    Case("synth-size-huge", lambda c: [*SYNTH[:3], "--frames", "2", "--size", "100000x100000",
                                       "--out", str(c.out)], ("--size", "100000x100000")),
    Case("synth-size-axb", lambda c: [*SYNTH[:3], "--size", "axb", "--out", str(c.out)],
         ("--size",)),
    Case("synth-fps-0", lambda c: _synth(c, "--fps", "0"), ("--fps",)),
    Case("synth-height-neg", lambda c: _synth(c, "--height", "-1"), ("--height",)),
    Case("synth-noise-neg", lambda c: _synth(c, "--noise", "-3"), ("--noise",)),
    Case("synth-speed-inf", lambda c: _synth(c, "--speed", "inf"), ("--speed",)),
    Case("synth-motion-typo", lambda c: _synth(c, "--motion", "walkk"), ("walkk",)),
    Case("synth-motion-missing", lambda c: _synth(c, "--motion", str(c.tmp / "no.bvh")),
         ("no.bvh",)),
    Case("synth-motion-garbage-c3d",
         lambda c: _synth(c, "--motion", str(c.write("g.c3d", b"\x00\x01garbage" * 50))),
         ("g.c3d",)),
    Case("synth-motion-garbage-bvh",
         lambda c: _synth(c, "--motion", str(c.write("g.bvh", "HIERARCHY\nROOT x {\n"))),
         ("g.bvh",)),
    Case("synth-motion-garbage-trc",
         lambda c: _synth(c, "--motion", str(c.write("g.trc", "PathFileType\t4\n1\t2\n"))),
         ("g.trc",)),
    Case("synth-rig-ring-0", lambda c: [*SYNTH[:1], "--rig", "ring-0", "--out", str(c.out)],
         ("ring-0",)),
    Case("synth-rig-missing", lambda c: [*SYNTH[:1], "--rig", str(c.tmp / "no.toml"),
                                         "--out", str(c.out)], ("no.toml",)),
    Case("synth-rig-corrupt",
         lambda c: [*SYNTH[:1], "--rig", str(c.write("r.toml", "[cam]\nsize = 3\n")),
                    "--out", str(c.out)], ("r.toml",)),
    Case("synth-backgrounds-unreadable", _bad_backgrounds, ("--backgrounds", "readable")),
    Case("synth-backgrounds-not-dir", lambda c: _synth(c, "--backgrounds", str(c.tmp / "nope")),
         ("--backgrounds",)),
    Case("synth-out-file", lambda c: _synth(c), ("--out", "not a folder"),
         out=_file),
    Case("synth-out-under-file", lambda c: [*SYNTH, "--out", str(c.tmp / "f" / "sub")],
         ("is a file",), out=lambda c: c.write("f", "x")),
    Case("synth-out-nonempty", lambda c: _synth(c), ("--out", "not empty"), out=_nonempty),
    Case("synth-force-not-ours", lambda c: _synth(c, "--force"), ("not a capture folder",),
         out=_nonempty),
    # ---------------------------------------------------------------- track: options, config
    Case("track-capture-missing", lambda c: _track(c, cap=c.tmp / "nope"), ("nope", "not found")),
    Case("track-method", lambda c: _track(c, "--method", "sgd"), ("sgd",)),
    Case("track-legs-neg", lambda c: _track(c, "--legs-particles", "-3"), ("--legs-particles",)),
    Case("track-particles-2", lambda c: _track(c, "--particles", "2"), ("--particles",)),
    Case("track-seed-neg", lambda c: _track(c, "--seed", "-1"), ("--seed",)),
    Case("track-threads-0", lambda c: _track(c, "--threads", "0"), ("--threads",)),
    Case("track-threads-neg", lambda c: _track(c, "--threads", "-4"), ("--threads",)),
    Case("track-overlay-neg", lambda c: _track(c, "--overlay-every", "-1"), ("--overlay-every",)),
    Case("track-frames-past-end", lambda c: _track(c, "--frames", "10:20"),
         ("--frames", "frames 0..2")),
    Case("track-frames-reversed", lambda c: _track(c, "--frames", "2:1"), ("--frames",)),
    Case("track-frames-text", lambda c: _track(c, "--frames", "a:b"), ("--frames",)),
    Case("track-config-missing", lambda c: _track(c, "--config", str(c.tmp / "no.toml")),
         ("no.toml",)),
    Case("track-config-not-toml", lambda c: _track(c, "--config", _cfg(c, "[tracker\n")),
         ("tracker.toml",)),
    Case("track-config-type", lambda c: _track(c, "--config", _cfg(
        c, '[tracker]\nparticles = "many"\n')), ("tracker.toml", "particles", "many")),
    Case("track-config-sigma-5", lambda c: _track(c, "--config", _cfg(
        c, "[tracker]\nsigma = 5\n")), ("tracker.toml", "sigma")),
    Case("track-config-checkpoint-neg", lambda c: _track(c, "--config", _cfg(
        c, "[tracker]\ncheckpoint_every = -3\n")), ("tracker.toml", "checkpoint_every", "-3")),
    Case("track-config-unknown", lambda c: _track(c, "--config", _cfg(
        c, "[tracker]\npartcles = 100\n")), ("tracker.toml", "partcles", "particles")),
    Case("track-config-nested-unknown", lambda c: _track(c, "--config", _cfg(
        c, "[tracker.glpso.pso]\nchii = 0.7\n")), ("tracker.toml", "chii", "chi")),
    # ---------------------------------------------------------------- track: output, resume
    Case("track-out-file", lambda c: _track(c), ("--out", "not a folder"), out=_file),
    Case("track-out-under-file", lambda c: [*_track(c)[:-2], "--out", str(c.tmp / "f" / "r")],
         ("is a file",), out=lambda c: c.write("f", "x")),
    Case("track-out-nonempty", lambda c: _track(c), ("not empty",), out=_nonempty),
    Case("track-force-not-ours", lambda c: _track(c, "--force"), ("not a run folder",),
         out=_nonempty),
    Case("track-existing-run", _existing_run, ("not empty", "--resume")),
    Case("track-resume-force", lambda c: _track(c, "--resume", "--force"), ("--resume",)),
    Case("track-resume-corrupt-checkpoint", _bad_checkpoint, ("checkpoint.npz",)),
    Case("track-resume-other-seed", _other_seed_checkpoint, ("checkpoint.npz", "seed")),
    Case("track-resume-nothing", lambda c: _track(c, "--resume"), ("--resume", "checkpoint"),
         out=_nonempty),
    # ---------------------------------------------------------------- track: capture files
    Case("capture-no-calibration", lambda c: _track(c, cap=_cap_with(
        c, "calibration.toml", None)), ("calibration.toml",)),
    Case("capture-corrupt-calibration", lambda c: _track(c, cap=_cap_with(
        c, "calibration.toml", "[cam01\n")), ("calibration.toml",)),
    Case("capture-calibration-nan", lambda c: _track(c, cap=_replace(
        c, "calibration.toml", "translation = [", "translation = [\n    nan,")),
        ("calibration.toml",)),
    Case("capture-toml-corrupt", lambda c: _track(c, cap=_cap_with(
        c, "capture.toml", "[capture\n")), ("capture.toml",)),
    Case("capture-toml-unknown-key", lambda c: _track(c, cap=_replace(
        c, "capture.toml", "height = 1.75", "heigth = 1.55")), ("capture.toml", "heigth",
                                                                  "height")),
    Case("capture-toml-bad-fps", lambda c: _track(c, cap=_replace(
        c, "capture.toml", "fps = 24.0\ncameras", "fps = -24.0\ncameras")),
        ("capture.toml", "fps")),
    Case("capture-toml-unknown-camera", lambda c: _track(c, cap=_replace(
        c, "capture.toml", '"cam03",', '"cam09",')), ("cam09",)),
    Case("initial-pose-out-of-bounds", lambda c: _track(c, cap=_replace(
        c, "initial_pose.toml", "pelvis_tx = ", "pelvis_tx = 1e300 # ")),
        ("initial_pose.toml", "pelvis_tx")),
    Case("initial-pose-garbage", lambda c: _track(c, cap=_cap_with(
        c, "initial_pose.toml", b"\xff\xfe\x00garbage")), ("initial_pose.toml",)),
    Case("initial-pose-missing-dof", lambda c: _track(c, cap=_cap_with(
        c, "initial_pose.toml", "[pose]\npelvis_tx = 0.0\n")), ("initial_pose.toml",)),
    Case("capture-no-footage", _missing_footage, ("cam02", "footage")),
    Case("capture-unreadable-first-frame", _corrupt_first_frame, ("cam02", "000000.png")),
    Case("capture-frame-counts-differ", _frame_count_differs, ("cam02",)),
    Case("capture-size-mismatch", _wrong_size, ("cam01", "96")),
    Case("capture-truth-corrupt", lambda c: _track(c, cap=_cap_with(
        c, "truth/markers.trc", "PathFileType\t4\ngarbage\n")), ("markers.trc",)),
    # ---------------------------------------------------------------- cues
    Case("cues-capture-missing", lambda c: ["cues", str(c.tmp / "nope"), "--out", str(c.out)],
         ("nope",)),
    Case("cues-method", lambda c: ["cues", str(c.cap), "--method", "foo", "--out", str(c.out)],
         ("--method", "foo")),
    Case("cues-frames-past-end", lambda c: ["cues", str(c.cap), "--frames", "10:20", "--out",
                                            str(c.out)], ("--frames",)),
    Case("cues-out-file", lambda c: ["cues", str(c.cap), "--out", str(c.out)],
         ("not a folder",), out=_file),
    Case("cues-out-nonempty", lambda c: ["cues", str(c.cap), "--out", str(c.out)],
         ("not empty",), out=_nonempty),
    Case("cues-poses-corrupt", lambda c: ["cues", str(c.cap), "--poses", str(
        c.write("p.csv", "frame,a\n1,2\n")), "--out", str(c.out)], ("p.csv",)),
    # ---------------------------------------------------------------- ik
    Case("ik-missing", lambda c: ["ik", str(c.tmp / "no.c3d"), "--out", str(c.out)],
         ("no.c3d",)),
    Case("ik-garbage-c3d", lambda c: ["ik", str(c.write("g.c3d", b"\x02\x50" + b"\x00" * 600)),
                                      "--out", str(c.out)], ("g.c3d",)),
    Case("ik-truncated-c3d", lambda c: ["ik", str(_truncated_c3d(c)), "--out", str(c.out)],
         ("long.c3d",)),
    Case("ik-unknown-type", lambda c: ["ik", str(c.write("m.xyz", "x")), "--out", str(c.out)],
         ("m.xyz",)),
    Case("ik-height-neg", lambda c: ["ik", str(_tiny_trc(c)), "--height", "-1", "--out",
                                     str(c.out)], ("--height",)),
    Case("ik-up-axis", lambda c: ["ik", str(_tiny_trc(c)), "--up-axis", "w", "--out",
                                  str(c.out)], ("--up-axis",)),
    Case("ik-out-file", lambda c: ["ik", str(_tiny_trc(c)), "--out", str(c.out)],
         ("not a folder",), out=_file),
    Case("ik-out-nonempty", lambda c: ["ik", str(_tiny_trc(c)), "--out", str(c.out)],
         ("not empty",), out=_nonempty),
    Case("ik-trc-bad-rate", lambda c: ["ik", str(c.write("r.trc", (
        DATA / "markers" / "tiny.trc").read_text().replace("100\t100\t3", "abc\t100\t3"))),
        "--out", str(c.out)], ("r.trc",)),
    # ---------------------------------------------------------------- evaluate, report
    Case("evaluate-not-a-run", lambda c: ["evaluate", str(c.tmp)], ("run.toml",),
         out=lambda c: c.tmp),
    Case("evaluate-missing", lambda c: ["evaluate", str(c.tmp / "nope")], ("nope",)),
    Case("evaluate-corrupt-run-toml", lambda c: ["evaluate", str(_corrupt(c, "run.toml"))],
         ("run.toml",), out=lambda c: c.tmp / "run"),
    Case("evaluate-corrupt-poses", lambda c: ["evaluate", str(_corrupt(c, "poses.csv"))],
         ("poses.csv",), out=lambda c: c.tmp / "run"),
    Case("evaluate-json-dir", lambda c: ["evaluate", str(c.copy_run()), "--json", str(c.tmp)],
         ("--json", "folder"), out=lambda c: c.tmp / "run"),
    Case("evaluate-truth-all-nan", lambda c: ["evaluate", str(c.copy_run()), "--truth",
                                              str(_allnan_trc(c))], ("nan.trc",),
         out=lambda c: c.tmp / "run"),
    Case("evaluate-truth-garbage", lambda c: ["evaluate", str(c.copy_run()), "--truth",
                                              str(c.write("t.c3d", b"junk" * 100))],
         ("t.c3d",), out=lambda c: c.tmp / "run"),
    Case("evaluate-truth-no-common", lambda c: ["evaluate", str(c.copy_run()), "--truth",
                                                str(_foreign_trc(c))], ("foo.trc",),
         out=lambda c: c.tmp / "run"),
    Case("report-not-a-run", lambda c: ["report", str(c.tmp)], ("run.toml",),
         out=lambda c: c.tmp),
    Case("report-corrupt-evaluation", lambda c: ["report", str(_corrupt(c, "evaluation.json"))],
         ("evaluation.json",), out=lambda c: c.tmp / "run"),
    Case("report-corrupt-run-toml", lambda c: ["report", str(_corrupt(c, "run.toml"))],
         ("run.toml",), out=lambda c: c.tmp / "run"),
    Case("evaluate-reference-garbage", lambda c: ["evaluate", str(c.copy_run()), "--reference",
                                                  str(c.write("k.trc", "PathFileType\t4\n"))],
         ("k.trc",), out=lambda c: c.tmp / "run"),
    Case("evaluate-reference-2d-garbage", lambda c: ["evaluate", str(c.copy_run()),
                                                     "--reference-2d", str(_bad_openpose(c))],
         ("cam01.0000.json",), out=lambda c: c.tmp / "run"),
    Case("evaluate-reference-2d-missing", lambda c: ["evaluate", str(c.copy_run()),
                                                     "--reference-2d", str(c.tmp / "nope")],
         ("nope",), out=lambda c: c.tmp / "run"),
    Case("evaluate-keypoints-model", lambda c: ["evaluate", str(c.copy_run()),
                                                "--reference-2d", str(c.tmp), "--keypoints",
                                                "body99"], ("--keypoints",),
         out=lambda c: c.tmp / "run"),
    Case("pose2sim-config-corrupt", lambda c: _track(c, cap=_pose2sim_trial(
        c, config="[project\nframe_rate = ")), ("Config.toml",)),
    Case("pose2sim-config-height", lambda c: _track(c, cap=_pose2sim_trial(
        c, config="[project]\nparticipant_height = 17.5\n")), ("participant_height",)),
    Case("pose2sim-two-calibrations", lambda c: _track(c, cap=_pose2sim_trial(c, two=True)),
         ("--calibration",)),
    Case("pose2sim-video-count", lambda c: _track(c, cap=_pose2sim_trial(c, drop=True)),
         ("2 video",)),
    Case("capture-video-unopenable", lambda c: _track(c, cap=_pose2sim_trial(c, bad=True)),
         ("cam02.mp4",)),
    Case("track-background-from-missing", lambda c: _track(c, "--background-from",
                                                          str(c.tmp / "nope")), ("nope",)),
    Case("track-floor-z-inf", lambda c: _track(c, "--floor-z", "inf"), ("--floor-z",)),
    Case("track-work-scale", lambda c: _track(c, "--work-scale", "3"), ("--work-scale",)),
    # ---------------------------------------------------------------- calib
    Case("calib-show-missing", lambda c: ["calib", "show", str(c.tmp / "no.toml"), "--no-png"],
         ("no.toml",)),
    Case("calib-show-garbage-toml", lambda c: ["calib", "show", str(c.write(
        "c.toml", b"\x00\xff garbage")), "--no-png"], ("c.toml",)),
    Case("calib-show-garbage-qca", lambda c: ["calib", "show", str(c.write(
        "c.qca.txt", "<calibration><cameras><camera>")), "--no-png"], ("c.qca.txt",)),
    Case("calib-show-garbage-cal", lambda c: ["calib", "show", str(c.write(
        "Camera1.cal", "1 2 3\nx\n")), "--no-png"], ("Camera1.cal",)),
    Case("calib-show-garbage-yml", lambda c: ["calib", "show", str(c.write(
        "intri.yml", "%YAML:1.0\nnames: [\n")), "--no-png"], ("intri.yml",)),
    Case("calib-show-png-dir", lambda c: ["calib", "show", str(DATA / "calib" / "Calib.toml"),
                                          "--png", str(c.out)], ("--png", "folder"),
         out=lambda c: _mkdir(c.out)),
    Case("calib-show-units", lambda c: ["calib", "show", str(DATA / "calib" / "Calib.toml"),
                                        "--units", "km", "--no-png"], ("--units", "km")),
    Case("calib-convert-unknown-out", lambda c: ["calib", "convert", str(
        DATA / "calib" / "Calib.toml"), str(c.tmp / "out.xyz")], ("out.xyz",),
        out=lambda c: c.tmp / "out.xyz"),
    Case("calib-convert-under-file", lambda c: ["calib", "convert", str(
        DATA / "calib" / "Calib.toml"), str(c.tmp / "f" / "o.toml")], ("is a file",),
        out=lambda c: c.write("f", "x")),
    Case("calib-convert-units", lambda c: ["calib", "convert", str(
        DATA / "calib" / "Calib.toml"), str(c.out) + ".toml", "--units", "km"], ("--units",),
        out=lambda c: Path(str(c.out) + ".toml")),
    # ---------------------------------------------------------------- demo
    Case("demo-out-nonempty", lambda c: ["demo", "--out", str(c.out)], ("not empty",),
         out=_nonempty),
    Case("demo-frames-1", lambda c: ["demo", "--frames", "1", "--out", str(c.out)],
         ("--frames",)),
    Case("demo-size", lambda c: ["demo", "--size", "axb", "--out", str(c.out)], ("--size",)),
]


def _bad_openpose(c: Ctx) -> Path:
    d = c.tmp / "pose" / "cam01_json"
    d.mkdir(parents=True)
    (d / "cam01.0000.json").write_text('{"people": [{"pose_keypoints_2d": [1, 2')
    for cam in ("cam02", "cam03"):
        (c.tmp / "pose" / f"{cam}_json").mkdir()
        (c.tmp / "pose" / f"{cam}_json" / f"{cam}.0000.json").write_text('{"people": []}')
    return c.tmp / "pose"


def _pose2sim_trial(c: Ctx, config: str | None = None, two: bool = False, drop: bool = False,
                    bad: bool = False) -> Path:
    """The tiny capture as a Pose2Sim session: calibration/Calib_x.toml + Trial/videos/."""
    import cv2

    session = c.tmp / "Session"
    (session / "calibration").mkdir(parents=True)
    shutil.copy(c.cap / "calibration.toml", session / "calibration" / "Calib_board.toml")
    if two:
        shutil.copy(c.cap / "calibration.toml", session / "calibration" / "Calib_scene.toml")
    trial = session / "Trial"
    (trial / "videos").mkdir(parents=True)
    cams = ["cam01", "cam02", "cam03"]
    for cam in cams[:2] if drop else cams:
        w = cv2.VideoWriter(str(trial / "videos" / f"{cam}.mp4"),
                            cv2.VideoWriter_fourcc(*"mp4v"), 24.0, (96, 64))
        for k in range(3):
            w.write(cv2.imread(str(c.cap / "images" / cam / f"{k:06d}.png")))
        w.release()
    if bad:
        (trial / "videos" / "cam02.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + b"\x01" * 400)
    if config is not None:
        (session / "Config.toml").write_text(config)
    return trial


def _mkdir(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def _corrupt(c: Ctx, name: str) -> Path:
    run = c.copy_run()
    if name == "evaluation.json":
        (run / name).write_text('{"mean_error_mm": NaN, "groups": [1, 2')
    elif name == "poses.csv":
        (run / name).write_text("frame,pelvis_tx\n0,abc\n")
    else:
        (run / name).write_bytes(b"[capture\npath = ")
    return run


def test_at_least_60_cases() -> None:
    assert len(CASES) >= 60
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, tiny_capture: Path, tiny_run: Path) -> None:
    check_case(case, Ctx(tmp_path, tiny_capture, tiny_run))


def check_case(case: Case, ctx: Ctx) -> None:
    """Run ``case`` in ``ctx`` and check what the user sees (the module docstring)."""
    tiny_capture, tiny_run, tmp_path = ctx.cap, ctx.run, ctx.tmp
    out = case.out(ctx)
    args = case.args(ctx)
    before = snapshot(out)
    shared_before = (snapshot(tiny_capture), snapshot(tiny_run))
    res = run_cli(args, cwd=tmp_path, timeout=case.timeout)
    where = f"swarmcap {' '.join(args)}\n--- stdout\n{res.out}\n--- stderr\n{res.err}"
    assert "Traceback" not in res.text, where
    assert res.rc == case.rc, where
    if case.usage:
        assert "Usage:" in res.text, where
        lines = [ln for ln in res.text.splitlines() if "Error:" in ln] or res.text.splitlines()
    else:
        lines = res.error_lines()
        assert len(lines) == 1, where
    for word in case.mention:
        assert any(word.lower() in ln.lower() for ln in lines), f"{word!r} not named\n{where}"
    assert snapshot(out) == before, f"output location changed\n{where}"
    assert leftovers(out.parent) == [], where
    assert (snapshot(tiny_capture), snapshot(tiny_run)) == shared_before, where


def _warnings(res_err: str) -> list[str]:
    return [ln for ln in res_err.splitlines() if ln.startswith("warning:")]


def test_bad_later_frame_is_one_warning_and_an_empty_cue(tmp_path: Path,
                                                         tiny_capture: Path) -> None:
    """A frame after the first that cannot be read: one warning naming camera and frame, the
    run goes on (README, "Errors")."""
    cap = tmp_path / "cap"
    shutil.copytree(tiny_capture, cap)
    (cap / "images" / "cam02" / "000001.png").write_bytes(b"garbage")
    res = run_cli(["track", str(cap), "--particles", "6", "--iterations", "1", "--no-progress",
                   "--overlay-every", "0", "--out", str(tmp_path / "run")])
    assert res.rc == 0 and "Traceback" not in res.text, res.text
    bad = [w for w in _warnings(res.err) if "cam02" in w]
    assert len(bad) == 1 and "frame 1" in bad[0] and "000001.png" in bad[0], res.err
    assert (tmp_path / "run" / "run.toml").is_file()


def test_damaged_video_gives_our_warnings_only(tmp_path: Path) -> None:
    """FFmpeg's and OpenCV's own log lines stay off the terminal; our warning names the frame."""
    cap = tmp_path / "cap"
    r = run_cli(["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "6", "--video",
                 "--no-progress", "--out", str(cap)])
    assert r.rc == 0, r.text
    p = cap / "videos" / "cam02.mp4"
    b = bytearray(p.read_bytes())
    b[len(b) // 2: len(b) // 2 + 400] = b"\x55" * 400
    p.write_bytes(bytes(b))
    res = run_cli(["track", str(cap), "--particles", "6", "--iterations", "1", "--no-progress",
                   "--overlay-every", "0", "--out", str(tmp_path / "run")])
    assert res.rc == 0 and "Traceback" not in res.text, res.text
    noise = [ln for ln in res.err.splitlines() if ln.startswith("[") or "@ 0x" in ln]
    assert noise == [], res.err
    assert all(ln.startswith("warning:") for ln in res.err.splitlines() if ln.strip()), res.err


def test_interrupt_exits_130_and_resumes(tmp_path: Path) -> None:
    """SIGINT during tracking: exit 130, "interrupted at frame N; continue with --resume",
    and --resume finishes the run to the same poses as an uninterrupted one."""
    import signal
    import subprocess
    import time

    from .conftest import swarmcap_command

    cap = tmp_path / "cap"
    r = run_cli(["synth", "--rig", "ring-3", "--size", "320x240", "--frames", "12",
                 "--no-progress", "--out", str(cap)])
    assert r.rc == 0, r.text
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[tracker]\ncheckpoint_every = 1\n")
    args = ["track", str(cap), "--particles", "300", "--iterations", "10", "--no-progress",
            "--overlay-every", "0", "--seed", "4", "--config", str(cfg)]
    full = run_cli([*args, "--out", str(tmp_path / "full")])
    assert full.rc == 0, full.text
    run = tmp_path / "run"
    p = subprocess.Popen([swarmcap_command(), *args, "--out", str(run)], text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while not (run / "checkpoint.npz").exists() and time.time() < deadline:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    if p.returncode == 0:  # it finished before the signal landed: nothing to check
        pytest.skip("the run finished before the interrupt")
    assert p.returncode == 130, err
    assert "Traceback" not in err
    line = [ln for ln in err.splitlines() if ln.startswith("interrupted")]
    assert len(line) == 1 and "continue with --resume" in line[0], err
    assert not (run / "run.toml").exists()
    res = run_cli([*args, "--out", str(run), "--resume"])
    assert res.rc == 0, res.text
    assert (run / "poses.csv").read_bytes() == (tmp_path / "full" / "poses.csv").read_bytes()


def test_each_warning_once_across_passes(tmp_path: Path, tiny_capture: Path) -> None:
    """No plate and no initial pose: the tracker re-builds its cues for every background pass,
    and still each warning reaches the terminal once."""
    cap = tmp_path / "cap"
    shutil.copytree(tiny_capture, cap)
    shutil.rmtree(cap / "background")
    (cap / "initial_pose.toml").unlink()
    res = run_cli(["track", str(cap), "--particles", "6", "--iterations", "1", "--no-progress",
                   "--overlay-every", "0", "--out", str(tmp_path / "run")])
    assert res.rc == 0 and "Traceback" not in res.text, res.text
    lines = _warnings(res.err)
    assert any("no initial pose" in w for w in lines), res.err
    assert len(lines) == len(set(lines)), res.err
