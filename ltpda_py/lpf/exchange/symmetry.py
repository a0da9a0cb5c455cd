"""The mirror group Z₂³ of the cavity and the characters of the six gain outputs.

The TM–EH cavity is invariant under the three coordinate mirrors ``x_c → −x_c``.  A group
element is a bit mask ``g`` (bit ``c`` set: mirror ``x_c``); each output ``F_x … τ_z``
transforms by one character ``χ`` (the bit mask of the mirrors that flip its sign), which
is what lets the symmetric solver (:mod:`.operators`, :mod:`.solve`) assemble and solve one
block per output.
"""

from __future__ import annotations

import numpy as np

__all__: list[str] = []

_GROUP = np.arange(8)  # bit c set: mirror x_c -> -x_c
#: Character (bit mask of the mirrors that flip its sign) of F_x, F_y, F_z, τ_x, τ_y, τ_z.
_CHI_OUT = (1, 2, 4, 6, 5, 3)


def _char(chi: int, g: int) -> float:
    """Character χ(g) = (−1)^popcount(χ & g) of the group Z₂³."""
    return -1.0 if bin(chi & g).count("1") % 2 else 1.0
