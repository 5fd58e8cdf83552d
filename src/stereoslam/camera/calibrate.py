"""Camera and stereo calibration from chessboard views (Zhang's method via OpenCV).

Procedure ("Real-Time 3D Environment Perception: An Application for Small Humanoid Robots",
section III-A):

1. corners of every view are found by :mod:`stereoslam.camera.chessboard`;
2. each camera's intrinsics ``K`` and distortion ``(k1, k2, p1, p2, k3)`` come from
   ``cv2.calibrateCamera`` (Zhang 2000: closed-form homography solution + Levenberg-Marquardt);
3. a *degeneracy check* rejects sets where every view is fronto-parallel (Zhang's method cannot
   separate the focal length from the distance then);
4. views whose reprojection RMS is an outlier are dropped and the calibration is redone
   (see :class:`CalibrationConfig` for the exact rule), and every dropped view is reported with
   its reason;
5. the stereo extrinsics ``T_right_left`` come from ``cv2.stereoCalibrate`` with the intrinsics
   fixed, on the views seen by both cameras, again with outlier rejection; optionally all
   parameters are then refined jointly (``CALIB_USE_INTRINSIC_GUESS``).

Degeneracy measure. For every view the corners are undistorted with the first calibration's
distortion (which the point pattern's curvature fixes even in a degenerate set) and the
board-to-normalised-image homography ``H`` is fitted to them; its third row is proportional
to the depth ``Z`` of each board point, so ``span = (max Z - min Z) / mean Z`` over the
corners is the board's relative depth range (0 for a fronto-parallel board; about 0.1 for a
20 cm board tilted 20 degrees at 60 cm). The set is degenerate when no view reaches
``CalibrationConfig.min_depth_span``.

References
----------
.. [1] Z. Zhang, "A flexible new technique for camera calibration", IEEE Trans. Pattern Analysis and
   Machine Intelligence 22(11) (2000) 1330-1334.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots",
   section III-A: the calibration procedure above.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_bool, check_float, check_int
from stereoslam.camera.chessboard import BoardSpec, DetectConfig, _view_names, detect_chessboard_corners
from stereoslam.camera.model import Camera, StereoRig
from stereoslam.errors import CalibrationError, ConfigError, InputError


@dataclass(frozen=True)
class CalibrationConfig:
    """Parameters of the calibration.

    Attributes
    ----------
    board : BoardSpec
    min_views : int
        Fewest usable views; Zhang's method needs 3 for a general ``K``.
    fix_k3 : bool
        Keep ``k3 = 0``. On by default, as in Bouguet's Camera Calibration Toolbox for Matlab
        (the reference the humanoid-perception paper compared against): for ordinary (non-fisheye) lenses ``k3`` is
        barely observable and, free, it over-fits the image corners (on our synthetic 640x480
        sets a free ``k3`` raised the worst held-out epipolar error from 0.33 to 0.75 px).
    zero_tangent : bool
        Keep ``p1 = p2 = 0`` (Zhang's original radial-only model, which the humanoid-perception
        paper used).
    outlier_factor : float
        A view is an outlier when its RMS exceeds ``median + outlier_factor * 1.4826 * MAD``
        of the per-view RMS values ...
    outlier_min_rms : float
        ... and also exceeds this many pixels (so that a set of uniformly good views loses
        nothing).
    max_outlier_rounds : int
        Rounds of drop-and-recalibrate; 0 disables rejection.
    refine_stereo : bool
        After the fixed-intrinsics ``stereoCalibrate``, refine intrinsics and extrinsics jointly.
    min_depth_span : float
        Degeneracy threshold (see the module docstring).
    """

    board: BoardSpec = field(default_factory=BoardSpec)
    min_views: int = 3
    fix_k3: bool = True
    zero_tangent: bool = False
    outlier_factor: float = 3.0
    outlier_min_rms: float = 0.5
    max_outlier_rounds: int = 3
    refine_stereo: bool = True
    min_depth_span: float = 0.01

    def __post_init__(self):
        if not isinstance(self.board, BoardSpec):
            raise ConfigError(f"board must be a BoardSpec; got {type(self.board).__name__}")
        check_int("min_views (Zhang's method needs 3)", self.min_views, 3)
        check_bool("fix_k3", self.fix_k3)
        check_bool("zero_tangent", self.zero_tangent)
        check_float("outlier_factor", self.outlier_factor, 0.0, lo_open=True)
        check_float("outlier_min_rms", self.outlier_min_rms, 0.0)
        check_int("max_outlier_rounds", self.max_outlier_rounds, 0)
        check_bool("refine_stereo", self.refine_stereo)
        check_float("min_depth_span", self.min_depth_span, 0.0, 1.0, hi_open=True)

    @property
    def dist_flags(self) -> int:
        import cv2

        flags = 0
        if self.fix_k3:
            flags |= cv2.CALIB_FIX_K3
        if self.zero_tangent:
            flags |= cv2.CALIB_ZERO_TANGENT_DIST
        return flags


@dataclass
class CameraCalibration:
    """Result of :func:`calibrate_camera`.

    Attributes
    ----------
    camera : Camera
    rms : float
        Overall reprojection RMS over the used views, pixels.
    used : list of str
        Names of the views that went into the result.
    per_view_rms : dict str -> float
        Reprojection RMS of each used view, pixels.
    dropped : dict str -> str
        Views left out and why (board not found, outlier, ...).
    T_cam_board : (N, 4, 4) float64
        Board pose of each used view.
    image_points : list of (M, 2) float64
        Corners of each used view (for coverage plots).
    std_intrinsics : (9,) float64
        Standard deviations of ``fx, fy, cx, cy, k1, k2, p1, p2, k3`` from OpenCV.
    """

    camera: Camera
    rms: float
    used: list
    per_view_rms: dict
    dropped: dict
    T_cam_board: np.ndarray
    image_points: list
    std_intrinsics: np.ndarray


@dataclass
class StereoCalibration:
    """Result of :func:`calibrate_stereo`.

    Attributes
    ----------
    rig : StereoRig
    left, right : CameraCalibration
        The single-camera calibrations that seeded the stereo solution.
    rms : float
        Stereo reprojection RMS over both images of the used pairs, pixels.
    used : list of str
        Pairs in the stereo solution.
    per_view_rms : dict str -> (float, float)
        Left and right RMS of each used pair.
    dropped : dict str -> str
        Pairs left out of the stereo solution and why.
    """

    rig: StereoRig
    left: CameraCalibration
    right: CameraCalibration
    rms: float
    used: list
    per_view_rms: dict
    dropped: dict


# ----------------------------------------------------------------------------------------------
# helpers

def _pose(rvec, tvec) -> np.ndarray:
    import cv2

    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, np.float64).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, np.float64).reshape(3)
    return T


def depth_span(board: BoardSpec, corners: np.ndarray, camera: Camera | None = None) -> float:
    """Relative depth range of the board in one view, from its homography (module docstring).

    Parameters
    ----------
    board : BoardSpec
    corners : (M, 2) float64
        Detected corners of the view (pixels).
    camera : Camera, optional
        When given, the corners are first undistorted with it into normalised coordinates, so
        that lens distortion cannot pose as perspective. The measure does not depend on errors
        of ``K`` (an affine change of image coordinates leaves the homography's third row alone).
    """
    import cv2

    from stereoslam.camera.projection import undistort_points

    obj = board.object_points()[:, :2]
    img = np.asarray(corners, np.float64).reshape(-1, 2)
    if camera is not None:
        img = undistort_points(camera, img)
        if not np.all(np.isfinite(img)):
            return 0.0
    H, _ = cv2.findHomography(obj, img, 0)
    if H is None:
        return 0.0
    w = np.column_stack([obj, np.ones(len(obj))]) @ H[2]
    w = w * np.sign(np.mean(w))
    if np.any(w <= 0):
        return 1.0  # board crosses the camera plane in the fitted model: certainly not parallel
    return float((w.max() - w.min()) / w.mean())


def _check_points(points, n_corners: int, names: list[str]) -> list:
    out = []
    for name, p in zip(names, points, strict=True):
        if p is None:
            out.append(None)
            continue
        a = np.asarray(p, dtype=np.float64)
        if a.shape != (n_corners, 2) and a.shape != (n_corners, 1, 2):
            raise InputError(f"{name}: expected {n_corners} corners of shape ({n_corners}, 2); got {a.shape}")
        a = a.reshape(n_corners, 2)
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name}: corners hold NaN or inf")
        out.append(a)
    return out


def _check_size(image_size) -> tuple[int, int]:
    try:
        w, h = (int(s) for s in image_size)
    except (TypeError, ValueError) as exc:
        raise InputError(f"image_size must be (width, height); got {image_size!r}") from exc
    if w <= 0 or h <= 0:
        raise InputError(f"image_size must be positive (width, height); got {image_size!r}")
    return w, h


def _outliers(rms: dict, cfg: CalibrationConfig) -> dict:
    """Views whose RMS is an outlier (rule in :class:`CalibrationConfig`) -> reason."""
    vals = np.array(list(rms.values()))
    med = float(np.median(vals))
    mad = float(np.median(np.abs(vals - med)))
    thr = max(cfg.outlier_min_rms, med + cfg.outlier_factor * 1.4826 * mad)
    return {
        n: f"outlier: reprojection RMS {r:.3f} px > threshold {thr:.3f} px (median {med:.3f} px)"
        for n, r in rms.items() if r > thr
    }


def _usable(points, names, board, cfg, what: str) -> tuple[list, dict]:
    """Names of views with corners, and dropped reasons; raises when too few or degenerate."""
    dropped = {n: "chessboard not found" for n, p in zip(names, points, strict=True) if p is None}
    used = [n for n, p in zip(names, points, strict=True) if p is not None]
    if not used:
        raise CalibrationError(
            f"{what}: chessboard {board} not found in any of the {len(names)} views "
            f"({_list(names)}); check --board (inner corners, cols x rows) and the images"
        )
    if len(used) < cfg.min_views:
        raise CalibrationError(
            f"{what}: only {len(used)} usable views ({_list(used)}); need at least {cfg.min_views}. "
            f"Board not found in: {_list(list(dropped))}"
        )
    return used, dropped


def _list(names, limit: int = 8) -> str:
    names = list(names)
    if not names:
        return "none"
    more = f" and {len(names) - limit} more" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more


def _check_degenerate(res: CameraCalibration, board: BoardSpec, cfg: CalibrationConfig, what: str) -> None:
    spans = {n: depth_span(board, p, res.camera) for n, p in zip(res.used, res.image_points, strict=True)}
    if max(spans.values()) < cfg.min_depth_span:
        raise CalibrationError(
            f"{what}: degenerate view set: all {len(spans)} views ({_list(spans)}) are fronto-parallel "
            f"(largest relative depth range {max(spans.values()):.4f} < {cfg.min_depth_span}), so the "
            "focal length is undetermined; tilt the board by 20-45 degrees in several views"
        )


# ----------------------------------------------------------------------------------------------
# single camera

def calibrate_camera(image_points: Sequence, image_size, config: CalibrationConfig | None = None,
                     names: Sequence[str] | None = None) -> CameraCalibration:
    """Calibrate one camera from chessboard corners (Zhang's method, ``cv2.calibrateCamera``).

    Parameters
    ----------
    image_points : sequence of ((M, 2) array_like or None)
        Detected corners per view, in the board's order; None where the board was not found.
    image_size : (int, int)
        ``(width, height)`` of the images.
    config : CalibrationConfig, optional
    names : sequence of str, optional
        View names for reports and error messages.

    Returns
    -------
    CameraCalibration

    Raises
    ------
    CalibrationError
        Board found in no view, fewer than ``min_views`` usable views, or a degenerate set.
    """
    cfg = config or CalibrationConfig()
    points = list(image_points)
    names = _view_names(names, len(points))
    size = _check_size(image_size)
    points = _check_points(points, cfg.board.n_corners, names)
    used, dropped = _usable(points, names, cfg.board, cfg, "camera calibration")
    pts = {n: p for n, p in zip(names, points, strict=True) if p is not None}
    rounds = 0
    while True:  # calibrate, drop outliers, recalibrate on the rest (at most max_outlier_rounds drops)
        res = _run_calibrate_camera(pts, used, size, cfg)
        if rounds == 0:
            _check_degenerate(res, cfg.board, cfg, "camera calibration")
        if rounds >= cfg.max_outlier_rounds:
            break
        out = _outliers(res.per_view_rms, cfg)
        if not out or len(used) - len(out) < cfg.min_views:
            break
        dropped.update(out)
        used = [n for n in used if n not in out]
        rounds += 1
    res.dropped = dropped
    return res


def _run_calibrate_camera(pts: dict, used: list, size, cfg: CalibrationConfig) -> CameraCalibration:
    import cv2

    obj = cfg.board.object_points().astype(np.float32)
    objs = [obj] * len(used)
    imgs = [pts[n].astype(np.float32).reshape(-1, 1, 2) for n in used]
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    try:
        rms, K, dist, rvecs, tvecs, std_in, _, per_view = cv2.calibrateCameraExtended(
            objs, imgs, size, None, None, flags=cfg.dist_flags, criteria=crit
        )
    except cv2.error as exc:
        raise CalibrationError(f"cv2.calibrateCamera failed on views {_list(used)}: {exc.err}") from exc
    K = np.asarray(K, np.float64)
    dist = np.asarray(dist, np.float64).ravel()[:5]
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and K[0, 0] > 0 and K[1, 1] > 0):
        raise CalibrationError(f"calibration diverged on views {_list(used)}: K = {K.tolist()}")
    camera = Camera(K=K, dist=dist, size=size)
    per_view = np.asarray(per_view, np.float64).ravel()
    return CameraCalibration(
        camera=camera,
        rms=float(rms),
        used=list(used),
        per_view_rms={n: float(r) for n, r in zip(used, per_view, strict=True)},
        dropped={},
        T_cam_board=np.array([_pose(r, t) for r, t in zip(rvecs, tvecs, strict=True)]),
        image_points=[pts[n] for n in used],
        std_intrinsics=np.asarray(std_in, np.float64).ravel()[:9],
    )


# ----------------------------------------------------------------------------------------------
# stereo

def align_corner_order(left: np.ndarray, right: np.ndarray, board: BoardSpec) -> np.ndarray:
    """Return ``right`` in the same corner order as ``left``.

    Detectors may return a view's corners starting from either end of the board (a 180 degree
    ambiguity). For a stereo rig with roughly parallel cameras the vector from the first to the
    last corner points the same way in both images; when it does not, ``right`` is reversed.
    """
    dl = left[-1] - left[0]
    dr = right[-1] - right[0]
    return right[::-1].copy() if float(dl @ dr) < 0 else right


def calibrate_stereo(left_points: Sequence, right_points: Sequence, image_size,
                     config: CalibrationConfig | None = None,
                     names: Sequence[str] | None = None) -> StereoCalibration:
    """Calibrate a stereo rig from chessboard corners seen in left/right view pairs.

    Each camera is calibrated alone on every view where it saw the board
    (:func:`calibrate_camera`); the extrinsics come from ``cv2.stereoCalibrate`` with those
    intrinsics fixed on the pairs both cameras kept, outlier pairs are dropped, and (with
    ``refine_stereo``) all parameters are refined jointly.

    Parameters
    ----------
    left_points, right_points : sequence of ((M, 2) array_like or None)
        Corners per view pair; None where the board was not found.
    image_size : (int, int)
        ``(width, height)`` of both cameras' images.
    config : CalibrationConfig, optional
    names : sequence of str, optional
        Pair names for reports and errors.

    Returns
    -------
    StereoCalibration
        ``rig.T_right_left`` maps left-camera points to the right camera (``x_r = R x_l + T``).

    Raises
    ------
    CalibrationError
        Either camera cannot be calibrated, fewer than ``min_views`` pairs both cameras saw, or
        ``cv2.stereoCalibrate`` fails.
    InputError
        Different numbers of left and right views, malformed corners.
    """
    import cv2

    cfg = config or CalibrationConfig()
    lp, rp = list(left_points), list(right_points)
    if len(lp) != len(rp):
        raise InputError(f"got {len(lp)} left views but {len(rp)} right views; they must pair up")
    names = _view_names(names, len(lp))
    size = _check_size(image_size)
    lp = _check_points(lp, cfg.board.n_corners, [f"{n} (left)" for n in names])
    rp = _check_points(rp, cfg.board.n_corners, [f"{n} (right)" for n in names])
    rp = [r if (l is None or r is None) else align_corner_order(l, r, cfg.board)
          for l, r in zip(lp, rp, strict=True)]
    try:
        left = calibrate_camera(lp, size, cfg, names)
    except CalibrationError as exc:
        raise CalibrationError(f"left camera: {exc}") from exc
    try:
        right = calibrate_camera(rp, size, cfg, names)
    except CalibrationError as exc:
        raise CalibrationError(f"right camera: {exc}") from exc

    dropped: dict[str, str] = {}
    pairs = []
    for n, l, r in zip(names, lp, rp, strict=True):
        if l is None or r is None:
            side = "left" if l is None else "right"
            side = "both images" if (l is None and r is None) else f"the {side} image"
            dropped[n] = f"chessboard not found in {side}"
        elif n in left.dropped or n in right.dropped:
            dropped[n] = "; ".join(
                f"{s}: {d[n]}" for s, d in (("left", left.dropped), ("right", right.dropped)) if n in d
            )
        else:
            pairs.append(n)
    if len(pairs) < cfg.min_views:
        raise CalibrationError(
            f"stereo calibration: only {len(pairs)} view pairs usable by both cameras ({_list(pairs)}); "
            f"need at least {cfg.min_views}. Dropped: "
            + "; ".join(f"{n}: {why}" for n, why in dropped.items())
        )
    L = dict(zip(names, lp, strict=True))
    Rr = dict(zip(names, rp, strict=True))
    obj = cfg.board.object_points().astype(np.float32)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)

    def run(used, K1, d1, K2, d2, flags):
        try:
            out = cv2.stereoCalibrateExtended(
                [obj] * len(used),
                [L[n].astype(np.float32).reshape(-1, 1, 2) for n in used],
                [Rr[n].astype(np.float32).reshape(-1, 1, 2) for n in used],
                K1.copy(), d1.copy(), K2.copy(), d2.copy(), size, np.eye(3), np.zeros((3, 1)),
                flags=flags, criteria=crit,
            )
        except cv2.error as exc:
            raise CalibrationError(f"cv2.stereoCalibrate failed on pairs {_list(used)}: {exc.err}") from exc
        rms, K1, d1, K2, d2, R, T = out[:7]
        per_view = np.asarray(out[11], np.float64).reshape(-1, 2)
        return float(rms), K1, d1, K2, d2, R, T, per_view

    K1, d1 = left.camera.K, left.camera.dist.reshape(1, 5)
    K2, d2 = right.camera.K, right.camera.dist.reshape(1, 5)
    used = list(pairs)
    fixed = cv2.CALIB_FIX_INTRINSIC
    rounds = 0
    while True:
        rms, _, _, _, _, R, T, per_view = run(used, K1, d1, K2, d2, fixed)
        if rounds >= cfg.max_outlier_rounds:
            break
        out = _outliers({n: float(np.hypot(*pv) / np.sqrt(2)) for n, pv in zip(used, per_view, strict=True)}, cfg)
        if not out or len(used) - len(out) < cfg.min_views:
            break
        dropped.update({n: f"stereo {why}" for n, why in out.items()})
        used = [n for n in used if n not in out]
        rounds += 1
    if cfg.refine_stereo:
        flags = cv2.CALIB_USE_INTRINSIC_GUESS | cfg.dist_flags
        rms, K1, d1, K2, d2, R, T, per_view = run(used, K1, d1, K2, d2, flags)
    T_rl = np.eye(4)
    T_rl[:3, :3] = np.asarray(R, np.float64)
    T_rl[:3, 3] = np.asarray(T, np.float64).ravel()
    try:
        rig = StereoRig(
            left=Camera(K=np.asarray(K1, np.float64), dist=np.asarray(d1, np.float64).ravel()[:5], size=size),
            right=Camera(K=np.asarray(K2, np.float64), dist=np.asarray(d2, np.float64).ravel()[:5], size=size),
            T_right_left=T_rl,
        )
    except InputError as exc:
        raise CalibrationError(f"stereo calibration gave an invalid rig: {exc}") from exc
    return StereoCalibration(
        rig=rig, left=left, right=right, rms=rms, used=used,
        per_view_rms={n: (float(a), float(b)) for n, (a, b) in zip(used, per_view, strict=True)},
        dropped=dropped,
    )


# ----------------------------------------------------------------------------------------------
# from image files

def _as_image(item) -> np.ndarray:
    """A grey image from a path (read with :func:`stereoslam.io.images.read_image`) or an array."""
    from pathlib import Path

    if isinstance(item, (str, Path)):
        from stereoslam.io.images import read_image

        return read_image(item, mode="gray")
    return np.asarray(item)


def _check_same_sizes(images, names, what):
    shapes = [im.shape[:2] for im in images]
    if len(set(shapes)) > 1:
        first = shapes[0]
        odd = [f"{n} is {s[1]}x{s[0]}" for n, s in zip(names, shapes, strict=True) if s != first]
        raise InputError(
            f"{what}: all images must have the same size; {names[0]} is {first[1]}x{first[0]} but "
            + ", ".join(odd)
        )


def calibrate_images(left, right=None, config: CalibrationConfig | None = None,
                     detect: DetectConfig | None = None, names: Sequence[str] | None = None, progress=None):
    """Detect corners in images (arrays or file paths) and calibrate.

    Parameters
    ----------
    left : sequence of (H, W[, 3]) uint8 arrays or paths
    right : same, optional
        Given: stereo calibration of pairs ``(left[i], right[i])``. Omitted: single camera.
    config : CalibrationConfig, optional
    detect : DetectConfig, optional
    names : sequence of str, optional
        View names; file names by default for paths.
    progress : callable, optional
        Called as ``progress(done, total)`` after the corner search in each image (the slow part;
        ``total`` counts left and right images).

    Returns
    -------
    StereoCalibration or CameraCalibration
    """
    from pathlib import Path

    cfg = config or CalibrationConfig()
    left = list(left)
    if not left:
        raise InputError("no calibration images given")
    if names is None and all(isinstance(p, (str, Path)) for p in left):
        names = [Path(p).name for p in left]
    names = _view_names(names, len(left))
    L = [_as_image(p) for p in left]
    total = len(L) * (1 if right is None else 2)

    def detect_all(images, view_names, before: int = 0):  # one image at a time, for progress
        pts = []
        for i, (im, name) in enumerate(zip(images, view_names, strict=True)):
            pts += detect_chessboard_corners([im], cfg.board, detect, [name])
            if progress is not None:
                progress(before + i + 1, total)
        return pts

    if right is None:
        _check_same_sizes(L, names, "calibration images")
        pts = detect_all(L, names)
        h, w = L[0].shape[:2]
        return calibrate_camera(pts, (w, h), cfg, names)
    right = list(right)
    if len(right) != len(left):
        raise InputError(f"got {len(left)} left images but {len(right)} right images; they must pair up")
    R = [_as_image(p) for p in right]
    lnames = [f"{n} (left)" for n in names]
    rnames = [f"{n} (right)" for n in names]
    if all(isinstance(p, (str, Path)) for p in right):
        rnames = [Path(p).name + " (right)" for p in right]
    _check_same_sizes(L + R, lnames + rnames, "stereo calibration images")
    lp = detect_all(L, lnames)
    rp = detect_all(R, rnames, before=len(L))
    h, w = L[0].shape[:2]
    return calibrate_stereo(lp, rp, (w, h), cfg, names)
