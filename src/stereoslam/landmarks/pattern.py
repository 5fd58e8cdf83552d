"""Self-similar landmark pattern and its bar code (after Scharstein & Briggs 2001).

The paper itself is not available here; this module states the exact definition implemented,
built from the principle the humanoid-perception paper gives (black-and-white stripes whose self-similarity survives
scaling, a bar code for identity).

Landmark frame: origin at the centre of the stripe pattern, x to the right and y down on the
printed card, metres.

**Self-similar stripes.** The pattern occupies ``|x| <= R`` (``R = half_width``),
``|y| <= H/2`` (``H = pattern_height``, the length of every stripe). Its profile is
``f(x) = black  if floor(2 log2(R / |x|)) is even  else white`` for ``R 2**-octaves <= |x| <= R``
(mid grey inside): stripe boundaries at ``|x| = R 2**(-j/2)``, the outermost stripe black. So
``f(2x) = f(x)`` (self-similar under scaling by 2 about the centre line, on either side) and
``f(sqrt(2) x) = 1 - f(x)`` (anti-similar under scaling by sqrt 2). Because the property is a
statement about ratios of distances from the centre line, it survives any image scale, and,
approximately, the perspective of an off-axis view.

**Bar code.** Below the pattern, after a white gap ``gap``, a band of height ``bar_height`` spans
``|x| <= R`` and is split into ``2 + id_bits + crc_bits`` equal cells: a black guard, the ID bits
(most significant first), the CRC-3 bits (polynomial x^3 + x + 1, initial value 0, of the ID bits)
and a black guard. A black cell is a 1. The card adds a white ``margin`` all round, its quiet
zone (as AprilTag's white border): the rendered PNG and the SVG include it, so a card file can be
searched as it is and a printed card keeps white paper between its stripes and a cluttered wall.

References
----------
.. [1] D. Scharstein and A. J. Briggs, "Real-time recognition of self-similar landmarks", Image and
   Vision Computing 19 (2001) 763-772.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_float, check_int
from stereoslam.errors import InputError

CRC_POLY = 0b1011  # x^3 + x + 1


@dataclass(frozen=True)
class LandmarkSpec:
    """Physical layout of a landmark card (metres) and its code.

    Attributes
    ----------
    half_width : float
        R, half the width of the stripe pattern and of the bar code.
    pattern_height : float
        H, the length of every stripe.
    gap, bar_height, margin : float
        White gap between pattern and bar code, bar-code band height, white quiet zone all round
        (part of the card: the detector checks it is light below the bar code).
    octaves : int
        Scale range of the stripes: from R 2**-octaves to R (two stripes per octave).
    id_bits : int
        ID bits (IDs 0 .. 2**id_bits - 1); 3 CRC bits follow.
    """

    half_width: float = 0.18
    pattern_height: float = 0.18
    gap: float = 0.02
    bar_height: float = 0.06
    margin: float = 0.03
    octaves: int = 6
    id_bits: int = 6

    def __post_init__(self):
        for name in ("half_width", "pattern_height", "gap", "bar_height", "margin"):
            check_float(f"landmark {name} (m)", getattr(self, name), 0.0, lo_open=True)
        check_int("octaves", self.octaves, 2, 12)
        check_int("id_bits", self.id_bits, 1, 12)

    @property
    def n_cells(self) -> int:
        return 2 + self.id_bits + 3

    @property
    def max_id(self) -> int:
        return (1 << self.id_bits) - 1

    @property
    def card_size(self) -> tuple[float, float]:
        """(width, height) of the card in metres."""
        return (2 * (self.half_width + self.margin),
                self.pattern_height + self.gap + self.bar_height + 2 * self.margin)

    @property
    def card_origin(self) -> tuple[float, float]:
        """Landmark-frame (x, y) of the card's top-left corner."""
        return (-self.half_width - self.margin, -self.pattern_height / 2 - self.margin)

    @property
    def bar_centre_y(self) -> float:
        return self.pattern_height / 2 + self.gap + self.bar_height / 2


def crc3(value: int, nbits: int) -> int:
    """CRC-3 (x^3 + x + 1, init 0, MSB first) of the ``nbits`` low bits of ``value``.

    Parameters
    ----------
    value : int
        Non-negative integer; bits above ``nbits`` are ignored.
    nbits : int
        Number of low bits fed to the register, most significant first.

    Returns
    -------
    int
        The 3-bit remainder, ``0 .. 7``.
    """
    reg = 0
    for i in range(nbits - 1, -1, -1):
        bit = (value >> i) & 1
        top = ((reg >> 2) & 1) ^ bit
        reg = (reg << 1) & 0b111
        if top:
            reg ^= CRC_POLY & 0b111
    return reg


