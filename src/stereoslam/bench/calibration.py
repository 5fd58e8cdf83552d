"""Benchmark suite ``calibration``: recovery of a synthetic rig, Fusiello vs OpenCV rectification.

Accuracy (issue 5 targets). For each seed: a synthetic 640x480 rig
(:func:`stereoslam.sim.chessboard.synthetic_rig`), 20 views of a 13x9 board (2 cm squares)
drawn by :func:`stereoslam.sim.chessboard.synthetic_views` with its default capture plan
and 0.2 px Gaussian corner noise per axis, calibrated by
:func:`stereoslam.camera.calibrate.calibrate_stereo`. Reported: the largest relative error of
fx/fy and of cx/cy over both cameras (target 0.3 %), |k1 error| (0.01), baseline error
(0.3 %), relative-rotation error (0.1 deg). Then the calibrated rig is rectified by our
Fusiello-Trucco-Verri implementation and by ``cv2.stereoRectify`` (alpha 0) and the epipolar
error |v_left - v_right| is measured on the exact corners of 10 held-out views (target: median
<= 0.1 px, max <= 0.5 px), side by side. Seeds 0-9 are listed one by one; seeds 0-29 are
summarised as a distribution (median, 90th percentile, worst) with the count of sets that
meet every target (quick mode: seeds 0-1 only).

Speed (peer: OpenCV in the same process): rectification transforms, undistort+rectify maps,
projection and converged undistortion of 100 000 points.
"""

from __future__ import annotations

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, time_call

TARGETS = {"f_err_pct": 0.3, "c_err_pct": 0.3, "k1_err": 0.01, "baseline_err_pct": 0.3, "rot_err_deg": 0.1,
           "fusiello_med_px": 0.1, "fusiello_max_px": 0.5, "opencv_med_px": 0.1, "opencv_max_px": 0.5}


def accuracy_case(seed: int, rendered: bool = False, **config) -> dict:
    """Calibrate one synthetic set and measure every target quantity (``config``: fields of
    :class:`~stereoslam.camera.calibrate.CalibrationConfig`). ``rendered``: instead of noisy
    true corners, render the 20 views (blur 0.6 px, noise 2 grey levels) and detect the corners."""
    import cv2

    from stereoslam.camera.calibrate import CalibrationConfig, calibrate_stereo
    from stereoslam.camera.chessboard import BoardSpec
    from stereoslam.camera.rectify import rectify_stereo
    from stereoslam.sim.chessboard import ViewsConfig, synthetic_rig, synthetic_views

    board = BoardSpec(13, 9, 0.02)
    rig = synthetic_rig((640, 480), seed=seed)
    views = synthetic_views(rig, board, ViewsConfig(n_views=20, corner_noise_px=0.2, seed=seed))
    held = synthetic_views(rig, board, ViewsConfig(n_views=10, corner_noise_px=0.0, seed=1000 + seed))
    if rendered:
        from stereoslam.camera.calibrate import calibrate_images
        from stereoslam.sim.chessboard import RenderConfig

        imgs = [views.render(i, RenderConfig(blur_sigma=0.6, noise_sigma=2.0), seed=seed) for i in range(len(views))]
        cal = calibrate_images([a for a, _ in imgs], [b for _, b in imgs], CalibrationConfig(board=board, **config))
    else:
        cal = calibrate_stereo(list(views.corners_left), list(views.corners_right), (640, 480),
                               CalibrationConfig(board=board, **config))
    f_err = c_err = k1 = 0.0
    for side in ("left", "right"):
        t, e = getattr(rig, side), getattr(cal.rig, side)
        f_err = max(f_err, abs(e.fx / t.fx - 1), abs(e.fy / t.fy - 1))
        c_err = max(c_err, abs(e.cx / t.cx - 1), abs(e.cy / t.cy - 1))
        k1 = max(k1, abs(e.dist[0] - t.dist[0]))
    dR = cal.rig.T_right_left[:3, :3] @ rig.T_right_left[:3, :3].T
    out = {
        "f_err_pct": round(100 * f_err, 4),
        "c_err_pct": round(100 * c_err, 4),
        "k1_err": round(float(k1), 5),
        "baseline_err_pct": round(100 * abs(cal.rig.baseline / rig.baseline - 1), 4),
        "rot_err_deg": round(float(np.degrees(np.linalg.norm(cv2.Rodrigues(dR)[0]))), 4),
        "rms_px": round(cal.rms, 4),
        "views_used": len(cal.used),
    }
    for method in ("fusiello", "opencv"):
        rect = rectify_stereo(cal.rig, method=method, alpha=0.0, compute_maps=False)
        err = np.abs(rect.row_error(held.true_left, held.true_right))
        out[f"{method}_med_px"] = round(float(np.median(err)), 4)
        out[f"{method}_max_px"] = round(float(err.max()), 4)
    return out


