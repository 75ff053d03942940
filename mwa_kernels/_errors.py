"""The package's own exception for bad input."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input: a parameter, option, file or study key, named with its value and the valid range, found
    before any work (or a configuration the physics refuses). A ValueError, so ``except ValueError``
    still catches it; the ``mwa`` command line reports it as one line with exit code 2, and any other
    exception as an internal failure with exit code 1 (``--debug`` shows its traceback)."""
