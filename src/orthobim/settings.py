"""A stage's settings: its params.yaml values, checked once, before any work, and frozen.

Each stage has one settings class, named after the stage in CamelCase and living beside the
core that does the stage's work (``orthobim.fitting.FitModel`` for ``fit_model``). It is a
frozen dataclass whose fields are the stage's params, each declared with one of the helpers
below (:func:`number`, :func:`integer`, :func:`choice`, :func:`flag`, :func:`numbers`,
:func:`names`, :func:`group`), which record its kind, bounds, choices and unit in the field's
metadata. The class has no defaults: params.yaml is the only place that holds the values.

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Demo(Settings):
...     GROUP = "demo"
...     cell: float = number(low=0, low_open=True, unit="m")
>>> Demo.from_dict({"demo": {"cell": 0.05}})
Demo(cell=0.05)
>>> Demo.from_dict({"demo": {"cell": 0}})
Traceback (most recent call last):
...
orthobim.errors.ParamsError: params.yaml: demo.cell = 0: must be a number > 0 (m)
>>> Demo.from_dict({"demo": {"cell": 0.05}}, cell=0.1).cell
0.1

:meth:`Settings.from_params` reads the stage's group (``GROUP``, e.g. ``"fit_model"``) and any
value outside it that a field names with ``param=`` (e.g. the top-level ``seed``); an unknown
key in the group, a missing key, a value of the wrong type, out of range or not among the
choices raise :class:`~orthobim.errors.ParamsError` with one line naming ``group.key``, the
value and what is allowed. :meth:`Settings.dvc_params` lists what the stage's ``params:`` in
dvc.yaml declares, which a test compares with dvc.yaml and params.yaml.

Only the standard library is imported here (and PyYAML through :mod:`orthobim.pipeline`), so
building a stage's settings costs nothing next to its work.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

from orthobim.errors import ParamsError
from orthobim.pipeline import PARAMS_FILE, load_params

__all__ = ["Settings", "number", "integer", "choice", "flag", "numbers", "names", "group"]


class _Invalid(Exception):
    """A value breaks its field's rule; the caller adds where it is."""


