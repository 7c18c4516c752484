"""Tracking footage that has no clean plate: passes, each on plates rebuilt from the last.

Pass 1 tracks with the temporal median of the footage as background.  Every later pass
rebuilds each camera's plate from the footage and the previous pass's poses
(:func:`swarmcap.cues.rebuild.plates_from_poses`: pixels the grown body did not cover vote;
the body grown widely, with a box under the pelvis, after pass 1, whose median may have
swallowed a standing leg; narrowly after a pass on rebuilt plates) and tracks again, from a
new automatic initial pose (found on the better foreground) unless one was given.  It stops
when the poses change by less than ``background_tol_mm`` (mean distance of the 14 joint
centres over the frames) or after ``background_passes`` passes.  The result is the pass on
narrowly excluded plates (pass 3 or later) with the highest mean ``fitness_final``
(``background_choose = "fitness"``; :class:`~swarmcap.track.config.TrackerConfig` says
why), or the last pass when there is none.  Chosen automatically when no camera has a
clean plate.

Each pass is a complete run in ``RUN/passes/<k>/`` (resumable on its own: an interrupted run
continues in the pass it was in); the plates rebuilt for pass k are kept in
``RUN/background/pass<k>/<cam>.png``, with the pixels never seen in ``<cam>_unknown.png``.  The
chosen pass's files are copied to ``RUN/`` and ``run.toml`` records every pass, its mean
fitness and the pass kept (``[background]`` ``final_pass``).
"""

from __future__ import annotations

import shutil
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from swarmcap.body import BodyShape, joint_positions
from swarmcap.camera import Rig
from swarmcap.errors import InputError
from swarmcap.io.runfiles import TomlTable
from swarmcap.track.config import RunConfig, TrackerConfig
from swarmcap.track.protocols import TrackCapture
from swarmcap.track.tracking_pass import LiveSink, OnFrame, TrackResult

if TYPE_CHECKING:
    from swarmcap.cues import CueConfig

REFINE_AFTER = 3
"""``refine_cameras``: the pass whose silhouettes the calibration is refined from."""

PASS_FILES = ("poses.csv", "markers.trc", "markers.c3d", "joints.trc", "fitness.csv")


def has_plate(capture: TrackCapture) -> bool:
    """Whether some camera of the capture has a (readable) clean plate."""
    for c in range(len(capture.rig)):
        try:
            if capture.background(c) is not None:
                return True
        except InputError:
            continue  # an unreadable plate counts as none (the cue stage says so)
    return False


def with_segmenter(capture: TrackCapture, run: RunConfig, record: TomlTable | None
                   ) -> tuple[RunConfig, TomlTable | None]:
    """``run`` with foreground method ``"segment"`` and its ``[background]`` record when no
    camera has a clean plate, the cue method is ``plate``, ``auto_segment`` is on and the person
    segmenter is installed (:mod:`swarmcap.cues.segment`: the foreground comes from it, in one
    pass); else both unchanged."""
    if not _auto_segment(run):
        return run, record
    from swarmcap.cues.segment import SEGMENTER_NAME, segmenter_available

    if not segmenter_available() or has_plate(capture):  # the cheap test first
        return run, record
    run = replace(run, cues=replace(run.cues, fg=replace(run.cues.fg, method="segment")))
    return run, {**(record or {}), "background": {
        "method": f"none: no clean plate, person segmentation ({SEGMENTER_NAME})"}}


def _auto_segment(run: RunConfig) -> bool:
    """The run lets the person segmenter stand in for a missing clean plate (cue method
    ``plate``, ``auto_segment`` on)."""
    return run.cues.fg.method == "plate" and run.cues.fg.auto_segment


