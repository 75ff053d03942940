"""The ``42`` export (export/_fortytwo.py): the wheel drag-and-jitter file read back as 42 reads it, line by
line with its fscanf formats (ericstoneking/42, Source/42init.c InitWhlDragAndJitter, and the SC file's
wheel block as InitSpacecraft reads it), its harmonics applied as 42 applies them (Source/42jitter.c
WheelJitter), against the model's C_i Omega^2 and the wheel's parameters."""

import math
import re

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels.disturbance import fit_disturbance_model
from mwa_kernels.export import MARK, ExportSource, export
from mwa_kernels.export import export_source as make_source

RADIAL = ("radial_force", "radial_moment")
_DOUBLE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")  # what strtod takes of a decimal number
_LONG = re.compile(r"[+-]?\d+")


class Fscanf:
    """C's fscanf over a text, for the directives 42's readers use: a blank (skips any white space, newlines
    included), %lf, %ld, %s (each skipping white space first), %[^\\n] (one or more characters up to a newline,
    no skip) and %[\\n] (one or more newlines). Like fscanf it stops at the first directive that does not
    match. ``junk``: the size of 42's ``char junk[...]`` that %[^\\n] fills (longer text overflows it)."""

    def __init__(self, text: str, junk: int):
        self.text, self.pos, self.junk = text, 0, junk

    def _skip(self):
        while self.pos < len(self.text) and self.text[self.pos] in " \t\n\v\f\r":
            self.pos += 1

    def __call__(self, fmt: str) -> list:
        out = []
        for directive in re.findall(r" +|%lf|%ld|%s|%\[\^\\n\]|%\[\\n\]", fmt.replace("\n", "\\n")):
            if directive.isspace():
                self._skip()
                continue
            if directive in ("%lf", "%ld", "%s"):
                self._skip()
            rest = self.text[self.pos :]
            if directive == "%lf":
                m = _DOUBLE.match(rest)
            elif directive == "%ld":
                m = _LONG.match(rest)
            elif directive == "%s":
                m = re.match(r"\S+", rest)
            elif directive == "%[^\\n]":
                m = re.match(r"[^\n]+", rest)
            else:
                m = re.match(r"\n+", rest)
            if m is None:
                return out  # a matching (or input) failure ends the call
            self.pos += m.end()
            value = m.group()
            if directive == "%[^\\n]":
                assert len(value) < self.junk, f"{value!r} overflows 42's junk[{self.junk}]"
            out.append(float(value) if directive == "%lf" else int(value) if directive == "%ld" else value)
        return out


def read_whl(text: str) -> dict:
    """The file as InitWhlDragAndJitter (42init.c) reads it, call by call (junk[80]); the values as read, and
    ``end``: where 42 stops reading."""
    f = Fscanf(text, junk=80)
    line, value = "%[^\n] %[\n]", "%lf  %[^\n] %[\n]"
    title = f(line)[0]
    texts = [f(line)[0] for _ in range(3)]
    drag = [f(value) for _ in range(6)]
    texts += [f(line)[0] for _ in range(3)]
    gamma, imb_phase = f(value), f(value)
    lateral, rocking = f("%lf %lf %[^\n] %[\n]"), f("%lf %lf %[^\n] %[\n]")
    texts.append(f(line)[0])
    count = f("%ld %[^\n] %[\n]")
    assert len(count) == 2, "the number of harmonics"
    harmonics = []
    for _ in range(count[0]):
        texts.append(f(line)[0])
        n, ks, kd, phase = (f(value) for _ in range(4))
        harmonics.append({"n": n, "Ks": ks, "Kd": kd, "phase": phase, "text": texts[-1]})
    for read in (*drag, gamma, imb_phase, *(x for h in harmonics for x in (h["n"], h["Ks"], h["Kd"], h["phase"]))):
        assert len(read) == 2 and isinstance(read[0], float), read  # a value and the text fscanf needs after it
    return {
        "title": title,
        "texts": texts,
        "drag": [d[0] for d in drag],
        "gamma": gamma[0],
        "imb_phase_deg": imb_phase[0],
        "lateral": lateral[:2],
        "rocking": rocking[:2],
        "harmonics": harmonics,
        "end": f.pos,
    }


