"""Benchmark suite ``stereo``: every dense matcher against OpenCV StereoBM / StereoSGBM.

Data: the Middlebury 2014 Motorcycle pair shipped in scikit-image (741x500, 64 disparities,
all ground-truth pixels) and a synthetic slanted textured plane with exact ground truth. Per
case: bad-0.5/1/2/4 over all GT pixels (invalid = bad) raw and after the background fill,
density, avgerr, median time, peak memory, and the ratio of time to the OpenCV peer of the same
run. Not in quick mode: OpenCV MODE_HH and the full-resolution (1482x1000, 128 d) SGM memory
case.

Real scenes: the Middlebury 2001-2006 and KITTI 2015 scenes in ``../shared/data/real`` (beside
the project, absent from a user's clone: then skipped with one note), through ``eval-stereo``'s
scene loop (:func:`stereoslam.stereo.dataset_eval.evaluate_scenes`): per scene and as a mean, raw
and filled bad-2 and KITTI D1 over all GT pixels and the density, for the package's matchers and
OpenCV SGBM 3WAY and HH in the same run (quick mode: sgm and SGBM 3WAY only), and CNES Pandora +
libSGM with its documented SGM example pipeline where the ``pandora`` extra is installed
(:mod:`stereoslam.bench._pandora`; not in quick mode).
"""

from __future__ import annotations

from pathlib import Path

from stereoslam.bench._pandora import pandora_available, pandora_disparity
from stereoslam.bench.harness import BenchContext, SuiteResult, cpu_time, motorcycle, peak_memory, time_call

PEER_SGBM = dict(block_size=5, cv_uniqueness_ratio=10, cv_speckle_window=100, cv_speckle_range=2,
                 disp12_max_diff=1)

# (case name, method, params); the peers run in the same loop
CASES = [
    ("opencv-bm bs9", "opencv-bm", dict(block_size=9)),
    ("opencv-sgbm 3way", "opencv-sgbm", dict(mode="3way", **PEER_SGBM)),
    ("opencv-sgbm sgbm", "opencv-sgbm", dict(mode="sgbm", **PEER_SGBM)),
    ("opencv-sgbm hh", "opencv-sgbm", dict(mode="hh", **PEER_SGBM)),
    ("sad w9", "sad", dict(window=9)),
    ("sad w9 bm-like", "sad", dict(window=9, prefilter="xsobel", uniqueness_ratio=15)),
    ("sad w5 (Small Humanoid Robots)", "sad", dict(window=5)),
    ("census 9x7 w5", "census", dict()),
    ("census 9x7 w5 lr", "census", dict(lr_check="cost")),
    ("sgm census 8 paths", "sgm", dict()),
    ("sgm census 4 paths", "sgm", dict(paths=4)),
    ("mldp", "mldp", dict()),
    ("bt", "bt", dict()),
    ("shirai", "shirai", dict()),
]

#: The real scenes beside the project: ``<repo>/../shared/data/real``.
REAL_DATA = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "real"
#: The cases run on them (quick mode: the first two).
REAL_CASES = ("opencv-sgbm 3way", "sgm census 8 paths", "opencv-sgbm hh", "sad w9", "census 9x7 w5", "mldp", "bt",
              "shirai")
#: The optional peer (the ``pandora`` extra): CNES Pandora with libSGM, its documented SGM example.
PANDORA = "pandora + libsgm (CNES)"
_REAL_KEYS = ("raw_bad2.0", "filled_bad2.0", "raw_d1", "filled_d1", "density")


def _metrics(disp, gt):
    from stereoslam.stereo.metrics import evaluate_disparity
    from stereoslam.stereo.postprocess import fill_holes_background

    raw = evaluate_disparity(disp, gt).all
    filled = evaluate_disparity(fill_holes_background(disp), gt).all
    out = {f"raw_{k}": round(raw[k], 2) for k in ("bad0.5", "bad1.0", "bad2.0", "bad4.0")}
    out["density"] = round(raw["density"], 1)
    out["avgerr"] = round(raw["avgerr"], 3)
    out.update({f"filled_{k}": round(filled[k], 2) for k in ("bad0.5", "bad1.0", "bad2.0", "bad4.0")})
    return out


