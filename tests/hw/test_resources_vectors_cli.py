"""Resource estimates, $readmemh vectors, the golden model and the ``stereoslam hw`` CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stereoslam.cli.main import main
from stereoslam.errors import ConfigError, DatasetError
from stereoslam.hw.registry import block_names, get_spec, make_block
from stereoslam.hw.resources import adder_tree, estimate, kalomiros_lygouras_system, m4k_blocks
from stereoslam.hw.vectors import GoldenModel, read_memh, read_vectors, write_memh, write_vectors


def test_kalomiros_lygouras_sad_estimate_memory_breakdown():
    e = estimate("sad", 640, 480, 64, 3)
    assert e.ram["line buffers left"]["bits"] == 2 * 640 * 8
    assert e.ram["line buffers right"]["bits"] == 2 * 640 * 8
    assert e.ram_bits == 20480
    assert e.registers["right shift registers (66 px deep x 3 rows)"] == 3 * 66 * 8
    assert e.processing_elements == 64
    # column sums (the RTL's architecture): 3 absolute differences and 2 + 2 adders per PE
    assert e.operators["subtractors"]["count"] == 64 * 3 * 2
    assert e.operators["adders (column sums)"]["count"] == 64 * 2
    assert e.operators["adders (window sums)"]["count"] == 64 * 2
    assert e.registers["cost-column shift registers"] == 64 * 2 * 10
    assert e.operators["comparators (winner-take-all)"] == {"count": 63, "bits_each": 12}
    assert e.cycles_per_frame == 640 * 480
    assert e.fps == pytest.approx(50e6 / 307200)
    assert e.paper["memory_bits"] == 413632 and e.paper["logic_elements"] == 27500
    assert "413,632" in e.notes[0] and "Nios II" in e.notes[0]
    d = json.loads(e.to_json())
    assert d["memory_bits"] == e.ram_bits + e.register_bits and d["m4k_blocks"] == 8
    bd = d["comparison"]["memory_bits_breakdown"]
    assert bd["SAD line buffers + shift registers"] == e.memory_bits
    assert bd["total vision datapath"] + bd["not modelled (Nios II, DMA, USB, ...)"] == 413632
    assert "Kalomiros and Lygouras vision datapath" in e.summary()
    assert e.params["min_disparity"] == 0 and e.params["max_disparity"] == 64 and e.params["num_disparities"] == 64


def test_kalomiros_lygouras_system_and_mldp_tag_ram():
    m = estimate("mldp", 640, 480, 64)
    assert m.ram["tag RAM (one per disparity, N deep, 2 bits)"]["bits"] == 64 * 640 * 2
    assert m.ram["tag RAM (one per disparity, N deep, 2 bits)"]["m4k"] == 64  # one M4K per disparity
    s = kalomiros_lygouras_system()
    assert 100_000 < s["datapath_memory_bits"] < 413_632
    assert s["unexplained_memory_bits"] == 413_632 - s["datapath_memory_bits"]


def test_other_estimates_and_papers():
    c = estimate("census", 720, 480, 64, 5)
    assert c.paper["fps"] == 15 and "15 frames/s" in c.notes[0]
    assert c.ram["census line buffers (pixels)"]["bits"] == 2 * 6 * 720 * 8
    h = estimate("harris", 320, 240, None, 5, multipliers_available=4)
    assert h.params["clocks_per_pixel"] == int(np.ceil(2 * 82 / 4))
    assert h.multipliers == 4
    assert h.fps == pytest.approx(50e6 / (320 * 240 * 41))
    assert "13.7" in h.notes[0]
    p = estimate("prewitt", 640, 480)
    assert p.ram["thinning line buffers (binary)"]["bits"] == 2 * 2 * 2 * 640
    col = estimate("colour", 640, 480, None, 3)
    assert col.registers["CAM entries (x, from, to colour)"] == 8 * (10 + 2 * 4)


def test_helpers():
    assert m4k_blocks(640, 8) == 2 and m4k_blocks(640, 2) == 1 and m4k_blocks(4096, 1) == 1
    assert adder_tree(9, 8) == (8, 4 * 9 + 2 * 10 + 11 + 12, 12)


def test_estimate_rejects_bad_configs():
    with pytest.raises(ConfigError, match="D >= width"):
        estimate("sad", 64, 48, 64, 3)
    with pytest.raises(ConfigError, match="larger than the image"):
        estimate("sad", 64, 2, 16, 3)
    with pytest.raises(ConfigError, match="known blocks"):
        estimate("fft", 64, 48)


def test_memh_round_trip_and_parser(tmp_path):
    w = np.array([0, 1, 0x7F, 0xABC], np.uint64)
    p = write_memh(tmp_path / "a.hex", w, 12, header="test")
    lines = p.read_text().splitlines()
    assert lines[0] == "// test" and lines[1:] == ["000", "001", "07f", "abc"]
    assert np.array_equal(read_memh(p), w)
    q = tmp_path / "b.hex"
    q.write_text("/* block */ 0a 0b // c\n@4 ff\n1_0\n")
    assert read_memh(q).tolist() == [10, 11, 0, 0, 255, 16]
    q.write_text("0a gg\n")
    with pytest.raises(DatasetError, match="not a hex word"):
        read_memh(q)
    q.write_text("0x\n")
    with pytest.raises(DatasetError, match="x/z"):
        read_memh(q)


@pytest.mark.parametrize("block", ["sad", "census", "prewitt", "harris", "mldp", "colour"])
def test_vectors_read_back_reproduce_block_output(tmp_path, block, motorcycle, motorcycle_rgb):
    assert block in block_names()
    spec = get_spec(block)
    if block == "colour":
        frames = [np.ascontiguousarray(motorcycle_rgb[0][200:216, 300:333])]
    else:
        L, R = motorcycle[0], motorcycle[1]
        frames = [np.ascontiguousarray(a[200:214, 300:333]) for a in (L, R)][: len(spec.inputs)]
    params = {"max_disparity": 8} if block in ("sad", "census", "mldp") else {}
    if block == "harris":
        params = {"threshold": 1e7}
    if block == "census":
        params.update(agg_window=3, census_window=(5, 5))
    m = write_vectors(block, frames, tmp_path, **params)
    manifest, ins, out_words = read_vectors(tmp_path)
    assert manifest == json.loads((tmp_path / "manifest.json").read_text())
    H, W = frames[0].shape[:2]
    blk, cfg = make_block(block, W, H, **params)
    expected = blk.run(*([ins[0].astype(np.uint32)] if block == "colour" else frames))
    assert np.array_equal(spec.decode(out_words, cfg), expected)
    if block != "colour":
        for f, w in zip(frames, ins, strict=True):
            assert np.array_equal(w, f)
    assert m["latency"]["rows"] == blk.latency_rows
    # the golden model clocked word by word gives the same output stream
    gm = GoldenModel.from_manifest(tmp_path)
    got = []
    for y in range(H):
        for x in range(W):
            got.extend(gm.clock(*(int(i[y, x]) for i in ins)))
    assert got == out_words.ravel().tolist()


@pytest.mark.parametrize("block", ["sad", "census", "prewitt", "harris", "mldp"])
def test_pixel_clocking_equals_frame_api_on_motorcycle_crop(block, motorcycle):
    from stereoslam.features.harris import harris_response
    from stereoslam.features.prewitt import PrewittConfig as FramePrewitt
    from stereoslam.features.prewitt import prewitt_corner_maps
    from stereoslam.stereo.dense import compute_disparity

    L, R = (np.ascontiguousarray(a[240:256, 401:480]) for a in motorcycle[:2])  # 79 x 16, odd width
    H, W = L.shape
    params = {"sad": {"max_disparity": 12, "window": 3}, "census": {"max_disparity": 12, "agg_window": 3},
              "mldp": {"max_disparity": 12}, "prewitt": {"edge_threshold": 40, "thinning_passes": 3},
              "harris": {"threshold": 1e8}}[block]
    blk, cfg = make_block(block, W, H, **params)
    frames = (L, R) if block in ("sad", "census", "mldp") else (L,)
    got = blk.run_pixels(*frames)
    if block == "sad":
        ref = compute_disparity(L, R, "sad", 0, 12, window=3)
    elif block == "census":
        ref = compute_disparity(L, R, "census", 0, 12, window=3)
    elif block == "mldp":
        ref = compute_disparity(L, R, "mldp", 0, 12)
    elif block == "prewitt":
        ref = prewitt_corner_maps(L, FramePrewitt(edge_threshold=40, max_iterations=3)).thinned
        assert ref.sum() > 0
    else:  # the corner flags above are checked in test_feature_blocks; here the response map
        from stereoslam.hw.harris import HarrisResponseBlock

        got = HarrisResponseBlock(W, H, cfg).run_pixels(L)
        ref = harris_response(L, cfg.frame_config())
    if block in ("sad", "census", "mldp"):
        got = np.where(got < 0, np.nan, got).astype(np.float32)
    assert np.array_equal(got, ref, equal_nan=True)


def test_cli_estimate_and_vectors(tmp_path, capsys, motorcycle):
    jp = tmp_path / "e.json"
    rc = main(["hw", "estimate", "--block", "sad", "--width", "640", "--height", "480", "--max-disparity", "64",
               "--window", "3", "-o", str(jp)])
    out = capsys.readouterr().out
    assert rc == 0 and "line buffers left" in out and "413,632" in out
    assert json.loads(jp.read_text())["ram_bits"] == 20480
    # --json: the same estimate on stdout, and nothing else there
    rc = main(["hw", "estimate", "--block", "sad", "--width", "640", "--height", "480", "--max-disparity", "64",
               "--window", "3", "--json"])
    assert rc == 0 and json.loads(capsys.readouterr().out) == json.loads(jp.read_text())
    rc = main(["hw", "estimate", "--block", "sad", "--width", "64", "--height", "48", "--max-disparity", "64"])
    assert rc == 2 and "D >= width" in capsys.readouterr().err
    # --min-disparity / --max-disparity mean what they mean for `stereoslam disparity`: [min, max)
    rc = main(["hw", "estimate", "--block", "mldp", "--width", "640", "--height", "480", "--min-disparity", "8",
               "--max-disparity", "40", "--out", str(jp)])
    assert rc == 0 and "num_disparities=32" in capsys.readouterr().out
    d = json.loads(jp.read_text())
    assert d["processing_elements"] == 32 and d["params"]["max_disparity"] == 40
    rc = main(["hw", "estimate", "--block", "prewitt", "--width", "64", "--height", "48", "--max-disparity", "8"])
    assert rc == 2 and "stereo blocks" in capsys.readouterr().err
    from stereoslam.io.images import write_image

    L, R = (np.ascontiguousarray(a[100:110, 100:131]) for a in motorcycle[:2])
    write_image(tmp_path / "l.png", L)
    write_image(tmp_path / "r.png", R)
    rc = main(["hw", "vectors", "--block", "sad", "--left", str(tmp_path / "l.png"), "--right",
               str(tmp_path / "r.png"), "--out", str(tmp_path / "v"), "--param", "max_disparity=8",
               "--param", "window=3"])
    assert rc == 0
    m, ins, out_words = read_vectors(tmp_path / "v")
    assert m["config"]["max_disparity"] == 8 and m["config"]["min_disparity"] == 0 and (out_words.shape == (10, 31))
    rc = main(["hw", "vectors", "--block", "sad", "--left", str(tmp_path / "l.png"), "--out", str(tmp_path / "w")])
    assert rc == 2 and "--right" in capsys.readouterr().err
    rc = main(["hw", "vectors", "--block", "sad", "--left", str(tmp_path / "l.png"), "--right",
               str(tmp_path / "r.png"), "--out", str(tmp_path / "x"), "--param", "acc_bits=8"])
    assert rc == 2 and "too small" in capsys.readouterr().err


def test_vector_io_bad_inputs(tmp_path):
    from stereoslam.errors import InputError

    with pytest.raises(InputError, match="does not fit in 4 bits"):
        write_memh(tmp_path / "a.hex", np.array([16]), 4)
    with pytest.raises(InputError, match="non-negative"):
        write_memh(tmp_path / "a.hex", np.array([-1]), 8)
    with pytest.raises(DatasetError, match="no manifest.json"):
        read_vectors(tmp_path)
    with pytest.raises(InputError, match="takes 2 input image"):
        write_vectors("sad", [np.zeros((8, 20), np.uint8)], tmp_path)
    with pytest.raises(InputError, match="uint8"):
        write_vectors("sad", [np.zeros((8, 20)), np.zeros((8, 20))], tmp_path)
    gm = GoldenModel("sad", 20, 8, max_disparity=4)
    with pytest.raises(InputError, match="2 word"):
        gm.clock(1)
    with pytest.raises(InputError, match="does not fit in 8 bits"):
        gm.clock(256, 0)
    with pytest.raises(ConfigError, match="known blocks"):
        GoldenModel("fft", 20, 8)
    with pytest.raises(ConfigError, match="bad parameters"):
        GoldenModel("sad", 20, 8, num_disparities=4)
