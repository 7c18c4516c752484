"""Body size from the footage: the stature whose body the tracker fits best.

When a capture does not state the subject's stature (a Pose2Sim trial whose ``Config.toml``
says ``participant_height = 'auto'``, a folder without ``capture.toml``), the body built from
the default 1.75 m is off by several per cent for most people, and every joint with it.
:func:`stature_by_tracking` tracks the first frames again with a body of every candidate
stature (de Leva 1996 proportions) and keeps the one that fits best; the result is written to
``run.toml`` (``[body]``, ``[body_estimate]``) and used by the following passes and by
``swarmcap evaluate``.

Two other estimators were built and measured on Pose2Sim's balancing trial and dropped (see
``docs/DESIGN-NOTES.md``): the visual hull's height (1.81 m: the treadmill and shadows join the
hull; the run at that stature was 83 mm from Pose2Sim against 59 mm) and refining one pass's
poses with each candidate body (it favours the body those poses were tracked with).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import shape_from_height
from swarmcap.io.runfiles import TomlTable
from swarmcap.track.config import RunConfig, TrackerConfig

if TYPE_CHECKING:
    from swarmcap.cues import CueConfig
    from swarmcap.fitness import FitnessConfig
    from swarmcap.track.protocols import TrackCapture

FloatArray = NDArray[np.float64]


HEIGHT_GRID = (1.50, 1.55, 1.60, 1.65, 1.70, 1.75, 1.80, 1.85, 1.90, 1.95)
"""Statures [m] :func:`stature_by_tracking` tries."""


def stature_by_tracking(capture: TrackCapture, config: RunConfig | TrackerConfig,
                        out_dir: Path, frames: int = 12, heights: Sequence[float] = HEIGHT_GRID,
                        cue_config: CueConfig | None = None,
                        fitness_config: FitnessConfig | None = None, progress: bool = False,
                        ) -> tuple[float, dict[str, Any]]:
    """The stature whose body the tracker fits best over the first ``frames`` frames.

    For every candidate stature the body is built at de Leva's proportions, and the frames
    are tracked from scratch with it (automatic initial pose, the run's tracker settings, one
    pass on the capture's plates); the stature is the peak of a parabola fitted to the mean
    fitness of the candidates within 10 cm of the best one (one short track per candidate is
    noisy).  Re-tracking matters: refining poses tracked with one body
    favours that body (the poses have adapted to it), while a fresh track lets every body find
    its own poses.  Runs are kept in ``out_dir/<height>/``.

    Returns
    -------
    height : float
        [m].
    report : dict
        ``scores`` (stature → mean fitness), ``frames``.
    """
    from dataclasses import replace

    from swarmcap.cues.rebuild import PlateCapture
    from swarmcap.track.tracking_pass import track_pass

    run = (config if isinstance(config, RunConfig)
           else RunConfig.of(config, cue_config, fitness_config))
    out = Path(out_dir)
    start = int(run.tracker.start)
    stop = min(int(capture.n_frames), start + int(frames))
    cfg = run.with_tracker(replace(run.tracker, start=start, stop=stop, overlay_every=0,
                                   overlay_videos=False, background_passes=1,
                                   save_masks=False, work_scale=1.0))
    scores: dict[float, float] = {}
    info = capture.info

    def score(h: float) -> float:
        h = round(float(h), 4)
        if h in scores:
            return scores[h]
        shape = shape_from_height(h, info.mass, info.sex)
        folder = out / f"{h:.3f}"
        res = track_pass(PlateCapture(capture, None, shape), cfg, folder, progress=progress,
                         resume=(folder / "checkpoint.npz").exists(), force=folder.exists(),
                         label=f"stature {h:.3f} m")
        f = [r.get("fitness_final", np.nan) for r in res.fitness_rows]
        scores[h] = float(np.nanmean(f)) if f else -np.inf
        return scores[h]

    for h in heights:
        score(h)
    best = max(scores, key=lambda h: scores[h])
    # a short track with one random start per stature is noisy: the peak of a parabola
    # fitted to the scores within 10 cm of the best stature, when it opens downwards
    near = sorted(h for h in scores if abs(h - best) <= 0.1 + 1e-9 and np.isfinite(scores[h]))
    chosen = best
    if len(near) >= 3:
        a, b, _ = np.polyfit(near, [scores[h] for h in near], 2)
        if a < 0:
            chosen = float(np.clip(-b / (2 * a), near[0], near[-1]))
    chosen = round(chosen, 3)
    return chosen, {"scores": {f"{h:.3f}": v for h, v in sorted(scores.items())},
                    "best_tried": float(best), "frames": [start, stop],
                    "choice": "peak of a parabola through the scores within 10 cm of the best"}


def body_estimate_table(height: float, report: TomlTable) -> dict[str, Any]:
    """The ``[body_estimate]`` table of ``run.toml``: the stature chosen by
    :func:`stature_by_tracking` and its ``report``."""
    return {"method": "stature re-tracked over the first frames, best mean fitness (de Leva "
                      "proportions)", "height_m": float(height), **report}
