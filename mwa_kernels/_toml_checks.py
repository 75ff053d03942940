"""Checks of values read from the package's TOML files (study files, tolerance sections): each failure an
InputError naming the key path (``design.input[1].distribution``), the value and what is valid. Shared
by study/_spec.py and tolerance/_spec.py, so that every file the package reads says the same things
the same way."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ._errors import InputError

# Seeds are below SEED_LIMIT = 2**63: numpy's PCG64 and SALib take any non-negative integer, but the
# seed is stored as a NetCDF integer attribute, which holds 64 bits (int64 is the portable one).
SEED_LIMIT = 2**63


def fail(path: str, message: str) -> InputError:
    """The InputError "``path``: ``message``" (raise it)."""
    return InputError(f"{path}: {message}")


def table_keys(path: str, table: Any, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping[str, Any]:
    """``table`` after checking that it is a table, with no key outside ``allowed`` and every ``required`` one."""
    if not isinstance(table, Mapping):
        raise fail(path, f"must be a table, got {type(table).__name__}")
    for key in table:
        if key not in allowed:
            raise fail(f"{path}.{key}" if path else key, f"unknown key (valid: {', '.join(allowed)})")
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
    """``value`` as a finite number in [low, high] (``low_open``: > low), an int where ``integer``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(path, f"must be a number, got {value!r}")
    if integer and not float(value).is_integer():
        raise fail(path, f"must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise fail(path, f"must be finite, got {value!r}")
    if low is not None and (value < low or (low_open and value == low)):
        raise fail(path, f"= {value!r} is out of range: must be {'>' if low_open else '>='} {low}")
    if high is not None and value > high:
        raise fail(path, f"= {value!r} is out of range: must be <= {high}")
    return int(value) if integer else float(value)


def seed(path: str, value: Any) -> int:
    """``value`` as a random seed: an integer in [0, SEED_LIMIT)."""
    if isinstance(value, int) and not isinstance(value, bool):  # before _number: float() of a huge int overflows
        if not 0 <= value < SEED_LIMIT:
            raise fail(path, f"= {value!r} is out of range: must be in [0, 2**63 - 1] (stored as a NetCDF int64)")
        return value
    seed = number(path, value, low=0, integer=True)
    if seed >= SEED_LIMIT:
        raise fail(path, f"= {value!r} is out of range: must be in [0, 2**63 - 1] (stored as a NetCDF int64)")
    return seed


def choice(path: str, value: Any, valid: tuple[str, ...]) -> str:
    """``value`` after checking that it is one of ``valid``."""
    if value not in valid:
        raise fail(path, f"= {value!r} is not valid (valid: {', '.join(valid)})")
    return value


def boolean(path: str, value: Any) -> bool:
    """``value`` after checking that it is true or false."""
    if not isinstance(value, bool):
        raise fail(path, f"must be true or false, got {value!r}")
    return value
