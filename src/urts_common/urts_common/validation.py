"""The one validator of the project's YAML inputs: walk the tree, collect every problem, then raise once.

Both the mission scenario (``urts_common.scenario``) and the standalone control simulator's spec
(``urts_control.simulate``) are checked with a :class:`FieldReader`: each reading method takes a parsed YAML
mapping, a key and the dotted path of the mapping (``""`` at the top), returns the value (a default for an
absent or null optional field) or None, and records a ``(field, reason)`` problem instead of stopping at the
first. When the walk is done, :meth:`FieldReader.raise_problems` raises a :class:`ValidationError` subclass
whose text is one ``file: field: reason`` line per problem; the callers turn that into exit code 2 with
nothing started.

A value that has a problem reads as None, and whatever depends on it is left unchecked rather than reported
again: one mistake, one line.
"""

from __future__ import annotations

import math
from collections.abc import Callable

#: The ``default`` of a required field.
MISSING = object()


class ValidationError(ValueError):
    """Every problem found in one input file.

    Parameters
    ----------
    path : str
        The file (or a label for data that came from no file), the first part of every line.
    problems : list of (str, str)
        ``(field, reason)``: the dotted field path (``""`` for the file as a whole) and what is wrong.

    Attributes
    ----------
    path : str
    problems : list of (str, str)
    """

    def __init__(self, path, problems: list[tuple[str, str]]):
        self.path = str(path)
        self.problems = list(problems)
        super().__init__("\n".join(format_problem(self.path, field, reason) for field, reason in self.problems))


def format_problem(path: str, field: str, reason: str) -> str:
    """``path: field: reason``, or ``path: reason`` for a problem of the whole file (``field`` empty)."""
    return f"{path}: {field}: {reason}" if field else f"{path}: {reason}"


