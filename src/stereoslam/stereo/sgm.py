"""Semi-global matching (Hirschmüller, PAMI 2008) with census or Birchfield-Tomasi costs.

Pixel costs ``C`` (uint8) are aggregated along 4 (horizontal, vertical) or 8 (plus diagonal)
1-D paths, ``S = sum_r L_r``, then the disparity is the winner over ``S`` with the optional
uniqueness test, subpixel refinement and left-right check from the aggregated volume (the
post-processing steps of :class:`~stereoslam.stereo.configs.SGMConfig`). The forward sweep
(directions from the left/top) and the reverse sweep run on the two threads at once; in
:func:`_match_sgm` the winner-take-all runs inside the second half of each sweep, so only one
volume of sums is stored (see there).

With ``SGMConfig.hv_weight != 1`` the horizontal and vertical paths weigh more than the diagonal
ones in ``S``: weight 2 (the default) in the same fused vector sweeps (their path costs are
shifted left by one as they are summed), weights 3 and 4, whose sums of both sweeps would not
fit uint16 there, in the plain-loop sweeps of :mod:`._sgm_weighted_kernels` (not fused with
the WTA, about 3x the time).

In the left band where a match can fall outside the right image, the paths carry on: those
disparities cost ``border_cost`` (no evidence) rather than the largest cost, and the winner is
taken over all disparities, so a pixel that the right camera does not see gets the disparity
its surface continues with (``SGMConfig.border``; ``"restrict"`` gives the former behaviour).

References
----------
.. [1] H. Hirschmüller, "Stereo processing by semiglobal matching and mutual information",
   IEEE Trans. Pattern Analysis and Machine Intelligence 30(2), 2008.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from stereoslam.stereo._common import SUBPIX_CODE, num_threads, workspace
from stereoslam.stereo.configs import SGMConfig

__all__ = ["sgm_aggregate_costs"]

_POOL: tuple[int, ThreadPoolExecutor] | None = None


def _helper_thread() -> ThreadPoolExecutor:
    """The one extra thread that runs the reverse sweep beside the caller's forward sweep,
    started once per process (starting a thread per call costs more than a small image's
    sweep; a forked child, which has no copy of the thread, starts its own)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = (os.getpid(), ThreadPoolExecutor(1, thread_name_prefix="stereoslam-sgm"))
    return _POOL[1]


def _sgm_pixel_cost(L: np.ndarray, R: np.ndarray, dmin: int, D: int, cfg: SGMConfig,
                   out: np.ndarray | None = None) -> np.ndarray:
    """The SGM pixel cost volume of ``cfg.cost``: (H, W, D) uint8, or written into ``out``
    (H, W, Dp >= D) uint8. With a padded ``out`` (``Dp`` whole SIMD chunks, as the sweeps
    use) census costs come from the vector kernel, which fills the padding with the invalid
    cost; otherwise lanes ``>= D`` of ``out`` are left as they are."""
    from stereoslam.features.census import census_bits, census_transform
    from stereoslam.stereo._block_kernels import bt_cost_volume_kernel, pixel_cost_volume_kernel
    from stereoslam.stereo._sgm_kernels import padded_depth, padded_hamming_volume

    vol = np.empty(L.shape + (D,), np.uint8) if out is None else out
    first_d = vol if vol.shape[2] == D else vol[:, :, :D]
    extrapolate = cfg.border == "extrapolate"
    if cfg.cost == "census":
        CL, CR = census_transform(L, cfg.census_window), census_transform(R, cfg.census_window)
        nbits = census_bits(cfg.census_window)
        invalid = np.uint8(min(cfg.border_cost, nbits) if extrapolate else nbits)
        if vol.shape[2] == padded_depth(vol.shape[2]):
            padded_hamming_volume(CL, CR, dmin, D, invalid, vol)
        else:
            pixel_cost_volume_kernel(CL, CR, 1, dmin, D, invalid, first_d)
    else:
        bt_cost_volume_kernel(L, R, dmin, D, np.uint8(cfg.border_cost if extrapolate else 255), first_d)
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
    from stereoslam.stereo._sgm_weighted_kernels import sgm_pass_weighted

    C = np.ascontiguousarray(C, dtype=np.uint8)
    img = np.ascontiguousarray(image, np.uint8)
    Sf = np.empty(C.shape, np.uint16) if out is None else out[0]
    Sb = np.empty(C.shape, np.uint16) if out is None else out[1]
    args = (int(cfg.P1), int(cfg.P2), bool(cfg.adaptive_p2), cfg.paths == 8)
    if _weighted(cfg):  # horizontal and vertical paths weigh hv_weight (plain-loop kernel)
        def sweep(C, img, P1, P2, adaptive, diagonals, reverse, S):
            sgm_pass_weighted(C, img, P1, P2, adaptive, diagonals, reverse, int(cfg.hv_weight), S)
    else:
        sweep = sgm_pass
    if num_threads() > 1:
        # the two sweeps are independent: run them on two threads (the kernel releases the GIL)
        fut = _helper_thread().submit(sweep, C, img, *args, True, Sb)
        sweep(C, img, *args, False, Sf)
        fut.result()
    else:
        sweep(C, img, *args, False, Sf)
        sweep(C, img, *args, True, Sb)
    return Sf, Sb


