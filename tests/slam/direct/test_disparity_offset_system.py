"""The direct VO self-calibrates a rig's disparity offset (``VOConfig.calibrate_doffs``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stereoslam.geometry.trajectory import trajectory_error
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.system import run_vo


@pytest.fixture(scope="module")
def room(room_sequence, circle):
    poses = circle(100, radius=0.5, rounds=2.0)
    seq = room_sequence(poses, size=(160, 120))
    return [seq.pair(i) for i in range(len(seq))], poses


def _shift_right(pairs, cols: int):
    """The right image moved ``cols`` pixels to the left: every measured disparity is ``cols``
    larger than the rig's calibration says (a disparity offset of ``-cols``)."""
    out = []
    for p in pairs:
        r = p.right.copy()
        r[:, :-cols] = p.right[:, cols:]
        out.append(dataclasses.replace(p, right=r))
    return out


def test_a_one_pixel_disparity_offset_is_found_and_corrected(room):
    pairs, poses = room
    shifted = _shift_right(pairs, 1)
    off = run_vo(shifted, dataclasses.replace(VOConfig(), calibrate_doffs=False))
    on = run_vo(shifted)
    assert off.disparity_offset == 0.0
    assert abs(on.disparity_offset - (-1.0)) < 0.1
    e_off = trajectory_error(off.T_world_cam, poses).ate_rmse_m
    e_on = trajectory_error(on.T_world_cam, poses).ate_rmse_m
    assert on.tracked.all()
    assert e_on < 0.4 * e_off


def test_a_calibrated_rig_keeps_its_offset(room):
    """On the exact rig the estimate is not significant: the offset stays at the rig's 0 and
    the trajectory equals the run without self-calibration."""
    pairs, _ = room
    on = run_vo(pairs)
    off = run_vo(pairs, dataclasses.replace(VOConfig(), calibrate_doffs=False))
    assert on.disparity_offset == 0.0
    np.testing.assert_array_equal(on.T_world_cam, off.T_world_cam)


def test_the_estimate_is_of_the_whole_offset_not_a_change_to_the_rig_s(room):
    """A rig that already states the offset (doffs = -1) for the shifted images keeps it."""
    from stereoslam.camera.model import StereoRig

    pairs, poses = room
    rig = pairs[0].rig
    rig1 = StereoRig.from_rectified(rig.f, rig.cx, rig.cy, rig.baseline, rig.size, doffs=-1.0)
    shifted = [dataclasses.replace(p, rig=rig1) for p in _shift_right(pairs, 1)]
    res = run_vo(shifted)
    assert res.disparity_offset == -1.0
    assert trajectory_error(res.T_world_cam, poses).ate_rmse_m < 0.02
