"""One meaning of a disparity range: a hw block built from the very arguments of a dense
``compute_disparity(..., min_disparity, max_disparity)`` call searches exactly the same disparities
``min_disparity <= d < max_disparity`` (``max_disparity`` exclusive), for SAD, census and ML-DP.

Before the convention was fixed the hw configs' ``max_disparity`` was the inclusive last value,
so a block built from a dense call's ``max_disparity`` searched one disparity more; every test
below would fail on that off-by-one (``num_disparities``, the cost-volume depth, the tag-RAM
depth, the output value set and the equality with the dense output).
"""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.hw.census import CensusBlock, CensusBlockConfig
from stereoslam.hw.mldp import MLDPBlock, MLDPBlockConfig
from stereoslam.hw.registry import make_block
from stereoslam.hw.resources import estimate
from stereoslam.hw.sad import SADBlock, SADBlockConfig
from stereoslam.stereo.block import census_cost_volume, sad_cost_volume
from stereoslam.stereo.dense import compute_disparity
from stereoslam.stereo.mldp import mldp_tags
from stereoslam.stereo.synthetic import textured_plane_pair

H, W = 14, 56
RANGES = [(0, 8), (3, 11)]  # (min_disparity, max_disparity) exactly as a dense call takes them

BLOCKS = {
    "sad": (SADBlock, SADBlockConfig, {"window": 3}),
    "census": (CensusBlock, CensusBlockConfig, {"census_window": (5, 5), "agg_window": 3}),
    "mldp": (MLDPBlock, MLDPBlockConfig, {}),
}


def as_float(d: np.ndarray) -> np.ndarray:
    return np.where(d < 0, np.nan, d).astype(np.float32)


def _pair(d: int):
    p = textured_plane_pair((H, W), d0=float(d), seed=10 + d)
    return p.left, p.right


@pytest.mark.parametrize("method", list(BLOCKS))
@pytest.mark.parametrize("lo,hi", RANGES)
def test_block_from_dense_arguments_searches_the_same_disparities(method, lo, hi):
    block_cls, cfg_cls, kw = BLOCKS[method]
    cfg = cfg_cls(min_disparity=lo, max_disparity=hi, **kw)  # the dense call's own two arguments
    assert cfg.num_disparities == hi - lo  # D processing elements = the dense search's levels
    assert [cfg.min_disparity + k for k in range(cfg.num_disparities)] == list(range(lo, hi))
    frame_cfg = cfg.frame_config()
    seen: set[int] = set()
    # planes at every disparity of the range and at the two just outside it
    for d in range(max(lo - 1, 0), hi + 1):
        L, R = _pair(d)
        dense = compute_disparity(L, R, method, lo, hi, config=frame_cfg)
        got = block_cls(W, H, cfg).run(L, R)
        assert np.array_equal(as_float(got), dense, equal_nan=True)
        vals = set(np.unique(got[got >= 0]).tolist())
        assert vals <= set(range(lo, hi)), f"{method} d={d}: output values {sorted(vals)} outside [{lo}, {hi})"
        seen |= vals
        inner = got[3:-3, hi + 3: W - 3]  # every candidate has a right pixel, away from the borders
        if lo <= d < hi:
            assert np.mean(inner == d) > 0.8, f"{method}: the plane at d={d} is not found"
        else:
            assert not np.any(got == d), f"{method}: d={d} lies outside [{lo}, {hi}) but was output"
    assert {lo, hi - 1} <= seen  # both ends of the half-open range are searched, hi is not


@pytest.mark.parametrize("lo,hi", RANGES)
def test_block_cost_depth_equals_the_dense_cost_volume(lo, hi):
    L, R = _pair(hi - 1)
    sad = SADBlockConfig(min_disparity=lo, max_disparity=hi, window=3)
    vol = sad_cost_volume(L, R, lo, hi, window=3)
    assert vol.shape[2] == sad.num_disparities
    got = SADBlock(W, H, sad).run(L, R)
    # inside the frame the block's winner is the dense volume's arg-minimum over [lo, hi) (ties to the
    # smaller disparity): the same candidates, the same costs
    cols = slice(hi, W - 1)
    assert np.array_equal(got[1:-1, cols], lo + vol[1:-1, cols].argmin(axis=2))
    cen = CensusBlockConfig(min_disparity=lo, max_disparity=hi, census_window=(5, 5), agg_window=3)
    assert census_cost_volume(L, R, lo, hi, census_window=(5, 5), window=3).shape[2] == cen.num_disparities


@pytest.mark.parametrize("lo,hi", RANGES)
def test_mldp_tag_ram_depth_equals_the_dense_tags(lo, hi):
    L, R = _pair(hi - 1)
    blk = MLDPBlock(W, H, MLDPBlockConfig(min_disparity=lo, max_disparity=hi))
    blk.run(L, R)
    tags, _, _ = mldp_tags(L, R, lo, hi)
    assert blk.tag_ram.shape[0] == tags.shape[2] == hi - lo
    assert np.array_equal(blk.tag_ram, tags[-1].T)


def test_registry_manifest_and_estimates_use_the_same_names():
    blk, cfg = make_block("sad", W, H, min_disparity=2, max_disparity=10, window=3)
    assert cfg.num_disparities == 8 and blk.config.max_disparity == 10
    e = estimate("sad", 640, 480, 64, 3)  # the positional max_disparity of compute_disparity
    assert e.processing_elements == 64 and e.params["max_disparity"] == 64 and e.params["num_disparities"] == 64
    e2 = estimate("mldp", 640, 480, 40, min_disparity=8)
    assert e2.processing_elements == 32
    assert e2.ram["tag RAM (one per disparity, N deep, 2 bits)"]["count"] == 32
    with pytest.raises(ConfigError, match="max_disparity"):
        SADBlockConfig(min_disparity=5, max_disparity=5)  # an empty range
    with pytest.raises(ConfigError, match="min_disparity"):
        MLDPBlockConfig(min_disparity=-1)  # hardware disparities are unsigned
    with pytest.raises(ConfigError, match="disparity range applies to the stereo blocks"):
        estimate("harris", 320, 240, 64)