def _weighted(cfg: SGMConfig) -> bool:
    """Whether the sums weight the horizontal and vertical paths apart from the diagonal ones
    (``hv_weight != 1`` with 8 paths; with 4 all paths weigh the same and the result is that of
    ``hv_weight = 1``)."""
    return cfg.paths == 8 and cfg.hv_weight != 1


#: the largest ``hv_weight`` of the fused vector sweeps (the uint16 sum of both sweeps' sums,
#: ``2 (2 w + 2) (255 + 4000)``, fits for ``w <= 2``)
FUSED_HV_WEIGHT_MAX = 2


def _hv_shift(cfg: SGMConfig) -> int:
    """``log2`` of the weight of the horizontal and vertical paths in the fused sweeps (0 where
    :func:`_weighted` is false)."""
    return 1 if _weighted(cfg) and cfg.hv_weight == 2 else 0


def _match_sgm_weighted(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: SGMConfig) -> np.ndarray:
    """:func:`_match_sgm` with ``cfg.hv_weight > 2`` (8 paths): the pixel costs, the two sweeps of
    :func:`sgm_aggregate_costs` (plain-loop kernel of :mod:`._sgm_weighted_kernels`) and the
    winner-take-all of :func:`~stereoslam.stereo._sgm_kernels.sgm_wta` on their sum."""
    from stereoslam.stereo._sgm_kernels import sgm_wta

    C = _sgm_pixel_cost(L, R, dmin, dmax - dmin, cfg)
    Sf, Sb = sgm_aggregate_costs(C, L, cfg)
    disp = np.empty(L.shape, np.float32)
    lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
    sgm_wta(Sf, Sb, dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, disp, num_threads(),
            cfg.border == "extrapolate")
    return disp


