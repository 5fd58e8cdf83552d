"""The left border band ``x < D``, where part of the searched disparities would match outside
the right image.

Every dense method searches there only the disparities whose match lies inside the right image
(or, for SGM's default ``border="extrapolate"``, lets its paths carry the surface through the
band): on a textured plane that reaches the left edge, the pixels of the band that have a match
are as good as the rest of the image.
"""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.stereo import compute_disparity
from stereoslam.stereo.synthetic import textured_plane_pair

D = 64
D0 = 20


@pytest.fixture(scope="module")
def plane():
    # texture up to the left edge of both images; left pixels x < 20 show texture the right
    # camera does not see (``occluded``), pixels 20 <= x < 64 match at d = 20 < D
    return textured_plane_pair((60, 200), d0=float(D0), seed=4)


def _bad1(d, gt, mask):
    return 100.0 * float(np.mean(~(np.abs(d - gt) <= 1.0)[mask]))


@pytest.mark.parametrize("method", ["sad", "census", "sgm", "mldp", "bt", "shirai"])
def test_band_with_a_match_is_matched(plane, method):
    d = compute_disparity(plane.left, plane.right, method, 0, D)
    x = np.arange(d.shape[1])[None, :]
    band = (x < D) & ~plane.occluded
    assert band.sum() == 60 * (D - D0)
    assert _bad1(d, plane.disparity, band) <= 2.0
    # ... and as good as the rest of the image
    rest = (x >= D) & ~plane.occluded
    assert _bad1(d, plane.disparity, rest) <= 2.0


@pytest.mark.parametrize("method", ["sad", "census", "sgm"])
def test_band_with_a_match_on_a_slanted_plane(method):
    p = textured_plane_pair((60, 200), d0=12.0, gx=0.1, seed=7)
    d = compute_disparity(p.left, p.right, method, 0, D)
    x = np.arange(d.shape[1])[None, :]
    assert _bad1(d, p.disparity, (x < D) & ~p.occluded) <= 2.0


def test_sgm_paths_carry_the_surface_through_the_band(plane):
    """Pixels whose match lies outside the right image (x < 20 here): with
    ``border="extrapolate"`` (the default) the paths bring the plane's disparity into about half
    of them and the checks keep mostly those; ``"restrict"`` can only pick d <= x there, which
    the checks reject."""
    occ = plane.occluded
    ext = compute_disparity(plane.left, plane.right, "sgm", 0, D)
    valid = occ & np.isfinite(ext)
    assert valid.sum() >= 0.4 * occ.sum()
    assert _bad1(ext, plane.disparity, valid) <= 10.0  # 8.2 % (speckles of <= 50 px survive)
    res = compute_disparity(plane.left, plane.right, "sgm", 0, D, border="restrict")
    assert np.count_nonzero(occ & np.isfinite(res)) <= 0.05 * occ.sum()
    # the band that has a match is as good in both modes
    x = np.arange(ext.shape[1])[None, :]
    band = (x < D) & ~occ
    assert _bad1(ext, plane.disparity, band) <= 2.0 and _bad1(res, plane.disparity, band) <= 2.0


def test_sgm_border_columns_without_any_match_stay_nan(plane):
    """Columns x < min_disparity have no possible match at all: NaN in both modes."""
    for border in ("extrapolate", "restrict"):
        d = compute_disparity(plane.left, plane.right, "sgm", 5, D, border=border)
        assert np.isnan(d[:, :5]).all()
        assert np.nanmin(d) >= 5


def test_sgm_border_config_is_checked():
    from stereoslam.errors import ConfigError

    with pytest.raises(ConfigError, match="border"):
        compute_disparity(np.zeros((8, 40), np.uint8), np.zeros((8, 40), np.uint8), "sgm", 0, 16, border="x")
    with pytest.raises(ConfigError, match="border_cost"):
        compute_disparity(np.zeros((8, 40), np.uint8), np.zeros((8, 40), np.uint8), "sgm", 0, 16, border_cost=300)
