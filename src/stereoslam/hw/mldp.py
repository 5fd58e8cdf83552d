"""Streaming ML-DP stereo (Kalomiros and Lygouras, Fig. 3): D cost-state PEs, a tag RAM of D banks N deep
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

The searched range is ``min_disparity <= d < max_disparity`` (exclusive end, as
:func:`stereoslam.stereo.compute_disparity`), ``D = max_disparity - min_disparity`` states.

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
.. [2] I. J. Cox, S. L. Hingorani, S. B. Rao and B. M. Maggs, "A maximum likelihood stereo
   algorithm", CVIU 63(3), 1996.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_bool, check_int
from stereoslam.errors import ConfigError, InputError
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OverflowCounter
from stereoslam.hw.stream import RowStage, check_disparity_fields, check_disparity_range
from stereoslam.stereo.configs import MLDPConfig as _FrameMLDP

_FRAME = _FrameMLDP()  # the cost-model defaults follow the dense-stereo frame API's


@dataclass(frozen=True)
class MLDPBlockConfig:
    """Parameters of the streaming ML-DP block.

    Parameters
    ----------
    min_disparity, max_disparity : int
        ``D = max_disparity - min_disparity`` states for disparities ``min_disparity <= d <
        max_disparity`` (``0 <= min_disparity``), the range
        :func:`stereoslam.stereo.compute_disparity` searches with the same two arguments.
    sigma, p_detect, intensity_range, match_cost, cost_scale, cost_cap :
        As :class:`stereoslam.stereo.configs.MLDPConfig` (the cost model), with its defaults.
    normalize : bool
        Subtract the column minimum every clock (bounded cost registers; tags unchanged).
    cost_bits : int
        Width of each PE's cost register (unsigned, saturating; overflows counted).

    Attributes
    ----------
    num_disparities : int
        ``D = max_disparity - min_disparity``, the number of cost-state PEs (read-only).
    """

    min_disparity: int = 0
    max_disparity: int = 64
    sigma: float = _FRAME.sigma
    p_detect: float = _FRAME.p_detect
    intensity_range: float = _FRAME.intensity_range
    match_cost: str = _FRAME.match_cost
    cost_scale: int = _FRAME.cost_scale
    cost_cap: int = _FRAME.cost_cap
    normalize: bool = True
    cost_bits: int = 20

    def __post_init__(self):
        check_disparity_fields(self)
        object.__setattr__(self, "normalize", check_bool("normalize", self.normalize))
        object.__setattr__(self, "cost_bits", check_int("cost_bits", self.cost_bits, 2, 59))
        if not self.normalize and self.cost_bits < 59:
            raise ConfigError("without normalize the costs grow along the row; use cost_bits=59 (int64 model)")
        self.frame_config()  # the frame API's checks of the cost model

    @property
    def num_disparities(self) -> int:
        """``D = max_disparity - min_disparity``, the number of cost-state PEs."""
        return self.max_disparity - self.min_disparity

    def frame_config(self):
        """The cost model as the dense frame-API config.

        Returns
        -------
        stereoslam.stereo.configs.MLDPConfig
            ``compute_disparity(left, right, "mldp", min_disparity, max_disparity,
            config=block.frame_config())`` equals this block's output (-1 as NaN) whenever the cost
            registers do not saturate (``normalize=True`` keeps every tag unchanged).
        """
        return _FrameMLDP(sigma=self.sigma, p_detect=self.p_detect, intensity_range=self.intensity_range,
                         match_cost=self.match_cost, cost_scale=self.cost_scale, cost_cap=self.cost_cap)


class MLDPBlock(RowStage):
    """Two uint8 streams in, int64 disparities (-1 occluded or outside the range) out, one
    row of latency. :attr:`tag_ram` is the (D, N) int8 tag RAM of the last row.

    Parameters
    ----------
    width, height : int
        Frame size, pixels; the tag RAM is ``width - min_disparity`` words deep.
    config : MLDPBlockConfig, optional
        Disparity range, cost model and register width (``MLDPBlockConfig()`` when None).
    """

    out_dtype = np.int64

    def __init__(self, width: int, height: int, config: MLDPBlockConfig | None = None):
        from stereoslam.stereo.mldp import mldp_costs

        self.config = config or MLDPBlockConfig()
        c = self.config
        self._setup_rows(width, height, (np.uint8, np.uint8))
        check_disparity_range(self.width, c.min_disparity, c.max_disparity)
        self.D = c.num_disparities
        self.N = self.width - c.min_disparity
        self.lut, self.occ = mldp_costs(c.frame_config())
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
