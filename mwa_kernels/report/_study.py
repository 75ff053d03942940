"""The sections of a study result (``mwa run``: a dataset along ``config``, its inputs as coordinates, the
lines along ``peak``): the design and its inputs, the configurations that failed, the lines (a spectrum,
and the effect of each input compared one at a time, study.one_at_a_time), the sensitivity map of a grid
over two inputs (study.sensitivity_map), the tolerance statistics of a random design
(study.tolerance_summary) with the distribution of its strongest line, and for a run-up (a sweep of the
speed) its waterfalls and power spectral densities. Every figure is plotting's."""

from __future__ import annotations

import numpy as np

from .._status import Status
from ..study import input_names
from ._common import finite_range, unit_cell, unit_text
from ._figure import figure_or_note
from ._html import Section, cell, heading, paragraph, ref, table

#: The most inputs an effect figure is drawn for, and the most values such an input may have (a random
#: design's inputs, one value per wheel, are no comparison).
EFFECT_INPUTS = 4
EFFECT_VALUES = 12
#: The lines whose tolerance statistics a random design's report tables (the strongest, by median).
STATISTICS_LINES = 5
#: The most failed configurations the failures table lists (the dataset summary counts every one by reason).
FAILURES_LISTED = 200
#: The fewest distinct speeds that make a study result a run-up.
RUNUP_SPEEDS = 3
#: The second channel a run-up's waterfall shows (the paper's Fig. 16), beside the default one.
SECOND_CHANNEL = "interface_Mx"
#: Line kinds that are not the wheel's disturbance lines (a mode, a line the catalogue was given).
_NOT_LINES = ("natural", "extra")


def _distinct(values) -> int:
    return len(set(np.asarray(values).tolist()))


def varied_inputs(ds) -> list[str]:
    """The inputs that take more than one value.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    list of str
        the coordinate names.
    """
    return [k for k in input_names(ds) if _distinct(ds[k].values) > 1]


def independent_inputs(ds) -> list[str]:
    """The varied inputs less those that follow an earlier one (a coordinate derived from it, such as the
    static imbalance m_fw e of a static-eccentricity sweep, which changes along that input's one-at-a-time
    comparison, study.one_at_a_time): each is a comparison of its own.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    list of str
        the coordinate names.
    """
    from ..study import one_at_a_time

    kept: list[str] = []
    for name in varied_inputs(ds):
        if all(_distinct(one_at_a_time(ds, k)[name].values) == 1 for k in kept):
            kept.append(name)
    return kept


def ran(ds) -> np.ndarray:
    """Which configurations ran (status 0; every one where the result has no status).

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    numpy.ndarray of bool
        (config,) True where it ran.
    """
    if "status" not in ds:
        return np.ones(ds.sizes["config"], bool)
    return np.asarray(ds["status"].values) == Status.CONVERGED


def is_runup(ds) -> bool:
    """Whether a study result is a run-up: its base configurations (the other inputs at config 0's values,
    study.one_at_a_time) sweep the speed over at least RUNUP_SPEEDS values.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    bool
        True for a run-up.
    """
    from ..study import one_at_a_time

    if "speed_rpm" not in input_names(ds):
        return False
    return _distinct(one_at_a_time(ds, "speed_rpm")["speed_rpm"].values) >= RUNUP_SPEEDS


def channel(ds) -> str:
    """The channel a study's figures show: the figures' default (the interface's lateral force), or the
    result's first channel.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    str
        the channel.
    """
    from ..plotting import DEFAULT_CHANNEL

    names = [str(c) for c in ds["channel"].values]
    return DEFAULT_CHANNEL if DEFAULT_CHANNEL in names else names[0]


def _unit(ds, name: str) -> str:
    if "channel_unit" in ds.coords:
        return str(ds["channel_unit"].sel(channel=name).values)
    return unit_text(ds["peak_amplitude"])


