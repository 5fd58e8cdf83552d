"""Synthetic room-wall views with self-similar landmarks at known poses (exact ground truth).

World (map) frame: x, y on the floor, z up, metres. A camera stands at a robot pose
(x, y, heading theta) at height ``height``, looking horizontally along the heading; its frame is
the project's (x right, y down, z forward), so camera z = robot forward and camera x = -robot y.

The renderer is a small ray-caster over textured planar quads (walls, landmark cards): every
sub-pixel ray (``supersample``^2 per pixel, box filtered) hits the nearest quad, whose texture is
sampled bilinearly from the mip level that matches the ray footprint (so distant stripes are
area-averaged, not aliased). Brightness is a gain on the grey levels (0.5x-2x), then Gaussian
noise is added and the result is rounded and clipped to uint8, so a 2x gain saturates white paper.

Scenes:

* :func:`detection_scene` - one landmark at distance D (1-4 m), off-axis angle alpha (angle
  between the card normal and the direction to the camera), on a textured wall, at a random
  bearing inside the field of view;
* :func:`textured_scene` - the same kind of wall without any landmark (false-positive tests);
* :func:`localisation_scene` - a robot pose in a room with landmarks at known map positions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError
from stereoslam.landmarks.pattern import LandmarkSpec, render_landmark
from stereoslam.sim._camera import check_ideal_stereo


@dataclass
class Quad:
    """A textured rectangle: ``origin`` (3,) is the texture's top-left corner, ``ex``/``ey`` unit
    vectors along its columns/rows, ``size`` (width, height) m, ``texture`` (h, w) float32 grey."""

    origin: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    size: tuple[float, float]
    texture: np.ndarray
    pyramid: list = field(default_factory=list)

    def __post_init__(self):
        import cv2

        self.origin = np.asarray(self.origin, np.float64)
        self.ex = np.asarray(self.ex, np.float64)
        self.ey = np.asarray(self.ey, np.float64)
        tex = np.asarray(self.texture, np.float32)
        self.pyramid = [tex]
        while min(self.pyramid[-1].shape) > 8:
            t = self.pyramid[-1]
            self.pyramid.append(cv2.resize(t, (max(1, t.shape[1] // 2), max(1, t.shape[0] // 2)),
                                           interpolation=cv2.INTER_AREA))

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.ex, self.ey)
        return n / np.linalg.norm(n)


@dataclass(frozen=True)
class SceneCamera:
    """Camera intrinsics of the scenes (ideal pinhole, rectified stereo with ``baseline``)."""

    focal_px: float = 525.0
    size: tuple[int, int] = (640, 480)
    baseline: float = 0.12

    def __post_init__(self):
        check_ideal_stereo(self.focal_px, self.baseline, self.size)

    @property
    def cx(self) -> float:
        return (self.size[0] - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.size[1] - 1) / 2.0

    def rig(self) -> StereoRig:
        return StereoRig.from_rectified(self.focal_px, self.cx, self.cy, self.baseline, self.size)


def T_world_cam_from_pose(x: float, y: float, theta: float, height: float) -> np.ndarray:
    """Camera pose (4x4) of a robot at map pose (x, y, theta) with the camera at ``height``."""
    c, s = np.cos(theta), np.sin(theta)
    fwd = np.array([c, s, 0.0])
    right = np.array([s, -c, 0.0])
    down = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = np.stack([right, down, fwd], axis=1)
    T[:3, 3] = [x, y, height]
    return T


def render_quads(quads: list[Quad], T_world_cam: np.ndarray, cam: SceneCamera, *, supersample: int = 2,
                 background: float = 128.0) -> np.ndarray:
    """Ray-cast grey image (H, W) float64 of the quads seen from ``T_world_cam``."""
    import cv2

    if not 1 <= supersample <= 4:
        raise InputError(f"supersample must be in 1..4; got {supersample}")
    w, h = cam.size
    ss = supersample
    us = (np.arange(w * ss) + 0.5) / ss - 0.5
    vs = (np.arange(h * ss) + 0.5) / ss - 0.5
    U, V = np.meshgrid(us, vs)
    R, C = T_world_cam[:3, :3], T_world_cam[:3, 3]
    d = np.stack([(U - cam.cx) / cam.focal_px, (V - cam.cy) / cam.focal_px, np.ones_like(U)], axis=-1) @ R.T
    t_best = np.full(U.shape, np.inf)
    img = np.full(U.shape, background, np.float64)
    for q in quads:
        n = q.normal
        den = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((q.origin - C) @ n) / den
        p_rel_s = (C - q.origin) @ q.ex
        p_rel_t = (C - q.origin) @ q.ey
        s = p_rel_s + t * (d @ q.ex)
        tt = p_rel_t + t * (d @ q.ey)
        hit = (t > 1e-6) & (s >= 0) & (s <= q.size[0]) & (tt >= 0) & (tt <= q.size[1]) & (t < t_best)
        if not hit.any():
            continue
        t_best = np.where(hit, t, t_best)
        base = q.pyramid[0]
        texel = q.size[0] / base.shape[1]
        # footprint of one sub-pixel ray on the quad (metres), stretched by the incidence angle
        cosi = np.abs(den[hit]) / np.linalg.norm(d[hit], axis=1)
        foot = np.median(t[hit] * np.linalg.norm(d[hit], axis=1) / (cam.focal_px * ss) / np.maximum(cosi, 0.2))
        level = int(np.clip(np.floor(np.log2(max(foot / texel, 1.0))), 0, len(q.pyramid) - 1))
        tex = q.pyramid[level]
        sx = tex.shape[1] / q.size[0]
        sy = tex.shape[0] / q.size[1]
        mx = np.zeros(U.shape, np.float32)
        my = np.zeros(U.shape, np.float32)
        mx[hit] = s[hit] * sx - 0.5
        my[hit] = tt[hit] * sy - 0.5
        samp = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        img = np.where(hit, samp, img)
    return img.reshape(h, ss, w, ss).mean(axis=(1, 3))


def finish_image(grey: np.ndarray, brightness: float, noise_sigma: float, rng) -> np.ndarray:
    """Apply the brightness gain, add noise and quantise to uint8."""
    if not 0.05 <= brightness <= 10.0:
        raise InputError(f"brightness must be in 0.05..10; got {brightness}")
    out = grey * brightness
    if noise_sigma > 0:
        out = out + rng.normal(0.0, noise_sigma, out.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


# ----------------------------------------------------------------------------------------------
# wall textures


def wall_texture(rng, size_m=(16.0, 4.0), texel_m: float = 0.005) -> np.ndarray:
    """A random landmark-free textured wall (float32 grey): smooth noise, posters, periodic
    stripe patches, checkerboards, text-like blobs and shading."""
    import cv2

    w, h = int(size_m[0] / texel_m), int(size_m[1] / texel_m)
    base = rng.uniform(120, 200)
    noise = rng.normal(0, 1, (h // 8 + 1, w // 8 + 1)).astype(np.float32)
    noise = cv2.resize(cv2.GaussianBlur(noise, (0, 0), 2.0), (w, h), interpolation=cv2.INTER_CUBIC)
    tex = base + 18.0 * noise / max(float(noise.std()), 1e-6)
    tex += rng.normal(0, 4, (h, w)).astype(np.float32)  # paper / paint grain
    for _ in range(int(rng.integers(14, 30))):
        kind = rng.integers(0, 5)
        pw, ph = int(rng.uniform(0.1, 0.9) / texel_m), int(rng.uniform(0.1, 0.7) / texel_m)
        x0, y0 = int(rng.integers(0, max(1, w - pw))), int(rng.integers(0, max(1, h - ph)))
        patch = tex[y0:y0 + ph, x0:x0 + pw]
        if kind == 0:  # flat poster
            patch[:] = rng.uniform(20, 240)
        elif kind == 1:  # periodic vertical stripes
            period = rng.uniform(0.01, 0.08) / texel_m
            xx = np.arange(patch.shape[1])
            patch[:] = np.where((xx // max(1, int(period / 2))) % 2 == 0, 30.0, 220.0)[None, :]
        elif kind == 2:  # checkerboard
            sq = max(2, int(rng.uniform(0.02, 0.08) / texel_m))
            yy, xx = np.mgrid[: patch.shape[0], : patch.shape[1]]
            patch[:] = np.where(((yy // sq) + (xx // sq)) % 2 == 0, 25.0, 225.0)
        elif kind == 3:  # text-like blobs
            blob = (rng.random((max(1, patch.shape[0] // 6), max(1, patch.shape[1] // 4))) < 0.35).astype(np.float32)
            blob = cv2.resize(blob, (patch.shape[1], patch.shape[0]), interpolation=cv2.INTER_NEAREST)
            patch[:] = np.where(blob > 0, 30.0, 230.0)
        else:  # random-width bars (a bar-code-like patch)
            widths = rng.integers(1, 12, 200)
            edges = np.cumsum(widths)
            xx = np.arange(patch.shape[1])
            patch[:] = np.where(np.searchsorted(edges, xx) % 2 == 0, 25.0, 225.0)[None, :]
    yy = np.linspace(-1, 1, h)[:, None]
    tex *= 1.0 + 0.1 * yy * rng.uniform(-1, 1)
    return np.clip(tex, 0, 255).astype(np.float32)


def _upright_axes(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane axes of a vertical surface with unit normal ``n``: ``ex`` horizontal (to the right
    seen from the front, unit length) and ``ey`` pointing down, as texture ``u`` and ``v`` run."""
    ex = np.cross(-n, [0.0, 0.0, 1.0])
    ex /= np.linalg.norm(ex)
    return ex, np.array([0.0, 0.0, -1.0])


