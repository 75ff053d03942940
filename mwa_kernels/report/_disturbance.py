"""The section of a harmonic disturbance model (Masterson et al. 2002; mwa_kernels.disturbance): fitted to
a run-up (fit_disturbance_model) or read back from ``mwa disturbance --dataset`` (DisturbanceModel): its
table of lines (DisturbanceModel.table), the lines it skipped and why, and its figure per load family
(DisturbanceModel.plot)."""

from __future__ import annotations

import numpy as np

from ._figure import figure_or_note
from ._html import Section, cell, heading, is_number, paragraph, ref, table

#: The table's columns (DisturbanceModel.table) with their units; "C" is in the row's ``unit``.
COLUMN_UNITS = {
    "h": "1",
    "C": "unit",
    "fit_residual": "1",
    "speed_min_rpm": "rpm",
    "speed_max_rpm": "rpm",
    "n_speeds": "",
}
#: The lines each family's figure draws over speed.
TOP_LINES = 6


def _heading(column: str) -> str:
    unit = COLUMN_UNITS.get(column, "")
    return "C [see unit]" if unit == "unit" else f"{column} [{unit}]" if unit else column


def disturbance_section(model, *, fitted_here: bool) -> Section:
    """Per load family the model's figure (of the first wheel where it holds several) and its fitted lines
    (of every wheel), then the lines it skipped and why.

    Parameters
    ----------
    model : DisturbanceModel
        the model.
    fitted_here : bool
        the report fitted it to the run-up (with fit_disturbance_model's defaults), rather than read it.

    Returns
    -------
    Section
        the section.
    """
    frame = model.table()
    attrs = model.dataset.attrs
    parts = [
        paragraph(
            "Empirical model A_i = C_i Omega^2 (Omega in rad/s; Masterson, Miller and Grogan 2002), "
            + (
                "fitted to this run-up by fit_disturbance_model with its defaults (mwa disturbance RUNUP.nc)"
                if fitted_here
                else "as mwa disturbance --dataset wrote it"
            )
            + f"; amplified / attenuated: A / (C Omega^2) beyond {float(attrs.get('amplification_factor', 2.0)):g} "
            "or below its inverse (the model misses these)."
        )
    ]
    if frame.empty:
        parts.append(paragraph("No line could be fitted.", note=True))
    # a column no row fills (no aliases, no mounting structure) says nothing
    columns = [c for c in frame.columns if c != "family" and not (frame[c].astype(str) == "").all()]
    header = [_heading(c) for c in columns]
    wheel = 0 if model.n_wheels > 1 else None
    for family in model.families:
        parts.append(heading(family.replace("_", " ")))
        where = f" of wheel 0 of {model.n_wheels}" if wheel is not None else ""
        parts.append(
            figure_or_note(
                lambda family=family: model.plot(family=family, top=TOP_LINES, wheel=wheel),
                f"disturbance model{where}, {family}: C_i against h_i and the {TOP_LINES} largest lines against the speed",
            )
        )
        rows = [
            [
                cell(frame[c].iloc[i], ref("disturbance_table", row=int(i), column=c))
                if is_number(frame[c].iloc[i])
                else str(frame[c].iloc[i])
                for c in columns
            ]
            for i in np.flatnonzero(frame["family"].values == family)
        ]
        if rows:
            parts.append(table(header, rows, caption=f"The fitted lines of {family} ({len(rows)}), largest C first"))
    skipped = model.skipped()
    if len(skipped):
        parts.append(
            table(
                list(skipped.columns),
                [[str(v) for v in r] for r in skipped.itertuples(index=False)],
                caption="Lines not fitted, and why",
            )
        )
    if attrs.get("ignored_lines"):
        parts.append(
            paragraph(f"Ignored (natural frequencies, not tied to the speed): {attrs['ignored_lines']}", note=True)
        )
    return Section("disturbance", "Disturbance model", parts)


def runup_disturbance_section(ds) -> Section:
    """The disturbance model of a run-up, fitted here (fit_disturbance_model); a note saying why where the
    run-up cannot give one (no interface channels, too few speeds).

    Parameters
    ----------
    ds : xarray.Dataset
        a run-up study result.

    Returns
    -------
    Section
        the section.
    """
    from .._errors import InputError
    from ..disturbance import fit_disturbance_model

    try:
        model = fit_disturbance_model(ds)
    except InputError as exc:
        return Section("disturbance", "Disturbance model", [paragraph(f"No disturbance model: {exc}", note=True)])
    return disturbance_section(model, fitted_here=True)
