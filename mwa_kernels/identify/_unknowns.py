"""The unknowns of an identification and the model of the measured lines they make (``identify_wheel``).

A measured line (record r, line k, channel c) is the complex amplitude m = A e^{i phase} of the line fit.
Each record starts at an arbitrary rotor (and cage) angle, so a line's phase carries an unknown shift
common to its channels (the channels are sampled together): the data fix the channels of one line in one
record up to one phase alpha_rk. The model's line is p_rkc = sum_j G_rjkc a_j e^{i s_rjk phi_j} over the
sources j: the waviness harmonics (surface, order) through the first-order gains (amplitude a [m], phase
phi [rad], phase sign s; steady.first_order_gains) and the static and dynamic imbalance on the Omega line
(a [kg m] and [kg m^2], linear in the imbalance load: steady's imbalance operator, system.imbalance_load).
With ``channel_phases`` the residual of a line is m - e^{i alpha} p, alpha the best common phase
(arg sum_c conj(p) m / sigma^2, projected out: variable projection); without, |m| - |p| per channel
(magnitudes only). A source's phase is an unknown only where it shares a line with another source
(alone, alpha absorbs it); the static imbalance's phase is the reference, 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

#: A line stands above its floor where amplitude / floor >= this at some record and channel.
ABOVE_FLOOR = 3.0
#: A source's channel counts for a line where its gain is at least this fraction of its largest channel there.
CHANNEL_SHARE = 1e-3
#: Reference imbalances [kg m], [kg m^2] for the unit imbalance lines (the load is linear in them).
UNIT_IMBALANCE = 1e-6
#: Phase starts tried per free phase (a grid up to MAX_PHASE_GRID points, random beyond).
PHASE_STARTS = (0.0, 2 * np.pi / 3, 4 * np.pi / 3)
MAX_PHASE_GRID = 27
#: Of the phase starts, this many best (by the cost at the start) are optimised.
OPTIMISED_STARTS = 3


@dataclasses.dataclass
class Measurement:
    """The measured lines as arrays (records r, lines k, channels c): ``measured`` complex (NaN-free, 0
    where not ``valid``), ``sigma`` the amplitude's standard uncertainty (per real component) [N, N m],
    ``valid`` usable, ``seen`` valid and >= ABOVE_FLOOR over its floor, ``above`` amplitude / floor."""

    peaks: list
    channels: list
    measured: np.ndarray
    sigma: np.ndarray
    valid: np.ndarray
    seen: np.ndarray
    above: np.ndarray


@dataclasses.dataclass
class LineModel:
    """Sources j and their unit lines ``gains`` (r, j, k, c) complex per unit amplitude [N/m, N/(kg m),
    ...], phase signs ``sign`` (r, j, k) (+-1), ``free_phase`` (j,) bool; ``correction`` (r, k, c) complex
    factor on the prediction (the nonlinear model's line over the first order's, the refinement: a factor,
    not a difference, so that it turns with a line's phase where its sources' common phase is free);
    ``scale`` (j,) the amplitudes' units in the fit vector x (x = a / scale)."""

    data: Measurement
    gains: np.ndarray
    sign: np.ndarray
    free_phase: np.ndarray
    scale: np.ndarray
    channel_phases: bool = True
    correction: np.ndarray | None = None

    @property
    def n_sources(self) -> int:
        return self.gains.shape[1]

    def modelled(self) -> np.ndarray:
        """(k,) True where a source makes the line."""
        return np.abs(self.gains).max(axis=(0, 1, 3)) > 0

    def entries(self) -> np.ndarray:
        """(r, k, c) the fitted entries: valid measurements of modelled lines."""
        return self.data.valid & self.modelled()[None, :, None]

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(amplitudes (j,) in SI, phases (j,) [rad]) from the fit vector."""
        n = self.n_sources
        phases = np.zeros(n)
        phases[self.free_phase] = x[n:]
        return x[:n] * self.scale, phases

    def pack(self, amplitudes: np.ndarray, phases: np.ndarray) -> np.ndarray:
        return np.concatenate([amplitudes / self.scale, phases[self.free_phase]])

    def predict(self, amplitudes: np.ndarray, phases: np.ndarray, gains: np.ndarray | None = None) -> np.ndarray:
        """(r, k, c) complex model lines (with the refinement's correction), before the record phase."""
        g = self.gains if gains is None else gains
        coefficient = amplitudes[None, :, None] * np.exp(1j * self.sign * phases[None, :, None])
        out = np.einsum("rjk,rjkc->rkc", coefficient, g)
        return out if self.correction is None else out * self.correction

    def aligned(self, predicted: np.ndarray) -> np.ndarray:
        """``predicted`` turned by each (record, line)'s best common phase onto the measurement (identity
        without channel phases)."""
        if not self.channel_phases:
            return predicted
        w = np.where(self.entries(), 1.0 / self.data.sigma**2, 0.0)
        z = (w * np.conj(predicted) * self.data.measured).sum(axis=-1, keepdims=True)
        turn = np.where(np.abs(z) > 0, z / np.where(np.abs(z) > 0, np.abs(z), 1.0), 1.0)
        return predicted * turn

    def residuals_of(self, predicted: np.ndarray) -> np.ndarray:
        """The normalised residuals (1-D, real) of predicted lines (r, k, c) on the fitted entries."""
        use = self.entries()
        sigma = self.data.sigma[use]
        if self.channel_phases:
            d = (self.data.measured - self.aligned(predicted))[use] / sigma
            return np.concatenate([d.real, d.imag])
        return (np.abs(self.data.measured[use]) - np.abs(predicted[use])) / sigma

    def residuals(self, x: np.ndarray, gains: np.ndarray | None = None) -> np.ndarray:
        return self.residuals_of(self.predict(*self.unpack(x), gains=gains))

    def groups(self) -> int:
        """The number of (record, line) phases projected out (0 without channel phases)."""
        return int(self.entries().any(axis=-1).sum()) if self.channel_phases else 0

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Central-difference Jacobian of ``residuals`` in the fit vector (the record phases projected
        out at each point: the variable-projection Jacobian)."""
        step = np.where(np.arange(x.size) < self.n_sources, 1e-6 * np.maximum(np.abs(x), 1e-2), 1e-6)
        cols = []
        for i in range(x.size):
            up, down = x.copy(), x.copy()
            up[i] += step[i]
            down[i] -= step[i]
            cols.append((self.residuals(up) - self.residuals(down)) / (2 * step[i]))
        return np.stack(cols, axis=1)


@dataclasses.dataclass
class Fit:
    """A least-squares solution: fit vector ``x``, ``chi2`` (sum of squared normalised residuals),
    ``amplitudes`` (j,) SI, ``phases`` (j,) [rad] (wrapped to (-pi, pi])."""

    x: np.ndarray
    chi2: float
    amplitudes: np.ndarray
    phases: np.ndarray


def seen_sources(gains: np.ndarray, seen: np.ndarray) -> np.ndarray:
    """(j,) True where a source makes a line at a (record, channel) that stands above its floor, on a
    channel that carries at least CHANNEL_SHARE of its largest gain on that line."""
    mag = np.abs(gains)  # (r, j, k, c)
    largest = mag.max(axis=-1, keepdims=True)
    counts = (mag > 0) & (mag >= CHANNEL_SHARE * largest)
    return (counts & seen[:, None]).any(axis=(0, 2, 3))


def shared_phases(gains: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """(j,) True where a source's phase is an unknown: it shares a line (on a common channel) with
    another source; ``fixed`` (j,) sources whose phase is the reference (the static imbalance)."""
    on = np.abs(gains).max(axis=0) > 0  # (j, k, c)
    together = np.einsum("jkc,ikc->ji", on.astype(int), on.astype(int)) > 0
    np.fill_diagonal(together, False)
    return together.any(axis=1) & ~fixed


def initial_amplitudes(model: LineModel) -> np.ndarray:
    """Non-negative least squares of the magnitudes above the floor, |m| / sigma ~ sum_j |G| a_j / sigma
    (exact where one source makes the line; the triangle inequality's bound where several share it), SI."""
    d = model.data
    use = d.seen & model.modelled()[None, :, None]
    a = np.abs(model.gains).transpose(0, 2, 3, 1)[use] / d.sigma[use][:, None]  # (rows, j)
    b = np.abs(d.measured[use]) / d.sigma[use]
    if a.shape[0] == 0:
        return np.zeros(model.n_sources)
    scale = np.where(a.max(axis=0) > 0, a.max(axis=0), 1.0)
    solution, _ = scipy.optimize.nnls(a / scale, b, maxiter=50 * a.shape[1])
    return solution / scale


def typical_amplitudes(model: LineModel) -> np.ndarray:
    """(j,) each source's amplitude were it alone on its lines (median of |m| / |G| over the entries above
    the floor where it counts): the fit's units, never 0."""
    d = model.data
    mag = np.abs(model.gains)
    out = np.ones(model.n_sources)
    for j in range(model.n_sources):
        g = mag[:, j]
        use = d.seen & (g > 0) & (g >= CHANNEL_SHARE * g.max(axis=-1, keepdims=True))
        if use.any():
            out[j] = float(np.median(np.abs(d.measured[use]) / g[use]))
    return np.where(out > 0, out, 1.0)


def fit_lines(model: LineModel, start: Fit | None = None, *, seed: int = 0) -> Fit:
    """The bounded least-squares fit (amplitudes >= 0, phases free) of the model to the measured lines,
    from ``start`` or from the magnitudes' NNLS with phase starts on a grid (the few phases of shared
    lines: their cost is not convex), the best of OPTIMISED_STARTS optimised starts."""
    n = model.n_sources
    n_phase = int(model.free_phase.sum())
    if start is not None:
        starts = [start.x]
    else:
        x_amp = initial_amplitudes(model) / model.scale
        if n_phase == 0:
            grid = [np.zeros(0)]
        elif len(PHASE_STARTS) ** n_phase <= MAX_PHASE_GRID:
            grid = [np.array(g) for g in np.array(np.meshgrid(*[PHASE_STARTS] * n_phase)).reshape(n_phase, -1).T]
        else:
            rng = np.random.default_rng(seed)
            grid = [np.zeros(n_phase)] + [rng.uniform(-np.pi, np.pi, n_phase) for _ in range(MAX_PHASE_GRID - 1)]
        candidates = [np.concatenate([x_amp, g]) for g in grid]
        costs = [float(np.sum(model.residuals(x) ** 2)) for x in candidates]
        starts = [candidates[i] for i in np.argsort(costs)[:OPTIMISED_STARTS]]
    lower = np.concatenate([np.zeros(n), np.full(n_phase, -np.inf)])
    upper = np.full(n + n_phase, np.inf)
    best = None
    for x0 in starts:
        x0 = np.clip(x0, lower, upper)
        res = scipy.optimize.least_squares(
            model.residuals, x0, bounds=(lower, upper), method="trf", x_scale=1.0, ftol=1e-12, xtol=1e-12, gtol=1e-12
        )
        if best is None or res.cost < best.cost:
            best = res
    x = best.x.copy()
    x[n:] = np.angle(np.exp(1j * x[n:]))
    amplitudes, phases = model.unpack(x)
    return Fit(x=x, chi2=float(np.sum(model.residuals(x) ** 2)), amplitudes=amplitudes, phases=phases)