def _run_cases(result, tag, L, R, gt, dmax, cases, ctx, with_memory):
    from stereoslam.stereo import MATCHERS, compute_disparity

    times = {}
    metrics = {}
    for name, method, params in cases:
        holder = {}

        def fn(method=method, params=params, holder=holder):
            holder["d"] = compute_disparity(L, R, method, 0, dmax, **params)

        t = time_call(fn, repeat=ctx.n_repeat, warmup=1)
        cpu_ms = cpu_time(fn, repeat=ctx.n_repeat, warmup=0).cpu_ms
        m = {"data": tag, **_metrics(holder["d"], gt), **t.as_metrics(), "cpu_ms": round(cpu_ms, 1)}
        if with_memory:
            m["peak_rss_mib"] = peak_memory(fn)["rss_mib"]
        times[name] = t.median_ms
        times["cpu:" + name] = cpu_ms
        metrics[name] = m
    # every case's time relative to its OpenCV peer of the same run (block matchers: StereoBM,
    # the others: StereoSGBM 3WAY)
    for name, method, _ in cases:
        peer = "opencv-bm bs9" if method in ("sad", "census", "shirai") else "opencv-sgbm 3way"
        if not MATCHERS[method].external and peer in times:
            metrics[name]["time_vs_peer"] = round(times[name] / times[peer], 2)
            metrics[name]["cpu_vs_peer"] = round(times["cpu:" + name] / times["cpu:" + peer], 2)
    for name, _, _ in cases:
        result.add(f"{tag}: {name}", **metrics[name])
    return times, metrics


