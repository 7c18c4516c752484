"""A Ctrl-C or SIGTERM that must not be lost.

The CLI's signal handlers raise ``KeyboardInterrupt`` where the main thread is, and also note
the request here.  Python cannot raise out of a ctypes callback: an interrupt that lands while
numba compiles a kernel (llvmlite calls back into Python) is printed as "Exception ignored"
and swallowed, and the run would go on to the end.  The frame loops call :func:`check` between
frames, which raises the noted interrupt there, so the checkpoint is saved as for any other.
"""

from __future__ import annotations

__all__ = ["check", "clear", "pending", "request"]

_pending = False


def request() -> None:
    """Note an interrupt (called by the signal handlers, before they raise)."""
    global _pending
    _pending = True


def pending() -> bool:
    """Whether an interrupt was noted and not yet handled."""
    return _pending


def clear() -> None:
    """Forget a noted interrupt (it is being handled, or a new run begins)."""
    global _pending
    _pending = False


def check() -> None:
    """Raise ``KeyboardInterrupt`` for an interrupt noted but swallowed on its way."""
    if _pending:
        clear()
        raise KeyboardInterrupt
