"""Running a study: its configurations in chunks through the study's analysis (the batched integrator,
the steady solvers; or one computation, the linear model of a Campbell study), each chunk reduced at
once to spectra and a peak catalogue, and everything gathered into one labelled Dataset with its
provenance. What each analysis does is its entry in study/_analyses.py: this module names none."""

from __future__ import annotations

import dataclasses
import datetime
import sys
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from .._errors import InputError
from .._params import Parameters
from .._progress import compile_phase, progress_bar
from .._status import Status
from .._version import __version__
from ..io import CONVENTIONS
from ..system import structure_attrs
from ._analyses import analysis_of
from ._design import Design, build_design
from ._spec import StudySpec
from ._window import line_catalogue, linear_modes, resolve_window


def _provenance(spec: StudySpec, design: Design, started: float | None = None) -> dict:
    """The result's provenance attributes; with ``started`` (time.monotonic() when the run began) its wall time."""
    # the package's checkout: its commit and whether tracked files differ from it (git_state)
    from ._store import git_output

    commit = git_output("rev-parse", "HEAD") or "unknown"
    changes = git_output("status", "--porcelain", "--untracked-files=no") if commit != "unknown" else None
    git_state = "unknown" if changes is None else ("modified" if changes else "clean")
    formulations = sorted({p.model.formulation for p in design.params})
    return {
        "title": f"mwa_kernels study {spec.name}",
        "summary": f"study {spec.name} of mwa_kernels: the {spec.analysis} analysis of the {spec.design} design's "
        f"{len(design.params)} wheel configurations (docs/studies.md)"
        + (f": {spec.description}" if spec.description else ""),
        "study_name": spec.name,
        "description": spec.description,
        "analysis": spec.analysis,
        "package_version": __version__,
        "git_commit": commit,
        "git_state": git_state,
        "formulation": ",".join(formulations),
        "study_file": spec.text,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "Conventions": CONVENTIONS,
        **structure_attrs(p.structure for p in design.params),
        **design.attrs,
        **({} if started is None else {"run_wall_time_s": round(time.monotonic() - started, 3)}),
    }


def _natural_frequencies(params: list[Parameters], speeds: np.ndarray, modes: int) -> np.ndarray:
    """(config, mode) damped natural frequencies [Hz] of the linearised wheel at each config's speed
    (``linear_modes``, study/_window.py); NaN where the linearisation fails."""
    return linear_modes(params, speeds, modes)[0]


def study_catalogue(
    spec: StudySpec, params: list[Parameters], *, natural: bool = True, natural_hz: np.ndarray | None = None
) -> xr.Dataset:
    """The line catalogue of the configurations ``params`` under the study's spectrum settings (the lines
    their sources can make, spectra.wheel_line_catalogue), with the linear model's natural frequencies
    when ``natural`` and spectrum.natural_frequencies ask for them (``natural_hz`` (config, mode) [Hz]:
    already computed). The one catalogue of the response and lines analyses and of the window a study needs."""
    sp = spec.spectrum
    modes = None
    if natural and sp["natural_frequencies"] and natural_hz is not None:
        modes = natural_hz
    elif natural and sp["natural_frequencies"]:
        speeds = np.array([p.operation.speed_rpm for p in params])
        modes = _natural_frequencies(params, speeds, int(spec.campbell["modes"]))
    return line_catalogue(params, sp, waviness=spec.simulation["waviness"], natural_hz=modes)


def resolve_catalogue(spec: StudySpec, design: Design) -> StudySpec:
    """``spec`` with its catalogue's orders raised to hold every first-order line of the design's sources
    (spectra.catalogue_orders over all its configurations: one catalogue for every chunk, the same on a
    resume). Derived from the study file and its design alone, so the fingerprint holds it.

    Parameters
    ----------
    spec : StudySpec
        the study.
    design : Design
        its configurations.

    Returns
    -------
    StudySpec
        the study with spectrum.inner_orders, outer_orders and spin_orders at least what its sources need.
    """
    from ..spectra import catalogue_orders

    sp = spec.spectrum
    valid = [p for c, p in enumerate(design.params) if c not in design.invalid]
    orders = catalogue_orders(valid, sp["inner_orders"], sp["outer_orders"], sp["spin_orders"])
    if all(orders[k] == sp[k] for k in orders):
        return spec
    return dataclasses.replace(spec, spectrum={**sp, **orders})


