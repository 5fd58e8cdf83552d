"""Linealyzer (ChipVision2, section 3.6): a streaming finder of non-horizontal straight lines.

Exact rules (one image row at a time, integer arithmetic):

1. Segments: a run of white pixels with a green pixel immediately left and right is a
   green-white-green segment; its centre is ``(x_first + x_last) // 2`` and its width the run
   length (kept if ``min_width <= width <= max_width``). The row's segments go through a FIFO in
   scan order.
2. For each segment read from the FIFO, the first stored line (memory order) whose last row is
   the previous row and whose last centre differs by at most ``centre_tol`` (10) px continues;
   it takes the new centre and counts one more row. Otherwise a new line starts with the
   segment's x, row and width (dropped if the memory of ``max_lines`` is full).
3. Every ``block`` (8) rows the block slope is ``centre(last row of block) - centre(first row of
   block)``. The first block's slope is stored; when ``valid_rows`` (16) rows exist and the
   block slope is within ``slope_margin`` (2) px of the first, the line is valid and its end
   point moves to the block's last row. Each later block within the margin moves the end point;
   a block outside the margin freezes the line (it still absorbs its segments so that they start
   no new line, but it is never updated again).
4. When the FIFO is empty: lines that are not valid and whose start row + number of rows is less
   than the current row are purged.
5. Extension (``tail_update``, on by default; off = the paper): when a valid, unfrozen line ends
   (no continuation in a row, or the frame ends) with a partial last block of m > 1 rows, its end
   moves to the last row if ``|(c_last - c_block_start) * (block - 1) - s1 * (m - 1)| <=
   margin * (block - 1)``, i.e. the partial block's slope scaled to a full block is within the
   margin. Without it an end point can lag up to block - 1 rows behind the line's end.
6. All valid lines' start points (x0, row0) and end points are reported at the end of the frame
   (the paper: "at the beginning of the next frame").

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware",
   section 3.6 (the Linealyzer); rule 5 extends it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_int
from stereoslam.errors import ConfigError
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.majority import check_classes


@dataclass(frozen=True)
class LinealyzerConfig:
    """Parameters of the Linealyzer; defaults from ChipVision2 (10 px, 8-row blocks, 16 rows, 2 px)."""

    centre_tol: int = 10
    block: int = 8
    valid_rows: int = 16
    slope_margin: int = 2
    max_lines: int = 32
    min_width: int = 1
    max_width: int = 80
    tail_update: bool = True

    def __post_init__(self):
        for name, lo, hi in (("centre_tol", 0, None), ("slope_margin", 0, None), ("block", 2, None),
                             ("valid_rows", 1, None), ("max_lines", 1, 4096), ("min_width", 1, None)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo, hi))
        object.__setattr__(self, "max_width", check_int("max_width", self.max_width, self.min_width))
        object.__setattr__(self, "tail_update", check_bool("tail_update", self.tail_update))
        if self.valid_rows < 2 * self.block or self.valid_rows % self.block:
            raise ConfigError(
                f"valid_rows must be a multiple of block >= 2*block; got block={self.block}, "
                f"valid_rows={self.valid_rows}"
            )


@dataclass(frozen=True)
class Lines:
    """Valid lines of a frame: ``start_uv`` and ``end_uv`` (N, 2) int32 (u, v) pixels, ``rows`` (N,)."""

    start_uv: np.ndarray
    end_uv: np.ndarray
    rows: np.ndarray

    def __len__(self) -> int:
        return int(self.start_uv.shape[0])

    def to_list(self) -> list[dict]:
        return [{"start_uv": self.start_uv[i].tolist(), "end_uv": self.end_uv[i].tolist(), "rows": int(self.rows[i])}
                for i in range(len(self))]


def _lines_from_memory(mem: np.ndarray) -> Lines:
    sel = (mem[:, K.L_USED] == 1) & (mem[:, K.L_VALID] == 1)
    m = mem[sel]
    start = np.stack([m[:, K.L_X0], m[:, K.L_ROW0]], axis=1).astype(np.int32)
    end = np.stack([m[:, K.L_ENDX], m[:, K.L_ENDY]], axis=1).astype(np.int32)
    return Lines(start.reshape(-1, 2), end.reshape(-1, 2), m[:, K.L_NROWS].astype(np.int32))


def find_lines(cls, white_id: int, green_id: int, config: LinealyzerConfig | None = None) -> Lines:
    """Run the Linealyzer over a (majority-filtered) class image.

    Parameters
    ----------
    cls : (H, W) uint8
        Class IDs 0..15.
    white_id, green_id : int
        Class IDs of the line and the carpet.
    config : LinealyzerConfig

    Returns
    -------
    Lines
        Start and end points (u, v) of every valid line, in memory order.
    """
    c = config or LinealyzerConfig()
    mem = K.lines_frame(check_classes(cls), int(white_id), int(green_id), c.min_width, c.max_width, c.centre_tol,
                        c.block, c.valid_rows, c.slope_margin, c.tail_update, c.max_lines)
    return _lines_from_memory(mem)


class LinealyzerStream:
    """Streaming form: ``push_row(row)`` per image row; ``end_frame()`` returns the lines."""

    def __init__(self, width: int, white_id: int, green_id: int, config: LinealyzerConfig | None = None):
        self.c = config or LinealyzerConfig()
        self.white_id, self.green_id = int(white_id), int(green_id)
        self.mem = np.zeros((self.c.max_lines, K.LINE_FIELDS), np.int64)
        self.seg_c = np.zeros(width // 2 + 1, np.int64)
        self.seg_w = np.zeros(width // 2 + 1, np.int64)
        self.y = 0

    def push_row(self, row) -> None:
        c = self.c
        K.lines_row(np.ascontiguousarray(row, dtype=np.uint8), self.y, self.white_id, self.green_id, c.min_width,
                    c.max_width, c.centre_tol, c.block, c.valid_rows, c.slope_margin, c.tail_update, self.mem,
                    self.seg_c, self.seg_w)
        self.y += 1

    def end_frame(self) -> Lines:
        K.lines_end(self.mem, self.c.block, self.c.slope_margin, self.c.tail_update)
        return _lines_from_memory(self.mem)
