"""Disparity PNGs with a colour bar: the map's pixels untouched, the bar's ends in the map's end
colours, the invalid mark black, the ticks round values inside the limits."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.io.colormap import _ticks, add_colorbar, colorize_disparity, write_disparity_png
from stereoslam.io.images import read_image


def _disparity(h=60, w=90):
    d = np.tile(np.linspace(2.0, 30.0, w, dtype=np.float32), (h, 1))
    d[10:20, 30:50] = np.nan  # an invalid patch
    return d


def _runs(mask_row: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of the runs of True in a row, end exclusive."""
    e = np.diff(np.concatenate([[0], mask_row.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(e == 1), np.flatnonzero(e == -1), strict=True))


@pytest.mark.parametrize("cmap", ["turbo", "viridis"])
def test_png_has_bar_with_map_end_colours_and_unchanged_image(tmp_path, cmap):
    from matplotlib import colormaps

    d = _disparity()
    p = write_disparity_png(tmp_path / "d.png", d, vmin=0, vmax=32, cmap=cmap)
    png = read_image(p)
    h, w = d.shape
    assert png.shape[0] > h and png.shape[1] >= w
    np.testing.assert_array_equal(png[:h, :w], colorize_disparity(d, 0, 32, cmap))  # the map as it was
    assert (png[:h, w:] == 255).all()  # white beside a narrow map
    lo, hi = ((np.asarray(colormaps[cmap]([0.0, 1.0])[:, :3]) * 255).round().astype(np.uint8))
    below = png[h:]
    rows = [r for r in range(below.shape[0]) if (below[r] == lo).all(1).any() and (below[r] == hi).all(1).any()]
    assert len(rows) >= 10  # a bar several pixels high
    row = below[rows[len(rows) // 2]]
    first_lo = int(np.flatnonzero((row == lo).all(1))[0])
    last_hi = int(np.flatnonzero((row == hi).all(1))[-1])
    bar = row[first_lo:last_hi + 1]
    assert last_hi - first_lo > 150 and not (bar == 255).all(1).any()  # one unbroken ramp
    assert len(np.unique(bar, axis=0)) > 60
    # the colours along the ramp are the map's colours of vmin .. vmax, in order
    np.testing.assert_array_equal(bar, colorize_disparity(np.linspace(0, 32, bar.shape[0])[None], 0, 32, cmap)[0])
    # the invalid mark: a black square right of the bar, as black as the invalid pixels of the map
    black = _runs((row == 0).all(1))
    assert any(a > last_hi and b - a >= 10 for a, b in black)
    assert (png[10:20, 30:50] == 0).all()
    # lettering (ticks, "disparity [px]", "invalid"): dark anti-aliased pixels under and beside the bar
    text = below[rows[-1] + 1:]
    assert (text.max(axis=2) < 120).sum() > 200


def test_bare_map_and_percentile_limits(tmp_path):
    d = _disparity()
    bare = read_image(write_disparity_png(tmp_path / "bare.png", d, colorbar=False))
    np.testing.assert_array_equal(bare, colorize_disparity(d))
    # default limits: the 1st/99th percentiles, the same for the map and its bar
    with_bar = read_image(write_disparity_png(tmp_path / "bar.png", d))
    np.testing.assert_array_equal(with_bar[:60, :90], bare)


def test_ticks_are_round_values_inside_the_limits():
    np.testing.assert_array_equal(_ticks(0, 64), [0, 10, 20, 30, 40, 50, 60])
    np.testing.assert_array_equal(_ticks(0, 16), [0, 2, 4, 6, 8, 10, 12, 14, 16])
    np.testing.assert_array_equal(_ticks(0, 255), [0, 50, 100, 150, 200, 250])
    np.testing.assert_array_equal(_ticks(2.5, 7.3), [3, 4, 5, 6, 7])


def test_large_images_get_larger_lettering():
    small = add_colorbar(colorize_disparity(_disparity(40, 300), 0, 32), 0, 32)
    big = add_colorbar(colorize_disparity(_disparity(40, 1300), 0, 32), 0, 32)
    assert big.shape[0] - 40 == 2 * (small.shape[0] - 40)


def test_bad_input():
    with pytest.raises(InputError, match=r"\(H, W, 3\) uint8"):
        add_colorbar(np.zeros((4, 4), np.uint8), 0, 1)
    with pytest.raises(InputError, match="vmax > vmin"):
        add_colorbar(np.zeros((4, 4, 3), np.uint8), 3, 3)
    with pytest.raises(InputError, match=r"\(H, W\)"):
        colorize_disparity(np.zeros((2, 2, 2)))
