"""SE(3)/Sim(3) exponential and logarithm maps, against scipy's matrix exponential."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from stereoslam.errors import InputError
from stereoslam.geometry.lie import (
    hat,
    se3_adjoint,
    se3_exp,
    se3_inverse,
    se3_log,
    sim3_adjoint,
    sim3_exp,
    sim3_inverse,
    sim3_log,
    sim3_scale,
    so3_exp,
    so3_log,
    vee,
)

finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
twist = st.lists(finite, min_size=6, max_size=6).map(np.array)
# rotation vectors strictly inside the ball of radius pi (log is unique there)
rotvec = st.lists(st.floats(-1.7, 1.7), min_size=3, max_size=3).map(np.array)


def _se3_matrix(xi):
    M = np.zeros((4, 4))
    M[:3, :3] = hat(xi[3:])
    M[:3, 3] = xi[:3]
    return M


def _sim3_matrix(z):
    M = np.zeros((4, 4))
    M[:3, :3] = hat(z[3:6]) + z[6] * np.eye(3)
    M[:3, 3] = z[:3]
    return M


@settings(max_examples=60, deadline=None)
@given(v=st.lists(finite, min_size=3, max_size=3).map(np.array), w=rotvec)
def test_se3_exp_matches_expm_and_log_round_trips(v, w):
    xi = np.concatenate([v, w])
    T = se3_exp(xi)
    np.testing.assert_allclose(T, expm(_se3_matrix(xi)), atol=1e-9)
    np.testing.assert_allclose(se3_log(T), xi, atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(v=st.lists(finite, min_size=3, max_size=3).map(np.array), w=rotvec,
       sigma=st.floats(-1.5, 1.5))
def test_sim3_exp_matches_expm_and_log_round_trips(v, w, sigma):
    z = np.concatenate([v, w, [sigma]])
    S = sim3_exp(z)
    np.testing.assert_allclose(S, expm(_sim3_matrix(z)), atol=1e-9, rtol=1e-9)
    np.testing.assert_allclose(sim3_log(S), z, atol=1e-8)
    assert sim3_scale(S) == pytest.approx(np.exp(sigma), rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(xi=twist, eta=twist)
def test_se3_adjoint_and_inverse(xi, eta):
    T = se3_exp(xi)
    np.testing.assert_allclose(se3_inverse(T) @ T, np.eye(4), atol=1e-9)
    lhs = T @ se3_exp(0.1 * eta) @ se3_inverse(T)
    rhs = se3_exp(se3_adjoint(T) @ (0.1 * eta))
    np.testing.assert_allclose(lhs, rhs, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(v=st.lists(finite, min_size=3, max_size=3).map(np.array), w=rotvec,
       sigma=st.floats(-1.0, 1.0), e=st.lists(st.floats(-0.3, 0.3), min_size=7, max_size=7).map(np.array))
def test_sim3_adjoint_and_inverse(v, w, sigma, e):
    S = sim3_exp(np.concatenate([v, w, [sigma]]))
    np.testing.assert_allclose(sim3_inverse(S) @ S, np.eye(4), atol=1e-9)
    np.testing.assert_allclose(S @ sim3_exp(e) @ sim3_inverse(S), sim3_exp(sim3_adjoint(S) @ e), atol=1e-8)


def test_small_and_near_pi_rotations():
    for w in (np.array([1e-9, -2e-9, 3e-9]), np.array([0.0, 0.0, 0.0]), np.array([np.pi - 1e-7, 0, 0]),
              np.array([0.0, np.pi - 1e-4, 0.0]) / 1.0):
        R = so3_exp(w)
        np.testing.assert_allclose(R, expm(hat(w)), atol=1e-12)
        np.testing.assert_allclose(so3_exp(so3_log(R)), R, atol=1e-9)
    # exactly pi about a diagonal axis
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    R = so3_exp(np.pi * n)
    w = so3_log(R)
    assert np.linalg.norm(w) == pytest.approx(np.pi, abs=1e-9)
    np.testing.assert_allclose(so3_exp(w), R, atol=1e-9)


def test_hat_vee_and_known_values():
    w = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(vee(hat(w)), w)
    np.testing.assert_allclose(hat(w) @ np.array([4.0, 5.0, 6.0]), np.cross(w, [4.0, 5.0, 6.0]))
    T = se3_exp(np.array([1.0, 0, 0, 0, 0, np.pi / 2]))
    # a quarter turn about z with v along x: t = V v = (sin/th, (1-cos)/th, 0)
    np.testing.assert_allclose(T[:3, 3], [2 / np.pi, 2 / np.pi, 0.0], atol=1e-12)


@pytest.mark.parametrize("fn,arg", [
    (se3_exp, np.zeros(5)), (sim3_exp, np.zeros(6)), (so3_exp, np.zeros(4)),
    (se3_exp, np.array([np.nan, 0, 0, 0, 0, 0])), (se3_log, np.eye(3)), (so3_log, np.eye(4)),
    (so3_log, -np.eye(3)), (sim3_scale, np.diag([1.0, 1.0, -1.0, 1.0])), (vee, np.eye(2)),
    (se3_log, np.ones((4, 4))),
])
def test_bad_inputs(fn, arg):
    with pytest.raises(InputError):
        fn(arg)
