"""numba's thread count as a scoped setting: set for a block, restored after it."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


def clamp_threads(threads: int) -> int:
    """``threads`` clamped to 1..``NUMBA_NUM_THREADS`` (the pool numba started with)."""
    import numba

    return max(1, min(int(threads), int(numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]


@contextmanager
def numba_threads(threads: int | None) -> Iterator[int]:
    """Run the block with ``numba.set_num_threads(threads)``, then restore the previous count.

    Parameters
    ----------
    threads : int or None
        Threads for numba's parallel kernels, clamped to 1..``NUMBA_NUM_THREADS``; None leaves
        the current count.

    Yields
    ------
    int
        The thread count in force inside the block.
    """
    import numba

    previous = int(numba.get_num_threads())
    if threads is None:
        yield previous
        return
    numba.set_num_threads(clamp_threads(threads))
    try:
        yield int(numba.get_num_threads())
    finally:
        numba.set_num_threads(previous)
