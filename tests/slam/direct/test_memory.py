"""Memory of long direct VO runs: old keyframes are retired, so neither the number of keyframes
holding pixel state nor the traced memory grows with the run; what a retired keyframe gives back
is what it gave before, bit for bit."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.io.ply import read_ply
from stereoslam.io.sources import open_source
from stereoslam.slam.direct.config import VOConfig
from stereoslam.slam.direct.keyframe import Spill
from stereoslam.slam.direct.system import DirectStereoSLAM

N_FRAMES = 200
FIRST_SAMPLE = 60  # the window of full keyframes is filled by then


@pytest.fixture(scope="module")
def traced_run():
    pairs = list(open_source(f"sim:room?frames={N_FRAMES}&size=160x120"))
    system = DirectStereoSLAM(pairs[0].rig, VOConfig())
    samples = {}
    tracemalloc.start()
    try:
        for i, pair in enumerate(pairs, 1):
            system.process(pair)
            if i in (FIRST_SAMPLE, N_FRAMES):
                samples[i] = (tracemalloc.get_traced_memory()[0], len(system.keyframes))
    finally:
        tracemalloc.stop()
    return system, samples


def test_keyframes_with_pixel_state_are_bounded(traced_run):
    system, _ = traced_run
    kfs = system.keyframes
    window = system.cfg.reloc_candidates
    assert len(kfs) >= 3 * window
    full = [k for k in kfs if not k.retired]
    assert len(full) <= window + 1 and system.kf in full
    assert [k.id for k in full] == [k.id for k in kfs[-len(full):]]  # the most recent ones
    for k in kfs[:-window]:
        assert k.retired and k.frame is None and k.state is None and k._ref is None
        assert k.n_valid > 0 and k.T_world_kf.shape == (4, 4)


def test_traced_memory_does_not_grow_with_keyframes(traced_run):
    _, samples = traced_run
    (m0, k0), (m1, k1) = samples[FIRST_SAMPLE], samples[N_FRAMES]
    assert k1 - k0 >= 8
    # a keyframe with its pixel state is ~1.3 MB at 160x120; a retired one a few kB
    assert (m1 - m0) / (k1 - k0) < 50e3, (m0, m1, k0, k1)


def test_retired_keyframe_gives_back_the_same(traced_run, tmp_path):
    system, _ = traced_run
    fx, fy, cx, cy = system.intr
    lvl = system.cfg.tracker.min_level
    kf = system.kf  # the run is over: retiring its tracking keyframe changes nothing else
    xyz, rgb = kf.points_world(fx, fy, cx, cy, max_var=system.cfg.max_point_var)
    ref = kf.reference(fx, fy, cx, cy, min_level=lvl)
    levels = [a.copy() for a in kf.frame.levels]
    n_valid, mean_idepth = kf.n_valid, kf.mean_idepth
    cloud_before = system.point_cloud()
    spill = Spill()
    kf.retire(spill, fx, fy, cx, cy, max_var=system.cfg.max_point_var, min_level=lvl, keep_tracking=True)
    assert kf.retired and kf.frame is None and spill.nbytes > 0
    x2, c2 = kf.points_world(fx, fy, cx, cy, max_var=system.cfg.max_point_var)
    np.testing.assert_array_equal(x2, xyz)
    np.testing.assert_array_equal(c2, rgb)
    assert kf.n_points(system.cfg.max_point_var) == len(xyz)
    assert (kf.n_valid, kf.mean_idepth) == (n_valid, mean_idepth)
    ref2 = kf.reference(fx, fy, cx, cy, min_level=lvl)
    for name in ("points", "intensity", "variance"):
        for a, b in zip(getattr(ref, name), getattr(ref2, name), strict=True):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
    assert ref2.intrinsics == ref.intrinsics and ref2.shapes == ref.shapes
    lv2 = kf.tracking_levels(lvl)
    assert lv2[:lvl] == [None] * lvl
    for a, b in zip(levels[lvl:], lv2[lvl:], strict=True):
        assert b.flags.writeable and b.flags.c_contiguous
        np.testing.assert_array_equal(a, b)
    # the whole cloud, in memory and streamed to a PLY, is unchanged
    for a, b in zip(cloud_before, system.point_cloud(), strict=True):
        np.testing.assert_array_equal(a, b)
    n = system.write_cloud(tmp_path / "cloud.ply")
    xyz_f, rgb_f = read_ply(tmp_path / "cloud.ply")
    assert n == len(cloud_before[0]) == len(xyz_f)
    np.testing.assert_array_equal(xyz_f, cloud_before[0].astype(np.float32))
    np.testing.assert_array_equal(rgb_f, cloud_before[1])
    # what was dropped is refused by name
    with pytest.raises(InputError, match=f"keyframe {kf.id} is retired"):
        kf.idepth()
    with pytest.raises(InputError, match="retired with its cloud for max_var"):
        kf.points_world(fx, fy, cx, cy, max_var=1.0)


def test_vo_retires_without_tracking_data(traced_run):
    system, _ = traced_run
    old = system.keyframes[0]
    assert not system.cfg.slam and old.retired
    with pytest.raises(InputError, match="without its tracking data"):
        old.tracking_levels(system.cfg.tracker.min_level)


def test_bench_memory_growth_figure():
    from stereoslam.bench.memory import growth_per_1000

    # the start-up (before frame 1000) is left out of the slope
    assert growth_per_1000([500, 1000, 1500, 2000], [100.0, 110.0, 111.0, 112.0]) == pytest.approx(2.0)
    assert np.isnan(growth_per_1000([500, 1000], [1.0, 2.0]))


def test_run_vo_streams_the_cloud_to_a_ply(tmp_path):
    from stereoslam.slam.direct.system import run_vo

    pairs = list(open_source("sim:room?frames=80&size=160x120"))
    held = run_vo(pairs)
    streamed = run_vo(pairs, cloud_path=tmp_path / "cloud.ply")
    assert held.n_keyframes > VOConfig().reloc_candidates  # some keyframes were retired
    assert streamed.cloud_xyz.shape == (0, 3) and streamed.cloud_path == tmp_path / "cloud.ply"
    assert streamed.n_cloud_points == held.n_cloud_points == len(held.cloud_xyz) > 1000
    np.testing.assert_array_equal(streamed.T_world_cam, held.T_world_cam)
    xyz, rgb = read_ply(tmp_path / "cloud.ply")
    np.testing.assert_array_equal(xyz, held.cloud_xyz.astype(np.float32))
    np.testing.assert_array_equal(rgb, held.cloud_rgb)