def _wall_quad(centre, normal, texture, size_m=(16.0, 4.0)) -> Quad:
    """Vertical wall quad centred (horizontally) at ``centre`` with its floor edge at z = 0, facing ``normal``."""
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    ex, ey = _upright_axes(n)
    c = np.asarray(centre, np.float64)
    origin = np.array([c[0], c[1], size_m[1]]) - ex * size_m[0] / 2
    return Quad(origin, ex, ey, size_m, texture)


@dataclass(frozen=True)
class LandmarkTruth:
    """A landmark placed in the world: ``centre`` (3,) of the pattern, ``normal`` (3,) facing out."""

    landmark_id: int
    centre: np.ndarray
    normal: np.ndarray


def landmark_quad(lm: LandmarkTruth, spec: LandmarkSpec, px_per_m: float = 2000.0, offset: float = 0.002,
                  black: int = 20, white: int = 235) -> Quad:
    """The landmark card as a quad, ``offset`` m in front of its wall."""
    n = np.asarray(lm.normal, np.float64)
    n /= np.linalg.norm(n)
    ex, ey = _upright_axes(n)
    x0, y0 = spec.card_origin
    origin = np.asarray(lm.centre, np.float64) + n * offset + ex * x0 + ey * y0
    tex = render_landmark(lm.landmark_id, spec, px_per_m=px_per_m, supersample=2, black=black, white=white)
    return Quad(origin, ex, ey, spec.card_size, tex.astype(np.float32))


