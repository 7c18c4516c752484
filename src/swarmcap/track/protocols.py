"""What the tracker needs of a capture (structural types: a folder, a scaled or re-plated view,
a PARSEC sequence all fit)."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape
from swarmcap.io.protocols import CaptureLike


class CaptureInfoLike(Protocol):
    """The subject and timing facts of a capture (:class:`swarmcap.io.capture.CaptureInfo`)."""

    @property
    def fps(self) -> float: ...

    @property
    def mass(self) -> float | None: ...

    @property
    def sex(self) -> str: ...

    @property
    def height_source(self) -> str: ...


class TrackCapture(CaptureLike, Protocol):
    """A capture as :func:`swarmcap.track.track` reads it (:class:`swarmcap.io.capture.Capture`,
    :class:`swarmcap.io.scaled.ScaledCapture`, :class:`swarmcap.cues.rebuild.PlateCapture`,
    :class:`swarmcap.io.parsec_capture.ParsecCapture`): the cue extractor's
    :class:`~swarmcap.io.protocols.CaptureLike` (rig, frames, plates) and the subject."""

    @property
    def root(self) -> Path: ...

    @property
    def info(self) -> CaptureInfoLike: ...

    @property
    def shape(self) -> BodyShape: ...

    @property
    def initial_pose(self) -> NDArray[np.float64] | None: ...

    def truth_poses(self) -> NDArray[np.float64] | None:
        """Ground-truth poses ``(T, 26)``, None when there are none."""
        ...
