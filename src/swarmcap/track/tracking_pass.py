"""One tracking pass: cues → optimiser → pose for every frame, with checkpoints and outputs.

For every frame t, :func:`run_pass`

1. predicts the pose (x̂_{t−1} plus the pelvis's linear motion) and extracts the cues with that
   prediction as prior (the cue extractor uses it for the leg split and the foreground prior);
   the images were read ahead by a :class:`~swarmcap.track.prefetch.FramePrefetcher`;
2. hands the cues to the fitness engine (row bitsets packed once per frame);
3. runs one frame of the optimiser (:class:`swarmcap.optim.frame.FrameOptimizer`, chosen by
   :func:`~swarmcap.optim.frame.make_optimizer`) with the run's one ``numpy.random.Generator``,
   then the lost-person and limb checks (:mod:`swarmcap.track.lost`);
4. records the pose and its ``fitness.csv`` row in the :class:`~swarmcap.track.state.RunState`,
   which every ``checkpoint_every`` frames writes the checkpoint, and hands the frame to the
   :class:`~swarmcap.track.outputs.RunWriter` (masks, overlays).

The same seed, capture and settings give identical poses for any number of threads: the
fitness of each particle is computed independently of the others.  :func:`swarmcap.track.track`
(:mod:`swarmcap.track.loop`) decides between one pass and passes on rebuilt plates.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from swarmcap import interrupts
from swarmcap.body import LOWER, N_DOF, UPPER
from swarmcap.errors import Interrupted
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.outdir import heartbeat
from swarmcap.io.runfiles import TomlTable
from swarmcap.optim import predict_pelvis
from swarmcap.optim.frame import FrameOptimizer, FrameResult, make_optimizer
from swarmcap.track.config import RunConfig
from swarmcap.track.outputs import RunWriter
from swarmcap.track.prefetch import FramePrefetcher, Images
from swarmcap.track.protocols import TrackCapture
from swarmcap.track.state import CHECKPOINT, RunState, check_checkpoints, fingerprint

if TYPE_CHECKING:  # imported where used: `import swarmcap.track` stays free of OpenCV
    from swarmcap.body import BodyShape
    from swarmcap.camera import Rig
    from swarmcap.cues import CueExtractor
    from swarmcap.fitness import FitnessEngine
    from swarmcap.fitness.config import FrameCuesLike

FloatArray = NDArray[np.float64]
OnFrame = Callable[[int, FloatArray], None]


class LiveSink(Protocol):
    """Receives every tracked frame with its images (e.g.
    :class:`swarmcap.report.live.LiveView`); must return quickly and keep the arrays as they
    are."""

    def update(self, t: int, images: Images, pose: FloatArray, rig: Rig,
               shape: BodyShape) -> None: ...

__all__ = ["PassSetup", "TrackResult", "open_pass", "run_pass", "track_pass"]


@dataclass
class TrackResult:
    """What a run produced (also written to the run folder)."""

    frames: list[int]
    poses: FloatArray  # (T, 26)
    fitness_rows: list[dict[str, float]]
    timing: dict[str, float]
    out_dir: Path
    info: dict[str, object] = field(default_factory=dict)


class Objective:
    """The fitness engine as the optimisers' ``objective(poses, mode)``, counting calls.

    ``coarse`` (optional) is the same fitness on a rig binned 2 × 2, the optimisers' coarse
    level (``GLPSOConfig.coarse_fraction``); :meth:`set_frame` gives both their frame."""

    def __init__(self, engine: FitnessEngine, coarse: FitnessEngine | None = None) -> None:
        self.engine = engine
        self.coarse = Objective(coarse) if coarse is not None else None
        self.evaluations = 0
        self.seconds = 0.0

    def set_frame(self, cues: FrameCuesLike) -> None:
        """The frame's cues to the engine, binned 2 × 2 to the coarse one
        (:func:`swarmcap.fitness.pyramid.half_cues`)."""
        self.engine.set_frame(cues)
        if self.coarse is not None:
            from swarmcap.fitness.pyramid import half_cues

            self.coarse.engine.set_frame(half_cues(cues))

    def __call__(self, poses: FloatArray, mode: str) -> FloatArray:
        t0 = time.perf_counter()
        f = self.engine.evaluate(poses, mode)
        self.seconds += time.perf_counter() - t0
        self.evaluations += int(poses.shape[0])
        return np.asarray(f, dtype=np.float64)


@dataclass
class PassSetup:
    """A pass ready to run: the working capture, its frame range, the run folder prepared and
    the run's state (new or from the checkpoint)."""

    capture: TrackCapture
    run: RunConfig
    out: Path
    start: int
    stop: int
    initial_pose: FloatArray | None
    state: RunState
    t_start: float


