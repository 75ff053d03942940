"""External loads of a bearing-only load case, and when a contact counts as opened (docs/model.md,
Load distribution and Friction)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .._errors import InputError
from ..kernels import _layout as L

__all__ = ["bearing_load", "contact_opened", "OPENED_CONTACT_FRACTION"]

#: A contact whose load is at most this fraction of the load scale F_s counts as opened: the kernel's
#: own criterion for a lost contact (kernels/_layout.py). An open contact's load is exactly 0 (delta <= 0)
#: and, its friction limited by the traction it can carry, so is its friction; the fraction only keeps a
#: contact that just touches, to the solver's tolerance (1e-12 F_s), from counting as loaded.
OPENED_CONTACT_FRACTION = L.CONTACT_LOSS_FRACTION


def contact_opened(load, load_scale) -> np.ndarray:
    """True where the contact load ``load`` [N] (any shape) is that of an opened contact: at most
    OPENED_CONTACT_FRACTION of the load scale ``load_scale`` [N] (broadcast against ``load``; the
    ``load_scale`` variable of a load-distribution dataset). NaN (no ball there) is not opened.

    Parameters
    ----------
    load : array_like
        contact loads [N], any shape; NaN where there is no ball.
    load_scale : array_like
        the load scale [N], broadcast against ``load``.

    Returns
    -------
    numpy.ndarray
        bool, the broadcast shape: True where the contact is opened (False where ``load`` is NaN).
    """
    load = np.asarray(load, float)
    with np.errstate(invalid="ignore"):
        return load <= OPENED_CONTACT_FRACTION * np.asarray(load_scale, float)


def bearing_load(
    text: str | None = None,
    *,
    preload: float | None = None,
    radial: float = 0.0,
    moment: float = 0.0,
    default_preload: float = 0.0,
    names: Mapping[str, str] | None = None,
) -> list[float]:
    """The external load [F_u, F_v, F_w, M_u, M_v] [N, N m] of a bearing (``mwa bearing``): ``text``
    "FU,FV,FW,MU,MV", or else [radial, 0, preload, 0, moment] with ``default_preload`` for a preload not
    given. Any value is accepted, zero axial load included (the wheel's own rule, preload > 0, is not a
    bearing's).

    Parameters
    ----------
    text : str or None
        "FU,FV,FW,MU,MV" [N, N m]: the whole load; None: built from the others.
    preload : float or None
        the axial load F_w [N]; None: ``default_preload``.
    radial : float
        the radial load F_u [N].
    moment : float
        the moment M_v [N m].
    default_preload : float
        the axial load [N] where ``preload`` is None.
    names : mapping of str to str, optional
        the caller's name of ``text``, ``preload``, ``radial`` and ``moment`` in the messages (the command
        line's ``{"text": "--load", ...}``); None: the argument names.

    Returns
    -------
    list of float
        [F_u, F_v, F_w, M_u, M_v] [N, N, N, N m, N m].

    Raises
    ------
    ValueError
        ``text`` together with ``preload``, ``radial`` or ``moment``, or ``text`` not five finite numbers.
    """
    if text is not None:
        name = {"text": "text", "preload": "preload", "radial": "radial", "moment": "moment"} | dict(names or {})
        if preload is not None or radial or moment:
            raise InputError(
                f"{name['text']} gives the whole load: not together with {name['preload']}, {name['radial']}, "
                f"{name['moment']}"
            )
        try:
            values = [float(x) for x in text.split(",")]
        except ValueError:
            raise InputError(
                f"{name['text']} {text!r} is invalid: must be five numbers FU,FV,FW,MU,MV [N, N m]"
            ) from None
        if len(values) != 5:
            raise InputError(f"{name['text']} {text!r} has {len(values)} values: must be five, FU,FV,FW,MU,MV [N, N m]")
        for component, value in zip(("FU", "FV", "FW", "MU", "MV"), values):
            if not math.isfinite(value):
                raise InputError(f"{name['text']} {component} = {value} is not finite")
        return values
    return [float(radial), 0.0, float(default_preload if preload is None else preload), 0.0, float(moment)]
