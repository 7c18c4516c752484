"""The frame loop: cues → optimiser (GLPSO | PSO | APF) → pose, with checkpoints and outputs.

For every frame t the loop

1. predicts the pose (x̂_{t−1} plus the pelvis's linear motion) and extracts the cues with that
   prediction as prior (the cue extractor uses it for the leg split and the foreground prior);
2. hands the cues to the fitness engine (row bitsets packed once per frame);
3. runs one frame of the chosen optimiser (:func:`swarmcap.optim.glpso_frame`,
   :func:`~swarmcap.optim.pso_frame` or :func:`~swarmcap.optim.apf_frame`) with the run's one
   ``numpy.random.Generator``;
4. records the pose, per-stage fitness and timing, and every ``checkpoint_every`` frames writes a
   checkpoint (poses so far, fitness rows, the generator's state, the APF particle set) by
   temp-file-and-rename, so Ctrl-C or a kill leaves a consistent state and ``resume=True``
   continues to the bit-identical result.

The same seed, capture and settings give identical poses for any number of threads: the
fitness of each particle is computed independently of the others.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from numpy.typing import NDArray

from swarmcap import __version__
from swarmcap.body import LOWER, N_DOF, UPPER
from swarmcap.errors import InputError, Interrupted
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.poses import write_poses_csv
from swarmcap.optim import (
    APFState,
    apf_frame,
    apf_initial_state,
    apf_particles_for_budget,
    glpso_frame,
    predict_pelvis,
    pso_frame,
)
from swarmcap.track.config import TrackerConfig
from swarmcap.track.outputs import write_fitness_csv, write_marker_files

FloatArray = NDArray[np.float64]
CHECKPOINT = "checkpoint.npz"


@dataclass
class TrackResult:
    """What a run produced (also written to the run folder)."""

    frames: list[int]
    poses: FloatArray  # (T, 26)
    fitness_rows: list[dict[str, float]]
    timing: dict[str, float]
    out_dir: Path
    info: dict[str, Any] = field(default_factory=dict)


def _rng_state_json(rng: np.random.Generator) -> str:
    return json.dumps(rng.bit_generator.state)


def _rng_from_json(text: str) -> np.random.Generator:
    state = json.loads(text)
    bg = getattr(np.random, state["bit_generator"])()
    bg.state = state
    return np.random.Generator(bg)


def _save_checkpoint(out: Path, frames: list[int], poses: list[FloatArray],
                     rows: list[dict[str, float]], rng: np.random.Generator,
                     apf: APFState | None, fingerprint: str) -> None:
    import io

    buf = io.BytesIO()
    np.savez(buf, frames=np.array(frames, np.int64),
             poses=np.array(poses, np.float64).reshape(-1, N_DOF),
             rows=np.array(json.dumps(rows)), rng=np.array(_rng_state_json(rng)),
             apf_particles=apf.particles if apf is not None else np.zeros((0, N_DOF)),
             apf_weights=apf.weights if apf is not None else np.zeros(0),
             fingerprint=np.array(fingerprint))
    atomic_write_bytes(out / CHECKPOINT, buf.getvalue())


def _config_dict(cfg: Any) -> dict[str, Any]:
    if cfg is None:
        return {}
    import dataclasses

    return json.loads(json.dumps(dataclasses.asdict(cfg), default=str))


def _fingerprint(capture: Any, cfg: TrackerConfig, cue_config: Any = None,
                 fitness_config: Any = None, initial_pose: FloatArray | None = None) -> str:
    """JSON of everything a run's poses depend on (threads and output settings left out)."""
    return json.dumps({"capture": str(Path(capture.root).resolve()),
                       "tracker": cfg.result_dict(), "cues": _config_dict(cue_config),
                       "fitness": _config_dict(fitness_config),
                       "initial_pose": None if initial_pose is None
                       else [float(v) for v in np.asarray(initial_pose).ravel()]},
                      sort_keys=True, default=str)


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def fingerprint_differences(old: str, new: str) -> list[str]:
    """``["tracker.seed: 0 → 1", ...]``: the settings in which two fingerprints differ."""
    try:
        a, b = _flatten(json.loads(old)), _flatten(json.loads(new))
    except (ValueError, TypeError):
        return ["(the checkpoint's settings cannot be read)"]
    diffs = []
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            diffs.append(f"{k}: {a.get(k, '(not set)')!r} → {b.get(k, '(not set)')!r}")
    return diffs


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Read ``checkpoint.npz`` → frames, poses, rows, rng, apf state, fingerprint.

    Raises
    ------
    InputError
        When the file is not a checkpoint this version can read (naming it).
    """
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as ck:
            frames = [int(f) for f in ck["frames"]]
            poses = [np.asarray(p, np.float64).copy() for p in ck["poses"]]
            rows = json.loads(str(ck["rows"]))
            rng = _rng_from_json(str(ck["rng"]))
            apf_p = np.asarray(ck["apf_particles"], np.float64).copy()
            apf_w = np.asarray(ck["apf_weights"], np.float64).copy()
            fingerprint = str(ck["fingerprint"])
    except (OSError, ValueError, KeyError, TypeError, EOFError, AttributeError,
            zipfile.BadZipFile) as exc:
        raise InputError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc}); "
                         "run without --resume (and with --force) to start again") from None
    if (len(frames) != len(poses) or len(rows) != len(frames)
            or any(p.shape != (N_DOF,) for p in poses)
            or any(b - a != 1 for a, b in zip(frames, frames[1:], strict=False))):
        raise InputError(f"{path}: inconsistent checkpoint ({len(frames)} frames, "
                         f"{len(poses)} poses, {len(rows)} rows)")
    return {"frames": frames, "poses": poses, "rows": rows, "rng": rng,
            "apf": APFState(apf_p, apf_w) if apf_p.shape[0] else None,
            "fingerprint": fingerprint}


RUN_FOLDER_MARKERS = ("run.toml", CHECKPOINT, "poses.csv", "fitness.csv")
"""Files of which one marks a folder as a swarmcap run folder (``--force`` clears only those)."""


class _Objective:
    """Adapter: the fitness engine as the optimisers' ``objective(poses, mode)``, counting calls."""

    def __init__(self, engine: Any) -> None:
        self.engine = engine
        self.evaluations = 0
        self.seconds = 0.0

    def __call__(self, poses: FloatArray, mode: str) -> FloatArray:
        t0 = time.perf_counter()
        f = self.engine.evaluate(poses, mode)
        self.seconds += time.perf_counter() - t0
        self.evaluations += int(poses.shape[0])
        return np.asarray(f, dtype=np.float64)


