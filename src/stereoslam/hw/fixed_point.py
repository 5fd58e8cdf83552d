"""Fixed-point number formats with per-block saturation or wrap, and overflow counters.

A hardware datapath holds every intermediate value in a register of a fixed width. This module
models such a register: :class:`FixedFormat` gives its width, number of fractional bits,
signedness and what happens when a value does not fit (``"saturate"`` clamps to the nearest
representable value, ``"wrap"`` keeps the low ``bits`` bits, two's complement when signed, as a
plain adder does). :class:`OverflowCounter` tallies how many values did not fit, per register
name, so a designer can see where a narrower datapath loses information.

Values are carried as *integers scaled by* ``2**frac`` (int64 numpy arrays): the integer ``q``
stands for the real number ``q / 2**frac``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam._validate import check_bool, check_choice, check_int
from stereoslam.errors import ConfigError, InputError

OVERFLOW_MODES = ("saturate", "wrap")


def bits_for_unsigned(max_value: int) -> int:
    """Smallest unsigned width holding every integer in ``[0, max_value]``.

    Parameters
    ----------
    max_value : int
        Largest value, >= 0.

    Returns
    -------
    int
        ``max(1, max_value.bit_length())`` bits.

    Raises
    ------
    InputError
        A negative ``max_value``.

    Examples
    --------
    >>> bits_for_unsigned(9 * 255)   # a 3x3 SAD of 8-bit pixels
    12
    """
    max_value = int(max_value)
    if max_value < 0:
        raise InputError(f"max_value must be >= 0; got {max_value}")
    return max(1, max_value.bit_length())


def bits_for_signed(min_value: int, max_value: int) -> int:
    """Smallest two's-complement width holding every integer in ``[min_value, max_value]``.

    Parameters
    ----------
    min_value, max_value : int
        The range, ``min_value <= max_value``.

    Returns
    -------
    int
        Bits, sign bit included.
    """
    lo, hi = int(min_value), int(max_value)
    if lo > hi:
        raise InputError(f"min_value must be <= max_value; got {lo} > {hi}")
    b = 1
    while not (-(1 << (b - 1)) <= lo and hi <= (1 << (b - 1)) - 1):
        b += 1
    return b


@dataclass(frozen=True)
class FixedFormat:
    """A fixed-point register format.

    Parameters
    ----------
    bits : int
        Total width in bits, 1..63 (sign bit included when ``signed``).
    frac : int
        Fractional bits, ``0 <= frac < bits``: the integer ``q`` means ``q / 2**frac``.
    signed : bool
        Two's complement when true.
    overflow : {"saturate", "wrap"}
        What a value outside the range becomes.
    """

    bits: int
    frac: int = 0
    signed: bool = False
    overflow: str = "saturate"

    def __post_init__(self):
        object.__setattr__(self, "bits", check_int("bits", self.bits, 1, 63))
        object.__setattr__(self, "frac", check_int("frac (0..bits-1)", self.frac, 0, self.bits - 1))
        object.__setattr__(self, "signed", check_bool("signed", self.signed))
        if self.signed and self.bits < 2:
            raise ConfigError("a signed format needs at least 2 bits (sign + magnitude); got 1")
        check_choice("overflow", self.overflow, OVERFLOW_MODES)

    @property
    def min_int(self) -> int:
        """Smallest representable scaled integer."""
        return -(1 << (self.bits - 1)) if self.signed else 0

    @property
    def max_int(self) -> int:
        """Largest representable scaled integer."""
        return (1 << (self.bits - 1)) - 1 if self.signed else (1 << self.bits) - 1

    @property
    def resolution(self) -> float:
        """Value of one least-significant bit, ``2**-frac``."""
        return 2.0 ** -self.frac

    def fits(self, q) -> np.ndarray:
        """Boolean mask of scaled integers that are representable."""
        q = np.asarray(q, dtype=np.int64)
        return (q >= self.min_int) & (q <= self.max_int)

    def quantize_int(self, q, counter: OverflowCounter | None = None, name: str = "value") -> np.ndarray:
        """Store already-scaled integers ``q`` in this format (int64 result).

        Out-of-range values are clamped (``"saturate"``) or reduced modulo ``2**bits`` into the
        format's range (``"wrap"``); each one is counted under ``name`` in ``counter``.
        """
        q = np.asarray(q, dtype=np.int64)
        bad = ~self.fits(q)
        n_bad = int(np.count_nonzero(bad))
        if counter is not None:
            counter.add(name, n_bad, int(q.size))
        if n_bad == 0:
            return q.copy()
        if self.overflow == "saturate":
            return np.clip(q, self.min_int, self.max_int)
        mod = np.int64(1) << np.int64(self.bits)
        w = np.bitwise_and(q, mod - 1)
        if self.signed:
            w = np.where(w > self.max_int, w - mod, w)
        return w

    def from_float(self, x, counter: OverflowCounter | None = None, name: str = "value") -> np.ndarray:
        """Round real values to the nearest scaled integer (ties away from zero), then store.

        Parameters
        ----------
        x : array_like of float
            Finite real values.
        """
        x = np.asarray(x, dtype=np.float64)
        if not np.all(np.isfinite(x)):
            raise InputError("from_float expects finite values; got NaN or inf")
        scaled = x * float(1 << self.frac)
        q = np.where(scaled >= 0, np.floor(scaled + 0.5), -np.floor(-scaled + 0.5))
        q = np.clip(q, -(2.0**62), 2.0**62).astype(np.int64)
        return self.quantize_int(q, counter, name)

    def to_float(self, q) -> np.ndarray:
        """Real values of scaled integers ``q`` (float64)."""
        return np.asarray(q, dtype=np.float64) / float(1 << self.frac)

    def to_word(self, q) -> np.ndarray:
        """Raw ``bits``-wide register contents (two's complement for negatives), uint64."""
        q = np.asarray(q, dtype=np.int64)
        return np.bitwise_and(q, (np.int64(1) << np.int64(self.bits)) - 1).astype(np.uint64)

    def from_word(self, w) -> np.ndarray:
        """Inverse of :meth:`to_word`: scaled integers from raw register contents."""
        w = np.asarray(w, dtype=np.uint64).astype(np.int64)
        if self.signed:
            w = np.where(w > self.max_int, w - (np.int64(1) << np.int64(self.bits)), w)
        return w

    def describe(self) -> str:
        """Short form such as ``"u12.0 sat"`` or ``"s24.8 wrap"``."""
        return f"{'s' if self.signed else 'u'}{self.bits}.{self.frac} {self.overflow[:4]}"


@dataclass
class OverflowCounter:
    """Counts, per register name, how many values overflowed out of how many were stored."""

    overflows: dict = field(default_factory=dict)
    totals: dict = field(default_factory=dict)

    def add(self, name: str, n_overflow: int, n_total: int) -> None:
        self.overflows[name] = self.overflows.get(name, 0) + int(n_overflow)
        self.totals[name] = self.totals.get(name, 0) + int(n_total)

    @property
    def total(self) -> int:
        """Overflows summed over every register."""
        return int(sum(self.overflows.values()))

    def reset(self) -> None:
        self.overflows.clear()
        self.totals.clear()

    def as_dict(self) -> dict:
        """``{name: {"overflows": n, "stored": m}}`` for JSON reports."""
        return {k: {"overflows": self.overflows[k], "stored": self.totals.get(k, 0)} for k in self.overflows}
