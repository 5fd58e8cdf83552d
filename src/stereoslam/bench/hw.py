"""Benchmark suite ``hw``: the streaming hardware models against their frame APIs and the papers.

Cases, on the Motorcycle pair (741x500, grey / RGB):

- ``stream/<block>``: one frame streamed row by row through each block (SAD 3x3 and census
  9x7 + 5x5 over disparities [0, 64), Prewitt with 4 thinning passes, Harris, ML-DP over [0, 64), the colour
  pipeline for two cameras); ``median_ms``, ``mpix_s`` and the peer, the frame API on the same
  configuration in the same run (``frame_ms``, ``stream_over_frame``), with ``equal`` = 1 when
  the outputs are bit-identical.
- ``memory/sad_h<H>``: tracemalloc peak of streaming an ``H``-row, 741-wide image through SAD
  (rows generated on the fly) against the frame API's peak on the same image: the stream's stays
  flat as ``H`` grows, the frame API's grows with the image; ``memory/sad_w1482`` doubles the
  width, and the stream's peak grows with it.
- ``harris_fixed/w<b>``: the fixed-point Harris error against the float frame API.
- ``estimate/*``: resource estimates with the papers' figures (Kalomiros and Lygouras: 27,500
  LEs and 413,632 memory bits; "Stereo Calculation of Significant Points Using a FPGA": 15
  frames/s at 720x480; ChipVision2: Harris at 13.7 frames/s at 50 MHz).
"""

from __future__ import annotations

import tracemalloc

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, time_call


def _as_float(d):
    return np.where(d < 0, np.nan, d).astype(np.float32)


def _cases(L, R, Lrgb, Rrgb):
    from stereoslam.features.harris import harris_response
    from stereoslam.features.prewitt import PrewittConfig as FramePrewitt
    from stereoslam.features.prewitt import prewitt_corner_maps
    from stereoslam.hw.census import CensusBlock, CensusBlockConfig
    from stereoslam.hw.colour import ColourConfig, ColourPipeline, pack_rgb
    from stereoslam.hw.harris import HarrisBlockConfig, HarrisResponseBlock
    from stereoslam.hw.mldp import MLDPBlock, MLDPBlockConfig
    from stereoslam.hw.prewitt import PrewittBlock, PrewittBlockConfig
    from stereoslam.hw.sad import SADBlock, SADBlockConfig
    from stereoslam.robocup.programs import classify
    from stereoslam.stereo.dense import compute_disparity

    H, W = L.shape
    hc = HarrisBlockConfig(threshold=5e8)
    cc = ColourConfig()
    pl, pr = pack_rgb(Lrgb), pack_rgb(Rrgb)
    return {
        "sad": (lambda: SADBlock(W, H, SADBlockConfig(max_disparity=64, window=3)).run(L, R),
                lambda: compute_disparity(L, R, "sad", 0, 64, window=3), _as_float),
        "census": (lambda: CensusBlock(W, H, CensusBlockConfig(max_disparity=64, agg_window=5)).run(L, R),
                   lambda: compute_disparity(L, R, "census", 0, 64, window=5), _as_float),
        "prewitt": (lambda: PrewittBlock(W, H, PrewittBlockConfig(edge_threshold=60, thinning_passes=4)).run(L),
                    lambda: prewitt_corner_maps(L, FramePrewitt(edge_threshold=60, max_iterations=4)).thinned,
                    lambda a: a),
        "harris": (lambda: HarrisResponseBlock(W, H, hc).run(L), lambda: harris_response(L, hc.frame_config()),
                   lambda a: a),
        "mldp": (lambda: MLDPBlock(W, H, MLDPBlockConfig(max_disparity=64)).run(L, R),
                 lambda: compute_disparity(L, R, "mldp", 0, 64), _as_float),
        "colour": (lambda: ColourPipeline(W, H, cc).run(pl, pr),
                   lambda: classify(Lrgb, cc.robocup_config()), lambda a: a),
    }


