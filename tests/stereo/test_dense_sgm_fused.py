"""The fused SGM pipeline (sweeps in two halves, WTA inside the second half) equals the plain
one: full aggregation with :func:`sgm_aggregate_costs`, then :func:`sgm_wta` over ``Sf + Sb``."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.stereo import sgm as sgm_mod
from stereoslam.stereo._common import SUBPIX_CODE
from stereoslam.stereo._sgm_kernels import sgm_wta
from stereoslam.stereo.configs import SGMConfig
from stereoslam.stereo.sgm import _match_sgm, _sgm_pixel_cost, sgm_aggregate_costs


def unfused(L, R, dmin, dmax, cfg):
    D = dmax - dmin
    C = _sgm_pixel_cost(L, R, dmin, D, cfg)
    Sf, Sb = sgm_aggregate_costs(C, L, cfg)
    disp = np.empty(L.shape, np.float32)
    lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
    sgm_wta(Sf, Sb, dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, disp, 2,
            cfg.border == "extrapolate")
    return disp


def pair(shape, seed, shift=3):
    rng = np.random.default_rng(seed)
    R = rng.integers(0, 256, shape, dtype=np.uint8)
    L = np.roll(R, shift, axis=1)
    L = np.clip(L.astype(np.int16) + rng.integers(-8, 9, shape), 0, 255).astype(np.uint8)
    return L, R


@pytest.mark.parametrize("shape", [(1, 20), (2, 17), (7, 23), (12, 30)])
@pytest.mark.parametrize("kw", [
    dict(),
    dict(paths=4, uniqueness_ratio=0, subpixel="none", lr_check="none"),
    dict(cost="bt", adaptive_p2=False, P1=7, P2=90, subpixel="equiangular"),
    dict(census_window=(5, 5), uniqueness_ratio=20, lr_max_diff=0.0),
    dict(border="restrict"),
    dict(cost="bt", border_cost=40, paths=4),
])
def test_fused_sgm_equals_unfused(shape, kw):
    L, R = pair(shape, seed=shape[0] * 31 + shape[1])
    cfg = SGMConfig(**kw)
    for dmin, dmax in ((0, 8), (-3, 5)):
        got = _match_sgm(L, R, dmin, dmax, cfg)
        want = unfused(L, R, dmin, dmax, cfg)
        np.testing.assert_array_equal(got, want)
        assert np.isfinite(got).any()


def test_fused_sgm_single_thread_path(monkeypatch):
    L, R = pair((9, 26), seed=3)
    cfg = SGMConfig()
    two = _match_sgm(L, R, 0, 10, cfg)
    monkeypatch.setattr(sgm_mod, "num_threads", lambda: 1)
    one = _match_sgm(L, R, 0, 10, cfg)
    np.testing.assert_array_equal(one, two)
    np.testing.assert_array_equal(one, unfused(L, R, 0, 10, cfg))
