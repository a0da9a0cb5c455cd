"""Display: rich (HTML) representations, history drawings and history-diff presentation.

Importing this package attaches ``_repr_html_`` to every analysis object, to
:class:`~ltpda_py.core.history.History` and to :class:`~ltpda_py.core.histdiff.HistoryDiff`, so
that Jupyter shows them as tables; :func:`show` draws a history graph (SVG inline in Jupyter).
"""

from . import html as html  # attaches _repr_html_
from .draw import HistoryDrawing, show

__all__ = ["HistoryDrawing", "show"]
