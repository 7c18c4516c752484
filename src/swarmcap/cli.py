"""The ``swarmcap`` command line: parse, build config, call the library.

Exit codes (README, "Errors"):

- 0: done;
- 1: internal error (a bug: the message says so and asks for a report);
- 2: bad input or usage: one line naming the file, camera, frame, field or option, and
  nothing created or changed in the output location;
- 130: interrupted (Ctrl-C or SIGTERM): what was finished is kept, and a run says
  ``interrupted at frame N; continue with --resume``.

Usage errors are recognised by their class names (``UsageError``, ``ClickException``,
``Abort``) rather than by importing click: typer 0.12-0.2x builds on click, newer typer
vendors its own copy, and both must give the same answers.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any

import typer

from swarmcap import __version__, interrupts, tune_openmp
from swarmcap.errors import InputError, Interrupted, warning_line

app = typer.Typer(
    name="swarmcap",
    help="Markerless multi-camera 3D human motion capture with global-local PSO.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"swarmcap {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """swarmcap: fit a 26-DOF body to synchronized calibrated cameras, measured in mm."""


def _register() -> None:
    from swarmcap.commands import calib, cues, experiment, ik, synth, track

    app.add_typer(calib.app, name="calib")
    synth.register(app)
    ik.register(app)
    cues.register(app)
    track.register(app)
    experiment.register(app)
    escape_help(app)


def escape_help(typer_app: typer.Typer) -> None:
    """Escape rich markup in every help text of ``typer_app`` (and its sub-apps).

    Help texts are shown with rich, which would take ``[tracker]``, ``[px]`` or ``[m]`` for
    style tags and drop them.  Run once, after all commands are registered.
    """
    import inspect

    from rich.markup import escape

    seen: set[int] = set()

    def fix_info(info: Any) -> None:
        if id(info) in seen:
            return
        seen.add(id(info))
        for attr in ("help", "epilog", "short_help"):
            text = getattr(info, attr, None)
            if isinstance(text, str) and text:
                setattr(info, attr, escape(text))

    def fix_callback(cb: Any) -> None:
        if cb is None or id(cb) in seen:
            return
        seen.add(id(cb))
        if cb.__doc__:
            cb.__doc__ = escape(cb.__doc__)
        for p in inspect.signature(cb).parameters.values():
            if hasattr(p.default, "help"):
                fix_info(p.default)

    def walk(t: typer.Typer) -> None:
        fix_info(t.info)
        for cmd in t.registered_commands:
            fix_info(cmd)
            fix_callback(cmd.callback)
        if t.registered_callback is not None:
            fix_info(t.registered_callback)
            fix_callback(t.registered_callback.callback)
        for grp in t.registered_groups:
            fix_info(grp)
            if grp.typer_instance is not None:
                walk(grp.typer_instance)

    walk(typer_app)


_register()


class _OncePerText:
    """``warnings.showwarning`` that prints each distinct message once per command.

    Python's own once-per-location registry is reset whenever code enters
    ``warnings.catch_warnings`` (as the passes and the body-size search do), so the same
    message would reach the terminal again each time a stage is re-run.
    """

    def __init__(self, previous: Any) -> None:
        self.previous = previous
        self.seen: set[str] = set()

    def __call__(self, message: Warning | str, category: type[Warning], filename: str,
                 lineno: int, file: Any = None, line: str | None = None) -> None:
        text = " ".join(str(message).split())
        if text in self.seen:
            return
        self.seen.add(text)
        self.previous(message, category, filename, lineno, file, line)


def _class_names(exc: BaseException) -> set[str]:
    return {cls.__name__ for cls in type(exc).__mro__}


def _quiet_libraries() -> None:
    """Keep OpenCV's and FFmpeg's own log lines off the terminal (our messages say it all)."""
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
    os.environ.setdefault("OPENCV_VIDEOIO_DEBUG", "0")
    try:
        import cv2

        cv2.setLogLevel(2)  # type: ignore[attr-defined]  # LOG_LEVEL_ERROR
    except Exception:  # noqa: BLE001 - older OpenCV builds have no setLogLevel
        pass


class _Terminated(KeyboardInterrupt):
    """SIGTERM, delivered as an interrupt so runs save their checkpoint on the way out."""


def _on_sigterm(signum: int, frame: Any) -> None:
    interrupts.request()
    raise _Terminated()


def _quiet_swallowed_interrupts(unraisable: Any) -> None:
    """``sys.unraisablehook``: an interrupt that Python could not raise (inside a ctypes
    callback, while numba compiles) is not printed as "Exception ignored … Traceback"; it is
    raised between frames (:mod:`swarmcap.interrupts`).  Anything else as Python shows it."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and interrupts.pending():
        return
    sys.__unraisablehook__(unraisable)


def _on_sigint(signum: int, frame: Any) -> None:
    interrupts.request()  # kept should the KeyboardInterrupt be swallowed (swarmcap.interrupts)
    raise KeyboardInterrupt


def _interrupted(exc: BaseException | None) -> bool:
    seen = 0
    while exc is not None and seen < 10:
        if isinstance(exc, KeyboardInterrupt | Interrupted):
            return True
        exc = exc.__cause__ or exc.__context__
        seen += 1
    return False


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 1 internal error, 2 bad input, 130 interrupted)."""
    import warnings

    tune_openmp()  # the process's one OpenMP setting, before any parallel work
    warnings.formatwarning = warning_line  # users see the message, not our source lines
    old_show = warnings.showwarning
    warnings.showwarning = _OncePerText(old_show)
    _quiet_libraries()
    sys.unraisablehook = _quiet_swallowed_interrupts
    old_term = old_int = None
    try:
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
        old_int = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread (e.g. called from a worker): leave signals alone
        old_term = old_int = None
    try:
        from swarmcap.commands.experiment import spread_multi_values

        args = spread_multi_values(sys.argv[1:] if argv is None else list(argv))
        rv = app(args=args, prog_name="swarmcap", standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except SystemExit as exc:
        return int(exc.code or 0) if isinstance(exc.code, int) else 1
    except Interrupted as exc:
        typer.echo(f"interrupted: {exc}", err=True)
        return 130
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except InputError as exc:
        typer.echo(f"error: {_one_line(exc)}", err=True)
        return 2
    except OSError as exc:  # missing input, full disk, read-only or unwritable output
        typer.echo(f"error: {_os_error(exc)}", err=True)
        return 2
    except Exception as exc:  # noqa: BLE001 - usage errors, then the last resort
        names = _class_names(exc)
        if "Abort" in names:
            if _interrupted(exc):
                typer.echo("interrupted", err=True)
                return 130
            typer.echo("aborted", err=True)
            return 1
        if "ClickException" in names and hasattr(exc, "show"):
            exc.show()
            code = getattr(exc, "exit_code", 2)
            return int(code) if isinstance(code, int) else 2
        typer.echo(f"internal error (please report it): {type(exc).__name__}: "
                   f"{_one_line(exc)}", err=True)
        return 1
    finally:
        warnings.showwarning = old_show
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        if old_int is not None:
            signal.signal(signal.SIGINT, old_int)
        interrupts.clear()
    # typer returns the exit code of a typer.Exit raised inside a command (non-standalone mode);
    # newer typer turns Ctrl-C into Exit(130)
    if isinstance(rv, int) and not isinstance(rv, bool):
        if rv == 130:
            typer.echo("interrupted", err=True)
        return rv
    return 0


def _os_error(exc: OSError) -> str:
    if exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return _one_line(exc)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def entry() -> None:  # pragma: no cover - console script
    sys.exit(main())
