"""Script export: the generated script, run on its own, rebuilds the object bit-identically.

Oracles: the script is executed with ``exec`` in a clean namespace and as a file in a fresh
interpreter; results are compared byte for byte with the original object and by node id.
"""

from __future__ import annotations

import ast
import time

import numpy as np
import pytest
from conftest import build_chain

import ltpda_py as lp


def _exec(code: str, var: str = "result"):
    ast.parse(code)
    ns: dict = {}
    exec(compile(code, "<ltpda script>", "exec"), ns)
    return ns[var]


def test_script_rebuilds_chain_bit_identically(same_object):
    q = build_chain()["Q"]
    code = q.history.to_script()
    again = _exec(code)
    same_object(q, again)
    assert [n.id for n in again.history.nodes()] == [n.id for n in q.history.nodes()]


def test_script_uses_public_api_only():
    code = build_chain()["Q"].history.to_script()
    tree = ast.parse(code)
    imported = {
        a.name
        for node in ast.walk(tree)
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for a in node.names
    }
    assert imported <= {"numpy", "ltpda_py", "astropy.units", "Fraction"}
    assert "_make" not in code and "_replace" not in code and "_with_history" not in code


@pytest.mark.parametrize(
    "make",
    [
        lambda: lp.join(
            list(
                lp.split(
                    lp.noise.white(fs=4.0, nsecs=10.0, seed=None, units="m", name="w"),
                    times=[[0.0, 4.0], [4.0, 10.0]],
                )
            ),
            name="w",
        ),
        lambda: (lp.TimeSeries(np.array([1 + 2j, np.nan, -0.0]), name="class") * 1j).with_name(
            "def"
        ),
        lambda: lp.waveform.sine(
            fs=8.0,
            nsecs=2.0,
            f=[0.5, 1.5],
            amplitude=[1.0, 0.25],
            phase=[0.0, 0.3],
            units="V",
            name="np",
        ),
        lambda: np.sqrt(lp.FrequencySeries([0.0, 1.0], [4.0, 9.0], units="K2/Hz", name="psd")),
        lambda: lp.XYData([0.0, 1.0], [1.0, 2.0], xunits="m", units="N", name="u") ** 2,
        lambda: lp.Collection(
            [lp.Constant([1.5], units="m", name="a"), lp.Constant([[1.0, 2.0]], name="b")],
            name="pair",
        ),
        lambda: (
            lp.TimeSeries(
                [1.0, 2.0],
                fs=0.1 + 0.2,
                t0=-0.0,
                epoch="2016-01-01T00:00:00Z",
                units="Hz(-1/2)",
                dy=[0.1, 0.2],
                name="x",
            )
            ** (1 / 3)
        ),
    ],
)
def test_script_round_trip_various(make, same_object):
    obj = make()
    again = _exec(obj.history.to_script())
    if isinstance(obj, lp.Collection):
        assert again.history.id == obj.history.id and again.names == obj.names
        for a, b in zip(obj, again):
            same_object(a, b)
    else:
        same_object(obj, again)


def test_script_from_file_runs_in_fresh_process(saved_chain, tmp_path, run_python):
    path, obj = saved_chain
    back = lp.load(path)
    script = tmp_path / "rebuild.py"
    script.write_text(
        back.history.to_script(name="Q") + "\nprint(Q.history.id, Q.y.tobytes().hex())\n"
    )
    proc = run_python(
        f"import runpy; runpy.run_path({str(script)!r}, run_name='__main__')", cwd=tmp_path
    )
    assert proc.stdout.split() == [obj.history.id, obj.y.tobytes().hex()]


def test_large_arrays_read_from_file_small_ones_inlined(tmp_path, same_object):
    big = lp.TimeSeries(np.sin(np.arange(100_010) * 0.01), fs=10.0, units="K", name="big")
    small = lp.TimeSeries(np.arange(5.0), fs=10.0, t0=10_001.0, units="K", name="small")
    res = lp.join([big, small], name="joined")
    path = tmp_path / "big.nc"
    lp.save(res, path)
    back = lp.load(path)
    code = back.history.to_script()
    assert code.count("lp.io.read_blob(") == 1
    assert str(path) in code
    assert "np.array([0.0, 1.0, 2.0, 3.0, 4.0]" in code
    assert len(code) < 20_000, "the large array must not be inlined"
    same_object(res, _exec(code))
    # in memory (no file), everything is inlined and still exact
    inline = res.history.to_script()
    assert "read_blob" not in inline
    same_object(res, _exec(inline))
    # an explicit blob file and limit
    forced = res.history.to_script(blob_file=str(path), inline_limit=3)
    assert forced.count("lp.io.read_blob(") == 2
    same_object(res, _exec(forced))


