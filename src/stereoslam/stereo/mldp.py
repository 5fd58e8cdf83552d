"""Maximum-likelihood stereo by dynamic programming (Cox et al. 1996) as Kalomiros and Lygouras
build it in hardware.

Per scanline the cost plane ``C(i, j) = min{C(i-1, j-1) + s_ij, C(i-1, j) + occl,
C(i, j-1) + occl}`` is evaluated only in a band of ``D`` states along the diagonal, every state
stores a 2-bit tag (-1, 0, +1) and the disparities are recovered by backtracking from ``d = 0``
at the last pixel (see :mod:`._mldp_kernels` for the exact recursion, tie rule and tag
meaning). Costs are fixed-point integers (:class:`~stereoslam.stereo.configs.MLDPConfig`), so
the tags and disparities are bit-exact and reproducible.

The range ``[min_disparity, max_disparity)`` maps to states ``d' = d - min_disparity``: the
left scanline from column ``max(0, min_d)`` is matched against the right one shifted by
``min_d``. Occluded left pixels (tag +1) are NaN.

References
----------
.. [1] I. J. Cox, S. L. Hingorani, S. B. Rao and B. M. Maggs, "A maximum likelihood stereo
   algorithm", Computer Vision and Image Understanding 63(3), 1996.
.. [2] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping
   and localization (FastSLAM with SAD / ML-DP stereo; ReconFig 2009, extended in Int. J.
   Reconfigurable Computing 2010).
"""

from __future__ import annotations

import numpy as np

from stereoslam.stereo._common import check_method_inputs
from stereoslam.stereo.configs import MLDPConfig

__all__ = ["mldp_costs", "mldp_tags"]


def mldp_costs(cfg: MLDPConfig) -> tuple[np.ndarray, int]:
    """The integer match-cost table over ``|I_l - I_r|`` (256,) int64 and the occlusion cost.

    ``lut[a] = min(cap, round(cost_scale * a^2 / (k sigma^2)))`` (``k`` = 1 for Kalomiros and
    Lygouras's cost, 4 for Cox's), ``occl = round(cost_scale * ln(P_D phi / ((1 - P_D) sigma sqrt(2 pi))))``,
    clamped to >= 0 (a negative occlusion cost would make occluding everything optimal).
    """
    k = _cost_k(cfg)
    a = np.arange(256, dtype=np.float64)
    lut = np.rint(cfg.cost_scale * a * a / (k * cfg.sigma**2)).astype(np.int64)
    if cfg.cost_cap:
        lut = np.minimum(lut, cfg.cost_cap)
    occ = max(0, int(round(cfg.cost_scale * cfg.occlusion_cost)))
    return lut, occ


def _cost_k(cfg: MLDPConfig) -> float:
    return 1.0 if cfg.match_cost == "kalomiros" else 4.0


def _cost_factor(cfg: MLDPConfig) -> float:
    """``c`` of the match cost ``rint(c a^2)`` (before the cap)."""
    return cfg.cost_scale / (_cost_k(cfg) * cfg.sigma**2)


def _crop(L, R, dmin):
    """Left and right scanlines aligned so that state 0 means disparity ``dmin``."""
    W = L.shape[1]
    if dmin >= 0:
        return L[:, dmin:], R[:, : W - dmin], dmin
    return L[:, : W + dmin], R[:, -dmin:], 0


def _match_mldp(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: MLDPConfig) -> np.ndarray:
    """ML-DP on validated uint8 images (see :func:`stereoslam.stereo.compute_disparity`)."""
    from stereoslam.stereo._mldp_kernels import (
        MLDP_LANES,
        fast_path_ok,
        mldp_image,
        mldp_image_fast,
        mldp_image_quad,
        quad_coefficient,
    )

    H, W = L.shape
    lut, occ = mldp_costs(cfg)
    Lc, Rc, x0 = _crop(L, R, dmin)
    Lc, Rc = np.ascontiguousarray(Lc), np.ascontiguousarray(Rc)
    sub = np.empty(Lc.shape, np.float32)
    # the int32 lane kernel where its states provably fit (always for the defaults): with the
    # cost computed inline where a float32 formula reproduces the table exactly (the defaults),
    # else looked up; otherwise the int64 row kernel. All give identical results.
    if fast_path_ok(Lc.shape[1], lut, occ):
        c32 = quad_coefficient(lut, _cost_factor(cfg), cfg.cost_cap)
        if c32 is not None:
            cap = np.int32(min(cfg.cost_cap, 1 << 30) if cfg.cost_cap else 1 << 30)
            mldp_image_quad(Lc, Rc, dmax - dmin, c32, cap, np.int32(occ), np.int64(MLDP_LANES), sub)
        else:
            mldp_image_fast(Lc, Rc, dmax - dmin, lut.astype(np.int32), np.int32(occ), np.int64(MLDP_LANES), sub)
    else:
        mldp_image(Lc, Rc, dmax - dmin, lut, np.int64(occ), sub)
    out = np.full((H, W), np.nan, np.float32)
    out[:, x0 : x0 + Lc.shape[1]] = sub + np.float32(dmin)
    return out


def mldp_tags(left, right, min_disparity: int = 0, max_disparity: int = 64, config=None, *,
              scale=None, **params):
    """ML-DP keeping the 2-bit tag RAM, for the hardware reference model.

    Parameters
    ----------
    left, right : (H, W) uint8 (RGB converted to grey)
    min_disparity, max_disparity : int
        Half-open range; ``D = max - min`` states.
    config : MLDPConfig, optional; ``params`` override its fields.

    Returns
    -------
    tags : (H, N, D) int8
        ``tags[y, i-1, d]`` in {-1, 0, +1} of state (i, d) of row ``y``; ``N`` is the number of
        scanline pixels after aligning the range (``W - |min_disparity|``).
    disparity : (H, W) float32
        Same as ``compute_disparity(..., method="mldp")`` without post-processing.
    total_cost : (H,) int64
        ``C(N, 0)`` of every row, in units of ``1 / cost_scale``.
    """
    from stereoslam.stereo._mldp_kernels import mldp_image_tags

    L, R, dmin, dmax, cfg = check_method_inputs("mldp", left, right, min_disparity, max_disparity, config, scale,
                                                **params)
    lut, occ = mldp_costs(cfg)
    Lc, Rc, x0 = _crop(L, R, dmin)
    Lc, Rc = np.ascontiguousarray(Lc), np.ascontiguousarray(Rc)
    D = dmax - dmin
    tags = np.empty(Lc.shape + (D,), np.int8)
    sub = np.empty(Lc.shape, np.float32)
    total = np.empty(Lc.shape[0], np.int64)
    mldp_image_tags(Lc, Rc, D, lut, np.int64(occ), tags, sub, total)
    out = np.full(L.shape, np.nan, np.float32)
    out[:, x0 : x0 + Lc.shape[1]] = sub + np.float32(dmin)
    return tags, out, total


