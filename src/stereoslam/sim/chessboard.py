"""Synthetic chessboard views seen by a known stereo rig, with exact ground truth.

Images are rendered *from the pixel side*: every sample point of every pixel is undistorted
into its viewing ray (:func:`stereoslam.camera.projection.undistort_points`), the ray is
intersected with the board plane and the checker colour at the hit point is averaged over the
pixel's ``supersample x supersample`` samples. The image therefore is exactly the one the camera
model predicts, and the true corner positions are the forward projections
(:func:`stereoslam.camera.projection.project_points`) of the board's inner corners.

Board frame: the inner corners lie at ``(i, j, 0) * square`` (see
:class:`stereoslam.camera.chessboard.BoardSpec`); the checker squares cover
``[-square, cols * square] x [-square, rows * square]`` and a white margin of
``margin_squares`` squares surrounds them, as on a printed target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_float, check_int, check_transform
from stereoslam.camera.chessboard import BoardSpec
from stereoslam.camera.model import Camera, StereoRig
from stereoslam.camera.projection import project_points, undistort_points
from stereoslam.errors import ConfigError, InputError


def synthetic_rig(size=(640, 480), seed: int = 0) -> StereoRig:
    """A plausible unrectified rig: different intrinsics per side, barrel distortion, a
    12 cm baseline with a small rotation (about 1.5 degrees) and small y/z offsets.

    Parameters
    ----------
    size : (int, int)
        Image ``(width, height)``.
    seed : int
        Perturbs every parameter a little (seed 0 gives the documented nominal values plus a
        fixed perturbation).

    Returns
    -------
    StereoRig
        Unrectified (``rectified=False``), both cameras at ``size``; ``T_right_left`` in metres.
    """
    import cv2

    w, h = int(size[0]), int(size[1])
    rng = np.random.default_rng(seed)
    f0 = 0.82 * w  # about 63 degrees horizontal field of view

    def cam(scale):
        fx = f0 * scale * (1 + rng.uniform(-0.01, 0.01))
        fy = fx * (1 + rng.uniform(-0.004, 0.004))
        cx = (w - 1) / 2 + rng.uniform(-0.02, 0.02) * w
        cy = (h - 1) / 2 + rng.uniform(-0.02, 0.02) * h
        dist = [-0.26 + rng.uniform(-0.02, 0.02), 0.08 + rng.uniform(-0.01, 0.01),
                rng.uniform(-8e-4, 8e-4), rng.uniform(-8e-4, 8e-4), -0.01]
        return Camera.from_intrinsics(fx, fy, cx, cy, (w, h), dist=dist)

    left, right = cam(1.0), cam(1.012)
    rvec = np.deg2rad(np.array([0.6, -1.2, 0.5]) + rng.uniform(-0.2, 0.2, 3))
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = [-0.12, 0.003 + rng.uniform(-1e-3, 1e-3), -0.002 + rng.uniform(-1e-3, 1e-3)]
    return StereoRig(left=left, right=right, T_right_left=T)


@dataclass(frozen=True)
class RenderConfig:
    """How a chessboard image is rendered.

    Attributes
    ----------
    supersample : int
        Samples per pixel along each axis (box-filter anti-aliasing).
    margin_squares : float
        White border around the checker, in squares.
    black, white, background : int
        Grey levels of the dark squares, light squares/border and everything off the board.
    blur_sigma : float
        Gaussian blur (pixels) applied after sampling, like a slightly defocused lens; 0 = none.
    noise_sigma : float
        Additive Gaussian noise, grey levels; 0 = none.
    """

    supersample: int = 3
    margin_squares: float = 1.0
    black: int = 30
    white: int = 225
    background: int = 110
    blur_sigma: float = 0.0
    noise_sigma: float = 0.0

    def __post_init__(self):
        check_int("supersample", self.supersample, 1, 8)
        check_float("margin_squares", self.margin_squares, 0.0)
        for name in ("black", "white", "background"):
            check_float(f"{name} (a grey level)", getattr(self, name), 0, 255)
        check_float("blur_sigma", self.blur_sigma, 0.0)
        check_float("noise_sigma", self.noise_sigma, 0.0)


_RAY_CACHE: dict = {}


def _sample_rays(camera: Camera, s: int) -> np.ndarray:
    """Undistorted normalised rays ``(H * s, W * s, 2)`` of every sample point of every pixel
    (sample ``(a, b)`` of pixel ``(u, v)`` sits at ``(u + (a + 0.5) / s - 0.5, v + ...)``).
    The last two cameras' rays are cached (float32: 3e-5 px at f = 500, far below the sampling
    step) because every view of one camera shares them."""
    key = (camera.K.tobytes(), camera.dist.tobytes(), camera.size, s)
    if key in _RAY_CACHE:
        return _RAY_CACHE[key]
    w, h = camera.size
    offs = (np.arange(s) + 0.5) / s - 0.5
    uu = (np.arange(w)[:, None] + offs[None, :]).ravel()
    vv = (np.arange(h)[:, None] + offs[None, :]).ravel()
    U, V = np.meshgrid(uu, vv)
    xy = undistort_points(camera, np.stack([U.ravel(), V.ravel()], axis=1)).reshape(h * s, w * s, 2)
    xy = xy.astype(np.float32)
    if len(_RAY_CACHE) >= 2:
        _RAY_CACHE.pop(next(iter(_RAY_CACHE)))
    _RAY_CACHE[key] = xy
    return xy


def render_chessboard(camera: Camera, T_cam_board, board: BoardSpec,
                      config: RenderConfig | None = None, rng=None) -> np.ndarray:
    """Render the board as ``camera`` sees it.

    Parameters
    ----------
    camera : Camera
    T_cam_board : (4, 4) array_like
        Takes board-frame points into the camera frame.
    board : BoardSpec
    config : RenderConfig, optional
    rng : numpy.random.Generator, optional
        Noise source (needed only when ``config.noise_sigma > 0``; default seed 0).

    Returns
    -------
    image : (H, W) uint8
    """
    import cv2

    cfg = config or RenderConfig()
    if not isinstance(camera, Camera):
        raise InputError(f"camera must be a Camera; got {type(camera).__name__}")
    if not isinstance(board, BoardSpec):
        raise InputError(f"board must be a BoardSpec; got {type(board).__name__}")
    T_cam_board = check_transform(T_cam_board, "T_cam_board")
    R_cb = T_cam_board[:3, :3]
    R_bc = R_cb.T
    o = -R_bc @ T_cam_board[:3, 3]  # camera centre in the board frame
    w, h = camera.size
    s = cfg.supersample
    sq = board.square
    lo_x, hi_x = -sq, board.cols * sq
    lo_y, hi_y = -sq, board.rows * sq
    m = cfg.margin_squares * sq
    acc = np.zeros((h, w), dtype=np.float64)
    rows_per_chunk = max(1, 200_000 // (w * s * s))
    for v0 in range(0, h, rows_per_chunk):
        v1 = min(h, v0 + rows_per_chunk)
        xy = _sample_rays(camera, s)[v0 * s : v1 * s].reshape(-1, 2).astype(np.float64)
        x, y = xy[:, 0], xy[:, 1]
        # ray direction R_bc @ (x, y, 1), written out (no BLAS call for an (N, 3) x (3, 3) product)
        rz = R_bc[2, 0] * x + R_bc[2, 1] * y + R_bc[2, 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            lam = -o[2] / rz
            X = o[0] + lam * (R_bc[0, 0] * x + R_bc[0, 1] * y + R_bc[0, 2])
            Y = o[1] + lam * (R_bc[1, 0] * x + R_bc[1, 1] * y + R_bc[1, 2])
        hit = np.isfinite(lam) & (lam > 0)
        val = np.full(len(xy), float(cfg.background))
        on_board = hit & (X >= lo_x - m) & (X <= hi_x + m) & (Y >= lo_y - m) & (Y <= hi_y + m)
        val[on_board] = cfg.white
        in_check = on_board & (X >= lo_x) & (X < hi_x) & (Y >= lo_y) & (Y < hi_y)
        a = np.floor(X[in_check] / sq).astype(np.int64)
        b = np.floor(Y[in_check] / sq).astype(np.int64)
        val[np.flatnonzero(in_check)[((a + b) & 1) == 1]] = cfg.black
        # pixel value = mean of its s x s samples
        blk = val.reshape(v1 - v0, s, w, s)
        acc[v0:v1] = blk.mean(axis=(1, 3))
    if cfg.blur_sigma > 0:
        acc = cv2.GaussianBlur(acc, (0, 0), cfg.blur_sigma, borderType=cv2.BORDER_REPLICATE)
    if cfg.noise_sigma > 0:
        rng = rng if rng is not None else np.random.default_rng(0)
        acc = acc + rng.normal(0.0, cfg.noise_sigma, acc.shape)
    return np.clip(np.rint(acc), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class ViewsConfig:
    """How board poses are drawn (the capture plan of a synthetic calibration sequence).

    The defaults model a well-designed stereo calibration sequence for a 640x480 rig with a
    63 degree field of view, 12 cm baseline and an A4-sized board (13x9 inner corners, 2 cm squares):
    boards held close (16-30 cm) so that each covers a large part of the field both cameras
    share, tilted 25-50 degrees about evenly spread axes and rolled up to 90 degrees
    (landscape to portrait), placed anywhere they fit in both images. Sources: Zhang (2000),
    computer simulations -- the errors fall with the number of differently oriented planes
    and are smallest for tilts near 45 degrees; Bouguet's Camera Calibration Toolbox and
    OpenCV's calibration tutorial -- tilt the board about different axes and cover as much
    of the image as possible.

    Measured with :func:`stereoslam.bench.calibration.accuracy_case` over seeds 0-99 (20 views,
    0.2 px noise per axis, joint stereo refinement): the former plan (30-60 cm, uniformly
    random tilt axes, roll up to 25 degrees, centre aimed uniformly over 5-95 % of the image)
    left the worst principal-point coordinate outside 0.3 % on 24 of 100 sets (median 0.21 %,
    90th percentile 0.35 %, worst 0.56 %) and the relative rotation outside 0.1 degree on 5;
    this plan on 0 (median 0.11 %, 90th percentile 0.20 %, worst 0.29 %) and 1 (worst
    0.103 degree). The gain comes from the board's size in the image (every corner must stay
    inside both images, so the reachable part of each image is fixed by the rig; a closer
    board spans more of it), not from the tilt range: 35-55 degrees instead of 25-50 changed
    nothing measurable. The relative rotation's error follows the difference of the two
    cameras' principal-point errors and improves with them. The spread over the 100 sets
    agrees with the first-order covariance (Jacobian of the joint stereo reprojection at the
    true parameters) of both plans.

    Attributes
    ----------
    n_views : int
    distance : (float, float)
        Range of the board centre's depth in the left camera, metres.
    min_tilt_deg, max_tilt_deg : float
        Range of the board's tilt out of the fronto-parallel plane (about an in-plane axis
        whose directions are stratified over the views, see :func:`synthetic_views`);
        ``max_tilt_deg = 0`` gives the degenerate fronto-parallel set. Zhang (2000) finds
        strong tilts (about 45 degrees) most accurate.
    max_roll_deg : float
        Largest in-plane rotation.
    centre_range : (float, float)
        Fraction of the feasible range of board positions used: the board is shifted to a
        uniform position in ``[lo, hi]`` of the span of image offsets that keep it inside both
        images (``(0, 1)``: anywhere it fits).
    margin_px : float
        Every inner corner must project at least this far inside both images.
    corner_noise_px : float
        Standard deviation of the Gaussian noise added to the true corners (per axis).
    seed : int
    """

    n_views: int = 20
    distance: tuple[float, float] = (0.16, 0.3)
    min_tilt_deg: float = 25.0
    max_tilt_deg: float = 50.0
    max_roll_deg: float = 90.0
    centre_range: tuple[float, float] = (0.0, 1.0)
    margin_px: float = 12.0
    corner_noise_px: float = 0.2
    seed: int = 0

    def __post_init__(self):
        check_int("n_views", self.n_views, 1)
        if len(self.distance) != 2:
            raise ConfigError(f"distance must be (near, far) with 0 < near <= far; got {self.distance}")
        check_float("distance near", self.distance[0], 0.0, lo_open=True)
        check_float("distance far (>= near)", self.distance[1], self.distance[0])
        check_float("max_tilt_deg", self.max_tilt_deg, 0.0, 80.0, hi_open=True)
        check_float("max_roll_deg", self.max_roll_deg, 0.0, 180.0)
        check_float("min_tilt_deg", self.min_tilt_deg, 0.0)
        if len(self.centre_range) != 2:
            raise ConfigError(f"centre_range must be (lo, hi) with 0 <= lo <= hi <= 1; got {self.centre_range}")
        check_float("centre_range lo", self.centre_range[0], 0.0, 1.0)
        check_float("centre_range hi (>= lo)", self.centre_range[1], self.centre_range[0], 1.0)
        check_float("margin_px", self.margin_px, 0.0)
        check_float("corner_noise_px", self.corner_noise_px, 0.0)


@dataclass
class ChessboardViews:
    """Board views with their exact ground truth.

    Attributes
    ----------
    rig : StereoRig
        The true rig.
    board : BoardSpec
    T_left_board : (N, 4, 4) float64
        Board poses in the left camera frame.
    true_left, true_right : (N, M, 2) float64
        Exact corner pixels (``M = board.n_corners``).
    corners_left, corners_right : (N, M, 2) float64
        The same with ``corner_noise_px`` Gaussian noise.
    """

    rig: StereoRig
    board: BoardSpec
    T_left_board: np.ndarray
    true_left: np.ndarray
    true_right: np.ndarray
    corners_left: np.ndarray
    corners_right: np.ndarray

    def __len__(self) -> int:
        return len(self.T_left_board)

    def T_right_board(self, i: int) -> np.ndarray:
        return self.rig.T_right_left @ self.T_left_board[i]

    def render(self, i: int, config: RenderConfig | None = None, seed: int = 0):
        """``(left, right)`` uint8 images of view ``i``."""
        rng = np.random.default_rng([seed, i])
        left = render_chessboard(self.rig.left, self.T_left_board[i], self.board, config, rng)
        right = render_chessboard(self.rig.right, self.T_right_board(i), self.board, config, rng)
        return left, right


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _inside(uv, size, margin) -> bool:
    w, h = size
    return bool(np.all(np.isfinite(uv)) and np.all(uv[:, 0] >= margin) and np.all(uv[:, 0] <= w - 1 - margin)
                and np.all(uv[:, 1] >= margin) and np.all(uv[:, 1] <= h - 1 - margin))


def _board_pose(R: np.ndarray, centre: np.ndarray, cam: Camera, u: float, v: float, z: float) -> np.ndarray:
    """``T_cam_board`` with rotation ``R`` whose board centre sits on the ray of pixel ``(u, v)``
    (ignoring distortion) at depth ``z``."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0]) * z - R @ centre
    return T


