"""The sections of a tolerance design (``mwa tolerance -o``, tolerance.ToleranceResult): the answer (its
summary, the tolerances of the reported direction with their intervals, P(exceed) and the binding line),
the requirements, the Pareto set, the exceedance and Pareto figures (ToleranceResult.plot) and the
harmonic-balance and time-integrator verification."""

from __future__ import annotations

import json

import numpy as np

from ._common import attribute_cell
from ._figure import figure_or_note
from ._html import Section, cell, dataset_cell, paragraph, preformatted, ref, table

#: The answer's columns per variable: the dataset variable (direction, variable) and its heading.
ANSWER_COLUMNS = (
    ("tolerance", "tolerance"),
    ("tolerance_fail", "first failing"),
    ("tolerance_estimate", "estimate"),
    ("tolerance_low", "estimate CI low"),
    ("tolerance_high", "estimate CI high"),
    ("tolerance_corrected", "corrected by the harmonic balance"),
)
#: The exceedance and binding line of a direction: dataset variable (direction,), heading with its unit.
EXCEEDANCE_COLUMNS = (
    ("exceed_probability", "P(exceed) [1]"),
    ("exceed_low", "interval low [1]"),
    ("exceed_high", "interval high [1]"),
    ("exceed_count", "wheels exceeding"),
    ("binding_speed_rpm", "binding speed [rpm]"),
    ("binding_count", "wheels exceeding on the binding line"),
    ("binding_quantile_ratio", "p-quantile amplitude / limit [1]"),
)
#: The verification of a direction: dataset variable (direction,), heading with its unit.
VERIFY_COLUMNS = (
    ("verify_wheels", "wheels"),
    ("verify_ratio_median", "HB / first-order margin, median [1]"),
    ("verify_ratio_max", "HB / first-order margin, max [1]"),
    ("verify_deviation", "largest |ratio - 1| [1]"),
    ("verify_exceed_count", "exceed under the HB"),
    ("verify_failed", "did not converge"),
)


#: The text variables of a direction's exceedance row.
_BINDING = ("binding_line", "binding_channel", "status")


def _direction_rows(ds, directions, columns, texts: tuple[str, ...] = ()) -> list[list]:
    """A row per direction: its number, the numbers of ``columns`` and the text variables ``texts``."""
    return [
        [
            dataset_cell(ds, "direction", int(d)),
            *(dataset_cell(ds, name, int(d)) for name, _ in columns),
            *(str(ds[t].values[d]) for t in texts),
        ]
        for d in directions
    ]


def tolerance_sections(ds) -> list[Section]:
    """The answer, the requirements, the Pareto set, the figures and the verification.

    Parameters
    ----------
    ds : xarray.Dataset
        a tolerance design's dataset (ToleranceResult.dataset).

    Returns
    -------
    list of Section
        the sections.
    """
    from ..tolerance import ToleranceResult

    result = ToleranceResult(ds)
    best = result.best
    units = [str(u) for u in ds["variable_unit"].values]
    names = [str(v) for v in ds["variable"].values]
    rows = [
        [
            names[k],
            str(ds["variable_surface"].values[k]) if "variable_surface" in ds.coords else "",
            units[k],
            *(dataset_cell(ds, name, best, k) for name, _ in ANSWER_COLUMNS),
        ]
        for k in range(len(names))
    ]
    header = ["variable", "surface", "unit", *(f"{words} [unit]" for _, words in ANSWER_COLUMNS)]
    exceed_header = ["direction", *(w for _, w in EXCEEDANCE_COLUMNS), "binding line", "binding channel", "status"]
    answer = Section(
        "answer",
        "Answer",
        [
            preformatted(result.summary()),
            table(
                header, rows, caption=f"The tolerances of direction {best} (the reported one), in each variable's unit"
            ),
            table(exceed_header, _direction_rows(ds, [best], EXCEEDANCE_COLUMNS, _BINDING), caption="At the answer"),
        ],
    )
    requirements = []
    for k, r in enumerate(json.loads(ds.attrs.get("requirement", "[]"))):
        where = lambda key: ref("dataset", attr="requirement", json=[k, key])  # noqa: E731
        requirements.append(
            [
                f"requirement {k}",
                ", ".join(r["lines"]),
                r["channel"],
                cell(r["limit"], where("limit")),
                cell(r["speeds_rpm"], where("speeds_rpm")),
                ", ".join(r.get("exclude", ())) or "-",
            ]
        )
    sections = [answer]
    if requirements:
        header = ["requirement", "lines", "channel", "limit [N or N m: the channel's]", "speeds [rpm]", "excluded"]
        sections.append(Section("requirements", "Requirements", [table(header, requirements)]))
    figures = [
        figure_or_note(
            lambda: result.plot(kind="exceedance"),
            f"P(exceed) with its interval against the tolerance on {names[0]}, direction {best}",
        )
    ]
    if ds.sizes["direction"] > 1:
        front = np.flatnonzero(np.asarray(ds["pareto"].values).astype(bool))
        front = front[np.argsort(ds["tolerance"].values[front, 0], kind="stable")]
        header = [
            "direction",
            *(f"{n} [{u}]" for n, u in zip(names, units)),
            "P(exceed) [1]",
            "binding line",
            "binding speed [rpm]",
            "status",
        ]
        rows = [
            [
                dataset_cell(ds, "direction", int(d)),
                *(dataset_cell(ds, "tolerance", int(d), k) for k in range(len(names))),
                dataset_cell(ds, "exceed_probability", int(d)),
                str(ds["binding_line"].values[d]),
                dataset_cell(ds, "binding_speed_rpm", int(d)),
                str(ds["status"].values[d]),
            ]
            for d in front
        ]
        sections.append(
            Section(
                "pareto",
                "Pareto set",
                [
                    table(
                        header, rows, caption=f"The {len(front)} directions on the Pareto set, by the first tolerance"
                    ),
                ],
            )
        )
        if len(names) >= 2:
            figures.append(
                figure_or_note(
                    lambda: result.plot(kind="pareto"),
                    f"the largest tolerances per ratio and the Pareto set of {names[0]} and {names[1]}",
                )
            )
    sections.append(Section("figures", "Figures", figures))
    verified = np.flatnonzero(np.asarray(ds["verify_wheels"].values) > 0) if "verify_wheels" in ds else []
    parts = []
    if len(verified):
        header = ["direction", *(w for _, w in VERIFY_COLUMNS)]
        parts.append(
            table(
                header,
                _direction_rows(ds, verified, VERIFY_COLUMNS),
                caption="The harmonic balance on a sample of wheels at each verified answer",
            )
        )
    else:
        parts.append(paragraph("No answer was verified by the harmonic balance (verify_wheels = 0).", note=True))
    integrator = [k for k in ds.attrs if k.startswith("integrator_")]
    if integrator:
        parts.append(table(["time-integrator check", "value"], [(k, attribute_cell(ds, k)) for k in integrator]))
    sections.append(Section("verification", "Verification", parts))
    return sections
