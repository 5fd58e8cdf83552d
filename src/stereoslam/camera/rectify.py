"""Stereo rectification: Fusiello-Trucco-Verri (2000), or OpenCV's ``stereoRectify``.

Fusiello, Trucco and Verri, "A compact algorithm for rectification of stereo pairs", Machine
Vision and Applications 12 (2000) 16-22, the method "Real-Time 3D Environment Perception: An
Application for Small Humanoid Robots" chose over OpenCV's. With the left camera frame as world
frame (``c1 = 0``) and ``c2 = -R^T T`` the right optical centre
(``T_right_left = [R | T]``):

1. new x axis ``v1 = c2 - c1`` (the baseline);
2. new y axis ``v2 = z_left x v1`` (orthogonal to the baseline and the old left optical axis);
3. new z axis ``v3 = v1 x v2``;
4. ``R_rect = [v1/|v1|; v2/|v2|; v3/|v3|]`` is the common new orientation; the optical centres
   stay where they are, so ``P_n1 = A [R_rect | -R_rect c1]`` and ``P_n2 = A [R_rect | -R_rect c2]``;
5. new intrinsics ``A = (A1 + A2) / 2`` with zero skew ("arbitrary" in the paper);
6. the rectifying transforms are ``T_i = Q_ni Q_oi^{-1}`` (3x3 left blocks of the new and old
   projection matrices): homographies on undistorted pixels.

Our definitions where the paper leaves a choice:

- Sign of the baseline. The paper's code takes ``v1 = c1 - c2``, which for a left camera at
  ``c1`` and a right camera to its right turns both images upside down; we take ``c2 - c1`` so
  that the rectified right camera sits at ``+x`` and ``x_right = x_left - d`` with ``d > 0``.
- Intrinsics. Square pixels: ``f = (A[0,0] + A[1,1]) / 2`` for both axes, and one principal
  point for both images (so the rectified rig has identical ``K`` and ``Z = f B / d``). With
  ``alpha`` given, ``f`` and the principal point are then scaled and shifted together like
  OpenCV's ``alpha``: ``alpha = 0`` zooms until every rectified pixel of both images is valid
  (the intersection of the images' inscribed rectangles fills the frame), ``alpha = 1`` keeps
  every source pixel (the union of their bounding boxes fits the frame), values between
  interpolate the scale and centre linearly. ``alpha = None`` keeps the plain average ``A``.
- Lens distortion is removed in the same warp (the map undistorts every source ray).

References
----------
.. [1] A. Fusiello, E. Trucco and A. Verri, "A compact algorithm for rectification of stereo pairs",
   Machine Vision and Applications 12 (2000) 16-22.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import as_gray_u8, check_choice, check_float, check_int
from stereoslam.camera.model import Camera, StereoRig
from stereoslam.camera.projection import undistort_pixels
from stereoslam.errors import ConfigError, InputError

METHODS = ("fusiello", "opencv")


@dataclass(frozen=True)
class RectifyConfig:
    """Rectification options.

    Attributes
    ----------
    method : {"fusiello", "opencv"}
    alpha : float in [0, 1] or None
        Free scaling (see the module docstring); None: the method's own default (Fusiello:
        the plain average intrinsics; OpenCV: ``alpha = -1``).
    size : (int, int) or None
        Output ``(width, height)``; default the input size.
    compute_maps : bool
        Build the remap tables (needed by :meth:`Rectification.apply`).
    """

    method: str = "fusiello"
    alpha: float | None = 0.0
    size: tuple[int, int] | None = None
    compute_maps: bool = True

    def __post_init__(self):
        check_choice("rectification method", self.method, METHODS)
        if self.alpha is not None:
            check_float("alpha", self.alpha, 0.0, 1.0)
        if self.size is not None:
            if len(self.size) != 2:
                raise ConfigError(f"size must be a positive (width, height); got {self.size}")
            check_int("size width", self.size[0], 1)
            check_int("size height", self.size[1], 1)


@dataclass
class Rectification:
    """A rectified stereo rig and the transforms producing its images.

    Attributes
    ----------
    source : StereoRig
        The calibrated (unrectified) rig.
    rig : StereoRig
        The rectified rig (``rectified=True``; f, cx, cy, baseline, Q).
    R1, R2 : (3, 3) float64
        Rotations taking the left / right camera frame into the rectified left / right frame
        (OpenCV's ``R1``, ``R2``).
    P1, P2 : (3, 4) float64
        Projection matrices of the rectified cameras in the rectified left frame, as OpenCV's
        ``stereoRectify`` with ``CALIB_ZERO_DISPARITY``: ``P1 = [K | 0]``,
        ``P2 = [K | K (-B, 0, 0)^T]`` (so ``P2[0, 3] = -f B``), ``K`` the rectified intrinsics.
    Q : (4, 4) float64
        Property: OpenCV's reprojection matrix, ``[X Y Z W]^T = Q [u v d 1]^T`` (the rectified
        rig's ``Q``).
    H1, H2 : (3, 3) float64
        Rectifying homographies (Fusiello's ``T1``, ``T2``) from *undistorted* source pixels
        (``K`` of the source camera, no distortion) to rectified pixels.
    roi1, roi2 : (int, int, int, int)
        ``(x, y, w, h)`` of the region of each rectified image where every pixel is valid.
    method : str
    alpha : float or None
    maps1, maps2 : tuple or None
        Fixed-point remap tables (``cv2.convertMaps`` to ``CV_16SC2``) of each side.
    map1_xy, map2_xy : tuple of (H, W) float32 or None
        Float maps: source ``(u, v)`` of every rectified pixel (``-1`` where none).
    """

    source: StereoRig
    rig: StereoRig
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    H1: np.ndarray
    H2: np.ndarray
    roi1: tuple
    roi2: tuple
    method: str
    alpha: float | None
    maps1: tuple | None = field(default=None, repr=False)
    maps2: tuple | None = field(default=None, repr=False)
    map1_xy: tuple | None = field(default=None, repr=False)
    map2_xy: tuple | None = field(default=None, repr=False)

    @property
    def size(self) -> tuple[int, int]:
        """Rectified image ``(width, height)``."""
        return self.rig.size

    @property
    def Q(self) -> np.ndarray:
        """OpenCV's 4x4 reprojection matrix of the rectified rig (see :attr:`StereoRig.Q`)."""
        return self.rig.Q

    @property
    def T_cam_rect(self) -> np.ndarray:
        """``(4, 4)`` pose of the rectified left camera in the raw left camera (rotation ``R1^T``):
        a raw camera pose ``T_world_cam`` becomes ``T_world_cam @ T_cam_rect`` after rectifying."""
        T = np.eye(4)
        T[:3, :3] = self.R1.T
        return T

    def _side(self, side: str):
        if side == "left":
            return self.source.left, self.R1, self.P1
        if side == "right":
            return self.source.right, self.R2, self.P2
        raise InputError(f"side must be 'left' or 'right'; got {side!r}")

    def rectify_points(self, uv, side: str = "left") -> np.ndarray:
        """Map pixels of the original (distorted) image into the rectified image.

        Parameters
        ----------
        uv : (..., 2) array_like
            Source pixels.
        side : {"left", "right"}

        Returns
        -------
        (..., 2) float64 rectified pixels.
        """
        cam, R, P = self._side(side)
        return undistort_pixels(cam, uv, K_new=P[:, :3], R=R)

    def apply(self, left, right, interpolation: str = "linear"):
        """Undistort and rectify an image pair (bilinear by default).

        Parameters
        ----------
        left, right : (H, W) or (H, W, 3) uint8
            Images of the source rig's size.
        interpolation : {"linear", "nearest", "cubic"}

        Returns
        -------
        (left_rect, right_rect) : uint8 arrays of the rectified size, same channels as input.
        Pixels with no source are 0.
        """
        import cv2

        if self.maps1 is None:
            raise InputError("this Rectification was built with compute_maps=False; no maps to apply")
        interp = {"linear": cv2.INTER_LINEAR, "nearest": cv2.INTER_NEAREST, "cubic": cv2.INTER_CUBIC}
        if interpolation not in interp:
            raise InputError(f"interpolation must be one of {tuple(interp)}; got {interpolation!r}")
        out = []
        for name, img, maps in (("left", left, self.maps1), ("right", right, self.maps2)):
            a = np.asarray(img)
            if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3)):
                raise InputError(f"{name} image must be (H, W) or (H, W, 3) uint8; got {a.shape} {a.dtype}")
            w, h = self.source.size
            if a.shape[:2] != (h, w):
                raise InputError(
                    f"{name} image must be {w}x{h} (the rig's size); got {a.shape[1]}x{a.shape[0]}"
                )
            out.append(cv2.remap(np.ascontiguousarray(a), maps[0], maps[1], interp[interpolation],
                                 borderMode=cv2.BORDER_CONSTANT, borderValue=0))
        return out[0], out[1]

    def valid_mask(self, side: str = "left") -> np.ndarray:
        """``(H, W)`` bool: rectified pixels whose source lies inside the original image."""
        self._side(side)
        maps = self.map1_xy if side == "left" else self.map2_xy
        if maps is None:
            raise InputError("this Rectification was built with compute_maps=False; no maps")
        w, h = self.source.size
        mx, my = maps
        return (mx >= 0) & (mx <= w - 1) & (my >= 0) & (my <= h - 1)

    def row_error(self, uv_left, uv_right) -> np.ndarray:
        """Epipolar error ``v_left - v_right`` (pixels) of corresponding source pixels after
        rectification; zero for a perfect rectification."""
        a = self.rectify_points(uv_left, "left")
        b = self.rectify_points(uv_right, "right")
        return a[..., 1] - b[..., 1]