def segmenter_hint(capture: TrackCapture, run: RunConfig) -> str | None:
    """A line for the user when the footage has no clean plate and the plates will be rebuilt
    from it because the person segmenter is not installed (``auto_segment`` on, method
    ``plate``): on such footage the segmenter's masks are the better foreground (README,
    "Results": the two tables of the Pose2Sim trial).  ``None`` when it does not apply.
    :func:`track_without_plate` warns with it (:class:`~swarmcap.cues.CueWarning`)."""
    if not _auto_segment(run):
        return None
    from swarmcap.cues.segment import segmenter_available

    if segmenter_available() or not needs_rebuilt_plates(capture, run.tracker, run.cues):
        return None
    return (f"no clean plate: the plates are rebuilt from the footage (up to "
            f"{run.tracker.background_passes} passes). The person segmenter usually gives "
            "better masks on such footage: pip install 'swarmcap[segment]' (MediaPipe, "
            "Python < 3.13)")


def needs_rebuilt_plates(capture: TrackCapture, config: TrackerConfig,
                         cue_config: CueConfig | None) -> bool:
    """No camera has a clean plate, the cue method is ``plate`` and passes are allowed."""
    method = cue_config.fg.method if cue_config is not None else "plate"
    if method != "plate" or config.background_passes < 2:
        return False
    return not has_plate(capture)


def pose_change_mm(a: np.ndarray, b: np.ndarray, shape: BodyShape) -> float:
    """Mean distance [mm] of the 14 joint centres between two pose sequences ``(T, 26)``."""
    ok = np.all(np.isfinite(a), axis=1) & np.all(np.isfinite(b), axis=1)
    if not ok.any():
        return float("inf")
    ja = joint_positions(a[ok], shape)
    jb = joint_positions(b[ok], shape)
    return float(np.mean(np.linalg.norm(ja - jb, axis=-1)) * 1000.0)


def mean_fitness(pass_dir: Path) -> float:
    """Mean ``fitness_final`` over the frames of a finished pass (``fitness.csv``); NaN when
    it has none."""
    import csv

    with open(pass_dir / "fitness.csv", newline="") as fh:
        vals = [float(r["fitness_final"]) for r in csv.DictReader(fh)
                if r.get("fitness_final") not in (None, "")]
    finite = [v for v in vals if np.isfinite(v)]
    return float(np.mean(finite)) if finite else float("nan")


def choose_pass(history: Sequence[Mapping[str, float]], how: str) -> int:
    """The pass kept as the result: with ``how == "fitness"``, of the passes tracked on
    narrowly excluded plates (3 and later), the one with the highest ``mean_fitness`` (the
    earlier one on a tie); otherwise, or when there is none, the last pass."""
    narrow = [r for r in history if r["pass"] >= 3 and np.isfinite(r["mean_fitness"])]
    if how != "fitness" or not narrow:
        return int(history[-1]["pass"])
    return int(max(narrow, key=lambda r: (r["mean_fitness"], -r["pass"]))["pass"])


def _load_plates(folder: Path, names: list[str]
                 ) -> tuple[list[np.ndarray], dict[str, float]] | None:
    """The plates :func:`_save_plates` wrote (a resumed run), with each camera's share of
    pixels never seen (``unknown_background`` of ``run.toml``, as when they were rebuilt);
    None unless every file is there (each is written whole, by temp file and rename)."""
    from swarmcap.io.images import read_image

    paths = [(folder / f"{n}.png", folder / f"{n}_unknown.png") for n in names]
    if not all(p.is_file() and u.is_file() for p, u in paths):
        return None
    unknown = {n: float(np.mean(read_image(u, grey=True) > 127))
               for n, (_, u) in zip(names, paths, strict=True)}
    return [read_image(p) for p, _ in paths], unknown


def _save_plates(folder: Path, names: list[str], plates: list[tuple[np.ndarray, np.ndarray]],
                 ) -> None:
    from swarmcap.io.images import write_png

    for n, (plate, known) in zip(names, plates, strict=True):
        write_png(folder / f"{n}.png", plate)
        write_png(folder / f"{n}_unknown.png", (~known).astype(np.uint8) * 255)


