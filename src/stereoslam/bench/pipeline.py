"""Benchmark suite ``pipeline``: the per-frame pipeline of
"Real-Time 3D Environment Perception: An Application for Small Humanoid Robots" at its three
camera resolutions.

That paper (Fig. 10/11) measures lens-distortion correction, rectification, Gaussian enhancement
and disparity with depth on a 2.13 GHz Core 2: about 135 ms at 324x248, 500 ms at 640x480 and
685 ms at 704x576, growing linearly with the pixel count; the maximum disparity is 160 for all
algorithms. We run the same stages on raw (distorted, unrectified) pairs:

- ``undistort``: remap of both images with the lens-distortion maps (``R = I``);
- ``rectify``: Fusiello-Trucco-Verri homographies ``H1, H2`` applied to the undistorted pair
  (``cv2.warpPerspective``, bilinear) — the paper's two separate steps; the one-remap fused
  warp we use in practice (:meth:`Rectification.apply`) is timed as ``fused_remap`` too;
- ``gaussian``: :func:`stereoslam.imgproc.gaussian.gaussian_blur` (sigma 0.7, 3x3, the only
  kernel size the paper names) on both images, rounded back to uint8;
- ``disparity``: :func:`stereoslam.stereo.dense.compute_disparity` with ``bt``
  (Birchfield-Tomasi DP, one of the paper's matchers) and with ``sgm``, disparities 0..159
  (the paper's limit, used at every size) and, as extra rows, 0..63 (what the scene needs);
- ``depth``: ``Z = f B / d`` with the rectified rig.

Inputs: the Middlebury Motorcycle pair (scikit-image) resized to each size and *un*-rectified
through a synthetic calibrated rig of that size (:func:`stereoslam.sim.chessboard.synthetic_rig`),
so rectifying them gives the Motorcycle pair back. The peer is the paper's figure at each size;
``speedup = paper_ms / total_ms`` (target >= 10) and ``ms_per_mpx`` (target: within +-20 % of
its mean over the three sizes).

Stage times are CPU time (``time.process_time``) with one numba and one OpenCV thread: the paper
measured the CPU time of its process, and CPU time of a single thread does not grow when other
processes share the machine (wall-clock medians are reported beside it). On a shared 2-core
machine a parallel region's wake-up latency (tens of ms under load) would otherwise dominate
the small stages.
"""

from __future__ import annotations

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, cpu_time, motorcycle

SIZES = ((324, 248), (640, 480), (704, 576))
PAPER_MS = {(324, 248): 135.0, (640, 480): 500.0, (704, 576): 685.0}
MAX_DISPARITY = 160
GAUSS_SIGMA = 0.7
GAUSS_SIZE = 3


