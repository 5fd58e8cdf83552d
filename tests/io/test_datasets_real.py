"""The readers on real data: every layout in ``../shared/data/real`` (see its MANIFEST.md), opened
through ``open_source``, gives the sizes, ranges and densities the manifest states.

A user's clone has no ``../shared``: then every test here skips with a message.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from stereoslam.errors import DatasetWarning
from stereoslam.io.sources import open_source

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


def _real(rel: str) -> Path:
    path = REAL / rel
    if not path.exists():
        pytest.skip(f"real data not available ({path} is absent; it ships beside the project, not in it)")
    return path


def _photometric_error(pair, scale=1.0) -> float:
    """Mean |L(u) - R(u - s d)| over the ground-truth pixels (grey levels)."""
    grey = [im.astype(float).mean(axis=-1) if im.ndim == 3 else im.astype(float) for im in (pair.left, pair.right)]
    d = pair.gt.disparity * scale
    v, u = np.nonzero(np.isfinite(d))
    ur = np.rint(u - d[v, u]).astype(int)
    ok = ur >= 0
    return float(np.mean(np.abs(grey[0][v[ok], u[ok]] - grey[1][v[ok], ur[ok]])))


def _check_alignment(pair):
    # right orientation and scale: the ground truth maps left pixels onto the right image far
    # better than twice or half of it does (a flipped or mis-scaled map fails this)
    err = _photometric_error(pair)
    assert err < 0.45 * min(_photometric_error(pair, 2.0), _photometric_error(pair, 0.5)), err


# scene, (W, H), disparity range, % with ground truth, % non-occluded (mask 255), % evaluated (mask != 0)
MIDDLEBURY = [
    ("middlebury2001/tsukuba", (384, 288), (5.0, 14.0), 79.3, 77.3, 79.3),
    ("middlebury2001/venus", (434, 383), (3.0, 19.75), 100.0, 88.7, 90.4),
    ("middlebury2003/teddy", (450, 375), (12.5, 52.75), 98.0, 87.5, 98.0),
    ("middlebury2003/cones", (450, 375), (5.5, 55.0), 96.8, 85.3, 96.8),
    ("middlebury2005/Art", (463, 370), (24.33, 74.67), 99.9, None, None),
    ("middlebury2005/Dolls", (463, 370), (3.0, 73.67), 99.6, None, None),
    ("middlebury2005/Reindeer", (447, 370), (3.67, 67.0), 99.5, None, None),
    ("middlebury2006/Aloe", (427, 370), (14.33, 70.33), 97.1, None, None),
    ("middlebury2006/Baby1", (413, 370), (8.33, 45.33), 99.8, None, None),
    ("middlebury2006/Lampshade1", (433, 370), (14.0, 64.67), 97.0, None, None),
]


@pytest.mark.parametrize("scene, size, drange, valid, nonocc, evaluated", MIDDLEBURY, ids=[m[0] for m in MIDDLEBURY])
def test_middlebury_2001_to_2006_scenes_are_disparity_only_sources(scene, size, drange, valid, nonocc, evaluated):
    src = open_source(_real(scene))
    assert type(src).__name__ == "MiddleburySource" and len(src) == 1
    assert src.rig is None and "without calib.txt" in src.rig_note
    (pair,) = list(src)
    w, h = size
    assert pair.left.shape == pair.right.shape == (h, w, 3) and pair.rig is None
    d = pair.gt.disparity
    assert d.dtype == np.float32 and d.shape == (h, w) and not np.isinf(d).any()
    assert (float(np.nanmin(d)), float(np.nanmax(d))) == pytest.approx(drange, abs=0.005)
    assert 100 * np.isfinite(d).mean() == pytest.approx(valid, abs=0.05)
    mask = pair.gt.extra.get("mask_nonocc")
    if nonocc is None:
        assert mask is None
    else:
        assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 128, 255}
        assert 100 * (mask == 255).mean() == pytest.approx(nonocc, abs=0.05)
        assert 100 * (mask != 0).mean() == pytest.approx(evaluated, abs=0.05)
        assert np.isfinite(d[mask == 255]).all()
    _check_alignment(pair)


@pytest.mark.parametrize("rel", ["kitti2015/training", "kitti2015"])
def test_kitti_2015_training_pair(rel):
    src = open_source(_real(rel))
    assert type(src).__name__ == "KittiStereoSource" and len(src) == 1
    assert src.rig is None and "no KITTI calibration" in src.rig_note  # the sample has no calib files
    (pair,) = list(src)
    assert pair.name == "000046_10.png" and pair.left.shape == (375, 1242, 3)
    d = pair.gt.disparity
    assert (float(np.nanmin(d)), float(np.nanmax(d))) == pytest.approx((4.87, 65.74), abs=0.005)
    assert 100 * np.isfinite(d).mean() == pytest.approx(11.8, abs=0.05)
    assert np.all(np.isfinite(d) == (np.nan_to_num(d) > 0))  # 0 in the PNG is NaN, never 0 px
    assert "mask_nonocc" not in pair.gt.extra  # disp_occ_0 only
    _check_alignment(pair)


@pytest.mark.parametrize("rel", ["kitti_odometry", "kitti_odometry/sequences/01", "kitti_odometry#01"])
def test_kitti_odometry_sequence_01_without_times(rel):
    spec = str(_real("kitti_odometry")) + rel[len("kitti_odometry"):]
    with pytest.warns(DatasetWarning, match=r"01 has no times\.txt: frames taken 0\.1 s apart"):
        src = open_source(spec)
    assert type(src).__name__ == "KittiSource" and len(src) == 51
    assert src.rig.f == 718.856 and (src.rig.cx, src.rig.cy) == (607.1928, 185.2157)
    assert src.rig.baseline == pytest.approx(386.1448 / 718.856, rel=1e-12)
    assert src.rig.size == (1241, 376)
    np.testing.assert_allclose(src.timestamps, np.arange(51) * 0.1, rtol=0, atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pairs = [src[0], src[50]]
    assert pairs[0].left.shape == (376, 1241) and pairs[1].timestamp == pytest.approx(5.0)
    T = np.stack([src.poses[i] for i in range(51)])
    np.testing.assert_array_equal(pairs[1].gt.T_world_cam, T[50])
    assert np.sum(np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1)) == pytest.approx(51.8, abs=0.05)
    R = T[0, :3, :3].T @ T[-1, :3, :3]
    assert np.degrees(np.arccos((np.trace(R) - 1) / 2)) == pytest.approx(98.0, abs=0.5)
    assert "odometry" not in pairs[0].gt.extra
