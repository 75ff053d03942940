"""Catalogue of the spectral lines a wavy-bearing wheel is expected to show (docs/model.md sections 1 and 8;
paper Eqs. 47-48 and Figs. 15-23).

Inputs are plain frequencies in Hz so the catalogue does not depend on how they were obtained; from the
model they are speed_rad_s / 2 pi, cage_speed_rad_s / 2 pi and spin_speed_rad_s / 2 pi of
``mwa_kernels.bearing.ball_kinematics`` (docs/model.md section 1: omega_c = (1 + gamma) Omega / 2,
omega_s = (d_e / 2 d_b)(1 - gamma^2) Omega).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import xarray as xr

from .._errors import InputError
from ..bearing import LINE_KINDS, kinematic_lines, lattice_frequency

# the kinematic families (bearing.kinematic_lines, the one definition of the lattice lines) and the
# lines without a lattice point
PEAK_KINDS = (*LINE_KINDS, "natural", "extra")

# Lines visible in the paper's nonlinear spectra (docs/model.md section 8, Figs. 15-18); the natural
# frequencies shown there come on top, as "mode_p" lines when natural_hz is given.
PAPER_LINES = ("Omega", "2Omega", *(f"IF_{n}" for n in range(1, 8)), "OF_3", "OF_8", "Omega+IF_2", "Omega+OF_3")


def paper_lines(catalogue: xr.Dataset | None = None):
    """Names of the lines the paper shows (PAPER_LINES); with ``catalogue``, that catalogue restricted
    to them (ValueError if it lacks any, e.g. built with too few orders or combinations=False).

    Parameters
    ----------
    catalogue : xarray.Dataset, optional
        a catalogue to restrict.

    Returns
    -------
    list of str or xarray.Dataset
        the names, or the restricted catalogue.

    Raises
    ------
    ValueError
        a catalogue that lacks one of the paper's lines.
    """
    if catalogue is None:
        return list(PAPER_LINES)
    missing = [n for n in PAPER_LINES if n not in catalogue.indexes["peak"]]
    if missing:
        raise InputError(
            f"catalogue lacks paper lines {missing}: build it with inner_orders >= 7, "
            f"outer_orders >= 8 and combinations=True"
        )
    return catalogue.sel(peak=list(PAPER_LINES))


def _frequency(value, name: str, allow_nan: bool = False) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} is not numeric: must be frequencies in Hz") from None
    bad = ~np.isfinite(a) if not allow_nan else np.isinf(a)
    bad |= a < 0
    if np.any(bad):
        first = a[bad].flat[0]
        raise InputError(
            f"{name} = {first} Hz is out of range: must be finite and >= 0"
            + (" (NaN allowed for an absent line)" if allow_nan else "")
        )
    return a


def _order(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= 1000:
        raise InputError(f"{name} = {value!r} is out of range: must be an integer in [0, 1000]")
    return int(value)


def _config_coords(*arrays) -> dict:
    for a in arrays:
        if isinstance(a, xr.DataArray) and "config" in a.dims:
            return {k: v for k, v in a.coords.items() if v.dims == ("config",)}
    return {}


def line_catalogue(
    speed_hz,
    cage_hz,
    spin_hz,
    *,
    inner_orders: int = 12,
    outer_orders: int = 12,
    spin_orders: int = 2,
    combinations: bool = True,
    natural_hz=None,
    extra: Mapping[str, object] | None = None,
) -> xr.Dataset:
    """Expected line frequencies [Hz] for each configuration.

    speed_hz Omega / 2 pi, cage_hz omega_c / 2 pi, spin_hz omega_s / 2 pi [Hz]: scalars or 1-D over
    configurations (broadcast together; config coordinates of an xarray input along ``config`` are kept).
    natural_hz [Hz]: optional (config, mode) natural frequencies of the linear model, NaN where absent.
    extra: name -> frequency [Hz] (scalar or over configs) of user lines, e.g. {"OF_3-IF_1": ...}.

    Returns a Dataset over (config, peak): ``line_frequency`` [Hz], with peak coordinates ``peak_kind``
    (one of PEAK_KINDS), ``peak_order`` (n, m, k or mode number; 0 for extra lines) and the line's
    lattice point (``peak_cage_order``, ``peak_outer_order``, ``peak_spin_order``: the frequency is
    |p f_c + q f_o + s f_s|, from ``mwa_kernels.bearing.kinematic_lines``, the one definition of every
    kinematic line, docs/lines.md). Names: Omega, 2Omega, IF_n = n f_c, OF_m = m (f - f_c) (Eqs. 47-48),
    BS_k = k f_s, and with ``combinations`` Omega+IF_n, Omega-IF_n, Omega+OF_m, Omega-OF_m (differences
    as |.|), mode_p, then the extra names.
    Zero frequencies (0 rpm) are kept as 0; identify_peaks reports them as not found.

    Parameters
    ----------
    speed_hz : float or array_like
        wheel frequency f [Hz].
    cage_hz : float or array_like
        cage frequency f_c [Hz], <= speed_hz.
    spin_hz : float or array_like
        ball spin frequency f_s [Hz].
    inner_orders : int
        IF_1 .. IF_n.
    outer_orders : int
        OF_1 .. OF_m.
    spin_orders : int
        BS_1 .. BS_k.
    combinations : bool
        also Omega +- IF_n and Omega +- OF_m.
    natural_hz : array_like, optional
        (config, mode) natural frequencies [Hz].
    extra : mapping, optional
        name -> frequency [Hz] of user lines.

    Returns
    -------
    xarray.Dataset
        ``line_frequency`` (config, peak) with the peak coordinates (above).

    Raises
    ------
    ValueError
        negative or non-finite frequencies, shapes that do not broadcast, orders out of [0, 1000], a
        cage faster than the wheel, a duplicate extra name.
    """
    orders = {
        n: _order(v, n)
        for n, v in (("inner_orders", inner_orders), ("outer_orders", outer_orders), ("spin_orders", spin_orders))
    }
    coords = _config_coords(speed_hz, cage_hz, spin_hz)
    f, fc, fs = (_frequency(v, n) for v, n in ((speed_hz, "speed_hz"), (cage_hz, "cage_hz"), (spin_hz, "spin_hz")))
    try:
        f, fc, fs = (np.atleast_1d(a) for a in np.broadcast_arrays(f, fc, fs))
    except ValueError:
        raise InputError(
            f"speed_hz, cage_hz, spin_hz shapes {np.shape(f)}, {np.shape(fc)}, {np.shape(fs)} "
            f"do not broadcast: must be scalars or 1-D over the same configurations"
        ) from None
    if f.ndim != 1:
        raise InputError(f"speed_hz shape = {f.shape} is not supported: must be a scalar or 1-D over configs")
    if np.any(fc > f):
        raise InputError(f"cage_hz = {fc[fc > f][0]} Hz exceeds speed_hz: must be in [0, speed_hz] (Eq. 47)")
    n_config = f.size
    names, kinds, order_list, values, lattice = [], [], [], [], []
    fo = f - fc  # outer race relative to the cage, the ball-pass rate on the turning race (Eq. 48)

    def add(name: str, kind: str, order: int, point=None, value=None) -> None:
        """A line at the lattice ``point`` (p, q, s), frequency |p f_c + q f_o + s f_s|, or at ``value``."""
        names.append(name)
        kinds.append(kind)
        order_list.append(order)
        lattice.append(point or (0, 0, 0))
        values.append(np.broadcast_to(lattice_frequency(point, fc, fo, fs) if point else value, (n_config,)))

    # the kinematic lines: names and lattice points from their one definition (Eqs. 47-48,
    # docs/model.md section 10)
    for line in kinematic_lines(**orders, combinations=combinations).values():
        add(line.name, line.kind, line.order, line.point)
    if natural_hz is not None:
        nat = _frequency(natural_hz, "natural_hz", allow_nan=True)
        if nat.ndim != 2 or nat.shape[0] not in (1, n_config):
            raise InputError(
                f"natural_hz shape = {nat.shape} is not supported: must be (config, mode) with {n_config} configs"
            )
        for p in range(nat.shape[1]):
            add(f"mode_{p + 1}", "natural", p + 1, value=nat[:, p])
    for name, value in (extra or {}).items():
        if not isinstance(name, str) or not name or name in names:
            raise InputError(
                f"extra line name = {name!r} is not allowed: must be a new non-empty string "
                f"(not one of the catalogue's names)"
            )
        a = _frequency(value, f"extra[{name!r}]")
        if a.ndim > 1 or a.size not in (1, n_config):
            raise InputError(
                f"extra[{name!r}] shape = {a.shape} is not supported: must be a scalar or 1-D over {n_config} configs"
            )
        add(name, "extra", 0, value=a.reshape(-1))
    line = xr.DataArray(
        np.stack(values, axis=1).astype(float),
        dims=("config", "peak"),
        attrs={"units": "Hz", "long_name": "expected line frequency"},
    )
    peak_coords = {
        "peak": ("peak", np.array(names), {"long_name": "line name"}),
        "peak_kind": ("peak", np.array(kinds), {"long_name": "line family", "allowed": ", ".join(PEAK_KINDS)}),
        "peak_order": (
            "peak",
            np.array(order_list, dtype=np.int64),
            {"units": "1", "long_name": "harmonic or mode order (0: not applicable)"},
        ),
    }
    lattice_names = ("cage", "outer", "spin")
    for axis, (key, label) in enumerate(zip(lattice_names, ("f_c", "f_o = f - f_c", "f_s"))):
        peak_coords[f"peak_{key}_order"] = (
            "peak",
            np.array([x[axis] for x in lattice], dtype=np.int64),
            {
                "units": "1",
                "long_name": f"multiple of {label} in the line "
                "frequency |p f_c + q f_o + s f_s| (0 for natural and extra lines)",
            },
        )
    return xr.Dataset(
        {"line_frequency": line},
        coords={**coords, **peak_coords},
        attrs={
            "description": "expected spectral lines of a wavy-bearing wheel",
            "source": "docs/model.md sections 1 and 8; Wang et al. (2017) Eqs. 47-48",
        },
    )
