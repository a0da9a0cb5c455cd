"""Methods owned by ``io``: history export (``graph``, ``to_script``...) and conversions (``to_pandas``...).

Attached to :class:`ltpda_py.core.history.History` when :mod:`ltpda_py.io` is imported (see
:mod:`ltpda_py.core.methods`), so that ``core`` does not import ``io``.
"""

from __future__ import annotations

from ..core.collection import Collection
from ..core.constant import Constant
from ..core.estimate import ParameterEstimate
from ..core.history import History
from ..core.methods import attach
from ..core.series import FrequencySeries, Series, TimeSeries
from . import interop
from .graph import history_graph, to_dot, to_prov
from .script import history_script

attach(History, "graph", history_graph)
attach(History, "to_script", history_script)
attach(History, "to_dot", to_dot)
attach(History, "to_prov", to_prov)

# conversions to other libraries (interop.py): units and axes carried over exactly

attach(Series, "to_quantity", interop.to_quantity)
attach(Constant, "to_quantity", interop.to_quantity)
attach(Series, "to_pandas", interop.to_pandas)
attach(TimeSeries, "to_gwpy", interop.to_gwpy)
attach(FrequencySeries, "to_gwpy", interop.to_gwpy)
attach(ParameterEstimate, "to_xarray", interop.estimate_to_xarray)
attach(Collection, "to_xarray", interop.collection_to_xarray)
