"""Reading and writing result datasets (NetCDF); no physics here."""

from ._netcdf import dataset_summary, read_dataset, write_dataset

__all__ = ["dataset_summary", "read_dataset", "write_dataset"]
