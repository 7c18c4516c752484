"""``swarmcap synth`` through swarmcap.cli.main."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarmcap.cli import main

pytest.importorskip("swarmcap.synth.render", reason="renderer not available")

TINY = ["--rig", "ring-3", "--size", "96x64", "--frames", "2", "--no-progress"]


def test_synth_gait(tmp_path: Path) -> None:
    out = tmp_path / "c"
    assert main(["synth", "--motion", "gait", *TINY, "--out", str(out), "--seed", "1"]) == 0
    assert (out / "capture.toml").is_file()
    assert len(list((out / "images" / "cam01").glob("*.png"))) == 2
    # refuses a non-empty folder without --force, overwrites with it
    assert main(["synth", *TINY, "--out", str(out)]) == 2
    assert main(["synth", *TINY, "--out", str(out), "--force", "--no-shadows",
                 "--noise", "0"]) == 0


def test_synth_bad_input(tmp_path: Path) -> None:
    bad = tmp_path / "walk.xyz"
    bad.write_text("nothing")
    assert main(["synth", "--motion", str(bad), *TINY, "--out", str(tmp_path / "a")]) == 2
    assert main(["synth", "--rig", "ring-0", "--frames", "2", "--out",
                 str(tmp_path / "b")]) == 2
    assert main(["synth", "--rig", "nofile.toml", "--out", str(tmp_path / "c")]) == 2
    assert main(["synth", *TINY, "--size", "axb", "--out", str(tmp_path / "d")]) == 2
    assert main(["synth", "--motion", str(tmp_path / "missing.bvh"), *TINY, "--out",
                 str(tmp_path / "e")]) == 2


def test_person_out_of_view_is_recorded(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "far"
    # a narrow ring: the walker leaves the view of some cameras
    assert main(["synth", "--rig", "ring-3", "--size", "96x64", "--frames", "8", "--fps",
                 "1.5", "--no-progress", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "not fully in view" in err
    vis = (out / "truth" / "visibility.csv").read_text().splitlines()
    assert vis[0] == "frame,cam01,cam02,cam03" and any(",0" in r for r in vis[1:])
    assert "not_in_view" in (out / "capture.toml").read_text()


def test_synth_occluders_in_plates_and_footage(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Static boxes stand in the footage and in the clean plates, and hide body pixels."""
    import numpy as np

    from swarmcap.cli import main
    from swarmcap.io.capture import open_capture

    out = tmp_path / "occ"
    assert main(["synth", "--frames", "2", "--size", "160x90", "--rig", "ring-3",
                 "--occluders", "6", "--noise", "0", "--blur", "0", "--out", str(out),
                 "--no-progress"]) == 0
    cap = open_capture(out)
    plain = tmp_path / "plain"
    assert main(["synth", "--frames", "2", "--size", "160x90", "--rig", "ring-3",
                 "--noise", "0", "--blur", "0", "--out", str(plain), "--no-progress"]) == 0
    cap0 = open_capture(plain)
    for c in range(3):
        plate, plate0 = cap.background(c), cap0.background(c)
        assert plate is not None and plate0 is not None
        assert np.any(plate != plate0)  # the boxes are in the clean plate
        body = cap.truth_mask(c, 0)
        body0 = cap0.truth_mask(c, 0)
        assert body is not None and body0 is not None
        assert np.all(body <= body0)  # boxes only ever hide body pixels
        # away from the body (and its soft-edged shadow), footage equals the plate
        import cv2

        near = cv2.dilate((body0 | (cap0.truth_shadow(c, 0) > 0)).astype(np.uint8),
                          np.ones((5, 5), np.uint8))
        keep = near == 0
        same = np.all(cap.frame(c, 0)[keep] == plate[keep], axis=-1)
        assert same.mean() > 0.99
