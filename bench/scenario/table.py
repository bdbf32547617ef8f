"""Reading a TOML table against a schema, with one-line messages naming the file and the key.

:class:`Table` wraps one parsed table: typed getters check each value (type, length, sign,
choices) and record it as read, :meth:`Table.expect` rejects unknown keys (with the nearest
known key as a hint) and :meth:`Table.finish` rejects any key left unread. Every problem is a
:class:`ScenarioError` whose message is ``<file>: <dotted.key>: <problem>``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rotation import Array

#: Marks a key without default: reading it when absent is an error.
REQUIRED: Any = object()


class ScenarioError(CdrpmError):
    """A scenario file is missing, is not TOML, or breaks the schema.

    Attributes:
        file: the file as shown in the message.
        key: the dotted key at fault (``"open_loop.tensions"``), or None for the whole file.
        problem: what is wrong with it.
    """

    def __init__(self, file: str | Path, key: str | None, problem: str) -> None:
        self.file = str(file)
        self.key = key
        self.problem = problem
        where = f"{self.file}: {key}: " if key else f"{self.file}: "
        super().__init__(where + problem)

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.file, self.key, self.problem))


def kind_of(value: object) -> str:
    """How a TOML value reads in a message: ``"a table"``, ``"the string 'x'"``, ..."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return f"{value!r}"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def whole_multiple(big: float, small: float) -> bool:
    """True when ``big / small`` is a whole number (to 1e-9 relative)."""
    ratio = big / small
    return ratio >= 1.0 - 1e-9 and abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def read_description(top: Table) -> str:
    """A scenario's ``description``, its lines joined and its runs of spaces made one (a
    TOML multi-line string reads as one paragraph).

    Raises:
        ScenarioError: ``description`` is missing, not a string, or empty.
    """
    description = top.string("description")
    if not description.strip():
        raise top.error("description", "empty")
    return " ".join(description.split())


def readonly(*arrays: Array) -> None:
    """Make arrays read-only (a frozen scenario must not change under its users)."""
    for a in arrays:
        a.setflags(write=False)