def _project_both(rig: StereoRig, obj: np.ndarray, T: np.ndarray):
    """Corner pixels of the board at pose ``T`` (left frame) in both images, or None when any
    corner is within 5 cm of either camera plane or behind it."""
    Xl = obj @ T[:3, :3].T + T[:3, 3]
    Xr = Xl @ rig.T_right_left[:3, :3].T + rig.T_right_left[:3, 3]
    if np.any(Xl[:, 2] <= 0.05) or np.any(Xr[:, 2] <= 0.05):
        return None
    return project_points(rig.left, Xl), project_points(rig.right, Xr)


_PLACE_ITERATIONS = 12  # most fixed-point steps of the board placement
_PLACE_TOL_PX = 0.05  # ... which stops once a step is below this


def _free_shift(ul: np.ndarray, ur: np.ndarray, size, margin: float) -> tuple[float, float, float, float]:
    """Pixel shifts ``(du_lo, du_hi, dv_lo, dv_hi)`` that keep both corner sets inside their images."""
    w, h = size
    du_lo = margin - min(ul[:, 0].min(), ur[:, 0].min())
    du_hi = (w - 1 - margin) - max(ul[:, 0].max(), ur[:, 0].max())
    dv_lo = margin - min(ul[:, 1].min(), ur[:, 1].min())
    dv_hi = (h - 1 - margin) - max(ul[:, 1].max(), ur[:, 1].max())
    return float(du_lo), float(du_hi), float(dv_lo), float(dv_hi)


