"""Disparity images people can look at: colour-mapped PNG with an optional colour bar."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.errors import InputError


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
        RGB image.
    """
    from matplotlib import colormaps

    d = np.asarray(disparity, dtype=np.float32)
    if d.ndim != 2:
        raise InputError(f"disparity must be (H, W); got {d.shape}")
    valid = np.isfinite(d)
    if vmin is None or vmax is None:
        vals = d[valid]
        lo, hi = (np.percentile(vals, [1, 99]) if vals.size else (0.0, 1.0))
        vmin = float(lo) if vmin is None else vmin
        vmax = float(hi) if vmax is None else vmax
    if not vmax > vmin:
        vmax = vmin + 1.0
    t = np.clip((np.where(valid, d, vmin) - vmin) / (vmax - vmin), 0, 1)
    rgb = (colormaps[cmap](t)[..., :3] * 255).round().astype(np.uint8)
    rgb[~valid] = 0
    return rgb


def write_disparity_png(path, disparity, vmin=None, vmax=None, colorbar: bool = False,
                        title: str | None = None) -> Path:
    """Write a colour-mapped disparity PNG; with ``colorbar`` a labelled figure (pixels) instead.

    Parameters
    ----------
    path : str or Path
        Output file (parent folders are created).
    disparity : (H, W) array_like
        Disparity in pixels, NaN or inf where invalid (black).
    vmin, vmax : float, optional
        Colour-map limits in pixels, as :func:`colorize_disparity`.
    colorbar : bool
        Write a matplotlib figure with a labelled colour bar instead of the bare image.
    title : str, optional
        Figure title (with ``colorbar`` only).

    Returns
    -------
    Path
        The written file.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not colorbar:
        from stereoslam.io.images import write_image

        return write_image(p, colorize_disparity(disparity, vmin, vmax))
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    d = np.asarray(disparity, dtype=np.float32)
    valid = d[np.isfinite(d)]
    lo = vmin if vmin is not None else (float(np.percentile(valid, 1)) if valid.size else 0)
    hi = vmax if vmax is not None else (float(np.percentile(valid, 99)) if valid.size else 1)
    h, w = d.shape
    fig, ax = plt.subplots(figsize=(max(4.0, w / 100 + 1.2), max(3.0, h / 100)), dpi=100)
    im = ax.imshow(np.ma.masked_invalid(d), cmap="turbo", vmin=lo, vmax=hi)
    ax.set_axis_off()
    if title:
        ax.set_title(title)
    fig.colorbar(im, ax=ax, label="disparity [px]", fraction=0.046, pad=0.02)
    fig.savefig(p, bbox_inches="tight")
    plt.close(fig)
    return p