def raw_pair(size, seed: int = 0):
    """``(rig, rect, left_raw, right_raw)``: the Motorcycle pair warped into the distorted,
    unrectified images of ``synthetic_rig(size)``."""
    import cv2

    from stereoslam.camera.rectify import rectify_stereo
    from stereoslam.sim.chessboard import synthetic_rig

    w, h = size
    rig = synthetic_rig(size, seed=seed)
    rect = rectify_stereo(rig, "fusiello", alpha=0.0)
    left, right, _ = motorcycle()
    raws = []
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pix = np.column_stack([u.ravel(), v.ravel()])
    for side, img in (("left", left), ("right", right)):
        g = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        q = rect.rectify_points(pix, side).reshape(h, w, 2).astype(np.float32)
        raws.append(cv2.remap(g, q[..., 0], q[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT))
    return rig, rect, raws[0], raws[1]


def _stages(rect, method: str, left, right, max_disparity: int = MAX_DISPARITY):
    """Callables of each stage and the data they pass on (run once to set them up)."""
    import cv2

    from stereoslam.camera.rectify import undistort_rectify_map
    from stereoslam.imgproc.gaussian import gaussian_blur
    from stereoslam.stereo.dense import compute_disparity

    src = rect.source
    w, h = src.size
    und_maps = [cv2.convertMaps(*undistort_rectify_map(c, np.eye(3), c.K), cv2.CV_16SC2)
                for c in (src.left, src.right)]
    state: dict = {}

    def undistort():
        state["und"] = [cv2.remap(img, m[0], m[1], cv2.INTER_LINEAR) for img, m in zip((left, right), und_maps,
                                                                                      strict=True)]

    def rectify():
        state["rect"] = [cv2.warpPerspective(img, H, (w, h), flags=cv2.INTER_LINEAR)
                         for img, H in zip(state["und"], (rect.H1, rect.H2), strict=True)]

    def gaussian():
        state["smooth"] = [np.clip(np.rint(gaussian_blur(img, GAUSS_SIGMA, GAUSS_SIZE)), 0, 255).astype(np.uint8)
                           for img in state["rect"]]

    def disparity():
        state["disp"] = compute_disparity(state["smooth"][0], state["smooth"][1], method, 0, max_disparity)

    def depth():
        state["depth"] = rect.rig.depth_from_disparity(state["disp"])

    def fused():
        rect.apply(left, right)

    return {"undistort": undistort, "rectify": rectify, "gaussian": gaussian, "disparity": disparity,
            "depth": depth}, fused, state


def _load() -> str:
    try:
        import os

        return f"{os.getloadavg()[0]:.1f}"
    except OSError:
        return "unknown"


def run(ctx: BenchContext) -> SuiteResult:
    """Run the suite single-threaded (numba and OpenCV), see :func:`_run`."""
    import cv2
    import numba

    nb, cv = numba.get_num_threads(), cv2.getNumThreads()
    numba.set_num_threads(1)
    cv2.setNumThreads(1)
    try:
        return _run(ctx)
    finally:
        numba.set_num_threads(nb)
        cv2.setNumThreads(cv)


def _run(ctx: BenchContext) -> SuiteResult:
    res = SuiteResult("pipeline")
    sizes = SIZES[:1] if ctx.quick else SIZES
    # (method, disparities): the paper's 160 for all sizes, and 64 (what the scene needs)
    variants = (("bt", 160), ("sgm", 160)) if ctx.quick else (("bt", 160), ("sgm", 160), ("bt", 64), ("sgm", 64))
    per_mpx: dict[str, list] = {f"{m}_d{d}": [] for m, d in variants}
    for size in sizes:
        w, h = size
        mpx = w * h / 1e6
        _, rect, left, right = raw_pair(size)
        for method, ndisp in variants:
            key = f"{method}_d{ndisp}"
            stages, fused, state = _stages(rect, method, left, right, ndisp)
            metrics = {"size": f"{w}x{h}", "method": method, "ndisp": ndisp}
            total = total_wall = jit = 0.0
            for name, fn in stages.items():
                t = cpu_time(fn, repeat=ctx.n_repeat)
                metrics[f"{name}_ms"] = round(t.cpu_ms, 2)
                total += t.cpu_ms
                total_wall += t.wall_ms
                jit += t.jit_s
            fused_cpu = cpu_time(fused, repeat=ctx.n_repeat).cpu_ms
            metrics["fused_remap_ms"] = round(fused_cpu, 2)
            fused_total = total - metrics["undistort_ms"] - metrics["rectify_ms"] + fused_cpu
            metrics["total_fused_ms"] = round(fused_total, 2)
            metrics["total_ms"] = round(total, 2)
            metrics["ms_per_mpx"] = round(total / mpx, 1)
            metrics["paper_ms"] = PAPER_MS[size]
            metrics["speedup"] = round(PAPER_MS[size] / total, 1)
            metrics["total_wall_ms"] = round(total_wall, 2)
            metrics["speedup_wall"] = round(PAPER_MS[size] / total_wall, 1)
            metrics["jit_s"] = round(jit, 2)
            d = state["disp"]
            metrics["density_pct"] = round(100.0 * float(np.isfinite(d).mean()), 1)
            per_mpx[key].append(total / mpx)
            res.add(f"{method} d{ndisp} {w}x{h}", **metrics)
            res.ratios[f"speedup_vs_paper_{key}_{w}x{h}"] = metrics["speedup"]
    for key, vals in per_mpx.items():
        v = np.asarray(vals)
        if len(v) > 1:
            dev = v / v.mean() - 1
            res.ratios[f"ms_per_mpx_spread_{key}"] = round(float(np.abs(dev).max()), 3)
    paper = np.array([PAPER_MS[s] / (s[0] * s[1] / 1e6) for s in SIZES])
    res.notes.append(
        "peer: Small Humanoid Robots Fig. 10/11 on a 2.13 GHz Core 2 (135/500/685 ms; "
        f"{', '.join(f'{p:.0f}' for p in paper)} ms/Mpx). Stages: undistort (remap), rectify "
        "(Fusiello H1/H2 warpPerspective), gaussian (sigma 0.7, 3x3), disparity 0..ndisp-1, depth Z=fB/d; "
        "fused_remap = undistort+rectify in one remap, not counted in total_ms "
        "(total_fused_ms = the pipeline with it). "
        "ms_per_mpx_spread = max |ms_per_mpx / mean - 1| over the sizes (target <= 0.2). "
        "Stage times are median CPU time per frame (time.process_time, the paper's measure) with one "
        "numba and one OpenCV thread, so they do not depend on other processes sharing the machine; "
        "total_wall_ms / speedup_wall are the wall-clock medians of the same runs "
        f"(1-minute load average at the end: {_load()})."
    )
    return res
