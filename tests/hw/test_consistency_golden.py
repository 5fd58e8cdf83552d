"""The streaming left/right feature consistency check (Kalomiros and Lygouras) against
:func:`stereoslam.features.consistency.check_feature_consistency`, exactly: seeded random streams
and real corner maps (the Prewitt golden block on a Motorcycle crop, disparity words from the SAD
golden block), odd and even widths, row/pixel/clock feeds, vectors, bad configurations and the
resource estimate."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.features.consistency import check_feature_consistency
from stereoslam.hw.consistency import (
    ConsistencyBlock,
    ConsistencyBlockConfig,
    disk_offsets,
    random_inputs,
    to_features,
)
from stereoslam.hw.prewitt import PrewittBlock, PrewittBlockConfig
from stereoslam.hw.registry import get_spec, make_block
from stereoslam.hw.resources import estimate, estimate_consistency, kalomiros_lygouras_system
from stereoslam.hw.sad import SADBlock, SADBlockConfig
from stereoslam.hw.vectors import GoldenModel, read_vectors, write_vectors


def reference(left, right, words, config) -> np.ndarray:
    """The software check on the same inputs, as a 0/1 map of the left corners that pass."""
    L = to_features(left)
    res = check_feature_consistency(L, to_features(right), config.decode_disparity(words), tol=config.tol)
    out = np.zeros(left.shape, np.uint8)
    uv = L.uv[res.mask].astype(np.int64)
    out[uv[:, 1], uv[:, 0]] = 1
    return out


def clocked(model: GoldenModel, *frames) -> np.ndarray:
    words = []
    for vals in zip(*(f.ravel() for f in frames), strict=True):
        words += model.clock(*(int(v) for v in vals))
    return np.asarray(words, np.int64)


CASES = [  # width, height, min_disparity, max_disparity, tol
    (32, 16, 0, 8, 0),
    (33, 15, 0, 16, 1),
    (40, 12, 4, 20, 1),
    (31, 14, 0, 24, 2),
    (36, 9, 2, 33, 3),
]


@pytest.mark.parametrize("W, H, lo, hi, tol", CASES)
def test_golden_equals_software_check_on_random_streams(W, H, lo, hi, tol):
    cfg = ConsistencyBlockConfig(min_disparity=lo, max_disparity=hi, tol=tol)
    inp = random_inputs(W, H, cfg, seed=W + tol)
    # a few words outside the range (never produced by the stereo blocks) count as invalid
    outside = [d for d in (hi, (1 << cfg.disparity_bits) - 1, lo - 1) if 0 <= d < 1 << cfg.disparity_bits
               and not lo <= d < hi]
    inp["disparity"][0, :len(outside)] = cfg.encode_disparity(outside)
    inp["left"][0, :len(outside)] = 1
    if outside:
        assert not np.isfinite(cfg.decode_disparity(inp["disparity"][0, :len(outside)])).any()
    frames = (inp["left"], inp["right"], inp["disparity"])
    ref = reference(*frames, cfg)
    assert 0 < ref.sum() < inp["left"].sum()  # some left corners pass, some do not
    blk = ConsistencyBlock(W, H, cfg)
    assert np.array_equal(blk.run(*frames), ref)
    assert np.array_equal(blk.run_pixels(*frames), ref)
    model = GoldenModel("consistency", W, H, min_disparity=lo, max_disparity=hi, tol=tol)
    assert np.array_equal(clocked(model, *frames).reshape(H, W), ref)
    assert (blk.latency_rows, blk.latency_cols, blk.latency_clocks) == (tol, tol, tol * (W + 1))


def test_the_disk_is_euclidean():
    assert disk_offsets(0) == [(0, 0)]
    assert len(disk_offsets(1)) == 5 and len(disk_offsets(2)) == 13 and len(disk_offsets(3)) == 29
    assert (1, 1) not in disk_offsets(1) and (1, 1) in disk_offsets(2) and (2, 1) not in disk_offsets(2)


def test_a_single_corner_pair_by_hand():
    W, H = 12, 5
    cfg = ConsistencyBlockConfig(max_disparity=8, tol=1)
    L = np.zeros((H, W), np.uint8)
    R = np.zeros_like(L)
    L[2, 7] = L[2, 9] = L[4, 3] = 1
    R[3, 4] = 1  # one row below (7 - 3, 2): within tol 1 of the first corner
    R[2, 7] = 1  # (9 - 3 + 1, 2): one column right of the second corner's target
    disp = np.full((H, W), 3)
    disp[4, 3] = -1  # invalid disparity: fails whatever the right image says
    out = ConsistencyBlock(W, H, cfg).run(L, R, cfg.encode_disparity(disp))
    assert np.argwhere(out).tolist() == [[2, 7], [2, 9]]
    out0 = ConsistencyBlock(W, H, ConsistencyBlockConfig(max_disparity=8, tol=0)).run(
        L, R, cfg.encode_disparity(disp))
    assert not out0.any()


@pytest.fixture(scope="module")
def moto_streams(motorcycle):
    """Corner maps (Prewitt golden block) of a Motorcycle crop of both images and the SAD golden
    block's disparity words, for an even (100) and an odd (101) crop width."""
    L, R, _ = motorcycle
    out = {}
    pcfg = PrewittBlockConfig(edge_threshold=60, thinning_passes=4)
    scfg = SADBlockConfig(max_disparity=64, window=5)
    for W in (100, 101):
        lc = np.ascontiguousarray(L[250:280, 300:300 + W])
        rc = np.ascontiguousarray(R[250:280, 300:300 + W])
        H = lc.shape[0]
        left = PrewittBlock(W, H, pcfg).run(lc)
        right = PrewittBlock(W, H, pcfg).run(rc)
        words = get_spec("sad").encode(SADBlock(W, H, scfg).run(lc, rc), scfg).astype(np.uint8)
        out[W] = (left, right, words)
    return out


