"""The ML-DP RTL equals the golden :class:`stereoslam.hw.mldp.MLDPBlock` bit for bit (Amaranth's
simulator): random rows of odd and even widths, offset ranges, saturating and wide cost registers,
back-pressure, two frames back to back and a Motorcycle crop; the broken variants differ."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("amaranth")

from stereoslam.errors import ConfigError  # noqa: E402
from stereoslam.hw.mldp import MLDPBlockConfig  # noqa: E402
from stereoslam.hw.registry import (
    get_spec,  # noqa: E402
    make_block,  # noqa: E402
)
from stereoslam.hw.rtl._window import silence_unused  # noqa: E402
from stereoslam.hw.rtl.mldp import FAULTS, MLDPRTL  # noqa: E402
from stereoslam.hw.rtl.simulate import compare_to_golden, simulate  # noqa: E402


def _pair(W, H, shift=3, seed=0, noise=20, levels=256):
    """A random left image and a right image shifted by ``shift`` with noise and some outliers
    (occlusions), so that matches, occlusions and both tie directions all occur."""
    rng = np.random.default_rng(seed)
    L = rng.integers(0, levels, (H, W)).astype(np.int64)
    R = np.roll(L, -shift, axis=1) + rng.integers(-noise, noise + 1, (H, W))
    R[:, ::5] = rng.integers(0, levels, R[:, ::5].shape)
    return L.clip(0, 255).astype(np.uint8), R.clip(0, 255).astype(np.uint8)


def _stack(frames):
    return {"left": np.stack([f[0] for f in frames]), "right": np.stack([f[1] for f in frames])}


@pytest.mark.parametrize(("W", "H", "params"), [
    (32, 8, {"max_disparity": 8}),
    (33, 7, {"max_disparity": 8}),
    (33, 7, {"min_disparity": 2, "max_disparity": 10}),
])
def test_equals_golden_random(W, H, params):
    L, R = _pair(W, H, seed=W + H)
    rtl, gold, res = compare_to_golden("mldp", W, H, {"left": L, "right": R}, return_result=True, **params)
    assert rtl.shape == (W * H,)
    np.testing.assert_array_equal(rtl, gold)
    assert np.count_nonzero(gold) > W * H // 3  # plenty of valid disparities, not all occluded
    comp = MLDPRTL(W, H, MLDPBlockConfig(**params))
    silence_unused(comp)
    N = W - params.get("min_disparity", 0)
    assert comp.latency_clocks == W + N + 3
    # the first word leaves latency_clocks after pixel (0, 0) was taken at clock 0; no input stall
    assert res.first_output_cycle == comp.latency_clocks
    assert res.cycles == W * H + comp.latency_clocks == comp.cycles_per_frame()


def test_ripple_chain_equals_golden_too():
    # the right-occlusion recursion written out as the golden model's loop (D levels) instead of
    # the default log2(D) scan
    W, H, D = 32, 8, 8
    L, R = _pair(W, H, seed=W + H)
    comp = MLDPRTL(W, H, MLDPBlockConfig(max_disparity=D), occlusion_chain="ripple")
    res = simulate(comp, {"left": L, "right": R}, o_ready_pattern=0.8, seed=1)
    blk, cfg = make_block("mldp", W, H, max_disparity=D)
    np.testing.assert_array_equal(res.words, get_spec("mldp").encode(blk.run(L, R), cfg).ravel())


def test_two_frames_back_to_back_with_stalls():
    W, H = 33, 7
    frames = [_pair(W, H, shift=2, seed=1), _pair(W, H, shift=4, seed=2)]
    rtl, gold = compare_to_golden("mldp", W, H, _stack(frames), o_ready_pattern=0.55, i_valid_pattern=0.8,
                                  seed=5, min_disparity=1, max_disparity=9)
    np.testing.assert_array_equal(rtl, gold)
    assert not np.array_equal(gold[: W * H], gold[W * H:])


def test_back_to_back_frames_take_one_pixel_per_clock():
    W, H = 20, 4
    frames = [_pair(W, H, seed=3), _pair(W, H, seed=4)]
    rtl, gold, res = compare_to_golden("mldp", W, H, _stack(frames), return_result=True, max_disparity=6)
    np.testing.assert_array_equal(rtl, gold)
    assert res.frame_end_cycles[1] - res.frame_end_cycles[0] == W * H  # i_ready never dropped


@pytest.mark.parametrize("params", [
    {"max_disparity": 8, "cost_bits": 6},  # saturating registers
    {"max_disparity": 8, "normalize": False, "cost_bits": 59},
    {"max_disparity": 5, "match_cost": "cox", "cost_cap": 30},
    {"max_disparity": 1},
])
def test_equals_golden_cost_registers(params):
    W, H = 20, 4
    L, R = _pair(W, H, seed=9)
    rtl, gold = compare_to_golden("mldp", W, H, {"left": L, "right": R}, **params)
    np.testing.assert_array_equal(rtl, gold)
    if params.get("cost_bits") == 6:
        blk, _ = make_block("mldp", W, H, **params)
        blk.run(L, R)
        assert blk.overflows.total > 0  # the saturation path was exercised


def _motorcycle_crop():
    data = pytest.importorskip("skimage.data")
    left, right, _ = data.stereo_motorcycle()

    def grey(rgb):
        g = rgb[::4, ::4].astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        return np.clip(np.rint(g), 0, 255).astype(np.uint8)

    L, R = grey(left), grey(right)  # 186 x 125, disparities up to 15
    return L[60:70, 70:118].copy(), R[60:70, 70:118].copy()


def test_equals_golden_motorcycle_crop():
    L, R = _motorcycle_crop()
    H, W = L.shape
    rtl, gold = compare_to_golden("mldp", W, H, {"left": L, "right": R}, o_ready_pattern=0.7, seed=2,
                                  max_disparity=16)
    np.testing.assert_array_equal(rtl, gold)
    assert np.count_nonzero(gold) > W * H // 2


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_broken_variant_differs(fault):
    # 16 grey levels and +-1 noise: equal-cost transitions occur on the optimal path
    W, H = 24, 6
    L, R = _pair(W, H, shift=2, seed=5, noise=1, levels=16)
    rtl, gold = compare_to_golden("mldp", W, H, {"left": L, "right": R}, _fault=fault, max_disparity=6)
    assert not np.array_equal(rtl, gold)


def test_rejects_what_the_golden_rejects():
    with pytest.raises(ConfigError, match="D=8 must be < the image width 8"):
        MLDPRTL(8, 4, MLDPBlockConfig(max_disparity=8))
    with pytest.raises(ConfigError, match="unknown fault"):
        MLDPRTL(16, 4, MLDPBlockConfig(max_disparity=8), _fault="nope")
    with pytest.raises(ConfigError, match="occlusion_chain"):
        MLDPRTL(16, 4, MLDPBlockConfig(max_disparity=8), occlusion_chain="tree")
    with pytest.raises(ConfigError, match="cost_bits"):
        MLDPBlockConfig(normalize=False, cost_bits=20)


def test_memory_sizes():
    comp = MLDPRTL(640, 480, MLDPBlockConfig(max_disparity=64))
    silence_unused(comp)
    assert comp.tag_ram_bits == 2 * 2 * 64 * 640  # two banks of the paper's D x N x 2 bits
    assert comp.row_buffer_bits == 3 * 640 * 7
    assert comp.out_bits == 7


def test_match_cost_roms_are_one_block_ram_per_pe_pair():
    """The match-cost table is one synchronous two-port ROM per pair of PEs (so synthesis infers block
    RAM, not D copies of the table in LUTs), each holding the golden model's table."""
    from amaranth.lib.memory import Memory

    comp = MLDPRTL(40, 4, MLDPBlockConfig(max_disparity=7))
    silence_unused(comp)
    m = comp.elaborate(None)
    silence_unused(m)
    subs = {name: sub[0] for name, sub in m._named_submodules.items()}
    for sub in subs.values():
        silence_unused(sub)  # inspected, never synthesised
    roms = {name: sub for name, sub in subs.items() if name.startswith("lut")}
    assert sorted(roms) == ["lut0", "lut1", "lut2", "lut3"]  # ceil(7 / 2) ROMs for D = 7
    for rom in roms.values():
        assert isinstance(rom, Memory) and rom.depth == 256
        assert [int(v) for v in rom.init] == comp.lut
        assert all(p.domain == "sync" for p in rom.read_ports)  # no asynchronous (LUT) read
    assert [len(r.read_ports) for r in roms.values()] == [2, 2, 2, 1]


@pytest.mark.skipif(__import__("shutil").which("iverilog") is None, reason="Icarus Verilog is not installed")
def test_verilog_equals_the_golden_model_with_stalls():
    """The generated Verilog under Icarus (cocotb) equals the golden model, with input gaps and output stalls."""
    pytest.importorskip("cocotb")
    from stereoslam.hw.rtl.cocotb_bench import run_block

    r = run_block("mldp", 33, 9, max_disparity=8, seed=5, stall=0.3, gap=0.2)
    assert r.passed, r.summary()
    assert (r.words, r.mismatches, r.golden_checked) == (33 * 9, 0, True)
    r = run_block("mldp", 32, 6, min_disparity=2, max_disparity=8, seed=2, stall=0.2, gap=0.1)
    assert r.passed and (r.words, r.mismatches) == (32 * 6, 0)
