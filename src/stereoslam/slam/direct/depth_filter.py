"""Semi-dense inverse-depth filter of a keyframe (Engel et al. ICCV 2013; LSD-SLAM ``DepthMap``).

Every keyframe pixel with ``max 3x3 |grad| >= minUseGrad`` carries a Gaussian inverse-depth
hypothesis ``(idepth, var)`` with a validity counter. Hypotheses are

- created and refined by **static stereo** against the right image of a rectified rig
  (:func:`init_from_static_stereo`; the epipolar line is the image row, searched over
  ``[0, stereo_search_length]`` px) - this fixes the metric scale as in Stereo LSD-SLAM. By
  default (``DepthConfig.static_stereo = "rectified"``) the search is a zero-mean SSD patch
  match, coarse to fine, at full resolution with sub-pixel accuracy and a per-pixel variance,
  fused with the hypotheses propagated from the previous keyframe;
- or set from a given depth / disparity map (:func:`init_from_depth`,
  :func:`init_from_disparity`);
- refined by **temporal small-baseline stereo** against each later tracked frame
  (:func:`observe_frame`): search ``idepth +- 2 sigma`` along the epipolar line, variance from
  geometric and photometric disparity error, EKF update, validity counters;
- **propagated** into the next keyframe (:func:`propagate`) with variance scaled by
  ``(idepth_new / idepth_old)^4``; then smoothed and pruned by the 5x5 regularisation.

Only the keyframe's semi-dense candidates (:meth:`Frame.select`: enough gradient, neither
under- nor over-exposed) are visited, so every step costs in proportion to them, not to the
image. Simplification against LSD-SLAM (documented): each tracked frame is used for stereo as it
arrives (LSD-SLAM picks, per pixel, the oldest suitable frame of a queue); a pixel whose last
search segment was shorter than 3 px waits ``skip_frames`` frames (x3 below 1.5 px) for more
baseline, as LSD-SLAM's ``nextStereoFrameMinID``; hole filling is not done.

References
----------
.. [1] J. Engel, J. Sturm and D. Cremers, "Semi-Dense Visual Odometry for a Monocular Camera", ICCV
   2013: the inverse-depth hypotheses, their variance and the EKF update.
.. [2] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014, and its open-source ``DepthMap``, whose propagation, regularisation and frame-skip rules are followed.
.. [3] J. Engel, J. Stueckler and D. Cremers, "Large-Scale Direct SLAM with Stereo Cameras", IROS
   2015: static stereo against the right image, which fixes the scale.
"""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError
from stereoslam.slam.direct import _kernels as K
from stereoslam.slam.direct.config import DepthConfig
from stereoslam.slam.direct.keyframe import Frame, Keyframe

__all__ = [
    "init_from_static_stereo",
    "init_from_depth",
    "init_from_disparity",
    "observe_frame",
    "propagate",
    "regularize",
]

_STAT_NAMES = ("created", "updated", "failed", "inconsistent", "oob", "notfound", "skipped")


_SS_NAMES = ("created", "fused", "replaced", "failed")
#: ``DepthConfig.select_block = 0`` keeps one pixel per 2x2 cell in images wider than this
AUTO_BLOCK_WIDTH = 800


def _stats_dict(stats: np.ndarray, names=_STAT_NAMES) -> dict:
    return {k: int(v) for k, v in zip(names, stats, strict=True)}


def _block(kf: Keyframe, cfg: DepthConfig) -> int:
    if cfg.select_block > 0:
        return cfg.select_block
    return 2 if kf.frame.shape[1] > AUTO_BLOCK_WIDTH else 1


def selection(kf: Keyframe, cfg: DepthConfig):
    """The keyframe's semi-dense candidates ``(ys, xs, mask)`` (set on first use)."""
    if kf.sel is None:
        kf.sel = kf.frame.select(cfg.min_use_grad, cfg.exposure_limits, _block(kf, cfg))
    return kf.sel


def _observe(kf: Keyframe, other_img, T_other_kf, intr, cfg: DepthConfig, *, max_epl: float,
             tracking_residual: float, allow_create: bool, frame_id: float = 1e9,
             skip_inc: float = 0.0) -> dict:
    fx, fy, cx, cy = intr
    T = np.ascontiguousarray(T_other_kf, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"T_other_kf must be a finite 4x4 transform; got shape {T.shape}")
    other = np.ascontiguousarray(other_img, dtype=np.float32)
    if other.shape != kf.frame.shape:
        raise InputError(f"other image must have the keyframe's shape {kf.frame.shape}; got {other.shape}")
    stats = np.zeros(K.N_ST, np.int64)
    ys, xs, _ = selection(kf, cfg)
    K.observe_depth_list(
        kf.state, kf.frame.image, kf.frame.levels[0], kf.frame.maxgrad, other, T,  # levels[0]: (du, dv, I)
        fx, fy, cx, cy, cfg.min_use_grad, cfg.min_depth, cfg.max_var, cfg.epl_var_fac,
        max_epl, cfg.min_epl_length, cfg.max_error_stereo, cfg.min_distance_error,
        16.0, 0.25 * (1.0 + tracking_residual), cfg.subpixel, cfg.succ_var_inc,
        cfg.fail_var_inc, cfg.validity_inc, cfg.validity_dec, cfg.validity_initial,
        cfg.validity_max, cfg.validity_max_variable, allow_create, float(frame_id),
        float(skip_inc), stats, ys, xs,
    )
    kf.invalidate_reference()
    return _stats_dict(stats)


