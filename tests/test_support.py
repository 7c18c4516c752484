"""The support height from the silhouettes' visual hull (floor, treadmill belt, stage)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from conftest import gait_capture
from swarmcap.camera import Rig
from swarmcap.io.capture import open_capture
from swarmcap.track.init import visual_hull_centre
from swarmcap.track.support import (
    SupportConfig,
    estimate_support,
    hull_profile,
    support_height,
)


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 frames of walking, 4 cameras at 480×270, truth masks; the floor at z = 0."""
    return gait_capture(tmp_path_factory.mktemp("support") / "capture", 3, (480, 270), 2)


class _Cues:
    def __init__(self, masks: list[np.ndarray]) -> None:
        self.fg = masks
        self.valid = [True] * len(masks)


def _raised(rig: Rig, dz: float) -> Rig:
    """The same cameras in a world whose origin is ``dz`` lower: the floor is at ``z = dz``."""
    cams = [dataclasses.replace(c, t=c.t - c.R @ np.array([0.0, 0.0, dz])) for c in rig]
    return Rig(tuple(cams))


def _frames(capture_dir: Path, rig: Rig) -> list[tuple[list[np.ndarray | None], np.ndarray]]:
    cap = open_capture(capture_dir)
    out = []
    for t in range(cap.n_frames):
        masks = [cap.truth_mask(c, t) for c in range(len(rig))]
        assert all(m is not None for m in masks)
        ctr, _ = visual_hull_centre(rig, _Cues(masks))  # type: ignore[arg-type]
        out.append((list(masks), ctr))
    return out


@pytest.mark.parametrize("dz", [0.0, 0.07, 0.2])
def test_support_of_a_floor_at_a_known_height(capture_dir: Path, dz: float) -> None:
    rig = _raised(open_capture(capture_dir).rig, dz)
    est, each = estimate_support(rig, _frames(capture_dir, rig))
    assert est is not None and len(each) == 3
    assert abs(est - dz) <= 0.015, (dz, each)


def test_no_feet_in_the_searched_slices(capture_dir: Path) -> None:
    rig = open_capture(capture_dir).rig
    masks, ctr = _frames(capture_dir, rig)[0]
    zs, counts = hull_profile(rig, masks, ctr, SupportConfig(z_min=0.3, z_max=0.5))
    assert counts[0] > 0 and support_height(zs, counts) is None   # the legs fill every slice
    empty = [np.zeros_like(m) for m in masks if m is not None]
    zs, counts = hull_profile(rig, empty, ctr)
    assert not counts.any() and support_height(zs, counts) is None
    assert estimate_support(rig, [(empty, ctr)]) == (None, [None])


@pytest.mark.parametrize("dz", [0.0, 0.08, -0.08])
def test_tracker_uses_the_support_it_sees(capture_dir: Path, tmp_path: Path, dz: float) -> None:
    """``swarmcap track`` with no stated floor and no clean plate of the capture's own: on a
    floor 8 cm above the calibration's origin the estimate is used (``run.toml`` ``[floor]``
    and ``[tracker] floor_z``), at 0 it is not, nor below it; ``--no-estimate-floor`` leaves
    it at 0; with the capture's own plate it is not estimated."""
    import shutil
    import tomllib

    from swarmcap.cli import main
    from swarmcap.io.calibration import write_toml

    cap_dir = tmp_path / "cap"
    shutil.copytree(capture_dir, cap_dir)
    write_toml(_raised(open_capture(capture_dir).rig, dz), cap_dir / "calibration.toml")
    args = ["track", str(cap_dir), "--particles", "20", "--iterations", "2", "--no-progress",
            "--overlay-every", "0"]
    # with the capture's own clean plate nothing is estimated
    assert main([*args, "--out", str(tmp_path / "own")]) == 0
    assert "floor" not in tomllib.loads((tmp_path / "own" / "run.toml").read_text())
    # plates from elsewhere (as a static trial takes another trial's): estimated
    shutil.move(str(cap_dir / "background"), str(tmp_path / "plates"))
    args += ["--background-from", str(tmp_path / "plates")]
    assert main([*args, "--out", str(tmp_path / "run")]) == 0
    doc = tomllib.loads((tmp_path / "run" / "run.toml").read_text())
    est = doc["floor"]["estimate_m"]
    if dz >= 0:  # below the origin the plates' shadow test uses the wrong floor: not trusted
        assert abs(est - dz) <= 0.015
    assert doc["floor"]["used_m"] == doc["tracker"]["floor_z"] == (est if dz > 0 else 0.0)
    assert main([*args, "--no-estimate-floor", "--out", str(tmp_path / "off")]) == 0
    doc = tomllib.loads((tmp_path / "off" / "run.toml").read_text())
    assert "floor" not in doc and doc["tracker"]["floor_z"] == 0.0


def test_frames_reaching_below_the_floor_are_left_out(monkeypatch: pytest.MonkeyPatch) -> None:
    """A hull that runs into a cast shadow below the feet (per frame 0.04, 0.03, -0.06, 0.03,
    -0.04 m on rebuilt plates of Pose2Sim's balancing trial) does not pull the estimate
    below the belt: the lower quartile is of the frames at or above the floor."""
    import swarmcap.track.support as support

    values = iter([0.04, 0.03, -0.06, 0.03, -0.04])
    monkeypatch.setattr(support, "hull_profile", lambda *a, **k: (None, None))
    monkeypatch.setattr(support, "support_height", lambda *a, **k: next(values))
    est, each = support.estimate_support(None, [([], np.zeros(2))] * 5)  # type: ignore[arg-type]
    assert each == [0.04, 0.03, -0.06, 0.03, -0.04]
    assert est == pytest.approx(0.03)
    below = iter([-0.05, None, -0.02])
    monkeypatch.setattr(support, "support_height", lambda *a, **k: next(below))
    assert support.estimate_support(None, [([], np.zeros(2))] * 3) == (  # type: ignore[arg-type]
        None, [-0.05, None, -0.02])