@pytest.mark.parametrize("W", [100, 101])
@pytest.mark.parametrize("tol", [0, 1, 2])
def test_golden_equals_software_check_on_motorcycle_corners(moto_streams, W, tol):
    left, right, words = moto_streams[W]
    H = left.shape[0]
    cfg = ConsistencyBlockConfig(max_disparity=64, tol=tol)
    ref = reference(left, right, words, cfg)
    assert left.sum() > 40 and right.sum() > 40  # real corners in both images
    assert 0 < ref.sum() < left.sum()
    blk = ConsistencyBlock(W, H, cfg)
    assert np.array_equal(blk.run(left, right, words), ref)
    assert np.array_equal(blk.run_pixels(left, right, words), ref)
    if tol == 1:
        model = GoldenModel("consistency", W, H, max_disparity=64, tol=1)
        assert np.array_equal(clocked(model, left, right, words).reshape(H, W), ref)


def test_more_tolerance_keeps_more_corners(moto_streams):
    left, right, words = moto_streams[101]
    H, W = left.shape
    kept = [int(ConsistencyBlock(W, H, ConsistencyBlockConfig(max_disparity=64, tol=t)).run(left, right, words).sum())
            for t in range(4)]
    assert kept == sorted(kept) and kept[0] < kept[-1]


def test_vectors_and_registry(tmp_path):
    W, H = 33, 15
    cfg = ConsistencyBlockConfig(max_disparity=16, tol=1)
    inp = random_inputs(W, H, cfg, seed=4)
    frames = [inp["left"], inp["right"], inp["disparity"]]
    m = write_vectors("consistency", frames, tmp_path, max_disparity=16, tol=1)
    assert [(i["name"], i["bits"]) for i in m["inputs"]] == [("left", 1), ("right", 1), ("disparity", 8)]
    assert m["output"]["bits"] == 1 and m["latency"] == {"rows": 1, "cols": 1, "clocks": W + 1}
    assert m["config"] == {"min_disparity": 0, "max_disparity": 16, "tol": 1}
    _, ins, out = read_vectors(tmp_path)
    assert np.array_equal(ins[2], inp["disparity"])
    assert np.array_equal(out, reference(*frames, cfg))
    model = GoldenModel.from_manifest(tmp_path)
    assert np.array_equal(clocked(model, *frames).reshape(H, W), out)
    blk, c = make_block("consistency", W, H, max_disparity=16)
    assert isinstance(blk, ConsistencyBlock) and c.tol == 1  # the software check's default tol


