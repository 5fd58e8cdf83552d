"""Disparity files by suffix (PFM, KITTI 16-bit PNG, NPY) and the one invalid value, NaN, in memory."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from stereoslam.errors import DatasetError, InputError
from stereoslam.io.disparity_file import disparity_format, read_disparity_file, write_disparity_file
from stereoslam.io.pfm import read_pfm, write_disparity

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


def _disp():
    rng = np.random.default_rng(3)
    d = rng.uniform(0.5, 90.0, (9, 13)).astype(np.float32)
    d[2, 3] = d[7, 0] = np.nan
    return d


def test_read_pfm_gives_nan_and_raw_keeps_inf(tmp_path):
    d = np.array([[1.5, np.nan], [np.inf, 3.0]], np.float32)
    write_disparity(tmp_path / "d.pfm", d)  # stores NaN as inf, as Middlebury does
    got = read_pfm(tmp_path / "d.pfm")
    assert np.isnan(got).sum() == 2 and not np.isinf(got).any()
    assert np.isinf(read_pfm(tmp_path / "d.pfm", raw=True)).sum() == 2


@pytest.mark.parametrize("suffix", [".pfm", ".npy", ".PFM"])
def test_float_formats_round_trip_exactly(tmp_path, suffix):
    d = _disp()
    p = write_disparity_file(tmp_path / f"d{suffix}", d)
    np.testing.assert_array_equal(read_disparity_file(p), d)
    assert read_disparity_file(p).dtype == np.float32


def test_kitti_png_stores_256_d_as_uint16(tmp_path):
    d = _disp()
    write_disparity_file(tmp_path / "d.png", d)
    v = cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED)
    assert v.dtype == np.uint16 and v.shape == d.shape
    ok = np.isfinite(d)
    np.testing.assert_array_equal(v[ok], np.rint(d[ok] * 256).astype(np.uint16))
    assert (v[~ok] == 0).all()
    back = read_disparity_file(tmp_path / "d.png")
    np.testing.assert_array_equal(np.isnan(back), ~ok)
    assert np.nanmax(np.abs(back - d)) <= 1 / 512  # KITTI quantises to 1/256 px
    # a map already on the 1/256 grid comes back exactly
    q = np.where(ok, np.rint(d * 256) / 256, np.nan).astype(np.float32)
    write_disparity_file(tmp_path / "q.png", q)
    np.testing.assert_array_equal(read_disparity_file(tmp_path / "q.png"), q)


def test_kitti_png_limits(tmp_path):
    d = np.array([[0.0, 0.001, -2.0, 255.99]], np.float32)
    with pytest.warns(UserWarning, match="1 negative disparities written as invalid"):
        write_disparity_file(tmp_path / "d.png", d)
    v = cv2.imread(str(tmp_path / "d.png"), cv2.IMREAD_UNCHANGED)
    # d = 0 (a matcher's first level) stays valid as 1/256 px; negative d cannot be stored
    assert v.tolist() == [[1, 1, 0, 65533]]
    with pytest.raises(InputError, match=r"up to 65535/256 = 255.996 px; this map reaches 300.00 px"):
        write_disparity_file(tmp_path / "e.png", np.array([[1.0, 300.0]], np.float32))


def test_unknown_suffix_and_bad_files(tmp_path):
    with pytest.raises(InputError, match=r"unknown disparity file suffix '\.tif'; expected one of \.pfm, \.png, \.npy"):
        write_disparity_file(tmp_path / "d.tif", _disp())
    with pytest.raises(InputError, match="unknown disparity file suffix"):
        read_disparity_file(tmp_path / "d.exr")
    assert disparity_format("a/B.NPY") == ".npy"
    with pytest.raises(DatasetError, match="disparity file not found"):
        read_disparity_file(tmp_path / "missing.png")
    with pytest.raises(DatasetError, match="PFM file not found"):
        read_disparity_file(tmp_path / "missing.pfm")
    np.save(tmp_path / "c.npy", np.zeros((2, 3, 3)))
    with pytest.raises(DatasetError, match=r"2-D numeric array; got \(2, 3, 3\)"):
        read_disparity_file(tmp_path / "c.npy")
    with pytest.raises(InputError, match="must be \\(H, W\\)"):
        write_disparity_file(tmp_path / "d.npy", np.zeros(5))


def test_eight_bit_and_colour_png_are_refused_or_scaled(tmp_path):
    v = np.array([[0, 4, 10], [255, 1, 2]], np.uint8)
    cv2.imwrite(str(tmp_path / "gt8.png"), v)
    with pytest.raises(DatasetError, match=r"8-bit PNG: not a KITTI 16-bit disparity.*--gt-scale"):
        read_disparity_file(tmp_path / "gt8.png")
    d = read_disparity_file(tmp_path / "gt8.png", scale=4)
    np.testing.assert_array_equal(d, np.array([[np.nan, 1, 2.5], [63.75, 0.25, 0.5]], np.float32))
    cv2.imwrite(str(tmp_path / "pic.png"), np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(DatasetError, match="colour picture"):
        read_disparity_file(tmp_path / "pic.png")
    with pytest.raises(InputError, match="scale must be > 0"):
        read_disparity_file(tmp_path / "gt8.png", scale=0)


def test_real_kitti_and_middlebury_files(tmp_path):
    if not REAL.is_dir():
        pytest.skip(f"real data not present at {REAL}")
    kitti = REAL / "kitti2015" / "training" / "disp_occ_0" / "000046_10.png"
    d = read_disparity_file(kitti)
    assert d.shape == (375, 1242)
    assert np.nanmin(d) == pytest.approx(4.8710938) and np.nanmax(d) == pytest.approx(65.73828)
    assert np.isfinite(d).mean() == pytest.approx(0.118, abs=0.001)  # MANIFEST: valid on 11.8 %
    write_disparity_file(tmp_path / "k.png", d)
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "k.png"), cv2.IMREAD_UNCHANGED),
                                  cv2.imread(str(kitti), cv2.IMREAD_UNCHANGED))
    # Middlebury 2001 tsukuba: the 8-bit original (d * 16) equals the derived PFM
    tsukuba = REAL / "middlebury2001" / "tsukuba"
    np.testing.assert_array_equal(read_disparity_file(tsukuba / "orig" / "groundtruth.png", scale=16),
                                  read_disparity_file(tsukuba / "disp0GT.pfm"))
