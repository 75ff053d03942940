"""Reading and writing result datasets (NetCDF), tables (CSV), profiles and measured records (io/_records.py),
and the one registry of output writers (io/_writers.py); no physics here."""

from ._netcdf import (
    append_dataset,
    append_file,
    atomic_output,
    check_target,
    dataset_summary,
    no_space,
    read_dataset,
    write_dataset,
)

__all__ = [
    "append_dataset",
    "append_file",
    "atomic_output",
    "check_target",
    "dataset_summary",
    "no_space",
    "read_dataset",
    "write_dataset",
]

from ._tables import read_table, write_table  # noqa: E402

__all__ += ["read_table", "write_table"]

from ._profiles import Profile, profile_directory, read_profile, resolve_profile_path  # noqa: E402

__all__ += ["Profile", "profile_directory", "read_profile", "resolve_profile_path"]

from ._modes import read_modes  # noqa: E402

__all__ += ["read_modes"]

from ._frf import read_frf  # noqa: E402

__all__ += ["read_frf"]

from ._cf import CONVENTIONS, string_widths  # noqa: E402

__all__ += ["CONVENTIONS", "string_widths"]

from ._checksum import file_sha256  # noqa: E402

__all__ += ["file_sha256"]

from ._writers import Writer, register_writer, write, write_figure, writer, writer_for, writers  # noqa: E402

__all__ += ["Writer", "register_writer", "write", "write_figure", "writer", "writer_for", "writers"]

from ._records import (  # noqa: E402
    RECORD_FORMATS,
    UNITS,
    read_record_columns,
    record_columns,
    record_format,
    unit_scale,
    write_record_columns,
)

__all__ += [
    "RECORD_FORMATS",
    "UNITS",
    "read_record_columns",
    "record_columns",
    "record_format",
    "unit_scale",
    "write_record_columns",
]
