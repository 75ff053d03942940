"""Running a study: its configurations in chunks through the batched integrator (or the linear model
for a Campbell study), each chunk reduced at once to spectra and a peak catalogue, and everything
gathered into one labelled Dataset with its provenance."""

from __future__ import annotations

import dataclasses
import datetime
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from .._params import Parameters
from ..bearing import ball_kinematics
from ..kernels import _layout as L
from ._design import Design, build_design
from ._spec import StudySpec


def _provenance(spec: StudySpec, design: Design) -> dict:
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                                text=True, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    formulations = sorted({p.model.formulation for p in design.params})
    return {"title": f"mwa_kernels study {spec.name}", "study_name": spec.name, "description": spec.description,
            "analysis": spec.analysis, "package_version": __version__, "git_commit": commit,
            "formulation": ",".join(formulations), "study_file": spec.text,
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "Conventions": "CF-1.8", **design.attrs}


def _natural_frequencies(params: list[Parameters], speeds: np.ndarray, modes: int) -> np.ndarray:
    """(config, mode) damped natural frequencies [Hz] of the linearised wheel at each config's speed;
    computed once per distinct linear model (waviness and imbalance do not enter it); NaN where the
    linearisation fails."""
    from ..linear import linearize, modal_analysis

    out = np.full((len(params), modes), np.nan)
    cache: dict = {}
    for c, (p, speed) in enumerate(zip(params, speeds)):
        key = (p.replace(waviness=dataclasses.replace(p.waviness, inner_radial=(), inner_axial=(), outer_radial=(),
                                                       outer_axial=(), ball=(), ball_phase_offsets=()),
                         wheel=dataclasses.replace(p.wheel, static_imbalance=0.0, dynamic_imbalance=0.0)), float(speed))
        if key not in cache:
            try:
                f = modal_analysis(linearize(key[0], [speed])).dataset.frequency_hz.values[0]
                cache[key] = np.pad(f[:modes], (0, max(0, modes - f.size)), constant_values=np.nan)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                cache[key] = np.full(modes, np.nan)
        out[c] = cache[key]
    return out


def _reduce_chunk(response: xr.Dataset, params: list[Parameters], spec: StudySpec) -> xr.Dataset:
    """Spectra of the settled window, the line catalogue at each config's speed and the peaks found."""
    from ..spectra import amplitude_spectrum, identify_peaks, line_catalogue

    sim, sp = spec.simulation, spec.spectrum
    ok = response.status.values == L.STATUS_CONVERGED
    settled = response.channels.sel(time=slice(sim["settle"] - 1e-12, None))
    # failed (frozen) configurations are masked after the transform, not fed to it as NaN
    settled = settled.where(xr.DataArray(ok, dims="config"), 0.0)
    spectrum = amplitude_spectrum(settled, dim="time", window=sp["window"])
    spectrum = spectrum.sel(frequency=slice(None, sp["max_frequency"]))
    speeds = response.speed_rpm.values
    kin = [ball_kinematics(p.bearing, p.material, float(s)) for p, s in zip(params, speeds)]
    two_pi = 2 * np.pi
    natural = _natural_frequencies(params, speeds, int(spec.campbell["modes"])) if sp["natural_frequencies"] else None
    lines = line_catalogue(np.array([k.speed for k in kin]) / two_pi, np.array([k.cage_speed for k in kin]) / two_pi,
                           np.array([k.spin_speed for k in kin]) / two_pi, inner_orders=sp["inner_orders"],
                           outer_orders=sp["outer_orders"], spin_orders=sp["spin_orders"],
                           combinations=sp["combinations"], natural_hz=natural)
    lines = lines.assign_coords(config=response.config.values) if "config" in lines.dims else lines
    peaks = identify_peaks(spectrum, lines)
    rms = settled.std("time")
    out = xr.Dataset({"spectrum": spectrum, "rms": rms}).merge(peaks).merge(lines)
    keep = ["status", "status_message", "ball_failures", "balls_lost_contact"]
    out = out.assign({k: response[k] for k in keep})
    mask = xr.DataArray(ok, dims="config", coords={"config": response.config.values})
    for name in ("spectrum", "rms", "peak_amplitude", "peak_frequency", "peak_floor", "peak_above_floor"):
        if name in out:
            out[name] = out[name].where(mask)
    out["rms"].attrs = {"long_name": "RMS of the settled window (mean removed)",
                        "units": response.channels.attrs.get("units", "N, N m")}
    if sim["keep_time_series"]:
        out["channels"] = response.channels
    return out


