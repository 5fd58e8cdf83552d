"""Running a batch on Dask distributed, and the results table that is never lost.

``OUT`` holds:

* ``batch.json``: the spec, its grid and every task (id, source, parameters);
* ``runs/<id>/``: each task's folder, the usual files of what it ran plus ``task.json`` and
  ``metrics.json`` (:func:`~stereoslam.batch.tasks.run_task`); a folder without
  ``metrics.json`` is a partial run. Cells travel to the workers in chunks per Dask task,
  large ones first and single cells last (:func:`chunk_sizes`,
  :func:`~stereoslam.batch.tasks.run_chunk`), so that Dask's few milliseconds per task are
  shared while the workers still finish together; each cell still has its own folder and row;
* ``results.csv``: one row per finished task, appended by the client and flushed row by row;
  columns ``source``, one per grid key, ``status``, ``error``, the task's metrics, then
  ``task_id``, ``seconds`` (on the worker), ``worker`` (``host:pid``) and ``finished`` (UTC);
* ``results.parquet``: the same table with typed columns, written at the end (and when a
  batch is resumed).

A task is *complete* when its ``metrics.json`` is there, parses and says ``status: ok`` for the
same task id (it is written last and atomically, so it is never half a file). ``--resume`` keeps
the complete tasks, rewrites ``results.csv`` with exactly their rows (taken from their
``metrics.json``, so a row lost when the client died between a task's end and its row comes back
without rerunning the task) and runs the others again: partial, failed and never-started ones.

Dask reschedules the task of a worker that dies (up to ``distributed.scheduler.allowed-failures``
times, then the task fails with ``KilledWorker``); an exception other than stereoslam's own is
retried ``retries`` times. The client takes each task's result once and keys its rows by task id,
so no task is ever counted twice.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from itertools import accumulate, islice
from pathlib import Path

from stereoslam._validate import check_int
from stereoslam.batch.spec import BatchSpec
from stereoslam.batch.tasks import BatchTask, complete_record, cost_hint, one_line, run_chunk, task_record
from stereoslam.errors import InputError, require_extra
from stereoslam.io.jsonfile import dumps_json

#: environment of the local workers: one numba / OpenMP / BLAS / OpenCV thread each, so that N
#: worker processes use N cores (Dask's own pre-spawn settings cover OMP, MKL and OpenBLAS). It
#: must be in place before the worker process starts (Dask's pre-spawn environment): a spawned
#: worker first imports the parent's main module, and where that imports numba (the ``stereoslam``
#: command does), numba has read ``NUMBA_NUM_THREADS`` before Dask's ``env`` is applied, and each
#: worker ran numba and the SGM sweeps on 2 threads: 2 workers on 2 cores got in each other's way.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1", "OPENCV_FOR_THREADS_NUM": "1"}
#: glibc malloc of the local workers, set before they start. Dask's own pre-spawn setting
#: MALLOC_TRIM_THRESHOLD_=65536 (to give memory back to the OS) also freezes glibc's mmap threshold
#: at 128 KiB, so that every image-sized numpy temporary became a fresh mmap with its page faults:
#: a scene's evaluation ran 2-4x slower in a worker than in one process. These are glibc's own
#: dynamic limits (mmap above 32 MiB, trim above twice that).
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": "33554432", "MALLOC_TRIM_THRESHOLD_": "67108864"}
#: Dask settings of the local cluster, read by its scheduler and workers as they start. Dask's
#: defaults wake every process 50 times a second (the event-loop tick, 20 ms), sample each task
#: thread's stack 100 times a second (the profiler, 10 ms) and poll memory and the system 10 and 2
#: times a second: about 15 % of a core for an idle cluster of 2 workers on this project's 2-core
#: machine, 2 % with these. With one worker per core that background time comes straight out of the
#: tasks. What it costs: no profile in the dashboard, and its system plots refresh every 2 s.
#: Each worker also holds 2 tasks at a time (Dask's default 1.1 gives a 1-thread worker one), so
#: that its next task is already there when one ends instead of a scheduler round trip away.
LOCAL_DASK_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                     "distributed.admin.system-monitor.interval": "2s",
                     "distributed.admin.system-monitor.gil.enabled": False,
                     "distributed.worker.memory.monitor-interval": "1s",
                     "distributed.scheduler.worker-saturation": 2.0}
#: the bookkeeping columns after the metrics
TAIL = ("task_id", "seconds", "worker", "finished")


def machine_workers() -> int:
    """Worker processes for the local cluster: the cores this process may use.

    Returns
    -------
    int
    """
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def local_cluster(n_workers: int | None = None, dashboard_address: str = ":8787"):
    """A Dask ``LocalCluster`` of worker processes with one thread each (numba too), closed on exit.

    Parameters
    ----------
    n_workers : int, optional
        Worker processes; :func:`machine_workers` by default.
    dashboard_address : str
        Where the dashboard listens (``":0"``: any free port).

    Yields
    ------
    distributed.LocalCluster
        Workers started with :data:`WORKER_ENV` and :data:`MALLOC_ENV` in their environment; the
        scheduler and workers with :data:`LOCAL_DASK_CONFIG`.

    Notes
    -----
    A nanny puts its pre-spawn environment into *this* process's ``os.environ`` before it spawns
    its worker and leaves it there. Left so, ``NUMBA_NUM_THREADS=1`` stayed in the caller's
    environment after the batch, and the next numba compilation there raised "Cannot set
    NUMBA_NUM_THREADS to a different value once the threads have been launched". The variables
    get their old values back once the workers are up (and again at the end: a nanny that
    restarted a dead worker put them back).
    """
    require_extra("distributed", "batch")
    import dask
    from distributed import LocalCluster

    pre_spawn = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV, **MALLOC_ENV}
    saved = {k: os.environ.get(k) for k in pre_spawn}

    def restore() -> None:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    try:
        # read as the scheduler and each nanny start; a nanny hands its config to its worker process
        with dask.config.set({"distributed.nanny.pre-spawn-environ": pre_spawn, **LOCAL_DASK_CONFIG}):
            cluster = LocalCluster(n_workers=n_workers or machine_workers(), threads_per_worker=1, processes=True,
                                   dashboard_address=dashboard_address, env=WORKER_ENV, silence_logs=logging.ERROR)
        restore()
        with cluster:
            yield cluster
    finally:
        restore()


def _worker_threads() -> int:
    import numba

    return numba.get_num_threads()


@contextmanager
def connect(scheduler: str | None = None, n_workers: int | None = None, timeout: float = 10.0):
    """A Dask client: to ``scheduler``, or to a new :func:`local_cluster` closed afterwards.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:8786`` of a running cluster.
    n_workers : int, optional
        Workers of the local cluster (not with ``scheduler``).
    timeout : float
        Seconds to wait for the scheduler to answer and for its first worker.

    Yields
    ------
    distributed.Client

    Raises
    ------
    InputError
        ``scheduler`` and ``n_workers`` together, or a scheduler that does not answer (or has no
        worker) within ``timeout``.
    """
    require_extra("distributed", "batch")
    from distributed import Client

    if scheduler is None:
        with local_cluster(n_workers) as cluster, Client(cluster) as client:
            yield client
        return
    if n_workers is not None:
        raise InputError("--workers sizes the local cluster; with --scheduler the cluster has its own workers")
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s ({one_line(exc)})"
                         ) from exc
    with client:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError as exc:
            raise InputError(f"the Dask scheduler at {scheduler} has no worker after {timeout:g} s") from exc
        yield client


@dataclass
class BatchSummary:
    """What a batch did.

    Attributes
    ----------
    out : Path
        The batch folder.
    total, skipped, ok, failed : int
        Tasks in the spec; complete ones kept by ``--resume``; ok and failed among those run now.
    seconds : float
        Wall time of the run, from the first submitted task to the last result.
    workers : int
        Workers the cluster had at the start.
    chunk : int
        Cells in the largest Dask task (:func:`chunk_sizes`).
    dask_tasks : int
        Dask tasks the cells travelled in.
    dashboard : str or None
        The Dask dashboard's address.
    """

    out: Path
    total: int
    skipped: int = 0
    ok: int = 0
    failed: int = 0
    seconds: float = 0.0
    workers: int = 0
    chunk: int = 1
    dask_tasks: int = 0
    dashboard: str | None = None


def _cell_text(value) -> str:
    if value is None:
        return ""
    if isinstance(value, list | tuple | bool | dict):
        return dumps_json(value, indent=None)
    return repr(value) if isinstance(value, float) else str(value)


class ResultsTable:
    """``OUT/results.csv``, one row per task, appended and flushed row by row; ``results.parquet``.

    Parameters
    ----------
    out : Path
        The batch folder.
    spec : BatchSpec
        Gives the columns: ``source``, the grid keys, ``status``, ``error``, the metrics, then
        :data:`TAIL`.
    """

    def __init__(self, out: Path, spec: BatchSpec):
        self.csv_path, self.parquet_path = out / "results.csv", out / "results.parquet"
        self.metrics = spec.kind.metric_names
        self.columns = ["source", *spec.grid_keys, "status", "error", *self.metrics, *TAIL]
        self.rows: dict[str, dict] = {}
        self._fh = self._writer = None

    def row(self, task: BatchTask, record: dict) -> dict:
        """The table's row of a task from its ``metrics.json`` record.

        Parameters
        ----------
        task : BatchTask
        record : dict
            :func:`~stereoslam.batch.tasks.task_record` of the task.

        Returns
        -------
        dict
            Column -> value (typed; lists for TOML arrays).
        """
        b = record["batch"]
        return {"source": task.source, **{k: list(v) if isinstance(v, tuple) else v for k, v in task.params.items()},
                "status": b["status"], "error": b["error"], **{m: record.get(m) for m in self.metrics},
                "task_id": task.id, "seconds": b["seconds"], "worker": b["worker"], "finished": b["finished"]}

    def start(self, kept: list[dict]) -> None:
        """Write ``results.csv`` anew with the ``kept`` rows, then keep it open for appending.

        Parameters
        ----------
        kept : list of dict
            Rows of tasks already complete (resume).
        """
        tmp = self.csv_path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.columns)
            w.writerows([_cell_text(r.get(c)) for c in self.columns] for r in kept)
        os.replace(tmp, self.csv_path)
        self.rows = {r["task_id"]: r for r in kept}
        self._fh = open(self.csv_path, "a", newline="")  # noqa: SIM115 - closed by close()
        self._writer = csv.writer(self._fh)

    def add(self, row: dict) -> bool:
        """Append one task's row and flush it; a task already in the table is not added again.

        Parameters
        ----------
        row : dict

        Returns
        -------
        bool
            Whether the row was added.
        """
        if row["task_id"] in self.rows:
            return False
        self.rows[row["task_id"]] = row
        self._writer.writerow([_cell_text(row.get(c)) for c in self.columns])
        self._fh.flush()
        return True

    def close(self) -> None:
        """Close the CSV and write ``results.parquet`` from the rows (typed columns)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        write_parquet(self.parquet_path, self.columns, list(self.rows.values()))


