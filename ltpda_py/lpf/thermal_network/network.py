"""The EH thermal network ``C dT/dt = −K T + B_q q`` and its builder.

:func:`build_network` turns a :class:`~ltpda_py.lpf.geometry.Geometry` and
:class:`~.parameters.ThermalParameters` into a :class:`ThermalNetwork` (capacities,
conductance matrix, heat inputs, state-space matrices, port names), one node per EH facet
or ``M × M`` sub-nodes per facet (the finer ESATAN stand-in).  The modelling choices are in
:mod:`ltpda_py.lpf.thermal_network`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ltpda_py.lpf.geometry import IN_PLANE_AXES

from .parameters import PACKAGED_N, ThermalParameters, _packaged_placements

__all__ = ["ArrayLikeFloat", "ThermalNetwork", "build_network"]

#: Frequencies or powers given as a sequence or an array.
ArrayLikeFloat = Sequence[float] | NDArray[np.float64]


# ----------------------------------------------------------------------------- network
@dataclass(frozen=True, eq=False)
class ThermalNetwork:
    """Matrices and port names of a built EH thermal network.

    ``dT/dt = A T + B q``, ``y = C T + D q`` with ``T`` the node temperature deviations
    from :attr:`t0` (K), ``q`` heater powers (W), ``y`` facet then sensor temperatures (K).

    Attributes
    ----------
    A, B, C, D : ndarray
        State-space matrices: ``A`` (1/s), ``B`` (K s⁻¹ W⁻¹), ``C`` (1), ``D`` (K/W, zero).
    capacitance : ndarray
        Node heat capacities, J/K (the diagonal of the capacity matrix).
    conductance : ndarray
        Symmetric positive-definite conductance matrix ``K``, W/K.
    heat_input : ndarray
        ``B_q``: fraction of each input's power deposited in each node (columns sum to 1).
    ground_conductance : Mapping[str, ndarray]
        Per-node conductance to the fixed nodes at T0, W/K, by path: ``"mount"``,
        ``"outer_radiation"``, ``"tm_radiation"``.
    state_names, input_names, output_names : tuple of str
        Port names; facet outputs ``T_<facet>``, sensor outputs the sensor names.
    state_units, input_units, output_units : tuple of str
        ``"K"``, ``"W"``, ``"K"``.
    facet_names : tuple of str
        EH facet of each facet output (in output order).
    sensor_names : tuple of str
        Sensor outputs (in output order, after the facet outputs).
    node_facet : ndarray of int
        Index (into the geometry's facet table) of the facet each state belongs to.
    node_area : ndarray
        Node areas, m².
    node_centre : ndarray
        Node centres, m, shape ``(n_states, 3)``.
    sensor_positions : ndarray
        Sensor positions, m, shape ``(n_sensors, 3)``.
    subdivisions : int
        ``M`` of the ``M × M`` split of each facet (1: one node per facet).
    input_kind : str
        ``"groups"`` or ``"heaters"``.
    geometry, params
        What the network was built from.
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    capacitance: NDArray[np.float64]
    conductance: NDArray[np.float64]
    heat_input: NDArray[np.float64]
    ground_conductance: Mapping[str, NDArray[np.float64]]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    facet_names: tuple[str, ...]
    sensor_names: tuple[str, ...]
    node_facet: NDArray[np.int64]
    node_area: NDArray[np.float64]
    node_centre: NDArray[np.float64]
    sensor_positions: NDArray[np.float64]
    subdivisions: int
    input_kind: str
    include_tm_outputs: bool
    geometry: Any
    params: ThermalParameters

    @property
    def t0(self) -> float:
        """Reference temperature, K."""
        return self.params.t0

    @property
    def state_units(self) -> tuple[str, ...]:
        """Unit of every state (K, deviation from T0)."""
        return ("K",) * len(self.state_names)

    @property
    def input_units(self) -> tuple[str, ...]:
        """Unit of every input (W)."""
        return ("W",) * len(self.input_names)

    @property
    def output_units(self) -> tuple[str, ...]:
        """Unit of every output (K, deviation from T0)."""
        return ("K",) * len(self.output_names)

    @property
    def total_ground_conductance(self) -> NDArray[np.float64]:
        """Per-node sum of the conductances to T0, W/K."""
        return sum(self.ground_conductance.values())  # type: ignore[return-value]

    def output_index(self, name: str) -> int:
        """Row of output ``name`` in :attr:`C`."""
        try:
            return self.output_names.index(name)
        except ValueError:
            raise ValueError(
                f"no output {name!r}; valid outputs: {list(self.output_names)}"
            ) from None

    def input_index(self, name: str) -> int:
        """Column of input ``name`` in :attr:`B`."""
        try:
            return self.input_names.index(name)
        except ValueError:
            raise ValueError(f"no input {name!r}; valid inputs: {list(self.input_names)}") from None

    def time_constants(self) -> NDArray[np.float64]:
        """Modal time constants ``−1/λ`` of ``A``, s, longest first."""
        lam = _symmetric_eig(self.capacitance, self.conductance)[0]
        return np.sort(1.0 / lam)[::-1]

    def steady_state(self, q: ArrayLikeFloat) -> NDArray[np.float64]:
        """Steady-state outputs, K, for constant input powers ``q`` (W)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self.input_names),):
            raise ValueError(f"q must have shape ({len(self.input_names)},), got {q.shape}")
        return self.C @ np.linalg.solve(self.conductance, self.heat_input @ q)

    def refined(self, subdivisions: int) -> ThermalNetwork:
        """The same network with every facet split into ``subdivisions²`` sub-nodes.

        The ESATAN stand-in: same parameters, inputs and outputs, finer nodes.
        """
        return build_network(
            self.geometry,
            self.params,
            subdivisions=subdivisions,
            inputs=self.input_kind,
            include_tm_outputs=self.include_tm_outputs,
        )


def _symmetric_eig(
    cap: NDArray[np.float64], k: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eigen-decomposition of ``C^{-1/2} K C^{-1/2} = V diag(λ) Vᵀ`` (λ > 0, 1/s)."""
    s = 1.0 / np.sqrt(cap)
    lam, v = np.linalg.eigh(k * s[:, None] * s[None, :])
    return lam, v


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


def _facet_name_error(kind: str, who: str, facet: str, valid: Sequence[str]) -> ValueError:
    return ValueError(
        f"{kind} {who!r} names facet {facet!r}, which is not an EH facet of this geometry; "
        f"valid EH facets: {list(valid)}"
    )


def _subdivide(
    f_lo: NDArray[np.float64],
    f_hi: NDArray[np.float64],
    f_axis: NDArray[np.int64],
    names: Sequence[str],
    m: int,
) -> tuple[NDArray, NDArray, NDArray, NDArray, list[str]]:
    """Split each facet box ``[f_lo, f_hi]`` into ``m × m`` sub-boxes (the network nodes).

    Returns the sub-box corners, normal axes, parent facet rows and state names.
    """
    frac = np.arange(m + 1) / m
    lo_l, hi_l, ax_l, parent, sname = [], [], [], [], []
    for r in range(len(f_lo)):
        a = int(f_axis[r])
        b, c = IN_PLANE_AXES[a]
        eb = f_lo[r, b] + frac * (f_hi[r, b] - f_lo[r, b])
        ec = f_lo[r, c] + frac * (f_hi[r, c] - f_lo[r, c])
        for i in range(m):
            for j in range(m):
                lo = f_lo[r].copy()
                hi = f_hi[r].copy()
                lo[b], hi[b], lo[c], hi[c] = eb[i], eb[i + 1], ec[j], ec[j + 1]
                lo_l.append(lo)
                hi_l.append(hi)
                ax_l.append(a)
                parent.append(r)
                sname.append(names[r] if m == 1 else f"{names[r]}.{i}.{j}")
    return np.array(lo_l), np.array(hi_l), np.array(ax_l), np.array(parent), sname


def _edge_conductances(
    lo_n: NDArray[np.float64],
    hi_n: NDArray[np.float64],
    ax_n: NDArray[np.int64],
    params: ThermalParameters,
    tol: float,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Conductances (W/K) between node boxes that share an edge of positive length.

    ``G = L / ((d_i + d_j) / (k t) + [joint] / h)``, ``d`` the in-plane distance of each
    node centre to the shared edge; the joint term applies between different walls.
    Returns the pair indices ``i < j`` and their conductances.
    """
    kt = params.conductivity * params.wall_thickness
    centre = 0.5 * (lo_n + hi_n)
    ii_l, jj_l, g_l = [], [], []
    for i in range(len(lo_n) - 1):  # row by row: memory O(n), not O(n²)
        ilo = np.maximum(lo_n[i], lo_n[i + 1 :])
        ihi = np.minimum(hi_n[i], hi_n[i + 1 :])
        iext = ihi - ilo
        positive = iext > tol
        hits = np.flatnonzero(np.all(iext > -tol, axis=1) & (positive.sum(axis=1) == 1))
        for h in hits:
            j = i + 1 + int(h)
            e_ax = int(np.flatnonzero(positive[h])[0])
            length = iext[h, e_ax]
            mid = 0.5 * (ilo[h] + ihi[h])
            di = centre[i] - mid
            dj = centre[j] - mid
            di[e_ax] = dj[e_ax] = 0.0
            resist = (np.linalg.norm(di) + np.linalg.norm(dj)) / (kt * length)
            if ax_n[i] != ax_n[j]:  # across a wall-to-wall joint
                resist += 1.0 / (params.joint_conductance_per_length * length)
            ii_l.append(i)
            jj_l.append(j)
            g_l.append(1.0 / resist)
    return np.array(ii_l, dtype=np.int64), np.array(jj_l, dtype=np.int64), np.array(g_l)


def _check_closed_box(
    wall_of: NDArray[np.str_], ii: NDArray[np.int64], jj: NDArray[np.int64]
) -> None:
    """Raise ValueError unless every wall shares edges with exactly four other walls."""
    links = {(wall_of[i], wall_of[j]) for i, j in zip(ii, jj)}
    for w in dict.fromkeys(wall_of):
        nb = {b for a, b in links if a == w} | {a for a, b in links if b == w}
        nb.discard(w)
        if len(nb) != 4:
            raise ValueError(
                f"geometry: EH wall {w} shares edges with {sorted(nb)}, expected 4 adjacent "
                "walls; the EH facets do not form a closed box"
            )


def _check_packaged_placements(geometry: Any, params: ThermalParameters) -> None:
    """Refuse the packaged heaters and sensors on a geometry whose facets they were not named for.

    Their facet names (``"EH+X_00"``, …) denote the quarters of a wall only in the 2 × 2 split;
    with another ``n`` the same names are other (smaller) facets elsewhere on the wall.
    """
    n = getattr(geometry, "n", PACKAGED_N)
    if n == PACKAGED_N:
        return
    heaters, sensors = _packaged_placements()
    for kind, items, packaged in (("heater", params.heaters, heaters), ("sensor", params.sensors, sensors)):
        for item in items:
            if item in packaged:
                raise ValueError(
                    f"geometry n={n}: the packaged {kind} {item.name!r} (facet {item.facet!r}, "
                    f"data/eh1_thermal.json) is placed for the {PACKAGED_N} x {PACKAGED_N} facet split "
                    f"(n={PACKAGED_N}); on this geometry that name denotes another part of the wall "
                    f"(or no facet). Use n={PACKAGED_N}, "
                    f"or pass heaters and sensors placed on this geometry's facets "
                    f"(parameters={{'heaters': [...], 'sensors': [...]}}, thermal= for the families)"
                )


def build_network(
    geometry: Any,
    params: ThermalParameters | None = None,
    *,
    subdivisions: int = 1,
    inputs: str = "groups",
    include_tm_outputs: bool = False,
) -> ThermalNetwork:
    """Build the EH thermal network ``C dT/dt = −K T + B_q q`` of a geometry.

    Parameters
    ----------
    geometry : ltpda_py.lpf.geometry.Geometry
        Provides the facet table (names, faces, centres, areas, in-plane ranges).
    params : ThermalParameters, optional
        Physical parameters; :meth:`ThermalParameters.default` if omitted.
    subdivisions : int
        Split every facet into ``subdivisions × subdivisions`` nodes (1: one node per
        facet, the model of the paper; > 1: the finer ESATAN stand-in).
    inputs : {"groups", "heaters"}
        Inputs are the heater groups (``"H1"``, ``"H2"``; power shared equally by the
        group's heaters) or the physical heaters (``"H1_1"``, …), W.
    include_tm_outputs : bool
        Also output the TM facet temperatures ``T_TM…`` (identically zero: the TM is held
        at T0), so that a force block with TM-facet inputs assembles completely.

    Returns
    -------
    ThermalNetwork

    Raises
    ------
    ValueError
        If a heater or sensor names no EH facet (the message lists the valid names), if
        ``subdivisions`` or ``inputs`` is invalid, or if the facets do not form a closed box.

    Examples
    --------
    >>> from ltpda_py.lpf.geometry import Geometry
    >>> net = build_network(Geometry())
    >>> net.A.shape, net.input_names, net.output_names[0], net.output_names[-1]
    ((24, 24), ('H1', 'H2'), 'T_EH+X_00', 'TS_-X_2')
    """
    if params is None:
        params = ThermalParameters.default()
    if not isinstance(params, ThermalParameters):
        raise ValueError(f"params must be ThermalParameters, got {type(params).__name__}")
    if (
        isinstance(subdivisions, bool)
        or not isinstance(subdivisions, int | np.integer)
        or subdivisions < 1
    ):
        raise ValueError(f"subdivisions must be an integer >= 1, got {subdivisions!r}")
    m = int(subdivisions)
    if inputs not in ("groups", "heaters"):
        raise ValueError(f"inputs must be 'groups' or 'heaters', got {inputs!r}")
    if not isinstance(include_tm_outputs, bool | np.bool_):
        raise ValueError(f"include_tm_outputs: expected True or False, got {include_tm_outputs!r}")
    _check_packaged_placements(geometry, params)

    table = geometry.facets()
    names = tuple(str(n) for n in table.names)
    surface = np.asarray(table.surface).astype(str)
    eh_idx = np.flatnonzero(surface == "EH")
    tm_idx = np.flatnonzero(surface == "TM")
    eh_names = tuple(names[i] for i in eh_idx)
    row_of = {n: r for r, n in enumerate(eh_names)}
    for h in params.heaters:
        if h.facet not in row_of:
            raise _facet_name_error("heater", h.name, h.facet, eh_names)
    for s in params.sensors:
        if s.facet not in row_of:
            raise _facet_name_error("sensor", s.name, s.facet, eh_names)

    all_lo, all_hi = table.corners()
    f_lo, f_hi = all_lo[eh_idx], all_hi[eh_idx]
    f_axis = np.asarray(table.axis, dtype=np.int64)[eh_idx]
    nf = len(eh_idx)
    lo_n, hi_n, ax_n, parent_n, sname = _subdivide(f_lo, f_hi, f_axis, eh_names, m)
    n = len(lo_n)
    centre_n = 0.5 * (lo_n + hi_n)
    ext = hi_n - lo_n
    ext[np.arange(n), ax_n] = 1.0
    area_n = np.prod(ext, axis=1)
    tol = 1e-9 * float(np.max(hi_n) - np.min(lo_n))
    ii, jj, g_pair = _edge_conductances(lo_n, hi_n, ax_n, params, tol)
    _check_closed_box(np.asarray(table.face)[eh_idx[parent_n]].astype(str), ii, jj)

    # --- couplings to the fixed nodes at T0 -------------------------------------------
    h_rad = params.radiative_conductance_per_area
    ground = {
        "mount": params.mount_conductance * area_n / area_n.sum(),
        "outer_radiation": h_rad * params.outer_emissivity * area_n,
        "tm_radiation": h_rad * params.tm_effective_emissivity * area_n,
    }
    g_total = sum(ground.values())
    kmat = np.zeros((n, n))
    kmat[ii, jj] = -g_pair
    kmat[jj, ii] = -g_pair
    kmat[np.arange(n), np.arange(n)] = -kmat.sum(axis=1) + g_total
    cap = params.density * params.specific_heat * params.wall_thickness * area_n

    # --- inputs -----------------------------------------------------------------------
    def footprint(facet: str) -> NDArray[np.float64]:
        sel = parent_n == row_of[facet]
        w = np.where(sel, area_n, 0.0)
        return w / w.sum()

    heater_cols = {h.name: footprint(h.facet) for h in params.heaters}
    if inputs == "heaters":
        input_names = tuple(h.name for h in params.heaters)
        bq = np.column_stack([heater_cols[nm] for nm in input_names])
    else:
        input_names = params.groups
        cols = []
        for g in input_names:
            members = [h.name for h in params.heaters if h.group == g]
            cols.append(sum(heater_cols[nm] for nm in members) / len(members))
        bq = np.column_stack(cols)

    # --- outputs ----------------------------------------------------------------------
    c_fac = np.zeros((nf, n))
    c_fac[parent_n, np.arange(n)] = area_n
    c_fac /= c_fac.sum(axis=1, keepdims=True)
    c_sen = np.zeros((len(params.sensors), n))
    sensor_pos = np.zeros((len(params.sensors), 3))
    for k, s in enumerate(params.sensors):
        r = row_of[s.facet]
        a = int(f_axis[r])
        b, c = IN_PLANE_AXES[a]
        point = f_lo[r].copy()
        point[b] += s.position[0] * (f_hi[r, b] - f_lo[r, b])
        point[c] += s.position[1] * (f_hi[r, c] - f_lo[r, c])
        sensor_pos[k] = point
        inside = (parent_n == r) & np.all((lo_n - tol <= point) & (point <= hi_n + tol), axis=1)
        c_sen[k, inside] = 1.0 / inside.sum()
    facet_out = [f"T_{nm}" for nm in eh_names]
    c_out = [c_fac, c_sen]
    tm_names = tuple(names[i] for i in tm_idx) if include_tm_outputs else ()
    if include_tm_outputs:
        c_out.insert(1, np.zeros((len(tm_names), n)))
        facet_out += [f"T_{nm}" for nm in tm_names]
    cmat = np.vstack(c_out)
    output_names = (*facet_out, *(s.name for s in params.sensors))
    clash = sorted(set(output_names) & set(input_names))
    if clash or len(set(output_names)) != len(output_names):
        raise ValueError(f"output names must be unique and differ from inputs: {clash}")

    return ThermalNetwork(
        A=_readonly(-kmat / cap[:, None]),
        B=_readonly(bq / cap[:, None]),
        C=_readonly(cmat),
        D=_readonly(np.zeros((cmat.shape[0], bq.shape[1]))),
        capacitance=_readonly(cap),
        conductance=_readonly(kmat),
        heat_input=_readonly(bq),
        ground_conductance=MappingProxyType({k: _readonly(v) for k, v in ground.items()}),
        state_names=tuple(sname),
        input_names=tuple(input_names),
        output_names=tuple(output_names),
        facet_names=(*eh_names, *tm_names),
        sensor_names=tuple(s.name for s in params.sensors),
        node_facet=_readonly(eh_idx[parent_n]),
        node_area=_readonly(area_n),
        node_centre=_readonly(centre_n),
        sensor_positions=_readonly(sensor_pos),
        subdivisions=m,
        input_kind=inputs,
        include_tm_outputs=bool(include_tm_outputs),
        geometry=geometry,
        params=params,
    )
