"""The sections every report has, whatever the result: its provenance (who made it, from what, with which
package and git state, how long it took), its study file, the dataset summary (io.dataset_summary, as
``mwa info`` prints it), every variable with its dims, unit and range, and every other attribute."""

from __future__ import annotations

import numpy as np

from .._version import __version__
from ._html import Section, cell, is_number, paragraph, preformatted, ref, table

#: The attributes that say where a result comes from, in the order the provenance table lists them (those
#: a result has: a study's, a tolerance design's, an identification's, a disturbance model's).
PROVENANCE_ATTRS = (
    "title",
    "summary",
    "study_name",
    "study",
    "description",
    "analysis",
    "analysis_method",
    "design",
    "seed",
    "formulation",
    "campaign_name",
    "campaign_path",
    "campaign_sha256",
    "identified_by",
    "package_version",
    "git_commit",
    "git_state",
    "created",
    "arch",
    "precision",
    "study_fingerprint",
    "Conventions",
)
#: Words in an attribute's name that make it a timing [s].
TIMING_WORDS = ("wall_time", "elapsed")


def attribute_cell(ds, key: str):
    """The table cell of attribute ``key`` of ``ds``: a number (or a list of numbers) with its reference,
    else its text.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    key : str
        the attribute.

    Returns
    -------
    Cell or str
        the cell.
    """
    value = ds.attrs[key]
    if is_number(value):
        return cell(value, ref("dataset", attr=key))
    if isinstance(value, np.ndarray) and value.ndim == 1 and value.size and all(is_number(v) for v in value):
        return cell(value, ref("dataset", attr=key))  # a list attribute (speeds_rpm)
    return str(value)


def timing_keys(ds) -> list[str]:
    """The attributes of ``ds`` that hold a wall time [s] (their name has one of TIMING_WORDS).

    Parameters
    ----------
    ds : xarray.Dataset
        a result.

    Returns
    -------
    list of str
        the attribute names.
    """
    return [k for k in ds.attrs if any(w in k for w in TIMING_WORDS) and is_number(ds.attrs[k])]


def provenance_section(ds, source: str | None) -> Section:
    """Where the result comes from: the provenance attributes it has (PROVENANCE_ATTRS), the file it was
    read from, the package that wrote this report, and the timings it records (or that it records none).

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    source : str, optional
        the file the result was read from.

    Returns
    -------
    Section
        the section.
    """
    rows = [(key, attribute_cell(ds, key)) for key in PROVENANCE_ATTRS if key in ds.attrs]
    rows.append(("result file", source or "(not given: the dataset was not read from a file)"))
    rows.append(("report written by", f"mwa_kernels {__version__} (mwa report, mwa_kernels.report)"))
    parts = [table(["item", "value"], rows)]
    timings = timing_keys(ds)
    if timings:
        parts.append(
            table(["timing", "wall time [s]"], [(k, cell(ds.attrs[k], ref("dataset", attr=k))) for k in timings])
        )
    else:
        parts.append(paragraph("The result records no timings (none of its attributes is a wall time).", note=True))
    return Section("provenance", "Provenance", parts)


def study_file_section(ds) -> Section | None:
    """The study file the result was run from, as it was written (attribute ``study_file``); None if the
    result has none.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.

    Returns
    -------
    Section or None
        the section.
    """
    text = ds.attrs.get("study_file")
    if not text:
        return None
    return Section("study-file", "Study file", [preformatted(str(text))])


def summary_section(ds) -> Section:
    """What the dataset holds in a few lines (io.dataset_summary, ``mwa info``'s text).

    Parameters
    ----------
    ds : xarray.Dataset
        the result.

    Returns
    -------
    Section
        the section.
    """
    from ..io import dataset_summary

    return Section("summary", "Dataset summary", [preformatted(dataset_summary(ds))])


def unit_text(variable) -> str:
    """The unit of a variable in words: its ``units``, or the coordinate that holds one per entry
    (``units_by_channel`` and the like); "" without one.

    Parameters
    ----------
    variable : xarray.DataArray
        the variable.

    Returns
    -------
    str
        the unit.
    """
    if "units" in variable.attrs:
        return str(variable.attrs["units"])
    by = [(k, v) for k, v in variable.attrs.items() if k.startswith("units_by_")]
    return f"per {by[0][0][len('units_by_') :]}: {by[0][1]}" if by else ""


def unit_cell(variable) -> str:
    """The unit of a variable as a table cell shows it: unit_text, the dimensionless "1" said in words
    (a cell that reads "1" would be taken for a number).

    Parameters
    ----------
    variable : xarray.DataArray
        the variable.

    Returns
    -------
    str
        the unit.
    """
    unit = unit_text(variable)
    return "1 (dimensionless)" if unit == "1" else unit


def finite_range(values) -> tuple[float, float] | None:
    """(min, max) of the finite entries of a numeric array; None when it has none (or is not numeric).

    Parameters
    ----------
    values : array_like
        the array.

    Returns
    -------
    tuple of float, or None
        its range.
    """
    values = np.asarray(values)
    if values.dtype.kind not in "iuf" or values.size == 0:
        return None
    finite = values[np.isfinite(values)] if values.dtype.kind == "f" else values
    if finite.size == 0:
        return None
    return finite.min(), finite.max()


def variables_section(ds) -> Section:
    """Every variable and coordinate of the dataset: its dims, unit, type, finite range and description.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.

    Returns
    -------
    Section
        the section.
    """
    rows = []
    for name, variable in [*ds.data_vars.items(), *ds.coords.items()]:
        span = finite_range(variable.values)
        low, high = (
            (cell(span[0], ref("dataset", var=name, stat="min")), cell(span[1], ref("dataset", var=name, stat="max")))
            if span is not None
            else ("", "")
        )
        dims = ", ".join(f"{d}: {ds.sizes[d]}" for d in variable.dims) or "(scalar)"
        rows.append(
            (
                name,
                "coordinate" if name in ds.coords else "variable",
                dims,
                unit_cell(variable),
                str(variable.dtype),
                low,
                high,
                str(variable.attrs.get("long_name", "")),
            )
        )
    header = ["name", "kind", "dims", "unit", "type", "min (finite)", "max (finite)", "description"]
    return Section("variables", "Variables", [table(header, rows)])


def attributes_section(ds, shown: tuple[str, ...] = PROVENANCE_ATTRS) -> Section:
    """The attributes of the dataset not shown elsewhere in the report (``shown``, and the study file):
    its settings (simulation_*, spectrum_*, ...) and everything else it records.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    shown : tuple of str
        the attributes shown in other sections.

    Returns
    -------
    Section
        the section.
    """
    hidden = {*shown, "study_file", *timing_keys(ds)}
    rows = [(key, attribute_cell(ds, key)) for key in ds.attrs if key not in hidden]
    parts = [table(["attribute", "value"], rows)] if rows else [paragraph("No other attributes.", note=True)]
    return Section("attributes", "Attributes", parts)
