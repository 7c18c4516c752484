"""PARSEC bodytrack ``sequenceB_2``: tracked by swarmcap, compared with the original tracker.

The data set has no ground truth; what it has is the original Intel/PARSEC bodytrack's own
estimates (``reference-output/poses_*.txt``, its annealed particle filter; see that
folder's ``README.md``).  :func:`parsec_benchmark` tracks both frames with GLPSO from the
converted ``InitialPose.txt`` (:class:`swarmcap.io.parsec_capture.ParsecCapture`: PARSEC's FG
maps, our edges, no skin) and measures, per joint and frame, the 3D distance of our joint
centres (:func:`swarmcap.body.joint_positions`) to the joints of each reference pose taken
through PARSEC's own body model (:func:`swarmcap.io.parsec_capture.parsec_joints`).

Reference settings (``reference-output/README.md``): ``2000x5`` is PARSEC's *simmedium*
input (this very sequence, 2 frames, 2000 particles, 5 layers), ``4000x5`` the
native/simlarge particle setting on the same 2 frames, ``1000x5`` the *simsmall* run (frame 0
only) and ``5x1`` the *test* run (frame 0), whose file is byte-identical to a third party's
(the build is faithful); ``i386-1000x5`` is the third party's 32-bit build of the simsmall
run.  Their distances from each other are the spread of the reference itself.

Figures in mm; every pose in the result is also given (ours in m / rad, PARSEC's as in its
files).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, joint_positions
from swarmcap.body.markers import JOINT_NAMES
from swarmcap.camera import Camera
from swarmcap.io.parsec import ParsecBody, part_masks
from swarmcap.io.parsec_capture import (
    DEFAULT_FPS,
    ParsecCapture,
    convert_pose,
    cue_config,
    fitness_config,
    open_parsec_capture,
    parsec_joints,
)

FloatArray = NDArray[np.float64]

REFERENCE_FILES = {
    "2000x5": "poses_frames2_particles2000_layers5.txt",
    "4000x5": "poses_frames2_particles4000_layers5.txt",
    "1000x5": "poses_frames1_particles1000_layers5.txt",
    "5x1": "poses_frames1_particles5_layers1.txt",
    "i386-1000x5": "thirdparty_multi2sim-i386_sequenceB_1_poses.txt",
}
"""Reference setting → file in ``reference-output/`` (particles × annealing layers)."""

PRIMARY = "2000x5"
"""PARSEC's own input set for this sequence (*simmedium*)."""

SPREAD_PAIRS = (("2000x5", "4000x5"), ("1000x5", "2000x5"), ("1000x5", "4000x5"),
                ("i386-1000x5", "1000x5"), ("5x1", "2000x5"))
"""Pairs of reference settings whose distance is the reference's own spread."""


def load_references(capture: ParsecCapture) -> dict[str, FloatArray]:
    """The reference poses present, ``{setting: (T, 31)}`` (rad / mm)."""
    out = {}
    for key, name in REFERENCE_FILES.items():
        if (capture.root / "reference-output" / name).is_file():
            out[key] = capture.seq.reference_poses(name)
    return out


def joint_distances(a: FloatArray, b: FloatArray) -> dict[str, Any]:
    """Per-joint 3D distances [mm] of two joint sets ``(14, 3)`` [m]: ``per_joint``
    (by :data:`JOINT_NAMES`), ``mean``, ``median``, ``max``."""
    d = np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1) * 1000.0
    if d.shape != (len(JOINT_NAMES),):
        raise ValueError(f"joint_distances: expected 14 joints per side, got {d.shape}")
    return {"per_joint": {n: round(float(v), 2) for n, v in zip(JOINT_NAMES, d, strict=True)},
            "mean": round(float(d.mean()), 2), "median": round(float(np.median(d)), 2),
            "max": round(float(d.max()), 2)}


