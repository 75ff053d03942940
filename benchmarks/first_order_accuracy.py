"""The first-order lines against the harmonic balance on random wheels with waviness orders up to 30: every
line the harmonic balance sees, whether the first order computes it, and how well.

    python benchmarks/first_order_accuracy.py --wheels 12 --seed 5 --plot docs/first_order_vs_balance.png \
        --output benchmarks/first_order_accuracy.json

Each wheel: the paper's geometry and imbalance, the paper or the geometric phase convention (alternating),
a speed uniform on [1000, 5000] rpm, 3-6 harmonics on each of the inner- and outer-race radial surfaces and
1-2 on the inner axial one, orders uniform on 1-30, amplitudes log-uniform on [2, 30] nm, random phases;
its own line catalogue with every order to 2 N_b + 7 and no frequency cut. The harmonic balance
(``steady.harmonic_balance``, default truncation) and the first-order study lines
(``steady.first_order_study_lines``) on the same catalogue. A line-channel counts where the balance puts it
at least 1e-4 of its channel's largest line (80 dB) and 100 x above its convergence floor. Printed: how
many the first order computes and their deviation, how many it leaves out as not first-order (NaN: second
order products, named) and how large those are, and how many it reports as 0 (there must be none).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

#: a line-channel is compared where the harmonic balance has it at least this fraction of the channel's
#: largest line and this far above its convergence floor
RELATIVE = 1e-4
ABOVE_FLOOR = 100.0


def _wheels(n: int, seed: int):
    from mwa_kernels import Parameters
    from mwa_kernels._params import Harmonic, Waviness

    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):

        def harmonics(count):
            orders = rng.choice(np.arange(1, 31), count, replace=False)
            amps = np.exp(rng.uniform(np.log(2e-9), np.log(30e-9), count))
            return tuple(
                Harmonic(int(o), float(a), float(f)) for o, a, f in zip(orders, amps, rng.uniform(0, 2 * np.pi, count))
            )

        p = Parameters().with_values("model", waviness_phase="geometric" if k % 2 else "paper")
        p = p.with_values("operation", speed_rpm=float(rng.uniform(1000.0, 5000.0)))
        out.append(
            p.replace(
                waviness=Waviness(
                    inner_radial=harmonics(int(rng.integers(3, 7))),
                    outer_radial=harmonics(int(rng.integers(3, 7))),
                    inner_axial=harmonics(int(rng.integers(1, 3))),
                )
            )
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--wheels", type=int, default=12)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--plot", default=None, help="the figure (PNG)")
    ap.add_argument("--output", default=None, help="JSON file for the figures")
    args = ap.parse_args(argv)
    from mwa_kernels.spectra import wheel_line_catalogue
    from mwa_kernels.steady import first_order_study_lines, harmonic_balance, steady_lines

    params = _wheels(args.wheels, args.seed)
    top = 2 * params[0].bearing.n_balls + 7
    lines = wheel_line_catalogue(params, inner_orders=top, outer_orders=top)
    lattice = np.stack([lines[f"peak_{k}_order"].values for k in ("cage", "outer", "spin")], axis=1)
    started = time.perf_counter()
    state = harmonic_balance(params, lattice=lattice)
    hb = steady_lines(state, lines)
    hb_s = time.perf_counter() - started
    started = time.perf_counter()
    fo, status, _ = first_order_study_lines(params, lines)
    fo_s = time.perf_counter() - started
    ok = (np.asarray(state.status) == 0) & (status == 0)
    a_hb = hb.peak_amplitude.transpose("config", "peak", "channel").values
    a_fo = fo.peak_amplitude.transpose("config", "peak", "channel").values
    above = hb.peak_above_floor.transpose("config", "peak", "channel").values
    largest = np.nanmax(a_hb, axis=1, keepdims=True)
    strong = ok[:, None, None] & np.isfinite(a_hb) & (a_hb >= RELATIVE * largest) & (above >= ABOVE_FLOOR)
    computed = strong & np.isfinite(a_fo)
    left_out = strong & ~np.isfinite(a_fo)
    zero = computed & (a_fo == 0)
    dev = np.abs(a_fo[computed] / a_hb[computed] - 1)
    relative_left = (a_hb / largest)[left_out]
    names = np.broadcast_to(hb.peak.values[None, :, None], a_hb.shape)
    print(
        f"{args.wheels} wheels ({int(ok.sum())} converged in both), harmonic balance {hb_s:.0f} s, first order "
        f"{fo_s:.0f} s; {int(strong.sum())} line-channels at >= {RELATIVE:g} of their channel's largest line"
    )
    print(
        f"  first order computes {int(computed.sum())}: |FO / HB - 1| median {np.median(dev):.3g}, 95 % {np.quantile(dev, 0.95):.3g}, "
        f"max {dev.max():.3g}; reported as 0: {int(zero.sum())}"
    )
    if left_out.any():
        print(
            f"  not first-order lines (NaN, second-order products): {int(left_out.sum())}, at most "
            f"{relative_left.max():.3g} of their channel's largest line (median {np.median(relative_left):.3g}); "
            f"e.g. {', '.join(sorted(set(names[left_out].tolist()))[:8])}"
        )
    record = {
        "wheels": args.wheels,
        "seed": args.seed,
        "converged": int(ok.sum()),
        "compared": int(strong.sum()),
        "computed": int(computed.sum()),
        "deviation_median": float(np.median(dev)),
        "deviation_95": float(np.quantile(dev, 0.95)),
        "deviation_max": float(dev.max()),
        "reported_zero": int(zero.sum()),
        "left_out": int(left_out.sum()),
        "left_out_relative_max": float(relative_left.max()) if left_out.any() else 0.0,
        "harmonic_balance_s": hb_s,
        "first_order_s": fo_s,
    }
    if args.output:
        with open(args.output, "w") as fh:
            json.dump(record, fh, indent=1)
    if args.plot:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11.0, 4.5), layout="constrained")
        ax, bx = fig.subplots(1, 2)
        rel_hb, rel_fo = (a_hb / largest), (a_fo / largest)
        for k, (label, colour) in enumerate((("paper convention", "C0"), ("geometric convention", "C1"))):
            rows = np.zeros(a_hb.shape, bool)
            rows[k::2] = True
            m = computed & rows
            ax.loglog(rel_hb[m], rel_fo[m], ".", ms=3, color=colour, label=f"{label} ({int(m.sum())})")
        ax.plot([RELATIVE, 1], [RELATIVE, 1], "k-", lw=0.6)
        ax.set(
            xlabel="harmonic balance: line / channel's largest line",
            ylabel="first order: line / channel's largest line",
            title=f"lines the first order computes ({args.wheels} random wheels, orders 1-30)",
        )
        ax.legend(loc="upper left", fontsize="small")
        bins = np.geomspace(RELATIVE, 1, 41)
        bx.hist(rel_hb[computed], bins=bins, color="C2", alpha=0.7, label=f"first-order lines ({int(computed.sum())})")
        if left_out.any():
            bx.hist(
                relative_left,
                bins=bins,
                color="C3",
                alpha=0.7,
                label=f"second-order lines, not computed ({int(left_out.sum())})",
            )
        bx.set(
            xscale="log",
            xlabel="harmonic balance: line / channel's largest line",
            ylabel="line-channels",
            title=f"every line the balance sees; reported as 0: {int(zero.sum())}",
        )
        bx.legend(loc="upper left", fontsize="small")
        fig.savefig(args.plot, dpi=120)


if __name__ == "__main__":
    main()
