import numpy as np
import pytest

from stereoslam.bench.peers import cast_rays_reference, render_albedo_reference
from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError
from stereoslam.sim.paths import T_base_cam, make_path, planar_to_T
from stereoslam.sim.room import Box, RoomConfig, RoomScene, default_rig
from stereoslam.sim.textures import TEXTURE_NAMES, build_mipmaps, make_texture


@pytest.fixture(scope="module")
def scene():
    return RoomScene(seed=0)


@pytest.fixture(scope="module")
def rig():
    return default_rig((160, 120))


def _rot(axis, ang):
    c, s = np.cos(ang), np.sin(ang)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _poses():
    """A pose from Kalomiros and Lygouras's circle, and a tilted one looking into a corner with furniture."""
    p = make_path("circle", rounds=1)
    T1 = p.T_world_cam()[100]
    T2 = planar_to_T(np.array([[1.6, 1.4, np.radians(200)]]))[0] @ T_base_cam(0.5)
    T2[:3, :3] = T2[:3, :3] @ _rot(0, np.radians(-12)) @ _rot(2, np.radians(7))  # pitch, roll
    return [T1, T2]


def _analytic_depth(cfg: RoomConfig, o, d):
    """Independent ray casting: intersect every face rectangle of the room and the boxes."""
    W, D, Hc = cfg.size
    rects = []  # (axis, plane, lo(3), hi(3))
    for a in range(3):
        for c in (0.0, cfg.size[a]):
            rects.append((a, c, np.zeros(3), np.array([W, D, Hc])))
    for b in cfg.boxes:
        for a in range(3):
            for c in (b.lo[a], b.hi[a]):
                rects.append((a, c, np.array(b.lo), np.array(b.hi)))
    best = np.inf
    for a, c, lo, hi in rects:
        if d[a] == 0:
            continue
        t = (c - o[a]) / d[a]
        if t <= 0:
            continue
        p = o + t * d
        others = [k for k in range(3) if k != a]
        if all(lo[k] - 1e-9 <= p[k] <= hi[k] + 1e-9 for k in others):
            best = min(best, t)
    return best


@pytest.mark.parametrize("pose", [0, 1])
def test_depth_matches_analytic_ray_room_intersection(scene, rig, pose):
    T = _poses()[pose]
    fr = scene.render(T, rig)
    rng = np.random.default_rng(pose)
    w, h = rig.size
    us, vs = rng.integers(0, w, 300), rng.integers(0, h, 300)
    for u, v in zip(us, vs, strict=True):
        d_cam = np.array([(u - rig.cx) / rig.f, (v - rig.cy) / rig.f, 1.0])
        z = _analytic_depth(scene.config, T[:3, 3], T[:3, :3] @ d_cam)
        assert abs(fr.depth[v, u] - z) <= 2e-6 * z, (u, v, fr.depth[v, u], z)
    # the view sees furniture, so boxes are exercised
    assert np.any(fr.face >= 6)


def test_disparity_is_fB_over_depth(scene, rig):
    fr = scene.render(_poses()[0], rig)
    fb = rig.f * rig.baseline
    assert fr.disparity.dtype == np.float32 and fr.depth.dtype == np.float32
    assert np.all(np.isfinite(fr.disparity)) and np.all(fr.depth > 0)
    np.testing.assert_allclose(fr.disparity, fb / fr.depth.astype(np.float64), rtol=1e-6, atol=1e-4)


def _reproject_error(fr, disparity):
    """Mean |left(u, v) - right(u - d, v)| (linear interpolation) on non-occluded pixels."""
    h, w = fr.left.shape
    ur = np.arange(w)[None, :] - disparity
    u0 = np.floor(ur).astype(int)
    a = ur - u0
    ok = fr.nonocc & (u0 >= 0) & (u0 + 1 < w)
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    u0c, u1c = np.clip(u0, 0, w - 1), np.clip(u0 + 1, 0, w - 1)
    right = fr.right.astype(np.float64)
    warped = (1 - a) * right[rows, u0c] + a * right[rows, u1c]
    return float(np.mean(np.abs(warped - fr.left)[ok])), ok


