"""Run independent tasks in-process or on Dask ``distributed`` (no scheduler of our own).

Schedulers (the ``--scheduler`` option of ``swarmcap experiment paper`` and ``swarmcap batch``):

``local``
    The tasks run in this process, one after another.
``dask-local:N``
    A ``distributed.LocalCluster`` of N worker processes with one thread each, started for the
    call and closed after it.
anything else
    The address of a running Dask scheduler (``tcp://host:8786``; e.g. a dask-jobqueue
    ``SLURMCluster``'s ``scheduler_address``); its workers must import swarmcap and see the
    same capture and output paths.

Tasks are submitted with ``retries`` and ``pure=False``: a worker that dies loses only the task
it ran, which the scheduler runs again elsewhere; a task must therefore be idempotent (write
its result atomically, last).  Each task sets its own numba threads, so results do not depend
on where it ran.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

from swarmcap.errors import InputError

T = TypeVar("T")
R = TypeVar("R")

__all__ = ["check_scheduler", "earlier_result", "finished", "fresh_folder", "run_tasks",
           "write_result"]


def finished(done: Path) -> dict[str, Any] | None:
    """The result a finished task wrote to ``done`` (its JSON, written last), else None."""
    if not done.is_file():
        return None
    return dict(json.loads(done.read_text(encoding="utf-8")))


def earlier_result(done: Path, what: str) -> dict[str, Any] | None:
    """:func:`finished`, for a rerun's check: an unreadable result is an :class:`InputError`
    naming the file (``what``: the task's kind, ``"trial"`` or ``"run"``)."""
    try:
        return finished(done)
    except (OSError, ValueError) as exc:
        raise InputError(f"{done}: not a readable result ({exc}); remove that {what}'s "
                         "folder to make it again") from None


def fresh_folder(folder: Path) -> None:
    """Remove what a task whose worker died left in ``folder`` (a retried task starts afresh):
    only what swarmcap wrote there (:func:`swarmcap.io.outdir.clear_ours`; a folder holding
    anything else is refused, naming it)."""
    from swarmcap.io.outdir import clear_ours

    if folder.exists():
        clear_ours(folder, what="output", kind="run folder")


def write_result(done: Path, doc: dict[str, Any]) -> None:
    """Write a task's result JSON atomically: it marks the task finished (:func:`finished`)."""
    from swarmcap.io.calibration import atomic_write_bytes
    from swarmcap.io.runfiles import json_text

    atomic_write_bytes(done, json_text(doc).encode())


def check_scheduler(scheduler: str) -> str:
    """Validate a ``--scheduler`` value (before any work: an address must accept a
    connection, :func:`_check_reachable`); returns it stripped."""
    s = scheduler.strip()
    if s.startswith("dask-local"):
        _, _, n = s.partition(":")
        if not n.isdigit() or int(n) < 1:
            raise InputError(f"--scheduler {scheduler!r}: expected dask-local:N with N >= 1 "
                             "worker processes, e.g. dask-local:2")
    elif not s:
        raise InputError("--scheduler: expected local, dask-local:N or a scheduler address")
    elif s != "local":
        _check_reachable(s)
    return s


def run_tasks(fn: Callable[[T], R], tasks: Sequence[T], scheduler: Any = "local", *,
              on_result: Callable[[R], None] | None = None, retries: int = 2) -> list[R]:
    """``[fn(t) for t in tasks]``, run where ``scheduler`` says; results in task order.

    Parameters
    ----------
    fn : callable
        A module-level function (pickled to the workers).
    tasks : sequence
        One argument per task (picklable).
    scheduler : str or distributed.Client
        ``local``, ``dask-local:N``, a scheduler address, or a Client already connected.
    on_result : callable, optional
        Called in this process with each result as it arrives (any order).
    retries : int
        Times a failed task (its worker died, or it raised) is run again.
    """
    if not tasks:
        return []
    if not isinstance(scheduler, str):
        return _on_client(scheduler, fn, tasks, on_result, retries)
    s = check_scheduler(scheduler)
    if s == "local":
        out = []
        for t in tasks:
            r = fn(t)
            if on_result is not None:
                on_result(r)
            out.append(r)
        return out
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError(f"--scheduler {s}: needs Dask distributed (pip install "
                         "'dask[distributed]'); --scheduler local runs without it") from None
    if s.startswith("dask-local"):
        n = int(s.partition(":")[2])
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                Client(cluster) as client:
            return _on_client(client, fn, tasks, on_result, retries)
    try:
        client = Client(s, timeout=30)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler {s}: cannot reach a Dask scheduler there ({exc})") \
            from None
    except MemoryError:  # what answered sent a frame length no Dask scheduler would
        raise InputError(f"--scheduler {s}: what listens there is not a Dask scheduler") \
            from None
    with client:
        return _on_client(client, fn, tasks, on_result, retries)


def quiet_dask() -> None:
    """Keep Dask's own log lines (its loggers' warnings: a restarted worker, a large graph)
    off the terminal."""
    for name in ("distributed", "dask"):
        logging.getLogger(name).setLevel(logging.ERROR)


@dataclass(frozen=True)
class _OnWorker(Generic[T, R]):
    """``fn`` run on a Dask worker with :func:`quiet_dask` in force and Python warnings in
    swarmcap's one-line ``warning:`` form (a worker's stderr is the terminal's too); picklable.
    """

    fn: Callable[[T], R]

    def __call__(self, task: T) -> R:
        import warnings

        from swarmcap.errors import warning_line

        quiet_dask()
        warnings.formatwarning = warning_line
        return self.fn(task)


CONNECT_PROBE_S = 3.0
"""How long a scheduler address may take to accept a TCP connection before it is refused."""


def _check_reachable(address: str) -> None:
    """Refuse a ``tcp://`` or ``tls://`` address that accepts no connection within
    :data:`CONNECT_PROBE_S` (at once when it is refused) instead of after Dask's 30 s connect
    timeout; other protocols are left to Dask."""
    import socket
    from urllib.parse import urlsplit

    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme not in ("tcp", "tls"):
        return
    try:
        host, port = url.hostname, url.port or 8786
    except ValueError:
        host = port = None
    if not host or port is None:
        raise InputError(f"--scheduler {address}: expected local, dask-local:N or a scheduler "
                         "address such as tcp://host:8786")
    try:
        with socket.create_connection((host, port), timeout=CONNECT_PROBE_S):
            pass
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise InputError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                         f"({why}); start one (dask scheduler) or use --scheduler local or "
                         "dask-local:N") from None


def _on_client(client: Any, fn: Callable[[T], R], tasks: Sequence[T],
               on_result: Callable[[R], None] | None, retries: int) -> list[R]:
    from distributed import as_completed

    quiet_dask()
    futures = [client.submit(_OnWorker(fn), t, retries=retries, pure=False) for t in tasks]
    index = {f.key: i for i, f in enumerate(futures)}
    out: list[Any] = [None] * len(futures)
    try:
        for fut in as_completed(futures):
            r = fut.result()
            out[index[fut.key]] = r
            if on_result is not None:
                on_result(r)
    finally:
        for f in futures:
            f.cancel()
    return out