def test_disparity_words_are_the_stereo_blocks():
    cfg = ConsistencyBlockConfig(max_disparity=64)
    d = np.array([-1, 0, 5, 63])
    words = cfg.encode_disparity(d)
    assert words.tolist() == get_spec("sad").encode(d, SADBlockConfig(max_disparity=64)).tolist()
    assert np.array_equal(np.nan_to_num(cfg.decode_disparity(words), nan=-1), d)


@pytest.mark.parametrize("kw, match", [
    (dict(max_disparity=40), "D >= width"),
    (dict(min_disparity=30, max_disparity=45), "largest disparity 44 must be < the image width 40"),
    (dict(tol=4), r"tol must be an integer in 0..3; got 4"),
    (dict(tol=-1), "tol must be an integer"),
    (dict(tol=1.5), "tol must be an integer"),
    (dict(max_disparity=200, tol=0), "needs 9 bits; expected max_disparity <= 128"),
    (dict(min_disparity=8, max_disparity=8), "max_disparity must be an integer"),
    (dict(min_disparity=-1), "min_disparity must be an integer"),
])
def test_bad_configs_are_rejected(kw, match):
    with pytest.raises(ConfigError, match=match):
        make_block("consistency", 40, 12, **kw)


def test_bad_geometry_and_inputs_are_rejected():
    with pytest.raises(ConfigError, match="larger than the image"):
        ConsistencyBlock(40, 5, ConsistencyBlockConfig(max_disparity=16, tol=3))
    with pytest.raises(ConfigError, match="unexpected keyword|bad parameters"):
        make_block("consistency", 40, 12, window=3)
    blk = ConsistencyBlock(20, 6, ConsistencyBlockConfig(max_disparity=8, tol=1))
    z = np.zeros((6, 20), np.uint8)
    with pytest.raises(InputError, match=r"left corner flag values must be in 0..1; got 2..2"):
        blk.run(z + 2, z, z)
    with pytest.raises(InputError, match=r"disparity word values must be in 0..15; got 16..16"):
        blk.run(z, z, z + 16)
    with pytest.raises(InputError, match="does not fit in 1 bits"):
        GoldenModel("consistency", 20, 6, max_disparity=8).clock(2, 0, 0)


def test_resource_estimate_matches_the_block():
    e = estimate("consistency", 640, 480, 64)
    assert e.params["tol"] == 1 and e.params["num_disparities"] == 64
    assert e.ram["right-corner line buffer (packed)"] == {"depth": 640, "width": 2, "count": 1, "bits": 1280,
                                                          "m4k": 1}
    assert e.ram["left flag + disparity delay rows"]["bits"] == 640 * (1 + 7)
    assert e.registers["right-corner shift registers"] == 3 * (64 + 2)
    assert e.latency_clocks == 640 + 1 + 3 and e.cycles_per_frame == 640 * 481 + 1
    e0 = estimate_consistency(640, 480, 64, tol=0)
    assert e0.ram_bits == 0 and e0.registers["right-corner shift registers"] == 64
    s = kalomiros_lygouras_system()
    assert s["parts"]["consistency"]["memory_bits"] == e.memory_bits == 6400 + e.register_bits
    assert s["memory_bits_breakdown"]["consistency check (line buffers + shift registers)"] == e.memory_bits
    assert s["consistency_delay_bits"] == (1 + 2 - 1) * 640 * 7  # Prewitt (2 passes) lags 3 rows, 3x3 SAD 1
    assert s["datapath_logic_elements"] == sum(p["logic_elements"] for p in s["parts"].values())
    with pytest.raises(ConfigError, match="D >= width"):
        estimate("consistency", 64, 48, 64)
    with pytest.raises(ConfigError, match="tol must be an integer"):
        estimate_consistency(640, 480, 64, tol=5)