def strongest_lines(ds, name: str, count: int) -> list[str]:
    """The ``count`` lines of channel ``name`` with the largest median amplitude over the configurations
    that ran (modes and extra lines left out), strongest first.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.
    name : str
        the channel.
    count : int
        how many.

    Returns
    -------
    list of str
        the line names.
    """
    amplitude = np.asarray(ds["peak_amplitude"].sel(channel=name).transpose("config", "peak").values, float)
    amplitude = amplitude[ran(ds)]
    kinds = np.asarray(ds["peak_kind"].values).astype(str) if "peak_kind" in ds.coords else None
    medians = []
    for k, peak in enumerate(ds["peak"].values):
        column = amplitude[:, k][np.isfinite(amplitude[:, k])]
        if column.size and (kinds is None or kinds[k] not in _NOT_LINES):
            medians.append((-float(np.median(column)), k, str(peak)))
    return [peak for _, _, peak in sorted(medians)[:count]]


def design_section(ds) -> Section:
    """The design (its kind, seed and size) and every input with its range.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    Section
        the section.
    """
    rows = [("configurations", cell(ds.sizes["config"], ref("dataset", size="config")))]
    rows += [
        (key, cell(ds.attrs[key], ref("dataset", attr=key)) if key == "seed" else str(ds.attrs[key]))
        for key in ("design", "seed")
        if key in ds.attrs
    ]
    parts = [table(["item", "value"], rows)]
    entries = []
    for name in input_names(ds):
        values = ds[name].values
        span = finite_range(values)
        if span is None:  # text (a formulation), or no finite value: its values in words
            shown = [", ".join(sorted(set(map(str, values))))[:120], ""]
        else:
            shown = [
                cell(span[0], ref("dataset", var=name, stat="min")),
                cell(span[1], ref("dataset", var=name, stat="max")),
            ]
        entries.append(
            (
                name,
                str(ds[name].attrs.get("long_name", "")),
                unit_cell(ds[name]),
                *shown,
                cell(_distinct(values), ref("dataset", var=name, stat="distinct")),
            )
        )
    if entries:
        header = ["input", "parameter", "unit", "min (or values)", "max", "distinct values"]
        parts.append(table(header, entries, caption="Inputs (coordinates along config; one value: fixed)"))
    else:
        parts.append(paragraph("The result has no inputs along config (a single configuration).", note=True))
    return Section("design", "Design", parts)


def failures_section(ds) -> Section | None:
    """The configurations whose status is not 0, each with its message and its varied inputs; None for a
    result without a status.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    Section or None
        the section.
    """
    if "status" not in ds:
        return None
    failed = np.flatnonzero(~ran(ds))
    if not failed.size:
        return Section(
            "failures", "Failures", [paragraph(f"Every one of the {ds.sizes['config']} configurations ran (status 0).")]
        )
    varied = varied_inputs(ds)
    messages = np.asarray(ds["status_message"].values).astype(str) if "status_message" in ds else None
    rows = []
    for k in failed[:FAILURES_LISTED]:
        row = [
            cell(ds["config"].values[k], ref("dataset", var="config", index=[int(k)])),
            cell(ds["status"].values[k], ref("dataset", var="status", index=[int(k)])),
            messages[k] if messages is not None else "",
        ]
        for name in varied:
            value = ds[name].values[k]
            row.append(
                cell(value, ref("dataset", var=name, index=[int(k)]))
                if np.asarray(value).dtype.kind in "iuf"
                else str(value)
            )
        rows.append(row)
    units = [f"{n} [{unit_text(ds[n])}]" if unit_text(ds[n]) else n for n in varied]
    parts = [
        paragraph(f"{failed.size} of the {ds.sizes['config']} configurations failed; their outputs are NaN."),
        table(["config", "status", "message", *units], rows),
    ]
    if failed.size > FAILURES_LISTED:
        parts.append(
            paragraph(f"The first {FAILURES_LISTED} are listed; the dataset summary counts them all by reason.")
        )
    return Section("failures", "Failures", parts)


def _first_ran(ds, last: bool = False) -> int | None:
    ok = np.flatnonzero(ran(ds))
    return None if not ok.size else int(ok[-1] if last else ok[0])