def write_parquet(path: Path, columns: list[str], rows: list[dict]) -> Path:
    """Write rows as a Parquet table: numbers as int64/float64, TOML arrays as JSON text.

    Parameters
    ----------
    path : Path
    columns : list of str
    rows : list of dict

    Returns
    -------
    Path
        ``path``, replaced atomically.
    """
    pa = require_extra("pyarrow", "batch")
    import pyarrow.parquet as pq

    def column(name):
        values = [r.get(name) for r in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            return pa.array(values, pa.int64())
        if present and all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
            return pa.array([None if v is None else float(v) for v in values], pa.float64())
        if present and all(isinstance(v, bool) for v in present):
            return pa.array(values, pa.bool_())
        return pa.array([None if v is None else v if isinstance(v, str) else _cell_text(v) for v in values],
                        pa.string())

    table = pa.table({c: column(c) for c in columns})
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def complete_tasks(spec: BatchSpec, out: Path) -> dict[str, dict]:
    """The spec's tasks that are complete in ``out``: task id -> its ``metrics.json`` record.

    Parameters
    ----------
    spec : BatchSpec
    out : Path
        The batch folder.

    Returns
    -------
    dict
        Only tasks whose record says ``status: ok`` for their own id.
    """
    return {t.id: rec for t in spec.tasks if (rec := complete_record(out / "runs" / t.id, t.id)) is not None}


def _check_out(spec: BatchSpec, out: Path, resume: bool) -> dict[str, dict]:
    """Check ``out`` against the spec (writing nothing); the complete tasks when resuming."""
    meta = out / "batch.json"
    if not meta.is_file():
        return {}
    if not resume:
        raise InputError(f"{out} already holds a batch; pass --resume to finish it, or choose another --out")
    old = json.loads(meta.read_text())
    if old.get("task") != spec.kind.name or old.get("grid_keys") != spec.grid_keys:
        raise InputError(f"{out} holds a batch of task {old.get('task')!r} over {old.get('grid_keys')}, not "
                         f"{spec.kind.name!r} over {spec.grid_keys}: its table has other columns; choose another --out")
    return complete_tasks(spec, out)


def _start(spec: BatchSpec, out: Path, done: dict) -> ResultsTable:
    """Write ``batch.json`` and start ``results.csv`` with the rows of the ``done`` tasks."""
    from stereoslam.io.jsonfile import write_json

    (out / "runs").mkdir(parents=True, exist_ok=True)
    write_json(out / "batch.json", {
        "spec": str(spec.path.resolve()), "task": spec.kind.name, "sources": list(spec.sources), "grid": spec.grid,
        "grid_keys": spec.grid_keys, "metrics": spec.kind.metric_names, "primary": spec.kind.primary,
        "better": {m: b for m, b in spec.kind.metrics if b}, "tasks": [t.to_json() for t in spec.tasks]})
    table = ResultsTable(out, spec)
    table.start([table.row(t, done[t.id]) for t in spec.tasks if t.id in done])
    return table


def run_batch(spec: BatchSpec, out, *, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, retries: int = 2, timeout: float = 10.0, log: Callable | None = None,
              progress: Callable | None = None, on_row: Callable | None = None,
              chunk: int | None = None) -> BatchSummary:
    """Run every task of ``spec`` on Dask and collect ``OUT/results.csv`` (see the module docstring).

    Parameters
    ----------
    spec : BatchSpec
        From :func:`~stereoslam.batch.spec.load_spec`.
    out : str or Path
        The batch folder; made absolute, because workers write their task folders there (on a
        cluster it must be a path every worker sees).
    scheduler : str, optional
        ``tcp://HOST:8786`` of a running cluster; by default a :func:`local_cluster`.
    workers : int, optional
        Worker processes of the local cluster.
    resume : bool
        Keep the complete tasks of an earlier run into ``out`` and run the rest.
    retries : int
        Dask retries of a task that raised something other than a stereoslam error.
    timeout : float
        Seconds to reach ``scheduler``.
    log : callable, optional
        ``log(line)`` for what the batch runs on (workers, dashboard).
    progress : callable, optional
        ``progress(ok, failed, running, total)`` at the start and after each task; ``total`` is
        the tasks run now, ``running`` those in flight.
    on_row : callable, optional
        ``on_row(row, client)`` after each row is written.
    chunk : int, optional
        Cells per Dask task (:func:`~stereoslam.batch.tasks.run_chunk`); by default
        the guided sizes of :func:`chunk_sizes`. 1 gives every cell its own Dask task.

    Returns
    -------
    BatchSummary

    Raises
    ------
    InputError
        ``out`` holds a batch and ``resume`` is off, or a batch of another task or grid; an
        unreachable scheduler.
    """
    if chunk is not None:
        check_int("chunk", chunk, 1)
    out = Path(out).absolute()
    done = _check_out(spec, out, resume)
    summary = BatchSummary(out, len(spec.tasks), skipped=len(done))
    todo = [t for t in spec.tasks if t.id not in done]
    say = log or (lambda line: None)
    if not todo:
        _start(spec, out, done).close()
        return summary
    with connect(scheduler, workers, timeout) as client:  # before writing anything: it may not answer
        threads = client.run(_worker_threads)
        summary.workers, summary.dashboard = len(threads), client.dashboard_link
        say(f"{len(threads)} workers at {client.scheduler.address}; dashboard: {summary.dashboard}")
        if any(n > 1 for n in threads.values()):
            say(f"warning: workers run numba with {max(threads.values())} threads each; start them with "
                "NUMBA_NUM_THREADS=1 so that they do not share cores")
        table = _start(spec, out, done)
        try:
            _run_all(client, todo, out, table, summary, retries, progress, on_row, chunk)
        finally:
            table.close()
    return summary


def chunk_sizes(n_tasks: int, slots: int, chunk: int | None = None) -> list[int]:
    """Cells per Dask task, in the order they are submitted.

    By default the sizes are *guided* (Polychronopoulos and Kuck's guided self-scheduling, the
    ``guided`` schedule of OpenMP): each chunk takes ``ceil(left / (2 * slots))`` of the cells
    still left, so the first chunks are large (Dask's few milliseconds per task are shared by
    many cells) and the last ones single cells (the workers finish within about one cell of
    each other instead of one large chunk).

    Parameters
    ----------
    n_tasks : int
        Cells to run.
    slots : int
        Worker threads of the cluster.
    chunk : int, optional
        A fixed size instead (the last chunk holds the rest).

    Returns
    -------
    list of int
        Sizes that sum to ``n_tasks``.

    Examples
    --------
    >>> chunk_sizes(20, 2), chunk_sizes(20, 1), chunk_sizes(7, 2, chunk=3)
    ([5, 4, 3, 2, 2, 1, 1, 1, 1], [10, 5, 3, 1, 1], [3, 3, 1])
    """
    sizes, left = [], n_tasks
    while left > 0:
        size = min(left, chunk) if chunk else -(-left // (2 * max(slots, 1)))
        sizes.append(size)
        left -= size
    return sizes


def largest_first(tasks: list[BatchTask]) -> list[BatchTask]:
    """The cells in decreasing :func:`~stereoslam.batch.tasks.cost_hint`, ties in spec order; as
    they are when a cell has no hint.

    Guided chunks end in single cells, and each worker holds the next one while it runs one
    (``worker-saturation``), so the workers finish about one cell apart: the smaller the last
    cells, the closer (20 Middlebury cells on 2 workers: 0.425 s against 0.433 s in spec order,
    medians of 12 runs).

    Parameters
    ----------
    tasks : list of BatchTask

    Returns
    -------
    list of BatchTask
    """
    by_source = {}  # the cells of a sweep share their source: one header read each
    hints = []
    for t in tasks:
        key = (t.task, t.source, t.root, t.scene)
        if key not in by_source:
            by_source[key] = cost_hint(t)
        hints.append(by_source[key])
    if any(h is None for h in hints):
        return list(tasks)
    order = sorted(range(len(tasks)), key=lambda i: -hints[i])
    return [tasks[i] for i in order]


def _run_all(client, todo, out, table, summary, retries, progress, on_row, chunk) -> None:
    from distributed import as_completed

    t0 = time.perf_counter()
    runs = out / "runs"
    todo = largest_first(todo)
    slots = sum(client.nthreads().values())  # tasks in flight beyond the threads wait in a queue
    sizes = chunk_sizes(len(todo), slots, chunk)
    summary.chunk, summary.dask_tasks = max(sizes), len(sizes)
    ends = list(accumulate(sizes))
    futures = {client.submit(run_chunk, c, str(runs), key=f"stereoslam-batch-{c[0].id}-{len(c)}", retries=retries,
                             pure=False): c for c in (todo[j - n:j] for n, j in zip(sizes, ends, strict=True))}
    left = len(todo)

    def running() -> int:  # about: the cells of the oldest chunks still out, one chunk per thread
        return sum(len(c) for c in islice(futures.values(), slots))

    if progress is not None:
        progress(0, 0, running(), len(todo))
    # the results are gathered by as_completed on the client's event loop, and the finished
    # futures released RELEASE_BATCH at a time (one message instead of one per Dask task): 20 %
    # less client + scheduler CPU, which on a machine with one worker per core comes out of the
    # workers' time (a 20-cell Middlebury batch on 2 workers: 0.42 s against 0.43 s)
    finished = []
    for fut, result in as_completed(futures, with_results=True, raise_errors=False):
        cells = futures.pop(fut)
        if fut.status == "finished":
            records = result
        else:  # retries spent, or the chunk's workers died (KilledWorker): (type, exception, traceback)
            exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result
            line = one_line(exc if isinstance(exc, BaseException) else RuntimeError(str(exc)))
            # the cells that finished before keep their own records
            records = [complete_record(runs / t.id, t.id) or task_record(t, "failed", line) for t in cells]
        finished.append(fut)
        if len(finished) >= RELEASE_BATCH:
            _release(finished)
        for task, record in zip(cells, records, strict=True):
            left -= 1
            row = table.row(task, record)
            if not table.add(row):
                continue
            summary.ok += row["status"] == "ok"
            summary.failed += row["status"] != "ok"
            if on_row is not None:
                on_row(row, client)
            if progress is not None:
                progress(summary.ok, summary.failed, running(), len(todo))
    _release(finished)
    summary.seconds = time.perf_counter() - t0


#: finished Dask futures released together (their small results wait on the workers until then)
RELEASE_BATCH = 32


def _release(futures: list) -> None:
    """Release ``futures`` (emptied): their keys leave the cluster in one batched message."""
    for f in futures:
        f.release()
    futures.clear()
