"""A capture seen at a lower working resolution (frames resized, intrinsics scaled).

Real footage is often 1080×1920 or 4K; the cues and the fitness cost grow with the image rows,
and a silhouette 800 px tall tells the tracker little more than one 400 px tall.  The tracker
therefore works at a resolution whose larger side is at most :data:`WORK_MAX_SIDE` px (by
default; ``--work-scale`` chooses), by halving: :func:`auto_scale`.  Every result is in metres
in the world, so nothing downstream changes; overlays are drawn at the working size.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError

WORK_MAX_SIDE = 1280
"""Largest image side [px] the tracker works at with ``work_scale = "auto"``."""


def auto_scale(sizes: list[tuple[int, int]], max_side: int = WORK_MAX_SIDE) -> float:
    """The largest ``1 / 2**k`` that brings every camera's larger side to ``max_side`` or less."""
    s = 1.0
    big = max(max(w, h) for w, h in sizes)
    while big * s > max_side and s > 1 / 16:
        s /= 2.0
    return s


def _size(size: tuple[int, int], s: float) -> tuple[int, int]:
    return max(8, int(round(size[0] * s))), max(8, int(round(size[1] * s)))


class ScaledCapture:
    """``capture`` with every frame, plate and truth image resized by ``scale`` and the rig's
    intrinsics scaled to match (:meth:`swarmcap.camera.Rig.with_size` per camera).

    Everything else (``root``, ``info``, ``shape``, ``n_frames``, ``initial_pose``, truth poses
    and markers) is the capture's own.
    """

    def __init__(self, capture: Any, scale: float) -> None:
        if not 0.0 < scale <= 1.0:
            raise InputError(f"--work-scale must be in (0, 1], got {scale}")
        self.base = capture
        self.scale = float(scale)
        from swarmcap.camera import Rig

        self.rig = Rig(tuple(c.with_size(_size(c.size, scale)) for c in capture.rig),
                       capture.rig.source)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.base, name)

    def _resize(self, img: NDArray[np.uint8] | None, c: int, nearest: bool = False,
                ) -> NDArray[np.uint8] | None:
        if img is None:
            return None
        w, h = self.rig[c].size
        if img.shape[1] == w and img.shape[0] == h:
            return img
        return np.ascontiguousarray(cv2.resize(
            img, (w, h), interpolation=cv2.INTER_NEAREST if nearest else cv2.INTER_AREA))

    def _index(self, cam: int | str) -> int:
        return self.rig.names.index(cam) if isinstance(cam, str) else int(cam)

    def frame(self, cam: int | str, i: int) -> NDArray[np.uint8]:
        c = self._index(cam)
        out = self._resize(self.base.frame(c, i), c)
        assert out is not None
        return out

    def frames(self, i: int) -> list[NDArray[np.uint8]]:
        return [self.frame(c, i) for c in range(len(self.rig))]

    def background(self, cam: int | str) -> NDArray[np.uint8] | None:
        c = self._index(cam)
        return self._resize(self.base.background(c), c)

    def truth_mask(self, cam: int | str, i: int) -> NDArray[np.bool_] | None:
        c = self._index(cam)
        m = self.base.truth_mask(c, i)
        if m is None:
            return None
        r = self._resize(m.astype(np.uint8), c, nearest=True)
        return None if r is None else r.astype(bool)

    def truth_parts(self, cam: int | str, i: int) -> NDArray[np.uint8] | None:
        c = self._index(cam)
        return self._resize(self.base.truth_parts(c, i), c, nearest=True)

    def truth_shadow(self, cam: int | str, i: int) -> NDArray[np.bool_] | None:
        c = self._index(cam)
        m = self.base.truth_shadow(c, i)
        if m is None:
            return None
        r = self._resize(m.astype(np.uint8), c, nearest=True)
        return None if r is None else r.astype(bool)

    def __repr__(self) -> str:
        return f"ScaledCapture({self.base!r}, scale={self.scale:g})"


def working_capture(capture: Any, scale: float | str = "auto") -> Any:
    """``capture`` at the tracker's working resolution (itself when the scale is 1)."""
    if scale == "auto":
        s = auto_scale([c.size for c in capture.rig])
    else:
        s = float(scale)
    return capture if s == 1.0 else ScaledCapture(capture, s)
