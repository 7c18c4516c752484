"""Output locations: checked before the work, whole or absent after it, and never the user's.

The rules every command follows (README, "Errors, exit codes and output folders"):

- :func:`check_writable` runs before any work: the path must not be a file where a folder is
  wanted (or a folder where a file is wanted), no part of it may be a file, and the nearest
  existing folder must take a small test file (read-only file systems, permissions and a full
  disk are found here, not after an hour of tracking).
- Every folder swarmcap writes holds a manifest (:data:`MANIFEST`) of the files it wrote
  there.  A folder output that exists and is not empty is refused unless the user says
  ``--resume`` (it is kept) or ``--force``: then only the files of the manifest are removed,
  and only when nothing else is in the folder (the user's notes, an input, anything swarmcap
  did not write stop it, named in the message).  A folder without a manifest is never
  cleared.
- :func:`check_apart` refuses an output folder that is, or holds, one of the command's inputs.
- One writer per output folder: :func:`writing` holds a lock file beside it (``.NAME.lock``,
  with the process id; a lock whose process is gone is taken over).
- :func:`staged_folder` builds a folder output in a hidden sibling and renames it into place at
  the end, so an interrupted or failed command leaves no half-made folder (and a ``--force``
  run keeps the old folder until the new one is whole).

Every failure is an :class:`~swarmcap.errors.InputError` naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import socket
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmcap.errors import InputError

__all__ = ["HEARTBEAT_SLACK_S", "LOCK_SUFFIX", "MANIFEST", "adding_to", "check_apart",
           "check_new_file", "check_writable", "clear_ours", "heartbeat", "in_the_way",
           "is_empty_dir", "owned_file", "prepare_folder", "seal_folder", "staged_folder",
           "writing"]

PROBE_BYTES = 64 * 1024
"""Size of the test file written by :func:`check_writable` (a disk with less free is full)."""

MANIFEST = ".swarmcap-files.json"
"""The manifest in every folder swarmcap writes: the files it wrote there (relative path →
size in bytes), the files that were there before and are not its own, whether the command
finished."""

LOCK_SUFFIX = ".swarmcap-lock"
"""A folder ``X`` being written is locked by ``.X.swarmcap-lock`` beside it."""

_SHOWN = 3  # names shown in a message before "and N more"


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def _os_reason(exc: OSError) -> str:
    return {errno.EROFS: "read-only file system", errno.ENOSPC: "no space left on device",
            errno.EDQUOT: "disk quota exceeded", errno.EACCES: "permission denied",
            errno.EPERM: "permission denied", errno.ELOOP: "a loop of symbolic links"}.get(
                exc.errno or 0, exc.strerror or str(exc))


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
        parents, a read-only or full file system, no permission, a loop of symbolic links.
    """
    p = Path(path)
    for q in (p, *p.parents):  # a link that leads nowhere, or round in a loop
        if q.is_symlink() and not q.exists():
            try:
                os.stat(q)
                why = "cannot be followed"
            except OSError as exc:
                why = ("a loop of symbolic links" if exc.errno == errno.ELOOP else
                       f"a symbolic link to {os.readlink(q)}, which does not exist")
            raise InputError(f"{what} {p}: {q} is {why}; give a real folder")
    try:
        if folder and p.exists() and not p.is_dir():
            raise InputError(f"{what} {p}: exists and is not a folder")
        if not folder and p.is_dir():
            raise InputError(f"{what} {p}: is a folder; give a file name")
        anc = _nearest_existing(p.parent if not folder else p)
    except OSError as exc:  # ELOOP, ENAMETOOLONG ...
        raise InputError(f"{what} {p}: cannot be used ({_os_reason(exc)})") from None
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
        raise InputError(f"{what} {p}: cannot write in {anc} ({_os_reason(exc)})") from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()
    return p


