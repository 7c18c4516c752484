"""Bad input that used to give a silent wrong result, an internal error or a hang.

Each case runs the installed ``swarmcap`` command (as :mod:`.test_badinput_cli` does) and
expects exit 2, one ``error:`` line naming the file, camera or option, and nothing created:

- inputs that cannot be read to their end (a video cut short, an empty first frame or plate)
  are refused before any work, not tracked as empty cues;
- tables that cannot be right (``poses.csv`` without rows, with a frame twice or out of order),
  a static trial of another subject or marker set, and options that would be ignored
  (``export --units cm`` for a format with fixed units) are refused;
- a named pipe or a device given as an input file is refused without being opened (each such
  case has a short timeout: a regression fails instead of hanging the suite);
- counts that would exhaust memory or render for hours (``synth --occluders``, image sizes)
  are bounded, and the message says the limit.
"""

from __future__ import annotations

import os
import shutil
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from .conftest import run_cli
from .test_badinput_cli import SYNTH, Case, Ctx, _pose2sim_trial, _synth, _track, check_case

PIPE_TIMEOUT = 30.0
"""Seconds a case with a named pipe may take (a refusal takes about two)."""


# ------------------------------------------------------------------------------ helpers
def _fifo(c: Ctx, name: str) -> Path:
    p = c.tmp / name
    p.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(p)
    return p


def _in_capture(c: Ctx, rel: str, content: bytes | None) -> Path:
    """A copy of the tiny capture with ``rel`` replaced by ``content`` (None: a named pipe)."""
    cap = c.copy_capture()
    p = cap / rel
    if p.is_dir():
        shutil.rmtree(p)
    else:
        p.unlink(missing_ok=True)
    if content is None:
        os.mkfifo(p)
    else:
        p.write_bytes(content)
    return cap


def _folder_frame(c: Ctx) -> Path:
    cap = c.copy_capture()
    p = cap / "images" / "cam02" / "000000.png"
    p.unlink()
    p.mkdir()
    return cap


def _atoms(b: bytes, start: int, end: int) -> Iterator[tuple[bytes, int, int, int]]:
    """MP4 boxes in ``b[start:end]``: (type, offset, header size, size)."""
    i = start
    while i + 8 <= end:
        size, typ = struct.unpack(">I4s", b[i:i + 8])
        hdr = 8
        if size == 1:
            size, hdr = struct.unpack(">Q", b[i + 8:i + 16])[0], 16
        elif size == 0:
            size = end - i
        yield typ, i, hdr, size
        i += size


def _faststart(b: bytes) -> bytes:
    """The MP4 ``b`` with its index (``moov``) moved before the data, as streaming tools and
    most cameras write it (chunk offsets shifted): a copy cut short then still opens."""
    top = list(_atoms(b, 0, len(b)))
    ftyp = next(t for t in top if t[0] == b"ftyp")
    moov = next(t for t in top if t[0] == b"moov")
    mv = bytearray(b[moov[1]:moov[1] + moov[3]])

    def shift(s: int, e: int) -> None:
        for typ, i, hdr, size in _atoms(bytes(mv), s, e):
            if typ in (b"trak", b"mdia", b"minf", b"stbl"):
                shift(i + hdr, i + size)
            elif typ == b"stco":
                n = struct.unpack(">I", mv[i + 12:i + 16])[0]
                for k in range(n):
                    o = i + 16 + 4 * k
                    mv[o:o + 4] = struct.pack(">I", struct.unpack(">I", mv[o:o + 4])[0]
                                              + len(mv))

    shift(8, len(mv))
    rest = b"".join(b[t[1]:t[1] + t[3]] for t in top if t[0] not in (b"moov", b"ftyp"))
    return b[ftyp[1]:ftyp[1] + ftyp[3]] + bytes(mv) + rest


VIDEO_FRAMES = 12
"""Frames of the test videos: more than the few a stated frame count may be off by."""