def open_pass(capture: TrackCapture, run: RunConfig, out: Path, *,
              initial_pose: FloatArray | None = None, resume: bool = False,
              force: bool = False, plates: Sequence[NDArray[np.uint8]] | None = None,
              ) -> PassSetup:
    """Check everything that can be checked before work, then prepare the run folder.

    The capture at the working resolution (with ``plates`` as its clean plates), the frame
    range, the initial pose, the checkpoint (with ``resume``; refused when made with other
    settings), then the folder (refused when not empty, unless ``force`` or resuming).
    """
    from swarmcap.io.frames import resolve_range
    from swarmcap.io.outdir import prepare_folder
    from swarmcap.io.scaled import working_capture

    t_start = time.perf_counter()
    capture = working_capture(capture, run.tracker.work_scale or "auto")
    if plates is not None:  # clean plates from elsewhere (another trial's run), per camera
        from swarmcap.cues.rebuild import PlateCapture

        capture = PlateCapture(capture, plates)
    span = resolve_range(run.tracker.start, run.tracker.stop, int(capture.n_frames),
                         f"capture {capture.root}")
    if initial_pose is None:
        initial_pose = capture.initial_pose  # read (and checked) before anything is written
    state = RunState.open(out, fingerprint(capture.root, run, initial_pose), run.tracker.seed,
                          resume)
    state.check_frames(span.start, span.stop, f"the frames {span.start}..{span.stop - 1} of "
                       f"this run of capture {capture.root} ({capture.n_frames} frames)")
    if resume:  # the stature search's runs, which are continued before this one
        check_checkpoints(out / "body", span.start, int(capture.n_frames),
                          f"capture {capture.root} ({capture.n_frames} frames)")
    prepare_folder(out, force=force, resume=state.from_checkpoint,
                   kind="run folder")
    if not state.from_checkpoint:  # resumable from here on: a checkpoint of no frame yet
        state.save()  # (the stature search and the floor come first, the setup, a kill -9)
    elif state.resumed and run.cues.fg.method in ("mog2", "knn"):
        import warnings

        from swarmcap.cues import CueWarning

        warnings.warn(CueWarning(
            f"--resume with the {run.cues.fg.method} baseline: OpenCV keeps its background "
            "model inside and cannot save it, so it starts again from the frames after the "
            "checkpoint and the resumed frames may differ from an uninterrupted run's (the "
            "plate, median and segmenter methods resume exactly)"), stacklevel=2)
    return PassSetup(capture, run, out, span.start, span.stop, initial_pose, state, t_start)


def track_pass(capture: TrackCapture, run: RunConfig, out: Path, *,
               initial_pose: FloatArray | None = None, progress: bool = True,
               resume: bool = False, force: bool = False, on_frame: OnFrame | None = None,
               label: str = "", live: LiveSink | None = None) -> TrackResult:
    """One pass on the capture as it is (:func:`open_pass`, then :func:`run_pass`)."""
    setup = open_pass(capture, run, Path(out), initial_pose=initial_pose, resume=resume,
                      force=force)
    return run_pass(setup, progress=progress, on_frame=on_frame, label=label, live=live)


@dataclass
class _Frame:
    """The working parts of a pass, shared by its frames."""

    setup: PassSetup
    extractor: CueExtractor
    objective: Objective
    optimizer: FrameOptimizer
    writer: RunWriter
    x0: FloatArray
    rows_info: dict[str, float]


