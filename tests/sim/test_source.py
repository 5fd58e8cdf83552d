import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.io.sources import open_source
from stereoslam.sim.paths import T_base_cam, make_path
from stereoslam.sim.source import SimSource, open_sim, parse_sim_spec
from stereoslam.types import StereoPair


def test_open_source_forwards_sim_specs_and_pairs_carry_ground_truth():
    src = open_source("sim:room?frames=4&size=96x72&path=circle&rounds=2&rate=10&seed=0&noise=0")
    assert isinstance(src, SimSource) and len(src) == 4
    pairs = list(src)
    assert [p.index for p in pairs] == [0, 1, 2, 3]
    np.testing.assert_allclose([p.timestamp for p in pairs], [0.0, 0.1, 0.2, 0.3])
    p = pairs[2]
    assert isinstance(p, StereoPair) and p.left.shape == (72, 96) and p.left.dtype == np.uint8
    assert p.rig is src.rig and p.rig.baseline == pytest.approx(0.12) and p.rig.f == 75.0
    path = make_path("circle", rounds=2, seed=0, n_frames=4)
    np.testing.assert_allclose(p.gt.T_world_cam, path.T_world_base[2] @ T_base_cam(0.3))
    np.testing.assert_allclose(p.gt.disparity, p.rig.f * p.rig.baseline / p.gt.depth, rtol=1e-6)
    assert p.gt.extra["nonocc"].dtype == bool
    assert p.gt.extra["odometry"] == (src.odometry.v[2], src.odometry.omega[2])
    assert src.path.xy_theta.shape == (4, 3)


def test_default_length_is_the_rounds_of_the_path():
    src = open_sim("sim:room?size=32x24&rounds=1&rate=5")
    p = make_path("circle", rounds=1, rate_hz=5.0)
    assert len(src) == len(p)
    assert len(open_sim("sim:room?size=32x24&path=figure8&rounds=0.5")) == len(
        make_path("figure8", rounds=0.5)
    )


def test_same_spec_same_bytes_and_noise_changes_with_seed():
    spec = "sim:room?frames=2&size=64x48&noise=2&exposure=0.1&vignetting=0.4&gain=1.05&seed=5"
    a, b = open_sim(spec)[1], open_sim(spec)[1]
    assert a.left.tobytes() == b.left.tobytes() and a.right.tobytes() == b.right.tobytes()
    c = open_sim(spec.replace("seed=5", "seed=6"))[1]
    assert a.left.tobytes() != c.left.tobytes()
    # noise differs from frame to frame even at the same pose
    s = open_sim("sim:room?frames=2&size=64x48&noise=2&path=straight&speed=0.0001")
    assert s[0].left.tobytes() != s[1].left.tobytes()


def test_exposure_changes_between_frames():
    src = open_sim("sim:room?frames=6&size=64x48&exposure=0.2&path=straight&speed=0.0001&seed=1")
    e = src.exposures
    assert e.std() > 0.05 and np.all(e > 0)
    pairs = [src[i] for i in range(6)]
    means = np.array([p.left.astype(float).mean() for p in pairs])
    # the scene barely moves: brightness follows the exposure factors (up to clipping)
    np.testing.assert_allclose(means / means[0], e / e[0], rtol=0.03)


def test_degradations_reach_the_images():
    clean = open_sim("sim:room?frames=1&size=64x48")[0]
    bright = open_sim("sim:room?frames=1&size=64x48&gain=1.2")[0]
    assert np.array_equal(clean.left, bright.left)
    ratio = bright.right.astype(float).mean() / clean.right.astype(float).mean()
    assert 1.15 < ratio < 1.25


@pytest.mark.parametrize(
    "spec, match",
    [
        ("sim:room?frame=3", "allowed keys: frames"),
        ("sim:room?frames=0", "frames"),
        ("sim:room?frames=-2", "frames"),
        ("sim:room?frames=1.5", "frames"),
        ("sim:room?size=0x240", "size"),
        ("sim:room?size=320", "size"),
        ("sim:room?path=spiral", "circle"),
        ("sim:room?baseline=0", "baseline"),
        ("sim:room?rate=-1", "rate"),
        ("sim:room?noise=abc", "noise"),
        ("sim:garden", "room"),
        ("sim:room?height=3.0", "outside the room"),
        ("sim:room?hfov=200", "hfov"),
        ("sim:room?seed=-1", "seed"),
    ],
)
def test_bad_specs_rejected(spec, match):
    with pytest.raises(InputError, match=match):
        open_sim(spec)


def test_hfov_and_describe_round_trip():
    src = open_sim("sim:room?frames=2&size=64x48&hfov=90&noise=1.5&path=random&seed=4")
    assert src.rig.f == pytest.approx(32.0)
    again = open_sim(src.describe())
    assert again.spec == src.spec
    assert again[1].left.tobytes() == src[1].left.tobytes()


def test_parse_spec_defaults():
    s = parse_sim_spec("sim:room")
    assert s.size == (320, 240) and s.path == "circle" and s.rounds == 2 and s.frames is None
    assert parse_sim_spec("room?size=640x480").size == (640, 480)
    with pytest.raises(InputError):
        parse_sim_spec(3)


def test_index_out_of_range():
    src = open_sim("sim:room?frames=2&size=32x24")
    with pytest.raises(IndexError):
        src[2]
    assert src[-1].index == 1