def prepare_design(spec: StudySpec, *, skip_invalid: bool = False, progress: bool = False) -> Design:
    """The study's configurations, every one validated (parameters, then the physical screen of
    study/_screen.py) before anything runs: invalid ones are an error listing them all, or with
    ``skip_invalid`` flagged in ``Design.invalid`` (they are reported and masked in the result).
    ``Design.attrs`` gets the result's fingerprint (study/_store.py: study, size, seed, software,
    precision and arch), which a resume checks. With ``progress`` the kernels the run needs are
    compiled first, named on stderr (the compile phase, _progress.py), once the parameters are valid.

    Parameters
    ----------
    spec : StudySpec
        the study.
    skip_invalid : bool
        flag invalid configurations instead of raising.
    progress : bool
        show the compile phase on stderr (the first kernel launches of this process).

    Returns
    -------
    Design
        the validated configurations with the result's fingerprint.

    Raises
    ------
    ValueError
        invalid configurations (all of them listed), unless ``skip_invalid``.
    """
    from ._design import invalid_report
    from ._screen import SCREEN_BLOCK, screen
    from ._store import fingerprint_attrs

    analysis = analysis_of(spec)
    design = build_design(spec, skip_invalid=True)
    compile_phase(analysis.kernel_sets(spec), progress)  # before the screen: its solves are the first launches
    if analysis.screen:
        design.invalid.update(
            screen(design, block=max(spec.chunk_size, SCREEN_BLOCK), waviness=spec.simulation["waviness"])
        )
    if design.invalid and not skip_invalid:
        raise InputError(invalid_report(design, nothing_ran=True))
    if analysis.check is not None:  # settings that depend on the configurations, before anything runs
        analysis.check(spec, design)
    design.attrs.update(fingerprint_attrs(spec.text, len(design.params), spec.seed, files=spec.files))
    return design


def run_chunk(spec: StudySpec, params: list[Parameters], indices: list[int], arch: str | None = None) -> xr.Dataset:
    """One chunk: the configurations ``params`` (study indices ``indices``) in one batched kernel run,
    reduced to spectra and peaks. The unit of work of every executor (its arguments pickle).

    Parameters
    ----------
    spec : StudySpec
        the study, as run_study resolves it (``resolve_catalogue``: the catalogue every chunk of the
        study shares; an unresolved spec gives this chunk the spectrum's orders as written).
    params : list of Parameters
        the chunk's wheels.
    indices : list of int
        their indices in the study.
    arch : str, optional
        the Taichi backend.

    Returns
    -------
    xarray.Dataset
        the chunk's reduced result along ``config``.
    """
    from .._runtime import ensure_runtime

    ensure_runtime(arch)
    return analysis_of(spec).run_chunk(spec, params, indices)


def out_of_memory(spec: StudySpec, exc: MemoryError) -> str:
    """What a chunk that ran out of memory was asked for: the settings that size a chunk's work in this
    analysis (its ``chunk_settings``: a response chunk's time series, a lines chunk's torus), with their
    values, and numpy's request (``exc``)."""
    settings = [f"study.chunk_size = {spec.chunk_size}", *analysis_of(spec).chunk_settings(spec)]
    detail = f"; {' '.join(str(exc).split())}" if str(exc) else ""
    return f"{spec.name}: a chunk with {', '.join(settings)}{detail}: lower them"


def chunk_members(spec: StudySpec, design: Design) -> list[list[int]]:
    """The study indices of the valid configurations in each chunk, ``spec.chunk_size`` at a time."""
    valid = [c for c in range(len(design.params)) if c not in design.invalid]
    return [valid[first : first + spec.chunk_size] for first in range(0, len(valid), spec.chunk_size)]


def _tasks(spec: StudySpec, design: Design, members: list[list[int]], arch: str | None, only=None):
    """(chunk, arguments of run_chunk) of the chunks ``only`` (default all)."""
    for chunk, indices in enumerate(members):
        if only is None or chunk in only:
            yield chunk, (spec, [design.params[c] for c in indices], indices, arch)


