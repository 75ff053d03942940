"""Tolerance design (issue 12 part 3): the largest waviness (and imbalance) tolerances that meet a
requirement on spectral lines with probability p at confidence c.

A wheel built to tolerances T draws its waviness as the study says (amplitudes up to T on the orders
of a range, or on a count of random orders, random phases). At first order (the gains of
``mwa_kernels.steady.first_order_gains``) every line is linear in the amplitudes, so with one set of
unit draws scaled by T (common random numbers) the exceedance probability is monotone in a common
scale of the tolerances, and bisection finds exactly the largest scale whose upper confidence bound
on P(exceed) is <= 1 - p. The base wheel's own lines (its imbalance, the waviness no tolerance
replaces) add to every wheel's, which makes the margins affine in the scale: they are then evaluated
at each scale of the search (docs/model.md section 15). Several tolerances give a Pareto set over a
grid of tolerance ratios. A harmonic-balance hook verifies and corrects the answer of each Pareto point
on a sample of wheels.

``design_tolerance(spec, gains, verify=...)`` -> ToleranceResult (``.dataset``, ``.summary()``,
``.plot(ax=)``); ``load_tolerance_study(path)`` reads the ``[tolerance]`` table of a study file;
``gains_table`` / ``gains_text`` give the gain table per micrometre of waviness.
"""

from ._design import design_tolerance
from ._gains import compute_gains, gains_table, gains_text, spec_gains
from ._model import LineModel, UnitDraws, build_line_model, check_gains, draw_units, semi_major
from ._result import ToleranceResult
from ._search import binomial_interval, bisect_scale, directions, pareto_mask, upper_bound
from ._spec import (
    CHANNEL_NAMES,
    COMBINED_CHANNELS,
    Requirement,
    ToleranceSpec,
    ToleranceVariable,
    load_tolerance_study,
    parse_tolerance,
    parse_tolerance_study,
)
from ._verify import Verifier, hb_margins, integrator_check, integrator_verifier, steady_verifier, verify_answer

__all__ = [
    "CHANNEL_NAMES",
    "COMBINED_CHANNELS",
    "LineModel",
    "Requirement",
    "ToleranceResult",
    "ToleranceSpec",
    "ToleranceVariable",
    "UnitDraws",
    "Verifier",
    "binomial_interval",
    "bisect_scale",
    "build_line_model",
    "check_gains",
    "compute_gains",
    "design_tolerance",
    "directions",
    "draw_units",
    "gains_table",
    "gains_text",
    "hb_margins",
    "integrator_check",
    "integrator_verifier",
    "load_tolerance_study",
    "pareto_mask",
    "parse_tolerance",
    "parse_tolerance_study",
    "steady_verifier",
    "semi_major",
    "spec_gains",
    "upper_bound",
    "verify_answer",
]
