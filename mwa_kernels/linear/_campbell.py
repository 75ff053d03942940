"""Campbell diagram: modes of the linearised wheel against speed, whirl directions, excitation lines
and their crossings (docs/model.md sections 1 and 6; the paper's Fig. 14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .._errors import InputError
from ..system._model import DOF_NAMES, FLYWHEEL
from ._linearize import LinearSystem
from ._modal import circular_pairs, circularity, quadratic_eigen, track_modes, whirl_labels


def excitation_lines(gamma: float, inner_orders=range(1, 8), outer_orders=(3, 8)) -> dict[str, float]:
    """Excitation lines as multiples of the wheel frequency Omega/2pi: 1X, 2X, IF_n = n (1 + gamma)/2,
    OF_m = m (1 - gamma)/2 (Eqs. 47-48; omega_c = (1 + gamma) Omega / 2).

    Parameters
    ----------
    gamma : float
        d_b cos(beta0) / d_e of the bearing.
    inner_orders : iterable of int
        the IF_n orders (default 1..7).
    outer_orders : iterable of int
        the OF_m orders (default 3 and 8, the paper's).

    Returns
    -------
    dict
        line name -> multiple of the wheel frequency.
    """
    lines = {"1X": 1.0, "2X": 2.0}
    lines.update({f"IF_{n}": n * (1 + gamma) / 2 for n in inner_orders})
    lines.update({f"OF_{m}": m * (1 - gamma) / 2 for m in outer_orders})
    return lines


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

    def plot(
        self,
        path=None,
        max_frequency_hz: float | None = None,
        lines: dict[str, float] | None = None,
        n_modes: int | None = None,
        ax=None,
    ):
        """Frequencies against rpm up to ``max_frequency_hz`` (default 1.15 x the highest of the first
        ``n_modes`` modes at the first speed), forward (^) / backward (v) markers, excitation lines
        labelled where they leave the axes (named as in the spectra: Ω, 2Ω, IF₁ ...; of two labels
        that would meet the higher order goes), crossings in view marked. The legend lists only the
        modes that reach into the frequency range shown. ``ax``: the axes to draw on (default a new
        figure). Returns the Figure; saves it to ``path`` if given."""
        from ..plotting._study_common import _axes_or_new, _drop_colliding, _finish, _layout, _spread, peak_label

        if max_frequency_hz is not None and not max_frequency_hz > 0:
            raise InputError(f"max_frequency_hz = {max_frequency_hz!r} is out of range: must be positive")
        ds = self.dataset
        rpm = np.asarray(ds.speed_rpm.values, float)
        n_modes = n_modes or ds.sizes["mode"]
        f = ds.frequency_hz.values[:, :n_modes]
        top = float(max_frequency_hz or 1.15 * float(np.nanmax(f[0])))
        fig, ax = _axes_or_new(ax, (9.0, 6.5))
        markers = {"forward": "^", "backward": "v", "none": "o"}
        step = max(1, len(rpm) // 12)
        for m in range(n_modes):
            if not (f[:, m] <= top).any():
                continue  # above the range shown: neither drawn nor in the legend
            (line,) = ax.plot(rpm, f[:, m], "-", lw=1.5, label=peak_label(f"mode_{m + 1}"), color=f"C{m % 10}")
            for k in range(0, len(rpm), step):
                if f[k, m] <= top:
                    ax.plot(rpm[k], f[k, m], markers[str(ds.whirl.values[k, m])], color=line.get_color(), ms=5)
        lines = lines or excitation_lines(float(ds.attrs["gamma"]))
        # the spectra's names: the catalogue calls 1X, 2X Omega, 2Omega (plotting peak_label)
        catalogue = {"1X": "Omega", "2X": "2Omega"}
        x_lo, x_hi = float(rpm[0]), float(rpm[-1])
        top_labels, side_labels = [], []  # (position, text, priority)
        for name, multiple in lines.items():
            y = multiple * rpm / 60.0
            ax.plot(rpm, y, "k--" if name in ("1X", "2X") else "k:", lw=0.8)
            text = peak_label(catalogue.get(name, name))
            priority = (10.0 if name in ("1X", "2X") else 0.0) - multiple  # low orders first
            if y[-1] > top:  # leaves through the top, at the speed where it reaches top
                top_labels.append((top * 60.0 / multiple, text, priority))
            elif y[-1] > 0:
                side_labels.append((y[-1], text, priority))
        for c in self.crossings(lines):
            if c["mode"] < n_modes and c["frequency_hz"] <= top:
                ax.plot(c["speed_rpm"], c["frequency_hz"], "o", mfc="none", mec="r", ms=7)
        ax.plot([], [], "^", color="gray", label="forward whirl")
        ax.plot([], [], "v", color="gray", label="backward whirl")
        ax.plot([], [], "o", mfc="none", mec="r", label="crossing")
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(0, top)
        ax.set_xlabel("wheel speed [rpm]")
        ax.set_ylabel("damped natural frequency [Hz]")
        ax.set_title(
            f"Campbell diagram ({ds.attrs['formulation']} formulation, preload {ds.attrs['preload']:g} N); "
            f"dotted: excitation lines",
            fontsize=10,
            pad=30 if top_labels else 6,
        )
        # below the axes: inside it would hide curves, at the right the line labels
        ax.legend(fontsize=7, ncol=6, loc="upper center", bbox_to_anchor=(0.5, -0.11), frameon=False)
        ax.grid(alpha=0.3)
        # the labels last: their spacing is set from the axes' final size
        texts, power = [], []
        # the side labels first: they widen the right margin, which sets the top labels' spacing
        if side_labels:
            yf = np.array([s[0] for s in side_labels]) / top
            ys = _spread(yf, 9.5 * fig.dpi / 72.0 / ax.get_window_extent(_layout(fig)).height, 0.0, 1.0)
            for (y_line, text, p), y_text in zip(side_labels, ys):
                t = ax.annotate(
                    text,
                    xy=(1.0, y_line / top),
                    xycoords="axes fraction",
                    xytext=(1.025, y_text),
                    textcoords="axes fraction",
                    ha="left",
                    va="center",
                    fontsize=7,
                    annotation_clip=False,
                    gid="line-label",
                    arrowprops=dict(arrowstyle="-", lw=0.5, color="0.5", shrinkA=2, shrinkB=0, relpos=(0.0, 0.5)),
                )  # from the text's middle: clear of its neighbours
                texts.append(t)
                power.append(p)
        if top_labels:
            xf = (np.array([t[0] for t in top_labels]) - x_lo) / (x_hi - x_lo)
            xs = _spread(xf, 10.0 * fig.dpi / 72.0 / ax.get_window_extent(_layout(fig)).width, 0.0, 1.0)
            for (x_line, text, p), x_text in zip(top_labels, xs):
                t = ax.annotate(
                    text,
                    xy=((x_line - x_lo) / (x_hi - x_lo), 1.0),
                    xycoords="axes fraction",
                    xytext=(x_text, 1.015),
                    textcoords="axes fraction",
                    rotation=90,
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    annotation_clip=False,
                    gid="line-label",
                    arrowprops=dict(arrowstyle="-", lw=0.5, color="0.5", shrinkA=2, shrinkB=0, relpos=(0.5, 0.0)),
                )
                t.set_in_layout(False)  # the title's pad keeps their room
                texts.append(t)
                power.append(p)
        if texts:
            _drop_colliding(texts, power, _layout(fig))
        return _finish(fig, path)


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
    ds = xr.Dataset(
        {
            "frequency_hz": (("speed", "mode"), freqs, {"units": "Hz", "long_name": "damped natural frequency"}),
            "damping_ratio": (("speed", "mode"), zetas, {"units": "1", "long_name": "modal damping ratio"}),
            "whirl": (("speed", "mode"), whirl.astype(str), {"long_name": "whirl direction relative to Omega"}),
            "circularity": (("speed", "mode"), circ, {"units": "1", "long_name": "+1 forward circle, -1 backward"}),
            "lateral_share": (("speed", "mode"), share, {"units": "1"}),
            "mode_shape_real": (("speed", "dof", "mode"), full.real, {"units": "m, rad (unit norm)"}),
            "mode_shape_imag": (("speed", "dof", "mode"), full.imag, {"units": "m, rad (unit norm)"}),
            "eigenvalue_real": (("speed", "mode"), lams.real, {"units": "1/s"}),
            "eigenvalue_imag": (("speed", "mode"), lams.imag, {"units": "rad/s"}),
        },
        coords={
            "speed_rpm": ("speed", linear.speeds_rpm, {"units": "rpm"}),
            "mode": np.arange(n),
            "dof": list(DOF_NAMES),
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
