"""``swarmcap track --realtime`` / ``--coarse-fraction`` / ``--live`` as users run them, and the
preset's settings."""

from __future__ import annotations

import subprocess
import tomllib
from pathlib import Path

import pytest

from conftest import swarmcap_cli
from swarmcap.errors import InputError
from swarmcap.track import RunConfig
from swarmcap.track.config import REALTIME_OPTIONS, realtime_config


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return swarmcap_cli(*args)


def test_realtime_preset_settings_and_what_overrides_them() -> None:
    run = realtime_config(RunConfig(), [(1920, 1080), (1920, 1080)])
    t = run.tracker
    assert (t.method, t.particles, t.iterations) == ("glpso", 100, 10)
    assert t.work_scale == 0.25 and t.overlay_every == 0 and not t.overlay_videos
    assert t.glpso.coarse_fraction == 0.5
    assert realtime_config(RunConfig(), [(480, 270)]).tracker.work_scale == 1.0
    # options given after the preset win, as on the command line
    mine = run.with_options(particles=300, iterations=20).with_coarse_fraction(0.0)
    assert (mine.tracker.particles, mine.tracker.glpso.coarse_fraction) == (300, 0.0)
    assert set(REALTIME_OPTIONS) <= set(t.to_dict())
    with pytest.raises(InputError, match="--coarse-fraction"):
        RunConfig().with_coarse_fraction(0.95)


def test_track_realtime_with_the_live_view_through_the_cli(tmp_path: Path) -> None:
    cap, run = tmp_path / "cap", tmp_path / "run"
    p = _cli("synth", "--frames", "4", "--size", "320x180", "--seed", "3", "--out", str(cap))
    assert p.returncode == 0, p.stdout + p.stderr
    p = _cli("track", str(cap), "--realtime", "--live", "0", "--out", str(run),
             "--no-progress")
    assert p.returncode == 0, p.stdout + p.stderr
    assert "live view: http://127.0.0.1:" in p.stdout
    doc = tomllib.loads((run / "run.toml").read_text())
    tr = doc["tracker"]
    assert (tr["particles"], tr["iterations"], tr["glpso"]["coarse_fraction"]) == (100, 10, 0.5)
    header = (run / "fitness.csv").read_text().splitlines()[0].split(",")
    assert "coarse_evaluations" in header
    assert not (run / "overlays").exists() or not any((run / "overlays").iterdir())
    # a bad fraction is a clear error, not a traceback
    p = _cli("track", str(cap), "--coarse-fraction", "1.5", "--out", str(tmp_path / "r2"))
    assert p.returncode != 0 and "--coarse-fraction must be in [0, 0.9]" in p.stderr + p.stdout
    assert "Traceback" not in p.stderr