def read_sc_wheel(text: str) -> dict:
    """The SC file's wheel block of the notes as InitSpacecraft (42init.c, "Wheel Parameters") reads one
    wheel (junk[120]; the file name %s into DragJitterFileName[40])."""
    block = text.split("# ---- begin SC wheel block ----\n")[1].split("# ---- end SC wheel block ----")[0]
    f = Fscanf(block, junk=120)
    f("%[^\n] %[\n]")
    h = f("%lf %[^\n] %[\n]")
    axis = f("%lf %lf %lf %[^\n] %[\n]")
    tmax_hmax = f("%lf %lf %[^\n] %[\n]")
    j = f("%lf %[^\n] %[\n]")
    body, node = f("%ld %[^\n] %[\n]"), f("%ld %[^\n] %[\n]")
    name = f("%s %[^\n] %[\n]")
    assert len(name[0]) < 40
    return {
        "H": h[0],
        "A": axis[:3],
        "Tmax": tmax_hmax[0],
        "Hmax": tmax_hmax[1],
        "J": j[0],
        "Body": body[0],
        "Node": node[0],
        "name": name[0],
    }


def jitter(harmonic: dict, whl: dict, w: float, angle: float, dtsim: float) -> tuple[np.ndarray, np.ndarray]:
    """42jitter.c WheelJitter for one harmonic: (Fx, Fy) [N] and (Tx, Ty) [N m] in the wheel's transverse axes
    at speed ``w`` [rad/s] and wheel angle ``angle`` [rad], with 42init.c's conversions of the file's values."""
    n, ks, kd = harmonic["n"][0], harmonic["Ks"][0] * 1.0e-3 * 0.01, harmonic["Kd"][0] * 1.0e-3 * 1.0e-4
    phase, imb = math.radians(harmonic["phase"][0]), math.radians(whl["imb_phase_deg"])
    lat_w, lat_z = whl["lateral"][0] * 2 * math.pi, whl["lateral"][1]
    rock_w, rock_z = whl["rocking"][0] * 2 * math.pi, whl["rocking"][1]
    nom = n * w
    if not nom < 0.1 * 2 * math.pi / dtsim:
        return np.zeros(2), np.zeros(2)
    nom2 = nom * nom
    cos_t, sin_t = lat_w * lat_w - nom2, 2.0 * lat_z * lat_w * nom
    mr, sigma = ks * nom2 / math.hypot(cos_t, sin_t), math.atan2(-sin_t, -cos_t)
    rho = n * (angle + imb + phase)
    force = nom2 * np.array(
        [-ks * math.cos(rho) + mr * math.cos(rho - sigma), -ks * math.sin(rho) + mr * math.sin(rho - sigma)]
    )
    cos_t = rock_w * rock_w + (2.0 * whl["gamma"] - n) * n * w * w
    sin_t = 2.0 * rock_z * rock_w * nom
    ja, delta = kd * nom2 / math.hypot(cos_t, sin_t), math.atan2(-sin_t, -cos_t)
    rho = n * (angle + phase)
    torque = nom2 * np.array(
        [-kd * math.cos(rho) + ja * math.cos(rho - delta), -kd * math.sin(rho) + ja * math.sin(rho - delta)]
    )
    return force, torque


# 42's own sample wheel file (ericstoneking/42 InOut/Whl_Simple.txt at 11e3cc39), its first two harmonics:
# the reader above reads it as 42 does
WHL_SIMPLE = """\
<<<<<<<<<<<<<<  Wheel Drag and Jitter Inputs for 42  >>>>>>>>>>>>>>
*************************************************
***************  Drag Parameters  ***************
*************************************************
0.01            ! Coulomb Friction, Nm
0.015           ! Stiction, Nm
1.6E-5          ! Viscous Coefficient, Nm/(r/s)
6.28            ! Stribeck Zone, rad/sec
10.0            ! Lugre Time Constant, sec
31.4            ! Lugre Damping Zone, rad/sec
*************************************************
**************  Jitter Parameters  **************
*************************************************
0.9             ! 2*Jt/Jr Ratio (<1.0)
0.0             ! Phase of Static vs. Dyn Imbalance, deg
280.0  0.2      ! Lateral Mode Freq, Hz, Damping Ratio
80.0   0.2      ! Rocking Mode Freq, Hz, Damping Ratio
*******************  Harmonics *******************
2               ! Number of Harmonics
===================  Harmonic 0  =================
1.0             ! Harmonic Number
0.48            ! Static Imbalance, g-cm
13.7            ! Dynamic Imbalance, g-cm^2
0.0             ! Harmonic Phase Angle, deg
===================  Harmonic 1  =================
0.34            ! Harmonic Number
0.1             ! Static Imbalance, g-cm
1.0             ! Dynamic Imbalance, g-cm^2
10.0            ! Harmonic Phase Angle, deg
"""