def check_new_file(path: str | os.PathLike[str], *, what: str, force: bool = False,
                   inputs: Iterable[str | os.PathLike[str]] = (),
                   ours: bool = False) -> Path:
    """A single-file output: writable (:func:`check_writable`), never one of ``inputs``, and
    an existing file replaced only with ``force`` or when ``ours`` (the caller recognised it
    as a file swarmcap wrote).

    Raises
    ------
    InputError
        ``"--png Calib.toml: is the input; choose another name"``, ``"output X: exists (use
        --force to replace it)"``.
    """
    p = check_writable(path, folder=False, what=what)
    for src in inputs:
        if _same(p, Path(src)):
            raise InputError(f"{what} {p}: is the input {src}; choose another name (the input "
                             "is never overwritten)")
    if (p.exists() or p.is_symlink()) and not (force or ours):
        raise InputError(f"{what} {p}: exists (use --force to replace it, or another name)")
    return p


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _real(path: str | os.PathLike[str]) -> Path:
    return Path(os.path.realpath(os.path.abspath(path)))


def check_apart(out: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str] | None],
                *, what: str = "--out") -> None:
    """Refuse an output folder that is one of the inputs or holds one (symbolic links
    resolved): ``--force`` or a failure there could then take the user's footage with it.

    Raises
    ------
    InputError
        ``"--out data: holds the input data/capture; choose an output folder outside it"``.
    """
    o = _real(out)
    for src in inputs:
        if src is None:
            continue
        s = _real(src)
        if s == o or o in s.parents:
            rel = "is" if s == o else "holds"
            raise InputError(f"{what} {out}: {rel} the input {src}; choose an output folder "
                             "outside it (nothing of the input is ever written or removed)")


def is_empty_dir(path: Path) -> bool:
    """True when ``path`` does not exist or is an empty folder."""
    return not path.exists() or (path.is_dir() and not any(path.iterdir()))


# ------------------------------------------------------------------------- the manifest
@dataclass
class _Manifest:
    kind: str
    files: dict[str, int] = field(default_factory=dict)
    dirs: set[str] = field(default_factory=set)
    foreign: set[str] = field(default_factory=set)
    started_ns: int = 0
    complete: bool = False
    alive_ns: int = 0  # the manifest file's mtime (0: no bound, its own command is alive)

    def _unlisted_own(self, rel: str, mtime_ns: int) -> bool:
        """An unlisted entry of a command that did not finish (killed before it could list
        its files): made after the command claimed the folder, not there before, and no later
        than :data:`HEARTBEAT_SLACK_S` after the command last showed it was alive
        (:func:`heartbeat`)."""
        if self.complete or rel in self.foreign or mtime_ns < self.started_ns:
            return False
        return not self.alive_ns or mtime_ns <= self.alive_ns + HEARTBEAT_SLACK_S * 10**9

    def owns(self, rel: str, size: int, mtime_ns: int) -> bool:
        """A file swarmcap wrote: listed with this size, or an unlisted one of a command that
        did not finish (:meth:`_unlisted_own`)."""
        return self.files.get(rel) == size or self._unlisted_own(rel, mtime_ns)

    def owns_dir(self, rel: str, mtime_ns: int) -> bool:
        return rel in self.dirs or self._unlisted_own(rel, mtime_ns)

    def to_json(self) -> str:
        return json.dumps({"swarmcap_manifest": 1, "kind": self.kind,
                           "complete": self.complete, "started_ns": self.started_ns,
                           "files": dict(sorted(self.files.items())),
                           "dirs": sorted(self.dirs), "foreign": sorted(self.foreign)},
                          indent=1)


def _read_manifest(folder: Path) -> _Manifest | None:
    p = folder / MANIFEST
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
        return _Manifest(str(doc["kind"]), {str(k): int(v) for k, v in doc["files"].items()},
                         {str(d) for d in doc.get("dirs", [])},
                         {str(f) for f in doc.get("foreign", [])},
                         int(doc.get("started_ns", 0)), bool(doc.get("complete", False)),
                         p.stat().st_mtime_ns)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


