"""Checks of values read from the package's TOML files (study files, tolerance sections): each failure an
InputError naming the key path (``design.input[1].distribution``), the value and what is valid. Shared
by study/_spec.py and tolerance/_spec.py, so that every file the package reads says the same things
the same way; the checks of a single value, and their messages, are those of _checks.py."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ._checks import bounds, check_choice, check_range, fmt, unknown_key, wrong_type
from ._errors import InputError

# Seeds are below SEED_LIMIT = 2**63: numpy's PCG64 and SALib take any non-negative integer, but the
# seed is stored as a NetCDF integer attribute, which holds 64 bits (int64 is the portable one).
SEED_LIMIT = 2**63


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The tables of a TOML file's ``text``; a syntax error (or nesting too deep for tomllib, which recurses
    once per level of arrays and inline tables) an InputError "``source``: not valid TOML: ..."."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{source}: not valid TOML: nested too deeply (arrays or inline tables)") from None


def fail(path: str, message: str) -> InputError:
    """The InputError of the value at ``path`` (raise it): "``path`` = ..." where ``message`` starts with
    its value ("= 3 must be > low"), the one form of _checks.py; else "``path``: ``message``"."""
    return InputError(f"{path} {message}" if message.startswith("= ") else f"{path}: {message}")


def table_keys(path: str, table: Any, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping[str, Any]:
    """``table`` after checking that it is a table, with no key outside ``allowed`` and every ``required`` one."""
    if not isinstance(table, Mapping):
        raise fail(path, f"has the wrong type {type(table).__name__}: expected a table")
    for key in table:
        if key not in allowed:
            raise unknown_key(path, key, allowed)
    for key in required:
        if key not in table:
            raise fail(f"{path}.{key}" if path else key, "is required")
    return table


def number(
    path: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    integer: bool = False,
) -> float:
    """``value`` as a finite number in [low, high] (``low_open``: > low), an int where ``integer`` (a TOML
    float of an integer value, ``3.0``, is one)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise wrong_type(path, value, "an integer" if integer else "a number")
    if not math.isfinite(value):
        raise InputError(f"{path} = {fmt(value)} is not finite")
    if integer and not float(value).is_integer():
        raise InputError(f"{path} = {fmt(value)} is not valid: must be an integer")
    check_range(path, value, rules=bounds(low, high, low_open), integer=integer)
    return int(value) if integer else float(value)


def seed(path: str, value: Any) -> int:
    """``value`` as a random seed: an integer in [0, SEED_LIMIT)."""
    if isinstance(value, int) and not isinstance(value, bool):  # before number: float() of a huge int overflows
        if not 0 <= value < SEED_LIMIT:
            raise fail(path, f"= {value!r} is out of range: must be in [0, 2**63 - 1] (stored as a NetCDF int64)")
        return value
    seed = number(path, value, low=0, integer=True)
    if seed >= SEED_LIMIT:
        raise fail(path, f"= {value!r} is out of range: must be in [0, 2**63 - 1] (stored as a NetCDF int64)")
    return seed


def choice(path: str, value: Any, valid: tuple[str, ...]) -> str:
    """``value`` after checking that it is one of ``valid``."""
    return check_choice(path, value, valid)


def boolean(path: str, value: Any) -> bool:
    """``value`` after checking that it is true or false."""
    if not isinstance(value, bool):
        raise wrong_type(path, value, "true or false")
    return value