def test_the_reader_reads_42s_own_sample_file():
    whl = read_whl(WHL_SIMPLE)
    assert whl["drag"] == [0.01, 0.015, 1.6e-5, 6.28, 10.0, 31.4]
    assert (whl["gamma"], whl["imb_phase_deg"], whl["lateral"], whl["rocking"]) == (0.9, 0.0, [280.0, 0.2], [80.0, 0.2])
    assert [[h[k][0] for k in ("n", "Ks", "Kd", "phase")] for h in whl["harmonics"]] == [
        [1.0, 0.48, 13.7, 0.0],
        [0.34, 0.1, 1.0, 10.0],
    ]
    assert whl["end"] == len(WHL_SIMPLE.rstrip("\n")) + 1  # the last fscanf's blank takes the newline


@pytest.fixture(scope="module")
def written(export_source, tmp_path_factory):
    path = tmp_path_factory.mktemp("fortytwo") / "Whl_paper.txt"
    assert export(export_source, "42", path) == (path,)
    text = path.read_text(encoding="utf-8")
    return text, read_whl(text)


def radial_lines(source):
    """{line: (h, C radial_force [kg m] or 0, C radial_moment [kg m^2] or 0)} of the model."""
    out = {}
    for row in source.model.table().itertuples(index=False):
        if row.family in RADIAL:
            h, force, moment = out.get(row.line, (row.h, 0.0, 0.0))
            out[row.line] = (h, row.C, moment) if row.family == "radial_force" else (h, force, row.C)
    return out


def test_the_file_reads_as_42_reads_it_one_harmonic_per_radial_line(written, export_source):
    text, whl = written
    lines = radial_lines(export_source)
    assert MARK in whl["title"]
    assert len(whl["harmonics"]) == len(lines) == 5  # the two axial lines are not in 42's wheel model
    hs = [h["n"][0] for h in whl["harmonics"]]
    assert hs == sorted(h for h, _, _ in lines.values())
    for harmonic in whl["harmonics"]:
        line = re.search(r"line (\S+)\)", harmonic["n"][1]).group(1)
        h, force, moment = lines[line]
        assert harmonic["n"][0] == h
        # the model's A = C Omega^2 against 42's Ks (n Omega)^2: Ks = C / h^2, in g cm and g cm^2
        assert harmonic["Ks"][0] == force * 1e5 / h**2 and harmonic["Ks"][1] == "! Static Imbalance, g-cm"
        assert harmonic["Kd"][0] == moment * 1e7 / h**2 and harmonic["Kd"][1] == "! Dynamic Imbalance, g-cm^2"
        assert harmonic["phase"][0] == 0.0 and harmonic["phase"][1] == "! Harmonic Phase Angle, deg"
    assert lines["Omega"][1] > 0 and lines["Omega"][2] > 0  # U_s and U_d share the Omega harmonic
    assert lines["IF_3"][2] == 0.0 and lines["Omega-OF_4"][1] == 0.0  # one family only: 0 for the other
    assert whl["imb_phase_deg"] == 0.0


def test_42_applies_c_omega_squared_to_each_line(written, export_source):
    """WheelJitter's force and torque of each harmonic over a turn: the model's C Omega^2, as the modes
    written are out of band (42's transmissibility 1 to 1e-6), at the lowest, a middle and the highest speed."""
    _, whl = written
    lines = radial_lines(export_source)
    top = max(h for h, _, _ in lines.values()) * export_source.max_speed_rpm / 60.0
    assert whl["lateral"][0] >= 1000 * top and whl["rocking"][0] >= 1000 * top
    dtsim = 0.5 * 0.1 / top  # 42 drops a harmonic at n Omega >= 0.2 pi / DTSIM
    for speed_rpm in (export_source.speeds_rpm[0], 2000.0, export_source.max_speed_rpm):
        w = speed_rpm * 2 * math.pi / 60.0
        for harmonic in whl["harmonics"]:
            h, force, moment = lines[re.search(r"line (\S+)\)", harmonic["n"][1]).group(1)]
            angles = np.linspace(0.0, 2 * math.pi / h, 73)
            f, t = zip(*(jitter(harmonic, whl, w, a, dtsim) for a in angles))
            assert np.linalg.norm(f, axis=1) == pytest.approx(force * w * w, rel=1e-6, abs=1e-300)
            assert np.linalg.norm(t, axis=1) == pytest.approx(moment * w * w, rel=1e-6, abs=1e-300)


