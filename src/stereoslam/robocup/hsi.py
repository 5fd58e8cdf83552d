"""RGB to HSI after ChipVision2 (section 3.2): exact formulas and the integer hue table.

Exact HSI (eq. 1-3), RGB normalised to [0, 1]::

    I = (R + G + B) / 3
    S = I - 3 / (R + G + B) * min(R, G, B)          (as printed; S is not needed for RoboCup)
    H = arccos( (0.5 (R - G) + (R - B)) / sqrt((R - G)^2 + (R - B)(G - B)) ),  H = 360 - H if B > G

Note: the OCR of eq. 3 reads ``0.5 (R - G) + (R - B)`` in the numerator; the textbook HSI hue
(and the only reading that gives 240 degrees for pure blue) is ``0.5 ((R - G) + (R - B))``.
:func:`rgb_to_hsi_exact` implements the textbook form and :func:`hue_table_error` compares with it.

Integer hue, full circle 0..251 (42 units per 60-degree sector), with MAX, MID, MIN the sorted
channels and ties resolved in the order R, G, B for the maximum:

``"hexcone"`` (default, consistent): H' = 42 (MID - MIN) // (MAX - MIN); R max: G > B -> H' else
252 - H'; G max: R > B -> 84 - H' else 84 + H'; B max: R > G -> 168 + H' else 168 - H'; grey
(MAX = MIN) -> 0; 252 -> 0. This is ``colorsys.rgb_to_hsv`` hue * 252 with the fraction floored
in the rising sectors and ceiled in the falling ones (at most one unit from the exact hexcone hue).

``"kender-paper"`` (as printed in the ChipVision2 paper): H' = 42 (MID - MIN) // MAX; R max: G > B -> H' else
252 - H'; G max: R > B -> 84 + H' else 84 - H'; B max: R > G -> 168 + H' else 168 - H'. The
printed table divides by MAX instead of MAX - MIN (so a sector is never fully traversed unless
MIN = 0) and adds H' in the G = MAX, R > B half-sector, where the hue falls from 84 towards 42
(yellow): that half-sector is mirrored onto the green-cyan side.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
.. [2] J. R. Kender, "Saturation, hue and normalized color: calculation, digitization effects, and use",
   Technical report, Carnegie-Mellon University, 1976.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError
from stereoslam.robocup import _kernels as K
from stereoslam.robocup.colour_table import HUE_VARIANTS

HUE_UNIT_DEG = 360.0 / 252.0


def check_rgb(image, name: str = "image") -> np.ndarray:
    """Validate an RGB image.

    Parameters
    ----------
    image : array_like
        Expected ``(H, W, 3)`` uint8 RGB.
    name : str
        Name used in error messages.

    Returns
    -------
    (H, W, 3) uint8
        C-contiguous.

    Raises
    ------
    InputError
        Another dtype or shape (a grey image is named as such), or an empty image.
    """
    arr = np.asarray(image)
    if arr.dtype != np.uint8:
        raise InputError(f"{name} must be uint8 RGB (H, W, 3); got dtype {arr.dtype}")
    if arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 1):
        raise InputError(
            f"{name} is a grey image {arr.shape}; colour segmentation needs an RGB (H, W, 3) image"
        )
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise InputError(f"{name} must have shape (H, W, 3); got {arr.shape}")
    if arr.size == 0:
        raise InputError(f"{name} is empty; expected an (H, W, 3) uint8 RGB image")
    return np.ascontiguousarray(arr)


def variant_code(variant: str) -> int:
    """Kernel code of a hue variant.

    Parameters
    ----------
    variant : {"hexcone", "kender-paper"}

    Returns
    -------
    int
        The ``HUE_*`` constant of :mod:`stereoslam.robocup._kernels`.
    """
    if variant == "hexcone":
        return K.HUE_HEXCONE
    if variant == "kender-paper":
        return K.HUE_KENDER_PAPER
    raise InputError(f"unknown hue variant {variant!r}; expected one of {', '.join(HUE_VARIANTS)}")


def kender_hue(rgb, variant: str = "hexcone") -> tuple[np.ndarray, np.ndarray]:
    """Integer hue and intensity of an RGB image.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        RGB image.
    variant : {"hexcone", "kender-paper"}
        Hue table (module docstring).

    Returns
    -------
    hue : (H, W) uint8
        Hue on the 0..251 circle (42 units per 60 degrees).
    intensity : (H, W) uint8
        (R + G + B) // 3.

    Examples
    --------
    >>> import numpy as np
    >>> h, i = kender_hue(np.array([[[255, 128, 0]]], np.uint8))
    >>> int(h[0, 0]), int(i[0, 0])
    (21, 127)
    """
    code = variant_code(variant)
    return K.hue_intensity(check_rgb(rgb, "rgb"), code)


def kender_hue_numpy(r, g, b, variant: str = "hexcone") -> np.ndarray:
    """Vectorised integer hue of channel arrays; same rules as the kernel.

    Parameters
    ----------
    r, g, b : array_like of int
        Channels 0..255, any (common) shape.
    variant : {"hexcone", "kender-paper"}

    Returns
    -------
    ndarray of int32
        Hue 0..251, the shape of the channels.
    """
    code = variant_code(variant)
    r = np.asarray(r, np.int32)
    g = np.asarray(g, np.int32)
    b = np.asarray(b, np.int32)
    mx = np.maximum(r, np.maximum(g, b))
    mn = np.minimum(r, np.minimum(g, b))
    mid = r + g + b - mx - mn
    den = (mx - mn) if code == K.HUE_HEXCONE else mx
    hp = np.where(den > 0, (42 * (mid - mn)) // np.maximum(den, 1), 0)
    rmax = r == mx
    gmax = ~rmax & (g == mx)
    bmax = ~rmax & ~gmax
    h = np.where(g > b, hp, 252 - hp)
    if code == K.HUE_HEXCONE:
        hg = np.where(r > b, 84 - hp, 84 + hp)
    else:
        hg = np.where(r > b, 84 + hp, 84 - hp)
    hb = np.where(r > g, 168 + hp, 168 - hp)
    h = np.where(gmax, hg, np.where(bmax, hb, h))
    h = np.where(den > 0, h, 0)
    return np.where(h >= 252, h - 252, h).astype(np.uint8)


def rgb_to_hsi_exact(rgb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact HSI of eq. 1-3 (float64).

    Parameters
    ----------
    rgb : (..., 3) uint8 or float
        uint8 is divided by 255; floats are taken as already in [0, 1].

    Returns
    -------
    hue_deg : (...) float64
        Hue in degrees [0, 360); NaN where R = G = B (undefined).
    saturation : (...) float64
        ``1 - 3 min / (R + G + B)`` (the standard HSI saturation; eq. 2 as printed subtracts from
        I, which is not in [0, 1]); 0 for black.
    intensity : (...) float64
        (R + G + B) / 3 in [0, 1].
    """
    a = np.asarray(rgb)
    if a.shape[-1:] != (3,):
        raise InputError(f"rgb must have a last axis of 3 channels; got shape {a.shape}")
    x = a.astype(np.float64) / 255.0 if a.dtype == np.uint8 else a.astype(np.float64)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    s3 = r + g + b
    inten = s3 / 3.0
    with np.errstate(invalid="ignore", divide="ignore"):
        sat = np.where(s3 > 0, 1.0 - 3.0 * np.minimum(r, np.minimum(g, b)) / s3, 0.0)
        num = 0.5 * ((r - g) + (r - b))
        den = np.sqrt((r - g) ** 2 + (r - b) * (g - b))
        cosv = np.clip(num / den, -1.0, 1.0)
        hue = np.degrees(np.arccos(cosv))
    hue = np.where(b > g, 360.0 - hue, hue)
    hue = np.where(den > 0, hue, np.nan)
    return hue % 360.0, sat, inten


