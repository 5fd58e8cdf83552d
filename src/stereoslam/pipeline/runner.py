"""Run a pipeline over a frame source: program switching at frame boundaries, per-stage timing,
progress, and outputs that stay valid when the run is interrupted."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from stereoslam.errors import InputError, StereoSLAMError
from stereoslam.io.commit import RunFolder, stop_requested
from stereoslam.io.jsonfile import write_json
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

    def run(self, source, out_dir: str | Path | None = None, *, progress=None,
            switcher: ProgramSwitcher | None = None, on_frame=None, resume: bool = False) -> RunSummary:
        """Process every frame of ``source`` (up to ``config.max_frames``).

        Each finished frame is committed to ``<out_dir>/frames.commit`` after every sink wrote
        it (:class:`stereoslam.io.commit.RunFolder`, which also locks the folder); SIGINT and
        SIGTERM stop the run at the next frame boundary with every file ending on that frame.

        Parameters
        ----------
        source : FrameSource
        out_dir : path, optional
            Where sinks write; also receives ``config.toml``, ``timings.csv``, ``timing.md``,
            ``summary.json`` and the commit record.
        progress : callable, optional
            Called as ``progress(frames_done, frames_total)`` after each frame (total ``None``
            when unknown), e.g. :class:`stereoslam.cli._console.ProgressReporter`, the one
            progress display of the package.
        switcher : ProgramSwitcher, optional
            Decides the program per frame; by default the configured program and the control
            file ``<out_dir>/control`` (or ``config.control_file``).
        on_frame : callable(record), optional
            Called after each finished frame (the live viewer, tests).
        resume : bool
            Continue the interrupted run in ``out_dir`` after its last committed frame: the sinks
            append, ``source`` is seeked there, and stages that keep state from frame to frame
            (:attr:`Stage.stateful`) first see the committed frames again, without the sinks.

        Returns
        -------
        RunSummary
            What the run did (also written to ``summary.json``); after a resume, the whole run.

        Raises
        ------
        InputError
            ``out_dir`` is held by another run, or ``resume`` with a source that cannot seek.
        """
        self.check(source)
        out = None if out_dir is None else Path(out_dir)
        with RunFolder(out, resume=resume) as folder:
            return self._run(source, out, folder, progress, switcher, on_frame)

    def _run(self, source, out, folder: RunFolder, progress, switcher, on_frame) -> RunSummary:
        done = folder.records[-1] if folder.records else {}
        if out is not None and not folder.resume:
            (out / "config.toml").write_text(self.config.to_toml())
        control = self.config.control_file or (None if out is None else out / "control")
        switcher = switcher or ProgramSwitcher(done.get("program", self.config.program), self.programs, control)
        ctx = RunContext(out_dir=out, source=source)
        try:
            ctx.frame_count = len(source)
        except TypeError:
            ctx.frame_count = None
        if self.config.max_frames is not None:
            ctx.frame_count = min(ctx.frame_count or self.config.max_frames, self.config.max_frames)
        timer = StageTimer(None if out is None else out / "timings.csv")
        summary = RunSummary(out_dir=None if out is None else str(out), frames=done.get("frames", 0),
                             program_log=_program_log(folder.records))
        started: list[Stage] = []
        t_run = time.perf_counter() - done.get("seconds", 0.0)
        try:
            replay = summary.frames if any(st.stateful for sts in self.programs.values() for st in sts) else 0
            it = _frames_from(source, summary.frames - replay)
            if replay and not self._replay(it, folder.records, ctx, started):
                started.clear()  # stopped while replaying: the committed end-of-run files stay
                summary.interrupted = True
            while not summary.interrupted and (self.config.max_frames is None
                                               or summary.frames < self.config.max_frames):
                if stop_requested():  # SIGINT/SIGTERM: the last frame is committed; stop here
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
                folder.commit(summary.frames, program=program, seconds=round(time.perf_counter() - t_run, 3))
                if on_frame is not None:
                    on_frame(rec)
                if progress is not None:
                    progress(summary.frames, ctx.frame_count)
        except KeyboardInterrupt:  # the live viewer's q
            summary.interrupted = True
        except StereoSLAMError as exc:
            summary.error = str(exc)
            raise
        finally:
            summary.seconds = time.perf_counter() - t_run
            for st in started:
                try:
                    summary.stages[st.name] = st.finish()
                except Exception as exc:  # a failing finish must not lose the other outputs
                    summary.stages[st.name] = {"finish_error": repr(exc)}
            timer.close()
            summary.timings = timer.table()
            if out is not None:
                (out / "timing.md").write_text(timer.markdown())
                write_json(out / "summary.json", summary.to_json())
            if hasattr(source, "close"):
                source.close()
        return summary

    def _replay(self, it, records: list[dict], ctx: RunContext, started: list[Stage]) -> bool:
        """Feed the committed frames of a resumed run to the stages again, without the sinks and
        without an output folder, so that stateful stages are where the interrupted run left them.

        Returns False when a signal stopped the replay.
        """
        program_at = {r["frames"] - 1: r.get("program", self.config.program) for r in records}
        out, ctx.out_dir = ctx.out_dir, None
        try:
            for i in range(records[-1]["frames"]):
                if stop_requested():
                    return False
                pair = next(it, None)
                if pair is None:
                    raise InputError(f"cannot resume: the source ends at frame {i}, before the "
                                     f"{records[-1]['frames']} frames the run committed")
                rec = FrameRecord.from_pair(pair, index=i)
                rec.program = program_at.get(i, self.config.program)
                for st in self.programs[rec.program]:
                    if st.sink:
                        continue
                    if st not in started:
                        st.start(ctx)
                        started.append(st)
                    rec = st.process(rec)
        finally:
            ctx.out_dir = out
        return True


def _program_log(records: list[dict]) -> list:
    """``(first frame, program)`` of each program change in a run's commit records."""
    log: list = []
    for r in records:
        program = r.get("program")
        if program is not None and (not log or log[-1][1] != program):
            log.append((r["frames"] - 1, program))
    return log


def _frames_from(source, start: int):
    """An iterator over ``source`` from frame ``start`` on (a resumed run seeks there)."""
    if start == 0:
        return iter(source)
    seekable = getattr(source, "seekable", None)  # wrappers (RigSource) answer for what they wrap
    if seekable is None:
        seekable = hasattr(type(source), "__getitem__") and hasattr(type(source), "__len__")
    if not seekable:
        name = getattr(source, "name", type(source).__name__)
        raise InputError(f"cannot resume: source {name!r} cannot seek to frame {start} (live cameras, bags and "
                         "videos are read in order); start a new run")
    return (source[i] for i in range(start, len(source)))