@pytest.mark.parametrize("size", [(160, 120), (320, 240)])
def test_left_reprojects_onto_right_through_true_disparity(scene, size):
    rig = default_rig(size)
    for T in _poses():
        fr = scene.render(T, rig)
        err, ok = _reproject_error(fr, fr.disparity)
        assert ok.mean() > 0.8
        assert err <= 2.0, err
        # the test can fail: a disparity off by 2 px reprojects much worse
        bad, _ = _reproject_error(fr, fr.disparity + 2.0)
        assert bad > 3 * err + 2


def test_nonocc_marks_points_seen_by_the_right_camera(scene, rig):
    fr = scene.render(_poses()[1], rig)
    h, w = fr.depth.shape
    ur = np.rint(np.arange(w)[None, :] - fr.disparity).astype(int)
    inside = (ur >= 0) & (ur < w)
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    zr = fr.depth_right[rows, np.clip(ur, 0, w - 1)]
    same = inside & (np.abs(zr - fr.depth) < 0.02 * fr.depth)
    # nonocc agrees with the depth test except on a thin band at depth edges
    assert np.mean(fr.nonocc == same) > 0.98
    assert not np.any(fr.nonocc & ~inside)
    assert np.any(~fr.nonocc & inside)  # there are true occlusions in this view


def test_kernel_equals_numpy_reference(scene, rig):
    for T in _poses():
        fr = scene.render(T, rig, keep_albedo=True)
        alb, dep, face = render_albedo_reference(scene, T, rig.f, rig.cx, rig.cy, rig.size)
        same = face == fr.face
        assert same.mean() > 0.999
        np.testing.assert_allclose(fr.depth[same], dep[same], rtol=1e-6)
        np.testing.assert_allclose(fr.albedo[0][same], alb[same], atol=2e-5)
        # the grey image is round(255 * albedo)
        np.testing.assert_array_equal(
            fr.left, np.clip(np.floor(255.0 * fr.albedo[0].astype(np.float64) + 0.5), 0, 255)
        )


def test_byte_identical_for_the_same_seed_and_different_otherwise(rig):
    T = _poses()[0]
    a = RoomScene(seed=3).render(T, rig, noise_sigma=2.0, noise_seed=7, vignetting=0.3)
    b = RoomScene(seed=3).render(T, rig, noise_sigma=2.0, noise_seed=7, vignetting=0.3)
    assert a.left.tobytes() == b.left.tobytes() and a.right.tobytes() == b.right.tobytes()
    assert a.depth.tobytes() == b.depth.tobytes()
    c = RoomScene(seed=3).render(T, rig, noise_sigma=2.0, noise_seed=8, vignetting=0.3)
    assert a.left.tobytes() != c.left.tobytes()
    d = RoomScene(seed=4).render(T, rig, noise_sigma=2.0, noise_seed=7, vignetting=0.3)
    assert a.left.tobytes() != d.left.tobytes()  # the poster layout / textures change


def test_degradations(scene, rig):
    T = _poses()[0]
    clean = scene.render(T, rig, keep_albedo=True)
    alb = clean.albedo.astype(np.float64)
    # exposure and right gain scale the grey levels
    dark = scene.render(T, rig, exposure=0.5, gain_right=1.2)
    np.testing.assert_array_equal(dark.left, np.clip(np.floor(127.5 * alb[0] + 0.5), 0, 255))
    np.testing.assert_array_equal(dark.right, np.clip(np.floor(127.5 * 1.2 * alb[1] + 0.5), 0, 255))
    # vignetting: cos^4 fall-off at the corner
    vig = scene.render(T, rig, vignetting=1.0)
    r2 = (0 - rig.cx) ** 2 + (0 - rig.cy) ** 2
    cos4 = (rig.f**2 / (rig.f**2 + r2)) ** 2
    assert vig.left[0, 0] == np.clip(np.floor(255 * alb[0, 0, 0] * cos4 + 0.5), 0, 255)
    assert vig.left[60, 80] == clean.left[60, 80]  # (near) centre untouched
    assert cos4 < 0.8
    # Gaussian noise of the requested sigma
    noisy = scene.render(T, rig, noise_sigma=4.0, noise_seed=1)
    diff = noisy.left.astype(float) - clean.left
    mid = (clean.left > 20) & (clean.left < 235)
    assert 3.7 < diff[mid].std() < 4.3 and abs(diff[mid].mean()) < 0.2