def _executor(workers: int | None, scheduler: str | None, bar=None):
    """The executor of the chunks: in this process (serial), or on Dask. ``bar`` (a _progress.Bar): a
    chunk run in this process moves it configuration by configuration as its integration goes (its
    ``part``); a chunk from Dask counts when it comes back."""
    from . import _execute

    if workers is None and scheduler is None:
        if bar is None or bar.disable:
            return _execute.run_serial

        def serial(function, tasks):
            def counted(*args):  # args of run_chunk: spec, params, indices, arch
                with bar.part(len(args[2])):
                    return function(*args)

            return _execute.run_serial(counted, tasks)

        return serial
    return lambda function, tasks: _execute.run_dask(function, tasks, workers=workers, scheduler=scheduler)


def run_study(
    spec: StudySpec,
    *,
    progress: bool = False,
    design: Design | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    arch: str | None = None,
) -> xr.Dataset:
    """Run ``spec`` and return its Dataset, in memory (``progress``: a progress bar with its rate and
    ETA on stderr; ``workers``/``scheduler``: run the chunks on Dask). For studies too large to hold in
    memory, and for checkpoints, use ``run_study_to_file``.

    Parameters
    ----------
    spec : StudySpec
        the study.
    progress : bool
        a progress bar (configurations done, rate, ETA) on stderr, a chunk counted configuration by
        configuration as it runs in this process, after the compile phase (prepare_design).
    design : Design, optional
        prepared configurations (default: prepare_design(spec, progress=progress)).
    workers : int, optional
        run the chunks on a local Dask cluster of this many workers.
    scheduler : str, optional
        or on an existing dask.distributed scheduler (tcp://HOST:PORT).
    arch : str, optional
        the Taichi backend ('cpu' or 'cuda').

    Returns
    -------
    xarray.Dataset
        the labelled result (docs/studies.md, The result dataset).

    Raises
    ------
    ValueError
        invalid configurations or settings, before anything runs.
    """
    started = time.monotonic()
    design = design or prepare_design(spec, progress=progress)
    spec = resolve_catalogue(spec, design)
    if spec.simulation["window"] == "separate":
        spec = resolve_window(spec, design)[0]
    analysis = analysis_of(spec)
    if not analysis.chunked:
        return _run_whole(spec, design, started)
    members = chunk_members(spec, design)
    parts = {}
    # counts the configurations that run: the invalid ones (skip_invalid) never do
    with progress_bar(sum(map(len, members)), spec.name, " configurations", progress) as bar:
        try:
            for chunk, ds in _executor(workers, scheduler, bar)(run_chunk, _tasks(spec, design, members, arch)):
                parts[chunk] = ds
                bar.update(ds.sizes["config"])
        except MemoryError as exc:
            raise MemoryError(out_of_memory(spec, exc)) from None
    ds = xr.concat(
        [parts[k] for k in sorted(parts)],
        "config",
        data_vars="minimal",
        coords="minimal",
        compat="override",
        join="override",
    )
    ds = _label(_with_invalid(ds, design), spec, design, _provenance(spec, design, started))
    if analysis.verifies(spec):  # e.g. [harmonic_balance] verify: a few configurations by the integrator
        ds = analysis.verify(ds, spec, design)
    return ds


