"""State-space models as analysis objects: named ports with units, assembly, discretisation,
simulation, frequency response, reduction, vector fitting and interop.

Every function here except :func:`is_stable`, :func:`to_scipy` and :func:`to_control` is a
registered, history-recording operation (``ssm.<name>``); exported scripts call them as
``lp.ssm.<name>``. The numerical kernels live in the private ``_*`` modules.
"""

from .analysis import dcgain, is_stable, poles, zeros
from .assemble import assemble
from .family import FamilyParameter, family_of, model_family, rebuild, set_parameters
from .fit import fit
from .interconnect import append, feedback, parallel, select, series
from .interop import from_control, from_scipy, to_control, to_scipy
from .model import StateSpaceModel
from .reduction import balred, minreal
from .responses import bode, frequency_response, impulse, step
from .simulation import simulate
from .timebase import discretize, to_continuous

__all__ = [
    "StateSpaceModel",
    "FamilyParameter",
    "family_of",
    "model_family",
    "rebuild",
    "set_parameters",
    "append",
    "assemble",
    "balred",
    "bode",
    "dcgain",
    "discretize",
    "feedback",
    "fit",
    "frequency_response",
    "from_control",
    "from_scipy",
    "impulse",
    "is_stable",
    "minreal",
    "parallel",
    "poles",
    "select",
    "series",
    "simulate",
    "step",
    "to_continuous",
    "to_control",
    "to_scipy",
    "zeros",
]