def regularize(kf: Keyframe, cfg: DepthConfig, remove_occlusions: bool = False) -> int:
    """5x5 inverse-variance smoothing and validity pruning; returns how many were removed."""
    ys, xs, _ = selection(kf, cfg)
    # one pixel per b x b cell has about 1/b of the neighbours within the 5x5 window along an edge
    keep = cfg.val_sum_min_keep / _block(kf, cfg)
    vstats = np.zeros(2)
    removed = K.regularize_depth_list(kf.state, ys, xs, keep, cfg.reg_dist_var, remove_occlusions, vstats)
    kf.invalidate_reference()
    kf._stats = (int(vstats[0]), float(vstats[1]))  # what Keyframe._valid_stats would read back
    return int(removed)


def init_from_static_stereo(kf: Keyframe, T_right_left, intr, cfg: DepthConfig | None = None, *,
                            doffs: float = 0.0) -> dict:
    """Create / refine hypotheses from the keyframe's right image (static stereo).

    Parameters
    ----------
    kf : Keyframe
        Its ``frame.right`` must be set (rectified right image).
    T_right_left : (4, 4) float64
        The rig's extrinsics (``(-B, 0, 0)`` translation for a rectified rig).
    intr : (fx, fy, cx, cy)
        Level-0 intrinsics.
    cfg : DepthConfig
    doffs : float
        Disparity offset (px) of the rectified pair, ``idepth = (d + doffs) / (f B)`` (the rig's
        :attr:`StereoRig.doffs` plus any self-calibrated correction); "rectified" static stereo
        only. The measured disparities ``d`` (NaN where none) are kept as ``kf.static_disp``,
        aligned with :func:`selection`.

    Returns
    -------
    dict
        Outcome counts of the last pass plus ``"valid"`` (hypotheses after regularisation).
    """
    cfg = cfg or DepthConfig()
    if kf.frame.right is None:
        raise InputError("static stereo needs the keyframe's right image; the frame has none")
    T = np.asarray(T_right_left, dtype=np.float64)
    rectified = (T.shape == (4, 4) and np.allclose(T[:3, :3], np.eye(3), atol=1e-9)
                 and abs(T[1, 3]) < 1e-9 and abs(T[2, 3]) < 1e-9 and T[0, 3] < 0)
    if cfg.static_stereo == "rectified" and rectified and len(kf.frame.levels) > 1:
        fx = intr[0]
        ys, xs, _ = selection(kf, cfg)
        stats = np.zeros(K.N_SS, np.int64)
        disp = np.empty(len(ys), np.float32)
        K.static_stereo_rectified(
            kf.state, ys, xs, kf.frame.image, kf.frame.right, kf.frame.image_level1,
            kf.frame.right_level1, kf.frame.levels[0][..., 0], float(fx * -T[0, 3]),
            float(cfg.stereo_search_length), 16.0, cfg.stereo_uniqueness, cfg.max_var, cfg.validity_initial,
            cfg.validity_inc, cfg.validity_max + cfg.validity_max_variable, stats, float(doffs), disp)
        kf.static_disp = disp
        kf.invalidate_reference()
        regularize(kf, cfg)
        st = _stats_dict(stats, _SS_NAMES)
        st["valid"] = kf.n_valid
        return st
    st = {}
    for _ in range(int(cfg.stereo_passes)):
        st = _observe(kf, kf.frame.right, T_right_left, intr, cfg, max_epl=cfg.stereo_search_length,
                      tracking_residual=0.0, allow_create=True)
        regularize(kf, cfg)
    st["valid"] = kf.n_valid
    return st


def _set_hypotheses(kf: Keyframe, idepth, var, cfg: DepthConfig, validity: float) -> int:
    sel = np.isfinite(idepth) & (idepth > 0) & (selection(kf, cfg)[2] > 0)
    s = kf.state
    s[...] = 0
    s[..., K.S_IDEPTH] = np.where(sel, idepth, 0)
    s[..., K.S_IDEPTH_S] = s[..., K.S_IDEPTH]
    s[..., K.S_VAR] = np.where(sel, var, 0)
    s[..., K.S_VAR_S] = s[..., K.S_VAR]
    s[..., K.S_VALIDITY] = np.where(sel, validity, 0)
    s[..., K.S_VALID] = sel
    kf.invalidate_reference()
    return int(sel.sum())


