"""Core of ltpda_py: analysis objects, units, history nodes, the operation registry, replay."""

from .ao import AnalysisObject
from .arithmetic import SUPPORTED_UFUNCS, apply_ufunc
from .collection import Collection
from .constant import Constant
from .errors import (
    FileFormatError,
    FileInUseError,
    HistoryError,
    LtpdaError,
    ReplayError,
    ShapeError,
    TamperError,
    UnitError,
    UnknownOperationError,
    UnsupportedError,
)
from .estimate import ParameterEstimate
from .history import History, Node
from .ops import to, with_description, with_name
from .registry import lookup, operation, registered
from .replay import replay, replay_many
from .series import FrequencySeries, Series, TimeSeries, XYData

__all__ = [
    "AnalysisObject", "Collection", "Constant", "FileFormatError", "FileInUseError",
    "FrequencySeries", "History", "HistoryError", "LtpdaError", "Node", "ParameterEstimate", "ReplayError", "Series",
    "ShapeError", "SUPPORTED_UFUNCS", "TamperError", "TimeSeries", "UnitError",
    "UnknownOperationError", "UnsupportedError", "XYData", "apply_ufunc", "lookup", "operation", "registered",
    "replay", "replay_many", "to", "with_description", "with_name",
]
