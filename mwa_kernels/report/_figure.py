"""Figures in a report: a matplotlib Figure that plotting (or a result's own ``plot``) drew, rendered to PNG
in memory and embedded in the page as a data URI, with its alt text. No backend is chosen and pyplot is
never imported: the figures are ``matplotlib.figure.Figure`` objects, rendered by their savefig. A
figure that cannot be drawn for this result (the plotting function's InputError: a channel it lacks,
every configuration failed) becomes a note saying why, not a failed report."""

from __future__ import annotations

import base64
import io
from collections.abc import Callable

from .._errors import InputError
from ._html import escape, paragraph

#: The resolution of the embedded figures [dots per inch]: readable on screen, small enough that a report
#: of a dozen figures stays a few megabytes.
DPI = 90


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """``fig`` (a matplotlib Figure, or an Axes or SubFigure: their figure) rendered as PNG.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        the figure.
    dpi : int
        its resolution [dots per inch].

    Returns
    -------
    bytes
        the PNG file's bytes.
    """
    from matplotlib.figure import Figure

    while not isinstance(fig, Figure):
        fig = fig.figure  # an Axes or a SubFigure: the figure that holds it
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def embed(fig, alt: str, caption: str | None = None, dpi: int = DPI) -> str:
    """A ``<figure>`` holding ``fig`` as an embedded PNG (``<img src="data:image/png;base64,...">``) with
    the alt text ``alt`` and, if given, a caption.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        the figure (or an Axes of it).
    alt : str
        what the figure shows, for a reader who cannot see it.
    caption : str, optional
        the caption under it.
    dpi : int
        its resolution [dots per inch].

    Returns
    -------
    str
        the figure's HTML.
    """
    data = base64.b64encode(png_bytes(fig, dpi)).decode("ascii")
    text = f"<figcaption>{escape(caption)}</figcaption>" if caption else ""
    return f'<figure><img src="data:image/png;base64,{data}" alt="{escape(alt)}">{text}</figure>'


def figure_or_note(draw: Callable[[], object], alt: str, caption: str | None = None) -> str:
    """``embed(draw(), alt, caption)``; where the figure cannot be drawn for this result (``draw`` raises
    the package's InputError), a note saying which figure is missing and why.

    Parameters
    ----------
    draw : callable
        draws the figure and returns it (or an Axes of it).
    alt : str
        what the figure shows.
    caption : str, optional
        the caption under it.

    Returns
    -------
    str
        the figure's HTML, or the note's.
    """
    try:
        fig = draw()
    except InputError as exc:
        return paragraph(f"Not drawn ({alt}): {exc}", note=True)
    return embed(fig, alt, caption)
