"""The checksum the package records of the files it reads and writes (a result's fingerprint, its parts, a
campaign's records), in one place."""

from __future__ import annotations

import hashlib
import os


def file_sha256(path: str | os.PathLike) -> str:
    """The SHA-256 of the file at ``path`` as hex, read in 1 MiB blocks (a record or a part may be large).

    Parameters
    ----------
    path : str or os.PathLike
        the file.

    Returns
    -------
    str
        64 hexadecimal digits.

    Raises
    ------
    OSError
        the file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
