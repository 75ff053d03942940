"""The channels a requirement can name: the system's base channels and the combined radial and tilt
channels, whose line amplitude is the semi-major axis of the ellipse their two components trace."""

from __future__ import annotations

import numpy as np

from ..system import CHANNELS

#: Radial (and tilt) channels: the semi-major axis of the ellipse the two components trace,
#: |a+| + |a-| with a± = (X ± iY) / 2 (X, Y the complex line amplitudes).
COMBINED_CHANNELS = {
    "interface_radial": ("interface_Fx", "interface_Fy"),
    "interface_tilt": ("interface_Mx", "interface_My"),
    "bearing_radial": ("bearing_Fx", "bearing_Fy"),
    "bearing_tilt": ("bearing_Mx", "bearing_My"),
}
BASE_CHANNELS = CHANNELS
CHANNEL_NAMES = BASE_CHANNELS + tuple(COMBINED_CHANNELS)


def channel_unit(channel: str) -> str:
    """Unit of a (base or combined) channel's line amplitude: N for forces, N m for moments."""
    return "N m" if channel.endswith(("_Mx", "_My", "_tilt")) else "N"


def semi_major(x, y):
    """Semi-major axis of the ellipse (Re(X e^{iwt}), Re(Y e^{iwt})): |a+| + |a-|, a± = (X ± iY) / 2.

    Parameters
    ----------
    x : array_like
        complex amplitude X of the first component.
    y : array_like
        complex amplitude Y of the second component, broadcast against ``x``.

    Returns
    -------
    numpy.ndarray
        the semi-major axis, in the components' unit.
    """
    x, y = np.asarray(x), np.asarray(y)
    return 0.5 * (np.abs(x + 1j * y) + np.abs(x - 1j * y))
