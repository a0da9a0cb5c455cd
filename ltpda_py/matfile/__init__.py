"""Reading LTPDA's own MAT-files (MATLAB class objects) as ltpda_py objects.

:func:`read_ltpda` maps ``ao`` (tsdata, fsdata, xydata, cdata), ``ssm``, ``pest``, ``plist`` and
``collection`` objects to ours, with exact units and time axes, and keeps LTPDA's history tree
as provenance of a recorded import node (``ltpda.read_mat``) that replay verifies by the file's
SHA-256. Needs the optional ``ltpda`` extra (mat-io). See ``docs/ltpda-import.md``.

This package sits above ``ssm`` in the layers: it imports ``core``, ``io``, ``dsp`` and ``ssm``;
nothing below imports it.
"""

from ._ssm import SymbolicMatrixError
from .discretize import ltpda_discretize
from .family import SsmFamily, ssm_family
from .graph import ltpda_dot, ltpda_graph, ltpda_prov, ltpda_steps
from .info import describe
from .read import read_ltpda, read_mat
from .simulate import ltpda_simulate

__all__ = ["read_ltpda", "read_mat", "SymbolicMatrixError", "ssm_family", "SsmFamily", "ltpda_discretize",
           "ltpda_graph", "ltpda_prov", "ltpda_steps", "ltpda_dot", "describe",
           "ltpda_simulate"]
