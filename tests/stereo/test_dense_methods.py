"""compute_disparity: every method on synthetic planes, borders, ranges, roi and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import ConfigError, InputError
from stereoslam.stereo import METHODS, compute_disparity
from stereoslam.stereo.metrics import evaluate_disparity
from stereoslam.stereo.synthetic import occluder_pair, textured_plane_pair

# DP methods leave pixels unmatched where a slanted plane compresses the right view; the
# figure is taken after the background fill for them.
DP_METHODS = ("mldp", "bt")


def _interior(shape, left=40):
    m = np.zeros(shape, bool)
    m[8:-8, left:-8] = True
    return m


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scene", [dict(d0=12.0), dict(d0=8.0, gx=0.04, gy=0.03)], ids=["fronto", "slanted"])
def test_methods_recover_planes(method, scene):
    p = textured_plane_pair((60, 100), seed=3, **scene)
    kw = {"fill": "background"} if method in DP_METHODS else {}
    d = compute_disparity(p.left, p.right, method, 0, 32, **kw)
    assert d.dtype == np.float32 and d.shape == p.left.shape
    e = evaluate_disparity(d, p.disparity, mask=_interior(d.shape)).all
    assert e["bad1.0"] <= 1.0, e


@pytest.mark.parametrize("method, kw", [("sad", {"lr_check": "second-pass"}), ("census", {"lr_check": "cost"}),
                                        ("sgm", {}), ("mldp", {}), ("bt", {"propagate": False})])
def test_occluded_band_is_marked(method, kw):
    p = occluder_pair(seed=2)
    d = compute_disparity(p.left, p.right, method, 0, 32, **kw)
    band = p.occluded.copy()
    band[:, :32] = False  # the left border band has no candidates at all
    visible = ~p.occluded
    visible[:, :32] = False
    assert band.sum() == 12 * 32
    assert np.isnan(d[band]).mean() >= 0.8
    assert np.isfinite(d[visible]).mean() >= 0.95
    ok = np.abs(d[visible] - p.disparity[visible]) <= 1
    assert ok.mean() >= 0.95


def test_lr_second_pass_equals_manual_mirror():
    from stereoslam.stereo import left_right_check

    p = occluder_pair(seed=4)
    dl = compute_disparity(p.left, p.right, "sad", 0, 32)
    dr = compute_disparity(p.right[:, ::-1], p.left[:, ::-1], "sad", 0, 32)[:, ::-1]
    got = compute_disparity(p.left, p.right, "sad", 0, 32, lr_check="second-pass", lr_max_diff=1)
    np.testing.assert_array_equal(got, left_right_check(dl, dr, 1))


@pytest.mark.parametrize("dmax", [16, 32, 49, 64, 128, 160])
def test_any_range_and_nan_columns(dmax):
    W = dmax + 41  # odd and even widths
    p = textured_plane_pair((20, W), d0=10.0, seed=1)
    for method in ("sad", "sgm", "mldp"):
        d = compute_disparity(p.left, p.right, method, 5, dmax)
        assert np.isnan(d[:, :5]).all()  # x < min_disparity: no match possible
        assert np.nanmax(d) < dmax and np.nanmin(d) >= 5
        assert np.nanmedian(d[:, 40:]) == pytest.approx(10, abs=0.5)


def test_negative_min_disparity():
    p = textured_plane_pair((30, 80), d0=2.0, seed=5)
    d = compute_disparity(p.left, p.right, "census", -6, 10)
    assert np.nanmedian(d[:, 20:-10]) == 2
    d = compute_disparity(p.left, p.right, "mldp", -6, 10)
    assert np.nanmedian(d[:, 20:-10]) == 2


def test_roi_matches_full_result_inside():
    p = textured_plane_pair((60, 100), d0=9.0, gx=0.02, seed=6)
    full = compute_disparity(p.left, p.right, "sad", 0, 32)
    roi = (50, 20, 30, 15)
    part = compute_disparity(p.left, p.right, "sad", 0, 32, roi=roi)
    x, y, w, h = roi
    np.testing.assert_array_equal(part[y:y + h, x:x + w], full[y:y + h, x:x + w])
    outside = np.ones(part.shape, bool)
    outside[y:y + h, x:x + w] = False
    assert np.isnan(part[outside]).all()


def test_colour_and_scaled_float_input():
    p = textured_plane_pair((30, 70), d0=7.0, seed=7)
    rgb_l, rgb_r = (np.repeat(im[..., None], 3, axis=2) for im in (p.left, p.right))
    a = compute_disparity(rgb_l, rgb_r, "sad", 0, 16)
    b = compute_disparity(p.left, p.right, "sad", 0, 16)
    np.testing.assert_array_equal(a, b)
    c = compute_disparity(p.left / 255.0, p.right / 255.0, "sad", 0, 16, scale=255)
    np.testing.assert_array_equal(c, b)


def test_params_override_config_and_unknown_param():
    from stereoslam.stereo import SADConfig

    p = textured_plane_pair((30, 70), d0=7.0, seed=8)
    a = compute_disparity(p.left, p.right, "sad", 0, 16, config=SADConfig(window=7))
    b = compute_disparity(p.left, p.right, "sad", 0, 16, window=7)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ConfigError, match="unknown SADConfig field"):
        compute_disparity(p.left, p.right, "sad", 0, 16, windw=7)
    with pytest.raises(ConfigError, match="odd"):
        compute_disparity(p.left, p.right, "sad", 0, 16, window=4)
    with pytest.raises(ConfigError, match="cost volume"):
        compute_disparity(p.left, p.right, "mldp", 0, 16, lr_check="cost")


GOOD = np.zeros((20, 40), np.uint8)


@pytest.mark.parametrize(
    "left, right, kw, match",
    [
        (GOOD, np.zeros((20, 41), np.uint8), {}, "same shape"),
        (GOOD.astype(np.float32), GOOD.astype(np.float32), {}, "uint8"),
        (GOOD, GOOD, {"min_disparity": 10, "max_disparity": 10}, "greater than min"),
        (GOOD, GOOD, {"max_disparity": 40}, "smaller than the image width"),
        (np.zeros((0, 0), np.uint8), np.zeros((0, 0), np.uint8), {}, "empty"),
        (np.full((20, 40), np.nan), GOOD.astype(np.float64), {"scale": 1.0}, "NaN"),
        (GOOD, GOOD, {"method": "graphcut"}, "known methods: sad, census, sgm, mldp, bt, shirai"),
        (GOOD, GOOD, {"roi": (30, 0, 20, 5)}, "roi"),
        (GOOD, GOOD, {"max_disparity": 8.5}, "integer"),
    ],
)
def test_bad_input_raises(left, right, kw, match):
    kw = {"max_disparity": 16, **kw}
    with pytest.raises(InputError, match=match):
        compute_disparity(left, right, **kw)


def test_registry_is_the_one_method_table():
    """METHODS, make_config and the kernels all come from MATCHERS; every kernel is private and
    every description cites its source by name, never by an internal number."""
    from stereoslam.stereo import MATCHERS, make_config

    assert METHODS == tuple(MATCHERS) == ("sad", "census", "sgm", "mldp", "bt", "shirai", "opencv-bm",
                                          "opencv-sgbm")
    for name, spec in MATCHERS.items():
        assert spec.name == name
        assert isinstance(make_config(name), spec.config)
        fn = spec.matcher()
        assert fn.__name__.startswith("_match_")
        assert spec.margin(spec.config()) > 0
        assert "seed" not in spec.description.lower()
    assert {n for n, s in MATCHERS.items() if s.cost_volume} == {"sad", "census", "sgm"}
    assert {n for n, s in MATCHERS.items() if s.subpixel} == {"sad", "census", "sgm", "shirai"}
    with pytest.raises(ConfigError, match="subpixel"):
        make_config("bt", subpixel="parabola")
    with pytest.raises(ConfigError, match="OpenCV's own"):
        make_config("opencv-bm", uniqueness_ratio=5)
    with pytest.raises(InputError, match="needs a SADConfig"):
        make_config("sad", make_config("census"))