def _speed(res: SuiteResult, ctx: BenchContext) -> None:
    import cv2

    from stereoslam.camera.projection import project_points, undistort_points
    from stereoslam.camera.rectify import rectify_stereo, undistort_rectify_map
    from stereoslam.sim.chessboard import synthetic_rig

    rig = synthetic_rig((640, 480))
    R, T = rig.T_right_left[:3, :3], rig.T_right_left[:3, 3].reshape(3, 1)
    rep = ctx.n_repeat
    pairs = []
    ours = time_call(lambda: rectify_stereo(rig, "fusiello", 0.0, compute_maps=False), repeat=rep)
    peer = time_call(lambda: cv2.stereoRectify(rig.left.K, rig.left.dist, rig.right.K, rig.right.dist, rig.size,
                                               R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0.0), repeat=rep)
    pairs.append(("rectify transforms alpha 0", ours, peer, "cv2.stereoRectify"))
    ours = time_call(lambda: rectify_stereo(rig, "fusiello", None, compute_maps=False), repeat=rep)
    peer = time_call(lambda: cv2.stereoRectify(rig.left.K, rig.left.dist, rig.right.K, rig.right.dist, rig.size,
                                               R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=-1), repeat=rep)
    pairs.append(("rectify transforms paper intrinsics", ours, peer, "cv2.stereoRectify alpha -1"))
    rect = rectify_stereo(rig, "fusiello", 0.0, compute_maps=False)
    ours = time_call(lambda: undistort_rectify_map(rig.left, rect.R1, rect.P1), repeat=rep)
    peer = time_call(lambda: cv2.initUndistortRectifyMap(rig.left.K, rig.left.dist, rect.R1, rect.P1, rig.size,
                                                         cv2.CV_32FC1), repeat=rep)
    pairs.append(("undistort+rectify map 640x480", ours, peer, "cv2.initUndistortRectifyMap"))
    rng = np.random.default_rng(0)
    n = 100_000
    X = np.column_stack([rng.uniform(-0.6, 0.6, n), rng.uniform(-0.45, 0.45, n), np.ones(n)])
    X *= rng.uniform(1, 5, (n, 1))
    cam = rig.left
    ours = time_call(lambda: project_points(cam, X), repeat=rep)
    peer = time_call(lambda: cv2.projectPoints(X, np.zeros(3), np.zeros(3), cam.K, cam.dist), repeat=rep)
    pairs.append(("project 100k points", ours, peer, "cv2.projectPoints"))
    uv = project_points(cam, X).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    ours = time_call(lambda: undistort_points(cam, uv.reshape(-1, 2)), repeat=rep)
    peer = time_call(lambda: cv2.undistortPoints(uv, cam.K, cam.dist, criteria=crit), repeat=rep)
    pairs.append(("undistort 100k points (converged)", ours, peer, "cv2.undistortPoints(EPS 1e-12)"))
    for name, o, p, peer_name in pairs:
        res.add(f"speed: {name}", ours_ms=round(o.median_ms, 3), peer_ms=round(p.median_ms, 3),
                ratio=round(o.median_ms / p.median_ms, 2), peer=peer_name, jit_s=round(o.jit_s, 2))
        res.ratios[f"{name} (ours/peer time)"] = round(o.median_ms / p.median_ms, 2)


