"""The ``csv`` export: the harmonic disturbance table (Masterson et al. 2002, A_i = C_i Omega^2; docs/model.md
section 12) for any other tool, MATLAB included: one row per family and line, one unit per column and the unit
in the column's name (``C_force [kg m]``), the provenance and the model's conventions in ``#`` lines before
the header (io.write_table; MATLAB's ``readtable(f, "CommentStyle", "#", "VariableNamingRule", "preserve")``
and pandas' ``read_csv(f, comment="#")`` skip them).

The registry's ``csv`` writer (io/_writers.py) writes it: an ExportSource is a table-like object (its
``to_table`` is ``disturbance_table`` here), so the export is no second CSV writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..disturbance import FAMILIES
from ._files import MARK, ExportFormat

#: (column, unit, meaning) of the exported table, in order.
COLUMNS = (
    ("family", "", "load family: radial_force, axial_force or radial_moment"),
    ("line", "", "the line's name in the package's catalogue (docs/lines.md)"),
    ("aliases", "", "other names of the same line"),
    ("h [1]", "1", "harmonic number h_i: line frequency / wheel speed frequency (speed_rpm / 60)"),
    ("C_force [kg m]", "kg m", "C_i of a force family (NaN on a moment row): A_i [N] = C_i Omega^2"),
    ("C_moment [kg m^2]", "kg m^2", "C_i of the moment family (NaN on a force row): A_i [N m] = C_i Omega^2"),
    (
        "forward_fraction [1]",
        "1",
        "share of a radial line turning with the wheel (1 forward circle, 0 backward, 0.5 straight line); NaN axial",
    ),
    ("fit_residual [1]", "1", "relative residual ||A - C Omega^2|| / ||A|| of the fit"),
    ("speed_min [rpm]", "rpm", "lowest speed of the fit"),
    ("speed_max [rpm]", "rpm", "highest speed of the fit"),
    ("n_speeds [1]", "1", "distinct speeds in the fit"),
    ("amplified_ranges", "", "speed ranges where A / (C Omega^2) exceeds the amplification factor"),
    ("attenuated_ranges", "", "speed ranges where A / (C Omega^2) is below its inverse"),
    ("structure_crossings", "", "where the line crosses a mode of the mounting structure"),
    ("fitted_across_resonance", "", "true where C_i was fitted across a resonance: A = C_i Omega^2 misleads there"),
)


def conventions() -> list[str]:
    """The model's conventions in words, stated in every file that carries C_i.

    Returns
    -------
    list of str
        one line each.
    """
    return [
        "model: A_i = C_i Omega^2 (Masterson, Miller and Grogan, J. Sound Vib. 249(3), 2002), Omega the wheel "
        "speed in rad/s (2 pi speed_rpm / 60), A_i the line's single-sided amplitude (a radial line's: the "
        "semi-major axis of its ellipse)",
        "line frequency: f_i = h_i speed_rpm / 60 [Hz]; C_i in kg m for forces (N per (rad/s)^2), kg m^2 for "
        "moments (N m per (rad/s)^2); with Omega in Hz instead, C_i would be (2 pi)^2 larger",
    ]


def disturbance_table(source) -> pd.DataFrame:
    """The source's disturbance table as exported (COLUMNS), its comments (``attrs["comments"]``: the
    mark, the provenance, the conventions and each column's unit) for io.write_table.

    Parameters
    ----------
    source : ExportSource
        the export's source (it needs a model).

    Returns
    -------
    pandas.DataFrame
        one row per fitted family and line.

    Raises
    ------
    ValueError
        a source without a disturbance model.
    """
    model = source.need_model("csv")
    table = model.table()
    forward = model.dataset["forward_fraction"]
    flagged = source.resonance_flags()
    is_moment = np.array([FAMILIES[f][0] == "moment" for f in table["family"]], bool)
    rows = {
        "family": table["family"],
        "line": table["line"],
        "aliases": table["aliases"],
        "h [1]": table["h"],
        "C_force [kg m]": np.where(is_moment, np.nan, table["C"]),
        "C_moment [kg m^2]": np.where(is_moment, table["C"], np.nan),
        "forward_fraction [1]": [
            float(forward.sel(family=f, line=line).values) for f, line in zip(table["family"], table["line"])
        ],
        "fit_residual [1]": table["fit_residual"],
        "speed_min [rpm]": table["speed_min_rpm"],
        "speed_max [rpm]": table["speed_max_rpm"],
        "n_speeds [1]": table["n_speeds"],
        "amplified_ranges": table["amplified_ranges"],
        "attenuated_ranges": table["attenuated_ranges"],
        "structure_crossings": table["structure_crossings"],
        "fitted_across_resonance": [
            "true" if (f, line) in flagged else "false" for f, line in zip(table["family"], table["line"])
        ],
    }
    out = pd.DataFrame(rows, columns=[c for c, _, _ in COLUMNS])
    out.attrs["comments"] = [
        f"harmonic disturbance model of a reaction wheel, {MARK} (mwa export --to csv)",
        *(f"{key}: {value}" for key, value in source.header()),
        *conventions(),
        "columns:",
        *(f"  {name}: {meaning}" for name, _, meaning in COLUMNS),
    ]
    return out


def _write(source, path: Path) -> Path:
    from ..io import write_table

    return write_table(disturbance_table(source), path)


FORMAT = ExportFormat(
    "csv",
    "the harmonic disturbance table (h_i, C_i per family) with the unit of every column, for any other tool",
    _write,
    lambda path: (Path(path),),
)
