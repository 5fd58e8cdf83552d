"""Inputs and bookkeeping of the ``pipeline`` and ``calibration`` benchmark suites."""

from __future__ import annotations

import cv2
import numpy as np

from stereoslam.bench import calibration as calib_suite
from stereoslam.bench import pipeline


def test_raw_pair_rectifies_back_to_the_motorcycle_pair():
    from skimage import data

    rig, rect, left, right = pipeline.raw_pair((324, 248))
    assert left.shape == (248, 324) and left.dtype == np.uint8 and rig.left.has_distortion
    lr, rr = rect.apply(left, right)
    ref = cv2.resize(cv2.cvtColor(np.ascontiguousarray(data.stereo_motorcycle()[0]), cv2.COLOR_RGB2GRAY),
                     (324, 248), interpolation=cv2.INTER_AREA)
    inner = (slice(20, -20), slice(20, -20))
    err = np.abs(lr[inner].astype(int) - ref[inner].astype(int))
    assert np.median(err) <= 3 and err.mean() < 6  # two bilinear resamplings of a textured image
    # the raw image really is distorted: it differs from the reference much more
    assert np.abs(left[inner].astype(int) - ref[inner].astype(int)).mean() > 3 * err.mean()


def test_pipeline_stages_run_in_order():
    _, rect, left, right = pipeline.raw_pair((324, 248))
    stages, fused, state = pipeline._stages(rect, "sgm", left, right, 32)
    for fn in stages.values():
        fn()
    assert state["disp"].shape == (248, 324) and state["disp"].dtype == np.float32
    z = state["depth"]
    d = state["disp"]
    ok = np.isfinite(d) & (d > 0)
    np.testing.assert_allclose(z[ok], rect.rig.f * rect.rig.baseline / d[ok], rtol=1e-6)
    assert set(stages) == {"undistort", "rectify", "gaussian", "disparity", "depth"}


def test_calibration_accuracy_case_meets_targets_for_seed_0():
    m = calib_suite.accuracy_case(0)
    for key, limit in calib_suite.TARGETS.items():
        assert m[key] <= limit, key
