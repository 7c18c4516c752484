"""Person segmentation by a learned model: the foreground where no clean plate exists.

Without an image of the empty scene, a background has to be estimated from the footage, and
a person who stands still (the standing leg of a balance, a static trial) *is* that
background (see :mod:`swarmcap.track.passes`).  A learned person segmenter does not have this
failure: it finds the person in each image on its own.  Foreground method ``"segment"``
(:class:`swarmcap.cues.background.ForegroundConfig`) runs, per camera image:

1. the region of interest: the projected predicted pose's bounding box grown by
   ``CueConfig.roi_pad`` (the whole image without a pose), so that bystanders elsewhere in the
   room are not segmented;
2. MediaPipe's BlazePose GHUM pose model with its segmentation output (``mediapipe``'s legacy
   ``solutions.pose``, ``model_complexity`` 1, the "full" model that ships inside the
   ``mediapipe`` wheel: nothing is downloaded) on that crop, as a single image
   (``static_image_mode``: every frame on its own, so a mask does not depend on which frames
   were processed before it, and the cue cache stays valid);
3. the per-pixel person probability thresholded at ``segment_threshold``.

The model is an optional dependency: ``pip install 'swarmcap[segment]'`` (MediaPipe 0.10.14,
the last release that bundles the model; Apache 2.0).  :func:`segmenter_available` says
whether it is installed; ``swarmcap track`` picks this method by itself for footage without a
clean plate when it is (``ForegroundConfig.auto_segment``) and records it in ``run.toml``.

Reference: Bazarevsky et al., *BlazePose: On-device Real-time Body Pose tracking*, CVPR
Workshop on Computer Vision for AR/VR, 2020; Xu et al., *GHUM & GHUML: Generative 3D Human
Shape and Articulated Pose Models*, CVPR 2020.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import warnings
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["PersonSegmenter", "segmenter_available", "SEGMENTER_NAME"]

SEGMENTER_NAME = "MediaPipe BlazePose GHUM (full) segmentation"
"""What ``run.toml`` records as the foreground of method ``"segment"``."""

_LOCK = threading.Lock()


def _pose_module() -> Any | None:
    """``mediapipe.solutions.pose`` or None when MediaPipe (with its bundled model) is absent."""
    import importlib.util

    if importlib.util.find_spec("mediapipe") is None:
        return None
    try:
        with _LOCK:
            # MediaPipe's C++ logging (glog/absl) and protobuf's deprecation notes are noise
            # to a user: errors only
            os.environ.setdefault("GLOG_minloglevel", "2")
            os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
            warnings.filterwarnings("ignore", message=r"SymbolDatabase\.GetPrototype",
                                    category=UserWarning)
            import mediapipe as mp  # type: ignore[import-not-found,unused-ignore]

            return mp.solutions.pose
    except Exception:  # noqa: BLE001 - not installed, or a build without the solutions API
        return None


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 for a moment: MediaPipe's C++ side (absl logging, TFLite)
    prints warnings when a graph starts that say nothing to a user and cannot be switched
    off from Python."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def segmenter_available() -> bool:
    """Whether the person segmenter can run (MediaPipe with ``solutions.pose`` installed)."""
    return _pose_module() is not None


class PersonSegmenter:
    """Person probability of one camera's images (one MediaPipe graph, used by one thread at a
    time: calls are serialised).

    Parameters
    ----------
    complexity : {0, 1}
        BlazePose model: 0 "lite", 1 "full" (both ship with the wheel).
    """

    def __init__(self, complexity: int = 1) -> None:
        pose = _pose_module()
        if pose is None:
            raise RuntimeError("the person segmenter needs MediaPipe: pip install "
                               "'swarmcap[segment]'")
        if complexity not in (0, 1):
            raise ValueError(f"segment complexity must be 0 or 1, got {complexity}")
        with _LOCK, _quiet_stderr():
            self._graph = pose.Pose(static_image_mode=True, model_complexity=int(complexity),
                                    enable_segmentation=True, smooth_segmentation=False,
                                    min_detection_confidence=0.5)
        self._lock = threading.Lock()
        self._started = False

    def probability(self, image: NDArray[np.uint8],
                    roi: tuple[int, int, int, int] | None = None) -> NDArray[np.float32]:
        """Person probability ``(H, W)`` in [0, 1] of a BGR image ``(H, W, 3)``; 0 outside
        ``roi = (x0, y0, x1, y1)`` when given, and everywhere when no person is found."""
        H, W = image.shape[:2]
        x0, y0, x1, y1 = roi if roi is not None else (0, 0, W, H)
        out = np.zeros((H, W), np.float32)
        if x1 - x0 < 8 or y1 - y0 < 8:
            return out
        rgb = cv2.cvtColor(np.ascontiguousarray(image[y0:y1, x0:x1]), cv2.COLOR_BGR2RGB)
        with self._lock:
            if not self._started:  # the graph's first run prints its start-up notes
                with _LOCK, _quiet_stderr():
                    res = self._graph.process(rgb)
                self._started = True
            else:
                res = self._graph.process(rgb)
        seg = getattr(res, "segmentation_mask", None)
        if seg is not None:
            out[y0:y1, x0:x1] = np.clip(np.asarray(seg, np.float32), 0.0, 1.0)
        return out

    def close(self) -> None:
        """Release the graph (idempotent)."""
        g, self._graph = getattr(self, "_graph", None), None
        if g is not None:
            g.close()