def test_the_wheel_inertia_and_the_sc_file_block_are_the_parameters(written, export_source):
    text, whl = written
    wheel = export_source.params.wheel
    sc = read_sc_wheel(text)
    assert sc["J"] == wheel.flywheel_polar_inertia
    assert sc["Hmax"] == pytest.approx(
        wheel.flywheel_polar_inertia * export_source.max_speed_rpm * math.pi / 30, rel=1e-15
    )
    # 42init.c: Jt = 0.5 gamma J, the flywheel's diametral inertia
    assert whl["gamma"] == 2 * wheel.flywheel_diametral_inertia / wheel.flywheel_polar_inertia
    assert 0.5 * whl["gamma"] * sc["J"] == pytest.approx(wheel.flywheel_diametral_inertia, rel=1e-15)
    assert sc["name"] == "Whl_paper.txt" and len(sc["A"]) == 3 and (sc["Body"], sc["Node"]) == (0, 0)
    # the drag placeholders keep 42's WhlDrag finite: stiction >= Coulomb, nonzero zones and time constant
    coulomb, stiction, viscous, stribeck, lugre_period, lugre_zone = whl["drag"]
    assert stiction - coulomb >= 0 and stribeck > 0 and lugre_period > 0 and lugre_zone > 0


def test_provenance_units_and_the_warning_are_where_42_does_not_read(written, export_source):
    text, whl = written
    notes = text[whl["end"] :]
    assert MARK in text.splitlines()[0]
    for key, value in export_source.header():
        assert f"# {key}: {value}\n" in notes
    assert "model_version: mwa_kernels 0.0.test" in notes and "speeds: 40 speeds, 500 to 5000 rpm" in notes
    assert "Ks [g cm] = 1e5 C_i [kg m] / h_i^2" in notes and "Kd [g cm^2] = 1e7 C_i [kg m^2] / h_i^2" in notes
    assert "Omega in rad/s" in notes
    # the line fitted across the resonance: in the warnings below and on its harmonic's own text line
    assert "# warning: radial_force Omega+IF_2 (h = 2.2): amplified" in notes
    flagged = [h for h in whl["harmonics"] if "fitted across a resonance" in h["text"]]
    assert [h["n"][1] for h in flagged] == ["! Harmonic Number (line Omega+IF_2)"]
    assert "axial_force 2Omega (h = 2)" in notes and "axial_force BS_1 (h = 2.35)" in notes  # left out, said so


def test_sources_42_cannot_write_are_refused_before_writing(export_source, export_runup, tmp_path):
    path = tmp_path / "Whl_x.txt"
    wheel = make_source(Parameters.paper(), speeds_rpm=[1000.0, 3000.0])
    with pytest.raises(ValueError, match="--to 42 writes the harmonic disturbance model: give a run-up result"):
        export(wheel, "42", path)
    model = export_source.model.dataset.copy()
    model.attrs = {k: v for k, v in model.attrs.items() if k != "study_file"}
    with pytest.raises(ValueError, match="--to 42 needs the wheel's parameters.*--config WHEEL.toml"):
        export(make_source(model), "42", path)
    with pytest.raises(ValueError, match=r"1 to 39 ASCII characters without spaces \(40 given\)"):
        export(export_source, "42", tmp_path / ("W" * 36 + ".txt"))
    with pytest.raises(ValueError, match=r"1 to 39 ASCII characters without spaces"):
        export(export_source, "42", tmp_path / "Whl x.txt")
    axial = fit_disturbance_model(export_runup, families=("axial_force",))
    source = ExportSource(export_source.params, axial, export_source.speeds_rpm, export_source.provenance)
    with pytest.raises(ValueError, match="no radial line with C > 0.*radial_force and radial_moment lines only"):
        export(source, "42", path)
    assert list(tmp_path.iterdir()) == []
