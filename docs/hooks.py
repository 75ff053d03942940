"""mkdocs hooks of the documentation site.

- The home page is the README (docs/index.md only names it), with the README's links into docs/ made
  relative to the site: no text is kept twice.
- Bracketed units and vectors written side by side, as the docstrings and pages write them
  ("[Fx, Fy, Fz, Mx, My] [N, N m]"), are markdown's reference-link syntax, which mkdocs-autorefs takes
  for a cross-reference to an object "N, N m" and cannot resolve. A cross-reference of this project is
  always a dotted path (mwa_kernels.spectra.fit_lines); any other is put back as the text it was.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

_DOCS_LINK = re.compile(r"\]\(docs/")
_AUTOREF = re.compile(r"<autoref (?P<attrs>[^>]*)>(?P<title>.*?)</autoref>", flags=re.DOTALL)
_IDENTIFIER = re.compile(r'identifier="(?P<identifier>[^"]*)"')
_DOTTED = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+")


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri != "index.md":
        return markdown
    readme = Path(config["config_file_path"]).parent / "README.md"
    return _DOCS_LINK.sub("](", readme.read_text(encoding="utf-8"))


def _restore(match: re.Match) -> str:
    attrs = match.group("attrs")
    found = _IDENTIFIER.search(attrs)
    identifier = html.unescape(found.group("identifier")) if found else ""
    if "optional" in attrs or _DOTTED.fullmatch(identifier):
        return match.group(0)  # a real cross-reference (written, or made by mkdocstrings)
    return f"[{match.group('title')}] [{html.escape(identifier, quote=False)}]"


def on_page_content(content: str, page, config, files) -> str:
    return _AUTOREF.sub(_restore, content)
