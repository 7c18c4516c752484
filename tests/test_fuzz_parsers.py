"""Property-based fuzzing of every file parser: whatever the bytes, a parser either returns or
raises :class:`swarmcap.errors.InputError` (``CalibrationError`` is one) — never IndexError,
KeyError, ValueError, UnicodeDecodeError, struct.error, RuntimeError, TypeError, OverflowError...

Parsers (public functions): ``swarmcap.io.markers.read_trc``, ``read_c3d``, ``read_markers``;
``swarmcap.io.bvh.read_bvh``; ``swarmcap.io.calibration.read_toml``, ``load_rig``;
``swarmcap.io.calib_formats.read_easymocap``, ``read_qca``, ``read_bouguet``;
``swarmcap.io.poses.read_poses_csv``; ``swarmcap.io.openpose.read_openpose_json``;
``swarmcap.io.parsec.read_body``, ``read_poses``; ``swarmcap.io.capture.read_initial_pose``
and ``capture.toml`` through ``swarmcap.io.capture._read_info``.

For each: (a) arbitrary bytes in a file with the right name, (b) mutations of a small valid
file (byte flips, truncation, line deletion/duplication, a number replaced by nan/inf/huge/
text, inserted bytes), plus empty files, folders, missing files and UTF-16 text.  Hypothesis
runs derandomized (same examples every run).  ezc3d can crash the process on malformed C3D
files, so the C3D properties run in a child process: a crash fails the test (and names the
file that caused it) instead of killing the test session.
"""

from __future__ import annotations

import atexit
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmcap.errors import InputError

DATA = Path(__file__).parent / "data"
WORK = Path(tempfile.mkdtemp(prefix="swarmcap-fuzz-"))
atexit.register(shutil.rmtree, WORK, ignore_errors=True)

