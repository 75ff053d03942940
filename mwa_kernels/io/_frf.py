"""Read a mounting structure's frequency response at the interface point (docs/model.md section 17): a
NetCDF file with ``frequency_hz`` (its one dimension, ``frequency``) and one quantity as its real and
imaginary parts over (frequency, 5, 5), rows the motion or acceleration x, y, z, rx, ry and columns the
load Fx, Fy, Fz, Mx, My:

- ``receptance_real``, ``receptance_imag``: u = H F [m/N, ...];
- ``accelerance_real``, ``accelerance_imag``: a = A F, so H = -A / w^2;
- ``apparent_mass_real``, ``apparent_mass_imag``: F = AM a, so H = -AM^-1 / w^2 (AM must be invertible:
  a structure seen in all five directions).

What an FE model's or a test's frequency-response function gives. The conversion to receptance is the
only computation here (its definitions, not physics of the model); the parameter objects check the rest."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._errors import InputError

#: The quantities a frequency-response file may hold, in the order they are looked for.
FRF_QUANTITIES = ("receptance", "accelerance", "apparent_mass")


def read_frf(path: str | Path, label: str = "frf_file") -> dict:
    """The receptance table ``{frequency_hz, receptance_real, receptance_imag}`` of the NetCDF file at
    ``path`` (module docstring), for ``structure.frf``.

    Parameters
    ----------
    path : str or Path
        the NetCDF file.
    label : str
        what the file is, in the messages (the parameter file's key).

    Returns
    -------
    dict
        ``frequency_hz`` [Hz] and the receptance's ``receptance_real``, ``receptance_imag`` (frequency, 5, 5)
        [m/N, rad/(N m), ...], as lists.

    Raises
    ------
    FileNotFoundError
        no file at ``path``.
    ValueError
        not NetCDF, no ``frequency_hz``, none or several of the quantities, a quantity not (frequency, 5, 5),
        or a singular apparent mass, naming ``label`` and the file.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{label} = {str(path)!r}: no such file")
    try:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise InputError(f"{label} {path.name}: not a readable NetCDF file ({exc})") from None
    if "frequency_hz" not in ds.variables or ds["frequency_hz"].ndim != 1:
        raise InputError(f"{label} {path.name}: no one-dimensional variable frequency_hz [Hz]")
    found = [q for q in FRF_QUANTITIES if f"{q}_real" in ds.variables and f"{q}_imag" in ds.variables]
    if len(found) != 1:
        raise InputError(
            f"{label} {path.name}: holds {len(found)} of the quantities {', '.join(FRF_QUANTITIES)} "
            "(each as <quantity>_real and <quantity>_imag): must hold one"
        )
    quantity = found[0]
    freq = np.asarray(ds["frequency_hz"].values, float)
    value = np.asarray(ds[f"{quantity}_real"].values, float) + 1j * np.asarray(ds[f"{quantity}_imag"].values, float)
    if value.shape != (freq.size, 5, 5):
        raise InputError(
            f"{label} {path.name}: {quantity} has shape {value.shape}: must be ({freq.size}, 5, 5) (frequency, "
            "motion x, y, z, rx, ry, load Fx, Fy, Fz, Mx, My)"
        )
    w2 = (2 * np.pi * freq)[:, None, None] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        if quantity == "accelerance":
            value = -value / w2
        elif quantity == "apparent_mass":
            if np.any(np.abs(np.linalg.det(value)) == 0):
                raise InputError(
                    f"{label} {path.name}: the apparent mass is singular at some frequency (a structure not seen in "
                    "all five directions): give its receptance or accelerance"
                )
            value = -np.linalg.inv(value) / w2
    return {
        "frequency_hz": freq.tolist(),
        "receptance_real": value.real.tolist(),
        "receptance_imag": value.imag.tolist(),
    }
