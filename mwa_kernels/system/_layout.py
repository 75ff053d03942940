"""The state layout: the one definition of the generalised coordinates, the recorded channels and the
record of a time response, and of every size that follows from them (docs/model.md section 5).

The wheel's layout (``StateLayout.wheel()``, ``WHEEL_LAYOUT``) has 13 coordinates in three bodies,
q = [flywheel (5), spindle (5), bracket (3)] (m, rad), the 10 channels (the bearing-pair load on the
flywheel, the interface loads on the base) and a record of q, q', q'' (3 x 13 values a sample).

The seam for coordinates of a mounting structure (a modal model, n_dof = 13 + n_modes):
``with_coordinates`` appends a group after the wheel's, so every wheel coordinate keeps its index (the
index literals of the wheel's matrices, ``SystemModel``, stay true) and only the sizes grow. Code sizes
its arrays, loops and record slices from a layout, never from literals. The Taichi integrator types its
state vector at compile time from ``WHEEL_LAYOUT`` (kernels/_integrator.py); a coupled model's kernels
are built for its layout's size class (``kernel_size`` there: the structure's coordinates and channels
padded, so that structures of other sizes share one compilation).
"""

from __future__ import annotations

from dataclasses import dataclass

from .._errors import InputError

#: Bearing-pair load on the flywheel, f_L + f_U (Eqs. 28-29): the paper's Figs. 15-23 show its Y force
#: and X moment.
BEARING_CHANNELS = ("bearing_Fx", "bearing_Fy", "bearing_Fz", "bearing_Mx", "bearing_My")
#: Interface loads: the force and moment the wheel applies to the fixed base (docs/model.md, Interface loads).
INTERFACE_CHANNELS = ("interface_Fx", "interface_Fy", "interface_Fz", "interface_Mx", "interface_My")
#: Units of the five components of a load (force, then moments), both channel groups.
_LOAD_UNITS = ("N", "N", "N", "N m", "N m")
#: The record of one sample: q, q', q'' in this order, one block of n_dof values each.
RECORD_PARTS = ("position", "velocity", "acceleration")


