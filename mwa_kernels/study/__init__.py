"""Studies: a TOML file states the base wheel, the analysis and what varies; running it gives one
labelled Dataset (inputs as coordinates along ``config``, spectra and peaks as variables, status and
provenance), which the sensitivity functions reduce to maps, indices and tolerance statistics."""

from ._design import Design, apply_inputs, build_design, invalid_report
from ._run import prepare_design, run_chunk, run_study, run_study_to_file
from ._spec import StudySpec, load_study, parse_study
from ._window import needed_window, resolve_window

__all__ = ["Design", "StudySpec", "apply_inputs", "build_design", "invalid_report", "load_study", "needed_window",
           "parse_study", "prepare_design", "resolve_window", "run_chunk", "run_study", "run_study_to_file"]
