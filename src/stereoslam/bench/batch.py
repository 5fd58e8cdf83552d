"""Benchmark suite ``batch``: ``stereoslam batch`` on a Dask ``LocalCluster`` of 1 and of 2 workers.

The batch: ``sgm`` and ``census`` (their default configs, each scene's own disparity bound) on
every Middlebury scene of ``../shared/data/real`` (10 scenes, 20 tasks); where that folder is
absent, on 16 simulated scenes (``sim:room?frames=1&seed={0..15}``, 32 tasks). ``--quick``
takes 3 scenes (4 simulated).

The peer, in this process: the same tasks one by one (:func:`~stereoslam.batch.tasks.run_task`,
what each Dask task calls for each of its cells, with numba on one thread as a worker has it). The
runs (serial, 1 worker, 2 workers, and 2 workers with one Dask task per cell instead of the default
guided chunks of :func:`~stereoslam.batch.run.chunk_sizes`) are interleaved round by round, after one
untimed round. Each round starts its clusters one at a time (an idle second cluster beside the
measured one slowed its tasks by 20-30 %) and warms every worker untimed with every cell, run in
its task thread (the pool's processes alike), so that the kernels are loaded and the matchers'
per-thread scratch buffers have their largest size, as in a long batch; a Dask run is timed
from the first task submitted to the last result. Also run: the same cells on a plain
``multiprocessing`` pool of 2 processes, this machine's ceiling at the time.
Reported: the median wall time of each, the speedup of 2 workers over 1, and Dask's overhead per
cell: the 1-worker wall time beyond the cells' own time on the worker, against a cell's mean time.
Each run's results must equal the serial ones (``same_results``), times aside.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult
from stereoslam.bench.stereo import REAL_DATA


def _spec_text(quick: bool) -> tuple[str, str]:
    """The batch spec and the name of its data."""
    scenes = sorted(p for p in REAL_DATA.glob("middlebury*/*") if (p / "im0.png").is_file())
    if scenes:
        chosen = scenes[:3] if quick else scenes
        sources = ", ".join(f'"{p.as_posix()}"' for p in chosen)
        what = f"{len(chosen)} Middlebury scenes of {REAL_DATA.name}/"
    else:
        sources = f'"sim:room?frames=1&size=320x240&seed={{0..{3 if quick else 15}}}"'
        what = f"{4 if quick else 16} simulated scenes ({REAL_DATA} is absent)"
    return f'sources = [{sources}]\ntask = "stereo-eval"\n[grid]\nmethod = ["sgm", "census"]\n', what


def _records(runs: Path) -> dict:
    """Task id -> its ``metrics.json``."""
    return {p.name: json.loads((p / "metrics.json").read_text()) for p in runs.iterdir()}


def _results(runs: Path) -> dict:
    """Task id -> its ``metrics.json`` without the times (``ms``, and where and when it ran)."""
    return {i: {k: v for k, v in r.items() if k not in ("ms", "batch")} | {"status": r["batch"]["status"]}
            for i, r in _records(runs).items()}


def _warm(tasks, runs_dir: str) -> None:
    """Run ``tasks`` once in this worker (its own folder), so that its numba kernels are loaded
    and its scratch buffers sized."""
    from stereoslam.batch.tasks import run_task

    for t in tasks:
        run_task(t, str(Path(runs_dir) / str(os.getpid())))


def _run_one(args) -> None:
    from stereoslam.batch.tasks import run_task

    run_task(*args)


@contextmanager
def _process_pool(n: int):
    """A plain ``multiprocessing`` pool of ``n`` spawned processes with the workers' environment:
    the ceiling a process-parallel run reaches on this machine at this moment."""
    from multiprocessing import get_context

    from stereoslam.batch.run import MALLOC_ENV, WORKER_ENV

    env = {**WORKER_ENV, **MALLOC_ENV}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # read by the children as they start
    try:
        pool = get_context("spawn").Pool(n)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    with pool:
        yield pool


def _median(xs) -> float:
    return float(np.median(xs))


def run(ctx: BenchContext) -> SuiteResult:
    import numba
    from distributed import Client

    from stereoslam.batch.run import largest_first, local_cluster, run_batch
    from stereoslam.batch.spec import load_spec
    from stereoslam.batch.tasks import run_task

    result = SuiteResult("batch")
    repeat = 1 if ctx.quick else max(5, ctx.n_repeat)  # rounds: the median of 7 by default
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        text, what = _spec_text(ctx.quick)
        (tmp / "spec.toml").write_text(text)
        spec = load_spec(tmp / "spec.toml")
        n = len(spec.tasks)
        # every cell once: the kernels loaded and the matchers' scratch buffers at their largest,
        # so that each run is timed in the steady state of a long batch, as the serial loop is
        warm = spec.tasks
        outs = {0: [], 1: [], 2: [], "2c1": []}
        walls = {0: [], 1: [], 2: [], "2c1": [], "pool2": []}
        task_s = {1: [], 2: [], "2c1": []}
        chunks = {}
        starts = {1: [], 2: []}

        def serial():
            outs[0].append(tmp / f"serial{len(outs[0])}")
            t0 = time.perf_counter()
            for t in spec.tasks:
                run_task(t, str(outs[0][-1] / "runs"))
            walls[0].append(time.perf_counter() - t0)

        def batch(cluster, workers, chunk=None):
            case = workers if chunk is None else f"{workers}c{chunk}"
            outs[case].append(tmp / f"w{case}-{len(outs[case])}")
            summary = run_batch(spec, outs[case][-1], scheduler=cluster.scheduler_address, chunk=chunk)
            chunks[case] = (summary.chunk, summary.dask_tasks)
            walls[case].append(summary.seconds)  # first task submitted to last result
            task_s[case].append(sum(r["batch"]["seconds"] for r in _records(outs[case][-1] / "runs").values()))

        threads = numba.get_num_threads()
        numba.set_num_threads(1)  # as on a worker
        try:
            for r in range(repeat + 1):  # interleaved, so that the load of a shared machine hits all three alike
                serial()
                for workers, cases in ((1, (None,)), (2, (None, 1))):
                    # one cluster at a time: an idle second cluster beside it slowed the tasks by 20-30 %
                    t0 = time.perf_counter()
                    with local_cluster(workers, dashboard_address=":0") as cluster, Client(cluster) as client:
                        starts[workers].append(time.perf_counter() - t0)
                        # untimed, in each worker's task thread (its scratch buffers are per thread)
                        client.gather([client.submit(_warm, warm, str(tmp / "warm"), workers=[a], pure=False)
                                       for a in client.scheduler_info()["workers"]])
                        for chunk in cases:
                            batch(cluster, workers, chunk)
                with _process_pool(2) as pool:  # the peer: the same cells on a plain pool of 2 processes
                    pool.starmap(_warm, [(warm, str(tmp / "warm"))] * 2, chunksize=1)
                    t0 = time.perf_counter()
                    # in the order the batch submits them (largest first where the sizes are known)
                    pool.map(_run_one, [(t, str(tmp / f"pool-{r}" / "runs")) for t in largest_first(spec.tasks)],
                             chunksize=1)
                    walls["pool2"].append(time.perf_counter() - t0)
                if r == 0:  # the untimed round: numba kernels loaded in every process
                    for v in (*walls.values(), *task_s.values()):
                        v.clear()
        finally:
            numba.set_num_threads(threads)
        reference = _results(outs[0][0] / "runs")
        pool_same = _results(tmp / f"pool-{repeat}" / "runs") == reference
        for case, name in ((0, "serial: one process, one thread"), (1, "dask LocalCluster: 1 worker"),
                           (2, "dask LocalCluster: 2 workers"),
                           ("2c1", "dask LocalCluster: 2 workers, one Dask task per cell")):
            workers = int(str(case)[0])
            extra = {} if workers == 0 else {"largest_chunk": chunks[case][0], "dask_tasks": chunks[case][1],
                                             "cluster_start_s": round(_median(starts[workers]), 2)}
            result.add(name, tasks=n, workers=max(workers, 1), wall_s=round(_median(walls[case]), 3),
                       min_s=round(min(walls[case]), 3), max_s=round(max(walls[case]), 3),
                       per_task_ms=round(1e3 * _median(walls[case]) / n, 1),
                       same_results=all(_results(o / "runs") == reference for o in outs[case]), **extra)
        result.add("peer: multiprocessing pool of 2 processes (no scheduler)", tasks=n, workers=2,
                   wall_s=round(_median(walls["pool2"]), 3), min_s=round(min(walls["pool2"]), 3),
                   max_s=round(max(walls["pool2"]), 3), per_task_ms=round(1e3 * _median(walls["pool2"]) / n, 1),
                   same_results=pool_same)
    serial_s, one_s, two_s, two_c1_s, pool_s = (_median(walls[w]) for w in (0, 1, 2, "2c1", "pool2"))
    # what Dask adds to a cell: the 1-worker batch's wall time beyond the cells' own time on the worker
    dask_ms = 1e3 * _median([w - t for w, t in zip(walls[1], task_s[1], strict=True)]) / n
    result.ratios = {
        "speedup, 2 workers / 1 worker (target >= 1.7)": round(one_s / two_s, 3),
        "speedup, 2 workers / serial": round(serial_s / two_s, 3),
        "peer: speedup of a plain process pool of 2 / serial (this machine's ceiling in this run)":
            round(serial_s / pool_s, 3),
        "2 workers / the process pool of 2 (1 = as fast as the plain pool)": round(two_s / pool_s, 3),
        "speedup, 2 workers with one Dask task per cell / 1 worker": round(one_s / two_c1_s, 3),
        "dask 1 worker / serial": round(one_s / serial_s, 3),
        "dask per-task overhead, ms (1 worker: wall - the tasks' time on the worker)": round(dask_ms, 2),
        "dask per-task overhead, % of a task (target <= 5)": round(100 * dask_ms / (1e3 * serial_s / n), 2),
        "1-worker batch beyond the serial loop, ms per task": round(1e3 * (one_s - serial_s) / n, 2),
    }
    result.notes += [
        f"{n} tasks: sgm and census (default configs, disparity bound per scene) on {what}; a task reads its "
        "scene, matches it (after a warm-up call on 64 rows), evaluates it and writes its run folder.",
        f"Wall times: median (min, max) of {repeat} rounds of the runs, interleaved, after one untimed round; "
        "each round starts its 1-worker and 2-worker clusters one after the other (never two at once) and "
        "warms their workers untimed with every cell in their task threads; a Dask run is timed from the first "
        "task submitted to the last result "
        "(connecting to the running cluster and writing results.parquet aside). The serial peer runs numba on"
        " one thread, as a worker does. Cells travel in guided chunks (each takes 1/(2 x threads) of the cells "
        "left: largest_chunk first, single cells last, dask_tasks in all), so that Dask's few milliseconds of "
        "scheduling and hand-over per task are shared by the cells of a chunk while the workers end together.",
        f"This machine has {result.machine.get('cpu_count')} cores shared with other jobs (1-minute load average "
        f"{load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end): the speedup is what they left to the "
        "benchmark while it ran.",
    ]
    return result
