"""``stereoslam batch`` on a real Dask ``LocalCluster`` of worker processes on loopback (no mocks):
results equal the normal functions run one by one, a killed worker or a killed client loses
nothing and counts nothing twice, a failing task is one failed row, and the report ranks the cells."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from stereoslam.batch.run import LOCAL_DASK_CONFIG, chunk_sizes, local_cluster, run_batch
from stereoslam.batch.spec import load_spec
from stereoslam.cli.main import main
from stereoslam.errors import ConfigError
from stereoslam.io.sources import open_source
from stereoslam.stereo import make_config
from stereoslam.stereo.dataset_eval import FIGURES, StereoScene, evaluate_scenes, find_scenes, mean_rows

#: columns that hold times, places and clocks, not results
TIMES = {"ms", "seconds", "worker", "finished"}
#: 8 tasks of about 0.3 s on one core (rendering 3 frames of a seed, then the matcher)
SIM_SPEC = ('sources = ["sim:room?frames=3&size=128x96&seed={0..3}"]\ntask = "stereo-eval"\n'
            '[grid]\nmethod = ["sad", "census"]\nmax_disparity = [24]\n')


@pytest.fixture(scope="module")
def cluster():
    """Two worker processes, started the way the command starts them (one numba thread each)."""
    from distributed import Client

    with local_cluster(2, dashboard_address=":0") as c, Client(c) as client:
        yield c, client


def _rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as fh:
        return [r for r in csv.DictReader(fh) if None not in r.values()]  # not a line cut by a kill


def _results(rows: list[dict]) -> dict:
    """Task id -> the row without its time columns."""
    return {r["task_id"]: {k: v for k, v in r.items() if k not in TIMES} for r in rows}


def _spec(folder: Path, text: str) -> Path:
    path = folder / "spec.toml"
    path.write_text(text)
    return path


def test_the_workers_run_one_numba_and_opencv_thread(cluster):
    def threads():
        import cv2
        import numba

        return numba.get_num_threads(), cv2.getNumThreads(), os.environ["OMP_NUM_THREADS"]

    _, client = cluster
    assert list(client.run(threads).values()) == [(1, 1, "1")] * 2


def test_a_local_cluster_leaves_the_environment_of_its_process_as_it_was(monkeypatch):
    # a nanny writes its pre-spawn environment (NUMBA_NUM_THREADS=1 ...) into this process's
    # os.environ and leaves it there: the next numba compilation here then raised "Cannot set
    # NUMBA_NUM_THREADS to a different value once the threads have been launched"
    from stereoslam.batch.run import MALLOC_ENV, WORKER_ENV

    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    keys = (*WORKER_ENV, *MALLOC_ENV)
    before = {k: os.environ.get(k) for k in keys}
    with local_cluster(1, dashboard_address=":0"):
        during = {k: os.environ.get(k) for k in keys}
    assert during == before
    assert {k: os.environ.get(k) for k in keys} == before
    assert before["NUMBA_NUM_THREADS"] is None and before["OMP_NUM_THREADS"] == "7"


#: a main module that imports numba before it starts the cluster, as the ``stereoslam`` command
#: does: a spawned worker imports it again first
NUMBA_FIRST_MAIN = """import numba
from distributed import Client
from stereoslam.batch.run import local_cluster

def threads():
    import numba
    return numba.config.NUMBA_NUM_THREADS, numba.get_num_threads()

if __name__ == "__main__":
    with local_cluster(1, dashboard_address=":0") as c, Client(c) as client:
        print(list(client.run(threads).values())[0], client.submit(threads, pure=False).result())