class FieldReader:
    """Walks a parsed YAML tree, collecting ``(field, reason)`` problems instead of stopping at the first.

    Every reading method takes ``node`` (a mapping, or None when it had a problem of its own, which then
    reads as None without a further problem), ``key`` and ``field``, the dotted path of ``node``. A
    ``default`` other than :data:`MISSING` makes the field optional: absent or null, it reads as the
    default. A value with a problem reads as None (an empty list for :meth:`sequence`).

    Attributes
    ----------
    problems : list of (str, str)
        What was found so far, in the order found.
    """

    def __init__(self):
        self.problems: list[tuple[str, str]] = []

    def problem(self, field: str, reason: str) -> None:
        """Record one problem."""
        self.problems.append((field, reason))

    def raise_problems(self, error: type[ValidationError], path) -> None:
        """Raise ``error(path, problems)`` if any problem was found.

        Parameters
        ----------
        error : type
            A :class:`ValidationError` subclass (``ScenarioError``, ``SpecError``).
        path : str or path-like
            The file the problems are in.

        Raises
        ------
        ValidationError
            ``error``, listing every problem, one ``path: field: reason`` line each.
        """
        if self.problems:
            raise error(path, self.problems)

    def mapping(self, node, field: str, allowed: tuple[str, ...]) -> dict | None:
        """``node`` itself, which must be a mapping whose keys are all in ``allowed``.

        An unknown key is a problem (the mapping is still returned, its known fields still read); a node that
        is not a mapping is one, and reads as None.
        """
        if not isinstance(node, dict):
            self.problem(field, f"must be a mapping, got {describe(node)}")
            return None
        for key in node:
            if key not in allowed:
                self.problem(join(field, key), f"unknown field (allowed: {', '.join(allowed)})")
        return node

    def section(self, node, key, field: str, allowed: tuple[str, ...], default=MISSING) -> dict | None:
        """``node[key]`` read with :meth:`get`, then checked with :meth:`mapping` (as ``field.key``)."""
        value = self.get(node, key, field, default)
        return None if value is None else self.mapping(value, join(field, key), allowed)

    def get(self, node: dict | None, key, field: str, default=MISSING):
        """``node[key]``; an absent or empty (null) optional field is its default, an absent or empty
        required field a problem."""
        if node is None:
            return None
        if key not in node or node[key] is None:
            if default is MISSING:
                self.problem(
                    join(field, key),
                    "missing required field" if key not in node else "must have a value, got nothing (null)",
                )
                return None
            return default
        return node[key]

    def number(self, node, key, field, default=MISSING, positive=False, nonnegative=False) -> float | None:
        """A finite number (an integer too large for a float is not), as a float."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = join(field, key)
        if not is_number(value):
            self.problem(f, f"must be a number, got {describe(value)}")
            return None
        if not is_finite(value):
            self.problem(f, f"must be finite, got {describe(value)}")
            return None
        if positive and value <= 0:
            self.problem(f, f"must be positive, got {value}")
            return None
        if nonnegative and value < 0:
            self.problem(f, f"must not be negative, got {value}")
            return None
        return float(value)

    def integer(self, node, key, field, default=MISSING, minimum=None, maximum=None) -> int | None:
        """An integer (not a bool, not a float) within ``minimum`` .. ``maximum`` where given."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = join(field, key)
        if isinstance(value, bool) or not isinstance(value, int):
            self.problem(f, f"must be an integer, got {describe(value)}")
            return None
        if minimum is not None and value < minimum:
            self.problem(f, f"must be at least {minimum}, got {short(value)}")
            return None
        if maximum is not None and value > maximum:
            self.problem(f, f"must be at most {maximum}, got {short(value)}")
            return None
        return value

    def string(self, node, key, field, default=MISSING, choices=None) -> str | None:
        """A string, one of ``choices`` where given ("unknown value 'x' (expected one of a, b)")."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = join(field, key)
        if not isinstance(value, str):
            self.problem(f, f"must be a string, got {describe(value)}")
            return None
        if choices is not None and value not in choices:
            self.problem(f, f"unknown value {value!r} (expected one of {', '.join(choices)})")
            return None
        return value

    def choice(self, node, key, field, choices: tuple, default=MISSING):
        """A value of any type that must be one of ``choices`` ("must be one of a, b, got 'x'")."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        if value not in choices:
            self.problem(join(field, key), f"must be one of {', '.join(map(str, choices))}, got {short(value)}")
            return None
        return value

    def vector(self, node, key, field, length, default=MISSING, positive=False, nonnegative=False):
        """A list of ``length`` finite numbers, as a tuple of floats."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        return self._numbers(value, join(field, key), length, positive, nonnegative)

    def matrix(self, node, key, field, columns: int, default=MISSING) -> tuple[tuple[float, ...], ...] | None:
        """A non-empty list of rows, each a list of ``columns`` finite numbers, as a tuple of tuples of floats."""
        value = self.get(node, key, field, default)
        if value is None:
            return None
        f = join(field, key)
        if not isinstance(value, list) or not value:
            self.problem(f, f"must be a list of rows of {columns} numbers, got {describe(value)}")
            return None
        rows = [self._numbers(row, f"{f}[{i}]", columns) for i, row in enumerate(value)]
        return None if any(row is None for row in rows) else tuple(rows)

    def _numbers(self, value, f: str, length: int, positive=False, nonnegative=False) -> tuple[float, ...] | None:
        if not isinstance(value, (list, tuple)) or len(value) != length:
            got = f"{len(value)}" if isinstance(value, (list, tuple)) else describe(value)
            self.problem(f, f"must be a list of {length} numbers, got {got}")
            return None
        out = []
        for i, v in enumerate(value):
            if not is_number(v) or not is_finite(v):
                self.problem(f"{f}[{i}]", f"must be a finite number, got {describe(v)}")
                return None
            if positive and v <= 0:
                self.problem(f"{f}[{i}]", f"must be positive, got {v}")
                return None
            if nonnegative and v < 0:
                self.problem(f"{f}[{i}]", f"must not be negative, got {v}")
                return None
            out.append(float(v))
        return tuple(out)

    def sequence(self, node, key, field, default=MISSING, nonempty=False) -> list:
        """A list (its items unchecked); an empty list if it has a problem."""
        value = self.get(node, key, field, default)
        if value is None:
            return []
        f = join(field, key)
        if not isinstance(value, list):
            self.problem(f, f"must be a list, got {describe(value)}")
            return []
        if nonempty and not value:
            self.problem(f, "must not be empty")
        return value

    def checked(self, check: Callable[..., object], *args) -> bool:
        """Run ``check(*args)``, a checker that raises ``ValueError('field: reason')`` (such as
        ``urts_common.signals.validate_profile``), recording what it raises as a problem; True if it passed."""
        try:
            check(*args)
        except ValueError as exc:
            where, _, reason = str(exc).partition(": ")
            self.problem(where, reason)
            return False
        return True


def join(field: str, key) -> str:
    """The dotted path of ``key`` in ``field`` (``""``: the top)."""
    return f"{field}.{key}" if field else str(key)


def describe(value) -> str:
    """What a value is, for a reason: its type and (shortened) repr, the type alone for a mapping or a list."""
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {short(value)}" if not isinstance(value, (dict, list)) else type(value).__name__


def short(value, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters (a 400-digit integer, a page of text)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def is_number(value) -> bool:
    """An int or a float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_finite(value) -> bool:
    """A number that is finite as a float (an integer too large for a float is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False
