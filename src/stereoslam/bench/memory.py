"""Benchmark suite ``memory``: resident memory of long runs, ``stereoslam vo`` beside the
``features`` and ``disparity`` programs of ``stereoslam run``.

Each program runs in a fresh Python process over the same simulated frames (``sim:room`` at
160x120: 10,000 frames, 2,000 with ``--quick``), writing its usual files into a temporary folder,
and its resident set size (RSS) is sampled every 500 frames. The figure is the least-squares
slope of RSS over the samples from frame 1000 on, in MB (10^6 bytes) per 1000 frames: a run whose
memory grows with its length shows it there, whatever its start-up cost. The target for ``vo``
is at most 20 MB per 1000 frames; the ``features`` program, whose frames leave nothing behind,
is the peer. RSS comes from psutil where installed, else ``/proc/self/statm``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult
from stereoslam.errors import StereoSLAMError
from stereoslam.io.jsonfile import dumps_json

SPEC = "sim:room?frames={n}&size=160x120"
PROGRAMS = ("vo", "features", "disparity")
EVERY = 500  # frames between RSS samples
FROM_FRAME = 1000  # the slope is fitted from here on, past the start-up
TARGET_MB_PER_1000 = 20.0


def rss_mb() -> float:
    """Resident set size of this process in MB (10^6 bytes).

    Returns
    -------
    float
        From psutil where installed, else ``/proc/self/statm``; where neither exists, the peak
        RSS of ``resource.getrusage`` (an upper bound of the current one).
    """
    try:
        import psutil

        return psutil.Process().memory_info().rss / 1e6
    except ImportError:
        pass
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return peak_rss_mb()


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far, MB (``resource.getrusage``; kB on Linux).

    Returns
    -------
    float
    """
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6


def _measure(program: str, frames: int, out_dir: str) -> None:
    """Run one program over ``frames`` frames into ``out_dir``, printing a JSON line
    ``{"frame", "rss_mb"}`` every :data:`EVERY` frames and ``{"peak_rss_mb", "seconds"}`` once its
    outputs are written (the child process of :func:`run`)."""
    done = [0]
    t0 = time.perf_counter()

    def tick():
        done[0] += 1
        if done[0] % EVERY == 0:
            print(dumps_json({"frame": done[0], "rss_mb": round(rss_mb(), 2)}, indent=None), flush=True)

    spec = SPEC.format(n=frames)
    if program == "vo":
        from stereoslam.pipeline.runs.vo import run_vo_to_dir

        run_vo_to_dir(spec, None, out_dir, progress=lambda _o: tick())
    else:
        from stereoslam.pipeline.runs.pipeline import run_pipeline

        run_pipeline(source=spec, program=program, out_dir=out_dir, on_frame=lambda _rec: tick())
    summary = {"peak_rss_mb": round(peak_rss_mb(), 2), "seconds": round(time.perf_counter() - t0, 1)}
    print(dumps_json(summary, indent=None), flush=True)


def growth_per_1000(frames, rss) -> float:
    """Least-squares slope of RSS over frames from :data:`FROM_FRAME` on.

    Parameters
    ----------
    frames : (N,) array_like
        Frame numbers of the samples.
    rss : (N,) array_like
        RSS at those frames, MB.

    Returns
    -------
    float
        MB per 1000 frames; NaN with fewer than two samples from :data:`FROM_FRAME` on.
    """
    f, r = np.asarray(frames, np.float64), np.asarray(rss, np.float64)
    keep = f >= FROM_FRAME
    if keep.sum() < 2:
        return float("nan")
    return float(np.polyfit(f[keep], r[keep], 1)[0] * 1000.0)


def _child(program: str, frames: int, out_dir: str) -> tuple[list, dict]:
    code = f"from stereoslam.bench.memory import _measure; _measure({program!r}, {frames}, {out_dir!r})"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise StereoSLAMError(f"the {program} run of bench memory failed (exit {proc.returncode}): {tail}")
    lines = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return [ln for ln in lines if "frame" in ln], next(ln for ln in lines if "peak_rss_mb" in ln)


def run(ctx: BenchContext) -> SuiteResult:
    result = SuiteResult("memory")
    frames = 2000 if ctx.quick else 10000
    slopes = {}
    for program in PROGRAMS:
        with tempfile.TemporaryDirectory() as tmp:
            samples, end = _child(program, frames, tmp)
        f = [s["frame"] for s in samples]
        r = [s["rss_mb"] for s in samples]
        slopes[program] = growth_per_1000(f, r)
        at = dict(zip(f, r, strict=True))
        metrics = {"frames": frames, f"rss_at_{FROM_FRAME}_mb": at.get(FROM_FRAME), "rss_last_sample_mb": r[-1],
                   "growth_mb_per_1000_frames": round(slopes[program], 2),
                   "peak_rss_mb": end["peak_rss_mb"], "seconds": end["seconds"]}
        if program == "vo":
            metrics["target_met"] = "yes" if slopes[program] <= TARGET_MB_PER_1000 else "no"
        result.add(f"{program} 160x120" + (" (peer)" if program == "features" else ""), **metrics)
        result.notes.append(f"{program}: RSS (MB) every {EVERY} frames: " + ", ".join(f"{v:g}" for v in r))
    result.ratios["vo growth - features growth (MB per 1000 frames)"] = round(slopes["vo"] - slopes["features"], 2)
    result.notes.append(
        f"growth: least-squares slope of RSS from frame {FROM_FRAME} on, MB (10^6 bytes) per 1000 frames; "
        f"target for vo: at most {TARGET_MB_PER_1000:g}. vo is `stereoslam vo`, the others "
        "`stereoslam run --program NAME`, each in a fresh process writing its usual files into a "
        "temporary folder. peak_rss: the whole run's peak, writing its outputs included (vo builds its "
        "point cloud once at the end, from the retired keyframes' points spilled to a temporary file)."
    )
    return result
