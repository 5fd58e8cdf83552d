"""The benchmark harness every suite uses.

A suite is a module ``stereoslam.bench.<name>`` exposing ``run(ctx: BenchContext) -> SuiteResult``.
The harness gives it warm-up timing (numba compilation excluded from the timed runs and reported
as ``jit_s``), repeated timing with median and spread, peak memory, the machine description, the
JSON result ``{"suite", "machine", "cases": [{"name", "metrics"}], "ratios"}`` and the section of
``benchmarks/RESULTS.md`` that holds the suite's latest figures.

Every suite runs its peer (OpenCV, a plain-numpy version, the paper's figure) in the same
process and reports the ratio, because absolute times on shared machines drift.
"""

from __future__ import annotations

import gc
import importlib
import os
import pkgutil
import platform
import re
import sys
import textwrap
import time
import tracemalloc
from contextvars import ContextVar
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from stereoslam.errors import InputError
from stereoslam.io.jsonfile import write_json

#: called with the number of cases after each ``SuiteResult.add`` while :func:`run_suite` runs
_case_added: ContextVar = ContextVar("stereoslam_bench_case_added", default=None)


@dataclass(frozen=True)
class BenchContext:
    """What a suite is asked to do.

    Attributes
    ----------
    quick : bool
        Fewer repeats and smaller inputs, for smoke runs and tests.
    repeat : int
        Timed repetitions per case (after warm-up).
    """

    quick: bool = False
    repeat: int = 7

    @property
    def n_repeat(self) -> int:
        return max(2, self.repeat // 3) if self.quick else self.repeat


@dataclass
class Timing:
    """Result of :func:`time_call`; times in milliseconds, compile time in seconds."""

    median_ms: float
    spread_ms: float  # inter-quartile range
    min_ms: float
    jit_s: float
    n: int

    def as_metrics(self, prefix: str = "") -> dict:
        """The timing as case metrics.

        Parameters
        ----------
        prefix : str
            Put before each key (``"peer_"``).

        Returns
        -------
        dict
            ``median_ms``, ``iqr_ms`` and ``jit_s``, rounded to 3 decimals.
        """
        return {
            f"{prefix}median_ms": round(self.median_ms, 3),
            f"{prefix}iqr_ms": round(self.spread_ms, 3),
            f"{prefix}jit_s": round(self.jit_s, 3),
        }


def _warm_up(fn, repeat: int, warmup: int) -> float:
    """Check ``repeat`` >= 1, make ``warmup`` untimed calls of ``fn()`` and return their wall seconds."""
    if repeat < 1:
        raise InputError(f"repeat must be >= 1; got {repeat}")
    t0 = time.perf_counter()
    for _ in range(warmup):
        fn()
    return time.perf_counter() - t0


def _jit_s(first_s: float, warmup: int, median_ms: float) -> float:
    """Compile time in seconds: the warm-up's wall time beyond ``warmup`` median calls (0 without warm-up)."""
    return max(0.0, first_s - warmup * median_ms / 1e3) if warmup else 0.0


def time_call(fn, *, repeat: int = 7, warmup: int = 1) -> Timing:
    """Wall-clock timing of ``fn()``: the one wall timer of the suites.

    Parameters
    ----------
    fn : callable
        The work to time, called with no arguments; its return value is discarded.
    repeat : int
        How many calls are timed one by one with ``time.perf_counter`` (>= 1).
    warmup : int
        Untimed calls first; their excess wall time over ``warmup`` median calls is ``jit_s``
        (numba compilation).

    Returns
    -------
    Timing
        Median, inter-quartile range and minimum in ms over the ``repeat`` timed calls.

    Raises
    ------
    InputError
        ``repeat`` < 1.
    """
    first = _warm_up(fn, repeat, warmup)
    samples = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - t) * 1e3)
    s = np.asarray(samples)
    med = float(np.median(s))
    q75, q25 = np.percentile(s, [75, 25])
    return Timing(med, float(q75 - q25), float(s.min()), _jit_s(first, warmup, med), repeat)


