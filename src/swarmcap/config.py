"""Frozen configuration dataclasses ↔ plain dicts (TOML tables), with messages that name the key.

The one mechanism every settings class uses (the optimisers', the tracker's, the cues' and the
fitness's): :func:`config_to_dict` gives plain ``str``/``int``/``float``/``bool``/``list``
values (``None`` left out: TOML has no null) and :func:`config_from_dict` builds the class back,
checking every value against the field's annotation; unknown keys raise
:class:`~swarmcap.errors.InputError` with a did-you-mean, missing keys take the defaults, so
``config_from_dict(C, config_to_dict(c)) == c``.  :class:`DictMixin` adds both as methods.

It sits below every subpackage (it imports only :mod:`swarmcap.errors`).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from swarmcap.errors import InputError

_T = TypeVar("_T")

__all__ = ["DictMixin", "config_from_dict", "config_to_dict", "unknown_keys_message"]


def _plain(v: Any) -> Any:
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return config_to_dict(v)
    return v


def _type_name(tp: Any) -> str:
    names = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}
    if tp in names:
        return names[tp]
    args = typing.get_args(tp)
    if typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis:
        return "a list of " + _type_name(args[0]).removeprefix("a ").removeprefix("an ") + "s"
    if typing.get_origin(tp) is tuple:
        return f"a list of {len(args)} " + ("integers" if args and args[0] is int else "numbers")
    if dataclasses.is_dataclass(tp):
        return "a table"
    if args:
        return " or ".join(_type_name(a) for a in args if a is not type(None))
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """``value`` checked against the annotation ``tp`` (int, float, bool, str, X | None,
    tuple[int, ...], a nested config); raises InputError naming ``where``."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return _coerce(value, rest[0], where)
    if tp is bool:
        if isinstance(value, bool):
            return value
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return int(value)
    elif tp is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            if not np.isfinite(float(value)):
                raise InputError(f"{where}: expected a finite number, got {value!r}")
            return float(value)
    elif tp is str:
        if isinstance(value, str):
            return value
    elif origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        if isinstance(value, list | tuple):
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
    elif origin is tuple:
        if isinstance(value, list | tuple) and len(value) == len(args):
            return tuple(_coerce(v, a, f"{where}[{i}]")
                         for i, (v, a) in enumerate(zip(value, args, strict=True)))
    elif isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return config_from_dict(tp, value, where=where)
    else:  # pragma: no cover - an annotation this helper does not know
        return value
    raise InputError(f"{where}: expected {_type_name(tp)}, got {value!r}")


def unknown_keys_message(where: str, unknown: list[str], known: list[str]) -> str:
    """``"<where>: unknown key 'x' (did you mean 'y'?); expected some of [...]"``."""
    import difflib

    parts = []
    for k in unknown:
        close = difflib.get_close_matches(k, known, n=1)
        parts.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return (f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(parts)}; "
            f"expected some of {sorted(known)}")


def config_to_dict(cfg: object) -> dict[str, Any]:
    """Plain nested dict of a config dataclass instance (TOML-ready); ``None`` values are left
    out.  Raises TypeError for anything else."""
    if not dataclasses.is_dataclass(cfg) or isinstance(cfg, type):
        raise TypeError(f"{cfg!r} is not a dataclass instance")
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if v is not None:
            out[f.name] = _plain(v)
    return out


def config_from_dict(cls: type[_T], d: Mapping[str, Any] | None, where: str = "") -> _T:
    """Build the config dataclass ``cls`` from a dict such as a TOML table.

    Unknown keys (with a did-you-mean), values of the wrong type (``particles = "many"``,
    ``sigma = 5``) and values out of range raise :class:`InputError`; the message starts
    with ``where`` (e.g. ``"run.toml: [tracker.glpso]"``).  Missing keys take the defaults;
    nested configs are tables.
    """
    where = where or cls.__name__
    if d is None:
        d = {}
    if not isinstance(d, Mapping):
        raise InputError(f"{where}: expected a table, got {d!r}")
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise InputError(unknown_keys_message(where, unknown, list(fields)))
    hints = typing.get_type_hints(cls)
    kw = {k: _coerce(v, hints[k], f"{where} {k}") for k, v in d.items()}
    try:
        return cls(**kw)
    except (TypeError, ValueError) as e:
        if isinstance(e, InputError):
            raise
        raise InputError(f"{where}: {e}") from e


class DictMixin:
    """``to_dict``/``from_dict`` methods (:func:`config_to_dict`, :func:`config_from_dict`)
    for frozen config dataclasses."""

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (TOML-ready); ``None`` values are left out."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls: type[_T], d: Mapping[str, Any] | None, where: str = "") -> _T:
        """Build from a dict such as a TOML table (see :func:`config_from_dict`)."""
        return config_from_dict(cls, d, where)
