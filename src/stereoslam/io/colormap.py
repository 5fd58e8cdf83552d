"""Disparity images people can look at: colour-mapped PNGs with a colour bar, units and a mark for
invalid pixels.

:func:`colorize_disparity` maps a disparity map to an RGB image of the same size (for overlays and
side-by-side figures); :func:`add_colorbar` puts a labelled bar below such an image, leaving its
pixels untouched; :func:`write_disparity_png` writes both, the bar on by default.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import InputError

_WHITE = 255
_INK = (40, 40, 40)


def _limits(d: np.ndarray, vmin, vmax) -> tuple[float, float]:
    """The colour limits of :func:`colorize_disparity` (percentiles where not given)."""
    if vmin is None or vmax is None:
        vals = d[np.isfinite(d)]
        lo, hi = (np.percentile(vals, [1, 99]) if vals.size else (0.0, 1.0))
        vmin = float(lo) if vmin is None else vmin
        vmax = float(hi) if vmax is None else vmax
    vmin, vmax = float(vmin), float(vmax)
    return vmin, (vmax if vmax > vmin else vmin + 1.0)


def colorize_disparity(disparity, vmin=None, vmax=None, cmap: str = "turbo") -> np.ndarray:
    """Map ``(H, W)`` disparity to ``(H, W, 3)`` uint8 RGB; NaN/inf pixels become black.

    Parameters
    ----------
    disparity : (H, W) array_like
        Disparity in pixels, NaN or inf where invalid.
    vmin, vmax : float, optional
        Colour-map limits in pixels (not a searched range); default the 1st / 99th percentiles
        of the valid values. ``vmax <= vmin`` is taken as ``vmin + 1``.
    cmap : str
        Matplotlib colour map name.

    Returns
    -------
    (H, W, 3) uint8
        RGB image of the same size (no colour bar: see :func:`add_colorbar`).
    """
    from matplotlib import colormaps

    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise InputError(f"disparity must be (H, W); got {d.shape}")
    valid = np.isfinite(d)
    vmin, vmax = _limits(d, vmin, vmax)
    t = np.clip((np.where(valid, d, vmin) - vmin) / (vmax - vmin), 0, 1)
    rgb = (colormaps[cmap](t)[..., :3] * 255).round().astype(np.uint8)
    rgb[~valid] = 0
    return rgb


def _ticks(vmin: float, vmax: float) -> np.ndarray:
    """Round tick values (steps 1, 2, 2.5 or 5 times a power of ten; matplotlib's locator) inside
    ``[vmin, vmax]``."""
    from matplotlib.ticker import MaxNLocator

    t = MaxNLocator(nbins=8, steps=[1, 2, 2.5, 5, 10]).tick_values(vmin, vmax)
    return t[(t >= vmin - 1e-9 * abs(vmax - vmin)) & (t <= vmax + 1e-9 * abs(vmax - vmin))]


def add_colorbar(rgb, vmin: float, vmax: float, cmap: str = "turbo", label: str = "disparity [px]") -> np.ndarray:
    """The colour-mapped image with a horizontal colour bar below it.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        A :func:`colorize_disparity` image with the same ``vmin``, ``vmax`` and ``cmap``.
    vmin, vmax : float
        Colour-map limits (pixels): the bar's left end has the colour of ``vmin``, its right end
        that of ``vmax``; round values between them are written under it as ticks.
    cmap : str
        Matplotlib colour map name.
    label : str
        Quantity and unit written under the ticks.

    Returns
    -------
    (H + bar, max(W, 240 k), 3) uint8
        ``rgb`` unchanged in the top-left corner, white around it; below, the bar with its ticks,
        ``label``, and a black swatch marked "invalid" (no disparity). ``k`` = ``round(W / 640)``,
        at least 1, scales the bar and its lettering with the image.
    """
    import cv2

    img = np.asarray(rgb)
    if img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        raise InputError(f"rgb must be a (H, W, 3) uint8 image; got {img.shape} {img.dtype}")
    vmin, vmax = float(vmin), float(vmax)
    if not (np.isfinite(vmin) and np.isfinite(vmax) and vmax > vmin):
        raise InputError(f"colour bar limits must be finite with vmax > vmin; got {vmin}, {vmax}")
    h, w = img.shape[:2]
    k = max(1, round(w / 640))
    font, fs, th = cv2.FONT_HERSHEY_SIMPLEX, 0.4 * k, k
    pad, bar_h, text_h = 8 * k, 12 * k, cv2.getTextSize("0", font, fs, th)[0][1]
    (inv_w, _), _ = cv2.getTextSize("invalid", font, fs, th)
    width = max(w, 240 * k)
    x0, x1 = pad, width - pad - bar_h - 2 * k - inv_w - 2 * pad  # bar columns [x0, x1)
    top = h + pad
    out = np.full((top + bar_h + 2 * (text_h + pad) + pad, width, 3), _WHITE, np.uint8)
    out[:h, :w] = img
    # the bar through the same mapping as the image, so its colours are the image's
    ramp = np.linspace(vmin, vmax, x1 - x0, dtype=np.float64)
    out[top:top + bar_h, x0:x1] = colorize_disparity(np.tile(ramp, (bar_h, 1)), vmin, vmax, cmap)
    sx = x1 + 2 * pad
    out[top:top + bar_h, sx:sx + bar_h] = 0  # invalid pixels are black in the image
    base = top + (bar_h + text_h) // 2
    cv2.putText(out, "invalid", (sx + bar_h + 2 * k, base), font, fs, _INK, th, cv2.LINE_AA)
    y_tick = top + bar_h + pad + text_h
    for v in _ticks(vmin, vmax):
        x = x0 + int(round((v - vmin) / (vmax - vmin) * (x1 - x0 - 1)))
        out[top + bar_h:top + bar_h + 3 * k, x:x + k] = _INK
        s = f"{v:g}"
        tw = cv2.getTextSize(s, font, fs, th)[0][0]
        cv2.putText(out, s, (min(max(x - tw // 2, 0), width - tw), y_tick), font, fs, _INK, th, cv2.LINE_AA)
    lw = cv2.getTextSize(label, font, fs, th)[0][0]
    cv2.putText(out, label, ((x0 + x1 - lw) // 2, y_tick + pad + text_h), font, fs, _INK, th, cv2.LINE_AA)
    return out


def disparity_picture(disparity, vmin=None, vmax=None, cmap: str = "turbo", colorbar: bool = True) -> np.ndarray:
    """A disparity map as a picture to look at: colour-mapped, with its colour bar below.

    Parameters
    ----------
    disparity : (H, W) array_like
        Disparity in pixels, NaN or inf where invalid (black).
    vmin, vmax : float, optional
        Colour-map limits in pixels, as :func:`colorize_disparity` (percentiles where omitted,
        the same for the map and its bar).
    cmap : str
        Matplotlib colour map name.
    colorbar : bool
        Add the bar of :func:`add_colorbar` ("disparity [px]", ticks, the invalid mark); False
        gives the bare map of :func:`colorize_disparity`.

    Returns
    -------
    (H', W', 3) uint8
        RGB; the map's ``(H, W)`` pixels in the top-left corner.
    """
    d = np.asarray(disparity, dtype=np.float32)
    lo, hi = _limits(d, vmin, vmax) if d.ndim == 2 else (0.0, 1.0)
    rgb = colorize_disparity(d, lo, hi, cmap)
    return add_colorbar(rgb, lo, hi, cmap) if colorbar else rgb


def write_disparity_png(path, disparity, vmin=None, vmax=None, colorbar: bool = True,
                        cmap: str = "turbo") -> Path:
    """Write :func:`disparity_picture` as a PNG: by default with its colour bar in pixels.

    Parameters
    ----------
    path : str or Path
        Output file (parent folders are created).
    disparity : (H, W) array_like
        Disparity in pixels, NaN or inf where invalid (black).
    vmin, vmax : float, optional
        Colour-map limits in pixels, as :func:`colorize_disparity`.
    colorbar : bool
        Add the colour bar; False writes the bare ``(H, W)`` map.
    cmap : str
        Matplotlib colour map name.

    Returns
    -------
    Path
        The written file.
    """
    from stereoslam.io.images import write_image

    return write_image(path, disparity_picture(disparity, vmin, vmax, cmap, colorbar))
