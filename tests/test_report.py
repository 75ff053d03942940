"""``mwa report`` and mwa_kernels.report: the self-contained HTML report of each kind of result, on small
results made here (test_disturbance's synthetic run-up with a spectrum and PSDs added, test_plotting_study's
synthetic studies, test_tolerance's synthetic gains, test_cli_identify's REPORT dataset, a six-speed Campbell
result): the page parses under a strict tag balance, every figure is an embedded PNG, nothing points outside
the file, there is no script, every number a table shows is the dataset's (its data-value, resolved through
its data-ref), the provenance is there, each kind has its sections, and the command writes the file or
refuses bad input in one line (exit 2)."""

import base64
import html
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from test_cli_identify import _report as identification_dataset
from test_disturbance import FAILED, SPEEDS
from test_plotting_study import study
from test_tolerance import CHANNELS, LIMIT, PEAKS, G, synthetic_gains

from mwa_kernels.disturbance import DisturbanceModel, fit_disturbance_model
from mwa_kernels.io import read_dataset, write, write_dataset, writer, writer_for
from mwa_kernels.linear import Campbell
from mwa_kernels.report import KINDS, report_html, result_kind, write_report
from mwa_kernels.study import tolerance_summary

PNG = b"\x89PNG\r\n\x1a\n"
VOID = {"meta", "img", "br", "hr", "link", "input", "col", "area", "base", "wbr", "source", "track", "embed"}


