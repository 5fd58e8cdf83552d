"""Run a pipeline over a frame source: program switching at frame boundaries, per-stage timing,
progress, and outputs that stay valid when the run is interrupted."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

from stereoslam.errors import StereoSLAMError
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import ProgramSwitcher
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import RunContext, Stage, check_order, make_stage
from stereoslam.pipeline.timing import StageTimer


@dataclass
class RunSummary:
    """What a run did; also written to ``summary.json`` in the output folder."""

    frames: int = 0
    seconds: float = 0.0
    interrupted: bool = False
    program_log: list = field(default_factory=list)  # (first frame, program)
    timings: list = field(default_factory=list)
    stages: dict = field(default_factory=dict)  # stage summaries from finish()
    out_dir: str | None = None
    error: str | None = None

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def to_json(self) -> dict:
        """The summary as written to ``summary.json``.

        Returns
        -------
        dict
            JSON-serialisable; seconds and frames/s rounded.
        """
        return {
            "frames": self.frames, "seconds": round(self.seconds, 3), "fps": round(self.fps, 2),
            "interrupted": self.interrupted, "program_log": self.program_log, "timings": self.timings,
            "stages": self.stages, "out_dir": self.out_dir, "error": self.error,
        }


def source_fields(source) -> set[str]:
    """Record fields a source provides before any stage ran.

    Parameters
    ----------
    source : FrameSource

    Returns
    -------
    set of str
        ``left`` and ``right``, plus ``rig`` and ``rectified`` where the source has a rig.
    """
    have = {"left", "right"}
    if getattr(source, "rig", None) is not None:
        have |= {"rig", "rectified"}
    return have


class Pipeline:
    """The programs of one run, built from a :class:`PipelineConfig`.

    Stage instances are built once per program and kept, so switching away and back resumes a
    stateful stage (a SLAM filter) where it was.
    """

    def __init__(self, config: PipelineConfig):
        self.config = config
        self.programs: dict[str, list[Stage]] = {}
        for name, prog in config.programs.items():
            stages = []
            for i, (st, opts) in enumerate(prog.stages):
                merged = {**opts, **config.stage_options.get(st, {})}
                stages.append(make_stage(st, merged, where=f"program {name!r}, stage {i + 1}"))
            self.programs[name] = stages

    def check(self, source) -> None:
        """Check that every program's stage order can work on ``source``.

        Parameters
        ----------
        source : FrameSource

        Raises
        ------
        ConfigError
            A stage needs a field that neither the source nor an earlier stage provides.
        """
        have = source_fields(source)
        for stages in self.programs.values():
            check_order(stages, have, source_name=f"source {getattr(source, 'name', 'source')!r}")

    def run(self, source, out_dir: str | Path | None = None, *, progress: bool = False,
            switcher: ProgramSwitcher | None = None, on_frame=None) -> RunSummary:
        """Process every frame of ``source`` (up to ``config.max_frames``).

        Parameters
        ----------
        source : FrameSource
        out_dir : path, optional
            Where sinks write; also receives ``config.toml``, ``timings.csv``, ``timing.md``
            and ``summary.json``.
        progress : bool
            Show a rich progress bar with frames/s and ETA.
        switcher : ProgramSwitcher, optional
            Decides the program per frame; by default the configured program and the control
            file ``<out_dir>/control`` (or ``config.control_file``).
        on_frame : callable(record), optional
            Called after each finished frame (the live viewer, tests).

        Returns
        -------
        RunSummary
            What the run did (also written to ``summary.json``).
        """
        self.check(source)
        out = None if out_dir is None else Path(out_dir)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / "config.toml").write_text(self.config.to_toml())
        control = self.config.control_file or (None if out is None else out / "control")
        switcher = switcher or ProgramSwitcher(self.config.program, self.programs, control)
        ctx = RunContext(out_dir=out, source=source)
        try:
            ctx.frame_count = len(source)
        except TypeError:
            ctx.frame_count = None
        if self.config.max_frames is not None:
            ctx.frame_count = min(ctx.frame_count or self.config.max_frames, self.config.max_frames)
        timer = StageTimer(None if out is None else out / "timings.csv")
        summary = RunSummary(out_dir=None if out is None else str(out))
        started: list[Stage] = []
        bar = _progress(progress, ctx.frame_count)
        t_run = time.perf_counter()
        stop = _GracefulInterrupt()
        try:
            stop.install()
            it = iter(source)
            while self.config.max_frames is None or summary.frames < self.config.max_frames:
                if stop.requested:  # Ctrl-C: the last frame finished in every sink; stop here
                    summary.interrupted = True
                    break
                t0 = time.perf_counter()
                try:
                    pair = next(it)
                except StopIteration:
                    break
                t_src = (time.perf_counter() - t0) * 1e3
                program = switcher.at_frame(summary.frames)
                if not summary.program_log or summary.program_log[-1][1] != program:
                    summary.program_log.append((summary.frames, program))
                rec = FrameRecord.from_pair(pair, index=summary.frames)
                rec.program = program
                timer.add(rec.index, program, "source", t_src)
                for st in self.programs[program]:
                    if st not in started:
                        st.start(ctx)
                        started.append(st)
                    t = time.perf_counter()
                    rec = st.process(rec)
                    ms = (time.perf_counter() - t) * 1e3
                    rec.timings_ms[st.name] = ms
                    timer.add(rec.index, program, st.name, ms)
                timer.end_frame()
                summary.frames += 1
                if on_frame is not None:
                    on_frame(rec)
                if bar is not None:
                    bar[0].update(bar[1], advance=1, description=f"{program}")
        except KeyboardInterrupt:
            summary.interrupted = True
        except StereoSLAMError as exc:
            summary.error = str(exc)
            raise
        finally:
            stop.uninstall()
            summary.seconds = time.perf_counter() - t_run
            if bar is not None:
                bar[0].stop()
            for st in started:
                try:
                    summary.stages[st.name] = st.finish()
                except Exception as exc:  # a failing finish must not lose the other outputs
                    summary.stages[st.name] = {"finish_error": repr(exc)}
            timer.close()
            summary.timings = timer.table()
            if out is not None:
                (out / "timing.md").write_text(timer.markdown())
                (out / "summary.json").write_text(json.dumps(summary.to_json(), indent=2, default=jsonable))
            if hasattr(source, "close"):
                source.close()
        return summary


class _GracefulInterrupt:
    """SIGINT handling for a run: the first Ctrl-C lets the frame in flight finish in every stage
    and sink, so that all outputs end on the same frame; a second one stops at once."""

    def __init__(self):
        self.requested = False
        self._previous = None

    def _handler(self, _signum, _frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def install(self) -> None:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)

    def uninstall(self) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


def jsonable(o):
    """``json.dumps`` default for numpy values.

    Parameters
    ----------
    o : object
        A value ``json`` cannot write.

    Returns
    -------
    object
        A numpy scalar's Python value, an array's nested list, else ``str(o)``.
    """
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _progress(enabled: bool, total):
    if not enabled:
        return None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    class _FPS(TextColumn):
        def render(self, task):
            speed = task.finished_speed or task.speed
            from rich.text import Text

            return Text(f"{speed:.1f} frames/s" if speed else "… frames/s")

    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), _FPS(""),
                   TimeRemainingColumn(), transient=True)
    bar.start()
    task = bar.add_task("run", total=total)
    return bar, task