def run_pass(setup: PassSetup, *, progress: bool = True, on_frame: OnFrame | None = None,
             label: str = "", record: TomlTable | None = None,
             live: LiveSink | None = None) -> TrackResult:
    """Track the frames of a prepared pass; write the run folder (``run.toml`` last).

    Raises
    ------
    swarmcap.errors.Interrupted
        On Ctrl-C or SIGTERM, after saving the checkpoint; the message names the frame and
        says to continue with ``--resume``.
    """
    from swarmcap.progress import progress_bar

    s, tr, state = setup, setup.run.tracker, setup.state
    first = state.frames[-1] + 1 if state.resumed else s.start
    work: _Frame | None = None

    done = 0
    try:
        work, t_cue_setup, t_init = _prepare(setup)
        loop_t0 = time.perf_counter()
        with (FramePrefetcher(lambda t: work.extractor.read_images(s.capture, t), first,
                              s.stop) as reader,
              progress_bar("track", disable=not progress) as bar):
            task = bar.add_task(f"{tr.label()} {label}".strip(), total=s.stop - s.start,
                                completed=first - s.start)
            for t in range(first, s.stop):
                interrupts.check()  # one swallowed in a numba compilation acts here
                images = _one_frame(work, t, reader)
                heartbeat(s.out)  # alive: files written until now are this run's
                if live is not None:
                    live.update(t, images, state.poses[-1], s.capture.rig, s.capture.shape)
                if on_frame is not None:
                    on_frame(t, state.poses[-1])
                done += 1
                if len(state.poses) % tr.checkpoint_every == 0:
                    state.save()
                bar.update(task, advance=1)
    except KeyboardInterrupt:
        interrupts.clear()
        # the state as of the end of the last finished frame (RunState.save), not the
        # generator and optimiser as the interrupt found them in the unfinished one
        state.save()
        kept = state.saved_frames
        saved = f"frames {kept[0]}..{kept[-1]} saved" if kept else "no frame finished"
        raise Interrupted(f"at frame {kept[-1] + 1 if kept else first} ("
                          f"{saved} in {s.out / CHECKPOINT}); continue with --resume") from None
    finally:
        if work is not None:
            work.extractor.close()
    state.save()
    return _finish(work, done, time.perf_counter() - loop_t0,
                   {"cue_setup_s": t_cue_setup, "auto_init_s": t_init}, record)


def _prepare(setup: PassSetup) -> tuple[_Frame, float, float]:
    """Cue extractor, fitness engine, optimiser; the initial pose (found automatically when
    none is given) or the resumed state; the skin model when learned."""
    import numba

    from swarmcap.cues import CueExtractor

    s, tr, state = setup, setup.run.tracker, setup.state
    capture = s.capture
    t0 = time.perf_counter()
    extractor = CueExtractor.from_capture(capture, s.run.cues, cache_dir=s.out / "cache")
    # cameras in parallel (OpenCV and numba release the GIL; results do not depend on it)
    extractor.threads = max(1, int(tr.threads or numba.get_num_threads()))
    t_cue_setup = time.perf_counter() - t0
    objective = make_objective(setup)
    optimizer = make_optimizer(s.run.optimiser(), tr.sigma.vector(float(capture.info.fps)))
    rows_info: dict[str, float] = {}
    t_init = 0.0
    pose = None if state.resumed else s.initial_pose
    auto = not state.resumed and pose is None
    if auto:
        from swarmcap.track.init import initial_pose_from_capture

        t0 = time.perf_counter()
        pose, init_info = initial_pose_from_capture(capture, extractor, objective.engine,
                                                    objective, s.start, s.stop, state.rng)
        t_init = time.perf_counter() - t0
        rows_info["auto_init_fitness"] = float(init_info["fitness"])
        if "arms" in init_info:  # the arms found anywhere replaced those at the side
            rows_info["auto_init_arms_moved"] = float(init_info["arms"]["adopted"])
    if tr.learn_skin and (state.resumed or auto):  # the subject's own skin colour
        objective = _skin_setup(setup, extractor, objective, pose, rows_info)
    x0 = np.zeros(N_DOF) if pose is None else np.clip(
        np.asarray(pose, np.float64).reshape(N_DOF), LOWER, UPPER)
    if state.resumed:
        optimizer.restore(state.carried)
    else:
        optimizer.begin(x0, state.rng)
    writer = RunWriter(s.out, capture, tr, s.start)
    work = _Frame(setup, extractor, objective, optimizer, writer, x0, rows_info)
    return work, t_cue_setup, t_init


