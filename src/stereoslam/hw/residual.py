"""Fixed-point golden model of the residual-and-weight unit of semi-dense direct tracking.

Boikos and Bouganis's "Residual and Weight Calculation Unit" (FPL 2016, Fig. 2) re-projects each
keyframe point with the current pose, interpolates intensity and gradient in the tracked frame,
forms the photometric residual and the variance-normalised Huber weight, and buffers the results of
bursts of 50 points. This module models, bit for bit, the arithmetic part of that unit in fixed
point: per point it takes the quantities the float kernel
:func:`stereoslam.slam.direct._kernels.residual_and_weight` computes them from, and returns the
residual, the weight and the pixel-quality bit. (Re-projection and the bilinear interpolation from a
frame cache come before it; they are not modelled here.)

Per point (float semantics of the kernel, LSD-SLAM's):

.. math::

    r = I_{kf} - I(u, v), \\qquad p = g_u j_u + g_v j_v, \\qquad
    \\sigma^2 = \\sigma_I^2 + s\\,p^2,\\qquad
    w = \\frac{w_h}{\\sigma^2},\\quad
    w_h = \\min\\left(1, \\frac{h}{|r| / \\sigma}\\right),\\quad h = \\tfrac{\\delta}{2}

with ``g_u, g_v`` the interpolated gradients, ``(j_u, j_v) = (f_x g_0, f_y g_1)`` the pixel
displacement per unit of inverse depth (so ``p`` is the kernel's ``drpdd``), ``s = var_weight
* V`` the weighted inverse-depth variance, ``good = r^2 < 40^2 + 0.25 (g_u^2 + g_v^2)``.

Fixed-point datapath (every step an integer operation, :class:`ResidualUnitConfig` holds the widths):

1. ``r = ref - val`` exact (``Q9.F`` signed); ``good`` by an exact integer comparison;
2. ``p = round(g_u j_u + g_v j_v)`` to ``p_frac`` fraction bits (two multipliers);
3. ``q = p^2`` to ``2 p_frac`` bits, ``den = sigma_q + (s q >> ...)`` in ``Q.den_frac``, saturating at
   ``den_bits`` (two multipliers);
4. ``e = r^2 / h^2`` in ``Q.den_frac`` (a multiply by the constant ``round(2^16 / h^2)``), saturating;
5. the weight is ``1 / sqrt(den * max(den, e))`` (``1/den`` in the quadratic zone, ``h / (|r| sigma)``
   outside it): ``den`` and ``max(den, e)`` are normalised to 18-bit mantissas (leading-one detector
   and shifter), their mantissas multiplied, the exponent made even, and the reciprocal square root of
   the mantissa read from a table of ``7 * 2^table_bits`` secant segments with one multiply;
6. ``w = z * 2^(weight_frac - z_frac) >> (E / 2)`` (``Q0.weight_frac`` unsigned).

The RTL twin is :class:`stereoslam.hw.rtl.residual.ResidualWeightRTL` (one point per clock).

References
----------
.. [1] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016.
.. [2] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV 2014.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from stereoslam._validate import check_float, check_int, check_output_dir, writing
from stereoslam.errors import ConfigError, InputError

__all__ = [
    "FIELDS", "ResidualUnitConfig", "ResidualInputs", "ResidualWeightUnit", "ResidualErrorReport",
    "quantize_inputs", "float_residual_weight", "room_points", "error_report", "write_vectors",
    "pack_outputs", "unpack_outputs",
]

#: input fields of a point, in port order
FIELDS = ("ref", "val", "gu", "gv", "ju", "jv", "var")

MANT_BITS = 18  # mantissa width of the normalised den and max(den, e) (Q1.17, a DSP port)
_MF = MANT_BITS - 1
C_FRAC = 16  # fraction bits of the constant 1 / h^2
FR_BITS = 17  # interpolation fraction bits fed to the secant multiplier


@dataclass(frozen=True)
class ResidualUnitConfig:
    """Word widths and constants of the residual-and-weight unit.

    Parameters
    ----------
    sigma_i2 : float
        Photometric noise variance ``sigma_I^2`` (LSD-SLAM ``cameraPixelNoise2`` = 16), >= 1.
    huber_delta : float
        LSD-SLAM ``huber_d`` (3); the threshold on the normalised residual is ``huber_delta / 2``.
    var_weight : float
        Weight of the depth variance (1); applied when the inputs are quantised (the ``var`` word holds
        ``var_weight * V``).
    int_frac : int
        Fraction bits of the intensities and gradients (``ref``, ``val`` unsigned ``Q8.int_frac``;
        ``gu``, ``gv`` signed ``Q8.int_frac``, i.e. ``9 + int_frac`` bits).
    jac_int, jac_frac : int
        ``ju``, ``jv`` signed with ``jac_int`` integer bits (pixels per unit inverse depth) and
        ``jac_frac`` fraction bits.
    var_int, var_frac : int
        ``var`` unsigned ``Q(var_int).(var_frac)``, (1/m)^2.
    p_frac : int
        Fraction bits kept of ``p = gu ju + gv jv`` (rounded).
    den_frac, den_bits : int
        Format of ``den`` and ``e`` (unsigned, saturating at ``2^den_bits - 1``).
    table_bits : int
        The reciprocal square root table has ``7 * 2^table_bits`` entries over ``[1, 8)``.
    z_frac : int
        Fraction bits of the table values.
    weight_frac : int
        Fraction bits of the output weight (unsigned ``Q0.weight_frac``), >= ``z_frac``.
    batch : int
        Points per burst (Boikos and Bouganis: 50); the unit's output does not depend on it.

    Attributes
    ----------
    in_bits : dict
        Width of each input word (:data:`FIELDS`).
    r_bits, w_bits, out_bits : int
        Residual, weight and packed output widths (``out = good << (r_bits + w_bits) | w << r_bits |
        r`` with ``r`` two's complement).
    """

    sigma_i2: float = 16.0
    huber_delta: float = 3.0
    var_weight: float = 1.0
    int_frac: int = 8
    jac_int: int = 9
    jac_frac: int = 10
    var_int: int = 2
    var_frac: int = 30
    p_frac: int = 8
    den_frac: int = 12
    den_bits: int = 48
    table_bits: int = 7
    z_frac: int = 20
    weight_frac: int = 36
    batch: int = 50

    def __post_init__(self):
        check_float("sigma_i2", self.sigma_i2, 1.0, 2.0**20)
        check_float("huber_delta", self.huber_delta, 0.0, 1000.0, lo_open=True)
        check_float("var_weight", self.var_weight, 0.0, 1e6)
        for name, lo, hi in (("int_frac", 0, 12), ("jac_int", 1, 20), ("jac_frac", 0, 16), ("var_int", 0, 8),
                             ("var_frac", 1, 40), ("p_frac", 0, 12), ("den_frac", 0, 12), ("den_bits", 8, 64),
                             ("table_bits", 3, 10), ("z_frac", 8, 30), ("weight_frac", 8, 60), ("batch", 1, 4096)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo, hi))
        if self.weight_frac < self.z_frac:
            raise ConfigError(f"weight_frac must be >= z_frac ({self.z_frac}); got {self.weight_frac}")
        if self.sigma_q >= (1 << self.den_bits):
            raise ConfigError(f"den_bits={self.den_bits} cannot hold sigma_i2={self.sigma_i2} with "
                              f"den_frac={self.den_frac}; expected a wider den")

    # ---- derived constants (all exact integers)
    @property
    def in_bits(self) -> dict:
        g = 9 + self.int_frac
        return {"ref": 8 + self.int_frac, "val": 8 + self.int_frac, "gu": g, "gv": g,
                "ju": 1 + self.jac_int + self.jac_frac, "jv": 1 + self.jac_int + self.jac_frac,
                "var": self.var_int + self.var_frac}

    @property
    def in_signed(self) -> dict:
        return {"ref": False, "val": False, "gu": True, "gv": True, "ju": True, "jv": True, "var": False}

    @property
    def sigma_q(self) -> int:
        """``round(sigma_i2 * 2^den_frac)``."""
        return int(round(self.sigma_i2 * (1 << self.den_frac)))

    @property
    def hub_c(self) -> int:
        """``round(2^16 / h^2)``, ``h = huber_delta / 2``."""
        return max(1, int(round((1 << C_FRAC) / (0.5 * self.huber_delta) ** 2)))

    @property
    def p_shift(self) -> int:
        """Bits dropped (with rounding) from the exact ``gu ju + gv jv``."""
        return max(0, self.int_frac + self.jac_frac - self.p_frac)

    @property
    def p_frac_eff(self) -> int:
        return min(self.p_frac, self.int_frac + self.jac_frac)

    @property
    def sq_shift(self) -> int:
        """Right shift of ``var * p^2`` into ``Q.den_frac``."""
        return self.var_frac + 2 * self.p_frac_eff - self.den_frac

    @property
    def e_shift(self) -> int:
        """Right shift of ``r^2 * hub_c`` into ``Q.den_frac``."""
        return 2 * self.int_frac + C_FRAC - self.den_frac

    @property
    def r_bits(self) -> int:
        return 9 + self.int_frac

    @property
    def w_bits(self) -> int:
        wmax = ((1 << self.z_frac) << (self.weight_frac - self.z_frac)) >> self._min_half_exp
        return max(1, int(wmax).bit_length())

    @property
    def _min_half_exp(self) -> int:
        # den >= sigma_q so E >= 2 * (bit_length(sigma_q) - 1 - den_frac) rounded down to even
        e = 2 * (self.sigma_q.bit_length() - 1 - self.den_frac)
        return max(0, e // 2)

    @property
    def out_bits(self) -> int:
        return self.r_bits + self.w_bits + 1

    @property
    def den_max(self) -> int:
        return (1 << self.den_bits) - 1

    def rsqrt_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """The secant table ``(a, b)``: ``z(y) = a[k] - (b[k] * frac >> 17)`` over ``y`` in ``[1, 8)``,
        ``k = floor((y - 1) 2^table_bits)``; ``a[k] = round(2^z_frac / sqrt(y_k))``, ``b[k] = a[k] -
        a[k + 1]`` (int64, ``7 * 2^table_bits`` entries)."""
        return _tables(self.table_bits, self.z_frac)


@functools.cache
def _tables(tb: int, zf: int):
    n = 7 << tb
    ys = 1.0 + np.arange(n + 1) / (1 << tb)
    a = np.array([int(round((1 << zf) / math.sqrt(y))) for y in ys], np.int64)
    return a[:-1].copy(), (a[:-1] - a[1:]).astype(np.int64)


@dataclass
class ResidualInputs:
    """Quantised input words of a batch of points (each ``(N,)`` int64, two's-complement values
    for the signed fields), in :data:`FIELDS` order."""

    ref: np.ndarray
    val: np.ndarray
    gu: np.ndarray
    gv: np.ndarray
    ju: np.ndarray
    jv: np.ndarray
    var: np.ndarray

    def __len__(self) -> int:
        return int(self.ref.shape[0])

    def as_dict(self) -> dict:
        return {f: getattr(self, f) for f in FIELDS}

    def words(self, config: ResidualUnitConfig) -> dict:
        """Unsigned port words (signed fields in two's complement), uint64."""
        out = {}
        for f in FIELDS:
            v = np.asarray(getattr(self, f), np.int64)
            out[f] = np.bitwise_and(v, (np.int64(1) << config.in_bits[f]) - 1).astype(np.uint64)
        return out


def quantize_inputs(config: ResidualUnitConfig, ref, val, gu, gv, ju, jv, var) -> ResidualInputs:
    """Round float per-point quantities to the unit's input words (saturating).

    Parameters
    ----------
    config : ResidualUnitConfig
    ref, val : (N,) float
        Keyframe intensity and interpolated frame intensity, grey levels.
    gu, gv : (N,) float
        Interpolated intensity gradients (grey levels per pixel).
    ju, jv : (N,) float
        ``fx * g0`` and ``fy * g1`` of the kernel: pixels per unit of inverse depth.
    var : (N,) float
        Inverse-depth variance ``V`` ((1/m)^2); the word holds ``var_weight * V``.

    Returns
    -------
    ResidualInputs

    Raises
    ------
    InputError
        Arrays of different lengths, not 1-D, or not finite.
    """
    arrs = [np.asarray(a, np.float64) for a in (ref, val, gu, gv, ju, jv, var)]
    n = arrs[0].shape
    for name, a in zip(FIELDS, arrs, strict=True):
        if a.ndim != 1 or a.shape != n:
            raise InputError(f"{name} must be a 1-D array of {n[0] if n else '?'} points; got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{name} must be finite; got NaN or inf")
    c = config
    fi, fj, fv = 1 << c.int_frac, 1 << c.jac_frac, 1 << c.var_frac
    bits = c.in_bits

    def q(a, scale, f):
        v = np.rint(a * scale)
        if c.in_signed[f]:
            lo, hi = -(1 << (bits[f] - 1)), (1 << (bits[f] - 1)) - 1
        else:
            lo, hi = 0, (1 << bits[f]) - 1
        return np.clip(v, lo, hi).astype(np.int64)

    r, v, gu_, gv_, ju_, jv_, var_ = arrs
    return ResidualInputs(q(r, fi, "ref"), q(v, fi, "val"), q(gu_, fi, "gu"), q(gv_, fi, "gv"),
                          q(ju_, fj, "ju"), q(jv_, fj, "jv"), q(c.var_weight * var_, fv, "var"))


def _bitlen(a: np.ndarray) -> np.ndarray:
    return np.array([int(x).bit_length() for x in a], np.int64)


def _obj(a) -> np.ndarray:
    return np.array([int(x) for x in np.asarray(a).ravel()], dtype=object)


def fixed_point_unit(config: ResidualUnitConfig, inputs: ResidualInputs) -> dict:
    """The integer datapath (see the module docstring), stage by stage.

    Parameters
    ----------
    config : ResidualUnitConfig
    inputs : ResidualInputs

    Returns
    -------
    dict of (N,) int64
        ``r`` (signed, ``Q9.int_frac``), ``w`` (``Q0.weight_frac``), ``good`` (0/1) and the
        intermediates ``p``, ``den``, ``e`` (``Q.den_frac``), ``E`` (even exponent), ``z``.
    """
    c = config
    n = len(inputs)
    if n == 0:
        z = np.zeros(0, np.int64)
        return {k: z for k in ("r", "w", "good", "p", "den", "e", "E", "z")}
    ref, val, gu, gv, ju, jv, var = (_obj(getattr(inputs, f)) for f in FIELDS)
    r = ref - val
    r2 = r * r
    # quality: r^2 < 1600 + 0.25 (gu^2 + gv^2)  <=>  4 r^2 < 6400 * 2^(2F) + gu^2 + gv^2
    good = (4 * r2 < 6400 * (1 << (2 * c.int_frac)) + gu * gu + gv * gv).astype(np.int64)
    acc = gu * ju + gv * jv
    if c.p_shift:
        p = (acc + (1 << (c.p_shift - 1))) >> c.p_shift
    else:
        p = acc
    q = p * p
    sq = (var * q) >> c.sq_shift if c.sq_shift >= 0 else (var * q) << (-c.sq_shift)
    den = np.minimum(c.sigma_q + sq, c.den_max)
    e = np.minimum((r2 * c.hub_c) >> c.e_shift, c.den_max)
    M = np.maximum(den, e)
    # normalise: v = mant * 2^(k - 17), mant in [2^17, 2^18)
    kd = _bitlen(den) - 1
    km = _bitlen(M) - 1
    md = _obj([(int(v) << _MF) >> int(k) for v, k in zip(den, kd, strict=True)])
    mm = _obj([(int(v) << _MF) >> int(k) for v, k in zip(M, km, strict=True)])
    prod = md * mm  # Q2.34 in [1, 4)
    E = kd + km - 2 * c.den_frac  # X = prod * 2^-34 * 2^E
    odd = E & 1
    y = _obj([int(pv) << int(o) for pv, o in zip(prod, odd, strict=True)])  # Q3.34 in [1, 8)
    E = E - odd
    tb = c.table_bits
    idx = _obj([(int(v) >> (2 * _MF - tb)) - (1 << tb) for v in y])
    fr = _obj([(int(v) >> (2 * _MF - tb - FR_BITS)) & ((1 << FR_BITS) - 1) for v in y])
    a, b = c.rsqrt_tables()
    zz = _obj([int(a[k]) - ((int(b[k]) * int(f)) >> FR_BITS) for k, f in zip(idx, fr, strict=True)])
    half = E >> 1
    w = _obj([(int(z) << (c.weight_frac - c.z_frac)) >> int(h) for z, h in zip(zz, half, strict=True)])  # E >= 0
    as64 = functools.partial(np.array, dtype=np.int64)
    return {"r": as64(list(r)), "w": as64(list(w)), "good": good, "p": as64(list(p)), "den": as64(list(den)),
            "e": as64(list(e)), "E": as64(list(E)), "z": as64(list(zz))}


def pack_outputs(config: ResidualUnitConfig, r, w, good) -> np.ndarray:
    """Output words ``good << (r_bits + w_bits) | w << r_bits | (r mod 2^r_bits)`` (uint64 when
    ``out_bits <= 64``, else Python ints in an object array)."""
    c = config
    rw = [(int(a) & ((1 << c.r_bits) - 1)) | (int(b) << c.r_bits) | (int(g) << (c.r_bits + c.w_bits))
          for a, b, g in zip(np.asarray(r), np.asarray(w), np.asarray(good), strict=True)]
    return np.array(rw, dtype=np.uint64 if c.out_bits <= 64 else object)


def unpack_outputs(config: ResidualUnitConfig, words) -> dict:
    """Inverse of :func:`pack_outputs`: ``r`` (signed), ``w``, ``good`` as int64 arrays."""
    c = config
    r, w, g = [], [], []
    for x in np.asarray(words, dtype=object).ravel():
        x = int(x)
        rv = x & ((1 << c.r_bits) - 1)
        r.append(rv - (1 << c.r_bits) if rv >> (c.r_bits - 1) else rv)
        w.append((x >> c.r_bits) & ((1 << c.w_bits) - 1))
        g.append(x >> (c.r_bits + c.w_bits))
    return {"r": np.array(r, np.int64), "w": np.array(w, np.int64), "good": np.array(g, np.int64)}


class ResidualWeightUnit:
    """The residual-and-weight unit in fixed point, processing bursts of ``config.batch`` points.

    Parameters
    ----------
    config : ResidualUnitConfig, optional

    Examples
    --------
    >>> import numpy as np
    >>> unit = ResidualWeightUnit()
    >>> x = quantize_inputs(unit.config, [120.0], [118.5], [10.0], [-4.0], [2.0], [1.0], [1e-4])
    >>> out = unit.process(x)
    >>> float(out["r"][0]) / 256, round(float(out["w"][0]) / 2**36, 6)
    (1.5, 0.062401)
    """

    def __init__(self, config: ResidualUnitConfig | None = None):
        self.config = config or ResidualUnitConfig()
        if not isinstance(self.config, ResidualUnitConfig):
            raise ConfigError(f"config must be a ResidualUnitConfig; got {type(self.config).__name__}")
        self.batches = 0

    def process_batch(self, inputs: ResidualInputs) -> dict:
        """One burst of at most ``config.batch`` points; see :func:`fixed_point_unit`."""
        if len(inputs) > self.config.batch:
            raise InputError(f"a burst holds at most {self.config.batch} points; got {len(inputs)}")
        self.batches += 1
        return fixed_point_unit(self.config, inputs)

    def process(self, inputs: ResidualInputs) -> dict:
        """All points, burst by burst (the last burst may be short).

        Returns
        -------
        dict
            ``r``, ``w``, ``good`` (int64 ``(N,)``) and ``words`` (the packed output words).
        """
        n, b = len(inputs), self.config.batch
        parts = []
        for s in range(0, n, b):
            sub = ResidualInputs(*(getattr(inputs, f)[s:s + b] for f in FIELDS))
            parts.append(self.process_batch(sub))
        if not parts:
            parts = [fixed_point_unit(self.config, inputs)]
        out = {k: np.concatenate([p[k] for p in parts]) for k in ("r", "w", "good")}
        out["words"] = pack_outputs(self.config, out["r"], out["w"], out["good"])
        return out

    def to_float(self, out: dict) -> tuple[np.ndarray, np.ndarray]:
        """``(r, w)`` of an output dict in grey levels and ``1 / grey^2``."""
        c = self.config
        return out["r"] / float(1 << c.int_frac), out["w"] / float(2.0 ** c.weight_frac)


def float_residual_weight(ref, val, gu, gv, ju, jv, var, *, sigma_i2=16.0, huber_delta=3.0, var_weight=1.0):
    """The float path of :func:`stereoslam.slam.direct._kernels.residual_and_weight` from the same
    per-point quantities (float64).

    Returns
    -------
    r, w : (N,) float64
        Residual and Huber weight times the variance weight (the kernel's ``buf[:, 3]`` and ``buf[:, 6]``).
    good : (N,) bool
    """
    ref, val, gu, gv, ju, jv, var = (np.asarray(a, np.float64) for a in (ref, val, gu, gv, ju, jv, var))
    r = ref - val
    drpdd = gu * ju + gv * jv
    w_p = 1.0 / (sigma_i2 + var_weight * var * drpdd * drpdd)
    wr = np.abs(r * np.sqrt(w_p))
    hub = 0.5 * huber_delta
    with np.errstate(divide="ignore"):
        wh = np.where(wr < hub, 1.0, hub / np.where(wr > 0, wr, 1.0))
    good = r * r / (40.0 * 40.0 + 0.25 * (gu * gu + gv * gv)) < 1.0
    return r, wh * w_p, good


def room_points(size=(160, 120), level: int = 1, seed: int = 0, frame_step: int = 3, variance_spread: float = 1.0):
    """Per-point inputs of the unit from a simulated room frame pair, as the float kernel forms them.

    A keyframe and the frame ``frame_step`` poses later on the simulator's circular path are
    rendered (:class:`stereoslam.sim.room.RoomScene`); the keyframe's points come from its exact depth
    with the ground-truth initial variance (spread by a seeded log-uniform factor ``10^U(-s, s)``,
    ``s = variance_spread``, as the depth filter leaves them), and are warped with the identity pose
    estimate, the start of tracking. The warp and bilinear interpolation are those of the kernel.

    Parameters
    ----------
    size : (int, int)
        Image size (width, height) at level 0.
    level : int
        Pyramid level whose points are used.
    seed : int
        Scene and variance seed.
    frame_step : int
        Poses between the keyframe and the tracked frame.
    variance_spread : float
        Decades of spread of the variances (0 = all the initial variance).

    Returns
    -------
    dict of (N,) float64
        ``ref, val, gu, gv, ju, jv, var`` (the unit's inputs) and ``r_kernel``, ``w_kernel`` (the numba
        kernel's own ``buf[:, 3]`` and ``buf[:, 6]``, float32, computed with the default
        :class:`stereoslam.slam.direct.config.TrackerConfig`, whose ``sigma_i2``, ``huber_delta`` and
        ``var_weight`` are :class:`ResidualUnitConfig`'s defaults).
    """
    from stereoslam.geometry.lie import se3_exp, se3_log
    from stereoslam.sim.paths import make_path
    from stereoslam.sim.room import RoomScene, default_rig
    from stereoslam.slam.direct import _kernels as K
    from stereoslam.slam.direct import depth_filter as DF
    from stereoslam.slam.direct.config import TrackerConfig
    from stereoslam.slam.direct.keyframe import Frame, Keyframe

    scene = RoomScene(seed=seed)
    rig = default_rig(size)
    poses = make_path("circle", rounds=1).T_world_cam()
    f0 = scene.render(poses[0], rig, with_nonocc=False)
    f1 = scene.render(poses[frame_step], rig, with_nonocc=False)
    kf = Keyframe.empty(0, Frame.from_images(f0.left), np.eye(4))
    DF.init_from_depth(kf, f0.depth)
    fx, fy, cx, cy = rig.left.K[0, 0], rig.left.K[1, 1], rig.left.K[0, 2], rig.left.K[1, 2]
    ref = kf.reference(fx, fy, cx, cy)
    frame = Frame.from_images(f1.left).levels[level]
    pts = ref.points[level].astype(np.float64)
    rint = ref.intensity[level].astype(np.float64)
    rng = np.random.default_rng(seed)
    rvar = ref.variance[level].astype(np.float64) * 10.0 ** rng.uniform(-variance_spread, variance_spread, len(pts))
    lfx, lfy, lcx, lcy = ref.intrinsics[level]
    cfg = TrackerConfig()
    # the pose estimate halfway between the identity (tracking's start) and the true motion
    T_true = np.linalg.inv(f1.T_world_cam) @ f0.T_world_cam
    T = se3_exp(0.5 * se3_log(T_true))
    # the numba kernel itself, for the cross-check
    buf = np.zeros((max(len(pts), 1), 7), np.float32)
    n_k, *_ = K.residual_and_weight(pts.astype(np.float32), rint.astype(np.float32), rvar.astype(np.float32), T,
                                    lfx, lfy, lcx, lcy, frame, cfg.sigma_i2, cfg.var_weight, cfg.huber_delta, buf)
    # the same per-point quantities, vectorised
    t = T[:3, 3]
    W = pts @ T[:3, :3].T + t
    wx, wy, wz = W[:, 0], W[:, 1], W[:, 2]
    h, w = frame.shape[:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = wx / wz * lfx + lcx
        v = wy / wz * lfy + lcy
    ok = (wz > 1e-6) & (u > 1.0) & (v > 1.0) & (u < w - 2.0) & (v < h - 2.0)
    u, v, wx, wy, wz, pz = u[ok], v[ok], wx[ok], wy[ok], wz[ok], pts[ok, 2]
    ix, iy = u.astype(np.int64), v.astype(np.int64)
    dx, dy = u - ix, v - iy
    c11, c10, c01 = dx * dy, dy - dx * dy, dx - dx * dy
    c00 = 1.0 - dx - dy + dx * dy
    F = frame.astype(np.float64)
    interp = (c11[:, None] * F[iy + 1, ix + 1] + c10[:, None] * F[iy + 1, ix]
              + c01[:, None] * F[iy, ix + 1] + c00[:, None] * F[iy, ix])
    d = 1.0 / pz
    g0 = (t[0] * wz - t[2] * wx) / (wz * wz * d)
    g1 = (t[1] * wz - t[2] * wy) / (wz * wz * d)
    return {"ref": rint[ok], "val": interp[:, 2], "gu": interp[:, 0], "gv": interp[:, 1],
            "ju": lfx * g0, "jv": lfy * g1, "var": rvar[ok],
            "r_kernel": buf[:n_k, 3].astype(np.float64), "w_kernel": buf[:n_k, 6].astype(np.float64)}


@dataclass(frozen=True)
class ResidualErrorReport:
    """Error of the fixed-point unit against the float path on the same points.

    Attributes
    ----------
    n_points : int
    r_max_abs, r_rms_abs : float
        Residual error in grey levels.
    r_max_rel, r_rms_rel : float
        Residual error relative to ``max(|r|, 1)`` grey level.
    w_max_rel, w_rms_rel : float
        Weight error relative to the float weight.
    good_mismatch : int
        Points whose quality bit differs.
    huber_fraction : float
        Fraction of points outside the quadratic Huber zone.
    """

    n_points: int
    r_max_abs: float
    r_rms_abs: float
    r_max_rel: float
    r_rms_rel: float
    w_max_rel: float
    w_rms_rel: float
    good_mismatch: int
    huber_fraction: float

    def as_dict(self) -> dict:
        return asdict(self)


def error_report(config: ResidualUnitConfig | None = None, points: dict | None = None, **room) -> ResidualErrorReport:
    """Max and RMS error of the fixed-point unit against the float path.

    Parameters
    ----------
    config : ResidualUnitConfig, optional
        Widths (its ``sigma_i2``, ``huber_delta``, ``var_weight`` are used by both paths).
    points : dict, optional
        Float inputs (:func:`room_points` layout); default ``room_points(**room)``.

    Returns
    -------
    ResidualErrorReport
    """
    c = config or ResidualUnitConfig()
    pts = points if points is not None else room_points(**room)
    args = [np.asarray(pts[f], np.float64) for f in FIELDS]
    r_f, w_f, g_f = float_residual_weight(*args, sigma_i2=c.sigma_i2, huber_delta=c.huber_delta,
                                          var_weight=c.var_weight)
    unit = ResidualWeightUnit(c)
    out = unit.process(quantize_inputs(c, *args))
    r_q, w_q = unit.to_float(out)
    n = len(r_f)
    if n == 0:
        raise InputError("no points to compare")
    er = np.abs(r_q - r_f)
    rel_r = er / np.maximum(np.abs(r_f), 1.0)
    rel_w = np.abs(w_q - w_f) / w_f
    hub = 0.5 * c.huber_delta
    den_f = c.sigma_i2 + c.var_weight * args[6] * (args[2] * args[4] + args[3] * args[5]) ** 2
    out_zone = np.abs(r_f) / np.sqrt(den_f) >= hub
    return ResidualErrorReport(
        n_points=n, r_max_abs=float(er.max()), r_rms_abs=float(np.sqrt(np.mean(er**2))),
        r_max_rel=float(rel_r.max()), r_rms_rel=float(np.sqrt(np.mean(rel_r**2))),
        w_max_rel=float(rel_w.max()), w_rms_rel=float(np.sqrt(np.mean(rel_w**2))),
        good_mismatch=int(np.sum(out["good"].astype(bool) != g_f)), huber_fraction=float(np.mean(out_zone)))


def write_vectors(out_dir, config: ResidualUnitConfig | None = None, inputs: ResidualInputs | None = None,
                  points: dict | None = None, **room) -> dict:
    """Test vectors of the unit in the layout of :func:`stereoslam.hw.vectors.write_vectors`.

    Writes ``in_<field>.hex`` per input port (:data:`FIELDS`, two's complement for the signed ones),
    ``out.hex`` (the packed output words, one per point, in input order) and ``manifest.json``
    (block ``"residual"``, the config, word widths, ``width`` = number of points, ``height`` = 1,
    the batch size and count, and the latency of the RTL).

    Parameters
    ----------
    out_dir : str or Path
    config : ResidualUnitConfig, optional
    inputs : ResidualInputs, optional
        Quantised points; default: :func:`room_points` (``**room``) quantised.
    points : dict, optional
        Float points to quantise instead.

    Returns
    -------
    dict
        The manifest.
    """
    from stereoslam.hw.vectors import MANIFEST, write_memh
    from stereoslam.io.jsonfile import write_json

    out_dir = check_output_dir(out_dir, "out_dir")
    c = config or ResidualUnitConfig()
    if inputs is None:
        pts = points if points is not None else room_points(**room)
        inputs = quantize_inputs(c, *(pts[f] for f in FIELDS))
    out = ResidualWeightUnit(c).process(inputs)
    n = len(inputs)
    with writing(out_dir, folder=True):
        out_dir.mkdir(parents=True, exist_ok=True)
    words = inputs.words(c)
    ins = []
    for f in FIELDS:
        fn = f"in_{f}.hex"
        write_memh(out_dir / fn, words[f], c.in_bits[f], header=f"residual input {f}: {n} points, {c.in_bits[f]} bits")
        ins.append({"name": f, "file": fn, "bits": c.in_bits[f], "words": n, "signed": c.in_signed[f]})
    write_memh(out_dir / "out.hex", out["words"], c.out_bits,
               header="residual expected output: good << (r_bits + w_bits) | w << r_bits | r")
    manifest = {
        "block": "residual",
        "config": asdict(c),
        "width": n,
        "height": 1,
        "inputs": ins,
        "output": {"file": "out.hex", "bits": c.out_bits, "words": n,
                   "encoding": f"good << {c.r_bits + c.w_bits} | w (Q0.{c.weight_frac}) << {c.r_bits} | "
                               f"r (Q9.{c.int_frac}, two's complement)",
                   "fields": {"r": [0, c.r_bits], "w": [c.r_bits, c.w_bits], "good": [c.r_bits + c.w_bits, 1]}},
        "batch": {"points": c.batch, "count": -(-n // c.batch)},
        "latency": {"rows": 0, "cols": 0, "clocks": RTL_LATENCY},
        "order": "one point per clock, in input order; outputs in the same order",
    }
    write_json(out_dir / MANIFEST, manifest)
    return manifest


#: register stages of :class:`stereoslam.hw.rtl.residual.ResidualWeightRTL` after its input registers, and
#: its latency (clocks from the clock a point is taken to the clock its output word is first valid), kept
#: here so that the vectors can state it without importing amaranth
RTL_STAGES = 11
RTL_LATENCY = RTL_STAGES + 1
