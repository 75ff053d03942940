"""``mwa lines RESULT.nc`` (issue 20, section 4): the line amplitudes of a study result at chosen speeds, as
a table and as CSV, from a response and a lines study as ``mwa run`` writes them; it never writes its
input."""

import numpy as np
import pytest

from mwa_kernels._cli_lines import COLUMNS
from mwa_kernels.cli import main
from mwa_kernels.io import read_dataset, read_table

# the paper's phase convention: an inner order 3 makes IF_2 in the lateral forces, beside the imbalance's
# Omega; 20 ms after 10 ms of settling
_STUDY = """
[study]
name = "{name}"
analysis = "{analysis}"
[base.model]
waviness_phase = "paper"
[base.waviness]
inner_radial = [{{order = 3, amplitude = 1e-7}}]
[simulation]
t_end = 0.03
settle = 0.01
[spectrum]
max_frequency = 600.0
natural_frequencies = false
{extra}
[design]
kind = "grid"
[[design.input]]
path = "operation.speed_rpm"
values = {speeds}
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """{analysis: path} of a response study at 3000 and 5000 rpm and a lines study at 5000 rpm."""
    folder = tmp_path_factory.mktemp("lines")
    out = {}
    for analysis, speeds, extra in (
        ("response", [3000.0, 5000.0], ""),
        ("lines", [5000.0], "[harmonic_balance]\nverify = 0\n"),
    ):
        study = folder / f"{analysis}.toml"
        study.write_text(_STUDY.format(name=analysis, analysis=analysis, extra=extra, speeds=speeds))
        out[analysis] = folder / f"{analysis}.nc"
        assert main(["-q", "run", str(study), "-o", str(out[analysis])]) == 0
    return out


def rows(text):
    """{(speed line, line name): [name, frequency, amplitude, above floor, resolved]} of the table's line
    rows (a name of lines at one frequency, "IF_1 = Omega-OF_1", has spaces)."""
    found, speed = {}, None
    for line in text.splitlines():
        if line.startswith("  ") and line.strip().endswith("rpm"):
            speed = line.strip()
        elif line.startswith("    ") and not line.strip().startswith("line "):
            fields = line.split()  # ... frequency, amplitude, dB, resolved, settled
            name = " ".join(fields[:-5])
            found[speed, name] = [name, *fields[-5:]]
    return found


def test_the_table_gives_each_line_at_the_chosen_speeds(results, mwa):
    path = results["response"]
    ds = read_dataset(path)
    code, out, err = mwa("lines", path, "--speeds", "3000,4100", "--min-db", "20")
    assert code == 0, err
    assert out.startswith("lines of the lateral force Y on the base (interface_Fy), at least 20 dB above their floor")
    table = rows(out)
    # 4100 rpm: the nearest configuration, 5000 rpm
    assert {speed for speed, _ in table} == {"3000 rpm", "5000 rpm"}
    for (speed, name), fields in table.items():
        c = 0 if speed == "3000 rpm" else 1
        one = ds.isel(config=c).sel(channel="interface_Fy", peak=name.split(" = ")[0])
        assert float(fields[1]) == pytest.approx(float(one.peak_frequency), abs=1e-3)
        assert float(fields[2]) == pytest.approx(float(one.peak_amplitude), rel=1e-3)
        assert float(fields[3]) == pytest.approx(20 * np.log10(float(one.peak_above_floor)), abs=0.05)
        assert float(fields[3]) >= 20.0 and fields[4] == ("yes" if bool(one.peak_resolved) else "no")
        # the start transient's check (a study without natural-frequency lines has none: nothing flagged)
        settled = bool(one.peak_settled) if "peak_settled" in one else True
        assert fields[5] == ("yes" if settled else "no")
    assert ("5000 rpm", "Omega") in table and ("5000 rpm", "IF_2") in table
    # chosen lines by name and pattern, the floor not applied unless asked
    code, out, _ = mwa("lines", path, "--speeds", "5000", "--lines", "IF_*", "--channel", "bearing_Fy")
    assert code == 0 and "(bearing_Fy)" in out.splitlines()[0]
    assert {name for _, name in rows(out)} == {"IF_2"}


def test_the_csv_holds_the_same_numbers_and_the_input_is_never_written(results, mwa, tmp_path):
    path = results["response"]
    ds = read_dataset(path)
    csv = tmp_path / "lines.csv"
    code, out, err = mwa("lines", path, "--csv", csv)
    assert code == 0 and out == "" and f"wrote {csv}" in err
    table = read_table(csv)
    assert list(table.columns) == list(COLUMNS) and set(table.speed_rpm) == {3000.0, 5000.0}
    assert (table.above_floor_db >= 20.0).all() and set(table.unit) == {"N"}
    for row in table.itertuples():
        one = ds.sel(config=row.config, channel="interface_Fy", peak=row.line.split(" = ")[0])
        assert row.amplitude == float(one.peak_amplitude)  # full precision
        assert row.speed_rpm == float(one.speed_rpm) and row.resolved == bool(one.peak_resolved)
    before = path.read_bytes()
    code, _, err = mwa("lines", path, "--csv", path)
    assert code == 2 and "an input of this command" in err and path.read_bytes() == before


def test_speeds_channels_and_lines_outside_the_result_are_refused(results, mwa):
    path = results["response"]
    for argv, message in (
        (["--speeds", "6000"], "--speeds 6000 rpm is not within the result's speeds (3000 to 5000 rpm)"),
        (["--channel", "interface_Fq"], "--channel 'interface_Fq' is not in this result"),
        (["--lines", "Omega,XF_*"], "--lines XF_* matches no line of this result"),
    ):
        code, out, err = mwa("lines", path, *argv)
        assert code == 2 and out == "" and message in err and len(err.strip().splitlines()) == 1


def test_a_lines_study_reads_alike(results, mwa):
    code, out, err = mwa("lines", results["lines"], "--lines", "Omega,IF_2")
    assert code == 0, err
    table = rows(out)
    assert set(table) == {("5000 rpm", "Omega"), ("5000 rpm", "IF_2")}
    assert all(fields[4] == "yes" for fields in table.values())  # a harmonic balance resolves every line
    ds = read_dataset(results["lines"]).isel(config=0).sel(channel="interface_Fy")
    assert float(table["5000 rpm", "IF_2"][2]) == pytest.approx(float(ds.peak_amplitude.sel(peak="IF_2")), rel=1e-3)
