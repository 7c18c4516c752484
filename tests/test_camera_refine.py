"""Calibration refined from the tracker's silhouettes (``--refine-cameras``): the shift search
held to its slow reference, a shifted camera found again, and the run's files."""

from __future__ import annotations

import shutil
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import gait_capture, swarmcap_cli
from swarmcap.io.capture import open_capture
from swarmcap.track.camera_refine import (
    CameraShift,
    best_shift,
    best_shift_reference,
    measure_shifts,
    shifted_rig,
)


@pytest.fixture(scope="module")
def capture_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """6 frames of walking, 4 cameras at 320×180, with truth."""
    return gait_capture(tmp_path_factory.mktemp("refine") / "capture", 6, (320, 180), 5)


def test_best_shift_matches_the_reference() -> None:
    rng = np.random.default_rng(4)
    for _ in range(25):
        h, w = 50, 70
        model = np.zeros((h, w), bool)
        y0, x0 = int(rng.integers(0, 35)), int(rng.integers(0, 50))
        model[y0:y0 + int(rng.integers(4, 15)), x0:x0 + int(rng.integers(4, 15))] = True
        model[y0:y0 + 2, x0:x0 + 25] = True
        du, dv = (int(v) for v in rng.integers(-5, 6, 2))
        mask = np.roll(model, (dv, du), axis=(0, 1)) ^ (rng.random((h, w)) < 0.03)
        fast = best_shift(model, mask, 7)
        assert fast is not None
        ru, rv, overlap = best_shift_reference(model, mask, 7)
        # the same largest overlap (ties may pick another shift)
        iu, iv = int(round(fast[0])), int(round(fast[1]))
        moved = np.zeros_like(model)
        src = model[max(0, -iv):h - max(0, iv), max(0, -iu):w - max(0, iu)]
        moved[max(0, iv):max(0, iv) + src.shape[0], max(0, iu):max(0, iu) + src.shape[1]] = src
        assert float((moved & mask).sum()) == overlap
        assert fast[3] >= fast[2]  # IoU at the best shift, and unshifted
    assert best_shift(np.zeros((5, 5), bool), np.ones((5, 5), bool), 2) is None


def test_shifted_rig_moves_every_projection_by_the_shift(capture_dir: Path) -> None:
    rig = open_capture(capture_dir).rig
    name = rig.names[1]
    s = CameraShift(name, (4.5, -2.25), 10, 1.0, 0.5, 0.6, True)
    moved = shifted_rig(rig, [s, CameraShift(rig.names[2], (9.0, 9.0), 10, 0.2, 0.5, 0.5,
                                             False)])
    pts = np.random.default_rng(0).uniform([-1, -1, 0], [1, 1, 1.8], (40, 3))
    d = moved[name].project(pts) - rig[name].project(pts)
    np.testing.assert_allclose(d, np.tile([4.5, -2.25], (40, 1)), atol=1e-9)
    for other in (rig.names[0], rig.names[2], rig.names[3]):  # not applied: unchanged
        np.testing.assert_array_equal(moved[other].K, rig[other].K)


def test_a_shifted_camera_is_found_again(capture_dir: Path) -> None:
    """The true poses and silhouettes seen through a rig with one camera's principal point
    moved by (+5, -3) px: that camera's measured shift moves by (-5, +3), the others' not."""
    cap = open_capture(capture_dir)
    poses = cap.truth_poses()
    assert poses is not None
    frames = list(range(6))

    def mask_of(c: int, k: int) -> np.ndarray | None:
        return cap.truth_mask(c, k)

    wrong = shifted_rig(cap.rig, [CameraShift(cap.rig.names[2], (5.0, -3.0), 1, 1, 0, 0, True)])
    base = measure_shifts(cap.rig, cap.shape, frames, poses, mask_of, 1.0)
    off = measure_shifts(wrong, cap.shape, frames, poses, mask_of, 1.0)
    for c, (a, b) in enumerate(zip(base, off, strict=True)):
        d = np.subtract(b.shift_px, a.shift_px)
        want = (-5.0, 3.0) if c == 2 else (0.0, 0.0)
        np.testing.assert_allclose(d, want, atol=1.0)
    assert off[2].applied and off[2].agree >= 0.6 and off[2].iou_after > off[2].iou_before
    # through the corrected rig the shift is gone again
    fixed = measure_shifts(shifted_rig(wrong, off), cap.shape, frames, poses, mask_of, 1.0)
    assert np.hypot(*np.subtract(fixed[2].shift_px, base[2].shift_px)) <= 1.0


