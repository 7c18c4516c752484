"""Reading and writing a run folder's small text files with messages that name the file.

- :func:`read_toml_file` / :func:`read_json_file`: a missing, unreadable or corrupt file
  raises :class:`~swarmcap.errors.InputError` naming it (never a traceback);
- :func:`json_text`: strict JSON, with non-finite numbers written as ``null`` (Python's
  ``json`` would write bare ``NaN`` tokens, which other JSON readers reject).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeAlias

from swarmcap.errors import InputError
from swarmcap.io.text import parse_toml, read_text

TomlValue: TypeAlias = ("str | int | float | bool | None | Sequence[TomlValue] "
                        "| Mapping[str, TomlValue]")
"""A value of a TOML (or JSON) document as Python reads it (None: JSON's null, left out of
TOML)."""

TomlTable: TypeAlias = Mapping[str, TomlValue]
"""A TOML table, e.g. the extra tables a run records in ``run.toml``."""


def read_toml_file(path: str | os.PathLike[str], what: str = "file") -> dict[str, Any]:
    """Parse a TOML file → dict; InputError naming ``path`` when it is missing or corrupt."""
    return parse_toml(path, what)


def read_json_file(path: str | os.PathLike[str], what: str = "file") -> Any:
    """Parse a JSON file; InputError naming ``path`` when it is missing or corrupt."""
    text = read_text(path, what)
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        msg = " ".join(str(exc).split())[:160] or type(exc).__name__
        raise InputError(f"{Path(path)}: corrupt {what} ({msg})") from None


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every NaN/inf float (also numpy scalars) replaced by None, recursively."""
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, float) or type(obj).__name__.startswith("float"):
        v = float(obj)
        return v if math.isfinite(v) else None
    if type(obj).__name__.startswith(("int", "uint")) and not isinstance(obj, bool | int):
        return int(obj)
    return obj


def json_text(obj: Any, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj``: NaN and infinities become ``null``."""
    return json.dumps(finite_or_none(obj), indent=indent, allow_nan=False)
