"""Shared test helpers: the real data in ../shared/data and the layouts users have it in."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
P2S = SHARED / "pose2sim_demo"


def pose2sim_session(root: Path, calibration: str = "Calib_qualisys.toml",
                     trial_name: str = "balancing_trial") -> Path:
    """``root/Session`` made of the demo's ``calibration/<calibration>`` and
    ``<trial_name>/videos`` exactly as Pose2Sim lays them out (the videos linked, not
    copied); returns the trial folder.  Skips the test when ``../shared/data`` is absent."""
    if not P2S.is_dir():
        pytest.skip(f"shared data not available: {P2S}")
    (root / "Session" / "calibration").mkdir(parents=True)
    shutil.copy(P2S / "calibration" / calibration, root / "Session" / "calibration")
    trial = root / "Session" / trial_name
    trial.mkdir()
    (trial / "videos").symlink_to(P2S / trial_name / "videos")
    return trial


def gait_capture(out: Path, frames: int, size: tuple[int, int], seed: int) -> Path:
    """A rendered walking capture (paper-like rig, truth masks, clean plates) at ``out``."""
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    write_capture(out, build_motion("gait", frames, 24.0, seed=seed), paper_rig(size), seed=seed,
                  settings=RenderSettings())
    return out


def swarmcap_cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """The installed ``swarmcap`` command (this interpreter's), run as a user runs it."""
    exe = Path(sys.executable).parent / "swarmcap"
    cmd = [str(exe)] if exe.is_file() else [sys.executable, "-c",
                                           "import sys; from swarmcap.cli import main; "
                                           "sys.exit(main())"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "COLUMNS": "200"}
    return subprocess.run([*cmd, *args], capture_output=True, text=True, env=env,
                          timeout=timeout, stdin=subprocess.DEVNULL)
