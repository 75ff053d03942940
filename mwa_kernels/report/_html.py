"""The HTML document of a report: escaping, sections, tables whose numbers say where they come from, and
the page itself (one file: its style inline, no script, no external resource, every element closed so
that a strict parser reads it).

A table cell that shows a number carries it twice: as text, formatted for the reader (``%.6g``, the unit
in the column's header), and as ``data-value`` at full precision (``repr``; a list of numbers, an
attribute's, as ``data-values``, a JSON list of them), with ``data-ref``, a JSON object naming where the
number is read from (``ref``): the report's tests compare every number shown with the dataset it came
from."""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field

import numpy as np

#: How a number is shown in a table (the full value is in the cell's ``data-value``).
NUMBER_FORMAT = ".6g"
#: A text cell this short (in characters) is not wrapped.
SHORT_TEXT = 24

_STYLE = """
body { font-family: sans-serif; margin: 0 auto; max-width: 1180px; padding: 0 24px 48px; color: #1d1d1f;
  line-height: 1.4; }
h1 { font-size: 1.7em; margin: 24px 0 4px; }
h2 { font-size: 1.3em; margin: 32px 0 8px; border-bottom: 1px solid #ccc; padding-bottom: 4px; }
h3 { font-size: 1.05em; margin: 20px 0 6px; }
p.lead { color: #444; margin-top: 0; }
p.note { color: #555; font-style: italic; }
nav ol { columns: 2; margin: 8px 0; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 0.86em; }
caption { text-align: left; font-weight: bold; padding: 4px 0; }
th, td { border: 1px solid #d0d0d0; padding: 3px 7px; vertical-align: top; }
th { background: #f0f0f3; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.text { max-width: 640px; overflow-wrap: break-word; }
td.short { white-space: nowrap; }
pre { background: #f6f6f8; border: 1px solid #ddd; padding: 8px 10px; overflow-x: auto; font-size: 0.82em; }
figure { margin: 12px 0 20px; }
figure img { max-width: 100%; height: auto; border: 1px solid #e0e0e0; }
figcaption { color: #444; font-size: 0.9em; margin-top: 4px; }
""".strip()


def escape(text) -> str:
    """``text`` as HTML text or attribute value (&, <, >, quotes escaped).

    Parameters
    ----------
    text : object
        anything; its ``str``.

    Returns
    -------
    str
        the escaped text.
    """
    return html.escape(str(text), quote=True)


def ref(source: str, **where) -> dict:
    """Where a number of a table is read from, for its cell's ``data-ref``: ``source`` names the object
    ("dataset": the result itself; the derived tables name theirs, e.g. "disturbance_table"), ``where``
    its place in it (``attr``; ``var`` with ``index``, the positions along its dims, or ``stat``, "min" or
    "max" over its finite values; ``row`` and ``column`` of a table).

    Parameters
    ----------
    source : str
        the object the number is read from.
    **where
        its place in that object (JSON-serialisable values).

    Returns
    -------
    dict
        the reference.
    """
    return {"source": source, **where}


def _plain(value):
    """A numpy scalar as the Python number it is (bool, int or float); None for what is no number."""
    if isinstance(value, (bool, np.bool_)):
        return None
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return None


def is_number(value) -> bool:
    """Whether ``value`` is a number a table shows as one (an int or float, numpy's included; not a bool).

    Parameters
    ----------
    value : object
        a value.

    Returns
    -------
    bool
        True for a number.
    """
    return _plain(value) is not None


def number_text(value) -> str:
    """How a table shows ``value``: an integer in full, a float with NUMBER_FORMAT, NaN as "NaN".

    Parameters
    ----------
    value : int or float
        the number.

    Returns
    -------
    str
        its text.
    """
    value = _plain(value)
    if isinstance(value, int):
        return str(value)
    if math.isnan(value):
        return "NaN"
    return format(value, NUMBER_FORMAT)


@dataclass(frozen=True)
class Cell:
    """One table cell: a number (``value``, with the ``source`` reference it is read from) or text."""

    value: object
    source: dict | None = None

    def html(self) -> str:
        where = f' data-ref="{escape(json.dumps(self.source, sort_keys=True))}"' if self.source is not None else ""
        values = _numbers(self.value)
        if values is not None:  # a list of numbers (an attribute's): each shown, all kept, in one cell
            data = escape(json.dumps([repr(v) for v in values]))
            text = ", ".join(number_text(v) for v in values)
            return f'<td class="num" data-values="{data}"{where}>{escape(text)}</td>'
        value = _plain(self.value)
        if value is None:  # a short text (a unit, a line's name) kept on one line
            kind = "text short" if len(str(self.value)) <= SHORT_TEXT else "text"
            return f'<td class="{kind}">{escape(self.value)}</td>'
        return f'<td class="num" data-value="{escape(repr(value))}"{where}>{escape(number_text(value))}</td>'


