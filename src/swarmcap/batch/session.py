"""``swarmcap batch``: every trial of a session (or every capture in a folder) tracked with one
configuration, on any scheduler of :mod:`swarmcap.batch.schedule`, and a summary table.

A trial is a subfolder that :func:`swarmcap.io.layouts.find_layout` reads (a swarmcap capture,
a Pose2Sim trial, a FreeMoCap recording, an anipose session).  Its run goes to ``OUT/<trial>/``
and ``OUT/<trial>/batch.json`` (written atomically, last) marks it finished: a rerun of the
same command skips finished trials, and an unfinished ``OUT/<trial>/`` is started afresh.
``OUT/summary.csv`` and ``summary.md``: trial, frames, mean fitness, lost frames, wall time
and, for trials with truth, the errors (eq. 2 and 3).
"""

from __future__ import annotations

import csv
import io
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmcap.batch.schedule import finished, fresh_folder, write_result
from swarmcap.errors import InputError

if TYPE_CHECKING:
    from swarmcap.track import RunConfig

__all__ = ["BatchTask", "find_trials", "run_batch", "run_trial", "write_summary"]

DONE = "batch.json"


@dataclass(frozen=True)
class BatchTask:
    """One trial to track (picklable: it travels to Dask workers)."""

    trial: str  # absolute path of the trial folder
    name: str
    out: str  # the run folder OUT/<trial>
    config: RunConfig


def find_trials(session: Path) -> list[Path]:
    """The subfolders of ``session`` that are captures or trials, sorted by name."""
    from swarmcap.io.layouts import find_layout

    if not session.is_dir():
        raise InputError(f"{session}: session folder not found")
    trials = []
    for d in sorted(p for p in session.iterdir() if p.is_dir()):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                find_layout(d)
        except InputError:
            continue
        trials.append(d)
    if not trials:
        raise InputError(f"{session}: no trial or capture folder in it (expected subfolders "
                         "with videos/ or images/ and a calibration, as Pose2Sim sessions or "
                         "swarmcap captures have)")
    return trials


def run_trial(task: BatchTask) -> dict[str, Any]:
    """Track one trial (and evaluate it when it has truth); idempotent."""
    out = Path(task.out)
    done = out / DONE
    if (earlier := finished(done)) is not None:
        return earlier
    from swarmcap.io.capture import open_capture
    from swarmcap.track import track

    cfg = task.config
    cap = open_capture(task.trial)
    fresh_folder(out)
    t0 = time.perf_counter()
    res = track(cap, cfg, out, progress=False, force=True)
    wall = time.perf_counter() - t0
    fit = np.array([r.get("fitness_final", np.nan) for r in res.fitness_rows], dtype=float)
    lost = sum(1 for r in res.fitness_rows if r.get("lost", 0.0) == 1.0)
    doc: dict[str, Any] = {"trial": task.name, "path": task.trial, "frames": len(res.frames),
                           "mean_fitness": float(np.nanmean(fit)) if fit.size else None,
                           "lost_frames": int(lost), "wall_s": wall,
                           "s_per_frame": res.timing["s_per_frame"],
                           "mean_error_mm": None, "sigma_mm": None}
    if cap.truth_markers() is not None:
        from swarmcap.evaluate.run_eval import evaluate_run

        ev = evaluate_run(out, plots=False)
        doc["mean_error_mm"], doc["sigma_mm"] = ev["mean_error_mm"], ev["sigma_mm"]
    write_result(done, doc)
    return doc


def run_batch(session: Path, out: Path, config: RunConfig, scheduler: Any = "local", *,
              on_result: Callable[[dict[str, Any]], None] | None = None,
              ) -> list[dict[str, Any]]:
    """Track every trial of ``session`` with ``config`` (a RunConfig) into ``out/<trial>/``;
    finished trials are skipped; writes ``out/summary.{csv,md}``; returns the trials' rows
    (``on_result(row)`` is called for each trial run now, as it finishes)."""
    from swarmcap.batch.schedule import run_tasks

    trials = find_trials(session)
    tasks = [BatchTask(str(t.resolve()), t.name, str((out / t.name).resolve()), config)
             for t in trials]
    todo = [t for t in tasks if not (Path(t.out) / DONE).is_file()]
    run_tasks(run_trial, todo, scheduler, on_result=on_result)
    rows = [run_trial(t) for t in tasks]
    write_summary(rows, out)
    return rows


def write_summary(rows: list[dict[str, Any]], out: Path) -> None:
    """``out/summary.csv`` and ``out/summary.md``."""
    from swarmcap.io.calibration import atomic_write_bytes

    cols = ("trial", "frames", "mean_fitness", "lost_frames", "wall_s", "s_per_frame",
            "mean_error_mm", "sigma_mm")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r[c] is None else f"{r[c]:.6g}" if isinstance(r[c], float) else r[c]
                    for c in cols])
    atomic_write_bytes(out / "summary.csv", buf.getvalue().encode())

    def cell(v: Any, fmt: str) -> str:
        return "–" if v is None else format(v, fmt)

    lines = ["# Batch summary", "", "| trial | frames | mean fitness | lost frames | wall [s] | "
             "s/frame | d̄ [mm] | σ̄ [mm] |", "|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['trial']} | {r['frames']} | {cell(r['mean_fitness'], '.3f')} | "
              f"{r['lost_frames']} | {cell(r['wall_s'], '.1f')} | {cell(r['s_per_frame'], '.3f')}"
              f" | {cell(r['mean_error_mm'], '.1f')} | {cell(r['sigma_mm'], '.1f')} |"
              for r in rows]
    atomic_write_bytes(out / "summary.md", ("\n".join(lines) + "\n").encode())
