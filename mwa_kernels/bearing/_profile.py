"""Measured waviness profiles turned into harmonics (docs/model.md, Measured waviness; docs/model.md section 3).

A surface's deviation at the angle theta around it is fitted by least squares with the Fourier series
r(theta) = c_0 + sum_{n=1}^{N} (a_n cos n theta + b_n sin n theta) over every order up to the highest
one asked for, N, whatever the lowest, n_0: the orders below n_0 (the mean radius, order 0, and, when
the user starts at 2, the eccentricity, order 1, which on a roundness instrument is the centring of the
part) are estimated with the others, so that on unequally spaced points they do not leak into them, and
reported as removed. Each kept order is one harmonic A cos(n theta + psi), A = hypot(a, b),
psi = atan2(-b, a) (as docs/model.md writes them), in the surface's own angle; below an amplitude threshold it
is dropped. Equally and unequally spaced points alike: the least-squares problem is solved as it stands,
in memory bounded whatever the number of points (``_least_squares``: for equally spaced points it is the
discrete Fourier transform, computed as one; otherwise a QR factorisation built a block of rows at a
time).

Angle: for a race, the angle around the race from its own reference mark in the sense of the ball
azimuth phi (the wheel's rotation); for a ball, along the great circle through its contacts in the sense
of its spin, from the inner contact at t = 0. In the kernels the geometric convention reads exactly this
profile at each contact; the paper convention at the reference ball (j = 0), the outer race with its
phases turned (``Waviness.surface_harmonics``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import unknown_key
from .._errors import InputError
from .._params import Harmonic
from ..io import Profile, read_profile

__all__ = ["ProfileFit", "fit_profile", "harmonics_from_profile_table", "DEFAULT_HIGHEST_ORDER", "PROFILE_KEYS"]

#: Highest order fitted when none is asked for (or the most the points determine, if fewer).
DEFAULT_HIGHEST_ORDER = 60
#: Keys of a profile table in a parameter file (``waviness.inner_radial = {profile = "file.csv", ...}``).
PROFILE_KEYS = ("profile", "orders", "threshold", "angle_unit", "deviation_unit", "angle_column", "deviation_column")
#: Largest condition number of the scaled least-squares matrix: beyond it the points (too few, or a
#: gap too wide) do not determine the orders asked for.
MAX_CONDITION = 1e8
#: Rows of the least-squares matrix made at a time for unequally spaced points: its memory is
#: _CHUNK x (2 N + 2) x 8 bytes (16 MB at N = 60) whatever the number of points (the whole matrix of
#: 10^7 points was 10 GB).
_CHUNK = 1 << 14
#: Largest distance [rad] of equally spaced angles from their grid for the FFT: the FFT takes the points
#: at the grid, and a phase error n x 1e-12 rad is below the round-off of the amplitudes.
_GRID_TOLERANCE = 1e-12


@dataclass(frozen=True)
class ProfileFit:
    """The harmonics of a measured profile (module docstring).

    ``orders``, ``amplitudes`` [m], ``phases`` [rad]: the kept harmonics, A cos(n theta + psi) in the
    surface's angle; ``order_range`` (n_0, N) fitted; ``threshold`` [m] the amplitude below which an
    order in range is dropped (``dropped`` of them); ``mean`` [m] the order-0 term removed and
    ``removed`` the orders 1 .. n_0 - 1 removed, each (order, amplitude [m], phase [rad]);
    ``residual_rms`` [m] what the full fit up to N leaves of the profile; ``profile_rms`` [m] the
    profile's own RMS about its mean; ``n_points``, ``equally_spaced``, ``condition`` (of the scaled
    least-squares matrix), ``source``.
    """

    orders: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    order_range: tuple[int, int]
    threshold: float
    dropped: int
    mean: float
    removed: tuple[tuple[int, float, float], ...]
    residual_rms: float
    profile_rms: float
    n_points: int
    equally_spaced: bool
    condition: float
    source: str

    def harmonics(self, convention: str = "geometric", surface: str = "inner_radial") -> tuple[Harmonic, ...]:
        """The kept harmonics as the kernels read them on ``surface`` in the phase ``convention``
        (see Waviness.surface_harmonics: the paper convention turns an outer race's phases)."""
        if convention not in ("paper", "geometric"):
            raise InputError(f"convention = {convention!r} is not valid: must be 'paper' or 'geometric'")
        sign = -1.0 if convention == "paper" and surface.startswith("outer") else 1.0
        return tuple(
            Harmonic(int(n), float(a), float(sign * p)) for n, a, p in zip(self.orders, self.amplitudes, self.phases)
        )

    def evaluate(self, angle: np.ndarray | float, *, with_removed: bool = False) -> np.ndarray:
        """The kept harmonics' sum [m] at ``angle`` [rad] (surface angle); ``with_removed`` adds the mean
        and the removed low orders back (the whole fit)."""
        angle = np.asarray(angle, float)
        total = np.zeros_like(angle)
        for n, a, p in zip(self.orders, self.amplitudes, self.phases):
            total = total + a * np.cos(n * angle + p)
        if with_removed:
            total = total + self.mean
            for n, a, p in self.removed:
                total = total + a * np.cos(n * angle + p)
        return total

    def summary(self) -> dict[str, Any]:
        """Plain-JSON description (SI units)."""
        return {
            "source": self.source,
            "n_points": self.n_points,
            "equally_spaced": self.equally_spaced,
            "order_range": list(self.order_range),
            "threshold": self.threshold,
            "dropped_below_threshold": self.dropped,
            "mean_removed": self.mean,
            "removed": [{"order": n, "amplitude": a, "phase": p} for n, a, p in self.removed],
            "harmonics": [
                {"order": int(n), "amplitude": float(a), "phase": float(p)}
                for n, a, p in zip(self.orders, self.amplitudes, self.phases)
            ],
            "residual_rms": self.residual_rms,
            "profile_rms": self.profile_rms,
            "condition_number": self.condition,
        }


def _design_matrix(angle: np.ndarray, highest: int) -> np.ndarray:
    # [1, cos theta, sin theta, ..., cos N theta, sin N theta]
    n = np.arange(1, highest + 1)
    arg = np.outer(angle, n)
    out = np.empty((angle.size, 2 * highest + 1))
    out[:, 0] = 1.0
    out[:, 1::2] = np.cos(arg)
    out[:, 2::2] = np.sin(arg)
    return out


def _least_squares(angle: np.ndarray, deviation: np.ndarray, highest: int) -> tuple[np.ndarray, float, float]:
    """(coefficients [c_0, a_1, b_1, ..., a_N, b_N], condition number of the column-scaled matrix,
    residual RMS) of the least-squares fit of the series up to ``highest`` (module docstring), in memory
    bounded by the number of points times a few, not times the 2 N + 1 orders.

    Equally spaced points (to _GRID_TOLERANCE): the least-squares solution is the discrete Fourier
    transform (the columns are orthogonal there, 2 N < points), so the FFT gives it in N log N and the
    condition number is 1 (the scaled columns are orthonormal); the fit's residual at the points is the
    inverse FFT of the orders above N. Otherwise: the QR factorisation of [A | deviation], one block of
    _CHUNK rows at a time (stacked on the R of the rows before), which keeps lstsq's accuracy; the
    normal equations A^T A would square the condition number, up to 1e16 at MAX_CONDITION."""
    n_points, p = angle.size, 2 * highest + 1
    order = np.argsort(angle, kind="stable")
    theta, y = angle[order], deviation[order]
    start = theta[0]
    grid = start + (2.0 * math.pi / n_points) * np.arange(n_points)
    if np.max(np.abs(theta - grid)) <= _GRID_TOLERANCE:
        del grid
        spectrum = np.fft.rfft(y)  # Y_m = sum_k y_k exp(-2 pi i m k / K)
        m = np.arange(highest + 1)
        c = spectrum[: highest + 1] * np.exp(-1j * m * start)  # sum_k y_k exp(-i m theta_k)
        coefficients = np.empty(p)
        coefficients[0] = c[0].real / n_points
        coefficients[1::2] = 2.0 * c[1:].real / n_points
        coefficients[2::2] = -2.0 * c[1:].imag / n_points
        spectrum[highest + 1 :] = 0.0
        residual = y - np.fft.irfft(spectrum, n_points)
        return coefficients, 1.0, float(np.sqrt(np.mean(residual**2)))
    del grid, theta, y, order
    r = np.zeros((0, p + 1))
    for first in range(0, n_points, _CHUNK):
        block = np.empty((min(_CHUNK, n_points - first), p + 1))
        block[:, :p] = _design_matrix(angle[first : first + _CHUNK], highest)
        block[:, p] = deviation[first : first + _CHUNK]
        r = np.linalg.qr(np.vstack([r, block]), mode="r")
    upper, qty = r[:p, :p], r[:p, p]
    residual_sum = float(r[p, p] ** 2) if r.shape[0] > p else 0.0
    # the columns of A have the norms of R's (Q is orthonormal): scaled to unit norm, so that the
    # condition number measures the geometry of the points
    norms = np.linalg.norm(upper, axis=0)
    norms[norms == 0.0] = 1.0  # a column that is zero at every point: a zero singular value, refused
    scaled, _, _, singular = np.linalg.lstsq(upper / norms, qty, rcond=None)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf
    return scaled / norms, condition, math.sqrt(residual_sum / n_points)


def default_orders(n_points: int) -> tuple[int, int]:
    """(1, min(DEFAULT_HIGHEST_ORDER, (n_points - 1) // 2)): every order the points determine, up to 60."""
    return 1, max(1, min(DEFAULT_HIGHEST_ORDER, (n_points - 1) // 2))


def fit_profile(profile: Profile, orders: tuple[int, int] | None = None, threshold: float = 0.0) -> ProfileFit:
    """Least-squares Fourier fit of ``profile`` over ``orders`` = (n_0, N) (default ``default_orders``),
    keeping the harmonics of amplitude >= ``threshold`` [m] (module docstring).

    This is how a measured profile enters a wheel from Python (the parameter objects read no files; a
    parameter file's profile table is fitted by this function when the file is read)::

        fit = fit_profile(read_profile("inner_race.csv"), orders=(2, 60), threshold=1e-9)
        waviness = Waviness(inner_radial=fit.harmonics(), profile_surfaces=("inner_radial",))

    ``profile_surfaces`` marks the phases as the surface's own angle, which ``Waviness.surface_harmonics``
    turns into the configuration's phase convention.

    Parameters
    ----------
    profile : Profile
        the measured profile (``io.read_profile``): angles [rad], deviations [m].
    orders : tuple of (int, int) or None
        (n_0, N), the lowest and highest orders kept, integers >= 1 with N >= n_0 and at least
        2 N + 1 points; None: ``default_orders`` of the number of points.
    threshold : float
        the least amplitude kept [m], >= 0.

    Returns
    -------
    ProfileFit
        the kept harmonics (orders, amplitudes [m], phases [rad]), the mean and the orders below n_0
        removed, the residual RMS [m] and the fit's condition number.

    Raises
    ------
    ValueError
        orders out of range, a negative or non-finite threshold, too few points for N, or angles that do
        not determine the orders up to N (a gap too wide: condition number above MAX_CONDITION).
    """
    n_points = profile.angle.size
    lo, hi = default_orders(n_points) if orders is None else orders
    for name, value in (("lowest", lo), ("highest", hi)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise InputError(f"{profile.source}: orders: the {name} order = {value!r} must be an integer >= 1")
    if hi < lo:
        raise InputError(f"{profile.source}: orders = [{lo}, {hi}]: the highest order must be >= the lowest")
    if not (math.isfinite(threshold) and threshold >= 0.0):
        raise InputError(f"{profile.source}: threshold = {threshold!r} m is out of range: must be >= 0 m")
    if n_points < 2 * hi + 1:
        raise InputError(
            f"{profile.source}: {n_points} points cannot determine orders up to {hi}: that takes at least "
            f"{2 * hi + 1} (2 n + 1); lower the highest order to {(n_points - 1) // 2}"
        )
    coefficients, condition, residual_rms = _least_squares(
        np.asarray(profile.angle, float), np.asarray(profile.deviation, float), hi
    )
    if not condition <= MAX_CONDITION:
        raise InputError(
            f"{profile.source}: the angles of the {n_points} points do not determine the orders up to {hi} "
            f"(condition number {condition:.3g}): a gap in the profile is too wide for that order; "
            "lower the highest order"
        )
    a, b = coefficients[1::2], coefficients[2::2]
    amplitude = np.hypot(a, b)
    phase = np.arctan2(-b, a)  # a cos n theta + b sin n theta = A cos(n theta + psi)
    n = np.arange(1, hi + 1)
    in_range = n >= lo
    keep = in_range & (amplitude >= threshold)
    removed = tuple((int(k), float(amplitude[k - 1]), float(phase[k - 1])) for k in range(1, lo))
    return ProfileFit(
        orders=n[keep],
        amplitudes=amplitude[keep],
        phases=phase[keep],
        order_range=(int(lo), int(hi)),
        threshold=float(threshold),
        dropped=int((in_range & ~keep).sum()),
        mean=float(coefficients[0]),
        removed=removed,
        residual_rms=residual_rms,
        profile_rms=float(np.std(profile.deviation)),
        n_points=int(n_points),
        equally_spaced=profile.equally_spaced,
        condition=condition,
        source=profile.source,
    )


def _orders_of(label: str, value: Any) -> tuple[int, int]:
    if not (
        isinstance(value, (list, tuple))
        and len(value) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise InputError(f"{label}.orders = {value!r} must be [lowest, highest], two integers")
    return int(value[0]), int(value[1])


def harmonics_from_profile_table(label: str, table: Mapping[str, Any]) -> tuple[Harmonic, ...]:
    """The harmonics (surface sense) of a profile table of a parameter file, e.g.
    ``{profile = "inner_race.csv", orders = [2, 60], threshold = 1e-9, deviation_unit = "um"}``; a
    relative path is taken from the parameter file's directory (io.profile_directory). The reader of
    parameter files calls it (_config_io.py), before the parameter objects are built. Errors name
    ``label`` (the key path) and, for the file, its name and line."""
    for key in table:
        if key not in PROFILE_KEYS:
            raise unknown_key(label, key, PROFILE_KEYS, where="in a profile table")
    if "profile" not in table:
        raise InputError(f"{label} is a table without 'profile': give profile = \"file.csv\" (or a list of harmonics)")
    path = table["profile"]
    if not isinstance(path, str) or not path:
        raise InputError(f"{label}.profile = {path!r} must be a file name")
    options = {}
    for key in ("angle_unit", "deviation_unit", "angle_column", "deviation_column"):
        if key in table:
            if not isinstance(table[key], str):
                raise InputError(f"{label}.{key} = {table[key]!r} must be a string")
            options[key] = table[key]
    orders = _orders_of(label, table["orders"]) if "orders" in table else None
    threshold = table.get("threshold", 0.0)
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)):
        raise InputError(f"{label}.threshold = {threshold!r} must be a number [m]")
    try:
        fit = fit_profile(read_profile(path, **options), orders, float(threshold))
    except (ValueError, FileNotFoundError) as exc:
        raise type(exc)(f"{label}: {exc}") from None
    return fit.harmonics("geometric")
