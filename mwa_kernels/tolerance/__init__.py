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

A design runs in stages, each module handing its product to the next (``design_tolerance``, _design.py):
the ``[tolerance]`` table read into a ToleranceSpec (_spec.py), the gains read against the requirement
(Coverage, _coverage.py), the wheels drawn (UnitDraws, _draw.py), their first-order line model
(LineModel, _line_model.py), the search along every tolerance direction (Search, _search.py), the
harmonic-balance and time-integrator verification (Verification, _verify.py, through the hooks of
_verifiers.py) and the result (ToleranceResult, _assemble.py, _result.py). The gains a design reads
come from _gains.py; the binomial bound on P(exceed) from _binomial.py, the channels from _channels.py.

``design_tolerance(spec, gains, verify=...)`` -> ToleranceResult (``.dataset``, ``.summary()``,
``.plot(ax=)``); ``load_tolerance_study(path)`` reads the ``[tolerance]`` table of a study file;
``gains_table`` / ``gains_text`` give the gain table per micrometre of waviness.
"""

from ._binomial import binomial_interval, upper_bound
from ._channels import CHANNEL_NAMES, COMBINED_CHANNELS, semi_major
from ._coverage import check_gains
from ._design import design_tolerance
from ._draw import UnitDraws, draw_units
from ._gains import compute_gains, gains_table, gains_text, spec_gains
from ._line_model import LineModel, build_line_model
from ._result import ToleranceResult
from ._search import bisect_scale, directions, pareto_mask
from ._spec import (
    Requirement,
    ToleranceSpec,
    ToleranceVariable,
    load_tolerance_study,
    parse_tolerance,
    parse_tolerance_study,
)
from ._verifiers import Verifier, integrator_verifier, steady_verifier
from ._verify import hb_margins, integrator_check, verify_answer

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
