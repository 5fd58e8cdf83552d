"""Benchmark suite ``vo``: semi-dense direct stereo VO / SLAM against an OpenCV feature baseline.

Sequences: the simulated room (2 rounds of a circle) at 320x240 and 640x480, the 320x240
sequence exported in KITTI format and read back through the dataset reader, and the real KITTI
odometry sequence 01 slice beside the project (``../shared/data/real/kitti_odometry``, 51
frames at 1241x376, about 1 m per frame; skipped with a note where that folder is absent). Reported per run:
ATE RMSE (cm and % of path length, Umeyama-aligned, no scale), RPE per frame and the per-stage
milliseconds per frame (Boikos and Bouganis, Tables II/III). The peer, run on the same frames: a
frame-to-frame OpenCV pipeline - ORB features, stereo points from row-constrained matching
left<->right, ``solvePnPRansac`` against the next left image (1000 features on the room, 2000
on KITTI). On KITTI both are also given a Sim(3)-aligned ATE (scale corrected) beside the
SE(3) one: with the slice's calibration the disparities are about 1 px short, which lengthens
the path of a metric stereo method (the direct VO self-calibrates that offset, see
:mod:`stereoslam.slam.direct.disparity_offset`). Also run on KITTI (not in quick mode): parts of
the slice renumbered from frame 0 (:data:`SUBSLICES`: starting at speed later in the drive,
shorter, every 2nd frame, backwards), direct VO beside the peer.
"""

from __future__ import annotations

import time

import numpy as np

from stereoslam.bench._vo_mono import add_mono_cases, kitti_slice_dir
from stereoslam.bench.harness import BenchContext, SuiteResult

SIM = "sim:room?frames={n}&size={w}x{h}&path=circle&rounds=2&rate=10"

#: The real KITTI odometry 01 slice beside the project: ``<repo>/../shared/data/real/kitti_odometry``.
KITTI_01 = kitti_slice_dir() / "sequences" / "01"


def orb_stereo_vo(pairs, n_features: int = 1000):
    """Frame-to-frame ORB + stereo + ``solvePnPRansac`` visual odometry (the peer).

    Returns ``(T_world_cam (N, 4, 4) with NaN where it failed, ms per frame (N,))``.
    """
    import cv2

    orb = cv2.ORB_create(nfeatures=n_features)
    bf = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    rig = pairs[0].rig
    f, cx, cy = rig.f, rig.cx, rig.cy
    Kmat = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
    T = np.eye(4)
    out = np.full((len(pairs), 4, 4), np.nan)
    ms = np.zeros(len(pairs))
    prev = None
    for i, p in enumerate(pairs):
        t0 = time.perf_counter()
        kl, dl = orb.detectAndCompute(p.left, None)
        kr, dr = orb.detectAndCompute(p.right, None)
        pts3, des3 = np.zeros((0, 3)), None
        if dl is not None and dr is not None:
            m = bf.match(dl, dr)
            keep = []
            for mm in m:
                ul, vl = kl[mm.queryIdx].pt
                ur, vr = kr[mm.trainIdx].pt
                d = ul - ur
                if abs(vl - vr) <= 1.0 and d > 0.5:
                    keep.append((mm.queryIdx, ul, vl, d))
            if keep:
                idx = np.array([k[0] for k in keep])
                uvd = np.array([k[1:] for k in keep])
                z = rig.depth_from_disparity(uvd[:, 2])
                pts3 = np.stack([(uvd[:, 0] - cx) / f * z, (uvd[:, 1] - cy) / f * z, z], 1)
                des3 = dl[idx]
        if prev is None:
            out[i] = T
        elif dl is not None and prev[1] is not None and len(prev[0]) >= 6:
            m = bf.match(prev[1], dl)
            if len(m) >= 6:
                obj = np.array([prev[0][mm.queryIdx] for mm in m], np.float64)
                img = np.array([kl[mm.trainIdx].pt for mm in m], np.float64)
                ok, rvec, tvec, inl = cv2.solvePnPRansac(obj, img, Kmat, None, reprojectionError=2.0,
                                                         iterationsCount=200, flags=cv2.SOLVEPNP_ITERATIVE)
                if ok and inl is not None and len(inl) >= 6:
                    Tc = np.eye(4)
                    Tc[:3, :3] = cv2.Rodrigues(rvec)[0]
                    Tc[:3, 3] = tvec.ravel()
                    T = T @ np.linalg.inv(Tc)  # Tc = T_cur_prev
                    out[i] = T
        prev = (pts3, des3)
        ms[i] = (time.perf_counter() - t0) * 1e3
    return out, ms


