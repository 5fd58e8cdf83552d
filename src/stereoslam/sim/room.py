"""A textured box room and an exact ray-caster of a rectified stereo rig inside it.

The scene is Kalomiros and Lygouras's experiment in software: a 5.5 x 4.2 m room (2.5 m high by default) with
textured walls, floor and ceiling, a few pieces of furniture (axis-aligned boxes standing on the
floor) and posters (high-texture rectangles on the walls, so that corners exist where a real
room has them).

World frame: ``x`` in ``[0, W]``, ``y`` in ``[0, D]`` on the floor, ``z`` in ``[0, Hc]`` up, origin
at a floor corner. Camera frame: OpenCV (``x`` right, ``y`` down, ``z`` forward).

Image formation (exact definitions)
-----------------------------------
* Geometry: each pixel centre ``(u, v)`` casts the ray ``o + t R ((u - cx)/f, (v - cy)/f, 1)``;
  the nearest hit (room walls from inside, box faces from outside; slab method, float64) gives
  ``depth = t`` (camera ``z``) and the disparity ``d = f B / depth`` (float64, stored float32).
* Albedo: bilinear lookup in a trilinearly blended mipmap (2x2 box pyramid) of the surface's
  texture; mirrored-repeat tiling on walls/boxes, clamped on posters. The level is
  ``max(0, log2(z / f * k / sqrt(|cos(incidence)|)) + blur)`` with ``k`` texels per metre
  and ``blur`` (default 0.75 octave) standing for the lens blur. Albedo is view-independent
  (Lambertian, uniform light), so the left and right images of a point agree.
* Anti-aliasing: ``supersample = s`` averages ``s x s`` rays on a regular sub-pixel grid, each
  filtering the texture at the whole pixel's footprint (edges and texture anti-aliased, no
  detail beyond the pixel rate added).
* Grey level: ``clip(round(255 * exposure * gain * vignette(u, v) * albedo + noise), 0, 255)``
  with ``gain = 1`` on the left and ``gain_right`` on the right, ``vignette = 1 - vignetting *
  (1 - cos^4(alpha))`` and ``noise ~ N(0, noise_sigma^2)`` grey levels, independent per pixel,
  seeded by ``noise_seed``.

Surface gains: walls 1.0, floor 0.85, ceiling 1.15, furniture 0.95, posters 1.0.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping and
   localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J. Reconfigurable
   Computing 2010). The room they mapped with a stereo rig is the scene rendered here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_choice, check_float, check_int, check_transform
from stereoslam.camera.model import StereoRig
from stereoslam.errors import ConfigError, InputError
from stereoslam.sim.textures import TEXTURE_NAMES, build_mipmaps, make_texture

DEFAULT_POSTERS = (
    "camera", "astronaut", "mondrian", "coffee", "text", "chelsea", "checker", "coins",
    "rocket", "page", "hubble", "clock",
)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box (a piece of furniture), ``lo`` and ``hi`` corners in world metres."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    texture: str = "wood"

    def __post_init__(self):
        lo, hi = tuple(self.lo), tuple(self.hi)
        if len(lo) != 3 or len(hi) != 3:
            raise ConfigError(f"box corners must be (x, y, z); got {self.lo} and {self.hi}")
        lo = tuple(check_float(f"box lo {ax} (m)", x) for ax, x in zip("xyz", lo, strict=True))
        hi = tuple(check_float(f"box hi {ax} (m), which must exceed lo {ax},", h, low, lo_open=True)
                   for ax, h, low in zip("xyz", hi, lo, strict=True))
        check_choice("box texture", self.texture, TEXTURE_NAMES)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)


DEFAULT_BOXES = (
    Box((0.15, 0.40, 0.0), (0.65, 1.60, 0.90), "wood"),  # cabinet along the west wall
    Box((1.80, 0.12, 0.0), (2.70, 0.55, 1.20), "carpet"),  # shelf along the south wall
    Box((3.60, 3.60, 0.0), (4.80, 4.05, 0.75), "tiles"),  # sideboard along the north wall
    Box((4.95, 0.30, 0.0), (5.35, 0.70, 0.50), "fbm"),  # crate in the south-east corner
    Box((0.30, 3.40, 0.0), (0.80, 3.90, 1.60), "wood"),  # tall cupboard in the north-west corner
)


@dataclass(frozen=True)
class RoomConfig:
    """The room: size, furniture, textures and posters.

    Attributes
    ----------
    size : (float, float, float)
        ``(W, D, Hc)`` in metres: floor ``[0, W] x [0, D]``, ceiling at ``Hc``.
    boxes : tuple of Box
        Furniture; must lie inside the room.
    wall_textures : (str, str, str, str)
        Textures of the walls ``x = 0``, ``x = W``, ``y = 0``, ``y = D``.
    floor_texture, ceiling_texture : str
    tile_m : float
        Side in metres of one texture tile on walls, floor, ceiling and boxes.
    texture_scale : float
        Multiplies ``tile_m`` (2 = textures twice as large on the surfaces).
    n_posters : int
        Posters placed at random (seeded) on the walls, without overlap.
    poster_width : (float, float)
        Range of poster widths in metres; heights are ``width * U(0.7, 1.3)``.
    poster_textures : tuple of str
        Textures used by the posters, in turn.
    texture_size : int
        Texture side in texels (power of two).
    contrast : float
        Standard deviation of every texture's albedo (mean 0.5).
    """

    size: tuple[float, float, float] = (5.5, 4.2, 2.5)
    boxes: tuple[Box, ...] = DEFAULT_BOXES
    wall_textures: tuple[str, str, str, str] = ("brick", "grass", "fbm", "brick")
    floor_texture: str = "gravel"
    ceiling_texture: str = "plaster"
    tile_m: float = 1.0
    texture_scale: float = 1.0
    n_posters: int = 10
    poster_width: tuple[float, float] = (0.45, 0.9)
    poster_textures: tuple[str, ...] = DEFAULT_POSTERS
    texture_size: int = 512
    contrast: float = 0.18

    def __post_init__(self):
        try:
            size = tuple(self.size)
        except TypeError as exc:
            raise ConfigError(f"room size must be (W, D, H) metres; got {self.size!r}") from exc
        if len(size) != 3:
            raise ConfigError(f"room size must be three positive numbers (W, D, H) in metres; got {self.size!r}")
        size = tuple(check_float(f"room size {ax} (m)", s, 0.0, lo_open=True)
                     for ax, s in zip("WDH", size, strict=True))
        object.__setattr__(self, "size", size)
        boxes = tuple(self.boxes)
        for b in boxes:
            if not isinstance(b, Box):
                raise ConfigError(f"boxes must be Box instances; got {type(b).__name__}")
            if min(b.lo) < 0 or any(h > s for h, s in zip(b.hi, size, strict=True)):
                raise ConfigError(f"box {b.lo}..{b.hi} does not fit inside the room {size}")
        object.__setattr__(self, "boxes", boxes)
        if len(self.wall_textures) != 4:
            raise ConfigError(f"wall_textures needs 4 names (x=0, x=W, y=0, y=D); got {len(self.wall_textures)}")
        for i, name in enumerate(self.wall_textures):
            check_choice(f"wall_textures[{i}]", name, TEXTURE_NAMES)
        check_choice("floor_texture", self.floor_texture, TEXTURE_NAMES)
        check_choice("ceiling_texture", self.ceiling_texture, TEXTURE_NAMES)
        for i, name in enumerate(self.poster_textures):
            check_choice(f"poster_textures[{i}]", name, TEXTURE_NAMES)
        check_float("tile_m", self.tile_m, 0.0, lo_open=True)
        check_float("texture_scale", self.texture_scale, 0.0, lo_open=True)
        check_int("n_posters", self.n_posters, 0)
        if self.n_posters and not self.poster_textures:
            raise ConfigError("posters need at least one poster texture")
        if len(self.poster_width) != 2:
            raise ConfigError(f"poster_width must be (min, max) metres; got {self.poster_width!r}")
        w0 = check_float("poster_width min (m)", self.poster_width[0], 0.0, lo_open=True)
        check_float("poster_width max (m), between min and the room side - 0.2,", self.poster_width[1], w0,
                    min(size[:2]) - 0.2)
        ts = check_int("texture_size", self.texture_size, 16)
        if ts & (ts - 1):
            raise ConfigError(f"texture_size must be a power of two >= 16; got {self.texture_size}")
        check_float("contrast", self.contrast, 0.0, 0.5, lo_open=True)


@dataclass
class RenderedFrame:
    """One rendered stereo frame with exact ground truth.

    Attributes
    ----------
    left, right : (H, W) uint8
        Rectified grey images.
    depth : (H, W) float32
        Left-camera depth ``z`` in metres (every pixel hits a surface: no NaN).
    disparity : (H, W) float32
        Left-referenced disparity ``f B / depth`` in pixels (``x_right = x_left - d``).
    T_world_cam : (4, 4) float64
        Pose of the left camera.
    depth_right : (H, W) float32
        Right-camera depth.
    nonocc : (H, W) bool
        Left pixels whose surface point the right camera also sees (inside its image).
    face : (H, W) int16
        Surface index hit by each left pixel (see :mod:`stereoslam.sim._kernels`).
    rig : StereoRig
        The rig it was rendered with.
    albedo : (2, H, W) float32 or None
        Left and right albedo in ``[0, 1]`` before exposure, gain, vignetting and noise (only
        with ``render(..., keep_albedo=True)``).
    """

    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray
    disparity: np.ndarray
    T_world_cam: np.ndarray
    depth_right: np.ndarray | None = None
    nonocc: np.ndarray | None = None
    face: np.ndarray | None = None
    rig: StereoRig | None = None
    albedo: np.ndarray | None = None


@dataclass(frozen=True)
class Poster:
    """A rectangle on wall ``wall`` (0..3); ``origin`` its top-left corner seen from inside."""

    wall: int
    origin: tuple[float, float, float]
    width: float
    height: float
    texture: str


def default_rig(size=(320, 240), baseline: float = 0.12, hfov_deg: float | None = None) -> StereoRig:
    """The simulated rectified rig: ``f = 0.78125 * W`` (250 px at 320 wide: horizontal FOV
    65.2 deg), principal point at the image centre ``((W-1)/2, (H-1)/2)``, ``baseline`` metres.

    Parameters
    ----------
    size : (int, int)
        ``(width, height)`` in pixels.
    baseline : float
        Metres, > 0.
    hfov_deg : float, optional
        Horizontal field of view instead of the default focal length.

    Returns
    -------
    StereoRig
        Rectified, undistorted, both cameras at ``size``; ``T_right_left`` a pure
        ``-baseline`` shift along ``x``.

    Raises
    ------
    InputError
        ``size`` is not two positive integers, ``baseline <= 0`` or ``hfov_deg`` outside
        ``(1, 179)``.
    """
    try:
        w, h = (int(s) for s in size)
    except (TypeError, ValueError) as exc:
        raise InputError(f"size must be (width, height) pixels; got {size!r}") from exc
    if w <= 0 or h <= 0 or (w, h) != tuple(size):
        raise InputError(f"image size must be two positive integers (width, height); got {size!r}")
    if not np.isfinite(baseline) or baseline <= 0:
        raise InputError(f"stereo baseline must be positive; got {baseline} m")
    if hfov_deg is None:
        f = 0.78125 * w
    else:
        if not 1 < hfov_deg < 179:
            raise InputError(f"hfov_deg must be in (1, 179); got {hfov_deg}")
        f = 0.5 * w / np.tan(np.radians(hfov_deg) / 2)
    return StereoRig.from_rectified(f, (w - 1) / 2, (h - 1) / 2, baseline, (w, h))


def _face_frame(axis: int, fwd_sign: float, lo, hi):
    """Origin, right and down unit vectors of a face looked at along ``fwd_sign * e_axis``."""
    ez = np.array([0.0, 0.0, 1.0])
    if axis == 2:
        right = np.array([1.0, 0.0, 0.0])
        down = np.array([0.0, -1.0, 0.0]) if fwd_sign < 0 else np.array([0.0, 1.0, 0.0])
    else:
        fwd = np.zeros(3)
        fwd[axis] = fwd_sign
        right = np.cross(fwd, ez)
        down = -ez
    origin = np.where((right + down) > 0, lo, hi).astype(np.float64)
    return origin, right, down


class RoomScene:
    """The textured room, ready to render (see the module docstring for the exact model).

    Parameters
    ----------
    config : RoomConfig, optional
    seed : int
        Seeds the procedural textures and the poster layout; same seed, same bytes.

    Attributes
    ----------
    room : (3,) float64
        ``(W, D, Hc)`` in metres.
    boxes : (n_boxes, 7) float64
        Furniture rows ``lo (3), hi (3), box id``.
    posters : list of Poster
        The poster layout drawn from ``seed``.
    texture_names : tuple of str
        Textures in the mipmap buffer, in index order.

    Examples
    --------
    >>> from stereoslam.sim.paths import make_path
    >>> scene = RoomScene(seed=0)
    >>> rig = default_rig((64, 48))
    >>> fr = scene.render(make_path("circle", n_frames=1).T_world_cam()[0], rig)
    >>> fr.left.shape, fr.left.dtype.name, bool(np.all(fr.depth > 0))
    ((48, 64), 'uint8', True)
    """

    def __init__(self, config: RoomConfig | None = None, seed: int = 0):
        self.config = RoomConfig() if config is None else config
        if not isinstance(self.config, RoomConfig):
            raise InputError(f"config must be a RoomConfig; got {type(self.config).__name__}")
        if int(seed) != seed or seed < 0:
            raise InputError(f"seed must be a non-negative integer; got {seed}")
        self.seed = int(seed)
        cfg = self.config
        W, D, Hc = cfg.size
        rng = np.random.default_rng([self.seed, 6006])
        self.posters = self._place_posters(rng)
        names: list[str] = []

        def tex_id(name):
            if name not in names:
                names.append(name)
            return names.index(name)

        S = int(cfg.texture_size)
        k_tile = S / (cfg.tile_m * cfg.texture_scale)
        n_faces = 6 + 6 * len(cfg.boxes)
        face_geom = np.zeros((n_faces, 11))
        face_tex = np.zeros(n_faces, np.int64)
        face_gain = np.zeros(n_faces, np.float32)
        room_lo, room_hi = np.zeros(3), np.array([W, D, Hc])
        surf = [*cfg.wall_textures, cfg.floor_texture, cfg.ceiling_texture]
        gains = [1.0, 1.0, 1.0, 1.0, 0.85, 1.15]
        for fi in range(6):
            a, s = fi // 2, fi % 2
            lo, hi = room_lo.copy(), room_hi.copy()
            lo[a] = hi[a] = room_hi[a] if s else 0.0
            o, r, dn = _face_frame(a, 1.0 if s else -1.0, lo, hi)  # seen from inside
            face_geom[fi] = [*o, *r, *dn, k_tile, k_tile]
            face_tex[fi] = tex_id(surf[fi])
            face_gain[fi] = gains[fi]
        boxes = np.zeros((len(cfg.boxes), 7))  # lo, hi, box id
        for b, box in enumerate(cfg.boxes):
            boxes[b] = [*box.lo, *box.hi, b]
            for k in range(6):
                a, s = k // 2, k % 2
                lo, hi = np.array(box.lo), np.array(box.hi)
                lo[a] = hi[a] = hi[a] if s else lo[a]
                o, r, dn = _face_frame(a, -1.0 if s else 1.0, lo, hi)  # seen from outside
                fi = 6 + 6 * b + k
                face_geom[fi] = [*o, *r, *dn, k_tile, k_tile]
                face_tex[fi] = tex_id(box.texture)
                face_gain[fi] = 0.95
        n_dec = len(self.posters)
        dec_geom = np.zeros((n_dec, 11))
        dec_face = np.zeros(n_dec, np.int64)
        dec_tex = np.zeros(n_dec, np.int64)
        dec_gain = np.ones(n_dec, np.float32)
        for j, p in enumerate(self.posters):
            r, dn = face_geom[p.wall, 3:6], face_geom[p.wall, 6:9]
            dec_geom[j] = [*p.origin, *r, *dn, S / p.width, S / p.height]
            dec_face[j] = p.wall
            dec_tex[j] = tex_id(p.texture)
        self.texture_names = tuple(names)
        textures = [make_texture(n, S, seed=self.seed, contrast=cfg.contrast) for n in names]
        self._buf, self._offsets, self._n_levels = build_mipmaps(textures)
        self._tex_size = S
        self.room = np.array([W, D, Hc], dtype=np.float64)
        self.boxes = boxes
        self.face_geom, self.face_tex, self.face_gain = face_geom, face_tex, face_gain
        self.dec_geom, self.dec_face, self.dec_tex, self.dec_gain = dec_geom, dec_face, dec_tex, dec_gain

    # ------------------------------------------------------------------------------------------
    def _place_posters(self, rng) -> list[Poster]:
        cfg = self.config
        W, D, Hc = cfg.size
        lengths = np.array([D, D, W, W])
        posters: list[Poster] = []
        spans: dict[int, list] = {0: [], 1: [], 2: [], 3: []}
        order = list(cfg.poster_textures)
        for i in range(int(cfg.n_posters)):
            for _ in range(200):
                wall = int(rng.choice(4, p=lengths / lengths.sum()))
                w = rng.uniform(*cfg.poster_width)
                h = min(w * rng.uniform(0.7, 1.3), Hc - 0.3)
                L = lengths[wall]
                if w > L - 0.2:
                    continue
                a0 = rng.uniform(0.1, L - 0.1 - w)  # distance along the wall's "right" direction
                zb = rng.uniform(0.05, max(0.06, min(1.5, Hc - 0.1 - h)))
                rect = (a0 - 0.05, a0 + w + 0.05, zb - 0.05, zb + h + 0.05)
                if any(r[0] < rect[1] and rect[0] < r[1] and r[2] < rect[3] and rect[2] < r[3]
                       for r in spans[wall]):
                    continue
                spans[wall].append(rect)
                origin = self._wall_point(wall, a0, zb + h)
                posters.append(Poster(wall, origin, float(w), float(h), order[i % len(order)]))
                break
        return posters

    def _wall_point(self, wall: int, along: float, z: float) -> tuple[float, float, float]:
        """World point at ``along`` metres in the wall's right direction from its left edge."""
        W, D, _ = self.config.size
        if wall == 0:  # x = 0, right = +y
            return (0.0, along, z)
        if wall == 1:  # x = W, right = -y
            return (W, D - along, z)
        if wall == 2:  # y = 0, right = -x
            return (W - along, 0.0, z)
        return (along, D, z)  # y = D, right = +x

    def free_space(self, point, clearance: float = 0.0) -> bool:
        """True when ``point`` (world, metres) lies inside the room and outside every box, by at
        least ``clearance`` metres."""
        p = np.asarray(point, dtype=np.float64)
        if np.any(p <= clearance) or np.any(p >= self.room - clearance):
            return False
        for b in self.boxes:
            if np.all(p > b[:3] - clearance) and np.all(p < b[3:6] + clearance):
                return False
        return True

    def check_poses(self, T_world_cam, rig: StereoRig) -> None:
        """Raise :class:`InputError` naming the first of the ``(N, 4, 4)`` left-camera poses
        whose left or right camera centre is outside the room or inside furniture."""
        T = np.asarray(T_world_cam, dtype=np.float64)
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise InputError(f"poses must have shape (N, 4, 4); got {T.shape}")
        for side, o in (("left", T[:, :3, 3]), ("right", T[:, :3, 3] + T[:, :3, 0] * rig.baseline)):
            bad = np.any(o <= 0, axis=1) | np.any(o >= self.room, axis=1)
            for b in self.boxes:
                bad |= np.all(o > b[:3], axis=1) & np.all(o < b[3:6], axis=1)
            if np.any(bad):
                i = int(np.argmax(bad))
                raise InputError(
                    f"frame {i}: {side} camera centre {np.round(o[i], 4).tolist()} is outside the room "
                    f"[0, {self.room[0]}] x [0, {self.room[1]}] x [0, {self.room[2]}] or inside furniture"
                )

    def boxes_in_view(self, R_world_cam, origins, rig: StereoRig) -> np.ndarray:
        """Rows of :attr:`boxes` that may be seen by a camera with rotation ``R_world_cam`` at
        any of ``origins`` (frustum culling: a box is dropped only when all 8 corners lie
        outside one frustum plane of every camera, so no visible box is ever dropped)."""
        if self.boxes.shape[0] == 0:
            return self.boxes
        w, h = rig.size
        f, cx, cy = rig.f, rig.cx, rig.cy
        lo, hi = self.boxes[:, :3], self.boxes[:, 3:6]
        sel = np.array([[(i >> k) & 1 for k in range(3)] for i in range(8)], dtype=bool)
        corners = np.where(sel[None], hi[:, None, :], lo[:, None, :])  # (nb, 8, 3)
        a0, a1 = (-0.5 - cx) / f, (w - 0.5 - cx) / f
        b0, b1 = (-0.5 - cy) / f, (h - 0.5 - cy) / f
        keep = np.zeros(self.boxes.shape[0], bool)
        for o in np.atleast_2d(origins):
            pc = (corners - o) @ R_world_cam  # camera coordinates
            x, y, z = pc[..., 0], pc[..., 1], pc[..., 2]
            planes = (z, x - a0 * z, a1 * z - x, y - b0 * z, b1 * z - y)
            culled = np.zeros_like(keep)
            for q in planes:
                culled |= np.all(q < 0, axis=1)
            keep |= ~culled
        return np.ascontiguousarray(self.boxes[keep])

    def _check_camera(self, T_world_cam, rig):
        T = check_transform(T_world_cam, "T_world_cam")
        if not isinstance(rig, StereoRig):
            raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
        if not rig.rectified:
            raise InputError("the simulator renders a rectified rig; got rectified=False")
        if rig.doffs != 0:  # the renderer casts both views through the left principal point
            raise InputError(f"the simulator renders equal principal points (doffs 0); got doffs {rig.doffs:g} px")
        if rig.baseline <= 0:
            raise InputError(f"stereo baseline must be positive; got {rig.baseline} m")
        o_left = T[:3, 3]
        o_right = o_left + T[:3, 0] * rig.baseline
        for name, o in (("left", o_left), ("right", o_right)):
            if not self.free_space(o):
                raise InputError(
                    f"{name} camera centre {np.round(o, 4).tolist()} is outside the room "
                    f"[0, {self.room[0]}] x [0, {self.room[1]}] x [0, {self.room[2]}] or inside furniture"
                )
        return T, o_left, o_right

    def render(
        self,
        T_world_cam,
        rig: StereoRig,
        noise_sigma: float = 0.0,
        supersample: int = 1,
        *,
        exposure: float = 1.0,
        vignetting: float = 0.0,
        gain_right: float = 1.0,
        noise_seed: int | None = 0,
        with_nonocc: bool = True,
        keep_albedo: bool = False,
        blur: float = 0.75,
    ) -> RenderedFrame:
        """Render the stereo pair seen by ``rig`` with its left camera at ``T_world_cam``.

        Parameters
        ----------
        T_world_cam : (4, 4) array_like
            Left-camera pose (camera to world).
        rig : StereoRig
            Rectified rig (:func:`default_rig`); the right camera sits ``baseline`` metres along
            the left camera's ``x``.
        noise_sigma : float
            Gaussian pixel noise in grey levels (0 = none).
        supersample : int
            ``s x s`` rays per pixel for anti-aliasing (1 = one ray through the centre).
        exposure : float
            Multiplies both images (an exposure change between frames).
        vignetting : float
            In ``[0, 1]``: strength of the ``cos^4`` fall-off (0 = none, 1 = full cos^4).
        gain_right : float
            Multiplies the right image only (left/right gain mismatch).
        noise_seed : int, sequence of int, or None
            Seed of the noise for ``numpy.random.default_rng`` (same seed, same bytes); None
            draws fresh entropy.
        with_nonocc : bool
            Compute :attr:`RenderedFrame.nonocc` (one more ray per pixel).
        blur : float
            Texture blur in octaves added to the mip level (>= 0; the lens's blur). 0.75 keeps
            the images sharp while making linear interpolation between pixels nearly exact.
        keep_albedo : bool
            Also return the float albedo of both views as ``frame.albedo`` ``(2, H, W)``.

        Returns
        -------
        RenderedFrame

        Raises
        ------
        InputError
            A camera centre outside the room or inside furniture, a rig that is not rectified,
            or a parameter out of range.
        """
        from stereoslam.sim import _kernels as K

        T, o_left, o_right = self._check_camera(T_world_cam, rig)
        if int(supersample) != supersample or not 1 <= supersample <= 8:
            raise InputError(f"supersample must be an integer in 1..8; got {supersample}")
        for name, val in (("noise_sigma", noise_sigma), ("exposure", exposure), ("gain_right", gain_right)):
            if not np.isfinite(val) or val < 0 or (name != "noise_sigma" and val == 0):
                raise InputError(f"{name} must be {'>= 0' if name == 'noise_sigma' else '> 0'}; got {val}")
        if not np.isfinite(blur) or not 0 <= blur <= 8:
            raise InputError(f"blur must be in [0, 8] octaves; got {blur}")
        if not np.isfinite(vignetting) or not 0 <= vignetting <= 1:
            raise InputError(f"vignetting must be in [0, 1]; got {vignetting}")
        w, h = rig.size
        f, cx, cy, B = rig.f, rig.cx, rig.cy, rig.baseline
        R = np.ascontiguousarray(T[:3, :3])
        origins = np.ascontiguousarray(np.stack([o_left, o_right]))
        if noise_sigma > 0:
            rng = np.random.default_rng(noise_seed)
            noise = rng.standard_normal((2, h, w), dtype=np.float32) * np.float32(noise_sigma)
        else:
            noise = np.zeros((0, 0, 0), np.float32)
        img = np.empty((2, h, w), np.uint8)
        dep = np.empty((2, h, w), np.float32)
        fac = np.empty((2, h, w), np.int16)
        alb = np.empty((2, h, w), np.float32) if keep_albedo else np.zeros((0, 0, 0), np.float32)
        scales = np.array([exposure, exposure * gain_right], dtype=np.float64)
        boxes = self.boxes_in_view(R, origins, rig)
        nonocc = np.empty((h, w), np.bool_) if with_nonocc else np.zeros((0, 0), np.bool_)
        K.render_pair(R, origins, f, cx, cy, int(supersample), float(blur), self.room, boxes,
                      self.face_geom, self.face_tex, self.face_gain, self.dec_geom, self.dec_face,
                      self.dec_tex, self.dec_gain, self._buf, self._offsets, self._n_levels,
                      self._tex_size, scales, float(vignetting), noise, img, dep, fac, alb,
                      float(f * B), nonocc)
        depth = dep[0]
        disparity = (f * B / depth.astype(np.float64)).astype(np.float32)
        if not with_nonocc:
            nonocc = None
        return RenderedFrame(left=img[0], right=img[1], depth=depth, disparity=disparity,
                             T_world_cam=T.copy(), depth_right=dep[1], nonocc=nonocc,
                             face=fac[0], rig=rig, albedo=alb if keep_albedo else None)
