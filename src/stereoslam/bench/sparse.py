"""Benchmark suite ``sparse``: the sparse census stereo of "Stereo Calculation of Significant Points
Using a FPGA" on Motorcycle, against OpenCV.

Accuracy on the Middlebury 2014 Motorcycle pair (scikit-image, 741x500, ground truth NaN where
unknown): accepted matches and the share with ``|d - d_gt| <= 1`` px (and <= 2 px), for each
mode and detector, and for the Significant Points paper's plain single-code distance (``aggregation=0``). Peer:
OpenCV's usual sparse stereo front end (``cv2.goodFeaturesToTrack`` on the left image, pyramidal
Lucas-Kanade into the right image, rows within 1 px, disparity in range, forward-backward check
within 1 px), on the same points budget.

Speed at 720x480 (Motorcycle crop): the whole sparse step, detection in both images plus
matching, against the 16 ms target, the Significant Points paper's 15 frames/s FPGA and 5 frames/s Pentium III, and
the OpenCV front end.
"""

from __future__ import annotations

import os

# see stereoslam.bench.features: numba's OpenMP workers must not spin on a shared machine
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402

from stereoslam.bench.harness import BenchContext, SuiteResult, cpu_time, motorcycle, time_call  # noqa: E402

SIGNIFICANT_POINTS_FPGA_MS = 1e3 / 15.0
SIGNIFICANT_POINTS_PIII_MS = 1e3 / 5.0
TARGET_MS = 16.0
MAX_CORNERS = 3000


def _points_cfg():
    from stereoslam.stereo.sparse import SparseStereoConfig

    return SparseStereoConfig(candidates="points", lr_check=True, max_cost=10.0)


def _accuracy(uv, d, gt) -> dict:
    u = np.rint(uv[:, 0]).astype(int)
    v = np.rint(uv[:, 1]).astype(int)
    g = gt[v, u]
    ok = np.isfinite(g) & np.isfinite(d)
    e = np.abs(d[ok] - g[ok])
    return {
        "accepted": int(len(d)),
        "with_gt": int(ok.sum()),
        "within_1px_pct": round(100 * float(np.mean(e <= 1.0)), 2) if ok.any() else None,
        "within_2px_pct": round(100 * float(np.mean(e <= 2.0)), 2) if ok.any() else None,
        "mean_abs_err_px": round(float(e.mean()), 3) if ok.any() else None,
    }