def run_study(spec: StudySpec, *, progress: bool = False, design: Design | None = None) -> xr.Dataset:
    """Run ``spec`` and return its Dataset (``progress``: a progress line with an ETA on stderr)."""
    design = design or build_design(spec)
    if spec.analysis == "campbell":
        return _run_campbell(spec, design)
    from ..dynamics import simulate

    n = len(design.params)
    sim = spec.simulation
    parts = []
    started = time.perf_counter()
    for first in range(0, n, spec.chunk_size):
        chunk = list(range(first, min(first + spec.chunk_size, n)))
        params = [design.params[c] for c in chunk]
        response = simulate(params, t_end=sim["t_end"], dt=sim["dt"], sample_rate=sim["sample_rate"],
                            waviness=sim["waviness"], inner_solves=sim["inner_solves"])
        response = response.assign_coords(config=np.array(chunk))
        parts.append(_reduce_chunk(response, params, spec))
        if progress:
            done = chunk[-1] + 1
            elapsed = time.perf_counter() - started
            print(f"\r{spec.name}: {done}/{n} configurations, {elapsed:7.1f} s elapsed, "
                  f"ETA {elapsed / done * (n - done):7.1f} s", end="", file=sys.stderr, flush=True)
    if progress:
        print(file=sys.stderr)
    ds = xr.concat(parts, "config", data_vars="minimal", coords="minimal", compat="override", join="override")
    return _label(ds, spec, design)


def _label(ds: xr.Dataset, spec: StudySpec, design: Design) -> xr.Dataset:
    """Inputs as coordinates along config, random waviness and ball phases as variables, provenance."""
    coords = {}
    for name, values in design.inputs.items():
        spec_input = next(i for i in spec.inputs if i.name == name)
        attrs = {"long_name": spec_input.path}
        if values.dtype.kind in "fiu" and design.units[name] not in ("", "-"):
            attrs["units"] = design.units[name]
        coords[name] = ("config", values, attrs)
    ds = ds.assign_coords(coords)
    for surface, (orders, amplitudes, phases) in design.harmonics.items():
        dim = f"{surface}_harmonic"
        ds[f"{surface}_order"] = (("config", dim), orders, {"units": "1", "long_name": f"{surface} waviness orders"})
        ds[f"{surface}_amplitude"] = (("config", dim), amplitudes, {"units": "m", "long_name": f"{surface} waviness amplitudes"})
        ds[f"{surface}_phase"] = (("config", dim), phases, {"units": "rad", "long_name": f"{surface} waviness phases"})
        ds = ds.assign_coords({f"{surface}_rms_amplitude": ("config", np.sqrt(0.5 * (amplitudes**2).sum(axis=1)),
                                                            {"units": "m", "long_name": f"RMS {surface} waviness"})})
    if design.ball_phases is not None:
        ds["ball_phase"] = (("config", "ball"), design.ball_phases, {"units": "rad", "long_name": "ball waviness phases"})
    ds.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))}
    ds.attrs.update(_provenance(spec, design))
    ds.attrs.update({f"simulation_{k}": (int(v) if isinstance(v, bool) else v) for k, v in spec.simulation.items()})
    ds.attrs.update({f"spectrum_{k}": (int(v) if isinstance(v, bool) else v) for k, v in spec.spectrum.items()})
    return ds


def _run_campbell(spec: StudySpec, design: Design) -> xr.Dataset:
    from ..linear import linearize, modal_analysis

    start, stop, count = spec.campbell["speeds"]
    speeds = np.linspace(float(start), float(stop), int(count))
    campbell = modal_analysis(linearize(design.params[0], speeds))
    ds = campbell.dataset.isel(mode=slice(0, int(spec.campbell["modes"])))
    ds.attrs = {k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))}
    ds.attrs.update(_provenance(spec, design))
    return ds
