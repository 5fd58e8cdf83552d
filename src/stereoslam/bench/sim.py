"""``stereoslam bench sim``: render speed and exactness of the room simulator.

Cases
-----
* ``numba 320x240`` / ``numba 640x480``: one stereo pair (both views, grey images, depth,
  disparity) by :meth:`stereoslam.sim.room.RoomScene.render` along Kalomiros and Lygouras's circle
  (poses cycled), without and with the non-occlusion mask (one more ray per pixel).
* ``numpy peer``: the same scene and rays by the plain-numpy ray-caster
  :func:`stereoslam.bench.peers.render_albedo_reference` (both views + the same grey-level formula).
* ``exactness``: mean |left - right(u - d)| on non-occluded pixels (grey levels), max relative
  error of the disparity against ``f B / depth``, and the depth/albedo differences against the
  numpy peer.

Targets (issue 6): >= 100 pairs/s at 320x240 and >= 30 at 640x480 on the 2-core machine.
"""

from __future__ import annotations

import os

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, cpu_time, time_call
from stereoslam.bench.peers import render_albedo_reference


def _numpy_pair(scene, T, rig):
    out = []
    for o_shift, cam in ((0.0, rig.left), (rig.baseline, rig.right)):
        Ts = T.copy()
        Ts[:3, 3] = T[:3, 3] + T[:3, 0] * o_shift
        alb, dep, _ = render_albedo_reference(scene, Ts, rig.f, cam.cx, rig.cy, rig.size)
        out.append((np.clip(np.floor(255.0 * alb + 0.5), 0, 255).astype(np.uint8), dep))
    disp = rig.disparity_from_depth(out[0][1]).astype(np.float32)
    return out[0][0], out[1][0], out[0][1].astype(np.float32), disp


def _reproject_mae(fr) -> float:
    h, w = fr.left.shape
    ur = np.arange(w)[None, :] - fr.disparity
    u0 = np.floor(ur).astype(int)
    a = ur - u0
    ok = fr.nonocc & (u0 >= 0) & (u0 + 1 < w)
    rows = np.broadcast_to(np.arange(h)[:, None], (h, w))
    right = fr.right.astype(np.float64)
    warped = (1 - a) * right[rows, np.clip(u0, 0, w - 1)] + a * right[rows, np.clip(u0 + 1, 0, w - 1)]
    return float(np.mean(np.abs(warped - fr.left)[ok]))