def _one_frame(w: _Frame, t: int, reader: FramePrefetcher) -> Images:
    """Cues, optimiser, checks and outputs of frame ``t``, recorded in the run's state;
    returns the frame's images."""
    s, tr, state, objective = w.setup, w.setup.run.tracker, w.setup.state, w.objective
    rig = s.capture.rig
    ft0 = time.perf_counter()
    prev, prev2 = state.previous(w.x0)
    predicted = predict_pelvis(prev, prev2)
    images: Images = reader.get(t)
    cues = w.extractor(t, images, predicted)
    objective.set_frame(cues)
    ft_cues = time.perf_counter() - ft0
    e0, s0 = objective.evaluations, objective.seconds
    coarse = objective.coarse
    ce0, cs0 = (coarse.evaluations, coarse.seconds) if coarse is not None else (0, 0.0)
    if t > s.start or tr.init_refine:
        res = w.optimizer.step(objective, prev, prev2, state.rng)
    else:  # the given initial pose as it is
        res = FrameResult(prev.copy(), {"final": float(objective(prev[None], "full")[0])})
    row: dict[str, float] = {"frame": float(t)}
    row.update({f"fitness_{k}": float(v) for k, v in res.fitness.items()})
    est = _checked(w, t, res.pose, row, cues)
    from swarmcap.track.lost import silhouette_agreement

    for name, iou in zip(rig.names, silhouette_agreement(rig, s.capture.shape, cues, est),
                         strict=True):
        row[f"iou_{name}"] = iou
    row["evaluations"] = float(objective.evaluations - e0)
    row["fitness_s"] = objective.seconds - s0
    if coarse is not None:  # the coarse level's evaluations (and their time, in fitness_s)
        row["coarse_evaluations"] = float(coarse.evaluations - ce0)
        row["fitness_s"] += coarse.seconds - cs0
    row["cues_s"] = ft_cues
    row["frame_s"] = time.perf_counter() - ft0
    row["valid"] = float(res.valid)
    if t == s.start:
        row.update(w.rows_info)
    pose = np.array(est, np.float64)
    w.writer.frame(t, images, cues, pose)  # the frame's files first: a frame recorded is done
    state.add(t, pose, row, w.optimizer.carried())
    return images


def _checked(w: _Frame, t: int, est: FloatArray, row: dict[str, float],
             cues: FrameCuesLike) -> FloatArray:
    """The estimate after the lost-person check (and, for GLPSO, the limb search)."""
    s, tr = w.setup, w.setup.run.tracker
    if not tr.recover_lost or t <= s.start:
        return est
    from swarmcap.track.lost import check_and_recover, recover_limbs

    cap, rng = s.capture, s.state.rng
    est, lost = check_and_recover(est, row["fitness_final"],
                                  [r["fitness_final"] for r in s.state.rows], cap.rig,
                                  cap.shape, cues, w.objective, rng, floor_z=tr.floor_z)
    row.update(lost)
    if not lost["recovered"] and tr.method == "glpso":
        est, f_new, fixed = recover_limbs(est, row["fitness_final"], cap.rig, cap.shape, cues,
                                          w.objective, rng)
        row["limbs_recovered"] = float(len(fixed))
        if fixed:
            row["fitness_final"] = f_new
    return est


