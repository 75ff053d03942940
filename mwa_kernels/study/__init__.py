"""Studies: a TOML file states the base wheel, the analysis and what varies; running it gives one
labelled Dataset (inputs as coordinates along ``config``, spectra and peaks as variables, status and
provenance), which the sensitivity functions reduce to maps, indices and tolerance statistics."""

from ._design import Design, apply_inputs, build_design
from ._run import run_study
from ._spec import StudySpec, load_study, parse_study

__all__ = ["Design", "StudySpec", "apply_inputs", "build_design", "load_study", "parse_study", "run_study"]
