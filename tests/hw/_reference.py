"""Plain numpy references of the hardware blocks' kernels (the definitions the blocks stream)."""

from __future__ import annotations

import numpy as np

from stereoslam.hw.sad import SADBlockConfig
from stereoslam.hw.stream import border_index


def sad_frame_reference(left: np.ndarray, right: np.ndarray, config: SADBlockConfig) -> np.ndarray:
    """Whole-frame SAD winner-take-all in plain numpy.

    Parameters
    ----------
    left, right : (H, W) uint8
    config : SADBlockConfig

    Returns
    -------
    (H, W) int64
        Disparities ``min_disparity <= d < max_disparity``, -1 invalid.
    """
    left = np.asarray(left, np.int64)
    right = np.asarray(right, np.int64)
    H, W = left.shape
    r = config.window // 2
    rows = [border_index(i, H, config.border) for i in range(-r, H + r)]
    cols = [border_index(i, W, config.border) for i in range(-r, W + r)]

    def pad(a):
        out = np.zeros((H + 2 * r, W + 2 * r), np.int64)
        for i, ri in enumerate(rows):
            for j, cj in enumerate(cols):
                out[i, j] = 0 if (ri < 0 or cj < 0) else a[ri, cj]
        return out

    Lp, Rp = pad(left), pad(right)
    max_acc = (1 << config.bits) - 1
    big = np.int64(1) << np.int64(62)
    cost = np.full((config.num_disparities, H, W), big, np.int64)
    cols_arr = np.asarray(cols)
    for k, d in enumerate(range(config.min_disparity, config.max_disparity)):
        for x in range(d, W):
            pl = np.arange(x, x + 2 * r + 1)
            if config.border_domain == "cost":
                pr = np.clip(cols_arr[pl] - d, 0, W - 1) + r
            else:
                pr = pl - d
            win = np.abs(Lp[:, pl] - Rp[:, pr])
            s = np.lib.stride_tricks.sliding_window_view(win, (2 * r + 1, 2 * r + 1)).sum(axis=(-1, -2))[:, 0]
            if config.overflow == "wrap":
                s = np.where(s > max_acc, s & max_acc, s)
            else:
                s = np.minimum(s, max_acc)
            cost[k, :, x] = s
    disp = np.argmin(cost, axis=0).astype(np.int64) + config.min_disparity
    invalid = cost.min(axis=0) >= big
    if config.edge == "invalid":
        invalid[:, : config.max_disparity - 1] = True  # columns where the largest d has no right pixel
    disp[invalid] = -1
    return disp