def track(capture: Any, config: TrackerConfig, out_dir: Path, **kwargs: Any) -> TrackResult:
    """Track a capture; write the run folder (see :func:`_track`); numba's thread count is
    ``config.threads`` while it runs and restored after."""
    from swarmcap.track.threads import numba_threads

    with numba_threads(config.threads):
        return _track(capture, config, out_dir, **kwargs)


def _track(capture: Any, config: TrackerConfig, out_dir: Path, *,
          initial_pose: FloatArray | None = None, progress: bool = True,
          resume: bool = False, force: bool = False, cue_config: Any = None,
          fitness_config: Any = None,
          on_frame: Callable[[int, FloatArray], None] | None = None,
          label: str = "", plates: Any = None,
          record: dict[str, Any] | None = None) -> TrackResult:
    """Track a capture; write the run folder.

    Parameters
    ----------
    capture : swarmcap.io.capture.Capture
    config : TrackerConfig
    out_dir : Path
        The run folder (created).
    initial_pose : ndarray (26,), optional
        Pose at the first frame; default the capture's ``initial_pose.toml``, else found
        automatically (:func:`swarmcap.track.init.find_initial_pose`).
    progress : bool
        Show a rich progress bar.
    resume : bool
        Continue from ``out_dir/checkpoint.npz`` (must have been made with the same capture and
        settings; the thread count may differ).
    force : bool
        Clear an existing, non-empty run folder first (without ``force`` or ``resume`` a
        non-empty ``out_dir`` is refused).
    plates : sequence of ndarray, optional
        Clean plates per camera (e.g. :func:`swarmcap.cues.rebuild.plates_from_other_run`),
        at the working resolution; given plates mean one pass.
    record : dict, optional
        Extra tables for ``run.toml`` (e.g. where the plates came from).
    label : str
        Progress-bar label of an inner pass (:mod:`swarmcap.track.passes`).

    Returns
    -------
    TrackResult

    Raises
    ------
    InputError
        Bad settings or input, a refused output folder or checkpoint (nothing written then).
    swarmcap.errors.Interrupted
        On Ctrl-C or SIGTERM during the frame loop, after saving the checkpoint; the message
        names the frame and says to continue with ``--resume``.
    """
    import numba

    from swarmcap.cues import CueConfig, CueExtractor
    from swarmcap.fitness import FitnessConfig, FitnessEngine
    from swarmcap.io.frames import resolve_range
    from swarmcap.io.outdir import prepare_folder
    from swarmcap.io.scaled import working_capture
    from swarmcap.report.overlay import overlay_views

    if config.floor_z != 0.0:  # the floor the subject stands on: fitness prior, shadow check
        from dataclasses import replace as _replace

        from swarmcap.cues import CueConfig as _CC
        from swarmcap.fitness import FitnessConfig as _FC

        fc = fitness_config or _FC()
        cc = cue_config or _CC()
        fitness_config = _replace(fc, floor_z=config.floor_z)
        cue_config = _replace(cc, fg=_replace(cc.fg, floor_z=config.floor_z))
    if not label and plates is None:  # footage without a clean plate is tracked in passes
        from swarmcap.track.passes import needs_rebuilt_plates, track_without_plate

        if needs_rebuilt_plates(capture, config, cue_config):
            return track_without_plate(  # type: ignore[no-any-return]
                capture, config, out_dir, initial_pose=initial_pose, progress=progress,
                resume=resume, force=force, cue_config=cue_config,
                fitness_config=fitness_config, on_frame=on_frame)
    out = Path(out_dir)
    t_start = time.perf_counter()
    capture = working_capture(capture, config.work_scale or "auto")
    if plates is not None:  # clean plates from elsewhere (another trial's run), per camera
        from swarmcap.cues.rebuild import PlateCapture

        capture = PlateCapture(capture, plates)
    n_total = int(capture.n_frames)
    span = resolve_range(config.start, config.stop, n_total, f"capture {capture.root}")
    start, stop = span.start, span.stop
    if initial_pose is None:
        initial_pose = capture.initial_pose  # read (and checked) before anything is written
    fingerprint = _fingerprint(capture, config, cue_config, fitness_config, initial_pose)
    ck: dict[str, Any] | None = None
    if resume and (out / CHECKPOINT).exists():
        ck = load_checkpoint(out / CHECKPOINT)
        if ck["fingerprint"] != fingerprint:
            diffs = fingerprint_differences(ck["fingerprint"], fingerprint)
            raise InputError(f"{out / CHECKPOINT}: made with other settings ("
                             + "; ".join(diffs[:4]) + (" …" if len(diffs) > 4 else "")
                             + "); resume with the same settings, or start again with --force")
    elif resume and out.is_dir() and any(out.iterdir()):
        raise InputError(f"--resume: {out} has no {CHECKPOINT} to continue from (use --force "
                         "to start again there)")
    prepare_folder(out, force=force, resume=ck is not None, ours=RUN_FOLDER_MARKERS,
                   kind="run folder")
    if (not label and config.estimate_body and config.stop != config.start
            and getattr(capture.info, "height_source", "") == "default"):
        # a subject of unknown stature, one pass (the plates are given): search the body first
        from dataclasses import replace as _rep

        from swarmcap.body import shape_from_height
        from swarmcap.cues.rebuild import PlateCapture
        from swarmcap.track.body_size import stature_by_tracking

        height, body_rep = stature_by_tracking(
            capture, _rep(config, work_scale=1.0), out / "body", cue_config=cue_config,
            fitness_config=fitness_config, progress=progress)
        capture = PlateCapture(capture, None, shape_from_height(height, capture.info.mass,
                                                                capture.info.sex))
        record = {**(record or {}), "body_estimate": {
            "method": "stature re-tracked over the first frames, best mean fitness (de Leva "
                      "proportions)", "height_m": float(height), **body_rep}}
    fps = float(capture.info.fps)
    shape = capture.shape
    rig = capture.rig
    sigma = config.sigma.vector(fps)

    t0 = time.perf_counter()
    extractor = CueExtractor.from_capture(capture, cue_config or CueConfig(),
                                          cache_dir=out / "cache")
    # cameras in parallel (OpenCV and numba release the GIL; results do not depend on it)
    extractor.threads = max(1, int(config.threads or numba.get_num_threads()))
    t_cue_setup = time.perf_counter() - t0
    engine = FitnessEngine(rig, shape, fitness_config or FitnessConfig(), threads=config.threads)
    objective = _Objective(engine)

    frames: list[int] = []
    poses: list[FloatArray] = []
    rows: list[dict[str, float]] = []
    rng = np.random.default_rng(config.seed)
    apf: APFState | None = None
    if ck is not None:
        frames, poses, rows, rng, apf = (ck["frames"], ck["poses"], ck["rows"], ck["rng"],
                                         ck["apf"])

    t_init = 0.0
    if not poses:
        if initial_pose is None:
            from swarmcap.track.init import initial_pose_from_capture

            t0 = time.perf_counter()
            initial_pose, init_info = initial_pose_from_capture(capture, extractor, engine,
                                                                objective, start, stop, rng)
            t_init = time.perf_counter() - t0
            rows_info = {"auto_init_fitness": float(init_info["fitness"])}
            if capture.initial_pose is None and config.learn_skin:  # the subject's own skin
                rows_info["skin_learned"] = float(_learn_skin(
                    extractor, capture, cue_config, initial_pose, start, out))
                bare = _bare_skin(extractor, capture, initial_pose, start, out)
                if bare:
                    engine, objective, fitness_config = _with_skin_segments(
                        engine, fitness_config, rig, shape, config, bare)
                    extractor.skin_region_segments = (*extractor.skin_region_segments,
                                                      *(b for b in bare if b == "torso"))
                rows_info["bare_segments"] = float(len(bare))
        else:
            rows_info = {}
        x0 = np.clip(np.asarray(initial_pose, np.float64).reshape(N_DOF), LOWER, UPPER)
        prev, prev2 = x0, None
        first = start
        if config.method == "apf":
            n_apf = apf_particles_for_budget(config.particles, config.iterations,
                                             config.apf_layers)
            apf = apf_initial_state(x0, n_apf, sigma, rng)
    else:
        rows_info = {}
        if config.learn_skin:
            _learn_skin(extractor, capture, cue_config, None, start, out)  # as before the stop
        bare = _bare_skin(extractor, capture, None, start, out) if config.learn_skin else ()
        if bare:
            engine, objective, fitness_config = _with_skin_segments(
                engine, fitness_config, rig, shape, config, bare)
            extractor.skin_region_segments = (*extractor.skin_region_segments,
                                              *(b for b in bare if b == "torso"))
        prev = poses[-1]
        prev2 = poses[-2] if len(poses) > 1 else None
        first = frames[-1] + 1

    from swarmcap.progress import progress_bar

    budgets = config.budgets()
    loop_t0 = time.perf_counter()
    done_here = 0
    # the next frame's images are decoded in the background while this frame is optimised
    from concurrent.futures import ThreadPoolExecutor

    reader = ThreadPoolExecutor(1)
    truth_poses = capture.truth_poses() if config.overlay_every else None  # drawn in overlays
    pending = reader.submit(extractor.read_images, capture, first) if first < stop else None
    try:
        with progress_bar("track", disable=not progress) as bar:
            task = bar.add_task(f"{config.label()} {label}".strip(), total=stop - start,
                                completed=first - start)
            for t in range(first, stop):
                ft0 = time.perf_counter()
                predicted = predict_pelvis(prev, prev2)
                assert pending is not None
                images = pending.result()
                pending = (reader.submit(extractor.read_images, capture, t + 1)
                           if t + 1 < stop else None)
                cues = extractor(t, images, predicted)
                engine.set_frame(cues)
                if config.save_masks:
                    _save_masks(out, t, cues, rig.names)
                ft_cues = time.perf_counter() - ft0
                e0, s0 = objective.evaluations, objective.seconds
                refine_first = (t == start and config.init_refine) or t > start
                if not refine_first:
                    est, info = prev.copy(), {"fitness": {"final": float(
                        objective(prev[None], "full")[0])}}
                elif config.method == "glpso":
                    est, info = glpso_frame(objective, prev, prev2, budgets, config.iterations,
                                            sigma, rng, config.glpso)
                elif config.method == "pso":
                    est, info = pso_frame(objective, prev, prev2, config.particles,
                                          config.iterations, sigma, rng, config.glpso)
                else:
                    assert apf is not None
                    est, apf, info = apf_frame(objective, apf.particles, apf.weights,
                                               config.apf_layers, config.apf.survival, sigma, rng,
                                               config.apf)
                row: dict[str, float] = {"frame": float(t)}
                fit = info.get("fitness")
                if isinstance(fit, dict):
                    for k, v in fit.items():
                        row[f"fitness_{k}"] = float(v)
                elif fit is not None:  # APF: best particle of the last layer
                    row["fitness_best_particle"] = float(fit)
                if "fitness_final" not in row:
                    row["fitness_final"] = float(objective(est[None], "full")[0])
                if config.recover_lost and t > start:
                    from swarmcap.track.lost import check_and_recover

                    est, lost = check_and_recover(
                        est, row["fitness_final"], [r["fitness_final"] for r in rows],
                        capture.rig, capture.shape, cues, objective, rng,
                        floor_z=config.floor_z)
                    row.update(lost)
                    if not lost["recovered"] and config.method == "glpso":
                        from swarmcap.track.lost import recover_limbs

                        est, f_new, fixed = recover_limbs(est, row["fitness_final"],
                                                          capture.rig, capture.shape, cues,
                                                          objective, rng)
                        row["limbs_recovered"] = float(len(fixed))
                        if fixed:
                            row["fitness_final"] = f_new
                from swarmcap.track.lost import silhouette_agreement

                for name, iou in zip(rig.names, silhouette_agreement(rig, shape, cues, est),
                                     strict=True):
                    row[f"iou_{name}"] = iou
                row["evaluations"] = float(objective.evaluations - e0)
                row["fitness_s"] = objective.seconds - s0
                row["cues_s"] = ft_cues
                row["frame_s"] = time.perf_counter() - ft0
                row["valid"] = float(bool(info.get("valid", True)))
                if t == start:
                    row.update(rows_info)
                frames.append(t)
                poses.append(np.asarray(est, np.float64))
                rows.append(row)
                prev2, prev = prev, poses[-1]
                if t == start:
                    prev2 = None
                if config.overlay_every and (t - start) % config.overlay_every == 0:
                    import cv2

                    imgs = [im if im is not None else np.zeros((cam.height, cam.width, 3),
                                                                np.uint8)
                            for im, cam in zip(images, rig, strict=True)]
                    truth = (truth_poses[t] if truth_poses is not None
                             and t < len(truth_poses) else None)
                    mosaic = overlay_views(imgs, rig, shape, poses[-1], truth, label=f"#{t}")
                    ok, enc = cv2.imencode(".png", mosaic)
                    if ok:
                        atomic_write_bytes(out / "overlays" / f"{t:06d}.png", enc.tobytes())
                if on_frame is not None:
                    on_frame(t, poses[-1])
                done_here += 1
                if config.checkpoint_every and (len(poses) % config.checkpoint_every == 0):
                    _save_checkpoint(out, frames, poses, rows, rng, apf, fingerprint)
                bar.update(task, advance=1)
    except KeyboardInterrupt:
        _save_checkpoint(out, frames, poses, rows, rng, apf, fingerprint)
        done = f"frames {frames[0]}..{frames[-1]} saved" if frames else "no frame finished"
        raise Interrupted(f"at frame {frames[-1] + 1 if frames else first} ({done} in "
                          f"{out / CHECKPOINT}); continue with --resume") from None
    finally:
        reader.shutdown(wait=True, cancel_futures=True)
    _save_checkpoint(out, frames, poses, rows, rng, apf, fingerprint)

    P = np.array(poses, np.float64).reshape(-1, N_DOF)
    total = time.perf_counter() - t_start
    loop_s = time.perf_counter() - loop_t0
    timing = {
        "frames": float(len(frames)),
        "total_s": total,
        "cue_setup_s": t_cue_setup,
        "auto_init_s": t_init,
        "s_per_frame": loop_s / max(done_here, 1),
        "fitness_s_per_frame": float(np.mean([r["fitness_s"] for r in rows[-done_here:]]))
        if done_here else 0.0,
        "cues_s_per_frame": float(np.mean([r["cues_s"] for r in rows[-done_here:]]))
        if done_here else 0.0,
    }
    try:
        write_poses_csv(out / "poses.csv", P, frames=frames)
        write_marker_files(out, P, shape, fps, first_frame=frames[0] if frames else start)
        write_fitness_csv(out / "fitness.csv", rows)
        write_run_toml(out, capture, config, timing, rng_seed=config.seed,
                       cue_config=cue_config, fitness_config=fitness_config, extra=record)
        if config.overlay_videos and config.overlay_every:
            from swarmcap.report.overlay import write_overlays

            write_overlays(capture, frames, P, out / "overlays", every=0, videos=True)
    except KeyboardInterrupt:
        raise Interrupted(f"after the last frame ({frames[-1]}), while writing the run files; "
                          "continue with --resume to write them") from None
    return TrackResult(frames, P, rows, timing, out, {"budgets": budgets})


