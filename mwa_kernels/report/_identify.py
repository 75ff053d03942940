"""The sections of an identification (the REPORT dataset of ``mwa identify --report``,
identify.Identification.dataset): every parameter's estimate with its standard uncertainty, the records and
their speeds, how well the identified wheel explains each line, with the figure (plotting's
plot_identification, what Identification.plot draws), and what the fit found (unobservable orders, shared
and unexplained lines, the preload, the scaling of the uncertainties)."""

from __future__ import annotations

import numpy as np

from ._common import attribute_cell, unit_text
from ._figure import figure_or_note
from ._html import Section, dataset_cell, table

#: The per-parameter numbers (dataset variable along ``parameter``, heading).
PARAMETER_COLUMNS = (
    ("estimate", "estimate [unit]"),
    ("standard_uncertainty", "standard uncertainty [unit]"),
    ("phase", "phase [rad]"),
    ("phase_standard_uncertainty", "phase standard uncertainty [rad]"),
)
#: The attributes that say what the fit found, in this order.
FINDINGS = (
    "unobservable",
    "shared_lines",
    "unexplained_lines",
    "preload",
    "refinement",
    "uncertainty_scaled",
    "channel_phases",
    "phases",
    "reduced_chi2",
    "degrees_of_freedom",
    "notes",
)
#: The worst-explained lines the adequacy table lists.
WORST_LINES = 12


def identification_sections(ds) -> list[Section]:
    """The estimates, the records, the lines' fit with the figure, and the findings.

    Parameters
    ----------
    ds : xarray.Dataset
        an identification's REPORT dataset.

    Returns
    -------
    list of Section
        the sections.
    """
    from ..plotting import plot_identification

    names = [str(p) for p in ds["parameter"].values]
    units = [str(u) for u in ds["parameter_unit"].values] if "parameter_unit" in ds.coords else [""] * len(names)
    columns = [(v, h) for v, h in PARAMETER_COLUMNS if v in ds]
    flags = [f for f in ("observable", "detected") if f in ds]
    rows = [
        [
            names[k],
            units[k],
            *(dataset_cell(ds, v, k) for v, _ in columns),
            *("yes" if bool(ds[f].values[k]) else "no" for f in flags),
        ]
        for k in range(len(names))
    ]
    estimates = Section(
        "estimates",
        "Estimates",
        [
            table(
                ["parameter", "unit", *(h for _, h in columns), *flags],
                rows,
                caption="Each parameter's estimate (SI, its unit) with its standard uncertainty (k = 1)",
            ),
        ],
    )
    record_vars = [v for v in ("speed_rpm", "speed_rpm_stated", "speed_standard_uncertainty") if v in ds.variables]
    rows = []
    for r in range(ds.sizes["record"]):
        label = str(ds["record_name"].values[r]) if "record_name" in ds.variables else f"record {r}"
        rows.append([label, *(dataset_cell(ds, v, r) for v in record_vars)])
    header = ["record", *(f"{v} [{unit_text(ds[v])}]" for v in record_vars)]
    records = Section("records", "Records", [table(header, rows)])
    parts = []
    if "line_adequacy" in ds:
        q = np.asarray(ds["line_adequacy"].values, float)
        worst = [k for k in np.argsort(-np.where(np.isfinite(q), q, -np.inf), kind="stable") if np.isfinite(q[k])]
        rows = [[str(ds["peak"].values[k]), dataset_cell(ds, "line_adequacy", int(k))] for k in worst[:WORST_LINES]]
        parts.append(
            table(
                ["line", "RMS normalised residual [1]"],
                rows,
                caption=f"The {len(rows)} worst-explained lines (1: within their noise)",
            )
        )
    parts.append(
        figure_or_note(
            lambda: plot_identification(ds),
            "measured against predicted lines over speed, and the identified spectrum of each surface",
        )
    )
    fit = Section("fit", "Lines and fit", parts)
    rows = [(key, attribute_cell(ds, key)) for key in FINDINGS if key in ds.attrs]
    findings = Section("findings", "Findings", [table(["finding", "value"], rows)])
    return [estimates, records, fit, findings]