def _case(result: SuiteResult, name: str, T_est, gt, timing=None, extra=None):
    from stereoslam.geometry.trajectory import trajectory_error

    ok = np.isfinite(T_est).all(axis=(1, 2))
    metrics = {"tracked_percent": round(100.0 * ok.mean(), 1)}
    if ok.sum() >= 3:
        metrics.update(trajectory_error(T_est, gt).as_dict())
    if timing is not None:
        metrics.update(timing)
    if extra:
        metrics.update(extra)
    result.add(name, **metrics)
    return metrics


def _sim3_ate(T_est, gt) -> tuple[float, float]:
    """``(ATE RMSE m, scale)`` after a Umeyama Sim(3) alignment of the positions (frames valid in both)."""
    ok = np.isfinite(T_est).all(axis=(1, 2)) & np.isfinite(gt).all(axis=(1, 2))
    x, y = T_est[ok, :3, 3], gt[ok, :3, 3]
    mx, my = x.mean(0), y.mean(0)
    xc, yc = x - mx, y - my
    U, D, Vt = np.linalg.svd(yc.T @ xc / len(x))
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    s = float(np.trace(np.diag(D) @ S) / (xc**2).sum(1).mean())
    e = yc - s * xc @ R.T
    return float(np.sqrt((e**2).sum(1).mean())), s


def _path_m(T) -> float:
    ok = np.isfinite(T).all(axis=(1, 2))
    return float(np.linalg.norm(np.diff(T[ok, :3, 3], axis=0), axis=1).sum())


def _kitti_case(result: SuiteResult, run_vo, rounds: int = 3):
    """Direct VO and the ORB + PnP peer on the real KITTI 01 slice, in the same run.

    Both run ``rounds`` times, alternately (VO, peer, VO, peer, ...), and each reports its round
    of median time: the trajectories are the same every round (both are deterministic), the
    times are not on a shared machine, and one round each left their ratio to one moment's load.

    Returns ``(pairs, gt, vo_result)``, for the monocular cases to compare against; None when the
    slice is absent."""
    import warnings

    from stereoslam.io.sources import open_source

    if not KITTI_01.is_dir():
        result.notes.append(f"KITTI odometry 01 slice skipped: {KITTI_01} is absent.")
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # no times.txt: frames 0.1 s apart (KITTI's 10 Hz)
        pairs = list(open_source(str(KITTI_01)))
    gt = np.array([p.gt.T_world_cam for p in pairs])
    tag = f"KITTI 01 {pairs[0].left.shape[1]}x{pairs[0].left.shape[0]} {len(pairs)}f"
    run_vo(pairs[:3])  # warm-up (numba compilation at this size)
    vos, orbs = [], []
    for _ in range(rounds):
        vos.append(run_vo(pairs))
        orbs.append(orb_stereo_vo(pairs, n_features=2000))
    vo = _median_run(vos, lambda r: r.timing_table()["total"]["mean_ms"])
    T_orb, ms_orb = _median_run(orbs, lambda r: float(np.mean(r[1])))
    sim_vo = _sim3_ate(vo.T_world_cam, gt)
    tab = vo.timing_table()
    m_vo = _case(result, f"{tag} direct VO", vo.T_world_cam, gt,
                 {**_stage_ms(vo), "total_ms": round(tab["total"]["mean_ms"], 2)},
                 {"keyframes": vo.n_keyframes, "disparity_offset_px": round(vo.disparity_offset, 3),
                  "sim3_ate_cm": round(100 * sim_vo[0], 2),
                  "sim3_scale": round(sim_vo[1], 4), "est_path_m": round(_path_m(vo.T_world_cam), 2)})
    sim_orb = _sim3_ate(T_orb, gt)
    m_orb = _case(result, f"{tag} OpenCV ORB+PnP (peer)", T_orb, gt,
                  {"total_ms": round(float(np.mean(ms_orb)), 2)},
                  {"sim3_ate_cm": round(100 * sim_orb[0], 2), "sim3_scale": round(sim_orb[1], 4),
                   "est_path_m": round(_path_m(T_orb), 2)})
    if "ate_percent" in m_orb and "ate_percent" in m_vo:
        result.ratios["KITTI 01 ATE ORB/VO"] = round(m_orb["ate_percent"] / max(m_vo["ate_percent"], 1e-9), 2)
        result.ratios["KITTI 01 Sim(3) ATE ORB/VO"] = round(sim_orb[0] / max(sim_vo[0], 1e-9), 2)
    result.ratios["KITTI 01 ms/frame VO/ORB"] = round(m_vo["total_ms"] / max(m_orb["total_ms"], 1e-9), 2)
    result.notes.append(
        f"KITTI 01 slice: times are the median-time round of {rounds} alternated rounds of the VO and "
        f"the peer. Ground-truth path {_path_m(gt):.1f} m; the direct VO measures "
        f"{_path_m(vo.T_world_cam):.1f} m and the ORB+PnP peer {_path_m(T_orb):.1f} m (Sim(3) scales "
        f"{sim_vo[1]:.3f} / {sim_orb[1]:.3f}). With the slice's calibration the stereo disparities are "
        "about 1 px short of what the ground-truth motion implies (a disparity offset, as Kreso and "
        "Segvic's correction of KITTI's calibration finds), which lengthens the path of any metric "
        "stereo method; the direct VO self-calibrates it from consecutive keyframes without ground "
        f"truth ({vo.disparity_offset:.2f} px at the end), the peer uses the calibration as given.")
    return pairs, gt, vo