def _bare_skin(extractor: Any, capture: Any, pose: FloatArray | None, frame: int,
               out: Path) -> tuple[str, ...]:
    """Segments that are bare skin at the initial pose (a bare torso, bare upper arms), kept in
    ``out/cache`` for a resumed run (``pose`` None reads them back)."""
    from swarmcap.cues.extractor import bare_segments

    path = out / "cache" / "bare_segments.json"
    if pose is None:
        if path.is_file():
            return tuple(json.loads(path.read_text()))
        return ()
    bare = bare_segments(extractor, capture, pose, frame)
    atomic_write_bytes(path, json.dumps(list(bare)).encode())
    return bare


def _with_skin_segments(engine: Any, fitness_config: Any, rig: Any, shape: Any,
                        config: TrackerConfig, bare: tuple[str, ...]) -> tuple[Any, Any, Any]:
    """A fitness whose skin term also counts the bare segments: with a bare torso, a forearm
    laid on the chest explains no skin the torso does not already explain, so the forearms
    must find the arms' own skin."""
    from dataclasses import replace as _replace

    from swarmcap.fitness import FitnessConfig, FitnessEngine

    fc = fitness_config or FitnessConfig()
    segs = tuple(dict.fromkeys((*fc.skin_segments, *bare)))
    fc = _replace(fc, skin_segments=segs)
    engine = FitnessEngine(rig, shape, fc, threads=config.threads)
    return engine, _Objective(engine), fc


