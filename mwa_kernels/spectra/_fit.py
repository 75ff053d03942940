"""Line amplitudes and phases by a joint weighted least-squares fit at the known line frequencies.

Every catalogued line's frequency is known exactly from the kinematics (paper Eqs. 47-48; docs/model.md,
section "Line frequencies"; docs/model.md section 1), so instead of reading each amplitude off a windowed FFT,
where a line 1.9 Hz from a strong one is read inside the strong one's main lobe, all present lines of a
configuration are fitted together as cos/sin pairs at those frequencies, plus a constant, over the record.
The fit resolves lines down to about 1/T apart (T the record length), where a flat-top spectrum needs 4.6/T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.signal import get_window
from threadpoolctl import threadpool_limits

from .._errors import InputError
from ._spectrum import _time_step

WEIGHTS = ("hann", "boxcar")
_COINCIDENT_RTOL = 1e-9  # lattice points such as IF_1 and Omega-OF_1 agree to round-off, far below this
_NORMAL_MAX_COND = 1e4  # above it the normal equations' ~eps cond^2 error (2e-8) would grow: QR instead
_METHOD = (
    "joint weighted least squares of x(t) = c0 + sum_k a_k cos(2 pi f_k t) + b_k sin(2 pi f_k t) at "
    "the catalogue frequencies (t the absolute sample times), weight scipy.signal.get_window(window, N, "
    "fftbins=False); lines closer than separation / T fitted as one pair at their mean frequency"
)


def _positive(value, name: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or not (np.isfinite(value) and value > 0)
    ):
        raise InputError(f"{name} = {value!r} is out of range: must be a finite number > 0")
    return float(value)


def _lines(line_frequency, n_config: int | None, config_index=None):
    """line_frequency as a float (config, peak) array, the peak names and the coordinates to keep."""
    if not isinstance(line_frequency, xr.DataArray):
        raise InputError(
            f"line_frequency is a {type(line_frequency).__name__}: must be an xarray.DataArray (config, peak) in Hz"
        )
    dims = line_frequency.dims
    if "peak" not in dims or not set(dims) <= {"config", "peak"}:
        raise InputError(f"line_frequency dims = {dims}: must be ('config', 'peak') or ('peak',)")
    lf = line_frequency
    if "config" not in dims:  # one catalogue for every configuration
        lf = lf.expand_dims(config=1 if n_config is None else n_config)
    elif n_config is not None and lf.sizes["config"] != n_config:
        raise InputError(
            f"line_frequency config = {lf.sizes['config']} does not match the signal's config = "
            f"{n_config} (1 if it has no config dim): must be the same configurations"
        )
    if (
        config_index is not None
        and "config" in lf.indexes
        and not np.array_equal(np.asarray(lf.indexes["config"]), np.asarray(config_index))
    ):
        raise InputError("line_frequency and signal have different 'config' coordinate values: must be the same")
    try:
        hz = np.asarray(lf.transpose("config", "peak").values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"line_frequency dtype = {lf.dtype} is not numeric: must be frequencies in Hz") from None
    names = (
        np.asarray(lf.indexes["peak"]).astype(str)
        if "peak" in lf.indexes
        else np.array([f"peak_{p}" for p in range(hz.shape[1])])
    )
    coords = {k: v for k, v in lf.coords.items() if v.dims in (("peak",), ("config",))}
    return hz, names, coords


def _layout(hz: np.ndarray, present: np.ndarray, gap_hz: float):
    """Structure of one configuration's present lines: per line (catalogue order, -1 if absent) the index
    of its distinct frequency (ascending); per distinct frequency its group, the nearest other distinct one
    and the distance to it [Hz], and the catalogue's first line there; per group its frequency [Hz]."""
    idx = np.flatnonzero(present)
    if idx.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return np.full(hz.size, -1, dtype=np.int64), empty, empty, np.zeros(0), empty, np.zeros(0)
    order = idx[np.argsort(hz[idx], kind="stable")]
    f = hz[order]
    new = np.ones(f.size, dtype=bool)
    new[1:] = np.diff(f) > _COINCIDENT_RTOL * f[1:]
    did = np.cumsum(new) - 1
    u = np.bincount(did, weights=f) / np.bincount(did)
    # single linkage: a gap of at least separation / T between neighbours in frequency ends a group
    group = np.concatenate([[0], np.cumsum(np.diff(u) >= gap_hz)]).astype(np.int64)
    # plain mean of the distinct frequencies: it does not depend on the (unknown) amplitudes
    group_hz = np.bincount(group, weights=u) / np.bincount(group)
    left, right = np.r_[np.inf, np.diff(u)], np.r_[np.diff(u), np.inf]
    nearest = np.where(left <= right, np.arange(u.size) - 1, np.arange(u.size) + 1)
    distance = np.minimum(left, right)
    line_distinct = np.full(hz.size, -1, dtype=np.int64)
    line_distinct[order] = did
    first = np.minimum.reduceat(order, np.flatnonzero(new))  # the catalogue's first name at each frequency
    return line_distinct, group, nearest, distance, first, group_hz


