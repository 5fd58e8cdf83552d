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
