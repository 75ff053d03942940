"""What an export writes, gathered once from the result it is made of: the wheel's parameters, its fitted
empirical disturbance model (Masterson et al. 2002, disturbance/), the speeds, and the provenance every
exported file states (which wheel, which speeds, which model version). Each format's writer (the modules
beside this one, entries of the one writer registry io.writers) reads an ``ExportSource`` and nothing else,
so that a run-up result, a disturbance dataset and a parameter file with a speed range reach every format
the same way."""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._version import __version__
from ..disturbance import DisturbanceModel, fit_disturbance_model, is_disturbance_model


@dataclasses.dataclass(frozen=True, eq=False)
class ExportSource:
    """The inputs of every export format.

    Attributes
    ----------
    params : Parameters or None
        the wheel (its inertia, mass, bearings); None where the result does not say it and no parameter
        file was given.
    model : DisturbanceModel or None
        the empirical model A_i = C_i Omega^2 of one wheel (C_i in kg m for forces, kg m^2 for moments,
        Omega in rad/s); None for a parameter file with speeds (the bearing formats only).
    speeds_rpm : numpy.ndarray
        the distinct speeds [rpm], ascending: the run-up's (those above 0), or those given (0 allowed: the
        bearing formats' wheel at rest).
    provenance : Mapping[str, str]
        ``wheel``, ``speeds``, ``result``, ``model_version`` (the package that computed the result),
        ``exported_by``, ``created`` and, where known, ``study_name``, ``git_commit``, ``formulation``,
        ``parameters_sha256``.
    """

    params: Parameters | None
    model: DisturbanceModel | None
    speeds_rpm: np.ndarray
    provenance: Mapping[str, str]

    def __post_init__(self):
        speeds = np.unique(np.asarray(self.speeds_rpm, dtype=float).ravel())
        if speeds.size == 0 or not np.all(np.isfinite(speeds)) or speeds[0] < 0:
            shown = np.array2string(speeds, threshold=6, separator=", ", max_line_width=10**6)
            raise InputError(f"speeds_rpm = {shown} is not valid: must be finite speeds >= 0 rpm, at least one")
        if self.model is not None and self.model.n_wheels != 1:
            raise InputError(f"the disturbance model holds {self.model.n_wheels} wheels: an export takes one")
        object.__setattr__(self, "speeds_rpm", speeds)
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    def need_model(self, format: str) -> DisturbanceModel:
        """The disturbance model, which format ``format`` needs.

        Parameters
        ----------
        format : str
            the export format, for the message.

        Returns
        -------
        DisturbanceModel
            the model.

        Raises
        ------
        ValueError
            a source without one (a parameter file and speeds).
        """
        if self.model is None:
            raise InputError(
                f"--to {format} writes the harmonic disturbance model: give a run-up result (mwa run) or a "
                "disturbance dataset (mwa disturbance --dataset), not a parameter file"
            )
        return self.model

    def need_params(self, format: str) -> Parameters:
        """The wheel's parameters, which format ``format`` needs.

        Parameters
        ----------
        format : str
            the export format, for the message.

        Returns
        -------
        Parameters
            the wheel.

        Raises
        ------
        ValueError
            a source whose wheel is not known (a disturbance dataset of a campaign), saying to give it.
        """
        if self.params is None:
            raise InputError(
                f"--to {format} needs the wheel's parameters, which {self.provenance['result']} does not hold: "
                "give them with --config WHEEL.toml"
            )
        return self.params

    @property
    def max_speed_rpm(self) -> float:
        """The highest speed [rpm] of the source."""
        return float(self.speeds_rpm[-1])

    def to_table(self):
        """The disturbance table as the ``csv`` export writes it (export/_table.py ``disturbance_table``):
        what makes a source a table for the registry's csv writer.

        Returns
        -------
        pandas.DataFrame
            one row per fitted family and line, the units in the column names, the provenance in
            ``attrs["comments"]``.
        """
        from ._table import disturbance_table

        return disturbance_table(self)

    def resonance_flags(self) -> dict[tuple[str, str], str]:
        """The lines whose C_i was fitted across a resonance: where the line's amplitude left C_i Omega^2
        by more than the fit's amplification factor (``mwa disturbance``'s amplified and attenuated
        ranges), or crossed a mode of the mounting structure. There the empirical model misleads: a tool
        that scales C_i Omega^2 misses the peak (docs/disturbance.md).

        Returns
        -------
        dict
            (family, line) -> the flag in words; {} without a model or a flag.
        """
        if self.model is None:
            return {}
        out = {}
        for row in self.model.table().itertuples(index=False):
            flags = [
                text
                for text in (
                    row.amplified_ranges and f"amplified {row.amplified_ranges}",
                    row.attenuated_ranges and f"attenuated {row.attenuated_ranges}",
                    row.structure_crossings and f"crosses the structure's modes {row.structure_crossings}",
                )
                if text
            ]
            if flags:
                out[(row.family, row.line)] = f"{row.family} {row.line} (h = {row.h:.6g}): {'; '.join(flags)}"
        return out

    def resonance_warnings(self) -> list[str]:
        """``resonance_flags`` in words, one line per flagged family and line.

        Returns
        -------
        list of str
            the warnings; [] without a model or a flag.
        """
        return list(self.resonance_flags().values())

    def header(self) -> list[tuple[str, str]]:
        """The provenance as (key, value) pairs in the order an exported file states them, then one
        ``warning`` pair per line fitted across a resonance.

        Returns
        -------
        list of tuple
            (key, text).
        """
        order = ("wheel", "speeds", "result", "study_name", "model_version", "git_commit", "formulation")
        pairs = [(k, str(self.provenance[k])) for k in order if self.provenance.get(k)]
        pairs += [(k, str(v)) for k, v in self.provenance.items() if k not in order and v]
        warnings = self.resonance_warnings()
        if warnings:
            pairs.append(
                (
                    "warning",
                    "these lines' C_i were fitted across a resonance, where A = C_i Omega^2 misleads "
                    "(the model misses the peak): check them against the run-up",
                )
            )
            pairs += [("warning", w) for w in warnings]
        return pairs


