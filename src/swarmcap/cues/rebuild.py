"""Clean plates rebuilt from the footage and the tracked poses, for captures without one.

Without a clean plate the tracker's first pass compares each frame with the temporal median
of the footage; wherever the person stands still (a standing leg, a trunk that barely moves)
that median *is* the person, and the person is lost there.  Once a pass has tracked the
person, each camera's background is rebuilt (:func:`plates_from_poses`):

1. for a sample of the tracked frames, the body at its tracked pose is drawn with every
   cuboid grown by ``margin`` metres (and the shins by a foot: the cuboid body has none),
   which covers the real body and the pose error;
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
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import SEG, SEGMENTS, BodyShape
from swarmcap.cues.background import median_background
from swarmcap.cues.skin import segment_masks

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
    """

    margin: float = 0.10
    foot: float = 0.22
    max_frames: int = 60
    min_votes: int = 3
    inpaint_px: int = 5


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


def plates_from_poses(capture: Any, frames: Sequence[int], poses: NDArray[np.float64],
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
                excl.append(segment_masks(cam, poses[k], big, SEGMENTS))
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


class PlateCapture:
    """``capture`` whose :meth:`background` returns the given plates (one per camera)."""

    def __init__(self, capture: Any, plates: Sequence[U8]) -> None:
        if len(plates) != len(capture.rig):
            raise ValueError(f"PlateCapture: {len(plates)} plates for {len(capture.rig)} cameras")
        self.base = capture
        self.plates = list(plates)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.base, name)

    def background(self, cam: int | str) -> U8 | None:
        c = self.base.rig.names.index(cam) if isinstance(cam, str) else int(cam)
        return self.plates[c]