def _mean_of(items: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean (and sd over items) of :func:`joint_distances` results."""
    per = {n: float(np.mean([it["per_joint"][n] for it in items])) for n in JOINT_NAMES}
    means = [it["mean"] for it in items]
    return {"per_joint": {n: round(v, 2) for n, v in per.items()},
            "mean": round(float(np.mean(means)), 2),
            "sd_over_seeds": round(float(np.std(means)), 2),
            "max": round(float(max(it["max"] for it in items)), 2)}


# ---------------------------------------------------------------------------- overlays
PARSEC_COLOUR = (60, 60, 255)
"""BGR colour of the PARSEC reference body's outlines in the overlays (red)."""


def draw_parsec(image: NDArray[np.uint8], camera: Camera, pose: np.ndarray, body: ParsecBody,
                colour: tuple[int, int, int] = PARSEC_COLOUR,
                thickness: int = 1) -> NDArray[np.uint8]:
    """The PARSEC body drawn on a copy of a BGR image ``(H, W, 3)``: its projected cones
    (:func:`swarmcap.io.parsec.part_masks`) tinted with ``colour`` (35 %) and outlined."""
    out = image.copy()
    masks = part_masks(camera, pose, body)
    union = masks.any(axis=0)
    tint = np.array(colour, np.float64)
    out[union] = (0.65 * out[union] + 0.35 * tint).astype(np.uint8)
    for m in masks:
        cnts, _ = cv2.findContours(m.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, cnts, -1, colour, thickness, cv2.LINE_AA)
    return out


def overlay_both(capture: ParsecCapture, frame: int, ours: np.ndarray,
                 reference: np.ndarray | None, shape: BodyShape | None = None,
                 label: str = "", crop: bool = True) -> NDArray[np.uint8]:
    """Mosaic of the 4 views of ``frame`` (2 × 2, each cropped around our model at 640 px
    wide): the PARSEC reference body (its cones tinted and outlined red) and our cuboids at
    ``ours`` (left blue, right yellow, trunk magenta;
    :func:`swarmcap.report.overlay.overlay_views`) on the grey image."""
    from swarmcap.report.overlay import overlay_views

    imgs = []
    for c, cam in enumerate(capture.rig):
        img = capture.frame(c, frame)
        if reference is not None:
            img = draw_parsec(img, cam, reference, capture.body)
        imgs.append(img)
    return overlay_views(imgs, capture.rig, shape or capture.shape, np.asarray(ours),
                         tile_width=640, label=label, crop=crop)


def write_png(path: Path, img: NDArray[np.uint8]) -> Path:
    """Write a PNG (folders made); returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, enc = cv2.imencode(".png", img)
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
        raise OSError(f"{path}: PNG encoding failed")
    path.write_bytes(enc.tobytes())
    return path


# ---------------------------------------------------------------------------- benchmark
def reference_figures(capture: ParsecCapture) -> dict[str, Any]:
    """Everything that needs no tracking: body size, conversion residuals, the reference's
    spread, and the distance of the references to our converted initial pose (frame 0)."""
    shape = capture.shape
    body = capture.body
    refs = load_references(capture)
    fit0 = capture.initial_fit
    init_joints_ours = joint_positions(fit0.pose[None], shape)[0]
    init_joints_parsec = parsec_joints(capture.seq.initial_pose, body, shape)
    out: dict[str, Any] = {
        "body": {
            "height_m": round(capture.sizing.height, 4),
            "overrides_mm": {k: round(1000 * v, 1) for k, v in capture.sizing.overrides.items()},
            "parsec_left_right_mm": {k: [round(a, 1), round(b, 1)]
                                     for k, (a, b) in capture.sizing.left_right_mm.items()},
            "parsec_shoulders_mm": {k: round(v, 1) for k, v in capture.sizing.thorax.items()},
        },
        "conversion": {
            "initial_pose": {"residual_mm": {k: round(v, 2) for k, v in
                                             fit0.residual_mm.items()},
                             "rms_mm": round(fit0.rms_mm, 2),
                             "pose": [float(v) for v in fit0.pose]},
        },
        "references": {k: {"file": REFERENCE_FILES[k], "frames": int(len(v)),
                           "poses": v.tolist()} for k, v in refs.items()},
    }
    conv: dict[str, Any] = {}
    ref_joints: dict[str, FloatArray] = {}
    ref_conv: dict[str, FloatArray] = {}
    for key, poses in refs.items():
        ref_joints[key] = parsec_joints(poses, body, shape)
        rows = []
        qs = []
        for t, p in enumerate(poses):
            f = convert_pose(p, body, shape)
            qs.append(f.pose)
            rows.append({"frame": t, "rms_mm": round(f.rms_mm, 2),
                         "max_mm": round(max(f.residual_mm[n] for n in JOINT_NAMES), 2),
                         "pose": [float(v) for v in f.pose]})
        conv[key] = rows
        ref_conv[key] = np.array(qs)
    out["conversion"]["references"] = conv
    spread: dict[str, Any] = {}
    for a, b in SPREAD_PAIRS:
        if a in ref_joints and b in ref_joints:
            n = min(len(ref_joints[a]), len(ref_joints[b]))
            spread[f"{a} vs {b}"] = {str(t): joint_distances(ref_joints[a][t], ref_joints[b][t])
                                     for t in range(n)}
    out["reference_spread_mm"] = spread
    floor: dict[str, Any] = {}
    for key, J in ref_joints.items():
        floor[key] = {"ours_converted_initial_vs_reference":
                      joint_distances(init_joints_ours, J[0]),
                      "parsec_initial_vs_reference": joint_distances(init_joints_parsec, J[0])}
    out["initial_vs_reference_frame0_mm"] = floor
    out["_ref_joints"] = ref_joints
    out["_ref_converted"] = ref_conv
    return out


class _Scorer:
    """Our fitness (the tracker's cues and weights for a PARSEC capture) of given poses."""

    def __init__(self, capture: ParsecCapture) -> None:
        import warnings

        from swarmcap.cues import CueExtractor, CueWarning
        from swarmcap.fitness import FitnessEngine

        self.capture = capture
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CueWarning)   # the skin model (unused) is generic
            self.extractor = CueExtractor.from_capture(capture, cue_config())
        self.engine = FitnessEngine(capture.rig, capture.shape, fitness_config())

    def __call__(self, frame: int, cue_pose: np.ndarray,
                 poses: dict[str, np.ndarray]) -> dict[str, float]:
        """``{name: fitness}`` of ``poses`` in ``frame``, the cues made with ``cue_pose`` as
        the prediction (as the tracker made them)."""
        cues = self.extractor(frame, self.extractor.read_images(self.capture, frame),
                              np.asarray(cue_pose, np.float64))
        self.engine.set_frame(cues)
        names = list(poses)
        f = self.engine.evaluate(np.array([poses[n] for n in names], np.float64), "full")
        return {n: round(float(v), 5) for n, v in zip(names, f, strict=True)}


def parsec_benchmark(root: Path, out_dir: Path, seeds: Sequence[int] = (0, 1),
                     particles: int = 300, iterations: int = 20, fps: float = DEFAULT_FPS,
                     threads: int | None = None, progress: bool = False) -> dict[str, Any]:
    """Track PARSEC ``sequenceB_2`` with GLPSO and compare with the original bodytrack.

    Parameters
    ----------
    root : Path
        The ``sequenceB_2`` folder.
    out_dir : Path
        Created; holds one run folder per seed (``runs/glpso-PxK-seedS/``) and the
        overlays (``overlays/frameNNNN_seedS.png``).
    seeds : sequence of int
        Tracker seeds.
    particles, iterations : int
        GLPSO budget (300 × 20 = the paper's 200 + 50 + 50 split, 20 iterations per stage).
    fps : float
        Assumed frame rate (see :class:`~swarmcap.io.parsec_capture.ParsecCapture`).
    threads : int, optional
        numba threads (results do not depend on it).
    progress : bool
        Progress bars.

    Returns
    -------
    dict
        Plain JSON-able: ``settings``, ``body``, ``conversion`` (residuals of the converted
        initial and reference poses), ``references`` (the poses), ``reference_spread_mm``,
        ``initial_vs_reference_frame0_mm`` (the sanity floor), ``runs`` (per seed: per frame
        the distances to every reference setting present for that frame, the pose, fitness,
        timing, overlay paths; ``vs_reference_converted_mm``: the same against the reference
        poses converted to our body, i.e. without the two bodies' difference;
        ``our_fitness_of``: our fitness of our pose, the converted initial pose and the
        converted references in that frame) and ``summary`` (``vs_reference_mm`` and
        ``vs_reference_converted_mm``: mean over seeds per frame and setting).
    """
    from swarmcap.track import TrackerConfig, track

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    capture = open_parsec_capture(root, fps=fps)
    shape = capture.shape
    res = reference_figures(capture)
    ref_joints: dict[str, FloatArray] = res.pop("_ref_joints")
    ref_conv: dict[str, FloatArray] = res.pop("_ref_converted")
    ref_conv_joints = {k: joint_positions(v, shape) for k, v in ref_conv.items()}
    scorer = _Scorer(capture)
    x0 = capture.initial_pose
    refs = {k: np.asarray(v["poses"]) for k, v in res["references"].items()}
    t_ref = time.perf_counter() - t0
    cues, fit = cue_config(), fitness_config()
    res["settings"] = {"method": "glpso", "particles": int(particles),
                       "iterations": int(iterations), "seeds": [int(s) for s in seeds],
                       "fps_assumed": float(fps), "foreground": "PARSEC FG maps (given)",
                       "edges": "ours (Canny distance map of the grey images)",
                       "skin": "off (grey images; use_f3=False, [cues] skin = false)",
                       "init_refine": True, "frames": int(capture.n_frames)}
    runs: dict[str, Any] = {}
    for seed in seeds:
        cfg = TrackerConfig(method="glpso", particles=int(particles),
                            iterations=int(iterations), seed=int(seed), threads=threads,
                            overlay_every=0, init_refine=True)
        name = f"glpso-{particles}x{iterations}-seed{seed}"
        rdir = out / "runs" / name
        ts = time.perf_counter()
        result = track(capture, cfg, rdir, initial_pose=capture.initial_pose,
                       progress=progress, force=True, cue_config=cues, fitness_config=fit)
        wall = time.perf_counter() - ts
        J = joint_positions(np.asarray(result.poses), shape)
        frames: dict[str, Any] = {}
        for k, t in enumerate(result.frames):
            vs = {key: joint_distances(J[k], ref_joints[key][t])
                  for key in ref_joints if t < len(ref_joints[key])}
            vs_conv = {key: joint_distances(J[k], ref_conv_joints[key][t])
                       for key in ref_conv_joints if t < len(ref_conv_joints[key])}
            cue_pose = x0 if k == 0 else result.poses[k - 1]   # the tracker's prediction
            scored = {"ours": result.poses[k], "initial_converted": x0}
            scored.update({f"{key}_converted": ref_conv[key][t] for key in ref_conv
                           if t < len(ref_conv[key])})
            row = result.fitness_rows[k]
            ov = write_png(out / "overlays" / f"frame{t:04d}_seed{seed}.png",
                           overlay_both(capture, t, result.poses[k],
                                        refs[PRIMARY][t] if PRIMARY in refs
                                        and t < len(refs[PRIMARY]) else None,
                                        label=f"#{t} seed {seed}, red: PARSEC {PRIMARY}"))
            frames[str(t)] = {"vs_reference_mm": vs, "vs_reference_converted_mm": vs_conv,
                              "our_fitness_of": scorer(t, cue_pose, scored),
                              "pose": [float(v) for v in result.poses[k]],
                              "fitness_final": float(row.get("fitness_final", np.nan)),
                              "frame_s": round(float(row.get("frame_s", np.nan)), 4),
                              "overlay": str(ov)}
        runs[name] = {"seed": int(seed), "run_dir": str(rdir), "wall_s": round(wall, 3),
                      "s_per_frame": round(float(result.timing["s_per_frame"]), 4),
                      "frames": frames}
    res["runs"] = runs
    summary: dict[str, Any] = {}
    for what in ("vs_reference_mm", "vs_reference_converted_mm"):
        by_frame: dict[str, Any] = {}
        for t in range(capture.n_frames):
            per_setting = {}
            for key in ref_joints:
                items = [r["frames"][str(t)][what][key] for r in runs.values()
                         if str(t) in r["frames"] and key in r["frames"][str(t)][what]]
                if items:
                    per_setting[key] = _mean_of(items)
            by_frame[str(t)] = per_setting
        summary[what] = by_frame
    res["summary"] = summary
    # the initial pose's overlay (converted pose vs PARSEC's InitialPose), for the conversion
    res["conversion"]["initial_pose"]["overlay"] = str(write_png(
        out / "overlays" / "initial_pose.png",
        overlay_both(capture, 0, capture.initial_pose, capture.seq.initial_pose,
                     label="#0 converted, red: InitialPose")))
    res["timing"] = {"reference_and_conversion_s": round(t_ref, 3),
                     "total_s": round(time.perf_counter() - t0, 3)}
    return res
