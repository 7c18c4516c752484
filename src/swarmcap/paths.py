"""Names read from files that become paths: the one check that keeps them inside the output.

A camera called ``../../x`` in a calibration, a trial called ``/etc`` in a session, a marker
set or a motion named with a slash: every name that comes from the user's files and is used as
a file or folder name goes through :func:`check_name` (where it is read, so the message can name
the file) and, where it is joined to an output folder, through :func:`inside`.
"""

from __future__ import annotations

import os
from pathlib import Path

from swarmcap.errors import InputError

__all__ = ["MAX_NAME_CHARS", "check_name", "inside", "name_problem"]

MAX_NAME_CHARS = 200
"""Longest name accepted (file systems allow 255 bytes; suffixes are added to it)."""


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot be one component of a path, or None when it can.

    Refused: not a string, empty or blank, ``.`` and ``..``, a path separator (``/`` or
    ``\\``), a NUL or another control character, a drive prefix (``C:``), more than
    :data:`MAX_NAME_CHARS` characters.
    """
    if not isinstance(name, str):
        return f"is not text but {type(name).__name__}"
    if not name.strip():
        return "is empty"
    if name in (".", ".."):
        return "names a folder, not a file"
    if "/" in name or "\\" in name or (os.altsep and os.altsep in name):
        return "holds a path separator"
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in name):
        return "holds a control character"
    if len(name) >= 2 and name[1] == ":" and name[0].isalpha():
        return "starts with a drive letter"
    if len(name) > MAX_NAME_CHARS:
        return f"has {len(name)} characters (at most {MAX_NAME_CHARS})"
    return None


def check_name(name: object, what: str) -> str:
    """``name`` when it can be used as one file or folder name, else an :class:`InputError`.

    Parameters
    ----------
    name : object
        The name as read (a camera's, a trial's ...).
    what : str
        What it is and where it was read, for the message: ``"calibration X.toml: camera"``.

    Raises
    ------
    InputError
        ``"<what> '../x': holds a path separator; it would become a path outside the output
        (rename it)"``.
    """
    problem = name_problem(name)
    if problem is not None:
        raise InputError(f"{what} {name!r}: {problem}; such a name would become a path outside "
                         "the output (rename it)")
    assert isinstance(name, str)
    return name


def inside(root: str | os.PathLike[str], *names: str, what: str = "name") -> Path:
    """``root / name / ...`` after checking each name (:func:`check_name`) and that the result,
    with symbolic links resolved, stays under ``root``.

    Parameters
    ----------
    root : path-like
        The output folder.
    *names : str
        Path components from files (camera names, trial names, frame file names).
    what : str
        What the names are, for the message.

    Returns
    -------
    Path
        The joined path (not resolved).

    Raises
    ------
    InputError
        A name that is not a plain file name, or a path that leads outside ``root`` (through a
        symbolic link inside it).
    """
    base = Path(root)
    p = base
    for n in names:
        p = p / check_name(n, what)
    real_root = os.path.realpath(base)
    real = os.path.realpath(p)
    if os.path.commonpath([real_root, real]) != real_root:
        raise InputError(f"{what} {'/'.join(names)!r}: {p} leads outside {base} (through a "
                         "symbolic link); nothing is written there")
    return p