@dataclass(frozen=True)
class LandmarkScene:
    """A rendered view and its ground truth.

    Attributes
    ----------
    image : (H, W) uint8
        Left (or only) camera image.
    right : (H, W) uint8 or None
        Right image of the rectified pair when rendered.
    camera : SceneCamera
    T_world_cam : (4, 4) float64
    landmarks : tuple of LandmarkTruth
        Landmarks placed in the world (visible or not).
    visible : dict
        ``{id: {"centre_cam": (3,), "centre_uv": (2,)}}`` for landmarks in front of the camera
        with their whole card inside the image.
    pose : (3,) float64
        Robot map pose (x, y, theta) of the camera.
    """

    image: np.ndarray
    right: np.ndarray | None
    camera: SceneCamera
    T_world_cam: np.ndarray
    landmarks: tuple
    visible: dict
    pose: np.ndarray


def _visible(landmarks, spec, T_world_cam, cam: SceneCamera) -> dict:
    T_cam_world = np.linalg.inv(T_world_cam)
    out = {}
    for lm in landmarks:
        n = np.asarray(lm.normal, np.float64)
        n /= np.linalg.norm(n)
        ex, ey = _upright_axes(n)
        x0, y0 = spec.card_origin
        cw, ch = spec.card_size
        corners = [np.asarray(lm.centre) + ex * (x0 + a * cw) + ey * (y0 + b * ch) for a in (0, 1) for b in (0, 1)]
        pc = np.array([T_cam_world[:3, :3] @ p + T_cam_world[:3, 3] for p in corners])
        if np.any(pc[:, 2] <= 0.1):
            continue
        uv = np.stack([cam.focal_px * pc[:, 0] / pc[:, 2] + cam.cx, cam.focal_px * pc[:, 1] / pc[:, 2] + cam.cy], 1)
        w, h = cam.size
        if uv[:, 0].min() < 2 or uv[:, 0].max() > w - 3 or uv[:, 1].min() < 2 or uv[:, 1].max() > h - 3:
            continue
        if (np.asarray(lm.centre) - T_world_cam[:3, 3]) @ n >= 0:  # seen from behind
            continue
        c = T_cam_world[:3, :3] @ np.asarray(lm.centre) + T_cam_world[:3, 3]
        out[int(lm.landmark_id)] = {"centre_cam": c, "centre_uv": np.array([cam.focal_px * c[0] / c[2] + cam.cx,
                                                                            cam.focal_px * c[1] / c[2] + cam.cy])}
    return out


