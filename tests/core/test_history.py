"""History nodes: content ids, canonical parameters, nesting, selectors, provenance, seeds.

Oracles: a second, independent build of the same computation (in this process and in a
fresh interpreter with a different hash seed), the operation signatures read with
``inspect``, json/float round trips done here, and numpy's PCG64 generator used directly.
"""

from __future__ import annotations

import gc
import inspect
import json
import os
import re
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest
from conftest import build_chain

import ltpda_py as lp
from ltpda_py.core.history import History, Node

CALLS = {"affine": 0}


@lp.operation("tests.affine", 1)
def affine(x, a: float = 2.0, b: float = 1.0):
    """A user-level operation made of three nested operations."""
    CALLS["affine"] += 1
    return (x * a + b).with_name("affine")


@lp.operation("tests.pair", 1, multi_output=True)
def pair(x):
    return (x * 1.0).with_name("one"), (x * 2.0).with_name("two")


def _ids(obj):
    return [n.id for n in obj.history.nodes()]


# ---------------------------------------------------------------------------- identity


def test_same_computation_same_id_in_process():
    a, b = build_chain(), build_chain()
    assert a["result"] is not b["result"]
    assert a["result"].history.id == b["result"].history.id
    assert _ids(a["result"]) == _ids(b["result"])
    assert a["result"].history.node is not b["result"].history.node


def test_id_format():
    nid = lp.TimeSeries([1.0]).history.id
    assert re.fullmatch(r"[0-9a-f]{40}", nid)


@pytest.mark.parametrize(
    "variant",
    [
        dict(fs=2.0),
        dict(nsecs=30.0),
        dict(period=9.0),
        dict(duty=0.3),
        dict(amplitude=0.02),
        dict(units="K"),
        dict(start=1.0),
        dict(duration=10.0),
        dict(delay=1.0),
        dict(name="other"),
        dict(t0=1.0),
        dict(low=-0.01),
    ],
)
def test_different_parameter_different_id(variant):
    base = dict(fs=1.0, nsecs=20.0, period=8.0, duty=0.5, amplitude=0.01, units="W", name="H")
    ref = lp.waveform.square(**base).history.id
    assert lp.waveform.square(**{**base, **variant}).history.id != ref


def test_different_inputs_or_selector_different_id():
    x = lp.TimeSeries(np.arange(10.0), name="x")
    assert (x * 2).history.id != (lp.TimeSeries(np.arange(10.0) + 1, name="x") * 2).history.id
    parts = lp.split(x, samples=[[0, 5], [5, 10]])
    a, b = parts["x_0"], parts["x_1"]
    assert a.history.node is b.history.node
    assert (a.history.selector, b.history.selector) == ("x_0", "x_1")
    # same node, different selector -> consumers differ
    assert lp.TimeSeries(a.y, name="x_0").history.id != a.history.id
    assert abs(a).history.id != abs(b).with_name("x_0").history.id
    # operand order matters for non-commutative ops
    p, q = lp.TimeSeries(np.arange(5.0), name="p"), lp.TimeSeries(np.arange(5.0) + 1, name="q")
    assert (p - q).history.id != (q - p).history.id


def test_defaults_are_recorded():
    sq = lp.waveform.square(fs=1.0, nsecs=20.0, period=8.0)
    params = sq.history.node.params
    sig = inspect.signature(lp.waveform.square)
    assert set(params) == set(sig.parameters)
    for pname, p in sig.parameters.items():
        if p.default is not inspect.Parameter.empty and pname not in ("units", "name"):
            assert params[pname] == p.default, pname
    assert params["units"] == "" and params["name"] == "square"
    wn = lp.noise.white(fs=1.0, nsecs=4.0, seed=3)
    assert set(wn.history.node.params) == set(inspect.signature(lp.noise.white).parameters)


def _make_default_op(default):
    def op_with_default(x, a: float = default):
        return x * a

    return op_with_default


def test_later_change_of_default_does_not_change_replay():
    name = "tests.changing_default"
    lp.operation(name, 1)(_make_default_op(1.5))
    from ltpda_py.core.registry import lookup

    x = lp.TimeSeries([1.0, 2.0], name="x")
    made = lookup(name, 1).wrapper(x)
    np.testing.assert_array_equal(made.y, [1.5, 3.0])
    # the installation's default changes (same operation, same version): replay must not care
    lp.operation(name, 1)(_make_default_op(7.0))
    again = lp.replay(made)
    np.testing.assert_array_equal(again.y, [1.5, 3.0])
    assert again.history.id == made.history.id


@pytest.mark.parametrize(
    "x",
    [
        0.1 + 0.2,
        1 / 3,
        5e-324,
        1.7976931348623157e308,
        -0.0,
        2.0**-1074 * 3,
        123456789.12345679,
        np.float64(0.1) * 3,
    ],
)
def test_float_parameters_round_trip_exactly(x, tmp_path):
    c = lp.TimeSeries([1.0, 2.0], t0=float(x), name="c")
    stored = json.loads(c.history.node.params_json)["t0"]
    assert stored == x and np.copysign(1.0, stored) == np.copysign(1.0, x)
    # the decoded call argument is the very same double
    assert c.history.node.call_arguments([])["t0"] == x
    # through a file, too
    lp.save(c, tmp_path / "c.nc")
    back = lp.load(tmp_path / "c.nc")
    assert back.history.id == c.history.id
    assert json.loads(back.history.node.params_json)["t0"] == x
    assert back.t0 == x and lp.replay(back).t0 == x


