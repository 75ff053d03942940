"""design_tolerance: a tolerance design as its stages, each handing its product to the next: the
coverage of the gains (``_coverage``), the drawn wheels (``_draw``), their line model (``_line_model``),
the search (``_search``), the verification (``_verify``) and the assembled result (``_assemble``)."""

from __future__ import annotations

import xarray as xr

from ._assemble import assemble_result, with_integrator_check
from ._coverage import cover_requirements
from ._draw import draw_units
from ._line_model import line_model
from ._result import ToleranceResult
from ._search import search_tolerances
from ._spec import ToleranceSpec
from ._verifiers import Verifier
from ._verify import integrate_answer, verify_pareto


def design_tolerance(
    spec: ToleranceSpec,
    gains: xr.Dataset,
    *,
    verify: Verifier | None = None,
    integrate: Verifier | None = None,
    base=None,
) -> ToleranceResult:
    """The largest tolerances meeting ``spec``'s requirement at first order (see the package docstring).

    Parameters
    ----------
    spec : the tolerance design (parse_tolerance / load_tolerance_study).
    gains : first-order gains (mwa_kernels.steady.first_order_gains layout) at the requirement's speeds.
    verify : the harmonic-balance hook (Verifier); None skips the verification.
    integrate : the time-integrator hook (``integrator_verifier``): the first ``spec.verify_integrator``
        wheels the harmonic balance verified at the reported answer (``ToleranceResult.best``) are run by
        the integrator and compared line by line with the harmonic balance; None skips it.
    base : the Parameters of the wheel verified (default: the study's base wheel).

    Returns
    -------
    ToleranceResult
    """
    coverage = cover_requirements(spec, gains)  # refuses a search too large for memory before drawing
    draws = draw_units(spec)
    model = line_model(spec, coverage, draws)
    search = search_tolerances(spec, model)
    checks = verify_pareto(spec, model, search, verify, base)
    result = assemble_result(spec, model, search, checks)
    best = result.best
    check = integrate_answer(spec, model, checks, best, search.binding[best].get("line", ""), integrate)
    return result if check is None else with_integrator_check(result, best, check)
