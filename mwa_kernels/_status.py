"""The per-configuration status codes: one enumeration for the kernels, the datasets and the command line.

Every result with a ``config`` dimension carries a ``status`` (these codes, written with ``status_attrs``
as CF flag attributes) and a ``status_message`` (the configuration's own message, the code's message
where nothing more specific is known). The numbers are part of the file format: a saved dataset keeps
them, so a code keeps its number forever, and a code no longer set is retired (``RETIRED``), never reused.
The Taichi kernels compare against the members directly: an IntEnum member is a Python int, which Taichi
compiles as a constant (tests/test_status.py).
"""

from __future__ import annotations

import enum
import operator

from ._errors import InputError

__all__ = ["RETIRED", "Status", "status_attrs"]


class Status(enum.IntEnum):
    """Status code of one configuration: 0 converged, otherwise why it failed (docs/model.md sections 4, 7, 14).

    Each member is an ``int`` (the value stored in a dataset's ``status``) with a one-word CF flag name
    (``flag_name``, an entry of ``flag_meanings``) and a message saying what went wrong and what to change
    (``message``). ``Status.describe(code)`` describes any code read from a file, retired and unknown ones
    included.
    """

    CONVERGED = 0, "converged", "converged"
    MAX_ITERATIONS = (
        1,
        "load_distribution_not_converged",
        "load distribution did not converge within the iteration limit: the load may exceed what the bearing "
        "can carry (an axial load of the wrong sign, or a radial load with no preload); raise the preload or "
        "lower the load",
    )
    BALL_FAILED = (
        2,
        "ball_equilibrium_not_converged",
        "a ball equilibrium did not converge: check the waviness amplitude against the contact deflection",
    )
    SINGULAR = 3, "stiffness_singular", "bearing stiffness matrix singular: all balls unloaded"
    NON_FINITE = 4, "non_finite", "non-finite value in the solution"
    STATIC_FAILED = (
        5,
        "static_equilibrium_failed",
        "static equilibrium under gravity did not converge: the preload may be too low for the weight, or the "
        "bearing cannot carry it",
    )
    CONTACT_LOST = (
        6,
        "every_ball_lost_contact",
        "every ball lost contact: the bearing let the wheel go (raise the preload)",
    )
    INVALID = 7, "invalid_skipped", "invalid configuration, skipped (see the study's invalid report)"
    HB_NOT_CONVERGED = (
        8,
        "harmonic_balance_not_converged",
        "harmonic balance did not converge (contacts opening or a response that is not quasi-periodic): raise "
        "[harmonic_balance] max_iterations or grid/harmonics, lower the waviness, or use "
        'analysis = "response" for this configuration',
    )
    # 9 is retired (RETIRED): never reuse it
    SCREENED = 10, "fails_physical_screen", "fails the physical screen (dynamics/_screen.py), not run"
    ANGLE_IMPLAUSIBLE = (
        11,
        "contact_angle_implausible",
        "a loaded contact's solved angle is at or beyond 90 deg (the ball out of its groove): not a bearing's "
        "solution; check the geometry's units (m) and the load",
    )

    def __new__(cls, value: int, flag_name: str, message: str):
        member = int.__new__(cls, value)
        member._value_ = value
        member.flag_name = flag_name
        member.message = message
        return member

    @classmethod
    def describe(cls, code) -> str:
        """One line saying what a status code means, for any code a file may hold.

        Parameters
        ----------
        code : int
            A status code (a member, or an integer read from a dataset's ``status``).

        Returns
        -------
        str
            ``"<code> <flag name>: <message>"`` for a code of this version (the format of the ``comment``
            attribute of ``status_attrs``); for a retired code, its old flag name and why it is no longer
            set; for any other integer, that it is not a status code of this version of mwa_kernels.

        Raises
        ------
        InputError
            ``code`` is not an integer.
        """
        try:
            code = operator.index(code)  # an int or a numpy integer, never a float's truncation
        except TypeError:
            raise InputError(f"code = {code!r} is not a status code: must be an integer") from None
        if code in {int(member) for member in cls}:
            member = cls(code)
            return f"{code} {member.flag_name}: {member.message}"
        if code in RETIRED:
            name, why = RETIRED[code]
            return f"{code} {name}: retired, no longer set ({why})"
        known = ", ".join(str(int(m)) for m in cls)
        return (
            f"{code}: not a status code of this version of mwa_kernels (codes {known}; retired "
            f"{', '.join(map(str, sorted(RETIRED)))}): the file may come from a newer version"
        )

    @classmethod
    def messages(cls, codes) -> list[str]:
        """The message of each code, in order (the default ``status_message`` of a result).

        Parameters
        ----------
        codes : iterable of int
            Status codes of this version (members or integers).

        Returns
        -------
        list of str
            ``Status(code).message`` per code.

        Raises
        ------
        ValueError
            a code is not a member (a retired or unknown one: a result of this version never holds one).
        """
        return [cls(int(c)).message for c in codes]


#: Codes no longer set, kept so that files written with them still decode: code -> (flag name, why).
RETIRED = {
    9: (
        "harmonic_balance_unsupported",
        "the harmonic balance refused ball waviness before it modelled the ball spin as a third torus angle; "
        "it now models every configuration, and one too large for its grid is refused before any work",
    ),
}


def status_attrs() -> dict:
    """The attributes of a ``status`` variable, as CF flags.

    Returns
    -------
    dict
        ``flag_values`` (int32, every member) and ``flag_meanings`` (their flag names), ``comment``
        (``Status.describe`` of each, joined by "; "), ``units`` 1 and a ``long_name`` pointing to
        ``status_message``.
    """
    import numpy as np

    codes = sorted(Status)
    return {
        "long_name": f"status of the configuration: {int(Status.CONVERGED)} {Status.CONVERGED.flag_name}, otherwise "
        "why it failed (every code in comment; the configuration's own message in status_message)",
        "units": "1",
        "flag_values": np.array(codes, dtype=np.int32),
        "flag_meanings": " ".join(c.flag_name for c in codes),
        "comment": "; ".join(Status.describe(c) for c in codes),
    }
