"""The harmonic balance against the time integrator, line by line, on the paper's 5000 rpm case (both
formulations, both phase conventions) and on random wheels. The integrator's lines are stored in
tests/steady_reference.json (benchmarks/steady_accuracy.py: settle 1 s, a 2 s window, dt = 2.5e-5 s,
converged inner solves, analyse_lines with the natural-frequency lines and every waviness order
catalogued), so this test runs only the harmonic balance."""

import json
from pathlib import Path

import numpy as np
import pytest

from mwa_kernels import Parameters
from mwa_kernels._params import Harmonic, Waviness

REFERENCE = json.loads((Path(__file__).parent / "steady_reference.json").read_text())


def _params(case):
    p = (
        Parameters.paper()
        .with_values("operation", speed_rpm=case["speed_rpm"])
        .with_values("model", formulation=case["formulation"], waviness_phase=case["waviness_phase"])
    )
    if "waviness" in case:
        p = p.replace(
            waviness=Waviness(
                **{s: tuple(Harmonic(int(n), a, ph) for n, a, ph in h) for s, h in case["waviness"].items()}
            )
        )
    return p


def _deviations(cases):
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
    from steady_accuracy import catalogue

    from mwa_kernels.steady import harmonic_balance, steady_lines

    params = [_params(c) for c in cases]
    lines = catalogue(params)
    asked = (
        np.isin(lines.peak_kind.values, ("natural", "extra"), invert=True)
        & (lines.peak_spin_order.values == 0)
        & np.isfinite(lines.line_frequency.values).any(axis=0)
    )
    lattice = np.stack([lines[k].values for k in ("peak_cage_order", "peak_outer_order")], axis=1)[asked]
    state = harmonic_balance(params, lattice=lattice)
    assert (state.status == 0).all()
    out = steady_lines(state, lines)
    result = []
    for c, case in enumerate(cases):
        amp = out.peak_amplitude.isel(config=c)
        dev = np.array(
            [amp.sel(peak=x["peak"], channel=x["channel"]).item() / x["integrator"] - 1 for x in case["lines"]]
        )
        above = np.array([x["above_floor"] for x in case["lines"]])
        result.append((case["label"], dev, above))
    return result


def _check(label, dev, above, share=0.9, largest=5e-2):
    # the integrator's own floor limits the reference: 60 dB above it every line within 0.5 %; 40 dB above
    # it ``share`` of the lines within 0.5 % (the rest within ``largest``: lines above 800 Hz, where RK4 at
    # 2.5e-5 s errs by ~1e-3, and lines next to uncatalogued neighbours), the median within 2e-3
    strong, good = above >= 1000, above >= 100
    assert strong.sum() >= 5, label
    assert np.abs(dev[strong]).max() < 5e-3, label
    assert np.mean(np.abs(dev[good]) < 5e-3) >= share, label
    assert np.abs(dev[good]).max() < largest, label
    assert np.median(np.abs(dev[good])) < 2e-3, label


PAPER = [c for c in REFERENCE["cases"] if "waviness" not in c]
RANDOM = [c for c in REFERENCE["cases"] if "waviness" in c]


@pytest.mark.slow
def test_paper_case_both_formulations_and_conventions():
    assert len(PAPER) == 4
    for label, dev, above in _deviations(PAPER):
        _check(label, dev, above)


@pytest.mark.slow
def test_random_wheels():
    assert len(RANDOM) >= 4
    # 12-24 harmonics of up to 0.3 um per race: far more nonlinear than the paper's case
    for label, dev, above in _deviations(RANDOM[:4]):
        _check(label, dev, above, share=0.75, largest=0.5)
