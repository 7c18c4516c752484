"""Optional (runs where Blender is installed, e.g. Debian's ``blender``): a run's BVH imported
by Blender's own BVH importer with its default options (forward −Z, up Y) stands upright and
moves the way it faces."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from swarmcap.cli import main

SCRIPT = Path(__file__).parent / "data" / "blender" / "import_bvh.py"


def test_blender_imports_upright_and_facing_forward(tmp_path: Path) -> None:
    blender = shutil.which("blender")
    if blender is None:
        pytest.skip("Blender is not installed (optional)")
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    cap = tmp_path / "cap"
    write_capture(
        cap,
        build_motion("gait", 12, 24.0, seed=3),
        paper_rig((240, 135)),
        seed=3,
        settings=RenderSettings(),
    )
    run = tmp_path / "run"
    assert (
        main(
            [
                "track",
                str(cap),
                "--particles",
                "40",
                "--iterations",
                "4",
                "--no-progress",
                "--overlay-every",
                "0",
                "--out",
                str(run),
            ]
        )
        == 0
    )
    assert main(["export", str(run), "--format", "bvh", "--out", str(tmp_path / "w.bvh")]) == 0
    p = subprocess.run(
        [blender, "-b", "--python", str(SCRIPT), "--", str(tmp_path / "w.bvh")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    assert line, p.stdout[-2000:] + p.stderr[-2000:]
    first, last = json.loads(line[0][7:])
    for fr in (first, last):
        assert fr["Head"][2] > fr["Hips"][2] + 0.4  # upright: Blender's Z is up
    hips = np.array(first["Hips"])
    left = np.array(first["LeftUpLeg"]) - np.array(first["RightUpLeg"])
    facing = np.cross(left, [0.0, 0.0, 1.0])  # a body's forward is its left × up
    facing = facing / np.linalg.norm(facing)
    moved = np.array(last["Hips"]) - hips
    assert np.dot(moved[:2], facing[:2]) > 0.2 * np.linalg.norm(moved[:2])  # walks forwards