HEARTBEAT_SLACK_S = 60
"""Seconds after a command's last sign of life (:func:`heartbeat`) in which a file it did
not list may still be its own (written in its last frame before it was killed)."""


def heartbeat(folder: str | os.PathLike[str]) -> None:
    """Show that the command writing ``folder`` is alive (the long loops call it every
    frame): the mtime of the nearest manifest at or above ``folder`` is set to now.  A file
    appearing later in the folder of a command that was killed is then not taken for its own.
    """
    for level, q in enumerate((Path(folder), *Path(folder).parents)):
        if level > _UP:
            return
        with contextlib.suppress(OSError):
            os.utime(q / MANIFEST)
            return


def _write_manifest(folder: Path, m: _Manifest) -> None:
    from swarmcap.io.calibration import atomic_write_bytes

    atomic_write_bytes(folder / MANIFEST, m.to_json().encode("utf-8"))


def _scan(folder: Path) -> tuple[dict[str, os.stat_result], dict[str, os.stat_result]]:
    """Files (and symbolic links) and folders under ``folder``, relative POSIX paths →
    ``lstat``; the manifest itself left out; links are not followed."""
    files: dict[str, os.stat_result] = {}
    dirs: dict[str, os.stat_result] = {}
    for base, dnames, fnames in os.walk(folder, followlinks=False):
        b = Path(base)
        for d in list(dnames):
            q = b / d
            rel = q.relative_to(folder).as_posix()
            if q.is_symlink():  # a link to a folder is an entry, not a folder to enter
                dnames.remove(d)
                files[rel] = q.lstat()
            else:
                dirs[rel] = q.lstat()
        for f in fnames:
            q = b / f
            rel = q.relative_to(folder).as_posix()
            if rel != MANIFEST:
                files[rel] = q.lstat()
    return files, dirs


_UP = 4  # levels above a folder whose manifests may list its files (a run inside a demo)


def _manifests(root: Path) -> list[tuple[str, _Manifest]]:
    """``(prefix, manifest)`` of ``root`` and of up to :data:`_UP` folders above it that hold
    one; ``prefix`` + a path relative to ``root`` is the path relative to that folder."""
    out = []
    real = _real(root)
    prefix = ""
    for level, folder in enumerate((real, *real.parents)):
        if level > _UP:
            break
        m = _read_manifest(folder)
        if m is not None:
            out.append((prefix, m))
        prefix = f"{folder.name}/{prefix}"
    return out


def _owned(ms: list[tuple[str, _Manifest]], rel: str, st: os.stat_result,
           folder: bool = False) -> bool:
    for prefix, m in ms:
        key = prefix + rel
        if prefix:  # a folder above: only what it lists
            if (key in m.dirs) if folder else (m.files.get(key) == st.st_size):
                return True
        elif m.owns_dir(key, st.st_mtime_ns) if folder else m.owns(key, st.st_size,
                                                                    st.st_mtime_ns):
            return True
    return False


def owned_file(path: str | os.PathLike[str]) -> bool:
    """Whether the file at ``path`` is one swarmcap wrote (listed, with its size, by the
    manifest of its folder or of one above it); False when nothing is there."""
    p = Path(path)
    try:
        st = p.lstat()
    except OSError:
        return False
    return _owned(_manifests(p.parent), p.name, st)


def in_the_way(folder: str | os.PathLike[str]) -> list[str]:
    """What in ``folder`` swarmcap did not write (relative paths; files, links and empty
    folders): all of it when neither the folder nor one above it has a manifest."""
    root = Path(folder)
    ms = _manifests(root)
    if not ms:
        return sorted(p.name for p in root.iterdir()) if root.is_dir() else []
    files, dirs = _scan(root)
    way = [rel for rel, st in files.items() if not _owned(ms, rel, st)]
    for rel, st in dirs.items():
        empty = not any(f.startswith(rel + "/") for f in files) and not any(
            d.startswith(rel + "/") for d in dirs)
        if empty and not _owned(ms, rel, st, folder=True):
            way.append(rel + "/")
    return sorted(way)