def _fit_one(t, sqrt_w, x, group_hz):
    """Weighted least squares of x (N, M) on [1, cos, sin at group_hz]: coefficients (1 + 2G, M), the model
    (N, M), the variance inflation per column (1 + 2G) and the condition number of the scaled design."""
    n, k = t.size, 1 + 2 * group_hz.size
    design = np.empty((n, k))
    design[:, 0] = 1.0
    phase = (2.0 * np.pi * t)[:, None] * group_hz[None, :]
    np.cos(phase, out=design[:, 1::2])
    np.sin(phase, out=design[:, 2::2])
    a = design * sqrt_w[:, None]
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    a /= scale
    y = x * sqrt_w[:, None]
    # normal equations first (one Gram product, ~7x cheaper than a QR of the N x K design): their relative
    # error is ~eps cond^2, negligible below _NORMAL_MAX_COND; the channels are extra right-hand sides
    lam, v = np.linalg.eigh(a.T @ a)
    if k <= n and lam[0] > lam[-1] / _NORMAL_MAX_COND**2:
        coef = v @ ((v.T @ (a.T @ y)) / lam[:, None])
        # diag((A^T A)^-1) diag(A^T A), scale-invariant; A^T A has a unit diagonal here
        vif, cond = (v**2) @ (1.0 / lam), float(np.sqrt(lam[-1] / lam[0]))
    else:
        # ill-conditioned (lines near 0 Hz or Nyquist, or a small separation): one QR of [A | y] gives R and
        # Q^T y without forming Q, then lstsq's cut on R's singular values keeps the solution finite
        r = np.linalg.qr(np.hstack([a, y]), mode="r")
        m = min(n, k)
        u, sv, vt = np.linalg.svd(r[:m, :k], full_matrices=False)
        keep = sv > sv[0] * np.finfo(float).eps * max(n, k)
        inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
        coef = vt.T @ (inv[:, None] * (u.T @ r[:m, k:]))
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            vif = (vt.T**2) @ (1.0 / sv**2) if m == k else np.full(k, np.inf)
            cond = float(sv[0] / sv[-1]) if m == k else np.inf
    coef /= scale[:, None]
    return coef, design @ coef, vif, cond


