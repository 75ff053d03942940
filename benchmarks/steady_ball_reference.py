"""Harmonic balance with ball waviness (the 3-torus, mwa_kernels/steady) against the time integrator.

The paper's wheel with smooth races and ball waviness of orders 2-6 (amplitudes 0.05-0.1 um, phases drawn
with the seed): the shared ball surface in the geometric convention at 4000 rpm (even orders load both
contacts alike: strong lines) and in the paper convention at 5000 rpm (the two contacts cancel to first
order: weak lines); the shared surface with random per-ball phase offsets (``waviness.ball_phase_offsets``)
at 3000 rpm; each ball its own waviness (``waviness.balls``) at 5000 rpm. Each runs through
``harmonic_balance`` (HB_SETTINGS, the settings of the test) and through ``simulate`` (settle, then a
window that separates the lines, RK4 at dt with converged inner solves, sampled at SAMPLE_RATE so that the
lines of the ball harmonics' high multiples (4.5-5.5 kHz) do not fold onto the band; ``analyse_lines`` on
the catalogue plus every harmonic of the harmonic balance above STRONG of its channel below MAX_FREQUENCY,
named by its lattice point, so that no line the response carries is left out of the fit to leak into its
neighbours, and the natural-frequency lines that take up the start transient). Every line at least 20 dB
above the integrator's floor, separable, and INSIDE the harmonic balance's truncation is written with the
integrator's amplitude, the reference of tests/test_steady_ball.py (~8 minutes on 2 cores):

    python benchmarks/steady_ball_reference.py --output tests/steady_ball_reference.json
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import xarray as xr

#: Top of the line fit [Hz] (the response analysis's default).
MAX_FREQUENCY = 1000.0
#: Ball spin orders of the catalogue: every first-order ball line (orders 2-6) and their sums below the top.
SPIN_ORDERS = 12
#: Harmonics above this fraction of their channel's largest are fitted (``strong_harmonics``): 140 dB, below
#: the integrator's floor, and at most ~250 lines a wheel, 0.7 Hz apart at least (the window separates them).
STRONG = 1e-7
#: Sample rate of the integrator's record [Hz] (``integrator_lines``: no line folds below MAX_FREQUENCY).
SAMPLE_RATE = 10000.0
#: The harmonic balance of the comparison (and of the test): H, N, S, N_s the defaults of each wheel's
#: catalogue (H = 5 with every ball alike, 6 with ball-to-ball differences; S = 18, N_s = 74 for ball orders
#: up to 6), a tolerance that puts the convergence floor below the weakest lines compared (at the default
#: 1e-6 the floor of the paper convention's case, 2e-7 N, is the size of its weak lines L(1, 1, +-2)).
HB_SETTINGS = {"tolerance": 1e-10}
#: Lines compared lie this far inside the kept harmonics (|p|, |q| <= H - INSIDE, |s| <= S - INSIDE): a
#: harmonic at the truncation misses the products with the harmonics beyond it (at H = 6, L(-6, 0, 4) of the
#: per-ball case is 3.8 % low, at H = 7 within 1e-4 of H = 10).
INSIDE = 2


def cases(seed: int = 2017):
    """(label, Parameters) of the comparison (module docstring)."""
    from mwa_kernels import Parameters
    from mwa_kernels._params import Harmonic, Waviness

    rng = np.random.default_rng(seed)
    orders = np.arange(2, 7)

    def surface(low=5e-8, high=1e-7):
        return tuple(Harmonic(int(n), float(rng.uniform(low, high)), float(rng.uniform(0, 2 * np.pi))) for n in orders)

    base = Parameters.paper()
    n_balls = base.bearing.n_balls
    shared = surface()
    out = [
        ("shared geometric 4000 rpm", base.replace(waviness=Waviness(ball=shared)), "geometric", 4000.0),
        ("shared paper 5000 rpm", base.replace(waviness=Waviness(ball=shared)), "paper", 5000.0),
        (
            "phase offsets geometric 3000 rpm",
            base.replace(
                waviness=Waviness(ball=surface(), ball_phase_offsets=tuple(rng.uniform(0, 2 * np.pi, n_balls)))
            ),
            "geometric",
            3000.0,
        ),
        (
            "per-ball geometric 5000 rpm",
            base.replace(waviness=Waviness(balls=tuple(surface(2e-8, 6e-8) for _ in range(n_balls)))),
            "geometric",
            5000.0,
        ),
    ]
    return [
        (label, p.with_values("operation", speed_rpm=speed).with_values("model", waviness_phase=convention))
        for label, p, convention, speed in out
    ]


def lattice_name(point) -> str:
    """Name of a lattice line without a catalogue name: L(p,q,s)."""
    return "L({},{},{})".format(*(int(x) for x in point))


def strong_harmonics(state, c: int = 0) -> set:
    """Canonical lattice points (p, q, s) of configuration ``c``'s torus harmonics above STRONG of their
    channel's largest in any channel, at 0 < f <= MAX_FREQUENCY: every line the response carries that
    would leak into the fit of its neighbours if the fit left it out (the sources' reachable lines,
    spectra.reachable_lines, stop at second order; the balls' differences times the weight's load pattern
    make strong third-order lines)."""
    f = state.frequency[c]
    channels = np.concatenate([state.bearing[c], state.interface[c]], axis=1)
    vibration = np.ones(f.size, bool)
    vibration[state.index(0, 0, 0)] = False
    relative = (np.abs(channels) / np.abs(channels[vibration]).max(axis=0)).max(axis=1)
    keep = (f > 0) & (f <= MAX_FREQUENCY) & (relative > STRONG) & vibration
    return {
        (int(state.cage_harmonic[i]), int(state.race_harmonic[i]), int(state.spin_harmonic[i]))
        for i in np.flatnonzero(keep)
    }


def catalogue(params, states, natural=None):
    """The line catalogue of ``params`` (BS_1 .. BS_SPIN_ORDERS, restricted to each configuration's sources)
    plus, per configuration, every strong harmonic of its harmonic balance ``states`` (``strong_harmonics``)
    that the catalogue does not name, named ``lattice_name`` (kind "combination", its lattice point as
    coordinates; NaN frequency for the other configurations)."""
    from mwa_kernels.bearing import ball_kinematics
    from mwa_kernels.spectra import line_catalogue, restrict_to_sources

    axes = ("peak_cage_order", "peak_outer_order", "peak_spin_order")
    kin = [ball_kinematics(p.bearing, p.material, p.operation.speed_rpm) for p in params]
    hz = 1 / (2 * np.pi)
    f, fc, fs = (
        np.array([getattr(k, x) for k in kin]) * hz for x in ("speed_rad_s", "cage_speed_rad_s", "spin_speed_rad_s")
    )
    known = line_catalogue(f, fc, fs, spin_orders=SPIN_ORDERS)
    named = {tuple(int(known[k].values[i]) for k in axes) for i in range(known.sizes["peak"])}
    named |= {tuple(-x for x in point) for point in named}
    strong = [strong_harmonics(state) for state in states]
    extra = {}
    for point in sorted(set().union(*strong) - named):
        value = np.abs(point[0] * fc + point[1] * (f - fc) + point[2] * fs)
        extra[point] = np.array([v if point in own else np.nan for v, own in zip(value, strong)])
    lines = line_catalogue(f, fc, fs, spin_orders=SPIN_ORDERS, natural_hz=natural)
    lines = restrict_to_sources(lines, params)
    if not extra:
        return lines
    names = [lattice_name(point) for point in extra]
    add = xr.Dataset(
        {
            "line_frequency": (("config", "peak"), np.stack(list(extra.values()), axis=1), lines.line_frequency.attrs),
            "line_possible": (("config", "peak"), np.isfinite(np.stack(list(extra.values()), axis=1))),
        },
        coords={
            "peak": names,
            "peak_kind": ("peak", ["combination"] * len(names)),
            "peak_order": ("peak", [0] * len(names)),
            **{k: ("peak", [point[i] for point in extra]) for i, k in enumerate(axes)},
        },
    )
    return xr.concat([lines, add.assign_coords(config=lines.config)], "peak", coords="different", compat="equals")


def integrator_lines(params, states, settle: float, window: float, dt: float, inner_solves: str, sample_rate: float):
    """analyse_lines of a simulate() run (config, peak, channel) on ``catalogue(params, states)`` with the
    natural-frequency lines, and the run's status (config,). ``sample_rate`` [Hz]: the record is sampled
    without an anti-aliasing filter, and the ball harmonics' high multiples excite the wheel at 4.5-5.5 kHz
    (lines (a, 0, 22) and (a, 0, 24) of 1e-3 N at 5000 rpm, per-ball waviness); sampled at 5 kHz they fold
    onto the lines below 1 kHz, at 10 kHz (SAMPLE_RATE) above MAX_FREQUENCY."""
    from mwa_kernels.dynamics import simulate
    from mwa_kernels.spectra import analyse_lines
    from mwa_kernels.study._run import _natural_frequencies

    speeds = np.array([p.operation.speed_rpm for p in params])
    lines = catalogue(params, states, _natural_frequencies(params, speeds, 8))
    response = simulate(params, t_end=settle + window, sample_rate=sample_rate, dt=dt, inner_solves=inner_solves)
    settled = response.channels.sel(time=slice(settle - 1e-12, None))
    out = analyse_lines(settled, lines.assign_coords(config=response.config.values), max_frequency_hz=MAX_FREQUENCY)
    return out, response.status.values


def hb_states(params, **settings):
    """``harmonic_balance`` (HB_SETTINGS, the catalogue's lines as its lattice) of each configuration on
    its own: the states and the wall time of each [s]."""
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import harmonic_balance

    axes = ("peak_cage_order", "peak_outer_order", "peak_spin_order")
    states, walls = [], []
    for p in params:
        lines = wheel_line_catalogue([p], spin_orders=SPIN_ORDERS)
        present = np.isfinite(lines.line_frequency.values[0]) & np.isin(
            lines.peak_kind.values, ("natural", "extra"), invert=True
        )
        lattice = np.stack([lines[k].values for k in axes], axis=1)[present]
        started = time.perf_counter()
        states.append(harmonic_balance([p], lattice=lattice, **{**HB_SETTINGS, **settings}))
        walls.append(time.perf_counter() - started)
    return states, walls


def hb_lines(lines, states):
    """steady_lines (config, peak, channel) of each configuration's state on the catalogue ``lines``."""
    from mwa_kernels.steady import steady_lines

    out = [
        steady_lines(state, lines.isel(config=[c]), max_frequency_hz=MAX_FREQUENCY) for c, state in enumerate(states)
    ]
    return xr.concat(out, "config", data_vars="all", coords="minimal", compat="override")


def waviness_record(p) -> dict:
    """The ball waviness of ``p`` as JSON (orders, amplitudes [m], phases [rad])."""
    w = p.waviness
    return {
        "ball": [[h.order, h.amplitude, h.phase] for h in w.ball],
        "ball_phase_offsets": list(w.ball_phase_offsets),
        "balls": [[[h.order, h.amplitude, h.phase] for h in own] for own in w.balls],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2017)
    # the start transient of the lightly damped modes has decayed below the weak lines after 4 s, and
    # RK4 at 1.25e-5 s errs by < 1e-4 at 1 kHz (at 2.5e-5 s and 1.5 s: up to 1.6 % on lines 60 dB above the floor)
    ap.add_argument("--settle", type=float, default=4.0)
    ap.add_argument("--window", type=float, default=3.0)
    ap.add_argument("--dt", type=float, default=1.25e-5, help="integrator step [s]")
    ap.add_argument("--inner-solves", default="converged", choices=("one-step", "converged"))
    ap.add_argument("--sample-rate", type=float, default=SAMPLE_RATE, help="record sample rate [Hz]")
    ap.add_argument("--output", default=None)
    args = ap.parse_args(argv)
    from mwa_kernels.spectra import separating_window
    from mwa_kernels.system import CHANNELS

    labels, params = zip(*cases(args.seed))
    params = list(params)
    states, walls = hb_states(params)
    lines = catalogue(params, states)
    print(
        f"{lines.sizes['peak']} lines; the record that separates them [s]:",
        separating_window(lines.line_frequency.where(lines.line_frequency <= MAX_FREQUENCY), min_hz=1e-3).values,
    )
    started = time.perf_counter()
    ref, sim_status = integrator_lines(
        params, states, args.settle, args.window, args.dt, args.inner_solves, args.sample_rate
    )
    wall_sim = time.perf_counter() - started
    mine = hb_lines(lines, states)
    names = list(mine.peak.values)
    ref = ref.sel(peak=names)
    order = ("config", "peak", "channel")
    r_amp, r_phase = ref.peak_amplitude.transpose(*order).values, ref.peak_phase.transpose(*order).values
    above = ref.peak_above_floor.transpose(*order).values
    separable = ref.peak_separable.transpose("config", "peak").values
    amp = mine.peak_amplitude.transpose(*order).values
    lattice = np.stack([mine[k].values for k in ("peak_cage_order", "peak_outer_order", "peak_spin_order")], axis=1)
    inside = np.array(
        [
            (np.abs(lattice[:, :2]) <= st.harmonics - INSIDE).all(axis=1)
            & (np.abs(lattice[:, 2]) <= st.spin_harmonics - INSIDE)
            for st in states
        ]
    )
    strong = (above >= 10) & separable[..., None] & np.isfinite(amp) & inside[..., None]
    print(f"integrator: {wall_sim:.0f} s for {len(params)} wheels ({args.settle + args.window} s each)")
    record = {
        "settle_s": args.settle,
        "window_s": args.window,
        "seed": args.seed,
        "dt_s": args.dt,
        "inner_solves": args.inner_solves,
        "sample_rate_hz": args.sample_rate,
        "max_frequency_hz": MAX_FREQUENCY,
        "hb_settings": HB_SETTINGS,
        "cases": [],
    }
    for c, (label, p) in enumerate(zip(labels, params)):
        s = strong[c]
        dev = amp[c] / r_amp[c] - 1
        # the test's criterion: 60 dB above the floor and 1e-8 N or N m (100 times the ball solves' tolerance)
        clear = s & (above[c] >= 1000) & (r_amp[c] >= 1e-8)
        state = states[c]
        print(
            f"{label}: H = {state.harmonics}, N = {state.grid}, S = {state.spin_harmonics}, N_s = {state.spin_grid}, "
            f"{walls[c]:.1f} s; status sim {sim_status[c]} hb {state.status[0]} it {state.iterations[0]}, {s.sum()} line-"
            f"channels >= 20 dB (max |HB/sim - 1| {np.abs(dev[s]).max() if s.any() else np.nan:.2e}), "
            f"{clear.sum()} >= 60 dB (max {np.abs(dev[clear]).max() if clear.any() else np.nan:.2e})"
        )
        case = {
            "label": label,
            "formulation": p.model.formulation,
            "waviness_phase": p.model.waviness_phase,
            "speed_rpm": p.operation.speed_rpm,
            "waviness": waviness_record(p),
            "hb_wall_s": walls[c],
            "hb_iterations": int(state.iterations[0]),
            "hb_harmonics": [int(state.harmonics), int(state.grid), int(state.spin_harmonics), int(state.spin_grid)],
            "lines": [],
        }
        for k, ch in zip(*np.nonzero(s)):
            case["lines"].append(
                {
                    "peak": names[k],
                    "lattice": [
                        int(mine[x].values[k]) for x in ("peak_cage_order", "peak_outer_order", "peak_spin_order")
                    ],
                    "channel": CHANNELS[ch],
                    "frequency_hz": float(mine.line_frequency.values[c, k]),
                    "integrator": float(r_amp[c, k, ch]),
                    "integrator_phase": float(r_phase[c, k, ch]),
                    "phase_difference": float(
                        np.angle(np.exp(1j * (mine.peak_phase.values[c, k, ch] - r_phase[c, k, ch])))
                    ),
                    "above_floor": float(above[c, k, ch]),
                    "hb": float(amp[c, k, ch]),
                    "deviation": float(dev[k, ch]),
                }
            )
        record["cases"].append(case)
    if args.output:
        with open(args.output, "w") as fh:
            json.dump(record, fh, indent=1)
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