# ----------------------------------------------------------------------------------------------

def fusiello_rotation(T_right_left: np.ndarray) -> np.ndarray:
    """The common rectified orientation ``R_rect`` (rows = new axes in the left camera frame).

    Steps 1-4 of the module docstring.

    Parameters
    ----------
    T_right_left : (4, 4) float64

    Returns
    -------
    (3, 3) float64 rotation taking left-camera coordinates into the rectified frame.
    """
    R = T_right_left[:3, :3]
    T = T_right_left[:3, 3]
    c1 = np.zeros(3)
    c2 = -R.T @ T
    v1 = c2 - c1
    z_old = np.array([0.0, 0.0, 1.0])  # old left optical axis R1_old[2, :] with R1_old = I
    v2 = np.cross(z_old, v1)
    if np.linalg.norm(v2) < 1e-9 * max(1.0, np.linalg.norm(v1)):
        raise InputError(
            "the baseline is parallel to the left optical axis (cameras one behind the other); "
            "such a rig cannot be rectified"
        )
    v3 = np.cross(v1, v2)
    return np.vstack([v1 / np.linalg.norm(v1), v2 / np.linalg.norm(v2), v3 / np.linalg.norm(v3)])


def _edge_points(size, n: int = 128) -> dict:
    w, h = size
    xs = np.linspace(0, w - 1, n)
    ys = np.linspace(0, h - 1, n)
    return {
        "left": np.column_stack([np.zeros(n), ys]),
        "right": np.column_stack([np.full(n, w - 1.0), ys]),
        "top": np.column_stack([xs, np.zeros(n)]),
        "bottom": np.column_stack([xs, np.full(n, h - 1.0)]),
    }