def fit_lines(
    signal: xr.DataArray,
    line_frequency: xr.DataArray,
    *,
    dim: str = "time",
    window: str = "hann",
    separation: float = 1.0,
    return_residual: bool = False,
) -> xr.Dataset:
    """Amplitude and phase of every catalogue line, fitted jointly at its known frequency.

    signal: dims ``dim`` (uniform sample times in s, >= 16 samples), usually ``config``, and any others
    (e.g. channel, fitted together as right-hand sides of one design per configuration). line_frequency
    (config, peak) [Hz] (or (peak,): the same lines for every configuration); NaN, <= 0 or >= Nyquist
    means the line is absent there: not fitted, NaN values, line_fitted False.

    Per configuration x(t) ~ c0 + sum_k a_k cos(2 pi f_k t) + b_k sin(2 pi f_k t) with t the time
    coordinate itself (phases are absolute), weighted by get_window(window, N, fftbins=False) ("hann" or
    "boxcar"). Lines agreeing to 1e-9 relative are one column pair (``line_coincident_with`` names the
    others). Distinct lines closer than separation / T (T = N dt) are linked into groups; a group of more
    than one distinct frequency is one pair at their mean frequency, every member gets its amplitude,
    ``line_separable`` False and ``line_neighbour`` the nearest other distinct line of the group.
    ``line_window_needed`` = separation / distance to the nearest other distinct line [s] (NaN if none).

    Returns a Dataset over (config, peak, *others): line_amplitude (signal units; A in A cos(2 pi f t +
    phi)), line_phase phi = atan2(-b, a) [rad], line_frequency [Hz] (NaN where absent), line_fitted,
    line_separable, line_neighbour, line_coincident_with, line_window_needed [s], line_variance_inflation
    [1] (diag(G^-1) diag(G) of the normal matrix G, mean over cos and sin), fit_condition_number (config)
    [1] (of sqrt(W) X with unit columns), fit_residual_rms (config, *others) (weighted RMS of the
    residual) and, with return_residual, ``residual`` (signal minus the fitted model, the signal's dims).
    A configuration with a non-finite sample gets NaN / False / "" everywhere except line_frequency.

    Parameters
    ----------
    signal : xarray.DataArray
        the record (dims ``dim`` and usually ``config``, ``channel``).
    line_frequency : xarray.DataArray
        (config, peak) or (peak,) line frequencies [Hz]; NaN: absent.
    dim : str
        the time dimension (uniform, >= 16 samples).
    window : str
        the weight: 'hann' or 'boxcar'.
    separation : float
        lines closer than separation / T are fitted as one, > 0.
    return_residual : bool
        also return the residual signal.

    Returns
    -------
    xarray.Dataset
        amplitudes, phases and flags of the lines (above).

    Raises
    ------
    ValueError
        inputs of the wrong type, dims or values (named in the message).
    """
    dt, n = _check_fit_inputs(signal, dim, window, separation, return_residual)
    record = _Record.of(signal, line_frequency, dim, dt, n)
    fits = _LineFits.empty(record, return_residual)
    weight = get_window(window, n, fftbins=False)
    for c in range(record.n_config):
        fits.fit_configuration(c, record, weight, float(separation))
    return _fit_dataset(signal, record, fits, window, float(separation))


def _check_fit_inputs(signal, dim: str, window: str, separation, return_residual) -> tuple[float, int]:
    """fit_lines' arguments checked (its Raises): the signal's (time step [s], number of samples)."""
    if not isinstance(signal, xr.DataArray):
        raise InputError(f"signal is a {type(signal).__name__}: must be an xarray.DataArray")
    if window not in WEIGHTS:
        raise InputError(f"window = {window!r} is not supported: must be one of {list(WEIGHTS)}")
    _positive(separation, "separation")
    if not isinstance(return_residual, (bool, np.bool_)):
        raise InputError(f"return_residual = {return_residual!r} is not supported: must be True or False")
    dt, n = _time_step(signal, dim)
    if dim in ("config", "peak") or "peak" in signal.dims:
        raise InputError(
            f"signal dims = {list(signal.dims)} with dim = {dim!r}: 'config' cannot be the time dim "
            f"and 'peak' is the output's line dim, so neither may be used that way"
        )
    return dt, n


@dataclass
class _Record:
    """The signal as fit_lines reads it: ``x`` (config, time, other) with the dims other than config and
    time flattened, the sample times ``t`` [s], the lines ``hz`` (config, peak) [Hz] and which are
    ``present`` (finite, > 0, below Nyquist)."""

    sig: xr.DataArray  # the signal with a config dim
    dim: str
    x: np.ndarray
    t: np.ndarray
    dt: float
    n: int
    others: list[str]
    other_shape: tuple[int, ...]
    hz: np.ndarray
    present: np.ndarray
    names: np.ndarray
    line_coords: dict

    @classmethod
    def of(cls, signal: xr.DataArray, line_frequency, dim: str, dt: float, n: int) -> _Record:
        sig = signal if "config" in signal.dims else signal.expand_dims("config")
        hz, names, line_coords = _lines(line_frequency, sig.sizes["config"], sig.indexes.get("config"))
        others = [d for d in sig.dims if d not in ("config", dim)]
        arr = sig.transpose("config", dim, *others)
        x = arr.values
        if np.iscomplexobj(x) or not np.issubdtype(x.dtype, np.number):
            raise InputError(f"signal dtype = {x.dtype} is not supported: must be real")
        present = np.isfinite(hz) & (hz > 0) & (hz < 0.5 / dt)
        t = np.asarray(arr[dim].values, dtype=float)
        other_shape = tuple(arr.sizes[d] for d in others)
        return cls(sig, dim, x, t, dt, n, others, other_shape, hz, present, names, line_coords)

    @property
    def n_config(self) -> int:
        return self.hz.shape[0]

    @property
    def n_peak(self) -> int:
        return self.hz.shape[1]

    @property
    def n_other(self) -> int:
        return int(np.prod(self.other_shape, dtype=np.int64))

    @property
    def record_s(self) -> float:
        return self.n * self.dt


