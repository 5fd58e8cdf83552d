"""Pictures of the RoboCup programs' results: colourised class maps and detection overlays.

Pure functions, images in and images out; ``stereoslam robocup`` writes them
(:mod:`stereoslam.pipeline.runs.robocup`).
"""

from __future__ import annotations

import numpy as np

from stereoslam.robocup.colour_table import ColourTable


def colourise_classes(cls: np.ndarray, table: ColourTable) -> np.ndarray:
    """Display image of a class image (colours by class name).

    Parameters
    ----------
    cls : (H, W) uint8
        Class IDs 0..15.
    table : ColourTable
        Names the IDs.

    Returns
    -------
    (H, W, 3) uint8 RGB
    """
    by_name = {"background": (60, 60, 60), "white": (255, 255, 255), "black": (0, 0, 0), "red": (220, 30, 30),
               "orange": (255, 140, 0), "green": (30, 150, 40), "yellow": (240, 220, 20),
               "light_blue": (80, 170, 255), "magenta": (220, 40, 200)}
    lut = np.zeros((16, 3), np.uint8)
    for cid, name in table.names().items():
        lut[cid] = by_name.get(name, (128, 128, 128))
    return lut[cls]


def draw_ball_lines(rgb: np.ndarray, ball, lines) -> np.ndarray:
    """Overlay: ball box in magenta, lines in red with start (cyan) and end (yellow) markers.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        The image the detections came from.
    ball : BallDetection
    lines : Lines

    Returns
    -------
    (H, W, 3) uint8 RGB
        A copy with the overlay.
    """
    import cv2

    img = np.ascontiguousarray(rgb.copy())
    if ball.found:
        cv2.rectangle(img, (ball.min_x, ball.min_y), (ball.max_x, ball.max_y), (255, 0, 255), 1)
    for s, e in zip(lines.start_uv.tolist(), lines.end_uv.tolist(), strict=True):
        cv2.line(img, tuple(s), tuple(e), (255, 0, 0), 1)
        cv2.circle(img, tuple(s), 3, (0, 255, 255), 1)
        cv2.circle(img, tuple(e), 3, (255, 255, 0), 1)
    return img
