"""Surface textures for the simulated room: natural images shipped with scikit-image and
seeded procedural patterns, as square float32 albedo maps in ``[0, 1]`` with mipmaps.

Natural textures (``skimage.data``, no download): ``brick``, ``gravel``, ``grass``, ``camera``,
``astronaut``, ``coffee``, ``chelsea``, ``coins``, ``rocket``, ``text``, ``hubble``, ``moon``,
``page``, ``ihc``, ``clock``, ``cell``. Colour images are converted to grey with ITU-R 601 weights;
``brick`` is turned by 90 degrees so that its courses run horizontally, as on a wall.

Procedural textures (seeded, exact definitions):

* ``fbm``: fractal value noise, 6 octaves of smoothstep-interpolated uniform lattice noise with
  periods ``S/8, S/16, ...`` and amplitude halving per octave (periodic, so it tiles seamlessly).
* ``plaster``: the same with periods ``S/4, S/8, ...`` at a quarter of the contrast (a nearly
  uniform ceiling).
* ``wood``: rings ``0.5 + 0.5 sin(2 pi (r / (S / 21) + 2 fbm))`` of an elliptic radius ``r``
  about a centre above the image.
* ``tiles``: 8 x 8 square tiles of random grey with dark grout lines ``max(2, S/128)`` px wide,
  plus fine ``fbm``.
* ``mondrian``: 60 random axis-aligned rectangles of random grey drawn over each other: strong
  L-, T- and X-junctions (corners) everywhere.
* ``checker``: a 8 x 8 black-and-white checkerboard.
* ``carpet``: high-frequency ``fbm`` (periods ``S/32 ...``).

Every texture is normalised to mean 0.5 and standard deviation ``contrast`` (default 0.18) and
clipped to ``[0.02, 0.98]``, so no surface saturates under the default exposure.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from stereoslam.errors import InputError

NATURAL = {
    "brick": "brick",
    "gravel": "gravel",
    "grass": "grass",
    "camera": "camera",
    "astronaut": "astronaut",
    "coffee": "coffee",
    "chelsea": "chelsea",
    "coins": "coins",
    "rocket": "rocket",
    "text": "text",
    "hubble": "hubble_deep_field",
    "moon": "moon",
    "page": "page",
    "ihc": "immunohistochemistry",
    "clock": "clock",
    "cell": "cell",
}
PROCEDURAL = ("fbm", "plaster", "wood", "tiles", "mondrian", "checker", "carpet")
TEXTURE_NAMES = tuple(NATURAL) + PROCEDURAL


@lru_cache(maxsize=64)
def _natural_u8(name: str) -> np.ndarray:
    import skimage.data

    img = getattr(skimage.data, NATURAL[name])()
    img = np.asarray(img)
    if img.ndim == 3:
        rgb = img[..., :3].astype(np.float64)
        img = rgb @ np.array([0.299, 0.587, 0.114])
    return np.asarray(img, dtype=np.float32)


def _value_noise(size: int, period: int, rng: np.random.Generator) -> np.ndarray:
    """Periodic bilinear value noise of lattice spacing ``period`` px on a ``size`` square."""
    n = max(1, size // period)
    lat = rng.random((n, n))
    coords = np.arange(size) / period
    i0 = np.floor(coords).astype(np.int64)
    fr = coords - i0
    i0 %= n
    i1 = (i0 + 1) % n
    w = fr * fr * (3 - 2 * fr)  # smoothstep
    a = lat[np.ix_(i0, i0)]
    b = lat[np.ix_(i0, i1)]
    c = lat[np.ix_(i1, i0)]
    d = lat[np.ix_(i1, i1)]
    wy, wx = w[:, None], w[None, :]
    return (a * (1 - wx) + b * wx) * (1 - wy) + (c * (1 - wx) + d * wx) * wy


def _fbm(size, rng, first_div=4, octaves=6):
    out = np.zeros((size, size))
    amp, total = 1.0, 0.0
    for o in range(octaves):
        period = max(1, size // (first_div * 2**o))
        out += amp * _value_noise(size, period, rng)
        total += amp
        amp *= 0.5
    return out / total


def _procedural(name: str, size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng([seed, PROCEDURAL.index(name), size])
    if name == "fbm":
        return _fbm(size, rng, first_div=8, octaves=6)
    if name == "plaster":
        return _fbm(size, rng)
    if name == "carpet":
        return _fbm(size, rng, first_div=32, octaves=4)
    if name == "wood":
        yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
        cy, cx = -0.3 * size, 0.5 * size
        r = np.hypot(yy - cy, (xx - cx) * 0.25)
        return 0.5 + 0.5 * np.sin(2 * np.pi * (r / (size / 21.0) + 2.0 * _fbm(size, rng)))
    if name == "tiles":
        n = 8
        cell = size // n
        grey = rng.uniform(0.3, 0.8, (n, n))
        img = np.kron(grey, np.ones((cell, cell)))[:size, :size]
        g = max(2, size // 128)
        yy, xx = np.mgrid[0:size, 0:size]
        grout = ((yy % cell) < g) | ((xx % cell) < g)
        img = np.where(grout, 0.1, img) + 0.15 * (_fbm(size, rng, 16, 3) - 0.5)
        return img
    if name == "mondrian":
        img = np.full((size, size), 0.5)
        for _ in range(60):
            w, h = rng.integers(size // 16, size // 3, 2)
            x0, y0 = rng.integers(0, size - w), rng.integers(0, size - h)
            img[y0 : y0 + h, x0 : x0 + w] = rng.uniform(0.0, 1.0)
        return img
    if name == "checker":
        n = 8
        cell = size // n
        yy, xx = np.mgrid[0:size, 0:size]
        return (((yy // cell) + (xx // cell)) % 2).astype(np.float64)
    raise AssertionError(name)  # pragma: no cover


def make_texture(name: str, size: int = 512, seed: int = 0, contrast: float = 0.18) -> np.ndarray:
    """One texture as a ``(size, size)`` float32 albedo map in ``[0.02, 0.98]``.

    Parameters
    ----------
    name : str
        One of :data:`TEXTURE_NAMES` (see the module docstring).
    size : int
        Side in texels; a power of two >= 16 (the mipmap halves it per level).
    seed : int
        Seed of the procedural textures (natural ones ignore it).
    contrast : float
        Standard deviation after normalisation (mean 0.5).

    Returns
    -------
    (size, size) float32
        Albedo in ``[0.02, 0.98]`` (0 = black, 1 = white).

    Raises
    ------
    InputError
        Unknown ``name``, ``size`` not a power of two >= 16, or ``contrast`` outside ``(0, 0.5]``.
    """
    if name not in TEXTURE_NAMES:
        raise InputError(f"unknown texture {name!r}; expected one of {', '.join(TEXTURE_NAMES)}")
    if int(size) != size or size < 16 or (int(size) & (int(size) - 1)):
        raise InputError(f"texture size must be a power of two >= 16; got {size}")
    if not np.isfinite(contrast) or not 0 < contrast <= 0.5:
        raise InputError(f"texture contrast must be in (0, 0.5]; got {contrast}")
    size = int(size)
    if name in NATURAL:
        import cv2

        src = _natural_u8(name)
        interp = cv2.INTER_AREA if min(src.shape) >= size else cv2.INTER_CUBIC
        img = cv2.resize(src, (size, size), interpolation=interp).astype(np.float64)
        if name == "brick":  # the photo is of pavement with vertical courses: lay them horizontally
            img = np.ascontiguousarray(np.rot90(img))
    else:
        img = _procedural(name, size, seed)
    std = float(img.std())
    c = contrast * (0.25 if name == "plaster" else 1.0)
    img = 0.5 + (img - img.mean()) * (c / std if std > 0 else 0.0)
    return np.clip(img, 0.02, 0.98).astype(np.float32)


def build_mipmaps(textures: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, int]:
    """Pack square power-of-two textures and their 2x2-box mipmaps into one buffer.

    Parameters
    ----------
    textures : list of (S, S) float32
        All the same size ``S``.

    Returns
    -------
    buffer : (M,) float32
        Every level of every texture, row-major, one after the other.
    offsets : (n_tex, n_levels) int64
        Start of level ``l`` of texture ``k`` in ``buffer``; level ``l`` is ``(S >> l)`` square.
    n_levels : int
        Levels down to 4 x 4 texels.
    """
    if not textures:
        raise InputError("need at least one texture")
    S = textures[0].shape[0]
    for t in textures:
        if t.shape != (S, S):
            raise InputError(f"all textures must be ({S}, {S}); got {t.shape}")
    n_levels = int(np.log2(S)) - 1  # down to 4x4
    chunks, offsets, pos = [], np.zeros((len(textures), n_levels), np.int64), 0
    for k, t in enumerate(textures):
        lev = np.asarray(t, dtype=np.float32)
        for level in range(n_levels):
            offsets[k, level] = pos
            chunks.append(lev.ravel())
            pos += lev.size
            lev = 0.25 * (lev[0::2, 0::2] + lev[1::2, 0::2] + lev[0::2, 1::2] + lev[1::2, 1::2])
    return np.concatenate(chunks).astype(np.float32), offsets, n_levels