def _finish(w: _Frame, done: int, loop_s: float, setup_times: dict[str, float],
            record: TomlTable | None) -> TrackResult:
    """Timing, then the run's files (``run.toml`` last)."""
    s, state = w.setup, w.setup.state
    P = np.array(state.poses, np.float64).reshape(-1, N_DOF)
    here = state.rows[-done:] if done else []
    timing = {
        "frames": float(len(state.frames)),
        "total_s": time.perf_counter() - s.t_start,
        **setup_times,
        "s_per_frame": loop_s / max(done, 1),
        "fitness_s_per_frame": float(np.mean([r["fitness_s"] for r in here])) if done else 0.0,
        "cues_s_per_frame": float(np.mean([r["cues_s"] for r in here])) if done else 0.0,
    }
    try:
        w.writer.finish(state.frames, P, state.rows, s.run, timing, record)
    except KeyboardInterrupt:
        raise Interrupted(f"after the last frame ({state.frames[-1]}), while writing the run "
                          "files; continue with --resume to write them") from None
    return TrackResult(state.frames, P, state.rows, timing, s.out,
                       {"budgets": s.run.tracker.budgets()})


def _skin_setup(setup: PassSetup, extractor: CueExtractor, objective: Objective,
                pose: FloatArray | None, rows_info: dict[str, float]) -> Objective:
    """Learn the skin colour at the initial pose (or load it on resume) and count the
    segments that are bare skin there; returns the objective (a new one when the fitness's
    skin segments changed; ``setup.run`` then holds the new fitness config)."""
    learned = _learn_skin(extractor, setup, pose)
    if pose is not None:
        rows_info["skin_learned"] = float(learned)
    bare = _bare_skin(extractor, setup, pose)
    if pose is not None:
        rows_info["bare_segments"] = float(len(bare))
    if not bare:
        return objective
    # with a bare torso, a forearm laid on the chest explains no skin the torso does not
    # already explain, so the forearms must find the arms' own skin
    fc = setup.run.fitness
    fc = replace(fc, skin_segments=tuple(dict.fromkeys((*fc.skin_segments, *bare))))
    setup.run = replace(setup.run, fitness=fc)
    extractor.skin_region_segments = (*extractor.skin_region_segments,
                                      *(b for b in bare if b == "torso"))
    return make_objective(setup)


def make_objective(setup: PassSetup) -> Objective:
    """The pass's :class:`Objective` (its fitness config ``setup.run.fitness``), with a coarse
    level on the rig binned 2 × 2 when GLPSO/PSO score their first iterations there
    (``tracker.glpso.coarse_fraction`` > 0)."""
    from swarmcap.fitness import FitnessEngine

    cap, tr, fc = setup.capture, setup.run.tracker, setup.run.fitness
    coarse = None
    if tr.glpso.coarse_fraction > 0 and tr.method in ("glpso", "pso"):
        coarse = FitnessEngine(cap.rig.binned(2), cap.shape, fc, threads=tr.threads)
    return Objective(FitnessEngine(cap.rig, cap.shape, fc, threads=tr.threads), coarse)


def _bare_skin(extractor: CueExtractor, setup: PassSetup,
               pose: FloatArray | None) -> tuple[str, ...]:
    """Segments that are bare skin at the initial pose (a bare torso, bare upper arms), kept in
    ``out/cache`` for a resumed run (``pose`` None reads them back)."""
    from swarmcap.cues.extractor import bare_segments

    path = setup.out / "cache" / "bare_segments.json"
    if pose is None:
        return tuple(json.loads(path.read_text())) if path.is_file() else ()
    bare = bare_segments(extractor, setup.capture, pose, setup.start)
    atomic_write_bytes(path, json.dumps(list(bare)).encode())
    return tuple(bare)


def _learn_skin(extractor: CueExtractor, setup: PassSetup, pose: FloatArray | None) -> bool:
    """Learn the skin model at ``pose`` in the first frame and keep it in ``out/cache`` (a
    resumed run loads it: ``pose`` None); True when a model was learned or loaded."""
    from swarmcap.cues.extractor import learn_skin_from_capture
    from swarmcap.cues.skin import SkinModel

    path = setup.out / "cache" / "skin_at_initial_pose.npy"
    cfg = setup.run.cues
    skin = None
    if pose is None:
        if path.exists():
            skin = SkinModel.load(path)
    else:
        skin = learn_skin_from_capture(extractor, setup.capture, cfg, pose=pose,
                                       frame=setup.start)
        if skin is not None:
            skin.save(path)
    if skin is None:
        return False
    extractor.skin = skin
    extractor.skin.threshold = cfg.skin_threshold
    return True