def render_world(walls: list[Quad], landmarks, spec: LandmarkSpec, pose, *, height: float = 1.0,
                 camera: SceneCamera | None = None, brightness: float = 1.0, noise_sigma: float = 2.0,
                 supersample: int = 2, stereo: bool = False, seed: int = 0) -> LandmarkScene:
    """Render walls and landmark cards from a robot map pose (x, y, theta).

    Parameters
    ----------
    walls : list of Quad
        Textured wall rectangles (world metres).
    landmarks : sequence of LandmarkTruth
        Cards to place (each as a quad 2 mm in front of its wall).
    spec : LandmarkSpec
        Card layout.
    pose : (3,) array_like
        Robot map pose ``(x, y, theta)``: metres, radians about world ``z`` (up).
    height : float
        Camera height above the floor, metres (the camera looks horizontally along ``theta``).
    camera : SceneCamera, optional
        Intrinsics and baseline; the defaults (525 px, 640 x 480, 0.12 m) when None.
    brightness : float
        Gain on the rendered grey levels, ``0.05 .. 10``.
    noise_sigma : float
        Standard deviation of the added Gaussian noise, grey levels (0: none).
    supersample : int
        Rays per pixel per axis, ``1 .. 4``.
    stereo : bool
        Also render the right image, ``baseline`` m along camera ``x``.
    seed : int
        Seeds the image noise.

    Returns
    -------
    LandmarkScene
        uint8 image(s), the camera pose ``T_world_cam`` and the visible landmarks' ground truth.

    Raises
    ------
    InputError
        ``pose`` is not three finite numbers, or ``brightness`` / ``supersample`` out of range.
    """
    cam = camera or SceneCamera()
    pose = np.asarray(pose, np.float64).ravel()
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise InputError(f"pose must be three finite numbers (x, y, theta); got {pose.tolist()}")
    rng = np.random.default_rng(seed)
    quads = list(walls) + [landmark_quad(lm, spec) for lm in landmarks]
    T = T_world_cam_from_pose(pose[0], pose[1], pose[2], height)
    img = finish_image(render_quads(quads, T, cam, supersample=supersample), brightness, noise_sigma, rng)
    right = None
    if stereo:
        Tr = T.copy()
        Tr[:3, 3] += cam.baseline * T[:3, 0]
        right = finish_image(render_quads(quads, Tr, cam, supersample=supersample), brightness, noise_sigma, rng)
    return LandmarkScene(img, right, cam, T, tuple(landmarks), _visible(landmarks, spec, T, cam), pose)


