"""SGM with the horizontal and vertical paths weighted (``SGMConfig.hv_weight``): the numba sweep
equals its plain-Python reference, ``hv_weight = 1`` is the plain sweep, and the matcher equals
the explicit pipeline (costs, weighted sums, winner-take-all, post-processing)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.stereo import compute_disparity, make_config
from stereoslam.stereo._common import SUBPIX_CODE
from stereoslam.stereo._sgm_kernels import sgm_pass, sgm_wta
from stereoslam.stereo._sgm_weighted_kernels import sgm_pass_weighted, sgm_pass_weighted_reference
from stereoslam.stereo.sgm import _match_sgm, _sgm_pixel_cost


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
