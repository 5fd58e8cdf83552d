"""Streaming Prewitt-AND corners with thinning passes (seed 000, §III.C).

Stage 1: a 3x3 window generator on the pixel stream (2 line buffers), Prewitt gradients with
adders/subtractors only (``gx`` right minus left column, ``gy`` bottom minus top row),
comparators ``|gx| > T`` and ``|gy| > T`` and their AND. As in the frame API
:func:`stereoslam.features.prewitt.prewitt_corner_maps` the outermost image rows and columns
are 0 (``zero_frame``). Stages 2..P+1: one thinning pass each, a 3x3 window generator on the
binary stream (2 one-bit line buffers, zero outside the image) applying rule a–c: correlate the
3x3 area with the horizontal and vertical Prewitt masks; the centre stays 1 only if it is 1 and
neither result is greater than 1 (``rule="signed"``) or ``|result| > 1`` (``"absolute"``).

The frame API iterates thinning until stable; hardware unrolls a fixed number of passes. The
stream equals the frame API run with ``max_iterations = thinning_passes`` exactly, and equals
its until-stable result whenever that needed at most ``thinning_passes`` passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError
from stereoslam.features.prewitt import PrewittConfig as _FramePrewitt
from stereoslam.hw import _kernels as K
from stereoslam.hw.stream import Pipeline, WindowStage

RULES = ("signed", "absolute")
_FRAME = _FramePrewitt()  # threshold and rule default to the features frame API's values


@dataclass(frozen=True)
class PrewittConfig:
    """Parameters of the streaming Prewitt corner detector.

    Parameters
    ----------
    edge_threshold : int
        Integer ``T`` on ``|gx|`` and ``|gy|``, 0..764 (default: the frame API's).
    rule : {"signed", "absolute"}
        Reading of the thinning rule (see :mod:`stereoslam.features.prewitt`).
    thinning_passes : int
        Unrolled thinning stages (0 = output the AND map).
    zero_frame : bool
        Outermost rows/columns output 0 (frame API behaviour); else reflect101 borders.
    """

    edge_threshold: int = _FRAME.edge_threshold
    rule: str = _FRAME.rule
    thinning_passes: int = 4
    zero_frame: bool = True

    def __post_init__(self):
        if not isinstance(self.edge_threshold, int | np.integer) or not 0 <= self.edge_threshold < 765:
            raise ConfigError(f"edge_threshold must be an integer in [0, 764]; got {self.edge_threshold!r}")
        if self.rule not in RULES:
            raise ConfigError(f"rule must be one of {RULES}; got {self.rule!r}")
        if not isinstance(self.thinning_passes, int) or not 0 <= self.thinning_passes <= 64:
            raise ConfigError(f"thinning_passes must be an integer in 0..64; got {self.thinning_passes!r}")


class PrewittAndStage(WindowStage):
    """3x3 Prewitt gradients, thresholds and AND: uint8 stream in, 0/1 stream out.
    :attr:`last_gx`/:attr:`last_gy` hold the gradients of the last computed segment."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, config: PrewittConfig):
        self.config = config
        self._setup(width, height, 3, 3, "reflect101", 0, (np.uint8,))

    def compute(self, stacks, yo, x0, x1):
        n = x1 - x0
        out = np.empty(n, np.uint8)
        self.last_gx = np.empty(n, np.int64)
        self.last_gy = np.empty(n, np.int64)
        K.prewitt_and_row(stacks[0], x0, x1, yo, self.height, self.config.edge_threshold,
                          self.config.zero_frame, out, self.last_gx, self.last_gy)
        return out


class ThinningStage(WindowStage):
    """One pass of seed 000's thinning rule on a 0/1 stream (zero outside the image)."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, rule: str = "signed"):
        if rule not in RULES:
            raise ConfigError(f"rule must be one of {RULES}; got {rule!r}")
        self.absolute = rule == "absolute"
        self._setup(width, height, 3, 3, "constant", 0, (np.uint8,))

    def compute(self, stacks, yo, x0, x1):
        out = np.empty(x1 - x0, np.uint8)
        K.thin_row(stacks[0], x0, x1, self.absolute, out)
        return out


class PrewittBlock(Pipeline):
    """Streaming Prewitt-AND corners + ``thinning_passes`` thinning stages.

    Input: one uint8 stream. Output: uint8 0/1 thinned corner map; latency
    ``1 + thinning_passes`` rows and columns.
    """

    def __init__(self, width: int, height: int, config: PrewittConfig | None = None):
        self.config = config or PrewittConfig()
        stages = [PrewittAndStage(width, height, self.config)]
        stages += [ThinningStage(width, height, self.config.rule) for _ in range(self.config.thinning_passes)]
        super().__init__(stages)
