"""Campbell diagram: modes of the linearised wheel against speed, whirl directions, excitation lines
and their crossings (docs/model.md sections 1 and 6; the paper's Fig. 14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ..bearing import cage_speed_ratio, kinematic_lines, lattice_frequency
from ..system import DOF_NAMES, DOF_UNITS, FLYWHEEL
from ._linearize import LinearSystem
from ._modal import circular_pairs, circularity, quadratic_eigen, track_modes, whirl_labels


def excitation_lines(gamma: float, inner_orders=range(1, 8), outer_orders=(3, 8)) -> dict[str, float]:
    """Excitation lines as multiples of the wheel frequency f = Omega / 2 pi, named as in the spectra:
    Omega, 2Omega, IF_n = n (1 + gamma) / 2 and OF_m = m (1 - gamma) / 2 (Eqs. 47-48; omega_c =
    (1 + gamma) Omega / 2), from the package's one line lattice (mwa_kernels.bearing.kinematic_lines,
    docs/model.md section 10).

    Parameters
    ----------
    gamma : float
        d_b cos(beta0) / d_e of the bearing.
    inner_orders : iterable of int
        the IF_n orders (default 1..7), each >= 1.
    outer_orders : iterable of int
        the OF_m orders (default 3 and 8, the paper's), each >= 1.

    Returns
    -------
    dict
        line name -> multiple of the wheel frequency: Omega, 2Omega, then the IF_n and OF_m in the
        order given.

    Raises
    ------
    ValueError
        an order that is not an integer >= 1.
    """
    orders = {}
    for key, given in (("inner_orders", list(inner_orders)), ("outer_orders", list(outer_orders))):
        if not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1 for n in given):
            raise InputError(f"{key} = {given!r} is out of range: each must be an integer >= 1")
        orders[key] = [int(n) for n in given]
    lattice = kinematic_lines(
        max(orders["inner_orders"], default=0), max(orders["outer_orders"], default=0), 0, combinations=False
    )
    by_order = {(line.kind, line.order): line for line in lattice.values()}
    chosen = [line for line in lattice.values() if line.kind == "rotation"]
    chosen += [by_order["inner", n] for n in orders["inner_orders"]]
    chosen += [by_order["outer", m] for m in orders["outer_orders"]]
    # in units of f: the cage at omega_c / Omega, the outer race relative to the cage at the rest
    cage = cage_speed_ratio(gamma)
    return {line.name: float(lattice_frequency(line.point, cage, 1.0 - cage)) for line in chosen}


@dataclass(frozen=True)
class Campbell:
    """Result of a modal analysis over speed: ``dataset`` with dims (speed, mode[, dof]):
    frequency_hz, damping_ratio, whirl, circularity, mode_shape_real/imag; modes sorted by frequency
    at the first speed and tracked by MAC after it."""

    dataset: xr.Dataset

    def crossings(self, lines: dict[str, float] | None = None) -> list[dict]:
        """Where each mode's frequency crosses each excitation line (linear interpolation between
        grid speeds): dicts with mode, line, speed_rpm, frequency_hz, whirl. Lines default to
        excitation_lines() of the bearing."""
        ds = self.dataset
        if lines is None:
            lines = excitation_lines(float(ds.attrs["gamma"]))
        rpm = ds.speed_rpm.values
        found = []
        for name, multiple in lines.items():
            line = multiple * rpm / 60.0
            for m in range(ds.sizes["mode"]):
                f = ds.frequency_hz.values[:, m]
                gap = f - line
                for k in np.nonzero(np.sign(gap[:-1]) * np.sign(gap[1:]) < 0)[0]:
                    t = gap[k] / (gap[k] - gap[k + 1])
                    speed = rpm[k] + t * (rpm[k + 1] - rpm[k])
                    found.append(
                        dict(
                            mode=int(m),
                            line=name,
                            speed_rpm=float(speed),
                            frequency_hz=float(multiple * speed / 60.0),
                            whirl=str(ds.whirl.values[k, m]),
                        )
                    )
        return sorted(found, key=lambda c: (c["speed_rpm"], c["mode"]))

    def to_json(self) -> dict:
        ds = self.dataset
        return {
            "speed_rpm": ds.speed_rpm.values.tolist(),
            "frequency_hz": ds.frequency_hz.values.tolist(),
            "damping_ratio": ds.damping_ratio.values.tolist(),
            "whirl": ds.whirl.values.tolist(),
            "formulation": ds.attrs["formulation"],
            "preload": ds.attrs["preload"],
            "crossings": self.crossings(),
        }

    def plot(self, path=None, **options):
        """The Campbell diagram of these modes: ``mwa_kernels.plotting.plot_campbell(self, path, **options)``
        (its keywords, max_frequency_hz, lines, n_modes and ax, are documented there). Returns the Figure."""
        from ..plotting import plot_campbell  # the figure is the plotting layer's

        return plot_campbell(self, path, **options)


def modal_analysis(linear: LinearSystem, *, rigid_spindle: bool = False, undamped: bool = False) -> Campbell:
    """Modes of ``linear`` at each of its speeds, tracked across speeds by MAC.

    ``rigid_spindle`` clamps spindle and bracket (flywheel DOFs only); ``undamped`` drops C1.
    Frequencies are the damped ones, Im(lambda)/2pi [Hz]; damping ratio -Re(lambda)/|lambda|.

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel (linearize).
    rigid_spindle : bool
        clamp spindle and bracket (flywheel DOFs only).
    undamped : bool
        drop C1 (the paper's Eq. 46).

    Returns
    -------
    Campbell
        the modes over speed (``.dataset``), with ``.crossings()``, ``.plot()`` and ``.to_json()``.

    Raises
    ------
    RuntimeError
        a speed at which the system does not have 13 oscillating modes (overdamped or unstable).
    """
    system = linear.system
    keep = np.arange(FLYWHEEL.stop) if rigid_spindle else np.arange(len(DOF_NAMES))
    mass = system.mass[np.ix_(keep, keep)]
    n = len(keep)
    speeds = linear.speeds
    damping = (0.0 if undamped else 1.0) * system.damping[np.ix_(keep, keep)][None] + speeds[
        :, None, None
    ] * system.gyroscopic[np.ix_(keep, keep)][None]
    stiffness = linear.stiffness[:, keep][:, :, keep]
    lam, x = quadratic_eigen(mass, damping, stiffness)
    freqs, zetas, shapes, lams = [], [], [], []
    for s in range(len(speeds)):
        upper = np.nonzero(lam[s].imag > 0)[0]
        if upper.size != n:
            raise RuntimeError(
                f"{upper.size} oscillating modes of {n} at {linear.speeds_rpm[s]} rpm: "
                "an overdamped or unstable linear system"
            )
        order = upper[np.argsort(lam[s, upper].imag)]
        pair_lam, pair_x = circular_pairs(lam[s, order], x[s][:, order], np.diag(mass))
        lams.append(pair_lam)
        shapes.append(pair_x)
    orders = track_modes(shapes)
    lams = np.array([l[o] for l, o in zip(lams, orders)])
    shapes = np.array([sh[:, o] for sh, o in zip(shapes, orders)])  # (speed, dof, mode)
    freqs = lams.imag / (2 * math.pi)
    zetas = -lams.real / np.abs(lams)
    full = np.zeros((len(speeds), len(DOF_NAMES), n), complex)
    full[:, keep, :] = shapes
    circ, share = zip(*(circularity(full[s], np.diag(system.mass)) for s in range(len(speeds))))
    circ, share = np.array(circ), np.array(share)
    whirl = np.array([whirl_labels(c, sh) for c, sh in zip(circ, share)])
    gamma = linear.system.params.bearing.gamma
    shape_attrs = {"units_by_dof": "dof_unit", "comment": "unit norm"}
    ds = xr.Dataset(
        {
            "frequency_hz": (("speed", "mode"), freqs, {"units": "Hz", "long_name": "damped natural frequency"}),
            "damping_ratio": (("speed", "mode"), zetas, {"units": "1", "long_name": "modal damping ratio"}),
            "whirl": (("speed", "mode"), whirl.astype(str), {"long_name": "whirl direction relative to Omega"}),
            "circularity": (("speed", "mode"), circ, {"units": "1", "long_name": "+1 forward circle, -1 backward"}),
            "lateral_share": (("speed", "mode"), share, {"units": "1"}),
            # m or rad by dof: no one valid unit, a pointer to dof_unit instead (io/_cf.py)
            "mode_shape_real": (("speed", "dof", "mode"), full.real, {**shape_attrs, "long_name": "mode shape, real"}),
            "mode_shape_imag": (("speed", "dof", "mode"), full.imag, {**shape_attrs, "long_name": "mode shape, imag"}),
            "eigenvalue_real": (("speed", "mode"), lams.real, {"units": "1/s"}),
            "eigenvalue_imag": (("speed", "mode"), lams.imag, {"units": "rad/s"}),
        },
        coords={
            "speed_rpm": ("speed", linear.speeds_rpm, {"units": "rpm"}),
            "mode": np.arange(n),
            "dof": list(DOF_NAMES),
            "dof_unit": ("dof", list(DOF_UNITS)),
        },
        attrs={
            "formulation": system.formulation,
            "preload": float(system.params.operation.preload),
            "gamma": gamma,
            "rigid_spindle": int(rigid_spindle),
            "title": "mwa_kernels Campbell diagram",
            "model": "docs/model.md section 6",
        },
    )
    return Campbell(ds)