def run(ctx: BenchContext) -> SuiteResult:
    import numba

    from stereoslam.sim.paths import make_path
    from stereoslam.sim.room import RoomScene, default_rig

    res = SuiteResult("sim")
    scene = RoomScene(seed=0)
    poses = make_path("circle", rounds=1).T_world_cam()
    step = 37
    sizes = [(320, 240), (640, 480)]
    ours_ms, ours_cpu = {}, {}
    load0 = os.getloadavg()[0]
    for size in sizes:
        rig = default_rig(size)
        state = {"i": 0}

        def ours(with_nonocc, rig=rig, state=state):
            state["i"] = (state["i"] + step) % len(poses)
            return scene.render(poses[state["i"]], rig, with_nonocc=with_nonocc)

        n_rep = ctx.n_repeat * (3 if size[0] == 320 else 1)
        t = time_call(lambda: ours(False), repeat=n_rep, warmup=2)
        cpu = cpu_time(lambda: ours(False), repeat=n_rep, warmup=0).cpu_ms
        n_threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            cpu1 = cpu_time(lambda: ours(False), repeat=n_rep, warmup=0).cpu_ms
        finally:
            numba.set_num_threads(n_threads)
        ours_ms[size] = t.median_ms
        ours_cpu[size] = cpu
        res.add(f"numba {size[0]}x{size[1]} pair", **t.as_metrics(), pairs_per_s=round(1e3 / t.median_ms, 1),
                cpu_ms=round(cpu, 2), pairs_per_s_2_free_cores=round(2e3 / cpu, 1),
                cpu_ms_1_thread=round(cpu1, 2))
        t2 = time_call(lambda: ours(True), repeat=n_rep, warmup=1)
        cpu2 = cpu_time(lambda: ours(True), repeat=n_rep, warmup=0).cpu_ms
        res.add(f"numba {size[0]}x{size[1]} pair + nonocc mask", **t2.as_metrics(),
                pairs_per_s=round(1e3 / t2.median_ms, 1), cpu_ms=round(cpu2, 2),
                pairs_per_s_2_free_cores=round(2e3 / cpu2, 1))
    peer_sizes = sizes[:1] if ctx.quick else sizes
    for size in peer_sizes:
        rig = default_rig(size)
        state = {"i": 0}

        def peer(rig=rig, state=state):
            state["i"] = (state["i"] + step) % len(poses)
            return _numpy_pair(scene, poses[state["i"]], rig)

        t = time_call(peer, repeat=2 if ctx.quick else 3, warmup=1)
        cpu = cpu_time(peer, repeat=2 if ctx.quick else 3, warmup=0).cpu_ms
        res.add(f"numpy peer {size[0]}x{size[1]} pair", **t.as_metrics(), pairs_per_s=round(1e3 / t.median_ms, 2),
                cpu_ms=round(cpu, 1), pairs_per_s_2_free_cores=round(2e3 / cpu, 2))
        res.ratios[f"speedup_vs_numpy_{size[0]}x{size[1]} (wall)"] = round(t.median_ms / ours_ms[size], 1)
        res.ratios[f"speedup_vs_numpy_{size[0]}x{size[1]} (cpu)"] = round(cpu / ours_cpu[size], 1)
    # exactness at 320x240 on a few frames
    rig = default_rig((320, 240))
    maes, drel, ddep, dalb = [], [], [], []
    for i in range(0, len(poses), len(poses) // (3 if ctx.quick else 6)):
        fr = scene.render(poses[i], rig, keep_albedo=True)
        maes.append(_reproject_mae(fr))
        drel.append(float(np.max(np.abs(fr.disparity - rig.disparity_from_depth(fr.depth)) / fr.disparity)))
        alb, dep, face = render_albedo_reference(scene, poses[i], rig.f, rig.cx, rig.cy, rig.size)
        same = face == fr.face
        ddep.append(float(np.max(np.abs(fr.depth[same] - dep[same]) / dep[same])))
        dalb.append(float(np.max(np.abs(fr.albedo[0][same] - alb[same]))))
    res.add("exactness 320x240", reproject_mae_grey=round(float(np.mean(maes)), 3),
            reproject_mae_worst=round(float(np.max(maes)), 3), disparity_max_rel_err=float(np.max(drel)),
            depth_vs_numpy_max_rel=float(np.max(ddep)), albedo_vs_numpy_max_abs=float(np.max(dalb)))
    res.ratios["pairs_per_s_320x240 / target 100 (wall)"] = round(1e3 / ours_ms[(320, 240)] / 100, 2)
    res.ratios["pairs_per_s_640x480 / target 30 (wall)"] = round(1e3 / ours_ms[(640, 480)] / 30, 2)
    res.ratios["pairs_per_s_320x240 / target 100 (2 free cores, from cpu_ms)"] = round(
        2e3 / ours_cpu[(320, 240)] / 100, 2)
    res.ratios["pairs_per_s_640x480 / target 30 (2 free cores, from cpu_ms)"] = round(
        2e3 / ours_cpu[(640, 480)] / 30, 2)
    res.notes.append(
        f"numba threads {numba.get_num_threads()}; 1-minute load average {load0:.2f} at start and "
        f"{os.getloadavg()[0]:.2f} at end (the machine is shared: timings drift with other jobs)"
    )
    res.notes.append("pairs_per_s is wall time on the shared machine; cpu_ms is the process CPU time of "
                     "the 2-thread run (includes OpenMP spin-waiting); pairs_per_s_2_free_cores = 2000 / "
                     "cpu_ms assumes both cores free (an estimate); cpu_ms_1_thread is the work of one pair "
                     "on one thread")
    res.notes.append("peer: plain-numpy vectorised ray-cast of the same scene (same rays, same texture "
                     "filter, same grey-level formula), in this process")
    return res
