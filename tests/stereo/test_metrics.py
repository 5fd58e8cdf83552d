"""Middlebury-style metrics against hand-countable cases and the Motorcycle ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.stereo.metrics import evaluate_disparity


def test_counts_by_hand():
    gt = np.array([[10, 10, 10, 10], [10, 10, np.nan, 10]], np.float32)
    est = np.array([[10, 10.6, 11.5, 13], [np.nan, 15, 3, 10]], np.float32)
    m = evaluate_disparity(est, gt)
    # 7 GT pixels; 6 with estimates; errors 0, .6, 1.5, 3, 5, 0
    assert m.n_gt == 7 and m.n_valid == 6
    assert m.all["bad0.5"] == pytest.approx(100 * (4 + 1) / 7)
    assert m.all["bad2.0"] == pytest.approx(100 * (2 + 1) / 7)
    assert m.valid["bad2.0"] == pytest.approx(100 * 2 / 6)
    assert m.all["avgerr"] == pytest.approx((0 + 0.6 + 1.5 + 3 + 5 + 0) / 6, rel=1e-6)
    assert m.all["rms"] == pytest.approx(np.sqrt((0.36 + 2.25 + 9 + 25) / 6), rel=1e-6)
    assert m.all["density"] == pytest.approx(100 * 6 / 7)


def test_mask_restricts_evaluation():
    gt = np.full((2, 2), 5.0)
    est = np.array([[5.0, 9.0], [5.0, 5.0]])
    mask = np.array([[1, 0], [1, 1]], np.uint8)
    assert evaluate_disparity(est, gt, mask=mask).all["bad1.0"] == 0.0
    assert evaluate_disparity(est, gt).all["bad1.0"] == 25.0


def test_motorcycle_self_and_shifted(motorcycle):
    _, _, gt = motorcycle
    m = evaluate_disparity(gt, gt)
    assert m.all["bad2.0"] == 0.0 and m.all["density"] == 100.0
    rng = np.random.default_rng(0)
    est = gt.copy()
    idx = np.flatnonzero(np.isfinite(gt))
    pick = rng.choice(idx, size=round(0.1 * idx.size), replace=False)
    est.flat[pick] += 3.0
    assert evaluate_disparity(est, gt).all["bad2.0"] == pytest.approx(10.0, abs=0.01)


def test_errors():
    with pytest.raises(InputError, match="same shape"):
        evaluate_disparity(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(InputError, match="no pixel has ground truth"):
        evaluate_disparity(np.zeros((2, 2)), np.full((2, 2), np.nan))


def test_kitti_d1_needs_3_px_and_5_percent():
    # errors: 3.5 px on d = 10 (> 3 and > 5 %: outlier), 4 px on d = 100 (< 5 %: not),
    # 2.9 px on d = 20 (< 3 px: not), 3.2 px on d = 60 (> 3 px and 3.2 > 3.0 = 5 %: outlier), invalid
    gt = np.array([[10, 100, 20, 60, 30]], np.float32)
    est = np.array([[13.5, 104, 17.1, 56.8, np.nan]], np.float32)
    m = evaluate_disparity(est, gt)
    assert m.all["d1"] == pytest.approx(100 * (2 + 1) / 5)  # raw: the invalid pixel counts
    assert m.valid["d1"] == pytest.approx(100 * 2 / 4)
    assert m.all["bad2.0"] == pytest.approx(100 * (4 + 1) / 5)
    # a uniform 3.01 px error is an outlier except where 5 % of d exceeds it (d = 100)
    assert evaluate_disparity(gt + 3.01, gt).all["d1"] == pytest.approx(100 * 4 / 5)
    assert np.isnan(evaluate_disparity(np.full_like(gt, np.nan), gt).valid["d1"])
