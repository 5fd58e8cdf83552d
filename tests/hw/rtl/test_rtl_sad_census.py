"""SAD and census RTL in Amaranth's simulator equal the golden models of stereoslam.hw bit for
bit: random images of odd and even widths, random output stalls and input bubbles, two frames
back to back, every border mode, and a Motorcycle crop. The deliberately broken variants differ;
bad configurations are rejected with the golden model's messages."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("amaranth")

from stereoslam.errors import ConfigError  # noqa: E402
from stereoslam.hw.census import CensusBlock, CensusBlockConfig  # noqa: E402
from stereoslam.hw.registry import get_spec  # noqa: E402
from stereoslam.hw.rtl._wta import WTATree  # noqa: E402
from stereoslam.hw.rtl.census import CensusRTL  # noqa: E402
from stereoslam.hw.rtl.sad import SADRTL  # noqa: E402
from stereoslam.hw.rtl.simulate import build_component, compare_to_golden, simulate  # noqa: E402
from stereoslam.hw.sad import SADBlock, SADBlockConfig  # noqa: E402


def stereo_pair(rng, width, height, shift=3, noise=6):
    """A random right image and a left image shifted by ``shift`` plus noise (uint8)."""
    right = rng.integers(0, 256, (height, width), dtype=np.uint8)
    left = np.roll(right, shift, axis=1).astype(np.int64) + rng.integers(-noise, noise + 1, (height, width))
    return left.clip(0, 255).astype(np.uint8), right


def flat_pair(width, height):
    """Blocks of constant grey (so many SAD/Hamming costs tie) with a little texture."""
    yy, xx = np.mgrid[0:height, 0:width]
    left = ((xx // 6 + yy // 5) % 3 * 80).astype(np.uint8)
    return left, np.roll(left, -2, axis=1)


def two_frames(rng, width, height):
    a, b = stereo_pair(rng, width, height, 3), stereo_pair(rng, width, height, 5)
    return {"left": np.stack([a[0], b[0]]), "right": np.stack([a[1], b[1]])}


@pytest.mark.parametrize("width,height,border", [(32, 16, "replicate"), (33, 15, "reflect101")])
def test_sad_equals_golden_random_stalls_two_frames(width, height, border):
    rng = np.random.default_rng(width)
    inputs = two_frames(rng, width, height)
    rtl, gold, res = compare_to_golden("sad", width, height, inputs, o_ready_pattern=0.6, i_valid_pattern=0.85,
                                       seed=2, return_result=True, max_disparity=8, border=border)
    assert rtl.shape == gold.shape == (2 * width * height,)
    np.testing.assert_array_equal(rtl, gold)
    d = get_spec("sad").decode(gold, SADBlockConfig(max_disparity=8)).reshape(2, height, width)
    assert np.mean(d[0, :, 8:] == 3) > 0.9 and np.mean(d[1, :, 8:] == 5) > 0.9  # the true shifts are found
    assert res.frames == 2 and len(res.frame_end_cycles) == 2


@pytest.mark.parametrize("params", [
    dict(min_disparity=2, max_disparity=7, window=5, border="constant", edge="invalid"),
    dict(max_disparity=6, border="reflect", acc_bits=9, allow_overflow=True, overflow="wrap"),
    dict(max_disparity=6, window=5, acc_bits=10, allow_overflow=True, overflow="saturate"),
    dict(max_disparity=5, window=1),
    dict(max_disparity=19, window=5, border="constant"),  # D close to the width: border rows meet the wrap
    dict(max_disparity=8, border_domain="pixel"),
    dict(min_disparity=1, max_disparity=18, window=5, border="reflect", border_domain="pixel"),
    dict(max_disparity=17, window=5, border="constant", border_domain="pixel", edge="invalid"),
])
def test_sad_equals_golden_other_configs(params):
    rng = np.random.default_rng(7)
    left, right = stereo_pair(rng, 20, 9, 2, noise=40)
    rtl, gold = compare_to_golden("sad", 20, 9, {"left": left, "right": right}, o_ready_pattern=0.8, **params)
    np.testing.assert_array_equal(rtl, gold)


def test_sad_motorcycle_crop(motorcycle):
    gl, gr, _ = motorcycle
    left, right = gl[200:360:8, 300:620:8].copy(), gr[200:360:8, 300:620:8].copy()  # 40x20, disparities / 8
    assert left.shape == (20, 40)
    rtl, gold = compare_to_golden("sad", 40, 20, {"left": left, "right": right}, o_ready_pattern=0.75, seed=5,
                                  max_disparity=8)
    np.testing.assert_array_equal(rtl, gold)
    d = get_spec("sad").decode(gold, SADBlockConfig(max_disparity=8)).reshape(20, 40)
    assert len(np.unique(d[:, 8:])) >= 4


def test_sad_cycles_and_latency():
    rng = np.random.default_rng(1)
    left, right = stereo_pair(rng, 32, 16)
    comp, cfg = build_component("sad", 32, 16, max_disparity=8)
    res = simulate(comp, {"left": left, "right": right}, frames=2)
    assert comp.clocks_per_frame == 32 * (16 + 1) + 1  # pixels + the flushed row + 1 column
    assert res.steady_cycles_per_frame == comp.clocks_per_frame
    assert res.first_output_cycle == 32 + 1 + comp.latency_clocks  # the pixel completing (0, 0) is (1, 1)
    assert comp.latency_clocks == 13
    blk = SADBlock(32, 16, cfg)
    np.testing.assert_array_equal(res.words[:512], get_spec("sad").encode(blk.run(left, right), cfg).ravel())
    assert (comp.latency_rows, comp.latency_cols) == (blk.latency_rows, blk.latency_cols) == (1, 1)
    pix, _ = build_component("sad", 32, 16, max_disparity=8, window=5, border_domain="pixel")
    res = simulate(pix, {"left": left, "right": right})
    assert res.first_output_cycle == 32 * 2 + 2 + pix.latency_clocks


@pytest.mark.parametrize("width,height,params", [
    (32, 16, dict(max_disparity=8, census_window=(5, 3), agg_window=3)),
    (33, 15, dict(max_disparity=8, census_window=(3, 3), agg_window=5, census_border="reflect101",
                  agg_border="constant")),
    (24, 12, dict(min_disparity=1, max_disparity=6, census_window=(7, 5), agg_window=1, edge="invalid",
                  agg_border="reflect")),
    (17, 10, dict(max_disparity=14, census_window=(3, 3), agg_window=5, agg_border="constant",
                  border_domain="pixel")),
])
def test_census_equals_golden_random_stalls_two_frames(width, height, params):
    rng = np.random.default_rng(height)
    inputs = two_frames(rng, width, height)
    rtl, gold = compare_to_golden("census", width, height, inputs, o_ready_pattern=0.7, i_valid_pattern=0.9, seed=3,
                                  **params)
    assert rtl.shape == (2 * width * height,)
    np.testing.assert_array_equal(rtl, gold)


def test_census_motorcycle_crop(motorcycle):
    gl, gr, _ = motorcycle
    left, right = gl[200:360:8, 300:620:8].copy(), gr[200:360:8, 300:620:8].copy()  # 40x20
    rtl, gold = compare_to_golden("census", 40, 20, {"left": left, "right": right}, o_ready_pattern=0.8, seed=4,
                                  max_disparity=8, census_window=(7, 5), agg_window=3)
    np.testing.assert_array_equal(rtl, gold)
    d = get_spec("census").decode(gold, CensusBlockConfig(max_disparity=8)).reshape(20, 40)
    assert len(np.unique(d[:, 8:])) >= 4


def test_census_default_windows_and_cycles():
    rng = np.random.default_rng(11)
    left, right = stereo_pair(rng, 24, 12, 4)
    comp, cfg = build_component("census", 24, 12, max_disparity=8)  # census 9x7 (62-bit codes), aggregation 5x5
    res = simulate(comp, {"left": left, "right": right}, frames=2)
    gold = get_spec("census").encode(CensusBlock(24, 12, cfg).run(left, right), cfg).ravel()
    np.testing.assert_array_equal(res.words, np.concatenate([gold, gold]))
    # the census raster (3 flushed rows + 4 columns), 3 clocks of codes in flight, the aggregation flush (2 rows + 2)
    assert res.steady_cycles_per_frame == comp.clocks_per_frame == 24 * (12 + 3) + 4 + 3 + 2 * 24 + 2
    assert res.first_output_cycle == 24 * 5 + 6 + comp.latency_clocks


def test_broken_variants_differ():
    left, right = flat_pair(24, 10)
    inputs = {"left": left, "right": right}  # flat blocks: many tied costs
    rl, rr = stereo_pair(np.random.default_rng(9), 24, 10)
    rand = {"left": rl, "right": rr}  # rows that differ: a lost line-buffer row shows
    for name, params in (("sad", dict(max_disparity=8)),
                         ("census", dict(max_disparity=8, census_window=(3, 3), agg_window=3))):
        good, gold = compare_to_golden(name, 24, 10, inputs, **params)
        np.testing.assert_array_equal(good, gold)
        for fault, ins in (("wta_tie", inputs), ("short_linebuffer", rand)):
            bad, gold = compare_to_golden(name, 24, 10, ins, _fault=fault, **params)
            assert bad.shape == gold.shape
            assert (bad != gold).sum() > 0, (name, fault)


def test_bad_configs_rejected_with_golden_messages():
    cases = [
        (SADRTL, SADBlock, 32, 16, lambda: SADBlockConfig(max_disparity=32)),   # D >= width
        (SADRTL, SADBlock, 4, 2, lambda: SADBlockConfig(max_disparity=3)),      # window larger than image
        (CensusRTL, CensusBlock, 8, 4, lambda: CensusBlockConfig(max_disparity=4)),  # 9x7 census > 8x4
        (CensusRTL, CensusBlock, 12, 12, lambda: CensusBlockConfig(max_disparity=12)),
    ]
    for rtl_cls, gold_cls, w, h, cfg in cases:
        with pytest.raises(ConfigError) as gold_err:
            gold_cls(w, h, cfg())
        with pytest.raises(ConfigError) as rtl_err:
            rtl_cls(w, h, cfg())
        assert str(rtl_err.value) == str(gold_err.value)
    with pytest.raises(ConfigError, match="D=32 must be < the image width 32"):
        SADRTL(32, 16, SADBlockConfig(max_disparity=32))
    with pytest.raises(ConfigError, match="larger than the image 4x2"):
        SADRTL(4, 2, SADBlockConfig(max_disparity=3))
    # accumulator too narrow: the golden config's own check, through the RTL entry point
    with pytest.raises(ConfigError, match="acc_bits=11 is too small for a 3x3 SAD"):
        build_component("sad", 32, 16, max_disparity=8, acc_bits=11)
    with pytest.raises(ConfigError, match="acc_bits=6 is too small for 3x3 Hamming sums"):
        build_component("census", 32, 16, max_disparity=8, census_window=(3, 3), agg_window=3, acc_bits=6)
    with pytest.raises(ConfigError, match="unknown fault 'nope'"):
        CensusRTL(32, 16, CensusBlockConfig(max_disparity=8), _fault="nope")


def test_wta_tree_standalone_ties_to_smaller_index():
    from amaranth.sim import Simulator

    tree = WTATree(5, 6)
    tie = WTATree(5, 6, tie_to_larger=True)
    cases = [([7, 3, 3, 9, 3], [1, 1, 1, 1, 1]), ([7, 3, 3, 9, 3], [1, 0, 1, 1, 1]), ([1, 2, 3, 4, 5], [0] * 5),
             ([9, 9, 9, 9, 9], [0, 0, 0, 0, 1])]
    got: dict = {}

    async def bench(ctx):
        for key, t in (("good", tree), ("tie", tie)):
            out = []
            for costs, valids in cases:
                ctx.set(t.en, 1)
                for s, v in zip(t.costs, costs, strict=True):
                    ctx.set(s, v)
                for s, v in zip(t.valids, valids, strict=True):
                    ctx.set(s, v)
                for _ in range(t.latency):
                    await ctx.tick()
                out.append((ctx.get(t.o_index), ctx.get(t.o_valid), ctx.get(t.o_cost)))
            got[key] = out

    from amaranth.hdl import Module

    top = Module()
    top.submodules.a, top.submodules.b = tree, tie
    sim = Simulator(top)
    sim.add_clock(1e-8)
    sim.add_testbench(bench)
    sim.run()
    assert tree.latency == 3
    assert got["good"][0] == (1, 1, 3) and got["tie"][0] == (4, 1, 3)
    assert got["good"][1] == (2, 1, 3) and got["tie"][1] == (4, 1, 3)
    assert got["good"][2][1] == 0
    assert got["good"][3] == (4, 1, 9)
