"""The public tracking entry point: one pass, passes on rebuilt plates, or the segmenter's
pass with a second one on the refined calibration, with the stature search when nobody
stated the subject's height.

:func:`track` only decides; the frame loop is :func:`swarmcap.track.tracking_pass.run_pass`,
the passes on rebuilt plates :func:`swarmcap.track.passes.track_without_plate`, the
segmenter's passes :func:`swarmcap.track.passes.track_segmented`, the stature
search :func:`swarmcap.track.body_size.stature_by_tracking`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.outdir import writing
from swarmcap.io.runfiles import TomlTable
from swarmcap.threads import numba_threads
from swarmcap.track.config import RunConfig, TrackerConfig
from swarmcap.track.outputs import write_run_toml
from swarmcap.track.protocols import TrackCapture
from swarmcap.track.state import CHECKPOINT, RUN_FOLDER_MARKERS, fingerprint_differences
from swarmcap.track.tracking_pass import (
    LiveSink,
    OnFrame,
    PassSetup,
    TrackResult,
    open_pass,
    run_pass,
)

if TYPE_CHECKING:
    from swarmcap.cues import CueConfig
    from swarmcap.fitness import FitnessConfig

FloatArray = NDArray[np.float64]

__all__ = ["CHECKPOINT", "RUN_FOLDER_MARKERS", "TrackResult", "fingerprint_differences",
           "track", "write_run_toml"]


def track(capture: TrackCapture, config: RunConfig | TrackerConfig, out_dir: Path, *,
          initial_pose: FloatArray | None = None, progress: bool = True,
          resume: bool = False, force: bool = False, cue_config: CueConfig | None = None,
          fitness_config: FitnessConfig | None = None, on_frame: OnFrame | None = None,
          plates: Sequence[NDArray[np.uint8]] | None = None,
          record: TomlTable | None = None, live: LiveSink | None = None) -> TrackResult:
    """Track a capture; write the run folder; returns the :class:`TrackResult`.

    Parameters
    ----------
    capture : TrackCapture
        E.g. :func:`swarmcap.io.capture.open_capture`.
    config : RunConfig or TrackerConfig
        The settings tree; a TrackerConfig is completed with ``cue_config`` and
        ``fitness_config`` (defaults when None; only with a TrackerConfig).
    out_dir : Path
        The run folder: new or empty, unless ``force`` (cleared first) or ``resume``
        (continued from its checkpoint, made with the same capture and settings).
    initial_pose : ndarray (26,), optional
        Pose at the first frame; default the capture's, else found automatically.
    on_frame, live : callable, LiveSink, optional
        ``on_frame(t, pose)`` after every frame (in passes on rebuilt plates: the kept
        pass's frames, once it is chosen); ``live.update`` gets every pass's images (the live
        view, :class:`swarmcap.report.live.LiveView`); results do not depend on them.
    plates : sequence of ndarray, optional
        Clean plates per camera at the working resolution (one pass then).
    record : dict, optional
        Extra tables for ``run.toml`` (e.g. where the plates came from).

    Raises
    ------
    InputError
        Bad settings or input, a refused output folder or checkpoint (nothing written then).
    swarmcap.errors.Interrupted
        On Ctrl-C or SIGTERM, after saving the checkpoint (continue with ``resume``).
    """
    if isinstance(config, RunConfig):
        if cue_config is not None or fitness_config is not None:
            raise InputError("track: give the cue and fitness settings in the RunConfig, "
                             "not also as cue_config/fitness_config")
        run = config
    else:
        run = RunConfig.of(config, cue_config, fitness_config)
    out = Path(out_dir)
    with writing(out, inputs=[capture.root]), numba_threads(run.tracker.threads):
        if plates is None:  # footage without a clean plate: segmented, or tracked in passes
            from swarmcap.track import passes

            run, record = passes.with_segmenter(capture, run, record)
            if (in_passes := passes.in_passes(capture, run)) is not None:
                return in_passes(capture, run, out, record=record, initial_pose=initial_pose,
                                 progress=progress, resume=resume, force=force,
                                 on_frame=on_frame, live=live)
        setup = open_pass(capture, run, out, initial_pose=initial_pose, resume=resume,
                          force=force, plates=plates)
        if plates is not None or run.cues.fg.method != "plate":  # no clean plate of its own
            record = _floor(setup, record)
        if run.tracker.estimate_body and setup.capture.info.height_source == "default":
            record = {**(record or {}), **_estimate_body(setup, progress)}
        return run_pass(setup, progress=progress, on_frame=on_frame, record=record, live=live)


def _floor(setup: PassSetup, record: TomlTable | None) -> TomlTable | None:
    """The support height from the footage the pass will see, once the folder and settings
    are checked (:func:`swarmcap.track.support.with_estimated_floor`): ``setup.run`` gets it,
    the returned ``record`` gains ``[floor]``.  Footage without a clean plate of its own only:
    with one, the cast-shadow test trims dark soles near the floor from the silhouettes and
    lifts the hull's bottom (a synthetic squat at 320×180: 6 cm)."""
    if not setup.run.tracker.estimate_floor or setup.run.tracker.floor_z != 0.0:
        return record
    from swarmcap.track.support import with_estimated_floor

    setup.run, floor = with_estimated_floor(setup.capture, setup.run, setup.start, setup.stop)
    return {**(record or {}), "floor": floor} if floor is not None else record


def _estimate_body(setup: PassSetup, progress: bool) -> TomlTable:
    """A subject of unknown stature, one pass (the plates are given): search the body first
    (:func:`~swarmcap.track.body_size.stature_by_tracking`); ``setup.capture`` gets it.
    Returns the ``[body_estimate]`` table of ``run.toml``."""
    from swarmcap.body import shape_from_height
    from swarmcap.cues.rebuild import PlateCapture
    from swarmcap.track.body_size import body_estimate_table, stature_by_tracking

    cap = setup.capture
    height, report = stature_by_tracking(
        cap, setup.run.with_tracker(replace(setup.run.tracker, work_scale=1.0)),
        setup.out / "body", progress=progress)
    setup.capture = PlateCapture(cap, None, shape_from_height(height, cap.info.mass,
                                                              cap.info.sex))
    return {"body_estimate": body_estimate_table(height, report)}