def track_without_plate(capture: TrackCapture, run: RunConfig, out_dir: Path, *,
                        record: TomlTable | None = None,
                        initial_pose: np.ndarray | None = None, progress: bool = True,
                        resume: bool = False, force: bool = False,
                        on_frame: OnFrame | None = None,
                        live: LiveSink | None = None) -> TrackResult:
    """Track with passes on rebuilt plates (see the module docstring); ``live`` sees every
    pass's frames, ``on_frame`` the chosen pass's, once it is chosen; ``record``: more tables
    for ``run.toml``; returns the chosen pass's
    :class:`~swarmcap.track.tracking_pass.TrackResult` with ``info["passes"]``."""
    from swarmcap.cues.rebuild import PlateCapture, RebuildConfig, plates_from_poses
    from swarmcap.io.scaled import working_capture

    config = run.tracker
    if (hint := segmenter_hint(capture, run)) is not None:
        from swarmcap.cues import CueWarning

        warnings.warn(CueWarning(hint), stacklevel=2)
    work = working_capture(capture, config.work_scale or "auto")
    if resume:
        check_pass_checkpoints(Path(out_dir), work, config)
    out = _prepare_passes_folder(Path(out_dir), force, resume)
    t0 = time.perf_counter()
    inner = run.with_tracker(replace(config, work_scale=1.0, background_passes=1,
                                     refine_cameras=False,
                                     overlay_every=0, overlay_videos=False))
    names = list(work.rig.names)
    history: list[dict[str, Any]] = []
    prev = None
    result: TrackResult | _Result | None = None
    pose0 = initial_pose
    loaded: list[np.ndarray] | None = None
    plates_of: dict[int, list[np.ndarray] | None] = {}  # the plates each pass was tracked on
    results: dict[int, TrackResult | _Result] = {}
    shape = work.shape
    body_report: dict[str, Any] | None = None
    floor_table: dict[str, Any] | None = None
    refined: dict[str, Any] | None = None
    refined_rig: Rig | None = None
    work_of: dict[int, TrackCapture] = {}  # the working capture (calibration) of each pass
    for k in range(1, config.background_passes + 1):
        pdir = out / "passes" / str(k)
        cap_k = work
        plate_rec: dict[str, Any] = {}  # what the rebuild of this pass's plates found
        if k == REFINE_AFTER + 1 and config.refine_cameras and result is not None:
            # the calibration refined from the silhouettes of the first pass on narrowly
            # excluded plates (the cleanest masks); the passes after it use it
            work, refined, refined_rig = _refine_cameras(capture, work, result, shape, out,
                                                         config.work_scale)
        if k > 1 and result is not None:
            bg_dir = out / "background" / f"pass{k}"
            # pass 1 tracked on the temporal median: a wide exclusion; later passes
            # tracked on rebuilt plates: a narrow one (RebuildConfig.for_poses)
            rebuild = RebuildConfig(floor_z=config.floor_z).for_poses(k > 2)
            kept = _load_plates(bg_dir, names) if resume else None
            if kept is None:
                plates = plates_from_poses(work, result.frames, result.poses, shape, rebuild)
                unknown = {n: float(np.mean(~kn)) for n, (_, kn)
                           in zip(names, plates, strict=True)}
                _save_plates(bg_dir, names, plates)
                loaded = [p for p, _ in plates]
            else:  # resumed: the plates rebuilt before the interrupt, and their record
                loaded, unknown = kept
            plate_rec = {"unknown_background": unknown,
                         "exclusion_m": {"margin": rebuild.margin, "column": rebuild.column}}
            if k == 2 and inner.tracker.estimate_floor and inner.tracker.floor_z == 0.0:
                # the support height, on the first rebuilt plates (the median plate of pass 1
                # swallows a standing foot)
                from swarmcap.io.frames import resolve_range
                from swarmcap.track.support import with_estimated_floor

                span = resolve_range(config.start, config.stop, int(work.n_frames),
                                     f"capture {work.root}")
                inner, floor_table = with_estimated_floor(PlateCapture(work, loaded), inner,
                                                          span.start, span.stop)
            if k == 2 and config.estimate_body and work.info.height_source == "default":
                # the stature the tracker fits best, on the first rebuilt plates
                from swarmcap.body import shape_from_height
                from swarmcap.track.body_size import stature_by_tracking

                height, body_report = stature_by_tracking(
                    PlateCapture(work, loaded), inner, out / "body", progress=progress)
                shape = shape_from_height(height, work.info.mass, work.info.sex)
            cap_k = PlateCapture(work, loaded, shape)
        run_k = inner
        if k == REFINE_AFTER and config.refine_cameras:  # the refinement measures its masks
            run_k = inner.with_tracker(replace(inner.tracker, save_masks=True))
        result = _pass(cap_k, run_k, pdir, pose0, progress, resume,
                       f"pass {k}/{config.background_passes}", live)
        rec: dict[str, Any] = {"pass": k, "background": "temporal median" if k == 1
                               else "rebuilt from the previous pass", **plate_rec,
                               "mean_fitness": mean_fitness(pdir)}
        plates_of[k] = loaded  # None for pass 1 (the temporal median)
        results[k] = result
        work_of[k] = work
        if prev is not None:
            rec["change_mm"] = pose_change_mm(prev, result.poses, shape)
        history.append(rec)
        if prev is not None and rec["change_mm"] < config.background_tol_mm:
            break
        prev = np.array(result.poses)
    if result is None:  # background_passes >= 2 here: the loop ran
        raise RuntimeError("no pass was tracked")
    final = choose_pass(history, config.background_choose)
    result = results[final]
    if refined is not None and refined_rig is not None:
        refined = _write_refined(out, refined, refined_rig, used=final > REFINE_AFTER)
    extra: dict[str, Any] = dict(record or {})
    if body_report is not None:
        from swarmcap.track.body_size import body_estimate_table

        extra["body_estimate"] = body_estimate_table(shape.height, body_report)
    if floor_table is not None:
        extra["floor"] = {**floor_table, "passes": "2 and later (on the rebuilt plates)"}
    extra["background"] = {"passes": history, "final_pass": final,
                           "chosen_by": "highest mean fitness_final of the passes on narrowly "
                           "excluded plates" if config.background_choose == "fitness"
                           else "last pass",
                           "method": "rebuilt from the tracked poses (no clean plate)"}
    if refined is not None:
        extra["cameras_refined"] = refined
    run = run.with_tracker(replace(run.tracker, floor_z=inner.tracker.floor_z))
    return _finish(out, run, result, history, final,
                   PlateCapture(work_of[final], plates_of[final], shape), extra, t0, on_frame)


