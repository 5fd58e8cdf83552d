"""``stereoslam demo``: the room experiment of Kalomiros and Lygouras end to end on the built-in data.

1. The simulated 5.5 x 4.2 m room, the robot driving an almost circular path at 0.15 m/s for two
   rounds; Prewitt AND-corners, SAD (and ML-DP) disparity, the left-right feature check, FastSLAM
   with 10 particles on the resulting (u, v, d) stream and the simulator's wheel odometry.
2. Semi-dense direct visual odometry (Boikos and Bouganis, "Semi-Dense SLAM on an FPGA SoC") on
   the same frames.
3. Every dense method on the Middlebury Motorcycle pair against its ground truth.

Everything goes to ``runs/demo-<time>/``: ``report.html`` (self-contained), the map-and-path
figure, disparity images, TUM trajectories, ``metrics.json``; ``stereoslam demo`` prints a summary
table of the returned metrics.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path

import numpy as np

from stereoslam._validate import check_output_dir
from stereoslam.errors import ConfigError
from stereoslam.io.jsonfile import write_json
from stereoslam.stereo.methods import METHODS as DENSE_METHODS  # every dense method of the matcher table

#: calls per dense method on Motorcycle; the report gives their median time
TIMING_REPEATS = 5


@dataclass(frozen=True)
class DemoConfig:
    """What the demo runs.

    Attributes
    ----------
    size : str
        Simulated image size ``WxH``.
    rounds : int
        Rounds of the almost circular path (Kalomiros and Lygouras: one or two).
    rate_hz : float
        Frame rate of the simulated camera.
    particles : int
        FastSLAM particles (Kalomiros and Lygouras: ten give acceptable maps).
    max_frames : int or None
        Cut the sequence short (the quick demo and tests).
    motorcycle : bool
        Run the dense methods on Motorcycle.
    seed : int
    """

    size: str = "320x240"
    rounds: int = 2
    rate_hz: float = 5.0
    particles: int = 10
    max_frames: int | None = None
    motorcycle: bool = True
    seed: int = 0

    def __post_init__(self):
        if self.rounds < 1 or self.particles < 1 or self.rate_hz <= 0:
            raise ConfigError(f"rounds, particles and rate_hz must be positive; got {self.rounds}, "
                              f"{self.particles}, {self.rate_hz}")
        if self.max_frames is not None and self.max_frames < 2:
            raise ConfigError(f"max_frames must be >= 2; got {self.max_frames}")

    @property
    def room_spec(self) -> str:
        spec = f"sim:room?size={self.size}&path=circle&rounds={self.rounds}&rate={self.rate_hz}&seed={self.seed}"
        return spec + (f"&frames={self.max_frames}" if self.max_frames else "")


QUICK = DemoConfig(size="320x240", rounds=1, rate_hz=5.0, max_frames=40, motorcycle=True)


def _ate(T_est, T_ref) -> dict:
    """ATE (Umeyama-aligned, no scale: stereo is metric) and RPE against the true poses."""
    from stereoslam.geometry.trajectory import trajectory_error

    ok = np.isfinite(T_est).all(axis=(1, 2))
    if ok.sum() < 3:
        return {"ate_rmse_cm": float("nan"), "ate_pct_of_path": float("nan"), "frames_tracked": int(ok.sum())}
    e = trajectory_error(T_est, T_ref)
    return {"ate_rmse_cm": round(100 * e.ate_rmse_m, 2), "ate_pct_of_path": round(e.ate_percent, 3),
            "path_m": round(e.path_length_m, 2), "rpe_cm_per_frame": round(100 * e.rpe_trans_rmse_m, 3),
            "frames_tracked": int(ok.sum())}


def _program(cfg: DemoConfig, disparity: str):
    from stereoslam.pipeline.programs import Program

    return Program(
        f"fastslam-{disparity}", f"Kalomiros & Lygouras chain with {disparity} disparity",
        (("features", {"detector": "prewitt"}), ("disparity", {"method": disparity, "max_disparity": 48}),
         ("consistency", {}), ("fastslam", {"particles": cfg.particles}), ("write_trajectory", {}),
         ("write_disparity", {"every": 25})),
    )


def _run_program(program, source_spec: str, out: Path, keep_frames=(), progress=None):
    from stereoslam.io.sources import open_source
    from stereoslam.pipeline.config import PipelineConfig
    from stereoslam.pipeline.runner import Pipeline

    cfg = PipelineConfig(source=source_spec, program=program.name, programs={program.name: program})
    pipe = Pipeline(cfg)
    kept = {}

    def on_frame(rec):
        if rec.index in keep_frames:
            kept[rec.index] = {k: rec.get(k) for k in ("left", "right", "features_left", "consistent", "disparity",
                                                          "gt")}

    summary = pipe.run(open_source(source_spec), out, on_frame=on_frame, progress=progress)
    if summary.interrupted:  # its folder is valid; the demo stops there
        raise KeyboardInterrupt
    return pipe, summary, kept


def _read_gt(out: Path):
    from stereoslam.io.tum import read_tum

    return read_tum(out / "groundtruth.tum")


def run_demo(out_dir=None, config: DemoConfig | None = None, progress=None) -> dict:
    """Run the whole demo and write its folder (see the module docstring).

    Parameters
    ----------
    out_dir : str or Path, optional
        Output folder; by default ``runs/demo-<time>/``.
    config : DemoConfig, optional
        By default :class:`DemoConfig` ``()`` (the full demo); :data:`QUICK` is the short one.
    progress : callable, optional
        Called as ``progress(done, total)`` after each step: a frame of each of the three room runs,
        then a dense method on Motorcycle (``total`` is known from the start).

    Returns
    -------
    dict
        The metrics, also written to ``metrics.json``.

    Raises
    ------
    InputError
        ``out_dir`` cannot be written (a file, under a file, no permission), checked first, or
        another run holds it.
    KeyboardInterrupt
        SIGINT or SIGTERM stopped the demo (the folders of the runs it finished, and of the one
        it stopped at a frame boundary, are valid).
    """
    out = Path(out_dir) if out_dir else Path("runs") / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    check_output_dir(out, "out_dir")
    from stereoslam.io.commit import RunFolder

    with RunFolder(out):  # locked for the whole demo; SIGINT/SIGTERM stop the run in flight
        return _run_demo(out, config, progress)


def _run_demo(out: Path, config: DemoConfig | None, progress) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    from stereoslam.io.sources import open_source
    from stereoslam.pipeline.report import Report

    cfg = config or DemoConfig()
    n_room = len(open_source(cfg.room_spec))
    total = 3 * n_room + (len(DENSE_METHODS) if cfg.motorcycle else 0)

    def phase(start: int):  # the progress callback of a phase that begins after `start` steps
        return None if progress is None else (lambda done, _total=None: progress(start + done, total))

    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "demo_config.json", asdict(cfg))
    t_start = time.perf_counter()
    metrics: dict = {"config": asdict(cfg), "room_source": cfg.room_spec}
    report = Report("stereoslam demo: the room experiment of Kalomiros & Lygouras",
                    f"{datetime.now():%Y-%m-%d %H:%M} · {cfg.room_spec}")

    # 1. Kalomiros & Lygouras's chain, with SAD and with ML-DP disparity ----------------------
    from stereoslam.stereo.metrics import evaluate_disparity

    fast = {}
    sample = min(10, (cfg.max_frames or 10**9) - 1)  # the frame shown in the report
    for k, disp in enumerate(("sad", "mldp")):  # Prewitt corners + disparity + feature check + FastSLAM
        pipe, summary, kept = _run_program(_program(cfg, disp), cfg.room_spec, out / f"fastslam_{disp}",
                                           keep_frames=(sample,), progress=phase(k * n_room))
        res = next(s for s in pipe.programs[f"fastslam-{disp}"] if s.name == "fastslam").result
        _, T_gt = _read_gt(out / f"fastslam_{disp}")
        m = _ate(res.T_world_cam_mean, T_gt)
        m.update(ate_best_cm=_ate(res.T_world_cam_best, T_gt)["ate_rmse_cm"], landmarks=len(res.landmarks),
                 frames=summary.frames, fps=round(summary.fps, 1), updates_per_s=round(res.updates_per_s))
        rec = kept.get(sample)
        if rec is not None and rec["gt"] is not None:
            e = evaluate_disparity(rec["disparity"], rec["gt"].disparity, mask=rec["gt"].extra.get("nonocc"))
            m.update(room_bad1_pct=round(e.all["bad1.0"], 2), room_bad2_pct=round(e.all["bad2.0"], 2))
        fast[disp] = {"result": res, "T_gt": T_gt, "frame": rec}
        metrics[f"fastslam_{disp}"] = m
        metrics[f"timing_fastslam_{disp}"] = summary.timings

    # 2. semi-dense direct VO on the same frames -----------------------------------------------
    from stereoslam.pipeline.programs import Program

    vo_prog = Program("vo", "semi-dense direct VO", (("vo", {}), ("write_trajectory", {})))
    _, vo_summary, _ = _run_program(vo_prog, cfg.room_spec, out / "vo", progress=phase(2 * n_room))
    from stereoslam.io.tum import read_tum

    t_vo, T_vo = read_tum(out / "vo" / "trajectory.tum")
    t_gt, T_gt_vo = _read_gt(out / "vo")
    idx = np.searchsorted(t_gt, t_vo - 1e-6).clip(0, len(t_gt) - 1)
    metrics["vo"] = _ate(T_vo, T_gt_vo[idx]) | {"fps": round(vo_summary.fps, 1), "frames": vo_summary.frames}
    metrics["timing_vo"] = vo_summary.timings

    # 3. dense methods on Motorcycle -----------------------------------------------------------
    dense_rows, dense_maps = [], []
    if cfg.motorcycle:
        dense_rows, dense_maps = _motorcycle(out, phase(3 * n_room))
        metrics["motorcycle"] = dense_rows

    # figures and report -----------------------------------------------------------------------
    fig_path = out / "map_and_path.png"
    _map_figure(fast["mldp"]["result"], fast["mldp"]["T_gt"], T_vo, fig_path)
    report.heading("Map and path (Kalomiros & Lygouras, Fig. 5)")
    report.image(fig_path, "FastSLAM (10 particles, ML-DP disparity): landmarks as dots, estimated and true paths; "
                           "semi-dense VO path for comparison")
    report.heading("Trajectory accuracy against the simulator's exact poses")
    rows = [{"method": f"FastSLAM, {k} disparity", **metrics[f"fastslam_{k}"]} for k in fast]
    rows.append({"method": "semi-dense direct VO", **metrics["vo"]})
    report.table(rows)
    rec = fast["mldp"]["frame"]
    if rec is not None:
        report.heading(f"Room frame {sample}: corners, feature check and disparity")
        report.image(_overlay(rec), "left image: Prewitt corners (red) and those passing the left-right check (green)")
        for k in fast:
            if fast[k]["frame"] is not None:
                report.disparity(fast[k]["frame"]["disparity"], f"{k} disparity", vmin=0, vmax=48)
        if rec["gt"] is not None:
            report.disparity(rec["gt"].disparity, "true disparity", vmin=0, vmax=48)
    if dense_rows:
        report.heading("Dense methods on Middlebury Motorcycle (64 disparities, all GT pixels)")
        report.table(dense_rows)
        for name, disp in dense_maps:
            report.disparity(disp, name, vmin=0, vmax=64, width=370)
    report.heading("Per-stage timing (ms per frame)")
    for key in ("timing_fastslam_mldp", "timing_vo"):
        report.table(metrics[key], caption=key.replace("timing_", ""))
    metrics["seconds"] = round(time.perf_counter() - t_start, 1)
    report.text(f"The demo took {metrics['seconds']} s.")
    report.write(out / "report.html")
    metrics["report"] = str(out / "report.html")
    write_json(out / "metrics.json", metrics)
    return metrics


def _overlay(rec) -> np.ndarray:
    import cv2

    img = rec["left"]
    rgb = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB) if img.ndim == 2 else img.copy()
    for key, colour in (("features_left", (255, 40, 40)), ("consistent", (40, 255, 40))):
        f = rec.get(key)
        if f is None:
            continue
        for u, v in np.rint(f.uv).astype(int):
            cv2.drawMarker(rgb, (int(u), int(v)), colour, cv2.MARKER_CROSS, 7, 1)
    return rgb


def _map_figure(res, T_gt, T_vo, path: Path) -> None:
    from stereoslam.pipeline.runs.fastslam_outputs import plot_map_and_path

    fig = plot_map_and_path(res, (5.5, 4.2), T_gt, None, title="Kalomiros & Lygouras room: FastSLAM map and path")
    ax = fig.axes[0]
    ok = np.isfinite(T_vo).all(axis=(1, 2))
    ax.plot(T_vo[ok, 0, 3], T_vo[ok, 1, 3], "-", color="tab:purple", lw=1, label="semi-dense VO")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)


def _motorcycle(out: Path, progress=None):
    from stereoslam.io.colormap import write_disparity_png
    from stereoslam.io.commit import stop_requested
    from stereoslam.io.pfm import write_disparity
    from stereoslam.io.sources import open_source
    from stereoslam.stereo import compute_disparity, fill_holes_background
    from stereoslam.stereo.metrics import evaluate_disparity

    (pair,) = list(open_source("middlebury:motorcycle"))
    gt = pair.gt.disparity
    rows, maps = [], []
    for i, method in enumerate(DENSE_METHODS):
        if stop_requested():
            raise KeyboardInterrupt
        compute_disparity(pair.left, pair.right, method=method, max_disparity=64)  # compile / warm up
        times = []
        for _ in range(TIMING_REPEATS):  # the median: one call's time is at the mercy of other jobs
            t0 = time.perf_counter()
            d = compute_disparity(pair.left, pair.right, method=method, max_disparity=64)
            times.append((time.perf_counter() - t0) * 1e3)
        ms = float(np.median(times))
        raw = evaluate_disparity(d, gt)
        filled = evaluate_disparity(fill_holes_background(d), gt)
        rows.append({"method": method, "bad2_raw_pct": round(raw.all["bad2.0"], 2),
                     "bad2_filled_pct": round(filled.all["bad2.0"], 2), "density_pct": round(raw.all["density"], 1),
                     "avgerr_px": round(raw.valid["avgerr"], 2), "ms": round(ms, 1)})
        write_disparity(out / "motorcycle" / f"{method}.pfm", d)
        write_disparity_png(out / "motorcycle" / f"{method}.png", d, vmin=0, vmax=64)
        maps.append((f"{method}: bad-2 {raw.all['bad2.0']:.1f} % raw, {filled.all['bad2.0']:.1f} % filled, "
                     f"{ms:.0f} ms", d))
        if progress is not None:
            progress(i + 1)
    maps.append(("ground truth", gt))
    return rows, maps

