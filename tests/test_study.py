"""Study files: validation before anything runs, the designs and their sampling (no simulation)."""

import json
import re

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels.study import build_design, parse_study

HEAD = '[study]\nname = "t"\n'
#: the paper's case as the base wheel: the designs that set its harmonics' amplitudes need them
PAPER_HEAD = '[study]\nname = "t"\nwheel = "paper"\n'


def _design(body: str, head: str = HEAD):
    return build_design(parse_study(head + body))


@pytest.mark.parametrize(
    "body, message",
    [
        ("[bogus]\nx = 1\n", "bogus: unknown key (valid: study, base, "),
        (
            "[simulation]\nt_ned = 1.0\n",
            "simulation.t_ned: unknown key, did you mean 'simulation.t_end'? (valid: t_end, ",
        ),
        ("[study2]\n", "study2: unknown key"),
        ("[simulation]\nt_end = -1.0\n", "simulation.t_end = -1 is out of range"),
        ('[simulation]\nt_end = "long"\n', "simulation.t_end = 'long' has the wrong type str: expected a number"),
        ("[simulation]\nsettle = 2.0\nt_end = 1.0\n", "simulation.settle = 2.0 s must be < t_end"),
        ("[simulation]\ndt = 2e-4\n", "simulation.dt = 0.0002 s is out of range"),
        ("[simulation]\nsample_rate = 3000.0\n", "simulation.sample_rate = 3000.0 Hz must divide"),
        ('[spectrum]\nwindow = "boxcar"\n', "spectrum.window = 'boxcar' is not valid: must be one of flattop, hann"),
        ("[spectrum]\nmax_frequency = 9000.0\n", "spectrum.max_frequency = 9000.0 Hz is above the Nyquist"),
        ("[base.operation]\npreload = -3.0\n", "base: operation.preload"),
        ("[base.wheel]\nfly_mass = 3.0\n", "base: wheel.fly_mass: unknown key, did you mean 'wheel.flywheel_mass'?"),
        ('[design]\nkind = "latin"\n', "design.kind = 'latin' is not valid"),
        (
            '[design]\nkind = "grid"\n[[design.input]]\npath = "operation.speed"\nvalues = [1.0]\n',
            "design.input[0].path = 'operation.speed': unknown key (valid in [operation]: speed_rpm",
        ),
        (
            '[design]\nkind = "grid"\n[[design.input]]\npath = "waviness.inner.amplitude"\nvalues = [1.0]\n',
            "design.input[0].path = 'waviness.inner.amplitude': waviness inputs are",
        ),
        (
            '[design]\nkind = "grid"\n[[design.input]]\npath = "operation.preload"\n',
            "design.input[0]: give exactly one of values or linspace",
        ),
        (
            '[design]\nkind = "random"\nn = 10\n[[design.input]]\npath = "operation.preload"\n'
            'distribution = {kind = "gaussian"}\n',
            "design.input[0].distribution.kind = 'gaussian' is not valid",
        ),
        (
            '[design]\nkind = "random"\nn = 10\n[[design.input]]\npath = "operation.preload"\n'
            'distribution = {kind = "normal", mean = 80.0}\n',
            "design.input[0].distribution.std: is required",
        ),
        (
            '[design]\nkind = "random"\nn = 10\n[[design.input]]\npath = "operation.preload"\n'
            'distribution = {kind = "uniform", low = 5.0, high = 1.0}\n',
            "design.input[0].distribution.high = 1.0 must be > low",
        ),
        (
            '[design]\nkind = "sobol"\n[[design.input]]\npath = "operation.preload"\nbounds = [1.0, 2.0]\n',
            "design.input: a sobol design needs at least 2 inputs",
        ),
        (
            '[design]\nkind = "zip"\n[[design.input]]\npath = "operation.preload"\nvalues = [1.0, 2.0]\n'
            '[[design.input]]\npath = "operation.speed_rpm"\nvalues = [1.0]\n',
            "a zip design needs the same number",
        ),
        (
            '[design]\nkind = "random"\n[[design.waviness]]\nsurface = "inner_radial"\ncount = 5\norders = [1, 3]\n'
            'amplitude = {kind = "uniform", low = 0.0, high = 1e-7}\n',
            "design.waviness[0].count = 5 distinct orders",
        ),
    ],
)
def test_a_bad_study_file_is_an_error_naming_the_key_path(body, message):
    with pytest.raises(
        ValueError,
        match=re.escape(message),
    ):
        parse_study(HEAD + body, "study.toml")


def test_errors_name_the_file_and_bad_toml_is_reported():
    with pytest.raises(ValueError, match=r"^my\.toml: not valid TOML"):
        parse_study("[study\n", "my.toml")
    with pytest.raises(ValueError, match=r"^my\.toml: study\.name: is required"):
        parse_study("[study]\n", "my.toml")