#: the sub-slices of the KITTI 01 slice that :func:`_kitti_subslice_cases` runs: (name, start,
#: stop, step); a negative step runs the frames backwards
SUBSLICES = (("frames 10-50", 10, None, 1), ("frames 20-50", 20, None, 1), ("frames 30-50", 30, None, 1),
             ("frames 0-25", 0, 26, 1), ("every 2nd frame (2 m apart)", 0, None, 2),
             ("backwards", None, None, -1), ("backwards, every 2nd frame", None, None, -2))


def _kitti_subslice_cases(result: SuiteResult, run_vo, pairs, gt) -> None:
    """Direct VO and the ORB + PnP peer on parts of the KITTI 01 slice (:data:`SUBSLICES`),
    renumbered from 0 at 10 Hz: runs that start at speed somewhere in the drive, shorter runs
    (the disparity offset is known later in them), 2 m between frames, driving backwards.

    They are parts of the one real slice this project has, not the unseen slices the targets
    ask for: a check that the figures do not hang on where the slice starts and ends. One
    round each (their times are not the comparison)."""
    from dataclasses import replace

    worst, wins = 0.0, 0
    for name, start, stop, step in SUBSLICES:
        idx = list(range(len(pairs)))[start:stop:step]
        sub = [replace(pairs[i], index=k, timestamp=0.1 * k) for k, i in enumerate(idx)]
        g = gt[idx]
        tag = f"KITTI 01 {name} ({len(sub)}f)"
        vo = run_vo(sub)
        m_vo = _case(result, f"{tag} direct VO", vo.T_world_cam, g,
                     {"total_ms": round(vo.timing_table()["total"]["mean_ms"], 2)},
                     {"keyframes": vo.n_keyframes, "disparity_offset_px": round(vo.disparity_offset, 3)})
        T_orb, ms_orb = orb_stereo_vo(sub, n_features=2000)
        m_orb = _case(result, f"{tag} OpenCV ORB+PnP (peer)", T_orb, g, {"total_ms": round(float(np.mean(ms_orb)), 2)})
        if "ate_percent" in m_vo and "ate_percent" in m_orb:
            worst = max(worst, m_vo["ate_percent"] if m_vo["tracked_percent"] == 100 else np.inf)
            wins += m_vo["ate_percent"] < m_orb["ate_percent"]
    result.ratios["KITTI 01 sub-slices: worst direct VO ATE % (all frames tracked)"] = round(worst, 3)
    result.ratios[f"KITTI 01 sub-slices: direct VO ATE below the peer's (of {len(SUBSLICES)})"] = wins
    result.notes.append(
        "KITTI 01 sub-slices: parts of the same real slice renumbered from frame 0 (starting at speed, "
        "shorter, 2 m between frames, backwards), one round each: not unseen data, a check that the "
        "figures do not depend on where the slice starts.")