def test_nearby_floats_give_different_ids():
    assert lp.Constant(0.1 + 0.2).history.id != lp.Constant(0.3).history.id
    assert lp.Constant(np.nextafter(1.0, 2.0)).history.id != lp.Constant(1.0).history.id


def test_non_finite_and_complex_parameters_tagged_and_replayed():
    c = lp.Constant(float("nan"))
    assert c.history.node.params["value"] == {"$float": "nan"}
    back = lp.replay(c)
    assert np.isnan(float(back))
    z = lp.Constant(1.5 - 2.0j)
    assert z.history.node.params["value"] == {"$complex": [1.5, -2.0]}
    assert complex(lp.replay(z).value) == 1.5 - 2.0j
    inf = lp.Constant(-np.inf)
    assert inf.history.node.params["value"] == {"$float": "-inf"}


def test_numpy_scalars_canonicalised_like_python_numbers():
    a = lp.waveform.square(fs=np.float64(1.0), nsecs=np.int64(20), period=8.0, duty=np.float32(0.5))
    b = lp.waveform.square(fs=1.0, nsecs=20.0, period=8.0, duty=0.5)
    assert a.history.id == b.history.id


def test_arrays_become_content_addressed_blobs():
    y = np.arange(8.0)
    a = lp.TimeSeries(y, name="y")
    (bid,) = a.history.node.blobs
    assert a.history.node.params["y"] == {"$blob": bid}
    import hashlib

    h = hashlib.sha256()
    h.update(f"{y.dtype.str}|{y.shape}|".encode())
    h.update(y.tobytes())
    assert bid == h.hexdigest()[:40]
    # same bytes, different dtype -> a different blob
    b = lp.TimeSeries(y.astype(np.float32), name="y")
    assert b.history.id != a.history.id


def test_unrecordable_parameter_is_a_history_error():
    with pytest.raises(lp.HistoryError, match="description"):
        lp.TimeSeries([1.0], description=object())
    with pytest.raises(lp.HistoryError):
        lp.Collection({"$bad": lp.Constant(1.0, name="$bad")})


def test_ids_identical_across_processes(chain_source, subprocess_env):
    here = _ids(build_chain()["result"])
    code = chain_source + "\nprint('\\n'.join(n.id for n in result.history.nodes()))\n"
    outs = []
    for hashseed in ("1", "4242"):
        env = dict(subprocess_env, PYTHONHASHSEED=hashseed)
        proc = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            env=env,
            timeout=60,
            cwd=os.getcwd(),
        )
        assert proc.returncode == 0, proc.stderr
        outs.append(proc.stdout.split())
    assert outs[0] == here
    assert outs[1] == here


# ---------------------------------------------------------------------------- nesting, selectors


def test_nested_calls_record_one_node():
    x = lp.TimeSeries([1.0, 2.0, 3.0], name="x")
    out = affine(x, a=3.0)
    np.testing.assert_array_equal(out.y, [4.0, 7.0, 10.0])
    assert out.name == "affine"
    assert out.history.op == "tests.affine"
    assert len(out.history) == 2  # the leaf and the user-level call
    assert out.history.node.inputs == ((x.history.node, None),)
    assert out.history.node.params == {"x": {"$in": 0}, "a": 3.0, "b": 1.0}
    # after the nested call, recording is on again
    assert len((out * 2).history) == 3


def test_nested_call_still_validates_its_arguments():
    """A call nested in an operation records no node, but its input checks must still run."""

    @lp.operation("tests.nested_bad_fs", 1)
    def nested_bad_fs(x):
        return lp.TimeSeries(x.y, fs=-1.0, name="bad")

    with pytest.raises(lp.ShapeError, match="fs"):
        nested_bad_fs(lp.TimeSeries([1.0, 2.0], name="x"))


def test_multi_output_one_node_with_selectors():
    x = lp.TimeSeries([1.0, 2.0], name="x")
    one, two = pair(x)
    assert one.history.node is two.history.node
    assert (one.history.selector, two.history.selector) == (0, 1)
    np.testing.assert_array_equal(two.y, [2.0, 4.0])
    s = two * 1.0
    assert s.history.node.inputs[0] == (two.history.node, 1)
    np.testing.assert_array_equal(lp.replay(two).y, two.y)
    coll = lp.split(lp.TimeSeries(np.arange(6.0), name="z"), samples=[[0, 2], [2, 6]])
    assert isinstance(coll, lp.Collection) and coll.history.selector is None
    assert [m.history.selector for m in coll] == ["z_0", "z_1"]
    assert all(m.history.node is coll.history.node for m in coll)