def _rects(cam: Camera, R: np.ndarray, K: np.ndarray):
    """Inscribed and bounding rectangles ``(x0, y0, x1, y1)`` of ``cam``'s image after
    undistortion and rotation ``R`` into the pinhole image ``K``."""
    edges = _edge_points(cam.size)
    n = len(edges["left"])
    moved = undistort_pixels(cam, np.concatenate(list(edges.values())), K_new=K, R=R)
    e = {k: moved[i * n : (i + 1) * n] for i, k in enumerate(edges)}
    allp = moved[np.all(np.isfinite(moved), axis=1)]
    if len(allp) == 0:
        raise InputError("the image boundary cannot be undistorted with this camera model")
    inner = (np.nanmax(e["left"][:, 0]), np.nanmax(e["top"][:, 1]),
             np.nanmin(e["right"][:, 0]), np.nanmin(e["bottom"][:, 1]))
    outer = (allp[:, 0].min(), allp[:, 1].min(), allp[:, 0].max(), allp[:, 1].max())
    return inner, outer


def _scaled_intrinsics(f0, c0, inner, outer, size, alpha):
    """Scale/shift ``(f0, c0)`` so that ``inner`` fills (alpha 0) or ``outer`` fits (alpha 1)."""
    W, H = size
    x0, y0, x1, y1 = inner
    if not (x1 > x0 and y1 > y0):
        raise InputError(
            "the two rectified images have no common valid region (inscribed rectangles do not "
            "overlap); use alpha=1 or check the calibration"
        )
    X0, Y0, X1, Y1 = outer
    s0 = max((W - 1) / (x1 - x0), (H - 1) / (y1 - y0))
    s1 = min((W - 1) / (X1 - X0), (H - 1) / (Y1 - Y0))
    s = (1 - alpha) * s0 + alpha * s1
    m = (1 - alpha) * np.array([(x0 + x1) / 2, (y0 + y1) / 2]) + alpha * np.array([(X0 + X1) / 2, (Y0 + Y1) / 2])
    c = s * (np.asarray(c0) - m) + np.array([(W - 1) / 2, (H - 1) / 2])
    return s * f0, c