def _match_sgm(L: np.ndarray, R: np.ndarray, dmin: int, dmax: int, cfg: SGMConfig) -> np.ndarray:
    """SGM on validated uint8 images (see :func:`stereoslam.stereo.compute_disparity`).

    The forward and the reverse sweep run on two threads, each in two halves: first each
    stores its sums for the rows it reaches first (the forward sweep the top half, the reverse
    one the bottom half, both into one (H, W, Dp) uint16 array, ``Dp`` = D rounded up to whole
    SIMD chunks); then, on the other half, each adds the other sweep's stored row to its own
    sums of the row as it computes them, into a small buffer, and at once runs the
    winner-take-all on it. The result equals
    ``sgm_wta`` on :func:`sgm_aggregate_costs`, with one volume of sums instead of two and no
    separate pass over them. The stored sums bypass the caches (non-temporal stores into the
    64-byte aligned workspace): the other sweep reads them back only much later. Census pixel
    costs are computed the same way, by the sweep that stores a row, just before it sweeps it,
    and so are the census codes of those rows, on the sweep's thread before its first half
    (one-thread kernels into workspace arrays: 0.93x the time of ``_match_sgm`` with fresh
    arrays from two parallel ``census_transform`` calls on Art, Teddy and KITTI 000046,
    together with ``sweep_row4_plus``; see :func:`~stereoslam.stereo._sgm_kernels.sgm_sweep4`).
    ``hv_weight = 2`` runs here too (the sweeps' ``hv_shift``); larger weights run
    :func:`_match_sgm_weighted`.
    """
    from stereoslam.stereo._sgm_kernels import (
        _p2_table,
        lr_scratch_len,
        padded_depth,
        sgm_sweep4,
        sweep_state4,
    )

    if _weighted(cfg) and cfg.hv_weight > FUSED_HV_WEIGHT_MAX:
        return _match_sgm_weighted(L, R, dmin, dmax, cfg)
    hv_shift = _hv_shift(cfg)
    H, W = L.shape
    D = dmax - dmin
    Dp = padded_depth(D)  # the sweeps work on whole SIMD chunks of disparities
    Cp = workspace("sgm_C", (H, W, Dp), np.uint8)
    if cfg.cost == "census":
        # each sweep computes the Hamming costs of the rows it stores (its first half) as it
        # reaches them, the other sweep reads them back in its second half
        from stereoslam.features._census_kernels import census_rows_kernel
        from stereoslam.features.census import census_bits
        from stereoslam.stereo._block_kernels import padded_len

        # the codes go to workspace arrays (fresh (H, W) uint64 arrays cost page faults on every
        # call where they are large: KITTI 2 x 3.7 MB, about 1800 faults), each sweep computing
        # those of the rows it stores, on its own thread, just before it (no parallel region)
        codes = (workspace("sgm_census_L", (H, W), np.uint64), workspace("sgm_census_R", (H, W), np.uint64))
        nbits = census_bits(cfg.census_window)
        cw, ch = cfg.census_window
        invalid = np.uint8(min(cfg.border_cost, nbits) if cfg.border == "extrapolate" else nbits)
    else:
        _sgm_pixel_cost(L, R, dmin, D, cfg, out=Cp)
        codes = None
    # rows [0, h_fwd) hold the forward sweep's sums, rows [h_fwd, H) the reverse one's
    S = workspace("sgm_S", (H, W, Dp), np.uint16)
    disp = np.empty((H, W), np.float32)
    lr = int(np.floor(cfg.lr_max_diff)) if cfg.lr_check == "cost" else -1
    lut = _p2_table(int(cfg.P1), int(cfg.P2), bool(cfg.adaptive_p2))
    wta_args = (dmin, int(cfg.uniqueness_ratio), SUBPIX_CODE[cfg.subpixel], lr, disp)
    h_fwd = H // 2  # rows the forward sweep stores; the reverse one stores the other H - h_fwd

    def run(reverse: bool, second_half: bool) -> None:
        n_store = H - h_fwd if reverse else h_fwd
        yi0, yi1 = (n_store, H) if second_half else (0, n_store)
        bufs, mins, hb = states[reverse]
        extra = () if codes is None or second_half else (*codes, invalid, rpads[reverse])
        if extra:  # the census codes of the rows this sweep stores (rows y0 <= y < y1)
            y0, y1 = (H - n_store, H) if reverse else (0, n_store)
            census_rows_kernel(L, y0, y1, cw, ch, False, codes[0])
            census_rows_kernel(R, y0, y1, cw, ch, False, codes[1])
        sgm_sweep4(Cp, D, L, lut, int(cfg.P1), cfg.paths == 8, reverse, yi0, yi1, bufs, mins,
                   hb, S, second_half, S, *wta_args, *scratch[reverse], cfg.border == "extrapolate",
                   *extra, hv_shift=hv_shift)

    states = {rev: sweep_state4(W, Dp) for rev in (False, True)}
    rowbuf = np.empty((1, 1, 1), np.uint16)  # unused by the fused sweeps (see sgm_sweep4)
    scratch = {rev: (rowbuf, np.empty((W, Dp), np.uint16),
                     np.empty(W, np.int64), np.empty(lr_scratch_len(W, Dp, dmin), np.int64))
               for rev in (False, True)}
    rpads = {rev: np.empty(padded_len(W, dmin, Dp), np.uint64) for rev in (False, True)} if codes else None
    if num_threads() > 1:
        # the sweeps are independent: two threads (the kernel releases the GIL), one barrier
        for second_half in (False, True):
            fut = _helper_thread().submit(run, True, second_half)
            run(False, second_half)
            fut.result()
    else:
        for second_half in (False, True):
            run(False, second_half)
            run(True, second_half)
    return disp