class Page(HTMLParser):
    """The report parsed with a strict tag balance (every element but the void ones closed, in order),
    its sections, images, links, pre blocks and table cells collected."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.stack, self.errors = [], []
        self.sections, self.ids, self.images, self.links, self.pres, self.cells = [], set(), [], [], [], []
        self.attributes, self.tags, self.body = [], set(), {}
        self._cell = self._pre = None
        self.feed(text)
        self.close()
        if self.stack:
            self.errors.append(f"unclosed at the end: {self.stack}")

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.add(tag)
        self.attributes += [(tag, k, v) for k, v in attrs.items()]
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag == "section":
            self.sections.append(attrs["id"])
        if tag == "body":
            self.body = attrs
        if tag == "img":
            self.images.append(attrs)
        if tag == "a":
            self.links.append(attrs.get("href"))
        if tag == "td":
            self._cell = {"attrs": attrs, "text": ""}
        if tag == "pre":
            self._pre = ""
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.errors.append(f"self-closing <{tag}/> in HTML")

    def handle_endtag(self, tag):
        if tag in VOID:
            self.errors.append(f"end tag of the void element {tag}")
        elif not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1] if self.stack else 'nothing'}")
        else:
            self.stack.pop()
        if tag == "td":
            self.cells.append(self._cell)
            self._cell = None
        if tag == "pre":
            self.pres.append(self._pre)
            self._pre = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell["text"] += data
        if self._pre is not None:
            self._pre += data


def _finite(values):
    values = np.asarray(values)
    return values[np.isfinite(values)] if values.dtype.kind == "f" else values


def resolve(source: dict, ds, derived: dict):
    """The number a cell's data-ref names, read here from the dataset or from the derived object its
    source names (computed here by the package's own functions)."""
    kind = source["source"]
    if kind == "dataset":
        if "attr" in source:
            value = ds.attrs[source["attr"]]
            for key in source.get("json", ()):
                value = (json.loads(value) if isinstance(value, str) else value)[key]
            return value
        if "size" in source:
            return ds.sizes[source["size"]]
        values = ds[source["var"]].values
        if "index" in source:
            return values[tuple(source["index"])]
        stat = source["stat"]
        if stat == "distinct":
            return len(set(values.tolist()))
        return getattr(_finite(values), stat)()
    if kind == "tolerance_summary":
        key = (source["peak"], source["channel"])
        if key not in derived:
            derived[key] = tolerance_summary(ds, *key)
        summary = derived[key]
        return (
            summary.attrs[source["attr"]] if "attr" in source else summary[source["var"]].values[tuple(source["index"])]
        )
    if kind == "disturbance_table":
        return derived["disturbance_table"][source["column"]].iloc[source["row"]]
    if kind == "campbell_crossings":
        if kind not in derived:
            derived[kind] = Campbell(ds).crossings()
        return derived[kind][source["row"]][source["column"]]
    raise AssertionError(f"unknown source {source}")


def _same(shown: str, value) -> bool:
    expected = float(value)
    got = float(shown)
    return (math.isnan(got) and math.isnan(expected)) or got == expected


def _text_of(number: str) -> str:
    """How the report shows the number whose repr is ``number``: an integer in full, else %.6g."""
    if re.fullmatch(r"-?\d+", number):
        return number
    value = float(number)
    return "NaN" if math.isnan(value) else format(value, ".6g")


def check_structure(text: str) -> Page:
    """The page parses, every figure is an embedded PNG, nothing points outside the file, no script."""
    page = Page(text)
    assert not page.errors, page.errors[:5]
    assert text.startswith("<!DOCTYPE html>")
    assert "script" not in page.tags and "<script" not in text.lower()
    assert not [(t, k) for t, k, _ in page.attributes if k.startswith("on")], "event handlers need JavaScript"
    for tag, key, value in page.attributes:  # nothing outside the file: only anchors and embedded images
        if key in ("src", "href", "srcset", "action", "poster", "data"):
            assert (key == "href" and value.startswith("#")) or (
                tag == "img" and key == "src" and value.startswith("data:image/png;base64,")
            ), (tag, key, value[:60])
    assert "link" not in page.tags and "@import" not in text and "url(" not in text
    assert all(href[1:] in page.ids for href in page.links), "a contents link without its section"
    for image in page.images:
        assert image["alt"].strip()
        assert base64.b64decode(image["src"].split(",", 1)[1], validate=True)[:8] == PNG
    return page


def check_page(text: str, ds, derived=None) -> Page:
    """Every check that holds for any report, and every number of its tables is the dataset's (or the
    derived table's its data-ref names); returns the parsed page."""
    page = check_structure(text)
    derived = {} if derived is None else dict(derived)  # the derived objects, each computed once
    checked = 0
    for c in page.cells:
        attrs, shown = c["attrs"], c["text"].strip()
        if "data-values" in attrs:  # a list of numbers: each is the dataset's
            values = json.loads(attrs["data-values"])
            expected = np.atleast_1d(resolve(json.loads(attrs["data-ref"]), ds, derived))
            assert len(values) == len(expected) and all(_same(v, e) for v, e in zip(values, expected)), c
            assert shown == ", ".join(_text_of(v) for v in values), c
            checked += 1
        elif "data-value" in attrs:
            expected = resolve(json.loads(attrs["data-ref"]), ds, derived)
            assert _same(attrs["data-value"], expected), (c, expected)
            assert shown == _text_of(attrs["data-value"]), c
            checked += 1
        else:  # a text cell: no number in it goes unchecked
            try:
                float(shown)
            except ValueError:
                continue
            raise AssertionError(f"a number without its data-value: {c}")
    assert checked > 0
    return page


def _with_spectrum(ds):
    """The run-up with a spectrum (a bump at each line over a floor), its frequencies, and PSDs."""
    frequency = np.arange(0.0, 1000.1, 2.0)
    line = ds["line_frequency"].values
    weight = np.exp(-0.5 * ((frequency[None, None, :] - line[:, :, None]) / 3.0) ** 2)
    weight = np.nan_to_num(weight)
    amplitude = np.nan_to_num(ds["peak_amplitude"].values)
    spectrum = 1e-6 + np.einsum("ckf,ckh->cfh", weight, amplitude)
    spectrum[FAILED] = np.nan
    density = spectrum**2 / 2.0
    cumulative = np.sqrt(np.cumsum(density, axis=1) * 2.0)
    unit = {"units_by_channel": "channel_unit"}
    return ds.assign(
        spectrum=(("config", "frequency", "channel"), spectrum, unit),
        peak_frequency=(
            ("config", "peak", "channel"),
            np.repeat(line[:, :, None], ds.sizes["channel"], 2),
            {"units": "Hz"},
        ),
        psd=(("config", "psd_frequency", "channel"), density, {"window": "hann", "bin_hz": 2.0}),
        cumulative_rms=(("config", "psd_frequency", "channel"), cumulative, unit),
        status_message=("config", np.where(ds["status"].values == 0, "converged", "stiffness singular").astype(object)),
    ).assign_coords(
        frequency=("frequency", frequency, {"units": "Hz"}),
        psd_frequency=("psd_frequency", frequency, {"units": "Hz"}),
    )


@pytest.fixture(scope="module")
def runup_result(export_runup):
    return _with_spectrum(export_runup).assign_attrs(
        title="mwa_kernels study runup_disturbance",
        analysis="response",
        design="grid",
        seed=0,
        git_state="clean",
        created="2026-01-01T00:00:00+00:00",
        run_wall_time_s=12.5,
        speeds_rpm=np.array([500.0, 5000.0]),
    )


@pytest.fixture(scope="module")
def runup_page(runup_result):
    text = report_html(runup_result, source="datasets/runup.nc")
    model = fit_disturbance_model(runup_result)
    return text, check_page(text, runup_result, {"disturbance_table": model.table()})


def test_a_runup_report_has_its_provenance_waterfalls_disturbance_model_and_psds(runup_result, runup_page):
    text, page = runup_page
    assert result_kind(runup_result) == "runup" and page.body["data-kind"] == "runup"
    assert page.sections == [
        "provenance",
        "study-file",
        "design",
        "failures",
        "waterfall",
        "disturbance",
        "psd",
        "lines",
        "summary",
        "variables",
        "attributes",
    ]
    # the provenance: package version, git state, the study file as written, the file read, the timing
    for value in ("0.0.test", "0123456789abcdef0123456789abcdef01234567", "clean", "datasets/runup.nc"):
        assert f">{value}</td>" in text, value
    assert runup_result.attrs["study_file"].rstrip() in page.pres
    assert 'data-ref="{&quot;attr&quot;: &quot;run_wall_time_s&quot;' in text
    # two waterfalls, a figure per load family, two PSDs, a spectrum: each an embedded PNG
    assert len(page.images) == 2 + 3 + 2 + 1
    assert "Not drawn" not in text
    # the failed configuration with its status and message
    failed = [c for c in page.cells if json.loads(c["attrs"].get("data-ref", "{}")).get("index") == [FAILED]]
    assert [c["text"] for c in failed] == [str(FAILED), "3", f"{SPEEDS[FAILED]:.6g}"] and "stiffness singular" in text
    # every line of the disturbance table is in the report
    table = fit_disturbance_model(runup_result).table()
    refs = [json.loads(c["attrs"]["data-ref"]) for c in page.cells if "data-ref" in c["attrs"]]
    assert {r["row"] for r in refs if r["source"] == "disturbance_table"} == set(range(len(table)))


def test_a_figure_the_result_cannot_give_is_a_note_not_a_failure(export_runup):
    # a run-up without spectra: no waterfall, no spectrum, still its disturbance model
    text = report_html(export_runup)
    page = check_page(text, export_runup, {"disturbance_table": fit_disturbance_model(export_runup).table()})
    assert text.count("Not drawn (waterfall of") == 2 and "lacks ['spectrum', 'frequency']" in html.unescape(text)
    assert len(page.images) == 3  # the model's figures
    assert "The result records no timings" in text


def _grid():
    speeds = np.repeat([3000.0, 5000.0], 3)
    imbalance = np.tile([2e-6, 5e-6, 8e-6], 2)
    ds = study(speeds, static_imbalance=imbalance, failed=(4,))
    status = np.where(ds.status.values == 0, "converged", "non-finite value in the solution").astype(object)
    return ds.assign(status_message=("config", status)).assign_attrs(
        study_name="grid", design="grid", seed=0, package_version="0.0.test"
    )


def test_a_grid_study_report_has_the_effect_of_each_input_and_the_sensitivity_map():
    ds = _grid()
    text = report_html(ds)
    page = check_page(text, ds)
    assert result_kind(ds) == "study"
    assert page.sections == [
        "provenance",
        "design",
        "failures",
        "lines",
        "sensitivity",
        "summary",
        "variables",
        "attributes",
    ]
    assert "<h3>Effect of speed_rpm</h3>" in text and "<h3>Effect of static_imbalance</h3>" in text
    assert len(page.images) == 1 + 2 + 1  # the spectrum, two effects, the map
    assert "over speed_rpm and static_imbalance" in text and "Not drawn" not in text
    assert "non-finite value in the solution" in text and "1 of the 6 configurations failed" in text


def test_a_coordinate_derived_from_an_input_is_no_comparison_of_its_own():
    # a static-eccentricity sweep with the static imbalance m_fw e it makes: one effect, no map over the two
    e = np.array([0.0, 1e-6, 2e-6, 3e-6])
    ds = study(np.full(e.size, 5000.0), static_imbalance=4.5 * e + 1e-7, failed=())
    ds = ds.assign_coords(static_eccentricity=("config", e, {"units": "m"})).assign_attrs(design="grid")
    text = report_html(ds)
    page = check_page(text, ds)
    assert text.count("<h3>Effect of") == 1 and "sensitivity" not in page.sections


def test_a_random_design_report_has_the_tolerance_statistics_of_its_strongest_lines():
    rng = np.random.default_rng(4)
    ds = study(np.full(60, 5000.0), static_imbalance=rng.uniform(1e-6, 9e-6, 60), failed=(7,))
    ds = ds.assign_attrs(design="random", seed=4)
    text = report_html(ds)
    page = check_page(text, ds)
    assert page.sections[-4:] == ["statistics", "summary", "variables", "attributes"]
    assert "sensitivity" not in page.sections  # not a grid
    assert "Effect of" not in text  # 60 values of the imbalance are no one-at-a-time comparison
    refs = [json.loads(c["attrs"]["data-ref"]) for c in page.cells if "data-ref" in c["attrs"]]
    peaks = {r["peak"] for r in refs if r["source"] == "tolerance_summary"}
    assert len(peaks) == 5 and "Omega" in peaks
    assert len(page.images) == 2  # the spectrum and the distribution of the strongest line


def test_a_campbell_report_has_the_diagram_the_modes_and_the_crossings():
    from mwa_kernels import Parameters
    from mwa_kernels.linear import linearize, modal_analysis

    ds = modal_analysis(linearize(Parameters.paper(), np.linspace(0.0, 5000.0, 6))).dataset
    text = report_html(ds, title="Campbell <paper wheel>")
    page = check_page(text, ds)
    assert result_kind(ds) == "campbell" and page.sections[1] == "campbell"
    assert "<title>Campbell &lt;paper wheel&gt;</title>" in text  # escaped, as every text
    assert len(page.images) == 1
    crossings = [json.loads(c["attrs"]["data-ref"]) for c in page.cells if "data-ref" in c["attrs"]]
    assert {r["row"] for r in crossings if r["source"] == "campbell_crossings"} == set(
        range(len(Campbell(ds).crossings()))
    )


@pytest.fixture(scope="module")
def tolerance_result():
    from mwa_kernels.tolerance import design_tolerance, parse_tolerance

    gains = synthetic_gains(
        {
            (3000.0, "inner_radial", 3, "IF_3", "interface_Fz"): G,
            (3000.0, "outer_radial", 3, "IF_3", "interface_Fz"): 2 * G,
        }
    )
    surfaces = [
        {"surface": s, "orders": [3, 3], "draw": "fixed", "tolerance_bounds": [1e-8, 1e-5]}
        for s in ("inner_radial", "outer_radial")
    ]
    spec = parse_tolerance(
        {
            "requirement": [{"lines": ["IF_*"], "channel": "interface_Fz", "limit": LIMIT}],
            "speeds_rpm": [3000.0],
            "wheels": 2000,
            "seed": 3,
            "ratio_points": 5,
            "verify_wheels": 4,
            "surface": surfaces,
        }
    )

    def balance(params):  # a harmonic balance that finds the first-order line 10 % larger
        amplitude = np.zeros((len(params), len(PEAKS), len(CHANNELS)))
        for k, p in enumerate(params):
            inner, outer = (
                sum(h.amplitude for h in getattr(p.waviness, s) if h.order == 3)
                for s in ("inner_radial", "outer_radial")
            )
            amplitude[k, PEAKS.index("IF_3"), CHANNELS.index("interface_Fz")] = 1.1 * G * (inner + 2 * outer)
        return xr.Dataset(
            {"peak_amplitude": (("config", "peak", "channel"), amplitude)}, coords={"peak": PEAKS, "channel": CHANNELS}
        )

    from mwa_kernels import Parameters

    return design_tolerance(spec, gains, verify=balance, base=Parameters()).dataset


def test_a_tolerance_report_has_the_answer_pareto_set_figures_and_verification(tolerance_result):
    ds = tolerance_result
    text = report_html(ds)
    page = check_page(text, ds)
    assert result_kind(ds) == "tolerance"
    assert page.sections[1:6] == ["answer", "requirements", "pareto", "figures", "verification"]
    assert len(page.images) == 2  # exceedance and Pareto
    assert "binding: IF_3 on interface_Fz" in page.pres[0]  # the summary
    pareto = int(ds.pareto.values.astype(bool).sum())
    # the cells of one entry each (the variables table gives ranges: stat)
    rows = [json.loads(c["attrs"]["data-ref"]) for c in page.cells if "index" in c["attrs"].get("data-ref", "")]
    assert sum(1 for r in rows if r.get("var") == "tolerance" and r["index"][1] == 0) == pareto + 1  # + the answer
    assert sum(1 for r in rows if r.get("var") == "verify_ratio_median") == int((ds.verify_wheels.values > 0).sum()) > 0


def test_an_identification_report_has_the_estimates_records_fit_and_findings():
    ds = identification_dataset().assign_attrs(
        identified_by="mwa_kernels 0.0.test identify_wheel", identification_wall_time_s=3.25, reduced_chi2=1.4
    )
    text = report_html(ds)
    page = check_page(text, ds)
    assert result_kind(ds) == "identification"
    assert page.sections[1:5] == ["estimates", "records", "fit", "findings"]
    assert len(page.images) == 1 and "run_1500rpm.csv" in text
    assert "outer_radial_6: no line above its floor" in text  # what the fit found


def test_a_disturbance_model_dataset_report_has_its_table_and_figures(runup_result):
    model = fit_disturbance_model(runup_result)
    ds = model.dataset
    text = report_html(ds)
    page = check_page(text, ds, {"disturbance_table": DisturbanceModel(ds).table()})
    assert result_kind(ds) == "disturbance_model" and "disturbance" in page.sections
    assert len(page.images) == 3 and ">runup_disturbance</td>" in text  # the run-up's provenance it keeps


def test_any_other_dataset_gets_the_generic_page_with_its_text_escaped():
    ds = xr.Dataset(
        {"x": ("t", [1.0, np.nan, 3.5], {"units": "m"}), "flag": ("t", [True, False, True])},
        coords={"t": [0, 1, 2]},
        attrs={"note": "<script>alert(1)</script> & more", "count": np.int64(7), "levels": np.array([1.5, 2.5])},
    )
    text = report_html(ds)
    page = check_page(text, ds)
    assert result_kind(ds) == "dataset" and page.sections == ["provenance", "summary", "variables", "attributes"]
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; more" in text
    for other in (xr.Dataset(), xr.Dataset({"peak_amplitude": ("peak", [1.0, 2.0])}, coords={"peak": ["a", "b"]})):
        page = check_structure(report_html(other))  # an empty dataset; lines that are no study's
        assert result_kind(other) == "dataset" and page.sections == ["provenance", "summary", "variables", "attributes"]
    assert set(KINDS) == {"runup", "study", "campbell", "tolerance", "identification", "disturbance_model", "dataset"}
    with pytest.raises(ValueError, match="ds is a dict: a report is made of an xarray.Dataset"):
        report_html({})


def test_the_html_writer_is_the_registrys(tmp_path, export_runup):
    assert writer_for(tmp_path / "r.html") is writer("html") and writer_for(tmp_path / "r.HTM") is writer("html")
    ds = xr.Dataset({"x": ("t", [1.0, 2.0])})
    path = write(ds, tmp_path / "r.html")
    assert path.read_text(encoding="utf-8") == report_html(ds)
    assert write_report(ds, tmp_path / "s.htm", title="T").read_text(encoding="utf-8") == report_html(ds, title="T")
    with pytest.raises(ValueError, match="the html writer writes an xarray.Dataset, not a dict"):
        write({}, tmp_path / "r.html")


def test_the_command_writes_the_report_and_refuses_bad_input_in_one_line(mwa, tmp_path):
    ds = _grid()
    result = tmp_path / "grid.nc"
    write_dataset(ds, result)
    out = tmp_path / "report.html"
    code, _, err = mwa("report", result, "-o", out)
    assert code == 0 and f"wrote {out}" in err
    text = out.read_text(encoding="utf-8")
    check_page(text, read_dataset(result))
    assert f">{result}</td>" in text  # the file it was read from
    small = tmp_path / "small.nc"
    write_dataset(xr.Dataset({"x": ("t", [1.0, 2.0])}), small)
    code, _, err = mwa("report", small, "-o", tmp_path / "small.html", "--title", "Small")
    assert code == 0 and "<title>Small</title>" in (tmp_path / "small.html").read_text(encoding="utf-8")
    for argv, message in (
        ((small,), "the following arguments are required: -o/--output"),  # only the files its options name
        ((result, "-o", tmp_path / "report.png"), "a report is an HTML file: name a .html (or .htm) file"),
        ((tmp_path / "missing.nc", "-o", tmp_path / "m.html"), "no such dataset"),
        ((out, "-o", out), "an input of this command"),
    ):
        code, stdout, err = mwa("report", *argv)
        assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "report.png").exists() and not (tmp_path / "m.html").exists()


def test_the_shipped_example_report_is_one_self_contained_page():
    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "report_example.html").read_text(encoding="utf-8")
    page = check_structure(text)
    assert page.body["data-kind"] == "runup" and len(page.images) == 8 and len(text) < 2_000_000
    assert (root / "docs" / "report_example.png").read_bytes()[:8] == PNG
    assert "](report_example.html)" in (root / "docs" / "report.md").read_text(encoding="utf-8")
