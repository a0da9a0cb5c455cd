"""Compatibility module: the state-space operations by their pre-split import path.

The operations on :class:`~ltpda_py.StateSpaceModel` objects used to live here; they now
live in one module per concept (issue 10):

===================================  ===========================================================
module                               operations
===================================  ===========================================================
:mod:`~ltpda_py.ssm.timebase`        ``discretize``, ``to_continuous``
:mod:`~ltpda_py.ssm.interconnect`    ``select``, ``append``, ``series``, ``parallel``, ``feedback``
:mod:`~ltpda_py.ssm.reduction`       ``minreal``, ``balred``
:mod:`~ltpda_py.ssm.analysis`        ``is_stable``, ``poles``, ``zeros``, ``dcgain``
:mod:`~ltpda_py.ssm.responses`       ``frequency_response`` (``bode``), ``step``, ``impulse``
:mod:`~ltpda_py.ssm.simulation`      ``simulate``
===================================  ===========================================================

``from ltpda_py.ssm.ops import simulate`` keeps working and gives the same objects (the
registered operations, with unchanged names and versions). New code should import from
``ltpda_py.ssm`` (``lp.ssm.simulate``).
"""

from __future__ import annotations

from . import analysis, interconnect, reduction, responses, simulation, timebase

# private helpers that had these names here before the split
from ._results import frozen as _frozen  # noqa: F401 (re-exported)
from ._results import qualified as _qualified  # noqa: F401 (re-exported)
from ._results import rebuild as _rebuild  # noqa: F401 (re-exported)
from .analysis import dcgain, is_stable, poles, zeros  # noqa: F401 (re-exported)
from .interconnect import append, feedback, parallel, select, series  # noqa: F401 (re-exported)
from .reduction import balred, minreal  # noqa: F401 (re-exported)
from .responses import bode, frequency_response, impulse, step  # noqa: F401 (re-exported)
from .simulation import simulate  # noqa: F401 (re-exported)
from .timebase import discretize, to_continuous  # noqa: F401 (re-exported)

__all__ = sorted(
    name
    for module in (timebase, interconnect, reduction, analysis, responses, simulation)
    for name in module.__all__
)