def test_supersampling_is_the_box_mean_of_a_finer_render(scene, rig):
    T = _poses()[0]
    a = scene.render(T, rig)
    b = scene.render(T, rig, supersample=3, keep_albedo=True)
    assert np.array_equal(a.depth, b.depth)  # depth from the pixel-centre ray
    w, h = rig.size
    fine = StereoRig.from_rectified(3 * rig.f, 3 * rig.cx + 1, 3 * rig.cy + 1, rig.baseline, (3 * w, 3 * h))
    c = scene.render(T, fine, keep_albedo=True, blur=0.75 + np.log2(3))  # same texture filter
    box = c.albedo[0].astype(np.float64).reshape(h, 3, w, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(b.albedo[0], box, atol=1e-5)
    err, _ = _reproject_error(b, b.disparity)
    assert err <= 2.0


def test_default_rigs():
    for size, f in (((320, 240), 250.0), ((640, 480), 500.0)):
        r = default_rig(size)
        assert r.f == f and r.baseline == pytest.approx(0.12) and r.size == size
        hfov = 2 * np.degrees(np.arctan(size[0] / 2 / f))
        assert 60 < hfov < 70
        assert (r.cx, r.cy) == ((size[0] - 1) / 2, (size[1] - 1) / 2)
    assert default_rig((320, 240), hfov_deg=90).f == pytest.approx(160.0)


def test_mipmaps_are_2x2_means():
    t = make_texture("mondrian", 32, seed=1)
    buf, offs, n = build_mipmaps([t, make_texture("fbm", 32)])
    assert n == 4  # 32, 16, 8, 4
    l1 = buf[offs[0, 1] : offs[0, 1] + 256].reshape(16, 16)
    ref = t.reshape(16, 2, 16, 2).mean(axis=(1, 3))
    np.testing.assert_allclose(l1, ref, atol=1e-6)
    assert offs[1, 0] == offs[0, 3] + 16


@pytest.mark.parametrize("name", TEXTURE_NAMES)
def test_textures_normalised(name):
    t = make_texture(name, 64, seed=2)
    assert t.shape == (64, 64) and t.dtype == np.float32
    assert 0.02 <= t.min() and t.max() <= 0.98
    assert abs(t.mean() - 0.5) < 0.05 and t.std() > 0.02


def test_bad_camera_and_rig_rejected(scene, rig):
    T = _poses()[0].copy()
    T[:3, 3] = (6.0, 2.0, 0.3)
    with pytest.raises(InputError, match="outside the room"):
        scene.render(T, rig)
    T[:3, 3] = (0.4, 1.0, 0.5)  # inside the west cabinet
    with pytest.raises(InputError, match="inside furniture"):
        scene.render(T, rig)
    # left camera inside, right camera (0.12 m to its right, +y here) through the north wall
    T = planar_to_T(np.array([[2.0, 4.15, np.pi]]))[0] @ T_base_cam(1.8)
    with pytest.raises(InputError, match="right camera"):
        scene.render(T, rig)
    with pytest.raises(InputError, match="baseline"):
        default_rig((320, 240), baseline=0.0)
    with pytest.raises(InputError):
        default_rig((0, 240))
    with pytest.raises(InputError):
        default_rig((320, -1))
    unrect = StereoRig(rig.left, rig.right, rig.T_right_left, rectified=False)
    with pytest.raises(InputError, match="rectified"):
        scene.render(_poses()[0], unrect)
    with pytest.raises(InputError, match="4x4"):
        scene.render(np.eye(3), rig)
    for kw in ({"supersample": 0}, {"vignetting": 2.0}, {"exposure": 0.0}, {"noise_sigma": -1.0}):
        with pytest.raises(InputError):
            scene.render(_poses()[0], rig, **kw)


def test_bad_room_config_rejected():
    with pytest.raises(InputError):
        RoomConfig(size=(5.5, 0.0, 2.5))
    with pytest.raises(InputError, match="fit inside"):
        RoomConfig(boxes=(Box((5.0, 1.0, 0.0), (6.0, 2.0, 1.0)),))
    with pytest.raises(InputError, match="box hi x .* must exceed lo x"):
        Box((1.0, 1.0, 0.0), (1.0, 2.0, 1.0))
    with pytest.raises(InputError, match="floor_texture must be one of"):
        RoomConfig(floor_texture="marble")
    with pytest.raises(InputError, match="box texture must be one of"):
        Box((1.0, 1.0, 0.0), (2.0, 2.0, 1.0), "marble")
    with pytest.raises(InputError, match="power of two"):
        RoomConfig(texture_size=100)
    with pytest.raises(InputError, match="unknown texture"):
        make_texture("marble")
    with pytest.raises(InputError, match="RoomConfig"):
        RoomScene(config={"size": (1, 1, 1)})
    with pytest.raises(InputError, match="seed"):
        RoomScene(seed=-2)


def test_custom_room_without_furniture_or_posters(rig):
    cfg = RoomConfig(size=(3.0, 3.0, 2.0), boxes=(), n_posters=0, texture_scale=2.0)
    sc = RoomScene(cfg)
    T = planar_to_T(np.array([[1.5, 1.5, 0.3]]))[0] @ T_base_cam(1.0)
    fr = sc.render(T, rig)
    assert fr.face.max() < 6 and len(sc.posters) == 0
    # looking at x = 3 from x = 1.5 with the optical axis level: centre depth = 1.5 / cos(0.3)
    assert fr.depth[int(rig.cy), int(rig.cx)] == pytest.approx(1.5 / np.cos(0.3), rel=2e-3)


def test_frustum_culling_changes_nothing(scene, rig, monkeypatch):
    p = make_path("circle", rounds=1)
    poses = p.T_world_cam()[::60]
    culled = [scene.render(T, rig, with_nonocc=False) for T in poses]
    n_kept = [
        len(scene.boxes_in_view(T[:3, :3], np.stack([T[:3, 3], T[:3, 3] + 0.12 * T[:3, 0]]), rig))
        for T in poses
    ]
    assert min(n_kept) < len(scene.boxes)  # some boxes are culled on this path
    monkeypatch.setattr(scene, "boxes_in_view", lambda R, o, r: scene.boxes)
    for T, a in zip(poses, culled, strict=True):
        b = scene.render(T, rig, with_nonocc=False)
        assert a.left.tobytes() == b.left.tobytes() and a.right.tobytes() == b.right.tobytes()
        assert a.depth.tobytes() == b.depth.tobytes()


def test_visibility_kernel_equals_reference(scene, rig):
    T = _poses()[1]
    fr = scene.render(T, rig)
    h, w = fr.depth.shape
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    z = fr.depth.astype(np.float64)
    d = rig.f * rig.baseline / z
    ur = uu - d
    rays = np.stack([(ur - rig.cx) / rig.f, (vv - rig.cy) / rig.f, np.ones_like(uu)], -1).reshape(-1, 3)
    t, face = cast_rays_reference(scene, T[:3, 3] + rig.baseline * T[:3, 0], rays @ T[:3, :3].T)
    ref = (face >= 0) & (t >= z.ravel() * (1 - 1e-5)) & (ur.ravel() >= -0.5) & (ur.ravel() < w - 0.5)
    np.testing.assert_array_equal(fr.nonocc, ref.reshape(h, w))


def test_check_poses_names_the_first_bad_frame(scene, rig):
    p = make_path("circle", rounds=1)
    T = p.T_world_cam().copy()
    scene.check_poses(T, rig)  # Kalomiros and Lygouras's circle stays in free space
    T[7, :3, 3] = (0.4, 1.0, 0.5)  # inside the cabinet
    with pytest.raises(InputError, match="frame 7: left camera"):
        scene.check_poses(T, rig)
    with pytest.raises(InputError, match=r"\(N, 4, 4\)"):
        scene.check_poses(np.eye(4), rig)


def test_views_have_corners_for_feature_trackers(scene):
    import cv2

    rig = default_rig((320, 240))
    p = make_path("circle", rounds=1)
    counts = []
    for T in p.T_world_cam()[::120]:
        fr = scene.render(T, rig, with_nonocc=False)
        pts = cv2.goodFeaturesToTrack(fr.left, maxCorners=1000, qualityLevel=0.05, minDistance=5)
        counts.append(0 if pts is None else len(pts))
    assert min(counts) >= 80, counts
    # a textureless room has (almost) none: the count comes from the textures and posters
    flat = RoomScene(RoomConfig(boxes=(), n_posters=0, wall_textures=("plaster",) * 4,
                                floor_texture="plaster", ceiling_texture="plaster", contrast=0.01))
    fr = flat.render(p.T_world_cam()[0], rig, with_nonocc=False)
    pts = cv2.goodFeaturesToTrack(fr.left, maxCorners=1000, qualityLevel=0.05, minDistance=5)
    assert (0 if pts is None else len(pts)) < min(counts) / 4
