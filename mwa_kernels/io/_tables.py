"""CSV export of result tables (pandas DataFrames): written to a temporary name and renamed, like the
NetCDF files (io/_netcdf.py, atomic_output: no special file replaced, a full disk said); read back to an
equal DataFrame."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

from .._errors import InputError
from ._netcdf import atomic_output

_NAN = "NaN"  # written for a missing number, so that an empty text field stays an empty string


def write_table(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Write ``table`` to ``path`` as CSV (a header row, no index column; floats in full precision,
    missing numbers as NaN, empty strings as empty fields); returns the path.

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
    path = Path(path)
    with atomic_output(path) as tmp:
        table.to_csv(tmp, index=False, na_rep=_NAN)
    return path


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """The CSV table at ``path`` (as write_table writes it): only NaN is read as missing, so empty
    text fields come back as empty strings.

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
    return pd.read_csv(path, keep_default_na=False, na_values=[_NAN])
