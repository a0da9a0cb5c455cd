"""History methods owned by ``io``: ``graph``, ``to_script``, ``to_dot``, ``to_prov``.

Attached to :class:`ltpda_py.core.history.History` when :mod:`ltpda_py.io` is imported (see
:mod:`ltpda_py.core.methods`), so that ``core`` does not import ``io``.
"""

from __future__ import annotations

from ..core.history import History
from ..core.methods import attach
from .graph import history_graph, to_dot, to_prov
from .script import history_script

attach(History, "graph", history_graph)
attach(History, "to_script", history_script)
attach(History, "to_dot", to_dot)
attach(History, "to_prov", to_prov)