def _finish(out: Path, run: RunConfig, result: TrackResult | _Result,
            history: Sequence[TomlTable], final: int, chosen: TrackCapture,
            extra: TomlTable, t0: float, on_frame: OnFrame | None) -> TrackResult:
    """The kept pass's files copied to ``out`` (its masks with ``save_masks``), ``run.toml``
    written through ``chosen`` (the kept pass's calibration and body), ``on_frame`` replayed,
    the overlays drawn on ``chosen``'s images."""
    from swarmcap.track.outputs import write_run_toml

    config = run.tracker
    last = out / "passes" / str(final)
    for name in PASS_FILES:
        shutil.copy2(last / name, out / name)
    if config.save_masks and (last / "masks").is_dir():
        if (out / "masks").exists():
            shutil.rmtree(out / "masks")
        shutil.copytree(last / "masks", out / "masks")
    total = time.perf_counter() - t0
    timing = {"total_s": total, "frames": float(len(result.frames)),
              "passes": float(len(history)),
              "s_per_frame": total / max(1, len(result.frames))}
    write_run_toml(out, chosen, run, timing, extra)
    res = TrackResult(list(result.frames), np.asarray(result.poses), [], timing, out,
                      {"passes": list(history)})
    if on_frame is not None:
        for t, pose in zip(res.frames, res.poses, strict=True):
            on_frame(t, pose)
    if config.overlay_every:
        from swarmcap.report.overlay import write_overlays

        write_overlays(chosen, res.frames, res.poses, out / "overlays", config.overlay_every,
                       videos=config.overlay_videos)
    return res


