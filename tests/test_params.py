"""Parameter objects and their TOML form (docs/model.md section 1, paper Tables 1-2)."""

from __future__ import annotations

import dataclasses
import math
import pickle
import tomllib

import pytest

from mwa_kernels._config_io import (
    dump_parameters,
    load_parameters,
    parameters_from_dict,
    parameters_from_toml,
    parameters_to_dict,
    parameters_to_toml,
)
from mwa_kernels._params import (
    BearingGeometry,
    Harmonic,
    Lubricant,
    Material,
    ModelOptions,
    Operation,
    Parameters,
    Waviness,
    Wheel,
)

NAN, INF = float("nan"), float("inf")


# --------------------------------------------------------------------------- defaults


def test_defaults_match_model_tables():
    p = Parameters()
    b, m, w = p.bearing, p.material, p.wheel
    assert (b.n_balls, b.ball_diameter, b.pitch_diameter) == (12, 6e-3, 31e-3)
    assert (b.contact_angle_deg, b.inner_groove_radius, b.outer_groove_radius) == (15.0, 3.1e-3, 3.1e-3)
    assert (b.raceway_control_inner, b.raceway_control_outer) == (1.0, 1.0)
    assert (m.elastic_modulus, m.poisson_ratio, m.density) == (2.075e11, 0.3, 7800.0)
    assert (p.lubricant.viscosity, p.lubricant.pressure_viscosity) == (1.2e-3, 2.2e-8)
    assert (w.flywheel_mass, w.flywheel_diametral_inertia, w.flywheel_polar_inertia) == (5.2, 3.5e-2, 7e-2)
    assert (w.static_imbalance, w.dynamic_imbalance, w.damping_coefficient) == (5e-6, 4e-6, 2e-5)
    assert (w.lower_bearing_offset, w.upper_bearing_offset) == (30e-3, 30e-3)
    assert (w.spindle_stiffness_x1, w.spindle_stiffness_x2, w.spindle_axial_stiffness) == (1e7, 6e6, 1e8)
    assert (w.bracket_mass, w.bracket_stiffness_x, w.bracket_stiffness_z) == (1.5, 1e8, 1e9)
    assert (p.operation.speed_rpm, p.operation.preload, p.operation.gravity) == (5000.0, 82.8, 9.81)
    assert p.model == ModelOptions("consistent", "geometric", "exact")


def test_the_default_wheel_has_no_waviness_and_the_geometric_convention():
    p = Parameters()
    assert p.waviness == Waviness() and p.waviness.is_smooth
    assert p.model.waviness_phase == ModelOptions().waviness_phase == "geometric"


def test_paper_is_the_default_wheel_with_the_papers_waviness_and_phase_convention():
    paper = Parameters.paper()
    assert paper.waviness == Waviness.paper_case() and paper.model.waviness_phase == "paper"
    # everything else is the default wheel's: geometry, materials, masses, imbalance, preload
    assert paper.replace(waviness=Waviness(), model=ModelOptions()) == Parameters()


def test_derived_geometry():
    b = BearingGeometry()
    c0 = math.cos(math.radians(15.0))
    assert b.ball_radius == pytest.approx(3e-3)
    assert b.contact_angle == pytest.approx(math.radians(15.0))
    assert b.gamma == pytest.approx(6e-3 * c0 / 31e-3)
    assert b.inner_raceway_diameter == pytest.approx(31e-3 - 6e-3 * c0)
    assert b.outer_raceway_diameter == pytest.approx(31e-3 + 6e-3 * c0)
    assert b.outer_groove_centre_radius == pytest.approx(15.5e-3 - 0.1e-3 * c0)
    assert b.inner_groove_offset == pytest.approx(0.1e-3)
    assert b.outer_groove_offset == pytest.approx(0.1e-3)
    assert Material().effective_modulus == pytest.approx(2.075e11 / (1 - 0.09))


