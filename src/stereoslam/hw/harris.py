"""Streaming Harris–Stephens corners with ChipVision2's three window generators, in float or in
fixed point.

* **WG1** (3x3, pixels, reflect101 border) feeds the derivative masks of eqs. 6–7 and the three
  products X², XY, Y².
* **WG2** (``n x n``, the Gaussian window, three product channels, reflect101) feeds the
  "factorisation" stage: ``A = X² ⊗ w``, ``B = Y² ⊗ w``, ``C = XY ⊗ w`` with the separable
  Gaussian ``w`` (first along each window row, then down the column), and the corner strength
  ``R = A B - C² - k (A + B)²``.
* **WG3** (3x3, responses) feeds the comparison stage: threshold and a 3x3 maximum (a plateau
  keeps its first pixel in raster order), candidates at least ``border`` pixels inside.

``arithmetic="float"`` reproduces :func:`stereoslam.features.harris.harris_response` bit for
bit (same float32/float64 operation order). ``arithmetic="fixed"`` is the integer datapath a
designer would build: exact integer products, weights with ``weight_bits`` fractional bits,
``A, B, C`` registers with ``frac_bits`` fractional bits and ``acc_bits`` width, ``k`` with
``k_bits`` fractional bits, the response register ``response_bits`` wide; saturation or wrap
and overflow counters. :func:`fixed_point_error` reports its error against the float version.

The frame API's default relative threshold (a fraction of the frame's maximum response) needs
the whole frame first; a single-pass stream needs an absolute threshold, as the paper's
"experimental threshold" is.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
.. [2] C. Harris and M. Stephens, "A combined corner and edge detector", Alvey Vision
   Conference 1988.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_choice, check_float, check_int
from stereoslam.errors import ConfigError
from stereoslam.features.harris import HarrisConfig as _FrameHarris
from stereoslam.hw import _kernels as K
from stereoslam.hw.fixed_point import OVERFLOW_MODES, OverflowCounter
from stereoslam.hw.stream import BlockChain, WindowStage

_FRAME = _FrameHarris()  # shared fields default to the features frame API's values

ARITHMETIC = ("float", "fixed")


@dataclass(frozen=True)
class HarrisBlockConfig:
    """Parameters of the streaming Harris detector (frame-API names where they exist).

    Parameters
    ----------
    k, sigma, window, window_size, derivative, normalize :
        As :class:`stereoslam.features.harris.HarrisConfig` (ChipVision2: Prewitt masks, Gaussian).
    threshold : float
        Absolute response threshold (response units; in fixed mode scaled by ``4**frac_bits``).
    border : int or None
        Corner candidates lie at least this far inside; None: 1 + window radius.
    arithmetic : {"float", "fixed"}
    weight_bits : int
        Fractional bits of the quantized window weights (fixed mode), 1..16.
    frac_bits : int
        Fractional bits of the A, B, C registers (fixed mode), 0..10.
    k_bits : int
        Fractional bits of ``k`` (fixed mode), 1..16.
    acc_bits, response_bits : int or None
        Register widths (signed); None = wide enough for every input (no overflow).
    overflow : {"saturate", "wrap"}
    """

    k: float = _FRAME.k
    sigma: float = _FRAME.sigma
    window: str = _FRAME.window
    window_size: int | None = _FRAME.window_size
    derivative: str = _FRAME.derivative
    normalize: bool = _FRAME.normalize
    threshold: float = 1e8
    border: int | None = None
    arithmetic: str = "float"
    weight_bits: int = 12
    frac_bits: int = 4
    k_bits: int = 12
    acc_bits: int | None = None
    response_bits: int | None = None
    overflow: str = "saturate"

    def __post_init__(self):
        self.frame_config()  # validates the shared fields with the frame API's own checks
        check_float("threshold", self.threshold)
        check_choice("arithmetic", self.arithmetic, ARITHMETIC)
        check_choice("overflow", self.overflow, OVERFLOW_MODES)
        for name, lo, hi in (("weight_bits", 1, 16), ("frac_bits", 0, 10), ("k_bits", 1, 16)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo, hi))
        if 2 * self.weight_bits < self.frac_bits:
            raise ConfigError(f"frac_bits ({self.frac_bits}) cannot exceed 2 * weight_bits ({2 * self.weight_bits})")
        if self.arithmetic == "fixed" and self.derivative != "prewitt" and self.derivative != "sobel":
            raise ConfigError(f"unknown derivative {self.derivative!r}")
        if self.arithmetic == "fixed" and self.normalize:
            raise ConfigError("normalize=True scales derivatives by a non-power-of-two float; "
                              "use arithmetic='float' with it")
        for name, need in (("acc_bits", self.exact_acc_bits), ("response_bits", self.exact_response_bits)):
            v = getattr(self, name)
            if v is not None:
                try:
                    object.__setattr__(self, name, check_int(name, v, 2, 63))
                except ConfigError:
                    raise ConfigError(f"{name} must be an integer in 2..63 or None; got {v!r} "
                                      f"(exact: {need})") from None

    def frame_config(self):
        """The equivalent frame-API config.

        Returns
        -------
        stereoslam.features.harris.HarrisConfig
            :func:`stereoslam.features.harris.harris_response` with it equals the response of
            :class:`HarrisResponseBlock` bit for bit when ``arithmetic="float"`` (the fixed-point
            datapath approximates it, see :func:`fixed_point_error`).
        """
        return _FrameHarris(k=self.k, sigma=self.sigma, window=self.window, window_size=self.window_size,
                           derivative=self.derivative, normalize=self.normalize, threshold=self.threshold,
                           border=self.border)

    def window_1d(self) -> np.ndarray:
        """The 1-D window weights (float32), from the frame API's definition."""
        from stereoslam.features import _tensor

        return _tensor.window_1d(self.frame_config())

    @property
    def radius(self) -> int:
        return len(self.window_1d()) // 2

    @property
    def gain(self) -> int:
        """Sum of one side of the derivative mask (3 Prewitt, 4 Sobel)."""
        return 3 if self.derivative == "prewitt" else 4

    @property
    def exact_acc_bits(self) -> int:
        pmax = (self.gain * 255) ** 2
        wsum = float(quantized_weights(self.window_1d(), self.weight_bits).sum()) / 2**self.weight_bits
        amax = pmax * wsum * wsum * 2**self.frac_bits
        return int(math.ceil(math.log2(amax + 1))) + 1

    @property
    def exact_response_bits(self) -> int:
        amax = 2 ** (self.exact_acc_bits - 1)
        return int(math.ceil(math.log2(2 * amax * amax * (1 + 4 * self.k) + 1))) + 1

    @property
    def bits_acc(self) -> int:
        return self.exact_acc_bits if self.acc_bits is None else self.acc_bits

    @property
    def bits_response(self) -> int:
        return self.exact_response_bits if self.response_bits is None else self.response_bits

    @property
    def border_px(self) -> int:
        return self.border if self.border is not None else 1 + self.radius

    @property
    def threshold_q(self) -> int:
        """Fixed-point threshold: ``round(threshold * 4**frac_bits)``."""
        return int(round(self.threshold * 4**self.frac_bits))