def opencv_sparse(L, R, max_corners=MAX_CORNERS, max_disparity=64):
    """OpenCV front end: GFTT on the left, LK into the right, row and forward-backward checks.
    Returns (uv (M, 2) float32, d (M,) float32)."""
    import cv2

    p0 = cv2.goodFeaturesToTrack(L, max_corners, 0.001, 5)
    if p0 is None:
        return np.zeros((0, 2), np.float32), np.zeros(0, np.float32)
    lk = dict(winSize=(21, 21), maxLevel=3,
              criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    p1, st, _ = cv2.calcOpticalFlowPyrLK(L, R, p0, None, **lk)
    pb, stb, _ = cv2.calcOpticalFlowPyrLK(R, L, p1, None, **lk)
    p0, p1, pb = p0.reshape(-1, 2), p1.reshape(-1, 2), pb.reshape(-1, 2)
    d = p0[:, 0] - p1[:, 0]
    ok = (st.ravel() == 1) & (stb.ravel() == 1) & (np.abs(p1[:, 1] - p0[:, 1]) <= 1.0)
    ok &= (d >= 0) & (d < max_disparity) & (np.linalg.norm(pb - p0, axis=1) <= 1.0)
    return p0[ok].astype(np.float32), d[ok].astype(np.float32)


def run(ctx: BenchContext) -> SuiteResult:
    from stereoslam.features import HarrisConfig, PrewittConfig, ShiTomasiConfig, detect_corners
    from stereoslam.stereo.sparse import SparseStereoConfig, match_sparse

    POINTS_CFG = _points_cfg()  # noqa: N806 - a constant of this run
    res = SuiteResult("sparse")
    rep = ctx.n_repeat
    L, R, gt = motorcycle()
    st = ShiTomasiConfig(quality_level=0.001, min_distance=5.0)

    # --- accuracy on the full Motorcycle pair ------------------------------------------------
    setups = {
        "shi-tomasi, all pixels (default)": ("shi-tomasi", st, SparseStereoConfig()),
        "shi-tomasi, right points": ("shi-tomasi", st, SparseStereoConfig(candidates="points")),
        "shi-tomasi, right points, mutual, max cost 10": ("shi-tomasi", st, POINTS_CFG),
        "shi-tomasi, Significant Points single code (aggregation 0)": ("shi-tomasi", st,
                                                                       SparseStereoConfig(aggregation=0)),
        "harris ChipVision2, all pixels": ("harris", HarrisConfig(quality_level=0.001, min_distance=5.0),
                                        SparseStereoConfig()),
        "prewitt Kalomiros & Lygouras, all pixels": ("prewitt", PrewittConfig(), SparseStereoConfig()),
    }
    if ctx.quick:
        setups = {k: setups[k] for k in list(setups)[:3]}
    for name, (det, dcfg, scfg) in setups.items():
        m = match_sparse(L, R, detector=det, max_disparity=64, config=scfg, detector_config=dcfg,
                         max_corners=MAX_CORNERS)
        res.add(f"motorcycle {name}", points=m.n_points, **_accuracy(m.uv, m.disparity, gt))
        if name.endswith("(default)"):
            acc = _accuracy(m.uv, m.disparity, gt)
            res.ratios["accepted_matches (target >= 1000)"] = acc["accepted"]
            res.ratios["within_1px_pct (target >= 95)"] = acc["within_1px_pct"]
    uv_cv, d_cv = opencv_sparse(L, R)
    res.add("motorcycle opencv GFTT + pyramidal LK (peer)", points=MAX_CORNERS, **_accuracy(uv_cv, d_cv, gt))

    # --- speed at 720x480 -----------------------------------------------------------------------
    L2, R2 = L[:480, :720].copy(), R[:480, :720].copy()
    cfg_all = SparseStereoConfig()
    cfg_pts = POINTS_CFG

    def step_both_all():
        fl = detect_corners(L2, "shi-tomasi", st, max_corners=MAX_CORNERS)
        detect_corners(R2, "shi-tomasi", st, max_corners=MAX_CORNERS)
        return match_sparse(L2, R2, fl, max_disparity=64, config=cfg_all)

    def step_left_all():
        return match_sparse(L2, R2, detector="shi-tomasi", detector_config=st, max_corners=MAX_CORNERS,
                            max_disparity=64, config=cfg_all)

    def step_points():
        fl = detect_corners(L2, "shi-tomasi", st, max_corners=MAX_CORNERS)
        fr = detect_corners(R2, "shi-tomasi", st, max_corners=MAX_CORNERS)
        return match_sparse(L2, R2, fl, features_right=fr, max_disparity=64, config=cfg_pts)

    t_cv = time_call(lambda: opencv_sparse(L2, R2), repeat=rep)
    for name, fn in (("detect L+R, match all pixels", step_both_all),
                     ("detect L, match all pixels", step_left_all),
                     ("detect L+R, match right points (mutual, max cost 10)", step_points)):
        t = time_call(fn, repeat=rep)
        m = fn()
        res.add(f"720x480 {name}", accepted=len(m), median_ms=round(t.median_ms, 3), iqr_ms=round(t.spread_ms, 3),
                cpu_ms=round(cpu_time(fn, repeat=rep).cpu_ms, 3), jit_s=round(t.jit_s, 3),
                fps=round(1e3 / t.median_ms, 1), vs_opencv=round(t.median_ms / t_cv.median_ms, 3))
        if name.startswith("detect L+R, match right"):
            res.ratios["points_mode_whole_step_ms"] = round(t.median_ms, 3)
        if name.startswith("detect L+R, match all"):
            res.ratios["whole_step_ms (target <= 16)"] = round(t.median_ms, 3)
            ms = t.median_ms
            res.ratios["speedup_vs_significant_points_fpga_15fps"] = round(SIGNIFICANT_POINTS_FPGA_MS / ms, 2)
            res.ratios["speedup_vs_significant_points_pentium3_5fps"] = round(SIGNIFICANT_POINTS_PIII_MS / ms, 2)
            res.ratios["time_vs_opencv_gftt_lk"] = round(t.median_ms / t_cv.median_ms, 3)
    res.add("720x480 opencv GFTT + LK both ways (peer)", accepted=len(opencv_sparse(L2, R2)[1]),
            median_ms=round(t_cv.median_ms, 3), iqr_ms=round(t_cv.spread_ms, 3),
            cpu_ms=round(cpu_time(lambda: opencv_sparse(L2, R2), repeat=rep).cpu_ms, 3),
            fps=round(1e3 / t_cv.median_ms, 1))

    res.notes.append(
        "Matching: 9x7 census, Hamming distances summed over the 3x3 block of codes (aggregation 1), "
        "uniqueness 0.5 (best <= 0.5 x best at >= 2 px away), max mean distance 16 bits, equiangular "
        "subpixel, no left-right check (the 'mutual' rows use it); Shi-Tomasi points with quality "
        "0.001, min distance 5, "
        f"at most {MAX_CORNERS}; disparities 0..63."
    )
    res.notes.append(
        f"Significant Points FPGA: 720x480 at 15 frames/s on a Virtex-II FPGA ({SIGNIFICANT_POINTS_FPGA_MS:.1f} ms) "
        "and 5 frames/s "
        f"on a Pentium III 500 MHz ({SIGNIFICANT_POINTS_PIII_MS:.0f} ms)."
    )
    res.notes.append(
        "median_ms is wall time (the harness); cpu_ms is the process CPU time of the same call (all "
        "threads), i.e. its cost on dedicated cores when other processes compete for the CPUs."
    )
    res.notes.append(
        f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}"
    )
    return res