def encode_bits(landmark_id: int, spec: LandmarkSpec) -> np.ndarray:
    """Cell values (1 = black) of the bar code: guard, ID bits, CRC bits, guard.

    Parameters
    ----------
    landmark_id : int
        Python or numpy integer in ``0 .. spec.max_id``.
    spec : LandmarkSpec
        Gives ``id_bits``.

    Returns
    -------
    (spec.n_cells,) uint8
        ``[1, id bits (MSB first), 3 CRC bits, 1]``.

    Raises
    ------
    InputError
        ``landmark_id`` is not an integer in range.
    """
    if not isinstance(landmark_id, int | np.integer) or not 0 <= int(landmark_id) <= spec.max_id:
        raise InputError(f"landmark id must be an integer in 0..{spec.max_id}; got {landmark_id!r}")
    i = int(landmark_id)
    idb = [(i >> k) & 1 for k in range(spec.id_bits - 1, -1, -1)]
    c = crc3(i, spec.id_bits)
    crcb = [(c >> k) & 1 for k in (2, 1, 0)]
    return np.array([1, *idb, *crcb, 1], np.uint8)


def decode_bits(cells, spec: LandmarkSpec) -> int | None:
    """Inverse of :func:`encode_bits`; None when the guards or the CRC do not check.

    Parameters
    ----------
    cells : sequence of int
        Cell values (1 = black), left to right, ``spec.n_cells`` of them.
    spec : LandmarkSpec

    Returns
    -------
    int or None
        The landmark id; None for a wrong cell count, a white guard or a CRC mismatch.
    """
    cells = [int(v) for v in cells]
    if len(cells) != spec.n_cells or cells[0] != 1 or cells[-1] != 1:
        return None
    idv = 0
    for b in cells[1:1 + spec.id_bits]:
        idv = (idv << 1) | b
    crc = (cells[-4] << 2) | (cells[-3] << 1) | cells[-2]
    return idv if crc3(idv, spec.id_bits) == crc else None


def stripe_profile(x, spec: LandmarkSpec) -> np.ndarray:
    """Reflectance (1 = white, 0 = black, 0.5 = unresolved centre) of the pattern at landmark x (m).

    Parameters
    ----------
    x : array_like
        Landmark-frame x (metres, from the centre line, either side); only ``|x|`` matters.
    spec : LandmarkSpec
        Gives ``R = half_width`` and ``octaves``.

    Returns
    -------
    float64 array, the shape of ``x``
        ``f(x)`` of the module docstring for ``R 2**-octaves <= |x| <= R``; 0.5 inside
        ``R 2**-octaves``; 1.0 (paper) beyond ``R``.
    """
    ax = np.abs(np.asarray(x, np.float64))
    r = spec.half_width
    with np.errstate(divide="ignore"):
        j = np.floor(2.0 * np.log2(r / np.maximum(ax, 1e-300)))
    out = np.where(j.astype(np.int64) % 2 == 0, 0.0, 1.0)
    out = np.where(ax < r * 2.0 ** -spec.octaves, 0.5, out)
    return np.where(ax > r, 1.0, out)


