"""Geometry of the LPF Test Mass (TM) inside its Electrode Housing (EH).

The TM is an axis-aligned cube of side ``side`` centred at the origin.  The EH inner cavity is
an axis-aligned box, concentric with the TM, whose inner walls are ``gaps[k]`` away from the
TM faces along axis ``k``.  Each of the 6 EH inner walls and each of the 6 TM faces is split
into ``n × n`` isothermal facets of equal size (the EH walls, being larger than the TM faces,
have larger facets).

Numbering (PHYSICS.md, "Numbering")
-----------------------------------
* faces / walls in the order ``+X, -X, +Y, -Y, +Z, -Z``;
* the ``6 n²`` EH facets first, then the ``6 n²`` TM facets;
* within a face the facets are ordered by the two in-plane coordinates in axis order
  (X faces ``(y, z)``, Y faces ``(x, z)``, Z faces ``(x, y)``), the first varying slowest,
  each from negative to positive.

A facet is named ``<surface><face>_<i><j>``, e.g. ``"EH+X_01"``, where ``i`` indexes the first
in-plane axis and ``j`` the second (zero-padded to the width of ``n - 1``).  Normals point
*into the gap*: outwards for the TM, inwards for the EH.

All lengths are in metres.
"""

from __future__ import annotations

import functools
import numbers
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FACES", "IN_PLANE_AXES", "SURFACES", "FacetTable", "Geometry", "SurfaceOptics"]

#: Face labels in numbering order.
FACES: tuple[str, ...] = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
#: Surface labels in numbering order.
SURFACES: tuple[str, ...] = ("EH", "TM")
#: In-plane axes (axis order) of a face whose normal is along axis 0, 1, 2.
IN_PLANE_AXES: dict[int, tuple[int, int]] = {0: (1, 2), 1: (0, 2), 2: (0, 1)}


def _face_axis_sign(face: str) -> tuple[int, int]:
    """Normal axis (0, 1, 2) and sign (+1, -1) of a face label such as ``"-Y"``."""
    return "XYZ".index(face[1]), (1 if face[0] == "+" else -1)


