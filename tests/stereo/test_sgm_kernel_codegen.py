"""SGM's vector kernels equal the plain ones with several SIMD chunks of disparities (the
shifted path-vector loads, the unmasked winner search, the sliding-window left-right check,
the Hamming costs computed inside the sweeps), natively and with numba generating AVX2 code
(``NUMBA_CPU_NAME=haswell``) in a child process."""

from __future__ import annotations

import os
import textwrap

import numpy as np
import pytest

from stereoslam.stereo._common import SUBPIX_CODE
from stereoslam.stereo._sgm_kernels import sgm_wta
from stereoslam.stereo.configs import SGMConfig
from stereoslam.stereo.sgm import _match_sgm, _sgm_pixel_cost, sgm_aggregate_costs


def unfused(L, R, dmin, dmax, cfg):
    """The plain pipeline: the (H, W, D) cost volume, both sweeps of the numba loops stored
    whole, then the int32 WTA of ``wta_row``."""
    C = _sgm_pixel_cost(L, R, dmin, dmax - dmin, cfg)
    Sf, Sb = sgm_aggregate_costs(C, L, cfg)
    disp = np.empty(L.shape, np.float32)
    lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
    sgm_wta(Sf, Sb, dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, disp, 2,
            cfg.border == "extrapolate")
    return disp


def textured_pair(shape, seed, shift):
    rng = np.random.default_rng(seed)
    R = rng.integers(0, 256, shape, dtype=np.uint8)
    L = np.roll(R, shift, axis=1)
    L = np.clip(L.astype(np.int16) + rng.integers(-6, 7, shape), 0, 255).astype(np.uint8)
    return L, R


CASES = [
    (dict(), 0, 64),
    (dict(), -5, 35),
    (dict(paths=4, lr_max_diff=0.0), 3, 20),
    (dict(border="restrict", uniqueness_ratio=15), 0, 48),
    (dict(cost="bt", P1=8, P2=96, adaptive_p2=False, subpixel="equiangular"), 0, 33),
]


@pytest.mark.parametrize("kw, dmin, dmax", CASES)
def test_match_sgm_equals_plain_pipeline_multi_chunk(kw, dmin, dmax):
    L, R = textured_pair((11, 97), seed=dmax * 3 + dmin + 7, shift=7)
    cfg = SGMConfig(**kw)
    got = _match_sgm(L, R, dmin, dmax, cfg)
    np.testing.assert_array_equal(got, unfused(L, R, dmin, dmax, cfg))
    assert np.isfinite(got).sum() > got.size // 4


def test_match_sgm_equal_costs_many_ties():
    """Flat regions: every disparity ties; the first minimum wins in both WTAs."""
    L = np.full((6, 80), 90, np.uint8)
    L[:, 40:] = 160
    R = np.roll(L, 4, axis=1)
    cfg = SGMConfig()
    np.testing.assert_array_equal(_match_sgm(L, R, 0, 40, cfg), unfused(L, R, 0, 40, cfg))


_CHILD = textwrap.dedent("""
    import os
    import numpy as np
    import sys
    sys.path.insert(0, {here!r})
    from test_sgm_kernel_codegen import CASES, textured_pair, unfused
    from stereoslam.stereo.configs import SGMConfig
    from stereoslam.stereo.sgm import _match_sgm
    for i, (kw, dmin, dmax) in enumerate(CASES):
        L, R = textured_pair((9, 83), seed=i + 1, shift=6)
        cfg = SGMConfig(**kw)
        got = _match_sgm(L, R, dmin, dmax, cfg)
        assert np.array_equal(got, unfused(L, R, dmin, dmax, cfg), equal_nan=True), (kw, dmin, dmax)
    print("ok", os.environ["NUMBA_CPU_NAME"])
""")


def test_match_sgm_equals_plain_pipeline_on_avx2_code(run_on_avx2):
    """The same equalities compiled for AVX2 (haswell with its own features only)."""
    run_on_avx2(_CHILD.format(here=os.path.dirname(os.path.abspath(__file__))))


@pytest.mark.parametrize("D", [1, 16, 23, 64, 200])
@pytest.mark.parametrize("dmin", [0, -4, 6])
def test_lr_window_check_equals_key_check(D, dmin):
    """The sliding-window left-right check equals lr_check_row's int32 keys (ties included:
    the first minimum in k), for winners near and far from the right-referenced ones."""
    from stereoslam.stereo._sgm_kernels import lr_check_sum_row, lr_sum_scratch_len, padded_depth
    from stereoslam.stereo._wta_kernels import lr_check_row

    rng = np.random.default_rng(D * 13 + dmin + 50)
    W = 57
    Dp = padded_depth(D)
    for levels in (3, 60000):
        srow = rng.integers(0, levels, (W, Dp)).astype(np.uint16)
        best = rng.integers(-1, D, W).astype(np.int64)
        for lr in (0, 1, 3):
            want = rng.random(W).astype(np.float32)
            got = want.copy()
            lr_check_row(srow, D, dmin, lr, want, best, np.empty(W, np.int32), np.int32(0x7FFFFFFF), 8)
            lr_check_sum_row(srow, D, dmin, lr, got, best, np.empty(lr_sum_scratch_len(W, Dp), np.uint16))
            np.testing.assert_array_equal(got, want)