def test_paper_waviness_case():
    wav = Parameters.paper().waviness
    assert wav == Waviness.paper_case()
    for surface in (wav.inner_radial, wav.outer_radial):
        assert [h.order for h in surface] == list(range(1, 13))
        assert all(h.amplitude == 1e-7 and h.phase == 0.0 for h in surface)
    assert wav.inner_axial == wav.outer_axial == wav.ball == wav.ball_phase_offsets == ()
    assert wav.max_harmonics() == 12 and not wav.is_smooth
    assert Waviness.smooth().is_smooth and Waviness.smooth().max_harmonics() == 0
    assert Waviness.paper_case(n_balls=5, amplitude=2e-7).inner_radial[-1] == Harmonic(5, 2e-7)


def test_every_field_has_unit_and_doc():
    for cls in (BearingGeometry, Material, Lubricant, Harmonic, Waviness, Wheel, Operation, ModelOptions, Parameters):
        for f in dataclasses.fields(cls):
            assert f.metadata["unit"] and f.metadata["doc"], (cls.__name__, f.name)
    units = {f.name: f.metadata["unit"] for f in dataclasses.fields(BearingGeometry)}
    assert units["contact_angle_deg"] == "deg" and units["n_balls"] == "-"
    assert {f.name: f.metadata["unit"] for f in dataclasses.fields(Operation)}["speed_rpm"] == "rpm"
    assert (
        "calibrated against Fig. 14"
        in dict((f.name, f.metadata["doc"]) for f in dataclasses.fields(Operation))["preload"]
    )


# --------------------------------------------------------------------------- validation