def _video(c: Ctx, keep: float | None = None, faststart: bool = False) -> list[str]:
    """``track`` of a Pose2Sim trial of :data:`VIDEO_FRAMES` frames whose ``cam02.mp4`` is cut
    to its first ``keep`` share (after moving its index first when ``faststart``)."""
    import cv2

    trial = _pose2sim_trial(c)
    for cam in ("cam01", "cam02", "cam03"):
        w = cv2.VideoWriter(str(trial / "videos" / f"{cam}.mp4"),
                            cv2.VideoWriter_fourcc(*"mp4v"), 24.0, (96, 64))
        for k in range(VIDEO_FRAMES):
            w.write(cv2.imread(str(c.cap / "images" / cam / f"{k % 3:06d}.png")))
        w.release()
    p = trial / "videos" / "cam02.mp4"
    data = _faststart(p.read_bytes()) if faststart else p.read_bytes()
    p.write_bytes(data[:int(len(data) * keep)] if keep is not None else data)
    return _track(c, cap=trial)


def _video_fifo(c: Ctx) -> list[str]:
    """``track`` of the tiny capture whose camera cam02 is a video, ``videos/cam02.mp4``, that
    is a named pipe."""
    cap = c.copy_capture()
    shutil.rmtree(cap / "images" / "cam02")
    (cap / "videos").mkdir()
    os.mkfifo(cap / "videos" / "cam02.mp4")
    return _track(c, cap=cap)


def _copy_run_with_poses(c: Ctx, rows: str) -> Path:
    """A copy of the tiny run whose ``poses.csv`` keeps its header and has ``rows`` ('h': the
    header alone; 'dup': the first frame twice; 'swap': two frames exchanged; 'blank': the
    header and empty lines)."""
    run = c.copy_run()
    lines = (run / "poses.csv").read_text().splitlines()
    head, data = lines[0], lines[1:]
    body = {"h": [], "blank": ["", ""], "dup": [data[0], data[0], *data[1:]],
            "swap": [data[1], data[0], *data[2:]]}[rows]
    (run / "poses.csv").write_text("\n".join([head, *body]) + "\n")
    return run


def _poses_file(c: Ctx, rows: str) -> str:
    return str(_copy_run_with_poses(c, rows) / "poses.csv")


def _trial(c: Ctx) -> Path:
    p = c.tmp / "trial.trc"
    shutil.copy(c.cap / "truth" / "markers.trc", p)
    return p


def _static(c: Ctx, scale: float = 1.0, keep: int | None = None, rename: bool = False
            ) -> Path:
    """A static trial made from the tiny capture's markers: scaled about their centre by
    ``scale``, only the first ``keep`` markers, or under other names (``rename``)."""
    from swarmcap.io.markers import read_trc, write_trc

    m = read_trc(c.cap / "truth" / "markers.trc")
    xyz = np.asarray(m.xyz, np.float64)
    centre = np.nanmean(xyz, axis=(0, 1))
    xyz = centre + (xyz - centre) * scale
    nm = [f"M{i}" for i in range(len(m.names))] if rename else list(m.names)
    k = len(nm) if keep is None else keep
    p = c.tmp / "static.trc"
    write_trc(p, nm[:k], xyz[:, :k], m.fps)
    return p


def _ik(c: Ctx, static: Path | str) -> list[str]:
    return ["ik", str(_trial(c)), "--static", str(static), "--out", str(c.out)]


def _photos(c: Ctx, bad: bytes) -> list[str]:
    import cv2

    d = c.tmp / "photos"
    d.mkdir()
    rng = np.random.default_rng(0)
    cv2.imwrite(str(d / "good.png"), rng.integers(0, 255, (32, 32, 3), dtype=np.uint8))
    (d / "bad.jpg").write_bytes(bad)
    return _synth(c, "--backgrounds", str(d))


def _plates_from(c: Ctx) -> list[str]:
    d = c.tmp / "plates"
    shutil.copytree(c.cap / "background", d)
    (d / "cam02.png").write_bytes(b"")
    return _track(c, "--background-from", str(d))


def _export(c: Ctx, fmt: str, *extra: str) -> list[str]:
    return ["export", str(c.copy_run()), "--format", fmt, *extra]


