"""The coupled wheel against its checks (docs/model.md section 17; docs/validation.md, "The wheel on its
mounting structure"): prints each check's measured error as a markdown table, the figures
docs/validation.md quotes (tests/test_structure.py asserts the same checks against their tolerances).

    python studies/structure_validation.py

The cases: the default wheel in orbit (gravity 0) at 300-5000 rpm, smooth races; a one-mode structure (15 Hz,
2 %, 40 kg along X, the issue's example), a free 80 kg body (static imbalance only), a free 10^6 kg body (the
rigid limit, the paper's waviness at 3000 rpm). Time responses 1.2 s at the default step, lines fitted after
0.2 s by least squares at their known frequency.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import mwa_kernels as mk
from mwa_kernels.bearing import solve_load_distribution
from mwa_kernels.dynamics import simulate, solve_static
from mwa_kernels.linear import coupled_interface_load, harmonic_response, linearize, modal_analysis
from mwa_kernels.system import INTERFACE_CHANNELS, SystemModel

ORBIT = mk.Parameters().with_values("operation", gravity=0.0)
WHEEL = ORBIT.wheel
WHEEL_MASS = WHEEL.flywheel_mass + WHEEL.spindle_mass + WHEEL.bracket_mass
MODE = {"frequency_hz": 15.0, "damping_ratio": 0.02, "modal_mass": 40.0, "shape": [1.0, 0.0, 0.0, 0.0, 0.0]}


def on_mode(p):
    return p.with_overrides({"structure": {"kind": "modal", "mode": [MODE]}})


def on_body(p, mass, inertia=(12.0, 12.0, 15.0)):
    return p.with_overrides({"structure": {"kind": "mass", "mass": mass, "inertia": list(inertia)}})


def line(signal, t, frequency_hz):
    w = 2 * math.pi * frequency_hz
    design = np.stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)], axis=1)
    coef = np.linalg.lstsq(design, signal, rcond=None)[0]  # signal (time, channel)
    return coef[0] - 1j * coef[1]


def interface_lines(ds, speeds_rpm, settle=0.2):
    keep = ds.time.values >= settle
    t = ds.time.values[keep]
    loads = ds.channels.sel(channel=list(INTERFACE_CHANNELS)).values[:, keep]
    return np.array([line(loads[c], t, s / 60.0) for c, s in enumerate(speeds_rpm)])


def linear_interface(params, rpm):
    lin = linearize(params, [rpm])
    s, w = lin.system, 2 * math.pi * rpm / 60
    x = harmonic_response(lin, 0, s.imbalance_amplitude(w), w)
    a_k, a_c = s.interface_matrices()
    return a_k @ x + 1j * w * (a_c @ x)


def receptance(w):
    wn, phi = 2 * math.pi * MODE["frequency_hz"], np.array(MODE["shape"])
    return np.outer(phi, phi) / (MODE["modal_mass"] * (wn**2 - w**2 + 2j * MODE["damping_ratio"] * wn * w))


def two_body(rpm, blocked_x):
    w, wn = 2 * math.pi * rpm / 60, 2 * math.pi * MODE["frequency_hz"]
    z = MODE["modal_mass"] * (wn**2 - w**2 + 2j * MODE["damping_ratio"] * wn * w)
    return z / (z - WHEEL_MASS * w**2) * blocked_x


def by_formula(blocked, rpm):
    w = 2 * math.pi * rpm / 60
    return coupled_interface_load(linearize(ORBIT, [rpm]), 0, w, blocked, receptance(w))


def free_decay_peak_hz(params, rpm: float, band_hz=(5.0, 30.0)) -> float:
    """The peak [Hz] in ``band_hz`` of the interface force Fx of the coupled time response's free decay
    after a kick of the first modal coordinate (1 mm/s, from the static equilibrium, smooth races): the
    coupled mode that the Campbell diagram should find (tests/test_structure.py uses it too). 3 s at 1 kHz,
    Hann window, zero-padded 64 times."""
    s = SystemModel.from_parameters(params)
    v0 = np.zeros(s.n_dof)
    v0[13] = 1e-3  # [m/s] of eta_1, the first of the structure's coordinates on a grounded modal structure
    u_o = solve_load_distribution([params], speed_rpm=[rpm]).displacement.values
    q0 = solve_static([s], u_o, np.array([rpm])).q[0]
    ds = simulate(params, speed_rpm=rpm, t_end=3.0, sample_rate=1000.0, waviness=False, initial_state=(q0, v0))
    x = ds.channels.sel(channel="interface_Fx").values[0]
    x = (x - x.mean()) * np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft(x, 64 * x.size))
    freq = np.fft.rfftfreq(64 * x.size, 1e-3)
    band = (freq > band_hz[0]) & (freq < band_hz[1])
    return float(freq[band][np.argmax(spectrum[band])])


def main() -> None:
    rows = []
    rel = lambda a, b: float(np.max(np.abs(a - b)) / np.max(np.abs(b)))  # noqa: E731
    speeds = [120.0, 300.0, 600.0, 900.0, 2150.0, 3000.0, 5000.0]
    am = max(rel(linear_interface(on_mode(ORBIT), s), by_formula(linear_interface(ORBIT, s), s)) for s in speeds)
    rows.append(("apparent-mass coupling, linear model, 120-5000 rpm", "1 %", am))
    tb = max(
        abs(linear_interface(on_mode(ORBIT), s)[0] / two_body(s, linear_interface(ORBIT, s)[0]) - 1)
        for s in (120.0, 300.0, 600.0)
    )
    rows.append(("two-body formula, linear model, 120-600 rpm", "2 %", tb))
    limit = max(
        rel(linear_interface(on_body(ORBIT, 1e6, (1e6,) * 3), s), linear_interface(ORBIT, s)) for s in (300.0, 3000.0)
    )
    rows.append(("rigid limit (free 1e6 kg), linear model", "0.1 %", limit))
    light = ORBIT.replace(wheel=dataclasses.replace(WHEEL, dynamic_imbalance=0.0))
    omega = 2 * math.pi * 300 / 60
    share = WHEEL.static_imbalance * omega**2 * 80.0 / (80.0 + WHEEL_MASS)
    rows.append(
        (
            "free 80 kg body's share at 300 rpm, linear",
            "2 %",
            abs(abs(linear_interface(on_body(light, 80.0), 300.0)[0]) / share - 1),
        )
    )

    grid = [300.0, 600.0, 3000.0]
    kw = dict(t_end=1.2, sample_rate=5000.0, waviness=False)
    blocked = interface_lines(simulate(ORBIT, speed_rpm=grid, **kw), grid)
    coupled = interface_lines(simulate(on_mode(ORBIT), speed_rpm=grid, **kw), grid)
    rows.append(
        (
            "apparent-mass coupling, time response, 300-3000 rpm (Fx, Fy)",
            "1 %",
            max(rel(coupled[c, :2], by_formula(blocked[c], s)[:2]) for c, s in enumerate(grid)),
        )
    )
    rows.append(
        (
            "two-body formula, time response, 300-600 rpm",
            "2 %",
            max(abs(coupled[c, 0] / two_body(s, blocked[c, 0]) - 1) for c, s in enumerate(grid[:2])),
        )
    )
    paper = mk.Parameters.paper().with_values("operation", gravity=0.0)
    free = simulate([on_body(light, 80.0), on_body(paper, 1e6, (1e6,) * 3)], speed_rpm=[300.0, 3000.0], t_end=1.0)
    rigid = simulate(paper, speed_rpm=3000.0, t_end=1.0)
    found = interface_lines(free.isel(config=[0]), [300.0])[0]
    rows.append(("free 80 kg body's share at 300 rpm, time response", "2 %", abs(abs(found[0]) / share - 1)))
    keep = free.time.values >= 0.2
    a = free.channels.isel(config=1).sel(channel=list(INTERFACE_CHANNELS)).values[keep]
    b = rigid.channels.isel(config=0).sel(channel=list(INTERFACE_CHANNELS)).values[keep]
    err = np.abs(a - b).max(axis=0) / np.abs(b - b.mean(axis=0)).max(axis=0)
    rows.append(("rigid limit (free 1e6 kg), time response, paper's waviness, every sample", "0.1 %", float(err.max())))

    balanced = on_mode(ORBIT.replace(wheel=dataclasses.replace(WHEEL, static_imbalance=0.0, dynamic_imbalance=0.0)))
    expected = float(modal_analysis(linearize(balanced, [3000.0])).dataset.frequency_hz.values[0, 0])
    peak = free_decay_peak_hz(balanced, 3000.0)
    rows.append(
        (
            f"coupled Campbell {expected:.3f} Hz against the free decay's peak {peak:.3f} Hz",
            "0.5 %",
            abs(peak / expected - 1),
        )
    )

    print("| check | tolerance | measured |")
    print("|---|---:|---:|")
    for name, tolerance, value in rows:
        print(f"| {name} | {tolerance} | {value:.2e} |")


if __name__ == "__main__":
    main()
