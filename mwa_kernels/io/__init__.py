"""Reading and writing result datasets (NetCDF); no physics here."""

from ._netcdf import append_dataset, atomic_output, dataset_summary, read_dataset, write_dataset

__all__ = ["append_dataset", "atomic_output", "dataset_summary", "read_dataset", "write_dataset"]
