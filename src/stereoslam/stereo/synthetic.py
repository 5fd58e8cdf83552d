"""Synthetic rectified stereo pairs with exact disparity ground truth (tests and benchmarks).

Scenes are textured planes: a smooth random texture (white noise blurred by a Gaussian) is
painted on the plane and the left image samples it at ``x - d(x, y)`` with linear
interpolation, so that ``x_right = x_left - d`` holds exactly for the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError

__all__ = ["SyntheticPair", "textured_plane_pair", "occluder_pair", "smooth_texture"]


@dataclass(frozen=True)
class SyntheticPair:
    """``left``, ``right`` (H, W) uint8, ``disparity`` (H, W) float32 left-referenced ground
    truth, ``occluded`` (H, W) bool (left pixels with no match in the right image)."""

    left: np.ndarray
    right: np.ndarray
    disparity: np.ndarray
    occluded: np.ndarray


def smooth_texture(shape, seed: int = 0, sigma: float = 1.2, contrast: float = 90.0) -> np.ndarray:
    """Gaussian-blurred white noise, float64, mean 128, std about ``contrast`` / 2."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    t = gaussian_filter(rng.standard_normal(shape), sigma, mode="wrap")
    t = t / (t.std() + 1e-12)
    return 128.0 + 0.5 * contrast * t


def _sample(tex: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Row-wise linear interpolation of ``tex`` (H, Wt) at float columns ``xs`` (H, W)."""
    H, Wt = tex.shape
    x0 = np.floor(xs).astype(np.int64)
    a = xs - x0
    x0 = np.clip(x0, 0, Wt - 1)
    x1 = np.clip(x0 + 1, 0, Wt - 1)
    rows = np.arange(H)[:, None]
    return (1 - a) * tex[rows, x0] + a * tex[rows, x1]


def _u8(img):
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def textured_plane_pair(shape=(60, 96), d0: float = 12.0, gx: float = 0.0, gy: float = 0.0,
                        seed: int = 0, noise: float = 0.0) -> SyntheticPair:
    """A single textured plane ``d(x, y) = d0 + gx * x + gy * y`` (fronto-parallel when
    ``gx = gy = 0``).

    Parameters
    ----------
    shape : (H, W)
    d0, gx, gy : float
        Disparity at the origin (pixels) and its slopes (pixels per pixel).
    seed : int
        Texture seed.
    noise : float
        Standard deviation of Gaussian noise added to each image (grey levels).
    """
    H, W = (int(v) for v in shape)
    if H < 1 or W < 2:
        raise InputError(f"shape must be (H >= 1, W >= 2); got {shape}")
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    disp = d0 + gx * xx + gy * yy
    if np.any(disp < 0):
        raise InputError("the plane's disparity must be >= 0 everywhere")
    pad = int(np.ceil(disp.max())) + 2
    tex = smooth_texture((H, W + pad), seed)
    right = tex[:, pad:]  # right pixel xr shows texture column xr + pad
    left = _sample(tex, xx - disp + pad)
    rng = np.random.default_rng(seed + 1)
    if noise > 0:
        left = left + rng.normal(0, noise, left.shape)
        right = right + rng.normal(0, noise, right.shape)
    occluded = (xx - disp) < 0
    return SyntheticPair(_u8(left), _u8(right), disp.astype(np.float32), occluded)


def occluder_pair(shape=(64, 112), d_background: int = 6, d_foreground: int = 18,
                  box=(44, 16, 32, 32), seed: int = 0) -> SyntheticPair:
    """A fronto-parallel textured rectangle in front of a textured background plane.

    ``box = (x, y, w, h)`` is the rectangle in the left image. Background pixels just left of it
    (``d_foreground - d_background`` columns) are hidden from the right camera: ``occluded``.
    """
    H, W = shape
    x0, y0, w, h = box
    if not 0 <= d_background < d_foreground:
        raise InputError("need 0 <= d_background < d_foreground")
    xx = np.arange(W)[None, :].repeat(H, 0)
    yy = np.arange(H)[:, None].repeat(W, 1)
    fg = (xx >= x0) & (xx < x0 + w) & (yy >= y0) & (yy < y0 + h)
    pad = d_foreground + 2
    tb = smooth_texture((H, W + pad), seed)
    tf = smooth_texture((H, W + pad), seed + 7)
    disp = np.where(fg, d_foreground, d_background).astype(np.float64)
    left = np.where(fg, _sample(tf, xx - disp + pad), _sample(tb, xx - disp + pad))
    # right image: foreground footprint at xr in [x0 - dF, x0 + w - dF)
    xr = xx.astype(np.float64)
    fgr = (xx >= x0 - d_foreground) & (xx < x0 + w - d_foreground) & (yy >= y0) & (yy < y0 + h)
    right = np.where(fgr, _sample(tf, xr + pad), _sample(tb, xr + pad))
    xr_of_left = xx - disp
    occluded = (~fg) & (
        ((xr_of_left >= x0 - d_foreground) & (xr_of_left < x0 + w - d_foreground) & (yy >= y0) & (yy < y0 + h))
        | (xr_of_left < 0)
    )
    return SyntheticPair(_u8(left), _u8(right), disp.astype(np.float32), occluded)