def _median_run(runs: list, ms):
    """The run of median time ``ms(run)`` (the lower middle one of an even count)."""
    return sorted(runs, key=ms)[(len(runs) - 1) // 2]


def _stage_ms(res) -> dict:
    """Mean ms per frame of every stage, plus the medians of tracking and depth update (robust
    to the spikes of a shared machine)."""
    tab = res.timing_table()
    out = {f"{s}_ms": round(v["mean_ms"], 2) for s, v in tab.items()}
    out["track_plus_depth_ms"] = round(tab["tracking"]["mean_ms"] + tab["depth_update"]["mean_ms"], 2)
    out["tracking_median_ms"] = round(tab["tracking"]["median_ms"], 2)
    out["depth_update_median_ms"] = round(tab["depth_update"]["median_ms"], 2)
    return out


def run(ctx: BenchContext) -> SuiteResult:
    import os
    from dataclasses import replace

    from stereoslam.io.sources import open_source
    from stereoslam.slam.direct.config import VOConfig
    from stereoslam.slam.direct.system import run_vo

    result = SuiteResult("vo")
    load0 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    n = 60 if ctx.quick else 300
    sizes = [(320, 240)] if ctx.quick else [(320, 240), (640, 480)]
    base = {}
    for w, h in sizes:
        spec = SIM.format(n=n, w=w, h=h)
        pairs = list(open_source(spec))
        gt = np.array([p.gt.T_world_cam for p in pairs])
        tag = f"room {w}x{h} {n}f"
        run_vo(pairs[:3])  # warm-up: numba compilation is not part of the timings
        vo = run_vo(pairs)
        m_vo = _case(result, f"{tag} direct VO", vo.T_world_cam, gt, _stage_ms(vo),
                     {"keyframes": vo.n_keyframes})
        T_orb, ms_orb = orb_stereo_vo(pairs)
        m_orb = _case(result, f"{tag} OpenCV ORB+PnP (peer)", T_orb, gt,
                      {"total_ms": round(float(np.mean(ms_orb)), 2)})
        if "ate_percent" in m_orb and "ate_percent" in m_vo:
            result.ratios[f"{w}x{h} ATE ORB/VO"] = round(m_orb["ate_percent"] / max(m_vo["ate_percent"], 1e-9), 2)
        if (w, h) == (320, 240):
            base = {"pairs": pairs, "gt": gt, "vo": m_vo}
            sl = run_vo(pairs, replace(VOConfig(), slam=True))
            m_sl = _case(result, f"{tag} direct SLAM", sl.T_world_cam, gt, _stage_ms(sl),
                         {"keyframes": sl.n_keyframes, "loop_closures": sl.n_loop_closures})
            if "ate_percent" in m_orb and "ate_percent" in m_sl:
                result.ratios["320x240 ATE ORB/SLAM"] = round(m_orb["ate_percent"] / max(m_sl["ate_percent"], 1e-9), 2)
            fpga_ms = 218.0
            result.ratios["320x240 fps vs Zynq FPGA SoC (218 ms/frame)"] = round(
                fpga_ms / max(m_vo["track_plus_depth_ms"], 1e-9), 2)
            result.notes.append(
                "Boikos & Bouganis: desktop tracking 12 ms, mapping 13 ms, graph 20 ms; "
                "ARM A9 440/576/128 ms; Zynq with accelerators 218 ms per frame at 320x240."
            )
    if base and not ctx.quick:
        import tempfile
        from pathlib import Path

        from stereoslam.sim.export import export_kitti
        from stereoslam.sim.source import open_sim

        with tempfile.TemporaryDirectory() as tmp:
            export_kitti(open_sim(SIM.format(n=n, w=320, h=240)), Path(tmp), "00", overwrite=True)
            kitti = list(open_source(str(Path(tmp) / "sequences" / "00")))
            gt_k = np.array([p.gt.T_world_cam if p.gt is not None else np.full((4, 4), np.nan) for p in kitti])
            vk = run_vo(kitti)
            _case(result, "room 320x240 KITTI export direct VO", vk.T_world_cam, gt_k, _stage_ms(vk))
    kitti = _kitti_case(result, run_vo, rounds=1 if ctx.quick else 5)
    if kitti is not None and not ctx.quick:
        _kitti_subslice_cases(result, run_vo, kitti[0], kitti[1])
    add_mono_cases(result, ctx, kitti)  # LSD-SLAM's monocular mode: Sim(3)-aligned, beside the stereo figures
    result.notes.append("ATE: Umeyama-aligned, no scale (stereo is metric) unless named Sim(3); RPE over 1 frame.")
    load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    result.notes.append(f"1-min load average {load0:.1f} at start, {load1:.1f} at end (2 cores): "
                        "per-frame times scale with it.")
    return result