def _rig_file(c: Ctx, side: int) -> str:
    s = (c.cap / "calibration.toml").read_text()
    big = s.replace("size = [\n    96.0,\n    64.0,\n]",
                    f"size = [\n    {side}.0,\n    {side}.0,\n]")
    assert big != s
    return str(c.write("big.toml", big))


def _run_out(c: Ctx) -> Path:
    return c.tmp / "run"


def _pipe(case: Case) -> Case:
    case.timeout = PIPE_TIMEOUT
    return case


SILENT: list[Case] = [
    # ------------------------------------------- footage that cannot be read to its end
    Case("video-cut-index-first-60", lambda c: _video(c, 0.6, faststart=True),
         ("cam02.mp4", "cam02", "last frame")),
    Case("video-cut-index-first-75", lambda c: _video(c, 0.75, faststart=True),
         ("cam02.mp4", "cam02", "truncated")),
    Case("video-cut-last-two-frames", lambda c: _video(c, 0.85, faststart=True),
         ("cam02: 10", "frame counts")),
    Case("video-cut-no-index-60", lambda c: _video(c, 0.6), ("cam02.mp4", "cam02", "moov")),
    Case("video-cut-no-index-95", lambda c: _video(c, 0.95), ("cam02.mp4", "cam02")),
    Case("video-zero-bytes", lambda c: _video(c, 0.0), ("cam02.mp4", "empty")),
    _pipe(Case("video-fifo", _video_fifo, ("cam02.mp4", "cam02", "pipe"))),
    Case("frame0-zero-bytes", lambda c: _track(c, cap=_in_capture(
        c, "images/cam02/000000.png", b"")), ("cam02", "000000.png", "empty")),
    Case("frame0-png-header-only", lambda c: _track(c, cap=_in_capture(
        c, "images/cam02/000000.png", b"\x89PNG\r\n\x1a\n")), ("cam02", "000000.png")),
    Case("frame0-folder", lambda c: _track(c, cap=_folder_frame(c)), ("cam02", "000000.png")),
    _pipe(Case("frame0-fifo", lambda c: _track(c, cap=_in_capture(
        c, "images/cam02/000000.png", None)), ("cam02", "000000.png", "pipe"))),
    Case("cues-frame0-zero-bytes", lambda c: ["cues", str(_in_capture(
        c, "images/cam01/000000.png", b"")), "--out", str(c.out)], ("cam01", "000000.png")),
    # ------------------------------------------- clean plates the user gave
    Case("plate-zero-bytes", lambda c: _track(c, cap=_in_capture(
        c, "background/cam02.png", b"")), ("cam02.png", "empty")),
    Case("plate-garbage", lambda c: _track(c, cap=_in_capture(
        c, "background/cam02.png", b"\x89PNG\r\n\x1a\n junk")), ("cam02.png", "plate")),
    _pipe(Case("plate-fifo", lambda c: _track(c, cap=_in_capture(
        c, "background/cam02.png", None)), ("cam02.png", "pipe"))),
    Case("cues-plate-zero-bytes", lambda c: ["cues", str(_in_capture(
        c, "background/cam03.png", b"")), "--out", str(c.out)], ("cam03.png",)),
    Case("background-from-zero-bytes", _plates_from, ("cam02.png", "empty")),
    Case("synth-backgrounds-one-empty", lambda c: _photos(c, b""), ("bad.jpg", "empty")),
    Case("synth-backgrounds-one-garbage", lambda c: _photos(c, b"\xff\xd8 not a jpeg"),
         ("bad.jpg", "--backgrounds")),
    # ------------------------------------------- poses.csv that cannot be right
    Case("evaluate-poses-header-only", lambda c: ["evaluate", str(_copy_run_with_poses(
        c, "h"))], ("poses.csv", "no data rows"), out=_run_out),
    Case("evaluate-poses-blank-rows", lambda c: ["evaluate", str(_copy_run_with_poses(
        c, "blank"))], ("poses.csv", "no data rows"), out=_run_out),
    Case("evaluate-poses-frame-twice", lambda c: ["evaluate", str(_copy_run_with_poses(
        c, "dup"))], ("poses.csv", "frame 0", "twice"), out=_run_out),
    Case("evaluate-poses-out-of-order", lambda c: ["evaluate", str(_copy_run_with_poses(
        c, "swap"))], ("poses.csv", "frame 0", "increase"), out=_run_out),
    Case("export-poses-header-only-bvh", lambda c: ["export", str(_copy_run_with_poses(
        c, "h")), "--format", "bvh"], ("poses.csv", "no data rows"), out=_run_out),
    Case("export-poses-header-only-csv", lambda c: ["export", str(_copy_run_with_poses(
        c, "h")), "--format", "csv"], ("poses.csv", "no data rows"), out=_run_out),
    Case("export-poses-frame-twice", lambda c: ["export", str(_copy_run_with_poses(
        c, "dup")), "--format", "trc"], ("poses.csv", "twice"), out=_run_out),
    Case("report-poses-header-only", lambda c: ["report", str(_copy_run_with_poses(
        c, "h"))], ("poses.csv",), out=_run_out),
    Case("cues-poses-header-only", lambda c: ["cues", str(c.cap), "--poses", _poses_file(
        c, "h"), "--out", str(c.out)], ("poses.csv", "no data rows")),
    Case("cues-poses-frame-twice", lambda c: ["cues", str(c.cap), "--poses", _poses_file(
        c, "dup"), "--out", str(c.out)], ("poses.csv", "twice")),
    Case("cues-poses-out-of-order", lambda c: ["cues", str(c.cap), "--poses", _poses_file(
        c, "swap"), "--out", str(c.out)], ("poses.csv", "increase")),
    # ------------------------------------------- a static trial of another subject or set
    Case("ik-static-other-marker-set", lambda c: _ik(c, c.run / "joints.trc"),
         ("joints.trc", "marker names", "marker set")),
    Case("ik-static-foreign-names", lambda c: _ik(c, _static(c, rename=True)),
         ("static.trc", "marker names")),
    Case("ik-static-few-shared", lambda c: _ik(c, _static(c, keep=8)),
         ("static.trc", "shares 8")),
    Case("ik-static-smaller-subject", lambda c: _ik(c, _static(c, 0.7)),
         ("static.trc", "another subject")),
    Case("ik-static-larger-subject", lambda c: _ik(c, _static(c, 1.4)),
         ("static.trc", "another subject")),
    Case("ik-static-other-unit", lambda c: _ik(c, _static(c, 10.0)), ("static.trc",)),
    # ------------------------------------------- options that would be ignored
    *(Case(f"export-units-cm-{fmt}", lambda c, fmt=fmt: _export(c, fmt, "--units", "cm"),
           ("--units", "bvh", fmt), out=_run_out) for fmt in ("trc", "c3d", "mot", "json",
                                                               "csv")),
    # ------------------------------------------- pipes and devices are not opened
    *(_pipe(Case(f"ik-fifo-{ext}", lambda c, ext=ext: ["ik", str(_fifo(c, f"m.{ext}")), "--out",
                                                     str(c.out)], (f"m.{ext}", "pipe")))
      for ext in ("trc", "c3d", "bvh")),
    _pipe(Case("ik-static-fifo", lambda c: _ik(c, _fifo(c, "s.trc")), ("s.trc", "pipe"))),
    _pipe(Case("ik-device", lambda c: ["ik", str(_link(c, "m.trc", "/dev/zero")), "--out",
                                       str(c.out)], ("m.trc", "device"))),
    _pipe(Case("evaluate-truth-fifo", lambda c: ["evaluate", str(c.copy_run()), "--truth", str(
        _fifo(c, "t.trc"))], ("t.trc", "pipe"), out=_run_out)),
    _pipe(Case("evaluate-reference-fifo", lambda c: ["evaluate", str(c.copy_run()),
                                                     "--reference", str(_fifo(c, "k.trc"))],
               ("k.trc", "pipe"), out=_run_out)),
    _pipe(Case("evaluate-poses-fifo", lambda c: ["evaluate", str(_fifo_in_run(c))],
               ("poses.csv", "pipe"), out=_run_out)),
    _pipe(Case("cues-poses-fifo", lambda c: ["cues", str(c.cap), "--poses", str(
        _fifo(c, "p.csv")), "--out", str(c.out)], ("p.csv", "pipe"))),
    _pipe(Case("track-config-fifo", lambda c: _track(c, "--config", str(_fifo(c, "t.toml"))),
               ("t.toml", "pipe"))),
    _pipe(Case("synth-motion-fifo", lambda c: _synth(c, "--motion", str(_fifo(c, "m.trc"))),
               ("m.trc", "pipe"))),
    _pipe(Case("synth-rig-fifo", lambda c: [*SYNTH[:1], "--rig", str(_fifo(c, "r.toml")),
                                            "--out", str(c.out)], ("r.toml", "pipe"))),
    _pipe(Case("capture-initial-pose-fifo", lambda c: _track(c, cap=_in_capture(
        c, "initial_pose.toml", None)), ("initial_pose.toml",))),
    _pipe(Case("capture-truth-fifo", lambda c: _track(c, cap=_in_capture(
        c, "truth/markers.trc", None)), ("markers.trc",))),
    # ------------------------------------------- counts that would never end
    Case("synth-occluders-100000", lambda c: _synth(c, "--occluders", "100000"),
         ("--occluders", "50", "100000")),
    Case("synth-occluders-51", lambda c: _synth(c, "--occluders", "51"), ("--occluders", "50")),
    Case("synth-camera-too-large", lambda c: ["synth", "--rig", "ring-1", "--size", "8192x8192",
                                              "--frames", "1", "--out", str(c.out)],
         ("--size", "cam01", "Mpx")),
    Case("synth-frame-too-large", lambda c: ["synth", "--rig", "ring-64", "--size", "1920x1080",
                                             "--frames", "1", "--out", str(c.out)],
         ("--size", "64 cameras", "Mpx")),
    Case("synth-rig-file-too-large", lambda c: ["synth", "--rig", _rig_file(c, 8000), "--frames",
                                                "1", "--out", str(c.out)], ("big.toml", "Mpx")),
    Case("demo-size-too-large", lambda c: ["demo", "--size", "8192x8192", "--out", str(c.out)],
         ("--size", "Mpx")),
]


