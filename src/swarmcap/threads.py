"""numba's thread settings as a scoped setting: set for a block, restored after it.

One home for the rule used by the tracker (a whole run under the user's ``--threads``) and by
the fitness engine (an :meth:`~swarmcap.fitness.FitnessEngine.evaluate` call with another count).
Nothing in swarmcap changes numba's settings outside such a block.
"""

from __future__ import annotations

from types import TracebackType

import numba

__all__ = ["clamp_threads", "numba_threads"]


def clamp_threads(threads: int) -> int:
    """``threads`` clamped to 1 … ``NUMBA_NUM_THREADS`` (the pool numba started with)."""
    return max(1, min(int(threads), int(numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]


class numba_threads:  # lower case: used like a function, ``with numba_threads(2):``
    """Context manager: numba's thread count (and parallel chunk size) for one block.

    ``with numba_threads(n, chunksize=1): kernel(...)`` runs ``kernel`` with ``n`` threads
    handing out ``chunksize`` iterations of a ``prange`` at a time, and puts back the values it
    found on exit (also on an exception).  Both settings are numba's per-thread state: they
    apply to the calling Python thread only.  A setting already at the value asked for is
    neither set nor restored (each numba call costs about a microsecond, and the engine enters
    this on every evaluate).

    Parameters
    ----------
    threads : int or None
        Threads for the block, clamped to 1 … ``NUMBA_NUM_THREADS``; None leaves the count.
    chunksize : int, optional
        ``numba.set_parallel_chunksize`` for the block (0: numba's default scheduling); left
        as found when None.

    The ``with`` statement yields the thread count in force inside the block.
    """

    __slots__ = ("threads", "chunksize", "_saved")

    def __init__(self, threads: int | None, chunksize: int | None = None) -> None:
        self.threads = None if threads is None else clamp_threads(threads)
        self.chunksize = chunksize
        self._saved: tuple[int, int] | None = None

    def __enter__(self) -> int:
        if self._saved is not None:
            raise RuntimeError("numba_threads is not reentrant: make one per with-block")
        threads = numba.get_num_threads()
        chunksize = numba.get_parallel_chunksize()
        self._saved = (threads, chunksize)
        if self.threads is not None and self.threads != threads:
            numba.set_num_threads(self.threads)
        if self.chunksize is not None and self.chunksize != chunksize:
            numba.set_parallel_chunksize(self.chunksize)
        return int(numba.get_num_threads())

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._saved is None:
            raise RuntimeError("numba_threads: exit without enter")
        threads, chunksize = self._saved
        self._saved = None
        if self.chunksize is not None and self.chunksize != chunksize:
            numba.set_parallel_chunksize(chunksize)
        if self.threads is not None and self.threads != threads:
            numba.set_num_threads(threads)
