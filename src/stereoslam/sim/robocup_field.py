"""Synthetic RoboCup field seen by a rectified stereo rig, with exact ground truth.

World frame: the carpet is the plane Z = 0 (Z up), X along the field's length, Y across it
(left-handed view from above: Y to the left of +X). The field is ``length`` x ``width`` metres
centred on the origin, with white lines of ``line_width`` (outer boundary, centre line and the two
penalty boxes; the centre circle is left out because the Linealyzer finds straight lines only),
a yellow goal at +X and a blue goal at -X (solid coloured rectangles standing in the goal mouths),
and an orange ball (a sphere resting on the carpet, Lambert-shaded). Outside the carpet is a
grey floor, above the horizon a grey wall.

Each image is ray-cast per sub-pixel (``supersample`` x ``supersample`` rays per pixel, box
filtered), then Gaussian noise of ``noise_sigma`` grey levels is added and the result rounded to
uint8 RGB. The cameras are an ideal rectified pair: the right camera is displaced by ``baseline``
along the left camera's x axis, so ``x_right = x_left - f B / Z``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_float
from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError
from stereoslam.sim._camera import check_ideal_stereo

CARPET_RGB = (40.0, 140.0, 50.0)
LINE_RGB = (235.0, 235.0, 235.0)
BALL_RGB = (250.0, 110.0, 20.0)
YELLOW_RGB = (230.0, 210.0, 30.0)
BLUE_RGB = (40.0, 110.0, 220.0)
FLOOR_RGB = (95.0, 95.0, 105.0)
WALL_RGB = (120.0, 118.0, 112.0)


@dataclass(frozen=True)
class FieldSpec:
    """Field geometry in metres (a small RoboCup field)."""

    length: float = 6.0
    width: float = 4.0
    line_width: float = 0.05
    penalty_depth: float = 0.6
    penalty_width: float = 2.0
    goal_width: float = 1.0
    goal_height: float = 0.6
    ball_radius: float = 0.11
    border: float = 0.7

    def __post_init__(self):
        for name in ("length", "width", "line_width", "penalty_depth", "penalty_width", "goal_width",
                     "goal_height", "ball_radius"):
            check_float(f"{name} (m)", getattr(self, name), 0.0, lo_open=True)
        check_float("border (m)", self.border, 0.0)

    def line_segments(self) -> np.ndarray:
        """(N, 2, 2) float64 centre lines of the white lines in field (X, Y) metres."""
        L, W = self.length / 2.0, self.width / 2.0
        pd, pw = self.penalty_depth, self.penalty_width / 2.0
        segs = [
            ((-L, -W), (L, -W)), ((-L, W), (L, W)), ((-L, -W), (-L, W)), ((L, -W), (L, W)),  # boundary
            ((0.0, -W), (0.0, W)),  # centre line
            ((L - pd, -pw), (L - pd, pw)), ((L, -pw), (L - pd, -pw)), ((L, pw), (L - pd, pw)),  # +X penalty box
            ((-L + pd, -pw), (-L + pd, pw)), ((-L, -pw), (-L + pd, -pw)), ((-L, pw), (-L + pd, pw)),
        ]
        return np.asarray(segs, np.float64)


@dataclass(frozen=True)
class FieldCamera:
    """Left camera of the rig on the field: position (x, y, height) m, yaw about +Z and pitch down (rad)."""

    x: float = -1.0
    y: float = 0.0
    height: float = 0.45
    yaw: float = 0.0
    pitch: float = 0.25
    focal_px: float = 525.0
    size: tuple[int, int] = (640, 480)
    baseline: float = 0.15

    def __post_init__(self):
        for name in ("x", "y", "yaw", "pitch"):
            check_float(name, getattr(self, name))
        check_float("height (m)", self.height, 0.0, lo_open=True)
        check_ideal_stereo(self.focal_px, self.baseline, self.size)

    def R_world_cam(self) -> np.ndarray:
        cy, sy, cp, sp = np.cos(self.yaw), np.sin(self.yaw), np.cos(self.pitch), np.sin(self.pitch)
        fwd = np.array([cy * cp, sy * cp, -sp])
        right = np.array([sy, -cy, 0.0])
        down = np.cross(fwd, right)
        return np.stack([right, down, fwd], axis=1)

    def T_world_cam(self, right: bool = False) -> np.ndarray:
        R = self.R_world_cam()
        c = np.array([self.x, self.y, self.height]) + (self.baseline * R[:, 0] if right else 0.0)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = c
        return T

    def rig(self) -> StereoRig:
        w, h = self.size
        return StereoRig.from_rectified(self.focal_px, (w - 1) / 2.0, (h - 1) / 2.0, self.baseline, (w, h))


@dataclass(frozen=True)
class RoboCupScene:
    """A rendered stereo view with its ground truth.

    Attributes
    ----------
    left, right : (H, W, 3) uint8
        Rectified RGB images.
    rig : StereoRig
    T_world_cam : (4, 4) float64
        Left camera pose.
    ball_world : (3,) float64
        Ball centre (world, m).
    ball_cam : (3,) float64
        Ball centre in the left camera frame (m); ``ball_cam[2]`` is its depth Z.
    ball_uv : (2,) float64
        Projection of the ball centre in the left image (px).
    ball_box_uv : (4,) float64
        (min_u, max_u, min_v, max_v) of the ball's silhouette in the left image, NaN if not visible.
    lines_uv : (N, 2, 2) float64
        Visible parts of the white centre lines in the left image, each (start, end) with start
        the end nearer the top (smaller v).
    lines_index : (N,) int64
        Index of each visible line in ``FieldSpec.line_segments()``.
    """

    left: np.ndarray
    right: np.ndarray
    rig: StereoRig
    T_world_cam: np.ndarray
    ball_world: np.ndarray
    ball_cam: np.ndarray
    ball_uv: np.ndarray
    ball_box_uv: np.ndarray
    lines_uv: np.ndarray
    lines_index: np.ndarray
    extra: dict = field(default_factory=dict)


def _seg_distance(px, py, segs):
    """Min distance (m) of points (px, py) to the segments (N, 2, 2)."""
    best = np.full(px.shape, np.inf)
    for (ax, ay), (bx, by) in segs:
        dx, dy = bx - ax, by - ay
        ll = dx * dx + dy * dy
        t = np.clip(((px - ax) * dx + (py - ay) * dy) / ll, 0.0, 1.0)
        d = np.hypot(px - (ax + t * dx), py - (ay + t * dy))
        np.minimum(best, d, out=best)
    return best


def _carpet_texture(px, py, rng_phase):
    a = rng_phase
    return (np.sin(px * 7.1 + a[0]) * np.sin(py * 5.3 + a[1]) + 0.5 * np.sin(px * 23.0 + py * 17.0 + a[2]))


def _render(cam: FieldCamera, spec: FieldSpec, ball_xy, T_world_cam, supersample, phase):
    w, h = cam.size
    ss = supersample
    f = cam.focal_px
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    us = (np.arange(w * ss) + 0.5) / ss - 0.5
    vs = (np.arange(h * ss) + 0.5) / ss - 0.5
    U, V = np.meshgrid(us, vs)
    R = T_world_cam[:3, :3]
    C = T_world_cam[:3, 3]
    dc = np.stack([(U - cx) / f, (V - cy) / f, np.ones_like(U)], axis=-1)
    d = dc @ R.T  # world ray directions
    img = np.empty(U.shape + (3,), np.float64)
    img[:] = WALL_RGB
    t_best = np.full(U.shape, np.inf)
    # ground
    dz = d[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tg = np.where(dz < -1e-9, -C[2] / dz, np.inf)
    gx = C[0] + tg * d[..., 0]
    gy = C[1] + tg * d[..., 1]
    hit_g = np.isfinite(tg)
    t_best = np.where(hit_g, tg, t_best)
    L, W = spec.length / 2.0, spec.width / 2.0
    on_carpet = hit_g & (np.abs(gx) <= L + spec.border) & (np.abs(gy) <= W + spec.border)
    tex = _carpet_texture(np.where(hit_g, gx, 0.0), np.where(hit_g, gy, 0.0), phase)
    carpet = np.asarray(CARPET_RGB)[None, None, :] * (1.0 + 0.06 * tex[..., None])
    img = np.where(hit_g[..., None], np.asarray(FLOOR_RGB), img)
    img = np.where(on_carpet[..., None], carpet, img)
    segs = spec.line_segments()
    near = on_carpet & ((np.abs(np.abs(gx) - L) <= spec.line_width) | (np.abs(np.abs(gy) - W) <= spec.line_width)
                        | (np.abs(gx) <= spec.line_width) | (np.abs(np.abs(gx) - (L - spec.penalty_depth / 2.0))
                                                             <= spec.penalty_depth / 2.0 + spec.line_width))
    on_line = np.zeros_like(near)
    on_line[near] = _seg_distance(gx[near], gy[near], segs) <= spec.line_width / 2.0
    img = np.where(on_line[..., None], np.asarray(LINE_RGB), img)
    # goals: vertical rectangles in the planes X = +-L
    for sx, rgb in ((1.0, YELLOW_RGB), (-1.0, BLUE_RGB)):
        with np.errstate(divide="ignore", invalid="ignore"):
            tq = (sx * L - C[0]) / d[..., 0]
        qy = C[1] + tq * d[..., 1]
        qz = C[2] + tq * d[..., 2]
        hit = (tq > 0) & (np.abs(qy) <= spec.goal_width / 2.0) & (qz >= 0) & (qz <= spec.goal_height) & (tq < t_best)
        t_best = np.where(hit, tq, t_best)
        img = np.where(hit[..., None], np.asarray(rgb), img)
    # ball
    bc = np.array([ball_xy[0], ball_xy[1], spec.ball_radius])
    oc = C - bc
    bq = d @ oc
    dd = np.einsum("...i,...i->...", d, d)
    disc = bq * bq - dd * (oc @ oc - spec.ball_radius ** 2)
    with np.errstate(invalid="ignore"):
        tb = (-bq - np.sqrt(np.maximum(disc, 0.0))) / dd
    hit_b = (disc >= 0) & (tb > 0) & (tb < t_best)
    pts = C + tb[..., None] * d
    n = (pts - bc) / spec.ball_radius
    light = np.array([0.3, 0.2, 0.93])
    light /= np.linalg.norm(light)
    shade = 0.65 + 0.35 * np.clip(n @ light, 0.0, 1.0)
    img = np.where(hit_b[..., None], np.asarray(BALL_RGB) * shade[..., None], img)
    img = img.reshape(h, ss, w, ss, 3).mean(axis=(1, 3))
    return img, hit_b, U, V


def _project(T_world_cam, f, cx, cy, pts):
    T_cam_world = np.linalg.inv(T_world_cam)
    pc = pts @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    return pc, np.stack([f * pc[..., 0] / pc[..., 2] + cx, f * pc[..., 1] / pc[..., 2] + cy], axis=-1)


def visible_lines(cam: FieldCamera, spec: FieldSpec, T_world_cam=None, margin: float = 0.0, samples: int = 4000):
    """Visible parts of the field's centre lines in the camera image.

    A line's visible part is the longest run of its centre line that is in front of the camera,
    inside the image (by ``margin`` px) with the stripe's whole horizontal cross-section inside the
    row, and not inside another white line (junctions and crossings are cut out, where no
    green-white-green segment exists).

    Parameters
    ----------
    cam : FieldCamera
        Intrinsics (ideal pinhole, principal point at the image centre) and image size.
    spec : FieldSpec
        Field geometry (metres).
    T_world_cam : (4, 4) array_like, optional
        Camera pose in the field frame; ``cam.T_world_cam()`` (the left camera) when None.
    margin : float
        Pixels to keep from the image border.
    samples : int
        Points sampled along each centre line.

    Returns
    -------
    lines_uv : (N, 2, 2) float64
        (start, end) with start the end of smaller v.
    index : (N,) int64
        Index into ``spec.line_segments()``.
    """
    T = cam.T_world_cam() if T_world_cam is None else T_world_cam
    w, h = cam.size
    f, cx, cy = cam.focal_px, (w - 1) / 2.0, (h - 1) / 2.0
    out, idx = [], []
    s = np.linspace(0.0, 1.0, samples)
    segs = spec.line_segments()
    for k, (a, b) in enumerate(segs):
        p = np.zeros((samples, 3))
        p[:, 0] = a[0] + s * (b[0] - a[0])
        p[:, 1] = a[1] + s * (b[1] - a[1])
        pc, uv = _project(T, f, cx, cy, p)
        ok = (pc[:, 2] > 0.05) & (uv[:, 0] >= margin) & (uv[:, 0] <= w - 1 - margin) & (uv[:, 1] >= margin) & (
            uv[:, 1] <= h - 1 - margin)
        # the green-white-green cross-section of the stripe must fit in the row
        dirw = (b - a) / np.linalg.norm(b - a)
        perp = np.array([-dirw[1], dirw[0], 0.0]) * spec.line_width / 2.0
        _, uvp = _project(T, f, cx, cy, p + perp)
        _, uvm = _project(T, f, cx, cy, p - perp)
        dimg = uv[-1] - uv[0]
        dimg = dimg / max(np.linalg.norm(dimg), 1e-12)
        e = uvp - uvm
        run = np.abs(e[:, 0] * dimg[1] - e[:, 1] * dimg[0]) / max(abs(dimg[1]), 1e-6)
        ok &= (uv[:, 0] - run / 2.0 >= 1.0) & (uv[:, 0] + run / 2.0 <= w - 2.0)
        others = np.delete(segs, k, axis=0)
        free = _seg_distance(p[:, 0], p[:, 1], others) > spec.line_width / 2.0  # not inside a crossing line
        ok &= free
        if ok.sum() < 2:
            continue
        # longest contiguous run of visible, free samples
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
        starts, stops = edges[0::2], edges[1::2]
        j = int(np.argmax(stops - starts))
        sel = uv[starts[j]:stops[j]]
        e0, e1 = sel[0], sel[-1]
        if e0[1] > e1[1]:
            e0, e1 = e1, e0
        out.append([e0, e1])
        idx.append(k)
    return np.asarray(out, np.float64).reshape(-1, 2, 2), np.asarray(idx, np.int64)


def render_field(camera: FieldCamera | None = None, ball_xy=(1.0, 0.0), spec: FieldSpec | None = None, *,
                 supersample: int = 2, noise_sigma: float = 2.0, seed: int = 0) -> RoboCupScene:
    """Render the field by the rectified stereo rig and return images with ground truth.

    Parameters
    ----------
    camera : FieldCamera
        Left camera pose, intrinsics and baseline.
    ball_xy : (2,) float
        Ball position on the carpet (world X, Y in metres).
    spec : FieldSpec
    supersample : int
        Rays per pixel per axis (1..4).
    noise_sigma : float
        Gaussian noise (grey levels) added to each channel.
    seed : int
        Seeds the noise and the carpet texture.

    Returns
    -------
    RoboCupScene
    """
    cam = camera or FieldCamera()
    spec = spec or FieldSpec()
    if not 1 <= supersample <= 4:
        raise InputError(f"supersample must be in 1..4; got {supersample}")
    if noise_sigma < 0:
        raise InputError(f"noise_sigma must be >= 0; got {noise_sigma}")
    ball_xy = np.asarray(ball_xy, np.float64).ravel()
    if ball_xy.shape != (2,) or not np.all(np.isfinite(ball_xy)):
        raise InputError(f"ball_xy must be two finite numbers (X, Y) in metres; got {ball_xy.tolist()}")
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, 3)
    T_l = cam.T_world_cam()
    T_r = cam.T_world_cam(right=True)
    imgs = []
    hit_left = None
    for T in (T_l, T_r):
        img, hit_b, U, V = _render(cam, spec, ball_xy, T, supersample, phase)
        if hit_left is None:
            hit_left = (hit_b, U, V)
        img = img + rng.normal(0.0, noise_sigma, img.shape) if noise_sigma > 0 else img
        imgs.append(np.clip(np.rint(img), 0, 255).astype(np.uint8))
    w, h = cam.size
    f, cx, cy = cam.focal_px, (w - 1) / 2.0, (h - 1) / 2.0
    bw = np.array([ball_xy[0], ball_xy[1], spec.ball_radius])
    bcam, buv = _project(T_l, f, cx, cy, bw[None])
    hb, U, V = hit_left
    if hb.any():
        box = np.array([U[hb].min(), U[hb].max(), V[hb].min(), V[hb].max()])
    else:
        box = np.full(4, np.nan)
    lines_uv, idx = visible_lines(cam, spec, T_l)
    return RoboCupScene(imgs[0], imgs[1], cam.rig(), T_l, bw, bcam[0], buv[0], box, lines_uv, idx,
                        {"spec": spec, "camera": cam})
