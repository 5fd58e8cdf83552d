"""Direct SE(3) image alignment of a frame to a semi-dense keyframe (LSD-SLAM ``SE3Tracker``).

Minimises the variance-normalised photometric error (Boikos and Bouganis, eqs. 3-6)

    E(xi) = sum_p || r_p^2 / sigma_rp^2 ||_huber,   r_p = I_kf(p) - I_frame(w(p, D(p), xi)),
    sigma_rp^2 = 2 sigma_I^2 + (dr_p/dD(p))^2 V(p)

(LSD-SLAM's code uses ``sigma_I^2 + ...``, which we follow) by Levenberg-Marquardt on
left-multiplied twists, ``T <- exp(inc) T``, coarse to fine over pyramid levels 4 -> 1, with
LSD-SLAM's lambda schedule and convergence tests. The per-iteration work is Boikos and
Bouganis's two accelerator units in :mod:`._kernels`: residual + weight, then Jacobian/Hessian accumulation.

With ``TrackerConfig.affine`` (default) the frame's brightness relative to the keyframe is
modelled as ``I_kf ~ a I_frame + b`` and the gain ``a`` and offset ``b`` are estimated jointly
with the pose (an 8-parameter LM), as in Engel, Stueckler and Cremers's stereo LSD-SLAM
(IROS 2015): cameras with auto-exposure change brightness between frames. Warped points that
fall on over- or under-exposed frame pixels (``TrackerConfig.exposure_limits``) are left out.

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014.
.. [2] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016.
.. [3] J. Engel, J. Stueckler and D. Cremers, "Large-Scale Direct SLAM with Stereo Cameras",
   IROS 2015: the affine brightness model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.errors import InputError
from stereoslam.geometry.lie import se3_exp
from stereoslam.imgproc.pyramid import build_pyramid, pyramid_intrinsics
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct.config import TrackerConfig

__all__ = ["TrackingReference", "TrackResult", "frame_levels", "make_reference", "track"]


def frame_levels(image, levels: int = 5) -> list[np.ndarray]:
    """Per-level ``(H_l, W_l, 3)`` float32 arrays ``(dI/du, dI/dv, I)`` of a grey image.

    Parameters
    ----------
    image : (H, W) uint8 or float
        Grey image (level 0).
    levels : int
        Pyramid levels (5).

    Equal to stacking :func:`~stereoslam.imgproc.pyramid.central_gradients` and the image of
    each :func:`~stereoslam.imgproc.pyramid.build_pyramid` level (numba kernels
    :func:`._kernels.tracking_level`, :func:`._kernels.downsample_mean2_f32`).
    """
    return _frame_levels_and_image(image, levels)[0]


def _frame_levels_and_image(image, levels: int):
    """:func:`frame_levels` and the level-0 float32 image (``levels[0][..., 2]``, contiguous)."""
    img0 = pyr = build_pyramid(image, 1)[0]  # validates the image (and converts it to float32)
    if (pyr.shape[0] >> (levels - 1)) < 2 or (pyr.shape[1] >> (levels - 1)) < 2:
        build_pyramid(image, levels)  # raises the size error
    out = [K.tracking_level(pyr)]
    for _ in range(1, levels):
        pyr = K.downsample_mean2_f32(pyr)
        out.append(K.tracking_level(pyr))
    return out, np.ascontiguousarray(img0, dtype=np.float32)


@dataclass
class TrackingReference:
    """Reference points of a keyframe per pyramid level.

    Attributes
    ----------
    points : list of (N_l, 3) float32
        3-D points in the keyframe camera frame (metres), from the inverse-depth map of level l.
    intensity : list of (N_l,) float32
        Keyframe intensity at each point.
    variance : list of (N_l,) float32
        Inverse-depth variance of each point.
    intrinsics : list of (fx, fy, cx, cy)
        Per level.
    shapes : list of (H_l, W_l)
    """

    points: list
    intensity: list
    variance: list
    intrinsics: list
    shapes: list

    def n_points(self, level: int) -> int:
        return int(self.points[level].shape[0])


def make_reference(kf_levels: list[np.ndarray], idepth, idepth_var, fx, fy, cx, cy,
                   min_level: int = 0) -> TrackingReference:
    """Build a :class:`TrackingReference` from a keyframe's image levels and inverse depth.

    Parameters
    ----------
    kf_levels : list of (H_l, W_l, 3) float32
        From :func:`frame_levels`.
    idepth, idepth_var : (H, W) float32
        Level-0 inverse depth (1/m, NaN or <= 0 invalid) and its variance.
    fx, fy, cx, cy : float
        Level-0 intrinsics (pixels).
    min_level : int
        Points are made for levels >= ``min_level`` only (finer levels get none); tracking
        never uses level 0 with LSD-SLAM's ``min_level = 1``.
    """
    idepth = np.asarray(idepth, np.float32)
    idepth_var = np.asarray(idepth_var, np.float32)
    h0, w0 = kf_levels[0].shape[:2]
    if idepth.shape != (h0, w0) or idepth_var.shape != (h0, w0):
        raise InputError(
            f"idepth and idepth_var must have the keyframe's shape {(h0, w0)}; "
            f"got {idepth.shape} and {idepth_var.shape}"
        )
    ok = (idepth > 0) & (idepth_var > 0)
    id_l = np.where(ok, idepth, np.nan).astype(np.float32)
    var_l = np.where(ok, idepth_var, 0).astype(np.float32)
    return _reference_from_levels(kf_levels, id_l, var_l, fx, fy, cx, cy, min_level)


def _reference_from_levels(kf_levels, id_l, var_l, fx, fy, cx, cy, min_level, max_points: int = 0,
                           first_level: int = 0) -> TrackingReference:
    """The reference from the inverse depth ``id_l`` and variance ``var_l`` of level
    ``first_level`` (0, or 1 when ``min_level >= 1``: the level-0 maps are then not needed)."""
    pts, ints, vars_, intr, shapes = [], [], [], [], []
    for lvl, img in enumerate(kf_levels):
        if lvl > first_level:
            id_l, var_l = K.downsample_idepth(id_l, var_l)
            hh, ww = img.shape[:2]
            id_l, var_l = id_l[:hh, :ww], var_l[:hh, :ww]
        lfx, lfy, lcx, lcy = pyramid_intrinsics(fx, fy, cx, cy, lvl)
        intr.append((lfx, lfy, lcx, lcy))
        shapes.append(img.shape[:2])
        if lvl < min_level:
            pts.append(np.zeros((0, 3), np.float32))
            ints.append(np.zeros(0, np.float32))
            vars_.append(np.zeros(0, np.float32))
            continue
        p, i, v = K.level_points(np.ascontiguousarray(id_l), np.ascontiguousarray(var_l), img,
                                 lfx, lfy, lcx, lcy)
        if max_points > 0 and p.shape[0] > max_points:
            # evenly spaced in row-major order: spread over the image, deterministic
            idx = np.linspace(0, p.shape[0] - 1, max_points).astype(np.intp)
            p, i, v = p[idx], i[idx], v[idx]
        pts.append(p)
        ints.append(i)
        vars_.append(v)
    return TrackingReference(pts, ints, vars_, intr, shapes)


@dataclass
class TrackResult:
    """Outcome of :func:`track`.

    Attributes
    ----------
    T_frame_ref : (4, 4) float64
        Estimated pose of the keyframe in the tracked frame (takes keyframe points into it).
    ok : bool
        Not diverged, good/all >= 0.04 and good/(good+bad) >= 0.5 at the finest level.
    good, bad : int
        Good/bad point counts of the last evaluation.
    good_per_all : float
        ``good / (W_l * H_l)`` at ``min_level``.
    good_per_good_bad : float
    usage : float
        LSD-SLAM point usage ``sum min(1, z_kf/z_frame) / N`` at ``min_level``.
    residual : float
        Mean weighted squared residual of the last evaluation.
    iterations : dict
        LM iterations per level.
    hessian : (6, 6) float64
        ``J^T W J`` (sum, not mean) of the last accepted linearisation at ``min_level``.
    affine : (float, float)
        Estimated gain ``a`` and offset ``b`` with ``I_kf ~ a I_frame + b``.
    """

    T_frame_ref: np.ndarray
    ok: bool
    good: int = 0
    bad: int = 0
    good_per_all: float = 0.0
    good_per_good_bad: float = 0.0
    usage: float = 0.0
    residual: float = np.inf
    diverged: bool = False
    iterations: dict = field(default_factory=dict)
    hessian: np.ndarray = field(default_factory=lambda: np.zeros((6, 6)))
    affine: tuple = (1.0, 0.0)


def _evaluate(ref: TrackingReference, lvl: int, frame, T, ab, cfg: TrackerConfig, buf):
    fx, fy, cx, cy = ref.intrinsics[lvl]
    lo, hi = cfg.exposure_limits
    pts = ref.points[lvl]
    kernel = K.residual_and_weight_ab_par if pts.shape[0] >= K.PAR_MIN_POINTS else K.residual_and_weight_ab
    return kernel(
        ref.points[lvl], ref.intensity[lvl], ref.variance[lvl], T, ab[0], ab[1], fx, fy, cx, cy, frame,
        cfg.sigma_i2, cfg.var_weight, cfg.huber_delta, float(lo), float(hi), buf,
    )


def track(ref: TrackingReference, frame_lv: list[np.ndarray], T_init,
          config: TrackerConfig | None = None, affine_init=(1.0, 0.0)) -> TrackResult:
    """Align a frame to a keyframe by coarse-to-fine Levenberg-Marquardt on SE(3).

    Parameters
    ----------
    ref : TrackingReference
        Keyframe points (:func:`make_reference`).
    frame_lv : list of (H_l, W_l, 3) float32
        The frame's levels (:func:`frame_levels`), same geometry as the keyframe's.
    T_init : (4, 4) float64
        Initial ``T_frame_ref``.
    config : TrackerConfig
    affine_init : (float, float)
        Initial gain and offset (``I_kf ~ a I_frame + b``); kept fixed when
        ``config.affine`` is off.

    Returns
    -------
    TrackResult
    """
    cfg = config or TrackerConfig()
    T = np.array(T_init, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"T_init must be a finite 4x4 transform; got shape {T.shape}")
    # keep the rotation exactly orthonormal (products of poses drift otherwise)
    u, _, vt = np.linalg.svd(T[:3, :3])
    T[:3, :3] = u @ vt
    T[3] = (0.0, 0.0, 0.0, 1.0)
    if len(frame_lv) <= cfg.max_level or len(ref.points) <= cfg.max_level:
        raise InputError(
            f"need pyramid levels up to {cfg.max_level}; got {len(frame_lv)} frame and "
            f"{len(ref.points)} reference levels"
        )
    for lvl in range(cfg.min_level, cfg.max_level + 1):
        if frame_lv[lvl].shape[:2] != tuple(ref.shapes[lvl]):
            raise InputError(
                f"frame level {lvl} has shape {frame_lv[lvl].shape[:2]}, keyframe {ref.shapes[lvl]}"
            )
    ab = (float(affine_init[0]), float(affine_init[1]))
    if not (np.isfinite(ab[0]) and np.isfinite(ab[1]) and ab[0] > 0):
        raise InputError(f"affine_init must be a finite gain > 0 and offset; got {affine_init!r}")
    npar = 8 if cfg.affine else 6
    res = TrackResult(T_frame_ref=T, ok=False, affine=ab)
    n_max = max(p.shape[0] for p in ref.points)
    buf = np.empty((max(n_max, 1), 8), np.float32)
    good = bad = 0
    usage = 0.0
    last_err = np.inf
    A = np.zeros((6, 6))
    n = 0
    for lvl in range(cfg.max_level, cfg.min_level - 1, -1):
        h, w = frame_lv[lvl].shape[:2]
        frame = frame_lv[lvl]
        n, err, good, bad, usage = _evaluate(ref, lvl, frame, T, ab, cfg, buf)
        if n < cfg.min_good_per_all_absmin * w * h:
            res.diverged = True
            res.T_frame_ref = T
            return res
        last_err = err / n
        lam = 0.0
        its = 0
        buf_is_T = True
        max_its = int(cfg.max_iterations[lvl])
        i = 0
        while i < max_its:
            A, b = K.accumulate_normal_equations_ab(buf, n)
            A_n, b = A[:npar, :npar], b[:npar]
            tries = 0
            while True:
                Al = A_n.copy()
                Al[np.diag_indices(npar)] *= 1.0 + lam
                try:
                    inc = np.linalg.solve(Al, -b)
                except np.linalg.LinAlgError:
                    inc = np.zeros(npar)
                tries += 1
                T_new = se3_exp(inc[:6]) @ T
                ab_new = (ab[0] + inc[6], ab[1] + inc[7]) if cfg.affine else ab
                if not ab_new[0] > 0.05:  # a gain must stay positive
                    ab_new = ab
                n_new, err_new, g_new, b_new, u_new = _evaluate(ref, lvl, frame, T_new, ab_new, cfg, buf)
                its += 1
                if n_new < cfg.min_good_per_all_absmin * w * h:
                    res.diverged = True
                    res.T_frame_ref = T
                    res.iterations[lvl] = its
                    return res
                err_new /= n_new
                if err_new < last_err:
                    T = T_new
                    ab = ab_new
                    buf_is_T = True
                    n, good, bad, usage = n_new, g_new, b_new, u_new
                    if err_new / last_err > cfg.convergence_eps:
                        i = max_its
                    last_err = err_new
                    lam = 0.0 if lam <= 0.2 else lam * cfg.lambda_success_fac
                    break
                # rejected: the buffers now hold T_new's values (as in LSD-SLAM, A and b are
                # kept; the buffers are refreshed when a step is accepted or the level ends)
                buf_is_T = False
                if not (inc @ inc > cfg.step_size_min):
                    i = max_its
                    break
                lam = 0.2 if lam == 0 else lam * cfg.lambda_fail_fac**tries
            i += 1
        res.iterations[lvl] = its
        if not buf_is_T:
            n, _, good, bad, usage = _evaluate(ref, lvl, frame, T, ab, cfg, buf)
    h, w = frame_lv[cfg.min_level].shape[:2]
    A, _ = K.accumulate_normal_equations_ab(buf, n)
    A = A[:6, :6]
    res.T_frame_ref = T
    res.affine = (float(ab[0]), float(ab[1]))
    res.good, res.bad = int(good), int(bad)
    res.good_per_all = good / float(w * h)
    res.good_per_good_bad = good / float(max(good + bad, 1))
    n_ref = max(ref.n_points(cfg.min_level), 1)
    res.usage = float(usage) / n_ref
    res.residual = float(last_err)
    res.hessian = A * n
    res.ok = bool(res.good_per_all > cfg.min_good_per_all and res.good_per_good_bad > cfg.min_good_per_good_bad)
    return res
