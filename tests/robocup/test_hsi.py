import colorsys

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.hsi import hue_table_error, kender_hue, kender_hue_numpy, rgb_to_hsi_exact


def ref_hue(r, g, b, variant):
    """Plain-Python transcription of the two integer tables."""
    mx, mn = max(r, g, b), min(r, g, b)
    mid = r + g + b - mx - mn
    if variant == "hexcone":
        if mx == mn:
            return 0
        hp = (42 * (mid - mn)) // (mx - mn)
        if r == mx:
            h = hp if g > b else 252 - hp
        elif g == mx:
            h = 84 - hp if r > b else 84 + hp
        else:
            h = 168 + hp if r > g else 168 - hp
    else:
        if mx == 0:
            return 0
        hp = (42 * (mid - mn)) // mx
        if r == mx:
            h = hp if g > b else 252 - hp
        elif g == mx:
            h = 84 + hp if r > b else 84 - hp
        else:
            h = 168 + hp if r > g else 168 - hp
    return h % 252


@pytest.mark.parametrize("variant", ["hexcone", "kender-paper"])
def test_kernel_equals_python_reference(variant):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (60, 70, 3), dtype=np.uint8)
    img[0, :8] = [[0, 0, 0], [255, 255, 255], [10, 10, 3], [10, 3, 10], [3, 10, 10], [9, 9, 9], [255, 0, 0], [0, 0, 1]]
    hue, inten = kender_hue(img, variant)
    ref = np.array([[ref_hue(*map(int, p), variant) for p in row] for row in img])
    assert np.array_equal(hue, ref)
    assert np.array_equal(inten, img.astype(int).sum(axis=2) // 3)


@pytest.mark.parametrize("variant", ["hexcone", "kender-paper"])
def test_kernel_equals_numpy_over_a_fifth_of_all_colours(variant):
    # every 5th of the 2^24 colours (all of them in `stereoslam bench robocup`) plus all 2^12 grey-ish corners
    code = np.concatenate([np.arange(0, 1 << 24, 5, dtype=np.int32),
                           np.array([(r << 16) | (g << 8) | b for r in (0, 1, 127, 128, 254, 255)
                                     for g in range(0, 256, 17) for b in (0, 1, 254, 255)], np.int32)])
    code = code[: code.size // 16 * 16]
    rgb = np.stack([(code >> 16) & 255, (code >> 8) & 255, code & 255], axis=-1).astype(np.uint8).reshape(16, -1, 3)
    hue, _ = kender_hue(rgb, variant)
    ref = kender_hue_numpy(rgb[..., 0], rgb[..., 1], rgb[..., 2], variant)
    assert np.array_equal(hue, ref)
    assert hue.max() == 251


def test_hexcone_table_matches_colorsys_within_one_unit():
    rng = np.random.default_rng(1)
    px = rng.integers(0, 256, (5000, 3))
    hue = kender_hue_numpy(px[:, 0], px[:, 1], px[:, 2], "hexcone").astype(float)
    for (r, g, b), h in zip(px, hue, strict=True):
        if r == g == b:
            continue
        ref = colorsys.rgb_to_hsv(r / 255, g / 255, b / 255)[0] * 252
        d = abs(h - ref) % 252
        assert min(d, 252 - d) < 1.0 + 1e-9


def test_primary_hues():
    px = np.array([[[255, 0, 0], [255, 255, 0], [0, 255, 0], [0, 255, 255], [0, 0, 255], [255, 0, 255]]], np.uint8)
    assert kender_hue(px)[0].tolist() == [[0, 42, 84, 126, 168, 210]]
    # the printed table: yellow-green half-sector of G = MAX is mirrored (84 + H' instead of 84 - H')
    paper = kender_hue(np.array([[[200, 255, 0]]], np.uint8), "kender-paper")[0][0, 0]
    assert paper == 84 + (42 * 200) // 255
    h, s, i = rgb_to_hsi_exact(px[0])
    assert np.allclose(h, [0, 60, 120, 180, 240, 300])
    assert np.allclose(s, 1.0) and np.allclose(i[0], 1 / 3)
    hg, _, _ = rgb_to_hsi_exact(np.array([7, 7, 7], np.uint8))
    assert np.isnan(hg)


def test_table_error_over_many_colours():
    hex_err = hue_table_error("hexcone", "hexcone", stride=3)
    assert hex_err["n"] > 5_500_000
    assert 0.99 < hex_err["max_units"] < 1.0  # at most one unit (1.43 deg) from the exact hexcone hue
    paper = hue_table_error("kender-paper", "hexcone", stride=7)
    assert paper["max_deg"] == pytest.approx(120.0)  # the mirrored G-sector
    assert paper["mean_deg"] > 10 * hex_err["mean_deg"]


def test_bad_inputs():
    with pytest.raises(InputError, match="grey image"):
        kender_hue(np.zeros((4, 4), np.uint8))
    with pytest.raises(InputError, match="uint8"):
        kender_hue(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(InputError, match="unknown hue variant"):
        kender_hue(np.zeros((4, 4, 3), np.uint8), "kender")
    with pytest.raises(InputError, match="reference"):
        hue_table_error("hexcone", "lab")
    with pytest.raises(InputError):
        rgb_to_hsi_exact(np.zeros((3, 4)))
    assert K.HUE_FULL == 252
