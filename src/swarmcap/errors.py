"""Exceptions with a meaning for the user (CLI exit codes 2 and 130), as opposed to bugs."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: the message names the file, the camera, the frame and what was expected."""


class Interrupted(Exception):  # noqa: N818 - the user's word for it
    """A long job was stopped (Ctrl-C, SIGTERM) after saving what it had.

    The message says where it stopped and how to go on, e.g. ``interrupted at frame 37;
    continue with --resume``.  Deliberately not a ``KeyboardInterrupt``: the CLI layer
    (typer/click) would turn that into its own abort.
    """

    def instead(self, how: str) -> Interrupted:
        """The same interruption, its "continue with --resume" replaced by ``how`` (for a
        command without ``--resume``: ``batch``, ``demo``)."""
        return Interrupted(f"{str(self).partition('; continue with')[0]}; {how}")


def warning_line(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 line: str | None = None) -> str:
    """``warnings.formatwarning`` of every swarmcap process (the CLI's and Dask workers'):
    ``warning: <message>`` on one line; users see the message, not our source lines."""
    text = " ".join(str(message).split("\n"))
    return f"warning: {text}\n"