@dataclass
class _LineFits:
    """fit_lines' results, per configuration as they are fitted (NaN / False / "" until then)."""

    amp: np.ndarray
    phase: np.ndarray
    rms: np.ndarray
    fitted: np.ndarray
    separable: np.ndarray
    needed: np.ndarray
    vif: np.ndarray
    cond: np.ndarray
    neighbour: np.ndarray
    coincident: np.ndarray
    residual: np.ndarray | None

    @classmethod
    def empty(cls, record: _Record, return_residual: bool) -> _LineFits:
        n_config, n_peak, n_other = record.n_config, record.n_peak, record.n_other
        amp = np.full((n_config, n_peak, n_other), np.nan)
        return cls(
            amp=amp,
            phase=np.full_like(amp, np.nan),
            rms=np.full((n_config, n_other), np.nan),
            fitted=np.zeros((n_config, n_peak), bool),
            separable=np.zeros((n_config, n_peak), bool),
            needed=np.full((n_config, n_peak), np.nan),
            vif=np.full((n_config, n_peak), np.nan),
            cond=np.full(n_config, np.nan),
            neighbour=np.full((n_config, n_peak), "", dtype=object),
            coincident=np.full((n_config, n_peak), "", dtype=object),
            residual=np.full((n_config, record.n, n_other), np.nan) if return_residual else None,
        )

    def fit_configuration(self, c: int, record: _Record, weight: np.ndarray, separation: float) -> None:
        """Fit configuration ``c``'s lines and store them; one with a non-finite sample is left empty."""
        n, n_peak, names = record.n, record.n_peak, record.names
        xc = np.asarray(record.x[c], dtype=float).reshape(n, record.n_other)
        if not np.all(np.isfinite(xc)):
            return  # batch independence: this configuration alone is lost
        line_d, group, nearest, distance, first, group_hz = _layout(
            record.hz[c], record.present[c], separation / record.record_s
        )
        # one BLAS thread: a multithreaded product sums in an order that depends on the thread count, and a
        # configuration's result must not depend on the executor (in process, a Dask worker) or the batch
        with threadpool_limits(limits=1, user_api="blas"):
            coef, model, vif, cond = _fit_one(record.t, np.sqrt(weight), xc, group_hz)
        resid = xc - model
        self.rms[c] = np.sqrt(weight @ resid**2 / weight.sum())
        if self.residual is not None:
            self.residual[c] = resid
        self.cond[c] = cond
        lines = np.flatnonzero(line_d >= 0)
        g = group[line_d[lines]]
        a, b = coef[1 + 2 * g], coef[2 + 2 * g]
        self.amp[c, lines], self.phase[c, lines] = np.hypot(a, b), np.arctan2(-b, a)
        self.vif[c, lines] = 0.5 * (vif[1 + 2 * g] + vif[2 + 2 * g])
        self.fitted[c, lines] = True
        group_size = np.bincount(group)
        self.separable[c, lines] = group_size[g] == 1
        d = distance[line_d[lines]]
        self.needed[c, lines] = np.where(np.isfinite(d), separation / np.where(np.isfinite(d), d, 1.0), np.nan)
        members = np.bincount(line_d[lines])
        for p, dp, sep_p in zip(lines, line_d[lines], self.separable[c, lines]):
            if not sep_p:
                self.neighbour[c, p] = names[first[nearest[dp]]]
            if members[dp] > 1:
                self.coincident[c, p] = ",".join(names[(line_d == dp) & (np.arange(n_peak) != p)])