def run_study_to_file(
    spec: StudySpec,
    output,
    *,
    progress: bool = False,
    design: Design | None = None,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    arch: str | None = None,
    names: Mapping[str, str] | None = None,
):
    """Run ``spec`` into the NetCDF file ``output`` with a checkpoint per chunk (study/_store.py):
    memory stays bounded by the chunk size, and ``resume`` after an interruption verifies the parts
    and recomputes only the chunks that did not finish (or were damaged); a finished ``output`` is
    kept when it is this computation's (its fingerprint), else refused. ``OUT.nc.lock`` keeps other
    runs off ``output`` meanwhile. Everything is validated before anything is created on disk.
    Returns the output path.

    Parameters
    ----------
    spec : StudySpec
        the study.
    output : str or os.PathLike
        the NetCDF file to write.
    progress : bool
        a progress bar (configurations done, rate, ETA) on stderr, a chunk counted configuration by
        configuration as it runs in this process, after the compile phase (prepare_design).
    design : Design, optional
        prepared configurations.
    resume : bool
        continue an interrupted run from its checkpoints.
    workers : int, optional
        local Dask workers.
    scheduler : str, optional
        an existing dask.distributed scheduler.
    arch : str, optional
        the Taichi backend.
    names : mapping, optional
        the caller's name of ``output``, ``resume``, ``workers`` and ``scheduler`` in the messages (the
        command line's ``{"output": "-o", "resume": "--resume", ...}``); None: the argument names.

    Returns
    -------
    pathlib.Path
        the output path.

    Raises
    ------
    ValueError
        invalid configurations or settings, checkpoints of another computation, a finished file of
        another computation.
    FileExistsError
        an existing checkpoint without ``resume``, or an output another run holds.
    """
    from ..io import write_dataset
    from ._execute import check_executor
    from ._lock import OutputLock
    from ._store import PartStore, check_finished, fingerprint_attrs

    check_executor(workers, scheduler, names)
    started = time.monotonic()
    design = design or prepare_design(spec, progress=progress)
    spec = resolve_catalogue(spec, design)
    if spec.simulation["window"] == "separate":
        spec = resolve_window(spec, design)[0]
    # the fingerprint under this run's arch (a design may have been prepared before it was chosen)
    design = dataclasses.replace(
        design,
        attrs={**design.attrs, **fingerprint_attrs(spec.text, len(design.params), spec.seed, arch, spec.files)},
    )
    output = Path(output)
    analysis = analysis_of(spec)
    if analysis.chunked and len(design.invalid) == len(design.params):
        raise InputError(f"{spec.name}: every configuration is invalid, nothing to run")
    members = chunk_members(spec, design) if analysis.chunked else []
    with OutputLock(output) as lock:
        for note in lock.notes:
            print(note, file=sys.stderr)
        if resume and output.is_file() and not output.with_name(output.name + ".parts").exists():
            check_finished(output, design.attrs, names)
            return output  # the run it would resume had finished: its file is whole
        if not analysis.chunked:
            return write_dataset(_run_whole(spec, design, started), output)
        # part k holds its valid configurations and the invalid ones since the previous part (and, for the
        # last, those after it), labelled, so that the file holds every configuration in order
        ends = [m[-1] for m in members[:-1]] + [len(design.params) - 1]
        rows = [np.arange(start, end + 1) for start, end in zip([0] + [e + 1 for e in ends[:-1]], ends)]
        provenance = _provenance(spec, design)  # the parts': once, a git call and a time stamp, not one per part
        store = PartStore(output, design.attrs, spec.chunk_size, [r.tolist() for r in rows], resume=resume, names=names)
        for note in store.notes:
            print(note, file=sys.stderr)
        missing = set(store.missing())

        def tasks():
            store.create()  # the parts folder appears when the first chunk is about to run, not before
            yield from _tasks(spec, design, members, arch, missing)

        done = sum(len(m) for k, m in enumerate(members) if k not in missing)
        try:
            with progress_bar(sum(len(m) for m in members), spec.name, " configurations", progress, done) as bar:
                for chunk, ds in _executor(workers, scheduler, bar)(run_chunk, tasks()):
                    store.write(chunk, _label(_with_invalid(ds, design, rows[chunk]), spec, design, provenance))
                    bar.update(ds.sizes["config"])
        except BaseException as exc:
            store.discard_if_empty()  # no chunk finished: nothing to resume, nothing to block the next run
            if isinstance(exc, MemoryError):
                raise MemoryError(out_of_memory(spec, exc)) from None
            raise
        # this run's, created now, as if it had run every chunk; the wall time is this process's (a resumed run's
        # own part of the work)
        path = store.assemble(_provenance(spec, design, started))
        store.remove()
        if analysis.verifies(spec):
            from ..io import read_dataset

            checked = analysis.verify(read_dataset(path).load(), spec, design)
            write_dataset(checked, path)
        return path


