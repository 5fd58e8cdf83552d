"""Triangulation Z = fB/d: round trip, Jacobian, covariance against Monte Carlo, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import InputError
from stereoslam.geometry.triangulation import (
    project_to_stereo,
    triangulate,
    triangulate_with_covariance,
    triangulation_jacobian,
)

RIG = StereoRig.from_rectified(f=718.856, cx=607.19, cy=185.22, baseline=0.537, size=(1241, 376))


def _project_by_hand(P, rig):
    """Project left-frame points into both rectified cameras with the rig's own K and T."""
    K = rig.left.K
    pl = (K @ P.T).T
    pr_cam = (rig.T_right_left[:3, :3] @ P.T).T + rig.T_right_left[:3, 3]
    pr = (K @ pr_cam.T).T
    ul, vl = pl[:, 0] / pl[:, 2], pl[:, 1] / pl[:, 2]
    ur = pr[:, 0] / pr[:, 2]
    return np.stack([ul, vl], 1), ul - ur


def test_round_trip_recovers_points_to_1e9():
    rng = np.random.default_rng(0)
    P = np.stack([rng.uniform(-5, 5, 500), rng.uniform(-2, 2, 500), rng.uniform(0.5, 60, 500)], 1)
    uv, d = _project_by_hand(P, RIG)
    assert np.all(d > 0)
    np.testing.assert_allclose(triangulate(uv, d, RIG), P, rtol=0, atol=1e-9)
    uv2, d2 = project_to_stereo(P, RIG)
    np.testing.assert_allclose(uv2, uv, atol=1e-9)
    np.testing.assert_allclose(d2, d, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-20, 20), st.floats(-10, 10), st.floats(0.3, 200),
    st.floats(100, 2000), st.floats(0.01, 1.0),
)
def test_round_trip_property(X, Y, Z, f, B):
    rig = StereoRig.from_rectified(f, 320.0, 240.0, B, (640, 480))
    uv, d = project_to_stereo([[X, Y, Z]], rig)
    np.testing.assert_allclose(triangulate(uv, d, rig)[0], [X, Y, Z], rtol=1e-9, atol=1e-9)


def test_known_values_and_invalid_disparities():
    rig = StereoRig.from_rectified(500.0, 320.0, 240.0, 0.1, (640, 480))
    xyz = triangulate([[420.0, 190.0], [0, 0], [1, 1], [2, 2]], [10.0, 0.0, -3.0, np.nan], rig)
    np.testing.assert_allclose(xyz[0], [1.0, -0.5, 5.0])
    assert np.all(np.isnan(xyz[1:]))


def test_jacobian_equals_finite_differences():
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 0], [1241, 376], (50, 2))
    d = rng.uniform(2, 90, 50)
    J = triangulation_jacobian(uv, d, RIG)
    h = 1e-6
    for k in range(3):
        duv = np.zeros((50, 2))
        dd = np.zeros(50)
        if k < 2:
            duv[:, k] = h
        else:
            dd[:] = h
        num = (triangulate(uv + duv, d + dd, RIG) - triangulate(uv - duv, d - dd, RIG)) / (2 * h)
        np.testing.assert_allclose(J[:, :, k], num, rtol=1e-6, atol=1e-9)


def test_covariance_matches_monte_carlo_within_5_percent():
    rng = np.random.default_rng(2)
    uv = np.array([[900.0, 300.0], [200.0, 50.0], [607.0, 185.0]])
    d = np.array([40.0, 15.0, 60.0])
    su, sv, sd = 0.4, 0.3, 0.25
    _, cov = triangulate_with_covariance(uv, d, RIG, su, sv, sd)
    n = 400_000
    for i in range(len(d)):
        s_uv = uv[i] + rng.normal(0, [su, sv], (n, 2))
        s_d = d[i] + rng.normal(0, sd, n)
        mc = np.cov(triangulate(s_uv, s_d, RIG).T)
        # compare every entry relative to the scale of its row/column
        scale = np.sqrt(np.outer(np.diag(mc), np.diag(mc)))
        assert np.all(np.abs(cov[i] - mc) <= 0.05 * scale), (i, cov[i], mc)
        assert np.all(np.abs(np.diag(cov[i]) - np.diag(mc)) <= 0.05 * np.diag(mc))


def test_covariance_per_point_sigmas_and_symmetry():
    uv = np.array([[10.0, 20.0], [30.0, 40.0]])
    _, cov = triangulate_with_covariance(uv, [5.0, 8.0], RIG, [0.1, 0.2], 0.1, [0.3, 0.0])
    np.testing.assert_allclose(cov, np.swapaxes(cov, 1, 2))
    assert np.all(np.linalg.eigvalsh(cov[0]) > 0)
    # zero disparity noise on point 1: Z variance is 0
    assert cov[1, 2, 2] == 0.0


def test_bad_inputs():
    cam = Camera.from_intrinsics(500, 500, 320, 240, (640, 480))
    T = np.eye(4)
    T[0, 3] = -0.1
    raw = StereoRig(cam, cam, T, rectified=False)
    with pytest.raises(InputError, match="rectified"):
        triangulate([[1.0, 2.0]], [3.0], raw)
    with pytest.raises(InputError, match="rectified"):
        triangulate_with_covariance([[1.0, 2.0]], [3.0], raw)
    with pytest.raises(InputError, match="StereoRig"):
        triangulate([[1.0, 2.0]], [3.0], "rig")
    with pytest.raises(InputError, match=r"\(N, 2\)"):
        triangulate(np.zeros((3, 3)), np.zeros(3), RIG)
    with pytest.raises(InputError, match="one disparity per point"):
        triangulate(np.zeros((3, 2)), np.zeros(2), RIG)
    with pytest.raises(InputError, match="non-finite"):
        triangulate([[np.nan, 1.0]], [1.0], RIG)
    with pytest.raises(InputError, match="sigma_d"):
        triangulate_with_covariance([[1.0, 2.0]], [3.0], RIG, sigma_d=-1)
    with pytest.raises(InputError, match="sigma_u"):
        triangulate_with_covariance([[1.0, 2.0]], [3.0], RIG, sigma_u=[1, 2])
    with pytest.raises(InputError, match=r"\(N, 3\)"):
        project_to_stereo(np.zeros((2, 2)), RIG)