# (constructor, substrings the ValueError message must contain: name, value, range)
INVALID = {
    "zero ball diameter": (lambda: BearingGeometry(ball_diameter=0.0), ["ball_diameter", "= 0 m", "> 0 m"]),
    "negative ball diameter": (
        lambda: BearingGeometry(ball_diameter=-6e-3),
        ["ball_diameter = -0.006 m", "must be > 0 m"],
    ),
    "negative mass": (lambda: Wheel(flywheel_mass=-1.0), ["wheel.flywheel_mass", "-1", "> 0 kg"]),
    "zero stiffness": (lambda: Wheel(bracket_stiffness_z=0), ["bracket_stiffness_z", "0", "> 0 N/m"]),
    "zero preload": (lambda: Operation(preload=0.0), ["operation.preload", "0 N", "> 0 N"]),
    "negative imbalance": (lambda: Wheel(static_imbalance=-1e-6), ["static_imbalance", "-1e-06", ">= 0 kg m"]),
    "pitch below ball": (
        lambda: BearingGeometry(pitch_diameter=5e-3),
        ["pitch_diameter", "0.005", "> ball_diameter = 0.006 m"],
    ),
    "inner groove = r_b": (
        lambda: BearingGeometry(inner_groove_radius=3e-3),
        ["inner_groove_radius = 0.003 m", "> ball_diameter/2 = 0.003 m"],
    ),
    "outer groove < r_b": (
        lambda: BearingGeometry(outer_groove_radius=2.9e-3),
        ["outer_groove_radius", "0.0029", "> ball_diameter/2 = 0.003 m"],
    ),
    "two balls": (lambda: BearingGeometry(n_balls=2), ["n_balls = 2", "an integer >= 3"]),
    "contact angle -1": (
        lambda: BearingGeometry(contact_angle_deg=-1.0),
        ["contact_angle_deg = -1 deg", "in [0, 45) deg"],
    ),
    "contact angle 45": (
        lambda: BearingGeometry(contact_angle_deg=45.0),
        ["contact_angle_deg = 45 deg", "in [0, 45) deg"],
    ),
    "poisson 0.5": (lambda: Material(poisson_ratio=0.5), ["poisson_ratio = 0.5", "(-1, 0.5)"]),
    "speed too high": (lambda: Operation(speed_rpm=2e5), ["speed_rpm = 200000 rpm", "in [0, 100000] rpm"]),
    "nan viscosity": (lambda: Lubricant(viscosity=NAN), ["viscosity = nan Pa s", "not finite"]),
    "inf modulus": (lambda: Material(elastic_modulus=INF), ["elastic_modulus = inf Pa", "not finite"]),
    "nan phase": (lambda: Wheel(static_imbalance_phase=NAN), ["static_imbalance_phase = nan rad", "not finite"]),
    "-inf gravity": (lambda: Operation(gravity=-INF), ["gravity = -inf", "not finite"]),
    "negative amplitude": (lambda: Harmonic(order=1, amplitude=-1e-7), ["amplitude = -1e-07 m", ">= 0 m"]),
    "negative amplitude in dict": (
        lambda: Waviness(inner_radial=[{"order": 1, "amplitude": 1e-7}, {"order": 2, "amplitude": -1e-7}]),
        ["waviness.inner_radial[1].amplitude = -1e-07 m", ">= 0 m"],
    ),
    "order 0": (lambda: Harmonic(order=0, amplitude=1e-7), ["order = 0", "an integer >= 1"]),
    "nan ball offset": (
        lambda: Waviness(ball_phase_offsets=[0.0, NAN]),
        ["ball_phase_offsets[1] = nan rad", "not finite"],
    ),
    "bad formulation": (
        lambda: ModelOptions(formulation="literal"),
        ["model.formulation = 'literal'", "must be one of consistent, paper"],
    ),
    "bad hertz": (
        lambda: ModelOptions(hertz="approx"),
        ["model.hertz = 'approx'", "must be one of exact, hamrock-brewe"],
    ),
    "offsets wrong length": (
        lambda: Parameters(waviness=Waviness(ball_phase_offsets=(0.1,) * 5)),
        ["waviness.ball_phase_offsets", "5 entries", "bearing.n_balls = 12"],
    ),
    "offsets vs changed n_balls": (
        lambda: Parameters(waviness=Waviness(ball_phase_offsets=(0.1,) * 12)).with_overrides(
            {"bearing": {"n_balls": 10}}
        ),
        ["ball_phase_offsets", "12 entries", "bearing.n_balls = 10"],
    ),
    "string for float": (
        lambda: BearingGeometry(ball_diameter="6e-3"),
        ["ball_diameter = '6e-3'", "wrong type str", "real number [m]"],
    ),
    "bool for float": (lambda: Operation(preload=True), ["preload = True", "wrong type bool"]),
    "float for int": (lambda: BearingGeometry(n_balls=12.0), ["n_balls = 12.0", "an integer"]),
    "bool for int": (lambda: BearingGeometry(n_balls=True), ["n_balls = True", "wrong type bool"]),
    "dict for section": (
        lambda: Parameters(bearing={"n_balls": 12}),
        ["bearing", "wrong type dict", "BearingGeometry"],
    ),
    "string for surface": (lambda: Waviness(ball="1e-7"), ["waviness.ball", "wrong type str"]),
    "bad harmonic item": (lambda: Waviness(ball=[(1, 1e-7)]), ["waviness.ball[0]", "wrong type"]),
    "missing harmonic key": (lambda: Waviness(ball=[{"order": 1}]), ["waviness.ball[0]", "amplitude"]),
}


@pytest.mark.parametrize("make, expected", list(INVALID.values()), ids=list(INVALID))
def test_invalid_values_name_field_value_and_range(make, expected):
    with pytest.raises(ValueError) as info:
        make()
    for text in expected:
        assert text in str(info.value)


def test_accepts_ints_and_numpy_like_numbers_as_floats():
    b = BearingGeometry(contact_angle_deg=20)
    assert isinstance(b.contact_angle_deg, float) and b.contact_angle_deg == 20.0
    assert Harmonic(order=3, amplitude=0).amplitude == 0.0
    assert BearingGeometry(contact_angle_deg=0.0).contact_angle == 0.0


def test_waviness_converts_lists_and_dicts():
    wav = Waviness(ball=[{"order": 2, "amplitude": 5e-8, "phase": 0.5}, Harmonic(3, 1e-8)], ball_phase_offsets=[0, 1])
    assert wav.ball == (Harmonic(2, 5e-8, 0.5), Harmonic(3, 1e-8, 0.0))
    assert wav.ball_phase_offsets == (0.0, 1.0)
    assert isinstance(wav.ball, tuple) and isinstance(wav.ball_phase_offsets, tuple)
    assert wav.max_harmonics() == 2