def runup_sections(ds) -> list[Section]:
    """A run-up's waterfalls (the default channel and the interface's moment about X, against the speed
    of the base configurations) and, where the result has them, its power spectral densities at the
    highest speed that ran.

    Parameters
    ----------
    ds : xarray.Dataset
        a run-up study result.

    Returns
    -------
    list of Section
        the sections.
    """
    from ..plotting import plot_psd, plot_waterfall
    from ..study import one_at_a_time

    sweep = one_at_a_time(ds, "speed_rpm")
    names = [channel(ds)] + [SECOND_CHANNEL] * (
        SECOND_CHANNEL in ds["channel"].values and SECOND_CHANNEL != channel(ds)
    )
    parts = []
    if sweep.sizes["config"] < ds.sizes["config"]:
        parts.append(
            paragraph(
                f"The {sweep.sizes['config']} configurations whose other inputs keep config 0's values (of {ds.sizes['config']})."
            )
        )
    for name in names:
        parts.append(
            figure_or_note(
                lambda name=name: plot_waterfall(sweep, name, by="speed_rpm"),
                f"waterfall of {name}: the spectrum against the wheel speed, the catalogue lines drawn over it",
            )
        )
    sections = [Section("waterfall", "Waterfall", parts)]
    if "psd" in ds:
        top = _first_ran(sweep, last=True)
        if top is None:
            sections.append(Section("psd", "Power spectral density", [paragraph("No configuration ran.", note=True)]))
        else:
            config = int(np.flatnonzero(ds["config"].values == sweep["config"].values[top])[0])
            speed = float(ds["speed_rpm"].values[config])
            sections.append(
                Section(
                    "psd",
                    "Power spectral density",
                    [
                        figure_or_note(
                            lambda name=name: plot_psd(ds, config, name),
                            f"PSD and cumulative RMS of {name} at {speed:g} rpm (config {config})",
                        )
                        for name in names
                    ],
                )
            )
    return sections


def lines_section(ds, *, skip: tuple[str, ...] = (), last: bool = False) -> Section:
    """The lines of a study result: the spectrum of its first configuration that ran (``last``: its last,
    a run-up's highest speed), with its lines marked, and for each independent input (independent_inputs,
    up to EFFECT_INPUTS of them, ``skip`` aside, each with 2 to EFFECT_VALUES values) the effect figure:
    its strongest lines against the input, the other inputs at config 0's values.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.
    skip : tuple of str
        inputs drawn elsewhere (a run-up's speed: its waterfall).
    last : bool
        show the spectrum of the last configuration that ran.

    Returns
    -------
    Section
        the section.
    """
    from ..plotting import plot_effect, plot_spectrum
    from ..study import one_at_a_time

    name = channel(ds)
    first = _first_ran(ds, last)
    parts = []
    if first is None:
        parts.append(paragraph("No configuration ran: no spectrum to show.", note=True))
    else:
        parts.append(
            figure_or_note(
                lambda: plot_spectrum(ds, first, name),
                f"spectrum of {name} in config {first}, its lines marked",
            )
        )
    compared = []
    for by in independent_inputs(ds):
        if by in skip or len(compared) == EFFECT_INPUTS:
            continue
        base = one_at_a_time(ds, by)
        if 2 <= _distinct(base[by].values) <= EFFECT_VALUES:
            compared.append(by)
            parts.append(heading(f"Effect of {by}"))
            parts.append(
                figure_or_note(
                    lambda by=by, base=base: plot_effect(base, by, channel=name),
                    f"effect of {by} on the strongest lines of {name}, the other inputs at config 0's values",
                )
            )
    return Section("lines", "Lines", parts)


