"""Benchmark suite ``features``: our corner detectors against OpenCV in the same run.

Response maps (640x480, Motorcycle left crop): with the same masks (Sobel 3x3, 3x3 box,
OpenCV's scaling) our Harris and minimum-eigenvalue maps are compared with ``cv2.cornerHarris``
and ``cv2.cornerMinEigenVal`` (max |difference| / max |OpenCV|); our Shi-Tomasi selection is
compared point for point with ``cv2.goodFeaturesToTrack``. ChipVision2's own Harris (Prewitt masks
+ Gaussian window) has different masks: its corners are compared by overlap instead and the
difference is explained in the notes.

Speed: each detector on a 640x480 stereo pair (both images) against the OpenCV call that
computes the same thing, plus ChipVision2's 13.7 frames/s figure.

Repeatability (Schmid et al.): a synthetic "dead leaves" view and views warped by known
homographies (rotation, scale, perspective); the share of the 500 strongest points of the
reference view, inside both views, re-detected within 1.5 px in the warped view.
"""

from __future__ import annotations

import os

# numba's OpenMP workers spin while idle; on a shared, oversubscribed machine that makes every
# parallel kernel several times slower. Passive waiting must be chosen before the first parallel
# call in the process (see the suite notes).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

from stereoslam.bench.harness import BenchContext, SuiteResult, cpu_time, motorcycle, time_call  # noqa: E402

CHIPVISION2_FPS = 13.7  # Harris on both cameras, 50 MHz FPGA


def dead_leaves(size=(480, 640), seed: int = 0, n: int = 900) -> np.ndarray:
    """Synthetic textured view: random overlapping rectangles, discs and triangles, lightly
    blurred, with mild noise; uint8 (H, W)."""
    import cv2

    rng = np.random.default_rng(seed)
    h, w = size
    img = np.full((h, w), 128.0, np.float32)
    for _ in range(n):
        c = float(rng.integers(0, 256))
        kind = rng.integers(3)
        x, y = int(rng.integers(-20, w)), int(rng.integers(-20, h))
        s = int(rng.integers(5, 60))
        if kind == 0:
            cv2.rectangle(img, (x, y), (x + s, y + int(rng.integers(5, 60))), c, -1)
        elif kind == 1:
            cv2.circle(img, (x, y), s // 2, c, -1)
        else:
            pts = np.array([[x, y], [x + s, y + int(rng.integers(-s, s))], [x + int(rng.integers(-s, s)), y + s]])
            cv2.fillConvexPoly(img, pts.astype(np.int32), c)
    img = cv2.GaussianBlur(img, (0, 0), 0.8) + rng.normal(0, 2.0, size).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)


def homographies(size=(480, 640)):
    """Named homographies about the image centre: rotations, scales and a perspective tilt."""
    h, w = size
    c = np.array([[1, 0, -w / 2], [0, 1, -h / 2], [0, 0, 1.0]])
    ci = np.linalg.inv(c)
    out = {}
    for deg in (10, 30):
        a = np.radians(deg)
        out[f"rot{deg}"] = ci @ np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]) @ c
    for s in (0.8, 1.25):
        out[f"scale{s}"] = ci @ np.diag([s, s, 1.0]) @ c
    out["persp"] = ci @ np.array([[1.0, 0.05, 0], [0.02, 1.0, 0], [2e-4, 1e-4, 1]]) @ c
    return out


def repeatability(pa, pb, H, size, eps=1.5, margin=8) -> float:
    """Share of points of view A (mapped by H) that have a B detection within ``eps`` px,
    counting only points inside both views; normalised by the smaller count (Schmid 2000)."""
    from scipy.spatial import cKDTree

    h, w = size

    def inside(p):
        return (p[:, 0] >= margin) & (p[:, 0] < w - margin) & (p[:, 1] >= margin) & (p[:, 1] < h - margin)

    def apply(H, p):
        q = np.c_[p, np.ones(len(p))] @ H.T
        return q[:, :2] / q[:, 2:]

    ma = apply(H, pa)
    a_ok = inside(ma) & inside(pa)
    mb = apply(np.linalg.inv(H), pb)
    b_ok = inside(pb) & inside(mb)
    na, nb = int(a_ok.sum()), int(b_ok.sum())
    if min(na, nb) == 0:
        return float("nan")
    d, _ = cKDTree(pb[b_ok]).query(ma[a_ok])
    return float(np.count_nonzero(d <= eps) / min(na, nb))