def _rectified_geometry(res: SuiteResult) -> None:
    """f, principal point and valid area of both methods at alpha 0 and 1 on one rig."""
    from stereoslam.camera.rectify import rectify_stereo
    from stereoslam.sim.chessboard import synthetic_rig

    rig = synthetic_rig((640, 480), seed=0)
    for alpha in (0.0, 1.0):
        for method in ("fusiello", "opencv"):
            r = rectify_stereo(rig, method=method, alpha=alpha)
            res.add(f"rectified {method} alpha {alpha:g}", f_px=round(r.rig.f, 2), cx=round(r.rig.cx, 2),
                    cy=round(r.rig.cy, 2), valid_left_pct=round(100 * float(r.valid_mask("left").mean()), 2),
                    valid_right_pct=round(100 * float(r.valid_mask("right").mean()), 2))


def _meets(m: dict) -> bool:
    return all(m[k] <= v for k, v in TARGETS.items())


def run(ctx: BenchContext) -> SuiteResult:
    res = SuiteResult("calibration")
    n_listed, n_wide = (2, 2) if ctx.quick else (10, 30)
    rows = []
    for seed in range(n_wide):
        m = accuracy_case(seed)
        rows.append(m)
        if seed < n_listed:
            res.add(f"accuracy seed {seed}", **m, meets_targets=_meets(m))
    listed = rows[:n_listed]
    worst = {k: max(r[k] for r in listed) for k in listed[0]}
    med = {k: round(float(np.median([r[k] for r in listed])), 4) for k in listed[0]}
    res.add("accuracy median", **med)
    res.add("accuracy worst", **worst)
    res.ratios["sets meeting every target"] = f"{sum(map(_meets, listed))}/{len(listed)}"
    if n_wide > n_listed:
        for name, fn in (("median", np.median), ("p90", lambda v: np.percentile(v, 90)), ("worst", np.max)):
            res.add(f"accuracy seeds 0-{n_wide - 1} {name}",
                    **{k: round(float(fn([r[k] for r in rows])), 4) for k in rows[0]})
        res.ratios[f"sets meeting every target (seeds 0-{n_wide - 1})"] = f"{sum(map(_meets, rows))}/{len(rows)}"
        for k in TARGETS:
            n_miss = sum(r[k] > TARGETS[k] for r in rows)
            if n_miss:
                res.notes.append(f"seeds 0-{n_wide - 1}: {k} above its target {TARGETS[k]} on {n_miss} set(s): "
                                 + ", ".join(f"seed {i} ({r[k]})" for i, r in enumerate(rows) if r[k] > TARGETS[k]))
    if not ctx.quick:
        for seed in range(2):
            m = accuracy_case(seed, rendered=True)
            res.add(f"rendered+detected seed {seed}", **m,
                    meets_targets=_meets(m))
    for k in ("fusiello_med_px", "opencv_med_px", "fusiello_max_px", "opencv_max_px"):
        res.ratios[f"worst {k}"] = worst[k]
    _rectified_geometry(res)
    _speed(res, ctx)
    res.notes.append(
        "targets: f/c within 0.3 %, |dk1| <= 0.01, baseline within 0.3 %, rotation within 0.1 deg, "
        "held-out epipolar error median <= 0.1 px and max <= 0.5 px (exact corners of 10 held-out views). "
        "Rig: 640x480, f ~ 525 px, k1 ~ -0.26, 12 cm baseline, ~1.4 deg relative rotation; "
        "20 views of a 13x9 board (2 cm squares), 0.2 px noise per axis; views by ViewsConfig's default "
        "capture plan: board 16-30 cm away, tilts 25-50 deg about stratified axes, roll up to 90 deg, placed "
        "anywhere it fits in both images. Per-seed rows: seeds 0-9; distribution rows: seeds 0-29."
    )
    return res