def run_real_scenes(result: SuiteResult, cases, root: Path = REAL_DATA, peers: dict | None = None,
                    repeats: int = 3) -> dict:
    """Add the real scenes' rows (per scene and the mean, all GT pixels) of each case to ``result``.

    The loop runs scene by scene, every case on a scene before the next scene, in the order of
    ``cases`` on even scenes and the reverse order on odd ones, so that a case and its peer are
    timed alternately at nearby moments (``repeats`` timed calls per case and scene, the median
    CPU time of the matcher call alone: :func:`~stereoslam.stereo.dataset_eval.evaluate_scenes`'s
    ``cpu_ms``),
    after one untimed call of every case on the largest scene (compiling the kernels and sizing
    the scratch buffers that are kept between calls).

    Parameters
    ----------
    result : SuiteResult
    cases : sequence of (name, method, params)
        Rows of :data:`CASES`.
    root : Path
        The real data tree; when absent, one note says so and nothing runs.
    peers : dict, optional
        Name -> ``match(left, right, max_disparity)`` of peers outside the package's matchers
        (Pandora), run after ``cases`` on each scene (not alternated, one timed call: they take
        seconds).
    repeats : int
        Timed calls of each case per scene (their median counts).

    Returns
    -------
    dict
        Case name -> its mean row (:func:`stereoslam.stereo.dataset_eval.mean_rows`, region ``all``)
        plus ``cpu_ms_sum``, the CPU time summed over the scenes (ms); empty when ``root`` is absent.
    """
    from stereoslam.stereo import compute_disparity, make_config
    from stereoslam.stereo.dataset_eval import evaluate_scenes, find_scenes, mean_rows, scene_max_disparity

    if not root.is_dir():
        result.notes.append(f"real scenes skipped: {root} is absent")
        return {}
    scenes = [ref.load() for ref in find_scenes(root)]
    runs = [(name, dict(method=method, config=make_config(method, None, **params))) for name, method, params in cases]
    peer_runs = [(name, dict(method=name, match=match)) for name, match in (peers or {}).items()]
    rows = {name: [] for name, _ in runs + peer_runs}
    # one untimed call of every case on the largest scene first: it compiles the kernels and
    # sizes the scratch buffers the matchers keep between calls (sgm's first call at the KITTI
    # pair's size spends ~90 ms of CPU in first-touch page faults of its 110 MB of volumes), so
    # that every timed call is a steady-state one, as OpenCV's are
    big = max(scenes, key=lambda sc: sc.left.shape[0] * sc.left.shape[1] * scene_max_disparity(sc)[0])
    for _, how in runs:
        compute_disparity(big.left, big.right, how["method"], 0, scene_max_disparity(big)[0], config=how["config"])
    for i, scene in enumerate(scenes):
        for name, how in (runs if i % 2 == 0 else runs[::-1]):
            rows[name] += [r for r in evaluate_scenes([scene], **how, warmup=False, repeats=repeats)
                           if r["region"] == "all"]
        for name, how in peer_runs:
            rows[name] += [r for r in evaluate_scenes([scene], **how, warmup=i == 0) if r["region"] == "all"]
    means = {}
    for name, _ in runs + peer_runs:
        for r in rows[name]:
            dataset, scene = r["scene"].split("/")[0], r["scene"].rsplit("/", 1)[-1]
            result.add(f"{scene}: {name}", data=dataset, **{k: round(r[k], 2) for k in _REAL_KEYS},
                       cpu_ms=round(r["cpu_ms"], 1))
        means[name] = mean_rows(rows[name])[0]
        means[name]["cpu_ms_sum"] = float(sum(r["cpu_ms"] for r in rows[name]))
        result.add(f"real mean: {name}", data=f"{len(rows[name])} real scenes",
                   **{k: round(means[name][k], 2) for k in _REAL_KEYS}, cpu_ms_sum=round(means[name]["cpu_ms_sum"], 1))
    result.notes.append(
        f"Real scenes ({len(scenes)}, {root.name}/): all GT pixels, d in [0, D) with D from calib.txt's ndisp, else "
        "the smallest multiple of 16 above the GT maximum; D1 = KITTI's outliers (error > 3 px and > 5 %). cpu_ms: "
        f"process CPU time of a matcher call per scene, the median of {repeats} calls (the cases alternate scene by "
        "scene, after one untimed call of each on the largest scene; Pandora one call), cpu_ms_sum: over the scenes.")
    return means