def _check_unit_interval(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number in [0, 1], got {value!r}")
    v = float(value)
    if not (0.0 <= v <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {v!r}")
    return v


@dataclass(frozen=True)
class SurfaceOptics:
    """Grey, diffuse optical properties of a surface.

    Parameters
    ----------
    emissivity : float
        Hemispherical emissivity ε (= absorptivity), dimensionless, in [0, 1].
    reflectivity : float
        Diffuse reflectivity ρ, dimensionless, in [0, 1].  ``ε + ρ <= 1``; the remainder
        ``1 - ε - ρ`` of incident flux leaves the model after delivering its momentum.
    """

    emissivity: float
    reflectivity: float

    def __post_init__(self) -> None:
        e = _check_unit_interval("emissivity", self.emissivity)
        r = _check_unit_interval("reflectivity", self.reflectivity)
        if e + r > 1.0 + 1e-12:
            raise ValueError(
                f"emissivity + reflectivity must be <= 1, got {e!r} + {r!r} = {e + r!r}"
            )
        object.__setattr__(self, "emissivity", e)
        object.__setattr__(self, "reflectivity", r)


@dataclass(frozen=True, eq=False)
class FacetTable:
    """Table of the isothermal facets of a :class:`Geometry` (read-only arrays).

    Attributes
    ----------
    names : tuple of str
        Facet names, e.g. ``"EH+X_00"``, in index order.
    surface : ndarray of str, shape (nf,)
        ``"EH"`` or ``"TM"``.
    face : ndarray of str, shape (nf,)
        ``"+X"``, ``"-X"``, ``"+Y"``, ``"-Y"``, ``"+Z"``, ``"-Z"``.
    centre : ndarray, shape (nf, 3)
        Facet centroid, m, TM centre at the origin.
    normal : ndarray, shape (nf, 3)
        Unit normal pointing into the gap.
    area : ndarray, shape (nf,)
        Facet area, m².
    u_range, v_range : ndarray, shape (nf, 2)
        Extent (min, max), m, along the first and second in-plane axis (axis order).
    axis : ndarray of int, shape (nf,)
        Index (0, 1, 2) of the axis along the facet normal.
    plane : ndarray, shape (nf,)
        Coordinate of the facet plane along ``axis``, m.
    """

    names: tuple[str, ...]
    surface: np.ndarray
    face: np.ndarray
    centre: np.ndarray
    normal: np.ndarray
    area: np.ndarray
    u_range: np.ndarray
    v_range: np.ndarray
    axis: np.ndarray
    plane: np.ndarray
    _lookup: dict[str, int] = field(repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("surface", "face", "centre", "normal", "area", "u_range", "v_range",
                     "axis", "plane"):
            arr = np.array(getattr(self, name), copy=True)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "_lookup", {nm: i for i, nm in enumerate(self.names)})

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of the facet called ``name``.

        Raises
        ------
        ValueError
            If there is no such facet; the message names the bad name and the pattern.
        """
        try:
            return self._lookup[name]
        except (KeyError, TypeError):
            example = self.names[0]
            raise ValueError(
                f"unknown facet name {name!r}; expected '<EH|TM><+X|-X|+Y|-Y|+Z|-Z>_<i><j>' "
                f"such as {example!r} with indices below the facet count per edge"
            ) from None

    def corners(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper 3-D corners of each (flat) facet, shape (nf, 3) each, m."""
        lo = np.empty((len(self), 3))
        hi = np.empty((len(self), 3))
        for k in range(len(self)):
            a = int(self.axis[k])
            ua, va = IN_PLANE_AXES[a]
            lo[k, a] = hi[k, a] = self.plane[k]
            lo[k, ua], hi[k, ua] = self.u_range[k]
            lo[k, va], hi[k, va] = self.v_range[k]
        return lo, hi


@dataclass(frozen=True)
class Geometry:
    """TM cube centred in the EH box, both split into ``n × n`` facets per face.

    Parameters
    ----------
    side : float
        TM cube side, m (default 0.046).
    gaps : tuple of 3 float
        TM–EH gaps along x, y, z, m (default 4.0 mm, 2.9 mm, 3.5 mm).
    n : int
        Facets per face edge (``n × n`` facets on every EH wall and TM face), ``n >= 1``.

    Examples
    --------
    >>> g = Geometry()
    >>> g.n_facets
    48
    >>> g.facets().names[0], g.facets().names[24]
    ('EH+X_00', 'TM+X_00')
    """

    side: float = 0.046
    gaps: tuple[float, float, float] = (4.0e-3, 2.9e-3, 3.5e-3)
    n: int = 2

    def __post_init__(self) -> None:
        if isinstance(self.side, bool) or not isinstance(self.side, numbers.Real):
            raise TypeError(f"side must be a positive real number (m), got {self.side!r}")
        if not (np.isfinite(self.side) and self.side > 0):
            raise ValueError(f"side must be a finite number > 0 (m), got {self.side!r}")
        if isinstance(self.gaps, (str, bytes)) or not isinstance(self.gaps, Iterable):
            raise TypeError(f"gaps must be 3 positive numbers (m), got {self.gaps!r}")
        raw = tuple(self.gaps)
        if any(isinstance(g, (bool, np.bool_)) or not isinstance(g, numbers.Real) for g in raw):
            raise TypeError(f"gaps must be 3 positive real numbers (m), not bools or strings, got {self.gaps!r}")
        gaps = tuple(float(g) for g in raw)
        if len(gaps) != 3:
            raise ValueError(f"gaps must have 3 entries (x, y, z), got {len(gaps)}")
        if not all(np.isfinite(g) and g > 0 for g in gaps):
            raise ValueError(f"gaps must all be finite and > 0 (m), got {gaps!r}")
        if isinstance(self.n, bool) or not isinstance(self.n, numbers.Integral):
            raise ValueError(f"n must be an int >= 1 (facets per edge), got {self.n!r}")
        if self.n < 1:
            raise ValueError(f"n must be an int >= 1 (facets per edge), got {self.n!r}")
        object.__setattr__(self, "side", float(self.side))
        object.__setattr__(self, "gaps", gaps)
        object.__setattr__(self, "n", int(self.n))

    # ------------------------------------------------------------------ derived sizes
    @property
    def half(self) -> float:
        """Half the TM side, m."""
        return 0.5 * self.side

    @property
    def eh_half(self) -> np.ndarray:
        """Half-widths of the EH inner cavity along x, y, z, m."""
        return self.half + np.asarray(self.gaps)

    @property
    def n_facets(self) -> int:
        """Total number of facets, ``12 n²``."""
        return 12 * self.n * self.n

    @property
    def eh_indices(self) -> np.ndarray:
        """Indices of the EH facets (the first ``6 n²``)."""
        return np.arange(6 * self.n * self.n)

    @property
    def tm_indices(self) -> np.ndarray:
        """Indices of the TM facets (the last ``6 n²``)."""
        m = 6 * self.n * self.n
        return np.arange(m, 2 * m)

    def face_indices(self, surface: str, face: str) -> np.ndarray:
        """Indices of the ``n²`` facets of one face.

        Parameters
        ----------
        surface : {"EH", "TM"}
        face : {"+X", "-X", "+Y", "-Y", "+Z", "-Z"}
        """
        if surface not in SURFACES:
            raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
        if face not in FACES:
            raise ValueError(f"face must be one of {FACES}, got {face!r}")
        nn = self.n * self.n
        start = (SURFACES.index(surface) * 6 + FACES.index(face)) * nn
        return np.arange(start, start + nn)

    def face_extent(self, surface: str, face: str) -> tuple[float, np.ndarray, np.ndarray]:
        """Plane coordinate and in-plane half-extents of a whole face.

        Returns
        -------
        plane : float
            Coordinate of the face plane along its normal axis, m.
        u_edges, v_edges : ndarray
            The ``n + 1`` facet boundaries along the two in-plane axes, m.
        """
        axis, sign = _face_axis_sign(face)
        ua, va = IN_PLANE_AXES[axis]
        if surface == "TM":
            plane = sign * self.half
            hu = hv = self.half
        else:
            eh = self.eh_half
            plane = sign * float(eh[axis])
            hu, hv = float(eh[ua]), float(eh[va])
        return (plane, np.linspace(-hu, hu, self.n + 1), np.linspace(-hv, hv, self.n + 1))

    def facets(self) -> FacetTable:
        """The facet table (cached per geometry)."""
        return _build_facets(self.side, self.gaps, self.n)


@functools.lru_cache(maxsize=32)
def _build_facets(side: float, gaps: tuple[float, float, float], n: int) -> FacetTable:
    geom = Geometry(side=side, gaps=gaps, n=n)
    width = len(str(n - 1))
    names: list[str] = []
    surface: list[str] = []
    face_l: list[str] = []
    centre, normal, area, urng, vrng, axis_l, plane_l = [], [], [], [], [], [], []
    for surf in SURFACES:
        for face in FACES:
            axis, sign = _face_axis_sign(face)
            ua, va = IN_PLANE_AXES[axis]
            plane, ue, ve = geom.face_extent(surf, face)
            nrm = np.zeros(3)
            nrm[axis] = sign if surf == "TM" else -sign
            for i in range(n):
                for j in range(n):
                    names.append(f"{surf}{face}_{i:0{width}d}{j:0{width}d}")
                    surface.append(surf)
                    face_l.append(face)
                    c = np.zeros(3)
                    c[axis] = plane
                    c[ua] = 0.5 * (ue[i] + ue[i + 1])
                    c[va] = 0.5 * (ve[j] + ve[j + 1])
                    centre.append(c)
                    normal.append(nrm)
                    area.append((ue[i + 1] - ue[i]) * (ve[j + 1] - ve[j]))
                    urng.append((ue[i], ue[i + 1]))
                    vrng.append((ve[j], ve[j + 1]))
                    axis_l.append(axis)
                    plane_l.append(plane)
    return FacetTable(
        names=tuple(names),
        surface=np.array(surface),
        face=np.array(face_l),
        centre=np.array(centre),
        normal=np.array(normal),
        area=np.array(area),
        u_range=np.array(urng),
        v_range=np.array(vrng),
        axis=np.array(axis_l, dtype=int),
        plane=np.array(plane_l),
    )
