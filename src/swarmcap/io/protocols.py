"""What the pipeline reads from a capture: :class:`CaptureLike` (a structural type; the tracker
extends it as :class:`swarmcap.track.protocols.TrackCapture`).

:class:`swarmcap.io.capture.Capture`, :class:`swarmcap.io.parsec_capture.ParsecCapture` and
the wrappers of :mod:`swarmcap.cues.rebuild` all satisfy it.  Optional members are looked up
with ``getattr`` by the code that needs them and listed here for reference:

- ``shape`` (:class:`swarmcap.body.BodyShape`): the body, for pose priors and skin learning;
- ``initial_pose`` (ndarray (26,) or None): the pose skin is learned at;
- ``root`` (path): for messages;
- ``given_foreground(cam, frame) -> (H, W) bool``: the capture's own masks (method ``"given"``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from swarmcap.camera import Rig

GivenForeground = Callable[[int, int], NDArray[np.bool_] | None]
"""``given_foreground(cam, frame)``: a capture's own foreground mask of one view."""


class CaptureLike(Protocol):
    """Cameras and frames of a capture, as the cue extractor reads them."""

    @property
    def rig(self) -> Rig:
        """The calibrated cameras, in the order of the camera indices."""
        ...

    @property
    def n_frames(self) -> int:
        """Number of frames of every camera."""
        ...

    def frame(self, cam: int | str, i: int) -> NDArray[np.uint8]:
        """Image ``i`` of camera ``cam`` (BGR or grey uint8); raises when unreadable."""
        ...

    def background(self, cam: int | str) -> NDArray[np.uint8] | None:
        """The clean plate of camera ``cam``, or None when there is none."""
        ...
