"""Exceptions that mean "the input is wrong" (CLI exit code 2), as opposed to internal errors."""


class InputError(ValueError):
    """Bad input: the message names the file, the camera, the frame and what was expected."""
