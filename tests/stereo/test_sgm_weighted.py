"""SGM with the horizontal and vertical paths weighted (``SGMConfig.hv_weight``): the numba sweep
equals its plain-Python reference, ``hv_weight = 1`` is the plain sweep, the matcher equals
the explicit pipeline (costs, weighted sums, winner-take-all, post-processing), and the fused
vector sweeps with ``hv_weight`` 1 and 2 equal the plain-loop weighted kernel (natively and as
AVX2 code for haswell in a child process)."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.stereo import compute_disparity, make_config
from stereoslam.stereo._common import SUBPIX_CODE
from stereoslam.stereo._sgm_kernels import _p2_table, padded_depth, sgm_pass, sgm_sweep4, sgm_wta, sweep_state4
from stereoslam.stereo._sgm_weighted_kernels import sgm_pass_weighted, sgm_pass_weighted_reference
from stereoslam.stereo.sgm import _match_sgm, _match_sgm_weighted, _sgm_pixel_cost


def volume(shape, D, seed, top=50):
    rng = np.random.default_rng(seed)
    return (rng.integers(0, top, shape + (D,), dtype=np.uint8), rng.integers(0, 256, shape, dtype=np.uint8))


@pytest.mark.parametrize("shape,D", [((1, 6), 3), ((5, 1), 4), ((7, 9), 5), ((12, 15), 16)])
@pytest.mark.parametrize("reverse", [False, True])
@pytest.mark.parametrize("diagonals", [False, True])
@pytest.mark.parametrize("adaptive", [False, True])
def test_weighted_sweep_equals_reference_and_plain_sweep(shape, D, reverse, diagonals, adaptive):
    C, img = volume(shape, D, seed=shape[0] * 7 + D)
    plain = np.empty(C.shape, np.uint16)
    sgm_pass(C, img, 7, 60, adaptive, diagonals, reverse, plain)
    for w in (1, 2, 3):
        got = np.empty(C.shape, np.uint16)
        sgm_pass_weighted(C, img, 7, 60, adaptive, diagonals, reverse, w, got)
        np.testing.assert_array_equal(got, sgm_pass_weighted_reference(C, img, 7, 60, adaptive, diagonals, reverse, w))
        if w == 1:
            np.testing.assert_array_equal(got, plain)


def test_weight_scales_the_straight_paths_only():
    C, img = volume((6, 8), 5, seed=3)
    w1, w3, hv1, hv3 = (np.empty(C.shape, np.uint16) for _ in range(4))
    sgm_pass_weighted(C, img, 5, 40, True, True, False, 1, w1)
    sgm_pass_weighted(C, img, 5, 40, True, True, False, 3, w3)
    sgm_pass_weighted(C, img, 5, 40, True, False, False, 1, hv1)  # horizontal + vertical alone
    sgm_pass_weighted(C, img, 5, 40, True, False, False, 3, hv3)
    np.testing.assert_array_equal(hv3, 3 * hv1.astype(np.int64))
    np.testing.assert_array_equal(w3.astype(np.int64) - w1, 2 * hv1.astype(np.int64))


def textured_pair(shape, shift, seed):
    rng = np.random.default_rng(seed)
    R = rng.integers(0, 256, shape, dtype=np.uint8)
    L = np.roll(R, shift, axis=1)
    return np.clip(L.astype(np.int16) + rng.integers(-6, 7, shape), 0, 255).astype(np.uint8), R


@pytest.mark.parametrize("kw", [dict(), dict(cost="bt", P1=8, P2=96, border="restrict", subpixel="none"),
                                dict(uniqueness_ratio=0, lr_check="none")])
def test_weighted_matcher_equals_explicit_pipeline(kw):
    L, R = textured_pair((14, 33), 4, seed=5)
    cfg = make_config("sgm", None, hv_weight=2, **kw)
    for dmin, dmax in ((0, 9), (-2, 6)):
        C = _sgm_pixel_cost(L, R, dmin, dmax - dmin, cfg)
        Sf = sgm_pass_weighted_reference(C, L, cfg.P1, cfg.P2, cfg.adaptive_p2, True, False, 2)
        Sb = sgm_pass_weighted_reference(C, L, cfg.P1, cfg.P2, cfg.adaptive_p2, True, True, 2)
        want = np.empty(L.shape, np.float32)
        lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
        sgm_wta(Sf, Sb, dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, want, 1,
                cfg.border == "extrapolate")
        np.testing.assert_array_equal(_match_sgm(L, R, dmin, dmax, cfg), want)


def test_weighted_matcher_finds_the_shift_and_four_paths_ignore_the_weight():
    L, R = textured_pair((40, 64), 5, seed=9)
    d = compute_disparity(L, R, "sgm", 0, 16, hv_weight=2)
    assert float(np.nanmedian(d[:, 16:])) == 5.0
    np.testing.assert_array_equal(compute_disparity(L, R, "sgm", 0, 16, paths=4, hv_weight=3),
                                  compute_disparity(L, R, "sgm", 0, 16, paths=4))


@pytest.mark.parametrize("bad", [0, 5, 1.5, True, "2"])
def test_hv_weight_is_validated(bad):
    with pytest.raises(ConfigError, match="hv_weight"):
        make_config("sgm", None, hv_weight=bad)


def fused_sweep(C, img, P1, P2, adaptive, diagonals, reverse, hv_shift, seed=0):
    """The fused vector sweep ``sgm_sweep4`` (two halves, sums stored) on ``C`` copied into a
    padded volume whose padding lanes hold random values; its first D lanes."""
    H, W, D = C.shape
    Dp = padded_depth(D)
    Cp = np.random.default_rng(seed).integers(0, 256, (H, W, Dp), dtype=np.uint8)
    Cp[:, :, :D] = C
    S = np.empty(Cp.shape, np.uint16)
    bufs, mins, hb = sweep_state4(W, Dp)
    scratch = (np.empty((1, W, Dp), np.uint16), np.empty((W, Dp), np.uint16),
               np.empty(W, np.int64), np.empty(W, np.int64))
    disp = np.empty((H, W), np.float32)
    for yi0, yi1 in ((0, H // 2), (H // 2, H)):
        sgm_sweep4(Cp, D, img, _p2_table(P1, P2, adaptive), P1, diagonals, reverse, yi0, yi1, bufs, mins, hb, S,
                   False, S, 0, 0, 0, -1, disp, *scratch, hv_shift=hv_shift)
    return S[:, :, :D]


@pytest.mark.parametrize("shape,D", [((1, 5), 3), ((6, 1), 4), ((7, 9), 16), ((5, 11), 17), ((9, 14), 33),
                                     ((4, 6), 64)])
@pytest.mark.parametrize("reverse", [False, True])
@pytest.mark.parametrize("diagonals", [False, True])
def test_fused_vector_sweep_weights_like_the_plain_loop_kernel(shape, D, reverse, diagonals):
    """``hv_weight`` 1 and 2 in the fused vector sweep (``hv_shift`` 0 / 1) give the plain-loop
    weighted kernel's sums exactly, with the largest costs and penalties too (P1 = P2 = 4000)."""
    C, img = volume(shape, D, seed=shape[0] * 31 + D, top=256)
    for P1, P2, adaptive in ((25, 600, True), (7, 90, False), (4000, 4000, False)):
        for w, shift in ((1, 0), (2, 1)):
            want = np.empty(C.shape, np.uint16)
            sgm_pass_weighted(C, img, P1, P2, adaptive, diagonals, reverse, w, want)
            np.testing.assert_array_equal(fused_sweep(C, img, P1, P2, adaptive, diagonals, reverse, shift), want)
    assert want.max() > 255


