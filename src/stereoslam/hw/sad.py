"""Streaming SAD stereo with D parallel processing elements and a winner-take-all tag index
(Kalomiros and Lygouras, Fig. 2).

Both images enter one pixel per clock. Line buffers hold the last ``win - 1`` rows of each
image; the left window and ``D`` right windows (shift registers ``D + win - 1`` pixels deep)
feed ``D`` processing elements, each summing ``win²`` absolute differences into an
accumulator of ``acc_bits`` bits. A tree of comparators picks the minimum in one clock; the
winning PE's tag index is the disparity. Disparity is left-referenced: PE ``k`` compares left
pixel ``x`` with right pixel ``x - d``, ``d = min_disparity + k``.

The searched range is the project's: ``min_disparity <= d < max_disparity`` (exclusive end, as
:func:`stereoslam.stereo.compute_disparity`), so ``D = num_disparities = max_disparity -
min_disparity`` PEs.

See :mod:`stereoslam.hw` for the paper, whose Fig. 2 is this block.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_choice, check_int, check_odd
from stereoslam.errors import ConfigError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OVERFLOW_MODES, OverflowCounter, bits_for_unsigned
from stereoslam.hw.stream import BORDER_MODES, WindowStage, check_disparity_fields, check_disparity_range

EDGE_MODES = ("partial", "invalid")
BORDER_DOMAINS = ("cost", "pixel")


def check_matcher_config(cfg) -> None:
    """Validate the fields every D-PE matcher block (SAD, census) shares: ``min_disparity``,
    ``max_disparity``, ``overflow``, ``allow_overflow``, ``edge``, ``border_domain`` and the range
    of ``acc_bits``.

    Parameters
    ----------
    cfg : SADBlockConfig or CensusBlockConfig

    Raises
    ------
    ConfigError
        The first field with an impossible value, named with what came and what was expected.
    """
    check_disparity_fields(cfg)
    check_choice("overflow", cfg.overflow, OVERFLOW_MODES)
    object.__setattr__(cfg, "allow_overflow", check_bool("allow_overflow", cfg.allow_overflow))
    check_choice("edge", cfg.edge, EDGE_MODES)
    check_choice("border_domain", cfg.border_domain, BORDER_DOMAINS)
    if cfg.acc_bits is not None:
        object.__setattr__(cfg, "acc_bits", check_int("acc_bits", cfg.acc_bits, 1, 62))


def check_frame_equivalent(cfg, border_fields: tuple[str, ...]) -> None:
    """Raise :class:`ConfigError` unless a matcher block config computes what the dense frame API
    computes (replicate borders, cost-domain column border, partial left edge, no overflow).

    Parameters
    ----------
    cfg : SADBlockConfig or CensusBlockConfig
    border_fields : tuple of str
        The config's border-mode fields.
    """
    for name in border_fields:
        if getattr(cfg, name) != "replicate":
            raise ConfigError(f"{name}={getattr(cfg, name)!r} has no frame-API equivalent; "
                              f"the dense frame API uses 'replicate'")
    if cfg.border_domain != "cost":
        raise ConfigError(f"border_domain={cfg.border_domain!r} has no frame-API equivalent; the dense "
                          f"frame API uses 'cost'")
    if cfg.edge != "partial":
        raise ConfigError(f"edge={cfg.edge!r} has no frame-API equivalent; the dense frame API uses 'partial'")
    if cfg.bits < cfg.exact_acc_bits:
        raise ConfigError(f"acc_bits={cfg.acc_bits} overflows; the dense frame API has exact costs")


class MatcherBlockConfigMixin:
    """What the D-PE matcher block configs (:class:`SADBlockConfig`, census's
    :class:`~stereoslam.hw.census.CensusBlockConfig`) derive alike from their fields: the PE count and
    the accumulator width in use. A config defines ``min_disparity``, ``max_disparity``, ``acc_bits``
    and the property ``exact_acc_bits``.
    """

    @property
    def num_disparities(self) -> int:
        """``D = max_disparity - min_disparity``, the number of processing elements."""
        return self.max_disparity - self.min_disparity

    @property
    def bits(self) -> int:
        """Accumulator width in use: ``acc_bits``, or ``exact_acc_bits`` when that is None."""
        return self.exact_acc_bits if self.acc_bits is None else self.acc_bits


def wta_row(stage, kernel, left, right, x0: int, x1: int) -> np.ndarray:
    """Run a D-PE winner-take-all row kernel for a matcher stage and record its side outputs.

    Parameters
    ----------
    stage : WindowStage
        A SAD or Hamming stage: ``config`` (a :class:`MatcherBlockConfigMixin` config), ``rx``,
        ``_col_map``, ``_max_acc`` and an ``overflows`` counter.
    kernel : callable
        ``_kernels.sad_wta_row`` (uint8 pixel windows) or ``_kernels.hamming_wta_row`` (uint64 census
        codes); returns the number of PE overflows.
    left, right : ndarray
        The stage's window stacks of the two cameras.
    x0, x1 : int
        Output columns ``[x0, x1)``.

    Returns
    -------
    (x1 - x0,) int64
        Winning disparities, -1 where none is valid; the winning costs go to ``stage.last_cost`` and
        the overflows to ``stage.overflows["pe_accumulator"]``.
    """
    c = stage.config
    out_d = np.empty(x1 - x0, np.int64)
    out_c = np.empty(x1 - x0, np.int64)
    n = kernel(left, right, stage.rx, c.min_disparity, c.num_disparities, x0, x1, stage._max_acc,
               c.overflow == "wrap", EDGE_MODES.index(c.edge), stage._col_map, c.border_domain == "cost",
               out_d, out_c)
    stage.overflows.add("pe_accumulator", n, (x1 - x0) * c.num_disparities)
    stage.last_cost = out_c
    return out_d


@dataclass(frozen=True)
class SADBlockConfig(MatcherBlockConfigMixin):
    """Parameters of the SAD stereo processor.

    Parameters
    ----------
    min_disparity : int
        Smallest candidate disparity, ``>= 0`` (tag 0 of the comparator array corresponds to it).
    max_disparity : int
        Exclusive end of the searched range: candidates ``min_disparity <= d < max_disparity``,
        exactly the range :func:`stereoslam.stereo.compute_disparity` searches with the same two
        arguments. Kalomiros and Lygouras used ``D`` = 32 or 64 PEs.
    window : int
        Odd side of the square window (Kalomiros and Lygouras: 3).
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
        Left image columns ``x < max_disparity - 1``, where some right pixels ``x - d`` lie
        outside the image: ``"partial"`` compares only the candidates inside (invalid, -1, when
        none is), ``"invalid"`` outputs -1 there.

    Attributes
    ----------
    num_disparities : int
        ``D = max_disparity - min_disparity``, the number of processing elements (read-only).
    """

    min_disparity: int = 0
    max_disparity: int = 64
    window: int = 3
    acc_bits: int | None = None
    overflow: str = "saturate"
    allow_overflow: bool = False
    border: str = "replicate"
    border_domain: str = "cost"
    edge: str = "partial"

    def __post_init__(self):
        check_matcher_config(self)
        object.__setattr__(self, "window", check_odd("window", self.window, 1))
        check_choice("border", self.border, BORDER_MODES)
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

    def frame_config(self):
        """The equivalent dense frame-API config.

        Returns
        -------
        stereoslam.stereo.configs.SADConfig
            ``SADConfig(window=window)``; ``compute_disparity(left, right, "sad", min_disparity,
            max_disparity, config=block.frame_config())`` equals this block's output (-1 as NaN).

        Raises
        ------
        ConfigError
            ``border`` other than ``"replicate"``, ``border_domain`` other than ``"cost"``, ``edge``
            other than ``"partial"`` or an accumulator narrower than ``exact_acc_bits``.
        """
        from stereoslam.stereo.configs import SADConfig

        check_frame_equivalent(self, ("border",))
        return SADConfig(window=self.window)


class SADBlock(WindowStage):
    """Streaming SAD + winner-take-all.

    Inputs: two uint8 streams (left, right). Output: int64 disparity per pixel (``-1`` invalid),
    with latency ``window // 2`` rows and columns. :attr:`last_cost` holds the winning
    quantized SAD of the last computed segment, :attr:`overflows` counts PE overflows.

    Parameters
    ----------
    width, height : int
        Frame size, pixels; ``max_disparity - 1`` must stay below ``width``.
    config : SADBlockConfig, optional
        Disparity range, window and accumulator datapath (``SADBlockConfig()`` when None).
    """

    out_dtype = np.int64

    def __init__(self, width: int, height: int, config: SADBlockConfig | None = None):
        self.config = config or SADBlockConfig()
        c = self.config
        self._setup(width, height, c.window, c.window, c.border, 0, (np.uint8, np.uint8))
        check_disparity_range(self.width, c.min_disparity, c.max_disparity)
        self.overflows = OverflowCounter()
        self._max_acc = (1 << c.bits) - 1

    def compute(self, stacks, yo, x0, x1):
        L, R = stacks
        return wta_row(self, K.sad_wta_row, L, R, x0, x1)
