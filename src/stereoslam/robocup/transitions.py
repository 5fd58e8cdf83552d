"""Colour-transition stereo through a CAM (seed 002, section 3.7).

Exact definition (per image row y of the rectified, segmented left and right images):

1. A transition is a position x >= 1 with ``cls[x] != cls[x-1]``: (x, from = cls[x-1],
   to = cls[x]); the row's transitions go in scan order into FIFO_l and FIFO_r.
2. The CAM holds the first ``cam_size`` (8) left transitions not yet shifted out.
3. Each right transition r, in order: the CAM entries are checked in address order; an entry
   with the same (from, to) whose disparity ``d = x_l - x_r`` is in 0..max_disparity (150) is a
   good match: the result (row, x_l, x_r, d, from, to, kind=full) goes to FIFO_res, and that
   entry and all lower addresses are shifted out (the CAM refills from FIFO_l).
4. Partial match (no good full match): the first CAM entry in range whose from colour equals r's
   from colour is searched, then a later CAM entry in range whose to colour equals r's to colour;
   only if both are found two results are stored, first the from-match (kind=partial-from), then
   the to-match (kind=partial-to), both with x_r of r ("inferring one extra transition"), and
   the CAM shifts out through the to-match.
5. Otherwise the next right transition is analysed.

Disparity follows the project's convention x_right = x_left - d. Mean x is (x_l + x_r) / 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_same_shape
from stereoslam.errors import ConfigError, InputError
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.ball import BallDetection
from stereoslam.robocup.majority import check_classes

KIND_NAMES = {K.KIND_FULL: "full", K.KIND_PARTIAL_FROM: "partial-from", K.KIND_PARTIAL_TO: "partial-to"}


@dataclass(frozen=True)
class TransitionStereoConfig:
    """cam_size: CAM entries (8); max_disparity: match range in px (150); partial: partial matches."""

    cam_size: int = 8
    max_disparity: int = 150
    partial: bool = True
    max_results: int = 1 << 18

    def __post_init__(self):
        if not 1 <= self.cam_size <= 64:
            raise ConfigError(f"cam_size must be in 1..64; got {self.cam_size}")
        if self.max_disparity < 0:
            raise ConfigError(f"max_disparity must be >= 0; got {self.max_disparity}")
        if self.max_results < 1:
            raise ConfigError(f"max_results must be >= 1; got {self.max_results}")


@dataclass(frozen=True)
class TransitionMatches:
    """FIFO_res: one entry per matched transition, all (N,) int32 except ``mean_x`` float32."""

    row: np.ndarray
    x_left: np.ndarray
    x_right: np.ndarray
    disparity: np.ndarray
    cfrom: np.ndarray
    cto: np.ndarray
    kind: np.ndarray

    @property
    def mean_x(self) -> np.ndarray:
        return ((self.x_left + self.x_right) / 2.0).astype(np.float32)

    def __len__(self) -> int:
        return int(self.row.shape[0])

    @classmethod
    def from_array(cls, a: np.ndarray) -> TransitionMatches:
        a = a.astype(np.int32)
        return cls(a[:, K.R_ROW], a[:, K.R_XL], a[:, K.R_XR], a[:, K.R_D], a[:, K.R_FROM], a[:, K.R_TO],
                   a[:, K.R_KIND])

    def to_list(self, names: dict[int, str] | None = None) -> list[dict]:
        names = names or {}
        mx = self.mean_x
        return [{"row": int(self.row[i]), "disparity": int(self.disparity[i]), "mean_x": float(mx[i]),
                 "x_left": int(self.x_left[i]), "x_right": int(self.x_right[i]),
                 "from": names.get(int(self.cfrom[i]), int(self.cfrom[i])),
                 "to": names.get(int(self.cto[i]), int(self.cto[i])), "kind": KIND_NAMES[int(self.kind[i])]}
                for i in range(len(self))]


def match_transitions(cls_left, cls_right, config: TransitionStereoConfig | None = None) -> TransitionMatches:
    """Match colour transitions of a rectified pair of class images row by row.

    Parameters
    ----------
    cls_left, cls_right : (H, W) uint8
        Segmented (majority-filtered) left and right images, class IDs 0..15.
    config : TransitionStereoConfig

    Returns
    -------
    TransitionMatches
    """
    c = config or TransitionStereoConfig()
    a = check_classes(cls_left, "cls_left")
    b = check_classes(cls_right, "cls_right")
    check_same_shape(a, b, "left and right class images")
    out = K.transition_stereo(a, b, c.cam_size, c.max_disparity, c.partial, c.max_results)
    return TransitionMatches.from_array(out)


def ball_disparity(matches: TransitionMatches, ball: BallDetection, ball_id: int, margin_px: int = 3) -> float:
    """Median disparity (px) of the full matches of transitions into or out of the ball colour
    inside the ball's box (widened by ``margin_px``); NaN when none."""
    if not ball.found:
        return float("nan")
    if margin_px < 0:
        raise InputError(f"margin_px must be >= 0; got {margin_px}")
    sel = ((matches.kind == K.KIND_FULL) & ((matches.cfrom == ball_id) | (matches.cto == ball_id))
           & (matches.row >= ball.min_y) & (matches.row <= ball.max_y)
           & (matches.x_left >= ball.min_x - margin_px) & (matches.x_left <= ball.max_x + 1 + margin_px))
    if not np.any(sel):
        return float("nan")
    return float(np.median(matches.disparity[sel]))


class TransitionStereoStream:
    """Streaming form: ``push_rows(left_row, right_row)`` per rectified row pair; ``result()``."""

    def __init__(self, width: int, config: TransitionStereoConfig | None = None):
        if width < 2:
            raise InputError(f"width must be >= 2; got {width}")
        self.c = config or TransitionStereoConfig()
        self.width = int(width)
        self._l = [np.empty(width, np.int64) for _ in range(3)]
        self._r = [np.empty(width, np.int64) for _ in range(3)]
        self.out = np.zeros((self.c.max_results, K.RESULT_FIELDS), np.int64)
        self.n = 0
        self.y = 0

    def push_rows(self, left_row, right_row) -> None:
        lr = np.ascontiguousarray(left_row, dtype=np.uint8)
        rr = np.ascontiguousarray(right_row, dtype=np.uint8)
        if lr.shape != (self.width,) or rr.shape != (self.width,):
            raise InputError(f"rows must have shape ({self.width},); got {lr.shape} and {rr.shape}")
        nl = K.transitions_row(lr, *self._l)
        nr = K.transitions_row(rr, *self._r)
        self.n = K.match_row(self.y, *self._l, nl, *self._r, nr, self.c.cam_size, self.c.max_disparity,
                             self.c.partial, self.out, self.n)
        self.y += 1

    def result(self) -> TransitionMatches:
        return TransitionMatches.from_array(self.out[:self.n])