def _with_invalid(ds: xr.Dataset, design: Design, span: np.ndarray | None = None) -> xr.Dataset:
    """The configurations ``span`` (default all), the invalid ones (skipped, absent from ``ds``)
    flagged with their reason and masked."""
    span = np.arange(len(design.params)) if span is None else np.asarray(span)
    bad = np.isin(span, list(design.invalid))
    if not bad.any():
        return ds
    # a skipped configuration reads: no value (NaN), not found / not resolved, no partner, no count
    fill = {
        name: (False if v.dtype.kind == "b" else 0 if v.dtype.kind in "iu" else "" if v.dtype.kind in "UO" else np.nan)
        for name, v in ds.data_vars.items()
        if "config" in v.dims
    }
    out = ds.reindex(config=span, fill_value=fill)
    for name, coord in ds.coords.items():  # text coordinates (formulation, ...) of a skipped row: ""
        if coord.dims == ("config",) and name != "config" and coord.dtype.kind in "UO":
            values = np.where(bad, "", out[name].values.astype(object)).astype(str)
            out = out.assign_coords({name: ("config", values, coord.attrs)})
    status = out.status.values.copy()
    status[bad] = Status.INVALID
    message = np.array(out.status_message.values, dtype=object)
    for k in np.nonzero(bad)[0]:
        message[k] = f"invalid configuration, skipped: {design.invalid[int(span[k])]}"
    out["status"] = ("config", status.astype(np.int32), ds.status.attrs)
    out["status_message"] = ("config", message)
    for name in ("ball_failures", "balls_lost_contact"):
        values = out[name].values.copy()
        values[bad] = 0
        out[name] = ("config", values.astype(ds[name].dtype), ds[name].attrs)
    return out


def _label(ds: xr.Dataset, spec: StudySpec, design: Design, provenance: dict) -> xr.Dataset:
    """Inputs as coordinates along config, random waviness and ball phases as variables, the
    ``provenance`` attributes (``_provenance``)."""
    rows = np.asarray(ds.config.values)  # the labels of these configurations (a part, or all)
    coords = {}
    for name, values in design.inputs.items():
        spec_input = next(i for i in spec.inputs if i.name == name)
        attrs = {"long_name": spec_input.path}
        if values.dtype.kind in "fiu" and design.units[name] not in ("", "-"):
            attrs["units"] = design.units[name]
        coords[name] = ("config", values[rows], attrs)
    ds = ds.assign_coords(coords)
    for surface, (orders, amplitudes, phases) in design.harmonics.items():
        orders, amplitudes, phases = orders[rows], amplitudes[rows], phases[rows]
        dim = f"{surface}_harmonic"
        ds[f"{surface}_order"] = (("config", dim), orders, {"units": "1", "long_name": f"{surface} waviness orders"})
        ds[f"{surface}_amplitude"] = (
            ("config", dim),
            amplitudes,
            {"units": "m", "long_name": f"{surface} waviness amplitudes"},
        )
        ds[f"{surface}_phase"] = (("config", dim), phases, {"units": "rad", "long_name": f"{surface} waviness phases"})
        ds = ds.assign_coords(
            {
                f"{surface}_rms_amplitude": (
                    "config",
                    np.sqrt(0.5 * (amplitudes**2).sum(axis=1)),
                    {"units": "m", "long_name": f"RMS {surface} waviness"},
                )
            }
        )
    if design.ball_phases is not None:
        ds["ball_phase"] = (
            ("config", "ball"),
            design.ball_phases[rows],
            {"units": "rad", "long_name": "ball waviness phases"},
        )
    if getattr(design, "ball_sizes", None) is not None:  # design.ball_size (study/_design.py)
        ds["ball_diameter_deviation"] = (
            ("config", "ball"),
            design.ball_sizes[rows],
            {"units": "m", "long_name": "ball diameter deviations (ball-size variation)"},
        )
    ds.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))}
    ds.attrs.update(provenance)
    ds.attrs.update(
        {f"simulation_{k}": (int(v) if isinstance(v, bool) else v) for k, v in spec.simulation.items() if v is not None}
    )
    ds.attrs.update({f"spectrum_{k}": (int(v) if isinstance(v, bool) else v) for k, v in spec.spectrum.items()})
    return ds


def _run_whole(spec: StudySpec, design: Design, started: float | None = None) -> xr.Dataset:
    """The result of an analysis that is one computation (its ``whole``), with the provenance."""
    ds = analysis_of(spec).whole(spec, design)
    ds.attrs.update(_provenance(spec, design, started))
    return ds