def _detectors(n_max: int):
    import cv2

    from stereoslam.features import HarrisConfig, PrewittConfig, ShiTomasiConfig, detect_corners

    return {
        "prewitt (Kalomiros & Lygouras)": lambda im: detect_corners(im, "prewitt", PrewittConfig(),
                                                                     max_corners=n_max).uv,
        "harris (ChipVision2)": lambda im: detect_corners(im, "harris", HarrisConfig(quality_level=0.001),
                                                          max_corners=n_max).uv,
        "shi-tomasi (Significant Points FPGA)": lambda im: detect_corners(im, "shi-tomasi",
                                                                          ShiTomasiConfig(min_distance=3),
                                                                          max_corners=n_max).uv,
        "cv2.goodFeaturesToTrack": lambda im: cv2.goodFeaturesToTrack(im, n_max, 0.01, 3).reshape(-1, 2),
        "cv2 harris via gftt": lambda im: cv2.goodFeaturesToTrack(im, n_max, 0.001, 3, useHarrisDetector=True,
                                                                k=0.04).reshape(-1, 2),
    }


def _pair_640():
    left, right, _ = motorcycle()
    return left[:480, :640].copy(), right[:480, :640].copy()


def run(ctx: BenchContext) -> SuiteResult:
    import cv2

    from stereoslam.features import (
        HarrisConfig,
        PrewittConfig,
        ShiTomasiConfig,
        detect_harris,
        detect_prewitt,
        detect_shi_tomasi,
        harris_response,
        min_eigenvalue_map,
    )

    res = SuiteResult("features")
    rep = ctx.n_repeat
    L, R = _pair_640()

    def cpu_ms(fn):
        return None if fn is None else round(cpu_time(fn, repeat=rep).cpu_ms, 3)

    def row(name, t_ours, t_peer=None, *, n_ours=None, n_peer=None, agreement=None, detail="", fns=None):
        m = {"n_ours": n_ours, "n_peer": n_peer, "agreement": agreement,
             "ours_ms": round(t_ours.median_ms, 3), "ours_iqr_ms": round(t_ours.spread_ms, 3),
             "ours_cpu_ms": None if fns is None else cpu_ms(fns[0]),
             "peer_cpu_ms": None if fns is None else cpu_ms(fns[1]),
             "peer_ms": None if t_peer is None else round(t_peer.median_ms, 3),
             "ratio": None if t_peer is None else round(t_ours.median_ms / t_peer.median_ms, 3),
             "pairs_per_s": round(1e3 / t_ours.median_ms, 1), "detail": detail}
        res.add(name, **m)

    # --- response maps with identical masks -------------------------------------------------
    cv_h = HarrisConfig(derivative="sobel", window="box", window_size=3, normalize=True, k=0.04)
    ours = harris_response(L, cv_h)
    ref = cv2.cornerHarris(L, 3, 3, 0.04)
    harris_rel = float(np.abs(ours.astype(np.float64) - ref).max() / np.abs(ref).max())
    eig = min_eigenvalue_map(L)
    eref = cv2.cornerMinEigenVal(L, 3, 3)
    eig_rel = float(np.abs(eig.astype(np.float64) - eref).max() / np.abs(eref).max())
    t_h = time_call(lambda: (harris_response(L, cv_h), harris_response(R, cv_h)), repeat=rep)
    t_hc = time_call(lambda: (cv2.cornerHarris(L, 3, 3, 0.04), cv2.cornerHarris(R, 3, 3, 0.04)), repeat=rep)
    row("harris map, cv2 masks | cv2.cornerHarris", t_h, t_hc, agreement=f"max rel diff {harris_rel:.1e}")
    t_e = time_call(lambda: (min_eigenvalue_map(L), min_eigenvalue_map(R)), repeat=rep)
    t_ec = time_call(lambda: (cv2.cornerMinEigenVal(L, 3, 3), cv2.cornerMinEigenVal(R, 3, 3)), repeat=rep)
    row("min-eig map | cv2.cornerMinEigenVal", t_e, t_ec, agreement=f"max rel diff {eig_rel:.1e}")

    # --- Shi-Tomasi selection identical to goodFeaturesToTrack ------------------------------
    st = ShiTomasiConfig(quality_level=0.01, min_distance=10)
    f = detect_shi_tomasi(L, st, max_corners=1000)
    g = cv2.goodFeaturesToTrack(L, 1000, 0.01, 10).reshape(-1, 2)
    same = len(f) == len(g) and bool(np.array_equal(f.uv, g))
    t_s = time_call(lambda: (detect_shi_tomasi(L, st, 1000), detect_shi_tomasi(R, st, 1000)), repeat=rep)
    t_sc = time_call(lambda: (cv2.goodFeaturesToTrack(L, 1000, 0.01, 10), cv2.goodFeaturesToTrack(R, 1000, 0.01, 10)),
                     repeat=rep)
    row("shi-tomasi | cv2.goodFeaturesToTrack", t_s, t_sc, n_ours=len(f), n_peer=len(g),
        agreement="identical points" if same else "differ", detail="quality 0.01, min distance 10, max 1000")

    # --- ChipVision2's Harris: Prewitt masks + Gaussian window, threshold, 3x3 filter -----------
    paper = HarrisConfig()
    t_p = time_call(lambda: (detect_harris(L, paper), detect_harris(R, paper)), repeat=rep)
    t_pc = time_call(lambda: (cv2.cornerHarris(L, 3, 3, 0.04), cv2.cornerHarris(R, 3, 3, 0.04)), repeat=rep)

    def cv_harris_detect(img):
        r = cv2.cornerHarris(img, 3, 3, 0.04)
        m = (r == cv2.dilate(r, None)) & (r > 0.01 * r.max())
        return np.argwhere(m)

    t_pd = time_call(lambda: (cv_harris_detect(L), cv_harris_detect(R)), repeat=rep)
    fp = detect_harris(L, paper)
    gp = cv_harris_detect(L)[:, ::-1].astype(np.float32)
    from scipy.spatial import cKDTree

    overlap = float(np.mean(cKDTree(gp).query(fp.uv)[0] <= 1.5)) if len(fp) and len(gp) else float("nan")
    row("harris ChipVision2 detect | cv2.cornerHarris map", t_p, t_pc, n_ours=len(fp), n_peer=len(gp),
        fns=(lambda: (detect_harris(L, paper), detect_harris(R, paper)),
             lambda: (cv2.cornerHarris(L, 3, 3, 0.04), cv2.cornerHarris(R, 3, 3, 0.04))),
        agreement=f"{100 * overlap:.1f} % within 1.5 px",
        detail="Prewitt, Gaussian sigma 1 (7 taps), 1 % threshold, 3x3 NMS")
    row("harris ChipVision2 detect | cv2 Harris+dilate+threshold", t_p, t_pd, n_ours=len(fp), n_peer=len(gp),
        detail="peer also does the 3x3 maximum and threshold")
    res.ratios["harris_pair_vs_cv2_cornerHarris"] = round(t_p.median_ms / t_pc.median_ms, 3)
    res.ratios["harris_pair_vs_cv2_harris_detect"] = round(t_p.median_ms / t_pd.median_ms, 3)
    res.ratios["harris_pairs_per_s_vs_chipvision2_13.7"] = round(1e3 / t_p.median_ms / CHIPVISION2_FPS, 2)

    # --- Kalomiros & Lygouras's Prewitt corners ---------------------------------------------
    pc = PrewittConfig()
    t_w = time_call(lambda: (detect_prewitt(L, pc), detect_prewitt(R, pc)), repeat=rep)
    row("prewitt Kalomiros & Lygouras detect (no OpenCV peer)", t_w, n_ours=len(detect_prewitt(L, pc)),
        detail="edge threshold 96, signed thinning until stable")

    # --- repeatability under homographies ------------------------------------------------------
    size = (480, 640)
    base = dead_leaves(size, seed=1)
    Hs = homographies(size)
    if ctx.quick:
        Hs = {k: Hs[k] for k in ("rot10", "persp")}
    dets = _detectors(500)
    for name, det in dets.items():
        pa = det(base).astype(np.float64)
        vals = {}
        for hname, H in Hs.items():
            view = cv2.warpPerspective(base, H, (size[1], size[0]), flags=cv2.INTER_LINEAR)
            vals[hname] = repeatability(pa, det(view).astype(np.float64), H, size)
        mean = float(np.nanmean(list(vals.values())))
        res.add(f"repeatability {name}", n_ours=len(pa), agreement=f"mean {100 * mean:.1f} %",
                detail=", ".join(f"{k} {100 * v:.1f}" for k, v in vals.items()))
        key = name.split(" (")[0].replace(" ", "_").replace(".", "_")
        res.ratios[f"repeatability_{key}"] = round(mean, 4)

    res.notes.append(
        f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}"
    )
    res.ratios["harris_response_max_rel_diff_vs_cv2"] = harris_rel
    res.ratios["min_eig_max_rel_diff_vs_cv2"] = eig_rel
    res.ratios["shi_tomasi_identical_to_gftt"] = same
    res.notes.append(
        "Response maps with identical masks (Sobel 3x3, 3x3 box sum, OpenCV's 1/(4*3*255) scaling) "
        "agree with cv2.cornerHarris / cv2.cornerMinEigenVal to the max_rel_diff shown (float32 sums in "
        "a different order); goodFeaturesToTrack's selection (threshold, 3x3 dilate test, stable "
        "sort with the later pixel first on ties, greedy min-distance grid) is reproduced point for point."
    )
    res.notes.append(
        "ChipVision2's Harris differs from cv2.cornerHarris on purpose: Prewitt masks (eq. 6-7) instead of "
        "Sobel, a Gaussian window (sigma 1, 7 taps, eq. 8) instead of a 3x3 box, raw integer gradients, "
        "and a strict 3x3 non-maximum filter; its corners are compared by overlap (share of ours within "
        "1.5 px of an OpenCV Harris maximum at 1 % of the peak), not value by value."
    )
    res.notes.append(
        f"Speed on 640x480 (Motorcycle crop), both images; ChipVision2 ran Harris on both cameras at "
        f"{CHIPVISION2_FPS} frames/s. Repeatability: 500 strongest points, eps 1.5 px, synthetic dead-leaves "
        "view warped by cv2.warpPerspective (bilinear)."
    )
    return res