def detection_scene(distance: float, off_axis_deg: float, brightness: float = 1.0, *, landmark_id: int = 5,
                    spec: LandmarkSpec | None = None, camera: SceneCamera | None = None, seed: int = 0,
                    noise_sigma: float = 2.0, supersample: int = 2, stereo: bool = False) -> LandmarkScene:
    """One landmark on a textured wall at ``distance`` m and ``off_axis_deg`` from its normal.

    The camera is at map pose (0, 0, 0), 1 m high; the landmark's bearing (within the field of
    view, leaving the card inside the image) and height offset are drawn from ``seed``; the sign
    of the off-axis rotation is drawn too.

    Parameters
    ----------
    distance : float
        Distance from the camera to the card centre, metres, ``0.3 .. 20``.
    off_axis_deg : float
        Angle between the card normal and the viewing ray, degrees, ``-75 .. 75`` (only its
        magnitude matters; the sign is drawn).
    brightness : float
        Gain on the grey levels, ``0.05 .. 10``.
    landmark_id : int
        Id of the card, ``0 .. spec.max_id``.
    spec : LandmarkSpec, optional
        Card layout; the defaults when None.
    camera : SceneCamera, optional
        Intrinsics and baseline; the defaults (525 px, 640 x 480, 0.12 m) when None.
    seed : int
        Seeds the bearing, height offset, sign, wall texture and (as ``seed + 7919``) the noise.
    noise_sigma, supersample, stereo
        Passed to :func:`render_world`: noise in grey levels, rays per pixel per axis (``1 .. 4``),
        and whether to render the right image too.

    Returns
    -------
    LandmarkScene
        ``visible`` holds the card when it is fully inside the image.

    Raises
    ------
    InputError
        ``distance`` or ``off_axis_deg`` out of range (or a bad id, brightness or supersample).
    """
    spec = spec or LandmarkSpec()
    cam = camera or SceneCamera()
    if not 0.3 <= distance <= 20.0:
        raise InputError(f"distance must be in 0.3..20 m; got {distance}")
    if not 0.0 <= abs(off_axis_deg) <= 75.0:
        raise InputError(f"off_axis_deg must be in -75..75; got {off_axis_deg}")
    rng = np.random.default_rng(seed)
    hfov = np.arctan((cam.size[0] / 2) / cam.focal_px)
    card_half = np.hypot(*spec.card_size) / 2
    max_bearing = max(0.0, hfov - np.arctan(card_half / distance) - 0.04)
    bearing = rng.uniform(-max_bearing, max_bearing) * 0.8
    vfov = np.arctan((cam.size[1] / 2) / cam.focal_px)
    max_dz = max(0.0, np.tan(vfov) * distance - card_half - 0.05)
    dz = rng.uniform(-1, 1) * min(0.3, max_dz)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    height = 1.0
    toward = np.array([np.cos(bearing), np.sin(bearing), 0.0])
    centre = np.array([0.0, 0.0, height]) + distance * toward + np.array([0, 0, dz])
    a = np.radians(off_axis_deg) * sign
    n = -toward
    n = np.array([n[0] * np.cos(a) - n[1] * np.sin(a), n[0] * np.sin(a) + n[1] * np.cos(a), 0.0])
    wall = _wall_quad(centre - n * 0.001 + 0.0, n, wall_texture(rng))
    lm = LandmarkTruth(int(landmark_id), centre, n)
    return render_world([wall], [lm], spec, (0.0, 0.0, 0.0), height=height, camera=cam, brightness=brightness,
                        noise_sigma=noise_sigma, supersample=supersample, stereo=stereo, seed=seed + 7919)


