"""Studies: a TOML file states the base wheel, the analysis and what varies; running it gives one
labelled Dataset (inputs as coordinates along ``config``, spectra and peaks as variables, status and
provenance), which the sensitivity functions reduce to maps, indices and tolerance statistics."""

from ._design import Design, apply_inputs, build_design, invalid_report
from ._execute import ExecutorLost, check_executor
from ._run import prepare_design, resolve_catalogue, run_chunk, run_study, run_study_to_file
from ._spec import StudySpec, load_study, parse_study
from ._window import needed_window, resolve_window

__all__ = [
    "Design",
    "ExecutorLost",
    "StudySpec",
    "apply_inputs",
    "build_design",
    "check_executor",
    "invalid_report",
    "load_study",
    "needed_window",
    "parse_study",
    "prepare_design",
    "resolve_catalogue",
    "resolve_window",
    "run_chunk",
    "run_study",
    "run_study_to_file",
]

# The post-processing of a result: its inputs, one-at-a-time selections, sensitivity maps and indices, tolerance statistics.
from ._sensitivity import (  # noqa: E402
    input_names,
    one_at_a_time,
    rank_correlations,
    sensitivity_map,
    sobol_indices,
    tolerance_statistics,
    tolerance_summary,
)

__all__ += [
    "input_names",
    "one_at_a_time",
    "rank_correlations",
    "sensitivity_map",
    "sobol_indices",
    "tolerance_statistics",
    "tolerance_summary",
]

# The study-file reference (docs/studies.md) and its JSON Schema (docs/study.schema.json).
from ._keys import KEYS as STUDY_KEYS  # noqa: E402
from ._keys import StudyKey  # noqa: E402
from ._keys import allowed as allowed_keys  # noqa: E402
from ._keys import required as required_keys  # noqa: E402
from ._reference import study_json_schema, study_reference_markdown  # noqa: E402

__all__ += [
    "STUDY_KEYS",
    "StudyKey",
    "allowed_keys",
    "required_keys",
    "study_json_schema",
    "study_reference_markdown",
]