def init_from_depth(kf: Keyframe, depth, cfg: DepthConfig | None = None, variance: float | None = None) -> int:
    """Set hypotheses from a depth map (e.g. ground truth) at the semi-dense pixels.

    Parameters
    ----------
    depth : (H, W) float
        z-depth in metres of the keyframe's left camera, NaN / <= 0 unknown.
    variance : float, optional
        Inverse-depth variance given to every pixel (default ``cfg.init_variance_gt``).

    Returns
    -------
    int
        Number of hypotheses set.
    """
    cfg = cfg or DepthConfig()
    depth = np.asarray(depth, dtype=np.float64)
    if depth.shape != kf.frame.shape:
        raise InputError(f"depth must have the keyframe's shape {kf.frame.shape}; got {depth.shape}")
    with np.errstate(divide="ignore", invalid="ignore"):
        idepth = np.where(depth > 0, 1.0 / depth, np.nan)
    return _set_hypotheses(kf, idepth, cfg.init_variance_gt if variance is None else variance, cfg, 20.0)


def init_from_disparity(kf: Keyframe, disparity, f: float, baseline: float, cfg: DepthConfig | None = None,
                        *, doffs: float = 0.0) -> int:
    """Set hypotheses from a dense disparity map (``idepth = (d + doffs) / (f B)``).

    The inverse-depth variance is ``(disparity_sigma / (f B))^2``.

    Parameters
    ----------
    disparity : (H, W) float32
        Left-referenced disparity in pixels, NaN invalid.
    f, baseline : float
        Focal length (px) and baseline (m) of the rectified rig.
    cfg : DepthConfig, optional
    doffs : float
        The rig's disparity offset (:attr:`StereoRig.doffs`, pixels); 0 for equal principal points.

    Returns
    -------
    int
        Number of hypotheses set.
    """
    cfg = cfg or DepthConfig()
    d = np.asarray(disparity, dtype=np.float64) + doffs
    if d.shape != kf.frame.shape:
        raise InputError(f"disparity must have the keyframe's shape {kf.frame.shape}; got {d.shape}")
    if f <= 0 or baseline <= 0:
        raise InputError(f"f and baseline must be positive; got {f}, {baseline}")
    fb = f * baseline
    idepth = np.where(d > 0, d / fb, np.nan)
    return _set_hypotheses(kf, idepth, (cfg.disparity_sigma / fb) ** 2, cfg, 20.0)


def observe_frame(kf: Keyframe, frame: Frame, T_frame_kf, intr, cfg: DepthConfig | None = None,
                  tracking_residual: float = 0.0, affine=(1.0, 0.0)) -> dict:
    """Temporal stereo: update the keyframe's hypotheses with a tracked frame.

    Parameters
    ----------
    kf : Keyframe
    frame : Frame
        A frame tracked against ``kf``.
    T_frame_kf : (4, 4) float64
        Its tracked pose (takes keyframe points into the frame).
    intr : (fx, fy, cx, cy)
    tracking_residual : float
        The tracker's mean weighted residual; scales the geometric error
        (``0.25 (1 + residual)``).
    affine : (float, float)
        The frame's brightness relative to the keyframe, ``I_kf ~ a I_frame + b`` (from the
        tracker): the frame is compared as ``a I_frame + b``.

    Returns
    -------
    dict
        Outcome counts (created, updated, failed, inconsistent, oob, notfound, skipped).
    """
    cfg = cfg or DepthConfig()
    img = _corrected(frame.image, affine)
    st = _observe(kf, img, T_frame_kf, intr, cfg, max_epl=cfg.max_epl_length,
                  tracking_residual=tracking_residual, allow_create=True,
                  frame_id=frame.index, skip_inc=cfg.skip_frames)
    regularize(kf, cfg)
    return st


def _corrected(img, affine):
    a, b = float(affine[0]), float(affine[1])
    if a == 1.0 and b == 0.0:
        return img
    return (img * np.float32(a) + np.float32(b)).astype(np.float32)


def propagate(old: Keyframe, new: Keyframe, T_new_old, intr, cfg: DepthConfig | None = None,
              affine=(1.0, 0.0)) -> int:
    """Propagate ``old``'s hypotheses into ``new`` (replacing its state).

    Parameters
    ----------
    T_new_old : (4, 4) float64
        Takes points of the old keyframe's camera into the new one's.
    affine : (float, float)
        The new keyframe's brightness relative to the old, ``I_old ~ a I_new + b``, for the
        colour check of each propagated point.

    Returns
    -------
    int
        Hypotheses in ``new`` after propagation and occlusion-removing regularisation.
    """
    cfg = cfg or DepthConfig()
    fx, fy, cx, cy = intr
    T = np.ascontiguousarray(T_new_old, dtype=np.float64)
    if T.shape != (4, 4):
        raise InputError(f"T_new_old must be 4x4; got {T.shape}")
    ys, xs, _ = selection(old, cfg)
    new_mask = selection(new, cfg)[2]
    new.state = K.propagate_depth_list(
        old.state, ys, xs, old.frame.image, _corrected(new.frame.image, affine), new.frame.maxgrad, new_mask,
        T, fx, fy, cx, cy, cfg.min_use_grad, cfg.validity_max, cfg.validity_max_variable, _block(new, cfg),
    )
    regularize(new, cfg, remove_occlusions=True)
    return new.n_valid
