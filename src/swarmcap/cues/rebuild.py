"""Clean plates rebuilt from the footage and the tracked poses, for captures without one.

Without a clean plate the tracker's first pass compares each frame with the temporal median
of the footage; wherever the person stands still (a standing leg, a trunk that barely moves)
that median *is* the person, and the person is lost there.  Once a pass has tracked the
person, each camera's background is rebuilt (:func:`plates_from_poses`):

1. for a sample of the tracked frames, the body at its tracked pose is drawn with every
   cuboid grown by ``margin`` metres (and the shins by a foot: the cuboid body has none),
   which covers the real body and the pose error; for poses tracked on the temporal median
   a vertical box under the pelvis is excluded too (a leg the median swallowed is in it),
   for poses tracked on rebuilt plates a narrower margin is enough
   (:meth:`RebuildConfig.for_poses`);
2. every pixel takes the median colour of the frames in which it was *not* covered
   (:func:`swarmcap.cues.background.median_background` with those exclusions);
3. pixels never uncovered in enough frames (``min_votes``) are inpainted from the known
   background around them (OpenCV Telea), and reported as unknown.

The tracker then runs again with these plates as clean plates (the Horprasert colour test and
the cast-shadow check of a plate), and again from that pass's poses, until the poses stop
changing (:func:`swarmcap.track.passes.track_without_plate`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import SEG, SEGMENTS, BodyShape
from swarmcap.camera import Camera
from swarmcap.cues.background import median_background
from swarmcap.cues.skin import segment_masks
from swarmcap.io.protocols import CaptureLike

U8 = NDArray[np.uint8]


@dataclass(frozen=True)
class RebuildConfig:
    """Settings of the plate rebuild.

    Attributes
    ----------
    margin : float
        Growth of every cuboid for the exclusion mask [m].
    foot : float
        Extra length below and in front of each shin for the foot [m].
    max_frames : int
        Frames sampled evenly from the tracked ones.
    min_votes : int
        Frames in which a pixel must be uncovered to be known.
    inpaint_px : int
        Inpainting radius [px].
    column : float
        Half-width [m] of the vertical box under the pelvis (from the floor to the pelvis's
        height, plus ``margin``) that is excluded as well: wherever the legs are, they are
        in it, even where the previous pass lost one (a standing leg that the temporal median
        had swallowed is the usual case); 0 = off.
    floor_z : float
        Floor height [m] (the box's bottom).
    refined_margin, refined_column : float
        ``margin`` and ``column`` for poses that were themselves tracked on rebuilt plates
        (:meth:`for_poses`): those follow the whole body, the standing leg included, so the
        exclusion only has to cover their error.  On Pose2Sim's balancing trial (the subject
        balances in place) the wide exclusion leaves 7-11 % of each image never uncovered,
        the region the person occupies, which is then compared with an inpainted smear; the
        narrow one leaves 1-4 %.
    """

    margin: float = 0.10
    foot: float = 0.22
    max_frames: int = 60
    min_votes: int = 3
    inpaint_px: int = 5
    column: float = 0.35
    floor_z: float = 0.0
    refined_margin: float = 0.05
    refined_column: float = 0.0

    def for_poses(self, on_rebuilt_plates: bool) -> RebuildConfig:
        """The settings for poses tracked on the temporal median (``False``: ``margin`` and
        ``column``, which allow for a limb the median swallowed) or on rebuilt plates
        (``True``: ``refined_margin`` and ``refined_column``)."""
        if not on_rebuilt_plates:
            return self
        return replace(self, margin=self.refined_margin, column=self.refined_column)


def exclusion_shape(shape: BodyShape, margin: float, foot: float) -> BodyShape:
    """The body with every cuboid grown by ``margin`` [m] and each shin by a foot [m]
    (below the ankle and forward)."""
    lo = np.array(shape.box_lo) - margin
    hi = np.array(shape.box_hi) + margin
    for s in ("shin_l", "shin_r"):
        i = SEG[s]
        lo[i, 2] -= foot * 0.4   # the segment's +z runs up the limb: below the ankle
        hi[i, 0] += foot         # toes point forward (+x)
    return replace(shape, box_lo=lo, box_hi=hi)


def plates_from_poses(capture: CaptureLike, frames: Sequence[int], poses: NDArray[np.float64],
                      shape: BodyShape, cfg: RebuildConfig | None = None,
                      progress: Callable[[int, int], None] | None = None,
                      ) -> list[tuple[U8, NDArray[np.bool_]]]:
    """One rebuilt plate per camera from tracked poses (see the module docstring).

    Parameters
    ----------
    capture : Capture
        Footage and rig (at the tracker's working resolution).
    frames : sequence of int
        Tracked frames.
    poses : ndarray (T, 26)
        Their poses [m, rad]; NaN rows are skipped.
    shape : BodyShape
    cfg : RebuildConfig, optional
    progress : callable(done, total), optional

    Returns
    -------
    list of (plate, known)
        Per camera in rig order: the plate ``(H, W, 3)`` uint8 BGR, and ``(H, W)`` bool where
        it was seen (elsewhere inpainted).
    """
    cfg = cfg or RebuildConfig()
    ok = [k for k in range(len(frames)) if np.all(np.isfinite(poses[k]))]
    if not ok:
        raise ValueError("plates_from_poses: no tracked frame")
    pick = sorted({ok[int(round(v))] for v in np.linspace(0, len(ok) - 1,
                                                         min(cfg.max_frames, len(ok)))})
    big = exclusion_shape(shape, cfg.margin, cfg.foot)
    out: list[tuple[U8, NDArray[np.bool_]]] = []
    total = len(capture.rig) * len(pick)
    done = 0
    for c, cam in enumerate(capture.rig):
        imgs: list[U8] = []
        excl: list[NDArray[np.bool_]] = []
        for k in pick:
            try:
                img = capture.frame(c, int(frames[k]))
            except Exception:  # noqa: BLE001 - an unreadable frame simply does not vote
                img = None
            if img is not None:
                imgs.append(img)
                m = segment_masks(cam, poses[k], big, SEGMENTS)
                if cfg.column > 0:
                    m |= column_mask(cam, poses[k], cfg.column, cfg.floor_z - 0.05,
                                     float(poses[k][2]) + cfg.margin)
                excl.append(m)
            done += 1
            if progress is not None:
                progress(done, total)
        if not imgs:
            out.append((np.zeros((cam.height, cam.width, 3), np.uint8),
                        np.zeros((cam.height, cam.width), bool)))
            continue
        plate, votes = median_background(imgs, excl)
        known = votes >= cfg.min_votes
        if not known.all():
            plate = np.ascontiguousarray(cv2.inpaint(plate, (~known).view(np.uint8),
                                                     cfg.inpaint_px, cv2.INPAINT_TELEA))
        out.append((plate, known))
    return out


def column_mask(camera: Camera, pose: NDArray[np.float64], half_width: float, z0: float,
                z1: float) -> NDArray[np.bool_]:
    """Image ``(H, W)`` bool of the vertical box ``|x - x_p|, |y - y_p| <= half_width``,
    ``z0 <= z <= z1`` around the pelvis position of ``pose`` (world, m)."""
    from swarmcap.body import DOF

    x, y = float(pose[DOF["pelvis_tx"]]), float(pose[DOF["pelvis_ty"]])
    h = half_width
    corners = np.array([[x + a * h, y + b * h, z] for a in (-1, 1) for b in (-1, 1)
                        for z in (z0, z1)])
    uv = camera.project(corners)
    out = np.zeros((camera.height, camera.width), np.uint8)
    uv = uv[np.all(np.isfinite(uv), axis=1)]
    if len(uv) >= 3:
        hull = cv2.convexHull(np.round(uv * 4).astype(np.int32))
        cv2.fillConvexPoly(out, hull, 1, lineType=cv2.LINE_8, shift=2)
    return out.astype(bool)


class PlateCapture:
    """``capture`` whose :meth:`background` returns the given plates (one per camera),
    resized to the camera's image size when they differ; and, when ``shape`` is given, whose
    body is that one (a body estimated from the footage)."""

    def __init__(self, capture: CaptureLike, plates: Sequence[U8] | None,
                 shape: BodyShape | None = None) -> None:
        if plates is not None and len(plates) != len(capture.rig):
            raise ValueError(f"PlateCapture: {len(plates)} plates for {len(capture.rig)} cameras")
        self.base = capture
        self.plates = list(plates) if plates is not None else None
        if shape is not None:
            self.shape = shape

    def __getattr__(self, name: str) -> Any:
        return getattr(self.base, name)

    def background(self, cam: int | str) -> U8 | None:
        if self.plates is None:
            return self.base.background(cam)
        c = self.base.rig.names.index(cam) if isinstance(cam, str) else int(cam)
        plate = self.plates[c]
        w, h = self.base.rig[c].size
        if plate.shape[1] != w or plate.shape[0] != h:
            plate = np.ascontiguousarray(cv2.resize(plate, (w, h),
                                                    interpolation=cv2.INTER_LINEAR))
        return plate


def find_plates(source: Path, names: Sequence[str]) -> tuple[list[U8], Path]:
    """Plates named after the cameras: in a run folder (its last pass's rebuilt plates,
    ``background/pass<k>/``) or a folder of ``<cam>.png``.

    Raises
    ------
    InputError
        No such folder, or a camera without its plate (the message lists what is there).
    """
    from swarmcap.errors import InputError
    from swarmcap.io.images import read_image

    src = Path(source)
    folder = src
    if (src / "background").is_dir():
        passes = sorted((d for d in (src / "background").iterdir() if d.is_dir()),
                        key=lambda d: (len(d.name), d.name))
        folder = passes[-1] if passes else src / "background"
    if not folder.is_dir():
        raise InputError(f"--background-from {src}: not a folder of plates or a run folder")
    missing = [n for n in names if not (folder / f"{n}.png").is_file()]
    if missing:
        have = sorted(p.stem for p in folder.glob("*.png") if not p.stem.endswith("_unknown"))
        raise InputError(f"--background-from {folder}: no plate for camera {missing[0]!r} "
                         f"(plates there: {', '.join(have) or 'none'})")
    return [read_image(folder / f"{n}.png") for n in names], folder


def align_plate(plate: U8, frames: Sequence[U8]) -> tuple[U8, tuple[float, float]]:
    """``plate`` shifted onto the footage ``frames`` of the same camera (phase correlation of
    the plate with the frames' median; another trial of a session is often framed a few
    pixels apart), and padded or cropped to their size.

    Returns the aligned plate and the shift ``(dx, dy)`` [px] that was applied.
    """
    h, w = frames[0].shape[:2]
    p: Any = np.asarray(plate, np.uint8)
    if p.shape[:2] != (h, w):  # e.g. 1080 vs 1088 px wide: pad with the edge, or crop
        p = cv2.copyMakeBorder(p[:h, :w], 0, max(0, h - p.shape[0]), 0, max(0, w - p.shape[1]),
                               cv2.BORDER_REPLICATE)
    med = np.median(np.stack([np.asarray(f) for f in frames]), axis=0).astype(np.uint8)
    a = cv2.cvtColor(p, cv2.COLOR_BGR2GRAY).astype(np.float32)
    b = cv2.cvtColor(med, cv2.COLOR_BGR2GRAY).astype(np.float32)
    win = cv2.createHanningWindow((w, h), cv2.CV_32F)
    (dx, dy), _ = cv2.phaseCorrelate(a, b, win)
    M = np.array([[1, 0, dx], [0, 1, dy]], np.float32)
    out = cv2.warpAffine(p, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.ascontiguousarray(out), (float(dx), float(dy))


def plates_from_other_run(capture: CaptureLike, source: Path, n_frames: int = 9,
                          ) -> tuple[list[U8], dict[str, Any]]:
    """Clean plates for ``capture`` from another trial's run (``--background-from``): the
    plates found by :func:`find_plates`, each aligned onto this trial's footage
    (:func:`align_plate`).  Returns the plates (at ``capture``'s resolution) and a report."""
    plates, folder = find_plates(source, capture.rig.names)
    picks = sorted({int(round(v)) for v in np.linspace(0, capture.n_frames - 1,
                                                       min(n_frames, capture.n_frames))})
    out: list[U8] = []
    shifts: dict[str, list[float]] = {}
    for c, cam in enumerate(capture.rig):
        frames = [capture.frame(c, k) for k in picks]
        pl = plates[c]
        fh, fw = frames[0].shape[:2]
        if abs(pl.shape[1] / fw - 1) > 0.02 or abs(pl.shape[0] / fh - 1) > 0.02:
            pl = np.ascontiguousarray(cv2.resize(pl, (fw, fh), interpolation=cv2.INTER_LINEAR))
        al, sh = align_plate(pl, frames)
        out.append(al)
        shifts[cam.name] = [round(sh[0], 2), round(sh[1], 2)]
    return out, {"source": str(folder), "shift_px": shifts}
