"""Streaming census stereo (seed 001 after Zabih & Woodfill): a census window generator per
camera, then ``D`` parallel Hamming processing elements with an optional aggregation window
and the winner-take-all tag index.

Stage 1 (one per camera, in parallel): a ``census_w x census_h`` window generator (line buffers
of ``census_h - 1`` rows) and ``census_w·census_h - 1`` comparators produce one uint64 code per
clock. Bit order and border are those of :func:`stereoslam.features.census.census_transform`:
raster order of the window skipping the centre, ``code = (code << 1) | (I(nb) < I(c))``,
replicate border. Stage 2: line buffers of ``agg - 1`` rows of codes for both cameras, ``D``
PEs each summing popcount(left XOR right) over the ``agg x agg`` window into an ``acc_bits``
register, and the comparator tree (ties to the smaller disparity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OverflowCounter, bits_for_unsigned
from stereoslam.hw.sad import EDGE_MODES, check_disparity_range, check_matcher_config
from stereoslam.hw.stream import BORDER_MODES, Parallel, Pipeline, WindowStage


@dataclass(frozen=True)
class CensusConfig:
    """Parameters of the census stereo processor.

    Parameters
    ----------
    num_disparities, min_disparity : int
        Candidates ``min_disparity .. min_disparity + num_disparities - 1``.
    census_window : (int, int)
        ``(width, height)`` of the census window, odd, at most 64 neighbour bits (9x7 default).
    agg_window : int
        Odd side of the square window over which Hamming distances are summed (1 = per-pixel
        Hamming along the scanline as in seed 001).
    acc_bits : int or None
        Aggregation register width; ``None`` = exact (``bits(agg² · (w·h - 1))``).
    overflow, allow_overflow : see :class:`stereoslam.hw.sad.SADConfig`.
    census_border, agg_border : str
        Border modes of the two window generators (``"replicate"`` like the frame API).
    border_domain : {"cost", "pixel"}
        See :class:`stereoslam.hw.sad.SADConfig`; ``"cost"`` is the frame API's definition.
    edge : {"partial", "invalid"}
        Left-edge columns, as for SAD.
    """

    num_disparities: int = 64
    min_disparity: int = 0
    census_window: tuple = (9, 7)
    agg_window: int = 5
    acc_bits: int | None = None
    overflow: str = "saturate"
    allow_overflow: bool = False
    census_border: str = "replicate"
    agg_border: str = "replicate"
    border_domain: str = "cost"
    edge: str = "partial"

    def __post_init__(self):
        check_matcher_config(self)
        try:
            w, h = (int(v) for v in self.census_window)
        except (TypeError, ValueError):
            raise ConfigError(f"census_window must be (width, height); got {self.census_window!r}") from None
        if w < 1 or h < 1 or w % 2 == 0 or h % 2 == 0 or w * h == 1 or w * h - 1 > 64:
            raise ConfigError(
                f"census_window must be odd sizes with 1 < w*h and w*h - 1 <= 64 bits; got {w}x{h}"
            )
        object.__setattr__(self, "census_window", (w, h))
        if not isinstance(self.agg_window, int) or self.agg_window < 1 or self.agg_window % 2 == 0:
            raise ConfigError(f"agg_window must be a positive odd integer; got {self.agg_window!r}")
        for name in ("census_border", "agg_border"):
            if getattr(self, name) not in BORDER_MODES:
                raise ConfigError(f"{name} must be one of {BORDER_MODES}; got {getattr(self, name)!r}")
        if self.acc_bits is not None and self.acc_bits < self.exact_acc_bits and not self.allow_overflow:
            raise ConfigError(
                f"acc_bits={self.acc_bits} is too small for {self.agg_window}x{self.agg_window} "
                f"Hamming sums of {self.code_bits}-bit codes (max {self.agg_window**2 * self.code_bits}, "
                f"needs {self.exact_acc_bits} bits; set allow_overflow=True to model it)"
            )

    @property
    def code_bits(self) -> int:
        w, h = self.census_window
        return w * h - 1

    @property
    def exact_acc_bits(self) -> int:
        return bits_for_unsigned(self.agg_window**2 * self.code_bits)

    @property
    def bits(self) -> int:
        return self.exact_acc_bits if self.acc_bits is None else self.acc_bits

    @property
    def max_disparity(self) -> int:
        return self.min_disparity + self.num_disparities - 1


class CensusTransformStage(WindowStage):
    """Census window generator of one camera: uint8 stream in, uint64 code stream out."""

    out_dtype = np.uint64

    def __init__(self, width: int, height: int, window=(9, 7), border: str = "replicate",
                 greater: bool = False):
        w, h = int(window[0]), int(window[1])
        self._setup(width, height, h, w, border, 0, (np.uint8,))
        oy, ox = [], []
        for dy in range(-self.ry, self.ry + 1):
            for dx in range(-self.rx, self.rx + 1):
                if dy or dx:
                    oy.append(dy)
                    ox.append(dx)
        self._oy = np.asarray(oy, np.int64)
        self._ox = np.asarray(ox, np.int64)
        self.greater = bool(greater)

    def compute(self, stacks, yo, x0, x1):
        out = np.empty(x1 - x0, np.uint64)
        K.census_row(stacks[0], self.rx, self.ry, x0, x1, self._oy, self._ox, self.greater, out)
        return out


class HammingStage(WindowStage):
    """``D`` Hamming PEs over an aggregation window and the winner-take-all comparator."""

    out_dtype = np.int64

    def __init__(self, width: int, height: int, config: CensusConfig):
        self.config = config
        self._setup(width, height, config.agg_window, config.agg_window, config.agg_border, 0,
                    (np.uint64, np.uint64))
        self.overflows = OverflowCounter()
        self._max_acc = (1 << config.bits) - 1

    def compute(self, stacks, yo, x0, x1):
        CL, CR = stacks
        c = self.config
        out_d = np.empty(x1 - x0, np.int64)
        out_c = np.empty(x1 - x0, np.int64)
        n = K.hamming_wta_row(CL, CR, self.rx, c.min_disparity, c.num_disparities, x0, x1,
                              self._max_acc, c.overflow == "wrap", EDGE_MODES.index(c.edge), self._col_map,
                              c.border_domain == "cost", out_d, out_c)
        self.overflows.add("pe_accumulator", n, (x1 - x0) * c.num_disparities)
        self.last_cost = out_c
        return out_d


class CensusBlock(Pipeline):
    """Streaming census stereo: two uint8 streams in, int64 disparity (-1 invalid) out.

    Latency: ``census_h // 2 + agg // 2`` rows and ``census_w // 2 + agg // 2`` columns.
    """

    def __init__(self, width: int, height: int, config: CensusConfig | None = None):
        self.config = config or CensusConfig()
        c = self.config
        w, h = c.census_window
        transforms = Parallel([CensusTransformStage(width, height, (w, h), c.census_border),
                               CensusTransformStage(width, height, (w, h), c.census_border)])
        self.matcher = HammingStage(width, height, c)
        check_disparity_range(int(width), c.num_disparities, c.max_disparity)
        super().__init__([transforms, self.matcher])

    @property
    def overflows(self) -> OverflowCounter:
        return self.matcher.overflows
