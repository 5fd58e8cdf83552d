"""Semi-global matching (Hirschmüller, PAMI 2008) with census or Birchfield-Tomasi costs.

Pixel costs ``C`` (uint8) are aggregated along 4 (horizontal, vertical) or 8 (plus diagonal)
1-D paths, ``S = sum_r L_r``, then the disparity is the winner over ``S`` with the optional
uniqueness test, subpixel refinement and left-right check from the aggregated volume (the
post-processing steps of :class:`~stereoslam.stereo.configs.SGMConfig`). The forward sweep
(directions from the left/top) and the reverse sweep run on the two threads at once.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from stereoslam.stereo._common import SUBPIX_CODE, num_threads, workspace
from stereoslam.stereo.configs import SGMConfig

__all__ = ["sgm_aggregate_costs", "match_sgm", "sgm_pixel_cost"]


def sgm_pixel_cost(L: np.ndarray, R: np.ndarray, dmin: int, D: int, cfg: SGMConfig,
                   out: np.ndarray | None = None) -> np.ndarray:
    """The SGM pixel cost volume (H, W, D) uint8 of ``cfg.cost`` (into ``out`` if given)."""
    from stereoslam.features.census import census_bits, census_transform
    from stereoslam.stereo._block_kernels import bt_cost_volume_kernel, pixel_cost_volume_kernel

    vol = np.empty(L.shape + (D,), np.uint8) if out is None else out
    if cfg.cost == "census":
        CL, CR = census_transform(L, cfg.census_window), census_transform(R, cfg.census_window)
        pixel_cost_volume_kernel(CL, CR, 1, dmin, D, np.uint8(census_bits(cfg.census_window)), vol)
    else:
        bt_cost_volume_kernel(L, R, dmin, D, np.uint8(255), vol)
    return vol


def sgm_aggregate_costs(C: np.ndarray, image: np.ndarray, cfg: SGMConfig, out=None):
    """Aggregate a pixel cost volume along the SGM paths.

    Parameters
    ----------
    C : (H, W, D) uint8
        Pixel costs.
    image : (H, W) uint8
        Left image (for the adaptive P2).
    cfg : SGMConfig
    out : (S_forward, S_reverse), optional
        Preallocated (H, W, D) uint16 outputs.

    Returns
    -------
    (S_forward, S_reverse) : two (H, W, D) uint16
        Sums of the path costs of the forward and the reverse sweep; ``S = S_f + S_r``.
    """
    from stereoslam.stereo._sgm_kernels import sgm_pass

    C = np.ascontiguousarray(C, dtype=np.uint8)
    img = np.ascontiguousarray(image, np.uint8)
    Sf = np.empty(C.shape, np.uint16) if out is None else out[0]
    Sb = np.empty(C.shape, np.uint16) if out is None else out[1]
    args = (float(cfg.P1), float(cfg.P2), bool(cfg.adaptive_p2), cfg.paths == 8)
    if num_threads() > 1:
        # the two sweeps are independent: run them on two threads (the kernel releases the GIL)
        with ThreadPoolExecutor(2) as pool:
            fut = pool.submit(sgm_pass, C, img, *args, True, Sb)
            sgm_pass(C, img, *args, False, Sf)
            fut.result()
    else:
        sgm_pass(C, img, *args, False, Sf)
        sgm_pass(C, img, *args, True, Sb)
    return Sf, Sb


def match_sgm(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: SGMConfig) -> np.ndarray:
    """SGM on validated uint8 images (see :func:`stereoslam.stereo.compute_disparity`)."""
    from stereoslam.stereo._sgm_kernels import sgm_wta

    D = dmax - dmin
    shape = L.shape + (D,)
    C = sgm_pixel_cost(L, R, dmin, D, cfg, out=workspace("sgm_C", shape, np.uint8))
    Sf, Sb = sgm_aggregate_costs(C, L, cfg, out=(workspace("sgm_Sf", shape, np.uint16),
                                                   workspace("sgm_Sb", shape, np.uint16)))
    del C
    disp = np.empty(L.shape, np.float32)
    lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
    sgm_wta(Sf, Sb, dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, disp)
    return disp