@pytest.mark.parametrize("kept", [4, 3])
def test_refine_cameras_writes_and_uses_the_calibration(capture_dir: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        kept: int) -> None:
    """The refined calibration is the run's (``RUN/calibration.toml``, used by evaluate and
    report) only when the kept pass was tracked with it; a kept pass 3 (tracked before the
    refinement) keeps the calibration as given, and the refined one stays beside pass 4."""
    from swarmcap.evaluate.run_eval import _run_capture
    from swarmcap.io.calibration import read_toml, write_toml
    from swarmcap.track import RunConfig, TrackerConfig, passes, track

    monkeypatch.setattr(passes, "choose_pass", lambda history, how: kept)
    src = tmp_path / "cap"
    shutil.copytree(capture_dir, src)
    shutil.rmtree(src / "background")
    given = open_capture(src).rig  # one camera off by (+8, -5) px: a shift to find
    write_toml(shifted_rig(given, [CameraShift(given.names[2], (8.0, -5.0), 1, 1, 0, 0, True)]),
               src / "calibration.toml")
    cap = open_capture(src)
    cfg = TrackerConfig(particles=24, iterations=2, overlay_every=0, background_passes=4,
                        background_tol_mm=0.0, refine_cameras=True, estimate_body=False,
                        seed=2)
    run = RunConfig.of(cfg, None, None)
    run = replace(run, cues=replace(run.cues, fg=replace(run.cues.fg, auto_segment=False)))
    out = tmp_path / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track(cap, run, out, progress=False)
    doc = tomllib.loads((out / "run.toml").read_text())
    assert doc["background"]["final_pass"] == kept
    rec = doc["cameras_refined"]
    assert rec["after_pass"] == 3 and set(rec["cameras"]) == set(cap.rig.names)
    assert rec["used_by_result"] == (kept == 4)
    assert (out / "passes" / "3" / "masks" / cap.rig.names[0] / "000000.png").is_file()
    assert not (out / "masks").exists()  # not asked for (--save-masks)
    where = out / rec["file"]
    assert where == (out / "calibration.toml" if kept == 4
                     else out / "passes" / "4" / "calibration.toml")
    assert (out / "calibration.toml").is_file() == (kept == 4)
    assert rec["cameras"][cap.rig.names[2]]["applied"]
    rig = read_toml(where)
    for name in cap.rig.names:
        r = rec["cameras"][name]
        want = np.array(cap.rig[name].K, float)
        if r["applied"]:
            want[:2, 2] += r["shift_px"]
        np.testing.assert_allclose(rig[name].K, want, atol=0.011)  # the record's 2 decimals
    # what evaluate and report see: the calibration the kept pass was tracked with
    seen = _run_capture(out)
    for name in cap.rig.names:
        np.testing.assert_allclose(seen.rig[name].K, (rig if kept == 4 else cap.rig)[name].K)
    assert TrackerConfig.from_dict(doc["tracker"]).refine_cameras
    # the report shows the shifts, and which pass was kept
    from swarmcap.report.html import write_run_report

    page = write_run_report(out).read_text()
    assert "Calibration refined from the silhouettes" in page and "mean fitness" in page
    assert ("not the run's calibration" in page) == (kept == 3)


def test_refine_cameras_needs_the_passes(capture_dir: Path, tmp_path: Path) -> None:
    """Fewer than 4 passes: nothing refined.  A clean plate (one pass): the command says the
    calibration it was asked to refine was used as it is."""
    from swarmcap.track import RunConfig, TrackerConfig, track

    src = tmp_path / "cap"
    shutil.copytree(capture_dir, src)
    shutil.rmtree(src / "background")
    cfg = TrackerConfig(particles=12, iterations=1, overlay_every=0, background_passes=3,
                        background_tol_mm=0.0, estimate_body=False, seed=1)
    assert cfg.refine_cameras  # the default
    run = RunConfig.of(cfg, None, None)
    run = replace(run, cues=replace(run.cues, fg=replace(run.cues.fg, auto_segment=False)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        track(open_capture(src), run, tmp_path / "three", progress=False)
    assert not (tmp_path / "three" / "calibration.toml").exists()
    assert "cameras_refined" not in tomllib.loads((tmp_path / "three" / "run.toml").read_text())
    p = swarmcap_cli("track", str(capture_dir), "--refine-cameras", "--frames", "0:2",
                     "--particles", "12", "--iterations", "1", "--overlay-every", "0",
                     "--no-progress", "--out", str(tmp_path / "plate"))
    assert p.returncode == 0, p.stderr
    assert "refined only on footage without a clean plate" in p.stderr
    assert not (tmp_path / "plate" / "calibration.toml").exists()
