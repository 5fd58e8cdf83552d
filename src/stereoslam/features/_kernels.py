"""numba kernels of the corner detectors (Prewitt-AND thinning, structure tensor with Harris and
minimum-eigenvalue responses, 3x3 non-maximum suppression, greedy minimum-distance selection).

Plain numpy references of every kernel live in ``tests/features``; the integer ones must match
exactly."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from stereoslam.imgproc._kernels import gradient3x3_at, reflect101

THIN_SIGNED = 0
THIN_ABSOLUTE = 1

RESPONSE_HARRIS = 0
RESPONSE_MIN_EIG = 1


@njit(cache=True, inline="always")
def _thin_removes(src, y, x, rule):
    """Rules a-c at one 1-pixel: True when the pixel must become 0."""
    h, w = src.shape
    cx = 0
    cy = 0
    for i in range(-1, 2):
        yy = y + i
        if yy < 0 or yy >= h:
            continue
        for j in range(-1, 2):
            xx = x + j
            if xx < 0 or xx >= w:
                continue
            if src[yy, xx] != 0:
                cx += j
                cy += i
    if rule == THIN_SIGNED:
        return cx > 1 or cy > 1
    return cx > 1 or cx < -1 or cy > 1 or cy < -1


@njit(cache=True)
def thinning_step(src, rule):
    """One parallel-update pass of Kalomiros and Lygouras's thinning rule on a 0/1 uint8 map.

    For each pixel, ``cx`` / ``cy`` are the correlations of the 3x3 neighbourhood (zero outside
    the image) with the Prewitt x / y masks (right minus left column, bottom minus top row).
    The pixel stays 1 only if it is 1 and neither response "is greater than 1"
    (``rule`` 0: ``cx > 1 or cy > 1`` removes it; ``rule`` 1: ``|cx| > 1 or |cy| > 1``).
    Every decision reads the input map (all pixels updated at once, as a pipeline stage does).
    Returns the new map and the number of pixels that changed."""
    h, w = src.shape
    dst = np.zeros((h, w), np.uint8)
    n = 0
    for y in range(h):
        for x in range(w):
            if src[y, x] == 0:
                continue
            if _thin_removes(src, y, x, rule):
                n += 1
            else:
                dst[y, x] = 1
    return dst, n


@njit(cache=True)
def thin_until_stable(src, rule, max_iterations):
    """Apply :func:`thinning_step` until nothing changes or ``max_iterations`` passes ran.

    Same result as repeated full-image passes, but each pass visits only the pixels that are
    still 1 (the AND map is sparse). Returns the map and the number of passes that changed
    something."""
    h, w = src.shape
    cur = np.zeros((h, w), np.uint8)
    n_act = 0
    for y in range(h):
        for x in range(w):
            if src[y, x] != 0:
                n_act += 1
    ys = np.empty(n_act, np.int64)
    xs = np.empty(n_act, np.int64)
    k = 0
    for y in range(h):
        for x in range(w):
            if src[y, x] != 0:
                cur[y, x] = 1
                ys[k] = y
                xs[k] = x
                k += 1
    rem = np.zeros(n_act, np.bool_)
    n_iter = 0
    for _ in range(max_iterations):
        any_removed = False
        for t in range(n_act):
            r = _thin_removes(cur, ys[t], xs[t], rule)
            rem[t] = r
            any_removed |= r
        if not any_removed:
            break
        k = 0
        for t in range(n_act):
            if rem[t]:
                cur[ys[t], xs[t]] = 0
            else:
                ys[k] = ys[t]
                xs[k] = xs[t]
                k += 1
        n_act = k
        n_iter += 1
    return cur, n_iter


@njit(cache=True, inline="always")
def _grad_at(img, y, ym, yp, x, w, cw):
    """Integer gradients at one pixel with REFLECT_101 columns (used on the two edge columns)."""
    return gradient3x3_at(img, ym, y, yp, reflect101(x - 1, w), x, reflect101(x + 1, w), cw)


@njit(cache=True, inline="always")
def _product_row(img, y, cw, scale, pxx, pxy, pyy, r):
    """Gradients of row ``y`` (BORDER_REFLECT_101) and their products, written into
    ``p*[r : r + w]`` with the ``r`` columns on each side filled by REFLECT_101. The interior
    loop runs over 0-based slices so that it vectorises."""
    h, w = img.shape
    ym = reflect101(y - 1, h)
    yp = reflect101(y + 1, h)
    if w >= 3:
        t = img[ym]
        m = img[y]
        b = img[yp]
        t0 = t[0 : w - 2]
        t1 = t[1 : w - 1]
        t2 = t[2:w]
        m0 = m[0 : w - 2]
        m2 = m[2:w]
        b0 = b[0 : w - 2]
        b1 = b[1 : w - 1]
        b2 = b[2:w]
        oxx = pxx[r + 1 : r + w - 1]
        oxy = pxy[r + 1 : r + w - 1]
        oyy = pyy[r + 1 : r + w - 1]
        for i in range(w - 2):
            gx = (np.int32(t2[i]) - np.int32(t0[i])) + cw * (np.int32(m2[i]) - np.int32(m0[i])) + (
                np.int32(b2[i]) - np.int32(b0[i]))
            gy = (np.int32(b0[i]) - np.int32(t0[i])) + cw * (np.int32(b1[i]) - np.int32(t1[i])) + (
                np.int32(b2[i]) - np.int32(t2[i]))
            fx = np.float32(gx) * scale
            fy = np.float32(gy) * scale
            oxx[i] = fx * fx
            oxy[i] = fx * fy
            oyy[i] = fy * fy
    for x in (0, w - 1):
        gx, gy = _grad_at(img, y, ym, yp, x, w, cw)
        fx = np.float32(gx) * scale
        fy = np.float32(gy) * scale
        pxx[r + x] = fx * fx
        pxy[r + x] = fx * fy
        pyy[r + x] = fy * fy
    for j in range(r):
        src = r + reflect101(-1 - j, w)
        pxx[r - 1 - j] = pxx[src]
        pxy[r - 1 - j] = pxy[src]
        pyy[r - 1 - j] = pyy[src]
        src = r + reflect101(w + j, w)
        pxx[r + w + j] = pxx[src]
        pxy[r + w + j] = pxy[src]
        pyy[r + w + j] = pyy[src]


@njit(cache=True, parallel=True)
def structure_response(img, center_weight, scale, win, mode, k, n_bands):
    """Fused structure tensor and corner response of a uint8 image.

    Gradients: integer 3x3 masks with side weights ``(1, center_weight, 1)`` (1 Prewitt, 2 Sobel),
    BORDER_REFLECT_101, multiplied by ``scale`` in float32. Products ``gx^2, gx gy, gy^2`` in
    float32 are summed with the separable window ``win`` (1-D, applied along rows then columns,
    BORDER_REFLECT_101 on the product maps, float32) into ``A, C, B``. ``mode`` 0 returns the
    Harris response ``A B - C^2 - k (A + B)^2``; mode 1 the minimum eigenvalue
    ``(A + B)/2 - sqrt(((A - B)/2)^2 + C^2)``. Output float32 (H, W).

    The image is cut into ``n_bands`` horizontal bands processed in parallel; each streams its
    rows through a ring of ``len(win)`` horizontally-summed product rows (a line-buffer design,
    cache resident), recomputing the ``len(win) - 1`` halo rows at band edges."""
    h, w = img.shape
    nw = win.shape[0]
    r = nw // 2
    cw = np.int32(center_weight)
    kk = np.float32(k)
    half = np.float32(0.5)
    out = np.empty((h, w), np.float32)
    nb = max(1, min(n_bands, h))
    for band in prange(nb):
        y0 = band * h // nb
        y1 = (band + 1) * h // nb
        pxx = np.empty(w + 2 * r, np.float32)
        pxy = np.empty(w + 2 * r, np.float32)
        pyy = np.empty(w + 2 * r, np.float32)
        rxx = np.empty((nw, w), np.float32)
        rxy = np.empty((nw, w), np.float32)
        ryy = np.empty((nw, w), np.float32)
        sa = np.empty(w, np.float32)
        sb = np.empty(w, np.float32)
        sc = np.empty(w, np.float32)
        for yy in range(y0 - r, y1 + r):
            _product_row(img, reflect101(yy, h), cw, scale, pxx, pxy, pyy, r)
            slot = (yy - y0 + r) % nw
            dxx = rxx[slot]
            dxy = rxy[slot]
            dyy = ryy[slot]
            dxx[:] = 0.0
            dxy[:] = 0.0
            dyy[:] = 0.0
            for j in range(nw):
                wj = win[j]
                axx = pxx[j : j + w]
                axy = pxy[j : j + w]
                ayy = pyy[j : j + w]
                for x in range(w):
                    dxx[x] += wj * axx[x]
                    dxy[x] += wj * axy[x]
                    dyy[x] += wj * ayy[x]
            y = yy - r
            if y < y0:
                continue
            sa[:] = 0.0
            sb[:] = 0.0
            sc[:] = 0.0
            for i in range(nw):
                si = (y - r + i - y0 + r) % nw
                wi = win[i]
                qxx = rxx[si]
                qxy = rxy[si]
                qyy = ryy[si]
                for x in range(w):
                    sa[x] += wi * qxx[x]
                    sc[x] += wi * qxy[x]
                    sb[x] += wi * qyy[x]
            o = out[y]
            if mode == RESPONSE_HARRIS:
                for x in range(w):
                    t = sa[x] + sb[x]
                    o[x] = sa[x] * sb[x] - sc[x] * sc[x] - kk * t * t
            else:
                for x in range(w):
                    a2 = sa[x] * half
                    c2 = sb[x] * half
                    o[x] = (a2 + c2) - np.sqrt((a2 - c2) * (a2 - c2) + sc[x] * sc[x])
    return out


@njit(cache=True)
def nms3x3(resp, threshold, border, strict_ties):
    """Local maxima of ``resp`` above ``threshold`` in 3x3 neighbourhoods.

    Only pixels at least ``border`` pixels inside the image are candidates (``border >= 1``).
    ``strict_ties`` False: keep ``p`` when ``resp[p] > threshold`` and ``resp[p] >= `` every
    neighbour (OpenCV's ``val == dilate(val)``, plateaus keep all their pixels). True: a pixel
    must also be strictly greater than its neighbours that come earlier in raster order, so a
    plateau keeps one pixel. Returns (rows, cols, values) in raster order.

    A separable 3x3 maximum (row maxima first, SIMD over slices) precedes the candidate scan."""
    h, w = resp.shape
    hm = np.empty((h, w), np.float32)
    for y in range(h):
        row = resp[y]
        a = row[0 : w - 2]
        b = row[1 : w - 1]
        c = row[2:w]
        o = hm[y, 1 : w - 1]
        for i in range(w - 2):
            o[i] = max(a[i], max(b[i], c[i]))
    cap = 1024
    rows = np.empty(cap, np.int32)
    cols = np.empty(cap, np.int32)
    flag = np.zeros(w, np.bool_)
    thr = np.float32(threshold)
    n = 0
    for y in range(border, h - border):
        m0 = hm[y - 1]
        m1 = hm[y]
        m2 = hm[y + 1]
        row = resp[y]
        up = resp[y - 1]
        # vectorised candidate mask over the row, then a short scan of the hits
        for x in range(w):
            v = row[x]
            flag[x] = (v > thr) & (v >= m0[x]) & (v >= m1[x]) & (v >= m2[x])
        for x in range(border, w - border):
            if not flag[x]:
                continue
            v = row[x]
            if strict_ties and (v == up[x - 1] or v == up[x] or v == up[x + 1] or v == row[x - 1]):
                continue
            if n == cap:
                cap *= 2
                nr = np.empty(cap, np.int32)
                nc = np.empty(cap, np.int32)
                nr[:n] = rows
                nc[:n] = cols
                rows = nr
                cols = nc
            rows[n] = y
            cols[n] = x
            n += 1
    vals = np.empty(n, np.float32)
    for t in range(n):
        vals[t] = resp[rows[t], cols[t]]
    return rows[:n].copy(), cols[:n].copy(), vals


@njit(cache=True)
def select_min_distance(us, vs, width, height, min_distance, max_corners):
    """Greedy spacing filter of ``cv2.goodFeaturesToTrack``: walk the candidates in the given
    (strongest-first) order and keep one unless a kept point lies at Euclidean distance
    ``< min_distance``; stop after ``max_corners`` (<= 0: no limit). Uses OpenCV's grid of
    ``round(min_distance)`` cells. Returns the kept indices."""
    n = us.shape[0]
    keep = np.empty(n, np.int64)
    nk = 0
    if min_distance < 1.0:
        for t in range(n):
            if max_corners > 0 and nk == max_corners:
                break
            keep[nk] = t
            nk += 1
        return keep[:nk].copy()
    cell = int(np.floor(min_distance + 0.5))
    gw = (width + cell - 1) // cell
    gh = (height + cell - 1) // cell
    # each cell holds a short list of kept points: count + fixed slots (a cell of side
    # round(d) can hold at most a few points spaced >= d apart)
    cap = 8
    cnt = np.zeros((gh, gw), np.int64)
    slot_u = np.empty((gh, gw, cap), np.float64)
    slot_v = np.empty((gh, gw, cap), np.float64)
    md2 = min_distance * min_distance
    for t in range(n):
        x = us[t]
        y = vs[t]
        xc = int(x) // cell
        yc = int(y) // cell
        good = True
        for cy in range(max(0, yc - 1), min(gh - 1, yc + 1) + 1):
            for cx in range(max(0, xc - 1), min(gw - 1, xc + 1) + 1):
                for s in range(cnt[cy, cx]):
                    dx = x - slot_u[cy, cx, s]
                    dy = y - slot_v[cy, cx, s]
                    if dx * dx + dy * dy < md2:
                        good = False
                        break
                if not good:
                    break
            if not good:
                break
        if good:
            c = cnt[yc, xc]
            if c < cap:
                slot_u[yc, xc, c] = x
                slot_v[yc, xc, c] = y
                cnt[yc, xc] = c + 1
            keep[nk] = t
            nk += 1
            if max_corners > 0 and nk == max_corners:
                break
    return keep[:nk].copy()


@njit(cache=True)
def blob_centroids(binary, strength):
    """8-connected components of a 0/1 map: centroid ``(u, v)`` and maximum ``strength`` of
    each, numbered in raster order of their first pixel. Returns (cu, cv, smax) float64."""
    h, w = binary.shape
    n_on = 0
    for y in range(h):
        for x in range(w):
            if binary[y, x] != 0:
                n_on += 1
    seen = np.zeros((h, w), np.bool_)
    stack_y = np.empty(max(n_on, 1), np.int64)
    stack_x = np.empty(max(n_on, 1), np.int64)
    cu = np.empty(max(n_on, 1), np.float64)
    cv = np.empty(max(n_on, 1), np.float64)
    smax = np.empty(max(n_on, 1), np.float64)
    nb = 0
    for y0 in range(h):
        for x0 in range(w):
            if binary[y0, x0] == 0 or seen[y0, x0]:
                continue
            seen[y0, x0] = True
            top = 0
            stack_y[0] = y0
            stack_x[0] = x0
            top = 1
            su = 0.0
            sv = 0.0
            cnt = 0
            best = -np.inf
            while top > 0:
                top -= 1
                y = stack_y[top]
                x = stack_x[top]
                su += x
                sv += y
                cnt += 1
                s = np.float64(strength[y, x])
                if s > best:
                    best = s
                for i in range(-1, 2):
                    yy = y + i
                    if yy < 0 or yy >= h:
                        continue
                    for j in range(-1, 2):
                        xx = x + j
                        if xx < 0 or xx >= w or seen[yy, xx] or binary[yy, xx] == 0:
                            continue
                        seen[yy, xx] = True
                        stack_y[top] = yy
                        stack_x[top] = xx
                        top += 1
            cu[nb] = su / cnt
            cv[nb] = sv / cnt
            smax[nb] = best
            nb += 1
    return cu[:nb].copy(), cv[:nb].copy(), smax[:nb].copy()
