"""The demo: generate a 4-camera walking capture, track it with GLPSO, evaluate, report.

Needs no data: procedural gait on the paper-like rig over a procedural room.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError


def run_demo(out: Path, *, frames: int = 48, particles: int | None = None,
             iterations: int | None = None, size: str = "960x540", seed: int = 0,
             progress: bool = True, force: bool = False) -> dict[str, Any]:
    """Synthesise → cues → GLPSO → evaluation → HTML report, under ``out``.

    ``particles`` and ``iterations`` default to the tracker's own defaults
    (:class:`swarmcap.track.TrackerConfig`: the paper's 300 × 20).

    ``out`` must be new or empty, unless ``force`` (then an earlier demo there is replaced).

    Returns
    -------
    dict
        ``capture``, ``run``, ``report`` paths, ``tracker`` (the TrackerConfig that ran),
        ``evaluation`` (see :func:`swarmcap.evaluate.run_eval.evaluate_run`) and ``timing``
        [s].
    """
    from swarmcap.io.outdir import prepare_folder, writing
    from swarmcap.synth.rigs import check_render_size, paper_rig, parse_size
    from swarmcap.track import TrackerConfig

    if not 2 <= frames <= 10_000:
        raise InputError(f"--frames must be 2..10000, got {frames}")
    wh = parse_size(size)
    check_render_size(paper_rig(wh), "--size")
    cfg = TrackerConfig(method="glpso", seed=seed, overlay_every=max(1, frames // 6))
    cfg = cfg.with_options(particles=particles, iterations=iterations)
    with writing(out):
        return _demo(prepare_folder(out, force=force, kind="demo folder"), frames, cfg, wh,
                     seed, progress)


def _demo(out: Path, frames: int, cfg: Any, wh: tuple[int, int], seed: int,
          progress: bool) -> dict[str, Any]:
    """The demo's work in its prepared (and held) folder ``out``."""
    from swarmcap.evaluate.run_eval import evaluate_run
    from swarmcap.io.capture import open_capture
    from swarmcap.io.outdir import staged_folder
    from swarmcap.report.html import write_run_report
    from swarmcap.synth.capture_writer import write_capture
    from swarmcap.synth.motion import build_motion
    from swarmcap.synth.render import RenderSettings
    from swarmcap.synth.rigs import paper_rig
    from swarmcap.track import track

    cap_dir, run_dir = out / "capture", out / "run"
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    motion = build_motion("gait", frames, 24.0, seed=seed)
    from swarmcap.progress import progress_bar

    with staged_folder(cap_dir, force=False) as stage, \
            progress_bar("synth", disable=not progress) as bar:
        task = bar.add_task("", total=frames)
        write_capture(stage, motion, paper_rig(wh), seed=seed,
                      settings=RenderSettings(), overwrite=True,
                      progress=lambda done, total: bar.update(task, completed=done))
    timing["synth_s"] = time.perf_counter() - t0
    cap = open_capture(cap_dir)
    t0 = time.perf_counter()
    track(cap, cfg, run_dir, progress=progress)
    timing["track_s"] = time.perf_counter() - t0
    ev = evaluate_run(run_dir)
    report = write_run_report(run_dir)
    return {"capture": cap_dir, "run": run_dir, "report": report, "evaluation": ev,
            "tracker": cfg, "timing": timing}