@dataclass(frozen=True)
class CpuTiming:
    """Result of :func:`cpu_time`: medians per call in milliseconds, compile time in seconds."""

    cpu_ms: float  # process CPU time, all threads
    wall_ms: float
    jit_s: float
    n: int


def cpu_time(fn, *, repeat: int = 7, warmup: int = 1) -> CpuTiming:
    """Median process CPU time (and wall time) of ``fn()``: the one CPU timer of the suites.

    CPU time is the work a call does over all its threads; other jobs on a shared machine do not
    inflate it the way they inflate wall time, so it estimates the cost on dedicated cores.

    Parameters
    ----------
    fn : callable
        Called with no arguments.
    repeat : int
        Timed calls (>= 1).
    warmup : int
        Untimed calls first (numba compilation, caches); their excess wall time over ``warmup``
        median calls is ``jit_s``.

    Returns
    -------
    CpuTiming
        ``cpu_ms`` and ``wall_ms`` medians over the ``repeat`` timed calls, ``jit_s`` (0 without
        warm-up) and ``n = repeat``.

    Raises
    ------
    InputError
        ``repeat`` < 1.
    """
    first = _warm_up(fn, repeat, warmup)
    cpu, wall = [], []
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append((time.process_time() - c0) * 1e3)
        wall.append((time.perf_counter() - w0) * 1e3)
    wall_ms = float(np.median(wall))
    return CpuTiming(float(np.median(cpu)), wall_ms, _jit_s(first, warmup, wall_ms), repeat)


def motorcycle(mode: str = "grey") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Middlebury 2014 Motorcycle pair (quarter size, from scikit-image) with its ground truth.

    Loaded through ``open_source("middlebury:motorcycle")``, the source every tool reads it from.

    Parameters
    ----------
    mode : {"grey", "rgb"}
        ``"grey"``: ``cv2.cvtColor(..., COLOR_RGB2GRAY)`` of each image; ``"rgb"``: as shipped.

    Returns
    -------
    left, right : ndarray
        ``(500, 741)`` uint8 grey or ``(500, 741, 3)`` uint8 RGB, C-contiguous.
    gt : ndarray
        ``(500, 741)`` float32 ground-truth disparity of the left image in pixels, NaN where unknown.

    Raises
    ------
    ConfigError
        ``mode`` is not one of the two.
    """
    from stereoslam._validate import check_choice
    from stereoslam.io.sources import open_source

    mode = check_choice("mode", mode, ("grey", "rgb"))
    (pair,) = open_source("middlebury:motorcycle")
    left, right = pair.left, pair.right
    if mode == "grey":
        import cv2

        left, right = (cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in (left, right))
    return left, right, pair.gt.disparity


def _read_vm_hwm_kb() -> int | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def _reset_peak_rss() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def peak_memory(fn) -> dict:
    """Run ``fn()`` once and report its peak memory in MiB.

    Parameters
    ----------
    fn : callable
        Called with no arguments.

    Returns
    -------
    dict
        ``traced_mib``: the tracemalloc peak (Python and numpy allocations made during the call);
        ``rss_mib``: the process's peak resident set during the call on Linux (includes OpenCV
        and numba allocations), or ``None`` where it cannot be measured.
    """
    gc.collect()
    rss_ok = _reset_peak_rss()
    rss0 = _read_vm_hwm_kb()
    tracemalloc.start()
    try:
        fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    rss1 = _read_vm_hwm_kb()
    out = {"traced_mib": round(peak / 2**20, 2)}
    out["rss_mib"] = round(rss1 / 1024, 1) if (rss_ok and rss1 is not None and rss0 is not None) else None
    return out


def machine_info() -> dict:
    """Versions, CPU and thread facts for the machine running the benchmark.

    Returns
    -------
    dict
        JSON-serialisable; stored in every result and printed in RESULTS.md.
    """
    import cv2
    import numba

    import stereoslam
    from stereoslam.bench._codegen import isa_info

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "stereoslam": stereoslam.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "opencv": cv2.__version__,
        "numba_threads": numba.get_num_threads(),
        "opencv_threads": cv2.getNumThreads(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        **isa_info(),
        "platform": platform.platform(),
    }


@dataclass
class Case:
    """One row of a suite's table."""

    name: str
    metrics: dict


