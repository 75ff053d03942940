"""The analyses a study runs are entries of one registry (study/_analyses.py): every analysis and method the
study file allows has its entry, the runner dispatches through it (a new analysis is one entry), and each
entry's declared variables are what its results hold."""

import dataclasses

import numpy as np
import pytest
import xarray as xr

from mwa_kernels.study import _analyses, parse_study, run_study
from mwa_kernels.study._analyses import STATUS_VARIABLES, Analysis, analyses, analysis, analysis_of, register
from mwa_kernels.study._keys import ANALYSES, key

SPEEDS = """
[study]
name = "{name}"
wheel = "paper"
analysis = "{analysis}"
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = [3000.0, 5000.0]
"""
LINES = SPEEDS + '[harmonic_balance]\nmethod = "{method}"\nverify = {verify}\n'


def test_every_analysis_and_method_the_study_file_allows_has_its_entry():
    methods = key("harmonic_balance", "method").choices
    registered = {(a.name, a.method) for a in analyses()}
    wanted = {(name, None) for name in ANALYSES if name != "lines"} | {("lines", m) for m in methods}
    assert registered == wanted


def test_a_study_picks_its_entry_by_its_analysis_and_method():
    response = analysis_of(parse_study(SPEEDS.format(name="r", analysis="response")))
    assert response is analysis("response") and response.chunked and response.windowed and response.screen
    assert response.kernel_sets(parse_study(SPEEDS.format(name="r", analysis="response")))[1].startswith("integrator")
    balance = parse_study(LINES.format(name="l", analysis="lines", method="harmonic_balance", verify=0))
    first = parse_study(LINES.format(name="l", analysis="lines", method="first_order", verify=2))
    assert analysis_of(balance).method == "harmonic_balance" and analysis_of(balance).check is not None
    assert analysis_of(first).method == "first_order" and analysis_of(first).check is None
    # only a verification integrates in time in a lines study
    assert analysis_of(balance).kernel_sets(balance) == ("load_distribution",)
    assert len(analysis_of(first).kernel_sets(first)) == 2 and analysis_of(first).verifies(first)
    campbell = analysis("campbell")
    assert not campbell.chunked and campbell.whole is not None and not campbell.windowed


def test_an_unknown_analysis_or_method_names_the_registered_ones():
    with pytest.raises(ValueError, match=r"study\.analysis = 'identification' is not an analysis: must be one of"):
        analysis("identification")
    with pytest.raises(ValueError, match=r"harmonic_balance\.method = 'exact' is not a method of the lines analysis"):
        analysis("lines", "exact")


def test_an_entry_is_refused_twice_and_must_say_how_it_runs():
    with pytest.raises(ValueError, match="registered already"):
        register(analysis("response"))
    with pytest.raises(TypeError, match="solve and reduce"):
        Analysis("x", "y", solve=lambda *a: None)
    with pytest.raises(TypeError, match="solve and reduce"):
        Analysis("x", "y", solve=lambda *a: None, reduce=lambda *a: None, whole=lambda *a: None)
    with pytest.raises(TypeError, match="method_key"):
        Analysis("x", "y", method="m", whole=lambda *a: None)


def _toy_solve(spec, params, indices):
    return np.array([p.operation.speed_rpm for p in params])


def _toy_reduce(speeds, spec, params, indices):
    n = len(indices)
    return xr.Dataset(
        {
            "speed_squared": ("config", speeds**2, {"units": "rpm2"}),
            "status": ("config", np.zeros(n, np.int32)),
            "status_message": ("config", np.array(["converged"] * n, dtype=object)),
            "ball_failures": ("config", np.zeros(n, np.int64)),
            "balls_lost_contact": ("config", np.zeros(n, np.int64)),
        },
        coords={"config": np.asarray(indices)},
    )


def test_a_new_analysis_is_one_entry_the_runner_dispatches_to(monkeypatch):
    monkeypatch.setattr(_analyses, "_REGISTRY", dict(_analyses._REGISTRY))
    toy = register(
        Analysis(
            "toy",
            "the speed squared",
            solve=_toy_solve,
            reduce=_toy_reduce,
            variables=("speed_squared", *STATUS_VARIABLES),
        )
    )
    spec = dataclasses.replace(parse_study(SPEEDS.format(name="t", analysis="response")), analysis="toy", chunk_size=1)
    assert analysis_of(spec) is toy
    ds = run_study(spec)
    assert list(ds.speed_squared.values) == [9e6, 25e6] and list(ds.speed_rpm.values) == [3000.0, 5000.0]
    assert ds.attrs["analysis"] == "toy"
    assert set(toy.variables) <= set(ds.data_vars)


@pytest.mark.parametrize(
    "text",
    [
        LINES.format(name="fo", analysis="lines", method="first_order", verify=0),
        '[study]\nname = "c"\nanalysis = "campbell"\n[campbell]\nspeeds = [0.0, 5000.0, 3]\nmodes = 4\n',
    ],
    ids=["first_order", "campbell"],
)
def test_an_entry_declares_the_variables_its_results_hold(text):
    spec = parse_study(text)
    entry = analysis_of(spec)
    ds = run_study(spec)
    assert set(entry.variables) <= set(ds.data_vars)
    assert set(ds.data_vars) <= set(entry.variables) | set(entry.optional_variables)
