"""The ChipVision2 programs: ball + lines, colour-transition stereo, Harris corners.

``ball_lines`` is the first program (HSI -> segmentation -> majority -> ball finder and
Linealyzer); ``stereo_transitions`` the second (segmentation and majority of both images, CAM
transition matching, ball distance from the ball's transitions); ``harris`` the third (delegated to
:mod:`stereoslam.features` when available).

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.errors import InputError
from stereoslam.robocup.ball import BallDetection, BallFinderConfig, find_ball
from stereoslam.robocup.colour_table import ColourTable
from stereoslam.robocup.lines import LinealyzerConfig, Lines, find_lines
from stereoslam.robocup.majority import MajorityConfig, majority_filter
from stereoslam.robocup.segment import segment_colours
from stereoslam.robocup.transitions import (
    TransitionMatches,
    TransitionStereoConfig,
    ball_disparity,
    match_transitions,
)

PROGRAMS = ("ball-lines", "stereo-transitions", "harris")


@dataclass(frozen=True)
class RoboCupConfig:
    """Everything the programs need; defaults from ChipVision2."""

    table: ColourTable = field(default_factory=ColourTable)
    majority: MajorityConfig = field(default_factory=MajorityConfig)
    ball: BallFinderConfig = field(default_factory=BallFinderConfig)
    lines: LinealyzerConfig = field(default_factory=LinealyzerConfig)
    stereo: TransitionStereoConfig = field(default_factory=TransitionStereoConfig)
    line_class: str = "white"
    carpet_class: str = "green"

    def __post_init__(self):
        for name in (self.ball.ball_class, self.line_class, self.carpet_class):
            self.table.class_id(name)  # raises for a class the table lacks


@dataclass(frozen=True)
class BallLinesResult:
    """Output of the ball-lines program: class image (H, W) uint8, ball box, lines."""

    classes: np.ndarray
    ball: BallDetection
    lines: Lines


def classify(rgb, config: RoboCupConfig | None = None) -> np.ndarray:
    """HSI + segmentation + majority filter.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        One RGB camera image.
    config : RoboCupConfig, optional
        Only its colour ``table`` and ``majority`` window are used; the defaults when None.

    Returns
    -------
    (H, W) uint8
        Class IDs of ``config.table`` after the majority filter.
    """
    config = config or RoboCupConfig()
    return majority_filter(segment_colours(rgb, config.table), config.majority)


def ball_lines(rgb, config: RoboCupConfig | None = None) -> BallLinesResult:
    """Program 1: find the ball and the straight lines in one RGB image.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        The (left) camera image; no second image is needed.
    config : RoboCupConfig, optional
        Colour table, filter, ball finder and Linealyzer settings; the defaults when None.

    Returns
    -------
    BallLinesResult
        The class image of :func:`classify`, the ball's box and the valid lines.
    """
    config = config or RoboCupConfig()
    t = config.table
    cls = classify(rgb, config)
    ball = find_ball(cls, t.class_id(config.ball.ball_class), config.ball)
    lines = find_lines(cls, t.class_id(config.line_class), t.class_id(config.carpet_class), config.lines)
    return BallLinesResult(cls, ball, lines)


@dataclass(frozen=True)
class StereoTransitionsResult:
    """Output of the stereo-transitions program; ``ball_depth_m`` needs focal and baseline."""

    classes_left: np.ndarray
    classes_right: np.ndarray
    matches: TransitionMatches
    ball: BallDetection
    ball_disparity: float
    ball_depth_m: float


def stereo_transitions(left_rgb, right_rgb, config: RoboCupConfig | None = None, *, focal_px: float | None = None,
                       baseline_m: float | None = None, doffs_px: float = 0.0) -> StereoTransitionsResult:
    """Program 2: colour-transition stereo of a rectified RGB pair, with the ball's distance.

    Parameters
    ----------
    left_rgb, right_rgb : (H, W, 3) uint8
        Rectified pair.
    config : RoboCupConfig
    focal_px, baseline_m : float, optional
        Rectified focal length (px) and baseline (m); when given, ``ball_depth_m = f B / (d + doffs_px)``.
    doffs_px : float
        The rig's disparity offset (:attr:`~stereoslam.camera.model.StereoRig.doffs`, pixels); 0 for
        equal principal points.

    Returns
    -------
    StereoTransitionsResult
        Class images, FIFO_res, the ball box, its disparity (px; NaN when unknown) and depth (m;
        NaN without ``focal_px``/``baseline_m``).
    """
    config = config or RoboCupConfig()
    if (focal_px is None) != (baseline_m is None):
        raise InputError("give both focal_px and baseline_m, or neither")
    if focal_px is not None and (focal_px <= 0 or baseline_m <= 0):
        raise InputError(f"focal_px and baseline_m must be > 0; got {focal_px}, {baseline_m}")
    cl = classify(left_rgb, config)
    cr = classify(right_rgb, config)
    matches = match_transitions(cl, cr, config.stereo)
    ball_id = config.table.class_id(config.ball.ball_class)
    ball = find_ball(cl, ball_id, config.ball)
    d = ball_disparity(matches, ball, ball_id)
    e = d + doffs_px
    z = float(focal_px * baseline_m / e) if (focal_px is not None and e == e and e > 0) else float("nan")
    return StereoTransitionsResult(cl, cr, matches, ball, d, z)


def harris_program(left_rgb, right_rgb=None) -> dict:
    """Program 3: Harris-Stephens corners of one or both images via :mod:`stereoslam.features`.

    Parameters
    ----------
    left_rgb : (H, W, 3) or (H, W) uint8
    right_rgb : (H, W, 3) or (H, W) uint8, optional

    Returns
    -------
    dict
        ``{"left": (N, 2) float32 (u, v), "right": ...}`` (``"right"`` only with ``right_rgb``).
    """
    try:
        from stereoslam.features.detect import detect_corners  # the features engineer's module
    except ImportError as exc:
        raise InputError("the harris program needs stereoslam.features.detect.detect_corners, "
                         "which is not available in this installation") from exc
    import cv2

    out = {}
    for key, img in (("left", left_rgb), ("right", right_rgb)):
        if img is None:
            continue
        arr = np.asarray(img)
        grey = cv2.cvtColor(arr, cv2.COLOR_RGB2GRAY) if arr.ndim == 3 else arr
        res = detect_corners(grey, detector="harris")
        uv = getattr(res, "uv", res)
        out[key] = np.asarray(uv, np.float32).reshape(-1, 2)
    return out