def _learn_skin(extractor: Any, capture: Any, cue_config: Any, pose: FloatArray | None,
                frame: int, out: Path) -> bool:
    """Learn the skin model at ``pose`` in ``frame`` and keep it in ``out/cache`` (a resumed
    run loads it: ``pose`` None); True when a model was learned or loaded."""
    from swarmcap.cues import CueConfig
    from swarmcap.cues.extractor import learn_skin_from_capture
    from swarmcap.cues.skin import SkinModel

    path = out / "cache" / "skin_at_initial_pose.npy"
    cfg = cue_config or CueConfig()
    skin = None
    if pose is None:
        if path.exists():
            skin = SkinModel.load(path)
    else:
        skin = learn_skin_from_capture(extractor, capture, cfg, pose=pose, frame=frame)
        if skin is not None:
            skin.save(path)
    if skin is None:
        return False
    extractor.skin = skin
    extractor.skin.threshold = cfg.skin_threshold
    return True


def _save_masks(out: Path, t: int, cues: Any, names: list[str]) -> None:
    """The frame's foreground masks as ``out/masks/<cam>/NNNNNN.png`` (0/255)."""
    from swarmcap.io.images import write_png

    for c, name in enumerate(names):
        w, h = (int(v) for v in cues.sizes[c])
        write_png(out / "masks" / name / f"{t:06d}.png",
                  np.ascontiguousarray(cues.fg[c, :h, :w]).astype(np.uint8) * 255)