def _peak(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _tall(L, R, H):
    reps = -(-H // L.shape[0])
    return np.ascontiguousarray(np.tile(L, (reps, 1))[:H]), np.ascontiguousarray(np.tile(R, (reps, 1))[:H])


def run(ctx: BenchContext) -> SuiteResult:
    import cv2

    from stereoslam.bench.harness import motorcycle
    from stereoslam.hw.harris import HarrisBlockConfig, fixed_point_error
    from stereoslam.hw.resources import estimate, kalomiros_lygouras_system
    from stereoslam.hw.sad import SADBlock, SADBlockConfig
    from stereoslam.stereo.dense import compute_disparity

    res = SuiteResult("hw")
    Lrgb, Rrgb, _ = motorcycle("rgb")
    L = cv2.cvtColor(Lrgb, cv2.COLOR_RGB2GRAY)
    R = cv2.cvtColor(Rrgb, cv2.COLOR_RGB2GRAY)
    if ctx.quick:
        L, R, Lrgb, Rrgb = (np.ascontiguousarray(a[:160]) for a in (L, R, Lrgb, Rrgb))
    H, W = L.shape
    rep = ctx.n_repeat
    ratios = []
    for name, (stream_fn, frame_fn, conv) in _cases(L, R, Lrgb, Rrgb).items():
        ts = time_call(stream_fn, repeat=rep)
        tf = time_call(frame_fn, repeat=rep)
        equal = int(np.array_equal(conv(stream_fn()), frame_fn(), equal_nan=True))
        ratio = ts.median_ms / tf.median_ms
        ratios.append(ratio)
        res.add(f"stream/{name}", median_ms=round(ts.median_ms, 2), mpix_s=round(W * H / ts.median_ms / 1e3, 2),
                frame_ms=round(tf.median_ms, 2), stream_over_frame=round(ratio, 2), equal=equal)
    res.ratios["stream_over_frame_geomean"] = round(float(np.exp(np.mean(np.log(ratios)))), 3)

    heights = (500, 1000) if ctx.quick else (500, 2000, 4000)
    stream_peaks, frame_peaks = [], []
    for h in heights:
        Lt, Rt = _tall(L, R, h)

        def stream(Lt=Lt, Rt=Rt, h=h):
            blk = SADBlock(W, h, SADBlockConfig(max_disparity=64, window=3))
            acc = 0
            for out in blk.stream(zip(Lt, Rt, strict=True)):
                acc += int(out[0])
            return acc

        ps = _peak(stream)
        pf = _peak(lambda Lt=Lt, Rt=Rt: compute_disparity(Lt, Rt, "sad", 0, 64, window=3))
        stream_peaks.append(ps)
        frame_peaks.append(pf)
        res.add(f"memory/sad_h{h}", stream_peak_kib=round(ps / 1024, 1), frame_peak_kib=round(pf / 1024, 1),
                input_kib=round(2 * Lt.nbytes / 1024, 1))
    res.ratios["stream_peak_growth_tallest_over_shortest"] = round(stream_peaks[-1] / stream_peaks[0], 3)
    Lw, Rw = (np.ascontiguousarray(np.tile(a, (1, 2))) for a in (L, R))

    def stream_wide():
        blk = SADBlock(2 * W, H, SADBlockConfig(max_disparity=64, window=3))
        return sum(int(o[0]) for o in blk.stream(zip(Lw, Rw, strict=True)))

    pw = _peak(stream_wide)
    res.add(f"memory/sad_w{2 * W}_h{H}", stream_peak_kib=round(pw / 1024, 1), input_kib=round(2 * Lw.nbytes / 1024, 1))
    res.ratios["stream_peak_double_width_over_width"] = round(pw / stream_peaks[0], 3)
    res.ratios["frame_peak_growth_tallest_over_shortest"] = round(frame_peaks[-1] / frame_peaks[0], 3)

    crop = np.ascontiguousarray(L[100:260, 200:440])
    for b in ((6, 10) if ctx.quick else (4, 6, 8, 10, 12, 14)):
        e = fixed_point_error(crop, HarrisBlockConfig(threshold=5e7, arithmetic="fixed", weight_bits=b, frac_bits=4,
                                                 k_bits=16))
        res.add(f"harris_fixed/w{b}", max_abs_rel=e["max_abs_rel"], rms_rel=e["rms_rel"],
                corners_float=e["corners_float"], corners_fixed=e["corners_fixed"], corners_agree=e["corners_agree"])

    sad = estimate("sad", 640, 480, 64, 3)
    sysd = kalomiros_lygouras_system()
    res.add("estimate/kalomiros_sad_640x480_D64_3x3", memory_bits=sad.memory_bits, ram_bits=sad.ram_bits,
            logic_elements=sad.logic_elements, fps_50mhz=round(sad.fps, 1), paper_memory_bits=413632,
            paper_logic_elements=27500)
    res.add("estimate/kalomiros_datapath", memory_bits=sysd["datapath_memory_bits"],
            logic_elements=sysd["datapath_logic_elements"], paper_memory_bits=413632, paper_logic_elements=27500)
    res.ratios["kalomiros_datapath_memory_over_paper"] = round(sysd["datapath_memory_bits"] / 413632, 3)
    cen = estimate("census", 720, 480, 64, 1)  # significant points: per-pixel Hamming along the scanline
    res.add("estimate/significant_points_census_720x480", fps_50mhz=round(cen.fps, 1), paper_fps=15,
            memory_bits=cen.memory_bits, logic_elements=cen.logic_elements)
    har = estimate("harris", 320, 240, None, 5, multipliers_available=4)
    res.add("estimate/chipvision2_harris_320x240_4mult", fps_50mhz=round(har.fps, 2), paper_fps=13.7,
            multipliers=har.multipliers, memory_bits=har.memory_bits)
    res.ratios["chipvision2_harris_fps_over_paper"] = round(har.fps / 13.7, 3)
    res.notes.append(sad.notes[0])
    res.notes.append(cen.notes[0])
    res.notes.append(har.notes[0])
    res.notes.append("stream/* time one frame fed row by row through the clock-faithful blocks (line buffers, "
                     "per-row kernels) against the frame API on the same configuration; equal=1 means bit-identical "
                     "output. The streaming models trade speed for holding only line buffers.")
    return res