class PassesRunner(Protocol):
    """:func:`track_without_plate` or :func:`track_segmented`."""

    def __call__(self, capture: TrackCapture, run: RunConfig, out_dir: Path, *,
                 record: TomlTable | None = None, initial_pose: np.ndarray | None = None,
                 progress: bool = True, resume: bool = False, force: bool = False,
                 on_frame: OnFrame | None = None,
                 live: LiveSink | None = None) -> TrackResult: ...


def in_passes(capture: TrackCapture, run: RunConfig) -> PassesRunner | None:
    """How footage without a clean plate is tracked in passes: on rebuilt plates
    (:func:`needs_rebuilt_plates`), or the segmenter's pass and one on the refined calibration
    (:func:`needs_segmenter_passes`); None for one pass."""
    if needs_rebuilt_plates(capture, run.tracker, run.cues):
        return track_without_plate
    if needs_segmenter_passes(capture, run):
        return track_segmented
    return None


def needs_segmenter_passes(capture: TrackCapture, run: RunConfig) -> bool:
    """The person segmenter gives the foreground (``fg.method == "segment"``) of footage
    without a clean plate, and the calibration may be refined in a second pass
    (``refine_cameras``, ``background_passes`` >= 2): :func:`track_segmented`."""
    tr = run.tracker
    return (run.cues.fg.method == "segment" and tr.refine_cameras
            and tr.background_passes >= 2 and not has_plate(capture))


