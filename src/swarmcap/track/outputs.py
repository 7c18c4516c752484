"""Run-folder files: ``markers.trc/.c3d``, ``joints.trc``, ``fitness.csv``, ``run.toml``, and
the :class:`RunWriter` that writes a run's outputs (masks, overlays, then the files).

``poses.csv`` is :mod:`swarmcap.io.poses`.

Every file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape, joint_positions, virtual_markers
from swarmcap.body.markers import JOINT_NAMES, MARKER_NAMES
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.poses import format_cell
from swarmcap.io.runfiles import TomlTable, TomlValue
from swarmcap.paths import inside

if TYPE_CHECKING:
    from swarmcap.fitness.config import FrameCuesLike
    from swarmcap.track.config import RunConfig, TrackerConfig
    from swarmcap.track.protocols import TrackCapture

_INT_COLUMNS = ("frame", "evaluations", "valid")



def write_fitness_csv(path: Path, rows: Sequence[Mapping[str, float]]) -> None:
    """Per-frame fitness and timing by stage (columns are the union of the row keys)."""
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(keys)
    for r in rows:
        w.writerow([("" if k not in r else str(int(r[k])) if k in _INT_COLUMNS
                     and np.isfinite(r[k]) else format_cell(float(r[k]))) for k in keys])
    atomic_write_bytes(path, buf.getvalue().encode())


KEYPOINT_NAMES: tuple[str, ...] = ("Nose", "LBigToe", "LSmallToe", "LHeel", "RBigToe",
                                   "RSmallToe", "RHeel")
"""Keypoints ``joints.trc`` adds to the joint centres, so that it holds the 21 markers of
Pose2Sim's OpenSim setup (BODY_25B names) that its kinematics and marker augmentation need."""


def keypoints(poses: NDArray[np.float64], shape: BodyShape) -> NDArray[np.float64]:
    """World positions ``(P, 7, 3)`` [m] of :data:`KEYPOINT_NAMES`, estimated from the segments.

    The cuboid body has no feet and no face, so these are placed by proportion in the segment
    frames (which follow the tracked segments exactly): the nose 55 % up the head segment
    (C7 to vertex) on the head cuboid's front face; per foot, with the foot rigidly square to
    the shin (the body has no ankle DOF) and its length ``lengths["foot"]`` (15.2 % of the
    stature): the heel 20 % of a foot behind the ankle and 40 % of the ankle height above the
    sole, the big toe 75 % of a foot in front, 2 cm to the midline, the small toe 65 % in front,
    3.5 cm outwards, both 20 % of the ankle height above the sole.
    """
    from swarmcap.body import SEG, forward_kinematics

    T = forward_kinematics(np.asarray(poses, np.float64), shape)
    L = shape.lengths
    Lf, ah = L["foot"], L["ankle_height"]
    front = float(shape.box_hi[SEG["head"], 0])
    local = {"Nose": ("head", (front, 0.0, 0.55 * L["head"]))}
    for side, s in (("L", "shin_l"), ("R", "shin_r")):
        med = -1.0 if side == "L" else 1.0  # towards the midline: -y on the left, +y on the right
        z_sole = -(L["shin"] + ah)
        local[f"{side}Heel"] = (s, (-0.2 * Lf, 0.0, z_sole + 0.4 * ah))
        local[f"{side}BigToe"] = (s, (0.75 * Lf, 0.02 * med, z_sole + 0.2 * ah))
        local[f"{side}SmallToe"] = (s, (0.65 * Lf, -0.035 * med, z_sole + 0.2 * ah))
    out = np.empty((T.shape[0], len(KEYPOINT_NAMES), 3))
    for j, name in enumerate(KEYPOINT_NAMES):
        seg, off = local[name]
        Ts = T[:, SEG[seg]]
        out[:, j] = Ts[:, :3, 3] + np.einsum("pij,j->pi", Ts[:, :3, :3], np.asarray(off))
    return out


def write_marker_files(run_dir: Path, poses: NDArray[np.float64], shape: BodyShape,
                       fps: float, first_frame: int = 0, prefix: str = "",
                       formats: Sequence[str] = ("trc", "c3d")) -> list[Path]:
    """``markers.trc``, ``markers.c3d`` (39 virtual markers) and ``joints.trc`` (the 14 joint
    centres and the 7 keypoints of :func:`keypoints`: Pose2Sim's 21 BODY_25B markers).

    Frames with a NaN pose give NaN markers (missing in the files).  ``first_frame`` is the
    capture frame of the first pose: every file keeps the capture's frame numbers and times
    (:mod:`swarmcap.io.exports`).  ``prefix`` goes before the file names; ``formats`` chooses
    which of ``trc`` (markers and joints) and ``c3d`` are written.  Returns the files written.
    """
    from swarmcap.io.markers import write_c3d, write_trc

    ok = np.all(np.isfinite(poses), axis=1)
    safe = np.where(ok[:, None], poses, 0.0)
    markers = virtual_markers(safe, shape)
    markers[~ok] = np.nan
    joints = np.concatenate([joint_positions(safe, shape), keypoints(safe, shape)], axis=1)
    joints[~ok] = np.nan
    run_dir = Path(run_dir)
    written = []
    if "trc" in formats:
        write_trc(run_dir / f"{prefix}markers.trc", MARKER_NAMES, markers, fps,
                  first_frame=first_frame + 1)
        write_trc(run_dir / f"{prefix}joints.trc", [*JOINT_NAMES, *KEYPOINT_NAMES], joints,
                  fps, first_frame=first_frame + 1)
        written += [run_dir / f"{prefix}markers.trc", run_dir / f"{prefix}joints.trc"]
    if "c3d" in formats:
        write_c3d(run_dir / f"{prefix}markers.c3d", MARKER_NAMES, markers, fps,
                  first_frame=first_frame)
        written.append(run_dir / f"{prefix}markers.c3d")
    return written


