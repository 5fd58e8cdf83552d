"""Colour-transition stereo through a CAM (ChipVision2, section 3.7).

Exact definition (per image row y of the rectified, segmented left and right images):

1. A transition is a position x >= 1 with ``cls[x] != cls[x-1]``: (x, from = cls[x-1],
   to = cls[x]); the row's transitions go in scan order into FIFO_l and FIFO_r.
2. The CAM holds the first ``cam_size`` (8) left transitions not yet shifted out.
3. Each right transition r, in order: the CAM entries are checked in address order; an entry
   with the same (from, to) whose disparity ``d = x_l - x_r`` is in range,
   ``min_disparity <= d < max_disparity``, is a good match: the result (row, x_l, x_r, d, from,
   to, kind=full) goes to FIFO_res, and that entry and all lower addresses are shifted out (the
   CAM refills from FIFO_l).
4. Partial match (no good full match): the first CAM entry in range whose from colour equals r's
   from colour is searched, then a later CAM entry in range whose to colour equals r's to colour;
   only if both are found two results are stored, first the from-match (kind=partial-from), then
   the to-match (kind=partial-to), both with x_r of r ("inferring one extra transition"), and
   the CAM shifts out through the to-match.
5. Otherwise the next right transition is analysed.

Disparity follows the project's convention x_right = x_left - d. Mean x is (x_l + x_r) / 2.

The range is half-open like every searched range of the project (``max_disparity`` is
exclusive, as in :func:`stereoslam.stereo.compute_disparity`). The paper's "predetermined range
(150 pixels in our case)" is read as ``0 <= d <= 150``, so the defaults are ``min_disparity=0``,
``max_disparity=151``, which give the same matches as the earlier inclusive ``max_disparity=150``.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_int, check_same_shape
from stereoslam.errors import InputError
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.ball import BallDetection
from stereoslam.robocup.majority import check_classes

KIND_NAMES = {K.KIND_FULL: "full", K.KIND_PARTIAL_FROM: "partial-from", K.KIND_PARTIAL_TO: "partial-to"}


@dataclass(frozen=True)
class TransitionStereoConfig:
    """Parameters of the CAM transition matcher.

    Parameters
    ----------
    cam_size : int
        CAM entries, 1..64 (ChipVision2: 8).
    min_disparity, max_disparity : int
        Match range ``min_disparity <= x_l - x_r < max_disparity`` in pixels (exclusive end).
        Default 0..151: the paper's "range 150 pixels" read as ``0 <= d <= 150``.
    partial : bool
        Infer an extra transition from partial matches (step 4).
    max_results : int
        Capacity of FIFO_res; matches beyond it are dropped.

    Attributes
    ----------
    num_disparities : int
        ``max_disparity - min_disparity`` (read-only).
    """

    cam_size: int = 8
    min_disparity: int = 0
    max_disparity: int = 151
    partial: bool = True
    max_results: int = 1 << 18

    def __post_init__(self):
        object.__setattr__(self, "cam_size", check_int("cam_size", self.cam_size, 1, 64))
        lo = check_int("min_disparity", self.min_disparity, 0)
        object.__setattr__(self, "min_disparity", lo)
        object.__setattr__(self, "max_disparity", check_int("max_disparity", self.max_disparity, lo + 1))
        object.__setattr__(self, "partial", check_bool("partial", self.partial))
        object.__setattr__(self, "max_results", check_int("max_results", self.max_results, 1))

    @property
    def num_disparities(self) -> int:
        """``max_disparity - min_disparity``."""
        return self.max_disparity - self.min_disparity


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
    out = K.transition_stereo(a, b, c.cam_size, c.min_disparity, c.max_disparity, c.partial, c.max_results)
    return TransitionMatches.from_array(out)


def ball_disparity(matches: TransitionMatches, ball: BallDetection, ball_id: int, margin_px: int = 3) -> float:
    """Median disparity of the full matches of transitions into or out of the ball colour inside
    the ball's box.

    Parameters
    ----------
    matches : TransitionMatches
    ball : BallDetection
        Box in the left image.
    ball_id : int
        Class ID of the ball colour.
    margin_px : int
        Widening of the box, pixels (>= 0).

    Returns
    -------
    float
        Disparity in pixels; NaN when the ball was not found or no match lies in its box.
    """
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
        self.n = K.match_row(self.y, *self._l, nl, *self._r, nr, self.c.cam_size, self.c.min_disparity,
                             self.c.max_disparity, self.c.partial, self.out, self.n)
        self.y += 1

    def result(self) -> TransitionMatches:
        return TransitionMatches.from_array(self.out[:self.n])
