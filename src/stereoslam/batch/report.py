"""``stereoslam batch report DIR``: what a batch found, per matcher or program, and its best cell.

The rows of ``DIR/results.csv`` that finished ``ok`` are grouped by ``method`` (when the grid
has one) or by the task; within a group, by *cell*: the values of the other grid keys. For each
cell and each ranked metric (those with a better direction, :class:`~stereoslam.batch.tasks.TaskKind`)
the report gives the mean, the median and the worst value over the sources (scenes or
sequences), and which source was worst. The *best cell* of a group is the one with the best mean
of the task's primary metric (``raw_bad2.0`` for ``stereo-eval``, the ATE for VO and FastSLAM).

Files written into ``DIR``: ``report.csv`` (one row per group, cell and metric) and
``report.html`` with the tables and one plot per metric: the mean against the swept grid key
with the most values (e.g. bad-2 against P2 for an SGM sweep), one line per group and cell of
the other keys; or, without a numeric sweep, one bar per source and cell.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stereoslam.errors import DatasetError
from stereoslam.io.jsonfile import dumps_json


@dataclass
class CellStats:
    """One cell of a group: its parameters and, per ranked metric, its figures over the sources.

    Attributes
    ----------
    params : dict
        The cell's grid values (without the group's own key).
    n : int
        Sources that finished ok.
    stats : dict
        Metric -> ``{"mean", "median", "worst", "worst_source"}``.
    """

    params: dict
    n: int
    stats: dict = field(default_factory=dict)


@dataclass
class Summary:
    """The report of a batch folder.

    Attributes
    ----------
    task : str
    primary : str
        The metric that ranks the cells.
    groups : dict
        Group name (a method, or the task) -> list of :class:`CellStats`.
    best : dict
        Group name -> the best :class:`CellStats` (by the mean of ``primary``).
    failed : list of dict
        The failed rows (``source``, grid values, ``error``).
    rows : list of dict
        The ok rows as read (numbers parsed).
    better : dict
        Ranked metric -> ``"lower"`` or ``"higher"``.
    grid_keys : list of str
    """

    task: str
    primary: str
    groups: dict
    best: dict
    failed: list
    rows: list
    better: dict
    grid_keys: list

    def to_json(self) -> dict:
        """The summary as strict-JSON-ready data (no rows).

        Returns
        -------
        dict
        """
        cells = {g: [c.__dict__ for c in cs] for g, cs in self.groups.items()}
        return {"task": self.task, "primary": self.primary, "groups": cells,
                "best": {g: c.__dict__ for g, c in self.best.items()}, "failed": self.failed}


def _value(text: str):
    """A CSV cell back as a number, a JSON array or boolean, None when empty, else the text."""
    if text == "":
        return None
    try:
        return json.loads(text) if text[0] in "[{" or text in ("true", "false") else int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _read(folder: Path) -> tuple[dict, list[dict]]:
    meta_path, csv_path = folder / "batch.json", folder / "results.csv"
    if not meta_path.is_file() or not csv_path.is_file():
        raise DatasetError(f"{folder}: not a batch folder (expected batch.json and results.csv written by "
                           "`stereoslam batch`)")
    meta = json.loads(meta_path.read_text())
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        # a row cut short by a killed client has too few cells: it is not a result
        rows = [{k: _value(v) for k, v in r.items()} for r in reader if None not in r.values()]
    return meta, rows


def _shown(value):
    """A grid value as a table shows it: TOML arrays as JSON text (``[9, 7]``)."""
    return dumps_json(value, indent=None) if isinstance(value, list) else value


def _key(params: dict) -> str:
    return dumps_json({k: params[k] for k in sorted(params)}, indent=None)


def summarise(folder) -> Summary:
    """Group, aggregate and rank the results of a batch folder (see the module docstring).

    Parameters
    ----------
    folder : str or Path
        A folder written by ``stereoslam batch`` (``batch.json``, ``results.csv``).

    Returns
    -------
    Summary

    Raises
    ------
    DatasetError
        ``folder`` is not a batch folder.
    """
    meta, rows = _read(Path(folder))
    keys, better, primary = meta["grid_keys"], meta["better"], meta["primary"]
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [{k: r[k] for k in ("source", *keys, "error")} for r in rows if r["status"] != "ok"]
    by_group: dict[str, dict[str, list]] = {}
    for r in ok:
        group = str(r["method"]) if "method" in keys else meta["task"]
        cell = {k: r[k] for k in keys if k != "method"}
        by_group.setdefault(group, {}).setdefault(_key(cell), []).append(r)
    groups, best = {}, {}
    for group, cells in by_group.items():
        out = []
        for cell_rows in cells.values():
            c = CellStats({k: cell_rows[0][k] for k in keys if k != "method"}, len(cell_rows))
            for m, way in better.items():
                have = [(r[m], r["source"]) for r in cell_rows if isinstance(r.get(m), int | float)]
                if not have:
                    continue
                vals = np.array([v for v, _ in have], dtype=np.float64)
                w = int(np.argmax(vals) if way == "lower" else np.argmin(vals))
                c.stats[m] = {"mean": float(vals.mean()), "median": float(np.median(vals)), "worst": float(vals[w]),
                              "worst_source": have[w][1]}
            out.append(c)
        groups[group] = out
        ranked = [c for c in out if primary in c.stats]
        if ranked:
            sign = -1.0 if better.get(primary) == "higher" else 1.0
            best[group] = min(ranked, key=lambda c: sign * c.stats[primary]["mean"])
    return Summary(meta["task"], primary, groups, best, failed, ok, better, keys)


def cell_label(group: str, params: dict) -> str:
    """A cell's name in tables and legends: ``"sgm (P2=96, max_disparity=64)"``.

    Parameters
    ----------
    group : str
        The matcher or program.
    params : dict
        The cell's other grid values.

    Returns
    -------
    str
    """
    text = ", ".join(f"{k}={_shown(v)}" for k, v in params.items())
    return f"{group} ({text})" if text else group


def short_sources(sources: list[str]) -> dict[str, str]:
    """Source names without the folder they all share, for tables and plots.

    Parameters
    ----------
    sources : list of str

    Returns
    -------
    dict
        Source -> its path below the common folder (the source itself for specs and a single
        source).
    """
    paths = [s for s in sources if os.path.isabs(s)]
    if len(set(paths)) < 2:
        return {s: s for s in sources}
    common = os.path.commonpath(paths)
    return {s: os.path.relpath(s, common) if s in paths else s for s in sources}


def report_rows(summary: Summary) -> list[dict]:
    """The report's table: one row per group, cell and metric.

    Parameters
    ----------
    summary : Summary

    Returns
    -------
    list of dict
        ``group``, ``cell`` (:func:`cell_label`), the cell's grid values, ``metric``, ``n``, ``mean``,
        ``median``, ``worst``, ``worst_source`` (shortened by :func:`short_sources`) and ``best``
        (whether it is the group's best cell).
    """
    short = short_sources([r["source"] for r in summary.rows])
    out = []
    for group, cells in summary.groups.items():
        for c in cells:
            for m, s in c.stats.items():
                out.append({"group": group, "cell": cell_label(group, c.params),
                            **{k: _shown(v) for k, v in c.params.items()},
                            "metric": m, "n": c.n, "mean": s["mean"], "median": s["median"], "worst": s["worst"],
                            "worst_source": short.get(s["worst_source"], s["worst_source"]),
                            "best": summary.best.get(group) is c})
    return out


def _sweep_key(summary: Summary) -> str | None:
    """The numeric grid key (not ``method``) with the most values, when it has more than one."""
    best, n_best = None, 1
    for k in summary.grid_keys:
        vals = [r[k] for r in summary.rows]
        if k == "method" or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            continue
        if len(set(vals)) > n_best:
            best, n_best = k, len(set(vals))
    return best


def _row_label(summary: Summary, row: dict) -> str:
    group = str(row["method"]) if "method" in summary.grid_keys else summary.task
    return cell_label(group, {k: row[k] for k in summary.grid_keys if k != "method"})


def _plot(summary: Summary, metric: str, sweep: str | None, short: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stereoslam.pipeline.report import header

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if sweep is not None:  # mean over the sources against the swept key, one line per other cell
        lines: dict[str, dict] = {}
        for group, cells in summary.groups.items():
            for c in cells:
                if metric in c.stats:
                    rest = {k: v for k, v in c.params.items() if k != sweep}
                    lines.setdefault(cell_label(group, rest), {})[c.params[sweep]] = c.stats[metric]["mean"]
        for label, pts in lines.items():
            xs = sorted(pts)
            ax.plot(xs, [pts[x] for x in xs], marker="o", label=label)
        ax.set_xlabel(sweep)
        ax.set_ylabel(f"mean {header(metric)}")
    else:  # one bar per source and cell
        labels = list(dict.fromkeys(_row_label(summary, r) for r in summary.rows))
        sources = list(dict.fromkeys(r["source"] for r in summary.rows))
        values = {(_row_label(summary, r), r["source"]): r.get(metric) for r in summary.rows}
        width = 0.8 / len(labels)
        for j, label in enumerate(labels):
            ys = [v if isinstance(v := values.get((label, s)), int | float) else np.nan for s in sources]
            ax.bar(np.arange(len(sources)) + j * width, ys, width, label=label)
        ax.set_xticks(np.arange(len(sources)) + 0.4 - width / 2, [short[s] for s in sources], rotation=45,
                      ha="right", fontsize=7)
        ax.set_ylabel(header(metric))
    ax.set_title(header(metric))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def write_report(summary: Summary, folder) -> tuple[Path, Path]:
    """Write ``report.csv`` and ``report.html`` (tables and one plot per metric) into ``folder``.

    Parameters
    ----------
    summary : Summary
        From :func:`summarise`.
    folder : str or Path
        The batch folder.

    Returns
    -------
    (Path, Path)
        The CSV and the HTML page.
    """
    from stereoslam.pipeline.report import Report

    folder = Path(folder)
    rows = report_rows(summary)
    csv_path = folder / "report.csv"
    cols = list(dict.fromkeys(k for r in rows for k in r)) or ["group", "metric"]
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    page = Report(f"batch {summary.task}: {folder.name}",
                  f"{len(summary.rows)} tasks ok, {len(summary.failed)} failed; mean, median and worst over the "
                  f"sources; best cell by the mean of {summary.primary}")
    for group, cells in summary.groups.items():
        page.heading(group)
        if group in summary.best:
            b = summary.best[group]
            page.text(f"best cell: {cell_label(group, b.params)}, mean {summary.primary} "
                      f"{b.stats[summary.primary]['mean']:.4g} over {b.n} sources")
        for c in cells:
            label = cell_label(group, c.params)
            page.table([{k: v for k, v in r.items() if k not in ("group", "cell", "best", *c.params)} for r in rows
                        if r["cell"] == label], caption=f"{label}: {c.n} sources")
    if summary.failed:
        page.heading("failed tasks")
        page.table(summary.failed)
    if summary.rows:
        page.heading("plots")
        sweep, short = _sweep_key(summary), short_sources([r["source"] for r in summary.rows])
        for metric in summary.better:
            if any(isinstance(r.get(metric), int | float) for r in summary.rows):
                page.figure(_plot(summary, metric, sweep, short), caption=metric)
    return csv_path, page.write(folder / "report.html", link_files=False)
