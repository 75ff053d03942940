"""The wheel on its spacecraft: the paper's wheel on a three-mode equipment panel against the same wheel
on the rigid base (docs/model.md section 17), from the two run-up studies:

    mwa run studies/panel_runup.toml -o datasets/panel_runup.nc
    mwa run studies/panel_runup_rigid.toml -o datasets/panel_runup_rigid.nc
    python studies/panel_coupling.py [--datasets datasets] [-o docs/panel_coupling.png]

The figure: the interface's lateral force (its Omega line and the largest speed-tied line at each speed,
coupled and rigid) and the star tracker's lateral acceleration on the panel. Prints the finding (README,
"The wheel on its spacecraft"): where the panel amplifies the Omega line and by how much, and the star
tracker's strongest lines. Only the lines tied to the speed are compared (the catalogue's natural-frequency
lines, which take up the start transient, are left out).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mwa_kernels.io import read_dataset, write_figure


def speed_tied(ds, channel: str) -> tuple[np.ndarray, np.ndarray]:
    """(config, peak) amplitudes of ``channel``'s speed-tied lines (NaN where absent or failed) and
    their names."""
    keep = np.asarray(ds.peak_kind.values) != "natural"
    amp = ds.peak_amplitude.sel(channel=channel).transpose("config", "peak").values[:, keep]
    amp = np.where((ds.status.values == 0)[:, None], amp, np.nan)
    return amp, np.asarray(ds.peak.values)[keep]


def radial(ds, prefix: str, peak: str | None = None) -> np.ndarray:
    """(config,) the larger of the x and y components of a line (``peak``) or of the largest line."""
    parts = []
    for axis in ("x", "y"):
        amp, names = speed_tied(ds, f"{prefix}{axis}")
        parts.append(amp[:, list(names).index(peak)] if peak else np.nanmax(amp, axis=1))
    return np.fmax(*parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--datasets", default="datasets", help="folder of panel_runup.nc and panel_runup_rigid.nc")
    parser.add_argument("-o", "--output", default="docs/panel_coupling.png")
    args = parser.parse_args()
    folder = Path(args.datasets)
    coupled, rigid = read_dataset(folder / "panel_runup.nc"), read_dataset(folder / "panel_runup_rigid.nc")
    speed = coupled.speed_rpm.values
    if not np.array_equal(speed, rigid.speed_rpm.values):
        raise SystemExit("the two run-ups must have the same speeds")
    modes = str(coupled.attrs.get("structure_mode_frequency_hz", ""))

    omega_c, omega_r = radial(coupled, "interface_F", "Omega"), radial(rigid, "interface_F", "Omega")
    top_c, top_r = radial(coupled, "interface_F"), radial(rigid, "interface_F")
    tracker_omega = radial(coupled, "star_tracker_a", "Omega")
    tracker_top = radial(coupled, "star_tracker_a")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.5, 4.4), layout="constrained")
    ax_f, ax_a = fig.subplots(1, 2)
    ax_f.semilogy(speed, omega_r, "k--", label="Omega line, rigid base")
    ax_f.semilogy(speed, omega_c, "C0-", label="Omega line, on the panel")
    ax_f.semilogy(speed, top_r, "k:", label="largest line, rigid base")
    ax_f.semilogy(speed, top_c, "C3-", label="largest line, on the panel")
    ax_f.set(xlabel="wheel speed [rpm]", ylabel="interface lateral force, max(Fx, Fy) [N]")
    ax_f.set_title(f"Interface force: on the panel (modes {modes} Hz) and rigid")
    ax_f.legend(fontsize=8)
    ax_a.semilogy(speed, tracker_omega, "C0-", label="Omega line")
    ax_a.semilogy(speed, tracker_top, "C3-", label="largest line")
    ax_a.set(xlabel="wheel speed [rpm]", ylabel="star tracker max(ax, ay) [m/s^2]")
    ax_a.set_title("Star tracker on the panel")
    ax_a.legend(fontsize=8)
    for ax in (ax_f, ax_a):
        ax.grid(True, which="both", alpha=0.3)
    write_figure(fig, args.output)
    print(f"wrote {args.output}")

    ratio = omega_c / omega_r
    k = int(np.nanargmax(ratio))
    print(f"panel modes (the wheel removed): {modes} Hz")
    print(
        f"Omega line of the interface force: x{ratio[k]:.1f} the rigid base's at {speed[k]:.0f} rpm "
        f"({omega_c[k]:.3g} N against {omega_r[k]:.3g} N); x{np.nanmin(ratio):.2f} at least "
        f"({speed[int(np.nanargmin(ratio))]:.0f} rpm)"
    )
    k = int(np.nanargmax(top_c / top_r))
    print(
        f"largest line: x{top_c[k] / top_r[k]:.1f} the rigid base's at {speed[k]:.0f} rpm "
        f"({top_c[k]:.3g} N against {top_r[k]:.3g} N)"
    )
    amp, names = speed_tied(coupled, "star_tracker_ay")
    amp_x, _ = speed_tied(coupled, "star_tracker_ax")
    both = np.fmax(amp, amp_x)
    for k in np.argsort(-np.nanmax(both, axis=1))[:3]:
        j = int(np.nanargmax(both[k]))
        print(
            f"star tracker: {both[k, j]:.3g} m/s^2 ({both[k, j] / 9.81e-3:.3g} mg) from {names[j]} at {speed[k]:.0f} rpm "
            f"({float(coupled.line_frequency.values[k, list(coupled.peak.values).index(names[j])]):.1f} Hz)"
        )


if __name__ == "__main__":
    main()
