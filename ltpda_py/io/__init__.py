"""Storage and export: netCDF files, scripts, graphs."""

from . import methods as methods  # attaches graph/to_script/... to History
from .netcdf import load, read_blob, save

__all__ = ["save", "load", "read_blob"]