def _speeds_text(speeds_rpm: np.ndarray) -> str:
    s = np.unique(speeds_rpm)
    return f"{s[0]:g} rpm" if s.size == 1 else f"{s.size} speeds, {s[0]:g} to {s[-1]:g} rpm"


def _common(result: str, speeds_rpm, extra: Mapping[str, str]) -> dict[str, str]:
    return {
        "speeds": _speeds_text(np.asarray(speeds_rpm, float)),
        "result": result,
        "exported_by": f"mwa_kernels {__version__}",
        "created": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        **{k: str(v) for k, v in extra.items() if v not in (None, "")},
    }


def _parameters_digest(params: Parameters) -> str:
    from .._config_io import parameters_to_toml

    return hashlib.sha256(parameters_to_toml(params).encode()).hexdigest()


def _study_wheel(ds: xr.Dataset, folder: str, configs: Sequence[int]) -> tuple[Parameters, str]:
    """The wheel of the study result ``ds`` (its study file, the ``study_file`` attribute, read as in the
    result's ``folder``) at its configuration ``configs[0]``, and its name: the design's parameters of that
    configuration, which are the wheel of every configuration of one wheel but for the speed."""
    from ..io import profile_directory
    from ..study import build_design, parse_study

    with profile_directory(folder):
        spec = parse_study(str(ds.attrs["study_file"]), f"the study file of {ds.attrs.get('study_name', 'the result')}")
    design = build_design(spec, skip_invalid=True)
    config = int(configs[0])
    if not 0 <= config < len(design.params):
        raise InputError(f"configuration {config} is not in the design of the study file the result holds")
    return design.params[config], f"study {spec.name} (wheel {spec.wheel})"


def _is_runup(ds: xr.Dataset) -> bool:
    return "peak_amplitude" in ds and "config" in ds.dims and "speed_rpm" in ds


