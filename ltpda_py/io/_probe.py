"""Probe a file the checksum does not vouch for, in a separate process.

The HDF5 library can crash or loop forever on some corrupt files (seen: a zeroed 64-byte
block in the root group's attribute heap makes reading the root attributes hang). A file whose
user-block checksum matches is what :func:`~ltpda_py.io.save` wrote and is read directly; any
other file (edited with h5py or netCDF tools, corrupt, written by format 1, foreign) is first
read completely by a child process that imports only h5py. If the child fails, crashes or
does not finish in time (:data:`TIMEOUT` s, default 15, environment variable
``LTPDA_PROBE_TIMEOUT``, plus 1 s per 10 MB), the file is refused with
:class:`~ltpda_py.FileFormatError` and this process never hands it to HDF5.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ..core.errors import FileFormatError

__all__ = ["probe", "TIMEOUT"]


def _timeout_from_env() -> float:
    try:
        return float(os.environ.get("LTPDA_PROBE_TIMEOUT", "15"))
    except ValueError:
        return 15.0


#: Base time (s) the child may take to read a file.
TIMEOUT = _timeout_from_env()

_CHILD = r"""
import sys
import h5py

def visit(obj):
    for key in obj.attrs:
        obj.attrs[key]
    if isinstance(obj, h5py.Dataset):
        obj[()]
        return
    for key in obj:
        visit(obj[key])

with h5py.File(sys.argv[1], "r") as f:
    visit(f)
"""


def probe(path: Path) -> None:
    """Read every attribute and dataset of ``path`` in a child process.

    Raises
    ------
    FileFormatError
        If the HDF5 library fails, crashes or hangs on the file.
    """
    timeout = TIMEOUT + os.path.getsize(path) / 10e6
    try:
        proc = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True,
                              timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise FileFormatError(f"{path}: corrupt (its checksum does not match, and the HDF5 library did not "
                              f"finish reading it within {timeout:.0f} s)") from None
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no message"])[-1][:300]
        how = f"crashed (signal {-proc.returncode})" if proc.returncode < 0 else f"failed: {last}"
        raise FileFormatError(f"{path}: corrupt or not an HDF5 file (its checksum does not match, and the "
                              f"HDF5 library {how})")
