"""The disparity offset ``doffs`` (right cx - left cx) of a rectified rig: Z = f B / (d + doffs).

Middlebury's rectified pairs have different principal points; every conversion between disparity
and depth (rig, Q, triangulation, clouds, FastSLAM, the depth filter, the robot programs) carries it.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import ConfigError, DatasetError, InputError
from stereoslam.geometry.pointcloud import disparity_to_points
from stereoslam.geometry.triangulation import (
    project_to_stereo,
    triangulate,
    triangulate_with_covariance,
    triangulation_jacobian,
)

F, CX, CY, B, SIZE = 500.0, 320.0, 240.0, 0.1, (64, 48)


def _rig(doffs: float) -> StereoRig:
    return StereoRig.from_rectified(F, CX, CY, B, SIZE, doffs=doffs)


# ------------------------------------------------------------------ the rig
def test_from_rectified_puts_the_offset_in_the_right_camera():
    rig = _rig(12.5)
    np.testing.assert_array_equal(rig.left.K, [[F, 0, CX], [0, F, CY], [0, 0, 1]])
    np.testing.assert_array_equal(rig.right.K, [[F, 0, CX + 12.5], [0, F, CY], [0, 0, 1]])
    assert rig.doffs == 12.5 and rig.cx == CX and rig.f == F
    assert StereoRig.from_rectified(F, CX, CY, B, SIZE).doffs == 0.0
    assert rig != _rig(0.0)


def test_rectified_rig_still_rejects_other_differences():
    T = np.eye(4)
    T[0, 3] = -B
    left = Camera.from_intrinsics(F, F, CX, CY, SIZE)
    ok = StereoRig(left, Camera.from_intrinsics(F, F, CX - 3.0, CY, SIZE), T, rectified=True)
    assert ok.doffs == -3.0
    for right in (Camera.from_intrinsics(F + 1, F + 1, CX, CY, SIZE), Camera.from_intrinsics(F, F + 1, CX, CY, SIZE),
                  Camera.from_intrinsics(F, F, CX, CY + 0.5, SIZE),
                  Camera.from_intrinsics(F, F, CX + 2, CY, SIZE, dist=[0.1, 0, 0, 0])):
        with pytest.raises(InputError, match="only the right cx may differ"):
            StereoRig(left, right, T, rectified=True)
    for bad in (float("nan"), "3", None):
        with pytest.raises(InputError, match="doffs must be a finite number"):
            StereoRig.from_rectified(F, CX, CY, B, SIZE, doffs=bad)
    with pytest.raises(InputError, match="needs a rectified rig"):
        _ = StereoRig(left, left, T).doffs


@pytest.mark.parametrize("doffs", [31.125, -4.25])
def test_depth_disparity_round_trip(doffs):
    rig = _rig(doffs)
    assert rig.doffs == doffs
    d = np.array([5.0, 7.5, 40.0, 120.0])
    z = rig.depth_from_disparity(d)
    np.testing.assert_allclose(z, F * B / (d + doffs), rtol=1e-15)
    np.testing.assert_allclose(rig.disparity_from_depth(z), d, rtol=1e-12)
    # at or beyond infinity (d + doffs <= 0) and NaN give NaN; a negative d is fine when d + doffs > 0
    out = rig.depth_from_disparity([-doffs, -doffs - 1.0, np.nan, -doffs + 2.0])
    assert np.isnan(out[:3]).all() and out[3] == pytest.approx(F * B / 2.0)
    assert np.isnan(rig.disparity_from_depth([0.0, -1.0, np.nan])).all()


def test_Q_matches_cv2_stereo_rectify_with_different_principal_points():
    K1 = np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]])
    K2 = np.array([[510.0, 0, 300], [0, 505, 250], [0, 0, 1]])
    R = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0]
    T = np.array([[-0.12], [0.002], [0.001]])
    _, _, P1, P2, Q = cv2.stereoRectify(K1, np.zeros((1, 5)), K2, np.zeros((1, 5)), (640, 480), R, T,
                                        flags=0, alpha=-1)[:5]
    assert abs(P2[0, 2] - P1[0, 2]) > 10  # without CALIB_ZERO_DISPARITY the principal points differ
    rig = StereoRig.from_rectified(P1[0, 0], P1[0, 2], P1[1, 2], -P2[0, 3] / P2[0, 0], (640, 480),
                                   doffs=P2[0, 2] - P1[0, 2])
    np.testing.assert_allclose(rig.Q, Q, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(rig.right.K, P2[:, :3], rtol=1e-12)


# ------------------------------------------------------------------ triangulation and clouds
@pytest.mark.parametrize("doffs", [31.125, -4.25])
def test_triangulate_against_the_formula_and_back(doffs):
    rig = _rig(doffs)
    rng = np.random.default_rng(5)
    uv = rng.uniform([0, 0], [63, 47], (50, 2))
    d = rng.uniform(5.0, 60.0, 50)
    xyz = triangulate(uv, d, rig)
    Z = F * B / (d + doffs)
    np.testing.assert_allclose(xyz, np.stack([(uv[:, 0] - CX) * Z / F, (uv[:, 1] - CY) * Z / F, Z], 1), rtol=1e-13)
    uv2, d2 = project_to_stereo(xyz, rig)
    np.testing.assert_allclose(uv2, uv, atol=1e-9)
    np.testing.assert_allclose(d2, d, atol=1e-9)
    assert np.isnan(triangulate([[10.0, 10.0]], [-doffs], rig)).all()
    # the Jacobian is the derivative of the offset formula (central differences)
    J = triangulation_jacobian(uv[:5], d[:5], rig)
    h = 1e-5
    for j in range(3):
        du = np.zeros((5, 3))
        du[:, j] = h
        num = (triangulate(uv[:5] + du[:, :2], d[:5] + du[:, 2], rig)
               - triangulate(uv[:5] - du[:, :2], d[:5] - du[:, 2], rig)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-6, atol=1e-10)
    _, cov = triangulate_with_covariance(uv[:1], d[:1], rig, 0.0, 0.0, 0.5)
    assert cov[0, 2, 2] == pytest.approx((0.5 * F * B / (d[0] + doffs) ** 2) ** 2, rel=1e-12)


@pytest.mark.parametrize("doffs", [31.125, -4.25])
def test_cv2_reproject_image_to_3d_equals_the_cloud_and_triangulate(doffs):
    rig = _rig(doffs)
    D = np.random.default_rng(1).uniform(6.0, 50.0, (SIZE[1], SIZE[0])).astype(np.float32)
    ref = cv2.reprojectImageTo3D(D, rig.Q)
    cloud = disparity_to_points(D, rig)
    assert len(cloud) == D.size
    u, v = cloud.uv[:, 0], cloud.uv[:, 1]
    np.testing.assert_allclose(cloud.xyz, ref[v, u], rtol=1e-5)
    np.testing.assert_allclose(cloud.xyz, triangulate(cloud.uv, D[v, u], rig), rtol=1e-6)
    np.testing.assert_allclose(np.median(cloud.xyz[:, 2]), np.median(F * B / (D.astype(np.float64) + doffs)), rtol=1e-6)


def test_cloud_drops_pixels_at_or_beyond_infinity():
    rig = _rig(-4.25)
    D = np.full((SIZE[1], SIZE[0]), 10.0, np.float32)
    D[0, :5] = 4.25  # d + doffs = 0
    D[1, :3] = 2.0  # d + doffs < 0
    cloud = disparity_to_points(D, rig)
    assert len(cloud) == D.size - 8
    assert np.all(cloud.xyz[:, 2] > 0)


def test_rig_file_round_trip_keeps_the_offset(tmp_path):
    from stereoslam.io.rig_yaml import read_rig, write_rig

    rig = _rig(31.125)
    back = read_rig(write_rig(tmp_path / "rig.yaml", rig))
    assert back == rig and back.doffs == 31.125
    np.testing.assert_array_equal(back.Q, rig.Q)


# ------------------------------------------------------------------ the must-show: Middlebury Motorcycle
def test_motorcycle_ground_truth_triangulates_to_the_true_depth():
    """Z = f B / (d + doffs) with the published calib.txt (cam0 f 3979.911, doffs 124.343 px, baseline
    193.001 mm), at scikit-image's quarter size. Ignoring doffs puts the median at 4.96 m."""
    from stereoslam.io.sources import open_source

    (pair,) = list(open_source("middlebury:motorcycle"))
    f, Bm, doffs = 3979.911 / 4, 0.193001, 124.343 / 4
    assert pair.rig.doffs == pytest.approx(doffs, rel=1e-9), "the Motorcycle source must build its rig with doffs"
    d = pair.gt.disparity
    v, u = np.nonzero(np.isfinite(d))
    z = triangulate(np.stack([u, v], 1), d[v, u], pair.rig)[:, 2]
    truth = f * Bm / (d[v, u].astype(np.float64) + doffs)
    assert np.max(np.abs(z / truth - 1)) < 0.005
    assert 2.6 < np.median(z) < 2.9
    cloud = disparity_to_points(d, pair.rig, pair.left)
    assert np.median(cloud.xyz[:, 2]) == pytest.approx(np.median(truth), rel=0.005)