@dataclass
class SuiteResult:
    """What a suite returns; :meth:`to_json` gives the published JSON layout."""

    suite: str
    cases: list[Case] = field(default_factory=list)
    ratios: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    machine: dict = field(default_factory=machine_info)
    started: str = field(default_factory=lambda: datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"))

    def add(self, name: str, **metrics) -> Case:
        """Add one row of the suite's table.

        Parameters
        ----------
        name : str
            Case name (the row heading in RESULTS.md).
        **metrics
            Column -> value (numbers, strings, ``None`` for "not measured").

        Returns
        -------
        Case
        """
        case = Case(name, metrics)
        self.cases.append(case)
        hook = _case_added.get()
        if hook is not None:
            hook(len(self.cases))
        return case

    def to_json(self) -> dict:
        """The published JSON layout.

        Returns
        -------
        dict
            ``{"suite", "machine", "started", "cases": [{"name", "metrics"}], "ratios", "notes"}``.
        """
        return {
            "suite": self.suite,
            "machine": self.machine,
            "started": self.started,
            "cases": [asdict(c) for c in self.cases],
            "ratios": self.ratios,
            "notes": self.notes,
        }


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        if v != v:
            return "nan"
        return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.3e}"
    return str(v)


def _columns(result: SuiteResult) -> list[str]:
    cols: list[str] = []
    for c in result.cases:
        for k in c.metrics:
            if k not in cols:
                cols.append(k)
    return cols


def to_markdown(result: SuiteResult) -> str:
    """The suite's section of RESULTS.md.

    Parameters
    ----------
    result : SuiteResult

    Returns
    -------
    str
        A ``## <suite>`` section: machine, table of cases, ratios and notes.
    """
    m = result.machine
    lines = [
        f"## {result.suite}",
        "",
        f"Run {result.started} on {m.get('cpu', '?')} ({m.get('cpu_count')} CPUs"
        + (f", {m['isa'].upper()}; numba code: {', '.join(m.get('codegens') or [m.get('numba_codegen', '?')])}"
           if m.get("isa") else "")
        + f"; numba {m.get('numba')}, OpenCV {m.get('opencv')}, numpy {m.get('numpy')}).",
        "",
    ]
    cols = _columns(result)
    lines.append("| case | " + " | ".join(cols) + " |")
    lines.append("|---|" + "---|" * len(cols))
    for c in result.cases:
        lines.append(f"| {c.name} | " + " | ".join(_fmt(c.metrics.get(k)) for k in cols) + " |")
    if result.ratios:
        lines += ["", "Ratios (ours / peer unless named otherwise):", ""]
        lines += [f"- {k}: {_fmt(v)}" for k, v in result.ratios.items()]
    if result.notes:
        lines += [""] + [f"- {n}" for n in result.notes]
    return "\n".join(lines) + "\n"


