"""Exceptions with a meaning for the user (CLI exit codes 2 and 130), as opposed to bugs."""


class InputError(ValueError):
    """Bad input: the message names the file, the camera, the frame and what was expected."""


class Interrupted(Exception):  # noqa: N818 - the user's word for it
    """A long job was stopped (Ctrl-C, SIGTERM) after saving what it had.

    The message says where it stopped and how to go on, e.g. ``interrupted at frame 37;
    continue with --resume``.  Deliberately not a ``KeyboardInterrupt``: the CLI layer
    (typer/click) would turn that into its own abort.
    """
