"""Reading a text file from the field: one rule for the messages of every reader.

Each reader of ``io/`` names what it expected (``"capture.toml"``, ``"TRC"``, ``"poses"``) and
gets an :class:`~swarmcap.errors.InputError` (or the subclass it asks for) that names the file
and the problem, never an ``OSError`` or ``UnicodeDecodeError`` traceback.  Every input file
is checked to be a regular file before it is opened (:func:`check_regular_file`, also for the
readers of images, videos and C3D files): a named pipe or a device is refused, never waited on.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError

__all__ = ["check_regular_file", "given", "parse_toml", "read_bytes", "read_text",
           "read_text_lenient"]

PathLike = str | os.PathLike[str]
_NONBLOCK: int = getattr(os, "O_NONBLOCK", 0)


def _not_regular(p: Path, mode: int, what: str) -> str:
    """The message for ``p``, whose ``stat`` mode ``mode`` is not a regular file's."""
    if stat.S_ISDIR(mode):
        return f"{p}: cannot read {what}: is a folder"
    kind = ("a named pipe (FIFO)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a plain file")
    return (f"{p}: cannot read {what}: it is {kind}, not a regular file (a pipe or device "
            "can block or never end; save the data to a file first)")


def check_regular_file(path: PathLike, what: str, error: type[InputError] = InputError
                       ) -> Path:
    """``path`` as a :class:`~pathlib.Path` when it is a regular file (or a link to one).

    Every reader of an input file calls this (or :func:`read_bytes`, which does) before it
    opens the file: opening a named pipe nobody writes to blocks forever, and a device such as
    ``/dev/zero`` never ends.  Only the file's metadata is read (``stat``), never its data.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should hold, for the message (``"TRC"``, ``"image"``, ``"video"``).
    error : type of InputError
        The exception raised.

    Returns
    -------
    Path

    Raises
    ------
    InputError (or ``error``)
        Missing, a folder, a named pipe, socket or device, or its metadata unreadable.
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise error(f"{p}: cannot read {what}: not found") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror or exc})") from None
    if not stat.S_ISREG(mode):
        raise error(_not_regular(p, mode, what))
    return p


def given(path: PathLike) -> bool:
    """Whether anything is at ``path``: a file, a folder, a pipe or a dangling link.

    For optional inputs (``initial_pose.toml``, a clean plate, truth files): what is there is
    then read, and refused when it is not a regular file, rather than taken for absent as
    ``Path.is_file`` would (a named pipe in its place would be skipped without a word).
    """
    p = Path(path)
    return p.exists() or p.is_symlink()


def read_bytes(path: PathLike, what: str, error: type[InputError] = InputError) -> bytes:
    """The bytes of ``path``; ``error`` naming it when missing, a folder, not a regular file
    (a named pipe or device: refused without blocking) or unreadable."""
    p = check_regular_file(path, what, error)
    try:
        # O_NONBLOCK: should the path have become a pipe since the check, opening it does
        # not wait for a writer (and fstat below refuses it)
        fd = os.open(p, os.O_RDONLY | _NONBLOCK)
    except FileNotFoundError:
        raise error(f"{p}: cannot read {what}: not found") from None
    except IsADirectoryError:
        raise error(f"{p}: cannot read {what}: is a folder") from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(_not_regular(p, mode, what))
        if _NONBLOCK:
            os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as fh:
            return fh.read()
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror or exc})") from None
    finally:
        os.close(fd)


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
