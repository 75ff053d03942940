"""Campbell diagram: modes of the linearised wheel against speed, whirl directions, excitation lines
and their crossings (docs/model.md sections 1 and 6; the paper's Fig. 14)."""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import MAX_WAVINESS_ORDER, Parameters
from ..bearing import (
    ball_kinematics,
    cage_speed_ratio,
    canonical_points,
    kinematic_lines,
    lattice_frequency,
    point_names,
)
from ..system import FLYWHEEL
from ._linearize import LinearSystem
from ._modal import circular_pairs, circularity, quadratic_eigen, track_modes, whirl_labels


def excitation_lines(gamma: float, inner_orders=range(1, 8), outer_orders=(3, 8)) -> dict[str, float]:
    """Excitation lines as multiples of the wheel frequency f = Omega / 2 pi, named as in the spectra:
    Omega, 2Omega, IF_n = n (1 + gamma) / 2 and OF_m = m (1 - gamma) / 2 (Eqs. 47-48; omega_c =
    (1 + gamma) Omega / 2), from the package's one line lattice (mwa_kernels.bearing.kinematic_lines,
    docs/model.md section 10). The default orders are the paper's Fig. 14; the lines of a given wheel
    are ``wheel_excitation_lines``.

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


#: The ball-pass harmonics k of a wheel's default excitation lines: IF_{k N_b} (BPFI), OF_{k N_b} (BPFO) and
#: Omega +- each, the lines the balls' passage makes even on smooth races (the stiffness varies at N_b f_c
#: over the inner race, at N_b f_o over the outer one); k = 2 as the first harmonic of the varying compliance.
BALL_PASS_HARMONICS = (1, 2)
#: Highest order a line name given by the user may carry (IF_n, OF_m, BS_k): the sum of two waviness orders
#: of the highest, the most the second-order lines of the spectra reach (bearing/_selection.py).
MAX_LINE_ORDER = 2 * MAX_WAVINESS_ORDER
_ORDER = re.compile(r"_(\d+)$")


def _named_lattice(max_order: int) -> tuple[dict, dict]:
    """(name -> KinematicLine, canonical point -> first name) of the line lattice up to ``max_order`` in each
    family: a point with several names (IF_1 = Omega-OF_1) under the first of the spectra's catalogue."""
    return kinematic_lines(max_order, max_order, max_order), point_names(max_order)


def _spin_ratio(params: Parameters) -> float:
    """omega_s / Omega [1] of the bearing, from the ball kinematics (bearing/_kinematics.py)."""
    kin = ball_kinematics(params.bearing, params.material, 60.0)  # Omega = 2 pi rad/s: the rates are multiples
    return kin.spin_speed_rad_s / kin.speed_rad_s


def line_multiples(names: Sequence[str], gamma: float, spin_ratio: float) -> dict[str, float]:
    """The named kinematic lines as multiples of the wheel frequency f = Omega / 2 pi, from the package's
    one line lattice (mwa_kernels.bearing.kinematic_lines, docs/model.md section 10): the cage at
    omega_c / Omega = (1 + gamma) / 2, the outer race relative to the cage at the rest, the ball spin at
    ``spin_ratio``.

    Parameters
    ----------
    names : sequence of str
        line names as the spectra's catalogue writes them (Omega, 2Omega, IF_n, OF_m, BS_k, Omega+IF_n,
        Omega-IF_n, Omega+OF_m, Omega-OF_m), orders at most MAX_LINE_ORDER.
    gamma : float
        d_b cos(beta0) / d_e of the bearing.
    spin_ratio : float
        omega_s / Omega of the bearing [1].

    Returns
    -------
    dict
        name -> multiple of the wheel frequency [1], in the order given (repeats once).

    Raises
    ------
    ValueError
        a name that is not a kinematic line, or an order above MAX_LINE_ORDER.
    """
    names = list(dict.fromkeys(str(n).strip() for n in names))
    orders = [int(m.group(1)) for m in map(_ORDER.search, names) if m]
    too_high = [n for n in names if (m := _ORDER.search(n)) and int(m.group(1)) > MAX_LINE_ORDER]
    if too_high:
        raise InputError(f"lines {too_high} are out of range: line orders must be <= {MAX_LINE_ORDER} (MAX_LINE_ORDER)")
    lattice, _ = _named_lattice(max(orders, default=0))
    unknown = [n for n in names if n not in lattice]
    if unknown or not names:
        raise InputError(
            f"lines {unknown or names} are not valid: name kinematic lines as the spectra do (e.g. Omega, 2Omega, "
            "IF_10, OF_10, BS_1, Omega+IF_10, Omega-OF_10)"
        )
    cage = cage_speed_ratio(gamma)
    return {n: float(lattice_frequency(lattice[n].point, cage, 1.0 - cage, spin_ratio)) for n in names}


