"""Reading a text file from the field: one rule for the messages of every reader.

Each reader of ``io/`` names what it expected (``"capture.toml"``, ``"TRC"``, ``"poses"``) and
gets an :class:`~swarmcap.errors.InputError` (or the subclass it asks for) that names the file
and the problem, never an ``OSError`` or ``UnicodeDecodeError`` traceback.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError

__all__ = ["parse_toml", "read_bytes", "read_text", "read_text_lenient"]

PathLike = str | os.PathLike[str]


def read_bytes(path: PathLike, what: str, error: type[InputError] = InputError) -> bytes:
    """The bytes of ``path``; ``error`` naming it when missing, a folder or unreadable."""
    p = Path(path)
    try:
        return p.read_bytes()
    except FileNotFoundError:
        raise error(f"{p}: cannot read {what}: not found") from None
    except IsADirectoryError:
        raise error(f"{p}: cannot read {what}: is a folder") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror or exc})") from None


def read_text(path: PathLike, what: str, *, encoding: str = "utf-8",
              error: type[InputError] = InputError) -> str:
    """The text of ``path`` decoded strictly (``utf-8``, ``utf-8-sig`` or ``ascii``).

    Raises
    ------
    InputError (or ``error``)
        Missing, a folder, unreadable, or not text in that encoding (the byte offset given).
    """
    data = read_bytes(path, what, error)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        label = "ASCII" if encoding == "ascii" else "UTF-8"
        raise error(f"{Path(path)}: cannot read {what}: not {label} text "
                    f"(byte {exc.start})") from None


def read_text_lenient(path: PathLike, what: str,
                      error: type[InputError] = InputError) -> str:
    """The text of ``path`` as UTF-8 with undecodable bytes replaced (files written by other
    tools in other code pages); a file holding NUL bytes is refused as not text."""
    data = read_bytes(path, what, error)
    if b"\x00" in data:
        raise error(f"{Path(path)}: not a {what} text file (holds NUL bytes)")
    return data.decode("utf-8", errors="replace")


def parse_toml(path: PathLike, what: str, error: type[InputError] = InputError
               ) -> dict[str, Any]:
    """Parse a TOML file; every failure (unreadable, not UTF-8, bad syntax) is ``error``."""
    text = read_text(path, what, error=error)
    try:
        return tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError, or an integer of more than 4300 digits
        raise error(f"{Path(path)}: not valid TOML: {' '.join(str(exc).split())[:300]}"
                    ) from None
    except RecursionError:
        raise error(f"{Path(path)}: not valid TOML: nested too deeply") from None