def sensitivity_section(ds) -> Section | None:
    """The sensitivity map of a grid design over its first two numeric independent inputs: the strongest line
    of the figures' channel over them (the largest over the other inputs' values where there are more);
    None where the design has no two such inputs.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    Section or None
        the section.
    """
    from ..plotting import plot_map
    from ..study import sensitivity_map

    numeric = [k for k in independent_inputs(ds) if ds[k].dtype.kind in "iuf"]
    if ds.attrs.get("design") != "grid" or len(numeric) < 2:
        return None
    name = channel(ds)
    lines = strongest_lines(ds, name, 1)
    if not lines:
        return Section("sensitivity", "Sensitivity", [paragraph("No line was fitted: no map.", note=True)])
    x, y, peak = numeric[0], numeric[1], lines[0]
    pairs = len({(a, b) for a, b in zip(ds[x].values.tolist(), ds[y].values.tolist())})
    reduce = "max" if pairs < ds.sizes["config"] else None
    caption = f"{peak} line of {name} [{_unit(ds, name)}] over {x} and {y}" + (
        ": the largest over the other inputs" if reduce else ""
    )

    def draw():
        return plot_map(sensitivity_map(ds, x, y, peak, name, reduce=reduce), title=caption)

    return Section("sensitivity", "Sensitivity", [figure_or_note(draw, f"sensitivity map: {caption}", caption)])


def statistics_section(ds) -> Section | None:
    """The tolerance statistics of a random (Monte Carlo) design (study.tolerance_summary): the percentiles
    of its STATISTICS_LINES strongest lines with their distribution-free confidence intervals, and the
    distribution of the strongest; None for another design.

    Parameters
    ----------
    ds : xarray.Dataset
        a study result.

    Returns
    -------
    Section or None
        the section.
    """
    from ..plotting import plot_distribution
    from ..study import tolerance_summary

    if ds.attrs.get("design") != "random":
        return None
    name = channel(ds)
    unit = _unit(ds, name)
    lines = strongest_lines(ds, name, STATISTICS_LINES)
    if not lines:
        return Section("statistics", "Tolerance statistics", [paragraph("No line was fitted.", note=True)])
    rows, summaries = [], {}
    for peak in lines:
        summary = summaries[peak] = tolerance_summary(ds, peak, name)
        where = {"peak": peak, "channel": name}
        for k, q in enumerate(summary["percentile"].values):
            rows.append(
                (
                    peak,
                    cell(summary.attrs["n"], ref("tolerance_summary", attr="n", **where)),
                    cell(q, ref("tolerance_summary", var="percentile", index=[k], **where)),
                    *(
                        cell(summary[v].values[k], ref("tolerance_summary", var=v, index=[k], **where))
                        for v in ("value", "lower", "upper", "coverage")
                    ),
                )
            )
    confidence = float(summaries[lines[0]].attrs["confidence"])
    header = [
        "line",
        "wheels",
        "percentile [%]",
        f"value [{unit}]",
        f"{confidence:.0%} CI lower [{unit}]",
        f"{confidence:.0%} CI upper [{unit}]",
        "CI coverage [1]",
    ]
    parts = [
        table(
            header, rows, caption=f"Percentiles of the {len(lines)} strongest lines of {name} over the wheels that ran"
        ),
    ]
    notes = sorted({s.attrs["notes"] for s in summaries.values() if s.attrs["notes"] != "none"})
    parts += [paragraph(n, note=True) for n in notes]
    strongest = summaries[lines[0]]

    def draw():
        values = ds["peak_amplitude"].sel(peak=lines[0], channel=name).where(ran(ds))
        values.attrs = {"units": unit, "long_name": f"{lines[0]} line, {name}: single-sided peak amplitude"}
        q = strongest["percentile"].values
        return plot_distribution(
            values,
            percentiles={float(p): float(v) for p, v in zip(q, strongest["value"].values)},
            intervals={
                float(p): (float(lo), float(hi))
                for p, lo, hi in zip(q, strongest["lower"].values, strongest["upper"].values)
            },
            confidence=confidence,
            title=f"{lines[0]} line of {name}: {strongest.attrs['n']} wheels",
        )

    parts.append(
        figure_or_note(draw, f"distribution of the {lines[0]} line of {name} over the wheels, its percentiles marked")
    )
    return Section("statistics", "Tolerance statistics", parts)
