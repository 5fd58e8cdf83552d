"""Ball finder (ChipVision2, section 3.5): the row logic, as a per-row state machine.

Rules, per row y, scanning x left to right over the class image:

1. Two consecutive ball-class pixels (x-1, x) are a red point. If the running x extent is empty
   it becomes [x-1, x]; else, if x-1 < min_x - noise_px or x > max_x + noise_px the point is
   noise and ignored; else min_x/max_x grow to include it. An accepted point marks the row red.
2. After the row: if it is red, max_y = y, and min_y = y if the previous row was not red. The
   extent is then checked: if (max_x - min_x + 1) >= min_width and (max_y - min_y + 1) >=
   min_height the ball is found. Of several balls found in a frame the largest box is kept.
3. A row without red after a red row resets all running min/max values.
4. No ball: min > max is reported (``min_x = min_y = 2**30``, ``max_x = max_y = -1``).

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_int
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.majority import check_classes


@dataclass(frozen=True)
class BallFinderConfig:
    """ball_class: colour class of the ball; noise_px: the paper's 50 px; min_width/min_height:
    "big enough" (px)."""

    ball_class: str = "orange"
    noise_px: int = 50
    min_width: int = 3
    min_height: int = 3

    def __post_init__(self):
        for name, lo in (("noise_px", 0), ("min_width", 2), ("min_height", 1)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo))


@dataclass(frozen=True)
class BallDetection:
    """Bounding box (inclusive, pixels) of the ball; ``found`` is False when min > max."""

    min_x: int
    max_x: int
    min_y: int
    max_y: int

    @property
    def found(self) -> bool:
        return self.min_x <= self.max_x and self.min_y <= self.max_y

    @property
    def centre(self) -> tuple[float, float]:
        """(u, v) centre of the box in pixels; NaN when not found."""
        if not self.found:
            return (float("nan"), float("nan"))
        return ((self.min_x + self.max_x) / 2.0, (self.min_y + self.max_y) / 2.0)

    @property
    def radius_px(self) -> float:
        if not self.found:
            return float("nan")
        return (self.max_x - self.min_x + 1 + self.max_y - self.min_y + 1) / 4.0

    def to_dict(self) -> dict:
        return {"found": self.found, "min_x": self.min_x, "max_x": self.max_x, "min_y": self.min_y,
                "max_y": self.max_y, "centre_uv": list(self.centre) if self.found else None}


def find_ball(cls, ball_id: int, config: BallFinderConfig | None = None) -> BallDetection:
    """Run the ball finder over a (majority-filtered) class image.

    Parameters
    ----------
    cls : (H, W) uint8
        Class IDs 0..15.
    ball_id : int
        Class ID of the ball colour (``table.class_id(config.ball_class)``).
    config : BallFinderConfig

    Returns
    -------
    BallDetection
        Inclusive bounding box in pixels; ``found`` is False when no ball was seen.
    """
    config = config or BallFinderConfig()
    st = K.ball_frame(check_classes(cls), int(ball_id), config.noise_px, config.min_width, config.min_height)
    return BallDetection(int(st[K.B_FMINX]), int(st[K.B_FMAXX]), int(st[K.B_FMINY]), int(st[K.B_FMAXY]))


class BallFinderStream:
    """Streaming form: ``push_row(row)`` per image row, ``result()`` at the end of the frame."""

    def __init__(self, ball_id: int, config: BallFinderConfig | None = None):
        self.config = config or BallFinderConfig()
        self.ball_id = int(ball_id)
        self.state = np.zeros(K.BALL_STATE_SIZE, np.int64)
        K.ball_reset(self.state)
        self.y = 0

    def push_row(self, row) -> None:
        row = np.ascontiguousarray(row, dtype=np.uint8)
        K.ball_row(row, self.y, self.ball_id, self.config.noise_px, self.config.min_width,
                   self.config.min_height, self.state)
        self.y += 1

    def result(self) -> BallDetection:
        s = self.state
        return BallDetection(int(s[K.B_FMINX]), int(s[K.B_FMAXX]), int(s[K.B_FMINY]), int(s[K.B_FMAXY]))
