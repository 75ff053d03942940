"""Stage 3 of a tolerance design, the line model: the first-order line amplitudes of the drawn wheels.

One harmonic A cos(order ... + psi) on a surface gives the line complex amplitude G A exp(i s psi)
(G the gain, s its phase sign; the gains' layout: ``_coverage``), and harmonics add as complex
numbers. A wheel built to tolerances T_j draws A = T_j U with unit draws U (uniform on [0, 1] or 1,
``_draw``) and phases psi uniform on [0, 2 pi), so every line is linear in the T_j: the unit
contributions Z_j (T_j = 1) are computed once and a tolerance vector only weights them. The base
wheel's own line b (``base_real``, ``base_imag``: its imbalance and the waviness no tolerance replaces)
adds to every wheel's: b + sum T_j Z_j (docs/model.md section 15).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ._channels import semi_major
from ._coverage import Coverage, Item, cover_requirements
from ._draw import UnitDraws, draw_units
from ._spec import OTHER_VARIABLES, ToleranceSpec


@dataclass(frozen=True)
class LineModel:
    """Unit contributions ``z`` [variable] (wheel, speed, peak, channel) complex [N/m ...] of each
    variable (tolerance 1) on the gains' ``speeds_rpm``, ``peaks``, ``channels`` the requirement reads, and
    ``base`` (speed, peak, channel) complex [N or N m]: the base wheel's own lines (its imbalance, the
    waviness no tolerance replaces), which every wheel carries; ``draws`` the unit draws they were built on."""

    z: tuple[np.ndarray, ...]
    speeds_rpm: tuple[float, ...]
    peaks: tuple[str, ...]
    channels: tuple[str, ...]
    items: tuple[Item, ...]
    notes: tuple[str, ...] = ()
    base: np.ndarray | None = None
    draws: UnitDraws | None = None

    @property
    def linear(self) -> bool:
        """True when no base line touches a requirement: every margin is then the tolerance scale times
        its margin at scale 1 (bisection on the scale alone)."""
        if self.base is None:
            return True
        return all(not np.any(_amplitude(self.base[None], self, item)) for item in self.items)

    def item_amplitudes(self, tolerance, wheels=None) -> list[np.ndarray]:
        """Line amplitudes [N or N m] (wheel, speed, peak) of each requirement item for the tolerance
        vector ``tolerance`` (one per variable), base lines included (0 outside an item's band);
        ``wheels``: an index of the wheels to compute."""
        take = slice(None) if wheels is None else np.asarray(wheels)
        total = sum(t * z[take] for t, z in zip(np.asarray(tolerance, float), self.z))
        if self.base is not None:
            total = total + self.base[None]
        return [_amplitude(total, self, item) for item in self.items]

    def margins(self, tolerance, wheels=None) -> np.ndarray:
        """Per wheel, the largest amplitude / limit over every requirement, speed and line [1]:
        the wheel exceeds the requirement when this is above 1."""
        parts = [
            a.reshape(a.shape[0], -1).max(axis=1, initial=0.0) / item.limit
            for a, item in zip(self.item_amplitudes(tolerance, wheels), self.items)
        ]
        return np.max(parts, axis=0)

    def base_margin(self) -> tuple[float, dict]:
        """The base wheel's own largest amplitude / limit [1] (every tolerance at 0) and where it is
        (requirement, line, speed_rpm, channel, amplitude)."""
        if self.base is None:
            return 0.0, {}
        best, where = 0.0, {}
        for item in self.items:
            a = _amplitude(self.base[None], self, item)[0]  # (speed, peak)
            if a.size and a.max() / item.limit > best:
                s, k = np.unravel_index(int(np.argmax(a)), a.shape)
                best = float(a.max() / item.limit)
                where = {
                    "requirement": item.index,
                    "line": item.peaks[k],
                    "speed_rpm": item.speeds_rpm[s],
                    "channel": item.channel,
                    "amplitude": float(a[s, k]),
                    "limit": item.limit,
                }
        return best, where


def _amplitude(total: np.ndarray, model: LineModel, item: Item) -> np.ndarray:
    s = [model.speeds_rpm.index(x) for x in item.speeds_rpm]
    p = [model.peaks.index(x) for x in item.peaks]
    c = [model.channels.index(x) for x in item.channels]
    block = total[:, s][:, :, p][..., c]
    out = semi_major(block[..., 0], block[..., 1]) if len(c) == 2 else np.abs(block[..., 0])
    return out if item.within is None else np.where(item.within[None], out, 0.0)


def build_line_model(spec: ToleranceSpec, gains: xr.Dataset, draws: UnitDraws | None = None) -> LineModel:
    """The unit contributions of ``spec``'s variables and the base wheel's lines from ``gains`` (see the
    module docstring): the coverage (``cover_requirements``), the draws and the model in one call.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design.
    gains : xarray.Dataset
        a first-order gains dataset (check_gains; with spec_gains' base lines for a study's spec).
    draws : UnitDraws, optional
        the unit draws (default: draw_units(spec)).

    Returns
    -------
    LineModel
        the first-order line model of the search.

    Raises
    ------
    ValueError
        the gains do not fit the spec (``cover_requirements``, ``line_model``).
    """
    coverage = cover_requirements(spec, gains)  # refuses a search too large for memory before drawing
    return line_model(spec, coverage, draws or draw_units(spec))


def line_model(spec: ToleranceSpec, coverage: Coverage, draws: UnitDraws) -> LineModel:
    """The unit contributions of ``spec``'s variables on the ``coverage``, for the wheels ``draws``.

    Parameters
    ----------
    spec : ToleranceSpec
        the tolerance design.
    coverage : Coverage
        the gains the requirement reads (``cover_requirements``).
    draws : UnitDraws
        the wheels' unit draws (``draw_units``).

    Returns
    -------
    LineModel
        the first-order line model of the search.

    Raises
    ------
    ValueError
        the gains lack an order of a variable's band.
    """
    sub, peaks = coverage.gains, coverage.peaks
    notes = list(coverage.notes)
    order_coord = sub.order.values.astype(int)
    z = []
    for k, v in enumerate(spec.variables):
        where = f"tolerance.surface[{k}]"
        missing = sorted(set(range(v.orders[0], v.orders[1] + 1)) - set(order_coord.tolist()))
        if missing and v.surface not in OTHER_VARIABLES:
            raise InputError(
                f"{where}.orders = {list(v.orders)}: the gains lack orders {missing[:8]} "
                f"(they have {order_coord.min()}-{order_coord.max()})"
            )
        g = sub.sel(surface=v.surface)
        # (speed, order, peak, channel); NaN: a line the first order does not give, so no contribution
        gain = np.nan_to_num(g.gain_real.values) + 1j * np.nan_to_num(g.gain_imag.values)
        sign = g.phase_sign.values
        # NaN: the line takes both e^{+i psi} and e^{-i psi}, which G A e^{i s psi} cannot state; it is
        # left out, as steady.first_order_lines does, and said so
        # (only lines within 1e-3 of the largest gain: the rest is the solver's round-off)
        mixed = np.isnan(sign) & (np.abs(gain) > 1e-3 * np.abs(gain).max())
        if mixed.any():
            names = sorted({peaks[i] for i in np.nonzero(mixed)[2]})
            notes.append(
                f"{v.name}: lines with both phase signs left out ({', '.join(names[:6])}"
                f"{', ...' if len(names) > 6 else ''})"
            )
        # the gains' order index of each harmonic (a variable other than waviness: its one row, the first)
        col = (
            np.searchsorted(order_coord, draws.orders[k])
            if v.surface not in OTHER_VARIABLES
            else np.zeros_like(draws.orders[k])
        )
        coeff = np.zeros((spec.wheels, order_coord.size), complex)  # U exp(i psi) per wheel and order
        np.add.at(coeff, (np.arange(spec.wheels)[:, None], col), draws.unit[k] * np.exp(1j * draws.phases[k]))
        # exp(-i psi) = conj(exp(i psi)) for the lines whose phase sign is -1
        z.append(
            np.einsum("wo,sopc->wspc", coeff, np.where(sign >= 0, gain, 0))
            + np.einsum("wo,sopc->wspc", coeff.conj(), np.where(sign < 0, gain, 0))
        )
    return LineModel(
        tuple(z), coverage.speeds_rpm, peaks, coverage.channels, coverage.items, tuple(notes), coverage.base, draws
    )
