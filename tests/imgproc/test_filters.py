"""imgproc: integer Prewitt/Sobel, Gaussian, LoG against plain numpy/scipy/OpenCV references."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage

from stereoslam.errors import InputError
from stereoslam.imgproc import (
    gaussian_blur,
    gaussian_kernel1d,
    gaussian_kernel2d,
    gradient_magnitude,
    laplacian_of_gaussian,
    log_edges,
    log_kernel,
    prewitt,
    prewitt_edges,
    sobel,
    sobel_edges,
)
from stereoslam.imgproc.gradients import PREWITT_X, PREWITT_Y, SOBEL_X, SOBEL_Y


def _ref_gradient(img, kx, ky, border):
    """Plain numpy 3x3 correlation in int32."""
    pad = np.pad(img.astype(np.int32), 1, mode="reflect")  # numpy 'reflect' == REFLECT_101
    h, w = img.shape
    gx = np.zeros((h, w), np.int32)
    gy = np.zeros((h, w), np.int32)
    for i in range(3):
        for j in range(3):
            win = pad[i : i + h, j : j + w]
            gx += int(kx[i, j]) * win
            gy += int(ky[i, j]) * win
    if border == "zero":
        for g in (gx, gy):
            g[0, :] = g[-1, :] = 0
            g[:, 0] = g[:, -1] = 0
    return gx, gy


@pytest.fixture(scope="module")
def rand_img():
    return np.random.default_rng(3).integers(0, 256, (37, 53), dtype=np.uint8)


@pytest.mark.parametrize("border", ["zero", "reflect101"])
def test_prewitt_equals_integer_reference(rand_img, border):
    gx, gy = prewitt(rand_img, border=border)
    rx, ry = _ref_gradient(rand_img, PREWITT_X, PREWITT_Y, border)
    assert gx.dtype == np.int16 and gy.dtype == np.int16
    np.testing.assert_array_equal(gx, rx)
    np.testing.assert_array_equal(gy, ry)


@pytest.mark.parametrize("border", ["zero", "reflect101"])
def test_sobel_equals_integer_reference(rand_img, border):
    gx, gy = sobel(rand_img, border=border)
    rx, ry = _ref_gradient(rand_img, SOBEL_X, SOBEL_Y, border)
    np.testing.assert_array_equal(gx, rx)
    np.testing.assert_array_equal(gy, ry)


def test_sobel_equals_opencv(rand_img):
    gx, gy = sobel(rand_img)
    np.testing.assert_array_equal(gx, cv2.Sobel(rand_img, cv2.CV_16S, 1, 0, ksize=3))
    np.testing.assert_array_equal(gy, cv2.Sobel(rand_img, cv2.CV_16S, 0, 1, ksize=3))


def test_prewitt_extreme_values_fit_int16():
    img = np.zeros((5, 6), np.uint8)
    img[:, 3:] = 255
    gx, gy = prewitt(img)
    assert gx[2, 2] == 765 and gx[2, 3] == 765 and gx[2, 1] == 0
    assert np.all(gy == 0)
    gx, _ = sobel(img)
    assert gx[2, 2] == 1020


def test_gradient_magnitude_l1_l2():
    gx = np.array([[3, -4]], np.int16)
    gy = np.array([[4, 3]], np.int16)
    np.testing.assert_allclose(gradient_magnitude(gx, gy), [[5.0, 5.0]])
    np.testing.assert_array_equal(gradient_magnitude(gx, gy, "l1"), [[7, 7]])
    with pytest.raises(InputError, match="norm"):
        gradient_magnitude(gx, gy, "l3")
    with pytest.raises(InputError, match="same shape"):
        gradient_magnitude(gx, gy[:, :1])


def test_edge_maps_on_a_step():
    img = np.zeros((9, 12), np.uint8)
    img[:, 6:] = 50  # Prewitt gives 150 on columns 5 and 6, Sobel 200
    e = prewitt_edges(img, threshold=140)
    assert np.array_equal(np.flatnonzero(e[4]), [5, 6])
    assert not e[0].any()  # zero frame
    e = sobel_edges(img, threshold=199)
    assert np.array_equal(np.flatnonzero(e[4]), [5, 6])
    assert not sobel_edges(img, threshold=200).any()
    with pytest.raises(InputError, match="threshold"):
        prewitt_edges(img, threshold=-1)


def test_gaussian_kernel_matches_opencv():
    k = gaussian_kernel1d(1.3, 9)
    np.testing.assert_allclose(k, cv2.getGaussianKernel(9, 1.3).ravel(), rtol=1e-12)
    assert len(gaussian_kernel1d(1.0)) == 7
    k2 = gaussian_kernel2d(0.8, 5)
    assert k2.shape == (5, 5) and abs(k2.sum() - 1) < 1e-12 and np.allclose(k2, k2.T)


@pytest.mark.parametrize(("sigma", "size"), [(1.3, 9), (0.7, 3), (2.0, None)])
def test_gaussian_blur_matches_opencv(rand_img, sigma, size):
    out = gaussian_blur(rand_img, sigma, size)
    s = size if size is not None else 2 * int(np.ceil(3 * sigma)) + 1
    ref = cv2.GaussianBlur(rand_img.astype(np.float32), (s, s), sigma, borderType=cv2.BORDER_REFLECT_101)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, ref, atol=1e-3)


def test_log_kernel_properties():
    k = log_kernel(0.7, 3)
    assert k.shape == (3, 3)
    assert abs(k.sum()) < 1e-12
    assert k[1, 1] < 0 and np.allclose(k, k.T) and np.allclose(k, k[::-1, ::-1])
    # the mean-free sampled formula, computed independently
    y, x = np.mgrid[-1:2, -1:2]
    r2 = (x * x + y * y) / (2 * 0.49)
    raw = -(1 / (np.pi * 0.7**4)) * (1 - r2) * np.exp(-r2)
    np.testing.assert_allclose(k, raw - raw.mean(), rtol=1e-12)


def test_log_response_equals_scipy_reference(rand_img):
    out = laplacian_of_gaussian(rand_img)
    ref = ndimage.correlate(rand_img.astype(np.float64), log_kernel(0.7, 3), mode="mirror")
    np.testing.assert_allclose(out, ref, rtol=1e-5, atol=1e-3)
    flat = np.full((10, 10), 77, np.uint8)
    assert np.abs(laplacian_of_gaussian(flat)).max() < 1e-4


def test_log_edges_mark_the_step():
    img = np.zeros((11, 16), np.uint8)
    img[:, 8:] = 200
    e = log_edges(img, threshold=10)
    cols = set(np.flatnonzero(e[5]).tolist())
    assert cols and cols <= {7}  # the crossing lies between columns 7 and 8
    assert not log_edges(np.full((8, 8), 9, np.uint8)).any()


@pytest.mark.parametrize(
    "call",
    [
        lambda: prewitt(np.zeros((0, 5), np.uint8)),
        lambda: prewitt(np.zeros((5, 5, 3), np.uint8)),
        lambda: sobel(np.zeros((5, 5), np.float32)),
        lambda: prewitt(np.zeros((5, 5), np.uint8), border="wrap"),
        lambda: gaussian_blur(np.zeros((5, 5), np.uint8), 0.0),
        lambda: gaussian_blur(np.zeros((5, 5), np.uint8), 1.0, 4),
        lambda: gaussian_blur(np.zeros((0, 5), np.uint8), 1.0),
        lambda: log_kernel(0.7, 2),
        lambda: log_edges(np.zeros((5, 5), np.uint8), threshold=float("nan")),
        lambda: laplacian_of_gaussian(np.zeros((5, 5, 3), np.uint8)),
    ],
)
def test_bad_input_raises_input_error(call):
    with pytest.raises(InputError):
        call()


def test_colour_allowed_when_asked(rand_img):
    rgb = np.dstack([rand_img] * 3)
    gx, _ = prewitt(rgb, allow_color=True)
    np.testing.assert_array_equal(gx, prewitt(rand_img)[0])