# --------------------------------------------------------------------------- immutability


def test_objects_are_immutable_and_hashable():
    p = Parameters.paper()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.bearing = BearingGeometry()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.bearing.n_balls = 10
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.waviness.inner_radial[0].amplitude = 0.0
    assert hash(p) == hash(Parameters.paper())
    assert pickle.loads(pickle.dumps(p)) == p


def test_replace_and_overrides_revalidate():
    p = Parameters.paper()
    q = p.replace(operation=Operation(speed_rpm=3000.0))
    assert q.operation.speed_rpm == 3000.0 and q.bearing == p.bearing
    r = p.with_overrides({"bearing": {"n_balls": 10}, "operation": {"preload": 80}})
    assert r.bearing.n_balls == 10 and r.operation.preload == 80.0
    assert r.bearing.ball_diameter == p.bearing.ball_diameter and p.bearing.n_balls == 12
    with pytest.raises(ValueError, match="n_balls = 1 "):
        p.with_overrides({"bearing": {"n_balls": 1}})
    with pytest.raises(ValueError, match="bearng: unknown key"):
        p.replace(bearng=BearingGeometry())


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            {"bearing": {"n_ball": 10}},
            "bearing.n_ball: unknown key, did you mean 'bearing.n_balls'? (valid: n_balls, ball_diameter, ",
        ),
        ({"bearin": {"n_balls": 10}}, "bearin: unknown key, did you mean 'bearing'? (valid: bearing, material, "),
        ({"n_balls": 10}, "n_balls: unknown key, did you mean 'bearing.n_balls'? (valid: bearing, material, "),
        ({"nonsense": {}}, "nonsense: unknown key (valid: bearing, material, "),
        (
            {"waviness": {"ball": [{"ordr": 1, "amplitude": 0.0}]}},
            "waviness.ball[0].ordr: unknown key, did you mean 'waviness.ball[0].order'? (valid: order, ",
        ),
    ],
)
def test_unknown_keys_named_by_full_path(overrides, message):
    with pytest.raises(ValueError) as info:
        Parameters.paper().with_overrides(overrides)
    assert message in str(info.value)


# --------------------------------------------------------------------------- TOML


def _modified() -> Parameters:
    return Parameters.paper().with_overrides(
        {
            "bearing": {"n_balls": 10, "contact_angle_deg": 17.3},
            "material": {"poisson_ratio": 0.1 + 0.2},  # not exactly 0.3: repr must round-trip
            "waviness": {
                "inner_axial": [{"order": 10, "amplitude": 3e-8, "phase": -1.25}],
                "ball": [{"order": 2, "amplitude": 5e-8, "phase": math.pi / 3}],
                "ball_phase_offsets": [2 * math.pi * j / 10 for j in range(10)],
            },
            "wheel": {"static_imbalance": 1.2345678901234567e-5, "static_imbalance_phase": -0.7},
            "operation": {"speed_rpm": 1234.5, "gravity": 0.0},
            "model": {"formulation": "paper", "waviness_phase": "geometric", "hertz": "hamrock-brewe"},
        }
    )


@pytest.mark.parametrize(
    "params",
    [Parameters.paper(), _modified(), Parameters()],
    ids=["paper", "modified", "default"],
)
def test_toml_round_trip(params, tmp_path):
    text = parameters_to_toml(params)
    assert parameters_from_toml(text) == params
    assert parameters_from_dict(parameters_to_dict(params)) == params
    # the base must not leak in: a complete document read over another base gives the same
    assert parameters_from_toml(text, base=_modified()) == params
    path = tmp_path / "params.toml"
    dump_parameters(params, path)
    assert load_parameters(path) == params


