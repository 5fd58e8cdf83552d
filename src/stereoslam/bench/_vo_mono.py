"""Monocular cases of the ``vo`` benchmark suite (LSD-SLAM's monocular mode).

:func:`add_mono_cases` adds to a :class:`~stereoslam.bench.harness.SuiteResult`:

* the simulated room, two rounds of the circle at 320x240, monocular VO and monocular SLAM
  (Sim(3) pose graph with loop closure): ATE after a Sim(3) alignment (evo's ``-as``) in cm and
  % of the path, and the **scale error of the last keyframe** (metres per map unit at that
  keyframe, from its depth against the rendered depth, over the same at the first keyframe,
  minus 1) without the graph (VO) and with it (SLAM), the same against the keyframe one round
  earlier (the drift over the last round, which the loop closure removes), and the loop-closing
  keyframe's error just before and after the graph optimisation of the first loop across rounds
  and of the last loop;
* the real KITTI odometry 01 slice (``../shared/data/real/kitti_odometry``), monocular VO beside
  the stereo VO of the same run, both Sim(3)-aligned (and the stereo one also rigidly aligned);
  skipped with a note when the folder is absent.

Targets (issue "Direct VO/SLAM that holds up on real driving data"): room, 2 rounds, SLAM:
Sim(3) ATE <= 1 % of the path, and the loop closure reduces the last keyframe's scale error.
KITTI: no target.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

__all__ = ["ROOM_MONO", "add_mono_cases", "kitti_slice_dir"]

ROOM_MONO = "sim:room?size={w}x{h}&path=circle&rounds=2&rate=10"
QUICK_FRAMES = 120
LOOP_GAP = 20  # keyframes between the two ends of a loop across rounds


def kitti_slice_dir() -> Path:
    """``../shared/data/real/kitti_odometry`` beside the project (may not exist)."""
    from stereoslam.bench.stereo import REAL_DATA

    return REAL_DATA / "kitti_odometry"


def _r(x, nd=3):
    return None if x is None or not np.isfinite(x) else round(float(x), nd)


def _mono_case(result, name, res, gt, system, ms, extra=None, n_rounds=0):
    from stereoslam.slam.direct.mono import sim3_ate

    ok = res.tracked
    m = {"tracked_percent": round(100.0 * ok.mean(), 1), "keyframes": res.n_keyframes,
         "loop_closures": res.n_loop_closures, "total_ms": round(ms, 1)}
    if ok.sum() >= 3:
        e = sim3_ate(res.T_world_cam, gt)
        m.update({"ate_sim3_cm": round(100 * e["ate_rmse_m"], 2), "ate_sim3_percent": round(e["ate_percent"], 3),
                  "path_m": round(e["path_m"], 2), "sim3_scale": round(e["scale"], 4)})
    if system is not None:
        m["last_kf_scale_error"] = _r(system.last_scale_error(), 4)
        ids = sorted(system.kf_metric)
        if len(ids) >= 2 and n_rounds >= 2:
            # drift over the last round: against the keyframe nearest to one round earlier
            last = ids[-1]
            back = system.kf_frame[last] - len(res.t) / n_rounds
            ref = min(ids, key=lambda i: abs(system.kf_frame[i] - back))
            m["last_kf_scale_drift_over_round"] = _r(system.scale_error(last, ref), 4)
    if extra:
        m.update(extra)
    result.add(name, **m)
    return m


def _run_mono(pairs, slam: bool):
    from stereoslam.slam.direct.config import VOConfig
    from stereoslam.slam.direct.mono import MonoConfig, run_mono_vo

    cfg = MonoConfig(base=replace(VOConfig(), slam=slam))
    holder: list = []
    t0 = time.perf_counter()
    res = run_mono_vo(pairs, cfg, T_world_cam0=pairs[0].gt.T_world_cam if pairs[0].gt is not None else None,
                      system_out=holder)
    ms = 1e3 * (time.perf_counter() - t0) / len(pairs)
    return res, holder[0], ms


def add_mono_cases(result, ctx, kitti=None) -> None:
    """Add the monocular cases (see the module docstring) to ``result``.

    Parameters
    ----------
    result : SuiteResult
        The ``vo`` suite's result; cases, ratios and notes are appended.
    ctx : BenchContext
        ``ctx.quick``: the first 120 frames of the room only (no loop), no KITTI.
    kitti : tuple, optional
        ``(pairs, gt (N, 4, 4), stereo VOResult)`` of the KITTI slice, as the suite's stereo case
        loaded and ran it; by default loaded and run here.
    """
    from stereoslam.io.sources import open_source
    from stereoslam.slam.direct.mono import run_mono_vo

    spec = ROOM_MONO.format(w=320, h=240)
    if ctx.quick:
        spec += f"&frames={QUICK_FRAMES}"
    pairs = list(open_source(spec))
    gt = np.array([p.gt.T_world_cam for p in pairs])
    run_mono_vo(pairs[:8])  # warm-up: numba compilation is not part of the timings
    tag = f"room 320x240 {len(pairs)}f mono"
    vo, s_vo, ms_vo = _run_mono(pairs, slam=False)
    rounds = 0 if ctx.quick else 2
    m_vo = _mono_case(result, f"{tag} VO (Sim(3)-aligned)", vo, gt, s_vo, ms_vo, n_rounds=rounds)
    sl, s_sl, ms_sl = _run_mono(pairs, slam=True)
    extra = {}
    # the first loop closure onto a keyframe at least LOOP_GAP keyframes older (round 2 meeting
    # round 1), and the last one
    far = [e for e in s_sl.loop_log if e["matched"] and e["kf"] - min(e["matched"]) >= LOOP_GAP]
    if far:
        extra.update({"first_loop_kf": far[0]["kf"],
                      "scale_error_before_first_loop": _r(far[0]["scale_error_before"], 4),
                      "scale_error_after_first_loop": _r(far[0]["scale_error_after"], 4)})
    if s_sl.loop_log:
        last = s_sl.loop_log[-1]
        extra.update({"last_loop_kf": last["kf"], "scale_error_before_last_loop": _r(last["scale_error_before"], 4),
                      "scale_error_after_last_loop": _r(last["scale_error_after"], 4)})
    m_sl = _mono_case(result, f"{tag} SLAM (Sim(3) graph, Sim(3)-aligned)", sl, gt, s_sl, ms_sl, extra,
                      n_rounds=rounds)
    for key, label in (("last_kf_scale_error", "scale error"),
                       ("last_kf_scale_drift_over_round", "drift over a round")):
        if m_vo.get(key) is not None and m_sl.get(key) is not None:
            result.ratios[f"mono last-keyframe |{label}| VO / SLAM"] = round(
                abs(m_vo[key]) / max(abs(m_sl[key]), 1e-9), 2)
    result.notes.append(
        "Monocular (LSD-SLAM, Engel, Schoeps and Cremers, ECCV 2014): left images only, random initial inverse "
        "depth; ATE after a Sim(3) alignment (evo -as). Scale error of a keyframe = (metres per map unit at it, "
        "from its depth against the rendered depth) / (the same at the first keyframe) - 1 (it includes the "
        "random initialisation's transient); 'drift over round' takes the keyframe one round earlier (the "
        "same place) instead; 'before/after loop' are the loop-closing keyframe's values around the graph "
        "optimisation that the first loop across rounds (and the last loop) triggered. "
        "Targets (2 rounds): SLAM ATE <= 1 % of the path; the loop closure reduces the scale error.")
    if not ctx.quick:
        _kitti_cases(result, kitti)


def _kitti_cases(result, kitti=None) -> None:
    from stereoslam.geometry.trajectory import trajectory_error
    from stereoslam.slam.direct.mono import run_mono_vo, sim3_ate
    from stereoslam.slam.direct.system import run_vo

    if kitti is None:
        root = kitti_slice_dir()
        if not root.is_dir():
            result.notes.append(f"KITTI 01 slice: skipped, {root} not found (only in the project's shared folder).")
            return
        import warnings

        from stereoslam.io.sources import open_source

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the slice has no times.txt: KITTI's 10 Hz is assumed
            pairs = list(open_source(str(root)))
        gt = np.array([p.gt.T_world_cam for p in pairs])
        run_vo(pairs[:3])  # warm-up: numba compilation at this size
        kitti = (pairs, gt, run_vo(pairs))
    pairs, gt, st = kitti
    tag = f"KITTI 01 slice {len(pairs)}f {pairs[0].left.shape[1]}x{pairs[0].left.shape[0]}"
    run_mono_vo(pairs[:3])
    ms_st = st.timing_table()["total"]["mean_ms"]
    m_st = {"tracked_percent": round(100.0 * st.tracked.mean(), 1), "keyframes": st.n_keyframes,
            "total_ms": round(ms_st, 1)}
    if st.tracked.sum() >= 3:
        e = sim3_ate(st.T_world_cam, gt)
        m_st.update({"ate_sim3_cm": round(100 * e["ate_rmse_m"], 2), "ate_sim3_percent": round(e["ate_percent"], 3),
                     "path_m": round(e["path_m"], 2), "sim3_scale": round(e["scale"], 4),
                     "ate_se3_percent": round(trajectory_error(st.T_world_cam, gt).ate_percent, 3)})
    result.add(f"{tag} stereo VO (Sim(3)- and SE(3)-aligned)", **m_st)
    mo, s_mo, ms_mo = _run_mono(pairs, slam=False)
    m_mo = _mono_case(result, f"{tag} mono VO (Sim(3)-aligned)", mo, gt, s_mo, ms_mo)
    if "ate_sim3_percent" in m_mo and "ate_sim3_percent" in m_st:
        result.ratios["KITTI 01 slice ATE(Sim3) mono / stereo"] = round(
            m_mo["ate_sim3_percent"] / max(m_st["ate_sim3_percent"], 1e-9), 2)