def synthetic_views(rig: StereoRig, board: BoardSpec, config: ViewsConfig | None = None) -> ChessboardViews:
    """Draw a calibration sequence: board poses seen completely by both cameras of ``rig``.

    The sequence follows the usual capture advice (see :class:`ViewsConfig`): strong tilts
    about axes of every direction, the board close to the cameras so that it covers much of
    the image, and board positions spread over the whole field both cameras see.
    View ``k`` of ``n``:

    1. fronto-parallel to the left camera, rolled in-plane by a uniform angle in
       ``[-max_roll_deg, max_roll_deg]``;
    2. tilted by a uniform angle in ``[min_tilt_deg, max_tilt_deg]`` about the in-plane axis
       of direction ``phi = 2 pi (p_k + u_k) / n`` (``p`` a random permutation of ``0..n-1``,
       ``u_k`` uniform in [0, 1)): the tilt directions are *stratified*, so every sequence
       tilts the board evenly about all axes instead of leaving some directions out by chance;
    3. its centre at a uniform depth in ``distance``, first on the ray that bisects the two
       cameras' views at that depth (pixel ``(cx + f b / (2 z), cy)`` of the left image,
       ``b`` the baseline), then shifted in the image so that the board's free margins split
       as ``t_u : 1 - t_u`` horizontally and ``t_v : 1 - t_v`` vertically (``t_u, t_v``
       uniform in ``centre_range``). Free margin: how far the board could still move left
       (right, up, down) before a corner of either image comes within ``margin_px`` of the
       border. ``t = 0`` puts the board against the left (top) limit, ``t = 1`` against the
       right (bottom) one, so ``centre_range = (0, 1)`` spreads the boards over every position
       where they fit. Distortion makes the shift non-linear; it is found by a few fixed-point
       steps (shift by the linear estimate, project again, until a step is below 0.05 px).

    A pose that fits no offset at its depth is redrawn (with new tilt, roll and depth).

    Parameters
    ----------
    rig : StereoRig
        The cameras (distortion included); the board must be seen completely by both.
    board : BoardSpec
        Inner-corner grid and square size (metres).
    config : ViewsConfig, optional
        Number of views, distances, tilts, roll, centre spread, margins, corner noise and seed;
        the defaults when None.

    Returns
    -------
    ChessboardViews
        ``config.n_views`` board poses ``T_left_board`` (metres), the exact corner pixels
        ``(u, v)`` in both images and the same with ``corner_noise_px`` noise.

    Raises
    ------
    InputError
        No valid pose found (board too big for the field of view at these distances).
    """
    cfg = config or ViewsConfig()
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
    rng = np.random.default_rng(cfg.seed)
    obj = board.object_points()
    centre = np.array([(board.cols - 1) * board.square / 2, (board.rows - 1) * board.square / 2, 0.0])
    cam = rig.left
    b = float(np.linalg.norm(rig.T_right_left[:3, 3]))
    strata = rng.permutation(cfg.n_views)
    c0, c1 = cfg.centre_range
    poses, tl, tr = [], [], []
    tries = 0
    while len(poses) < cfg.n_views:
        tries += 1
        if tries > 2000 * cfg.n_views:
            raise InputError(
                f"could not place {cfg.n_views} boards of {board.cols}x{board.rows} x {board.square} m "
                f"inside both images at distances {cfg.distance} m; move them closer or use a smaller board"
            )
        k = len(poses)
        lo = min(cfg.min_tilt_deg, cfg.max_tilt_deg)
        tilt = np.deg2rad(rng.uniform(lo, cfg.max_tilt_deg))
        phi = 2 * np.pi * (strata[k] + rng.uniform()) / cfg.n_views
        R = (_rot("z", phi) @ _rot("x", tilt) @ _rot("z", -phi)
             @ _rot("z", np.deg2rad(rng.uniform(-cfg.max_roll_deg, cfg.max_roll_deg))))
        z = rng.uniform(*cfg.distance)
        u, v = cam.cx + 0.5 * cam.fx * b / z, cam.cy
        tu, tv = rng.uniform(c0, c1), rng.uniform(c0, c1)
        uv = None
        for _ in range(_PLACE_ITERATIONS):
            uv = _project_both(rig, obj, _board_pose(R, centre, cam, u, v, z))
            if uv is None:
                break
            du_lo, du_hi, dv_lo, dv_hi = _free_shift(*uv, cam.size, cfg.margin_px)
            if du_lo > du_hi or dv_lo > dv_hi:
                uv = None
                break
            step_u, step_v = du_lo + tu * (du_hi - du_lo), dv_lo + tv * (dv_hi - dv_lo)
            u, v = u + step_u, v + step_v
            if abs(step_u) < _PLACE_TOL_PX and abs(step_v) < _PLACE_TOL_PX:
                break
        if uv is None:
            continue
        T = _board_pose(R, centre, cam, u, v, z)
        uv = _project_both(rig, obj, T)
        if uv is None or not (_inside(uv[0], rig.left.size, cfg.margin_px)
                              and _inside(uv[1], rig.right.size, cfg.margin_px)):
            continue
        poses.append(T)
        tl.append(uv[0])
        tr.append(uv[1])
    true_left, true_right = np.array(tl), np.array(tr)
    noise = np.random.default_rng([cfg.seed, 1])
    return ChessboardViews(
        rig=rig,
        board=board,
        T_left_board=np.array(poses),
        true_left=true_left,
        true_right=true_right,
        corners_left=true_left + noise.normal(0, cfg.corner_noise_px, true_left.shape),
        corners_right=true_right + noise.normal(0, cfg.corner_noise_px, true_right.shape),
    )