def reflectance(x, y, landmark_id: int, spec: LandmarkSpec) -> np.ndarray:
    """Reflectance of the whole card at landmark-frame points (x, y) in metres (1 = white paper).

    Parameters
    ----------
    x, y : array_like
        Landmark-frame coordinates (metres; x right, y down, origin at the pattern centre),
        broadcast together.
    landmark_id : int
        Id drawn in the bar code (``0 .. spec.max_id``).
    spec : LandmarkSpec

    Returns
    -------
    float64 array, the broadcast shape
        :func:`stripe_profile` inside the pattern, 0/1 bar-code cells in the code band, 1.0
        elsewhere (gap, margin and beyond the card).

    Raises
    ------
    InputError
        ``landmark_id`` is out of range.
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    out = np.ones(np.broadcast(x, y).shape)
    in_pat = (np.abs(x) <= spec.half_width) & (np.abs(y) <= spec.pattern_height / 2)
    out = np.where(in_pat, stripe_profile(x, spec), out)
    y0 = spec.pattern_height / 2 + spec.gap
    in_bar = (np.abs(x) <= spec.half_width) & (y >= y0) & (y <= y0 + spec.bar_height)
    cells = encode_bits(landmark_id, spec)
    k = np.clip(((x + spec.half_width) / (2 * spec.half_width) * spec.n_cells).astype(np.int64), 0, spec.n_cells - 1)
    out = np.where(in_bar, np.where(cells[k] == 1, 0.0, 1.0), out)
    return out


def render_landmark(landmark_id: int, spec: LandmarkSpec | None = None, *, px_per_m: float = 2000.0,
                    supersample: int = 4, black: int = 20, white: int = 235) -> np.ndarray:
    """Raster image of a landmark card.

    Parameters
    ----------
    landmark_id : int
        0 .. 2**id_bits - 1.
    spec : LandmarkSpec
    px_per_m : float
        Output resolution (2000 px/m is 0.5 mm per pixel, ~50 dpi... ~127 dpi on paper).
    supersample : int
        Anti-aliasing samples per pixel per axis.
    black, white : int
        Grey levels of ink and paper.

    Returns
    -------
    (H, W) uint8
        The card, top-left corner at ``spec.card_origin``.
    """
    spec = spec or LandmarkSpec()
    if not 100.0 <= px_per_m <= 20000.0:
        raise InputError(f"px_per_m must be in 100..20000; got {px_per_m}")
    if not 1 <= supersample <= 8:
        raise InputError(f"supersample must be in 1..8; got {supersample}")
    if not 0 <= black < white <= 255:
        raise InputError(f"expected 0 <= black < white <= 255; got {black}, {white}")
    encode_bits(landmark_id, spec)
    cw, ch = spec.card_size
    w, h = int(round(cw * px_per_m)), int(round(ch * px_per_m))
    x0, y0 = spec.card_origin
    ss = supersample
    xs = x0 + (np.arange(w * ss) + 0.5) / (ss * px_per_m)
    ys = y0 + (np.arange(h * ss) + 0.5) / (ss * px_per_m)
    refl = np.empty((h, w))
    for r0 in range(0, h, 64):  # in bands to bound memory
        r1 = min(h, r0 + 64)
        X, Y = np.meshgrid(xs, ys[r0 * ss:r1 * ss])
        refl[r0:r1] = reflectance(X, Y, landmark_id, spec).reshape(r1 - r0, ss, w, ss).mean(axis=(1, 3))
    return np.clip(np.rint(black + (white - black) * refl), 0, 255).astype(np.uint8)


def landmark_svg(landmark_id: int, spec: LandmarkSpec | None = None) -> str:
    """Vector (SVG, millimetre units) drawing of a landmark card, exact for printing.

    Parameters
    ----------
    landmark_id : int
        ``0 .. spec.max_id``.
    spec : LandmarkSpec, optional
        Card layout; the defaults when None.

    Returns
    -------
    str
        A standalone SVG document of ``spec.card_size`` (width and height in mm): white card,
        black stripes, the grey unresolved centre and the bar-code cells.

    Raises
    ------
    InputError
        ``landmark_id`` is out of range.
    """
    spec = spec or LandmarkSpec()
    cells = encode_bits(landmark_id, spec)
    mm = 1000.0
    cw, ch = spec.card_size
    x0, y0 = spec.card_origin
    R, H = spec.half_width, spec.pattern_height

    def rect(xa, ya, xb, yb, fill):
        return (f'<rect x="{(xa - x0) * mm:.4f}" y="{(ya - y0) * mm:.4f}" width="{(xb - xa) * mm:.4f}" '
                f'height="{(yb - ya) * mm:.4f}" fill="{fill}"/>')

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{cw * mm:.3f}mm" height="{ch * mm:.3f}mm" '
             f'viewBox="0 0 {cw * mm:.4f} {ch * mm:.4f}">',
             f"<!-- stereoslam self-similar landmark id {landmark_id} -->",
             rect(x0, y0, x0 + cw, y0 + ch, "white")]
    n_stripes = 2 * spec.octaves
    for j in range(0, n_stripes, 2):  # black stripes [R 2^-(j+1)/2, R 2^-j/2] on both sides
        a, b = R * 2.0 ** (-(j + 1) / 2), R * 2.0 ** (-j / 2)
        parts.append(rect(a, -H / 2, b, H / 2, "black"))
        parts.append(rect(-b, -H / 2, -a, H / 2, "black"))
    rin = R * 2.0 ** -spec.octaves
    parts.append(rect(-rin, -H / 2, rin, H / 2, "#808080"))
    yb = H / 2 + spec.gap
    cwid = 2 * R / spec.n_cells
    for k, v in enumerate(cells):
        if v:
            parts.append(rect(-R + k * cwid, yb, -R + (k + 1) * cwid, yb + spec.bar_height, "black"))
    parts.append("</svg>")
    return "\n".join(parts) + "\n"
