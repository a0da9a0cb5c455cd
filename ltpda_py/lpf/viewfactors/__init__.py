"""View factors between axis-aligned rectangles, with obstruction by an axis-aligned box.

Definitions (PHYSICS.md)
------------------------
For flat patches ``k → j`` with unit normals ``n_k``, ``n_j`` (each pointing towards the other's
side) the view factor, vector view factor and moment view factor are

.. math::

    F_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,V\\,dA_k\\,dA_j,
    \\qquad
    \\mathbf U_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,
    \\hat{\\mathbf e}\\,V\\,dA_k\\,dA_j,
    \\qquad
    \\mathbf M_{kj} = \\frac{1}{A_k}\\iint \\frac{\\cos\\theta_k\\cos\\theta_j}{\\pi r^2}\\,
    (\\mathbf x_j - \\mathbf x_c)\\times\\hat{\\mathbf e}\\,V\\,dA_k\\,dA_j,

with ``ê`` the unit vector of travel from ``dA_k`` to ``dA_j`` and ``V ∈ {0, 1}`` the line-of-sight
visibility.

Where each part lives
---------------------
=============================  ==============================================================
module                         question it answers
=============================  ==============================================================
:mod:`.rectangles`             closed-form ``F`` of two unobstructed axis-aligned rectangles
:mod:`.quadrature`             Gauss–Legendre points on rectangles, the point-pair kernel
:mod:`.obstructed`             ``F`` of rectangle pairs behind an opaque box, pair by pair
:mod:`.vector`                 vector and moment view factors ``U``, ``M`` (momentum, torque)
:mod:`.grids`                  face grids; exact ``F`` between all patches of two faces
:mod:`.shadows`                the cube's shadow seen from a point; the view factor it hides
:mod:`.shadow_quadrature`      integrals of the shadowed part of partially visible pairs
:mod:`.grid_obstruction`       ``F`` between two EH face grids around the cube (production)
=============================  ==============================================================

The compiled kernels of the shadow geometry are :mod:`ltpda_py.lpf._vf_kernel`
(:data:`.shadows._USE_KERNEL` switches them off for the comparison tests).  Each module's
docstring states its method; every public name is re-exported here, so
``from ltpda_py.lpf.viewfactors import rectangle_view_factors`` keeps working.
"""

from __future__ import annotations

from .grid_obstruction import obstructed_grid_view_factors
from .grids import FaceGrid, grid_view_factors
from .obstructed import obstructed_view_factors, segments_blocked
from .quadrature import gauss_rectangle
from .rectangles import rectangle_view_factors, view_factor_parallel, view_factor_perpendicular
from .shadows import shadowed_point_view_factors
from .vector import (
    point_vector_view_factors,
    rect_to_cube_vector_view_factors,
    vector_moment_view_factors,
)

__all__ = [
    "FaceGrid",
    "gauss_rectangle",
    "grid_view_factors",
    "obstructed_grid_view_factors",
    "point_vector_view_factors",
    "rect_to_cube_vector_view_factors",
    "shadowed_point_view_factors",
    "obstructed_view_factors",
    "rectangle_view_factors",
    "segments_blocked",
    "vector_moment_view_factors",
    "view_factor_parallel",
    "view_factor_perpendicular",
]
