"""Benchmark ``robocup``: ChipVision2 colour vision against its targets and peers.

Cases:

* hue tables: the integer 0..251 tables (hexcone default, kender-paper as printed) against the
  exact hexcone hue and the arccos HSI hue of eq. 3 over all 2**24 RGB values;
* per-stage time of the 640x480 ball-lines program (HSI + segmentation, majority, ball, lines),
  with the peer an OpenCV pipeline doing the same jobs (cvtColor to HSV + LUT classes,
  medianBlur 3 on the class image, connected components for the ball, HoughLinesP on the white
  mask), and the paper's design target (15-30 Hz, i.e. <= 33 ms; this project's target 10 ms);
* accuracy on seeded synthetic fields: ball centre error (px), ball distance error from the
  colour-transition stereo at 1-4 m (%), line endpoint error (px).
"""

from __future__ import annotations

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, time_call


def _opencv_peer(rgb, lut_h):
    import cv2

    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)  # H on 0..255
    cls = lut_h[hsv[..., 0]]
    cls[hsv[..., 2] > 200] = 1
    cls = cv2.medianBlur(cls, 3)
    ball = (cls == 4).astype(np.uint8)
    n, _, stats, cent = cv2.connectedComponentsWithStats(ball)
    white = (cls == 1).astype(np.uint8) * 255
    lines = cv2.HoughLinesP(white, 1, np.pi / 180, 40, minLineLength=16, maxLineGap=2)
    return n, lines


