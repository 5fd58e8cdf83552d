"""Streaming ML-DP stereo (seed 000, Fig. 3): D cost-state PEs, a tag RAM of D banks N deep
and 2 bits wide, and row backtracking in N clocks.

Forward pass, one clock per pixel pair: PE ``d`` holds the cost of state ``(i, d)`` of the band
along the diagonal of the cost plane; a ``D``-deep shift register gives it the right pixel
``j = i - d``. Each PE takes the minimum of the match, left-occlusion and right-occlusion
transitions (the last one ripples through the PEs within the clock) and writes the winning tag
(0, +1, -1) into its RAM bank at address ``i - 1``. Costs are the integer fixed-point costs of
the frame API (:func:`stereoslam.stereo.mldp.mldp_costs`: ``s = round(scale (I_l - I_r)² / σ²)``,
Cox's occlusion cost); with ``normalize`` the column minimum is subtracted every clock, which
leaves every comparison, hence every tag, unchanged while bounding the registers to
``cost_bits`` (saturating, overflows counted).

Backtracking, one clock per column after the row: all banks are read at the column's address,
the path climbs while the tag is -1, a 0 assigns the disparity, a +1 marks the pixel occluded
and lowers ``d``; the disparities leave in reverse order and a shift register restores column
order. The row comes out one row after it went in. The recursion and tie rule are those
documented in :mod:`stereoslam.stereo._mldp_kernels`; this is an independent clock-level
implementation checked for equality with :func:`stereoslam.stereo.compute_disparity`
(``method="mldp"``) and :func:`stereoslam.stereo.mldp.mldp_tags`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import ConfigError, InputError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OverflowCounter
from stereoslam.hw.sad import check_disparity_range
from stereoslam.hw.stream import RowStage
from stereoslam.stereo.configs import MLDPConfig as _FrameMLDP

_FRAME = _FrameMLDP()  # the cost-model defaults follow the dense-stereo frame API's


@dataclass(frozen=True)
class MLDPConfig:
    """Parameters of the streaming ML-DP block.

    Parameters
    ----------
    num_disparities, min_disparity : int
        ``D`` states for disparities ``min_disparity .. min_disparity + D - 1``.
    sigma, p_detect, intensity_range, match_cost, cost_scale, cost_cap :
        As :class:`stereoslam.stereo.configs.MLDPConfig` (the cost model), with its defaults.
    normalize : bool
        Subtract the column minimum every clock (bounded cost registers; tags unchanged).
    cost_bits : int
        Width of each PE's cost register (unsigned, saturating; overflows counted).
    """

    num_disparities: int = 64
    min_disparity: int = 0
    sigma: float = _FRAME.sigma
    p_detect: float = _FRAME.p_detect
    intensity_range: float = _FRAME.intensity_range
    match_cost: str = _FRAME.match_cost
    cost_scale: int = _FRAME.cost_scale
    cost_cap: int = _FRAME.cost_cap
    normalize: bool = True
    cost_bits: int = 20

    def __post_init__(self):
        if not isinstance(self.num_disparities, int) or self.num_disparities < 1:
            raise ConfigError(f"num_disparities must be an integer >= 1; got {self.num_disparities!r}")
        if not isinstance(self.min_disparity, int) or self.min_disparity < 0:
            raise ConfigError(f"min_disparity must be an integer >= 0; got {self.min_disparity!r}")
        if not isinstance(self.cost_bits, int) or not 2 <= self.cost_bits <= 59:
            raise ConfigError(f"cost_bits must be an integer in 2..59; got {self.cost_bits!r}")
        if not self.normalize and self.cost_bits < 59:
            raise ConfigError("without normalize the costs grow along the row; use cost_bits=59 (int64 model)")
        self.stereo_config()  # the frame API's checks of the cost model

    def stereo_config(self):
        """The cost model as :class:`stereoslam.stereo.configs.MLDPConfig`."""
        return _FrameMLDP(sigma=self.sigma, p_detect=self.p_detect, intensity_range=self.intensity_range,
                         match_cost=self.match_cost, cost_scale=self.cost_scale, cost_cap=self.cost_cap)

    @property
    def max_disparity(self) -> int:
        return self.min_disparity + self.num_disparities - 1


class MLDPBlock(RowStage):
    """Two uint8 streams in, int64 disparities (-1 occluded or outside the range) out, one
    row of latency. :attr:`tag_ram` is the (D, N) int8 tag RAM of the last row."""

    out_dtype = np.int64

    def __init__(self, width: int, height: int, config: MLDPConfig | None = None):
        from stereoslam.stereo.mldp import mldp_costs

        self.config = config or MLDPConfig()
        c = self.config
        self._setup_rows(width, height, (np.uint8, np.uint8))
        check_disparity_range(self.width, c.num_disparities, c.max_disparity)
        self.D = c.num_disparities
        self.N = self.width - c.min_disparity
        self.lut, self.occ = mldp_costs(c.stereo_config())
        self.lut = np.ascontiguousarray(self.lut, np.int64)
        self.tag_ram = np.zeros((self.D, self.N), np.int8)
        self._cost = np.zeros(self.D, np.int64)
        self._new = np.zeros(self.D, np.int64)
        self._rsh = np.zeros(self.D, np.int64)
        self._max = (1 << c.cost_bits) - 1
        self.overflows = OverflowCounter()
        self.latency_cols = 0
        self._begin_row()

    @property
    def buffer_bytes(self) -> int:
        return int(self.tag_ram.nbytes + self._cost.nbytes + self._rsh.nbytes)

    @property
    def latency_clocks(self) -> int:
        """Input pixel ``(x, y)`` to output pixel ``(x, y)``: the rest of the row's forward pass,
        ``N`` backtracking clocks and the reorder shift register, ``W + N`` clocks. (The Python
        model hands the whole row over at the row's last pixel.)"""
        return self.width + self.N

    @property
    def tag_ram_bits(self) -> int:
        """``D x N x 2``."""
        return 2 * self.D * self.N

    def _begin_row(self) -> None:
        self._i = 0
        self._cost[:] = K._UNREACHABLE
        self._cost[0] = 0
        self._rsh[:] = 0

    def _backtrack(self) -> np.ndarray:
        disp = np.empty(self.N, np.int64)
        K.mldp_backtrack(self.tag_ram, self.N, self.D, disp)
        out = np.full(self.width, -1, np.int64)
        valid = disp >= 0
        out[self.config.min_disparity:] = np.where(valid, disp + self.config.min_disparity, -1)
        return out

    def process_row(self, rows, y):
        L, R = rows
        dmin = self.config.min_disparity
        nover = np.zeros(1, np.int64)
        K.mldp_forward_row(np.ascontiguousarray(L[dmin:]), np.ascontiguousarray(R[: self.width - dmin]), self.D,
                           self.lut, np.int64(self.occ), self.tag_ram, self._cost, self._new, self._rsh,
                           self.config.normalize, self._max, nover)
        self.overflows.add("cost registers", int(nover[0]), self.N * self.D)
        return self._backtrack()

    # clock-level protocol: the forward pass advances as the pixels arrive
    def feed_pixel(self, *values):
        if len(values) != 2:
            raise InputError(f"MLDPBlock takes 2 value(s) per clock; got {len(values)}")
        if self._y >= self.height:
            raise InputError(f"frame already complete ({self.height} rows); call reset() first")
        x = self._x
        dmin = self.config.min_disparity
        lv, rv = int(values[0]), int(values[1])
        if x < self.width - dmin:  # right pixel x enters the shift register ...
            self._pending_r.append(rv)
        if x >= dmin:  # ... and left pixel x is state column i = x - dmin + 1
            self._i += 1
            self._rsh[1:] = self._rsh[:-1].copy()
            self._rsh[0] = self._pending_r.pop(0)
            nover = np.zeros(1, np.int64)
            K.mldp_clock(self._i, lv, self._rsh, self._cost, self._new, self.D, self.lut, np.int64(self.occ),
                         self.tag_ram, self.config.normalize, self._max, nover)
            self.overflows.add("cost registers", int(nover[0]), self.D)
        self._x += 1
        if self._x < self.width:
            return []
        self._x = 0
        self._y += 1
        out = self._backtrack()
        self._begin_row()
        self._pending_r = []
        return out.tolist()

    def reset(self) -> None:
        super().reset()
        self._pending_r: list[int] = []
        if hasattr(self, "_cost"):
            self._begin_row()
