"""Which kind of result a dataset is, and which sections its report gets. Each kind is known by the layout
its writer gives it (the dims and variables below); a dataset of none of them, one the package did not
write included, gets the sections every report has: provenance, summary, variables, attributes."""

from __future__ import annotations

from ._common import (
    attributes_section,
    provenance_section,
    study_file_section,
    summary_section,
    variables_section,
)
from ._html import Section

#: The kinds of result, each in words (the page's lead line).
KINDS = {
    "runup": "run-up study result (a sweep of the wheel speed)",
    "study": "study result",
    "campbell": "Campbell result (the linearised wheel's modes over speed)",
    "tolerance": "tolerance design",
    "identification": "identification report",
    "disturbance_model": "harmonic disturbance model",
    "dataset": "dataset",
}


def _is_study(ds) -> bool:
    amplitude = ds.get("peak_amplitude")
    return (
        amplitude is not None
        and set(amplitude.dims) == {"config", "peak", "channel"}
        and "status" in ds.data_vars
        and ds["status"].dims == ("config",)
    )


def result_kind(ds) -> str:
    """The kind of result ``ds`` is (a key of KINDS): a tolerance design (dims direction and variable with
    its tolerances and Pareto flags), an identification report (dims record and parameter with the
    estimates and the measured lines), a disturbance model (DisturbanceModel's layout), a Campbell result
    (frequency_hz over speed and mode, with speed_rpm), a study result (peak_amplitude over config, peak,
    channel with a status), a run-up among those (a sweep of the speed, _study.is_runup), else "dataset".

    Parameters
    ----------
    ds : xarray.Dataset
        a dataset.

    Returns
    -------
    str
        its kind.
    """
    from ..disturbance import is_disturbance_model
    from ._study import is_runup

    dims = set(ds.dims)
    if {"direction", "variable"} <= dims and {"tolerance", "pareto", "curve_probability"} <= set(ds.data_vars):
        return "tolerance"
    if {"record", "parameter"} <= dims and {"estimate", "measured_amplitude"} <= set(ds.data_vars):
        return "identification"
    if is_disturbance_model(ds):
        return "disturbance_model"
    if "frequency_hz" in ds and ds["frequency_hz"].dims == ("speed", "mode") and "speed_rpm" in ds.coords:
        return "campbell"
    if _is_study(ds):
        return "runup" if is_runup(ds) else "study"
    return "dataset"


def sections(ds, kind: str, source: str | None) -> list[Section]:
    """The sections of the report of ``ds``, a result of ``kind``: provenance and study file first, the
    kind's own, then the summary, the variables and the other attributes.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    kind : str
        its kind (result_kind).
    source : str, optional
        the file it was read from.

    Returns
    -------
    list of Section
        the sections, in order.
    """
    out = [provenance_section(ds, source), study_file_section(ds)]
    if kind in ("runup", "study"):
        from . import _study

        out += [_study.design_section(ds), _study.failures_section(ds)]
        if kind == "runup":
            from ._disturbance import runup_disturbance_section

            waterfall, *psd = _study.runup_sections(ds)
            out += [waterfall, runup_disturbance_section(ds), *psd]
        out += [
            _study.lines_section(ds, skip=("speed_rpm",) if kind == "runup" else (), last=kind == "runup"),
            _study.sensitivity_section(ds),
            _study.statistics_section(ds),
        ]
    elif kind == "campbell":
        from ._campbell import campbell_section

        out.append(campbell_section(ds))
    elif kind == "tolerance":
        from ._tolerance import tolerance_sections

        out += tolerance_sections(ds)
    elif kind == "identification":
        from ._identify import identification_sections

        out += identification_sections(ds)
    elif kind == "disturbance_model":
        from ..disturbance import DisturbanceModel
        from ._disturbance import disturbance_section

        out.append(disturbance_section(DisturbanceModel(ds), fitted_here=False))
    out += [summary_section(ds), variables_section(ds), attributes_section(ds)]
    return [s for s in out if s is not None]
