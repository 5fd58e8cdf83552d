"""``bench vo``'s sub-slice cases: each part of a sequence gets a direct VO row and a peer row,
and the two ratios summarise them."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.bench.harness import SuiteResult
from stereoslam.bench.vo import SUBSLICES, _kitti_subslice_cases
from stereoslam.io.sources import open_source
from stereoslam.slam.direct.system import run_vo


def test_every_sub_slice_runs_the_vo_and_the_peer_on_frames_renumbered_from_zero():
    pairs = list(open_source("sim:room?frames=60&size=160x120&path=circle&rate=10"))
    gt = np.array([p.gt.T_world_cam for p in pairs])
    seen = []

    def recording_run_vo(sub):
        seen.append(([p.index for p in sub], [p.timestamp for p in sub], [p.left for p in sub]))
        return run_vo(sub)

    result = SuiteResult("vo")
    _kitti_subslice_cases(result, recording_run_vo, pairs, gt)
    assert len(seen) == len(SUBSLICES)
    for (_name, start, stop, step), (index, stamps, lefts) in zip(SUBSLICES, seen, strict=True):
        frames = list(range(len(pairs)))[start:stop:step]
        assert index == list(range(len(frames)))
        assert np.allclose(stamps, 0.1 * np.arange(len(frames)))
        assert all(a is pairs[i].left for a, i in zip(lefts, frames, strict=True))
    assert len(result.cases) == 2 * len(SUBSLICES)
    assert all(c.metrics["tracked_percent"] == 100 for c in result.cases)
    worst = result.ratios["KITTI 01 sub-slices: worst direct VO ATE % (all frames tracked)"]
    assert worst == pytest.approx(max(c.metrics["ate_percent"] for c in result.cases if c.name.endswith("direct VO")),
                                  abs=5e-4)  # rounded to 3 decimals
    assert 0 <= result.ratios[f"KITTI 01 sub-slices: direct VO ATE below the peer's (of {len(SUBSLICES)})"] <= 7
