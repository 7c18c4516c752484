"""The ``swarmcap`` command line: parse, build config, call the library.

Exit codes: 0 ok, 2 bad input (one line naming file, camera, frame, field), 1 internal error.
"""

from __future__ import annotations

import sys

import typer

from swarmcap import __version__
from swarmcap.errors import InputError

app = typer.Typer(
    name="swarmcap",
    help="Markerless multi-camera 3D human motion capture with global-local PSO.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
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
    from swarmcap.commands import calib, cues, ik, synth, track

    app.add_typer(calib.app, name="calib")
    synth.register(app)
    ik.register(app)
    cues.register(app)
    track.register(app)


_register()


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, line: str | None = None) -> str:
    return f"warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 bad input, 1 internal error)."""
    import warnings

    warnings.formatwarning = _one_line_warning  # users see the message, not our source lines
    try:
        app(args=argv, standalone_mode=False)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except SystemExit as exc:  # click's own usage errors etc.
        return int(exc.code or 0) if isinstance(exc.code, int) else 1
    except (InputError, FileNotFoundError) as exc:
        typer.echo(f"error: {exc}", err=True)
        return 2
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        return 130
    except Exception as exc:  # noqa: BLE001 - last resort: internal error, exit 1
        import click

        if isinstance(exc, click.exceptions.UsageError):
            exc.show()
            return 2
        if isinstance(exc, click.exceptions.Abort):
            typer.echo("aborted", err=True)
            return 1
        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            return exc.exit_code
        typer.echo(f"internal error: {type(exc).__name__}: {exc}", err=True)
        return 1
    return 0


def entry() -> None:  # pragma: no cover - console script
    sys.exit(main())