def _roi(inner_new, size) -> tuple:
    W, H = size
    x0 = max(0, int(np.ceil(inner_new[0])))
    y0 = max(0, int(np.ceil(inner_new[1])))
    x1 = min(W - 1, int(np.floor(inner_new[2])))
    y1 = min(H - 1, int(np.floor(inner_new[3])))
    return (x0, y0, max(0, x1 - x0 + 1), max(0, y1 - y0 + 1))


def _fusiello(rig: StereoRig, alpha, size):
    R_rect = fusiello_rotation(rig.T_right_left)
    R = rig.T_right_left[:3, :3]
    R1 = R_rect
    R2 = R_rect @ R.T
    A = (rig.left.K + rig.right.K) / 2.0
    f = (A[0, 0] + A[1, 1]) / 2.0
    c = np.array([A[0, 2], A[1, 2]])
    if size != rig.size:  # scale the principal point with the image
        c = (c + 0.5) * np.array([size[0] / rig.size[0], size[1] / rig.size[1]]) - 0.5
        f = f * size[0] / rig.size[0]
    K0 = np.array([[f, 0, c[0]], [0, f, c[1]], [0, 0, 1.0]])
    if alpha is not None:
        in1, out1 = _rects(rig.left, R1, K0)
        in2, out2 = _rects(rig.right, R2, K0)
        inner = (max(in1[0], in2[0]), max(in1[1], in2[1]), min(in1[2], in2[2]), min(in1[3], in2[3]))
        outer = (min(out1[0], out2[0]), min(out1[1], out2[1]), max(out1[2], out2[2]), max(out1[3], out2[3]))
        f, c = _scaled_intrinsics(f, c, inner, outer, size, alpha)
    K = np.array([[f, 0, c[0]], [0, f, c[1]], [0, 0, 1.0]])
    c2 = -R.T @ rig.T_right_left[:3, 3]
    B = float(np.linalg.norm(c2))
    P1 = K @ np.hstack([np.eye(3), np.zeros((3, 1))])
    P2 = K @ np.hstack([np.eye(3), np.array([[-B], [0.0], [0.0]])])
    return R1, R2, K, B, P1, P2


