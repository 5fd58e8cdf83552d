"""Benchmark ``landmarks``: self-similar landmark detection and localisation (Scharstein and
Briggs, as used by "Real-Time 3D Environment Perception: An Application for Small Humanoid
Robots").

Cases on seeded synthetic room-wall views (:mod:`stereoslam.sim.landmark_scene`):

* detection rate, wrong IDs, centre and range errors over random views at 1-4 m, 0-30 degrees
  off-axis and 0.5x-2x brightness (targets: >= 95 %, IDs always right);
* false detections per 100 landmark-free textured frames (target <= 1);
* localisation error with two landmarks at 2 m (targets 5 cm, 2 degrees) and the stereo check
  of the stripe-length range (the paper compares it with the disparity depth);
* time per 640x480 frame, with the peers: the same scanline test written in plain numpy
  (vectorised over the image) and the paper's whole-pipeline figure (~500 ms at 640x480 on a
  2.13 GHz Core 2).
"""

from __future__ import annotations

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, time_call
from stereoslam.bench.peers import numpy_scan


def run(ctx: BenchContext) -> SuiteResult:
    from stereoslam.landmarks.detect import detect_landmarks, scan_candidates
    from stereoslam.landmarks.localise import localise, stereo_range_check
    from stereoslam.sim.landmark_scene import detection_scene, localisation_scene, textured_scene

    res = SuiteResult("landmarks")
    n_det = 20 if ctx.quick else 100
    n_fp = 20 if ctx.quick else 100
    n_loc = 4 if ctx.quick else 20
    rng = np.random.default_rng(2001)
    bins = {"1-2 m": [], "2-3 m": [], "3-4 m": []}
    wrong, c_err, z_err = 0, [], []
    for i in range(n_det):
        d = float(rng.uniform(1.0, 4.0))
        a = float(rng.uniform(0.0, 30.0))
        b = float(np.exp(rng.uniform(np.log(0.5), np.log(2.0))))
        lid = int(rng.integers(0, 64))
        sc = detection_scene(d, a, b, landmark_id=lid, seed=20000 + i)
        dets = detect_landmarks(sc.image, focal_px=sc.camera.focal_px)
        hit = [x for x in dets if x.landmark_id == lid]
        wrong += sum(1 for x in dets if x.landmark_id != lid)
        key = "1-2 m" if d < 2 else ("2-3 m" if d < 3 else "3-4 m")
        bins[key].append(bool(hit))
        if hit:
            t = sc.visible[lid]
            c_err.append(float(np.hypot(*(hit[0].centre_uv - t["centre_uv"]))))
            z_err.append(float(100 * abs(hit[0].depth_m / t["centre_cam"][2] - 1)))
    allhits = [h for v in bins.values() for h in v]
    rate = 100.0 * np.mean(allhits)
    res.add(f"detection, {n_det} views 1-4 m, 0-30 deg, 0.5-2x", detection_pct=round(rate, 2), wrong_ids=wrong,
            centre_err_px=round(float(np.median(c_err)), 3), max_err=round(float(np.max(z_err)), 3),
            mean_err=round(float(np.mean(z_err)), 3), unit="% range")
    for key, v in bins.items():
        if v:
            res.add(f"detection {key} ({len(v)} views)", detection_pct=round(100.0 * np.mean(v), 2))
    fp = 0
    for i in range(n_fp):
        b = float(np.exp(rng.uniform(np.log(0.5), np.log(2.0))))
        fp += len(detect_landmarks(textured_scene(30000 + i, brightness=b).image))
    res.add(f"false detections, {n_fp} textured landmark-free frames", false_per_100=round(100.0 * fp / n_fp, 2))
    pos, ang, st = [], [], []
    for i in range(n_loc):
        sc, lmap = localisation_scene(40000 + i, distance=2.0, stereo=True)
        f = sc.camera.focal_px
        dl = detect_landmarks(sc.image, focal_px=f)
        try:
            p = localise(dl, lmap)
        except Exception:  # noqa: BLE001 - a failed localisation counts as a miss below
            pos.append(np.inf)
            ang.append(np.inf)
            continue
        pos.append(100 * float(np.hypot(p.x - sc.pose[0], p.y - sc.pose[1])))
        ang.append(abs(float(np.degrees(np.angle(np.exp(1j * (p.theta - sc.pose[2])))))))
        chk = stereo_range_check(dl, detect_landmarks(sc.right, focal_px=f), f, sc.camera.baseline)
        st += [100 * abs(c["rel_diff"]) for c in chk if np.isfinite(c["rel_diff"])]
    res.add(f"localisation, 2 landmarks at 2 m ({n_loc} poses), position", max_err=round(max(pos), 3),
            mean_err=round(float(np.mean(pos)), 3), unit="cm")
    res.add(f"localisation, 2 landmarks at 2 m ({n_loc} poses), heading", max_err=round(max(ang), 3),
            mean_err=round(float(np.mean(ang)), 3), unit="deg")
    if st:
        res.add("stripe-length range vs stereo depth", max_err=round(max(st), 3), mean_err=round(float(np.median(st)),
                                                                                                3), unit="% (median)")
    # timing
    sc = detection_scene(2.0, 15.0, 1.0, landmark_id=5, seed=1)
    img = sc.image
    detect_landmarks(img)
    rep = ctx.n_repeat
    t_det = time_call(lambda: detect_landmarks(img, focal_px=525.0), repeat=rep)
    t_scan = time_call(lambda: scan_candidates(img), repeat=rep)
    t_np = time_call(lambda: numpy_scan(img), repeat=max(2, rep // 2))
    res.add("640x480 detect (scan + grouping + decode)", median_ms=round(t_det.median_ms, 2),
            iqr_ms=round(t_det.spread_ms, 2))
    res.add("640x480 scanline test only (numba)", median_ms=round(t_scan.median_ms, 2),
            iqr_ms=round(t_scan.spread_ms, 2))
    res.add("peer: scanline test in plain numpy", median_ms=round(t_np.median_ms, 2), iqr_ms=round(t_np.spread_ms, 2))
    res.add("peer: Small Humanoid Robots whole pipeline at 640x480 (paper figure)", median_ms=500.0)
    res.ratios["scanline test numba / numpy"] = round(t_scan.median_ms / t_np.median_ms, 3)
    res.ratios["detect / Small Humanoid Robots pipeline 500 ms"] = round(t_det.median_ms / 500.0, 3)
    res.ratios["detection % / 95 % target"] = round(rate / 95.0, 3)
    res.ratios["max localisation error / 5 cm"] = round(max(pos) / 5.0, 3)
    res.ratios["max heading error / 2 deg"] = round(max(ang) / 2.0, 3)
    res.notes.append("Scharstein & Briggs 2001 is not available: pattern, test and bar code follow the definitions "
                     "in stereoslam.landmarks.pattern / .detect (w = 64, k = 1: 62 tests per candidate)")
    return res