def run(ctx: BenchContext) -> SuiteResult:
    from stereoslam.robocup import _kernels as K
    from stereoslam.robocup.ball import find_ball
    from stereoslam.robocup.colour_table import ColourTable
    from stereoslam.robocup.hsi import hue_table_error, rgb_to_hsi_exact
    from stereoslam.robocup.lines import find_lines
    from stereoslam.robocup.majority import majority_filter
    from stereoslam.robocup.programs import ball_lines, stereo_transitions
    from stereoslam.robocup.segment import segment_colours
    from stereoslam.sim.robocup_field import FieldCamera, render_field

    res = SuiteResult("robocup")
    # ---- hue tables over all 2^24 colours
    for variant in ("hexcone", "kender-paper"):
        for ref in ("hexcone", "hsi"):
            e = hue_table_error(variant, ref)
            res.add(f"hue {variant} vs exact {ref} (2^24 colours)", max_err=round(e["max_deg"], 3),
                    mean_err=round(e["mean_deg"], 3), unit="deg")
    res.notes.append("kender-paper = the table printed in the ChipVision2 paper (divides by MAX and mirrors the "
                     "G=MAX, R>B "
                     "half-sector); hexcone = the consistent table, the default")

    # ---- timing on a 640x480 frame
    cam = FieldCamera(x=-1.0, y=-1.6, yaw=0.15, pitch=0.5, height=0.6)
    sc = render_field(cam, ball_xy=(0.5, -1.3), seed=1)
    rgb = sc.left
    table = ColourTable()
    from stereoslam.robocup.programs import RoboCupConfig

    cfg = RoboCupConfig(table=table)
    ball_lines(rgb, cfg)  # compile
    rep = ctx.n_repeat
    t_seg = time_call(lambda: segment_colours(rgb, table), repeat=rep)
    cls = segment_colours(rgb, table)
    t_maj = time_call(lambda: majority_filter(cls), repeat=rep)
    mcls = majority_filter(cls)
    t_ball = time_call(lambda: find_ball(mcls, 4), repeat=rep)
    t_lines = time_call(lambda: find_lines(mcls, 1, 5), repeat=rep)
    t_all = time_call(lambda: ball_lines(rgb, cfg), repeat=rep)
    lut_h = np.zeros(256, np.uint8)
    lut_h[np.arange(256)] = table.hue_lut()[np.minimum((np.arange(256) * 252) // 256, 251)]
    t_cv = time_call(lambda: _opencv_peer(rgb, lut_h), repeat=rep)
    t_exact = time_call(lambda: rgb_to_hsi_exact(rgb), repeat=rep)
    t_int = time_call(lambda: K.hue_intensity(rgb, K.HUE_HEXCONE), repeat=rep)
    def tm(t):
        return {"median_ms": round(t.median_ms, 3), "iqr_ms": round(t.spread_ms, 3)}

    res.add("640x480 HSI+segmentation", **tm(t_seg))
    res.add("640x480 majority 3x3", **tm(t_maj))
    res.add("640x480 ball finder", **tm(t_ball))
    res.add("640x480 Linealyzer", **tm(t_lines))
    res.add("640x480 ball-lines program, all stages (target 10 ms)", **tm(t_all))
    res.add("peer: OpenCV HSV+LUT+median+CC+HoughLinesP", **tm(t_cv))
    res.add("integer hue+I kernel", **tm(t_int))
    res.add("peer: exact HSI eq. 1-3 (numpy float)", **tm(t_exact))
    res.ratios["ball-lines / OpenCV peer (time)"] = round(t_all.median_ms / t_cv.median_ms, 3)
    res.ratios["ball-lines / 33.3 ms (paper 30 Hz budget)"] = round(t_all.median_ms / 33.3, 3)
    res.ratios["integer hue / exact HSI (time)"] = round(t_int.median_ms / t_exact.median_ms, 3)

    # ---- accuracy on synthetic fields
    dists = [1.0, 2.5, 4.0] if ctx.quick else [1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    errs_c, errs_z = [], []
    for i, d in enumerate(dists):
        cam = FieldCamera(x=-1.0, y=0.0, yaw=0.05, pitch=0.2, height=0.45)
        s = render_field(cam, ball_xy=(-1.0 + d, 0.3 * ((-1) ** i)), seed=100 + i)
        r = stereo_transitions(s.left, s.right, focal_px=cam.focal_px, baseline_m=cam.baseline)
        ec = float(np.hypot(r.ball.centre[0] - s.ball_uv[0], r.ball.centre[1] - s.ball_uv[1]))
        ez = float(100 * abs(r.ball_depth_m / s.ball_cam[2] - 1))
        errs_c.append(ec)
        errs_z.append(ez)
        res.add(f"ball at {d:.1f} m (Z {float(s.ball_cam[2]):.2f} m, d {r.ball_disparity:.1f} px)",
                centre_err_px=round(ec, 3), depth_err_pct=round(ez, 3))
    scenes = [(FieldCamera(x=-1.5, y=-1.0, yaw=0.0, pitch=0.45, height=0.6), (0.0, -0.7)),
              (FieldCamera(x=-1.0, y=-1.6, yaw=0.15, pitch=0.5, height=0.6), (0.5, -1.3)),
              (FieldCamera(x=1.6, y=-1.0, yaw=0.0, pitch=0.5, height=0.6), (3.1, -0.7)),
              (FieldCamera(x=-2.0, y=0.5, yaw=-0.1, pitch=0.4, height=0.6), (-0.5, 0.8))]
    line_errs, n_missed = [], 0
    for k, (cam, ball) in enumerate(scenes[:2] if ctx.quick else scenes):
        s = render_field(cam, ball_xy=ball, seed=k)
        r = ball_lines(s.left)
        for st, en in s.lines_uv:
            rows = en[1] - st[1]
            if rows < 24 or abs(en[0] - st[0]) > 2.5 * rows:
                continue
            e = [max(np.abs(a - st).max(), np.abs(b - en).max()) for a, b in zip(r.lines.start_uv, r.lines.end_uv,
                                                                             strict=True)]
            if e and min(e) <= 10:
                line_errs.append(float(min(e)))
            else:
                n_missed += 1
    res.add(f"line endpoints ({len(line_errs)} lines >= 24 rows, {n_missed} missed)", max_err=round(max(line_errs), 3),
            mean_err=round(float(np.mean(line_errs)), 3), unit="px")
    res.ratios["max ball centre error / 2 px target"] = round(max(errs_c) / 2.0, 3)
    res.ratios["max ball depth error / 5 % target"] = round(max(errs_z) / 5.0, 3)
    res.ratios["max line endpoint error / 3 px target"] = round(max(line_errs) / 3.0, 3)
    return res
