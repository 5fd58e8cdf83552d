"""Streaming left/right feature consistency check (Kalomiros and Lygouras): the golden model.

The hardware datapath of Kalomiros and Lygouras computes dense disparity (SAD or ML-DP) and
Prewitt corners on both images, then "each corner feature in the left stereo frame is compared to
the corresponding pixel in the right image frame ... found by displacement according to the
disparity value". This block is that comparison on three synchronous pixel streams in raster
order:

* ``left``: the left corner flag (1 bit, the output of the Prewitt block on the left image);
* ``right``: the right corner flag (1 bit, the Prewitt block on the right image);
* ``disparity``: the disparity word of the left pixel exactly as the SAD / census / ML-DP blocks
  emit it, ``valid << dbits | d`` with ``dbits = bits_for_unsigned(max_disparity - 1)`` (an
  invalid pixel is the word 0), carried zero-extended in an 8-bit stream.

Output per pixel: 1 when the pixel is a left corner with a valid disparity ``d`` and a right
corner lies within ``tol`` pixels (Euclidean) of ``(u - d, v)``; that is the integer disk
``dx² + dy² <= tol²`` around ``(u - d, v)``, so the stream equals
:func:`stereoslam.features.consistency.check_feature_consistency` with the same ``tol`` on the
corner maps turned into features and the decoded disparity (invalid as NaN) exactly. A disparity
word whose ``d`` lies outside ``[min_disparity, max_disparity)`` (never produced by the stereo
blocks) counts as invalid.

Architecture (what :mod:`stereoslam.hw.rtl.consistency` builds): for ``tol >= 1`` the disk reaches
rows ``v - tol .. v + tol``, so the right flags pass through ``2 tol`` one-bit line buffers and
the left flag and disparity word are delayed by ``tol`` rows; every one of the ``2 tol + 1``
right rows feeds a shift register ``max_disparity + 2 tol`` bits long, read at ``d + tol - dx``.
The output lags the input by ``tol`` rows and ``tol`` columns (``latency_clocks = tol (W + 1)``),
the last ``tol`` rows leave during vertical blanking; ``tol = 0`` has no line buffer and no lag.
Right corners outside the image do not exist (zero border).

References
----------
.. [1] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_int
from stereoslam.errors import ConfigError, InputError
from stereoslam.hw.fixed_point import bits_for_unsigned
from stereoslam.hw.stream import WindowStage, check_disparity_fields, check_disparity_range

__all__ = ["DISPARITY_STREAM_BITS", "MAX_TOL", "ConsistencyBlock", "ConsistencyBlockConfig", "disk_offsets",
           "random_inputs", "to_features"]

#: largest accepted ``tol`` (the disk of radius 3 already has 29 taps)
MAX_TOL = 3
#: width of the disparity input stream: the stereo blocks' word ``valid << dbits | d``, zero-extended
DISPARITY_STREAM_BITS = 8


def disk_offsets(tol: int) -> list[tuple[int, int]]:
    """Offsets ``(dx, dy)`` with ``dx² + dy² <= tol²``, row by row (``dy`` then ``dx`` ascending).

    Parameters
    ----------
    tol : int
        Radius, pixels, >= 0.

    Returns
    -------
    list of (int, int)

    Examples
    --------
    >>> disk_offsets(1)
    [(0, -1), (-1, 0), (0, 0), (1, 0), (0, 1)]
    """
    t = int(tol)
    return [(dx, dy) for dy in range(-t, t + 1) for dx in range(-t, t + 1) if dx * dx + dy * dy <= t * t]


@dataclass(frozen=True)
class ConsistencyBlockConfig:
    """Parameters of the streaming left/right feature consistency check.

    Parameters
    ----------
    min_disparity, max_disparity : int
        The disparity range of the stereo block feeding the ``disparity`` stream
        (``min_disparity <= d < max_disparity``, exclusive end, as
        :func:`stereoslam.stereo.compute_disparity`); ``max_disparity`` fixes the word format
        ``valid << dbits | d`` and must leave it within the 8-bit stream (``max_disparity <= 128``).
    tol : int
        Accepted Euclidean distance in pixels between ``(u - d, v)`` and a right corner, ``0..3``
        (:func:`~stereoslam.features.consistency.check_feature_consistency`'s ``tol``; default 1 as
        there).

    Attributes
    ----------
    num_disparities : int
        ``D = max_disparity - min_disparity`` (read-only).
    disparity_bits : int
        ``dbits``: the bits of ``d`` in the disparity word (read-only).
    """

    min_disparity: int = 0
    max_disparity: int = 64
    tol: int = 1

    def __post_init__(self):
        check_disparity_fields(self)
        object.__setattr__(self, "tol", check_int("tol", self.tol, 0, MAX_TOL))
        need = self.disparity_bits + 1
        if need > DISPARITY_STREAM_BITS:
            raise ConfigError(
                f"the disparity word valid<<{self.disparity_bits} | d of max_disparity={self.max_disparity} needs "
                f"{need} bits; expected max_disparity <= {1 << (DISPARITY_STREAM_BITS - 1)} (an "
                f"{DISPARITY_STREAM_BITS}-bit disparity stream)")

    @property
    def num_disparities(self) -> int:
        """``D = max_disparity - min_disparity``."""
        return self.max_disparity - self.min_disparity

    @property
    def disparity_bits(self) -> int:
        """Bits of ``d`` in the disparity word (the stereo blocks' ``dbits``)."""
        return bits_for_unsigned(self.max_disparity - 1)

    def encode_disparity(self, disparity) -> np.ndarray:
        """Integer disparities (-1 or NaN = invalid) -> the stereo blocks' words ``valid << dbits | d``.

        Parameters
        ----------
        disparity : array_like of int or float
            Values in ``[0, 2**dbits)``, or -1 / NaN for invalid.

        Returns
        -------
        ndarray of uint8
        """
        d = np.asarray(disparity, np.float64)
        ok = np.isfinite(d) & (d >= 0)
        di = np.where(ok, d, 0).astype(np.int64)
        if np.any(di >= 1 << self.disparity_bits):
            raise InputError(f"disparities must be < {1 << self.disparity_bits} for max_disparity="
                             f"{self.max_disparity}; got {int(di.max())}")
        return np.where(ok, (1 << self.disparity_bits) | di, 0).astype(np.uint8)

    def decode_disparity(self, words) -> np.ndarray:
        """Disparity words -> float32 disparities, NaN where invalid or outside the range.

        Parameters
        ----------
        words : array_like of int
            ``valid << dbits | d`` words.

        Returns
        -------
        ndarray of float32
        """
        w = np.asarray(words).astype(np.int64)
        db = self.disparity_bits
        d = w & ((1 << db) - 1)
        ok = (((w >> db) & 1) == 1) & (d >= self.min_disparity) & (d < self.max_disparity)
        return np.where(ok, d, np.nan).astype(np.float32)


class ConsistencyBlock(WindowStage):
    """Streaming left/right corner consistency check (Kalomiros and Lygouras).

    Inputs: three streams (left corner flag 0/1, right corner flag 0/1, disparity word; see the
    module docstring). Output: uint8 0/1 per pixel, latency ``tol`` rows and ``tol`` columns.

    Parameters
    ----------
    width, height : int
        Frame size, pixels; ``2 tol + 1`` must fit in both and ``D = max_disparity -
        min_disparity`` must be below ``width``.
    config : ConsistencyBlockConfig, optional
        Disparity range and tolerance (``ConsistencyBlockConfig()`` when None).

    Examples
    --------
    >>> import numpy as np
    >>> cfg = ConsistencyBlockConfig(max_disparity=8, tol=0)
    >>> L = np.zeros((3, 12), np.uint8); R = np.zeros_like(L); L[1, 7] = 1; R[1, 4] = 1
    >>> D = cfg.encode_disparity(np.full((3, 12), 3))
    >>> np.argwhere(ConsistencyBlock(12, 3, cfg).run(L, R, D)).tolist()
    [[1, 7]]
    """

    out_dtype = np.uint8

    def __init__(self, width: int, height: int, config: ConsistencyBlockConfig | None = None):
        self.config = config or ConsistencyBlockConfig()
        if not isinstance(self.config, ConsistencyBlockConfig):
            raise ConfigError(f"ConsistencyBlock needs a ConsistencyBlockConfig; got {type(self.config).__name__}")
        c = self.config
        n = 2 * c.tol + 1
        self._setup(width, height, n, n, "constant", 0, (np.uint8, np.uint8, np.uint8))
        check_disparity_range(self.width, c.min_disparity, c.max_disparity)
        self.offsets = disk_offsets(c.tol)
        self._word_max = (1 << (c.disparity_bits + 1)) - 1

    @property
    def buffer_bytes(self) -> int:
        """Bits the hardware holds, in bytes: ``2 tol`` right-flag rows, ``tol`` rows of left flag and
        disparity word, the ``2 tol + 1`` shift registers."""
        c = self.config
        bits = (2 * c.tol * self.width + c.tol * self.width * (1 + c.disparity_bits + 1)
                + (2 * c.tol + 1) * (c.max_disparity + 2 * c.tol))
        return (bits + 7) // 8

    # -- input checks (the flags are 1-bit streams, the words at most dbits + 1 bits) ---------------
    def _check_values(self, left, right, disp) -> None:
        for name, v, hi in (("left corner flag", left, 1), ("right corner flag", right, 1),
                            ("disparity word", disp, self._word_max)):
            a = np.asarray(v)
            if a.size and (a.min() < 0 or a.max() > hi):
                raise InputError(f"{name} values must be in 0..{hi}; got {int(a.min())}..{int(a.max())}")

    def feed_row(self, *rows):
        if len(rows) == 3:
            self._check_values(*rows)
        return super().feed_row(*rows)

    def feed_pixel(self, *values):
        if len(values) == 3:
            self._check_values(*values)
        return super().feed_pixel(*values)

    def compute(self, stacks, yo, x0, x1):
        L, R, Dw = stacks
        c, t, W = self.config, self.config.tol, self.width
        xs = np.arange(x0, x1)
        words = Dw[t, xs + t].astype(np.int64)
        db = c.disparity_bits
        d = words & ((1 << db) - 1)
        ok = (L[t, xs + t] == 1) & (((words >> db) & 1) == 1) & (d >= c.min_disparity) & (d < c.max_disparity)
        hit = np.zeros(x1 - x0, bool)
        for dx, dy in self.offsets:
            col = xs - d + dx
            inside = (col >= 0) & (col < W)
            hit |= inside & (R[t + dy, np.clip(col, 0, W - 1) + t] == 1)
        return (ok & hit).astype(np.uint8)


def to_features(flags: np.ndarray):
    """A 0/1 corner map as :class:`~stereoslam.features.types.Features` (integer ``(u, v)``, score 1).

    Parameters
    ----------
    flags : (H, W) array of 0/1

    Returns
    -------
    Features
    """
    from stereoslam.features.types import Features

    vu = np.argwhere(np.asarray(flags) != 0)
    return Features(vu[:, ::-1].astype(np.float32), np.ones(len(vu), np.float32), detector="corner map")


def random_inputs(width: int, height: int, config: ConsistencyBlockConfig | None = None, seed: int = 0,
                  corner_density: float = 0.15) -> dict:
    """Seeded random input streams of the block: sparse corner flags and disparity words.

    The right flags are the left ones displaced by each pixel's disparity plus jitter and clutter,
    so that about half the left corners pass; a tenth of the disparities are invalid.

    Parameters
    ----------
    width, height : int
    config : ConsistencyBlockConfig, optional
    seed : int
    corner_density : float
        Fraction of left pixels that are corners.

    Returns
    -------
    dict
        ``{"left", "right", "disparity"}`` -> ``(H, W)`` uint8.
    """
    c = config or ConsistencyBlockConfig()
    rng = np.random.default_rng(seed)
    left = (rng.random((height, width)) < corner_density).astype(np.uint8)
    d = rng.integers(c.min_disparity, c.max_disparity, (height, width))
    valid = rng.random((height, width)) >= 0.1
    right = (rng.random((height, width)) < corner_density / 3).astype(np.uint8)
    for v, u in np.argwhere(left):
        if rng.random() < 0.6:
            uu = u - d[v, u] + int(rng.integers(-1, 2))
            vv = v + int(rng.integers(-1, 2))
            if 0 <= uu < width and 0 <= vv < height:
                right[vv, uu] = 1
    words = c.encode_disparity(np.where(valid, d, -1))
    return {"left": left, "right": right, "disparity": words}
