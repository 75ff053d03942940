"""How an export format is declared and how its files are written: every file under a temporary name
renamed at the end (io.atomic_output), none written until every target is checked, and a companion file
(one the user did not name: ``X.py`` beside ``X.json``, the tables inside an s2e directory) never written
over a file that an earlier export did not write."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping
from pathlib import Path

from .._errors import InputError

#: The words every exported text file carries in its first lines: a companion file that has them was
#: written by an export, and may be written again.
MARK = "written by mwa_kernels"


@dataclasses.dataclass(frozen=True)
class ExportFormat:
    """One export format: an entry of the writer registry (io.register_writer) that writes an
    ExportSource.

    Attributes
    ----------
    name : str
        the format's name (``mwa export --to NAME``).
    description : str
        what it writes, in a line.
    write : callable
        ``write(source, path)`` -> pathlib.Path, the path named (every file it writes: ``files(path)``).
    files : callable
        ``files(path)`` -> tuple of pathlib.Path: every file written for the path named, the named one
        first (a directory format: the files inside it).
    directory : bool
        the path named is a directory (s2e), not a file.
    """

    name: str
    description: str
    write: Callable[..., Path]
    files: Callable[[Path], tuple[Path, ...]]
    directory: bool = False


def written_by_export(path: Path) -> bool:
    """Whether the text file at ``path`` was written by an export (``MARK`` in its first 2 kB).

    Parameters
    ----------
    path : pathlib.Path
        a file.

    Returns
    -------
    bool
        True if it has the mark.
    """
    try:
        with open(path, "rb") as f:
            return MARK.encode() in f.read(2048)
    except OSError:
        return False


def write_texts(texts: Mapping[Path, str], named: Path, ours: Callable[[Path], bool] = written_by_export) -> Path:
    """Write every file of ``texts`` ({path: text}) after checking them all: a file other than ``named``
    that exists already must be one an export wrote (``ours``), else nothing is written.

    Parameters
    ----------
    texts : Mapping[pathlib.Path, str]
        the files and their text (UTF-8, written as given).
    named : pathlib.Path
        the path the user named (a file, or the directory of a directory format).
    ours : callable
        ``ours(path)``: whether an existing companion file may be replaced.

    Returns
    -------
    pathlib.Path
        ``named``.

    Raises
    ------
    ValueError
        a companion file in the way, or a target that is not a writable regular file (io.check_target).
    """
    from ..io import atomic_output

    check_companions(texts, named, ours)
    for path, text in texts.items():
        with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
    return named


def check_companions(paths, named: Path, ours: Callable[[Path], bool] = written_by_export) -> None:
    """Refuse ``paths`` that cannot be written: a target that is not a writable regular file
    (io.check_target), or a file other than ``named`` that exists and that no export wrote (``ours``). A
    format whose writing takes a while calls it before the work too (write_texts calls it again).

    Parameters
    ----------
    paths : iterable of pathlib.Path
        the files to be written.
    named : pathlib.Path
        the path the user named.
    ours : callable
        ``ours(path)``: whether an existing companion file may be replaced.

    Returns
    -------
    None
        every path may be written.

    Raises
    ------
    ValueError
        a companion file in the way, or a target that is not a writable regular file.
    """
    from ..io import check_target

    for path in paths:
        check_target(path)
        if path != named and path.exists() and not ours(path):
            where = f"in {named}" if path.parent == named else f"beside {named}"
            raise InputError(
                f"{path} exists and was not written by an export: the export writes it {where}; "
                "move it away or name another output"
            )


def beside(path: Path, suffix: str) -> Path:
    """The companion of ``path`` with ``suffix`` in place of its own (``X.json`` -> ``X.py``).

    Parameters
    ----------
    path : pathlib.Path
        the file named.
    suffix : str
        the companion's suffix, with its dot.

    Returns
    -------
    pathlib.Path
        the companion's path.

    Raises
    ------
    ValueError
        a named path that is the companion itself (``-o X.py`` for a format whose companion is .py).
    """
    other = path.with_suffix(suffix)
    if os.path.normcase(str(other)) == os.path.normcase(str(path)):
        raise InputError(f"-o {path}: the export writes its {suffix} file beside it: name the main file")
    return other
