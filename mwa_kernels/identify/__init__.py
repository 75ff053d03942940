"""From a test campaign to a calibrated wheel (docs/identification.md): the campaign file and its records
(``read_campaign``), the lines measured in each record (``measured_lines``), and the waviness and imbalance
identified from them through the first-order gains (``identify_wheel``); synthetic campaigns made by the
integrator for tests and examples (``make_campaign``)."""

__all__: list[str] = []

from ._campaign import Campaign, Record, read_campaign  # noqa: E402

__all__ += ["Campaign", "Record", "read_campaign"]

from ._lines import CageRatioFit, SpeedEstimate, estimate_speed, fit_cage_ratio, measured_lines, record_lines  # noqa: E402

__all__ += ["CageRatioFit", "SpeedEstimate", "estimate_speed", "fit_cage_ratio", "measured_lines", "record_lines"]

from ._fit import Identification, identify_wheel  # noqa: E402

__all__ += ["Identification", "identify_wheel"]

from ._synthetic import ACCURACY_SPEEDS_RPM, TRUTH_RECORDS_FILE, example_wheels, make_campaign, settling_time  # noqa: E402

__all__ += ["ACCURACY_SPEEDS_RPM", "TRUTH_RECORDS_FILE", "example_wheels", "make_campaign", "settling_time"]
