"""Streaming census stereo ("Stereo Calculation of Significant Points Using a FPGA", after Zabih
and Woodfill): a census window generator per camera, then ``D`` parallel Hamming processing
elements with an optional aggregation window and the winner-take-all tag index.

Stage 1 (one per camera, in parallel): a ``census_w x census_h`` window generator (line buffers
of ``census_h - 1`` rows) and ``census_w·census_h - 1`` comparators produce one uint64 code per
clock. Bit order and border are those of :func:`stereoslam.features.census.census_transform`:
raster order of the window skipping the centre, ``code = (code << 1) | (I(nb) < I(c))``,
replicate border. Stage 2: line buffers of ``agg - 1`` rows of codes for both cameras, ``D``
PEs each summing popcount(left XOR right) over the ``agg x agg`` window into an ``acc_bits``
register, and the comparator tree (ties to the smaller disparity).

The searched range is ``min_disparity <= d < max_disparity`` (exclusive end, as
:func:`stereoslam.stereo.compute_disparity`), ``D = max_disparity - min_disparity`` PEs.

References
----------
.. [1] "Stereo Calculation of Significant Points Using a FPGA".
.. [2] R. Zabih and J. Woodfill, "Non-parametric local transforms for computing visual
   correspondence", ECCV 1994.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_choice, check_odd
from stereoslam.errors import ConfigError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OverflowCounter, bits_for_unsigned
from stereoslam.hw.sad import MatcherBlockConfigMixin, check_frame_equivalent, check_matcher_config, wta_row
from stereoslam.hw.stream import BORDER_MODES, BlockChain, Parallel, WindowStage, check_disparity_range


@dataclass(frozen=True)
class CensusBlockConfig(MatcherBlockConfigMixin):
    """Parameters of the census stereo processor.

    Parameters
    ----------
    min_disparity, max_disparity : int
        Candidates ``min_disparity <= d < max_disparity`` (``0 <= min_disparity``), the range
        :func:`stereoslam.stereo.compute_disparity` searches with the same two arguments.
    census_window : (int, int)
        ``(width, height)`` of the census window, odd, at most 64 neighbour bits (9x7 default).
    agg_window : int
        Odd side of the square window over which Hamming distances are summed (1 = per-pixel
        Hamming along the scanline, as "Stereo Calculation of Significant Points Using a FPGA").
    acc_bits : int or None
        Aggregation register width; ``None`` = exact (``bits(agg² · (w·h - 1))``).
    overflow, allow_overflow : see :class:`stereoslam.hw.sad.SADBlockConfig`.
    census_border, agg_border : str
        Border modes of the two window generators (``"replicate"`` like the frame API).
    border_domain : {"cost", "pixel"}
        See :class:`stereoslam.hw.sad.SADBlockConfig`; ``"cost"`` is the frame API's definition.
    edge : {"partial", "invalid"}
        Left-edge columns, as for SAD.

    Attributes
    ----------
    num_disparities, bits : int
        Read-only (from :class:`~stereoslam.hw.sad.MatcherBlockConfigMixin`): ``D``, the number of
        Hamming PEs, and the aggregation register width in use.
    """

    min_disparity: int = 0
    max_disparity: int = 64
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
        object.__setattr__(self, "agg_window", check_odd("agg_window", self.agg_window, 1))
        for name in ("census_border", "agg_border"):
            check_choice(name, getattr(self, name), BORDER_MODES)
        if self.acc_bits is not None and self.acc_bits < self.exact_acc_bits and not self.allow_overflow:
            raise ConfigError(
                f"acc_bits={self.acc_bits} is too small for {self.agg_window}x{self.agg_window} "
                f"Hamming sums of {self.code_bits}-bit codes (max {self.agg_window**2 * self.code_bits}, "
                f"needs {self.exact_acc_bits} bits; set allow_overflow=True to model it)"
            )

    @property
    def code_bits(self) -> int:
        """Bits of a census code, ``w·h - 1``."""
        w, h = self.census_window
        return w * h - 1

    @property
    def exact_acc_bits(self) -> int:
        """Width that holds every possible aggregated Hamming sum."""
        return bits_for_unsigned(self.agg_window**2 * self.code_bits)

    def frame_config(self):
        """The equivalent dense frame-API config.

        Returns
        -------
        stereoslam.stereo.configs.CensusConfig
            The same ``census_window``, with ``agg_window`` as its ``window``; then
            ``compute_disparity(left, right, "census", min_disparity, max_disparity,
            config=block.frame_config())`` equals this block's output (-1 as NaN).

        Raises
        ------
        ConfigError
            A border mode (``census_border``, ``agg_border``) other than ``"replicate"``, or a
            ``border_domain``, ``edge`` or too narrow ``acc_bits`` that the frame API lacks, as for
            :meth:`stereoslam.hw.sad.SADBlockConfig.frame_config`.
        """
        from stereoslam.stereo.configs import CensusConfig

        check_frame_equivalent(self, ("census_border", "agg_border"))
        return CensusConfig(census_window=self.census_window, window=self.agg_window)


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

    def __init__(self, width: int, height: int, config: CensusBlockConfig):
        self.config = config
        self._setup(width, height, config.agg_window, config.agg_window, config.agg_border, 0,
                    (np.uint64, np.uint64))
        self.overflows = OverflowCounter()
        self._max_acc = (1 << config.bits) - 1

    def compute(self, stacks, yo, x0, x1):
        CL, CR = stacks
        return wta_row(self, K.hamming_wta_row, CL, CR, x0, x1)


class CensusBlock(BlockChain):
    """Streaming census stereo: two uint8 streams in, int64 disparity (-1 invalid) out.

    Latency: ``census_h // 2 + agg // 2`` rows and ``census_w // 2 + agg // 2`` columns.

    Parameters
    ----------
    width, height : int
        Frame size, pixels; ``max_disparity - 1`` must stay below ``width``.
    config : CensusBlockConfig, optional
        Range, census and aggregation windows, register width (``CensusBlockConfig()`` when None).
    """

    def __init__(self, width: int, height: int, config: CensusBlockConfig | None = None):
        self.config = config or CensusBlockConfig()
        c = self.config
        w, h = c.census_window
        transforms = Parallel([CensusTransformStage(width, height, (w, h), c.census_border),
                               CensusTransformStage(width, height, (w, h), c.census_border)])
        self.matcher = HammingStage(width, height, c)
        check_disparity_range(int(width), c.min_disparity, c.max_disparity)
        super().__init__([transforms, self.matcher])

    @property
    def overflows(self) -> OverflowCounter:
        return self.matcher.overflows