def run(ctx: BenchContext) -> SuiteResult:
    from stereoslam.stereo.synthetic import textured_plane_pair

    result = SuiteResult("stereo")
    cases = [c for c in CASES if not (ctx.quick and c[0] == "opencv-sgbm hh")]
    L, R, gt = motorcycle()
    t, m = _run_cases(result, "motorcycle", L, R, gt, 64, cases, ctx, with_memory=not ctx.quick)
    use_pandora = not ctx.quick and pandora_available()
    if use_pandora:  # one timed call: it takes seconds
        holder = {}

        def pandora_fn():
            holder["d"] = pandora_disparity(L, R, 64)

        cpu_ms = cpu_time(pandora_fn, repeat=1, warmup=0).cpu_ms
        result.add(f"motorcycle: {PANDORA}", data="motorcycle", **_metrics(holder["d"], gt), cpu_ms=round(cpu_ms, 1))
        result.ratios["cpu time pandora / sgm census 8 paths"] = round(cpu_ms / t["cpu:sgm census 8 paths"], 1)
    else:
        result.notes.append("Pandora + libSGM not run: " + ("quick mode" if ctx.quick else
                            "not installed (pip install 'stereoslam[pandora]')"))

    def ratio(a, b):
        return round(t[a] / t[b], 3) if a in t and b in t and t[b] > 0 else None

    result.ratios["time sgm8 / sgbm-3way"] = ratio("sgm census 8 paths", "opencv-sgbm 3way")
    result.ratios["time sgm4 / sgbm-3way"] = ratio("sgm census 4 paths", "opencv-sgbm 3way")
    result.ratios["time sad w9 / stereobm bs9"] = ratio("sad w9", "opencv-bm bs9")
    result.ratios["time sad w9 bm-like / stereobm bs9"] = ratio("sad w9 bm-like", "opencv-bm bs9")
    result.ratios["time census / stereobm bs9"] = ratio("census 9x7 w5", "opencv-bm bs9")
    for a, b in (("sgm census 8 paths", "opencv-sgbm 3way"), ("sgm census 4 paths", "opencv-sgbm 3way"),
                 ("sad w9", "opencv-bm bs9"), ("census 9x7 w5", "opencv-bm bs9")):
        result.ratios[f"cpu time {a} / {b}"] = ratio("cpu:" + a, "cpu:" + b)
    best_cv = min((m[k]["filled_bad2.0"] for k in m if k.startswith("opencv-sgbm")), default=None)
    result.ratios["filled bad2 sgm8 (%)"] = m["sgm census 8 paths"]["filled_bad2.0"]
    result.ratios["filled bad2 best opencv-sgbm (%)"] = best_cv
    result.ratios["raw bad2 sad w9 bm-like - stereobm (points)"] = round(
        m["sad w9 bm-like"]["raw_bad2.0"] - m["opencv-bm bs9"]["raw_bad2.0"], 2)
    result.ratios["raw bad2 mldp - sad w9 (points)"] = round(m["mldp"]["raw_bad2.0"] - m["sad w9"]["raw_bad2.0"], 2)
    result.ratios["raw bad2 bt - sad w9 (points)"] = round(m["bt"]["raw_bad2.0"] - m["sad w9"]["raw_bad2.0"], 2)
    result.ratios["time mldp (ms)"] = round(t["mldp"], 1)
    result.ratios["time bt (ms)"] = round(t["bt"], 1)
    for a in ("mldp", "bt"):  # the issue-20 target: <= 2x sad w9, on AVX2 as on AVX-512
        result.ratios[f"cpu time {a} / sad w9"] = ratio("cpu:" + a, "cpu:sad w9")

    # synthetic slanted plane with exact ground truth
    p = textured_plane_pair((240, 320), d0=6.0, gx=0.03, gy=0.02, seed=1, noise=1.0)
    syn_cases = [c for c in cases if c[0] in ("opencv-bm bs9", "opencv-sgbm 3way", "sad w9", "census 9x7 w5",
                                               "sgm census 8 paths", "mldp", "bt", "shirai")]
    _run_cases(result, "slanted-plane 320x240", p.left, p.right, p.disparity, 32, syn_cases, ctx, False)

    real = [c for c in cases if c[0] in REAL_CASES[:2 if ctx.quick else None]]
    peers = {PANDORA: pandora_disparity} if use_pandora else {}
    means = run_real_scenes(result, real, peers=peers, repeats=1 if ctx.quick else 3)
    if means:
        for a, b in (("sgm census 8 paths", "opencv-sgbm 3way"), ("mldp", "sad w9"), ("bt", "sad w9")):
            if a in means and b in means and means[b]["cpu_ms_sum"] > 0:
                result.ratios[f"real cpu time {a} / {b} (sum over scenes)"] = round(
                    means[a]["cpu_ms_sum"] / means[b]["cpu_ms_sum"], 3)
        sgbm = [means[k] for k in means if k.startswith("opencv-sgbm")]
        for key in ("raw_bad2.0", "filled_bad2.0", "raw_d1"):
            result.ratios[f"real mean {key} sgm8 (%)"] = round(means["sgm census 8 paths"][key], 2)
            result.ratios[f"real mean {key} best opencv-sgbm (%)"] = round(min(m[key] for m in sgbm), 2)
            if PANDORA in means:
                result.ratios[f"real mean {key} pandora (%)"] = round(means[PANDORA][key], 2)
        kitti = {}  # the outdoor target: filled bad-2 and D1 below every OpenCV mode's on the KITTI pair
        for row in result.cases:
            case = row.name.partition(": ")[2]
            if str(row.metrics.get("data", "")).startswith("kitti"):
                kitti.setdefault(case, row.metrics)
        if "sgm census 8 paths" in kitti:
            for key in ("filled_bad2.0", "filled_d1"):
                result.ratios[f"kitti {key} sgm8 (%)"] = kitti["sgm census 8 paths"][key]
                cv = [m[key] for c, m in kitti.items() if c.startswith("opencv-sgbm")]
                if cv:
                    result.ratios[f"kitti {key} best opencv-sgbm (%)"] = min(cv)
        if PANDORA in means:  # the issue-20 target: no scene worse than Pandora's by more than 1 point
            per_scene = {}
            for row in result.cases:
                scene, _, case = row.name.partition(": ")
                if scene not in ("real mean", "motorcycle") and case in ("sgm census 8 paths", PANDORA):
                    per_scene.setdefault(scene, {})[case] = row.metrics["raw_bad2.0"]
            gaps = {sc: v["sgm census 8 paths"] - v[PANDORA] for sc, v in per_scene.items() if len(v) == 2}
            result.ratios["real scenes where sgm8 raw bad2 > pandora's + 1 point"] = sum(g > 1 for g in gaps.values())
            result.ratios["real scenes: worst sgm8 - pandora raw bad2 (points)"] = round(max(gaps.values()), 2)

    if not ctx.quick:
        import cv2

        from stereoslam.stereo import compute_disparity

        Lb = cv2.resize(L, (1482, 1000), interpolation=cv2.INTER_CUBIC)
        Rb = cv2.resize(R, (1482, 1000), interpolation=cv2.INTER_CUBIC)
        for name, method, params in (("sgm census 8 paths", "sgm", {}),
                                     ("opencv-sgbm 3way", "opencv-sgbm", dict(mode="3way", **PEER_SGBM))):
            def fn(method=method, params=params):
                return compute_disparity(Lb, Rb, method, 0, 128, **params)

            tt = time_call(fn, repeat=max(1, ctx.n_repeat // 3), warmup=1)
            mem = peak_memory(fn)
            result.add(f"1482x1000 d128: {name}", data="motorcycle x2", peak_rss_mib=mem["rss_mib"],
                       traced_mib=mem["traced_mib"], **tt.as_metrics())
    result.notes.append(
        "Motorcycle, 64 disparities, all GT pixels; raw = invalid counted as bad; filled = after "
        "stereoslam.stereo.fill_holes_background. OpenCV peers: blockSize 5 (SGBM) / 9 (BM), "
        "P1 8*bs^2, P2 32*bs^2, uniquenessRatio 10, speckle 100/2, disp12MaxDiff 1, grey input."
    )
    import os

    import cv2
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel ran
        layer = "none"
    from stereoslam.bench._codegen import isa_info

    isa = isa_info()
    result.notes.append(
        f"CPU ISA {isa['isa']} ({isa['llvm_cpu']}: {isa['cpu_flags']}), numba code generated for "
        f"{isa['numba_codegen']}; the kernels must keep their speed on AVX2 and AVX-512 alike "
        "(bench --codegen native,haswell measures both in one run)."
    )
    result.notes.append(
        f"numba {numba.__version__}, {numba.get_num_threads()} threads, OpenCV {cv2.getNumThreads()} threads, "
        f"threading layer {layer}, "
        f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')} (idle OpenMP workers that "
        "spin slow the next parallel region and OpenCV's threads on a 2-core machine)."
    )
    result.notes.append(
        "median_ms: wall-clock median on a shared 2-core machine (other jobs running); cpu_ms: "
        "process CPU time per call over all threads (less sensitive to the load); compare ratios "
        "of the same run."
    )
    return result
