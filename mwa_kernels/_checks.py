"""The one check of a single value, and the one form of its message, for every input the package takes
(parameter fields, study and tolerance files through _toml_checks.py, command-line values, library
arguments): ``<name> = <value>[ unit] <what is wrong>: must be <what is valid>``, e.g.
``operation.speed_rpm = 200000 rpm is out of range: must be in [0, 100000] rpm`` or
``design.kind = 'latin' is not valid: must be one of single, grid``. ``<name>`` is the caller's name of
the value (a field, a key path, an argument). A key of a table that is not among its keys has the one form
``<key path>: unknown key[, did you mean '<key path>'?] (valid[ <where>]: <keys>)`` (``unknown_key``)."""

from __future__ import annotations

import difflib
import math
import numbers
import operator
from collections.abc import Mapping, Sequence
from typing import Any

from ._errors import InputError

#: The range rules a check takes (the metadata keys of the parameter fields): its test, and its symbol
#: as a one-sided bound and as an interval's bracket.
RULES = {
    "min": (">=", operator.ge, "["),
    "min_exclusive": (">", operator.gt, "("),
    "max": ("<=", operator.le, "]"),
    "max_exclusive": ("<", operator.lt, ")"),
}


def fmt(x: Any) -> str:
    """Short, exact text for a value in a message (50.0 -> '50', 0.003 -> '0.003', 'a' -> "'a'")."""
    if isinstance(x, float) and math.isfinite(x) and x.is_integer() and abs(x) < 1e16:
        return str(int(x))
    return str(int(x)) if isinstance(x, numbers.Integral) and not isinstance(x, bool) else repr(x)


def unit_text(unit: str) -> str:
    """`` unit`` after a number in a message; nothing for a dimensionless one (``-``)."""
    return "" if unit in ("-", "") else f" {unit}"


def wrong_type(name: str, value: Any, expected: str) -> InputError:
    """The error of a value of the wrong type (raise it)."""
    return InputError(f"{name} = {value!r} has the wrong type {type(value).__name__}: expected {expected}")


def as_number(name: str, value: Any, unit: str = "-", integer: bool = False) -> Any:
    """``value`` as a finite float (or, where ``integer``, an int); a bool is refused, being a mistake as a
    number."""
    want = numbers.Integral if integer else numbers.Real
    if isinstance(value, bool) or not isinstance(value, want):
        raise wrong_type(
            name, value, "an integer" if integer else f"a real number{f' [{unit}]' if unit_text(unit) else ''}"
        )
    if integer:
        return int(value)
    if not math.isfinite(value := float(value)):
        raise InputError(f"{name} = {fmt(value)}{unit_text(unit)} is not finite")
    return value


def bounds(
    low: float | None = None, high: float | None = None, low_open: bool = False, high_open: bool = False
) -> dict[str, float]:
    """The range rules (RULES keys) of the interval from ``low`` to ``high`` (None: unbounded there;
    ``*_open``: that end excluded)."""
    rules: dict[str, float] = {}
    if low is not None:
        rules["min_exclusive" if low_open else "min"] = low
    if high is not None:
        rules["max_exclusive" if high_open else "max"] = high
    return rules


def check_range(
    name: str,
    value: float,
    unit: str = "-",
    rules: Mapping[str, Any] | None = None,
    integer: bool = False,
    bound_name: str | None = None,
) -> None:
    """Raise unless ``value`` meets the range ``rules`` (RULES keys -> bound; see ``bounds``);
    ``bound_name`` names a bound that comes from another value (e.g. 'ball_diameter/2')."""
    found = [(RULES[k], rules[k]) for k in RULES if k in (rules or {})]
    if all(test(value, b) for (_, test, _), b in found):
        return
    if len(found) == 2:  # an interval: "in [0, 45) deg"
        lo, hi = found
        text = f"in {lo[0][2]}{fmt(lo[1])}, {fmt(hi[1])}{hi[0][2]}{unit_text(unit)}"
    else:
        (op, _, _), b = found[0]
        text = f"{op} {bound_name + ' = ' if bound_name else ''}{fmt(b)}{unit_text(unit)}"
    raise InputError(
        f"{name} = {fmt(value)}{unit_text(unit)} is out of range: must be {'an integer ' if integer else ''}{text}"
    )


def check_choice(name: str, value: Any, valid: Sequence[str]) -> str:
    """``value`` after checking that it is one of ``valid``."""
    if not isinstance(value, str) or value not in valid:
        raise InputError(f"{name} = {value!r} is not valid: must be one of {', '.join(valid)}")
    return value


def unknown_key(
    path: str, key: Any, valid: Sequence[str], *, where: str = "", suggestion: str | None = None
) -> InputError:
    """The error of ``key`` of the table at ``path`` ('' at the top) that is not among ``valid`` (raise it):
    its full key path, the closest valid key (or ``suggestion``, a key path the caller knows better, e.g.
    the key's own table) and the valid keys, ``where`` saying where they are valid ('in a profile table')."""
    prefix = f"{path}." if path else ""
    if suggestion is None:
        close = difflib.get_close_matches(str(key), list(valid), n=1)
        suggestion = f"{prefix}{close[0]}" if close else None
    hint = f", did you mean '{suggestion}'?" if suggestion else ""
    return InputError(f"{prefix}{key}: unknown key{hint} (valid{' ' + where if where else ''}: {', '.join(valid)})")
