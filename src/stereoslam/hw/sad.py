"""Streaming SAD stereo with D parallel processing elements and a winner-take-all tag index
(seed 000, Fig. 2).

Both images enter one pixel per clock. Line buffers hold the last ``win - 1`` rows of each
image; the left window and ``D`` right windows (shift registers ``D + win - 1`` pixels deep)
feed ``D`` processing elements, each summing ``win²`` absolute differences into an
accumulator of ``acc_bits`` bits. A tree of comparators picks the minimum in one clock; the
winning PE's tag index is the disparity. Disparity is left-referenced: PE ``d`` compares left
pixel ``x`` with right pixel ``x - d``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OVERFLOW_MODES, OverflowCounter, bits_for_unsigned
from stereoslam.hw.stream import BORDER_MODES, WindowStage

EDGE_MODES = ("partial", "invalid")
BORDER_DOMAINS = ("cost", "pixel")


def check_matcher_config(cfg) -> None:
    """Validate the fields every D-PE matcher block (SAD, census) shares: ``num_disparities``,
    ``min_disparity``, ``overflow``, ``edge``, ``border_domain`` and the range of ``acc_bits``."""
    if not isinstance(cfg.num_disparities, int) or cfg.num_disparities < 1:
        raise ConfigError(f"num_disparities must be an integer >= 1; got {cfg.num_disparities!r}")
    if not isinstance(cfg.min_disparity, int) or cfg.min_disparity < 0:
        raise ConfigError(f"min_disparity must be an integer >= 0; got {cfg.min_disparity!r}")
    if cfg.overflow not in OVERFLOW_MODES:
        raise ConfigError(f"overflow must be one of {OVERFLOW_MODES}; got {cfg.overflow!r}")
    if cfg.edge not in EDGE_MODES:
        raise ConfigError(f"edge must be one of {EDGE_MODES}; got {cfg.edge!r}")
    if cfg.border_domain not in BORDER_DOMAINS:
        raise ConfigError(f"border_domain must be one of {BORDER_DOMAINS}; got {cfg.border_domain!r}")
    if cfg.acc_bits is not None and (not isinstance(cfg.acc_bits, int) or not 1 <= cfg.acc_bits <= 62):
        raise ConfigError(f"acc_bits must be an integer in 1..62; got {cfg.acc_bits!r}")


@dataclass(frozen=True)
class SADConfig:
    """Parameters of the SAD stereo processor.

    Parameters
    ----------
    num_disparities : int
        ``D``, number of processing elements; candidates ``min_disparity .. min_disparity+D-1``.
        Seed 000 used 32 or 64.
    min_disparity : int
        Smallest disparity (tag 0 of the comparator array corresponds to it).
    window : int
        Odd side of the square window (seed 000: 3).
    acc_bits : int or None
        Width of each PE's accumulator; ``None`` = the exact width
        ``ceil(log2(window² · 255 + 1))`` (12 bits for 3x3). A narrower width is rejected
        unless ``allow_overflow`` is set, which models a deliberately narrow datapath.
    overflow : {"saturate", "wrap"}
        Accumulator behaviour when ``allow_overflow`` lets a sum exceed ``acc_bits``.
    allow_overflow : bool
        Accept ``acc_bits`` narrower than the exact width (overflows are counted).
    border : str
        Rows/columns outside the frame (see :mod:`stereoslam.hw.stream`); ``"replicate"``
        as the frame API :func:`stereoslam.stereo.block.sad_cost_volume` does.
    border_domain : {"cost", "pixel"}
        What the column border logic repeats. ``"cost"`` (the frame API's definition): window
        columns beyond the edge repeat the edge *absolute-difference* column, so PE ``d``
        pairs ``L[u]`` with ``R[clamp(u - d)]`` for the clamped column ``u``. ``"pixel"``: the
        border is applied to each pixel stream and the right window is the left window
        shifted by ``d``.
    edge : {"partial", "invalid"}
        Left image columns ``x < min_disparity + D - 1``, where some right pixels ``x - d`` lie
        outside the image: ``"partial"`` compares only the candidates inside (invalid, -1, when
        none is), ``"invalid"`` outputs -1 there.
    """

    num_disparities: int = 64
    min_disparity: int = 0
    window: int = 3
    acc_bits: int | None = None
    overflow: str = "saturate"
    allow_overflow: bool = False
    border: str = "replicate"
    border_domain: str = "cost"
    edge: str = "partial"

    def __post_init__(self):
        check_matcher_config(self)
        if not isinstance(self.window, int) or self.window < 1 or self.window % 2 == 0:
            raise ConfigError(f"window must be a positive odd integer; got {self.window!r}")
        if self.border not in BORDER_MODES:
            raise ConfigError(f"border must be one of {BORDER_MODES}; got {self.border!r}")
        need = self.exact_acc_bits
        if self.acc_bits is not None and self.acc_bits < need and not self.allow_overflow:
            raise ConfigError(
                f"acc_bits={self.acc_bits} is too small for a {self.window}x{self.window} SAD of "
                f"8-bit pixels: the sum reaches {self.window**2 * 255}, which needs {need} bits "
                f"(set allow_overflow=True to model a narrower accumulator)"
            )

    @property
    def exact_acc_bits(self) -> int:
        """Width that holds every possible window sum."""
        return bits_for_unsigned(self.window**2 * 255)

    @property
    def bits(self) -> int:
        """Accumulator width in use."""
        return self.exact_acc_bits if self.acc_bits is None else self.acc_bits

    @property
    def max_disparity(self) -> int:
        """Largest candidate disparity, ``min_disparity + num_disparities - 1``."""
        return self.min_disparity + self.num_disparities - 1


def check_disparity_range(width: int, num_disparities: int, max_disparity: int) -> None:
    """Reject a disparity range that reaches the image width (``D >= width`` or a largest
    disparity with no right pixel anywhere in the row)."""
    if num_disparities >= width:
        raise ConfigError(
            f"num_disparities D={num_disparities} must be < the image width {width}; got D >= width"
        )
    if max_disparity >= width:
        raise ConfigError(
            f"the largest disparity {max_disparity} must be < the image width {width} (no right pixel "
            f"exists for it anywhere in the row); got D >= width once min_disparity is added"
        )


class SADBlock(WindowStage):
    """Streaming SAD + winner-take-all.

    Inputs: two uint8 streams (left, right). Output: int64 disparity per pixel (``-1`` invalid),
    with latency ``window // 2`` rows and columns. :attr:`last_cost` holds the winning
    quantized SAD of the last computed segment, :attr:`overflows` counts PE overflows.

    Parameters
    ----------
    width, height : int
        Frame size.
    config : SADConfig
    """

    out_dtype = np.int64

    def __init__(self, width: int, height: int, config: SADConfig | None = None):
        self.config = config or SADConfig()
        c = self.config
        self._setup(width, height, c.window, c.window, c.border, 0, (np.uint8, np.uint8))
        check_disparity_range(self.width, c.num_disparities, c.max_disparity)
        self.overflows = OverflowCounter()
        self._max_acc = (1 << c.bits) - 1

    def compute(self, stacks, yo, x0, x1):
        L, R = stacks
        c = self.config
        out_d = np.empty(x1 - x0, np.int64)
        out_c = np.empty(x1 - x0, np.int64)
        n = K.sad_wta_row(L, R, self.rx, c.min_disparity, c.num_disparities, x0, x1, self._max_acc,
                          c.overflow == "wrap", EDGE_MODES.index(c.edge), self._col_map,
                          c.border_domain == "cost", out_d, out_c)
        self.overflows.add("pe_accumulator", n, (x1 - x0) * c.num_disparities)
        self.last_cost = out_c
        return out_d


def sad_frame_reference(left: np.ndarray, right: np.ndarray, config: SADConfig) -> np.ndarray:
    """Whole-frame SAD winner-take-all in plain numpy (the definition the block streams).

    Returns int64 ``(H, W)`` disparities, -1 invalid. Used by tests and as the golden frame
    model when the dense-stereo frame API is not configured identically.
    """
    from stereoslam.hw.stream import border_index

    left = np.asarray(left, np.int64)
    right = np.asarray(right, np.int64)
    H, W = left.shape
    r = config.window // 2
    rows = [border_index(i, H, config.border) for i in range(-r, H + r)]
    cols = [border_index(i, W, config.border) for i in range(-r, W + r)]

    def pad(a):
        out = np.zeros((H + 2 * r, W + 2 * r), np.int64)
        for i, ri in enumerate(rows):
            for j, cj in enumerate(cols):
                out[i, j] = 0 if (ri < 0 or cj < 0) else a[ri, cj]
        return out

    Lp, Rp = pad(left), pad(right)
    max_acc = (1 << config.bits) - 1
    big = np.int64(1) << np.int64(62)
    cost = np.full((config.num_disparities, H, W), big, np.int64)
    cols_arr = np.asarray(cols)
    for k in range(config.num_disparities):
        d = config.min_disparity + k
        for x in range(d, W):
            pl = np.arange(x, x + 2 * r + 1)
            if config.border_domain == "cost":
                pr = np.clip(cols_arr[pl] - d, 0, W - 1) + r
            else:
                pr = pl - d
            win = np.abs(Lp[:, pl] - Rp[:, pr])
            s = np.lib.stride_tricks.sliding_window_view(win, (2 * r + 1, 2 * r + 1)).sum(axis=(-1, -2))[:, 0]
            if config.overflow == "wrap":
                s = np.where(s > max_acc, s & max_acc, s)
            else:
                s = np.minimum(s, max_acc)
            cost[k, :, x] = s
    disp = np.argmin(cost, axis=0).astype(np.int64) + config.min_disparity
    invalid = cost.min(axis=0) >= big
    if config.edge == "invalid":
        invalid[:, : config.max_disparity] = True
    disp[invalid] = -1
    return disp
