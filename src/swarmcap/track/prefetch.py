"""Frame prefetching: the next frame's images are decoded in a background thread while the
current frame is optimised (decoding releases the GIL; results do not depend on it)."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from types import TracebackType

import numpy as np
from numpy.typing import NDArray

Images = list[NDArray[np.uint8] | None]
"""One frame: an image per camera (rig order), None where unreadable."""


class FramePrefetcher:
    """Read frames ``first, first+1, …, stop−1`` one ahead, in a reading thread.

    Parameters
    ----------
    read : callable
        ``read(t) -> Images``.
    first, stop : int
        The frames to read (``stop`` exclusive).

    Use as a context manager (the thread is shut down on exit, pending reads cancelled);
    :meth:`get` must be called with ``first``, ``first+1``, … in order.
    """

    def __init__(self, read: Callable[[int], Images], first: int, stop: int) -> None:
        self.read, self.stop = read, stop
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="swarmcap-frames")
        self._next = first
        self._pending: Future[Images] | None = (self._pool.submit(read, first)
                                                if first < stop else None)

    def get(self, t: int) -> Images:
        """The images of frame ``t`` (the next one in order); starts reading ``t + 1``."""
        if self._pending is None or t != self._next:
            raise RuntimeError(f"frame {t} asked for out of order (next: {self._next}, "
                               f"stop: {self.stop})")
        images = self._pending.result()
        self._next = t + 1
        self._pending = (self._pool.submit(self.read, t + 1) if t + 1 < self.stop else None)
        return images

    def close(self) -> None:
        """Stop the reading thread (a pending read is cancelled or waited for)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending = None

    def __enter__(self) -> FramePrefetcher:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
