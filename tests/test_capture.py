"""Capture folder: writer → reader round trip, determinism, bad input."""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import DOF_NAMES
from swarmcap.errors import InputError
from swarmcap.io.capture import open_capture
from swarmcap.io.images import read_image, write_png
from swarmcap.synth.motion import procedural_gait
from swarmcap.synth.rigs import ring_rig


def _make(out: Path, seed: int = 3, threads: int = 2) -> None:
    from swarmcap.synth.capture_writer import write_capture

    m = procedural_gait(3, 24.0, start=(-0.05, 0.0))
    write_capture(out, m, ring_rig(3, size=(96, 64)), seed=seed, threads=threads)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cap") / "tiny"
    _make(out)
    return out


def _digest(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_round_trip(tiny: Path) -> None:
    cap = open_capture(tiny)
    assert cap.n_frames == 3 and cap.rig.names == ["cam01", "cam02", "cam03"]
    assert cap.info.fps == 24.0 and cap.info.seed == 3
    img = cap.frame("cam02", 1)
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8
    bg = cap.background(0)
    assert bg is not None and bg.shape == (64, 96, 3)
    truth = cap.truth_poses()
    m = procedural_gait(3, 24.0, start=(-0.05, 0.0))
    assert truth is not None and np.array_equal(truth, m.poses)
    assert cap.initial_pose is not None and np.array_equal(cap.initial_pose, m.poses[0])
    mask = cap.truth_mask(0, 2)
    parts = cap.truth_parts(0, 2)
    assert mask is not None and mask.any() and parts is not None
    assert np.array_equal(parts > 0, mask) and set(np.unique(parts)) <= {0, 1, 2, 3}
    mk = cap.truth_markers()
    assert mk is not None and mk.xyz.shape == (3, 39, 3)
    ex = cap.truth_extra()
    assert np.all(np.isfinite(mk.xyz)) and ex is not None and ex.shape == (3, 7)
    vis = cap.truth_visibility()
    assert vis is not None and vis.shape == (3, 3)
    assert cap.shape.height == 1.75
    header = (tiny / "truth" / "poses.csv").read_text().splitlines()[0].split(",")
    assert header[:27] == ["frame", *DOF_NAMES] and header[27] == "extra_ankle_l_flexion"
    assert (tiny / "truth" / "markers.c3d").is_file()
    assert (tiny / "contact_sheet.png").is_file()


def test_deterministic_bytes(tiny: Path, tmp_path: Path) -> None:
    _make(tmp_path / "again", threads=1)
    a, b = _digest(tiny), _digest(tmp_path / "again")
    assert a.keys() == b.keys()
    diff = [k for k in a if a[k] != b[k]]
    assert diff == []


def test_truth_extra_of_a_six_column_capture(tiny: Path, tmp_path: Path) -> None:
    """Captures written before ``spine_lateral_bend`` (six extra columns) still read: it is 0."""
    old = tmp_path / "old"
    shutil.copytree(tiny, old)
    p = old / "truth" / "poses.csv"
    rows = [r.split(",") for r in p.read_text().splitlines()]
    assert rows[0][-1] == "extra_spine_lateral_bend"
    p.write_text("".join(",".join(r[:-1]) + "\n" for r in rows))
    new, ex = open_capture(tiny).truth_extra(), open_capture(old).truth_extra()
    assert new is not None and ex is not None and ex.shape == (3, 7)
    assert np.array_equal(ex[:, :6], new[:, :6]) and not ex[:, 6].any()


def test_reader_without_truth(tiny: Path, tmp_path: Path) -> None:
    real = tmp_path / "real"
    shutil.copytree(tiny, real, ignore=shutil.ignore_patterns("truth", "capture.toml",
                                                               "initial_pose.toml"))
    cap = open_capture(real)
    assert cap.n_frames == 3 and cap.truth_poses() is None and cap.truth_mask(0, 0) is None
    assert cap.truth_markers() is None and cap.initial_pose is None


def test_bad_input(tiny: Path, tmp_path: Path) -> None:
    def copy(name: str) -> Path:
        d = tmp_path / name
        shutil.copytree(tiny, d)
        return d

    d = copy("nocalib")
    (d / "calibration.toml").unlink()
    with pytest.raises(InputError, match="calibration.toml"):
        open_capture(d)
    d = copy("nocam")
    shutil.rmtree(d / "images" / "cam02")
    with pytest.raises(InputError, match="cam02"):
        open_capture(d)
    d = copy("count")
    (d / "images" / "cam03" / "000002.png").unlink()
    with pytest.raises(InputError, match="cam03"):
        open_capture(d)
    d = copy("gap")
    (d / "images" / "cam01" / "000001.png").unlink()
    with pytest.raises(InputError, match="000001"):
        open_capture(d)
    d = copy("size")
    for f in (d / "images" / "cam01").glob("*.png"):
        write_png(f, np.zeros((32, 48, 3), np.uint8))
    with pytest.raises(InputError, match="cam01"):
        open_capture(d)
    assert read_image(tiny / "images" / "cam01" / "000000.png").shape == (64, 96, 3)


def test_video_footage(tmp_path: Path) -> None:
    from swarmcap.synth.capture_writer import write_capture

    m = procedural_gait(3, 24.0)
    out = tmp_path / "vid"
    write_capture(out, m, ring_rig(2, size=(96, 64)), seed=1, video=True)
    cap = open_capture(out)
    assert cap.n_frames == 3 and cap.info.footage == "videos"
    f2 = cap.frame(1, 2)
    f0 = cap.frame(1, 0)                     # random access after sequential reads
    assert f2.shape == (64, 96, 3) and f0.shape == (64, 96, 3)
