"""CSV export of result tables (pandas DataFrames): written to a temporary name and renamed, like the
NetCDF files (io/_netcdf.py, atomic_output: no special file replaced, a full disk said); read back to an
equal DataFrame. A table's ``attrs["comments"]`` (lines of text: what it is, its provenance, its units)
go before the header row as ``# `` lines, which read_table skips."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from .._errors import InputError
from ._netcdf import atomic_output

_NAN = "NaN"  # written for a missing number, so that an empty text field stays an empty string
COMMENT = "# "


def write_table(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write ``table`` to ``path`` as CSV (its ``attrs["comments"]`` lines as ``# `` lines, a header row, no
    index column; floats in full precision, missing numbers as NaN, empty strings as empty fields); returns
    the path.

    Parameters
    ----------
    table : pandas.DataFrame
        the table.
    path : str or os.PathLike
        the CSV file.

    Returns
    -------
    pathlib.Path
        the path written.

    Raises
    ------
    ValueError
        not a DataFrame, or something other than a writable regular file at ``path`` (atomic_output).
    OSError
        a folder that cannot be written, or a full disk (errno ENOSPC, naming ``path``).
    """
    if not isinstance(table, pd.DataFrame):
        raise InputError(f"table is a {type(table).__name__}: must be a pandas.DataFrame")
    comments = [str(c) for c in table.attrs.get("comments", ())]
    bad = [c for c in comments if "\n" in c or "\r" in c]
    if bad:
        raise InputError(f"table.attrs['comments'] has a line break in {bad[0]!r}: give one line per entry")
    path = Path(path)
    with atomic_output(path) as tmp:
        if comments:
            with open(tmp, "w", encoding="utf-8", newline="") as f:
                f.writelines(f"{COMMENT}{c}".rstrip() + "\n" for c in comments)
        table.to_csv(tmp, mode="a" if comments else "w", index=False, na_rep=_NAN, lineterminator="\n")
    return path


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """The CSV table at ``path`` (as write_table writes it): its leading ``#`` lines skipped (they are
    the table's ``attrs["comments"]`` again), only NaN read as missing, so empty text fields come back as
    empty strings.

    Parameters
    ----------
    path : str or os.PathLike
        a CSV file.

    Returns
    -------
    pandas.DataFrame
        the table.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such table")
    comments = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.startswith("#"):
                break
            comments.append(line[len(COMMENT) :].rstrip("\n") if line.startswith(COMMENT) else line[1:].rstrip("\n"))
    table = pd.read_csv(path, keep_default_na=False, na_values=[_NAN], skiprows=len(comments))
    if comments:
        table.attrs["comments"] = comments
    return table
