"""Shared helpers of the benchmarks: machine description, synthetic captures, JSON output."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import Any

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
QUALISYS = SHARED / "mocap_c3d" / "ezc3d_Qualisys_fullbody_walk.c3d"


def machine() -> dict[str, Any]:
    """Where the figures were measured."""
    import numba
    import numpy as np

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"platform": platform.platform(), "processor": platform.processor(),
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__,
            "loadavg_at_start": [round(x, 2) for x in load]}


def make_capture(out: Path, motion: str, frames: int, size: tuple[int, int], seed: int,
                 fps: float = 24.0, png_level: int = 1) -> Path:
    """A synthetic 4-camera capture (paper rig, shadows, noise 2, blur 0.6) unless it exists.

    ``motion``: "gait" (straight walk), "gait-turn" (1.1 m/s along a half circle) or a file.
    """
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig

    if (out / "capture.toml").exists():
        return out
    if motion == "gait-turn":
        mot = build_motion("gait", frames, fps, speed=1.1, turn=180.0, seed=seed)
    else:
        mot = build_motion(motion, frames, fps, seed=seed)
    write_capture(out, mot, paper_rig(size), seed=seed, settings=RenderSettings(),
                  overwrite=True, png_level=png_level)
    return out


def write_json(path: Path, doc: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=2))
    os.replace(tmp, path)
