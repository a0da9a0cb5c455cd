"""Invariant zeros (issue 12, defect 1) against hand-derived cases, a rank test of the
system matrix, and python-control (``StateSpace.zeros``: QZ of the pencil for square
systems; SLICOT ``AB08ND`` through slycot, when installed, for non-square ones).

Hand-derived cases state the system matrix :math:`P(s) = [[A - sI, B], [C, D]]` and where it
loses rank.
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.registry import lookup
from ltpda_py.ssm._zeros import invariant_zeros, transmission_zeros_v1

control = pytest.importorskip("control")


def _P(A, B, C, D, s):
    return np.block([[A - s * np.eye(A.shape[0]), B], [C, D]])


def _normal_rank(A, B, C, D, seed=0):
    rng = np.random.default_rng(seed)
    s = complex(*rng.standard_normal(2))
    return np.linalg.matrix_rank(_P(A, B, C, D, s))


def _rank_drops(A, B, C, D, z, rtol=1e-8):
    """True when P(z) has a rank below the normal rank (smallest relevant singular value)."""
    P = _P(A, B, C, D, z)
    sv = np.linalg.svd(P, compute_uv=False)
    r = _normal_rank(A, B, C, D)
    return sv[r - 1] <= rtol * sv[0]


# ----------------------------------------------------------------------------- the defect
def test_uncontrollable_but_observable_mode_of_a_tall_system_is_no_zero():
    # P(s) = [[-1-s, 0, 1], [0, -2-s, 0], [1, 0, 0], [0, 1, 0]]: rows 3, 4 and 1 give full
    # column rank 3 for every s, so there is no zero (version 1 reported s = -2)
    A, B, C, D = np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), np.eye(2), np.zeros((2, 1))
    assert not _rank_drops(A, B, C, D, -2.0)
    assert invariant_zeros(A, B, C, D).size == 0
    np.testing.assert_allclose(transmission_zeros_v1(A, B, C, D), [-2.0])  # the old defect
    m = lp.StateSpaceModel(A, B, C, D, name="tall")
    assert lp.ssm.zeros(m).value.size == 0 and m.zeros().value.size == 0


def test_unobservable_but_controllable_mode_of_a_wide_system_is_no_zero():
    A, B, C, D = np.diag([-1.0, -2.0]), np.eye(2), np.array([[1.0, 0.0]]), np.zeros((1, 2))
    assert not _rank_drops(A, B, C, D, -2.0)
    assert invariant_zeros(A, B, C, D).size == 0


def test_decoupled_mode_of_a_tall_system_is_a_zero():
    # the mode at -2 is neither controllable nor observable: column 2 of P(-2) is zero
    A, B = np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]])
    C, D = np.array([[1.0, 0.0], [2.0, 0.0]]), np.zeros((2, 1))
    assert _rank_drops(A, B, C, D, -2.0)
    np.testing.assert_allclose(invariant_zeros(A, B, C, D), [-2.0], atol=1e-12)


def test_uncontrollable_mode_of_a_square_system_is_a_zero():
    # SISO realisation of 1/(s+1) with an extra uncontrollable mode at -2:
    # det P(s) = det [[-1-s, 0, 1], [0, -2-s, 0], [1, 1, 0]] = s + 2
    A, B, C, D = np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), np.array([[1.0, 1.0]]), np.zeros((1, 1))
    np.testing.assert_allclose(invariant_zeros(A, B, C, D), [-2.0], atol=1e-12)
    np.testing.assert_allclose(control.ss(A, B, C, D).zeros(), [-2.0], atol=1e-12)


def test_wide_and_tall_systems_with_a_common_numerator():
    # G(s) = [(s+3)/(s+1), (s+3)/(s+2)] = [1 + 2/(s+1), 1 + 1/(s+2)]: G(-3) = 0, one zero at -3
    A, B, C, D = np.diag([-1.0, -2.0]), np.diag([2.0, 1.0]), np.array([[1.0, 1.0]]), np.array([[1.0, 1.0]])
    np.testing.assert_allclose(invariant_zeros(A, B, C, D), [-3.0], rtol=1e-12)
    np.testing.assert_allclose(invariant_zeros(A.T, C.T, B.T, D.T), [-3.0], rtol=1e-12)  # tall
    assert _rank_drops(A, B, C, D, -3.0)


def test_tall_cascade_with_a_zero_and_an_uncontrollable_mode():
    # (s+2)/(s+5) feeding [1/(s+1); 1/(s+3)], plus a mode at -4 that no input reaches but
    # both outputs see: the only zero is -2
    A = np.array([[-5.0, 0, 0, 0], [-3.0, -1, 0, 0], [-3.0, 0, -3, 0], [0, 0, 0, -4]])
    B = np.array([[1.0], [1.0], [1.0], [0.0]])
    C = np.array([[0.0, 1, 0, 1], [0.0, 0, 1, 1]])
    D = np.zeros((2, 1))
    np.testing.assert_allclose(invariant_zeros(A, B, C, D), [-2.0], rtol=1e-10)
    assert not _rank_drops(A, B, C, D, -4.0)


def test_no_inputs_or_no_outputs():
    A, C = np.diag([-1.0, -2.0]), np.array([[1.0, 0.0]])
    # P(s) = [[A - sI], [C]] loses rank at the unobservable mode only
    np.testing.assert_allclose(invariant_zeros(A, np.zeros((2, 0)), C, np.zeros((1, 0))), [-2.0])
    assert invariant_zeros(A, np.zeros((2, 0)), np.eye(2), np.zeros((2, 0))).size == 0
    assert invariant_zeros(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]]).size == 0


def test_discrete_model_zeros_in_z():
    # H(z) = (z - 0.5) / ((z - 0.9)(z - 0.2)) in a tall realisation with a duplicated output
    A, B = np.array([[1.1, -0.18], [1.0, 0.0]]), np.array([[1.0], [0.0]])
    C, D = np.array([[1.0, -0.5], [2.0, -1.0]]), np.zeros((2, 1))
    z = lp.ssm.zeros(lp.StateSpaceModel(A, B, C, D, dt=0.1))
    np.testing.assert_allclose(z.value, [0.5], rtol=1e-12)
    assert z.units == lp.ssm.poles(lp.StateSpaceModel(A, B, C, D, dt=0.1)).units


# ----------------------------------------------------------------------------- python-control
def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((np.round(z.imag, 6), np.round(z.real, 6)))]


@pytest.mark.parametrize("seed", range(12))
def test_square_systems_match_python_control(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 4))
    A, B, C = rng.standard_normal((n, n)), rng.standard_normal((n, m)), rng.standard_normal((m, n))
    D = rng.standard_normal((m, m)) if seed % 2 else np.zeros((m, m))
    ours = invariant_zeros(A, B, C, D)
    theirs = np.asarray(control.ss(A, B, C, D).zeros())
    theirs = theirs[np.isfinite(theirs)]
    assert ours.size == theirs.size
    np.testing.assert_allclose(_sorted(ours), _sorted(theirs), rtol=1e-7, atol=1e-8)
    for z in ours:
        assert _rank_drops(A, B, C, D, z, rtol=1e-7)


@pytest.mark.parametrize("seed", range(12))
def test_non_square_systems_match_slicot(seed):
    pytest.importorskip("slycot")
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(2, 7))
    m, p = (1, 3) if seed % 2 else (3, 1)
    # a built-in zero: every output row of G vanishes at s0 when the system is a cascade of
    # a SISO lead (s - s0)/(s + 7) and a random fan-out / fan-in
    s0 = -float(rng.uniform(0.5, 4.0))
    A1, B1, C1, D1 = np.array([[-7.0]]), np.array([[1.0]]), np.array([[-7.0 - s0]]), np.array([[1.0]])
    A2 = rng.standard_normal((n, n)) - 3 * np.eye(n)
    if p > m:  # lead, then 1 -> p
        B2, C2, D2 = rng.standard_normal((n, 1)), rng.standard_normal((p, n)), rng.standard_normal((p, 1))
        A = np.block([[A1, np.zeros((1, n))], [B2 @ C1, A2]])
        B = np.vstack([B1, B2 @ D1])
        C = np.hstack([D2 @ C1, C2])
        D = D2 @ D1
    else:  # m -> 1, then lead
        B2, C2, D2 = rng.standard_normal((n, m)), rng.standard_normal((1, n)), rng.standard_normal((1, m))
        A = np.block([[A2, np.zeros((n, 1))], [B1 @ C2, A1]])
        B = np.vstack([B2, B1 @ D2])
        C = np.hstack([D1 @ C2, C1])
        D = D1 @ D2
    # extra modes: uncontrollable-but-observable (tall) or unobservable-but-controllable (wide)
    k = A.shape[0]
    A = np.block([[A, np.zeros((k, 1))], [np.zeros((1, k)), np.array([[-9.0]])]])
    B = np.vstack([B, np.zeros((1, m)) if p > m else rng.standard_normal((1, m))])
    C = np.hstack([C, rng.standard_normal((p, 1)) if p > m else np.zeros((p, 1))])
    ours = invariant_zeros(A, B, C, D)
    theirs = np.asarray(control.ss(A, B, C, D).zeros())
    assert ours.size == theirs.size
    np.testing.assert_allclose(_sorted(ours), _sorted(theirs), rtol=1e-7, atol=1e-8)
    assert np.min(np.abs(ours - s0)) < 1e-8
    assert not np.any(np.abs(ours + 9.0) < 1e-6)  # the decoupled-on-one-side mode is no zero


def test_version_1_stays_registered_for_replay():
    assert lookup("ssm.zeros", 1).impl is not lookup("ssm.zeros", 2).impl
    m = lp.StateSpaceModel([[0.0, 1.0], [-3.0, -4.0]], [[0.0], [1.0]], [[2.0, 1.0]], [[0.0]], name="pz")
    z = lp.ssm.zeros(m)
    assert z.history.node.version == 2
    np.testing.assert_array_equal(lp.replay(z).value, z.value)


def test_version_1_node_replays_from_a_file(tmp_path):
    from ltpda_py.ssm.analysis import zeros_v1

    A, B, C, D = np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), np.eye(2), np.zeros((2, 1))
    old = zeros_v1(lp.StateSpaceModel(A, B, C, D, name="tall"))
    assert old.history.node.version == 1
    lp.save(old, tmp_path / "z1.nc")
    back = lp.load(tmp_path / "z1.nc")
    np.testing.assert_array_equal(lp.replay(back).value, old.value)


@pytest.mark.parametrize("shape", [(3, 1), (1, 3), (4, 2), (2, 4), (3, 3)])
def test_random_systems_every_zero_is_a_rank_drop(shape):
    rng = np.random.default_rng(sum(shape))
    p, m = shape
    for _ in range(10):
        n = int(rng.integers(1, 8))
        A, B, C = rng.standard_normal((n, n)), rng.standard_normal((n, m)), rng.standard_normal((p, n))
        D = rng.standard_normal((p, m)) * rng.integers(0, 2)
        z = invariant_zeros(A, B, C, D)
        if p != m:
            assert z.size == 0  # a generic non-square system has no zeros
        for z0 in z:
            assert _rank_drops(A, B, C, D, z0, rtol=1e-7)