"""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="numba's default is 1 thread on one core")
def test_the_workers_run_one_numba_thread_even_where_the_main_module_imported_numba(tmp_path):
    # numba's default is one thread per core: what a worker got when the one-thread setting came
    # only after its start (Dask's ``env``) and its first import of the main module imported numba
    script = tmp_path / "numba_first.py"
    script.write_text(NUMBA_FIRST_MAIN)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    out = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split("\n")[0] == "(1, 1) (1, 1)"


def test_the_local_cluster_runs_with_dasks_background_work_quieted(cluster):
    def settings():
        import dask

        return {k: dask.config.get(k) for k in LOCAL_DASK_CONFIG}

    _, client = cluster
    assert list(client.run(settings).values()) == [LOCAL_DASK_CONFIG] * 2  # handed to each worker process
    assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.WORKER_SATURATION) == 2.0


def test_results_equal_the_functions_run_one_by_one(cluster, tmp_path, capsys, write_scene):
    c, _ = cluster
    for i, name in enumerate(("cones", "teddy", "venus")):
        write_scene(tmp_path / "mb" / name, seed=i)
    write_scene(tmp_path / "mb" / "zbroken", seed=9)
    (tmp_path / "mb" / "zbroken" / "im1.png").write_bytes(b"not a png")  # found, but fails on the worker
    sim = "sim:room?frames=2&size=96x72&seed=5"
    spec = load_spec(_spec(tmp_path, f'sources = ["mb/*", "{sim}"]\ntask = "stereo-eval"\n'
                                     '[grid]\nmethod = ["sad", "census"]\nmax_disparity = [16, 24]\n'))
    out = tmp_path / "out"
    summary = run_batch(spec, out, scheduler=c.scheduler_address)
    assert (summary.total, summary.ok, summary.failed) == (20, 16, 4)

    rows = _rows(out)
    metrics = spec.kind.metric_names
    assert list(rows[0]) == ["source", "method", "max_disparity", "status", "error", *metrics, "task_id", "seconds",
                             "worker", "finished"]
    assert sorted(r["task_id"] for r in rows) == sorted(t.id for t in spec.tasks)
    pairs = list(open_source(sim))
    sim_scenes = [StereoScene(f"{i}", p.left, p.right, {"all": (p.gt.disparity, None),
                                                         "nonocc": (p.gt.disparity, p.gt.extra["nonocc"])})
                  for i, p in enumerate(pairs)]
    by_id = {r["task_id"]: r for r in rows}
    for t in spec.tasks:
        row = by_id[t.id]
        method, dmax = t.params["method"], t.params["max_disparity"]
        assert (row["source"], row["method"], row["max_disparity"]) == (t.source, method, str(dmax))
        if t.source.endswith("zbroken"):
            assert row["status"] == "failed" and row["error"].startswith("cannot read image")
            assert all(row[m] == "" for m in metrics)
            continue
        scenes = find_scenes(t.source) if t.scene is not None else sim_scenes
        means = mean_rows(evaluate_scenes(scenes, method, make_config(method), dmax))
        expected = {k: means[0][k] for k in FIGURES if k != "ms"}
        expected |= {f"nonocc_{k}": means[1][k] for k in FIGURES if k != "ms"}
        assert row["status"] == "ok" and row["error"] == "" and int(row["n_pairs"]) == len(list(scenes))
        assert {k: float(row[k]) for k in expected} == expected  # integer matchers: exactly equal
        record = json.loads((out / "runs" / t.id / "metrics.json").read_text())
        assert record["batch"]["task_id"] == t.id and record["raw_bad2.0"] == expected["raw_bad2.0"]
        assert len(json.dumps(record)) < 4096  # what came back through the scheduler: numbers only
        assert (out / "runs" / t.id / "eval.json").is_file()

    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["task_id"] for r in table] == [r["task_id"] for r in rows]
    assert [r["raw_bad2.0"] for r in table] == [float(r["raw_bad2.0"]) if r["raw_bad2.0"] else None for r in rows]
    assert {type(r["max_disparity"]) for r in table} == {int}

    # the report: mean, median and worst over the sources per matcher and cell, the best cell
    assert main(["batch", "report", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "best cell of sad" in printed and "best cell of census" in printed
    ok = [r for r in rows if r["status"] == "ok"]
    with open(out / "report.csv", newline="") as fh:
        report = [r for r in csv.DictReader(fh) if r["metric"] == "raw_bad2.0"]
    assert len(report) == 4
    for r in report:
        vals = [float(o["raw_bad2.0"]) for o in ok
                if (o["method"], o["max_disparity"]) == (r["group"], r["max_disparity"])]
        assert int(r["n"]) == len(vals) == 4
        assert (float(r["mean"]), float(r["median"]), float(r["worst"])) == (np.mean(vals), np.median(vals), max(vals))
    for method in ("sad", "census"):
        mine = [r for r in report if r["group"] == method]
        assert [r["best"] for r in mine] == [str(float(r["mean"]) == min(float(m["mean"]) for m in mine)) for r in mine]
    page = (out / "report.html").read_text()
    assert page.count("<img") == sum(b is not None for _, b in spec.kind.metrics)  # one plot per ranked metric
    assert "zbroken" in page  # the failed tasks are listed


@pytest.mark.parametrize("chunk", [1, 3, None])  # None: the guided sizes 2, 2, 1, 1, 1, 1
def test_killing_a_worker_mid_batch_loses_and_doubles_nothing(cluster, tmp_path, chunk):
    c, client = cluster
    spec = load_spec(_spec(tmp_path, SIM_SPEC))
    clean = run_batch(spec, tmp_path / "clean", scheduler=c.scheduler_address, chunk=1)
    assert clean.ok == 8
    killed = {}

    def kill_one(row, client):
        if killed:
            return
        busy = {w: ks for w, ks in client.processing().items() if ks}
        worker = sorted(busy)[0]
        pid = client.run(os.getpid, workers=[worker])[worker]
        os.kill(pid, signal.SIGKILL)
        killed["keys"], killed["pid"] = set(busy[worker]), pid
        killed["done"] = {p.name for p in (tmp_path / "out" / "runs").iterdir() if (p / "metrics.json").is_file()}

    summary = run_batch(spec, tmp_path / "out", scheduler=c.scheduler_address, on_row=kill_one, chunk=chunk)
    sizes = chunk_sizes(8, 2, chunk)
    assert (summary.chunk, summary.dask_tasks) == (max(sizes), len(sizes))
    assert killed["keys"]  # the dead worker was running a task
    rows = _rows(tmp_path / "out")
    assert sorted(r["task_id"] for r in rows) == sorted(t.id for t in spec.tasks)  # each once
    assert (summary.ok, summary.failed) == (8, 0)
    assert _results(rows) == _results(_rows(tmp_path / "clean"))
    ids = [t.id for t in spec.tasks]
    starts = [sum(sizes[:k]) for k in range(len(sizes))]
    chunks = {f"stereoslam-batch-{ids[i]}-{n}": ids[i:i + n] for i, n in zip(starts, sizes, strict=True)}
    held = {tid for k in killed["keys"] for tid in chunks[k]}
    assert held - killed["done"]  # the Dask task it held had cells still to run ...
    for r in rows:  # ... which were rerun elsewhere; only cells finished before the kill name the dead worker
        if r["worker"].endswith(f":{killed['pid']}"):
            assert r["task_id"] in killed["done"]
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next test


def test_killing_the_client_then_resume_redoes_nothing(cluster, tmp_path):
    c, _ = cluster
    path = _spec(tmp_path, SIM_SPEC)
    out = tmp_path / "out"
    with open(tmp_path / "client.log", "wb") as log, subprocess.Popen(
            [sys.executable, "-m", "stereoslam.cli.main", "batch", str(path), "-w", "2", "-o", str(out), "-q"],
            stdout=log, stderr=subprocess.STDOUT) as proc:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.csv").is_file() and len(_rows(out)) >= 2:
                break
            time.sleep(0.05)
        children = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGKILL)
    gone, alive = psutil.wait_procs(children, timeout=30)  # the workers die with their client
    for p in alive:
        p.kill()
    assert not alive
    before = {r["task_id"]: r for r in _rows(out)}
    runs = {p.name: (p / "metrics.json").stat().st_mtime_ns for p in (out / "runs").iterdir()
            if (p / "metrics.json").is_file()}
    assert 2 <= len(before) < 8 and set(before) <= set(runs)

    assert main(["batch", str(path), "-o", str(out), "--scheduler", c.scheduler_address]) == 2  # no --resume
    assert main(["batch", str(path), "-o", str(out), "--resume", "--scheduler", c.scheduler_address, "-q"]) == 0
    rows = _rows(out)
    spec = load_spec(path)
    assert sorted(r["task_id"] for r in rows) == sorted(t.id for t in spec.tasks)
    assert all(r["status"] == "ok" for r in rows)
    after = {r["task_id"]: r for r in rows}
    for tid, mtime in runs.items():  # finished before the kill: not run again, same row
        assert (out / "runs" / tid / "metrics.json").stat().st_mtime_ns == mtime
        assert after[tid]["finished"] == json.loads((out / "runs" / tid / "metrics.json").read_text())["batch"][
            "finished"]
    for tid in before:
        assert after[tid] == before[tid]
    workers = {f":{p.pid}" for p in children}
    assert all(not after[t]["worker"].endswith(tuple(workers)) for t in after if t not in runs)


def test_a_chunk_keeps_the_cells_an_earlier_attempt_finished(tmp_path, monkeypatch):
    from stereoslam.batch import tasks as task_module

    spec = load_spec(_spec(tmp_path, SIM_SPEC))
    runs = tmp_path / "runs"
    first = task_module.run_chunk(spec.tasks[:3], str(runs))
    assert [r["batch"]["task_id"] for r in first] == [t.id for t in spec.tasks[:3]]
    ran = []
    kind = task_module.task_kind("stereo-eval")

    def counting(task, out):
        ran.append(task.id)
        if task.id == spec.tasks[4].id:
            raise RuntimeError("disk full")  # not stereoslam's own: raised again for Dask's retries
        return kind.run(task, out)

    monkeypatch.setattr(task_module, "task_kind", lambda name: dataclasses.replace(kind, run=counting))
    with pytest.raises(RuntimeError, match="disk full"):
        task_module.run_chunk(spec.tasks[:6], str(runs))  # a retry of a longer chunk
    assert ran == [t.id for t in spec.tasks[3:6]]  # the 3 finished cells were kept, every other one tried
    assert task_module.complete_record(runs / spec.tasks[5].id, spec.tasks[5].id) is not None
    failed = task_module.read_record(runs / spec.tasks[4].id)["batch"]
    assert (failed["status"], failed["error"]) == ("failed", "RuntimeError: disk full")
    assert task_module.run_chunk(spec.tasks[:3], str(runs)) == first  # nothing to run again


def test_chunked_batch_equals_one_task_per_cell(cluster, tmp_path):
    c, _ = cluster
    spec = load_spec(_spec(tmp_path, SIM_SPEC))
    one = run_batch(spec, tmp_path / "one", scheduler=c.scheduler_address, chunk=1)
    three = run_batch(spec, tmp_path / "three", scheduler=c.scheduler_address, chunk=3)
    assert (one.chunk, three.chunk, one.ok, three.ok) == (1, 3, 8, 8)
    assert _results(_rows(tmp_path / "three")) == _results(_rows(tmp_path / "one"))
    with pytest.raises(ConfigError, match="chunk"):
        run_batch(spec, tmp_path / "zero", scheduler=c.scheduler_address, chunk=0)


def _raise_in_workers():
    """Make every cell raise an exception that is not stereoslam's (in this worker process)."""
    from stereoslam.batch import tasks

    def boom(task, runs_dir):
        raise RuntimeError(f"boom in {task.id}")

    tasks._run_task_saved = tasks.run_task
    tasks.run_task = boom


def _restore_in_workers():
    from stereoslam.batch import tasks

    tasks.run_task = tasks._run_task_saved


def test_a_dask_task_that_keeps_raising_is_failed_rows_with_its_one_line_error(cluster, tmp_path):
    """Retries spent, the chunk's Dask task ends in error: each of its cells is one failed row
    (the error's line), the batch goes on, and nothing is left running on the cluster."""
    import cloudpickle

    c, client = cluster
    spec = load_spec(_spec(tmp_path, SIM_SPEC))
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/
    client.run(_raise_in_workers)
    try:
        summary = run_batch(spec, tmp_path / "out", scheduler=c.scheduler_address, retries=1)
    finally:
        client.run(_restore_in_workers)
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    rows = _rows(tmp_path / "out")
    assert (summary.ok, summary.failed) == (0, 8)
    assert sorted(r["task_id"] for r in rows) == sorted(t.id for t in spec.tasks)
    for r in rows:
        assert r["status"] == "failed"
        assert r["error"].startswith("RuntimeError: boom in ") and "\n" not in r["error"]
    assert not [k for k in client.who_has() if str(k).startswith("stereoslam-batch-")]