# ------------------------------------------------------------------ the consumers
def test_fastslam_on_an_offset_rig_equals_the_same_run_without_offset():
    """Observations d - doffs on a rig with doffs give the run of d on the rig without: the kernels'
    measurement model is d = f B / Z - doffs. A filter that ignored doffs maps landmarks ~1 m off."""
    from stereoslam.sim.landmark_world import room_scenario
    from stereoslam.slam.fastslam.evaluate import evaluate_fastslam
    from stereoslam.slam.fastslam.filter import FastSLAMConfig, run_fastslam
    from stereoslam.slam.fastslam.observations import LandmarkObservations

    log = room_scenario(n_frames=150, seed=0)
    r, doffs = log.rig, -8.0
    frames = [LandmarkObservations(np.column_stack([fr.z[:, :2], fr.z[:, 2] - doffs]), fr.ids) for fr in log.frames]
    shifted = dataclasses.replace(log, frames=frames,
                                  rig=StereoRig.from_rectified(r.f, r.cx, r.cy, r.baseline, r.size, doffs=doffs))
    for version in (1, 2):
        cfg = FastSLAMConfig(n_particles=10, version=version, association="known")
        a, b = run_fastslam(log, cfg), run_fastslam(shifted, cfg)
        np.testing.assert_allclose(b.T_world_cam_best, a.T_world_cam_best, atol=1e-9)
        np.testing.assert_allclose(b.landmarks.xyz, a.landmarks.xyz, atol=1e-9)
        assert evaluate_fastslam(b, shifted).map_rmse < 0.06
    wrong = run_fastslam(dataclasses.replace(shifted, rig=r), FastSLAMConfig(n_particles=10, association="known"))
    assert evaluate_fastslam(wrong, shifted).map_rmse > 0.5


