"""Streaming colour pipeline of ChipVision2: HSI hue -> class -> majority filter ->
ball finder and Linealyzer, and colour-transition stereo through FIFOs and an 8-entry CAM.

Input pixels are packed RGB words ``R << 16 | G << 8 | B`` (24 bits, one per clock; see
:func:`pack_rgb`).

* :class:`ClassifyStage` (1x1, no line buffer): the integer Kender/hexcone hue of
  :mod:`stereoslam.robocup.hsi` (the robocup engineer's per-pixel ``hue_pixel``) and the
  thresholds of the colour table -> 4-bit class id.
* :class:`MajorityStage` (``n x n`` window generator on 4-bit ids): the vote of
  :func:`stereoslam.robocup.majority.majority_filter`, window clipped at the frame (pixels
  outside are marked with the out-of-range id 16 and not counted).
* Row consumers: the ball finder and the Linealyzer are per-row state machines; their
  streaming forms :class:`stereoslam.robocup.ball.BallFinderStream` and
  :class:`stereoslam.robocup.lines.LinealyzerStream` are fed each filtered row.
* :class:`CamTransitionStereo`: an explicit model of §3.7: per camera, each class change in
  the row (x of the first pixel of the new class, from, to) is pushed into FIFO_l / FIFO_r as
  the pixels arrive; after the row, the CAM is loaded with up to ``cam_size`` entries of
  FIFO_l; every FIFO_r entry is compared with the CAM in address order (same from/to colours,
  ``min_disparity <= x_l - x_r < max_disparity``, by default ``0 <= d <= 150``, the paper's
  "range 150 pixels"); a good match is written to FIFO_res and shifts the
  matched and lower addresses out of the CAM, which is refilled from FIFO_l; otherwise partial
  matches (from colour, then to colour at a higher address) infer an extra transition. It is an
  independent implementation checked against
  :func:`stereoslam.robocup.transitions.match_transitions`.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_int, check_odd
from stereoslam.errors import ConfigError, InputError
from stereoslam.hw import _kernels as K
from stereoslam.hw.stream import BlockChain, StreamBlock, WindowStage

OUTSIDE = 16


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """Pack RGB pixels into 24-bit words, one per clock.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        RGB image.

    Returns
    -------
    (H, W) uint32
        Words ``R << 16 | G << 8 | B``.
    """
    a = np.asarray(rgb)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"expected an (H, W, 3) uint8 RGB image; got {a.dtype} {a.shape}")
    a = a.astype(np.uint32)
    return (a[..., 0] << 16) | (a[..., 1] << 8) | a[..., 2]


@dataclass(frozen=True)
class ColourConfig:
    """Parameters of the colour pipeline.

    Parameters
    ----------
    colour_table : str or None
        Path of a colour-table TOML (:func:`stereoslam.robocup.colour_table.load_colour_table`);
        None = the default table.
    majority_n : int
        Odd majority window size (ChipVision2's ``n``), 1..15.
    """

    colour_table: str | None = None
    majority_n: int = 3

    def __post_init__(self):
        object.__setattr__(self, "majority_n", check_odd("majority_n", self.majority_n, 1, 15))

    def robocup_config(self):
        """The equivalent :class:`stereoslam.robocup.programs.RoboCupConfig`."""
        from stereoslam.robocup.colour_table import ColourTable, load_colour_table
        from stereoslam.robocup.majority import MajorityConfig
        from stereoslam.robocup.programs import RoboCupConfig

        table = load_colour_table(self.colour_table) if self.colour_table else ColourTable()
        return RoboCupConfig(table=table, majority=MajorityConfig(self.majority_n))


class ClassifyStage(WindowStage):
    """Packed RGB word -> 4-bit colour class id, one per clock (no line buffer)."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, table):
        from stereoslam.robocup.hsi import variant_code

        self._setup(width, height, 1, 1, "constant", 0, (np.uint32,))
        self.table = table
        self._args = (variant_code(table.hue_variant), table.white, table.black, table.min_chroma,
                      table.white_id, table.black_id, table.hue_lut())

    def compute(self, stacks, yo, x0, x1):
        out = np.empty(x1 - x0, np.uint8)
        K.classify_row(stacks[0], x0, x1, *self._args, out)
        return out


class MajorityStage(WindowStage):
    """``n x n`` majority filter on 4-bit class ids (window clipped at the frame)."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, n: int = 3):
        self._setup(width, height, n, n, "constant", OUTSIDE, (np.uint8,))

    def compute(self, stacks, yo, x0, x1):
        out = np.empty(x1 - x0, np.uint8)
        K.majority_row(stacks[0], self.rx, x0, x1, OUTSIDE, out)
        return out


class ClassBlock(BlockChain):
    """Classify + majority: packed RGB stream in, filtered class-id stream out."""

    def __init__(self, width: int, height: int, config: ColourConfig | None = None):
        self.config = config or ColourConfig()
        self.robocup = self.config.robocup_config()
        super().__init__([ClassifyStage(width, height, self.robocup.table),
                          MajorityStage(width, height, self.config.majority_n)])


class CamTransitionStereo:
    """FIFO_l, FIFO_r, an ``cam_size``-entry CAM and FIFO_res (ChipVision2, §3.7), fed one class
    id per camera per clock (:meth:`clock`) or one row per camera (:meth:`push_rows`).

    Results are rows ``(row, x_left, x_right, disparity, from, to, kind)`` in FIFO_res order,
    ``kind`` 0 full, 1 partial-from, 2 partial-to (the robocup module's codes).

    Parameters
    ----------
    width : int
        Row length, pixels.
    cam_size : int
        CAM entries (ChipVision2: 8).
    min_disparity, max_disparity : int
        A CAM entry matches when ``min_disparity <= x_l - x_r < max_disparity`` (exclusive end, the
        project's convention). The default 0..151 is the paper's "range 150 pixels", read as
        ``0 <= d <= 150``.
    partial : bool
        Infer a transition from partial (from-colour, then to-colour) matches.
    """

    def __init__(self, width: int, cam_size: int = 8, *, min_disparity: int = 0, max_disparity: int = 151,
                 partial: bool = True):
        self.width = check_int("width", width, 1)
        self.cam_size = check_int("cam_size", cam_size, 1)
        self.min_disparity = check_int("min_disparity", min_disparity, 0)
        self.max_disparity = check_int("max_disparity", max_disparity, self.min_disparity + 1)
        self.partial = check_bool("partial", partial)
        self.reset()

    def reset(self) -> None:
        self.y = 0
        self.x = 0
        self.prev = [None, None]
        self.fifo = [deque(), deque()]
        self.results: list[tuple] = []
        self.max_fifo = [0, 0]
        self.cam_loads = 0

    def clock(self, c_left: int, c_right: int) -> None:
        """One pixel of each camera's class stream."""
        for cam, c in ((0, int(c_left)), (1, int(c_right))):
            if self.x > 0 and c != self.prev[cam]:
                self.fifo[cam].append((self.x, self.prev[cam], c))
            self.prev[cam] = c
        self.max_fifo = [max(m, len(f)) for m, f in zip(self.max_fifo, self.fifo, strict=True)]
        self.x += 1
        if self.x == self.width:
            self._match_row()
            self.x = 0
            self.y += 1

    def push_rows(self, row_left: np.ndarray, row_right: np.ndarray) -> None:
        """A whole row of each camera: the same FIFO contents as ``width`` calls of
        :meth:`clock` (class changes found at once), then the CAM matching."""
        if self.x != 0:
            raise InputError("cannot push a row in the middle of a clock-fed row")
        for cam, row in ((0, row_left), (1, row_right)):
            r = np.asarray(row, np.int64)
            if r.shape != (self.width,):
                raise InputError(f"expected a row of {self.width} class ids; got shape {r.shape}")
            xs = np.flatnonzero(r[1:] != r[:-1]) + 1
            self.fifo[cam].extend(zip(xs.tolist(), r[xs - 1].tolist(), r[xs].tolist(), strict=True))
        self.max_fifo = [max(m, len(f)) for m, f in zip(self.max_fifo, self.fifo, strict=True)]
        self._match_row()
        self.y += 1

    def _in_range(self, xl: int, xr: int) -> bool:
        return self.min_disparity <= xl - xr < self.max_disparity

    def _emit(self, xl, xr, cf, ct, kind):
        self.results.append((self.y, xl, xr, xl - xr, cf, ct, kind))

    def _match_row(self) -> None:
        fl, fr = self.fifo
        cam: list[tuple] = []

        def refill():
            while len(cam) < self.cam_size and fl:
                cam.append(fl.popleft())
                self.cam_loads += 1

        refill()
        while fr:
            xr, rf, rt = fr.popleft()
            if not cam:
                break
            hit = next((a for a, (xl, lf, lt) in enumerate(cam)
                        if lf == rf and lt == rt and self._in_range(xl, xr)), -1)
            if hit >= 0:
                self._emit(cam[hit][0], xr, rf, rt, 0)
                del cam[: hit + 1]
                refill()
                continue
            if not self.partial:
                continue
            fa = next((a for a, (xl, lf, _) in enumerate(cam) if lf == rf and self._in_range(xl, xr)), -1)
            if fa < 0:
                continue
            ta = next((a for a in range(fa + 1, len(cam))
                       if cam[a][2] == rt and self._in_range(cam[a][0], xr)), -1)
            if ta < 0:
                continue
            self._emit(cam[fa][0], xr, cam[fa][1], cam[fa][2], 1)
            self._emit(cam[ta][0], xr, cam[ta][1], cam[ta][2], 2)
            del cam[: ta + 1]
            refill()
        fl.clear()
        fr.clear()

    def result_array(self) -> np.ndarray:
        """FIFO_res as an (N, 7) int64 array."""
        return np.asarray(self.results, np.int64).reshape(-1, 7)


class ColourPipeline(StreamBlock):
    """The whole colour program for one or two cameras, fed packed RGB pixels or rows.

    Output stream: the left camera's filtered class ids (latency ``majority_n // 2`` rows and
    columns). Frame results (:meth:`results`) after the last row: the ball box and lines of the
    left camera and, with two cameras, FIFO_res of the transition stereo.
    """

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, config: ColourConfig | None = None, cameras: int = 2):
        if cameras not in (1, 2):
            raise ConfigError(f"cameras must be 1 or 2; got {cameras}")
        self.config = config or ColourConfig()
        self.rc = self.config.robocup_config()
        self.cams = [ClassBlock(width, height, self.config) for _ in range(cameras)]
        self.n_inputs = cameras
        self.width, self.height = int(width), int(height)
        self.latency_rows, self.latency_cols = self.cams[0].latency_rows, self.cams[0].latency_cols
        st = self.rc.stereo
        self.stereo = CamTransitionStereo(width, st.cam_size, min_disparity=st.min_disparity,
                                          max_disparity=st.max_disparity, partial=st.partial) if cameras == 2 else None
        self._rowbuf = [[] for _ in range(cameras)]
        self.reset()

    def reset(self) -> None:
        from stereoslam.robocup.ball import BallFinderStream
        from stereoslam.robocup.lines import LinealyzerStream

        t = self.rc.table
        for c in self.cams:
            c.reset()
        self.ball = BallFinderStream(t.class_id(self.rc.ball.ball_class), self.rc.ball)
        self.lines = LinealyzerStream(self.width, t.class_id(self.rc.line_class), t.class_id(self.rc.carpet_class),
                                      self.rc.lines)
        if self.stereo is not None:
            self.stereo.reset()
        self._rowbuf = [[] for _ in self.cams]
        self._lines_result = None

    @property
    def buffer_bytes(self) -> int:
        return sum(c.buffer_bytes for c in self.cams)

    def _consume_rows(self, rows: list[np.ndarray]) -> None:
        self.ball.push_row(rows[0])
        self.lines.push_row(rows[0])
        if self.stereo is not None:
            self.stereo.push_rows(rows[0], rows[1])

    def feed_row(self, *rows):
        if len(rows) != self.n_inputs:
            raise InputError(f"ColourPipeline takes {self.n_inputs} row(s); got {len(rows)}")
        outs = [c.feed_row(r) for c, r in zip(self.cams, rows, strict=True)]
        for group in zip(*outs, strict=True):
            self._consume_rows(list(group))
        return outs[0]

    def feed_pixel(self, *values):
        if len(values) != self.n_inputs:
            raise InputError(f"ColourPipeline takes {self.n_inputs} value(s) per clock; got {len(values)}")
        outs = [c.feed_pixel(v) for c, v in zip(self.cams, values, strict=True)]
        for buf, o in zip(self._rowbuf, outs, strict=True):
            buf.extend(o)
        while len(self._rowbuf[0]) >= self.width:
            rows = [np.asarray(b[: self.width], np.uint8) for b in self._rowbuf]
            self._rowbuf = [b[self.width:] for b in self._rowbuf]
            self._consume_rows(rows)
        return outs[0]

    def results(self) -> dict:
        """Frame results: ``ball`` (BallDetection), ``lines`` (Lines), ``matches`` ((N, 7) or None)."""
        if self._lines_result is None:
            self._lines_result = self.lines.end_frame()
        return {"ball": self.ball.result(), "lines": self._lines_result,
                "matches": self.stereo.result_array() if self.stereo is not None else None}