def wheel_line_names(params: Parameters) -> list[str]:
    """The excitation lines the wheel of ``params`` makes, in the order of the spectra's catalogue: Omega,
    2Omega, the ball-pass lines IF_{k N_b}, OF_{k N_b} and Omega +- each (k in BALL_PASS_HARMONICS), and the
    lines its waviness and imbalance make in the bearing forces (bearing.pattern_lines of
    bearing.source_patterns, docs/lines.md); each line once, under its first catalogue name. These are the
    first-order lines, those a linear response carries, which is what a Campbell diagram is about; the
    second-order ones (products of two sources, spectra.reachable_lines) lie far below them at the waviness
    and imbalance of practice, and would bury the diagram (69 named lines in the paper's case): choose them by
    name where they matter.

    Parameters
    ----------
    params : Parameters
        the wheel (bearing, waviness, imbalance, phase convention).

    Returns
    -------
    list of str
        the line names.
    """
    from ..bearing import pattern_lines, source_patterns

    n = params.bearing.n_balls
    wanted = ["Omega", "2Omega"]
    for k in BALL_PASS_HARMONICS:
        wanted += [f"{side}_{k * n}" for side in ("IF", "OF")]
        wanted += [f"Omega{sign}{side}_{k * n}" for side in ("IF", "OF") for sign in "+-"]
    points = set(map(tuple, pattern_lines(*source_patterns(params)).tolist()))
    # one order beyond the largest coordinate: Omega+OF_m sits at (1, 1 + m, 0)
    top = max([max(BALL_PASS_HARMONICS) * n] + [abs(c) + 1 for point in points for c in point])
    lattice, first = _named_lattice(top)
    for name in wanted:
        points.add(tuple(canonical_points(np.array([lattice[name].point], np.int64))[0].tolist()))
    return [name for point, name in first.items() if point in points]


def wheel_excitation_lines(params: Parameters, lines: Sequence[str] | None = None) -> dict[str, float]:
    """Excitation lines of the wheel of ``params`` as multiples of the wheel frequency f = Omega / 2 pi:
    ``lines`` by name, or by default the lines the wheel makes (``wheel_line_names``).

    Parameters
    ----------
    params : Parameters
        the wheel.
    lines : sequence of str, optional
        line names (as ``line_multiples`` takes them); default ``wheel_line_names(params)``.

    Returns
    -------
    dict
        name -> multiple of the wheel frequency [1].

    Raises
    ------
    ValueError
        a name that is not a kinematic line.
    """
    names = wheel_line_names(params) if lines is None else list(lines)
    return line_multiples(names, params.bearing.gamma, _spin_ratio(params))


@dataclass(frozen=True)
class Campbell:
    """Result of a modal analysis over speed: ``dataset`` with dims (speed, mode[, dof]):
    frequency_hz, damping_ratio, whirl, circularity, mode_shape_real/imag; modes sorted by frequency
    at the first speed and tracked by MAC after it. Its attrs ``excitation_lines`` (names, comma-separated)
    and ``spin_speed_ratio`` hold the excitation lines that ``crossings`` and ``plot`` use by default."""

    dataset: xr.Dataset

    def lines(self) -> dict[str, float]:
        """The excitation lines of this result: name -> multiple of the wheel frequency [1] (the wheel's
        own, or those chosen in modal_analysis); a result written before it recorded them gets the
        paper's Fig. 14 set (excitation_lines).

        Returns
        -------
        dict
            name -> multiple of the wheel frequency [1].
        """
        ds = self.dataset
        gamma = float(ds.attrs["gamma"])
        if not ds.attrs.get("excitation_lines"):
            return excitation_lines(gamma)
        names = str(ds.attrs["excitation_lines"]).split(",")
        return line_multiples(names, gamma, float(ds.attrs["spin_speed_ratio"]))

    def crossings(self, lines: dict[str, float] | None = None) -> list[dict]:
        """Where each mode's frequency crosses each excitation line (linear interpolation between
        grid speeds): dicts with mode, line, speed_rpm, frequency_hz, whirl. Lines default to
        this result's (``lines()``)."""
        ds = self.dataset
        if lines is None:
            lines = self.lines()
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
            "excitation_lines": self.lines(),
            "crossings": self.crossings(),
        }

    def plot(self, path=None, **options):
        """The Campbell diagram of these modes: ``mwa_kernels.plotting.plot_campbell(self, path, **options)``
        (its keywords, max_frequency_hz, lines, n_modes and ax, are documented there). Returns the Figure."""
        from ..plotting import plot_campbell  # the figure is the plotting layer's

        return plot_campbell(self, path, **options)