def test_observation_csv_carries_the_offset_and_reads_old_headers(tmp_path):
    from stereoslam.sim.landmark_world import room_scenario
    from stereoslam.slam.fastslam.observations import read_observation_csv, write_observation_csv

    log = room_scenario(n_frames=3, seed=0, rig=StereoRig.from_rectified(300.0, 159.5, 119.5, 0.12, (320, 240),
                                                                         doffs=6.5))
    p = write_observation_csv(tmp_path / "obs.csv", log)
    assert read_observation_csv(p).rig == log.rig
    text = p.read_text().splitlines()
    assert text[0] == "# rig 300.0 159.5 119.5 0.12 320 240 6.5"
    p.write_text("\n".join(["# rig 300.0 159.5 119.5 0.12 320 240"] + text[1:]) + "\n")
    assert read_observation_csv(p).rig.doffs == 0.0
    p.write_text("\n".join(["# rig 300.0 159.5 119.5 0.12 320"] + text[1:]) + "\n")
    with pytest.raises(DatasetError, match="got 5 values"):
        read_observation_csv(p)


def test_depth_filter_init_from_disparity_adds_the_offset():
    from stereoslam.slam.direct import depth_filter as DF
    from stereoslam.slam.direct.keyframe import Frame, Keyframe

    img = (np.random.default_rng(2).uniform(0, 255, (48, 64))).astype(np.uint8)
    kf = Keyframe.empty(0, Frame.from_images(img), np.eye(4))
    disp = np.full(img.shape, 10.0, np.float32)
    disp[0] = -31.0  # d + doffs <= 0: no hypothesis
    DF.init_from_disparity(kf, disp, F, B, doffs=31.0)
    assert kf.n_valid > 0 and not kf.valid[0].any()
    np.testing.assert_allclose(kf.idepth()[kf.valid], 41.0 / (F * B), rtol=1e-6)