def track_segmented(capture: TrackCapture, run: RunConfig, out_dir: Path, *,
                    record: TomlTable | None = None, initial_pose: np.ndarray | None = None,
                    progress: bool = True, resume: bool = False, force: bool = False,
                    on_frame: OnFrame | None = None,
                    live: LiveSink | None = None) -> TrackResult:
    """Footage without a clean plate, segmented by the person segmenter: one pass, and a
    second with the calibration refined from the first pass's masks when that moves a camera.

    Pass 1 (``RUN/passes/1``) is the segmenter's one pass as it would run alone: the floor
    and the stature estimated first, the same seed and automatic initial pose.  Its masks
    and poses give each camera's image shift (:func:`_refine_cameras`, as after pass 3 on
    rebuilt plates); when none is applied pass 1 is the result.  Otherwise pass 2 is tracked
    with the refined calibration on the same masks, the same body and floor, and of the two
    the pass with the higher mean ``fitness_final`` is kept (the foreground is the same, so
    the fitness compares the calibrations); the refined calibration is the run's
    (``RUN/calibration.toml``) only when pass 2 is kept (:func:`_write_refined`).  ``live``
    sees every pass's frames, ``on_frame`` the kept pass's, once it is chosen.
    """
    from swarmcap.body import shape_from_height
    from swarmcap.cues.rebuild import PlateCapture
    from swarmcap.io.frames import resolve_range
    from swarmcap.io.scaled import working_capture
    from swarmcap.track.support import with_estimated_floor

    config = run.tracker
    work = working_capture(capture, config.work_scale or "auto")
    if resume:
        check_pass_checkpoints(Path(out_dir), work, config)
    out = _prepare_passes_folder(Path(out_dir), force, resume)
    t0 = time.perf_counter()
    inner = run.with_tracker(replace(config, work_scale=1.0, background_passes=1,
                                     refine_cameras=False, overlay_every=0,
                                     overlay_videos=False))
    span = resolve_range(config.start, config.stop, int(work.n_frames), f"capture {work.root}")
    extra: dict[str, Any] = dict(record or {})
    inner, floor_table = with_estimated_floor(work, inner, span.start, span.stop)
    if floor_table is not None:
        extra["floor"] = floor_table
    shape = work.shape
    if config.estimate_body and work.info.height_source == "default":
        from swarmcap.track.body_size import body_estimate_table, stature_by_tracking

        height, body_report = stature_by_tracking(work, inner, out / "body", progress=progress)
        shape = shape_from_height(height, work.info.mass, work.info.sex)
        extra["body_estimate"] = body_estimate_table(height, body_report)
    with_masks = inner.with_tracker(replace(inner.tracker, save_masks=True))
    results: dict[int, TrackResult | _Result] = {
        1: _pass(PlateCapture(work, None, shape), with_masks, out / "passes" / "1",
                 initial_pose, progress, resume, "pass 1/2", live)}
    work_of: dict[int, TrackCapture] = {1: work}
    history: list[dict[str, Any]] = [{"pass": 1, "calibration": "as given",
                                      "mean_fitness": mean_fitness(out / "passes" / "1")}]
    work2, refined, refined_rig = _refine_cameras(capture, work, results[1], shape, out,
                                                  config.work_scale, after=1)
    if any(c["applied"] for c in refined["cameras"].values()):
        results[2] = _pass(PlateCapture(work2, None, shape), inner, out / "passes" / "2",
                           initial_pose, progress, resume, "pass 2/2", live)
        work_of[2] = work2
        history.append({"pass": 2, "calibration": "refined",
                        "mean_fitness": mean_fitness(out / "passes" / "2")})
        final = 2 if history[1]["mean_fitness"] > history[0]["mean_fitness"] else 1
        refined = _write_refined(out, refined, refined_rig, used=final == 2, first=2)
    else:  # no camera moved: pass 1 is the result, no second pass, no file
        final = 1
        (out / "calibration.toml").unlink(missing_ok=True)
        refined = {**refined, "used_by_result": False}
    extra["cameras_refined"] = refined
    bg = extra.get("background")
    extra["background"] = {**(bg if isinstance(bg, dict) else {}), "passes": history,
                           "final_pass": final,
                           "chosen_by": "pass 2 (the refined calibration) when its mean "
                           "fitness_final is higher, else pass 1"}
    run = run.with_tracker(replace(run.tracker, floor_z=inner.tracker.floor_z))
    return _finish(out, run, results[final], history, final,
                   PlateCapture(work_of[final], None, shape), extra, t0, on_frame)


def check_pass_checkpoints(out: Path, work: TrackCapture, config: TrackerConfig) -> None:
    """Before a resumed run in passes writes anything: every pass's checkpoint
    (``passes/<k>/``) and the stature search's (``body/<height>/``) readable, with finite
    poses and frames in the run's range (:func:`swarmcap.track.state.check_checkpoints`).

    Raises
    ------
    InputError
        Naming the checkpoint refused.
    """
    from swarmcap.io.frames import resolve_range
    from swarmcap.track.state import check_checkpoints

    n = int(work.n_frames)
    span = resolve_range(config.start, config.stop, n, f"capture {work.root}")
    check_checkpoints(out / "passes", span.start, span.stop,
                      f"the frames {span.start}..{span.stop - 1} of this run of capture "
                      f"{work.root} ({n} frames)")
    check_checkpoints(out / "body", span.start, n, f"capture {work.root} ({n} frames)")


def _prepare_passes_folder(out: Path, force: bool, resume: bool) -> Path:
    """The run folder of a run in passes, prepared (:func:`swarmcap.io.outdir.prepare_folder`);
    ``--resume`` needs the ``passes/`` to continue from."""
    from swarmcap.io.outdir import prepare_folder

    if (resume and out.is_dir() and any(out.iterdir()) and not (out / "passes").is_dir()
            and not (out / "body").is_dir()):  # track_segmented searches the stature first
        raise InputError(f"--resume: {out} has no passes/ to continue from (use --force to "
                         "start again there)")
    prepare_folder(out, force=force, resume=resume, kind="run folder")
    return out


