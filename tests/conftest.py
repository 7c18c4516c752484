"""Shared test helpers: the real data in ../shared/data and the layouts users have it in."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
P2S = SHARED / "pose2sim_demo"


def pose2sim_session(root: Path, calibration: str = "Calib_qualisys.toml") -> Path:
    """``root/Session`` made of the demo's ``calibration/<calibration>`` and
    ``balancing_trial/videos`` exactly as Pose2Sim lays them out (the videos linked, not
    copied); returns the trial folder.  Skips the test when ``../shared/data`` is absent."""
    if not P2S.is_dir():
        pytest.skip(f"shared data not available: {P2S}")
    (root / "Session" / "calibration").mkdir(parents=True)
    shutil.copy(P2S / "calibration" / calibration, root / "Session" / "calibration")
    trial = root / "Session" / "balancing_trial"
    trial.mkdir()
    (trial / "videos").symlink_to(P2S / "balancing_trial" / "videos")
    return trial