def _numbers(value) -> list | None:
    """The numbers of a list, tuple or 1-D array of numbers (Python's own); None for anything else."""
    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1):
        plain = [_plain(v) for v in value]
        if plain and all(v is not None for v in plain):
            return plain
    return None


def cell(value, source: dict | None = None) -> Cell:
    """A table cell: a number with the reference it is read from (``ref``), or text (``source`` None).

    Parameters
    ----------
    value : object
        the number or text shown.
    source : dict, optional
        where the number is read from (``ref``).

    Returns
    -------
    Cell
        the cell.
    """
    return Cell(value, source)


def dataset_cell(ds, name: str, *index: int) -> Cell:
    """The cell of the number ``ds[name]`` at the positions ``index``, with its reference into the dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        the result.
    name : str
        the variable.
    *index : int
        its positions along its dims.

    Returns
    -------
    Cell
        the cell.
    """
    return cell(ds[name].values[index], ref("dataset", var=name, index=list(index)))


def table(header, rows, *, caption: str | None = None) -> str:
    """An HTML table: ``header`` (column titles, each with its unit) and ``rows`` (sequences of Cells,
    or plain text for a text cell).

    Parameters
    ----------
    header : sequence of str
        the column titles.
    rows : iterable of sequences
        the rows: Cell (``cell``) or text.
    caption : str, optional
        the table's caption.

    Returns
    -------
    str
        the table's HTML.
    """
    out = ["<table>"]
    if caption:
        out.append(f"<caption>{escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr></thead>")
    out.append("<tbody>")
    for row in rows:
        cells = [c if isinstance(c, Cell) else Cell(str(c)) for c in row]
        out.append("<tr>" + "".join(c.html() for c in cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def paragraph(text: str, *, note: bool = False) -> str:
    """A paragraph of ``text`` (``note``: set apart as a remark, e.g. what is not shown and why).

    Parameters
    ----------
    text : str
        the text.
    note : bool
        a remark.

    Returns
    -------
    str
        the paragraph's HTML.
    """
    return f'<p class="note">{escape(text)}</p>' if note else f"<p>{escape(text)}</p>"


def preformatted(text: str) -> str:
    """``text`` as it is written (a study file, a summary), in a ``<pre>`` block.

    Parameters
    ----------
    text : str
        the text.

    Returns
    -------
    str
        the block's HTML.
    """
    return f"<pre>{escape(text.rstrip())}</pre>"


def heading(text: str) -> str:
    """A sub-heading inside a section.

    Parameters
    ----------
    text : str
        the heading.

    Returns
    -------
    str
        its HTML.
    """
    return f"<h3>{escape(text)}</h3>"


@dataclass
class Section:
    """One section of a report: its anchor ``id``, its ``title`` and its ``parts`` (HTML fragments)."""

    id: str
    title: str
    parts: list[str] = field(default_factory=list)

    def html(self) -> str:
        body = "\n".join(self.parts)
        return f'<section id="{escape(self.id)}">\n<h2>{escape(self.title)}</h2>\n{body}\n</section>'


def document(title: str, lead: str, sections: list[Section], *, kind: str) -> str:
    """The whole page: ``title``, a ``lead`` line under it, the contents (links to the sections' anchors)
    and the sections; the result ``kind`` on the body (``data-kind``).

    Parameters
    ----------
    title : str
        the page's title.
    lead : str
        a line under the title: what the result is.
    sections : list of Section
        the sections, in order.
    kind : str
        the result's kind.

    Returns
    -------
    str
        the HTML document.
    """
    contents = "".join(f'<li><a href="#{escape(s.id)}">{escape(s.title)}</a></li>' for s in sections)
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{escape(title)}</title>",
            f"<style>\n{_STYLE}\n</style>",
            "</head>",
            f'<body data-kind="{escape(kind)}">',
            f'<header><h1>{escape(title)}</h1>\n<p class="lead">{escape(lead)}</p></header>',
            f"<nav><ol>{contents}</ol></nav>",
            "<main>",
            *(s.html() for s in sections),
            "</main>",
            "</body>",
            "</html>",
            "",
        ]
    )
