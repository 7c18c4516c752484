"""The :class:`Motion` record: a subject's tracker poses and extra freedoms over time.

Kept apart from :mod:`swarmcap.synth.motion` (procedural gait, resampling, choosing a source)
so that :mod:`swarmcap.synth.motion_files`, which builds motions from files, and that module
can both use it without importing each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import N_DOF, BodyShape

if TYPE_CHECKING:
    from swarmcap.io.markers import MarkerData

__all__ = ["EXTRA", "EXTRA_DOFS", "N_EXTRA", "Motion"]

FloatArray = NDArray[np.float64]

EXTRA_DOFS: tuple[str, ...] = (
    "ankle_l_flexion", "ankle_r_flexion", "wrist_l_flexion", "wrist_r_flexion",
    "spine_bend", "neck_bend", "spine_lateral_bend",
)
"""Freedoms the renderer's body has and the tracker lacks (rad); see
:mod:`swarmcap.synth.surface` for their conventions.  ``spine_lateral_bend`` is the IK's
(:mod:`swarmcap.ik.model`): the torso's third rotation at the lumbar joint."""
EXTRA = {n: i for i, n in enumerate(EXTRA_DOFS)}
N_EXTRA = len(EXTRA_DOFS)



@dataclass(frozen=True, eq=False)
class Motion:
    """A motion for one subject.

    Attributes
    ----------
    poses : ndarray, shape (T, 26)
        Tracker DOFs per frame (m, rad), order of :data:`swarmcap.body.DOF_NAMES`.
    extra : ndarray, shape (T, 7)
        :data:`EXTRA_DOFS` per frame (rad), 0 where the source has none.
    fps : float
        Frame rate [Hz].
    shape : BodyShape
        The subject's cuboid-model dimensions (the ones ``poses`` are meant for).
    markers : MarkerData, optional
        Recorded markers (world, m) when the motion was driven by markers, at ``fps``.
    source : str
        Where the motion came from (for messages and capture.toml).
    """

    poses: FloatArray
    extra: FloatArray
    fps: float
    shape: BodyShape
    markers: MarkerData | None = None
    source: str = ""

    def __post_init__(self) -> None:
        q = np.array(self.poses, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != N_DOF:
            raise ValueError(f"Motion.poses must be (T, {N_DOF}), got {np.shape(self.poses)}")
        e = np.array(self.extra, dtype=np.float64)
        if e.shape != (q.shape[0], N_EXTRA):
            raise ValueError(f"Motion.extra must be ({q.shape[0]}, {N_EXTRA}), got {e.shape}")
        if not (float(self.fps) > 0 and math.isfinite(float(self.fps))):
            raise ValueError(f"Motion.fps must be positive, got {self.fps}")
        for name, arr in (("poses", q), ("extra", e)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "fps", float(self.fps))

    @property
    def n_frames(self) -> int:
        return int(self.poses.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last frame [s]."""
        return (self.n_frames - 1) / self.fps