def test_dumped_text_is_commented_with_units():
    text = parameters_to_toml(Parameters.paper())
    assert text.startswith("#")
    for section in ("bearing", "material", "lubricant", "waviness", "wheel", "operation", "model"):
        assert f"\n[{section}]" in text
    assert "ball_diameter = 0.006  # ball diameter d_b [m]" in text
    assert "contact_angle_deg = 15.0  # " in text and "[deg]" in text
    assert "[rpm]" in text and "[Pa s]" in text and "[N/m]" in text and "[kg m^2]" in text
    assert "    {order = 1, amplitude = 1e-07, phase = 0.0}," in text
    assert "ball_phase_offsets = []  # " in text
    # every key line carries a comment with a unit in brackets
    for line in text.splitlines():
        if " = " in line and not line.startswith(("#", "    {")):
            assert "  # " in line and line.rstrip().endswith("]"), line
    assert set(tomllib.loads(text)) == set(parameters_to_dict(Parameters.paper()))


def test_partial_toml_overrides_only_its_keys():
    text = """
    [bearing]
    n_balls = 10
    [operation]
    preload = 80      # an int is accepted for a float field
    [waviness]
    outer_radial = [{order = 3, amplitude = 2e-7}]
    """
    base = Parameters.paper()
    p = parameters_from_toml(text, base=base)
    assert p.bearing == dataclasses.replace(base.bearing, n_balls=10)
    assert p.operation == dataclasses.replace(base.operation, preload=80.0)
    assert p.waviness.outer_radial == (Harmonic(3, 2e-7, 0.0),)
    assert p.waviness.inner_radial == base.waviness.inner_radial  # untouched surface kept
    assert (p.material, p.lubricant, p.wheel, p.model) == (base.material, base.lubricant, base.wheel, base.model)
    assert parameters_from_toml("", base=base) == base and parameters_from_toml("") == Parameters()
    custom = base.with_overrides({"operation": {"gravity": 0.0}})
    assert parameters_from_toml("[bearing]\nn_balls = 9\n", base=custom).operation.gravity == 0.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("[bearing]\nn_ball = 10\n", "bearing.n_ball: unknown key"),
        ("[bearings]\nn_balls = 10\n", "bearings: unknown key, did you mean 'bearing'?"),
        ("n_balls = 10\n", "n_balls: unknown key"),
        ("[bearing.extra]\nx = 1\n", "bearing.extra: unknown key"),
        (
            "[waviness]\nball = [{order = 1, amplitude = 0.0, phaze = 1.0}]\n",
            "waviness.ball[0].phaze: unknown key, did you mean 'waviness.ball[0].phase'?",
        ),
        ("[bearing]\nball_diameter = -6e-3\n", "bearing.ball_diameter = -0.006 m is out of range"),
        ("[model]\nformulation = 'exact'\n", "model.formulation = 'exact'"),
        ("[bearing\nn_balls = 10\n", "invalid TOML"),
        ("[bearing]\nn_balls = \n", "invalid TOML"),
    ],
)
def test_bad_toml_rejected(text, message):
    with pytest.raises(ValueError) as info:
        parameters_from_toml(text)
    assert message in str(info.value)


def test_smooth_key_sets_aside_the_waviness_and_the_imbalance_only():
    import dataclasses as dc

    from mwa_kernels import Parameters, Waviness

    p = Parameters.paper()
    other = p.replace(
        waviness=Waviness.smooth(),
        wheel=dc.replace(p.wheel, static_imbalance=1e-5, dynamic_imbalance_phase=0.4),
    )
    assert p.smooth_key() == other.smooth_key() and hash(p.smooth_key()) == hash(other.smooth_key())
    assert p.with_values("operation", preload=90.0).smooth_key() != p.smooth_key()
    assert p.with_values("wheel", flywheel_mass=5.0).smooth_key() != p.smooth_key()
    smooth = p.smooth_wheel()
    assert smooth.waviness.is_smooth and smooth.smooth_key() == p.smooth_key()
    assert all(getattr(smooth.wheel, f) == 0.0 for f in Parameters.IMBALANCE_FIELDS)
