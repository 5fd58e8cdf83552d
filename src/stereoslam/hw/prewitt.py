"""Streaming Prewitt-AND corners with thinning passes (Kalomiros and Lygouras, §III.C).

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

See :mod:`stereoslam.hw` for the paper (§III.C describes the corner detector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_choice, check_int
from stereoslam.errors import ConfigError
from stereoslam.features.prewitt import PrewittConfig as _FramePrewitt
from stereoslam.hw import _kernels as K
from stereoslam.hw.stream import BlockChain, WindowStage

RULES = ("signed", "absolute")
_FRAME = _FramePrewitt()  # threshold and rule default to the features frame API's values


@dataclass(frozen=True)
class PrewittBlockConfig:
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
        object.__setattr__(self, "edge_threshold", check_int("edge_threshold", self.edge_threshold, 0, 764))
        check_choice("rule", self.rule, RULES)
        object.__setattr__(self, "thinning_passes", check_int("thinning_passes", self.thinning_passes, 0, 64))
        object.__setattr__(self, "zero_frame", check_bool("zero_frame", self.zero_frame))

    def frame_config(self):
        """The equivalent frame-API config.

        Returns
        -------
        stereoslam.features.prewitt.PrewittConfig
            :func:`stereoslam.features.prewitt.prewitt_corner_maps` with it gives this block's
            thinned map exactly (``max_iterations = thinning_passes``; ``zero_frame=True``, the frame
            API's border).

        Raises
        ------
        ConfigError
            ``zero_frame=False`` (reflect101 borders), which the frame API does not offer, or
            ``thinning_passes=0`` (the frame API always thins at least once; compare with its
            AND map instead).
        """
        if not self.zero_frame:
            raise ConfigError("zero_frame=False has no frame-API equivalent; the frame API zeroes the outermost "
                              "rows and columns")
        return _FramePrewitt(edge_threshold=self.edge_threshold, rule=self.rule, max_iterations=self.thinning_passes)


class PrewittAndStage(WindowStage):
    """3x3 Prewitt gradients, thresholds and AND: uint8 stream in, 0/1 stream out.
    :attr:`last_gx`/:attr:`last_gy` hold the gradients of the last computed segment."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, config: PrewittBlockConfig):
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
    """One pass of Kalomiros and Lygouras's thinning rule on a 0/1 stream (zero outside the image)."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, rule: str = "signed"):
        check_choice("rule", rule, RULES)
        self.absolute = rule == "absolute"
        self._setup(width, height, 3, 3, "constant", 0, (np.uint8,))

    def compute(self, stacks, yo, x0, x1):
        out = np.empty(x1 - x0, np.uint8)
        K.thin_row(stacks[0], x0, x1, self.absolute, out)
        return out


class PrewittBlock(BlockChain):
    """Streaming Prewitt-AND corners + ``thinning_passes`` thinning stages.

    Input: one uint8 stream. Output: uint8 0/1 thinned corner map; latency
    ``1 + thinning_passes`` rows and columns.

    Parameters
    ----------
    width, height : int
        Frame size, pixels (each stage buffers two rows of ``width``).
    config : PrewittBlockConfig, optional
        Edge threshold, thinning rule and number of passes (``PrewittBlockConfig()`` when None).
    """

    def __init__(self, width: int, height: int, config: PrewittBlockConfig | None = None):
        self.config = config or PrewittBlockConfig()
        stages = [PrewittAndStage(width, height, self.config)]
        stages += [ThinningStage(width, height, self.config.rule) for _ in range(self.config.thinning_passes)]
        super().__init__(stages)
