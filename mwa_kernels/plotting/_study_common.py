"""Shared helpers of the study figures (plotting/_study.py, _study_maps.py, _campbell.py):
labels, units, names in words, checks, log ranges, new figures and label placement. matplotlib is
imported only when a figure is drawn, and the library never chooses a backend: a figure it owns is a
``matplotlib.figure.Figure`` with its own Agg canvas, not a pyplot figure."""

from __future__ import annotations

import numpy as np

from .._errors import InputError
from .._status import Status

#: The channel a figure shows unless told (``mwa plot --channel``, every plotting function's ``channel``): the
#: lateral force the wheel puts on its base, the interface load a user of the wheel designs for (the paper's
#: figures show the bearing load on the flywheel, bearing_Fy).
DEFAULT_CHANNEL = "interface_Fy"

_SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_DPI = 120
_TINY = 1e-300  # below any physical amplitude: only guards the logarithm against zeros


# ----------------------------------------------------------------------------- helpers


def _new_figure(figsize, nrows=1, ncols=1, **subplots_kw):
    """(figure, axes) of a new Figure with an Agg canvas of its own and constrained layout: neither
    pyplot nor a backend choice, so a caller's pyplot state and backend are left alone."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)  # attaches itself: savefig and the renderer need no pyplot
    return fig, fig.subplots(nrows, ncols, **subplots_kw)


def _axes_or_new(ax, figsize, n=1, name="ax", **subplots_kw):
    """(figure, axes): the given ``ax`` (one Axes, or a sequence of ``n``) and its figure, or a new
    figure (_new_figure) with ``n`` axes in a column."""
    if ax is None:
        return _new_figure(figsize, n, 1, **subplots_kw)
    axes = [ax] if n == 1 and hasattr(ax, "plot") else list(ax) if np.iterable(ax) else [ax]
    if len(axes) != n or not all(hasattr(a, "plot") and hasattr(a, "figure") for a in axes):
        raise InputError(
            f"{name} = {ax!r} is not valid: must be {'one matplotlib Axes' if n == 1 else f'{n} matplotlib Axes'}"
        )
    return axes[0].figure, (axes[0] if n == 1 else axes)


def _renderer(fig):
    """The renderer that measures text in ``fig`` (its canvas's, or a temporary one)."""
    get = getattr(fig.canvas, "get_renderer", None)
    return get() if get is not None else fig._get_renderer()


def _layout(fig):
    """Runs the layout (constrained layout moves the axes at draw time) so that the artists' window
    extents are final; returns the renderer."""
    fig.draw_without_rendering()
    return _renderer(fig)


def _finish(fig, path):
    if path is not None:
        from ._figure import save_figure  # atomic, as every file the package writes

        save_figure(fig, path, dpi=_DPI)
    return fig


def peak_label(name: str) -> str:
    """Display form of a catalogue name: ``Omega`` -> ``Ω``, ``IF_2`` -> ``IF₂``, ``Omega+IF_2`` -> ``Ω+IF₂``."""
    out = str(name).replace("Omega", "Ω")
    parts = out.split("_")
    return parts[0] + "".join(p.translate(_SUBSCRIPTS) if p.isdigit() else "_" + p for p in parts[1:])


# channel names in words: the quantity (by the name's last part) and where it acts (by its first part)
_QUANTITIES = {
    "Fx": "lateral force X",
    "Fy": "lateral force Y",
    "Fz": "axial force Z",
    "Mx": "moment about X",
    "My": "moment about Y",
    "Mz": "moment about Z",
}
_WHERE = {"bearing": "of the bearings on the flywheel", "interface": "on the base"}
# inputs in words where the dataset's long_name is missing or a parameter path (wheel.static_eccentricity)
_INPUT_WORDS = {
    "speed_rpm": "wheel speed",
    "static_eccentricity": "static mass eccentricity",
    "static_imbalance": "static imbalance",
    "dynamic_imbalance": "dynamic imbalance",
    "preload": "axial preload",
    "gravity": "gravity",
    "formulation": "formulation",
    "inner_amplitude": "inner waviness amplitude",
    "inner_order": "inner waviness order",
    "outer_amplitude": "outer waviness amplitude",
    "outer_order": "outer waviness order",
    "interface_reference_z": "interface-moment reference height",
}


def channel_quantity(channel: str) -> str:
    """The quantity a channel measures in words: ``interface_Fy`` -> ``lateral force Y`` (the name itself
    when it is not a known load channel)."""
    head, _, tail = str(channel).partition("_")
    return _QUANTITIES.get(tail, str(channel)) if head in _WHERE else str(channel)


def channel_words(channel: str) -> str:
    """A channel in words with its name: ``interface_Fy`` -> ``lateral force Y on the base (interface_Fy)``."""
    head, _, tail = str(channel).partition("_")
    if head not in _WHERE or tail not in _QUANTITIES:
        return str(channel)
    return f"{_QUANTITIES[tail]} {_WHERE[head]} ({channel})"


def _words(name, long_name=None) -> str:
    """An input or coordinate in words: its long_name when that is a phrase, else the known words of
    the name (or of a path's last part), else the name with spaces."""
    long_name = str(long_name) if long_name else ""
    if long_name and not long_name.replace("_", "").replace(".", "").isalnum():
        return long_name  # a phrase (it has spaces or symbols), not a bare name or parameter path
    key = (long_name or str(name)).rsplit(".", 1)[-1]
    return _INPUT_WORDS.get(key, _INPUT_WORDS.get(str(name), key.replace("_", " ")))


def _input_label(ds, name, unit=None) -> str:
    """Axis label of input ``name``: its words and units (``unit``, else its own), e.g. ``wheel speed [rpm]``."""
    u = unit if unit is not None else _units(ds[name])
    words = _words(name, ds[name].attrs.get("long_name"))
    return f"{words} [{u}]" if u else words


def _amplitude_label(ds, channel) -> str:
    """Axis label of a line or spectrum amplitude of ``channel``: the quantity, single-sided peak, unit."""
    unit = _channel_unit(ds, channel)
    return f"{channel_quantity(channel)}: single-sided peak amplitude" + (f" [{unit}]" if unit else "")


def _fmt(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.3g}"
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return str(int(value))
    return str(value)


def _units(obj) -> str:
    u = obj.attrs.get("units", "") if hasattr(obj, "attrs") else ""
    return "" if u in (None, "1", "-") else str(u)


def _axis_label(obj, name=None, unit=None) -> str:
    """``words [unit]`` of a coordinate or array: its long_name (or its name in words) and ``unit`` (default
    its own)."""
    long_name = obj.attrs.get("long_name")
    name = _words(name or obj.name, long_name) if (long_name is None or "." in str(long_name)) else long_name
    u = _units(obj) if unit is None else unit
    return f"{name} [{u}]" if u else str(name)


# the units a figure writes a quantity in, by its SI unit: (factor, unit) from the largest, each used when
# the largest magnitude shown is at least 0.1 of it ("0.1 um", not "1e-07 m"; "5 g mm", not "5e-06 kg m")
_DISPLAY_UNITS = {
    "m": ((1.0, "m"), (1e3, "mm"), (1e6, "um"), (1e9, "nm")),
    "kg m": ((1.0, "kg m"), (1e6, "g mm")),
    "kg m^2": ((1.0, "kg m^2"), (1e7, "g cm^2")),
    "kg m2": ((1.0, "kg m2"), (1e7, "g cm^2")),
}


def _display_unit(unit: str, values) -> tuple[float, str]:
    """(factor, unit) to show ``values`` of SI ``unit`` in: the largest unit of _DISPLAY_UNITS in which the
    largest finite magnitude is at least 0.1 (the SI unit itself for units not listed)."""
    choices = _DISPLAY_UNITS.get(str(unit))
    if not choices:
        return 1.0, str(unit)
    v = np.abs(np.asarray(values, float).ravel())
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return choices[0]
    top = float(v.max())
    return next(((f, u) for f, u in choices if top * f >= 0.1 * (1 - 1e-9)), choices[-1])  # 1e-7 * 1e6 < 0.1


def _number(value) -> str:
    """A number as a reader writes it: an integer as one ("5000", not "5e+03"), else 3 significant digits."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return str(value)
    x = float(value)
    if np.isfinite(x) and x == round(x) and abs(x) < 1e6:
        return str(int(round(x)))
    return f"{x:.3g}"


def _quantity_text(value, unit: str) -> str:
    """``value`` [``unit``] in words for a title or legend: a readable number in a readable unit
    (1e-07 m -> "0.1 um")."""
    if not unit or isinstance(value, (str, bool, np.str_, np.bool_)):
        return _number(value) + (f" {unit}" if unit else "")
    factor, shown = _display_unit(unit, [value])
    return f"{_number(float(value) * factor)} {shown}"


def _value_text(ds, name, value) -> str:
    """An input's value in words: ``inner waviness amplitude 0.1 um``, ``5000 rpm``."""
    u = _units(ds[name])
    if name == "speed_rpm":
        return _quantity_text(value, u or "rpm")
    return f"{_words(name, ds[name].attrs.get('long_name'))} {_quantity_text(value, u)}"


def _require(ds, names):
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise InputError(f"the dataset lacks {missing}: is it a study result (spectrum and peak catalogue)?")


def _check_channel(ds, channel):
    if "channel" not in ds.coords:
        raise InputError("the dataset has no 'channel' coordinate")
    valid = [str(c) for c in ds.channel.values]
    if channel not in valid:
        raise InputError(f"unknown channel {channel!r}; valid channels: {valid}")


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
        raise InputError(f"unknown input {name!r}; valid inputs (1-D coordinates along config): {valid}")
    if numeric and not np.issubdtype(ds[name].dtype, np.number):
        raise InputError(f"input {name!r} is not numeric (dtype {ds[name].dtype}); it cannot be an axis")


def _check_peaks(ds, names, default):
    """Names to show: the given ones (all must exist) or those of ``default`` that the dataset has."""
    valid = [str(p) for p in ds.peak.values]
    if names is None:
        return [n for n in default if n in valid]
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise InputError(f"unknown peak(s) {unknown}; valid peaks: {valid}")
    return names


def _ok(ds) -> np.ndarray:
    """Configurations with status 0 and a finite spectrum."""
    ok = np.ones(ds.sizes["config"], bool)
    if "status" in ds.variables:
        ok &= np.asarray(ds["status"].values) == Status.CONVERGED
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
    low = max(float(v.min()), high * 10.0**-decades)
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


def _edge_label(ax, text, xy, xytext, *, top: bool, color=None, line_color="0.5", gid="line-label"):
    """A 7-pt label of a curve where it leaves the axes, ``xy`` -> ``xytext`` in axes fractions, tied to
    it by a thin leader: above the axes rotated (``top``), else at its right, the leader from the text's
    middle (clear of its neighbours). Returns the Annotation."""
    return ax.annotate(
        text,
        xy=xy,
        xycoords="axes fraction",
        xytext=xytext,
        textcoords="axes fraction",
        rotation=90 if top else 0,
        ha="center" if top else "left",
        va="bottom" if top else "center",
        fontsize=7,
        color=color,
        annotation_clip=False,
        gid=gid,
        arrowprops=dict(
            arrowstyle="-", lw=0.5, color=line_color, shrinkA=2, shrinkB=0, relpos=(0.5, 0.0) if top else (0.0, 0.5)
        ),
    )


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


# ----------------------------------------------------------------------------- label collisions


def _boxes_meet(a, b, pad=1.0) -> bool:
    return a.x0 < b.x1 + pad and b.x0 < a.x1 + pad and a.y0 < b.y1 + pad and b.y0 < a.y1 + pad


def _label_boxes(t, renderer):
    """(text box, [leader line as sampled display points]) of a label: the line apart and as points, as
    a box around a slanted line (or around text and line together) would claim space it leaves free."""
    from matplotlib.text import Annotation, Text

    if isinstance(t, Annotation):
        t.update_positions(renderer)
    arrow = getattr(t, "arrow_patch", None)
    box = Text.get_window_extent(t, renderer)
    if arrow is None:
        return box, []
    coords = {"data": t.axes.transData, "axes fraction": t.axes.transAxes} if t.axes is not None else {}
    trans = coords.get(t.xycoords) if isinstance(t.xycoords, str) else None
    if trans is not None:  # a straight leader: from its point on the text to the annotated point
        rx, ry = t.arrowprops.get("relpos", (0.5, 0.5))
        vertices = np.array([[box.x0 + rx * box.width, box.y0 + ry * box.height], trans.transform(t.xy)])
    else:  # the arrow's own path (slower: matplotlib clips it against the text box)
        arrow.get_window_extent(renderer)
        vertices = arrow.get_transform().transform_path(arrow.get_path()).vertices
    steps = np.linspace(0.0, 1.0, 24)[:, None]
    points = np.concatenate([v0 + steps * (v1 - v0) for v0, v1 in zip(vertices[:-1], vertices[1:])] or [vertices])
    return box, [points]


def _points_in(points, box, pad=1.0) -> bool:
    return bool(
        (
            (points[:, 0] > box.x0 - pad)
            & (points[:, 0] < box.x1 + pad)
            & (points[:, 1] > box.y0 - pad)
            & (points[:, 1] < box.y1 + pad)
        ).any()
    )


def _label_meets(label, taken) -> bool:
    """Whether a label (text box, leader lines) meets any of ``taken``: a text meets a text or a
    leader line; two leader lines may touch (near their points, when two lines are that close)."""
    text, leaders = label
    return any(
        _boxes_meet(text, t) or any(_points_in(l, text) for l in ls) or any(_points_in(l, t) for l in leaders)
        for t, ls in taken
    )


def _drop_colliding(texts, priority, renderer, obstacles=()):
    """Removes from the figure, of every two of ``texts`` whose drawn boxes meet (or that meet an
    obstacle box), the one of lower ``priority``; returns the indices removed (strongest kept first)."""
    taken, removed = [(o, []) for o in obstacles], []
    for i in sorted(range(len(texts)), key=lambda k: -priority[k]):
        label = _label_boxes(texts[i], renderer)
        if _label_meets(label, taken):
            texts[i].remove()
            removed.append(i)
        else:
            taken.append(label)
    return removed


def _place_above(ax, items, *, gid, fontsize=7, offsets=(3, 13, 23, 33, 43), obstacles=()):
    """Labels above points, strongest first: ``items`` are (x, y, text, priority, colour) in data
    coordinates; each goes at the first offset [pt] above its point where it (and its leader line)
    meets no label placed before, no ``obstacles`` box and stays inside the axes. Returns (the Text
    artists drawn, in the order of ``items`` with None for a label that found no room, renderer)."""
    renderer = _layout(ax.figure)
    frame = ax.get_window_extent(renderer)
    taken = [(o, []) for o in obstacles]
    out = [None] * len(items)
    for i in sorted(range(len(items)), key=lambda k: -items[k][3]):
        x, y, text, _, colour = items[i]
        for k, off in enumerate(offsets):
            arrow = dict(arrowstyle="-", lw=0.4, color="0.55", shrinkA=0, shrinkB=1) if k else None
            t = ax.annotate(
                text,
                xy=(x, y),
                xytext=(0, off),
                textcoords="offset points",
                ha="center",
                va="bottom",
                fontsize=fontsize,
                color=colour,
                gid=gid,
                arrowprops=arrow,
                annotation_clip=False,
            )
            t.set_in_layout(False)  # placed after the layout: must not move the axes
            label = _label_boxes(t, renderer)
            box = label[0]
            inside = box.x0 >= frame.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1
            if inside and not _label_meets(label, taken):
                taken.append(label)
                out[i] = t
                break
            t.remove()
    return out, renderer


def _note_below(ax, names, lead, width=120):
    """A wrapped note under the axes listing ``names`` after ``lead`` (e.g. lines identified but not
    labelled); returns the Text (None if no names)."""
    if not names:
        return None
    import textwrap

    body = textwrap.fill(f"{lead}: " + ", ".join(names), width=width)
    # under the x label (whatever the tick labels' height): x in axes fraction, y from the label's box
    return ax.annotate(
        body,
        xy=(0.0, 0.0),
        xycoords=("axes fraction", ax.xaxis.label),
        xytext=(0, -3),
        textcoords="offset points",
        ha="left",
        va="top",
        fontsize=7,
        color="0.25",
        gid="unlabelled-lines",
    )
