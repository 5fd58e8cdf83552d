"""numba kernels of the semi-dense direct VO/SLAM (after LSD-SLAM and Boikos and Bouganis,
"Semi-Dense SLAM on an FPGA SoC", FPL 2016).

Tracking kernels, structured as Boikos and Bouganis's two FPGA units:

- :func:`residual_and_weight` - the "Residual and Weight Calculation Unit": re-projects the
  keyframe's reference points with the current pose estimate, interpolates intensity and
  gradient in the tracked frame, forms the photometric residual, the good/bad pixel quality
  heuristic and the variance-normalised Huber weight, and writes the per-point buffers
  ``(x', y', z', r, fx*dI/du, fy*dI/dv, w)``. Points are streamed in bursts of 50, as the
  accelerator does.
- :func:`accumulate_normal_equations` - the "Jacobian Update Unit": per buffered point the 6
  Jacobian entries (Boikos and Bouganis's J(1)..J(6), LSD-SLAM's ``calculateWarpUpdate``) and the sums
  ``A += w J J^T``, ``b -= w r J``.

Mapping kernels (LSD-SLAM ``DepthMap.cpp``): epipolar line stereo with geometric and
photometric variance (:func:`observe_depth`), inverse-depth propagation into a new keyframe
(:func:`propagate_depth`), regularisation (:func:`regularize_depth`) and the inverse-variance
weighted inverse-depth pyramid (:func:`downsample_idepth`).

All images are float32 ``(H, W)``; tracking frames are ``(H, W, 3)`` float32 holding
``(dI/du, dI/dv, I)`` per pixel so that one bilinear interpolation fetches all three values.

The per-pixel mapping kernels (depth observation, regularisation, propagation's warp, static
stereo by bands of rows, pixel selection) and the tracking residual of large levels
(:func:`residual_and_weight_ab_par`) run their pixels in parallel (numba ``prange``); each is
written so that its result does not depend on the number of threads (a pixel writes only its own
state; counts, sums and scatters are done afterwards in list order).

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014.
.. [2] K. Boikos and C.-S. Bouganis, "Semi-Dense SLAM on an FPGA SoC", FPL 2016.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# LSD-SLAM settings.h constants
MAX_DIFF_CONSTANT = 40.0 * 40.0
MAX_DIFF_GRAD_MULT = 0.5 * 0.5
BATCH = 50  # Boikos and Bouganis: points per burst transfer
PAR_MIN_POINTS = 8192  # tracking levels with fewer points run the serial residual kernel

# depth map state layout: one (H, W, 7) float32 array per keyframe
S_IDEPTH = 0
S_VAR = 1
S_IDEPTH_S = 2  # smoothed
S_VAR_S = 3
S_VALIDITY = 4
S_VALID = 5  # 1.0 valid, 0.0 invalid
S_BLACK = 6  # blacklist counter (starts at 0, ignored below MIN_BLACKLIST)
S_NEXT = 7  # first frame id at which the pixel is observed again (LSD nextStereoFrameMinID)
N_STATE = 8

# observe_depth status codes per pixel (stats array index)
ST_CREATED = 0
ST_UPDATED = 1
ST_FAILED = 2
ST_INCONSISTENT = 3
ST_OOB = 4
ST_NOTFOUND = 5
ST_SKIPPED = 6
N_ST = 7


@njit(cache=True, inline="always")
def _interp(img, x, y):
    h, w = img.shape
    ix = int(np.floor(x))
    iy = int(np.floor(y))
    if ix < 0:
        ix = 0
    if iy < 0:
        iy = 0
    if ix > w - 2:
        ix = w - 2
    if iy > h - 2:
        iy = h - 2
    dx = x - ix
    dy = y - iy
    dxdy = dx * dy
    return (
        dxdy * img[iy + 1, ix + 1]
        + (dy - dxdy) * img[iy + 1, ix]
        + (dx - dxdy) * img[iy, ix + 1]
        + (1.0 - dx - dy + dxdy) * img[iy, ix]
    )


@njit(cache=True)
def _point_weight(buf, n, r, gx, gy, pz, wx, wy, wz, t0, t1, t2, fx, fy, s, sigma_i2, hub):
    """One tracked point's row ``buf[n, :7]`` (warped point, residual, focal-scaled gradient,
    weight) of :func:`residual_and_weight` and :func:`residual_and_weight_ab`.

    The weight is the inverse residual variance from photometric noise ``sigma_i2`` and the
    depth variance ``s`` (Engel et al. 2013, eq. 5) times the Huber weight at ``hub``.

    Returns
    -------
    good : int
        1 when the residual passes LSD-SLAM's ``isGood`` heuristic for the gradient, else 0.
    err : float
        The point's weighted squared residual.
    """
    good = 1 if r * r / (MAX_DIFF_CONSTANT + MAX_DIFF_GRAD_MULT * (gx * gx + gy * gy)) < 1.0 else 0
    d = 1.0 / pz
    g0 = (t0 * wz - t2 * wx) / (wz * wz * d)
    g1 = (t1 * wz - t2 * wy) / (wz * wz * d)
    fgx = fx * gx
    fgy = fy * gy
    drpdd = fgx * g0 + fgy * g1
    w_p = 1.0 / (sigma_i2 + s * drpdd * drpdd)
    wr = abs(r * np.sqrt(w_p))
    wh = 1.0 if wr < hub else hub / wr
    buf[n, 0] = wx
    buf[n, 1] = wy
    buf[n, 2] = wz
    buf[n, 3] = r
    buf[n, 4] = fgx
    buf[n, 5] = fgy
    buf[n, 6] = wh * w_p
    return good, wh * w_p * r * r


@njit(cache=True)
def residual_and_weight(points, ref_int, ref_var, T, fx, fy, cx, cy, frame,
                        sigma_i2, var_weight, huber_delta, buf):
    """Residuals, quality and weights of all reference points under pose ``T``.

    Parameters
    ----------
    points : (N, 3) float32
        Reference points in the keyframe camera frame (metres).
    ref_int, ref_var : (N,) float32
        Keyframe intensity and inverse-depth variance of each point.
    T : (4, 4) float64
        ``T_frame_kf``, the pose estimate.
    fx, fy, cx, cy : float
        Intrinsics of this pyramid level.
    frame : (H, W, 3) float32
        ``(dI/du, dI/dv, I)`` of the tracked frame at this level.
    sigma_i2 : float
        Photometric noise variance (LSD-SLAM ``cameraPixelNoise2`` = 16).
    var_weight : float
        Weight of the depth variance (LSD-SLAM ``var_weight`` = 1).
    huber_delta : float
        LSD-SLAM ``huber_d`` (3); the Huber threshold on the normalised residual is ``huber_d / 2``.
    buf : (N, 7) float32
        Output: rows ``(x', y', z', r, fx*gx, fy*gy, w)`` for the first ``n`` warped points.

    Returns
    -------
    n : int
        Points that warped inside the frame.
    err : float
        ``sum w_huber * w_p * r^2`` over them.
    good, bad : int
        Points passing / failing ``r^2 < 40^2 + 0.25 |grad|^2``.
    usage : float
        ``sum min(1, z_kf / z_frame)``: LSD-SLAM's point usage numerator.
    """
    n_pts = points.shape[0]
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    hub = 0.5 * huber_delta
    n = 0
    good = 0
    bad = 0
    usage = 0.0
    err = 0.0
    for b0 in range(0, n_pts, BATCH):
        b1 = min(b0 + BATCH, n_pts)
        for i in range(b0, b1):
            # gain 1 (exact) and no exposure limits: the plain photometric residual
            ok, pz, wx, wy, wz, val, gx, gy = _warp_sample_ab(points, i, T, 1.0, fx, fy, cx, cy, frame,
                                                              -np.inf, np.inf)
            if not ok:
                continue
            r = ref_int[i] - val
            g, e = _point_weight(buf, n, r, gx, gy, pz, wx, wy, wz, t0, t1, t2, fx, fy,
                                 var_weight * ref_var[i], sigma_i2, hub)
            good += g
            bad += 1 - g
            dc = pz / wz
            usage += dc if dc < 1.0 else 1.0
            err += e
            n += 1
    return n, err, good, bad, usage


@njit(cache=True)
def _normal_equations(buf, n, m):
    """``A = sum w J J^T / n`` and ``b = -sum w r J / n`` over the first ``n`` buffer rows, with
    ``J`` the 6 pose entries and, for ``m = 8``, the gain (``buf[k, 7]``) and offset (1) ones:
    the sums of :func:`accumulate_normal_equations` and :func:`accumulate_normal_equations_ab`."""
    A = np.zeros((m, m))
    b = np.zeros(m)
    J = np.zeros(m)
    for k in range(n):
        px = buf[k, 0]
        py = buf[k, 1]
        z = 1.0 / buf[k, 2]
        z2 = z * z
        r = buf[k, 3]
        gx = buf[k, 4]
        gy = buf[k, 5]
        wt = buf[k, 6]
        J[0] = z * gx
        J[1] = z * gy
        J[2] = -px * z2 * gx - py * z2 * gy
        J[3] = -px * py * z2 * gx - (1.0 + py * py * z2) * gy
        J[4] = (1.0 + px * px * z2) * gx + px * py * z2 * gy
        J[5] = -py * z * gx + px * z * gy
        if m == 8:
            J[6] = buf[k, 7]
            J[7] = 1.0
        for i in range(m):
            wi = wt * J[i]
            b[i] -= wi * r
            for j in range(i, m):
                A[i, j] += wi * J[j]
    for i in range(m):
        for j in range(i):
            A[i, j] = A[j, i]
    if n > 0:
        A /= n
        b /= n
    return A, b


@njit(cache=True)
def accumulate_normal_equations(buf, n):
    """Gauss-Newton system from the first ``n`` rows of ``buf`` (see :func:`residual_and_weight`).

    Per point, ``J = (gx/z, gy/z, -(x gx + y gy)/z^2, -xy gx/z^2 - (1 + y^2/z^2) gy,
    (1 + x^2/z^2) gx + xy gy/z^2, (-y gx + x gy)/z)`` is the derivative of the warped intensity
    with respect to a left-multiplied twist ``(v, w)``; the sums are ``A = sum w J J^T`` and
    ``b = -sum w r J`` (LSD-SLAM's sign), both divided by ``n``. The step is ``solve(A, -b)``.

    Returns
    -------
    A : (6, 6) float64
    b : (6,) float64
    """
    return _normal_equations(buf, n, 6)


@njit(cache=True)
def downsample_idepth(idepth, var):
    """Next pyramid level of an inverse-depth map by inverse-variance weighting of 2x2 blocks.

    ``idepth`` NaN / ``var <= 0`` mark invalid pixels. Output ``idepth = sum(id/var)/sum(1/var)``,
    ``var = 1/sum(1/var)`` over the valid pixels of each block (LSD-SLAM
    ``Frame::buildIDepthAndIDepthVar``), NaN / 0 where a block has none.
    """
    h2 = idepth.shape[0] // 2
    w2 = idepth.shape[1] // 2
    out_id = np.full((h2, w2), np.nan, np.float32)
    out_var = np.zeros((h2, w2), np.float32)
    for y in range(h2):
        for x in range(w2):
            s_id = 0.0
            s_iv = 0.0
            for dy in range(2):
                for dx in range(2):
                    d = idepth[2 * y + dy, 2 * x + dx]
                    vv = var[2 * y + dy, 2 * x + dx]
                    if d == d and vv > 0:
                        s_id += d / vv
                        s_iv += 1.0 / vv
            if s_iv > 0:
                out_id[y, x] = s_id / s_iv
                out_var[y, x] = 1.0 / s_iv
    return out_id, out_var


@njit(cache=True)
def level_points(idepth, var, img, fx, fy, cx, cy):
    """Reference points of one pyramid level: every pixel with a finite inverse depth.

    Parameters
    ----------
    idepth, var : (H, W) float32
        Inverse depth (NaN invalid) and its variance at this level.
    img : (H, W, 3) float32
        ``(dI/du, dI/dv, I)`` of the keyframe at this level.

    Returns
    -------
    points : (N, 3) float32
        ``((u - cx)/fx z, (v - cy)/fy z, z)`` with ``z = 1 / idepth``, in row-major pixel order.
    intensity, variance : (N,) float32
    """
    h, w = idepth.shape
    n = 0
    for y in range(h):
        for x in range(w):
            if idepth[y, x] == idepth[y, x]:
                n += 1
    pts = np.empty((n, 3), np.float32)
    inten = np.empty(n, np.float32)
    vv = np.empty(n, np.float32)
    k = 0
    for y in range(h):
        for x in range(w):
            d = idepth[y, x]
            if d == d:
                z = 1.0 / d
                pts[k, 0] = (x - cx) / fx * z
                pts[k, 1] = (y - cy) / fy * z
                pts[k, 2] = z
                inten[k] = img[y, x, 2]
                vv[k] = var[y, x]
                k += 1
    return pts, inten, vv


@njit(cache=True)
def state_idepth(state):
    """Smoothed inverse depth (NaN invalid) and variance (0 invalid) of a depth state."""
    h, w = state.shape[0], state.shape[1]
    idepth = np.full((h, w), np.nan, np.float32)
    var = np.zeros((h, w), np.float32)
    for y in range(h):
        for x in range(w):
            if state[y, x, S_VALID] > 0.5 and state[y, x, S_IDEPTH_S] > 0 and state[y, x, S_VAR_S] > 0:
                idepth[y, x] = state[y, x, S_IDEPTH_S]
                var[y, x] = state[y, x, S_VAR_S]
    return idepth, var


# ----------------------------------------------------------------------------- line stereo


@njit(cache=True)
def line_stereo(u, v, epxn, epyn, min_idepth, prior_idepth, max_idepth,
                kf_img, kf_grad, other_img, KR, Kt, R, t, fx, fy, cx, cy,
                max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
                sigma_i2, tracking_err_fac, subpixel):
    """LSD-SLAM ``doLineStereo``: search the epipolar line of keyframe pixel ``(u, v)``.

    Five samples spaced one pixel along the keyframe epipolar direction ``(epxn, epyn)`` are
    compared by SSD with five samples along the epipolar segment in ``other_img`` that spans
    the inverse depths ``[min_idepth, max_idepth]`` (cropped to ``max_epl_length`` px from the
    far end, padded to ``min_epl_length``), stepping one pixel from the far end.

    ``KR = K R``, ``Kt = K t`` with ``(R, t) = T_other_kf``.

    Returns
    -------
    code : float
        ``>= 0`` the matching SSD on success; -1 out of bounds, -2 ambiguous/negative,
        -3 error too large, -4 arithmetic failure.
    idepth : float
        Keyframe inverse depth of the match.
    var : float
        Its variance: ``alpha^2 (disc + geo + photo)``, with the discretisation term
        ``0.05`` (subpixel) or ``0.5`` px^2, the geometric disparity error
        ``tracking_err_fac^2 |g|^2 / (g . ep)^2`` and the photometric one
        ``4 sigma_i2 / |grad along line|^2``.
    epl_length : float
        Length of the searched segment before cropping (pixels).
    """
    h, w = other_img.shape
    fxi = 1.0 / fx
    fyi = 1.0 / fy
    cxi = -cx / fx
    cyi = -cy / fy
    kx = fxi * u + cxi
    ky = fyi * v + cyi
    pinf0 = KR[0, 0] * kx + KR[0, 1] * ky + KR[0, 2]
    pinf1 = KR[1, 0] * kx + KR[1, 1] * ky + KR[1, 2]
    pinf2 = KR[2, 0] * kx + KR[2, 1] * ky + KR[2, 2]
    preal2 = pinf2 / prior_idepth + Kt[2]
    rescale = preal2 * prior_idepth
    first_x = u - 2 * epxn * rescale
    first_y = v - 2 * epyn * rescale
    last_x = u + 2 * epxn * rescale
    last_y = v + 2 * epyn * rescale
    if (first_x <= 0 or first_x >= w - 2 or first_y <= 0 or first_y >= h - 2
            or last_x <= 0 or last_x >= w - 2 or last_y <= 0 or last_y >= h - 2):
        return -1.0, 0.0, 0.0, 0.0
    if not (rescale > 0.7 and rescale < 1.4):
        return -1.0, 0.0, 0.0, 0.0
    rv_p1 = _interp(kf_img, u + epxn * rescale, v + epyn * rescale)
    rv_m1 = _interp(kf_img, u - epxn * rescale, v - epyn * rescale)
    rv = _interp(kf_img, u, v)
    rv_m2 = _interp(kf_img, u - 2 * epxn * rescale, v - 2 * epyn * rescale)
    rv_p2 = _interp(kf_img, u + 2 * epxn * rescale, v + 2 * epyn * rescale)

    pc0 = pinf0 + Kt[0] * max_idepth
    pc1 = pinf1 + Kt[1] * max_idepth
    pc2 = pinf2 + Kt[2] * max_idepth
    if pc2 < 0.001:
        max_idepth = (0.001 - pinf2) / Kt[2]
        pc0 = pinf0 + Kt[0] * max_idepth
        pc1 = pinf1 + Kt[1] * max_idepth
        pc2 = pinf2 + Kt[2] * max_idepth
    pcx = pc0 / pc2
    pcy = pc1 / pc2
    pf0 = pinf0 + Kt[0] * min_idepth
    pf1 = pinf1 + Kt[1] * min_idepth
    pf2 = pinf2 + Kt[2] * min_idepth
    if pf2 < 0.001 or max_idepth < min_idepth:
        return -1.0, 0.0, 0.0, 0.0
    pfx = pf0 / pf2
    pfy = pf1 / pf2
    if not (np.isfinite(pfx) and np.isfinite(pcx) and np.isfinite(pfy) and np.isfinite(pcy)):
        return -4.0, 0.0, 0.0, 0.0
    incx = pcx - pfx
    incy = pcy - pfy
    epl_length = np.sqrt(incx * incx + incy * incy)
    if not (epl_length > 0) or not np.isfinite(epl_length):
        return -4.0, 0.0, 0.0, 0.0
    if epl_length > max_epl_length:
        pcx = pfx + incx * max_epl_length / epl_length
        pcy = pfy + incy * max_epl_length / epl_length
    incx /= epl_length
    incy /= epl_length
    pfx -= incx
    pfy -= incy
    pcx += incx
    pcy += incy
    if epl_length < min_epl_length:
        pad = (min_epl_length - epl_length) / 2.0
        pfx -= incx * pad
        pfy -= incy * pad
        pcx += incx * pad
        pcy += incy * pad
    border = 7.0  # SAMPLE_POINT_TO_BORDER
    if pfx <= border or pfx >= w - border or pfy <= border or pfy >= h - border:
        return -1.0, 0.0, 0.0, 0.0
    if pcx <= border or pcx >= w - border or pcy <= border or pcy >= h - border:
        # move the near end inside along the line, then require 8 px of segment
        if pcx <= border:
            k = (border - pcx) / incx
            pcx += k * incx
            pcy += k * incy
        elif pcx >= w - border:
            k = (w - border - pcx) / incx
            pcx += k * incx
            pcy += k * incy
        if pcy <= border:
            k = (border - pcy) / incy
            pcx += k * incx
            pcy += k * incy
        elif pcy >= h - border:
            k = (h - border - pcy) / incy
            pcx += k * incx
            pcy += k * incy
        fl = np.sqrt((pcx - pfx) ** 2 + (pcy - pfy) ** 2)
        if (pcx <= border or pcx >= w - border or pcy <= border or pcy >= h - border
                or fl < 8.0 or not np.isfinite(fl)):
            return -1.0, 0.0, 0.0, 0.0

    cpx = pfx
    cpy = pfy
    v_m2 = _interp(other_img, cpx - 2.0 * incx, cpy - 2.0 * incy)
    v_m1 = _interp(other_img, cpx - incx, cpy - incy)
    v_0 = _interp(other_img, cpx, cpy)
    v_p1 = _interp(other_img, cpx + incx, cpy + incy)
    n_steps = int(np.floor(np.sqrt((pcx - pfx) ** 2 + (pcy - pfy) ** 2))) + 1
    best_err = 1e30
    second_err = 1e30
    best_x = -1.0
    best_y = -1.0
    err_pre = np.nan
    err_post = np.nan
    diff_pre = np.nan
    diff_post = np.nan
    best_was_last = False
    ee_last = -1.0
    eA = np.full(5, np.nan)
    eB = np.full(5, np.nan)
    l_best = -1
    l_second = -1
    for loop in range(n_steps):
        v_p2 = _interp(other_img, cpx + 2 * incx, cpy + 2 * incy)
        ee = 0.0
        e = eA if loop % 2 == 0 else eB
        e[0] = v_p2 - rv_p2
        e[1] = v_p1 - rv_p1
        e[2] = v_0 - rv
        e[3] = v_m1 - rv_m1
        e[4] = v_m2 - rv_m2
        for q in range(5):
            ee += e[q] * e[q]
        if ee < best_err:
            second_err = best_err
            l_second = l_best
            best_err = ee
            l_best = loop
            err_pre = ee_last
            diff_pre = 0.0
            for q in range(5):
                diff_pre += eA[q] * eB[q]
            err_post = -1.0
            diff_post = -1.0
            best_x = cpx
            best_y = cpy
            best_was_last = True
        else:
            if best_was_last:
                err_post = ee
                diff_post = 0.0
                for q in range(5):
                    diff_post += eA[q] * eB[q]
                best_was_last = False
            if ee < second_err:
                second_err = ee
                l_second = loop
        ee_last = ee
        v_m2 = v_m1
        v_m1 = v_0
        v_0 = v_p1
        v_p1 = v_p2
        cpx += incx
        cpy += incy

    if best_err > 4.0 * max_error_stereo:
        return -3.0, 0.0, 0.0, epl_length
    if abs(l_best - l_second) > 1 and min_distance_error * best_err > second_err:
        return -2.0, 0.0, 0.0, epl_length

    did_subpixel = False
    if subpixel:
        g_pre_pre = -(err_pre - diff_pre)
        g_pre_this = best_err - diff_pre
        g_post_this = -(best_err - diff_post)
        g_post_post = err_post - diff_post
        interp_pre = False
        interp_post = False
        if err_pre < 0 or err_post < 0 or not (err_pre == err_pre) or not (err_post == err_post):
            pass
        elif (g_post_this < 0) != (g_pre_this < 0):
            pass
        elif (g_pre_pre < 0) != (g_pre_this < 0):
            if not ((g_post_post < 0) != (g_post_this < 0)):
                interp_pre = True
        elif (g_post_post < 0) != (g_post_this < 0):
            interp_post = True
        if interp_pre:
            d = g_pre_this / (g_pre_this - g_pre_pre)
            best_x -= d * incx
            best_y -= d * incy
            best_err = best_err - 2 * d * g_pre_this - (g_pre_pre - g_pre_this) * d * d
            did_subpixel = True
        elif interp_post:
            d = g_post_this / (g_post_this - g_post_post)
            best_x += d * incx
            best_y += d * incy
            best_err = best_err + 2 * d * g_post_this + (g_post_post - g_post_this) * d * d
            did_subpixel = True

    sample_dist = rescale
    gal = ((rv_p2 - rv_p1) ** 2 + (rv_p1 - rv) ** 2 + (rv - rv_m1) ** 2
           + (rv_m1 - rv_m2) ** 2) / (sample_dist * sample_dist)
    if best_err > max_error_stereo + np.sqrt(gal) * 20.0:
        return -3.0, 0.0, 0.0, epl_length

    # inverse depth in the keyframe from the match position in the other image
    if incx * incx > incy * incy:
        old_x = fxi * best_x + cxi
        nom = old_x * t[2] - t[0]
        dot0 = kx * R[0, 0] + ky * R[0, 1] + R[0, 2]
        dot2 = kx * R[2, 0] + ky * R[2, 1] + R[2, 2]
        idnew = (dot0 - old_x * dot2) / nom
        alpha = incx * fxi * (dot0 * t[2] - dot2 * t[0]) / (nom * nom)
    else:
        old_y = fyi * best_y + cyi
        nom = old_y * t[2] - t[1]
        dot1 = kx * R[1, 0] + ky * R[1, 1] + R[1, 2]
        dot2 = kx * R[2, 0] + ky * R[2, 1] + R[2, 2]
        idnew = (dot1 - old_y * dot2) / nom
        alpha = incy * fyi * (dot1 * t[2] - dot2 * t[1]) / (nom * nom)
    if not np.isfinite(idnew) or not np.isfinite(alpha):
        return -4.0, 0.0, 0.0, epl_length
    if idnew < 0:
        return -2.0, 0.0, 0.0, epl_length

    photo = 4.0 * sigma_i2 / (gal + 1e-10)
    gxi = _interp(kf_grad[:, :, 0], u, v)
    gyi = _interp(kf_grad[:, :, 1], u, v)
    geo = gxi * epxn + gyi * epyn + 1e-10
    geo = tracking_err_fac * tracking_err_fac * (gxi * gxi + gyi * gyi) / (geo * geo)
    disc = 0.05 if did_subpixel else 0.5
    var = alpha * alpha * (disc * sample_dist * sample_dist + geo + photo)
    return best_err, idnew, var, epl_length


@njit(cache=True)
def observe_depth(state, kf_img, kf_grad, kf_maxgrad, other_img, T_other_kf,
                  fx, fy, cx, cy, min_use_grad, min_depth, max_var, epl_var_fac,
                  max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
                  sigma_i2, tracking_err_fac, subpixel, succ_var_inc, fail_var_inc,
                  validity_inc, validity_dec, validity_initial, validity_max,
                  validity_max_variable, allow_create, frame_id, skip_inc, stats):
    """:func:`observe_depth_list` over every pixel at least 3 from the border (the
    whole-image form)."""
    h, w = kf_img.shape
    m = max(h - 6, 0) * max(w - 6, 0)
    ys = np.empty(m, np.int32)
    xs = np.empty(m, np.int32)
    k = 0
    for y in range(3, h - 3):
        for x in range(3, w - 3):
            ys[k] = y
            xs[k] = x
            k += 1
    observe_depth_list(state, kf_img, kf_grad, kf_maxgrad, other_img, T_other_kf,
                       fx, fy, cx, cy, min_use_grad, min_depth, max_var, epl_var_fac,
                       max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
                       sigma_i2, tracking_err_fac, subpixel, succ_var_inc, fail_var_inc,
                       validity_inc, validity_dec, validity_initial, validity_max,
                       validity_max_variable, allow_create, frame_id, skip_inc, stats, ys, xs)


@njit(cache=True, parallel=True)
def observe_depth_list(state, kf_img, kf_grad, kf_maxgrad, other_img, T_other_kf,
                       fx, fy, cx, cy, min_use_grad, min_depth, max_var, epl_var_fac,
                       max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
                       sigma_i2, tracking_err_fac, subpixel, succ_var_inc, fail_var_inc,
                       validity_inc, validity_dec, validity_initial, validity_max,
                       validity_max_variable, allow_create, frame_id, skip_inc, stats, ys, xs):
    """One depth-filter observation of every keyframe pixel against ``other_img``.

    LSD-SLAM ``observeDepthRow`` / ``observeDepthCreate`` / ``observeDepthUpdate``: pixels with
    ``max 3x3 |grad| >= min_use_grad`` and a usable epipolar line (length >= 1 px, gradient
    along it >= 2, angle to the gradient >= acos(0.3)) either get a new hypothesis from a search
    over ``[0, 1/min_depth]`` or refine theirs within ``idepth_s +- epl_var_fac * sigma_s``
    by an EKF update (variance first inflated by ``succ_var_inc``), with validity counters and
    variance inflation (``fail_var_inc``) on failure. As LSD-SLAM, a successful update whose
    search segment was shorter than ``min_epl_length`` (too little baseline yet) is not tried
    again before frame ``frame_id + skip_inc`` (x3 when shorter than half of it). ``state`` is
    updated in place; ``stats`` (int64, ``N_ST``) counts the outcomes.
    """
    h, w = kf_img.shape
    R = T_other_kf[:3, :3].copy()
    t = T_other_kf[:3, 3].copy()
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    KR = K @ R
    Kt = K @ t
    # camera centre of the other view in the keyframe frame: -R^T t
    tt0 = -(R[0, 0] * t[0] + R[1, 0] * t[1] + R[2, 0] * t[2])
    tt1 = -(R[0, 1] * t[0] + R[1, 1] * t[1] + R[2, 1] * t[2])
    tt2 = -(R[0, 2] * t[0] + R[1, 2] * t[1] + R[2, 2] * t[2])
    n = ys.shape[0]
    codes = np.empty(n, np.int8)
    # every pixel reads and writes only its own state: the pixels are independent
    for k in prange(n):
        y = ys[k]
        x = xs[k]
        codes[k] = -1
        if y < 3 or y >= h - 3 or x < 3 or x >= w - 3:
            continue
        has = state[y, x, S_VALID] > 0.5
        mg = kf_maxgrad[y, x]
        if has and mg < min_use_grad:
            state[y, x, S_VALID] = 0.0
            continue
        if mg < min_use_grad or state[y, x, S_BLACK] < -1.0:
            continue
        if not has and not allow_create:
            continue
        if has and frame_id < state[y, x, S_NEXT]:
            codes[k] = ST_SKIPPED
            continue
        # ---- make and check the epipolar line (makeAndCheckEPL)
        epx = -fx * tt0 + tt2 * (x - cx)
        epy = -fy * tt1 + tt2 * (y - cy)
        epl2 = epx * epx + epy * epy
        if not (epl2 >= 1.0):
            codes[k] = ST_SKIPPED
            continue
        gx = kf_img[y, x + 1] - kf_img[y, x - 1]
        gy = kf_img[y + 1, x] - kf_img[y - 1, x]
        eg = gx * epx + gy * epy
        eg = eg * eg / epl2
        if eg < 4.0 or eg / (gx * gx + gy * gy) < 0.09:
            codes[k] = ST_SKIPPED
            continue
        fac = 1.0 / np.sqrt(epl2)
        epxn = epx * fac
        epyn = epy * fac
        if not has:
            code, rid, rvar, rlen = line_stereo(
                float(x), float(y), epxn, epyn, 0.0, 1.0, 1.0 / min_depth,
                kf_img, kf_grad, other_img, KR, Kt, R, t, fx, fy, cx, cy,
                max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
                sigma_i2, tracking_err_fac, subpixel)
            if code == -3.0 or code == -2.0:
                state[y, x, S_BLACK] -= 1.0
            if code < 0 or rvar > max_var:
                codes[k] = ST_FAILED
                continue
            rid = max(rid, 1e-10)
            state[y, x, S_IDEPTH] = rid
            state[y, x, S_VAR] = rvar
            state[y, x, S_IDEPTH_S] = rid
            state[y, x, S_VAR_S] = rvar
            state[y, x, S_VALIDITY] = validity_initial
            state[y, x, S_VALID] = 1.0
            codes[k] = ST_CREATED
            continue
        ids = state[y, x, S_IDEPTH_S]
        sv = np.sqrt(state[y, x, S_VAR_S])
        mn = ids - sv * epl_var_fac
        mx = ids + sv * epl_var_fac
        if mn < 0:
            mn = 0.0
        if mx > 1.0 / min_depth:
            mx = 1.0 / min_depth
        code, rid, rvar, rlen = line_stereo(
            float(x), float(y), epxn, epyn, mn, ids, mx,
            kf_img, kf_grad, other_img, KR, Kt, R, t, fx, fy, cx, cy,
            max_epl_length, min_epl_length, max_error_stereo, min_distance_error,
            sigma_i2, tracking_err_fac, subpixel)
        diff = rid - ids
        if code == -1.0:
            res = ST_OOB
        elif code == -2.0:
            res = ST_FAILED
            val = state[y, x, S_VALIDITY] - validity_dec
            state[y, x, S_VALIDITY] = val if val > 0 else 0.0
            state[y, x, S_NEXT] = 0.0
            state[y, x, S_VAR] *= fail_var_inc
            if state[y, x, S_VAR] > max_var:
                state[y, x, S_VALID] = 0.0
                state[y, x, S_BLACK] -= 1.0
        elif code == -3.0 or code == -4.0:
            res = ST_NOTFOUND
        elif diff * diff > rvar + state[y, x, S_VAR_S]:
            res = ST_INCONSISTENT
            state[y, x, S_VAR] *= fail_var_inc
            if state[y, x, S_VAR] > max_var:
                state[y, x, S_VALID] = 0.0
        else:
            res = ST_UPDATED
            id_var = state[y, x, S_VAR] * succ_var_inc
            wgt = rvar / (rvar + id_var)
            nid = (1.0 - wgt) * rid + wgt * state[y, x, S_IDEPTH]
            state[y, x, S_IDEPTH] = max(nid, 1e-10)
            id_var = id_var * wgt
            if id_var < state[y, x, S_VAR]:
                state[y, x, S_VAR] = id_var
            vmax = validity_max + mg * validity_max_variable / 255.0
            val = state[y, x, S_VALIDITY] + validity_inc
            state[y, x, S_VALIDITY] = val if val < vmax else vmax
            if skip_inc > 0 and rlen < min_epl_length:
                inc = skip_inc
                if rlen < 0.5 * min_epl_length:
                    inc *= 3.0
                state[y, x, S_NEXT] = frame_id + inc
        codes[k] = res
    for k in range(n):
        if codes[k] >= 0:
            stats[codes[k]] += 1


@njit(cache=True)
def _regularize_sums(src, y, x, reg_dist_var):
    """The 5x5 neighbourhood of valid pixel ``(x, y)`` that :func:`regularize_depth` and
    :func:`regularize_depth_list` share: the inverse-variance sums ``s = sum(d / var')`` and
    ``siv = sum(1 / var')`` (``var' = var_n + (dx^2 + dy^2) reg_dist_var``) and the validity sum
    over the agreeing neighbours (``diff^2 <= var_n + var``), and the counts of occluding
    (nearer, disagreeing) and agreeing neighbours."""
    d0 = src[y, x, S_IDEPTH]
    v0 = src[y, x, S_VAR]
    s = 0.0
    siv = 0.0
    val_sum = 0.0
    n_occ = 0
    n_not = 0
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            if src[y + dy, x + dx, S_VALID] < 0.5:
                continue
            d = src[y + dy, x + dx, S_IDEPTH]
            vv = src[y + dy, x + dx, S_VAR]
            diff = d - d0
            if diff * diff > vv + v0:
                if d > d0:
                    n_occ += 1
                continue
            val_sum += src[y + dy, x + dx, S_VALIDITY]
            n_not += 1
            iv = 1.0 / (vv + (dx * dx + dy * dy) * reg_dist_var)
            s += d * iv
            siv += iv
    return s, siv, val_sum, n_occ, n_not


@njit(cache=True)
def regularize_depth(state, validity_th, reg_dist_var, remove_occlusions):
    """LSD-SLAM ``regularizeDepthMap``: inverse-variance smoothing over 5x5 and removal.

    For each valid pixel, the neighbours within radius 2 whose inverse depth agrees
    (``diff^2 <= var_n + var``) are averaged with weights ``1/(var_n + (dx^2+dy^2) reg_dist_var)``
    into ``idepth_s`` / ``var_s``; a pixel whose agreeing neighbours' validity sums below
    ``validity_th`` is removed (and blacklisted once); with ``remove_occlusions`` a pixel with
    more occluding (nearer, disagreeing) than agreeing neighbours is removed.
    """
    h, w = state.shape[0], state.shape[1]
    src = state.copy()
    removed_rows = np.zeros(h, np.int64)
    for y in range(2, h - 2):
        for x in range(2, w - 2):
            if src[y, x, S_VALID] < 0.5:
                continue
            s, siv, val_sum, n_occ, n_not = _regularize_sums(src, y, x, reg_dist_var)
            if val_sum < validity_th:
                state[y, x, S_VALID] = 0.0
                state[y, x, S_BLACK] -= 1.0
                removed_rows[y] += 1
                continue
            if remove_occlusions and n_occ > n_not:
                state[y, x, S_VALID] = 0.0
                removed_rows[y] += 1
                continue
            state[y, x, S_IDEPTH_S] = max(s / siv, 1e-10)
            state[y, x, S_VAR_S] = 1.0 / siv
    return removed_rows.sum()


@njit(cache=True)
def _propagate_into(out, state, y, x, ny, nx, un, vn, nid, ids, old_img, new_img, new_maxgrad, min_use_grad,
                    validity_max, validity_max_variable):
    """One propagated hypothesis of old pixel ``(x, y)``, landing at ``(un, vn)`` -> pixel
    ``(nx, ny)`` with inverse depth ``nid`` (old ``ids``), written into ``out``: dropped when its
    colour or the destination's gradient disagree, else its variance scaled by
    ``(nid / ids)^4`` and fused with a consistent hypothesis there (the nearer one wins an
    inconsistent one). The step :func:`propagate_depth` and :func:`propagate_depth_list` share."""
    if _propagate_ok(y, x, ny, nx, un, vn, old_img, new_img, new_maxgrad, min_use_grad):
        _fuse_into(out, state, y, x, ny, nx, nid, ids, validity_max, validity_max_variable)


@njit(cache=True, inline="always")
def _propagate_ok(y, x, ny, nx, un, vn, old_img, new_img, new_maxgrad, min_use_grad):
    """Whether old pixel ``(x, y)`` landing at ``(un, vn)`` -> ``(nx, ny)`` is kept: its colour
    agrees and the destination has enough gradient (the first step of :func:`_propagate_into`)."""
    dest_grad = new_maxgrad[ny, nx]
    res = _interp(new_img, un, vn) - old_img[y, x]
    return not (res * res / (MAX_DIFF_CONSTANT + MAX_DIFF_GRAD_MULT * dest_grad * dest_grad) > 1.0
                or dest_grad < min_use_grad)


@njit(cache=True, inline="always")
def _fuse_into(out, state, y, x, ny, nx, nid, ids, validity_max, validity_max_variable):
    """The fusion step of :func:`_propagate_into` (the hypothesis passed :func:`_propagate_ok`)."""
    r4 = nid / ids
    r4 *= r4
    r4 *= r4
    nvar = r4 * state[y, x, S_VAR]
    if out[ny, nx, S_VALID] > 0.5:
        diff = out[ny, nx, S_IDEPTH] - nid
        if diff * diff > nvar + out[ny, nx, S_VAR]:
            if nid < out[ny, nx, S_IDEPTH]:
                return
            out[ny, nx, S_VALID] = 0.0
    if out[ny, nx, S_VALID] < 0.5:
        out[ny, nx, S_IDEPTH] = nid
        out[ny, nx, S_VAR] = nvar
        out[ny, nx, S_VALIDITY] = state[y, x, S_VALIDITY]
    else:
        ov = out[ny, nx, S_VAR]
        wgt = nvar / (ov + nvar)
        out[ny, nx, S_IDEPTH] = wgt * out[ny, nx, S_IDEPTH] + (1.0 - wgt) * nid
        out[ny, nx, S_VAR] = 1.0 / (1.0 / ov + 1.0 / nvar)
        mv = out[ny, nx, S_VALIDITY] + state[y, x, S_VALIDITY]
        lim = validity_max + validity_max_variable
        out[ny, nx, S_VALIDITY] = mv if mv < lim else lim
    out[ny, nx, S_VALID] = 1.0
    out[ny, nx, S_IDEPTH_S] = out[ny, nx, S_IDEPTH]
    out[ny, nx, S_VAR_S] = out[ny, nx, S_VAR]


@njit(cache=True, inline="always")
def _propagate_warp(state, y, x, h, w, T_new_old, fx, fy, cx, cy):
    """Old pixel ``(x, y)`` at its smoothed inverse depth moved by ``T_new_old``: ``(ok, u', v',
    new inverse depth)``; ``ok`` is False for an invalid pixel, a point behind the new camera or
    one landing within about 3 px of the border. The warp of :func:`propagate_depth` and
    :func:`propagate_depth_list`."""
    if state[y, x, S_VALID] < 0.5:
        return False, 0.0, 0.0, 0.0
    ids = state[y, x, S_IDEPTH_S]
    kx = (x * (1.0 / fx) + (-cx / fx)) / ids
    ky = (y * (1.0 / fy) + (-cy / fy)) / ids
    kz = 1.0 / ids
    R = T_new_old
    p0 = R[0, 0] * kx + R[0, 1] * ky + R[0, 2] * kz + R[0, 3]
    p1 = R[1, 0] * kx + R[1, 1] * ky + R[1, 2] * kz + R[1, 3]
    p2 = R[2, 0] * kx + R[2, 1] * ky + R[2, 2] * kz + R[2, 3]
    if p2 <= 1e-6:
        return False, 0.0, 0.0, 0.0
    nid = 1.0 / p2
    un = p0 * nid * fx + cx
    vn = p1 * nid * fy + cy
    if not (un > 2.1 and vn > 2.1 and un < w - 3.1 and vn < h - 3.1):
        return False, 0.0, 0.0, 0.0
    return True, un, vn, nid


@njit(cache=True)
def propagate_depth(state, old_img, new_img, new_maxgrad, T_new_old, fx, fy, cx, cy,
                    min_use_grad, validity_max, validity_max_variable):
    """LSD-SLAM ``propagateDepth``: forward-warp every valid hypothesis into a new keyframe.

    The point at ``idepth_s`` is moved by ``T_new_old``; it is dropped when it leaves the image,
    lands on a pixel with too little gradient, or its colour differs by more than
    ``sqrt(40^2 + 0.25 |grad|^2)``. The variance scales by ``(idepth_new / idepth_old)^4``;
    two hypotheses landing on one pixel are fused when consistent, else the nearer one wins.

    Returns
    -------
    (H, W, N_STATE) float32
        The new keyframe's state (blacklist counters zero).
    """
    h, w = old_img.shape
    out = np.zeros((h, w, N_STATE), np.float32)
    for y in range(h):
        for x in range(w):
            ok, un, vn, nid = _propagate_warp(state, y, x, h, w, T_new_old, fx, fy, cx, cy)
            if not ok:
                continue
            ids = state[y, x, S_IDEPTH_S]
            nx = int(un + 0.5)
            ny = int(vn + 0.5)
            _propagate_into(out, state, y, x, ny, nx, un, vn, nid, ids, old_img, new_img, new_maxgrad, min_use_grad,
                            validity_max, validity_max_variable)
    return out


# ----------------------------------------------------------------------------- semi-dense pixel lists
# The kernels below visit a list of selected pixels (``ys``, ``xs``, row-major order) instead of
# the whole image, so that keyframe creation, the depth update and regularisation cost in
# proportion to the semi-dense pixels. Their whole-image forms above are kept as the references
# they must equal (tests/slam/test_direct_kernels_lists.py).

# static_stereo_rectified outcome counts (stats array index)
SS_CREATED = 0
SS_FUSED = 1
SS_REPLACED = 2
SS_FAILED = 3
N_SS = 4
#: static_stereo_rectified: image rows per band (bands run in parallel; even, so that a level-1
#: row belongs to one band)
SS_BAND = 16


@njit(cache=True, parallel=True)
def select_pixels(maxgrad, img, grad, min_use_grad, i_lo, i_hi, border, block):
    """Semi-dense candidates: ``maxgrad >= min_use_grad`` and ``i_lo < img < i_hi`` (neither
    under- nor over-exposed), at least ``border`` pixels from the image edge; with
    ``block > 1`` only the one with the largest gradient ``|grad|`` of each ``block x block``
    cell of the image (cells aligned on multiples of ``block``; first in row-major order on ties).

    ``grad`` is ``(H, W, >= 2)`` with ``dI/du``, ``dI/dv`` in its first two channels (a
    :func:`tracking_level` array will do).

    Returns
    -------
    ys, xs : (N,) int32
        Row-major pixel list.
    mask : (H, W) uint8
        1 at the listed pixels.
    """
    h, w = img.shape
    mask = np.zeros((h, w), np.uint8)
    if block <= 1:
        for y in prange(border, h - border):
            for x in range(border, w - border):
                v = img[y, x]
                if maxgrad[y, x] >= min_use_grad and v > i_lo and v < i_hi:
                    mask[y, x] = 1
    else:
        # the cells of a row of cells are independent of the other rows
        for cy in prange((h + block - 1) // block):
            y0 = cy * block
            for x0 in range(0, w, block):
                by = -1
                bx = -1
                bg = -1.0
                for y in range(max(y0, border), min(y0 + block, h - border)):
                    for x in range(max(x0, border), min(x0 + block, w - border)):
                        v = img[y, x]
                        if maxgrad[y, x] >= min_use_grad and v > i_lo and v < i_hi:
                            g = grad[y, x, 0] * grad[y, x, 0] + grad[y, x, 1] * grad[y, x, 1]
                            if g > bg:
                                bg = g
                                by = y
                                bx = x
                if by >= 0:
                    mask[by, bx] = 1
    n = 0
    for y in range(border, h - border):
        for x in range(border, w - border):
            n += mask[y, x]
    ys = np.empty(n, np.int32)
    xs = np.empty(n, np.int32)
    k = 0
    for y in range(border, h - border):
        for x in range(border, w - border):
            if mask[y, x]:
                ys[k] = y
                xs[k] = x
                k += 1
    return ys, xs, mask


@njit(cache=True, inline="always")
def _zssd(L, R, y, x, d, rx, ry, sa, saa):
    """Zero-mean SSD of the ``(2rx+1) x (2ry+1)`` patch of ``L`` at ``(x, y)`` and of ``R`` at
    ``(x - d, y)``; ``sa``, ``saa`` are the sum and sum of squares of the ``L`` patch. The
    per-disparity definition: the searches run :func:`_zssd_range`, which the tests pin to it
    bit for bit."""
    sb = 0.0
    sbb = 0.0
    sab = 0.0
    for dy in range(-ry, ry + 1):
        for dx in range(-rx, rx + 1):
            a = np.float64(L[y + dy, x + dx])
            b = np.float64(R[y + dy, x + dx - d])
            sb += b
            sbb += b * b
            sab += a * b
    n = (2 * rx + 1) * (2 * ry + 1)
    return (saa - sa * sa / n) + (sbb - sb * sb / n) - 2.0 * (sab - sa * sb / n)


@njit(cache=True)
def box_sums(img, rx, ry):
    """Sum and sum of squares of the ``(2rx+1) x (2ry+1)`` patch around every pixel (zero
    where the patch leaves the image), float64 ``(H, W)`` each."""
    h, w = img.shape
    S = np.zeros((h, w))
    S2 = np.zeros((h, w))
    col = np.zeros(w)
    col2 = np.zeros(w)
    for y in range(ry, h - ry):
        for x in range(w):
            a = 0.0
            a2 = 0.0
            for dy in range(-ry, ry + 1):
                v = np.float64(img[y + dy, x])
                a += v
                a2 += v * v
            col[x] = a
            col2[x] = a2
        for x in range(rx, w - rx):
            a = 0.0
            a2 = 0.0
            for dx in range(-rx, rx + 1):
                a += col[x + dx]
                a2 += col2[x + dx]
            S[y, x] = a
            S2[y, x] = a2
    return S, S2


@njit(cache=True, inline="always")
def _zssd_pre(L, R, y, x, d, rx, ry, sa, saa, SB, SBB):
    """:func:`_zssd` with the ``R`` patch sums read from :func:`box_sums` ``SB``, ``SBB`` (the
    per-disparity definition of :func:`_zssd_pre_range`, which the coarse search runs)."""
    sab = 0.0
    for dy in range(-ry, ry + 1):
        for dx in range(-rx, rx + 1):
            sab += np.float64(L[y + dy, x + dx]) * np.float64(R[y + dy, x + dx - d])
    n = (2 * rx + 1) * (2 * ry + 1)
    sb = SB[y, x - d]
    return (saa - sa * sa / n) + (SBB[y, x - d] - sb * sb / n) - 2.0 * (sab - sa * sb / n)


@njit(cache=True, inline="always")
def _zssd_range(L, R, y, x, lo, hi, rx, ry, sa, saa, out, acc):
    """:func:`_zssd` of every disparity ``lo..hi`` into ``out[d - lo]``, the same values bit
    for bit: each disparity's sums add the same terms in the same (row, column) order, but the
    loop over the disparities is the inner one, over consecutive ``R`` pixels, so that it runs
    as vector code (one scalar chain of dependent additions per disparity before).
    ``acc`` (3, >= hi - lo + 1) float64 scratch; its entry ``j`` belongs to disparity ``hi - j``
    (``R`` read left to right)."""
    nd = hi - lo + 1
    sb = acc[0]
    sbb = acc[1]
    sab = acc[2]
    for j in range(nd):
        sb[j] = 0.0
        sbb[j] = 0.0
        sab[j] = 0.0
    for dy in range(-ry, ry + 1):
        row = R[y + dy]
        for dx in range(-rx, rx + 1):
            a = np.float64(L[y + dy, x + dx])
            seg = row[x + dx - hi : x + dx - hi + nd]
            for j in range(nd):
                b = np.float64(seg[j])
                sb[j] += b
                sbb[j] += b * b
                sab[j] += a * b
    n = (2 * rx + 1) * (2 * ry + 1)
    for j in range(nd):
        out[hi - lo - j] = (saa - sa * sa / n) + (sbb[j] - sb[j] * sb[j] / n) - 2.0 * (sab[j] - sa * sb[j] / n)


@njit(cache=True, inline="always")
def _zssd_pre_range(L, R, y, x, hi, rx, ry, sa, saa, SB, SBB, out, acc):
    """:func:`_zssd_pre` of every disparity ``0..hi`` into ``out[d]``, the same values bit for
    bit (the loop over the disparities innermost, as in :func:`_zssd_range`; ``acc``
    (>= hi + 1) float64 scratch, its entry ``j`` for disparity ``hi - j``)."""
    nd = hi + 1
    for j in range(nd):
        acc[j] = 0.0
    for dy in range(-ry, ry + 1):
        row = R[y + dy]
        for dx in range(-rx, rx + 1):
            a = np.float64(L[y + dy, x + dx])
            seg = row[x + dx - hi : x + dx - hi + nd]
            for j in range(nd):
                acc[j] += a * np.float64(seg[j])
    n = (2 * rx + 1) * (2 * ry + 1)
    for d in range(nd):
        sb = SB[y, x - d]
        out[d] = (saa - sa * sa / n) + (SBB[y, x - d] - sb * sb / n) - 2.0 * (acc[hi - d] - sa * sb / n)


@njit(cache=True, inline="always")
def _patch_sums(L, y, x, rx, ry):
    sa = 0.0
    saa = 0.0
    for dy in range(-ry, ry + 1):
        for dx in range(-rx, rx + 1):
            a = np.float64(L[y + dy, x + dx])
            sa += a
            saa += a * a
    return sa, saa


@njit(cache=True, parallel=True)
def static_stereo_rectified(state, ys, xs, L0, R0, L1, R1, gx0, fb, dmax0, sigma_i2,
                            uniqueness, max_var, validity_initial, validity_inc, validity_max,
                            stats, doff, disp_out):
    """Static stereo of a keyframe against the right image of a rectified rig, fused into
    its inverse-depth hypotheses (Engel, Stueckler and Cremers, IROS 2015).

    For each listed pixel ``(x, y)`` of level 0:

    0. a pixel with a (propagated) hypothesis first searches its ``+- 2 sigma + 1`` px (2 to 6
       px) at level 0 with the 7x3 patch below; only when that minimum is not interior does it
       go through steps 1-2. A pixel without one takes the lowest-variance hypothesis of its
       5x5 neighbourhood within its band of ``SS_BAND`` image rows (propagated, or just
       created by this pass in row-major order) as that prior: depth is smooth almost
       everywhere, so most pixels skip the full search. The bands are independent (a pixel
       reads and writes the state of its own band only, and the level-1 pixels of its rows),
       so they run in parallel with a result that does not depend on the threads;
    1. coarse search at level 1 (``L1``, ``R1``, half resolution; shared by the 2x2 level-0
       pixels of a level-1 pixel): zero-mean SSD of a 5x5 patch over the integer disparities
       ``[0, dmax0 / 2]``; rejected unless the best non-adjacent other disparity costs at least
       ``uniqueness`` times the best;
    2. fine search at level 0: zero-mean SSD of a 7x3 patch over ``2 d1 +- 3``; the minimum
       must be interior, and a parabola through it and its neighbours gives the sub-pixel
       disparity ``d``;
    3. variance of ``d``: ``0.05 + 2 sigma_i2 / sum(gx^2)`` px^2 (discretisation plus the
       photometric error of the 7x3 patch, ``gx`` the central-difference gradient), hence
       inverse depth ``(d + doff) / fb`` with variance ``var_d / fb^2`` (``doff`` the rig's
       disparity offset, pixels: right ``cx`` minus left, 0 for equal principal points);
    4. fusion: a pixel without hypothesis gets this one (validity ``validity_initial``); one
       whose hypothesis agrees (``diff^2 <= var + var_prior``) gets the EKF product of both
       (validity ``+ validity_inc``, at most ``validity_max``); a disagreeing one is replaced by
       the static observation (static stereo over a known baseline beats the propagated
       temporal estimate); a pixel where stereo fails keeps what it had.

    ``state`` is updated in place (smoothed channels set equal to the raw ones; regularise
    afterwards); ``stats`` (int64, ``N_SS``) counts created / fused / replaced / failed;
    ``disp_out`` (float32, ``len(ys)``) receives each listed pixel's measured disparity ``d``
    (before ``doff``; NaN where stereo failed), the raw static-stereo observation that the
    disparity-offset self-calibration compares across keyframes.
    """
    h1, w1 = L1.shape
    n = ys.shape[0]
    memo = np.full((h1, w1), -2, np.int32)
    SB1, SBB1 = box_sums(R1, 2, 2)
    dmax1 = int(dmax0 // 2)
    # the list is row-major: band b (rows [b SS_BAND, (b + 1) SS_BAND)) is ys[start[b]:start[b + 1]]
    n_bands = (L0.shape[0] + SS_BAND - 1) // SS_BAND
    start = np.zeros(n_bands + 1, np.int64)
    for k in range(n):
        start[min(max(ys[k] // SS_BAND, 0), n_bands - 1) + 1] += 1
    for b in range(n_bands):
        start[b + 1] += start[b]
    codes = np.empty(n, np.int8)
    for b in prange(n_bands):
        cost = np.empty(dmax1 + 2)
        fcost = np.empty(16)
        acc = np.empty((3, max(dmax1 + 2, 16)))  # the searches' per-disparity sums
        for k in range(start[b], start[b + 1]):
            y = ys[k]
            x = xs[k]
            d, r_id, r_var = _static_pixel(state, y, x, b * SS_BAND, (b + 1) * SS_BAND, L0, R0, L1, R1, SB1, SBB1,
                                           gx0, fb, dmax1, sigma_i2, uniqueness, max_var, doff, memo, cost, fcost,
                                           acc)
            disp_out[k] = d
            codes[k] = _static_fuse(state, y, x, d, r_id, r_var, validity_initial, validity_inc, validity_max)
    for k in range(n):
        stats[codes[k]] += 1


@njit(cache=True, inline="always")
def _fine_search(L0, R0, y, x, lo, hi, frx, fry, sa, saa, fcost, acc):
    """Level-0 search of pixel ``(x, y)`` over disparities ``lo..hi`` (ZSSD, costs into
    ``fcost[d - lo]`` by :func:`_zssd_range`, ``acc`` its scratch): the best disparity, -1 where
    it lies on the range's end (no parabola)."""
    _zssd_range(L0, R0, y, x, lo, hi, frx, fry, sa, saa, fcost, acc)
    best = 1e30
    bd = -1
    for d in range(lo, hi + 1):
        c = fcost[d - lo]
        if c < best:
            best = c
            bd = d
    return -1 if bd <= lo or bd >= hi else bd


@njit(cache=True, inline="always")
def _static_pixel(state, y, x, band_lo, band_hi, L0, R0, L1, R1, SB1, SBB1, gx0, fb, dmax1, sigma_i2, uniqueness,
                  max_var, doff, memo, cost, fcost, acc):
    """Steps 0-3 of :func:`static_stereo_rectified` for level-0 pixel ``(x, y)`` of the band of
    rows ``[band_lo, band_hi)``: ``(measured disparity, inverse depth, its variance)``, NaN
    disparity where stereo fails. Reads the state, writes only the level-1 ``memo``."""
    h, w = L0.shape
    frx, fry = 3, 1
    if y < fry or y >= h - fry or x < frx or x + frx >= w:
        return np.float32(np.nan), 0.0, 0.0
    sa, saa = _patch_sums(L0, y, x, frx, fry)
    # ---- a propagated hypothesis (the pixel's own, else its 5x5 neighbourhood's most
    # certain one): search its +- 2 sigma (2 to 6 px) at level 0 first
    bd = -1
    lo = 0
    py, px = -1, -1
    if state[y, x, S_VALID] > 0.5:
        py, px = y, x
    else:
        bv = 1e30
        for ny in range(max(y - 2, band_lo), min(y + 3, h, band_hi)):
            for nx in range(max(x - 2, 0), min(x + 3, w)):
                if state[ny, nx, S_VALID] > 0.5 and state[ny, nx, S_VAR] < bv:
                    bv = state[ny, nx, S_VAR]
                    py, px = ny, nx
    if py >= 0:
        dp = state[py, px, S_IDEPTH] * fb - doff
        rad = 2.0 * np.sqrt(state[py, px, S_VAR]) * fb + 1.0
        rad = min(max(rad, 2.0), 6.0)
        lo = max(int(np.floor(dp - rad)), 0)
        hi = min(int(np.ceil(dp + rad)), x - frx, lo + 12)
        if hi - lo >= 2:
            bd = _fine_search(L0, R0, y, x, lo, hi, frx, fry, sa, saa, fcost, acc)
    if bd < 0:
        bd, lo = _coarse_to_fine(L0, R0, L1, R1, SB1, SBB1, y, x, memo, cost, fcost, dmax1, uniqueness,
                                 sa, saa, acc)
    if bd < 0:
        return np.float32(np.nan), 0.0, 0.0
    ca = fcost[bd - 1 - lo]
    cb = fcost[bd - lo]
    cc = fcost[bd + 1 - lo]
    den = ca - 2.0 * cb + cc
    disp = float(bd)
    if den > 0:
        disp += 0.5 * (ca - cc) / den
    if disp + doff <= 0.0:
        return np.float32(np.nan), 0.0, 0.0
    g2 = 0.0
    for dy in range(-fry, fry + 1):
        for dx in range(-frx, frx + 1):
            g = np.float64(gx0[y + dy, x + dx])
            g2 += g * g
    var_d = 0.05 + 2.0 * sigma_i2 / (g2 + 1e-10)
    r_id = (disp + doff) / fb
    r_var = var_d * (1.0 / (fb * fb))
    if r_var > max_var:
        return np.float32(np.nan), 0.0, 0.0
    return np.float32(disp), r_id, r_var


@njit(cache=True, inline="always")
def _static_fuse(state, y, x, disp, rid, rvar, validity_initial, validity_inc, validity_max):
    """Step 4 of :func:`static_stereo_rectified` for pixel ``(x, y)``; returns its ``SS_*``."""
    if not (disp == disp):
        return SS_FAILED
    if state[y, x, S_VALID] > 0.5:
        pid = state[y, x, S_IDEPTH]
        pvar = state[y, x, S_VAR]
        diff = rid - pid
        if diff * diff <= rvar + pvar:
            wgt = rvar / (rvar + pvar)
            state[y, x, S_IDEPTH] = max((1.0 - wgt) * rid + wgt * pid, 1e-10)
            state[y, x, S_VAR] = pvar * wgt
            val = state[y, x, S_VALIDITY] + validity_inc
            state[y, x, S_VALIDITY] = val if val < validity_max else validity_max
            res = SS_FUSED
        else:
            state[y, x, S_IDEPTH] = rid
            state[y, x, S_VAR] = rvar
            state[y, x, S_VALIDITY] = validity_initial
            res = SS_REPLACED
    else:
        state[y, x, S_IDEPTH] = rid
        state[y, x, S_VAR] = rvar
        state[y, x, S_VALIDITY] = validity_initial
        state[y, x, S_VALID] = 1.0
        state[y, x, S_BLACK] = 0.0
        res = SS_CREATED
    state[y, x, S_IDEPTH_S] = state[y, x, S_IDEPTH]
    state[y, x, S_VAR_S] = state[y, x, S_VAR]
    return res
@njit(cache=True)
def _coarse_to_fine(L0, R0, L1, R1, SB1, SBB1, y, x, memo, cost, fcost, dmax1, uniqueness, sa, saa, acc):
    """Steps 1-2 of :func:`static_stereo_rectified` for level-0 pixel ``(x, y)``: returns the
    integer disparity of the fine minimum (-1: none) and the first disparity of ``fcost``
    (``acc`` (3, >= dmax1 + 1) float64 scratch of the searches)."""
    h, w = L0.shape
    h1, w1 = L1.shape
    crx, cry = 2, 2
    frx, fry = 3, 1
    # ---- coarse level-1 disparity (memoised per level-1 pixel)
    y1 = y // 2
    x1 = x // 2
    if y1 >= h1 or x1 >= w1:
        return -1, 0
    d1 = memo[y1, x1]
    if d1 == -2:
        d1 = -1
        if y1 >= cry and y1 < h1 - cry and x1 >= crx and x1 < w1 - crx:
            dm = min(dmax1, x1 - crx)
            if dm >= 2:
                sa1, saa1 = _patch_sums(L1, y1, x1, crx, cry)
                _zssd_pre_range(L1, R1, y1, x1, dm, crx, cry, sa1, saa1, SB1, SBB1, cost, acc[0])
                best = 1e30
                bd = -1
                for d in range(dm + 1):
                    c = cost[d]
                    if c < best:
                        best = c
                        bd = d
                sec = 1e30
                for d in range(dm + 1):
                    if (d < bd - 1 or d > bd + 1) and cost[d] < sec:
                        sec = cost[d]
                if sec >= uniqueness * best + 1e-6:
                    d1 = bd
        memo[y1, x1] = d1
    if d1 < 0:
        return -1, 0
    # ---- fine level-0 search around 2 d1
    lo = 2 * d1 - 3
    hi = 2 * d1 + 3
    if lo < 0:
        lo = 0
    if hi > x - frx:
        hi = x - frx
    if x + frx >= w or hi - lo < 2:
        return -1, 0
    bd = _fine_search(L0, R0, y, x, lo, hi, frx, fry, sa, saa, fcost, acc)
    return (bd, lo) if bd >= 0 else (-1, 0)


@njit(cache=True, parallel=True)
def regularize_depth_list(state, ys, xs, validity_th, reg_dist_var, remove_occlusions, vstats):
    """:func:`regularize_depth` over the listed pixels only (the others must be invalid).

    Equal to :func:`regularize_depth` when every valid pixel is listed: the smoothed channels
    it writes are never read, and removals are applied after the pass, so no copy of the state
    is needed (and the pixels of the pass are independent: it runs in parallel). ``vstats``
    (float64, 2) receives :func:`valid_stats_list` of the result (count and mean smoothed
    inverse depth of the valid pixels), which a caller would otherwise read back.
    """
    h, w = state.shape[0], state.shape[1]
    n = ys.shape[0]
    removed = np.zeros(n, np.uint8)  # 1: validity sum too low (blacklist), 2: occluded, 3: valid after
    ids = np.empty(n, np.float32)
    for k in prange(n):
        y = ys[k]
        x = xs[k]
        if state[y, x, S_VALID] < 0.5:
            continue
        if y >= 2 and y < h - 2 and x >= 2 and x < w - 2:
            s, siv, val_sum, n_occ, n_not = _regularize_sums(state, y, x, reg_dist_var)
            if val_sum < validity_th:
                removed[k] = 1
                continue
            if remove_occlusions and n_occ > n_not:
                removed[k] = 2
                continue
            state[y, x, S_IDEPTH_S] = max(s / siv, 1e-10)
            state[y, x, S_VAR_S] = 1.0 / siv
        removed[k] = 3
        ids[k] = state[y, x, S_IDEPTH_S]
    n_removed = 0
    n_valid = 0
    s_id = 0.0
    for k in range(n):
        if removed[k] == 3:
            n_valid += 1
            s_id += ids[k]
        elif removed[k]:
            n_removed += 1
            state[ys[k], xs[k], S_VALID] = 0.0
            if removed[k] == 1:
                state[ys[k], xs[k], S_BLACK] -= 1.0
    vstats[0] = n_valid
    vstats[1] = s_id / n_valid if n_valid > 0 else 1.0
    return n_removed


@njit(cache=True, parallel=True)
def propagate_depth_list(state, ys, xs, old_img, new_img, new_maxgrad, new_mask, T_new_old,
                         fx, fy, cx, cy, min_use_grad, validity_max, validity_max_variable, block):
    """:func:`propagate_depth` of the listed pixels of the old keyframe, into the pixels of the
    new one where ``new_mask`` is set (its semi-dense candidates); with one candidate per
    ``block x block`` cell (``block > 1``), a point landing in a cell goes to the cell's
    candidate. Equal to :func:`propagate_depth` when every valid old pixel is listed,
    ``new_mask`` is all ones and ``block`` is 1."""
    h, w = old_img.shape
    out = np.zeros((h, w, N_STATE), np.float32)
    n = ys.shape[0]
    dest = np.empty(n, np.int64)  # ny * w + nx of a kept hypothesis, -1: dropped
    nids = np.empty(n)
    # the warp and the checks are per old pixel (in parallel); the fusion into the new state
    # stays in list order, so the result does not depend on the threads
    for k in prange(n):
        dest[k], nids[k] = _propagate_dest(state, ys[k], xs[k], h, w, old_img, new_img, new_maxgrad, new_mask,
                                           T_new_old, fx, fy, cx, cy, min_use_grad, block)
    for k in range(n):
        if dest[k] >= 0:
            y = ys[k]
            x = xs[k]
            _fuse_into(out, state, y, x, dest[k] // w, dest[k] % w, nids[k], state[y, x, S_IDEPTH_S],
                       validity_max, validity_max_variable)
    return out


@njit(cache=True, inline="always")
def _propagate_dest(state, y, x, h, w, old_img, new_img, new_maxgrad, new_mask, T_new_old, fx, fy, cx, cy,
                    min_use_grad, block):
    """Where :func:`propagate_depth_list` puts old pixel ``(x, y)``: ``(ny * w + nx, new
    inverse depth)``, ``(-1, 0)`` when dropped."""
    ok, un, vn, nid = _propagate_warp(state, y, x, h, w, T_new_old, fx, fy, cx, cy)
    if not ok:
        return -1, 0.0
    nx = int(un + 0.5)
    ny = int(vn + 0.5)
    if new_mask[ny, nx] == 0:
        if block <= 1:
            return -1, 0.0
        found = False
        for cy_ in range(ny // block * block, min(ny // block * block + block, h)):
            for cx_ in range(nx // block * block, min(nx // block * block + block, w)):
                if not found and new_mask[cy_, cx_]:
                    ny = cy_
                    nx = cx_
                    found = True
        if not found:
            return -1, 0.0
    if not _propagate_ok(y, x, ny, nx, un, vn, old_img, new_img, new_maxgrad, min_use_grad):
        return -1, 0.0
    return ny * w + nx, nid


@njit(cache=True)
def state_idepth_list(state, ys, xs):
    """:func:`state_idepth` reading the listed pixels only (the others must be invalid)."""
    h, w = state.shape[0], state.shape[1]
    idepth = np.full((h, w), np.nan, np.float32)
    var = np.zeros((h, w), np.float32)
    for k in range(ys.shape[0]):
        y = ys[k]
        x = xs[k]
        if state[y, x, S_VALID] > 0.5 and state[y, x, S_IDEPTH_S] > 0 and state[y, x, S_VAR_S] > 0:
            idepth[y, x] = state[y, x, S_IDEPTH_S]
            var[y, x] = state[y, x, S_VAR_S]
    return idepth, var


@njit(cache=True)
def state_idepth_level1_list(state, ys, xs):
    """``downsample_idepth(*state_idepth_list(state, ys, xs))`` without the level-0 maps: the
    inverse-variance weighted 2x2 means of the listed pixels' smoothed inverse depth (the list
    must be row-major, so that each block sums in :func:`downsample_idepth`'s order; equal bit
    for bit)."""
    h2 = state.shape[0] // 2
    w2 = state.shape[1] // 2
    s_id = np.zeros((h2, w2))
    s_iv = np.zeros((h2, w2))
    for k in range(ys.shape[0]):
        y = ys[k]
        x = xs[k]
        if y >= 2 * h2 or x >= 2 * w2:
            continue
        if state[y, x, S_VALID] > 0.5 and state[y, x, S_IDEPTH_S] > 0 and state[y, x, S_VAR_S] > 0:
            d = state[y, x, S_IDEPTH_S]
            vv = state[y, x, S_VAR_S]
            s_id[y // 2, x // 2] += d / vv
            s_iv[y // 2, x // 2] += 1.0 / vv
    out_id = np.full((h2, w2), np.nan, np.float32)
    out_var = np.zeros((h2, w2), np.float32)
    for y in range(h2):
        for x in range(w2):
            if s_iv[y, x] > 0:
                out_id[y, x] = s_id[y, x] / s_iv[y, x]
                out_var[y, x] = 1.0 / s_iv[y, x]
    return out_id, out_var


@njit(cache=True)
def valid_stats_list(state, ys, xs):
    """``(number of valid listed pixels, mean smoothed inverse depth over them)``."""
    n = 0
    s = 0.0
    for k in range(ys.shape[0]):
        if state[ys[k], xs[k], S_VALID] > 0.5:
            n += 1
            s += state[ys[k], xs[k], S_IDEPTH_S]
    return n, (s / n if n > 0 else 1.0)


@njit(cache=True)
def shift_idepth_list(state, ys, xs, shift):
    """Add ``shift`` (float32, 1/m) to the raw and smoothed inverse depth of the valid listed
    pixels, at least 1e-6 after it (in place; a change of the disparity offset over ``f B``).
    Equal to numpy's ``np.maximum(state[.., ch] + shift, 1e-6)`` on those pixels."""
    lo = np.float32(1e-6)
    for k in range(ys.shape[0]):
        y = ys[k]
        x = xs[k]
        if state[y, x, S_VALID] > 0.5:
            for ch in (S_IDEPTH, S_IDEPTH_S):
                v = state[y, x, ch] + shift
                state[y, x, ch] = lo if v < lo else v


@njit(cache=True)
def cloud_list(state, ys, xs, max_var):
    """Indices into the list ``ys, xs`` of the valid pixels with smoothed variance <= ``max_var``
    (int64, increasing): a keyframe's cloud points."""
    keep = np.empty(ys.shape[0], np.int64)
    n = 0
    for k in range(ys.shape[0]):
        y = ys[k]
        x = xs[k]
        if state[y, x, S_VALID] > 0.5 and state[y, x, S_VAR_S] <= max_var:
            keep[n] = k
            n += 1
    return keep[:n]


# ----------------------------------------------------------------------------- affine brightness tracking


@njit(cache=True, inline="always")
def _warp_sample_ab(points, i, T, a, fx, fy, cx, cy, frame, i_lo, i_hi):
    """Point ``i`` warped by ``T`` and sampled bilinearly in ``frame`` (``(H, W, 3)`` of
    ``(du, dv, I)``): ``(ok, z_kf, x', y', z', I(w(p)), a gx, a gy)``; ``ok`` is False where it
    lands behind the camera, outside the interior, or where a pixel the interpolation reads is
    not strictly inside ``(i_lo, i_hi)`` (a clipped one biases it)."""
    h, w = frame.shape[0], frame.shape[1]
    px = points[i, 0]
    py = points[i, 1]
    pz = points[i, 2]
    wx = T[0, 0] * px + T[0, 1] * py + T[0, 2] * pz + T[0, 3]
    wy = T[1, 0] * px + T[1, 1] * py + T[1, 2] * pz + T[1, 3]
    wz = T[2, 0] * px + T[2, 1] * py + T[2, 2] * pz + T[2, 3]
    if wz <= 1e-6:
        return False, pz, wx, wy, wz, 0.0, 0.0, 0.0
    u = wx / wz * fx + cx
    v = wy / wz * fy + cy
    if not (u > 1.0 and v > 1.0 and u < w - 2.0 and v < h - 2.0):
        return False, pz, wx, wy, wz, 0.0, 0.0, 0.0
    ix = int(u)
    iy = int(v)
    ddx = u - ix
    ddy = v - iy
    dxdy = ddx * ddy
    c11 = dxdy
    c10 = ddy - dxdy
    c01 = ddx - dxdy
    c00 = 1.0 - ddx - ddy + dxdy
    i11 = frame[iy + 1, ix + 1, 2]
    i10 = frame[iy + 1, ix, 2]
    i01 = frame[iy, ix + 1, 2]
    i00 = frame[iy, ix, 2]
    if not (min(min(i11, i10), min(i01, i00)) > i_lo and max(max(i11, i10), max(i01, i00)) < i_hi):
        return False, pz, wx, wy, wz, 0.0, 0.0, 0.0
    val = c11 * i11 + c10 * i10 + c01 * i01 + c00 * i00
    gx = a * (c11 * frame[iy + 1, ix + 1, 0] + c10 * frame[iy + 1, ix, 0]
              + c01 * frame[iy, ix + 1, 0] + c00 * frame[iy, ix, 0])
    gy = a * (c11 * frame[iy + 1, ix + 1, 1] + c10 * frame[iy + 1, ix, 1]
              + c01 * frame[iy, ix + 1, 1] + c00 * frame[iy, ix, 1])
    return True, pz, wx, wy, wz, val, gx, gy


@njit(cache=True)
def residual_and_weight_ab(points, ref_int, ref_var, T, a, b, fx, fy, cx, cy, frame,
                           sigma_i2, var_weight, huber_delta, i_lo, i_hi, buf):
    """:func:`residual_and_weight` with an affine brightness model and exposure limits.

    The residual is ``r = I_kf(p) - (a I(w(p)) + b)`` (gain ``a``, offset ``b`` of the tracked
    frame relative to the keyframe, as in Engel, Stueckler and Cremers, IROS 2015); warped
    points whose bilinear interpolation reads a frame pixel not strictly inside
    ``(i_lo, i_hi)`` (over- or under-exposed) are left out. ``buf`` is ``(N, 8)``: rows
    ``(x', y', z', r, a fx gx, a fy gy, w, I(w(p)))``. Returns as :func:`residual_and_weight`.
    """
    n_pts = points.shape[0]
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    hub = 0.5 * huber_delta
    n = 0
    good = 0
    bad = 0
    usage = 0.0
    err = 0.0
    for i in range(n_pts):
        ok, pz, wx, wy, wz, val, gx, gy = _warp_sample_ab(points, i, T, a, fx, fy, cx, cy, frame, i_lo, i_hi)
        if not ok:
            continue
        r = ref_int[i] - (a * val + b)
        g, e = _point_weight(buf, n, r, gx, gy, pz, wx, wy, wz, t0, t1, t2, fx, fy,
                             var_weight * ref_var[i], sigma_i2, hub)
        good += g
        bad += 1 - g
        dc = pz / wz
        usage += dc if dc < 1.0 else 1.0
        err += e
        buf[n, 7] = val
        n += 1
    return n, err, good, bad, usage


@njit(cache=True, parallel=True)
def residual_and_weight_ab_par(points, ref_int, ref_var, T, a, b, fx, fy, cx, cy, frame,
                           sigma_i2, var_weight, huber_delta, i_lo, i_hi, buf):
    """:func:`residual_and_weight_ab` with the points in parallel (equal to it: each point's
    row, error and usage are computed apart, then compacted and summed in point order); worth
    its thread start-up from some thousand points on (:data:`PAR_MIN_POINTS`)."""
    n_pts = points.shape[0]
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    hub = 0.5 * huber_delta
    # per point in parallel (a point's buffer row goes to row i, its error and usage aside),
    # then compacted and summed in point order: equal to the one-pass serial kernel
    kept = np.zeros(n_pts, np.uint8)
    errs = np.empty(n_pts)
    uses = np.empty(n_pts)
    for i in prange(n_pts):
        ok, pz, wx, wy, wz, val, gx, gy = _warp_sample_ab(points, i, T, a, fx, fy, cx, cy, frame, i_lo, i_hi)
        if not ok:
            continue
        r = ref_int[i] - (a * val + b)
        g, e = _point_weight(buf, i, r, gx, gy, pz, wx, wy, wz, t0, t1, t2, fx, fy,
                             var_weight * ref_var[i], sigma_i2, hub)
        buf[i, 7] = val
        kept[i] = 1 + g  # 1 bad, 2 good
        errs[i] = e
        dc = pz / wz
        uses[i] = dc if dc < 1.0 else 1.0
    n = 0
    good = 0
    bad = 0
    usage = 0.0
    err = 0.0
    for i in range(n_pts):
        if kept[i] == 0:
            continue
        if kept[i] == 2:
            good += 1
        else:
            bad += 1
        usage += uses[i]
        err += errs[i]
        if n < i:
            for c in range(8):
                buf[n, c] = buf[i, c]
        n += 1
    return n, err, good, bad, usage


@njit(cache=True)
def accumulate_normal_equations_ab(buf, n):
    """Gauss-Newton system over pose and brightness from the first ``n`` rows of an
    :func:`residual_and_weight_ab` buffer.

    Per point ``J`` (8) is the derivative of the modelled intensity ``a I(w(p)) + b``: the 6
    pose entries of :func:`accumulate_normal_equations` (with the gradient already scaled by
    ``a``), then ``I(w(p))`` for the gain and 1 for the offset. ``A = sum w J J^T / n``,
    ``b = -sum w r J / n``; the step is ``solve(A, -b)`` with the gain and offset increments
    added to ``(a, b)``.

    Returns
    -------
    A : (8, 8) float64
    b : (8,) float64
    """
    return _normal_equations(buf, n, 8)


# ----------------------------------------------------------------------------- frame preparation


@njit(cache=True)
def tracking_level(img):
    """``(H, W, 3)`` float32 ``(dI/du, dI/dv, I)`` of a float32 image in one pass: the
    central-difference gradients of :func:`stereoslam.imgproc.pyramid.central_gradients`
    (zero on the one-pixel border) beside the intensity."""
    h, w = img.shape
    out = np.zeros((h, w, 3), np.float32)
    for y in range(h):
        for x in range(w):
            out[y, x, 2] = img[y, x]
        if y >= 1 and y < h - 1:
            for x in range(1, w - 1):
                out[y, x, 0] = np.float32(0.5) * (img[y, x + 1] - img[y, x - 1])
                out[y, x, 1] = np.float32(0.5) * (img[y + 1, x] - img[y - 1, x])
    return out


@njit(cache=True)
def level_channels(level, c0, c1):
    """Channels ``c0:c1`` of a :func:`tracking_level` array as a C-contiguous ``(H, W, c1 - c0)``
    float32 copy (``level[..., c0:c1]``)."""
    h, w = level.shape[0], level.shape[1]
    out = np.empty((h, w, c1 - c0), np.float32)
    for y in range(h):
        for x in range(w):
            for c in range(c0, c1):
                out[y, x, c - c0] = level[y, x, c]
    return out


@njit(cache=True)
def downsample_mean2_f32(img):
    """:func:`stereoslam.imgproc.pyramid.downsample_mean2` of a float32 image (same rounding)."""
    h2 = img.shape[0] // 2
    w2 = img.shape[1] // 2
    out = np.empty((h2, w2), np.float32)
    q = np.float32(0.25)
    for y in range(h2):
        for x in range(w2):
            out[y, x] = ((img[2 * y, 2 * x] + img[2 * y + 1, 2 * x])
                         + (img[2 * y, 2 * x + 1] + img[2 * y + 1, 2 * x + 1])) * q
    return out


@njit(cache=True, parallel=True)
def max_gradient_level(level):
    """:func:`stereoslam.imgproc.pyramid.max_gradient_3x3` from a :func:`tracking_level` array."""
    h, w = level.shape[0], level.shape[1]
    mag = np.empty((h, w), np.float32)
    for y in prange(h):
        for x in range(w):
            gx = level[y, x, 0]
            gy = level[y, x, 1]
            mag[y, x] = np.sqrt(gx * gx + gy * gy)
    out = np.zeros((h, w), np.float32)
    if h < 3 or w < 3:
        return out
    for y in prange(1, h - 1):
        for x in range(1, w - 1):
            m = mag[y - 1, x - 1]
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    v = mag[y + dy, x + dx]
                    if v > m:
                        m = v
            out[y, x] = m
    return out