def test_direct_vo_refuses_line_stereo_on_an_offset_rig():
    from stereoslam.slam.direct.config import DepthConfig, VOConfig
    from stereoslam.slam.direct.system import DirectStereoSLAM

    with pytest.raises(ConfigError, match="doffs 12.5 px: use static_stereo='rectified'"):
        DirectStereoSLAM(_rig(12.5), VOConfig(stereo_init="line", depth=DepthConfig(static_stereo="line")))
    DirectStereoSLAM(_rig(12.5), VOConfig(stereo_init="line"))  # rectified static stereo applies doffs
    DirectStereoSLAM(_rig(12.5), VOConfig(stereo_init="sgm", depth=DepthConfig(static_stereo="line")))


def _shift_right(img: np.ndarray, doffs: int) -> np.ndarray:
    """The right image of a camera whose cx is ``doffs`` px larger: content moves ``doffs`` to the right."""
    out = np.empty_like(img)
    out[:, doffs:] = img[:, :-doffs]
    out[:, :doffs] = img[:, :1]
    return out


def test_robocup_ball_depth_carries_the_offset():
    from stereoslam.robocup.programs import stereo_transitions
    from stereoslam.sim.robocup_field import FieldCamera, render_field

    cam = FieldCamera(x=-1.0, y=0.0, yaw=0.05, pitch=0.2, height=0.45)
    sc = render_field(cam, ball_xy=(1.5, 0.2), seed=25)
    right = _shift_right(sc.right, 6)
    kw = {"focal_px": cam.focal_px, "baseline_m": cam.baseline}
    good = stereo_transitions(sc.left, right, doffs_px=6.0, **kw)
    assert abs(good.ball_depth_m / sc.ball_cam[2] - 1.0) <= 0.05
    assert good.ball_depth_m == pytest.approx(cam.focal_px * cam.baseline / (good.ball_disparity + 6.0))
    assert abs(stereo_transitions(sc.left, right, **kw).ball_depth_m / sc.ball_cam[2] - 1.0) > 0.1


def test_landmark_stereo_range_check_carries_the_offset():
    from stereoslam.landmarks.detect import detect_landmarks
    from stereoslam.landmarks.localise import stereo_range_check
    from stereoslam.sim.landmark_scene import localisation_scene

    sc, _ = localisation_scene(0, distance=2.0, stereo=True)
    f, b = sc.camera.focal_px, sc.camera.baseline
    dets = detect_landmarks(sc.image, focal_px=f)
    rdets = detect_landmarks(_shift_right(sc.right, 10), focal_px=f)
    chk = stereo_range_check(dets, rdets, f, b, doffs_px=10.0)
    assert len(chk) == 2 and all(abs(c["rel_diff"]) <= 0.05 for c in chk)
    assert all(abs(c["rel_diff"]) > 0.1 for c in stereo_range_check(dets, rdets, f, b))
    one = SimpleNamespace(landmark_id=1, centre_uv=np.array([100.0, 50.0]), depth_m=2.0)
    other = SimpleNamespace(landmark_id=1, centre_uv=np.array([110.0, 50.0]), depth_m=2.0)
    (c,) = stereo_range_check([one], [other], f, b, doffs_px=10.0)  # d = -10: at infinity
    assert c["disparity_px"] == -10.0 and np.isnan(c["depth_stereo_m"])