def _fit_dataset(signal: xr.DataArray, record: _Record, fits: _LineFits, window: str, separation: float) -> xr.Dataset:
    """fit_lines' Dataset (its Returns) of the ``fits`` of ``record``."""
    others, other_shape, n_config = record.others, record.other_shape, record.n_config
    dims = ("config", "peak", *others)
    full = (n_config, record.n_peak, *other_shape)
    # the signal's unit, or its pointer to per-channel units (units_by_channel, io/_cf.py)
    units = {k: v for k, v in signal.attrs.items() if k == "units" or k.startswith("units_by_")}
    cp = ("config", "peak")
    data = {
        "line_amplitude": (dims, fits.amp.reshape(full), {**units, "long_name": "fitted single-sided peak amplitude"}),
        "line_phase": (
            dims,
            fits.phase.reshape(full),
            {"units": "rad", "long_name": "phase phi of A cos(2 pi f t + phi), t the time coordinate"},
        ),
        "line_frequency": (
            cp,
            np.where(record.present, record.hz, np.nan),
            {"units": "Hz", "long_name": "line frequency fitted"},
        ),
        "line_fitted": (cp, fits.fitted, {"units": "1", "long_name": "line present and its configuration finite"}),
        "line_separable": (cp, fits.separable, {"units": "1", "long_name": "no other line within separation / T"}),
        "line_neighbour": (
            cp,
            fits.neighbour.astype(str),
            {"long_name": "nearest other line of its inseparable group"},
        ),
        "line_coincident_with": (
            cp,
            fits.coincident.astype(str),
            {"long_name": "lines at the same frequency, comma-separated"},
        ),
        "line_window_needed": (
            cp,
            fits.needed,
            {"units": "s", "long_name": "record length separating the nearest other line"},
        ),
        "line_variance_inflation": (cp, fits.vif, {"units": "1", "long_name": "variance inflation of its pair"}),
        "fit_condition_number": (
            ("config",),
            fits.cond,
            {"units": "1", "long_name": "condition number of the weighted design"},
        ),
        "fit_residual_rms": (
            ("config", *others),
            fits.rms.reshape(n_config, *other_shape),
            {**units, "long_name": "weighted RMS of the fit residual"},
        ),
    }
    sig, dim = record.sig, record.dim
    coords = {k: v for k, v in sig.coords.items() if dim not in v.dims}
    coords.update({k: v for k, v in record.line_coords.items() if k not in coords})
    if "peak" not in coords:
        coords["peak"] = ("peak", record.names)
    if fits.residual is not None:
        res = xr.DataArray(
            fits.residual.reshape(n_config, record.n, *other_shape),
            dims=("config", dim, *others),
            coords={k: v for k, v in sig.coords.items()},
            attrs={**units, "long_name": "signal minus the fitted lines and constant"},
        )
        res = res.transpose(*sig.dims)
        data["residual"] = res if "config" in signal.dims else res.isel(config=0, drop=True)
    name = signal.attrs.get("long_name", signal.name if signal.name is not None else "the signal")
    attrs = {
        "window": window,
        "separation": separation,
        "record_length_s": record.record_s,
        "long_name": f"catalogue lines fitted to {name}",
        "method": _METHOD,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def separating_window(line_frequency: xr.DataArray, *, separation: float = 1.0, min_hz: float = 0.0) -> xr.DataArray:
    """Per configuration, the record length [s] = separation / (smallest distance between two distinct present
    lines) that fit_lines needs to fit every line on its own: use a record at least this long (round N up).
    Lines agreeing to 1e-9 relative are one line; pairs closer than min_hz [Hz] are ignored, like coincident
    ones (no practical record separates them; fit_lines then fits them as one inseparable group). Present
    means finite and > 0 Hz. NaN where fewer than two such lines are present (any record will do).

    Parameters
    ----------
    line_frequency : xarray.DataArray
        (config, peak) or (peak,) line frequencies [Hz].
    separation : float
        as in fit_lines.
    min_hz : float
        pairs closer than this [Hz] are ignored.

    Returns
    -------
    xarray.DataArray
        (config,) the record length [s] that separates every pair of lines.

    Raises
    ------
    ValueError
        a separation <= 0 or a negative min_hz.
    """
    separation = _positive(separation, "separation")
    if (
        isinstance(min_hz, bool)
        or not isinstance(min_hz, (int, float, np.integer, np.floating))
        or not (np.isfinite(min_hz) and min_hz >= 0)
    ):
        raise InputError(f"min_hz = {min_hz!r} is out of range: must be a finite number >= 0 Hz")
    hz, _, coords = _lines(line_frequency, None)
    out = np.full(hz.shape[0], np.nan)
    for c, row in enumerate(hz):
        f = row[np.isfinite(row) & (row > 0)]
        d = np.abs(f[:, None] - f[None, :])
        apart = (d > _COINCIDENT_RTOL * np.maximum(f[:, None], f[None, :])) & (d >= min_hz)
        if apart.any():
            out[c] = separation / d[apart].min()
    return xr.DataArray(
        out,
        dims="config",
        coords={k: v for k, v in coords.items() if v.dims == ("config",)},
        attrs={
            "units": "s",
            "long_name": "record length separating every pair of lines",
            "separation": separation,
            "min_hz": float(min_hz),
        },
    )
