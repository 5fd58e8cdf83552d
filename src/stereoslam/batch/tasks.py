"""What one cell of a batch runs: the task kinds, and :func:`run_task`, the function a worker calls.

A task kind names the normal function it calls, the grid keys it takes, the metrics it reports
(the columns of ``results.csv``, with which way is better) and the one metric that ranks the
cells of a sweep:

=============  ===========================================================================  ==============
task           runs (with the cell's parameters)                                             ranked by
=============  ===========================================================================  ==============
stereo-eval    :func:`~stereoslam.stereo.dataset_eval.evaluate_scenes` on one scene, or on   ``raw_bad2.0``
               every frame of a spec with ground-truth disparity; grid: ``method``,
               ``max_disparity`` and the matcher's config fields
vo, slam       :func:`~stereoslam.pipeline.runs.vo.run_vo_to_dir`; grid: ``max_frames`` and  ``ate_rmse_m``
               the :class:`~stereoslam.slam.direct.config.VOConfig` fields
fastslam       :func:`~stereoslam.pipeline.runs.fastslam.run_fastslam_to_dir`; grid:         ``ate_mean``
               ``max_frames`` and the ``FastSLAMConfig`` fields
PROGRAM        any other program of ``stereoslam programs``, through                         ``fps``
               :func:`~stereoslam.pipeline.runs.pipeline.run_pipeline`; grid: ``max_frames``
               and ``"stage.param"`` keys (``--set stage.param=value``)
=============  ===========================================================================  ==============

A task reads its source by path on the worker and returns a small dict of numbers: no array
goes through the scheduler.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from stereoslam.errors import ConfigError, DatasetError, StereoSLAMError

#: higher values are better for these metrics; every other ranked metric is better lower
HIGHER = "higher"
LOWER = "lower"


@dataclass(frozen=True)
class BatchTask:
    """One cell of a batch: a source and one value per grid key.

    Attributes
    ----------
    id : str
        16 hex digits of the SHA-1 of ``(task, source, params)``: the same cell always has the
        same id, so a batch never holds it twice.
    task : str
        The task kind (:func:`task_kind`).
    source : str
        What the task reads: an absolute path, a source spec (``sim:room?seed=3``), or for a
        scene of a dataset tree ``ROOT/NAME``.
    params : dict
        Grid key -> value, in the grid's order (TOML lists as tuples).
    root, scene : str or None
        A scene of :func:`~stereoslam.stereo.dataset_eval.find_scenes`: the walked folder and the
        scene's name under it.
    """

    id: str
    task: str
    source: str
    params: dict = field(default_factory=dict)
    root: str | None = None
    scene: str | None = None

    def to_json(self) -> dict:
        """The task as written to ``task.json`` and ``batch.json``.

        Returns
        -------
        dict
            ``id``, ``task``, ``source``, ``params`` (and ``root``, ``scene`` when set).
        """
        out = {"id": self.id, "task": self.task, "source": self.source, "params": self.params}
        if self.scene is not None:
            out |= {"root": self.root, "scene": self.scene}
        return out


@dataclass(frozen=True)
class TaskKind:
    """A kind of task.

    Attributes
    ----------
    name : str
    description : str
    metrics : tuple of (str, str or None)
        The reported metrics in column order, each with ``"lower"``/``"higher"`` (better) or
        ``None`` for a count that is not ranked.
    primary : str
        The metric that ranks the cells of a sweep.
    check : callable
        ``check(params)`` raises :class:`~stereoslam.errors.ConfigError` for a bad cell, on the
        client, before anything runs.
    run : callable
        ``run(task, out_dir) -> dict`` of metrics, on a worker.
    per_scene : bool
        A dataset folder source gives one task per scene.
    """

    name: str
    description: str
    metrics: tuple
    primary: str
    check: Callable
    run: Callable
    per_scene: bool = False

    @property
    def metric_names(self) -> list[str]:
        return [m for m, _ in self.metrics]

    def better(self, metric: str) -> str | None:
        """Which way ``metric`` is better.

        Parameters
        ----------
        metric : str

        Returns
        -------
        str or None
            ``"lower"``, ``"higher"`` or ``None`` (not ranked, or not one of this kind's).
        """
        return dict(self.metrics).get(metric)


def _as_tuples(value):
    """TOML arrays as tuples (config fields such as ``census_window`` are tuples)."""
    return tuple(_as_tuples(v) for v in value) if isinstance(value, list | tuple) else value


def _split(params: dict, *keys: str) -> tuple[list, dict]:
    """The values of ``keys`` (None when absent) and the other parameters."""
    rest = {k: _as_tuples(v) for k, v in params.items() if k not in keys}
    return [params.get(k) for k in keys], rest


# ---------------------------------------------------------------------------------------------
# stereo-eval

def _check_stereo(params: dict) -> None:
    from stereoslam._validate import check_int
    from stereoslam.stereo import make_config

    (method, dmax), rest = _split(params, "method", "max_disparity")
    if method is None:
        raise ConfigError("task 'stereo-eval' needs a grid key 'method' (e.g. method = [\"sgm\", \"census\"])")
    if dmax is not None:
        check_int("max_disparity", dmax, 1)
    make_config(method, None, **rest)


def _spec_scenes(spec: str):
    """Every frame of a source spec as a scene with ground truth (the simulator's ``nonocc``
    mask, left pixels the right camera sees, gives the ``nonocc`` region)."""
    from stereoslam.io.sources import open_source
    from stereoslam.stereo.dataset_eval import StereoScene

    for i, pair in enumerate(open_source(spec)):
        if pair.gt is None or pair.gt.disparity is None:
            raise DatasetError(f"{spec}: frame {i} has no ground-truth disparity to evaluate against")
        regions = {"all": (pair.gt.disparity, None)}
        if pair.gt.extra.get("nonocc") is not None:
            regions["nonocc"] = (pair.gt.disparity, pair.gt.extra["nonocc"])
        yield StereoScene(f"{spec}#{i}", pair.left, pair.right, regions)


def _stereo_metric_names() -> tuple:
    from stereoslam.stereo.dataset_eval import FIGURES

    def better(k):
        return None if k == "ms" else HIGHER if k == "density" else LOWER

    return (("n_pairs", None), *((k, better(k)) for k in FIGURES),
            *((f"nonocc_{k}", better(k)) for k in FIGURES if k != "ms"))


def _run_stereo(task: BatchTask, out: Path) -> dict:
    import dataclasses

    from stereoslam.io.jsonfile import write_json
    from stereoslam.stereo import make_config
    from stereoslam.stereo.dataset_eval import MAX_DISPARITY_RULE, evaluate_scenes, find_scenes, mean_rows

    (method, dmax), rest = _split(task.params, "method", "max_disparity")
    cfg = make_config(method, None, **rest)
    if task.scene is not None:
        scenes = [r for r in find_scenes(task.root) if r.name == task.scene]
        if not scenes:
            raise DatasetError(f"{task.root}: scene {task.scene!r} not found")
    else:
        scenes = _spec_scenes(task.source)
    rows = evaluate_scenes(scenes, method, cfg, dmax)
    means = mean_rows(rows)
    # the layout of `stereoslam eval-stereo -o FILE.json`
    write_json(out / "eval.json", {"root": task.source, "method": method, "config": dataclasses.asdict(cfg),
                                   "max_disparity_rule": MAX_DISPARITY_RULE, "scenes": rows, "mean": means})
    metrics = {"n_pairs": means[0]["n_scenes"]}
    for m in means:
        prefix = "" if m["region"] == "all" else f"{m['region']}_"
        metrics |= {f"{prefix}{k}": v for k, v in m.items() if k not in ("region", "n_scenes")}
    metrics.pop("nonocc_ms", None)  # one matcher call per pair: the same time for both regions
    return metrics


# ---------------------------------------------------------------------------------------------
# vo, slam

_VO_METRICS = (("frames", None), ("tracked", HIGHER), ("keyframes", None), ("loop_closures", None),
               ("cloud_points", None), ("ate_rmse_m", LOWER), ("ate_percent", LOWER), ("path_length_m", None),
               ("rpe_trans_rmse_m", LOWER), ("rpe_rot_mean_deg", LOWER), ("ms_per_frame", LOWER))


def _vo_config(name: str, params: dict):
    from stereoslam._validate import check_int, config_for
    from stereoslam.slam.direct.config import VOConfig

    (max_frames, slam), rest = _split(params, "max_frames", "slam")
    if slam is not None:
        raise ConfigError(f"task {name!r} sets slam itself; use task = \"vo\" or \"slam\" instead of a grid key")
    if max_frames is not None:
        check_int("max_frames", max_frames, 1)
    return config_for("task", name, {name: VOConfig}, None, {**rest, "slam": name == "slam"}), max_frames


def _run_vo(task: BatchTask, out: Path) -> dict:
    from stereoslam.geometry.trajectory import trajectory_error
    from stereoslam.pipeline.runs.vo import groundtruth_in_estimate_frame, run_vo_to_dir

    cfg, max_frames = _vo_config(task.task, task.params)
    res = run_vo_to_dir(task.source, cfg, out, max_frames=max_frames)
    metrics = {"frames": len(res.tracked), "tracked": int(res.tracked.sum()), "keyframes": res.n_keyframes,
               "loop_closures": res.n_loop_closures, "cloud_points": res.n_cloud_points,
               "ms_per_frame": res.timing_table()["total"]["mean_ms"]}
    if res.gt_T_world_cam is not None and res.tracked.sum() >= 3:  # as `stereoslam vo` reports it
        err = trajectory_error(res.T_world_cam, groundtruth_in_estimate_frame(res.T_world_cam, res.gt_T_world_cam))
        metrics |= {k: getattr(err, k) for k in ("ate_rmse_m", "ate_percent", "path_length_m", "rpe_trans_rmse_m",
                                                 "rpe_rot_mean_deg")}
    return metrics


# ---------------------------------------------------------------------------------------------
# fastslam

_FASTSLAM_METRICS = (("frames", None), ("landmarks", None), ("n_updates", None), ("n_resamples", None),
                     ("elapsed_s", LOWER), ("updates_per_s", HIGHER), ("ate_mean", LOWER), ("ate_best", LOWER),
                     ("map_rmse", LOWER), ("n_map", None), ("n_matched", HIGHER), ("n_unmatched", LOWER),
                     ("n_true_seen", None))


def _fastslam_config(params: dict, source: str | None = None):
    from stereoslam._validate import check_int, config_for
    from stereoslam.slam.fastslam.filter import FastSLAMConfig

    (max_frames,), rest = _split(params, "max_frames")
    if max_frames is not None:
        check_int("max_frames", max_frames, 1)
    if "association" not in rest and source is not None:  # the default of `stereoslam fastslam`
        rest["association"] = "known" if source.startswith("landmarks:") or source.lower().endswith(".csv") else "ml"
    return config_for("task", "fastslam", {"fastslam": FastSLAMConfig}, None, rest), max_frames


def _run_fastslam(task: BatchTask, out: Path) -> dict:
    from stereoslam.pipeline.runs.fastslam import run_fastslam_to_dir

    cfg, max_frames = _fastslam_config(task.params, task.source)
    _, paths = run_fastslam_to_dir(task.source, cfg, out, max_frames=max_frames)
    return json.loads(paths["metrics"].read_text())  # the run's own metrics.json


# ---------------------------------------------------------------------------------------------
# named programs

def _program_overrides(params: dict) -> tuple[list[str], int | None]:
    from stereoslam._validate import check_int

    (max_frames,), rest = _split(params, "max_frames")
    if max_frames is not None:
        check_int("max_frames", max_frames, 1)
    bad = [k for k in rest if "." not in k]
    if bad:
        raise ConfigError(f"a program's grid keys are max_frames or \"stage.param\" (as --set takes them); got "
                          f"{', '.join(map(repr, bad))}")
    # JSON text is TOML for numbers, strings, booleans and arrays
    from stereoslam.io.jsonfile import dumps_json

    return [f"{k}={dumps_json(v, indent=None)}" for k, v in rest.items()], max_frames


def _check_program(name: str, params: dict) -> None:
    from stereoslam.pipeline.config import load_config
    from stereoslam.pipeline.runner import Pipeline

    overrides, max_frames = _program_overrides(params)
    Pipeline(load_config(None, overrides=overrides, program=name, max_frames=max_frames))  # builds the stages


def _run_program(task: BatchTask, out: Path) -> dict:
    from stereoslam.pipeline.runs.pipeline import run_pipeline

    overrides, max_frames = _program_overrides(task.params)
    summary = run_pipeline(source=task.source, program=task.task, overrides=overrides, out_dir=out,
                           max_frames=max_frames)
    if summary.error:
        raise StereoSLAMError(summary.error)
    return {"frames": summary.frames, "seconds": summary.seconds, "fps": summary.fps}


_KINDS = {
    "stereo-eval": lambda: TaskKind(
        "stereo-eval", "a matcher on each scene of a dataset (or each frame of a spec) against its ground truth",
        _stereo_metric_names(), "raw_bad2.0", _check_stereo, _run_stereo, per_scene=True),
    "vo": lambda: TaskKind("vo", "semi-dense direct stereo VO (stereoslam vo)", _VO_METRICS, "ate_rmse_m",
                           lambda p: _vo_config("vo", p), _run_vo),
    "slam": lambda: TaskKind("slam", "direct stereo SLAM with loop closure (stereoslam slam)", _VO_METRICS,
                             "ate_rmse_m", lambda p: _vo_config("slam", p), _run_vo),
    "fastslam": lambda: TaskKind("fastslam", "FastSLAM 1.0/2.0 (stereoslam fastslam)", _FASTSLAM_METRICS,
                                 "ate_mean", _fastslam_config, _run_fastslam),
}


def task_names() -> list[str]:
    """Every task kind: the dedicated ones, then the other programs of ``stereoslam programs``.

    Returns
    -------
    list of str
    """
    from stereoslam.pipeline.programs import PROGRAMS

    return [*_KINDS, *(p for p in PROGRAMS if p not in _KINDS)]


def task_kind(name: str) -> TaskKind:
    """The task kind called ``name``.

    Parameters
    ----------
    name : str
        ``stereo-eval``, ``vo``, ``slam``, ``fastslam`` or a program of ``stereoslam programs``.

    Returns
    -------
    TaskKind

    Raises
    ------
    ConfigError
        An unknown name; the message lists the known ones.
    """
    if name in _KINDS:
        return _KINDS[name]()
    if isinstance(name, str) and name in task_names():
        from stereoslam.pipeline.programs import PROGRAMS

        return TaskKind(name, PROGRAMS[name].description, (("frames", None), ("seconds", LOWER), ("fps", HIGHER)),
                        "fps", lambda p: _check_program(name, p), _run_program)
    raise ConfigError(f"unknown task {name!r}; known tasks: {', '.join(task_names())}")


def _png_pixels(path: Path) -> int | None:
    """Width x height from a PNG file's header (its first 24 bytes), None if it is not one."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(24)
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return int.from_bytes(head[16:20], "big") * int.from_bytes(head[20:24], "big")


def cost_hint(task: BatchTask) -> int | None:
    """A cell's size where it can be told without reading its data: the pixels of a scene's left
    image (from the PNG header: a Middlebury ``im0.png``, a KITTI stereo ``image_2`` frame) or,
    for a ``sim:`` spec, pixels times frames. None where it cannot.

    :func:`~stereoslam.batch.run.run_batch` submits the cells largest first when every cell has
    one (longest-processing-time-first order: the last cells, the ones that decide when the
    workers finish together, are the small ones).

    Parameters
    ----------
    task : BatchTask

    Returns
    -------
    int or None
    """
    if task.scene is not None:
        root = Path(task.root)
        scene = root / task.scene
        for left in (scene / "im0.png", root / "im0.png", scene.parent / "image_2" / f"{scene.name}.png"):
            if left.is_file():  # a tree's scene, a scene folder given itself, a KITTI stereo frame
                return _png_pixels(left)
        return None
    if task.source.startswith("sim:"):
        from stereoslam.sim.source import parse_sim_spec

        try:
            sim = parse_sim_spec(task.source)
        except StereoSLAMError:
            return None
        return None if sim.frames is None else int(sim.size[0]) * int(sim.size[1]) * int(sim.frames)
    return None


def one_line(exc: BaseException) -> str:
    """An exception as the one line the results table shows.

    Parameters
    ----------
    exc : BaseException

    Returns
    -------
    str
        ``Type: first line of the message`` (the message alone for stereoslam's own errors).
    """
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return text if isinstance(exc, StereoSLAMError) and text else f"{type(exc).__name__}: {text}".rstrip(": ")


def task_record(task: BatchTask, status: str, error: str | None = None, metrics: dict | None = None,
                seconds: float | None = None) -> dict:
    """The content of a task's ``metrics.json``: its metrics and a ``batch`` entry saying what ran.

    Parameters
    ----------
    task : BatchTask
    status : {"ok", "failed"}
    error : str, optional
        The one-line error of a failed task.
    metrics : dict, optional
        The task kind's metrics (``None`` for a failed task).
    seconds : float, optional
        The task's wall time on the worker (:func:`run_task`: from emptying its folder to its
        record, all but writing ``metrics.json``).

    Returns
    -------
    dict
        ``{**metrics, "batch": {"task_id", "task", "source", "params", "status", "error", "seconds",
        "worker", "finished"}}``; ``worker`` is ``host:pid`` of the process that ran it.
    """
    return {**(metrics or {}), "batch": {
        "task_id": task.id, "task": task.task, "source": task.source, "params": task.params, "status": status,
        "error": error, "seconds": seconds, "worker": f"{socket.gethostname()}:{os.getpid()}",
        "finished": datetime.now(UTC).isoformat(timespec="milliseconds")}}


def run_task(task: BatchTask, runs_dir: str) -> dict:
    """Run one task into ``runs_dir/<id>/``: the function each Dask task calls.

    The folder is emptied first (a rerun after a worker died starts clean) and ``metrics.json``
    is written last, atomically: a folder without it is a partial run. A stereoslam error
    (bad input, bad data) is recorded as a failed task and returned; any other exception is
    recorded and raised again, so that Dask's retries apply to it.

    Parameters
    ----------
    task : BatchTask
    runs_dir : str
        The batch's ``OUT/runs`` folder, on a filesystem the worker shares with the client.

    Returns
    -------
    dict
        The :func:`task_record` written to ``metrics.json``: a few numbers, never arrays.
    """
    from stereoslam.io.jsonfile import write_json

    # the task's time: its folder made, the run, its record (all but writing metrics.json)
    t0 = time.perf_counter()
    out = Path(runs_dir) / task.id
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    write_json(out / "task.json", task.to_json())
    raised = None
    try:
        record = task_record(task, "ok", metrics=task_kind(task.task).run(task, out))
    except StereoSLAMError as exc:
        record = task_record(task, "failed", one_line(exc))
    except Exception as exc:  # recorded, then raised again for Dask's retries
        record, raised = task_record(task, "failed", one_line(exc)), exc
    record["batch"]["seconds"] = time.perf_counter() - t0
    write_json(out / "metrics.json.tmp", record)
    os.replace(out / "metrics.json.tmp", out / "metrics.json")
    if raised is not None:
        raise raised
    return json.loads((out / "metrics.json").read_text())  # as strict JSON has it (NaN -> None)


def read_record(run_dir: Path) -> dict | None:
    """A task folder's ``metrics.json``, or None when absent or unreadable.

    Parameters
    ----------
    run_dir : Path

    Returns
    -------
    dict or None
    """
    try:
        record = json.loads((Path(run_dir) / "metrics.json").read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and isinstance(record.get("batch"), dict) else None


def complete_record(run_dir: Path, task_id: str) -> dict | None:
    """The ``metrics.json`` record of a task that finished ``ok`` in ``run_dir``, else None.

    Parameters
    ----------
    run_dir : Path
        The task's folder.
    task_id : str
        Its id; a record of another task does not count.

    Returns
    -------
    dict or None
    """
    rec = read_record(run_dir)
    if rec is not None and rec["batch"].get("task_id") == task_id and rec["batch"].get("status") == "ok":
        return rec
    return None


def run_chunk(tasks: list[BatchTask], runs_dir: str) -> list[dict]:
    """Run several cells one after the other in one Dask task: :func:`run_task` on each.

    A Dask task costs a few milliseconds of scheduling and hand-over on the worker; against a
    cell of some 50 ms (a Middlebury scene) that is 5-10 %, so cells travel in chunks. Each cell
    still writes its own folder and ``metrics.json`` as it finishes. A cell that finished ``ok``
    in an earlier attempt of the same chunk (its worker died later, or another cell raised) is
    kept, not run again. Every cell is tried; then the first exception other than stereoslam's
    own is raised again, so that Dask's retries apply to the chunk.

    Parameters
    ----------
    tasks : list of BatchTask
    runs_dir : str
        The batch's ``OUT/runs`` folder.

    Returns
    -------
    list of dict
        The :func:`task_record` of each cell, in order.
    """
    records, raised = [], None
    for task in tasks:
        rec = complete_record(Path(runs_dir) / task.id, task.id)
        if rec is None:
            try:
                rec = run_task(task, runs_dir)
            except Exception as exc:  # recorded in its metrics.json by run_task
                raised = raised or exc
                rec = read_record(Path(runs_dir) / task.id) or task_record(task, "failed", one_line(exc))
        records.append(rec)
    if raised is not None:
        raise raised
    return records

