"""Every lane-parallel scanline-DP kernel equals its row reference exactly, on the native code
path and on AVX2 code (``NUMBA_CPU_NAME=haswell``, in a child process).

- ML-DP: the int32 lane kernel (:func:`mldp_image_fast`) against the int64 row kernel
  (:func:`mldp_image`, itself pinned to the plain-Python DP in ``test_dense_dp.py``).
- Birchfield-Tomasi: the int16 lane kernel against the int64 row kernel (the native path is
  covered in depth by ``test_dense_bt_fast.py``; here the same check runs on AVX2 code).
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from stereoslam.stereo import compute_disparity
from stereoslam.stereo._mldp_kernels import (
    MLDP_LANES,
    fast_path_ok,
    mldp_image,
    mldp_image_fast,
    mldp_image_quad,
    quad_coefficient,
)
from stereoslam.stereo.configs import MLDPConfig
from stereoslam.stereo.mldp import _cost_factor, mldp_costs, mldp_tags
from stereoslam.stereo.synthetic import textured_plane_pair


def _pair(H, W, seed, levels=256):
    rng = np.random.default_rng(seed)
    R = rng.integers(0, levels, (H, W), dtype=np.uint8)
    L = np.roll(R, 5, axis=1)
    L = np.clip(L.astype(np.int16) + rng.integers(-3, 4, (H, W)), 0, 255).astype(np.uint8)
    return L, R


def _both(L, R, D, cfg, nl):
    lut, occ = mldp_costs(cfg)
    assert fast_path_ok(L.shape[1], lut, occ)
    ref = np.empty(L.shape, np.float32)
    mldp_image(L, R, D, lut, np.int64(occ), ref)
    fast = np.full(L.shape, -7.0, np.float32)  # every pixel must be written
    mldp_image_fast(L, R, D, lut.astype(np.int32), np.int32(occ), np.int64(nl), fast)
    # the inline-cost kernel, where its float32 formula reproduces the table (asserted for every
    # configuration these tests use), must give the same
    c32 = quad_coefficient(lut, _cost_factor(cfg), cfg.cost_cap)
    assert c32 is not None
    quad = np.full(L.shape, -7.0, np.float32)
    cap = np.int32(min(cfg.cost_cap, 1 << 30) if cfg.cost_cap else 1 << 30)
    mldp_image_quad(L, R, D, c32, cap, np.int32(occ), np.int64(nl), quad)
    np.testing.assert_array_equal(quad, ref)
    return ref, fast


@pytest.mark.parametrize("D", [1, 2, 7, 16, 33])
@pytest.mark.parametrize("nl", [16, 48, MLDP_LANES])
def test_mldp_lane_kernel_equals_row_kernel_random(D, nl):
    L, R = _pair(37, 61, seed=D + nl)
    ref, fast = _both(L, R, D, MLDPConfig(), nl)
    np.testing.assert_array_equal(fast, ref)
    if D > 5:  # the true shift 5 is searched: a real test, most pixels are matched
        assert np.isfinite(ref).mean() > 0.3


@pytest.mark.parametrize("params", [
    dict(match_cost="cox"),
    dict(cost_cap=40),
    dict(sigma=2.0, p_detect=0.99),
    dict(sigma=30.0, p_detect=0.5, cost_scale=3),
    dict(sigma=4.0),
    dict(sigma=3.3, cost_scale=7, cost_cap=500),
    dict(sigma=1.0, cost_scale=1, match_cost="cox"),
])
def test_mldp_lane_kernel_cost_variants(params):
    L, R = _pair(20, 50, seed=3, levels=64)
    ref, fast = _both(L, R, 12, MLDPConfig(**params), 16)
    np.testing.assert_array_equal(fast, ref)


@pytest.mark.parametrize("value", [0, 128, 255])
def test_mldp_lane_kernel_ties_on_constant_images(value):
    L = np.full((17, 40), value, np.uint8)
    ref, fast = _both(L, L.copy(), 9, MLDPConfig(), 16)
    np.testing.assert_array_equal(fast, ref)


def test_mldp_lane_kernel_slanted_plane():
    p = textured_plane_pair((40, 120), d0=4.0, gx=0.08, seed=2, noise=1.0)
    ref, fast = _both(p.left, p.right, 24, MLDPConfig(), MLDP_LANES)
    np.testing.assert_array_equal(fast, ref)


def test_quad_coefficient_reproduces_the_table_or_declines():
    cfg = MLDPConfig()
    lut, _ = mldp_costs(cfg)
    c32 = quad_coefficient(lut, _cost_factor(cfg), 0)
    a2 = (np.arange(256) ** 2).astype(np.float32)
    np.testing.assert_array_equal((a2 * c32 + np.float32(0.5)).astype(np.int64), lut)
    bad = lut.copy()
    bad[100] += 1  # no formula of this form gives it: the table kernel runs
    assert quad_coefficient(bad, _cost_factor(cfg), 0) is None
    assert quad_coefficient(lut[:10], _cost_factor(cfg), 0) is None
    # costs too large for exact float32 integers
    big = MLDPConfig(sigma=0.05)
    assert quad_coefficient(mldp_costs(big)[0], _cost_factor(big), 0) is None


def test_compute_disparity_mldp_table_fallback_is_exact(monkeypatch):
    """Where no float32 formula fits the table, the table lane kernel runs, still exact."""
    import stereoslam.stereo._mldp_kernels as mk

    L, R = _pair(30, 70, seed=12)
    want = compute_disparity(L, R, "mldp", 0, 16)
    monkeypatch.setattr(mk, "quad_coefficient", lambda *a: None)
    np.testing.assert_array_equal(compute_disparity(L, R, "mldp", 0, 16), want)
    _, ref, _ = mldp_tags(L, R, 0, 16)
    np.testing.assert_array_equal(want, ref)


def test_mldp_fast_path_limits():
    lut, occ = mldp_costs(MLDPConfig())
    assert fast_path_ok(741, lut, occ)
    # a tiny sigma makes the match costs too large for int32 states: the row kernel runs
    lut_big, occ_big = mldp_costs(MLDPConfig(sigma=0.01))
    assert not fast_path_ok(741, lut_big, occ_big)
    assert not fast_path_ok(10, np.array([-1, 0]), 1)


@pytest.mark.parametrize("params", [dict(), dict(sigma=0.01)])
@pytest.mark.parametrize("dmin, dmax", [(0, 16), (3, 20), (-4, 12)])
def test_compute_disparity_mldp_equals_reference_path(params, dmin, dmax):
    """The dispatch (lane kernel where exact, else the row kernel) gives the reference's result:
    ``mldp_tags`` always runs the row kernel."""
    L, R = _pair(30, 70, seed=11)
    got = compute_disparity(L, R, "mldp", dmin, dmax, **params)
    _, ref, _ = mldp_tags(L, R, dmin, dmax, **params)
    np.testing.assert_array_equal(got, ref)


_CHILD = textwrap.dedent("""
    import numpy as np
    import llvmlite.binding as ll
    from stereoslam.stereo._btdp_kernels import bt_image_fast, bt_image_ref
    from stereoslam.stereo._mldp_kernels import mldp_image, mldp_image_fast, mldp_image_quad, quad_coefficient
    from stereoslam.stereo.configs import MLDPConfig
    from stereoslam.stereo.mldp import _cost_factor, mldp_costs
    rng = np.random.default_rng(5)
    R = rng.integers(0, 256, (40, 90), dtype=np.uint8)
    L = np.roll(R, 6, axis=1)
    for D in (5, 24):
        a = np.empty(L.shape, np.float32); b = np.empty(L.shape, np.float32)
        bt_image_ref(L, R, D, np.int64(25), np.int64(5), np.int32(5), a)
        bt_image_fast(L, R, D, np.int64(25), np.int64(5), np.int32(5), np.int64(32), b)
        assert np.array_equal(a, b, equal_nan=True), "bt"
        lut, occ = mldp_costs(MLDPConfig())
        mldp_image(L, R, D, lut, np.int64(occ), a)
        mldp_image_fast(L, R, D, lut.astype(np.int32), np.int32(occ), np.int64(32), b)
        assert np.array_equal(a, b, equal_nan=True), "mldp"
        c32 = quad_coefficient(lut, _cost_factor(MLDPConfig()), 0)
        b[:] = -7
        mldp_image_quad(L, R, D, c32, np.int32(1 << 30), np.int32(occ), np.int64(32), b)
        assert np.array_equal(a, b, equal_nan=True), "mldp quad"
    # bt: a near patch (disparity 46 over 6): right skips across several suffix blocks
    R = rng.integers(0, 4, (37, 150)).astype(np.uint8) * 80
    L = np.roll(R, 6, axis=1)
    L[:, 60:100] = np.roll(R, 46, axis=1)[:, 60:100]
    for D in (61, 161):
        a = np.empty(L.shape, np.float32); b = np.empty(L.shape, np.float32)
        bt_image_ref(L, R, D, np.int64(25), np.int64(5), np.int32(5), a)
        for nl in (16, 128):
            bt_image_fast(L, R, D, np.int64(25), np.int64(5), np.int32(5), np.int64(nl), b)
            assert np.array_equal(a, b, equal_nan=True), "bt blocks"
    import os
    print("ok", os.environ["NUMBA_CPU_NAME"])
""")


def test_lane_kernels_equal_references_on_avx2_code(run_on_avx2):
    """The same equalities with numba generating AVX2 code (haswell, its own features only)."""
    run_on_avx2(_CHILD)