FUSED_CASES = [
    (dict(), 0, 64),
    (dict(), -5, 35),
    (dict(border="restrict", uniqueness_ratio=15), 3, 20),
    (dict(lr_check="none", subpixel="none", median=1), 0, 17),
    (dict(cost="bt", P1=8, P2=96, adaptive_p2=False, subpixel="equiangular"), -2, 33),
    (dict(P1=4000, P2=4000, adaptive_p2=False, cost="bt", border_cost=255), 0, 16),
]


def fused_equals_plain_loop(L, R, kw, dmin, dmax):
    """Whether the matcher with ``hv_weight = 2`` (fused vector sweeps) equals the plain-loop
    weighted pipeline :func:`_match_sgm_weighted`."""
    cfg = make_config("sgm", None, hv_weight=2, **kw)
    got = _match_sgm(L, R, dmin, dmax, cfg)
    return np.array_equal(got, _match_sgm_weighted(L, R, dmin, dmax, cfg), equal_nan=True), got


@pytest.mark.parametrize("kw, dmin, dmax", FUSED_CASES)
def test_fused_weighted_matcher_equals_plain_loop_matcher(kw, dmin, dmax):
    L, R = textured_pair((13, 90), 6, seed=dmax + 3 * dmin + 40)
    same, got = fused_equals_plain_loop(L, R, kw, dmin, dmax)
    assert same
    assert np.isfinite(got).sum() > got.size // 4


def test_weights_above_two_use_the_plain_loop_matcher():
    L, R = textured_pair((12, 50), 4, seed=21)
    for w in (3, 4):
        cfg = make_config("sgm", None, hv_weight=w)
        np.testing.assert_array_equal(_match_sgm(L, R, 0, 16, cfg), _match_sgm_weighted(L, R, 0, 16, cfg))
    assert not np.array_equal(compute_disparity(L, R, "sgm", 0, 16, hv_weight=3),
                              compute_disparity(L, R, "sgm", 0, 16, hv_weight=1))


_CHILD = textwrap.dedent("""
    import os
    import sys
    sys.path.insert(0, {here!r})
    import numpy as np
    from test_sgm_weighted import FUSED_CASES, fused_equals_plain_loop, fused_sweep, textured_pair, volume
    from stereoslam.stereo._sgm_weighted_kernels import sgm_pass_weighted
    for i, (kw, dmin, dmax) in enumerate(FUSED_CASES):
        L, R = textured_pair((9, 83), 5, seed=i + 1)
        assert fused_equals_plain_loop(L, R, kw, dmin, dmax)[0], (kw, dmin, dmax)
    for D, reverse in ((17, False), (40, True)):
        C, img = volume((6, 10), D, seed=D, top=256)
        want = np.empty(C.shape, np.uint16)
        sgm_pass_weighted(C, img, 25, 600, True, True, reverse, 2, want)
        assert np.array_equal(fused_sweep(C, img, 25, 600, True, True, reverse, 1), want), D
    print("ok", os.environ["NUMBA_CPU_NAME"])
""")


def test_fused_weighted_matcher_on_avx2_code(run_on_avx2):
    """The same equalities compiled for AVX2 (haswell with its own features only)."""
    run_on_avx2(_CHILD.format(here=os.path.dirname(os.path.abspath(__file__))))
