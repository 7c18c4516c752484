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

__all__ = ["NONNEG", "POSITIVE", "UNIT", "DictMixin", "Range", "RangeError", "check_fields",
           "check_range", "config_from_dict", "config_to_dict", "unknown_keys_message"]


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


@dataclasses.dataclass(frozen=True)
class Range:
    """An allowed interval of a setting (``None``: unbounded on that side).

    Attributes
    ----------
    lo, hi : float, optional
        The bounds.
    lo_open, hi_open : bool
        The bound itself is excluded.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    def __contains__(self, value: object) -> bool:
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer
                                                     | np.floating):
            return False
        v = float(value)
        if not np.isfinite(v):
            return False
        if self.lo is not None and (v <= self.lo if self.lo_open else v < self.lo):
            return False
        return not (self.hi is not None and (v >= self.hi if self.hi_open else v > self.hi))

    def text(self) -> str:
        """``"1..10"`` (whole-number bounds), ``"in (0, 1]"``, ``">= 0"``, ``"< 1"`` or
        ``"finite"``."""
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            if not (self.lo_open or self.hi_open) and isinstance(lo, int) and isinstance(hi, int):
                return f"{lo}..{hi}"
            return (f"in {'(' if self.lo_open else '['}{_num(lo)}, "
                    f"{_num(hi)}{')' if self.hi_open else ']'}")
        if lo is not None:
            return f"{'>' if self.lo_open else '>='} {_num(lo)}"
        if hi is not None:
            return f"{'<' if self.hi_open else '<='} {_num(hi)}"
        return "finite"


NONNEG = Range(0.0)
"""``>= 0``."""
POSITIVE = Range(0.0, lo_open=True)
"""``> 0``."""
UNIT = Range(0.0, 1.0)
"""``[0, 1]`` (a share or a probability)."""

RangeLike = Range | tuple[float | None, float | None]
"""A :class:`Range`, or ``(lo, hi)`` for the closed interval."""


class RangeError(InputError):
    """A setting outside its allowed range.

    Its message names ``option`` (the command-line option that sets it) or else ``key``;
    :func:`config_from_dict` re-words it with the file, the table and the key.

    Attributes
    ----------
    key : str
        The setting's name (the TOML key).
    value : object
        The refused value.
    allowed : str
        The allowed range, in words (:meth:`Range.text`).
    option : str, optional
        The command-line option of the same setting.
    """

    def __init__(self, key: str, value: object, allowed: str, option: str | None = None):
        self.key, self.value, self.allowed, self.option = key, value, allowed, option
        super().__init__(f"{option or key} must be {allowed}, got {value!r}")

    def in_file(self, where: str) -> str:
        """The message for a settings file: ``"<where> key = value: must be …"``."""
        also = f" (as {self.option})" if self.option else ""
        return f"{where} {self.key} = {self.value!r}: must be {self.allowed}{also}"


def check_range(key: str, value: object, allowed: RangeLike, option: str | None = None,
                integer: bool = False) -> None:
    """Raise :class:`RangeError` unless ``value`` is a finite number in ``allowed``.

    Parameters
    ----------
    key : str
        The setting's name (the TOML key).
    value : object
        The value to check (a bool is not a number).
    allowed : Range or (lo, hi)
        The allowed interval; a tuple is closed.
    option : str, optional
        The command-line option that sets it (named in the message).
    integer : bool
        The value must also be a whole number.
    """
    r = allowed if isinstance(allowed, Range) else Range(*allowed)
    if value not in r or (integer and not isinstance(value, int | np.integer)):
        raise RangeError(key, value, ("a whole number " if integer else "") + r.text(), option)


def check_fields(obj: object, rules: Mapping[str, RangeLike]) -> None:
    """:func:`check_range` on each named attribute of ``obj`` (the key names the attribute)."""
    for key, allowed in rules.items():
        check_range(key, getattr(obj, key), allowed)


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
            return config_from_dict(tp, value, where=_table_where(where))
    else:  # pragma: no cover - an annotation this helper does not know
        return value
    raise InputError(f"{where}: expected {_type_name(tp)}, got {value!r}")


def _table_where(where: str) -> str:
    """``"f.toml: [cues] fg"`` → ``"f.toml: [cues.fg]"`` (a nested table's name)."""
    head, _, key = where.rpartition(" ")
    if head.endswith("]"):
        return f"{head[:-1]}.{key}]"
    return f"{head} [{key}]" if head else f"[{key}]"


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
    except RangeError as e:
        raise InputError(e.in_file(where)) from e
    except (TypeError, ValueError) as e:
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
