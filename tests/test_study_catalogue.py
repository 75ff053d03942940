"""A study's line catalogue holds every first-order line of its sources (spectra.catalogue_orders,
study.resolve_catalogue), and its response analysis flags the lines the start transient still biases."""

import numpy as np

from mwa_kernels import Parameters
from mwa_kernels._params import Harmonic, Waviness
from mwa_kernels.spectra import catalogue_orders
from mwa_kernels.study import build_design, parse_study, resolve_catalogue, run_study

PAPER_5000 = """
[study]
name = "catalogue"
wheel = "paper"

[simulation]
t_end = 0.6
settle = 0.1

[design]
kind = "grid"

[[design.input]]
path = "operation.speed_rpm"
values = [5000.0]
"""


def test_the_orders_follow_the_sources_and_never_drop_below_the_spectrum():
    paper = Parameters.paper()  # orders 1-12 on both races: lines up to order 13
    assert catalogue_orders([paper], 12, 12, 2) == {"inner_orders": 13, "outer_orders": 13, "spin_orders": 2}
    high = Parameters().replace(
        waviness=Waviness(outer_radial=(Harmonic(20, 1e-8, 0.0),), ball=(Harmonic(5, 1e-8, 0.0),))
    )
    assert catalogue_orders([paper, high], 12, 12, 2) == {"inner_orders": 21, "outer_orders": 21, "spin_orders": 5}
    assert catalogue_orders([Parameters()], 30, 12, 2) == {"inner_orders": 30, "outer_orders": 12, "spin_orders": 2}
    spec = parse_study(PAPER_5000)
    resolved = resolve_catalogue(spec, build_design(spec))
    assert (resolved.spectrum["inner_orders"], resolved.spectrum["outer_orders"]) == (13, 13)
    assert spec.spectrum["inner_orders"] == 12  # the study as written is unchanged


def test_a_response_study_holds_the_lines_beyond_order_12_and_flags_the_unsettled_ones():
    """The paper's wheel at 5000 rpm: Omega-OF_13 (outer order 12's first-order line, 2 N at 357 Hz)
    is in the catalogue; after 0.1 s of settling the 196 Hz mode's start transient still biases IF_4
    (docs/lines.md, The start transient), which is flagged with the settling time it needs."""
    ds = run_study(parse_study(PAPER_5000))
    assert "Omega-OF_13" in ds.peak.values and "IF_13" in ds.peak.values
    omega_of_13 = ds.peak_amplitude.isel(config=0).sel(peak="Omega-OF_13", channel="bearing_Fy")
    assert float(omega_of_13) > 0.1
    settled = ds.peak_settled.isel(config=0)
    needed = ds.peak_settle_needed.isel(config=0)
    assert not bool(settled.sel(peak="IF_4")) and float(needed.sel(peak="IF_4")) > 0.1
    assert bool(settled.sel(peak="Omega"))  # the start holds the imbalance's linear response
    found = ds.peak_found.isel(config=0).values
    assert np.all(np.isfinite(needed.values[found & (ds.peak_kind.values != "natural")]))