def _pass(capture: TrackCapture, run: RunConfig, pdir: Path, initial_pose: np.ndarray | None,
          progress: bool, resume: bool, label: str, live: LiveSink | None,
          ) -> TrackResult | _Result:
    """One pass in ``pdir``: tracked (continued from its checkpoint with ``resume``), or, when
    resuming a pass that finished, its frames and poses read back."""
    from swarmcap.track.tracking_pass import track_pass

    if resume and (pdir / "run.toml").is_file():
        from swarmcap.io.poses import read_poses_csv

        frames, poses, _, _ = read_poses_csv(pdir / "poses.csv")
        return _Result([int(f) for f in frames], poses)
    return track_pass(capture, run, pdir, initial_pose=initial_pose, progress=progress,
                      resume=resume and (pdir / "checkpoint.npz").exists(),
                      force=pdir.exists() and not resume, label=label, live=live)


def _refine_cameras(capture: TrackCapture, work: TrackCapture, result: TrackResult | _Result,
                    shape: BodyShape, out: Path, work_scale: float, after: int = REFINE_AFTER,
                    ) -> tuple[Any, dict[str, Any], Rig]:
    """The working capture seen through the calibration refined from the masks of pass
    ``after`` (:mod:`swarmcap.track.camera_refine`), the ``[cameras_refined]`` record and the
    refined rig (footage resolution; :func:`_write_refined` writes it)."""
    from swarmcap.io.images import frame_name, read_image
    from swarmcap.io.scaled import working_capture
    from swarmcap.track.camera_refine import RigCapture, measure_shifts, shifted_rig

    masks = out / "passes" / str(after) / "masks"
    names = list(work.rig.names)

    def mask_of(c: int, frame: int) -> np.ndarray | None:
        f = masks / names[c] / frame_name(frame)
        return read_image(f, grey=True) > 127 if f.is_file() else None

    scale = float(getattr(work, "scale", 1.0))
    shifts = measure_shifts(work.rig, shape, result.frames, np.asarray(result.poses), mask_of,
                            scale)
    rig = shifted_rig(capture.rig, shifts)
    refined = working_capture(RigCapture(capture, rig), work_scale or "auto")
    record: dict[str, Any] = {
        "method": "principal point moved by the median shift that lays the tracked body on "
                  f"the foreground (the masks of pass {after}, every 5th frame)",
        "after_pass": after,
        "cameras": {s.name: s.to_dict() for s in shifts}}
    return refined, record, rig


def _write_refined(out: Path, record: TomlTable, rig: Rig, *, used: bool,
                   first: int = REFINE_AFTER + 1) -> dict[str, Any]:
    """Write the refined calibration where it belongs; ``record`` with where (``file``) and
    whether the kept pass was tracked with it (``used_by_result``).

    When it was (pass ``first``, the first tracked with it, or a later one is kept), it is
    the run's calibration, ``RUN/calibration.toml``, which ``swarmcap evaluate`` and
    ``report`` then use.  When the kept pass was tracked before the refinement, the run's
    calibration is the one given: the refined one is kept beside the pass that used it
    (``passes/<first>/calibration.toml``) and ``RUN/calibration.toml`` is absent.
    """
    from swarmcap.io.calibration import write_toml

    if used:
        where = "calibration.toml"
    else:
        where = f"passes/{first}/calibration.toml"
        (out / "calibration.toml").unlink(missing_ok=True)
    write_toml(rig, out / where)
    return {**record, "file": where, "used_by_result": used}


class _Result:
    """Frames and poses of a finished pass read back from its folder."""

    def __init__(self, frames: list[int], poses: np.ndarray) -> None:
        self.frames = frames
        self.poses = poses
