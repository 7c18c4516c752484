"""Output locations: checked before the work, whole or absent after it.

The rules every command follows (README, "Errors"):

- :func:`check_writable` runs before any work: the path must not be a file where a folder is
  wanted (or a folder where a file is wanted), no part of it may be a file, and the nearest
  existing folder must take a small test file (read-only file systems, permissions and a full
  disk are found here, not after an hour of tracking).
- A folder output that exists and is not empty is refused unless the user says ``--force``
  (it is cleared — only when it looks like one of ours) or ``--resume``.
- :func:`staged_folder` builds a folder output in a hidden sibling and renames it into place at
  the end, so an interrupted or failed command leaves no half-made folder (and a ``--force``
  run keeps the old folder until the new one is whole).

Every failure is an :class:`~swarmcap.errors.InputError` naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from collections.abc import Iterator, Sequence
from pathlib import Path

from swarmcap.errors import InputError

PROBE_BYTES = 64 * 1024
"""Size of the test file written by :func:`check_writable` (a disk with less free is full)."""


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def check_writable(path: str | os.PathLike[str], *, folder: bool, what: str = "output") -> Path:
    """Check that ``path`` can be written, before any work is done; nothing is created.

    Parameters
    ----------
    path : path-like
        The output folder (``folder=True``) or file.
    folder : bool
        Whether a folder (True) or a file (False) is to be written there.
    what : str
        Name of the option for messages (``--out``, ``--json`` ...).

    Returns
    -------
    Path

    Raises
    ------
    InputError
        Naming the path: a file where a folder is wanted or the reverse, a file among its
        parents, a read-only or full file system, no permission.
    """
    p = Path(path)
    if folder and p.exists() and not p.is_dir():
        raise InputError(f"{what} {p}: exists and is not a folder")
    if not folder and p.is_dir():
        raise InputError(f"{what} {p}: is a folder; give a file name")
    anc = _nearest_existing(p.parent if not folder else p)
    if anc.exists() and not anc.is_dir():
        raise InputError(f"{what} {p}: {anc} is a file, so nothing can be created under it")
    if not anc.exists():  # pragma: no cover - even the root is missing
        raise InputError(f"{what} {p}: no existing folder above it")
    probe = anc / f".swarmcap-write-test-{os.getpid()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.write(fd, b"\0" * PROBE_BYTES)
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        reason = {errno.EROFS: "read-only file system", errno.ENOSPC: "no space left on device",
                  errno.EDQUOT: "disk quota exceeded", errno.EACCES: "permission denied",
                  errno.EPERM: "permission denied"}.get(exc.errno or 0, exc.strerror or str(exc))
        raise InputError(f"{what} {p}: cannot write in {anc} ({reason})") from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return p


def is_empty_dir(path: Path) -> bool:
    """True when ``path`` does not exist or is an empty folder."""
    return not path.exists() or (path.is_dir() and not any(path.iterdir()))


def prepare_folder(path: str | os.PathLike[str], *, force: bool, resume: bool = False,
                   ours: Sequence[str] = (), what: str = "--out", kind: str = "folder") -> Path:
    """Check a folder output and make it ready: refuse a non-empty folder unless ``force``
    (it is cleared, if it holds one of the ``ours`` entries) or ``resume`` (it is kept).

    Call after every input was validated: on a refusal nothing has been changed.

    Parameters
    ----------
    path : path-like
    force : bool
        Clear a non-empty folder that looks like ours.
    resume : bool
        Keep the folder as it is (the caller continues what is in it).
    ours : sequence of str
        Names of files/folders of which one marks the folder as made by this command.
    what, kind : str
        Option and kind of folder for messages (``--out``, ``run folder``).

    Returns
    -------
    Path
        The folder (created when it did not exist).
    """
    p = check_writable(path, folder=True, what=what)
    if not is_empty_dir(p) and not resume:
        if not force:
            raise InputError(f"{what} {p}: the {kind} exists and is not empty (use --force to "
                             "replace it" + (", or --resume to continue it)" if kind == "run "
                             "folder" else ")"))
        if ours and not any((p / name).exists() for name in ours):
            raise InputError(f"{what} {p}: not a {kind} made by swarmcap (none of "
                             f"{', '.join(ours)} in it); refusing to clear it with --force")
        clear_folder(p)
    p.mkdir(parents=True, exist_ok=True)
    return p


def clear_folder(path: Path) -> None:
    """Remove everything inside ``path`` (the folder itself stays)."""
    for child in path.iterdir():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()


@contextlib.contextmanager
def staged_folder(final: str | os.PathLike[str], *, force: bool, ours: Sequence[str] = (),
                  what: str = "--out", kind: str = "folder") -> Iterator[Path]:
    """Build a folder output in a hidden sibling; rename it to ``final`` when the block ends.

    On an exception (including Ctrl-C) the sibling is removed and ``final`` is left as it was.
    An existing non-empty ``final`` is refused unless ``force`` (and it holds one of ``ours``);
    it is then replaced only once the new folder is whole.

    Yields
    ------
    Path
        The staging folder to write into.
    """
    p = check_writable(final, folder=True, what=what)
    if not is_empty_dir(p):
        if not force:
            raise InputError(f"{what} {p}: the {kind} exists and is not empty (use --force to "
                             "replace it)")
        if ours and not any((p / name).exists() for name in ours):
            raise InputError(f"{what} {p}: not a {kind} made by swarmcap (none of "
                             f"{', '.join(ours)} in it); refusing to replace it with --force")
    p.parent.mkdir(parents=True, exist_ok=True)
    stage = p.parent / f".{p.name}.partial-{os.getpid()}"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir()
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = p.parent / f".{p.name}.old-{os.getpid()}"
    try:
        if p.exists():
            os.replace(p, old)
        os.replace(stage, p)
    except OSError:
        shutil.rmtree(stage, ignore_errors=True)
        if old.exists() and not p.exists():
            os.replace(old, p)
        raise
    if old.exists():
        shutil.rmtree(old, ignore_errors=True)