SETTINGS = {"deadline": None, "derandomize": True, "database": None,
            "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large]}
# examples per parser (a deeper run: SWARMCAP_FUZZ_SCALE=20 python -m pytest ...)
_SCALE = float(os.environ.get("SWARMCAP_FUZZ_SCALE", "1"))
N_BYTES = int(100 * _SCALE)      # arbitrary bytes
N_MUTANTS = int(300 * _SCALE)    # mutated valid files


# ----------------------------------------------------------------------------- the parsers
def _calls() -> dict[str, tuple[str, Callable[[Path], Any]]]:
    """Parser name → (file name it reads, call on that path)."""
    from swarmcap.io.bvh import read_bvh
    from swarmcap.io.calib_formats import read_bouguet, read_easymocap, read_qca
    from swarmcap.io.calibration import load_rig, read_toml
    from swarmcap.io.capture import _read_info, read_initial_pose
    from swarmcap.io.markers import read_c3d, read_markers, read_trc
    from swarmcap.io.openpose import read_openpose_json
    from swarmcap.io.parsec import read_body, read_poses
    from swarmcap.io.poses import read_poses_csv

    return {
        "trc": ("m.trc", read_trc),
        "markers": ("m.trc", read_markers),
        "c3d": ("m.c3d", read_c3d),
        "bvh": ("m.bvh", read_bvh),
        "calib_toml": ("Calib.toml", read_toml),
        "load_rig": ("Calib.toml", load_rig),
        "easymocap": ("intri.yml", read_easymocap),
        "qca": ("rig.qca.txt", read_qca),
        "bouguet": ("Camera1.cal", read_bouguet),
        "poses_csv": ("poses.csv", read_poses_csv),
        "openpose": ("cam01.000000.json", read_openpose_json),
        "parsec_body": ("BodyShapeParameters.txt", read_body),
        "parsec_poses": ("poses.txt", read_poses),
        "initial_pose": ("initial_pose.toml", read_initial_pose),
        "capture_toml": ("capture.toml", lambda p: _read_info(p.parent)),
    }


def _valid(name: str) -> bytes:
    """A small valid file for parser ``name``."""
    from swarmcap.body import LOWER, UPPER
    from swarmcap.io.capture import CaptureInfo, capture_toml_text, initial_pose_text
    from swarmcap.io.poses import poses_csv_text

    files = {"trc": "markers/tiny.trc", "markers": "markers/tiny.trc", "c3d": "markers/tiny.c3d",
             "bvh": "markers/tiny.bvh", "calib_toml": "calib/Calib.toml",
             "load_rig": "calib/Calib.toml", "easymocap": "calib/intri.yml",
             "qca": "calib/rig.qca.txt", "bouguet": "calib/bouguet/camA.cal"}
    if name in files:
        return (DATA / files[name]).read_bytes()
    mid = (LOWER + UPPER) / 2
    if name == "poses_csv":
        poses = np.stack([mid, mid + 0.01, mid - 0.01])
        poses[1, 3] = np.nan
        return poses_csv_text(poses, np.zeros((3, 2)), ["ankle_l_flexion", "spine_bend"]).encode()
    if name == "openpose":
        kp = [[float(i), 2.0 * i, 0.5] for i in range(25)]
        return json.dumps({"version": 1.3, "people": [
            {"person_id": [-1], "pose_keypoints_2d": [v for row in kp for v in row]},
            {"person_id": [-1], "pose_keypoints_2d": []}]}).encode()
    if name == "parsec_body":
        return " ".join(f"{10.0 + i:.1f}" for i in range(58)).encode()
    if name == "parsec_poses":
        return "\n".join(" ".join(f"{0.01 * (i + k):.3f}" for i in range(31))
                         for k in range(2)).encode()
    if name == "initial_pose":
        return initial_pose_text(mid, "fuzz").encode()
    if name == "capture_toml":
        info = CaptureInfo(height=1.7, mass=70.0, sex="female",
                           shape_overrides={"thigh": 0.42}, fps=25.0, cameras=("cam01",),
                           n_frames=3, seed=1, generator="swarmcap synth", version="0")
        return capture_toml_text(info, {"motion": {"source": "gait"},
                                        "render": {"shadows": True}}).encode()
    raise KeyError(name)


def _setup(name: str, blob: bytes) -> Path:
    """Write ``blob`` where parser ``name`` reads it (a fresh folder per parser)."""
    fname = _calls()[name][0]
    folder = WORK / name
    folder.mkdir(parents=True, exist_ok=True)
    if name == "easymocap":  # a pair: the fuzzed intri.yml beside a valid extri.yml
        (folder / "extri.yml").write_bytes((DATA / "calib" / "extri.yml").read_bytes())
    path = folder / fname
    path.write_bytes(blob)
    return path


def _check(name: str, blob: bytes) -> None:
    """Parse ``blob`` with parser ``name``: returning or InputError pass, anything else fails."""
    path = _setup(name, blob)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            _calls()[name][1](path)
        except InputError as exc:
            assert "\n" not in str(exc).strip(), f"multi-line message: {exc!r}"


# ----------------------------------------------------------------------------- mutations
_NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_REPLACEMENTS = [b"nan", b"NaN", b"inf", b"-inf", b"1e999", b"-1e999", b"1e308", b"-0",
                 b"99999999999999999999999999", b"1" * 5000, b"abc", b"", b"0", b"-1", b"1e-320",
                 b"\"x\"", b"true", b"[]", b"{}", b"\xff\xfe", b"\x00", b"1,5", b"0x10"]


@st.composite
def _mutant(draw: st.DrawFn, blob: bytes) -> bytes:
    b = bytearray(blob)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["flip", "special", "truncate", "del_line", "dup_line",
                                   "number", "insert", "delete"]))
        n = len(b)
        if op in ("flip", "special") and n:
            i = draw(st.integers(0, n - 1))
            b[i] = draw(st.integers(0, 255)) if op == "flip" else draw(
                st.sampled_from([0, 1, 2, 4, 0x7F, 0x80, 0xFE, 0xFF, 0x50, 0x0A, 0x09]))
        elif op == "truncate":
            del b[draw(st.integers(0, n)):]
        elif op in ("del_line", "dup_line"):
            lines = bytes(b).split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            if op == "del_line":
                del lines[i]
            else:
                lines.insert(i, lines[i])
            b = bytearray(b"\n".join(lines))
        elif op == "number":
            spans = [m.span() for m in _NUMBER.finditer(bytes(b))]
            if spans:
                s, e = spans[draw(st.integers(0, len(spans) - 1))]
                b[s:e] = draw(st.sampled_from(_REPLACEMENTS))
        elif op == "insert":
            i = draw(st.integers(0, n))
            b[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete" and n:
            i = draw(st.integers(0, n - 1))
            del b[i:i + draw(st.integers(1, 16))]
    return bytes(b)


TEXT_PARSERS = [n for n in ("trc", "markers", "bvh", "calib_toml", "load_rig", "easymocap",
                            "qca", "bouguet", "poses_csv", "openpose", "parsec_body",
                            "parsec_poses", "initial_pose", "capture_toml")]


def _bytes_property(name: str, n: int) -> Callable[[], None]:
    @settings(max_examples=n, **SETTINGS)
    @given(blob=st.binary(max_size=600))
    def prop(blob: bytes) -> None:
        _check(name, blob)

    return prop


def _mutant_property(name: str, n: int) -> Callable[[], None]:
    valid = _valid(name)

    @settings(max_examples=n, **SETTINGS)
    @given(blob=_mutant(valid))
    def prop(blob: bytes) -> None:
        _check(name, blob)

    return prop


@pytest.mark.parametrize("name", TEXT_PARSERS)
def test_arbitrary_bytes(name: str) -> None:
    _bytes_property(name, N_BYTES)()


@pytest.mark.parametrize("name", TEXT_PARSERS)
def test_mutated_valid_file(name: str) -> None:
    _mutant_property(name, N_MUTANTS)()


@pytest.mark.parametrize("name", [*TEXT_PARSERS, "c3d"])
def test_valid_file_parses(name: str) -> None:
    path = _setup(name, _valid(name))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert _calls()[name][1](path) is not None


@pytest.mark.parametrize("name", [*TEXT_PARSERS, "c3d"])
def test_empty_folder_missing_utf16(name: str) -> None:
    _check(name, b"")
    _check(name, _valid(name).decode("latin-1").encode("utf-16"))
    _check(name, b"\xef\xbb\xbf" + _valid(name))  # UTF-8 byte-order mark
    path = _setup(name, b"")
    path.unlink()
    if name == "capture_toml":  # optional: a folder without one has defaults
        assert _calls()[name][1](path) is None
    else:
        with pytest.raises(InputError):
            _calls()[name][1](path)
    path.mkdir()
    try:
        with pytest.raises(InputError):
            _calls()[name][1](path)
    finally:
        path.rmdir()


# ----------------------------------------------------------------------------- C3D (child)
def _c3d_seeds() -> list[bytes]:
    """tiny.c3d and an ezc3d file with analog channels (rotations group included)."""
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = ["A", "B", "C"]
    c["parameters"]["ANALOG"]["RATE"]["value"] = [200.0]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ["e1", "e2"]
    rng = np.random.default_rng(0)
    c["data"]["points"] = rng.uniform(-1000, 1000, (4, 3, 12))
    c["data"]["analogs"] = rng.uniform(-1, 1, (1, 2, 24))
    p = WORK / "seed_analog.c3d"
    c.write(str(p))
    return [_valid("c3d"), p.read_bytes()]


def _c3d_fuzz(last: Path) -> None:
    """The C3D properties; each input is saved to ``last`` before ezc3d sees it."""
    seeds = _c3d_seeds()

    def check(blob: bytes) -> None:
        last.write_bytes(blob)
        _check("c3d", blob)

    @settings(max_examples=N_BYTES, **SETTINGS)
    @given(blob=st.one_of(st.binary(max_size=2048),
                          st.binary(min_size=510, max_size=1500).map(
                              lambda b: bytes([2, 0x50]) + b)))
    def arbitrary(blob: bytes) -> None:
        check(blob)

    @settings(max_examples=3 * N_MUTANTS, **SETTINGS)
    @given(blob=st.sampled_from(range(len(seeds))).flatmap(lambda k: _mutant(seeds[k])))
    def mutated(blob: bytes) -> None:
        check(blob)

    arbitrary()
    mutated()


def test_c3d_arbitrary_and_mutated_in_a_child_process(tmp_path: Path) -> None:
    last = tmp_path / "last_input.c3d"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(__file__).parent), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run([sys.executable, __file__, "--c3d-fuzz", str(last)], env=env,
                          capture_output=True, text=True, timeout=300)
    if proc.returncode < 0:
        keep = Path(tempfile.gettempdir()) / "swarmcap-c3d-crash.c3d"
        keep.write_bytes(last.read_bytes())
        pytest.fail(f"read_c3d crashed the process (signal {-proc.returncode}) on the bytes "
                    f"saved in {keep}")
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


if __name__ == "__main__" and sys.argv[1:2] == ["--c3d-fuzz"]:
    _c3d_fuzz(Path(sys.argv[2]))
