"""Census transform and Hamming distance against plain-Python references."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.features._census_kernels import popcount64
from stereoslam.features.census import census_bits, census_transform, hamming_distance


def census_reference(img: np.ndarray, w: int, h: int, greater: bool = False) -> np.ndarray:
    H, W = img.shape
    out = np.zeros((H, W), np.uint64)
    for y in range(H):
        for x in range(W):
            code = 0
            for dy in range(-(h // 2), h // 2 + 1):
                for dx in range(-(w // 2), w // 2 + 1):
                    if dx == 0 and dy == 0:
                        continue
                    yy = min(max(y + dy, 0), H - 1)
                    xx = min(max(x + dx, 0), W - 1)
                    n, c = int(img[yy, xx]), int(img[y, x])
                    code = (code << 1) | int(n > c if greater else n < c)
            out[y, x] = code
    return out


@pytest.mark.parametrize("window", [(9, 7), (7, 7), (5, 5), (3, 3), (5, 3), (7, 9)])
def test_census_equals_reference(window):
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (13, 17), dtype=np.uint8)
    img[3:6, 4:9] = 77  # ties: equal neighbours give 0 bits
    got = census_transform(img, window)
    assert got.dtype == np.uint64 and got.shape == img.shape
    np.testing.assert_array_equal(got, census_reference(img, *window))


def test_census_greater_comparison_of_the_significant_points_paper():
    rng = np.random.default_rng(5)
    img = rng.integers(0, 4, (9, 11), dtype=np.uint8)  # many ties
    got = census_transform(img, (5, 3), comparison="greater")
    np.testing.assert_array_equal(got, census_reference(img, 5, 3, greater=True))
    less = census_transform(img, (5, 3))
    assert not np.array_equal(got, less)
    with pytest.raises(InputError, match="comparison"):
        census_transform(img, (5, 3), comparison="lt")


def test_census_bit_order_documented_example():
    img = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]], np.uint8)
    # top-left neighbour is the most significant of the 8 bits, bottom-right is bit 0
    assert int(census_transform(img, (3, 3))[1, 1]) == 0b11110000
    assert census_bits((9, 7)) == 62
    code = int(census_transform(np.arange(63, dtype=np.uint8).reshape(7, 9), (9, 7))[3, 4])
    # centre value 31: the 31 darker neighbours are the first 31 in raster order
    assert code == ((1 << 31) - 1) << 31


def test_census_uses_full_uint64_for_5x13():
    img = np.zeros((13, 5), np.uint8)
    img[6, 2] = 255
    assert int(census_transform(img, (5, 13))[6, 2]) == 2**64 - 1


def test_census_gain_offset_invariance():
    rng = np.random.default_rng(2)
    img = rng.integers(0, 120, (20, 30), dtype=np.uint8)
    brighter = (img.astype(np.int32) * 2 + 7).astype(np.uint8)
    np.testing.assert_array_equal(census_transform(img), census_transform(brighter))


def test_census_rgb_input_is_converted():
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, (10, 12, 3), dtype=np.uint8)
    import cv2

    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    np.testing.assert_array_equal(census_transform(rgb, (5, 5)), census_transform(grey, (5, 5)))


def test_hamming_equals_python_popcount():
    rng = np.random.default_rng(4)
    a = rng.integers(0, 2**64, size=(40, 25), dtype=np.uint64, endpoint=False)
    b = rng.integers(0, 2**64, size=(40, 25), dtype=np.uint64, endpoint=False)
    got = hamming_distance(a, b)
    ref = np.vectorize(lambda x, y: bin(int(x) ^ int(y)).count("1"))(a, b)
    assert got.dtype == np.uint8 and got.shape == a.shape
    np.testing.assert_array_equal(got, ref)
    assert int(hamming_distance(np.uint64(2**64 - 1), np.uint64(0))) == 64
    assert popcount64(np.uint64(0xF0F0)) == 8


@pytest.mark.parametrize(
    "window, match",
    [((8, 7), "odd"), ((9, 9), "64 fit"), ((1, 1), "no neighbours"), ((0, 3), "odd"), (5, "pair")],
)
def test_census_bad_window(window, match):
    with pytest.raises(InputError, match=match):
        census_transform(np.zeros((10, 10), np.uint8), window)


def test_census_bad_image():
    with pytest.raises(InputError, match="uint8"):
        census_transform(np.zeros((10, 10), np.float32))
    with pytest.raises(InputError, match="empty"):
        census_transform(np.zeros((0, 10), np.uint8))


def test_hamming_bad_input():
    with pytest.raises(InputError, match="uint64"):
        hamming_distance(np.zeros(3, np.int64), np.zeros(3, np.uint64))
    with pytest.raises(InputError, match="broadcast"):
        hamming_distance(np.zeros(3, np.uint64), np.zeros(4, np.uint64))


@pytest.mark.parametrize("width", [1, 6, 127, 128, 129, 300])
@pytest.mark.parametrize("window", [(7, 7), (9, 7), (3, 5), (1, 3)])
def test_census_rows_kernel_equals_census_transform(width, window):
    """The one-thread row-range kernel (SGM's sweeps run it on the rows they reach first; rows
    padded to whole vector blocks where the width is no multiple of 128) writes exactly the
    codes of census_transform into its rows and leaves the others alone."""
    from stereoslam.features._census_kernels import census_rows_kernel

    rng = np.random.default_rng(width * 10 + window[0])
    img = rng.integers(0, 5, (9, width), dtype=np.uint8)  # few levels: many equal neighbours
    for greater in (False, True):
        want = census_transform(img, window, comparison="greater" if greater else "less")
        got = np.full(img.shape, 7, np.uint64)
        census_rows_kernel(img, 2, 6, window[0], window[1], greater, got)
        np.testing.assert_array_equal(got[2:6], want[2:6])
        assert (got[:2] == 7).all() and (got[6:] == 7).all()
        census_rows_kernel(img, 0, 9, window[0], window[1], greater, got)
        np.testing.assert_array_equal(got, want)
