"""A self-contained HTML report of any result the package writes (``mwa report RESULT.nc -o REPORT.html``,
docs/report.md): one file, its figures embedded as PNG, no script, no external resource.

What it holds depends on the result's kind (result_kind): every report has the provenance (package
version, git state, study file, timings), the dataset summary, every variable and every attribute; a study
result adds its design, its failures, its lines, sensitivity and, for a random design, tolerance
statistics; a run-up its waterfalls, its disturbance model and its PSDs; a Campbell result the diagram,
its modes and crossings; a tolerance design its answer, Pareto set, figures and verification; an
identification its estimates, records and fit; a disturbance model its table and figures. Every number a
table shows carries its full value and where it was read from (``data-value``, ``data-ref``).

The ``html`` format of the writer registry (io.write: ``.html``, ``.htm``) writes it, registered when this
package is imported (the registry imports it through its entry point, pyproject.toml)."""

from __future__ import annotations

import os
from pathlib import Path

from .._errors import InputError
from ..io import atomic_output, register_writer
from ._html import document
from ._kinds import KINDS, result_kind, sections


def _check(ds) -> None:
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise InputError(f"ds is a {type(ds).__name__}: a report is made of an xarray.Dataset (a result)")


def report_html(ds, *, title: str | None = None, source: str | None = None) -> str:
    """The HTML report of the result ``ds``: one self-contained page (figures embedded as PNG data URIs,
    inline style, no script, no external resource) with the sections of its kind (result_kind).

    Parameters
    ----------
    ds : xarray.Dataset
        a result (any dataset: one the package did not write gets the generic sections).
    title : str, optional
        the page's title (default: the result's ``title`` attribute).
    source : str, optional
        the file the result was read from, named in the provenance (default: the dataset's
        ``encoding["source"]`` where xarray recorded it).

    Returns
    -------
    str
        the HTML document.

    Raises
    ------
    ValueError
        ``ds`` that is not a Dataset.
    """
    _check(ds)
    source = source if source is not None else ds.encoding.get("source")
    kind = result_kind(ds)
    what = ds.attrs.get("summary") or ds.attrs.get("description") or ""
    lead = KINDS[kind][0].upper() + KINDS[kind][1:] + (f": {what}" if what else "")
    title = title or str(ds.attrs.get("title") or "mwa_kernels result")
    return document(title, lead, sections(ds, kind, None if source is None else str(source)), kind=kind)


def write_report(ds, path: str | os.PathLike, *, title: str | None = None, source: str | None = None) -> Path:
    """Write the HTML report of ``ds`` (report_html) to ``path`` as every file of the package is written
    (io.atomic_output: under a temporary name renamed at the end, nothing but a regular file replaced).

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    path : str or os.PathLike
        the HTML file.
    title : str, optional
        the page's title.
    source : str, optional
        the file the result was read from.

    Returns
    -------
    pathlib.Path
        the path written.

    Raises
    ------
    ValueError
        ``ds`` that is not a Dataset, or a path that is not a regular file's.
    """
    _check(ds)
    text = report_html(ds, title=title, source=source)
    path = Path(path)
    with atomic_output(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return path


def _is_dataset(obj) -> bool:
    import xarray as xr

    return isinstance(obj, xr.Dataset)


register_writer(
    "html",
    suffixes=(".html", ".htm"),
    accepts=("an xarray.Dataset", _is_dataset),
    write=write_report,
    description="a self-contained HTML report of a result (mwa report; mwa_kernels.report)",
)

__all__ = ["KINDS", "report_html", "result_kind", "write_report"]
