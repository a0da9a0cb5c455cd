"""ltpda_py: traceable data analysis in the style of LTPDA.

Every signal, model and result is an immutable analysis object carrying its processing
history (a Merkle DAG of operations), stored in standard netCDF files, from which it can be
replayed exactly, exported as a runnable script, and drawn.

>>> import ltpda_py as lp
>>> sq = lp.waveform.square(fs=1.0, nsecs=100, period=20, amplitude=0.01, units="W")
>>> (sq * 2).units
Unit("W")
"""

from . import analysis, core, dsp, exec, io, lpf, matfile, ssm, view
from .core import (
    SUPPORTED_UFUNCS,
    AnalysisObject,
    Collection,
    Constant,
    FileFormatError,
    FileInUseError,
    FrequencySeries,
    History,
    HistoryError,
    LtpdaError,
    Node,
    ParameterEstimate,
    ReplayError,
    ShapeError,
    TamperError,
    TimeSeries,
    UnitError,
    UnknownOperationError,
    UnsupportedError,
    XYData,
    apply_ufunc,
    operation,
    registered,
    replay,
    replay_many,
)
from .core.histdiff import diff
from .dsp import Filter, filters, fit, join, noise, spectral, split, timeops, waveform
from .io import load, save
from .matfile import read_ltpda
from .ssm import StateSpaceModel, assemble
from .view import show

__version__ = "0.2.0"

__all__ = [
    "AnalysisObject", "analysis", "Collection", "Constant", "FileFormatError", "FileInUseError", "FrequencySeries",
    "History", "HistoryError", "LtpdaError", "Node", "ParameterEstimate", "ReplayError", "SUPPORTED_UFUNCS",
    "ShapeError", "UnsupportedError",
    "TamperError", "TimeSeries", "UnitError", "UnknownOperationError", "XYData", "apply_ufunc", "core",
    "dsp", "io", "join", "load", "noise", "operation", "registered", "replay", "replay_many", "save",
    "split", "Filter", "filters", "fit", "spectral", "timeops", "ssm", "StateSpaceModel", "assemble", "lpf", "waveform",
    "diff", "show", "view", "exec", "matfile", "read_ltpda",
]

from .core.errors import FileWriteError, NotAnArrayError, PipelineError

__all__ += ["FileWriteError", "NotAnArrayError", "PipelineError"]

def __getattr__(name: str):
    """The optional repository loads on first use: ``lp.repo`` (extra ``repo``)."""
    if name == "repo":
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'ltpda_py' has no attribute {name!r}")