def _link(c: Ctx, name: str, target: str) -> Path:
    p = c.tmp / name
    p.symlink_to(target)
    return p


def _fifo_in_run(c: Ctx) -> Path:
    run = c.copy_run()
    (run / "poses.csv").unlink()
    os.mkfifo(run / "poses.csv")
    return run


def test_cases_are_many_and_named_once() -> None:
    assert len(SILENT) >= 50
    assert len({c.id for c in SILENT}) == len(SILENT)


@pytest.mark.parametrize("case", SILENT, ids=[c.id for c in SILENT])
def test_refused(case: Case, tmp_path: Path, tiny_capture: Path, tiny_run: Path) -> None:
    check_case(case, Ctx(tmp_path, tiny_capture, tiny_run))


def test_what_is_right_is_still_accepted(tmp_path: Path, tiny_capture: Path,
                                         tiny_run: Path) -> None:
    """The refusals' other side: BVH in cm and TRC in m export, a video with its index first
    read to its end, and a static trial of the same subject (a few per cent apart) is used."""
    c = Ctx(tmp_path, tiny_capture, tiny_run)
    run = c.copy_run()
    for fmt, units in (("bvh", "cm"), ("trc", "m")):
        r = run_cli(["export", str(run), "--format", fmt, "--units", units, "--out",
                     str(tmp_path / f"x.{fmt}")])
        assert r.rc == 0, r.text
    bvh = (tmp_path / "x.bvh").read_text()
    assert "OFFSET" in bvh
    args = _video(c, faststart=True)
    r = run_cli(["cues", str(args[1]), "--no-progress", "--out", str(tmp_path / "cues")])
    assert r.rc == 0 and "error" not in r.err, r.text
    r = run_cli(_ik(c, _static(c, 1.04)))
    assert r.rc == 0, r.text
