"""Chessboard calibration targets: board geometry and corner detection (OpenCV).

A board ``9x6`` has 9 x 6 *inner* corners (OpenCV's ``patternSize = (9, 6)``), i.e. 10 x 7
squares. Corner ``k`` of a view is at board coordinates ``(k % cols, k // cols) * square``
metres on the plane ``Z = 0`` of the board frame (x along a row, y down the columns), the order
in which OpenCV returns detected corners.

Order ambiguity: a board whose inner-corner counts are both odd (e.g. 13x9, 14x10 squares) looks
the same after a 180 degree turn, so detectors may number its corners from either end; boards
with one even count (9x6) are unambiguous for ``findChessboardCornersSB``. Single-camera
calibration does not care; stereo calibration re-orders the right view to match the left
(:func:`stereoslam.camera.calibrate.align_corner_order`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from stereoslam._validate import as_gray_u8
from stereoslam.errors import ConfigError, InputError

DETECTORS = ("auto", "sb", "classic")


@dataclass(frozen=True)
class BoardSpec:
    """Geometry of a chessboard target.

    Attributes
    ----------
    cols, rows : int
        Inner corners per row and per column (OpenCV ``patternSize = (cols, rows)``).
    square : float
        Side of one square in metres.
    """

    cols: int = 9
    rows: int = 6
    square: float = 0.025

    def __post_init__(self):
        if self.cols < 2 or self.rows < 2:
            raise ConfigError(f"a board needs at least 2x2 inner corners; got {self.cols}x{self.rows}")
        if self.cols == self.rows:
            raise ConfigError(
                f"a square board ({self.cols}x{self.rows}) has an ambiguous corner order; "
                "use different numbers of inner corners per row and column"
            )
        if not (np.isfinite(self.square) and self.square > 0):
            raise ConfigError(f"square size must be a positive number of metres; got {self.square}")

    @classmethod
    def parse(cls, text: str, square: float) -> BoardSpec:
        """``"9x6"`` (inner corners, columns x rows) and the square size in metres."""
        m = re.fullmatch(r"\s*(\d+)\s*[xX*]\s*(\d+)\s*", str(text))
        if not m:
            raise ConfigError(f"board must look like '9x6' (inner corners cols x rows); got {text!r}")
        return cls(int(m.group(1)), int(m.group(2)), float(square))

    @property
    def pattern_size(self) -> tuple[int, int]:
        return (self.cols, self.rows)

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    def object_points(self) -> np.ndarray:
        """``(cols * rows, 3)`` float64 corner coordinates in the board frame, metres."""
        j, i = np.mgrid[0 : self.rows, 0 : self.cols]
        xy = np.column_stack([i.ravel(), j.ravel()]).astype(np.float64) * self.square
        return np.column_stack([xy, np.zeros(len(xy))])

    def __str__(self) -> str:
        return f"{self.cols}x{self.rows}"


@dataclass(frozen=True)
class DetectConfig:
    """Corner detection options.

    Attributes
    ----------
    method : {"auto", "sb", "classic"}
        ``"classic"``: ``cv2.findChessboardCorners`` followed by ``cv2.cornerSubPix`` (the more
        accurate on sharp images: about 0.05 px median error on our synthetic views against
        0.1 px). ``"sb"``: ``cv2.findChessboardCornersSB`` (sector-based; more robust to blur,
        noise and strong perspective). ``"auto"``: classic, and SB where classic fails.
    subpix_window : int
        Half-size of the ``cornerSubPix`` search window (classic only).
    """

    method: str = "auto"
    subpix_window: int = 5

    def __post_init__(self):
        if self.method not in DETECTORS:
            raise ConfigError(f"detector method must be one of {DETECTORS}; got {self.method!r}")
        if self.subpix_window < 1:
            raise ConfigError(f"subpix_window must be >= 1; got {self.subpix_window}")


def find_chessboard_corners(image, board: BoardSpec, config: DetectConfig | None = None):
    """Find the inner corners of ``board`` in one image.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) uint8
    board : BoardSpec
    config : DetectConfig, optional

    Returns
    -------
    corners : (cols * rows, 2) float64 or None
        Pixel coordinates ``(u, v)`` in OpenCV's order, or None when the board is not found.
    """
    import cv2

    cfg = config or DetectConfig()
    if not isinstance(board, BoardSpec):
        raise InputError(f"board must be a BoardSpec; got {type(board).__name__}")
    gray = as_gray_u8(image, "calibration image")
    found, corners = False, None
    if cfg.method in ("classic", "auto"):
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        found, corners = cv2.findChessboardCorners(gray, board.pattern_size, flags=flags)
        if found:
            w = cfg.subpix_window
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 50, 1e-4)
            corners = cv2.cornerSubPix(gray, corners.astype(np.float32), (w, w), (-1, -1), crit)
    if not found and cfg.method in ("sb", "auto"):
        flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
        found, corners = cv2.findChessboardCornersSB(gray, board.pattern_size, flags=flags)
    if not found or corners is None:
        return None
    return np.asarray(corners, dtype=np.float64).reshape(-1, 2)


def detect_chessboard_corners(images: Sequence, board: BoardSpec, config: DetectConfig | None = None,
                              names: Sequence[str] | None = None) -> list:
    """Run :func:`find_chessboard_corners` on every view; all views must share one size.

    Parameters
    ----------
    images : sequence of (H, W) or (H, W, 3) uint8
    board : BoardSpec
    names : sequence of str, optional
        View names used in error messages (file names); default ``view 0``, ``view 1``...

    Returns
    -------
    list of ((cols * rows, 2) float64 or None), one per view.

    Raises
    ------
    InputError
        No images, or images of different sizes (the message names them).
    """
    images = list(images)
    names = _view_names(names, len(images))
    if not images:
        raise InputError("no calibration images given")
    shapes = [np.shape(im)[:2] for im in images]
    if len(set(shapes)) > 1:
        first = shapes[0]
        odd = [f"{n} is {s[1]}x{s[0]}" for n, s in zip(names, shapes, strict=True) if s != first]
        raise InputError(
            f"calibration images must all have the same size; {names[0]} is {first[1]}x{first[0]} "
            f"but {', '.join(odd)}"
        )
    return [find_chessboard_corners(im, board, config) for im in images]


def _view_names(names, n: int) -> list[str]:
    if names is None:
        return [f"view {i}" for i in range(n)]
    names = [str(s) for s in names]
    if len(names) != n:
        raise InputError(f"got {len(names)} view names for {n} views")
    return names


def draw_corners(image, board: BoardSpec, corners) -> np.ndarray:
    """RGB copy of ``image`` with the detected corners drawn (OpenCV's colour order rows)."""
    import cv2

    gray = as_gray_u8(image, "image")
    rgb = cv2.cvtColor(gray, cv2.COLOR_GRAY2RGB)
    if corners is not None:
        c = np.asarray(corners, dtype=np.float32).reshape(-1, 1, 2)
        cv2.drawChessboardCorners(rgb, board.pattern_size, c, True)
    return rgb
