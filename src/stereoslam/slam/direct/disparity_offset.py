"""Online self-calibration of a rectified rig's disparity offset from consecutive keyframes.

A rectified pair whose calibration is slightly off measures disparities ``d = D - c``: ``D`` the
true disparity ``f B / Z`` and ``c`` a constant offset (a right-camera principal point that is
off by ``c`` pixels, what :attr:`StereoRig.doffs` models). A constant offset is invisible in one
pair, but it bends depth non-rigidly (a near point's depth changes by a few per cent, a far one's
by tens of per cent), so that two keyframes' static stereo no longer agree with any rigid motion.
For a keyframe pixel with measured disparity ``d_o`` that the tracked motion ``T_new_old`` takes
to a pixel of the next keyframe with measured disparity ``d_n``, rigid motion demands

``1 / (d_n + c) = w / (d_o + c) + beta``,   ``w = (R ray_o)_z``, ``beta = t_z / (f B)``

(``ray_o = ((u - cx) / f, (v - cy) / f, 1)``). :class:`DisparityOffsetEstimator` fits ``c``,
shared by all keyframe pairs, with one ``beta`` per pair (the forward motion, whose scale is
itself what a wrong ``c`` biases), by robust (Huber) Gauss-Newton, without ground truth. ``c`` is
observable because the pairs see a range of depths; its standard error is cluster-robust (the
"sandwich" over keyframe pairs, whose pixels share their errors), not the pixel count's.

The same idea (correct the rig's calibration from the motion's own consistency) is behind
Hansen et al., "Online continuous stereo extrinsic parameter estimation" (CVPR 2012), and Kreso
and Segvic, "Improving the egomotion estimation by correcting the calibration bias" (VISAPP 2015),
whose correction of KITTI's calibration improves stereo odometry there.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DisparityOffsetEstimator", "keyframe_correspondences", "t_critical"]

#: correspondences kept per keyframe pair (evenly subsampled)
MAX_PER_PAIR = 1000
#: keyframe pairs kept (the most recent)
MAX_PAIRS = 30
#: keyframe pairs needed before an estimate (a cluster-robust error needs several clusters)
MIN_PAIRS = 5


def keyframe_correspondences(old_xs, old_ys, old_disp, old_idepth, new_disp_img, T_new_old, intr):
    """Static-stereo disparities of the same scene points in two keyframes.

    Parameters
    ----------
    old_xs, old_ys : (N,) int
        The old keyframe's semi-dense pixels (u, v).
    old_disp : (N,) float32
        Their measured static-stereo disparities (px, before any offset; NaN where none).
    old_idepth : (N,) float32
        Their inverse depths (1/m) as tracking used them: they place the points in the new keyframe.
    new_disp_img : (H, W) float32
        The new keyframe's measured static-stereo disparities (px, NaN where none).
    T_new_old : (4, 4) float64
        Takes the old keyframe's points into the new one's camera.
    intr : (fx, fy, cx, cy)

    Returns
    -------
    d_o, d_n, w : (M,) float64
        Measured disparities in the old and new keyframe and ``w = (R ray_o)_z``.
    """
    fx, fy, cx, cy = intr
    h, wd = new_disp_img.shape
    ok = np.isfinite(old_disp) & np.isfinite(old_idepth) & (old_idepth > 0)
    x = old_xs[ok].astype(np.float64)
    y = old_ys[ok].astype(np.float64)
    d_o = old_disp[ok].astype(np.float64)
    ray = np.stack([(x - cx) / fx, (y - cy) / fy, np.ones_like(x)], 1)
    R, t = T_new_old[:3, :3], T_new_old[:3, 3]
    Rr = ray @ R.T
    X = Rr / old_idepth[ok, None].astype(np.float64) + t
    front = X[:, 2] > 1e-6
    u = np.full(len(x), -1.0)
    v = np.full(len(x), -1.0)
    u[front] = fx * X[front, 0] / X[front, 2] + cx
    v[front] = fy * X[front, 1] / X[front, 2] + cy
    # the measured disparity of the new keyframe at the valid pixel nearest (u, v) among the
    # four around it (a semi-dense map: one of them usually holds one)
    best = np.full(len(x), np.nan)
    bdist = np.full(len(x), np.inf)
    inside = front & (u >= 0) & (v >= 0) & (u <= wd - 1) & (v <= h - 1)
    u0 = np.floor(u).astype(np.int64)
    v0 = np.floor(v).astype(np.int64)
    for du in (0, 1):
        for dv in (0, 1):
            uu = np.clip(u0 + du, 0, wd - 1)
            vv = np.clip(v0 + dv, 0, h - 1)
            dn = new_disp_img[vv, uu]
            dist = (uu - u) ** 2 + (vv - v) ** 2
            take = inside & np.isfinite(dn) & (dist < bdist)
            best[take] = dn[take]
            bdist[take] = dist[take]
    keep = np.isfinite(best)
    return d_o[keep], best[keep], Rr[keep, 2]


class DisparityOffsetEstimator:
    """Fits a rig's disparity offset ``c`` (px) from keyframe pairs (see the module docstring):
    the whole offset of the measured (raw) disparities, ``D = d + c``, not a correction to the
    rig's ``doffs``.

    Parameters
    ----------
    fb : float
        ``f B`` of the rig (px m).
    """

    def __init__(self, fb: float):
        self.fb = float(fb)
        self.pairs: list[tuple] = []
        self.c = 0.0
        self.sigma = np.inf
        self.n_used = 0

    def add(self, d_o, d_n, w, t_z: float) -> bool:
        """Add one keyframe pair's correspondences (:func:`keyframe_correspondences`) and the
        tracked forward motion ``t_z`` (m) of ``T_new_old`` (the start of its ``beta``).
        Returns whether the pair was kept (at least 50 points)."""
        if len(d_o) < 50:
            return False
        if len(d_o) > MAX_PER_PAIR:
            idx = np.linspace(0, len(d_o) - 1, MAX_PER_PAIR).astype(np.int64)
            d_o, d_n, w = d_o[idx], d_n[idx], w[idx]
        self.pairs.append((np.asarray(d_o, np.float64), np.asarray(d_n, np.float64), np.asarray(w, np.float64),
                           float(t_z) / self.fb))
        del self.pairs[:-MAX_PAIRS]
        return True

    def estimate(self, iterations: int = 10) -> tuple[float, float]:
        """Robust Gauss-Newton over all kept pairs; returns and stores ``(c, sigma_c)`` (px).

        ``sigma_c`` is inf until :data:`MIN_PAIRS` pairs with enough correspondences exist."""
        if len(self.pairs) < MIN_PAIRS:
            return self.c, np.inf
        K = len(self.pairs)
        d_o = np.concatenate([p[0] for p in self.pairs])
        d_n = np.concatenate([p[1] for p in self.pairs])
        w = np.concatenate([p[2] for p in self.pairs])
        pid = np.concatenate([np.full(len(p[0]), k) for k, p in enumerate(self.pairs)])
        betas = np.array([p[3] for p in self.pairs])
        c = self.c
        sigma_c = np.inf
        s = None
        for _ in range(iterations):
            Do = np.maximum(d_o + c, 1e-3)
            q = w / Do + betas[pid]
            q = np.where(q > 1e-6, q, 1e-6)
            iq2 = 1.0 / (q * q)
            r = 1.0 / q - d_n - c
            jc = w / (Do * Do) * iq2 - 1.0
            jb = -iq2
            if s is None:  # robust residual scale (MAD) of the starting point, kept for the iterations
                s = 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-6
            hub = 1.345 * s
            a = np.abs(r)
            wt = np.where(a <= hub, 1.0, hub / np.maximum(a, 1e-12))
            wt[a > 6 * s] = 0.0  # occlusions, moving objects, wrong matches
            Hcc_k = np.bincount(pid, wt * jc * jc, K)
            gc_k = np.bincount(pid, wt * jc * r, K)
            Hcb = np.bincount(pid, wt * jc * jb, K)
            Hbb = np.maximum(np.bincount(pid, wt * jb * jb, K), 1e-12)
            gb = np.bincount(pid, wt * jb * r, K)
            S_k = Hcc_k - Hcb * Hcb / Hbb
            S = float(S_k.sum())  # Schur complement of the betas
            if not (S > 1e-12):
                return self.c, np.inf
            u = gc_k - Hcb * gb / Hbb  # each pair's share of the reduced gradient
            dc = -float(u.sum()) / S
            betas = betas - (gb + Hcb * dc) / Hbb
            c += dc
            # cluster-robust ("sandwich") standard error with the keyframe pairs as clusters: the
            # pixels of one pair share its errors (motion, scene), so the pairs' scatter, not
            # the pixel count, measures how well c is known
            u_c = u + S_k * dc  # the scores at the updated c
            sigma_c = float(np.sqrt(K / (K - 1) * (u_c * u_c).sum())) / S
            self.n_used = int(np.count_nonzero(wt))
            if abs(dc) < 1e-3:  # px: far below what c is known to
                break
        if not np.isfinite(c):
            return self.c, np.inf
        self.c, self.sigma = float(c), float(sigma_c)
        for k, p in enumerate(self.pairs):
            self.pairs[k] = (p[0], p[1], p[2], float(betas[k]))
        return self.c, self.sigma

    def significant(self, reference: float = 0.0) -> bool:
        """Whether the offset differs from ``reference`` (px; the rig's own ``doffs``) at the
        level of a normal 3 sigma test (two-sided p < 0.0027), with Student's t of
        ``pairs - 1`` degrees of freedom, as a cluster-robust error over few clusters needs."""
        k = len(self.pairs)
        if k < MIN_PAIRS or not np.isfinite(self.sigma) or self.sigma <= 0:
            return False
        return abs(self.c - reference) >= t_critical(k - 1) * self.sigma


#: Student's t quantile ``t(1 - 0.0027 / 2, dof)`` for dof 1, 2, ..., 29 (scipy.stats.t.ppf,
#: tabulated: importing scipy.stats costs a second)
_T_3SIGMA = (235.7837, 19.206, 9.2187, 6.6201, 5.507, 4.904, 4.5299, 4.2766, 4.0942, 3.9569, 3.8499,
             3.7642, 3.6941, 3.6358, 3.5864, 3.5441, 3.5075, 3.4754, 3.4472, 3.4221, 3.3997, 3.3795,
             3.3613, 3.3447, 3.3296, 3.3158, 3.303, 3.2913, 3.2804)


def t_critical(dof: int) -> float:
    """Two-sided ``p = 0.0027`` (normal 3 sigma) critical value of Student's t with ``dof``
    degrees of freedom (the table up to 29, then ``3 + 8.12 / dof``, within 0.006 of it)."""
    if dof < 1:
        return np.inf
    return _T_3SIGMA[dof - 1] if dof <= len(_T_3SIGMA) else 3.0 + 0.28 * 29.0 / dof