@dataclass(frozen=True)
class Check:
    """How one field is read: its kind, bounds or choices, unit, and where in params.yaml it is."""

    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    nullable: bool = False
    size: int | None = None
    ordered: bool = False
    unit: str = ""
    settings: type | None = None
    param: str | None = None
    pattern: str | None = None  # text: a regular expression the whole value matches
    describe: str = ""  # text: what a valid value is, in words

    # --- what is allowed, in words ------------------------------------------------------------

    def _bounds(self) -> str:
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {_num(self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {_num(self.high)}")
        return " and ".join(parts)

    def allowed(self) -> str:
        """What a valid value looks like, e.g. ``'a number > 0 (m)'``."""
        unit = f" ({self.unit})" if self.unit else ""
        bounds = self._bounds()
        bounds = f" {bounds}" if bounds else ""
        if self.kind == "number":
            text = f"a number{bounds}{unit}"
        elif self.kind == "integer":
            text = f"a whole number{bounds}{unit}"
        elif self.kind == "choice":
            return "one of " + ", ".join(str(c) for c in self.choices) + (" or null" if self.nullable else "")
        elif self.kind == "flag":
            text = "true or false"
        elif self.kind == "numbers":
            count = f"{self.size} numbers" if self.size else "numbers"
            order = ", in increasing order" if self.ordered else ""
            text = f"a list of {count}{bounds}{unit}{order}"
        elif self.kind == "names":
            text = "a list of names" + (" (known: " + ", ".join(self.choices) + ")" if self.choices else "")
        elif self.kind == "group":
            text = f"a group of settings ({self.settings.__name__})"
        elif self.kind == "text":
            text = self.describe or "a text"
        else:  # pragma: no cover - a class declared a kind this module does not know
            raise AssertionError(self.kind)
        return text + (" or null" if self.nullable else "")

    # --- reading ------------------------------------------------------------------------------

    def _in_bounds(self, value) -> bool:
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        if self.high is not None and (value > self.high or (self.high_open and value == self.high)):
            return False
        return True

    def _number(self, value) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            if isinstance(value, str):
                # YAML 1.1 reads 1e-3 (no dot) as a string
                raise _Invalid(f"must be {self.allowed()}; write it as a decimal, e.g. 0.001 (YAML reads 1e-3 as text)")
            raise _Invalid(f"must be {self.allowed()}")
        value = float(value)
        if not math.isfinite(value) or not self._in_bounds(value):
            raise _Invalid(f"must be {self.allowed()}")
        return value

    def convert(self, value, where: str, label: str, name: str | None):
        """``value`` as the field's type, or :class:`_Invalid` saying what is allowed."""
        if value is None and self.nullable:
            return None
        if self.kind == "number":
            return self._number(value)
        if self.kind == "integer":
            whole = isinstance(value, int) or (isinstance(value, float) and value.is_integer())
            if isinstance(value, bool) or not whole or not self._in_bounds(value):
                raise _Invalid(f"must be {self.allowed()}")
            return int(value)
        if self.kind == "choice":
            if isinstance(value, bool) or value not in self.choices:
                raise _Invalid(f"must be {self.allowed()}")
            return value
        if self.kind == "flag":
            if not isinstance(value, bool):
                raise _Invalid(f"must be {self.allowed()}")
            return value
        if self.kind == "numbers":
            if not isinstance(value, (list, tuple)) or (self.size is not None and len(value) != self.size):
                raise _Invalid(f"must be {self.allowed()}")
            out = tuple(self._number(v) for v in value)
            if self.ordered and any(a > b for a, b in zip(out, out[1:])):
                raise _Invalid(f"must be {self.allowed()}")
            return out
        if self.kind == "names":
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                raise _Invalid(f"must be {self.allowed()}")
            unknown = [v for v in value if self.choices is not None and v not in self.choices]
            if unknown:
                raise _Invalid(f"{unknown[0]!r} is unknown: must be {self.allowed()}")
            return tuple(value)
        if self.kind == "text":
            if not isinstance(value, str) or (self.pattern is not None and not re.fullmatch(self.pattern, value)):
                raise _Invalid(f"must be {self.allowed()}")
            return value
        if self.kind == "group":
            if isinstance(value, self.settings):
                return value
            if not isinstance(value, Mapping):
                raise _Invalid(f"must be {self.allowed()}")
            return self.settings._from_group(value, where, label, name, {})
        raise AssertionError(self.kind)  # pragma: no cover


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _field(check: Check):
    return field(metadata={"check": check, "unit": check.unit})


def number(*, low=None, high=None, low_open=False, high_open=False, unit="", nullable=False, param=None):
    """A real number (an int in params.yaml is read as a float), optionally bounded."""
    return _field(Check("number", low, high, low_open, high_open, nullable=nullable, unit=unit, param=param))


def integer(*, low=None, high=None, unit="", nullable=False, param=None):
    """A whole number (``3`` or ``3.0``), optionally bounded."""
    return _field(Check("integer", low, high, nullable=nullable, unit=unit, param=param))


def choice(*choices, nullable=False, param=None):
    """One of a few fixed values (usually names)."""
    return _field(Check("choice", choices=tuple(choices), nullable=nullable, param=param))


def flag(*, param=None):
    """true or false."""
    return _field(Check("flag", param=param))


def numbers(*, size=None, low=None, high=None, low_open=False, ordered=False, unit="", param=None):
    """A list of numbers (a tuple of floats), of ``size`` items if given, each bounded."""
    return _field(Check("numbers", low, high, low_open, size=size, ordered=ordered, unit=unit, param=param))


def names(*, choices=None, param=None):
    """A list of strings (a tuple), each one of ``choices`` if given."""
    return _field(Check("names", choices=None if choices is None else tuple(choices), param=param))


def text(*, pattern=None, describe="", nullable=False, param=None):
    """A string, matching the regular expression ``pattern`` whole if given; ``describe`` says
    what a valid one is in the error (e.g. ``'none, local or a scheduler address'``)."""
    return _field(Check("text", pattern=pattern, describe=describe, nullable=nullable, param=param))


def group(settings: type, *, param=None):
    """A nested group of params, read by its own settings class (e.g. ``synthesize.layout``)."""
    return _field(Check("group", settings=settings, param=param))


def _fail(label: str, where: str, value, message: str) -> ParamsError:
    shown = "{...}" if isinstance(value, Mapping) else repr(value)
    return ParamsError(f"{label}: {where} = {shown}: {message}")


def _lookup(data: Mapping, dotted: str, label: str, allowed: str | None = None):
    node: Any = data
    seen = []
    for part in dotted.split("."):
        if not isinstance(node, Mapping):
            raise ParamsError(f"{label}: {'.'.join(seen)} must be a group of settings, got {node!r}")
        seen.append(part)
        if part not in node:
            hint = f" ({allowed})" if allowed else ""
            raise ParamsError(f"{label} has no {'.'.join(seen)}: add it{hint}")
        node = node[part]
    return node


@dataclass(frozen=True)
class Settings:
    """Base of every stage's settings: a frozen dataclass read from params.yaml and checked.

    A subclass sets ``GROUP`` to its params group (``"fit_model"``; ``"{name}"`` stands for the
    dataset or building a per-item stage runs for, as in ``"datasets.{name}"``) and declares
    one field per key of the group. A field given ``param="seed"`` reads that dotted name
    instead, so a stage can read a value outside its group. A subclass may override
    :meth:`validate` for rules that tie fields together.
    """

    GROUP: ClassVar[str | None] = None

    # --- where each field comes from --------------------------------------------------------

    @classmethod
    def _source(cls, f, group: str | None, name: str | None = None) -> str:
        check: Check = f.metadata["check"]
        if check.param is not None:
            return check.param if name is None else check.param.format(name=name)
        if group is None:
            raise TypeError(f"{cls.__name__}.{f.name} has neither a GROUP nor a param= to read it from")
        return f"{group}.{f.name}"

    @classmethod
    def dvc_params(cls) -> list[str]:
        """What the stage's ``params:`` in dvc.yaml declares, ``{name}`` for the item.

        The whole ``GROUP`` if a field reads from it, and every value read from elsewhere.
        """
        out = []
        for f in fields(cls):
            source = cls._source(f, cls.GROUP)
            entry = cls.GROUP if cls.GROUP is not None and source == f"{cls.GROUP}.{f.name}" else source
            if entry not in out:
                out.append(entry)
        return out

    @classmethod
    def group_keys(cls) -> list[str]:
        """The keys of ``GROUP`` in params.yaml: the fields that read from it."""
        return [f.name for f in fields(cls) if cls._source(f, cls.GROUP) == f"{cls.GROUP}.{f.name}"]

    # --- reading ----------------------------------------------------------------------------

    @classmethod
    def from_params(cls, path: str | Path = PARAMS_FILE, *, name: str | None = None, **overrides):
        """Read and check the stage's params from ``path``; ``overrides`` replace values by field name.

        Parameters
        ----------
        path : path-like
            The params file (the workspace copy, which ``dvc exp run -S`` edits).
        name : str, optional
            The dataset or building of a per-item stage (fills ``{name}`` in ``GROUP``).
        **overrides
            Field values to use instead of the file's, checked like them. A nested group
            takes a mapping of some of its keys.

        Raises
        ------
        ParamsError
            One line: the file, ``group.key``, the value and what is allowed.
        """
        return cls.from_dict(load_params(path), name=name, label=str(path), **overrides)

    @classmethod
    def from_dict(cls, data: Mapping, *, name: str | None = None, label: str = PARAMS_FILE, **overrides):
        """Like :meth:`from_params`, from the already-parsed contents of params.yaml."""
        if name is None and any("{name}" in entry for entry in cls.dvc_params()):
            raise TypeError(f"{cls.__name__} reads one dataset's or building's params: pass name=")
        group = None if cls.GROUP is None else cls.GROUP.format(name=name)
        return cls._build(data, group, label, name, overrides)

    @classmethod
    def from_mapping(cls, node: Mapping, where: str | None = None, label: str = PARAMS_FILE):
        """Read the class from its group alone, e.g. a dict holding ``synthesize.layout``'s keys.

        ``where`` names the group in messages (default ``GROUP``, ``NAME`` for ``{name}``).
        """
        where = where or cls.GROUP.format(name="NAME")
        return cls._from_group(node, where, label, None, {})

    @classmethod
    def _from_group(cls, node: Mapping, where: str, label: str, name: str | None, overrides: dict):
        """Read the class from one group ``node`` found at dotted ``where``."""
        root: dict = {}
        cursor = root
        parts = where.split(".")
        for part in parts[:-1]:
            cursor = cursor.setdefault(part, {})
        cursor[parts[-1]] = node
        return cls._build(root, where, label, name, overrides)

    @classmethod
    def _build(cls, data: Mapping, group: str | None, label: str, name: str | None, overrides: dict):
        overrides = dict(overrides)
        own = []
        values = {}
        if group is not None:
            node = _lookup(data, group, label, f"the group of {cls.__name__}'s settings")
            if not isinstance(node, Mapping):
                raise _fail(label, group, node, f"must be a group of settings ({cls.__name__})")
            own = [f.name for f in fields(cls) if cls._source(f, group) == f"{group}.{f.name}"]
            for key in node:
                if key not in own:
                    close = difflib.get_close_matches(str(key), own, n=1)
                    hint = f"did you mean {close[0]}? " if close else ""
                    takes = ", ".join(own) if own else "no settings"
                    raise _fail(label, f"{group}.{key}", node[key], f"unknown key: {hint}{group} takes {takes}")
        for f in fields(cls):
            check: Check = f.metadata["check"]
            where = cls._source(f, group, name)
            if f.name in overrides:
                raw = overrides.pop(f.name)
                if check.kind == "group" and isinstance(raw, Mapping):
                    raw = {**_lookup(data, where, label), **raw}
            else:
                raw = _lookup(data, where, label, f"must be {check.allowed()}")
            try:
                values[f.name] = check.convert(raw, where, label, name)
            except _Invalid as exc:
                raise _fail(label, where, raw, str(exc)) from None
        if overrides:
            raise TypeError(f"{cls.__name__} has no setting {', '.join(sorted(overrides))}")
        settings = cls(**values)

        def fail(key: str, message: str):
            f = next(f for f in fields(cls) if f.name == key)
            return _fail(label, cls._source(f, group, name), values[key], message)

        settings.validate(fail)
        return settings

    def validate(self, fail: Callable[[str, str], ParamsError]) -> None:
        """Rules that tie fields together; ``raise fail(field, message)`` on a broken one."""