def export_source(
    result: str | os.PathLike | xr.Dataset | Parameters,
    *,
    config: str | os.PathLike | Parameters | None = None,
    speeds_rpm: Sequence[float] | None = None,
    wheel: int | None = None,
) -> ExportSource:
    """Gather what the exports write from ``result``: a run-up study result (``mwa run``: the empirical
    model is fitted to it here, fit_disturbance_model with its defaults), a disturbance model dataset
    (``mwa disturbance --dataset``), or a parameter file (or Parameters) with ``speeds_rpm`` for the
    bearing formats.

    Parameters
    ----------
    result : str, os.PathLike, xarray.Dataset or Parameters
        the result file (.nc), the parameter file (.toml), or either in memory.
    config : str, os.PathLike or Parameters, optional
        the wheel's parameter file: the wheel of a result that does not hold its study file, or one that
        replaces it.
    speeds_rpm : sequence of float, optional
        the speeds [rpm] of a parameter file (a run-up's are its own: refused with one).
    wheel : int, optional
        the wheel of a result that holds several (a speed x imbalance grid), 0 .. n - 1.

    Returns
    -------
    ExportSource
        the source of every export.

    Raises
    ------
    ValueError
        a result of another kind, a parameter file without speeds, a result of several wheels without
        ``wheel``, or a speed list beside a result.
    FileNotFoundError
        no file at ``result`` or ``config``.
    """
    from .._config_io import load_parameters

    name = "the dataset given" if isinstance(result, xr.Dataset) else "the parameters given"
    folder = os.getcwd()
    if isinstance(result, (str, os.PathLike)):
        path = Path(result)
        name, folder = str(result), str(path.resolve().parent)
        if path.suffix.lower() == ".toml":
            result = load_parameters(path)
        else:
            from ..io import read_dataset

            result = read_dataset(path)
    if isinstance(config, (str, os.PathLike)):
        config_name = str(config)
        config = load_parameters(config)
    else:
        config_name = "the parameters given" if config is not None else ""
    if isinstance(result, Parameters):
        if speeds_rpm is None or len(speeds_rpm) == 0:
            raise InputError(f"{name} is a parameter file: give the speeds to export it at (--speeds S1,S2,...)")
        if config is not None:
            raise InputError(f"{name} is a parameter file already: drop --config {config_name}")
        provenance = _common(name, speeds_rpm, {"wheel": name, "parameters_sha256": _parameters_digest(result)})
        provenance["model_version"] = f"mwa_kernels {__version__}"
        return ExportSource(result, None, np.asarray(speeds_rpm, float), provenance)
    if not isinstance(result, xr.Dataset):
        raise InputError(f"result is a {type(result).__name__}: must be a result file, a Dataset or Parameters")
    if speeds_rpm is not None:
        raise InputError(f"{name} is a result: its speeds are its own (drop --speeds)")
    if _is_runup(result):
        model = fit_disturbance_model(result)
    elif is_disturbance_model(result):
        model = DisturbanceModel(result)
    else:
        raise InputError(
            f"{name} is neither a run-up result (mwa run: peak_amplitude over config) nor a disturbance model "
            "(mwa disturbance --dataset): nothing to export"
        )
    if model.n_wheels > 1 and wheel is None:
        raise InputError(
            f"{name} holds {model.n_wheels} wheels: name the one to export (--wheel 0 .. {model.n_wheels - 1})"
        )
    if wheel is not None and not (isinstance(wheel, (int, np.integer)) and 0 <= wheel < model.n_wheels):
        raise InputError(f"--wheel = {wheel!r} is out of range: must be 0 .. {model.n_wheels - 1}")
    if model.n_wheels > 1:
        configs = np.flatnonzero(model.dataset["config_wheel"].values == wheel)
        configs = model.dataset["config"].values[configs] if "config" in model.dataset.coords else configs
        model = model.wheel(int(wheel))
    else:
        configs = model.dataset["config"].values if "config" in model.dataset.coords else np.zeros(1, int)
    attrs = model.dataset.attrs
    if config is not None:
        params, wheel_name = config, config_name
    elif attrs.get("study_file"):
        params, wheel_name = _study_wheel(model.dataset, folder, configs)
    else:
        params, wheel_name = None, ""
    label = str(attrs.get("wheel", ""))
    extra = {
        "wheel": ", ".join(x for x in (wheel_name, label) if x) or "not stated (give --config WHEEL.toml)",
        "study_name": attrs.get("study_name", ""),
        "model_version": f"mwa_kernels {attrs['package_version']}" if attrs.get("package_version") else "",
        "git_commit": attrs.get("git_commit", ""),
        "formulation": attrs.get("formulation", ""),
        "parameters_sha256": _parameters_digest(params) if params is not None else "",
    }
    speeds = np.asarray(model.dataset["speed_rpm"].values, float)
    speeds = speeds[np.isfinite(speeds) & (speeds > 0)]
    return ExportSource(params, model, speeds, _common(name, speeds, extra))
