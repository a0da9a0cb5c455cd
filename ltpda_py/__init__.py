"""ltpda_py: traceable data analysis in the style of LTPDA.

Every signal, model and result is an immutable analysis object carrying its processing
history (a Merkle DAG of operations), stored in standard netCDF files, from which it can be
replayed exactly, exported as a runnable script, and drawn.

>>> import ltpda_py as lp
>>> sq = lp.waveform.square(fs=1.0, nsecs=100, period=20, amplitude=0.01, units="W")
>>> (sq * 2).units
Unit("W")
"""

from . import core, dsp, io, lpf, ssm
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
    XYData,
    apply_ufunc,
    operation,
    registered,
    replay,
    replay_many,
)
from .dsp import Filter, filters, fit, join, noise, spectral, split, timeops, waveform
from .io import load, save
from .ssm import StateSpaceModel, assemble

__version__ = "0.1.0"

__all__ = [
    "AnalysisObject", "Collection", "Constant", "FileFormatError", "FileInUseError", "FrequencySeries",
    "History", "HistoryError", "LtpdaError", "Node", "ParameterEstimate", "ReplayError", "SUPPORTED_UFUNCS",
    "ShapeError",
    "TamperError", "TimeSeries", "UnitError", "UnknownOperationError", "XYData", "apply_ufunc", "core",
    "dsp", "io", "join", "load", "noise", "operation", "registered", "replay", "replay_many", "save",
    "split", "Filter", "filters", "fit", "spectral", "timeops", "ssm", "StateSpaceModel", "assemble", "lpf", "waveform",
]

from .core.errors import FileWriteError, PipelineError

__all__ += ["FileWriteError", "PipelineError"]