def quantized_weights(win: np.ndarray, weight_bits: int) -> np.ndarray:
    """Window weights as integers with ``weight_bits`` fractional bits: rounded to nearest,
    then the centre weight absorbs the rounding residue so the weights sum to exactly
    ``2**weight_bits`` for a normalised window (unit DC gain, as a designer would fix them); an
    unnormalised (box) window is only rounded.

    Parameters
    ----------
    win : (n,) float array
        1-D window weights.
    weight_bits : int
        Fractional bits.

    Returns
    -------
    (n,) int64
        Weights scaled by ``2**weight_bits``.
    """
    w = np.asarray(win, np.float64)
    q = np.round(w * 2**weight_bits).astype(np.int64)
    if abs(w.sum() - 1.0) < 1e-6:
        q[len(q) // 2] += (1 << weight_bits) - int(q.sum())
    return q


class HarrisDerivativeStage(WindowStage):
    """WG1 + derivative masks + products: uint8 in, (X², XY, Y²) out (three channels)."""

    n_outputs = 3
    out_dtype = np.float64

    def __init__(self, width: int, height: int, config: HarrisBlockConfig):
        from stereoslam.features import _tensor

        self.config = config
        self._setup(width, height, 3, 3, "reflect101", 0, (np.uint8,))
        self._cw = 1 if config.derivative == "prewitt" else 2
        self._scale = np.float32(_tensor.derivative_scale(config.frame_config()))

    def compute(self, stacks, yo, x0, x1):
        n = x1 - x0
        xx, xy, yy = np.empty(n), np.empty(n), np.empty(n)
        K.harris_deriv_row(stacks[0], x0, x1, self._cw, self._scale, self.config.arithmetic == "fixed", xx, xy, yy)
        return (xx, xy, yy)


class HarrisResponseStage(WindowStage):
    """WG2 + Gaussian window + corner strength: three product channels in, R out."""

    def __init__(self, width: int, height: int, config: HarrisBlockConfig):
        self.config = config
        self.win = config.window_1d()
        n = len(self.win)
        self._setup(width, height, n, n, "reflect101", 0, (np.float64, np.float64, np.float64))
        self.fixed = config.arithmetic == "fixed"
        self.out_dtype = np.int64 if self.fixed else np.float32
        self.overflows = OverflowCounter()
        if self.fixed:
            c = config
            self._wq = quantized_weights(self.win, c.weight_bits)
            self._kq = int(round(c.k * 2**c.k_bits))
            a, r = c.bits_acc, c.bits_response
            self._acc = (-(1 << (a - 1)), (1 << (a - 1)) - 1, a)
            self._resp = (-(1 << (r - 1)), (1 << (r - 1)) - 1, r)

    def compute(self, stacks, yo, x0, x1):
        PXX, PXY, PYY = stacks
        c = self.config
        if not self.fixed:
            out = np.empty(x1 - x0, np.float32)
            K.harris_window_row_float(PXX, PXY, PYY, self.win, x0, x1, c.k, out)
            return out
        out = np.empty(x1 - x0, np.int64)
        nover = np.zeros(2, np.int64)
        K.harris_window_row_fixed(PXX, PXY, PYY, self._wq, c.weight_bits, c.frac_bits, self._kq, c.k_bits,
                                  x0, x1, *self._acc, *self._resp, c.overflow == "wrap", out, nover)
        self.overflows.add("A/B/C registers", int(nover[0]), 3 * (x1 - x0))
        self.overflows.add("response register", int(nover[1]), x1 - x0)
        return out


class HarrisNMSStage(WindowStage):
    """WG3 + threshold + 3x3 maximum: response in, 0/1 corner flag out."""

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, config: HarrisBlockConfig, in_dtype):
        self.config = config
        self._setup(width, height, 3, 3, "constant", 0, (in_dtype,))
        self._thr = np.int64(config.threshold_q) if config.arithmetic == "fixed" else np.float32(config.threshold)

    def compute(self, stacks, yo, x0, x1):
        return K.nms3x3_row(stacks[0], x0, x1, yo, self.height, self._thr, self.config.border_px)


