"""SIGINT and SIGTERM at 0.2 s, at 2 s and in the middle of the frames (twice there), to ``run``,
``vo``, ``fastslam`` and ``sim room``: exit 130, one ``interrupted after N frames`` line and nothing
else on stderr, no traceback, and every file of the folder agreeing on those N frames.

The eight processes of one moment (four commands, two signals) run at once, to keep the time down.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stereoslam.io.commit import read_commits
from stereoslam.io.ply import read_ply
from stereoslam.io.tum import read_tum

REPO = Path(__file__).resolve().parents[2]
SOURCE = "sim:room?frames=400&size=96x72"  # long enough that no command finishes before its signal
RATE = 10.0  # frames per second of the simulated camera: frame i is at i / RATE seconds


def _args(command: str, out: Path) -> list[str]:
    return {
        "run": ["run", "--source", SOURCE, "--program", "features", "--set", "disparity.max_disparity=16"],
        "vo": ["vo", "--source", SOURCE],
        "fastslam": ["fastslam", "--source", SOURCE],
        # 2000: 400 frames of the room took under 2 s on a quiet 2-core machine
        "sim room": ["sim", "room", "--frames", "2000", "--size", "96x72"],
    }[command] + ["--out", str(out), "--quiet"]


def _lines(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]


def _csv(path: Path) -> list[dict]:
    return list(csv.DictReader(_lines(path)))


def _committed(out: Path) -> int:
    """The frames of the last commit; every file it lists ends where it said."""
    records = read_commits(out)
    if not records:
        return 0
    for name, size in records[-1]["sizes"].items():
        assert (out / name).stat().st_size == size, f"{name} holds more or less than its last commit"
    return records[-1]["frames"]


def _check_run(out: Path, n: int) -> None:
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == n and summary["interrupted"]
    assert (out / "timing.md").read_text().startswith("| stage")
    rows = _csv(out / "timings.csv")
    stages = ["source", "rectify", "features", "disparity", "consistency", "triangulate", "write_features"]
    assert [(int(r["frame"]), r["stage"]) for r in rows] == [(i, s) for i in range(n) for s in stages]
    feats = _csv(out / "features.csv") if n else []
    assert all(int(r["frame"]) < n for r in feats)
    if n:
        assert int(feats[-1]["frame"]) == n - 1  # the room always shows corners


def _check_vo(out: Path, n: int) -> None:
    assert json.loads((out / "config.json").read_text())["slam"] is False
    t, _ = read_tum(out / "trajectory.tum")
    np.testing.assert_allclose(t, np.arange(n) / RATE, atol=1e-6)  # every frame tracked, none more
    if n:
        xyz, _ = read_ply(out / "cloud.ply")
        assert len(xyz) > 0 and np.isfinite(xyz).all()
        assert len(read_tum(out / "keyframes.tum")[0]) >= 1
        assert set(json.loads((out / "timing.json").read_text())) >= {"total"}


def _check_fastslam(out: Path, n: int) -> None:
    if not n:  # stopped before its first frame: nothing written
        assert not (out / "trajectory_mean.tum").exists()
        return
    for name in ("trajectory_mean.tum", "trajectory_best.tum", "groundtruth.tum"):
        t, _ = read_tum(out / name)
        np.testing.assert_allclose(t, np.arange(n) / RATE, atol=1e-6, err_msg=name)
    assert json.loads((out / "metrics.json").read_text())["frames"] == n
    rows = _csv(out / "observations.csv")
    assert sum(r["kind"] == "odom" for r in rows) == n  # one odometry row per frame
    assert max(float(r["t"]) for r in rows) == pytest.approx((n - 1) / RATE)
    assert (out / "map_and_path.png").stat().st_size > 0


def _check_sim(out: Path, n: int) -> None:
    seq = out / "sequences" / "00"
    if (out / "sim.json").exists():
        assert json.loads((out / "sim.json").read_text())["frames"] == n
    else:
        assert n == 0
    if not seq.exists():
        assert n == 0
        return
    assert len(_lines(seq / "times.txt")) == n
    assert len(_lines(out / "poses" / "00.txt")) == n
    assert len(_lines(out / "odometry" / "00.txt")) == n
    for side in ("image_0", "image_1"):
        assert sorted(p.name for p in (seq / side).iterdir()) == [f"{i:06d}.png" for i in range(n)]


CHECKS = {"run": _check_run, "vo": _check_vo, "fastslam": _check_fastslam, "sim room": _check_sim}


def _signal_all(tmp_path: Path, moment: str) -> None:
    """Start every command with both signals, send each its signal at ``moment``, check the files.

    At 0.2 s the processes start one after the other: eight interpreters starting at once on a
    small machine may not have run a line of stereoslam by then (before that, Python's own
    handler prints a traceback, which no program can prevent).
    """
    jobs = []
    try:
        for command in CHECKS:
            for sig in (signal.SIGINT, signal.SIGTERM):
                out = tmp_path / f"{command.replace(' ', '_')}-{sig.name}"
                proc = subprocess.Popen([sys.executable, "-m", "stereoslam.cli.main", *_args(command, out)], cwd=REPO,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                jobs.append((command, sig, out, proc, time.monotonic()))
                if moment == "0.2":
                    time.sleep(0.2)
                    proc.send_signal(sig)
                    # one at a time: eight starting processes on two cores would not all reach their
                    # first line of Python (the handlers) within 0.2 s, the child's own start-up aside
                    proc.wait(timeout=120)
        pending = [] if moment == "0.2" else list(jobs)
        deadline = time.monotonic() + 300
        while pending and time.monotonic() < deadline:
            for job in list(pending):
                command, sig, out, proc, t0 = job
                if proc.poll() is not None:
                    pytest.fail(f"{command} ended before its signal: {proc.stderr.read()[-800:]}")
                due = len(read_commits(out)) >= 3 if moment == "mid" else time.monotonic() - t0 >= float(moment)
                if due:
                    proc.send_signal(sig)
                    if moment == "mid":  # a second one during the shutdown must not tear a file
                        time.sleep(0.05)
                        proc.send_signal(sig)
                    pending.remove(job)
            time.sleep(0.01)
        for *_, proc, _ in pending:
            proc.kill()
        assert not pending, f"{[j[0] for j in pending]} did not reach 3 frames in time"
        for command, sig, out, proc, _ in jobs:
            _, err = proc.communicate(timeout=300)
            where = f"{command} after {sig.name} at {moment}"
            assert "Traceback" not in err, f"{where}: {err[-1500:]}"
            n = _committed(out) if out.exists() else 0
            assert proc.returncode == 130, f"{where}: exit {proc.returncode}, {err[-800:]}"
            assert err.splitlines() == [f"stereoslam: interrupted after {n} frames"], where
            if moment == "mid":
                assert n >= 3, where
            if out.exists():
                CHECKS[command](out, n)
    finally:  # a failed check must not leave running children or open pipes to a later test
        for *_, proc, _ in jobs:
            if proc.poll() is None:
                proc.kill()
            proc.wait(timeout=60)
            proc.stdout.close()
            proc.stderr.close()


@pytest.mark.parametrize("moment", ["0.2", "2", "mid"])
def test_signal_stops_every_command_with_agreeing_files(tmp_path, moment):
    _signal_all(tmp_path, moment)


def test_a_start_up_signal_inside_the_import_machinery_is_delivered_again_not_raised_there(monkeypatch):
    # raised in importlib's own frames (a module lock's weakref callback), the KeyboardInterrupt
    # would be printed as "Exception ignored in ..." with a traceback and dropped
    import types

    from stereoslam.io import _interrupt as I

    timers = []

    class Timer:
        def __init__(self, delay, fn, args):
            timers.append((delay, fn, args))

        def start(self):
            pass

    monkeypatch.setattr(I.threading, "Timer", Timer)
    monkeypatch.setattr(I._state, "signum", None)
    monkeypatch.setattr(I._state, "folders", [])
    importlib_frame = types.SimpleNamespace(f_code=types.SimpleNamespace(co_filename="<frozen importlib._bootstrap>"))
    I._handler(signal.SIGTERM, importlib_frame)
    assert timers == [(I.REDELIVER_S, os.kill, (os.getpid(), signal.SIGTERM))]
    assert I._state.signum is None  # not taken yet: the redelivered signal is
    with pytest.raises(KeyboardInterrupt):  # in ordinary code, start-up stops at once
        I._handler(signal.SIGTERM, sys._getframe())
    assert I._state.signum == signal.SIGTERM