def hexcone_hue_deg(r, g, b) -> np.ndarray:
    """Exact (float) hexcone hue of channel arrays.

    Parameters
    ----------
    r, g, b : array_like
        Channels, any (common) shape.

    Returns
    -------
    ndarray of float64
        Hue in degrees, [0, 360); NaN for grey (``max == min``).
    """
    r = np.asarray(r, np.float64)
    g = np.asarray(g, np.float64)
    b = np.asarray(b, np.float64)
    mx = np.maximum(r, np.maximum(g, b))
    mn = np.minimum(r, np.minimum(g, b))
    c = mx - mn
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(r == mx, ((g - b) / c) % 6.0, np.where(g == mx, (b - r) / c + 2.0, (r - g) / c + 4.0))
    return np.where(c > 0, h * 60.0, np.nan)


def _circ_diff_deg(a, b):
    d = np.abs(a - b) % 360.0
    return np.minimum(d, 360.0 - d)


def hue_table_error(variant: str = "hexcone", reference: str = "hexcone", chunk_bits: int = 20,
                    stride: int = 1) -> dict:
    """Compare the integer hue table with an exact hue over all 2^24 RGB values.

    Parameters
    ----------
    variant : {"hexcone", "kender-paper"}
        Integer table.
    reference : {"hexcone", "hsi"}
        Exact hue: the float hexcone hue, or the arccos HSI hue of eq. 3.
    chunk_bits : int
        Processes 2**chunk_bits colours at a time.
    stride : int
        Compare every ``stride``-th colour code only (1 = all 2^24).

    Returns
    -------
    dict
        ``max_deg``, ``mean_deg``, ``rms_deg`` (circular error in degrees over the non-grey
        colours), ``max_units`` (same in hue units of 360/252 degrees), ``frac_within_half_unit``
        (fraction of colours whose error is below half a unit), ``n`` (colours compared).
    """
    variant_code(variant)
    if reference not in ("hexcone", "hsi"):
        raise InputError(f"reference must be 'hexcone' or 'hsi'; got {reference!r}")
    if not 8 <= chunk_bits <= 24:
        raise InputError(f"chunk_bits must be in 8..24; got {chunk_bits}")
    if not 1 <= stride <= 1 << 20:
        raise InputError(f"stride must be in 1..2**20; got {stride}")
    n_total = 1 << 24
    step = 1 << chunk_bits
    mx_err = 0.0
    s1 = 0.0
    s2 = 0.0
    n = 0
    n_close = 0
    for start in range(0, n_total, step):
        code = np.arange(start + (-start) % stride, start + step, stride, dtype=np.int32)
        r = (code >> 16) & 255
        g = (code >> 8) & 255
        b = code & 255
        tab = kender_hue_numpy(r, g, b, variant).astype(np.float64) * HUE_UNIT_DEG
        if reference == "hexcone":
            ref = hexcone_hue_deg(r, g, b)
        else:
            ref, _, _ = rgb_to_hsi_exact(np.stack([r, g, b], axis=-1).astype(np.float64) / 255.0)
        ok = np.isfinite(ref)
        e = _circ_diff_deg(tab[ok], ref[ok])
        mx_err = max(mx_err, float(e.max(initial=0.0)))
        s1 += float(e.sum())
        s2 += float((e * e).sum())
        n += int(ok.sum())
        n_close += int((e < 0.5 * HUE_UNIT_DEG).sum())
    return {
        "variant": variant,
        "reference": reference,
        "max_deg": mx_err,
        "mean_deg": s1 / n,
        "rms_deg": float(np.sqrt(s2 / n)),
        "max_units": mx_err / HUE_UNIT_DEG,
        "frac_within_half_unit": n_close / n,
        "n": n,
    }
