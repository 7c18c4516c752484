"""The demo: generate a 4-camera walking capture, track it with GLPSO, evaluate, report.

Needs no data: procedural gait on the paper-like rig over a procedural room.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError


def run_demo(out: Path, *, frames: int = 48, particles: int = 300, iterations: int = 20,
             size: str = "960x540", seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """Synthesise → cues → GLPSO → evaluation → HTML report, under ``out``.

    Returns
    -------
    dict
        ``capture``, ``run``, ``report`` paths, ``evaluation`` (see
        :func:`swarmcap.evaluate.run_eval.evaluate_run`) and ``timing`` [s].
    """
    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.report.html import write_run_report
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig, parse_size
    from swarmcap.track import TrackerConfig, track

    if frames < 2:
        raise InputError(f"--frames must be at least 2, got {frames}")
    out = Path(out)
    cap_dir, run_dir = out / "capture", out / "run"
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    motion = build_motion("gait", frames, 24.0, seed=seed)
    from swarmcap.progress import progress_bar

    with progress_bar("synth", disable=not progress) as bar:
        task = bar.add_task("", total=frames)
        write_capture(cap_dir, motion, paper_rig(parse_size(size)), seed=seed,
                      settings=RenderSettings(), overwrite=True,
                      progress=lambda done, total: bar.update(task, completed=done))
    timing["synth_s"] = time.perf_counter() - t0
    cap = open_capture(cap_dir)
    t0 = time.perf_counter()
    cfg = TrackerConfig(method="glpso", particles=particles, iterations=iterations, seed=seed,
                        overlay_every=max(1, frames // 6))
    track(cap, cfg, run_dir, progress=progress)
    timing["track_s"] = time.perf_counter() - t0
    ev = evaluate_run(run_dir)
    report = write_run_report(run_dir)
    return {"capture": cap_dir, "run": run_dir, "report": report, "evaluation": ev,
            "timing": timing}