def _opencv(rig: StereoRig, alpha, size):
    import cv2

    R = rig.T_right_left[:3, :3]
    T = rig.T_right_left[:3, 3]
    if abs(T[1]) > abs(T[0]):
        raise InputError(
            f"method='opencv' rectifies vertical rigs vertically, which stereoslam does not support "
            f"(T = {T.tolist()}); use method='fusiello'"
        )
    R1, R2, P1, P2, _Q, _r1, _r2 = cv2.stereoRectify(
        rig.left.K, rig.left.dist, rig.right.K, rig.right.dist, rig.size, R, T.reshape(3, 1),
        flags=cv2.CALIB_ZERO_DISPARITY, alpha=-1.0 if alpha is None else float(alpha), newImageSize=size,
    )
    P1 = np.asarray(P1, np.float64)
    P2 = np.asarray(P2, np.float64)
    K = P1[:, :3].copy()
    B = float(-P2[0, 3] / P2[0, 0])
    if B <= 0:
        raise InputError(f"cv2.stereoRectify put the right camera on the left (B = {B}); swap the images")
    return np.asarray(R1, np.float64), np.asarray(R2, np.float64), K, B, P1, P2


def rectify_stereo(rig: StereoRig, method: str = "fusiello", alpha: float | None = 0.0, *,
                   size=None, compute_maps: bool = True) -> Rectification:
    """Rectify a calibrated stereo rig.

    Parameters
    ----------
    rig : StereoRig
        Calibrated rig (distortion allowed); ``T_right_left`` with the right camera roughly to
        the right of the left one.
    method : {"fusiello", "opencv"}
        Fusiello-Trucco-Verri 2000 (ours, see the module docstring) or ``cv2.stereoRectify``
        with ``CALIB_ZERO_DISPARITY``.
    alpha : float in [0, 1] or None
        0: only valid pixels; 1: all source pixels; None: the method's default.
    size : (int, int), optional
        Output ``(width, height)``; default the rig's size.
    compute_maps : bool
        Build the undistort+rectify remap tables.

    Returns
    -------
    Rectification
        ``.rig`` is the rectified :class:`StereoRig`; ``.apply(left, right)`` warps images.

    Examples
    --------
    >>> from stereoslam.sim.chessboard import synthetic_rig
    >>> rect = rectify_stereo(synthetic_rig())
    >>> rect.rig.rectified
    True
    """
    if not isinstance(rig, StereoRig):
        raise InputError(f"rig must be a StereoRig; got {type(rig).__name__}")
    cfg = RectifyConfig(method=method, alpha=alpha, size=None if size is None else tuple(size),
                        compute_maps=compute_maps)
    out_size = tuple(int(s) for s in (cfg.size or rig.size))
    R1, R2, K, B, P1, P2 = (_fusiello if cfg.method == "fusiello" else _opencv)(rig, cfg.alpha, out_size)
    new_rig = StereoRig.from_rectified(float(K[0, 0]), float(K[0, 2]), float(K[1, 2]), B, out_size)
    # OpenCV's rectified K may have fx != fy only if the inputs do; we use fx for both.
    K = new_rig.left.K
    P1 = np.hstack([K, np.zeros((3, 1))])
    P2 = np.hstack([K, np.array([[-K[0, 0] * B], [0.0], [0.0]])])
    H1 = K @ R1 @ np.linalg.inv(rig.left.K)
    H2 = K @ R2 @ np.linalg.inv(rig.right.K)
    in1, _ = _rects(rig.left, R1, K)
    in2, _ = _rects(rig.right, R2, K)
    rect = Rectification(
        source=rig, rig=new_rig, R1=R1, R2=R2, P1=P1, P2=P2, H1=H1, H2=H2,
        roi1=_roi(in1, out_size), roi2=_roi(in2, out_size), method=cfg.method, alpha=cfg.alpha,
    )
    if cfg.compute_maps:
        rect.map1_xy = undistort_rectify_map(rig.left, R1, K, out_size)
        rect.map2_xy = undistort_rectify_map(rig.right, R2, K, out_size)
        rect.maps1 = _fixed_maps(rect.map1_xy)
        rect.maps2 = _fixed_maps(rect.map2_xy)
    return rect