def test_an_impossible_configuration_is_rejected_before_anything_runs():
    # each value passes the file's checks, but a wheel built from it is invalid: the Parameters say why
    with pytest.raises(ValueError, match="contact_angle"):
        _design(
            '[design]\nkind = "grid"\n[[design.input]]\npath = "bearing.contact_angle_deg"\nvalues = [15.0, 95.0]\n'
        )


def test_grid_and_zip_designs():
    grid = _design(
        '[design]\nkind = "grid"\n[[design.input]]\npath = "operation.speed_rpm"\nvalues = [1000.0, 2000.0]\n'
        '[[design.input]]\nname = "amp"\npath = "waviness.inner_radial.amplitude"\nlinspace = [0.0, 2e-7, 3]\n',
        PAPER_HEAD,
    )
    assert len(grid.params) == 6 and grid.units == {"speed_rpm": "rpm", "amp": "m"}
    assert [p.operation.speed_rpm for p in grid.params] == [1000.0] * 3 + [2000.0] * 3
    assert [p.waviness.inner_radial[3].amplitude for p in grid.params[:3]] == [0.0, 1e-7, 2e-7]
    assert all(len(p.waviness.inner_radial) == 12 for p in grid.params)  # every harmonic's amplitude set
    order = _design(
        '[design]\nkind = "zip"\n[[design.input]]\nname = "n"\npath = "waviness.inner_radial.order"\n'
        "values = [2.0, 5.0]\n",
        PAPER_HEAD,
    )
    assert [p.waviness.inner_radial for p in order.params][1][0].order == 5
    assert len(order.params[1].waviness.inner_radial) == 1
    ecc = _design('[design]\nkind = "zip"\n[[design.input]]\npath = "wheel.static_eccentricity"\nvalues = [1e-6]\n')
    assert ecc.params[0].wheel.static_imbalance == pytest.approx(5.2e-6)


_RANDOM = (
    '[design]\nkind = "random"\nn = 4000\n'
    '[[design.input]]\npath = "operation.preload"\ndistribution = {kind = "normal", mean = 80.0, std = 5.0, low = 72.0}\n'
    '[[design.input]]\npath = "wheel.static_imbalance"\ndistribution = {kind = "lognormal", median = 5e-6, sigma = 0.3}\n'
    '[[design.waviness]]\nsurface = "outer_radial"\ncount = 3\norders = [1, 20]\n'
    'amplitude = {kind = "uniform", low = 1e-8, high = 1e-7}\n'
    '[design.ball_phases]\nkind = "uniform"\nlow = 0.0\nhigh = 6.283185307179586\n'
)


def test_random_designs_are_seeded_and_honour_their_distributions():
    a, b = _design(_RANDOM), _design(_RANDOM)
    np.testing.assert_array_equal(a.inputs["preload"], b.inputs["preload"])
    np.testing.assert_array_equal(a.harmonics["outer_radial"][0], b.harmonics["outer_radial"][0])
    other = build_design(parse_study(HEAD + _RANDOM).with_settings(seed=99))
    assert not np.array_equal(a.inputs["preload"], other.inputs["preload"])
    preload = a.inputs["preload"]
    assert preload.min() >= 72.0 and abs(np.median(preload) - 80.6) < 0.6  # truncated below 72 N: median moves up
    imbalance = a.inputs["static_imbalance"]
    assert abs(np.median(imbalance) / 5e-6 - 1) < 0.03 and abs(np.std(np.log(imbalance)) - 0.3) < 0.02
    orders, amplitudes, phases = a.harmonics["outer_radial"]
    assert orders.shape == (4000, 3) and np.all(np.diff(orders, axis=1) > 0)  # distinct, sorted
    assert orders.min() == 1 and orders.max() == 20
    assert abs(amplitudes.mean() - 5.5e-8) < 1e-9 and phases.min() >= 0 and phases.max() < 2 * np.pi
    wheel = a.params[17]
    assert [h.order for h in wheel.waviness.outer_radial] == list(orders[17])
    assert wheel.operation.preload == preload[17] and len(wheel.waviness.ball_phase_offsets) == 12
    assert a.ball_phases.shape == (4000, 12)
    small = build_design(parse_study(HEAD + _RANDOM).with_settings(n=10))
    np.testing.assert_array_equal(small.inputs["preload"], a.inputs["preload"][:10])  # same stream, prefix


