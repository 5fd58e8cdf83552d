"""numba kernels of the room ray-caster (see :mod:`stereoslam.sim.room` for the scene model).

Geometry is float64; textures are a float32 mipmap buffer (:func:`stereoslam.sim.textures.build_mipmaps`).

Face numbering: room faces ``0..5`` are ``x = 0, x = W, y = 0, y = D, z = 0 (floor), z = Hc
(ceiling)``; box ``b`` has faces ``6 + 6 b + 2 a + s`` for axis ``a`` and ``s = 0`` (min plane) or
``1`` (max plane). The axis of any face is ``(face % 6) // 2``.

``face_geom`` / ``dec_geom`` rows: ``origin (3), right (3), down (3), k_u, k_v`` - a surface point
``p`` has texel coordinates ``((p - origin) . right * k_u, (p - origin) . down * k_v)`` (texel
centres at integers, level 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

_BIG = 1e30


_INL = {"cache": True, "error_model": "numpy", "inline": "always"}


@njit(**_INL)
def _wrap(i, n, tiled):
    """Texel index ``i`` into ``[0, n)``: mirrored repeat (power-of-two ``n``) or clamp."""
    if tiled:
        m = i & (2 * n - 1)  # two's complement: also right for negative i
        if m >= n:
            m = 2 * n - 1 - m
        return m
    if i < 0:
        return 0
    if i >= n:
        return n - 1
    return i


@njit(**_INL)
def _bilinear(buf, off, n, x, y, tiled):
    x0f = math.floor(x)
    y0f = math.floor(y)
    fx = x - x0f
    fy = y - y0f
    ix0 = int(x0f)
    iy0 = int(y0f)
    xa = _wrap(ix0, n, tiled)
    xb = _wrap(ix0 + 1, n, tiled)
    ra = off + _wrap(iy0, n, tiled) * n
    rb = off + _wrap(iy0 + 1, n, tiled) * n
    a = buf[ra + xa]
    b = buf[ra + xb]
    c = buf[rb + xa]
    d = buf[rb + xb]
    return (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + d * fx) * fy


_INV_POW2 = np.array([2.0**-k for k in range(32)])


@njit(**_INL)
def _level(buf, offsets, tex, level, size, tu, tv, tiled):
    # level-l texel centres: x_l = (x_0 + 0.5) / 2^l - 0.5
    inv = _INV_POW2[level]
    n = size >> level
    return _bilinear(buf, offsets[tex, level], n, (tu + 0.5) * inv - 0.5, (tv + 0.5) * inv - 0.5, tiled)


@njit(**_INL)
def sample_mip(buf, offsets, tex, n_levels, size, tu, tv, lod, tiled):
    """Trilinear mipmap lookup of texture ``tex`` at level-0 texel ``(tu, tv)``, level ``lod``
    (clamped to ``[0, n_levels - 1]``)."""
    if lod <= 0.0:
        l0, fl = 0, 0.0
    elif lod >= n_levels - 1:
        l0, fl = n_levels - 1, 0.0
    else:
        l0 = int(lod)
        fl = lod - l0
    a = _level(buf, offsets, tex, l0, size, tu, tv, tiled)
    if fl == 0.0:
        return a
    b = _level(buf, offsets, tex, l0 + 1, size, tu, tv, tiled)
    return a + (b - a) * fl


@njit(**_INL)
def _slab(o, inv, lo, hi):
    t0 = (lo - o) * inv
    t1 = (hi - o) * inv
    if inv >= 0.0:
        return t0, t1, 0
    return t1, t0, 1


@njit(**_INL)
def cast_ray(ox, oy, oz, dx, dy, dz, room, boxes):
    """Nearest hit of the ray ``o + t d`` (``t > 0``) from a point inside the room.

    Room walls are hit from inside (exit of the room box), boxes from outside (slab method:
    entry ``max_a min(t0_a, t1_a)`` before exit ``min_a max(t0_a, t1_a)``). A zero direction
    component gets the inverse ``1e300`` (its slab is then all or nothing). ``boxes`` rows are
    ``lo (3), hi (3), box id`` (the id numbers the faces, so culled boxes may be left out).

    Returns ``(t, face)``.
    """
    ix = 1.0 / dx if dx != 0.0 else 1e300
    iy = 1.0 / dy if dy != 0.0 else 1e300
    iz = 1.0 / dz if dz != 0.0 else 1e300
    if dx > 0.0:
        tx, fx = (room[0] - ox) * ix, 1
    elif dx < 0.0:
        tx, fx = -ox * ix, 0
    else:
        tx, fx = _BIG, 0
    if dy > 0.0:
        ty, fy = (room[1] - oy) * iy, 3
    elif dy < 0.0:
        ty, fy = -oy * iy, 2
    else:
        ty, fy = _BIG, 2
    if dz > 0.0:
        tz, fz = (room[2] - oz) * iz, 5
    elif dz < 0.0:
        tz, fz = -oz * iz, 4
    else:
        tz, fz = _BIG, 4
    t, face = tx, fx
    if ty < t:
        t, face = ty, fy
    if tz < t:
        t, face = tz, fz
    for b in range(boxes.shape[0]):
        ex, xx, sx = _slab(ox, ix, boxes[b, 0], boxes[b, 3])
        ey, xy, sy = _slab(oy, iy, boxes[b, 1], boxes[b, 4])
        ez, xz, sz = _slab(oz, iz, boxes[b, 2], boxes[b, 5])
        base = 6 + 6 * int(boxes[b, 6])
        tn, fn = ex, base + sx
        if ey > tn:
            tn, fn = ey, base + 2 + sy
        if ez > tn:
            tn, fn = ez, base + 4 + sz
        tf = min(xx, min(xy, xz))
        if tn <= tf and tn > 0.0 and tn < t:
            t, face = tn, fn
    return t, face


@njit(**_INL)
def shade(px, py, pz, face, inv_cos2, foot, lod_bias, face_geom, face_tex, face_gain,
          dec_geom, dec_face, dec_tex, dec_gain, buf, offsets, n_levels, size):
    """Albedo at surface point ``p`` on ``face``; ``foot`` = metres per pixel at the hit.

    A poster (decal) on the face wins where it covers ``p`` (clamped addressing), else the
    face's tiled texture. The mip level is
    ``log2(foot * k / sqrt(max(|cos|, 0.02))) + lod_bias`` (``k`` texels per metre, ``cos`` the
    cosine of incidence), computed as ``0.25 log2((foot k)^4 inv_cos2) + lod_bias`` with
    ``inv_cos2 = 1 / max(cos^2, 0.02^2)`` (one logarithm, no square root).
    """
    found = -1
    tu = 0.0
    tv = 0.0
    for j in range(dec_face.shape[0]):
        if dec_face[j] != face:
            continue
        rx = px - dec_geom[j, 0]
        ry = py - dec_geom[j, 1]
        rz = pz - dec_geom[j, 2]
        tu = (rx * dec_geom[j, 3] + ry * dec_geom[j, 4] + rz * dec_geom[j, 5]) * dec_geom[j, 9]
        tv = (rx * dec_geom[j, 6] + ry * dec_geom[j, 7] + rz * dec_geom[j, 8]) * dec_geom[j, 10]
        if tu >= -0.5 and tu < size - 0.5 and tv >= -0.5 and tv < size - 0.5:
            found = j
            break
    if found >= 0:
        k = foot * max(dec_geom[found, 9], dec_geom[found, 10])
        k2 = k * k
        lod = 0.25 * math.log2(k2 * k2 * inv_cos2) + lod_bias
        return dec_gain[found] * sample_mip(buf, offsets, dec_tex[found], n_levels, size, tu, tv, lod, False)
    else:
        rx = px - face_geom[face, 0]
        ry = py - face_geom[face, 1]
        rz = pz - face_geom[face, 2]
        tu = (rx * face_geom[face, 3] + ry * face_geom[face, 4] + rz * face_geom[face, 5]) * face_geom[face, 9]
        tv = (rx * face_geom[face, 6] + ry * face_geom[face, 7] + rz * face_geom[face, 8]) * face_geom[face, 10]
        k = foot * max(face_geom[face, 9], face_geom[face, 10])
        k2 = k * k
        lod = 0.25 * math.log2(k2 * k2 * inv_cos2) + lod_bias
        return face_gain[face] * sample_mip(buf, offsets, face_tex[face], n_levels, size, tu, tv, lod, True)


@njit(**_INL)
def _trace(ox, oy, oz, R, xc, yc, f_eff, lod_bias, room, boxes, face_geom, face_tex, face_gain,
           dec_geom, dec_face, dec_tex, dec_gain, buf, offsets, n_levels, size):
    dx = R[0, 0] * xc + R[0, 1] * yc + R[0, 2]
    dy = R[1, 0] * xc + R[1, 1] * yc + R[1, 2]
    dz = R[2, 0] * xc + R[2, 1] * yc + R[2, 2]
    t, face = cast_ray(ox, oy, oz, dx, dy, dz, room, boxes)
    if face < 0:
        return t, face, 0.0
    a = (face % 6) // 2
    dn = dx if a == 0 else (dy if a == 1 else dz)
    d2 = dx * dx + dy * dy + dz * dz
    inv_cos2 = d2 / max(dn * dn, 0.0004 * d2)
    val = shade(ox + t * dx, oy + t * dy, oz + t * dz, face, inv_cos2, t / f_eff, lod_bias, face_geom,
                face_tex, face_gain, dec_geom, dec_face, dec_tex, dec_gain, buf, offsets, n_levels, size)
    return t, face, val


@njit(**_INL)
def _pixel(ox, oy, oz, R, u, v, f, cx, cy, ss, lod_bias, room, boxes, face_geom, face_tex, face_gain,
           dec_geom, dec_face, dec_tex, dec_gain, buf, offsets, n_levels, size):
    """Depth, face and (supersampled) albedo of pixel ``(u, v)``.

    Ray 0 goes through the pixel centre (depth, face and, for ``ss = 1``, the albedo); for
    ``ss > 1`` rays ``1 .. ss^2`` sample the sub-pixel grid ``u + (sx + 0.5)/ss - 0.5`` and are
    averaged. Every sub-ray filters the texture at the footprint of the whole pixel
    (``f_eff = f``), so supersampling anti-aliases edges and texture without adding detail
    beyond the pixel rate.
    """
    n_rays = 1 if ss == 1 else ss * ss + 1
    inv_ss = 1.0 / ss
    t0 = 0.0
    face0 = -1
    val0 = 0.0
    acc = 0.0
    for k in range(n_rays):
        if k == 0:
            xc = (u - cx) / f
            yc = (v - cy) / f
        else:
            sy = (k - 1) // ss
            sx = (k - 1) % ss
            xc = (u + (sx + 0.5) * inv_ss - 0.5 - cx) / f
            yc = (v + (sy + 0.5) * inv_ss - 0.5 - cy) / f
        t, face, val = _trace(ox, oy, oz, R, xc, yc, f, lod_bias, room, boxes, face_geom, face_tex,
                              face_gain, dec_geom, dec_face, dec_tex, dec_gain, buf, offsets,
                              n_levels, size)
        if k == 0:
            t0, face0, val0 = t, face, val
        else:
            acc += val
    if ss == 1:
        return t0, face0, val0
    return t0, face0, acc * inv_ss * inv_ss


@njit(**_INL)
def segment_clear(ax, ay, az, px, py, pz, boxes):
    """True when no box crosses the segment from ``a`` to ``p`` before ``p``.

    Slab entry ``s`` along ``a + s (p - a)``; an entry at ``s < 1 - 1e-5`` occludes (the room is
    convex and ``p`` inside it, so only boxes can occlude; ``p`` itself may lie on a box face).
    """
    dx = px - ax
    dy = py - ay
    dz = pz - az
    ix = 1.0 / dx if dx != 0.0 else 1e300
    iy = 1.0 / dy if dy != 0.0 else 1e300
    iz = 1.0 / dz if dz != 0.0 else 1e300
    for b in range(boxes.shape[0]):
        ex, xx, _ = _slab(ax, ix, boxes[b, 0], boxes[b, 3])
        ey, xy, _ = _slab(ay, iy, boxes[b, 1], boxes[b, 4])
        ez, xz, _ = _slab(az, iz, boxes[b, 2], boxes[b, 5])
        sn = max(ex, max(ey, ez))
        sf = min(xx, min(xy, xz))
        if sn <= sf and sn > 0.0 and sn < 1.0 - 1e-5:
            return False
    return True


@njit(**_INL)
def grey_level(albedo, scale, u, v, f2, cx, cy, vignetting, noise):
    """``clip(floor(255 * scale * albedo * vignette + noise + 0.5), 0, 255)`` (see render_pair)."""
    x = 255.0 * scale * albedo
    if vignetting != 0.0:
        r2 = (u - cx) * (u - cx) + (v - cy) * (v - cy)
        c2 = f2 / (f2 + r2)
        x *= 1.0 - vignetting * (1.0 - c2 * c2)
    x = math.floor(x + noise + 0.5)
    if x < 0.0:
        return np.uint8(0)
    if x > 255.0:
        return np.uint8(255)
    return np.uint8(x)


@njit(**_INL)
def _coprime_stride(h):
    """The first integer >= 0.618 h that is coprime to ``h`` (1 for tiny h)."""
    k = max(1, int(0.618 * h))
    while True:
        a, b = k, h
        while b:
            a, b = b, a % b
        if a == 1:
            return k
        k += 1


@njit(parallel=True, cache=True, error_model="numpy")
def render_pair(R, origins, f, cx, cy, ss, lod_bias, room, boxes, face_geom, face_tex, face_gain,
                dec_geom, dec_face, dec_tex, dec_gain, buf, offsets, n_levels, size,
                scales, vignetting, noise, out_img, out_depth, out_face, out_albedo, fb, out_nonocc):
    """Ray-cast the two views of a rectified rig and form their grey images.

    Parameters
    ----------
    R : (3, 3) float64
        ``R_world_cam`` of both cameras (columns: camera x, y, z axes in the world).
    origins : (2, 3) float64
        Left and right camera centres in the world, metres.
    f, cx, cy : float
        Pinhole intrinsics in pixels.
    ss : int
        Supersampling: ``ss x ss`` rays per pixel on a regular sub-pixel grid, averaged (box
        filter), each filtering the texture at the pixel's footprint; depth and face come
        from the ray through the pixel centre.
    lod_bias : float
        Added to every mip level (octaves of extra blur; the camera's optical blur).
    scales : (2,) float64
        ``exposure * gain`` of each view.
    vignetting : float
        Strength of the ``cos^4`` fall-off, ``vignette = 1 - vignetting (1 - cos^4(alpha))``,
        ``cos(alpha) = f / sqrt(f^2 + r^2)``.
    noise : (2, H, W) float32 or (0, 0, 0)
        Grey-level noise added before rounding, or none.
    out_img : (2, H, W) uint8
        ``clip(floor(255 * scale * albedo * vignette + noise + 0.5), 0, 255)``.
    out_depth : (2, H, W) float32
        Camera ``z`` of the hit (the ray direction has camera ``z = 1``, so ``t`` is depth).
    out_face : (2, H, W) int16
        Face hit by the centre ray.
    out_albedo : (2, H, W) float32 or (0, 0, 0)
        Mean albedo, stored when given.
    fb : float
        ``f * baseline`` (pixel metres), for the disparity ``d = fb / depth`` of the left view.
    out_nonocc : (H, W) bool or (0, 0)
        When given: whether the right camera also sees the surface point of each left pixel,
        i.e. ``u - d`` lies in ``[-0.5, W - 0.5)`` and :func:`segment_clear` from the right
        centre to the point (the ray through right pixel ``(u - d, v)`` hits nothing before it).
    """
    h = out_img.shape[1]
    w = out_img.shape[2]
    has_noise = noise.shape[0] == 2
    keep_albedo = out_albedo.shape[0] == 2
    keep_nonocc = out_nonocc.shape[0] == h
    f2 = f * f
    # rows are visited in the order v = (j * stride) mod H (stride coprime to H), so that every
    # thread's contiguous block of iterations spreads over the whole image (balanced load)
    stride = _coprime_stride(h)
    for i in prange(2 * h):
        side = i % 2
        v = ((i // 2) * stride) % h
        ox = origins[side, 0]
        oy = origins[side, 1]
        oz = origins[side, 2]
        scale = scales[side]
        for u in range(w):
            t, face, val = _pixel(ox, oy, oz, R, u, v, f, cx, cy, ss, lod_bias, room, boxes, face_geom,
                                  face_tex, face_gain, dec_geom, dec_face, dec_tex, dec_gain,
                                  buf, offsets, n_levels, size)
            out_depth[side, v, u] = t
            out_face[side, v, u] = face
            if keep_albedo:
                out_albedo[side, v, u] = val
            nz = noise[side, v, u] if has_noise else 0.0
            out_img[side, v, u] = grey_level(val, scale, u, v, f2, cx, cy, vignetting, nz)
            if keep_nonocc and side == 0:
                ur = u - fb / t
                if face < 0 or ur < -0.5 or ur >= w - 0.5:
                    out_nonocc[v, u] = False
                else:
                    xc = (u - cx) / f
                    yc = (v - cy) / f
                    px = ox + t * (R[0, 0] * xc + R[0, 1] * yc + R[0, 2])
                    py = oy + t * (R[1, 0] * xc + R[1, 1] * yc + R[1, 2])
                    pz = oz + t * (R[2, 0] * xc + R[2, 1] * yc + R[2, 2])
                    out_nonocc[v, u] = segment_clear(origins[1, 0], origins[1, 1], origins[1, 2],
                                                     px, py, pz, boxes)
