"""Boikos and Bouganis's two tracking units and the inverse-depth pyramid against plain numpy, and the
analytic Jacobian against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.geometry.lie import se3_exp
from stereoslam.slam.direct import _kernels as K


def _frame_from_image(img):
    img = img.astype(np.float32)
    g = np.zeros(img.shape + (2,), np.float32)
    g[1:-1, 1:-1, 0] = 0.5 * (img[1:-1, 2:] - img[1:-1, :-2])
    g[1:-1, 1:-1, 1] = 0.5 * (img[2:, 1:-1] - img[:-2, 1:-1])
    return np.ascontiguousarray(np.dstack([g, img[..., None]]))


def _bilinear(a, u, v):
    ix, iy = np.floor(u).astype(int), np.floor(v).astype(int)
    dx, dy = u - ix, v - iy
    return ((1 - dx) * (1 - dy) * a[iy, ix] + dx * (1 - dy) * a[iy, ix + 1]
            + (1 - dx) * dy * a[iy + 1, ix] + dx * dy * a[iy + 1, ix + 1])


def _reference_residuals(points, ref_int, ref_var, T, fx, fy, cx, cy, frame, s2=16.0, vw=1.0, hub=3.0):
    """Plain-numpy LSD-SLAM calcResidualAndBuffers + calcWeightsAndResidual."""
    h, w = frame.shape[:2]
    P = points.astype(np.float64) @ T[:3, :3].T + T[:3, 3]
    u = P[:, 0] / P[:, 2] * fx + cx
    v = P[:, 1] / P[:, 2] * fy + cy
    m = (P[:, 2] > 1e-6) & (u > 1) & (v > 1) & (u < w - 2) & (v < h - 2)
    P, u, v = P[m], u[m], v[m]
    gx = _bilinear(frame[..., 0].astype(np.float64), u, v)
    gy = _bilinear(frame[..., 1].astype(np.float64), u, v)
    val = _bilinear(frame[..., 2].astype(np.float64), u, v)
    r = ref_int[m] - val
    good = r * r / (1600.0 + 0.25 * (gx * gx + gy * gy)) < 1
    d = 1.0 / points[m, 2]
    t = T[:3, 3]
    g0 = (t[0] * P[:, 2] - t[2] * P[:, 0]) / (P[:, 2] ** 2 * d)
    g1 = (t[1] * P[:, 2] - t[2] * P[:, 1]) / (P[:, 2] ** 2 * d)
    drpdd = fx * gx * g0 + fy * gy * g1
    w_p = 1.0 / (s2 + vw * ref_var[m] * drpdd**2)
    wr = np.abs(r * np.sqrt(w_p))
    wh = np.where(wr < hub / 2, 1.0, (hub / 2) / np.maximum(wr, 1e-30))
    buf = np.stack([P[:, 0], P[:, 1], P[:, 2], r, fx * gx, fy * gy, wh * w_p], axis=1)
    return buf, float(np.sum(wh * w_p * r * r)), int(good.sum()), int((~good).sum())


def _jacobian_rows(buf):
    x, y, z = buf[:, 0], buf[:, 1], buf[:, 2]
    gx, gy = buf[:, 4], buf[:, 5]
    iz = 1.0 / z
    return np.stack([iz * gx, iz * gy, -(x * gx + y * gy) * iz**2,
                     -x * y * iz**2 * gx - (1 + y * y * iz**2) * gy,
                     (1 + x * x * iz**2) * gx + x * y * iz**2 * gy,
                     (-y * gx + x * gy) * iz], axis=1)


@pytest.fixture()
def scene():
    rng = np.random.default_rng(3)
    h, w = 60, 80
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    img = 120 + 60 * np.sin(xx / 5.0) * np.cos(yy / 7.0) + 20 * np.sin((xx + yy) / 3.0)
    frame = _frame_from_image(img)
    n = 500
    pts = np.stack([rng.uniform(-1.2, 1.2, n), rng.uniform(-0.9, 0.9, n), rng.uniform(1.0, 3.0, n)], 1)
    ref_int = rng.uniform(0, 255, n).astype(np.float32)
    ref_var = rng.uniform(1e-4, 1e-2, n).astype(np.float32)
    T = se3_exp(np.array([0.02, -0.01, 0.03, 0.01, -0.02, 0.015]))
    return pts.astype(np.float32), ref_int, ref_var, T, frame


def test_residual_and_weight_equals_numpy_reference(scene):
    pts, ri, rv, T, frame = scene
    fx, fy, cx, cy = 60.0, 60.0, 39.5, 29.5
    buf = np.empty((pts.shape[0], 7), np.float32)
    n, err, good, bad, usage = K.residual_and_weight(pts, ri, rv, T, fx, fy, cx, cy, frame, 16.0, 1.0, 3.0, buf)
    ref, err_ref, good_ref, bad_ref = _reference_residuals(pts, ri, rv, T, fx, fy, cx, cy, frame)
    assert n == ref.shape[0] and 0 < n < pts.shape[0]
    np.testing.assert_allclose(buf[:n], ref, rtol=2e-5, atol=2e-4)
    assert err == pytest.approx(err_ref, rel=1e-5)
    assert (good, bad) == (good_ref, bad_ref)
    assert good + bad == n
    assert 0 < usage <= n


def test_accumulate_normal_equations_equals_numpy(scene):
    pts, ri, rv, T, frame = scene
    buf = np.empty((pts.shape[0], 7), np.float32)
    n, *_ = K.residual_and_weight(pts, ri, rv, T, 60.0, 60.0, 39.5, 29.5, frame, 16.0, 1.0, 3.0, buf)
    A, b = K.accumulate_normal_equations(buf, n)
    B = buf[:n].astype(np.float64)
    J = _jacobian_rows(B)
    A_ref = (J * B[:, 6:7]).T @ J / n
    b_ref = -(J * (B[:, 6] * B[:, 3])[:, None]).sum(0) / n
    np.testing.assert_allclose(A, A_ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(b, b_ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(A, A.T)


def _residual(pts, ri, T, frame, intr):
    rv = np.zeros_like(ri)
    buf = np.empty((pts.shape[0], 7), np.float32)
    n, *_ = K.residual_and_weight(pts, ri, rv, T, *intr, frame, 16.0, 1.0, 3.0, buf)
    assert n == pts.shape[0]
    return buf[:n, 3].astype(np.float64), buf[:n].astype(np.float64)


def test_analytic_jacobian_agrees_with_finite_differences():
    # an intensity that is linear in (u, v) makes bilinear interpolation and central gradients
    # exact, so d r / d xi = -J must hold to finite-difference precision
    h, w = 80, 100
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    frame = _frame_from_image(40 + 1.3 * xx + 0.7 * yy)
    rng = np.random.default_rng(4)
    n = 50
    pts = np.stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.25, 0.25, n), rng.uniform(1.5, 2.5, n)], 1)
    pts = pts.astype(np.float32)
    ri = np.full(n, 100.0, np.float32)
    intr = (80.0, 80.0, 49.5, 39.5)
    T = se3_exp(np.array([0.01, 0.02, -0.01, 0.02, 0.01, -0.01]))
    _, buf = _residual(pts, ri, T, frame, intr)
    J = _jacobian_rows(buf)
    eps = 1e-4
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps
        rp, _ = _residual(pts, ri, se3_exp(e) @ T, frame, intr)
        rm, _ = _residual(pts, ri, se3_exp(-e) @ T, frame, intr)
        fd = -(rp - rm) / (2 * eps)
        np.testing.assert_allclose(J[:, k], fd, rtol=2e-2, atol=5e-2)
        assert np.abs(J[:, k]).max() > 1.0  # the column is not trivially zero


def test_downsample_idepth_is_inverse_variance_weighted():
    rng = np.random.default_rng(5)
    idepth = rng.uniform(0.2, 1.0, (6, 8)).astype(np.float32)
    var = rng.uniform(0.01, 0.1, (6, 8)).astype(np.float32)
    idepth[0, 0] = np.nan
    var[0, 0] = 0
    idepth[2:4, 2:4] = np.nan
    var[2:4, 2:4] = 0
    out_id, out_var = K.downsample_idepth(idepth, var)
    for y in range(3):
        for x in range(4):
            d = idepth[2 * y:2 * y + 2, 2 * x:2 * x + 2].astype(np.float64).ravel()
            v = var[2 * y:2 * y + 2, 2 * x:2 * x + 2].astype(np.float64).ravel()
            m = np.isfinite(d)
            if not m.any():
                assert np.isnan(out_id[y, x]) and out_var[y, x] == 0
                continue
            iv = 1 / v[m]
            assert out_id[y, x] == pytest.approx((d[m] * iv).sum() / iv.sum(), rel=1e-5)
            assert out_var[y, x] == pytest.approx(1 / iv.sum(), rel=1e-5)


def test_line_stereo_finds_a_known_disparity():
    # right image = left shifted by 6.25 px: the keyframe pixel must come back at idepth d / (f B)
    h, w = 40, 120
    xx = np.arange(w, dtype=np.float64)
    row = 128 + 50 * np.sin(xx / 3.1) + 30 * np.sin(xx / 1.7 + 1.0)
    shift = 6.25
    left = np.tile(row, (h, 1)).astype(np.float32)
    right = np.tile(128 + 50 * np.sin((xx + shift) / 3.1) + 30 * np.sin((xx + shift) / 1.7 + 1.0),
                    (h, 1)).astype(np.float32)
    f, B = 100.0, 0.1
    T_rl = np.eye(4)
    T_rl[0, 3] = -B
    grad = np.zeros((h, w, 2), np.float32)
    grad[:, 1:-1, 0] = 0.5 * (left[:, 2:] - left[:, :-2])
    KR = np.diag([f, f, 1.0]).copy()
    KR[0, 2], KR[1, 2] = 59.5, 19.5
    Kt = KR @ T_rl[:3, 3]
    hits = 0
    for u in range(30, 100, 2):
        g = grad[20, u, 0]
        if abs(g) < 3:
            continue
        code, idepth, var, _ = K.line_stereo(
            float(u), 20.0, -1.0, 0.0, 0.0, 1.0, 20.0, left, grad, right, KR, Kt,
            np.eye(3), T_rl[:3, 3].copy(), f, f, 59.5, 19.5, 30.0, 3.0, 1300.0, 1.5, 16.0, 0.25, True)
        if code < 0:
            continue
        hits += 1
        assert idepth * f * B == pytest.approx(shift, abs=0.15)
        assert 0 < var < 0.01
    assert hits >= 10


def _random_state(h=12, w=14, seed=6):
    rng = np.random.default_rng(seed)
    s = np.zeros((h, w, K.N_STATE), np.float32)
    valid = rng.random((h, w)) < 0.7
    s[..., K.S_IDEPTH] = rng.uniform(0.4, 0.6, (h, w))
    s[..., K.S_IDEPTH][rng.random((h, w)) < 0.1] = 1.5  # a few outliers
    s[..., K.S_VAR] = rng.uniform(1e-3, 1e-2, (h, w))
    s[..., K.S_IDEPTH_S] = s[..., K.S_IDEPTH]
    s[..., K.S_VAR_S] = s[..., K.S_VAR]
    s[..., K.S_VALIDITY] = rng.integers(0, 20, (h, w))
    s[..., K.S_VALID] = valid
    return s


def _regularize_reference(state, th, reg_dist_var):
    src = state.copy()
    out = state.copy()
    h, w = state.shape[:2]
    for y in range(2, h - 2):
        for x in range(2, w - 2):
            if src[y, x, K.S_VALID] < 0.5:
                continue
            d0, v0 = float(src[y, x, K.S_IDEPTH]), float(src[y, x, K.S_VAR])
            num = den = val = 0.0
            for dy in range(-2, 3):
                for dx in range(-2, 3):
                    q = src[y + dy, x + dx]
                    if q[K.S_VALID] < 0.5 or (float(q[K.S_IDEPTH]) - d0) ** 2 > float(q[K.S_VAR]) + v0:
                        continue
                    val += float(q[K.S_VALIDITY])
                    iv = 1.0 / (float(q[K.S_VAR]) + (dx * dx + dy * dy) * reg_dist_var)
                    num += float(q[K.S_IDEPTH]) * iv
                    den += iv
            if val < th:
                out[y, x, K.S_VALID] = 0
                out[y, x, K.S_BLACK] -= 1
                continue
            out[y, x, K.S_IDEPTH_S] = num / den
            out[y, x, K.S_VAR_S] = 1.0 / den
    return out


def test_regularize_depth_equals_reference():
    s = _random_state()
    ref = _regularize_reference(s, 24.0, 0.075**2)
    got = s.copy()
    removed = K.regularize_depth(got, 24.0, 0.075**2, False)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-7)
    assert removed == int(((s[..., K.S_VALID] > 0.5) & (ref[..., K.S_VALID] < 0.5)).sum()) > 0


def test_level_points_and_state_idepth_equal_numpy():
    s = _random_state(seed=8)
    idepth, var = K.state_idepth(s)
    v = s[..., K.S_VALID] > 0.5
    np.testing.assert_array_equal(np.isfinite(idepth), v)
    np.testing.assert_array_equal(idepth[v], s[..., K.S_IDEPTH_S][v])
    np.testing.assert_array_equal(var[~v], 0)
    img = np.random.default_rng(9).uniform(0, 255, s.shape[:2] + (3,)).astype(np.float32)
    pts, inten, vv = K.level_points(idepth, var, img, 10.0, 11.0, 6.5, 5.5)
    ys, xs = np.nonzero(v)
    z = 1.0 / idepth[ys, xs]
    np.testing.assert_allclose(pts, np.stack([(xs - 6.5) / 10.0 * z, (ys - 5.5) / 11.0 * z, z], 1), rtol=1e-6)
    np.testing.assert_array_equal(inten, img[ys, xs, 2])
    np.testing.assert_array_equal(vv, var[ys, xs])
