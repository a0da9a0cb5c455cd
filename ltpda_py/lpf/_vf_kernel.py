"""Compiled classification of EH–EH patch pairs around the opaque TM cube (numba).

One fused pass over the candidate pairs of two face grids replaces a chain of whole-array
numpy steps (gather the pair boxes, half-space test, shadow-bounding-box test, swept-box
test) in :func:`ltpda_py.lpf.viewfactors.grid_obstruction._obstructed_grid_view_factors`. It computes
exactly the same predicates, in the same floating-point operations, as the numpy
functions it stands for (``_shadow_box_misses``, ``_slab_scales``, ``_swept_box_inside``);
``tests/lpf/test_viewfactors.py`` checks that the categories agree pair by pair. The numpy
path is used when numba is not importable.

Categories: 0 = certainly fully visible, 1 = certainly fully blocked, 2 = partially
shadowed (integrated by the caller).
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a dependency; kept for robustness
    numba = None
    HAVE_NUMBA = False


def leaf_njit(func):
    """``numba.njit`` for a helper that only reads and writes the arrays it is given (no array
    made, returned or kept): compiled without numba's reference counting (the CPU target's
    ``_nrt=False`` option, in its default options since numba 0.18). With it, every call of
    such a helper increments and decrements (atomically) the count of each array argument at
    branches numba cannot prune: in the split shadow quadrature, 2.8 M event rows and 3.3 M
    point view factors at M = 4, that was half of the kernel's time (measured with perf:
    ``NRT_incref`` / ``NRT_decref``). The arithmetic is the same, so are the bits."""
    try:
        return numba.njit(cache=True, error_model="numpy", _nrt=False)(func)
    except (KeyError, TypeError):  # pragma: no cover - a numba without the option
        return numba.njit(cache=True, error_model="numpy")(func)

__all__ = ["HAVE_NUMBA", "classify_pairs", "leaf_njit", "shadow_events", "shadowed_point_view_factors"]


def _npmin(x: float, y: float) -> float:
    """``np.minimum`` semantics (NaN propagates)."""
    if x != x or y != y:
        return math.nan
    return x if x < y else y


def _npmax(x: float, y: float) -> float:
    """``np.maximum`` semantics (NaN propagates)."""
    if x != x or y != y:
        return math.nan
    return x if x > y else y


def _slab(pb, c2, a):
    """``(τ_lo, τ_hi)`` of the segment from ``x_b = pb`` to the plane ``x_b = c2`` inside the
    slab ``|x_b| < a`` (as ``_slab_scales``)."""
    d = c2 - pb
    tp = (a - pb) / d
    tm = (-a - pb) / d
    return _npmax(_npmin(tp, tm), 0.0), _npmin(_npmax(tp, tm), 1.0)


def _point_scales(pb, c2, a):
    """``(s_min, s_max)`` of the shadow scales seen from ``x_b = pb`` (as the numpy kink code)."""
    d = c2 - pb
    tp = (a - pb) / d
    tm = (-a - pb) / d
    return 1.0 / _npmin(_npmax(tp, tm), 1.0), 1.0 / _npmax(_npmin(tp, tm), 0.0)


def _bound(pc, rc, a, inf, smin, smax):
    """Shadow extent ``(lo, hi)`` along one in-plane axis (as ``_shadow_bounds``), with the
    discrete choices taken at the reference coordinate ``rc``."""
    if rc > -a:
        lo = -math.inf if inf else pc + smax * (-a - pc)
    else:
        lo = pc + smin * (-a - pc)
    if rc < a:
        hi = math.inf if inf else pc + smax * (a - pc)
    else:
        hi = pc + smin * (a - pc)
    return lo, hi


def _silhouette_angles(qu, qv, a, cu, cv, ang):
    """Angles of the four cube-section corners seen from ``(qu, qv)``, into ``ang``."""
    for c in range(4):
        du = a * cu[c] - qu
        dv = a * cv[c] - qv
        ang[c] = math.atan2(-qu * dv + qv * du, -qu * du - qv * dv)


#: Silhouette corners (argmin, argmax of :func:`_silhouette_angles`) of a point outside the
#: cube section, by region ``3 * ru + rv`` (``ru``, ``rv``: 0 below ``-a``, 1 inside, 2 above
#: ``a``); the middle entry (inside the section) is never used.
_SIL_MIN = np.array([1, 0, 0, 1, -1, 3, 2, 2, 3], dtype=np.int64)
_SIL_MAX = np.array([3, 3, 2, 0, -1, 2, 0, 1, 1], dtype=np.int64)


def _silhouette_corners(qu, qv, a, cu, cv, ang):  # pragma: no cover - compiled
    """``(argmin, argmax)`` of the silhouette angles seen from ``(qu, qv)`` (outside the
    section), as ``_nan_argext`` of :func:`_silhouette_angles` returns them.

    The extreme corners of a square seen from outside change only where the point crosses
    the line of one of its sides, so away from those lines they follow from the region of
    the point (the table above) without the four ``atan2``.  Within ``1e-9 a`` of a side line
    (where two corners are nearly collinear with the point and rounding could order their
    angles either way), or for NaN, the angles are computed and compared as before: the
    corners are the same as the angles' in every case (tests/lpf/test_viewfactors.py).
    """
    m = 1e-9 * a
    du = abs(qu) - a
    dv = abs(qv) - a
    if abs(du) > m and abs(dv) > m:
        ru = 1 if du < 0 else (0 if qu < 0 else 2)
        rv = 1 if dv < 0 else (0 if qv < 0 else 2)
        return _SIL_MIN[3 * ru + rv], _SIL_MAX[3 * ru + rv]
    _silhouette_angles(qu, qv, a, cu, cv, ang)
    return _nan_argext(ang, False), _nan_argext(ang, True)


def _emitter_box(i, lo1, hi1, a, b, c2, eu, ev, u, v, box):  # pragma: no cover - compiled
    """The emitter-only part of the shadow bounding-box test of :func:`_classify` for patch
    ``i``: ``box`` = (has, lo_u, hi_u, lo_v, hi_v) (``has`` 1.0 if the slab is crossed)."""
    tlo, thi = _slab(0.5 * (lo1[i, b] + hi1[i, b]), c2, a)
    has = thi > tlo
    inf = tlo <= 0.0
    box[0] = 1.0 if has else 0.0
    if not has:
        return
    mid_u = 0.5 * (lo1[i, u] + hi1[i, u])
    mid_v = 0.5 * (lo1[i, v] + hi1[i, v])
    lo_u = math.inf
    hi_u = -math.inf
    lo_v = math.inf
    hi_v = -math.inf
    for cu_sel in range(2):
        for cv_sel in range(2):
            p0 = lo1[i, 0]
            p1 = lo1[i, 1]
            p2 = lo1[i, 2]
            cu = lo1[i, eu] if cu_sel == 0 else hi1[i, eu]
            cv = lo1[i, ev] if cv_sel == 0 else hi1[i, ev]
            if eu == 0:
                p0 = cu
            elif eu == 1:
                p1 = cu
            else:
                p2 = cu
            if ev == 0:
                p0 = cv
            elif ev == 1:
                p1 = cv
            else:
                p2 = cv
            smin, smax = _point_scales(p0 if b == 0 else (p1 if b == 1 else p2), c2, a)
            for which in range(2):
                ax = u if which == 0 else v
                pc = p0 if ax == 0 else (p1 if ax == 1 else p2)
                lo, hi = _bound(pc, mid_u if which == 0 else mid_v, a, inf, smin, smax)
                if which == 0:
                    lo_u = _npmin(lo_u, lo)
                    hi_u = _npmax(hi_u, hi)
                else:
                    lo_v = _npmin(lo_v, lo)
                    hi_v = _npmax(hi_v, hi)
    box[1] = lo_u
    box[2] = hi_u
    box[3] = lo_v
    box[4] = hi_v


def _classify(rest, n2, lo1, hi1, lo2, hi2, a, b, c2, eu, ev, u, v, out):  # pragma: no cover - compiled
    m = rest.shape[0]
    # the shadow box depends on the emitter patch only: computed once per emitter (``rest`` is
    # sorted, so the pairs of one emitter are consecutive; the same values as per pair)
    box = np.empty(5)
    box_i = -1
    for k in range(m):
        i = rest[k] // n2
        j = rest[k] - i * n2
        # certainly visible: both in the closed outer half-space of one cube face
        sure = False
        for c in range(3):
            if _npmin(lo1[i, c], lo2[j, c]) >= a or _npmax(hi1[i, c], hi2[j, c]) <= -a:
                sure = True
        if sure:
            out[k] = 0
            continue
        # shadow bounding box over the emitter corners misses the receiver
        if i != box_i:
            _emitter_box(i, lo1, hi1, a, b, c2, eu, ev, u, v, box)
            box_i = i
        if box[0] == 0.0:
            out[k] = 0
            continue
        lo_u = box[1]
        hi_u = box[2]
        lo_v = box[3]
        hi_v = box[4]
        if hi_u <= lo2[j, u] or lo_u >= hi2[j, u] or hi_v <= lo2[j, v] or lo_v >= hi2[j, v]:
            out[k] = 0
            continue
        # certainly blocked: the swept box (1-τ) R1 + τ R2 inside the cube for some τ
        t_lo = 0.0
        t_hi = 1.0
        for c in range(3):
            for side in range(2):
                if side == 0:
                    f0 = lo1[i, c] + a
                    f1 = lo2[j, c] + a
                else:
                    f0 = a - hi1[i, c]
                    f1 = a - hi2[j, c]
                df = f1 - f0
                root = -f0 / df
                if df > 0:
                    t_lo = _npmax(t_lo, root)
                if df < 0:
                    t_hi = _npmin(t_hi, root)
                if df == 0 and f0 <= 0:
                    t_hi = -1.0
        out[k] = 1 if t_lo < t_hi else 2


if HAVE_NUMBA:
    # The helpers are compiled once each and called (LLVM inlines them in the kernels).
    # ``inline="always"`` (numba IR inlining, the first version) re-typed every helper at
    # each of its ~40 call sites: the same machine arithmetic (the gains agree bit for bit)
    # and the same kernel speed, but 1.7-1.8x the compile time in a fresh environment
    # (docs/performance.md, "First run").
    _npmin = leaf_njit(_npmin)
    _npmax = leaf_njit(_npmax)
    _slab = leaf_njit(_slab)
    _point_scales = leaf_njit(_point_scales)
    _bound = leaf_njit(_bound)
    _silhouette_angles = leaf_njit(_silhouette_angles)
    _emitter_box = leaf_njit(_emitter_box)
    _classify = numba.njit(cache=True, nogil=True, error_model="numpy")(_classify)


def classify_pairs(rest: np.ndarray, n2: int, lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray,
                   hi2: np.ndarray, a: float, b: int, c2: float, eu: int, ev: int, u: int,
                   v: int) -> np.ndarray:
    """Category (0 visible, 1 blocked, 2 partial) of each flat pair index in ``rest``.

    Parameters
    ----------
    rest : ndarray of int64
        Flat pair indices ``i * n2 + j`` (emitter patch ``i``, receiver patch ``j``).
    n2 : int
        Number of receiver patches.
    lo1, hi1, lo2, hi2 : ndarray, shape (n, 3)
        Patch boxes of the emitter and receiver grids, m.
    a : float
        Half side of the cube, m.
    b, c2 : int, float
        Receiver normal axis and plane coordinate (m).
    eu, ev : int
        In-plane axes of the emitter face.
    u, v : int
        In-plane axes of the receiver face.
    """
    out = np.empty(rest.shape[0], dtype=np.int8)
    _classify(np.ascontiguousarray(rest, dtype=np.int64), int(n2), np.ascontiguousarray(lo1),
              np.ascontiguousarray(hi1), np.ascontiguousarray(lo2), np.ascontiguousarray(hi2),
              float(a), int(b), float(c2), int(eu), int(ev), int(u), int(v), out)
    return out


_CU = np.array([-1.0, 1.0, 1.0, -1.0])
_CV = np.array([-1.0, -1.0, 1.0, 1.0])


def _nan_argext(x, want_max):  # pragma: no cover - compiled
    """``np.argmin`` / ``np.argmax`` of a length-4 row (first NaN wins, ties: first)."""
    best = 0
    for k in range(4):
        if x[k] != x[k]:
            return k
    for k in range(1, 4):
        if (x[k] > x[best]) if want_max else (x[k] < x[best]):
            best = k
    return best


def _ref_state(ref, b, u, v, c2, a, cu, cv, ang, st):  # pragma: no cover - compiled
    """The discrete choices of the kink functions frozen at the point ``ref`` (3,), into the
    int array ``st`` (5,): slab crossed, unbounded sides, cone lines used, and the silhouette
    corners of the two cone lines (scratch ``ang`` (4,)).  Shared by all points evaluated
    with the same reference."""
    tlo, thi = _slab(ref[b], c2, a)
    has = thi > tlo
    st[0] = 1 if has else 0
    st[1] = 1 if tlo <= 0.0 else 0
    qu = ref[u]
    qv = ref[v]
    outside = has and (abs(qu) >= a or abs(qv) >= a)
    st[2] = 1 if outside else 0
    if outside:
        st[3], st[4] = _silhouette_corners(qu, qv, a, cu, cv, ang)


def _event_row(p, ref, lo2, hi2, b, u, v, c2, a, cu, cv, st, blo, bhi, e1, e2):  # pragma: no cover - compiled
    """Kink functions of one emitter point ``p`` (3,) with the choices ``st`` of
    :func:`_ref_state` frozen at ``ref`` (3,), receiver box ``lo2``, ``hi2`` (3,), into ``e1``,
    ``e2`` (8,); scratch ``blo``, ``bhi`` (2,)."""
    has = st[0] != 0
    inf = st[1] != 0
    smin, smax = _point_scales(p[b], c2, a)
    col = 0
    for w in range(2):
        ax = u if w == 0 else v
        lo, hi = _bound(p[ax], ref[ax], a, inf, smin, smax)
        blo[w] = lo
        bhi[w] = hi
        for sel in range(2):
            s = lo if sel == 0 else hi
            for ee in range(2):
                e = lo2[ax] if ee == 0 else hi2[ax]
                e1[col] = s - e if (math.isfinite(s) and has) else math.nan
                col += 1
    if st[2] == 0:
        for col in range(8):
            e2[col] = math.nan
        return
    ru0 = _npmax(lo2[u], blo[0])
    ru1 = _npmin(hi2[u], bhi[0])
    rv0 = _npmax(lo2[v], blo[1])
    rv1 = _npmin(hi2[v], bhi[1])
    pu = p[u]
    pv = p[v]
    col = 0
    for wm in range(2):
        cc = st[3 + wm]
        eu = a * cu[cc] - pu
        ev = a * cv[cc] - pv
        for corner in range(4):
            qx = ru0 if (corner == 0 or corner == 3) else ru1
            qy = rv0 if corner < 2 else rv1
            e2[col] = eu * (qy - pv) - ev * (qx - pu)
            col += 1


def _events(p, ref, lo2, hi2, b, u, v, c2, a, cu, cv, e1, e2):  # pragma: no cover - compiled
    ang = np.empty(4)
    st = np.zeros(5, dtype=np.int64)
    blo = np.empty(2)
    bhi = np.empty(2)
    for k in range(p.shape[0]):
        _ref_state(ref[k], b, u, v, c2, a, cu, cv, ang, st)
        _event_row(p[k], ref[k], lo2[k], hi2[k], b, u, v, c2, a, cu, cv, st, blo, bhi, e1[k],
                   e2[k])


if HAVE_NUMBA:
    _nan_argext = leaf_njit(_nan_argext)
    _silhouette_corners = leaf_njit(_silhouette_corners)
    _ref_state = leaf_njit(_ref_state)
    _event_row = leaf_njit(_event_row)
    _events = numba.njit(cache=True, nogil=True, error_model="numpy")(_events)


def shadow_events(p: np.ndarray, ref: np.ndarray, lo2: np.ndarray, hi2: np.ndarray, b: int,
                  u: int, v: int, c2: float, a: float) -> tuple[np.ndarray, np.ndarray]:
    """Compiled :func:`ltpda_py.lpf.viewfactors.shadows._shadow_events` (same columns, same rules).

    Returns ``(e1, e2)``, each of shape ``(m, 8)``; see the numpy function.
    """
    m = p.shape[0]
    e1 = np.empty((m, 8))
    e2 = np.empty((m, 8))
    _events(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(ref, dtype=float),
            np.ascontiguousarray(lo2, dtype=float), np.ascontiguousarray(hi2, dtype=float),
            int(b), int(u), int(v), float(c2), float(a), _CU, _CV, e1, e2)
    return e1, e2


def _shadowed_row(p, lo2, hi2, b, u, v, c2, a, cu, cv, wmode, U, V, NU, NV, dd, ang):  # pragma: no cover - compiled
    """Shadowed view factor of one point ``p`` (3,) to the receiver box ``lo2``, ``hi2`` (3,);
    scratch ``U, V, NU, NV, dd`` (8,), ``ang`` (4,)."""
    pb = p[b]
    pu = p[u]
    pv = p[v]
    tlo, thi = _slab(pb, c2, a)
    has = thi > tlo
    inf = tlo <= 0.0
    smin = 1.0 / (thi if has else 1.0)
    smax = 1.0 / (1.0 if (inf or not has) else tlo)
    su0, su1 = _bound(pu, pu, a, inf, smin, smax)
    sv0, sv1 = _bound(pv, pv, a, inf, smin, smax)
    ru0 = _npmax(lo2[u], su0)
    ru1 = _npmin(hi2[u], su1)
    rv0 = _npmax(lo2[v], sv0)
    rv1 = _npmin(hi2[v], sv1)
    if not (has and ru1 > ru0 and rv1 > rv0):
        return 0.0
    n = 4
    U[0], U[1], U[2], U[3] = ru0, ru1, ru1, ru0
    V[0], V[1], V[2], V[3] = rv0, rv0, rv1, rv1
    ok = True
    if abs(pu) >= a or abs(pv) >= a:
        cmin, cmax = _silhouette_corners(pu, pv, a, cu, cv, ang)
        for wm in range(2):
            cc = cmin if wm == 0 else cmax
            sg = 1.0 if wm == 0 else -1.0
            eu = a * cu[cc] - pu
            ev = a * cv[cc] - pv
            A = sg * ev
            B = -sg * eu
            C = sg * (ev * pu - eu * pv)
            n_in = 0
            for i in range(n):
                dd[i] = A * U[i] + B * V[i] - C
                if dd[i] <= 0.0:
                    n_in += 1
            if n_in == 0:
                ok = False
                break
            if n_in == n:
                continue
            cnt = 0
            for i in range(n):
                j = i + 1 if i + 1 < n else 0
                ins_i = dd[i] <= 0.0
                ins_j = dd[j] <= 0.0
                if ins_i:
                    NU[cnt] = U[i]
                    NV[cnt] = V[i]
                    cnt += 1
                if ins_i != ins_j:
                    t = dd[i] / (dd[i] - dd[j])
                    NU[cnt] = U[i] + t * (U[j] - U[i])
                    NV[cnt] = V[i] + t * (V[j] - V[i])
                    cnt += 1
            if cnt < 3:
                ok = False
                break
            for i in range(cnt):
                U[i] = NU[i]
                V[i] = NV[i]
            n = cnt
    if not ok:
        return 0.0
    h = c2 - pb
    s = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        x = U[i] - pu
        y = V[i] - pv
        xn = U[j] - pu
        yn = V[j] - pv
        gz = x * yn - y * xn
        gx = h * (y - yn)
        gy = h * (xn - x)
        gn = math.sqrt(gx * gx + gy * gy + gz * gz)
        if gn > 0:
            th = math.atan2(gn, x * xn + y * yn + h * h)
            g = gz if wmode == 0 else (gx if wmode == 1 else gy)
            s += th * g / gn
    return abs(s) / (2.0 * math.pi)


def _shadowed(p, lo2, hi2, b, u, v, c2, a, cu, cv, wmode, out):  # pragma: no cover - compiled
    """Compiled ``_shadowed_point_view_factors`` (same clipping order, same Lambert sum)."""
    U = np.empty(8)
    V = np.empty(8)
    NU = np.empty(8)
    NV = np.empty(8)
    dd = np.empty(8)
    ang = np.empty(4)
    for k in range(p.shape[0]):
        out[k] = _shadowed_row(p[k], lo2[k], hi2[k], b, u, v, c2, a, cu, cv, wmode, U, V, NU, NV,
                               dd, ang)


if HAVE_NUMBA:
    _shadowed_row = leaf_njit(_shadowed_row)
    _shadowed = numba.njit(cache=True, nogil=True, error_model="numpy")(_shadowed)


def shadowed_point_view_factors(p: np.ndarray, lo2: np.ndarray, hi2: np.ndarray, b: int, u: int,
                                v: int, c2: float, a: float, wmode: int) -> np.ndarray:
    """Compiled :func:`ltpda_py.lpf.viewfactors.shadows._shadowed_point_view_factors`.

    ``wmode`` selects the emitter normal: 0 the receiver normal, 1 / 2 its first / second
    in-plane axis. Returns the shadowed view factors, shape ``(m,)``.
    """
    out = np.empty(p.shape[0])
    _shadowed(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(lo2, dtype=float),
              np.ascontiguousarray(hi2, dtype=float), int(b), int(u), int(v), float(c2),
              float(a), _CU, _CV, int(wmode), out)
    return out