def _names(way: list[str]) -> str:
    more = f" and {len(way) - _SHOWN} more" if len(way) > _SHOWN else ""
    return ", ".join(way[:_SHOWN]) + more


def _refuse_foreign(root: Path, what: str, kind: str, verb: str,
                    given: Path | None = None) -> None:
    """An :class:`InputError` naming what in ``root`` swarmcap did not write, if anything."""
    way = in_the_way(root)
    if not way:
        return
    shown = given if given is not None else root
    which = (f"not a {kind} made by swarmcap (no {MANIFEST}); it holds" if not _manifests(root)
             else "holds")
    raise InputError(f"{what} {shown}: {which} files swarmcap did not write ({_names(way)}); "
                     f"refusing to {verb} it with --force (move them, or choose another "
                     "folder)")


def clear_ours(folder: str | os.PathLike[str], *, what: str = "--out",
               kind: str = "folder") -> None:
    """Remove what swarmcap wrote in ``folder`` (its manifest says which), after checking that
    nothing else is there; the folder itself stays, empty.

    Raises
    ------
    InputError
        The folder has no manifest, or holds something swarmcap did not write (named).
    """
    root = Path(folder)
    if not root.is_dir() or is_empty_dir(root):
        return
    _refuse_foreign(root, what, kind, "clear")
    _empty(root)
    (root / MANIFEST).unlink(missing_ok=True)


def _empty(root: Path) -> None:
    """Remove every file (and link) under ``root``, then its folders that are left empty
    (deepest first); ``root`` itself and its manifest stay.  Callers check first."""
    files, dirs = _scan(root)
    for rel in sorted(files, key=lambda r: -r.count("/")):
        (root / rel).unlink()
    for rel in sorted(dirs, key=lambda r: -r.count("/")):
        with contextlib.suppress(OSError):
            (root / rel).rmdir()


def seal_folder(folder: str | os.PathLike[str], *, complete: bool = True,
                kind: str | None = None) -> None:
    """List every file now in ``folder`` that was not there before swarmcap claimed it as
    swarmcap's own (the manifest; ``complete``: the command finished)."""
    root = Path(folder)
    if not root.is_dir():
        return
    m = _read_manifest(root) or _Manifest(kind or "folder")  # a folder it made: all its own
    m.alive_ns = 0  # its own command, alive: everything new since its claim is its own
    files, dirs = _scan(root)
    m.files = {rel: st.st_size for rel, st in files.items()
               if rel not in m.foreign and m.owns(rel, st.st_size, st.st_mtime_ns)}
    m.dirs = {rel for rel, st in dirs.items()
              if rel not in m.foreign and m.owns_dir(rel, st.st_mtime_ns)}
    m.complete = complete
    _write_manifest(root, m)


# ------------------------------------------------------------------------- one writer
@dataclass
class _Held:
    count: int
    lock: Path
    claimed: list[Path] = field(default_factory=list)


_HELD: dict[Path, _Held] = {}


def _lock_path(real: Path) -> Path:
    return real.parent / f".{real.name}{LOCK_SUFFIX}"