def write_results_md(result: SuiteResult, path: str | Path = "benchmarks/RESULTS.md") -> Path:
    """Replace (or append) the suite's section in ``RESULTS.md``, leaving other suites alone.

    Parameters
    ----------
    result : SuiteResult
        The run whose :func:`to_markdown` section goes between the ``<!-- suite:NAME -->`` markers.
    path : str or Path
        The Markdown file; created with a short header when it does not exist yet.

    Returns
    -------
    Path
        ``path``, now holding the new section in place of the suite's previous one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    begin, end = f"<!-- suite:{result.suite} -->", f"<!-- /suite:{result.suite} -->"
    block = f"{begin}\n{to_markdown(result)}{end}\n"
    text = path.read_text() if path.exists() else (
        "# Benchmark results\n\nThe latest figures of every suite, written by "
        "`stereoslam bench SUITE`. Each suite runs its peer in the same process.\n\n"
    )
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end) + r"\n?", re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text + "\n" + block
    path.write_text(text)
    return path


#: the printed table's width (a terminal of 100 columns)
TABLE_WIDTH = 100
_CASE_MAX = 36  # widest case-name column; longer names lose their middle (RESULTS.md has them whole)
_CELL_MAX = 24  # widest text cell; longer text is listed in full under its table
_WORD_MAX = 12  # widest header word
_GAP = 2
#: shorter header words (the JSON and RESULTS.md keep the full names)
_ABBREV = {"pct": "%", "percent": "%", "mib": "MiB", "kib": "KiB"}


def _shorten(text: str, width: int, middle: bool = False) -> str:
    if len(text) <= width:
        return text
    if middle:
        head = (width - 1) // 2
        return text[:head] + "…" + text[len(text) - (width - 1 - head):]
    return text[: width - 1] + "…"


def _sections(cases: list[Case]) -> list[tuple[list[Case], list[str]]]:
    """Runs of cases whose metric names are at least half among those of the run so far, with the
    union of their names."""
    sections: list[tuple[list[Case], list[str]]] = []
    for c in cases:
        keys = list(c.metrics)
        if sections and 2 * len(set(keys) & set(sections[-1][1])) >= len(keys):
            sections[-1][0].append(c)
            sections[-1][1].extend(k for k in keys if k not in sections[-1][1])
        else:
            sections.append(([c], keys))
    return sections


def _header(key: str, width: int) -> list[str]:
    """The words of a metric name packed into lines of ``width``."""
    words = [_shorten(_ABBREV.get(w, w), width) for w in key.split("_") if w]
    lines: list[str] = []
    for w in words:
        if lines and len(lines[-1]) + 1 + len(w) <= width:
            lines[-1] += " " + w
        else:
            lines.append(w)
    return lines or [""]


def _section_lines(cases: list[Case], cols: list[str], width: int) -> list[str]:
    long_text = []
    cells = []
    for c in cases:
        row = []
        for k in cols:
            text = _fmt(c.metrics.get(k))
            if len(text) > _CELL_MAX:
                long_text.append(f"{c.name}: {k} = {text}")
                text = _shorten(text, _CELL_MAX)
            row.append(text)
        cells.append(row)
    widths = []
    for j, k in enumerate(cols):
        w_cells = max(len(r[j]) for r in cells)
        w_words = max(len(_ABBREV.get(w, w)) for w in k.split("_") or [k]) if k else 1
        widths.append(max(w_cells, min(w_words, _WORD_MAX), 1))
    # whole names where the metrics leave room for them, else at least _CASE_MAX columns
    cw = min(max(4, *(len(c.name) for c in cases)), max(_CASE_MAX, width - sum(_GAP + w for w in widths)))
    names = [_shorten(c.name, cw, middle=True) for c in cases]
    blocks, cur, used = [], [], cw  # metric columns packed into blocks that fit the width
    for j, w in enumerate(widths):
        if cur and used + _GAP + w > width:
            blocks.append(cur)
            cur, used = [], cw
        cur.append(j)
        used += _GAP + w
    if cur:
        blocks.append(cur)
    lines: list[str] = []
    for b in blocks:
        heads = [_header(cols[j], widths[j]) for j in b]
        height = max(len(h) for h in heads)
        heads = [[""] * (height - len(h)) + h for h in heads]
        for i in range(height):
            first = "case" if i == height - 1 else ""
            lines.append((first.ljust(cw) + "".join(" " * _GAP + h[i].rjust(widths[j])
                                                   for h, j in zip(heads, b, strict=True))).rstrip())
        lines.append("-" * (cw + sum(_GAP + widths[j] for j in b)))
        for name, row in zip(names, cells, strict=True):
            lines.append(name.ljust(cw) + "".join(" " * _GAP + row[j].rjust(widths[j]) for j in b))
        lines.append("")
    for text in long_text:
        lines += textwrap.wrap(text, width, initial_indent="  ", subsequent_indent="      ")
    if long_text:
        lines.append("")
    return lines


def format_table(result: SuiteResult, width: int = TABLE_WIDTH) -> list[str]:
    """The suite's printed table: one row per case, no line wider than ``width``.

    Cases that share their metrics form one table; a table with more columns than fit repeats the
    case column in further blocks, as pandas prints wide frames. Header words wrap and common ones
    are shortened (``pct`` -> ``%``), text longer than a cell is listed under the table, and the
    ratios and notes are wrapped below it.

    Parameters
    ----------
    result : SuiteResult
    width : int
        Columns of the terminal (at least 60).

    Returns
    -------
    list of str
        The lines, without newlines.
    """
    lines = [f"bench {result.suite}", ""]
    for cases, cols in _sections(result.cases):
        lines += _section_lines(cases, cols, width)
    if result.ratios:
        lines.append("ratios (ours / peer unless named otherwise):")
        for k, v in result.ratios.items():
            lines += textwrap.wrap(f"{k}: {_fmt(v)}", width, initial_indent="  ", subsequent_indent="    ")
    if result.notes:
        lines.append("notes:")
        for n in result.notes:
            lines += textwrap.wrap(n, width, initial_indent="  - ", subsequent_indent="    ")
    return lines


def print_result(result: SuiteResult, file=None, width: int = TABLE_WIDTH) -> None:
    """Print :func:`format_table` of the suite.

    Parameters
    ----------
    result : SuiteResult
    file : file object, optional
        Where to print; standard output by default.
    width : int
        Columns of the terminal.

    Returns
    -------
    None
    """
    print("\n".join(format_table(result, width)), file=file or sys.stdout, flush=True)


def previous_case_count(name: str, path: str | Path = "benchmarks/RESULTS.md") -> int | None:
    """How many cases the suite's section of ``RESULTS.md`` holds: the expected count of a rerun.

    Parameters
    ----------
    name : str
        The suite.
    path : str or Path
        The Markdown file :func:`write_results_md` writes.

    Returns
    -------
    int or None
        The rows of the suite's table; ``None`` without a file or a section.
    """
    path = Path(path)
    if not path.is_file():
        return None
    m = re.search(re.escape(f"<!-- suite:{name} -->") + r"(.*?)" + re.escape(f"<!-- /suite:{name} -->"),
                  path.read_text(), re.S)
    if m is None:
        return None
    rows = [ln for ln in m.group(1).splitlines() if ln.startswith("| ") and not ln.startswith("| case |")]
    return len(rows) or None


def available_suites() -> list[str]:
    """Names of the suites under :mod:`stereoslam.bench`.

    Returns
    -------
    list of str
        Sorted module names (the harness, the peers and private modules excluded).
    """
    import stereoslam.bench as pkg

    return sorted(
        m.name for m in pkgutil.iter_modules(pkg.__path__)
        if not m.name.startswith("_") and m.name not in ("harness", "peers")
    )


def run_suite(name: str, ctx: BenchContext, progress=None) -> SuiteResult:
    """Import ``stereoslam.bench.<name>`` and run it.

    Parameters
    ----------
    name : str
        One of :func:`available_suites`.
    ctx : BenchContext
    progress : callable, optional
        Called as ``progress(cases_done, None)`` after each case the suite adds (the total is not
        known in advance: see :func:`previous_case_count`).

    Returns
    -------
    SuiteResult

    Raises
    ------
    InputError
        Unknown suite; the message lists the known ones.
    """
    suites = available_suites()
    if name not in suites:
        raise InputError(f"unknown benchmark suite {name!r}; known suites: {', '.join(suites) or 'none'}")
    module = importlib.import_module(f"stereoslam.bench.{name}")
    token = _case_added.set(None if progress is None else (lambda n: progress(n, None)))
    try:
        result = module.run(ctx)
    finally:
        _case_added.reset(token)
    if not isinstance(result, SuiteResult):
        raise TypeError(f"suite {name} returned {type(result).__name__}, not SuiteResult")
    return result


def save_json(result: SuiteResult, path: str | Path) -> Path:
    """Write the result's JSON (see :meth:`SuiteResult.to_json`), creating the parent folders.

    Parameters
    ----------
    result : SuiteResult
        The run to serialise: strict JSON, numpy values as numbers, NaN as ``null``.
    path : str or Path
        The ``.json`` file, overwritten if present (indented by 2).

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_json(path, result.to_json())
