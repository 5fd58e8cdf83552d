"""Output folders as units: the lock (two runs into one folder), the per-frame commit record and
the readers that trust it, and ``stereoslam run --resume`` after SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.io.commit import COMMIT_FILE, RunFolder, committed_size, read_commits, stop_requested, track
from stereoslam.io.sources import FrameSource
from stereoslam.io.tum import TumWriter, read_tum
from stereoslam.pipeline.config import PipelineConfig
from stereoslam.pipeline.programs import Program
from stereoslam.pipeline.runner import Pipeline
from stereoslam.pipeline.stage import LineFile, Stage, register_stage
from stereoslam.types import StereoPair

REPO = Path(__file__).resolve().parents[2]
PY = [sys.executable, "-m", "stereoslam.cli.main"]
#: a deterministic program: features, SAD disparity, the feature check, points, and their files
RUN = ["run", "--source", "sim:room?frames=60&size=96x72", "--stages",
       "rectify,features,disparity,consistency,triangulate,write_features,write_disparity",
       "--set", 'disparity.method="sad"', "--set", "disparity.max_disparity=16", "--set", "write_disparity.png=false",
       "--quiet"]


def _cli(args, **kw):
    return subprocess.run(PY + args, cwd=REPO, capture_output=True, text=True, timeout=300, **kw)


def _wait_for_commits(proc, out: Path, n: int) -> None:
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        if len(read_commits(out)) >= n:
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {n} commits: {proc.stderr.read()[-600:]}")
        time.sleep(0.02)
    proc.kill()
    pytest.fail(f"no {n} commits in time")


class _Frames(FrameSource):
    """n tiny frames, seekable or not."""

    name = "frames"

    def __init__(self, n: int):
        self.n = n

    def __iter__(self):
        for i in range(self.n):
            img = np.full((4, 6), i, np.uint8)
            yield StereoPair(img, img, 0.1 * i, None, None, i)


class _SeekableFrames(_Frames):
    def __len__(self):
        return self.n

    def __getitem__(self, i):
        img = np.full((4, 6), i, np.uint8)
        return StereoPair(img, img, 0.1 * i, None, None, i)


@register_stage
class _CountStage(Stage):
    """Test stage with state: how many frames it has seen (1 on its first)."""

    name = "_count"
    provides = ("detections",)
    stateful = True

    def __init__(self, params=None):
        super().__init__(params)
        self.seen = 0

    def process(self, rec):
        self.seen += 1
        rec["detections"] = {"seen": self.seen}
        return rec


@register_stage
class _SameCountStage(_CountStage):
    """The same stage declared stateless: a resumed run does not replay frames to it."""

    name = "_count_stateless"
    stateful = False


@register_stage
class _WriteCount(Stage):
    """Test sink: one line ``index seen`` per frame."""

    name = "_write_count"
    requires = ("detections",)
    sink = True

    @dataclass(frozen=True)
    class Params:
        pass

    def __init__(self, params=None):
        super().__init__(params)
        self._f = LineFile(header="index seen\n")

    def process(self, rec):
        path = self.out_path("count.txt")
        if path is not None:
            self._f.write(path, f"{rec.index} {rec['detections']['seen']}\n")
        return rec

    def finish(self):
        self._f.close()
        return {}


def _count_config(stage="_count"):
    prog = Program("c", "count", ((stage, {}), ("_write_count", {})))
    return PipelineConfig(program="c", programs={"c": prog})


def test_commit_record_is_what_readers_trust(tmp_path):
    T = np.eye(4)
    with RunFolder(tmp_path) as folder:
        with TumWriter(tmp_path / "trajectory.tum") as w:
            for i in range(3):
                w.write(0.1 * i, T)
                folder.commit(i + 1)
            w.write(0.3, T)  # written, then killed before its commit
            t, _ = read_tum(tmp_path / "trajectory.tum")
            np.testing.assert_allclose(t, [0.0, 0.1, 0.2])
    records = read_commits(tmp_path)
    assert [r["frames"] for r in records] == [1, 2, 3, 3]  # the last: the clean end, final sizes
    assert committed_size(tmp_path / "trajectory.tum") == (tmp_path / "trajectory.tum").stat().st_size
    assert len(read_tum(tmp_path / "trajectory.tum")[0]) == 4
    with open(tmp_path / COMMIT_FILE, "a") as fh:
        fh.write('{"frames": 9, "siz')  # a torn line: that frame was never committed
    assert [r["frames"] for r in read_commits(tmp_path)] == [1, 2, 3, 3]
    assert track(tmp_path / "trajectory.tum") is False  # no folder held: nothing recorded


def test_signal_inside_a_run_folder_sets_the_flag_and_raises_nowhere():
    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers can only be installed from the main thread")
    before = signal.getsignal(signal.SIGTERM)
    with RunFolder(None):
        assert not stop_requested()
        os.kill(os.getpid(), signal.SIGINT)
        assert stop_requested()
        os.kill(os.getpid(), signal.SIGTERM)  # a second one, during the shutdown: ignored
        os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGTERM) is before  # the caller's handlers are back
    with RunFolder(None):
        assert not stop_requested()  # a new run does not inherit the old signal


def test_second_run_into_a_held_folder_refuses_with_the_holders_pid(tmp_path):
    with RunFolder(tmp_path / "out"):
        # the lock is per process; a child asking for the same folder is refused, and so is this
        # process through another path to it
        child = subprocess.run([sys.executable, "-c", "from stereoslam.io.commit import RunFolder\n"
                                f"RunFolder({str(tmp_path / 'out')!r}).__enter__()"],
                               capture_output=True, text=True, timeout=60)
        assert child.returncode != 0
        assert f"{tmp_path / 'out'} is in use by another stereoslam run (PID {os.getpid()})" in child.stderr
    with RunFolder(tmp_path / "out"):  # released at the end of the run
        pass


def test_resume_refuses_a_source_that_cannot_seek(tmp_path):
    cfg = _count_config("_count_stateless")
    Pipeline(cfg).run(_SeekableFrames(6), tmp_path, on_frame=lambda rec: rec.index == 2 and _stop())
    with pytest.raises(InputError, match="cannot resume: source 'frames' cannot seek to frame 3"):
        Pipeline(cfg).run(_Frames(6), tmp_path, resume=True)
    # without replaying, the stateless stage counts from 1 again after the seek: what `stateful`
    # is for
    Pipeline(cfg).run(_SeekableFrames(6), tmp_path, resume=True)
    assert (tmp_path / "count.txt").read_text().splitlines()[1:] == ["0 1", "1 2", "2 3", "3 1", "4 2", "5 3"]


def _stop():
    raise KeyboardInterrupt  # what the live viewer's q does


def test_resume_feeds_stateful_stages_the_committed_frames_again(tmp_path):
    cfg = _count_config()
    whole = Pipeline(cfg).run(_SeekableFrames(10), tmp_path / "whole")
    part = Pipeline(cfg).run(_SeekableFrames(10), tmp_path / "part", on_frame=lambda rec: rec.index == 3 and _stop())
    assert part.interrupted and part.frames == 4
    assert (tmp_path / "part" / "count.txt").read_text().splitlines()[-1] == "3 4"
    summary = Pipeline(cfg).run(_SeekableFrames(10), tmp_path / "part", resume=True)
    assert summary.frames == whole.frames == 10 and not summary.interrupted
    assert (tmp_path / "part" / "count.txt").read_text() == (tmp_path / "whole" / "count.txt").read_text()
    assert summary.program_log == [(0, "c")]
    assert [r["frames"] for r in summary.timings] == [10, 10, 10]  # the first part's rows read back
    assert read_commits(tmp_path / "part")[-1]["frames"] == 10


def test_resume_after_sigkill_equals_an_uninterrupted_run(tmp_path):
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert _cli(RUN + ["--out", str(whole)]).returncode == 0
    proc = subprocess.Popen(PY + RUN + ["--out", str(part)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _wait_for_commits(proc, part, 20)
    proc.kill()
    proc.communicate(timeout=60)
    assert not (part / "summary.json").exists()
    # what a kill in the middle of a frame leaves: a row of some stages, half a feature line, a
    # torn commit line
    with open(part / "timings.csv", "a") as fh:
        fh.write("99,custom,rectify,1.0\n99,custom,feat")
    with open(part / "features.csv", "a") as fh:
        fh.write("99,9.9,1.0,2.0")
    with open(part / COMMIT_FILE, "a") as fh:
        fh.write('{"frames": 1')
    res = _cli(["run", "--resume", str(part), "--quiet"])
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert (part / "features.csv").read_bytes() == (whole / "features.csv").read_bytes()
    names = sorted(p.name for p in (whole / "disparity").iterdir())
    assert len(names) == 60 and names == sorted(p.name for p in (part / "disparity").iterdir())
    for name in names:
        assert (part / "disparity" / name).read_bytes() == (whole / "disparity" / name).read_bytes(), name
    summary = json.loads((part / "summary.json").read_text())
    assert summary["frames"] == 60 and not summary["interrupted"]
    assert {r["stage"]: r["frames"] for r in summary["timings"]} == \
        {r["stage"]: r["frames"] for r in json.loads((whole / "summary.json").read_text())["timings"]}
    rows = (part / "timings.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == [int(r.split(",")[0]) for r in
                                                    (whole / "timings.csv").read_text().splitlines()[1:]]
    assert read_commits(part)[-1]["frames"] == 60


def test_resume_takes_no_other_options(tmp_path):
    res = _cli(["run", "--resume", str(tmp_path), "--source", "sim:room"])
    assert res.returncode == 2 and res.stderr.splitlines() == [
        "stereoslam: error: --resume continues a run with its own config.toml; drop --source"]
    res = _cli(["run", "--resume", str(tmp_path)])
    assert res.returncode == 2 and res.stderr.splitlines() == [
        f"stereoslam: error: cannot resume {tmp_path}: no config.toml there (not the folder of a stereoslam run)"]


def test_two_runs_into_one_folder(tmp_path):
    out = tmp_path / "out"
    # longer than the others take to start and meet the lock; stopped with SIGINT once they did
    long_run = [a.replace("frames=60", "frames=2000") for a in RUN] + ["--out", str(out)]
    first = subprocess.Popen(PY + long_run, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_commits(first, out, 1)
    others = {  # every command that writes a folder, started while the first run holds it
        "run": long_run,
        "vo": ["vo", "--source", "sim:room?frames=5&size=96x72", "--out", str(out), "--quiet"],
        "sim room": ["sim", "room", "--frames", "5", "--size", "96x72", "--out", str(out), "--quiet"],
        "fastslam": ["fastslam", "--source", "landmarks:room?frames=5", "--out", str(out), "--quiet"],
    }
    procs = {k: subprocess.Popen(PY + a, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for k, a in others.items()}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=240)
        assert proc.returncode == 2, (name, err)
        assert err.splitlines() == [f"stereoslam: error: {out} is in use by another stereoslam run (PID {first.pid}); "
                                    "wait for it to finish or choose another --out folder"], name
    assert first.poll() is None, "the first run must still be running (make its source longer)"
    first.send_signal(signal.SIGINT)
    _, err = first.communicate(timeout=300)
    n = read_commits(out)[-1]["frames"]
    assert first.returncode == 130 and err.splitlines() == [f"stereoslam: interrupted after {n} frames"]
    # the first run's files are whole and its own: no row of another run, every frame once
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == n and summary["interrupted"] and n >= 1
    rows = (out / "timings.csv").read_text().splitlines()
    assert rows[0] == "frame,program,stage,ms" and len(rows) == 1 + n * 8  # source + 7 stages
    frames = [int(r.split(",")[0]) for r in rows[1:]]
    assert frames == sorted(frames) and set(frames) == set(range(n))
    feats = (out / "features.csv").read_text().splitlines()
    assert feats[0].startswith("frame,") and all(len(r.split(",")) == 8 for r in feats[1:])
    assert max(int(r.split(",")[0]) for r in feats[1:]) < n
    assert len(list((out / "disparity").iterdir())) == n
    for theirs in ("sequences", "trajectory_mean.tum", "config.json", "trajectory.tum"):
        assert not (out / theirs).exists(), theirs
    for name, size in read_commits(out)[-1]["sizes"].items():
        assert (out / name).stat().st_size == size, name
