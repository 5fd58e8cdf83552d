"""The first-order estimate (``hw estimate``) beside Yosys synthesis of the RTL: each block's LE
estimate is within 25 % of the iCE40 logic cells (the 4-LUT LE proxy) that synthesis gave, and the
pieces of the cost model behave as documented.

The synthesis figures are those of ``stereoslam bench rtl`` (Yosys 0.71 ``synth_ice40``, the RTL of
this revision), recorded here because the full-size runs take minutes to hours."""

from __future__ import annotations

import pytest

from stereoslam.hw.census import CensusBlockConfig
from stereoslam.hw.harris import HarrisBlockConfig
from stereoslam.hw.mldp import MLDPBlockConfig
from stereoslam.hw.prewitt import PrewittBlockConfig
from stereoslam.hw.resources import csd_weight, estimate, soft_multiplier_les
from stereoslam.hw.rtl.synth import first_order_estimate
from stereoslam.hw.sad import SADBlockConfig

#: (block, width, height, config, iCE40 LEs = max(SB_LUT4, SB_DFF*) of one instance)
ICE40_LES = [
    ("sad", 640, 480, SADBlockConfig(max_disparity=64, window=3), 13001),
    ("prewitt", 640, 480, PrewittBlockConfig(edge_threshold=60, thinning_passes=4), 879),
    ("harris", 320, 240, HarrisBlockConfig(arithmetic="fixed", threshold=5e8), 15701),
    ("census", 720, 480, CensusBlockConfig(max_disparity=64, agg_window=1), 16736),
    ("mldp", 64, 8, MLDPBlockConfig(max_disparity=8), 2707),
    ("mldp", 640, 480, MLDPBlockConfig(max_disparity=64), 31105),  # ABC9 LUT mapping only (FAST_ABC9_SCRIPT)
]


@pytest.mark.parametrize(("block", "w", "h", "config", "les"), ICE40_LES, ids=[f"{c[0]}_{c[1]}" for c in ICE40_LES])
def test_estimate_within_25_percent_of_ice40_synthesis(block, w, h, config, les):
    e = first_order_estimate(block, w, h, config)
    err = (e.logic_elements - les) / les
    assert abs(err) <= 0.25, f"{block}: estimate {e.logic_elements} LEs against {les} ({100 * err:+.1f} %)"


def test_soft_multiplier_and_csd_costs():
    assert soft_multiplier_les(25, 25) == 1875 and soft_multiplier_les(11, 11) == 363
    assert [csd_weight(c) for c in (0, 1, 7, 18, 164, 221, 991, 1636)] == [0, 1, 2, 2, 3, 4, 3, 5]


def test_harris_without_hard_multipliers_builds_the_products_in_logic():
    cfg = HarrisBlockConfig(arithmetic="fixed", threshold=5e8)
    soft = first_order_estimate("harris", 320, 240, cfg)
    assert soft.multipliers == 0 and soft.params["hard_multipliers"] is False
    products = {k: v for k, v in soft.operators.items() if k.startswith("multiplier in logic")}
    # X², XY, Y² of the 11-bit gradients; A B and C² of the 25-bit A/B/C registers; (A + B)² of 26 bits
    assert sorted(v["bits_each"] for v in products.values()) == [363, 363, 363, 1875, 1875, 2028]
    hard = estimate("harris", 320, 240, None, 7, cameras=1)
    assert hard.multipliers == hard.params["mults_per_pixel_per_camera"] and hard.logic_elements < soft.logic_elements


def test_census_xor_folds_into_the_popcount():
    e = estimate("census", 720, 480, 64, 1)
    assert not any("xor" in k for k in e.operators)
    (k,) = [k for k in e.operators if k.startswith("adders (popcount")]
    assert e.operators[k]["count"] == 64 * 61  # 62 code bits: 61 adders per PE


def test_mldp_counts_the_scan_and_the_roms():
    e = estimate("mldp", 640, 480, 64, cost_bits=20, double_buffer=True)
    assert e.multipliers == 0  # match costs come from ROMs, not multipliers
    assert e.ram["match-cost ROMs (256 entries, one per PE pair)"]["count"] == 32
    scan = [v for k, v in e.operators.items() if "scan, 6 levels" in k]
    assert scan and scan[0]["count"] == sum(64 - (1 << k) for k in range(6))
    assert e.ram_bits == 2 * 64 * 640 * 2 + 32 * 256 * 15 + 3 * 640 * 7