def textured_scene(seed: int = 0, *, camera: SceneCamera | None = None, brightness: float = 1.0,
                   noise_sigma: float = 2.0, supersample: int = 2) -> LandmarkScene:
    """A landmark-free textured wall 1-4 m away, up to 30 degrees off-axis.

    Parameters
    ----------
    seed : int
        Seeds the distance, angle, texture and (as ``seed + 104729``) the noise.
    camera : SceneCamera, optional
        Intrinsics and baseline; the defaults (525 px, 640 x 480, 0.12 m) when None.
    brightness, noise_sigma, supersample
        Passed to :func:`render_world` (grey-level gain ``0.05 .. 10``, noise in grey levels,
        rays per pixel per axis ``1 .. 4``); the wall is rendered for the left camera only.

    Returns
    -------
    LandmarkScene
        Mono (``right`` is None), no landmarks: every detection on it is a false one.
    """
    rng = np.random.default_rng(seed)
    cam = camera or SceneCamera()
    dist = rng.uniform(1.0, 4.0)
    a = np.radians(rng.uniform(-30, 30))
    n = np.array([-np.cos(a), -np.sin(a), 0.0])
    wall = _wall_quad(np.array([dist, 0.0, 1.0]), n, wall_texture(rng))
    return render_world([wall], [], LandmarkSpec(), (0.0, 0.0, 0.0), camera=cam, brightness=brightness,
                        noise_sigma=noise_sigma, supersample=supersample, seed=seed + 104729)


def localisation_scene(seed: int = 0, *, distance: float = 2.0, separation: float = 1.0, ids=(3, 12),
                       spec: LandmarkSpec | None = None, camera: SceneCamera | None = None,
                       noise_sigma: float = 2.0, supersample: int = 2, stereo: bool = False) -> tuple:
    """A room wall at x = 4 m carrying landmarks ``separation`` m apart; the robot stands about
    ``distance`` m from them at a random pose (position jitter +-0.2 m along and +-0.3 m across,
    heading +-10 deg) from which every landmark is fully in view.

    Parameters
    ----------
    seed : int
        Seeds the layout, the pose draws, the texture and the noise.
    distance : float
        Nominal distance from the robot to the wall, metres.
    separation : float
        Spacing of the landmarks along the wall, metres.
    ids : sequence of int
        Landmark ids, placed left to right in map ``y``.
    spec : LandmarkSpec, optional
        Card layout; the defaults when None.
    camera : SceneCamera, optional
        Intrinsics and baseline; the defaults (525 px, 640 x 480, 0.12 m) when None.
    noise_sigma, supersample, stereo
        Passed to :func:`render_world` for the view from the drawn pose, its noise seeded by
        ``seed + 15485863``.

    Returns
    -------
    scene : LandmarkScene
    landmark_map : dict
        ``{id: (x, y)}`` map positions of the landmark centres (m).

    Raises
    ------
    InputError
        No pose among 200 draws sees every landmark.
    """
    spec = spec or LandmarkSpec()
    rng = np.random.default_rng(seed)
    wall_x = 4.0
    n = np.array([-1.0, 0.0, 0.0])
    k = len(ids)
    ys = (np.arange(k) - (k - 1) / 2) * separation + rng.uniform(-0.2, 0.2)
    lms = [LandmarkTruth(int(i), np.array([wall_x, y, 1.0 + rng.uniform(-0.1, 0.1)]), n) for i, y in zip(ids, ys,
                                                                                                     strict=True)]
    wall = _wall_quad(np.array([wall_x + 0.001, 0.0, 1.0]), n, wall_texture(rng))
    cam = camera or SceneCamera()
    for _ in range(200):  # a pose from which every landmark is fully in view
        pose = np.array([wall_x - distance + rng.uniform(-0.2, 0.2), float(np.mean(ys)) + rng.uniform(-0.3, 0.3),
                         np.radians(rng.uniform(-10, 10))])
        if len(_visible(lms, spec, T_world_cam_from_pose(pose[0], pose[1], pose[2], 1.0), cam)) == k:
            break
    else:
        raise InputError(f"no pose {distance} m from the wall sees all {k} landmarks {separation} m apart")
    scene = render_world([wall], lms, spec, pose, height=1.0, camera=cam, noise_sigma=noise_sigma,
                         supersample=supersample, stereo=stereo, seed=seed + 15485863)
    return scene, {lm.landmark_id: (float(lm.centre[0]), float(lm.centre[1])) for lm in lms}