def write_run_toml(out: Path, capture: TrackCapture, run: RunConfig, timing: Mapping[str, float],
                   extra: TomlTable | None = None) -> None:
    """``run.toml``: the whole settings tree that ran (``[tracker]``, ``[cues]``,
    ``[fitness]``: :meth:`RunConfig.to_dict`), the seed, versions, timings, the capture
    (``[capture]`` work_scale, work_size, cameras) and the body (``[body]``), plus ``extra``
    tables (``[body_estimate]``, ``[background]``).  Written last: a run folder with
    ``run.toml`` is complete."""
    import platform

    import cv2
    import numba
    import scipy
    import tomli_w

    from swarmcap import __version__

    doc: dict[str, object] = {
        "swarmcap": {"version": __version__},
        "capture": {"path": str(Path(capture.root).resolve()), "n_frames": int(capture.n_frames),
                    "fps": float(capture.info.fps), "cameras": list(capture.rig.names),
                    "work_scale": float(getattr(capture, "scale", 1.0)),
                    "work_size": [list(c.size) for c in capture.rig]},
        **run.to_dict(),
        "seed": int(run.tracker.seed),
        "timing": {k: float(v) for k, v in timing.items()},
        "versions": {"python": platform.python_version(), "numpy": np.__version__,
                     "scipy": scipy.__version__, "numba": numba.__version__,
                     "opencv": cv2.__version__, "platform": platform.platform()},
    }
    shape = capture.shape
    body: dict[str, object] = {"height": float(shape.height), "sex": str(capture.info.sex)}
    if capture.info.mass is not None:
        body["mass"] = float(capture.info.mass)
    try:
        from swarmcap.io.capture import shape_overrides

        body["overrides"] = shape_overrides(shape, str(capture.info.sex), capture.info.mass)
    except ValueError:
        pass
    doc["body"] = body
    doc.update({k: _toml_ready(v) for k, v in (extra or {}).items() if v is not None})
    atomic_write_bytes(out / "run.toml", tomli_w.dumps(doc).encode())


def _toml_ready(d: TomlValue) -> TomlValue:
    """Drop None values (TOML has no null), recursively."""
    if isinstance(d, Mapping):
        return {k: _toml_ready(v) for k, v in d.items() if v is not None}
    if isinstance(d, list | tuple):
        return [_toml_ready(v) for v in d]
    return d


class RunWriter:
    """The run folder's outputs: per frame (masks, overlays), and at the end the pose, marker
    and fitness files, ``run.toml`` and the overlay videos.

    Parameters
    ----------
    out : Path
        The run folder.
    capture : TrackCapture
        The working capture (images, rig, body, truth drawn in overlays).
    tracker : TrackerConfig
        ``overlay_every``, ``overlay_videos``, ``save_masks``, ``start``.
    start : int
        The run's first frame (overlays of every ``overlay_every``-th frame from it).
    """

    def __init__(self, out: Path, capture: TrackCapture, tracker: TrackerConfig,
                 start: int) -> None:
        self.out, self.capture, self.tracker, self.start = out, capture, tracker, start
        self.truth = capture.truth_poses() if tracker.overlay_every else None

    def frame(self, t: int, images: Sequence[NDArray[np.uint8] | None], cues: FrameCuesLike,
              pose: NDArray[np.float64]) -> None:
        """Frame ``t``'s masks (with ``save_masks``) and overlay (every ``overlay_every``)."""
        rig = self.capture.rig
        if self.tracker.save_masks:
            from swarmcap.io.images import write_png

            for c, name in enumerate(rig.names):
                w, h = (int(v) for v in cues.sizes[c])
                write_png(inside(self.out / "masks", name, f"{t:06d}.png", what="camera"),
                          np.ascontiguousarray(cues.fg[c, :h, :w]).astype(np.uint8) * 255)
        every = self.tracker.overlay_every
        if not every or (t - self.start) % every:
            return
        import cv2

        from swarmcap.report.overlay import overlay_views

        imgs = [im if im is not None else np.zeros((cam.height, cam.width, 3), np.uint8)
                for im, cam in zip(images, rig, strict=True)]
        truth = self.truth[t] if self.truth is not None and t < len(self.truth) else None
        mosaic = overlay_views(imgs, rig, self.capture.shape, pose, truth, label=f"#{t}")
        ok, enc = cv2.imencode(".png", mosaic)
        if ok:
            atomic_write_bytes(self.out / "overlays" / f"{t:06d}.png", enc.tobytes())

    def finish(self, frames: list[int], poses: NDArray[np.float64],
               rows: Sequence[Mapping[str, float]], run: RunConfig,
               timing: Mapping[str, float], extra: TomlTable | None) -> None:
        """``poses.csv``, the marker files, ``fitness.csv``, ``run.toml``, overlay videos."""
        from swarmcap.io.poses import write_poses_csv

        cap, out = self.capture, self.out
        write_poses_csv(out / "poses.csv", poses, frames=frames)
        write_marker_files(out, poses, cap.shape, float(cap.info.fps),
                           first_frame=frames[0] if frames else self.start)
        write_fitness_csv(out / "fitness.csv", rows)
        write_run_toml(out, cap, run, timing, extra)
        if self.tracker.overlay_videos and self.tracker.overlay_every:
            from swarmcap.report.overlay import write_overlays

            write_overlays(cap, frames, poses, out / "overlays", every=0, videos=True)