def test_sobol_and_morris_designs_follow_salib():
    from SALib.sample import sobol

    body = (
        '[design]\nkind = "sobol"\nn = 8\n[[design.input]]\npath = "operation.preload"\nbounds = [60.0, 100.0]\n'
        '[[design.input]]\nname = "amp"\npath = "waviness.inner_radial.amplitude"\nbounds = [5e-8, 2e-7]\n'
    )
    d = _design(body, PAPER_HEAD)
    problem = json.loads(d.attrs["salib_problem"])
    assert problem["names"] == ["preload", "amp"] and d.attrs["design"] == "sobol"
    x = sobol.sample(problem, 8, calc_second_order=False, seed=0)
    np.testing.assert_array_equal(d.inputs["preload"], x[:, 0])
    assert len(d.params) == 8 * (2 + 2)
    m = _design(body.replace('"sobol"', '"morris"'), PAPER_HEAD)
    assert m.attrs["morris_levels"] == 4 and len(m.params) == 8 * 3


def test_the_study_wheel_is_the_default_wheel_or_the_papers_case_with_base_applied_on_it():
    assert parse_study(HEAD).base == Parameters() and parse_study(HEAD).wheel == "default"
    assert parse_study(HEAD + 'wheel = "default"\n').base == Parameters()
    paper = parse_study(PAPER_HEAD)
    assert paper.wheel == "paper" and paper.base == Parameters.paper()
    body = "[base.operation]\nspeed_rpm = 3000.0\n[base.waviness]\nouter_radial = []\n"
    on_paper = parse_study(PAPER_HEAD + body).base
    assert on_paper == Parameters.paper().with_overrides(
        {"operation": {"speed_rpm": 3000.0}, "waviness": {"outer_radial": []}}
    )
    assert len(on_paper.waviness.inner_radial) == 12 and on_paper.model.waviness_phase == "paper"
    on_default = parse_study(HEAD + body).base
    assert on_default == Parameters().with_values("operation", speed_rpm=3000.0)
    with pytest.raises(
        ValueError, match=r"^study.toml: study.wheel = 'papers' is not valid: must be one of default, paper"
    ):
        parse_study(HEAD + 'wheel = "papers"\n', "study.toml")


def test_the_study_wheel_may_be_a_parameter_file_beside_the_study(tmp_path):
    """study.wheel = "identified.toml": the file's wheel (as mwa identify writes it), relative to the study
    file, with [base] applied on it and its contents in the result's fingerprint (StudySpec.files)."""
    from mwa_kernels import dump_parameters
    from mwa_kernels.study import load_study

    measured = Parameters().with_values("operation", preload=91.5).with_values("wheel", static_imbalance=7e-6)
    (tmp_path / "wheels").mkdir()
    dump_parameters(measured, tmp_path / "wheels" / "identified.toml")
    study = tmp_path / "study.toml"
    study.write_text(HEAD + 'wheel = "wheels/identified.toml"\n[base.operation]\nspeed_rpm = 3000.0\n')
    spec = load_study(study)
    assert spec.wheel == "wheels/identified.toml"
    assert spec.base == measured.with_values("operation", speed_rpm=3000.0)
    assert str((tmp_path / "wheels" / "identified.toml").resolve()) in spec.files
    study.write_text(HEAD + 'wheel = "missing.toml"\n')
    with pytest.raises(ValueError, match=r"study.wheel = 'missing.toml': no parameter file at .*missing.toml"):
        load_study(study)
    (tmp_path / "bad.toml").write_text("[operation]\npreload = -1.0\n")
    study.write_text(HEAD + 'wheel = "bad.toml"\n')
    with pytest.raises(ValueError, match=r"study.wheel: .*bad.toml: .*preload"):
        load_study(study)


@pytest.mark.parametrize("field", ["amplitude", "phase"])
def test_an_input_setting_the_harmonics_of_a_smooth_base_surface_is_refused(field):
    body = f'[design]\nkind = "grid"\n[[design.input]]\npath = "waviness.inner_radial.{field}"\nvalues = [1e-7, 2e-7]\n'
    with pytest.raises(ValueError) as info:
        parse_study(HEAD + body, "s.toml")
    message = str(info.value)
    assert message.startswith(f"s.toml: design.input[0].path = 'waviness.inner_radial.{field}' sets the {field}")
    assert "[base.waviness]" in message and 'study.wheel = "paper"' in message
    # with harmonics to set (the paper's case, or given in [base.waviness]), or with the order varied too, it runs
    assert len(_design(body, PAPER_HEAD).params) == 2
    given = "[base.waviness]\ninner_radial = [{order = 5, amplitude = 1e-7}]\n"
    assert [p.waviness.inner_radial[0].order for p in _design(given + body).params] == [5, 5]
    order = '[[design.input]]\npath = "waviness.inner_radial.order"\nvalues = [3]\n'
    if field == "amplitude":
        assert [p.waviness.inner_radial[0].amplitude for p in _design(body + order).params] == [1e-7, 2e-7]


def test_command_line_overrides_are_checked():
    spec = parse_study(HEAD)
    with pytest.raises(ValueError, match="n = 5: only random, sobol and morris designs take a sample size"):
        spec.with_settings(n=5)
    with pytest.raises(ValueError, match="seed = -1 is out of range"):
        spec.with_settings(seed=-1)
