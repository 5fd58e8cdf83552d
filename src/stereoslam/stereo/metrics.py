"""Middlebury v3 and KITTI style disparity metrics.

bad-T (Middlebury) is the percentage of evaluated pixels whose ``|d - d_gt| > T``; D1 (KITTI
2015) the percentage whose error exceeds both 3 px and 5 % of the true disparity,
``|d - d_gt| > max(3, 0.05 |d_gt|)``. Two views are reported:

- ``all``: every pixel with ground truth (and inside the optional mask); an invalid (NaN)
  estimate counts as bad (the "raw" figure of the benchmarks). This is the honest figure for a
  sparse map.
- ``valid``: only the pixels with ground truth and a valid estimate.

``avgerr`` and ``rms`` (pixels) are means over pixels that have both a ground truth and an
estimate, in both views (an invalid estimate has no error value); ``density`` is the percentage
of ground-truth pixels with a valid estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError

THRESHOLDS = (0.5, 1.0, 2.0, 4.0)
#: KITTI's D1 outlier: error above D1_ABS pixels and above D1_REL of the true disparity.
D1_ABS, D1_REL = 3.0, 0.05


@dataclass(frozen=True)
class DisparityMetrics:
    """Result of :func:`evaluate_disparity`. Percentages are 0..100; errors in pixels."""

    all: dict
    valid: dict
    n_gt: int
    n_valid: int

    def as_dict(self) -> dict:
        return {"all": self.all, "valid": self.valid, "n_gt": self.n_gt, "n_valid": self.n_valid}


def evaluate_disparity(est, gt, mask=None, thresholds=THRESHOLDS) -> DisparityMetrics:
    """Compare an estimated left disparity map with ground truth.

    Parameters
    ----------
    est : (H, W) float
        Estimate, left-referenced disparity in pixels, NaN (or inf) where invalid.
    gt : (H, W) float
        Ground truth in pixels, same shape, NaN or inf where unknown.
    mask : (H, W) bool or uint8, optional
        Evaluate only where non-zero (e.g. non-occluded pixels).
    thresholds : sequence of float
        The T of each bad-T figure, pixels; default :data:`THRESHOLDS` ``(0.5, 1, 2, 4)``.

    Returns
    -------
    DisparityMetrics
        ``.all`` and ``.valid`` dicts with keys ``"bad0.5"``, ``"bad1.0"``, ... (one per
        threshold, percent 0..100), ``"d1"`` (KITTI D1, percent), ``"avgerr"`` and ``"rms"``
        (pixels, NaN without any valid estimate) and ``"density"`` (percent); ``n_gt``
        evaluated pixels and ``n_valid`` of them with an estimate. ``.valid`` bad-T and D1
        figures are NaN when ``n_valid`` is 0.

    Raises
    ------
    InputError
        If ``est`` and ``gt`` are not 2-D arrays of the same shape, ``mask`` has another shape,
        or no pixel has ground truth inside the mask.
    """
    est = np.asarray(est, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if est.ndim != 2 or est.shape != gt.shape:
        raise InputError(f"estimate and ground truth must be (H, W) of the same shape; got {est.shape} and {gt.shape}")
    sel = np.isfinite(gt)
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != gt.shape:
            raise InputError(f"mask must have the disparity's shape {gt.shape}; got {mask.shape}")
        sel &= mask.astype(bool)
    n_gt = int(sel.sum())
    if n_gt == 0:
        raise InputError("no pixel has ground truth inside the mask; nothing to evaluate")
    has = sel & np.isfinite(est)
    n_valid = int(has.sum())
    err = np.abs(est[has] - gt[has])
    n_d1 = int(np.count_nonzero((err > D1_ABS) & (err > D1_REL * np.abs(gt[has]))))
    avgerr = float(err.mean()) if n_valid else float("nan")
    rms = float(np.sqrt(np.mean(err**2))) if n_valid else float("nan")
    density = 100.0 * n_valid / n_gt
    out_all, out_valid = {}, {}
    for t in thresholds:
        key = f"bad{float(t):.1f}"
        n_bad_valid = int(np.count_nonzero(err > t))
        out_all[key] = 100.0 * (n_bad_valid + (n_gt - n_valid)) / n_gt
        out_valid[key] = 100.0 * n_bad_valid / n_valid if n_valid else float("nan")
    out_all["d1"] = 100.0 * (n_d1 + (n_gt - n_valid)) / n_gt
    out_valid["d1"] = 100.0 * n_d1 / n_valid if n_valid else float("nan")
    for d in (out_all, out_valid):
        d.update(avgerr=avgerr, rms=rms, density=density)
    return DisparityMetrics(all=out_all, valid=out_valid, n_gt=n_gt, n_valid=n_valid)
