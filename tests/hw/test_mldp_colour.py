"""Streaming ML-DP (tag RAM + backtracking) and the colour pipeline: equal to the frame APIs."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError
from stereoslam.hw.colour import CamTransitionStereo, ClassBlock, ColourConfig, ColourPipeline, pack_rgb
from stereoslam.hw.mldp import MLDPBlock, MLDPBlockConfig
from stereoslam.robocup.programs import ball_lines, classify
from stereoslam.robocup.transitions import match_transitions
from stereoslam.stereo.dense import compute_disparity
from stereoslam.stereo.mldp import mldp_tags


def as_float(d):
    return np.where(d < 0, np.nan, d).astype(np.float32)


@pytest.mark.parametrize("W", [17, 24, 31])
@pytest.mark.parametrize("dmin,D", [(0, 6), (2, 5)])
def test_mldp_stream_equals_frame_random(W, dmin, D):
    rng = np.random.default_rng(W * 10 + dmin)
    R = rng.integers(0, 256, (6, W), dtype=np.uint8)
    L = np.roll(R, 3, axis=1)
    blk = MLDPBlock(W, 6, MLDPBlockConfig(min_disparity=dmin, max_disparity=dmin + D))
    ref = compute_disparity(L, R, "mldp", dmin, dmin + D)
    assert np.array_equal(as_float(blk.run(L, R)), ref, equal_nan=True)
    assert np.array_equal(as_float(blk.run_pixels(L, R)), ref, equal_nan=True)
    assert blk.overflows.total == 0
    assert blk.latency_rows == 1


def test_mldp_tag_ram_and_disparity_motorcycle(motorcycle):
    L, R, _ = motorcycle
    H, W = L.shape
    blk = MLDPBlock(W, H, MLDPBlockConfig(max_disparity=64))
    out = blk.run(L, R)
    ref = compute_disparity(L, R, "mldp", 0, 64)
    assert np.array_equal(as_float(out), ref, equal_nan=True)
    tags, _, _ = mldp_tags(L, R, 0, 64)
    assert np.array_equal(blk.tag_ram, tags[-1].T)  # the RAM after the last row
    assert set(np.unique(blk.tag_ram).tolist()) == {-1, 0, 1}
    assert blk.tag_ram_bits == 64 * 741 * 2
    assert blk.overflows.total == 0  # 20-bit normalised registers suffice


def test_mldp_narrow_registers_count_overflows():
    rng = np.random.default_rng(9)
    L = rng.integers(0, 256, (4, 40), dtype=np.uint8)
    R = rng.integers(0, 256, (4, 40), dtype=np.uint8)
    blk = MLDPBlock(40, 4, MLDPBlockConfig(max_disparity=8, cost_bits=8))
    blk.run(L, R)
    assert blk.overflows.total > 0
    wide = MLDPBlock(40, 4, MLDPBlockConfig(max_disparity=8, normalize=False, cost_bits=59))
    assert np.array_equal(as_float(wide.run(L, R)), compute_disparity(L, R, "mldp", 0, 8), equal_nan=True)


def field_image(W, H, ball=(30, 20, 6), line_x=(10, 40), shift=0):
    """Green carpet, a slanted white line, an orange ball (the robocup table's colours)."""
    img = np.empty((H, W, 3), np.uint8)
    img[:] = (40, 140, 50)
    for y in range(H):
        xc = int(round(line_x[0] + (line_x[1] - line_x[0]) * y / (H - 1))) - shift
        img[y, max(0, xc - 2) : max(0, xc + 2)] = (240, 240, 240)
    yy, xx = np.mgrid[:H, :W]
    bx, by, br = ball
    img[(xx - (bx - shift)) ** 2 + (yy - by) ** 2 <= br * br] = (250, 110, 20)
    return img


@pytest.mark.parametrize("W,H", [(61, 41), (80, 48), (73, 40)])
def test_colour_pipeline_equals_frame(W, H):
    left = field_image(W, H)
    right = field_image(W, H, shift=5)
    cfg = ColourConfig(majority_n=3)
    rc = cfg.robocup_config()
    cls_ref = classify(left, rc)
    blk = ClassBlock(W, H, cfg)
    assert np.array_equal(blk.run(pack_rgb(left)), cls_ref)
    assert np.array_equal(blk.run_pixels(pack_rgb(left)), cls_ref)
    bl = ball_lines(left, rc)
    matches = match_transitions(cls_ref, classify(right, rc), rc.stereo)
    for feed in ("rows", "pixels"):
        pipe = ColourPipeline(W, H, cfg)
        out = pipe.run(pack_rgb(left), pack_rgb(right)) if feed == "rows" else \
            pipe.run_pixels(pack_rgb(left), pack_rgb(right))
        assert np.array_equal(out, cls_ref)
        res = pipe.results()
        assert res["ball"] == bl.ball and res["ball"].found
        assert len(res["lines"]) == len(bl.lines) >= 1
        assert np.array_equal(res["lines"].start_uv, bl.lines.start_uv)
        assert np.array_equal(res["lines"].end_uv, bl.lines.end_uv)
        m = res["matches"]
        assert len(m) == len(matches) > 0
        for col, ref in zip(range(7), (matches.row, matches.x_left, matches.x_right, matches.disparity,
                                       matches.cfrom, matches.cto, matches.kind), strict=True):
            assert np.array_equal(m[:, col], ref)
        assert np.all(m[m[:, 6] == 0, 3] == 5)  # every full match finds the 5 px shift


def test_colour_on_motorcycle_and_partial_matches(motorcycle_rgb):
    l, r = motorcycle_rgb
    L, R = np.ascontiguousarray(l[150:230, 200:341]), np.ascontiguousarray(r[150:230, 200:341])
    cfg = ColourConfig(majority_n=5)
    rc = cfg.robocup_config()
    cl, cr = classify(L, rc), classify(R, rc)
    assert len(np.unique(cl)) >= 3
    pipe = ColourPipeline(141, 80, cfg)
    assert np.array_equal(pipe.run(pack_rgb(L), pack_rgb(R)), cl)
    ref = match_transitions(cl, cr, rc.stereo)
    m = pipe.results()["matches"]
    assert np.array_equal(m[:, 1], ref.x_left) and np.array_equal(m[:, 6], ref.kind)


def test_cam_partial_match_infers_transition():
    cam = CamTransitionStereo(12, cam_size=8, max_disparity=151)
    # left sees ball(4) -> grass(5) -> line(1); right sees ball -> line directly
    left = np.array([4, 4, 4, 5, 5, 1, 1, 1, 1, 1, 1, 1])
    right = np.array([4, 4, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1])
    cam.push_rows(left, right)
    res = cam.result_array()
    assert res[:, 6].tolist() == [1, 2]  # partial-from, partial-to
    assert res[:, 1].tolist() == [3, 5] and res[:, 2].tolist() == [2, 2]
    ref = match_transitions(left[None].astype(np.uint8), right[None].astype(np.uint8))
    assert ref.kind.tolist() == [1, 2]


def test_mldp_colour_bad_configs():
    with pytest.raises(ConfigError, match="D >= width"):
        MLDPBlock(20, 4, MLDPBlockConfig(max_disparity=20))
    with pytest.raises(ConfigError, match="sigma"):
        MLDPBlockConfig(sigma=0)
    with pytest.raises(ConfigError, match="majority_n"):
        ColourConfig(majority_n=4)
    with pytest.raises(ConfigError, match="larger than the image"):
        ClassBlock(4, 40, ColourConfig(majority_n=5))
