"""Dataset-scale runs on Dask distributed: ``stereoslam batch SPEC.toml`` and ``batch report DIR``.

A TOML grid spec (:mod:`.spec`) names sources (dataset folders, globs, ``sim:`` specs with seed
ranges), a task (``stereo-eval`` or a program, :mod:`.tasks`) and parameter lists; every cell is
one Dask task that reads its source by path on a worker, writes its own run folder with a
``metrics.json`` and returns a few numbers. The client appends one row per finished task to
``OUT/results.csv`` (:mod:`.run`); :mod:`.report` summarises a batch folder.

The same code runs on a ``LocalCluster`` of worker processes (one numba thread each) and on
any Dask cluster (``--scheduler tcp://HOST:8786``): its workers need stereoslam installed and
the sources and ``OUT`` at the same paths (a shared or mounted filesystem).

Modules
-------
spec
    :func:`load_spec`, :class:`BatchSpec`, :func:`expand_braces`.
tasks
    :class:`BatchTask`, :func:`task_kind`, :func:`task_names`, :func:`run_task` (what a worker runs).
run
    :func:`run_batch`, :func:`local_cluster`, :class:`BatchSummary`, the results table.
report
    :func:`summarise`, :func:`write_report`.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "spec": ["BatchSpec", "load_spec", "expand_braces"],
    "tasks": ["BatchTask", "TaskKind", "task_kind", "task_names", "run_task"],
    "run": ["BatchSummary", "run_batch", "local_cluster", "complete_tasks"],
    "report": ["summarise", "write_report"],
}, submodules=["spec", "tasks", "run", "report"])