def test_user_collection_keeps_member_histories():
    a = lp.Constant(1.0, name="a")
    b = (a * 2).with_name("b")
    c = lp.Collection([a, b], name="ab")
    assert c["a"].history is a.history and c["b"].history is b.history
    assert c.history.op == "Collection"
    assert [p for p, _ in c.history.node.inputs] == [a.history.node, b.history.node]


# ---------------------------------------------------------------------------- provenance


def test_provenance_outside_the_id():
    p1 = Node("x.op", 1, '{"a":1}', provenance={"user": "alice", "utc": 1.0})
    p2 = Node("x.op", 1, '{"a":1}', provenance={"user": "bob", "utc": 2.0, "host": "elsewhere"})
    assert p1.id == p2.id
    a = lp.TimeSeries([1.0], name="t")
    time.sleep(0.01)
    b = lp.TimeSeries([1.0], name="t")
    assert a.history.node.provenance["utc"] != b.history.node.provenance["utc"]
    assert a.history.id == b.history.id


def test_provenance_is_recorded():
    from ltpda_py.core.history import provenance_json

    node = lp.TimeSeries([1.0]).history.node
    prov = json.loads(provenance_json(node))
    for key in ("utc", "user", "host", "python", "numpy", "ltpda_py"):
        assert key in prov, key
    assert abs(prov["utc"] - time.time()) < 60


def test_stored_id_that_does_not_match_is_tamper():
    good = Node("x.op", 1, '{"a":1}')
    with pytest.raises(lp.TamperError, match=r"x\.op"):
        Node("x.op", 1, '{"a":2}', id=good.id)


# ---------------------------------------------------------------------------- seeds


def test_seed_recorded_and_reproducible():
    a = lp.noise.white(fs=10.0, nsecs=10.0, sigma=2.0, seed=11)
    b = lp.noise.white(fs=10.0, nsecs=10.0, sigma=2.0, seed=11)
    assert a.history.node.params["seed"] == 11
    assert a.y.tobytes() == b.y.tobytes() and a.history.id == b.history.id
    c = lp.noise.white(fs=10.0, nsecs=10.0, sigma=2.0, seed=12)
    assert not np.array_equal(a.y, c.y) and c.history.id != a.history.id


def test_seed_drawn_and_recorded_when_none():
    a = lp.noise.white(fs=10.0, nsecs=10.0, seed=None)
    b = lp.noise.white(fs=10.0, nsecs=10.0)
    sa, sb = a.history.node.params["seed"], b.history.node.params["seed"]
    assert isinstance(sa, int) and sa >= 0 and sa != sb
    assert not np.array_equal(a.y, b.y)
    # the recorded seed alone reproduces the data (replay, and numpy's PCG64 directly)
    assert lp.replay(a).y.tobytes() == a.y.tobytes()
    direct = np.random.Generator(np.random.PCG64(sa)).standard_normal(100)
    np.testing.assert_array_equal(a.y, direct)
    with pytest.raises(lp.ShapeError, match="seed"):
        lp.noise.white(fs=1.0, nsecs=1.0, seed=-1)
    with pytest.raises(lp.ShapeError, match="seed"):
        lp.noise.white(fs=1.0, nsecs=1.0, seed=1.5)


# ---------------------------------------------------------------------------- no global registry


def test_nodes_are_freed_with_their_objects():
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for _ in range(5):
            big = lp.TimeSeries(np.ones(1_000_000), name="big")  # 8 MB blob + 8 MB data
            big = (big * 2).with_name("b2")
            del big
        gc.collect()
        after = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert after - base < 4_000_000, "history nodes (or their blobs) are being kept alive"


def test_history_walk_is_topological():
    res = build_chain()["result"]
    nodes = res.history.nodes()
    pos = {n.id: i for i, n in enumerate(nodes)}
    assert len(pos) == len(nodes)
    for n in nodes:
        for parent, _ in n.inputs:
            assert pos[parent.id] < pos[n.id]
    assert nodes[-1] is res.history.node
    assert isinstance(res.history, History) and len(res.history) == len(nodes)


@pytest.mark.parametrize("val", ["nan:3ff0000000000000", "nan:fff8", "nan:FFF8000000000000", "1.5", "infinity", 3])
def test_float_tag_values_other_than_nonfinite_ones_are_refused(val):
    """``$float`` holds "nan", "inf", "-inf" or "nan:<16 hex digits of a NaN>"; anything else
    in a stored history is a HistoryError (a finite number was accepted by ``float(val)``)."""
    from ltpda_py.core.canonical import decode

    with pytest.raises(lp.HistoryError, match=r"\$float"):
        decode({"$float": val}, [], {})


def test_float_tag_round_trips_nan_bits():
    import struct

    from ltpda_py.core.canonical import _float, decode

    for bits in ("fff8000000000000", "7ff8000000000001", "7ff8000000000000"):
        x = struct.unpack(">d", bytes.fromhex(bits))[0]
        back = decode(_float(x), [], {})
        assert struct.pack(">d", back).hex() == bits
