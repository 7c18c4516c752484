"""Frame ranges (``--frames A:B``) and numeric option ranges, one rule for every command."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

from swarmcap.errors import InputError


def parse_range(text: str | None) -> tuple[int | None, int | None]:
    """``--frames A:B`` → ``(A, B)`` (B exclusive; either may be empty); None → (None, None).

    A single number ``A`` means that one frame.  Negative or reversed ranges are refused.
    """
    if text is None or not text.strip():
        return None, None
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            lo = int(a) if a.strip() else 0
            hi = int(b) if b.strip() else None
        else:
            lo = int(text)
            hi = lo + 1
    except ValueError:
        raise InputError(f"--frames: expected A:B (B exclusive), got {text!r}") from None
    if lo < 0 or (hi is not None and hi <= lo):
        raise InputError(f"--frames {text!r}: expected 0 <= A < B")
    return lo, hi


def resolve_range(start: int | None, stop: int | None, n: int, where: str) -> range:
    """The frames of ``--frames start:stop`` in a capture of ``n`` frames.

    A range that starts past the end is refused; one that ends past it is cut at the end with
    one warning (the same rule for every command).
    """
    lo = 0 if start is None else int(start)
    hi = n if stop is None else int(stop)
    if lo >= n:
        raise InputError(f"--frames {lo}:{'' if stop is None else stop}: no frame of {where} in "
                         f"it ({where} has frames 0..{n - 1})")
    if hi > n:
        warnings.warn(f"--frames {lo}:{hi}: {where} has {n} frames; using frames {lo}..{n - 1}",
                      stacklevel=2)
        hi = n
    return range(lo, hi)


def check_range(option: str, value: float, lo: float, hi: float) -> None:
    """InputError unless ``lo <= value <= hi`` (NaN and infinities fail)."""
    if not (math.isfinite(value) and lo <= value <= hi):
        raise InputError(f"{option} must be a number in {lo:g}..{hi:g}, got {value}")


def ranges_text(frames: Sequence[int], most: int | None = None) -> str:
    """``"3-7, 12, 20-21"`` for sorted frame numbers (the first ``most`` runs, then "…")."""
    out: list[str] = []
    if not len(frames):
        return ""
    vals = [int(v) for v in frames]
    start = prev = vals[0]
    for i in [*vals[1:], None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    if most is not None and len(out) > most:
        return ", ".join(out[:most]) + " …"
    return ", ".join(out)
