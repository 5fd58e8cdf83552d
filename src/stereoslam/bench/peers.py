"""Plain-numpy peers the benchmarks time; the tests pin the kernels to them.

Each function here is a straightforward numpy transcription of a numba kernel's definition. A
benchmark suite runs it in the same process as the kernel and reports the ratio (DESIGN.md,
"Performance"); a test asserts that the kernel gives the same result, so the peer is also the
executable statement of what the kernel computes. References that only the tests use live in
``tests/``.

Functions
---------
numpy_scan
    The landmarks scanline test (:mod:`stereoslam.landmarks.detect`) over a whole image; timed by
    ``stereoslam bench landmarks``, pinned by ``tests/landmarks/test_kernels.py``.
cast_rays_reference, render_albedo_reference
    Nearest hit of rays in a :class:`~stereoslam.sim.room.RoomScene` and the one-ray-per-pixel
    albedo/depth of a view (:func:`stereoslam.sim._kernels.render_view` with ``ss = 1``); timed by
    ``stereoslam bench sim``, pinned by ``tests/sim/test_room.py``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from stereoslam._validate import check_transform

if TYPE_CHECKING:
    from stereoslam.sim.room import RoomScene

__all__ = ["numpy_scan", "cast_rays_reference", "render_albedo_reference"]


# ----------------------------------------------------------------------------------------------
# landmarks: the scanline test


def numpy_scan(img: np.ndarray, t_min=3, w=64, k=1, min_contrast=10, max_gap=1, min_tests=4) -> np.ndarray:
    """Plain-numpy peer of the scanline test: (H, W) bool mask of accepted centres.

    Every column of every row is tested at once, one scale ``t`` at a time (the same test,
    run-length and gap rule as :func:`stereoslam.landmarks._kernels.scan_row`). The kernel
    reports the floor midpoint of each run of accepted columns; this returns the runs.

    Parameters
    ----------
    img : (H, W) uint8
        Grey image.
    t_min, w, k : int
        Smallest and largest test scale and its step, pixels.
    min_contrast : int
        Smallest ``|a - b|`` grey-level difference of a side test.
    max_gap : int
        Failed scales tolerated inside a run of passed ones.
    min_tests : int
        Passed scales needed (longest run) to accept a centre.

    Returns
    -------
    (H, W) bool
        True at accepted centres; the ``2 t_min`` columns at each border are False.
    """
    a = img.astype(np.int32)
    h, wd = a.shape
    best = np.zeros((h, wd), np.int32)
    cur = np.zeros((h, wd), np.int32)
    gap = np.zeros((h, wd), np.int32)
    alive = np.ones((h, wd), bool)
    cols = np.arange(wd)
    for t in range(t_min, w + 1, k):
        s = (181 * t + 64) >> 7
        alive &= (cols - 2 * t >= 0) & (cols + 2 * t < wd)
        ok = alive.copy()
        for d in (1, -1):
            idx_a = np.clip(cols + d * t, 0, wd - 1)
            idx_b = np.clip(cols + d * s, 0, wd - 1)
            idx_e = np.clip(cols + d * 2 * t, 0, wd - 1)
            va, vb, ve = a[:, idx_a], a[:, idx_b], a[:, idx_e]
            dab = np.abs(va - vb)
            ok &= (dab >= min_contrast) & (2 * np.abs(va - ve) < dab)
        cur = np.where(ok, cur + 1, cur)
        gap = np.where(ok, 0, np.where(cur > 0, gap + 1, gap))
        reset = ~ok & (gap > max_gap)
        cur = np.where(reset, 0, cur)
        gap = np.where(reset, 0, gap)
        best = np.maximum(best, cur)
    mask = best >= min_tests
    mask[:, :2 * t_min] = False
    mask[:, wd - 2 * t_min:] = False
    return mask


# ----------------------------------------------------------------------------------------------
# sim: the room ray-caster




def _np_bilinear(buf, off, n, x, y, tiled):
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx, fy = x - x0, y - y0
    ix0, iy0 = x0.astype(np.int64), y0.astype(np.int64)
    if tiled:
        def m(i):
            j = i & (2 * n - 1)
            return np.where(j >= n, 2 * n - 1 - j, j)
    else:
        def m(i):
            return np.clip(i, 0, n - 1)
    xa, xb, ya, yb = m(ix0), m(ix0 + 1), m(iy0), m(iy0 + 1)
    a = buf[off + ya * n + xa].astype(np.float64)
    b = buf[off + ya * n + xb].astype(np.float64)
    c = buf[off + yb * n + xa].astype(np.float64)
    d = buf[off + yb * n + xb].astype(np.float64)
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def _np_sample_mip(scene, tex, tu, tv, lod, tiled):
    nl, S = scene._n_levels, scene._tex_size
    lod = np.clip(lod, 0.0, nl - 1)
    l0 = np.minimum(np.floor(lod).astype(np.int64), nl - 1)
    fl = lod - l0
    out = np.zeros(tu.shape)
    for level in range(nl):
        for lev, wgt in ((l0, 1 - fl), (l0 + 1, fl)):
            sel = (lev == level) & (wgt > 0)
            if not np.any(sel):
                continue
            s = float(1 << level)
            offs = scene._offsets[tex[sel], level]
            val = _np_bilinear(scene._buf, offs, S >> level, (tu[sel] + 0.5) / s - 0.5,
                               (tv[sel] + 0.5) / s - 0.5, tiled)
            out[sel] += wgt[sel] * val
    return out


def cast_rays_reference(scene: RoomScene, origin, dirs):
    """Plain-numpy nearest hit of rays ``origin + t dirs`` (``dirs (N, 3)``): ``(t, face)``.

    Parameters
    ----------
    scene : RoomScene
        The room (walls ``0..5``: ``2 a`` at coordinate 0 and ``2 a + 1`` at the far wall of
        axis ``a``) and its furniture boxes (faces ``6 + 6 b + ...``).
    origin : (3,) array_like
        Ray origin, world metres.
    dirs : (N, 3) array_like
        Ray directions in the world frame (need not be unit: ``t`` is in their units).

    Returns
    -------
    t : (N,) float64
        Ray parameter of the nearest hit (1e30 where nothing is hit).
    face : (N,) int64
        Face id of the hit, -1 where none.
    """
    o = np.asarray(origin, dtype=np.float64)
    d = np.asarray(dirs, dtype=np.float64)
    n = d.shape[0]
    t_best = np.full(n, 1e30)
    face = np.full(n, -1, np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(3):
            tp = np.where(d[:, a] > 0, (scene.room[a] - o[a]) / d[:, a], np.inf)
            tn = np.where(d[:, a] < 0, -o[a] / d[:, a], np.inf)
            for t, fc in ((tp, 2 * a + 1), (tn, 2 * a)):
                better = t < t_best
                t_best = np.where(better, t, t_best)
                face = np.where(better, fc, face)
        for b in range(scene.boxes.shape[0]):
            t_near = np.full(n, -1e30)
            t_far = np.full(n, 1e30)
            f_near = np.full(n, -1, np.int64)
            miss = np.zeros(n, bool)
            for a in range(3):
                lo, hi = scene.boxes[b, a], scene.boxes[b, 3 + a]
                zero = d[:, a] == 0
                miss |= zero & ((o[a] < lo) | (o[a] > hi))
                inv = 1.0 / d[:, a]
                t0, t1 = (lo - o[a]) * inv, (hi - o[a]) * inv
                pos = d[:, a] > 0
                te = np.where(pos, t0, t1)
                tx = np.where(pos, t1, t0)
                fe = 6 + 6 * b + 2 * a + np.where(pos, 0, 1)
                upd = ~zero & (te > t_near)
                t_near = np.where(upd, te, t_near)
                f_near = np.where(upd, fe, f_near)
                t_far = np.where(~zero & (tx < t_far), tx, t_far)
            hit = ~miss & (t_near <= t_far) & (t_near > 0) & (t_near < t_best)
            t_best = np.where(hit, t_near, t_best)
            face = np.where(hit, f_near, face)
    return t_best, face


def render_albedo_reference(scene: RoomScene, T_world_cam, f, cx, cy, size, blur: float = 0.75):
    """Plain-numpy version of the one-ray-per-pixel albedo and depth of one view.

    Same definition as :func:`stereoslam.sim._kernels.render_view` with ``ss = 1``; used by the
    tests (the kernel must equal it) and as the benchmark peer.

    Parameters
    ----------
    scene : RoomScene
    T_world_cam : (4, 4) array_like
        Camera pose (camera frame into the room frame, metres).
    f, cx, cy : float
        Focal length and principal point, pixels.
    size : (int, int)
        ``(width, height)`` in pixels.
    blur : float
        Mipmap level bias in octaves (the renderer's ``blur``).

    Returns
    -------
    albedo : (H, W) float64
        Surface gain (0.85 .. 1.15) times the mip-mapped texture albedo (``[0.02, 0.98]``).
    depth : (H, W) float64
        Ray parameter of the hit: camera ``z`` in metres (rays have unit ``z``).
    face : (H, W) int64
        Face id hit by each pixel's ray.
    """
    T = check_transform(T_world_cam, "T_world_cam")
    w, h = size
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.stack([(uu - cx) / f, (vv - cy) / f, np.ones_like(uu)], axis=-1).reshape(-1, 3)
    d = rays @ T[:3, :3].T
    o = T[:3, 3]
    t, face = cast_rays_reference(scene, o, d)
    p = o + t[:, None] * d
    axis = (face % 6) // 2
    dn = np.take_along_axis(d, axis[:, None], axis=1)[:, 0]
    cos_inc = np.abs(dn) / np.linalg.norm(d, axis=1)
    obliq = 1.0 / np.sqrt(np.maximum(cos_inc, 0.02))
    foot = t / f
    alb = np.zeros(t.shape)
    done = np.zeros(t.shape, bool)
    S = scene._tex_size
    for j in range(scene.dec_face.shape[0]):
        g = scene.dec_geom[j]
        sel = (face == scene.dec_face[j]) & ~done
        r = p[sel] - g[0:3]
        tu = (r @ g[3:6]) * g[9]
        tv = (r @ g[6:9]) * g[10]
        inside = (tu >= -0.5) & (tu < S - 0.5) & (tv >= -0.5) & (tv < S - 0.5)
        idx = np.flatnonzero(sel)[inside]
        tpp = foot[idx] * max(g[9], g[10]) * obliq[idx]
        lod = np.log2(tpp) + blur
        alb[idx] = scene.dec_gain[j] * _np_sample_mip(
            scene, np.full(idx.size, scene.dec_tex[j]), tu[inside], tv[inside], lod, False)
        done[idx] = True
    idx = np.flatnonzero(~done)
    g = scene.face_geom[face[idx]]
    r = p[idx] - g[:, 0:3]
    tu = np.sum(r * g[:, 3:6], axis=1) * g[:, 9]
    tv = np.sum(r * g[:, 6:9], axis=1) * g[:, 10]
    tpp = foot[idx] * np.maximum(g[:, 9], g[:, 10]) * obliq[idx]
    lod = np.log2(tpp) + blur
    alb[idx] = scene.face_gain[face[idx]] * _np_sample_mip(scene, scene.face_tex[face[idx]], tu, tv, lod, True)
    return alb.reshape(h, w), t.reshape(h, w), face.reshape(h, w)