class Table:
    """A TOML table being read: knows its file and dotted name, rejects leftover keys.

    Args:
        file: the file, as shown in messages.
        name: the table's dotted name (``"engines.mujoco"``), ``""`` for the top level.
        data: the parsed table.
    """

    def __init__(self, file: str, name: str, data: dict[str, Any]) -> None:
        self.file = file
        self.name = name
        self.data = data
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        """The dotted name of key ``k`` of this table."""
        return f"{self.name}.{k}" if self.name else k

    def error(self, k: str | None, problem: str) -> ScenarioError:
        """The error for key ``k`` (None: the table itself)."""
        return ScenarioError(self.file, self.key(k) if k is not None else self.name, problem)

    def has(self, k: str) -> bool:
        """Whether the file sets key ``k``."""
        return k in self.data

    def get(self, k: str, default: Any) -> Any:
        """The raw value of key ``k``, marked as read; ``default`` when absent
        (:data:`REQUIRED`: an error)."""
        self.used.add(k)
        if k in self.data:
            return self.data[k]
        if default is REQUIRED:
            raise self.error(k, "missing")
        return default

    def expect(self, *known: str) -> None:
        """Reject any key not in ``known`` now, before reading (so that a misspelt key is
        reported as such, not as the correct key missing)."""
        for k in self.data:
            if k not in known:
                close = difflib.get_close_matches(k, known, n=1)
                hint = (
                    f"did you mean {close[0]!r}?"
                    if close
                    else "expected " + (", ".join(sorted(known)) or "no keys")
                )
                raise self.error(k, f"unknown key ({hint})")

    def finish(self) -> None:
        """Reject keys that were not read (a safety net behind :meth:`expect`)."""
        self.expect(*self.used)

    def forbid(self, k: str, why: str) -> None:
        """Reject key ``k`` if present (a table or key that does not apply)."""
        self.used.add(k)
        if k in self.data:
            raise self.error(k, why)

    # ------------------------------------------------------------------ typed getters
    def table(self, k: str, required: bool = False) -> Table:
        """Sub-table ``k`` (empty when absent and not required)."""
        value = self.get(k, REQUIRED if required else {})
        if not isinstance(value, dict):
            raise self.error(k, f"{kind_of(value)}, expected a table")
        return Table(self.file, self.key(k), value)

    def number(
        self,
        k: str,
        default: Any = REQUIRED,
        *,
        minimum: float | None = None,
        positive: bool = False,
        unit: str = "",
    ) -> Any:
        """A finite number as a float (None when absent with default None); ``unit`` is
        shown in messages."""
        value = self.get(k, default)
        if value is None and default is None:
            return None
        return self._check_number(k, value, minimum, positive, unit)

    def _check_number(
        self,
        k: str,
        value: object,
        minimum: float | None = None,
        positive: bool = False,
        unit: str = "",
    ) -> float:
        if not _is_number(value):
            raise self.error(k, f"{kind_of(value)}, expected a number")
        x = float(value)  # type: ignore[arg-type]
        if not math.isfinite(x):
            raise self.error(k, f"{x}, expected a finite number")
        u = f" {unit}" if unit else ""
        if positive and not x > 0:
            raise self.error(k, f"{x:g}{u}, must be > 0")
        if minimum is not None and x < minimum:
            raise self.error(k, f"{x:g}{u}, must be >= {minimum:g}")
        return x

    def integer(self, k: str, default: Any = REQUIRED, *, minimum: int | None = None) -> int:
        """An integer (booleans and floats are refused)."""
        value = self.get(k, default)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(k, f"{kind_of(value)}, expected an integer")
        if minimum is not None and value < minimum:
            raise self.error(k, f"{value}, must be >= {minimum}")
        return int(value)

    def string(self, k: str, default: Any = REQUIRED, choices: Iterable[str] = ()) -> str:
        """A string, one of ``choices`` when given."""
        value = self.get(k, default)
        if not isinstance(value, str):
            raise self.error(k, f"{kind_of(value)}, expected a string")
        options = tuple(choices)
        if options and value not in options:
            raise self.error(k, f"{value!r}, expected one of {', '.join(options)}")
        return value

    def boolean(self, k: str, default: Any = REQUIRED) -> bool:
        """``true`` or ``false``."""
        value = self.get(k, default)
        if not isinstance(value, bool):
            raise self.error(k, f"{kind_of(value)}, expected true or false")
        return value

    def numbers(self, k: str, value: object, length: int | None = None) -> Array:
        """A list of numbers (already fetched) as a float array, checking its length."""
        if not isinstance(value, list):
            raise self.error(k, f"{kind_of(value)}, expected a list of numbers")
        if length is not None and len(value) != length:
            raise self.error(k, f"{len(value)} values, expected {length}")
        for i, item in enumerate(value):
            self._check_number(f"{k}[{i}]", item)
        return np.array(value, dtype=float)

    def vector(self, k: str, length: int | None = None, default: Any = REQUIRED) -> Array:
        """A list of ``length`` numbers (any length when None) as a float array."""
        value = self.get(k, default)
        if isinstance(value, np.ndarray):
            return value.astype(float)
        return self.numbers(k, value, length)

    def rows(self, k: str, width: int) -> Array:
        """A list of rows of ``width`` numbers as an (n, width) array."""
        value = self.get(k, REQUIRED)
        if not isinstance(value, list) or not value:
            raise self.error(k, f"{kind_of(value)}, expected a list of {width}-vectors")
        return np.array(
            [self.numbers(f"{k}[{i}]", row, width) for i, row in enumerate(value)], dtype=float
        )

    def choices(
        self, k: str, options: tuple[str, ...], default: tuple[str, ...]
    ) -> tuple[str, ...]:
        """A non-empty list of distinct strings, each one of ``options``."""
        value = self.get(k, list(default))
        if not isinstance(value, list) or not value:
            raise self.error(k, f"{kind_of(value)}, expected a non-empty list of strings")
        for i, item in enumerate(value):
            if not isinstance(item, str) or item not in options:
                raise self.error(
                    f"{k}[{i}]", f"{kind_of(item)}, expected one of {', '.join(options)}"
                )
        if len(set(value)) != len(value):
            raise self.error(k, "repeats a value")
        return tuple(value)