@dataclass(frozen=True)
class StateLayout:
    """Where each coordinate of q and each recorded channel sits, and the sizes that follow.

    ``groups`` names contiguous blocks of q, in order, that together cover it: (name, start, stop).
    ``lateral_pairs`` are the (x-like, y-like) coordinate pairs of q whose whirl sense the modal
    analysis reads (linear/_modal.py). ``channel_groups`` are the blocks of the channels likewise.
    Build the wheel's with ``wheel()`` and append a structure's coordinates with ``with_coordinates``.
    """

    dof_names: tuple[str, ...]
    dof_units: tuple[str, ...]
    groups: tuple[tuple[str, int, int], ...]
    lateral_pairs: tuple[tuple[int, int], ...]
    channels: tuple[str, ...]
    channel_units: tuple[str, ...]
    channel_groups: tuple[tuple[str, int, int], ...]

    def __post_init__(self):
        _check_blocks("dof", self.dof_names, self.dof_units, self.groups)
        _check_blocks("channel", self.channels, self.channel_units, self.channel_groups)
        for pair in self.lateral_pairs:
            if not all(0 <= i < self.n_dof for i in pair):
                raise InputError(f"lateral pair {pair} is out of range: indices must be in [0, {self.n_dof})")

    @classmethod
    def wheel(cls) -> "StateLayout":
        """The 13-DOF wheel's layout: flywheel [u, v, w, theta_u, theta_v], spindle (the same five),
        bracket [u, v, w] (docs/model.md section 5), and its 10 channels."""
        body = ("u", "v", "w", "theta_u", "theta_v")
        units = ("m", "m", "m", "rad", "rad")
        return cls(
            dof_names=tuple(f"{c}_fw" for c in body) + tuple(f"{c}_s" for c in body) + ("u_f", "v_f", "w_f"),
            dof_units=units + units + units[:3],
            groups=(("flywheel", 0, 5), ("spindle", 5, 10), ("bracket", 10, 13)),
            # (u, v) and (theta_u, theta_v) of flywheel and spindle, (u, v) of the bracket
            lateral_pairs=((0, 1), (3, 4), (5, 6), (8, 9), (10, 11)),
            channels=BEARING_CHANNELS + INTERFACE_CHANNELS,
            channel_units=_LOAD_UNITS * 2,
            channel_groups=(
                ("bearing", 0, len(BEARING_CHANNELS)),
                ("interface", len(BEARING_CHANNELS), len(BEARING_CHANNELS) + len(INTERFACE_CHANNELS)),
            ),
        )

    def with_coordinates(self, group: str, names, units, lateral_pairs=()) -> "StateLayout":
        """This layout with the coordinates ``names`` (units ``units``) appended after the last one as
        the group ``group`` (e.g. a mounting structure's modal coordinates); every existing coordinate,
        group and channel keeps its index.

        Parameters
        ----------
        group : str
            the name of the new group, not one of the layout's.
        names : sequence of str
            the new coordinates' names, not already in the layout.
        units : sequence of str
            their units, one per name.
        lateral_pairs : sequence of (int, int)
            (x-like, y-like) pairs among the new coordinates, indexed from 0 within the group.

        Returns
        -------
        StateLayout
            the layout with n_dof + len(names) coordinates.

        Raises
        ------
        ValueError
            a group or coordinate name already used, no names, or units not one per name.
        """
        names, units = tuple(names), tuple(units)
        if group in dict((g, None) for g, _, _ in self.groups):
            raise InputError(f"group = {group!r} is already in the layout: must be a new name")
        if not names:
            raise InputError(f"names of group {group!r} is empty: must hold at least one coordinate")
        start = self.n_dof
        return StateLayout(
            dof_names=self.dof_names + names,
            dof_units=self.dof_units + units,
            groups=self.groups + ((group, start, start + len(names)),),
            lateral_pairs=self.lateral_pairs + tuple((start + i, start + j) for i, j in lateral_pairs),
            channels=self.channels,
            channel_units=self.channel_units,
            channel_groups=self.channel_groups,
        )

    def with_channels(self, group: str, names, units) -> "StateLayout":
        """This layout with the channels ``names`` (units ``units``) appended after the last one as the
        channel group ``group`` (a structure's interface and response-point accelerations); every
        coordinate and existing channel keeps its index."""
        names, units = tuple(names), tuple(units)
        if group in dict((g, None) for g, _, _ in self.channel_groups):
            raise InputError(f"channel group = {group!r} is already in the layout: must be a new name")
        start = self.n_channels
        return StateLayout(
            dof_names=self.dof_names,
            dof_units=self.dof_units,
            groups=self.groups,
            lateral_pairs=self.lateral_pairs,
            channels=self.channels + names,
            channel_units=self.channel_units + units,
            channel_groups=self.channel_groups + ((group, start, start + len(names)),),
        )

    def has_group(self, name: str) -> bool:
        """True where the layout has the coordinate group ``name``."""
        return any(g == name for g, _, _ in self.groups)

    @property
    def n_dof(self) -> int:
        """Number of generalised coordinates, the length of q."""
        return len(self.dof_names)

    @property
    def n_state(self) -> int:
        """Length of the state [q, q'] (2 n_dof): the columns of the interface matrices [A_K, A_C]."""
        return 2 * self.n_dof

    @property
    def n_channels(self) -> int:
        """Number of recorded channels."""
        return len(self.channels)

    @property
    def n_record(self) -> int:
        """Values a sample records with record_dofs: q, q', q'' (3 n_dof; ``record``)."""
        return len(RECORD_PARTS) * self.n_dof

    def group(self, name: str) -> slice:
        """The coordinates of group ``name`` ('flywheel', 'spindle', 'bracket' in the wheel's) in q."""
        for group, start, stop in self.groups:
            if group == name:
                return slice(start, stop)
        raise InputError(f"group = {name!r} is not in the layout: must be one of {[g for g, _, _ in self.groups]}")

    def channel_group(self, name: str) -> slice:
        """The channels of group ``name`` ('bearing', 'interface') among ``channels``."""
        for group, start, stop in self.channel_groups:
            if group == name:
                return slice(start, stop)
        raise InputError(
            f"channel group = {name!r} is not in the layout: must be one of {[g for g, _, _ in self.channel_groups]}"
        )

    def record(self, part: str) -> slice:
        """The block of part ``part`` ('position', 'velocity', 'acceleration': q, q', q'') in a record
        of ``n_record`` values."""
        if part not in RECORD_PARTS:
            raise InputError(f"part = {part!r} is not in the record: must be one of {list(RECORD_PARTS)}")
        k = RECORD_PARTS.index(part)
        return slice(k * self.n_dof, (k + 1) * self.n_dof)


def _check_blocks(what: str, names, units, blocks) -> None:
    """Names unique, one unit each, and the blocks contiguous, in order, covering them all."""
    if len(units) != len(names):
        raise InputError(f"{what} units: {len(units)} for {len(names)} {what}s: must be one per {what}")
    if len(set(names)) != len(names):
        raise InputError(f"{what} names {names} repeat a name: each must be unique")
    end = 0
    for name, start, stop in blocks:
        if start != end or stop <= start:
            raise InputError(
                f"{what} group {name!r} = [{start}, {stop}) is invalid: must start at {end} (where the one before ends)"
                " and hold at least one"
            )
        end = stop
    if end != len(names):
        raise InputError(f"{what} groups cover [0, {end}): must cover all {len(names)} {what}s")


#: The wheel's layout, the one every part of the package uses today.
WHEEL_LAYOUT = StateLayout.wheel()
