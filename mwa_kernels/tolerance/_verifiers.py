"""The verification hooks: a Verifier solves sample wheels and returns their lines, by the harmonic
balance (``steady_verifier``: mwa_kernels.steady) or by the time integrator (``integrator_verifier``:
the study's response analysis). The verification stage (``_verify``) compares them with the first order."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
import xarray as xr

from .._status import status_attrs

#: verify(params) -> Dataset with peak_amplitude (config, peak, channel) [N or N m] (and optionally
#: peak_phase [rad]) of the harmonic balance, one config per Parameters given, in their order.
Verifier = Callable[[Sequence], xr.Dataset]


def steady_verifier(*, inner_orders: int | None = None, outer_orders: int | None = None) -> Verifier:
    """A Verifier from mwa_kernels.steady: harmonic_balance of the wheels, steady_lines on their line
    catalogue (spectra.wheel_line_catalogue with ``inner_orders``, ``outer_orders``).

    Parameters
    ----------
    inner_orders : int, optional
        the inner-race orders of the line catalogue (IF_1 .. IF_n); default: enough for every
        first-order line of the wheels' harmonics (their largest order plus one, at least 30).
    outer_orders : int, optional
        the outer-race orders of the line catalogue (OF_1 .. OF_m); default as ``inner_orders``.

    Returns
    -------
    Verifier
        verify(params) -> Dataset of peak_amplitude, peak_phase (config, peak, channel) and status
        (config) (0: converged), one config per Parameters.

    Raises
    ------
    RuntimeError
        mwa_kernels.steady is not available.
    """
    try:
        from ..steady import harmonic_balance, steady_lines
    except ImportError:
        raise RuntimeError("mwa_kernels.steady (harmonic_balance) is not available: no verification") from None
    from ..spectra import wheel_line_catalogue

    def verify(params: Sequence) -> xr.Dataset:
        # a race harmonic of order n makes its first-order lines up to order n + 1 (IF_{n+1}, Omega+OF_{n+1})
        top = max(
            [30]
            + [
                h.order + 1
                for p in params
                for s in ("inner_radial", "inner_axial", "outer_radial", "outer_axial")
                for h in getattr(p.waviness, s)
            ]
        )
        lines = wheel_line_catalogue(
            list(params),
            inner_orders=inner_orders or top,
            outer_orders=outer_orders or top,
            natural_hz=None,
        )
        lattice = np.stack([lines[f"peak_{k}_order"].values for k in ("cage", "outer", "spin")], axis=1)
        state = harmonic_balance(list(params), lattice=lattice)
        out = steady_lines(state, lines)
        return out.assign(status=("config", np.asarray(state.status), status_attrs()))

    return verify


def integrator_verifier(study, *, orders: int = 30) -> Verifier:
    """A Verifier from the time integrator: the ``study``'s ``response`` analysis (mwa_kernels.study
    run_chunk: its simulation settings, its line fit) of the wheels, with the line catalogue extended
    to ``orders`` inner and outer orders (the tolerance's lines). Its output carries the fit's
    peak_above_floor and peak_separable, which ``integrator_check`` uses to compare only the lines the
    integrator measures.

    Parameters
    ----------
    study : StudySpec
        the tolerance's study (its base wheel, simulation and spectrum settings).
    orders : int
        the inner- and outer-race orders of the line catalogue.

    Returns
    -------
    Verifier
        integrate(params) -> the response analysis' Dataset (config, peak, channel), one config per
        Parameters.
    """
    from ..study import run_chunk

    spectrum = dict(study.spectrum)
    spectrum["inner_orders"] = max(int(spectrum["inner_orders"]), orders)
    spectrum["outer_orders"] = max(int(spectrum["outer_orders"]), orders)
    response = dataclasses.replace(study, analysis="response", spectrum=spectrum)

    def integrate(params: Sequence) -> xr.Dataset:
        return run_chunk(response, list(params), list(range(len(params))))

    return integrate
