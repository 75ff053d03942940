"""The section of a Campbell result (a Campbell study, ``mwa campbell``'s modes: dims speed and mode): the
Campbell diagram (linear.Campbell.plot), each mode at the lowest and the highest speed, and where the
excitation lines cross the modes (Campbell.crossings)."""

from __future__ import annotations

from ._figure import figure_or_note
from ._html import Section, cell, ref, table

#: The crossings' columns with their units, as Campbell.crossings gives them.
CROSSING_COLUMNS = (("mode", ""), ("line", ""), ("speed_rpm", "rpm"), ("frequency_hz", "Hz"), ("whirl", ""))


def campbell_section(ds) -> Section:
    """The Campbell diagram, the modes at both ends of the speed range and the crossings.

    Parameters
    ----------
    ds : xarray.Dataset
        a Campbell result.

    Returns
    -------
    Section
        the section.
    """
    from ..linear import Campbell

    result = Campbell(ds)
    parts = [
        figure_or_note(
            result.plot, "Campbell diagram: the natural frequencies against the speed, the excitation lines over them"
        )
    ]
    speeds = ds["speed_rpm"].values
    ends = [0, len(speeds) - 1] if len(speeds) > 1 else [0]
    header = ["mode"]
    for k in ends:
        header += [
            f"frequency at {speeds[k]:g} rpm [Hz]",
            f"damping ratio at {speeds[k]:g} rpm [1]",
            f"whirl at {speeds[k]:g} rpm",
        ]
    rows = []
    for m in range(ds.sizes["mode"]):
        row = [cell(ds["mode"].values[m], ref("dataset", var="mode", index=[m])) if "mode" in ds.coords else str(m)]
        for k in ends:
            row += [
                cell(ds["frequency_hz"].values[k, m], ref("dataset", var="frequency_hz", index=[k, m])),
                cell(ds["damping_ratio"].values[k, m], ref("dataset", var="damping_ratio", index=[k, m])),
                str(ds["whirl"].values[k, m]),
            ]
        rows.append(row)
    parts.append(table(header, rows, caption="The modes at the ends of the speed range"))
    crossings = result.crossings()
    rows = [
        [
            cell(c[key], ref("campbell_crossings", row=i, column=key)) if unit or key == "mode" else str(c[key])
            for key, unit in CROSSING_COLUMNS
        ]
        for i, c in enumerate(crossings)
    ]
    header = [f"{key} [{unit}]" if unit else key for key, unit in CROSSING_COLUMNS]
    parts.append(
        table(header, rows, caption=f"Where the excitation lines cross the modes ({len(crossings)} crossings)")
    )
    return Section("campbell", "Campbell diagram", parts)