def modal_analysis(
    linear: LinearSystem, *, rigid_spindle: bool = False, undamped: bool = False, lines: Sequence[str] | None = None
) -> Campbell:
    """Modes of ``linear`` at each of its speeds, tracked across speeds by MAC.

    ``rigid_spindle`` clamps spindle and bracket (flywheel DOFs only); ``undamped`` drops C1.
    Frequencies are the damped ones, Im(lambda)/2pi [Hz]; damping ratio -Re(lambda)/|lambda|.
    ``lines`` are the excitation lines its crossings and plot use (default the wheel's own,
    ``wheel_line_names``).

    Parameters
    ----------
    linear : LinearSystem
        the linearised wheel (linearize).
    rigid_spindle : bool
        clamp spindle and bracket (flywheel DOFs only).
    undamped : bool
        drop C1 (the paper's Eq. 46).
    lines : sequence of str, optional
        excitation line names (Omega, IF_10, Omega-OF_10 ...); default the lines the wheel makes.

    Returns
    -------
    Campbell
        the modes over speed (``.dataset``), with ``.crossings()``, ``.plot()`` and ``.to_json()``.

    Raises
    ------
    ValueError
        a line name that is not a kinematic line.
    RuntimeError
        a speed at which the system does not have one oscillating mode per coordinate (overdamped or
        unstable; on a free structure, docs/model.md section 17, its 5 rigid-body motions are left out,
        and with them the slow nutation they become under the wheel's momentum).
    """
    system = linear.system
    system.check_time_domain("the Campbell diagram")  # its modes: a receptance table has none
    chosen = wheel_excitation_lines(system.params, lines)  # a bad name is refused before the eigenproblems
    layout = system.layout
    keep = np.arange(FLYWHEEL.stop) if rigid_spindle else np.arange(layout.n_dof)
    mass = system.mass[np.ix_(keep, keep)]
    # a free structure's 5 rigid-body motions (the whole spacecraft moving) are no vibration modes
    n = len(keep) - (5 if system.is_free and not rigid_spindle else 0)
    speeds = linear.speeds_rad_s
    damping = (0.0 if undamped else 1.0) * system.damping[np.ix_(keep, keep)][None] + speeds[
        :, None, None
    ] * system.gyroscopic[np.ix_(keep, keep)][None]
    stiffness = linear.stiffness[:, keep][:, :, keep]
    lam, x = quadratic_eigen(mass, damping, stiffness)
    freqs, zetas, shapes, lams = [], [], [], []
    for s in range(len(speeds)):
        upper = np.nonzero(lam[s].imag > 1e-9 * np.abs(lam[s]).max())[0]
        if upper.size < n or (upper.size > n and not system.is_free):
            raise RuntimeError(
                f"{upper.size} oscillating modes of {n} at {linear.speeds_rpm[s]} rpm: "
                "an overdamped or unstable linear system"
            )
        # on a free structure the rigid motions' nutation under the wheel's momentum (I_p Omega / I, far
        # below the vibration modes) oscillates too: the n highest are the modes
        order = upper[np.argsort(lam[s, upper].imag)][-n:]
        pair_lam, pair_x = circular_pairs(lam[s, order], x[s][:, order], np.diag(mass))
        lams.append(pair_lam)
        shapes.append(pair_x)
    orders = track_modes(shapes)
    lams = np.array([l[o] for l, o in zip(lams, orders)])
    shapes = np.array([sh[:, o] for sh, o in zip(shapes, orders)])  # (speed, dof, mode)
    freqs = lams.imag / (2 * math.pi)
    zetas = -lams.real / np.abs(lams)
    full = np.zeros((len(speeds), layout.n_dof, n), complex)
    full[:, keep, :] = shapes
    circ, share = zip(*(circularity(full[s], np.diag(system.mass), layout.lateral_pairs) for s in range(len(speeds))))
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
            "dof": list(layout.dof_names),
            "dof_unit": ("dof", list(layout.dof_units)),
        },
        attrs={
            "formulation": system.formulation,
            "preload": float(system.params.operation.preload),
            "gamma": gamma,
            "excitation_lines": ",".join(chosen),
            "spin_speed_ratio": _spin_ratio(system.params),
            "rigid_spindle": int(rigid_spindle),
            "title": "mwa_kernels Campbell diagram",
            "summary": "Campbell diagram of the linearised wheel (docs/model.md section 6): the damped natural "
            "frequencies, damping ratios and whirl of its modes over speed, and the excitation lines that cross them",
            "model": "docs/model.md section 6",
        },
    )
    return Campbell(ds)