def _proc_start(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


def _alive(doc: dict[str, Any]) -> bool:
    if doc.get("host") != socket.gethostname():
        return True  # another machine's: cannot tell, so it is taken as alive
    pid = int(doc.get("pid", -1))
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    start, now = str(doc.get("start", "")), _proc_start(pid)
    return not start or not now or now == start


def _take_lock(lock: Path, target: Path, what: str) -> None:
    doc = {"pid": os.getpid(), "host": socket.gethostname(), "start": _proc_start(os.getpid()),
           "since": time.strftime("%Y-%m-%d %H:%M:%S")}
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            try:
                other = json.loads(lock.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                other = {}
            if isinstance(other, dict) and other and _alive(other):
                raise InputError(f"{what} {target}: another swarmcap is writing there (process "
                                 f"{other.get('pid')} on {other.get('host')}, since "
                                 f"{other.get('since')}; lock {lock}); wait for it to finish, "
                                 "or choose another folder") from None
            if not other:  # being written this instant, or damaged: look again shortly
                time.sleep(0.05)
                try:
                    other = json.loads(lock.read_text(encoding="utf-8"))
                except (OSError, ValueError):
                    other = {}
                if other and _alive(other):
                    continue
            with contextlib.suppress(FileNotFoundError):  # stale: its process is gone
                lock.unlink()
            continue
        except OSError as exc:
            raise InputError(f"{what} {target}: cannot lock it ({_os_reason(exc)} at "
                             f"{lock})") from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh)
        return
    raise InputError(f"{what} {target}: cannot take its lock {lock}")


@contextlib.contextmanager
def writing(path: str | os.PathLike[str], *, what: str = "--out",
            inputs: Iterable[str | os.PathLike[str] | None] = ()) -> Iterator[Path]:
    """Hold ``path`` as this process's output for the block: a lock file beside it (refused
    while another live swarmcap holds it), and on the way out the manifest of every folder
    claimed in the block (:func:`prepare_folder`) lists what was written.  Re-entrant.
    ``inputs``: the command's inputs, which ``path`` must neither be nor hold
    (:func:`check_apart`).

    Yields
    ------
    Path
        ``path`` with symbolic links resolved.
    """
    check_apart(path, inputs, what=what)
    real = _real(path)
    held = _HELD.get(real)
    if held is not None:
        held.count += 1
        try:
            yield real
        finally:
            held.count -= 1
        return
    check_writable(real, folder=True, what=what)
    made = [q for q in real.parents if not q.exists()]  # deepest first
    real.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_path(real)
    try:
        _take_lock(lock, Path(path), what)
    except BaseException:
        _remove_empty(made)
        raise
    h = _HELD[real] = _Held(1, lock)
    ok = False
    try:
        yield real
        ok = True
    finally:
        del _HELD[real]
        try:
            for folder in h.claimed:
                seal_folder(folder, complete=ok)
        finally:
            with contextlib.suppress(OSError):
                lock.unlink()
            _remove_empty(made)


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders (deepest first) this process created, where they stayed empty."""
    for q in folders:
        with contextlib.suppress(OSError):
            q.rmdir()


@contextlib.contextmanager
def adding_to(folder: str | os.PathLike[str], *, what: str = "run folder") -> Iterator[Path]:
    """Write more into a folder swarmcap made (``evaluate``, ``report``, ``export`` into a run
    folder): held for the block (:func:`writing`); the files written or rewritten in it are
    then added to its manifest, so a later ``--force`` knows them as swarmcap's.

    Yields
    ------
    Path
        ``folder``.
    """
    root = Path(folder)
    with writing(root, what=what):
        seen = _scan(root) if root.is_dir() else ({}, {})
        before = {rel: (st.st_size, st.st_mtime_ns) for rel, st in seen[0].items()}
        try:
            yield root
        finally:
            m = _read_manifest(root)
            if m is not None and root.is_dir():
                files, dirs = _scan(root)
                new = {rel: st.st_size for rel, st in files.items() if rel not in m.foreign
                       and before.get(rel) != (st.st_size, st.st_mtime_ns)}
                new_dirs = {rel for rel in dirs if rel not in m.foreign
                            and rel not in m.dirs and rel not in seen[1]}
                if new or new_dirs:  # a refused command leaves the folder as it was
                    m.files.update(new)
                    m.dirs |= new_dirs
                    _write_manifest(root, m)


def _holder(real: Path) -> tuple[Path, _Held] | None:
    """The folder held by this process (:func:`writing`) that is ``real`` or holds it."""
    for p in (real, *real.parents):
        if p in _HELD:
            return p, _HELD[p]
    return None


def prepare_folder(path: str | os.PathLike[str], *, force: bool, resume: bool = False,
                   what: str = "--out", kind: str = "folder") -> Path:
    """Check a folder output and make it ready: refuse a non-empty folder unless ``force``
    (what swarmcap wrote there is removed, when nothing else is there) or ``resume`` (it is
    kept); the folder is then swarmcap's (its manifest).

    Call after every input was validated: on a refusal nothing has been changed.  Inside a
    folder this process already holds (:func:`writing`), e.g. a pass inside a run folder, the
    outer folder's manifest decides.

    Returns
    -------
    Path
        The folder (created when it did not exist).
    """
    p = check_writable(path, folder=True, what=what)
    real = _real(p)
    holder = _holder(real)
    claimed_above = holder is not None and any(
        real == c or c in real.parents for c in holder[1].claimed)
    if not is_empty_dir(p) and not resume:
        if not force:
            raise InputError(f"{what} {p}: the {kind} exists and is not empty (use --force to "
                             "replace it" + (", or --resume to continue it)" if kind == "run "
                             "folder" else ")"))
        if claimed_above:  # a part of a folder already ours in this command
            _clear_part(holder[0] if holder else real, real, what, kind)
        else:
            clear_ours(p, what=what, kind=kind)
    p.mkdir(parents=True, exist_ok=True)
    if claimed_above:
        return p
    m = _read_manifest(p)
    files, dirs = _scan(p)
    if m is None:  # new, or (resume) a folder of an older swarmcap: what is there is kept
        m = _Manifest(kind, foreign=set(files) | set(dirs))
    else:
        m.foreign |= {rel for rel, st in files.items()
                      if not m.owns(rel, st.st_size, st.st_mtime_ns)}
        m.files = {rel: st.st_size for rel, st in files.items() if rel not in m.foreign}
    m.started_ns, m.complete = time.time_ns() - 1_000_000_000, False  # 1 s for coarse clocks
    _write_manifest(p, m)
    if holder is not None:
        holder[1].claimed.append(real)
    return p


def _clear_part(root: Path, part: Path, what: str, kind: str) -> None:
    """Empty ``part``, a folder inside ``root`` (claimed by this command): only what the
    command wrote there (``root``'s manifest) is removed."""
    m = _read_manifest(root)
    if m is None:
        raise InputError(f"{what} {part}: not a {kind} made by swarmcap; refusing to clear it")
    files, _ = _scan(part)
    pre = part.relative_to(root).as_posix()
    way = [rel for rel, st in files.items()
           if not m.owns(f"{pre}/{rel}", st.st_size, st.st_mtime_ns)]
    if way:
        raise InputError(f"{what} {part}: holds files swarmcap did not write ({_names(way)}); "
                         "refusing to clear it")
    _empty(part)


@contextlib.contextmanager
def staged_folder(final: str | os.PathLike[str], *, force: bool, what: str = "--out",
                  kind: str = "folder") -> Iterator[Path]:
    """Build a folder output in a hidden sibling; rename it to ``final`` when the block ends.

    On an exception (including Ctrl-C) the sibling is removed and ``final`` is left as it was.
    An existing non-empty ``final`` is refused unless ``force`` and everything in it was
    written by swarmcap (its manifest); it is then replaced only once the new folder is whole.
    A ``final`` that is a symbolic link to a folder is followed (the link stays).

    Yields
    ------
    Path
        The staging folder to write into.
    """
    given = Path(final)
    check_writable(given, folder=True, what=what)
    p = _real(given)
    with writing(p, what=what):
        if not is_empty_dir(p):
            if not force:
                raise InputError(f"{what} {given}: the {kind} exists and is not empty (use "
                                 "--force to replace it)")
            _refuse_foreign(p, what, kind, "replace", given)
        p.parent.mkdir(parents=True, exist_ok=True)
        stage = p.parent / f".{p.name}.partial-{os.getpid()}"
        if stage.exists():
            shutil.rmtree(stage)
        stage.mkdir()
        try:
            yield stage
            seal_folder(stage, kind=kind)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise
        _swap(stage, p)


def _swap(stage: Path, p: Path) -> None:
    """``stage`` renamed to ``p``; the old ``p`` (checked to be all swarmcap's) removed."""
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
