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

from swarmcap.batch.schedule import earlier_result, finished, fresh_folder, write_result
from swarmcap.errors import InputError

if TYPE_CHECKING:
    from swarmcap.track import RunConfig

__all__ = ["BatchTask", "check_rerun", "find_trials", "run_batch", "run_trial",
           "task_settings", "write_summary"]

DONE = "batch.json"


@dataclass(frozen=True)
class BatchTask:
    """One trial to track (picklable: it travels to Dask workers)."""

    trial: str  # absolute path of the trial folder
    name: str
    out: str  # the run folder OUT/<trial>
    config: RunConfig
    calibration: str | None = None  # --calibration: the file every trial uses


def find_trials(session: Path, calibration: Path | None = None) -> list[Path]:
    """The trials of ``session``, sorted by name: its subfolders with footage that
    :func:`swarmcap.io.layouts.find_layout` reads as ``swarmcap track`` opens them (a swarmcap
    capture, a Pose2Sim trial, a FreeMoCap recording, an anipose trial with ``videos-raw/``),
    or the session itself when it is one trial (Pose2Sim's single-trial demo).

    A subfolder without footage (``calibration/``, even holding a ``calibration.toml``) is
    not a trial; one with footage that cannot be read gives a warning naming it.

    Raises
    ------
    InputError
        No trial, naming what was expected and why the folders with footage were refused.
    """
    from swarmcap.io.layouts import LayoutWarning, find_layout, footage_in

    if not session.is_dir():
        raise InputError(f"{session}: session folder not found")
    trials, refused = [], []
    for d in sorted(p for p in session.iterdir() if p.is_dir()):
        if not footage_in(d):
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # said again when the trial is opened
                find_layout(d, calibration)
        except InputError as exc:
            refused.append(str(exc))
            warnings.warn(f"{d}: not tracked ({exc})", LayoutWarning, stacklevel=2)
            continue
        trials.append(d)
    if not trials and not refused and footage_in(session):
        find_layout(session, calibration)  # the session is one trial (or says why not)
        return [session]
    if not trials:
        why = f" ({refused[0]})" if refused else ""
        raise InputError(f"{session}: no trial or capture folder in it (expected subfolders "
                         "with videos/, videos-raw/ or images/ and a calibration, as Pose2Sim "
                         f"and anipose sessions or swarmcap captures have){why}")
    return trials


def run_trial(task: BatchTask) -> dict[str, Any]:
    """Track one trial (and evaluate it when it has truth); idempotent."""
    out = Path(task.out)
    done = out / DONE
    if (earlier := finished(done)) is not None:
        return earlier
    from swarmcap.io.capture import open_capture
    from swarmcap.io.outdir import adding_to
    from swarmcap.track import track

    cfg = task.config
    cap = open_capture(task.trial, task.calibration)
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
                           "mean_error_mm": None, "sigma_mm": None,
                           "settings": task_settings(task)}
    with adding_to(out):
        if cap.truth_markers() is not None:
            from swarmcap.evaluate.run_eval import evaluate_run

            ev = evaluate_run(out, plots=False)
            doc["mean_error_mm"], doc["sigma_mm"] = ev["mean_error_mm"], ev["sigma_mm"]
        write_result(done, doc)
    return doc


def task_settings(task: BatchTask) -> str:
    """What a trial's result depends on (:func:`swarmcap.track.state.fingerprint`: the trial
    and every setting the poses depend on, and the last frame), recorded in its
    ``batch.json``."""
    import json

    from swarmcap.track.state import fingerprint

    doc = json.loads(fingerprint(task.trial, task.config))
    doc["tracker"]["stop"] = task.config.tracker.stop
    doc["calibration"] = task.calibration
    return json.dumps(doc, sort_keys=True, default=str)


def check_rerun(tasks: list[BatchTask]) -> None:
    """Refuse a rerun into an output whose finished trials were tracked with other settings
    (their results would be tabulated as this run's).

    Raises
    ------
    InputError
        Naming the trial's folder and up to four settings that differ.
    """
    from swarmcap.track.state import fingerprint_differences

    for t in tasks:
        earlier = earlier_result(Path(t.out) / DONE, "trial")
        if earlier is None:
            continue
        old = earlier.get("settings")
        new = task_settings(t)
        if old != new:
            diffs = (fingerprint_differences(str(old), new) if isinstance(old, str)
                     else ["(its settings were not recorded)"])
            raise InputError(f"--out {Path(t.out).parent}: trial {t.name} there was tracked "
                             "with other settings (" + "; ".join(diffs[:4])
                             + (" …" if len(diffs) > 4 else "") + "); use another --out "
                             "(finished trials are reused, never mixed with other settings)")


def run_batch(session: Path, out: Path, config: RunConfig, scheduler: Any = "local", *,
              on_result: Callable[[dict[str, Any]], None] | None = None,
              calibration: Path | None = None) -> list[dict[str, Any]]:
    """Track every trial of ``session`` with ``config`` (a RunConfig) into ``out/<trial>/``;
    finished trials are skipped; writes ``out/summary.{csv,md}``; returns the trials' rows
    (``on_result(row)`` is called for each trial run now, as it finishes); ``calibration``
    (``--calibration``) is the file every trial uses, as ``swarmcap track --calibration``."""
    from swarmcap.batch.schedule import run_tasks
    from swarmcap.io.outdir import check_apart, writing
    from swarmcap.paths import inside

    check_apart(out, [session])
    trials = find_trials(session, calibration)
    calib = None if calibration is None else str(Path(calibration).resolve())
    tasks = [BatchTask(str(t.resolve()), t.name,
                       str(inside(out, t.name, what="trial").resolve()), config, calib)
             for t in trials]
    check_rerun(tasks)
    with writing(out):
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
