"""Property tests (hypothesis): save→load is identity; replay is identity for random chains.

Oracles: the in-memory object (bytes, metadata, node ids) for save→load; for replay, the
original computation's bytes, and a numpy evaluation of the same chain on the raw arrays.
Examples are kept few (25) so that the file runs in well under 30 s.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from conftest import assert_same_object
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import ltpda_py as lp

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

UNITS = ["", "K", "W", "m s-2", "Hz(-1/2)", "K2/Hz", "N m", "mK", "V / Hz(1/2)", "kg m2"]
finite = st.floats(
    allow_nan=False, allow_infinity=False, width=64, min_value=-1e200, max_value=1e200
)
names = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=0, max_size=12).filter(
    lambda s: s not in (".", ".."))  # reserved path components: refused, tested separately


@st.composite
def series(draw):
    n = draw(st.integers(1, 40))
    is_complex = draw(st.booleans())
    y = draw(hnp.arrays(np.float64, n, elements=finite))
    if is_complex:
        y = y + 1j * draw(hnp.arrays(np.float64, n, elements=finite))
    dy = draw(st.one_of(st.none(), hnp.arrays(np.float64, n, elements=st.floats(0, 1e10))))
    fs = draw(st.floats(1e-3, 1e4, allow_nan=False))
    t0 = draw(st.floats(-1e6, 1e6, allow_nan=False))
    kind = draw(st.sampled_from(["ts", "fs", "const"]))
    units = draw(st.sampled_from(UNITS))
    name = draw(names)
    if kind == "ts":
        return lp.TimeSeries(
            y, fs=fs, t0=t0, units=units, dy=dy, name=name, description=draw(names)
        )
    if kind == "fs":
        f = np.cumsum(draw(hnp.arrays(np.float64, n, elements=st.floats(1e-3, 10.0))))
        return lp.FrequencySeries(f, y, units=units, dy=dy, name=name)
    return lp.Constant(y, units=units, dy=dy, name=name)


@SETTINGS
@given(series())
def test_save_load_is_identity(obj):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.nc"
        lp.save(obj, path)
        back = lp.load(path)
    assert_same_object(obj, back)
    assert back.description == obj.description
    assert [n.id for n in back.history.nodes()] == [n.id for n in obj.history.nodes()]


# random chains ------------------------------------------------------------------------------

# (name, function on AO, function on (y, units-scale) numpy arrays); all warning-free for any
# finite input in [-10, 10] scaled by at most 2 per step
OPS = [
    ("add_const", lambda a, c: a + lp.Constant(c, units=a.units), lambda y, c: y + c),
    ("mul_num", lambda a, c: a * c, lambda y, c: y * c),
    ("neg", lambda a, c: -a, lambda y, c: -y),
    ("abs", lambda a, c: abs(a), lambda y, c: np.abs(y)),
    ("sin", lambda a, c: np.sin(a / lp.Constant(1.0, units=a.units)), lambda y, c: np.sin(y)),
    ("square", lambda a, c: (a * a) ** 0.5, lambda y, c: (y * y) ** 0.5),
    ("twice", lambda a, c: a + a, lambda y, c: y + y),
    ("rename", lambda a, c: a.with_name(f"v{c:.3f}"), lambda y, c: y),
    (
        "mK_and_back",
        lambda a, c: a.to("mK").to("K") if a.units == lp.TimeSeries([0.0], units="K").units else a,
        lambda y, c: y,
    ),
]


@st.composite
def chains(draw):
    n = draw(st.integers(4, 32))
    y = draw(hnp.arrays(np.float64, n, elements=st.floats(-10, 10, allow_nan=False)))
    units = draw(st.sampled_from(["K", "", "W"]))
    steps = draw(
        st.lists(
            st.tuples(st.integers(0, len(OPS) - 1), st.floats(-2, 2, allow_nan=False)),
            min_size=1,
            max_size=12,
        )
    )
    return y, units, steps


@SETTINGS
@given(chains())
def test_replay_is_identity_for_random_chains(chain):
    y, units, steps = chain
    obj = lp.TimeSeries(y, fs=4.0, units=units, name="x")
    ref = y.copy()
    for k, c in steps:
        _, fn, _np = OPS[k]
        obj = fn(obj, c)
        ref = _np(ref, c)
    np.testing.assert_allclose(obj.y, ref, rtol=1e-12, atol=1e-12)
    again = lp.replay(obj)
    assert_same_object(obj, again)
    # building the same chain again gives the same id (and bytes)
    rebuilt = lp.TimeSeries(y, fs=4.0, units=units, name="x")
    for k, c in steps:
        rebuilt = OPS[k][1](rebuilt, c)
    assert rebuilt.history.id == obj.history.id
    assert rebuilt.y.tobytes() == obj.y.tobytes()


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains())
def test_replay_after_save_load_for_random_chains(chain):
    y, units, steps = chain
    obj = lp.TimeSeries(y, fs=4.0, units=units, name="x")
    for k, c in steps:
        obj = OPS[k][1](obj, c)
    with tempfile.TemporaryDirectory() as tmp:
        lp.save(obj, Path(tmp) / "c.nc")
        back = lp.load(Path(tmp) / "c.nc")
    assert_same_object(obj, lp.replay(back))