def write_run_toml(out: Path, capture: Any, config: TrackerConfig, timing: dict[str, float],
                   rng_seed: int, cue_config: Any = None, fitness_config: Any = None,
                   extra: dict[str, Any] | None = None) -> None:
    """``run.toml``: the settings that ran (tracker, cues, fitness), versions, seed, timings,
    capture.  Written last: a run folder with ``run.toml`` is complete."""
    import cv2
    import numba
    import scipy

    from swarmcap.cues import CueConfig
    from swarmcap.fitness import FitnessConfig

    doc = {
        "swarmcap": {"version": __version__},
        "capture": {"path": str(Path(capture.root).resolve()), "n_frames": int(capture.n_frames),
                    "fps": float(capture.info.fps), "cameras": list(capture.rig.names),
                    "work_scale": float(getattr(capture, "scale", 1.0)),
                    "work_size": [list(c.size) for c in capture.rig]},
        "tracker": config.to_dict(),
        "cues": _toml_ready(_config_dict(cue_config or CueConfig())),
        "fitness": _toml_ready(_config_dict(fitness_config or FitnessConfig())),
        "seed": int(rng_seed),
        "timing": {k: float(v) for k, v in timing.items()},
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "scipy": scipy.__version__, "numba": numba.__version__,
                     "opencv": cv2.__version__, "platform": platform.platform()},
    }
    shape = capture.shape
    body: dict[str, Any] = {"height": float(shape.height), "sex": str(capture.info.sex)}
    if capture.info.mass is not None:
        body["mass"] = float(capture.info.mass)
    try:
        from swarmcap.io.capture import shape_overrides

        body["overrides"] = shape_overrides(shape, str(capture.info.sex), capture.info.mass)
    except ValueError:
        pass
    doc["body"] = body
    doc.update(_toml_ready(extra or {}))
    atomic_write_bytes(out / "run.toml", tomli_w.dumps(doc).encode())


def _toml_ready(d: Any) -> Any:
    """Drop None values (TOML has no null), recursively."""
    if isinstance(d, dict):
        return {k: _toml_ready(v) for k, v in d.items() if v is not None}
    if isinstance(d, list | tuple):
        return [_toml_ready(v) for v in d]
    return d