def undistort_rectify_map(camera: Camera, R, K_new, size=None):
    """Inverse warp tables of an undistort+rotate warp (our ``cv2.initUndistortRectifyMap``).

    Parameters
    ----------
    camera : Camera
        Source camera (with distortion).
    R : (3, 3) array_like
        Rotation from the source camera frame into the new camera frame.
    K_new : (3, 3) or (3, 4) array_like
        Intrinsics of the new image.
    size : (int, int), optional
        New image ``(width, height)``; default ``camera.size``.

    Returns
    -------
    (map_x, map_y) : (H, W) float32
        Source pixel of every new pixel; ``-1`` for rays behind the source camera.
    """
    from stereoslam.camera import _kernels

    if not isinstance(camera, Camera):
        raise InputError(f"camera must be a Camera; got {type(camera).__name__}")
    R = np.asarray(R, np.float64)
    K_new = np.asarray(K_new, np.float64)
    if R.shape != (3, 3) or K_new.shape not in ((3, 3), (3, 4)):
        raise InputError(f"R must be 3x3 and K_new 3x3 or 3x4; got {R.shape} and {K_new.shape}")
    w, h = (int(s) for s in (size or camera.size))
    map_x = np.empty((h, w), np.float32)
    map_y = np.empty((h, w), np.float32)
    _kernels.rectify_map(camera.K, camera.dist, np.ascontiguousarray(R.T),
                         np.linalg.inv(K_new[:, :3]), w, h, map_x, map_y)
    return map_x, map_y


def _fixed_maps(maps):
    import cv2

    return cv2.convertMaps(maps[0], maps[1], cv2.CV_16SC2)


def undistort_image(image, camera: Camera, K_new=None):
    """Remove lens distortion from one image (bilinear), keeping ``K`` unless ``K_new`` is given.

    The image is resampled through :func:`undistort_rectify_map` with ``R = I`` (no rotation):
    every output pixel is the bilinear sample, through ``camera``'s distortion model, of the
    source pixel that sees the same ray.

    Parameters
    ----------
    image : (H, W) or (H, W, C) uint8 array_like
        Distorted image taken by ``camera``; ``(W, H)`` must equal ``camera.size``. Colour
        channels are resampled independently and kept.
    camera : Camera
        Camera that took ``image``: intrinsics ``K`` (pixels) and distortion coefficients.
    K_new : (3, 3) or (3, 4) array_like, optional
        Pinhole intrinsics (pixels) of the undistorted image; default ``camera.K``. Only the
        left 3x3 block of a (3, 4) projection matrix is used.

    Returns
    -------
    ndarray, same shape as ``image``, uint8
        Undistorted image, ``(H, W)`` the camera's size; pixels whose source falls outside
        ``image`` (or behind the camera) are 0.

    Raises
    ------
    InputError
        If ``image`` is empty or not uint8, if its size differs from ``camera.size``, or if
        ``K_new`` is not 3x3 or 3x4.
    """
    import cv2

    a = np.asarray(image)
    if a.dtype != np.uint8:
        as_gray_u8(a, "image")  # raises with the standard message
    w, h = camera.size
    if a.shape[:2] != (h, w):
        raise InputError(f"image must be {w}x{h} (the camera's size); got {a.shape[1]}x{a.shape[0]}")
    mx, my = undistort_rectify_map(camera, np.eye(3), camera.K if K_new is None else K_new)
    return cv2.remap(np.ascontiguousarray(a), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
