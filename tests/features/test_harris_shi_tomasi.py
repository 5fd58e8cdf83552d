"""Harris (as in ChipVision2) and Shi-Tomasi (as in "Stereo Calculation of Significant Points Using a
FPGA"): response maps vs numpy and OpenCV references, selection identical to
cv2.goodFeaturesToTrack, known corners on synthetic scenes."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from stereoslam.errors import ConfigError, InputError
from stereoslam.features import (
    HarrisConfig,
    ShiTomasiConfig,
    detect_harris,
    detect_shi_tomasi,
    harris_response,
    min_eigenvalue_map,
)
from stereoslam.imgproc.gaussian import gaussian_kernel1d

from ._scenes import blobs_scene, rectilinear_scene


def _ref_tensor(img, center, scale, win):
    """Plain numpy structure tensor: integer 3x3 derivatives (REFLECT_101), float64 products,
    separable window (REFLECT_101)."""
    f = np.pad(img.astype(np.float64), 1, mode="reflect")
    c = float(center)
    gx = (f[:-2, 2:] - f[:-2, :-2]) + c * (f[1:-1, 2:] - f[1:-1, :-2]) + (f[2:, 2:] - f[2:, :-2])
    gy = (f[2:, :-2] - f[:-2, :-2]) + c * (f[2:, 1:-1] - f[:-2, 1:-1]) + (f[2:, 2:] - f[:-2, 2:])
    gx, gy = gx * scale, gy * scale
    w = np.asarray(win, np.float64)

    def smooth(p):
        p = ndimage.correlate1d(p, w, axis=1, mode="mirror")
        return ndimage.correlate1d(p, w, axis=0, mode="mirror")

    return smooth(gx * gx), smooth(gy * gy), smooth(gx * gy)


def _rel(a, b):
    return float(np.abs(a.astype(np.float64) - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def texture():
    return blobs_scene(5)


def test_paper_harris_response_equals_reference(texture):
    cfg = HarrisConfig()  # Prewitt masks, Gaussian sigma 1 (7 taps), raw integer gradients
    R = harris_response(texture, cfg)
    A, B, C = _ref_tensor(texture, 1, 1.0, gaussian_kernel1d(1.0))
    ref = A * B - C * C - 0.04 * (A + B) ** 2
    assert R.dtype == np.float32 and R.shape == texture.shape
    assert _rel(R, ref) < 1e-5


def test_harris_equals_cv2_corner_harris_with_the_same_masks(texture):
    for block in (3, 5):
        cfg = HarrisConfig(derivative="sobel", window="box", window_size=block, normalize=True, k=0.05)
        R = harris_response(texture, cfg)
        ref = cv2.cornerHarris(texture, block, 3, 0.05)
        assert _rel(R, ref) < 1e-4


def test_min_eigenvalue_equals_cv2_and_reference(texture):
    eig = min_eigenvalue_map(texture)
    ref = cv2.cornerMinEigenVal(texture, 3, 3)
    assert _rel(eig, ref) < 1e-4
    cfg = ShiTomasiConfig(derivative="prewitt", window="gaussian", window_size=5, sigma=1.2, normalize=False)
    A, B, C = _ref_tensor(texture, 1, 1.0, gaussian_kernel1d(1.2, 5))
    lam = (A + B) / 2 - np.sqrt(((A - B) / 2) ** 2 + C * C)
    assert _rel(min_eigenvalue_map(texture, cfg), lam) < 1e-5


@pytest.mark.parametrize(
    ("max_corners", "quality", "min_dist"), [(500, 0.01, 10.0), (0, 0.05, 3.0), (50, 0.001, 0.0)]
)
def test_shi_tomasi_selection_equals_good_features_to_track(motorcycle, max_corners, quality, min_dist):
    img = motorcycle[0]
    f = detect_shi_tomasi(img, ShiTomasiConfig(quality_level=quality, min_distance=min_dist), max_corners=max_corners)
    ref = cv2.goodFeaturesToTrack(img, max_corners, quality, min_dist).reshape(-1, 2)
    assert len(f) == len(ref) > 40
    np.testing.assert_array_equal(f.uv, ref)
    assert np.all(np.diff(f.score) <= 0)


def test_shi_tomasi_absolute_lambda_threshold(texture):
    eig = min_eigenvalue_map(texture)
    lam = float(np.percentile(eig, 99))
    f = detect_shi_tomasi(texture, ShiTomasiConfig(threshold=lam, min_distance=0))
    assert len(f) > 0 and np.all(f.score > lam)
    u, v = f.uv[:, 0].astype(int), f.uv[:, 1].astype(int)
    np.testing.assert_array_equal(f.score, eig[v, u])


def test_harris_finds_the_corners_of_rectangles():
    img, truth = rectilinear_scene(3)
    f = detect_harris(img, HarrisConfig(quality_level=0.002))
    d, _ = cKDTree(f.uv).query(truth)
    assert d.max() <= 1.5
    # 3x3 non-maximum filter: no two detections are 8-neighbours
    dd, _ = cKDTree(f.uv).query(f.uv, k=2)
    assert dd[:, 1].min() >= 2.0
    sub = detect_harris(img, HarrisConfig(quality_level=0.002, subpixel=True))
    # the Harris maximum of an ideal corner sits ~1 px inside it; refinement finds that maximum
    assert cKDTree(sub.uv).query(truth)[0].max() <= 1.5
    assert not np.array_equal(sub.uv, f.uv)


def test_harris_threshold_and_nms_match_numpy_reference(texture):
    cfg = HarrisConfig(threshold=1e9)
    R = harris_response(texture, cfg).astype(np.float64)
    f = detect_harris(texture, cfg)
    border = 1 + 3
    mx = ndimage.maximum_filter(R, size=3, mode="nearest")
    cand = (R > 1e9) & (R == mx)
    cand[:border] = cand[-border:] = False
    cand[:, :border] = cand[:, -border:] = False
    vs, us = np.nonzero(cand)
    got = {tuple(p) for p in f.uv.astype(int).tolist()}
    assert got == set(zip(us.tolist(), vs.tolist(), strict=True))  # continuous data: no ties


def test_harris_max_corners_and_min_distance(texture):
    f = detect_harris(texture, HarrisConfig(min_distance=8.0), max_corners=10)
    assert len(f) == 10
    d = cKDTree(f.uv).query(f.uv, k=2)[0][:, 1]
    assert d.min() >= 8.0


def test_flat_image_gives_no_corners():
    flat = np.full((30, 30), 90, np.uint8)
    assert len(detect_harris(flat)) == 0
    assert len(detect_shi_tomasi(flat)) == 0


@pytest.mark.parametrize(
    "make",
    [
        lambda: HarrisConfig(k=0.3),
        lambda: HarrisConfig(sigma=0),
        lambda: HarrisConfig(window="disc"),
        lambda: HarrisConfig(derivative="scharr"),
        lambda: HarrisConfig(window_size=4),
        lambda: HarrisConfig(quality_level=1.5),
        lambda: ShiTomasiConfig(min_distance=-1),
        lambda: ShiTomasiConfig(max_corners=-3),
        lambda: ShiTomasiConfig(border=0),
    ],
)
def test_bad_configs(make):
    with pytest.raises(ConfigError):
        make()


def test_bad_images():
    for fn in (detect_harris, detect_shi_tomasi, harris_response, min_eigenvalue_map):
        with pytest.raises(InputError, match="shape"):  # colour is (H, W, 3) RGB; four channels are refused
            fn(np.zeros((20, 20, 4), np.uint8))
        with pytest.raises(InputError, match="empty"):
            fn(np.zeros((0, 20), np.uint8))
        with pytest.raises(InputError, match="uint8"):
            fn(np.zeros((20, 20), np.float64))
    with pytest.raises(InputError, match="max_corners"):
        detect_harris(np.zeros((20, 20), np.uint8), max_corners=-1)
    with pytest.raises(InputError, match="max_corners"):
        detect_shi_tomasi(np.zeros((20, 20), np.uint8), max_corners=-2)