class HarrisResponseBlock(BlockChain):
    """WG1 + WG2: uint8 stream in, corner strength R out (float32, or int64 at scale
    ``4**frac_bits`` in fixed mode). Latency ``1 + radius`` rows and columns."""

    def __init__(self, width: int, height: int, config: HarrisBlockConfig | None = None):
        self.config = config or HarrisBlockConfig()
        self.response_stage = HarrisResponseStage(width, height, self.config)
        super().__init__([HarrisDerivativeStage(width, height, self.config), self.response_stage])

    @property
    def overflows(self) -> OverflowCounter:
        return self.response_stage.overflows


class HarrisBlock(BlockChain):
    """All three window generators: uint8 stream in, 0/1 corner flags out.
    Latency ``2 + radius`` rows and columns."""

    def __init__(self, width: int, height: int, config: HarrisBlockConfig | None = None):
        self.config = config or HarrisBlockConfig()
        self.response_stage = HarrisResponseStage(width, height, self.config)
        stages = [HarrisDerivativeStage(width, height, self.config), self.response_stage,
                  HarrisNMSStage(width, height, self.config, self.response_stage.out_dtype)]
        super().__init__(stages)

    @property
    def overflows(self) -> OverflowCounter:
        return self.response_stage.overflows


def fixed_point_error(image: np.ndarray, config: HarrisBlockConfig) -> dict:
    """Error of the fixed-point Harris datapath against the float frame API on ``image``.

    Parameters
    ----------
    image : (H, W) uint8
        Grey image.
    config : HarrisBlockConfig
        Run once with ``arithmetic="float"`` and once with ``"fixed"`` (other fields as given).

    Returns
    -------
    dict
        ``max_abs_rel`` (max |R_fixed - R_float| / max |R_float|), ``rms_rel``, the corner
        counts of both at the same threshold, ``corners_agree`` (fraction of float corners the
        fixed datapath also finds at the same pixel), ``overflows``.
    """
    from dataclasses import replace

    from stereoslam.features.harris import harris_response

    img = np.ascontiguousarray(image)
    H, W = img.shape
    fcfg = replace(config, arithmetic="float")
    qcfg = replace(config, arithmetic="fixed")
    rf = harris_response(img, fcfg.frame_config()).astype(np.float64)
    qb = HarrisResponseBlock(W, H, qcfg)
    rq = qb.run(img).astype(np.float64) / 4.0**qcfg.frac_bits
    peak = float(np.abs(rf).max()) or 1.0
    err = np.abs(rq - rf)
    cf = HarrisBlock(W, H, fcfg).run(img)
    cq = HarrisBlock(W, H, qcfg).run(img)
    nf, nq = int(cf.sum()), int(cq.sum())
    return {
        "frac_bits": qcfg.frac_bits,
        "weight_bits": qcfg.weight_bits,
        "max_abs_rel": float(err.max() / peak),
        "rms_rel": float(np.sqrt(np.mean(err**2)) / peak),
        "corners_float": nf,
        "corners_fixed": nq,
        "corners_agree": float((cf & cq).sum() / nf) if nf else 1.0,
        "overflows": qb.overflows.as_dict(),
    }