def test_read_blob_checks_and_reports(tmp_path):
    ts = lp.TimeSeries(np.arange(10.0) * 0.5, name="x")
    path = tmp_path / "x.nc"
    lp.save(ts * 2, path)
    (bid,) = ts.history.node.blobs
    np.testing.assert_array_equal(lp.io.read_blob(path, bid), np.arange(10.0) * 0.5)
    with pytest.raises(KeyError):
        lp.io.read_blob(path, "0" * 40)


def test_script_is_deterministic_and_names_are_not_timestamps(chain_source, run_python):
    a = build_chain()["Q"].history.to_script()
    time.sleep(0.01)
    b = build_chain()["Q"].history.to_script()
    assert a == b
    other = run_python(
        chain_source + "\nimport sys\nsys.stdout.write(result.history.to_script())\n"
    ).stdout
    assert other == a
    tree = ast.parse(a)
    targets = [
        t.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign)
        for t in node.targets
        if isinstance(t, ast.Name)
    ]
    assert len(targets) == len(set(targets))
    assert {"T", "H", "n", "k", "P", "Q"} <= set(targets)
    assert targets[-1] == "result"


def test_variable_names_never_shadow_modules():
    obj = lp.Constant([1.0], name="np") + lp.Constant([2.0], name="lp")
    code = obj.history.to_script()
    again = _exec(code)
    np.testing.assert_array_equal(again.value, [3.0])
    assert again.history.id == obj.history.id


def _bits(values):
    return np.array(values, dtype=np.uint64).view(np.float64)


@pytest.mark.parametrize("y", [
    np.array([1.0, -np.nan, 2.0]),                                       # a negative NaN
    np.concatenate([[0.5], _bits([0x7FF8000000000001, 0x7FF0000000000002])]),  # quiet and signalling payloads
    np.array([1.0, np.nan, -0.0]),                                       # plain NaN and -0.0: literals
])
def test_inlined_arrays_keep_every_nan_bit(y):
    """A negative or payload NaN was written float('nan'): the script rebuilt other bytes and
    its final assert failed (probe of session 12). Oracle: the bytes of the input."""
    ts = lp.TimeSeries(y, fs=1.0, name="x")
    again = _exec(ts.history.to_script(), "x")
    assert again.y.tobytes() == y.tobytes() == ts.y.tobytes()
    assert again.history.id == ts.history.id


def test_complex_arrays_keep_a_negative_nan_imaginary_part():
    z = np.array([1 + 1j, complex(1.0, -np.nan)])
    c = lp.Constant(z, name="z")
    again = _exec(c.history.to_script(), "z")
    assert np.asarray(again.value).tobytes() == z.tobytes()


@pytest.mark.parametrize("bits", [0xFFF8000000000000, 0x7FF8000000000001, 0xFFF8000000000003])
def test_scalar_nan_parameters_keep_their_bits(bits, tmp_path):
    """A scalar NaN parameter was recorded as ``{"$float": "nan"}`` whatever its sign or
    payload, so ``ts * (-nan)`` replayed to other bytes than it computed (left alone in
    session 12). Oracle: the bytes numpy gives for the same product, before and after replay,
    through a file and through the exported script."""
    x = _bits([bits])[0].item()
    ts = lp.TimeSeries(np.array([1.0, 2.0, 3.0]), fs=1.0, name="x")
    out = ts * x
    expected = (np.array([1.0, 2.0, 3.0]) * np.float64(x)).tobytes()
    assert out.y.tobytes() == expected
    path = tmp_path / "nan.nc"
    lp.save(out, path)
    back = lp.load(path)
    again = lp.replay(back)
    assert again.y.tobytes() == expected
    assert again.history.id == out.history.id
    script = _exec(out.history.to_script())
    assert script.y.tobytes() == expected
    assert script.history.id == out.history.id


def test_plain_nan_parameters_keep_their_encoding():
    """float('nan') is still written ``"nan"``: histories recorded before keep their ids."""
    out = lp.TimeSeries(np.array([1.0]), fs=1.0) * float("nan")
    assert '{"$float":"nan"}' in out.history.node.params_json
    assert "struct" not in out.history.to_script()
