"""Shared helpers of the study figures (plotting/_study.py, _study_maps.py): labels, units, checks,
log ranges and label placement. matplotlib is imported only when a figure is drawn."""

from __future__ import annotations

import numpy as np

# the peaks the paper's before/after figures compare (Figs. 20-23)
EFFECT_PEAKS = ("Omega", "2Omega", "IF_1", "IF_2", "IF_3", "IF_4", "OF_3", "OF_8", "Omega+IF_2")

_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_DPI = 120
_TINY = 1e-300  # below any physical amplitude: only guards the logarithm against zeros


# ----------------------------------------------------------------------------- helpers

def _pyplot(path):
    import matplotlib

    if path is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=_DPI)
    return fig


def peak_label(name: str) -> str:
    """Display form of a catalogue name: ``Omega`` -> ``Ω``, ``IF_2`` -> ``IF₂``, ``Omega+IF_2`` -> ``Ω+IF₂``."""
    out = str(name).replace("Omega", "Ω")
    parts = out.split("_")
    return parts[0] + "".join(p.translate(_SUBSCRIPTS) if p.isdigit() else "_" + p for p in parts[1:])


def _fmt(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.3g}"
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return str(int(value))
    return str(value)


def _units(obj) -> str:
    u = obj.attrs.get("units", "") if hasattr(obj, "attrs") else ""
    return "" if u in (None, "1", "-") else str(u)


def _axis_label(obj, name=None) -> str:
    name = obj.attrs.get("long_name") or name or obj.name
    u = _units(obj)
    return f"{name} [{u}]" if u else str(name)


def _value_text(ds, name, value) -> str:
    u = _units(ds[name])
    return f"{name} = {_fmt(value)}" + (f" {u}" if u else "")


def _require(ds, names):
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise ValueError(f"the dataset lacks {missing}: is it a study result (spectrum and peak catalogue)?")


def _check_channel(ds, channel):
    if "channel" not in ds.coords:
        raise ValueError("the dataset has no 'channel' coordinate")
    valid = [str(c) for c in ds.channel.values]
    if channel not in valid:
        raise ValueError(f"unknown channel {channel!r}; valid channels: {valid}")


def _channel_unit(ds, channel) -> str:
    for name in ("channel_unit", "channel_units"):
        if name in ds.variables and ds[name].dims == ("channel",):
            return str(ds[name].sel(channel=channel).values)
    return _units(ds["spectrum"])


def _inputs(ds):
    """The 1-D coordinates along config other than config itself (the configuration's inputs)."""
    return [str(n) for n, c in ds.coords.items() if c.dims == ("config",) and n != "config"]


def _check_input(ds, name, numeric=False):
    valid = _inputs(ds)
    if name not in valid:
        raise ValueError(f"unknown input {name!r}; valid inputs (1-D coordinates along config): {valid}")
    if numeric and not np.issubdtype(ds[name].dtype, np.number):
        raise ValueError(f"input {name!r} is not numeric (dtype {ds[name].dtype}); it cannot be an axis")


def _check_peaks(ds, names, default):
    """Names to show: the given ones (all must exist) or those of ``default`` that the dataset has."""
    valid = [str(p) for p in ds.peak.values]
    if names is None:
        return [n for n in default if n in valid]
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"unknown peak(s) {unknown}; valid peaks: {valid}")
    return names


def _ok(ds) -> np.ndarray:
    """Configurations with status 0 and a finite spectrum."""
    ok = np.ones(ds.sizes["config"], bool)
    if "status" in ds.variables:
        ok &= np.asarray(ds["status"].values) == 0
    if "spectrum" in ds.variables:
        spec = np.asarray(ds["spectrum"].values)
        ok &= np.isfinite(spec.reshape(spec.shape[0], -1)).any(axis=1)
    return ok


def _skipped_text(n_skipped: int) -> str:
    return f"{n_skipped} failed config{'s' if n_skipped != 1 else ''} skipped" if n_skipped else ""


def _log_range(values, decades=8.0):
    """(low, high) of the positive finite values for a log axis, low at most ``decades`` under high."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return 1e-12, 1.0
    high = float(v.max())
    low = max(float(v.min()), high * 10.0 ** -decades)
    if low >= high:
        low = high / 10.0
    return low, high


def _edges(centres):
    c = np.asarray(centres, float)
    if c.size == 1:
        half = 0.5 * abs(c[0]) if c[0] != 0 else 0.5
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _pool_max(freq, z, n_max=3000):
    """Thin the frequency axis to at most ``n_max`` columns keeping each group's maximum (no line lost)."""
    n = freq.size
    if n <= n_max:
        return freq, z
    k = int(np.ceil(n / n_max))
    m = n // k
    f = freq[: m * k].reshape(m, k).mean(axis=1)
    zz = z[:, : m * k].reshape(z.shape[0], m, k)
    with np.errstate(invalid="ignore"):
        zz = np.where(np.isfinite(zz), zz, -np.inf).max(axis=2)
    zz[~np.isfinite(zz)] = np.nan
    return f, zz


def _spread(pos, min_gap, low=-np.inf, high=np.inf):
    """Positions nudged apart so neighbours are at least ``min_gap`` apart, kept within [low, high]."""
    pos = np.asarray(pos, float)
    order = np.argsort(pos)
    p = pos[order].copy()
    for i in range(1, p.size):
        p[i] = max(p[i], p[i - 1] + min_gap)
    if p.size and p[-1] > high:
        p[-1] = high
        for i in range(p.size - 2, -1, -1):
            p[i] = min(p[i], p[i + 1] - min_gap)
    p = np.maximum(p, low)
    out = np.empty_like(p)
    out[order] = p
    return out


def _stagger(xfrac, widths, n_levels=3, pad=0.004):
    """A level (0, 1, ...) per label so labels on one level do not overlap horizontally (axes fractions)."""
    levels = np.zeros(len(xfrac), int)
    right = np.full(n_levels, -np.inf)
    for i in np.argsort(xfrac):
        left_edge = xfrac[i] - widths[i] / 2
        free = np.nonzero(right + pad <= left_edge)[0]
        level = int(free[0]) if free.size else int(np.argmin(right))
        levels[i] = level
        right[level] = xfrac[i] + widths[i] / 2
    return levels


def _text_width_frac(ax, text, fontsize):
    """Approximate width of ``text`` as a fraction of the axes' width."""
    fig = ax.figure
    width_pt = fig.get_figwidth() * 72.0 * ax.get_position().width
    return 0.6 * fontsize * len(text) / max(width_pt, 1.0)


def _varied_inputs(ds):
    """Inputs (other than speed) that take more than one value across the dataset."""
    out = []
    for name in _inputs(ds):
        if name == "speed_rpm":
            continue
        values = ds[name].values
        try:
            n_unique = np.unique(values).size
        except TypeError:
            n_unique = len({str(v) for v in values})
        if n_unique > 1:
            out.append(name)
    return out


def _config_title(ds, c) -> str:
    one = ds.isel(config=c)
    parts = []
    if "speed_rpm" in ds.coords:
        parts.append(f"{float(one.speed_rpm):.0f} rpm")
    parts += [_value_text(ds, name, one[name].values.item()) for name in _varied_inputs(ds)]
    return ", ".join(parts)
