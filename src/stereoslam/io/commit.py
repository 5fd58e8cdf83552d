"""Output folders that survive interruption: a lock, a per-frame commit record, and a stop at the
next frame boundary on SIGINT or SIGTERM.

Every command that runs frames into a folder (``stereoslam run``, ``vo``, ``slam``, ``fastslam``,
``demo``, ``robocup``, ``sim room``) holds it with :class:`RunFolder`:

* ``OUT/.lock`` is ``flock``-ed for the whole run and holds the run's PID, so a second run into
  the same folder refuses with one line instead of interleaving rows with the first;
* ``OUT/frames.commit`` gets one JSON line per finished frame, written after all of that frame's
  outputs were flushed: ``{"frames": N, ..., "sizes": {file: bytes}}`` with the size of every
  append-only file (:func:`track`) at that moment. A frame is a unit: readers
  (:func:`committed_size`, :func:`stereoslam.io.tum.read_tum`) and ``stereoslam run --resume``
  trust only committed frames, so a run killed with SIGKILL in the middle of a frame leaves the
  sinks' extra lines behind the last record, never in it. The record is flushed, not fsync-ed:
  it survives the process, as the flushed outputs it describes do, not a power cut.

Signals: :func:`install_signal_handlers` (the CLI's first act) makes SIGINT and SIGTERM set a flag
while a run folder is held; the frame loops test :func:`stop_requested` at each frame boundary,
finish the files and return, and the CLI prints ``stereoslam: interrupted after N frames`` and
exits 130. Later signals are ignored until the process ends, so they cannot tear a file. Outside
a run (start-up, argument parsing) the first signal raises :class:`KeyboardInterrupt` at once:
there is nothing to save yet. Used from Python without the CLI, :class:`RunFolder` installs the same
handlers for its duration (main thread only).
"""

from __future__ import annotations

import json
import os
import signal
import threading
from pathlib import Path

from stereoslam.errors import DatasetError, InputError
from stereoslam.io._interrupt import _SIGNALS, _handler, _state, install_signal_handlers, interrupted, stop_requested
from stereoslam.io.jsonfile import dumps_json

__all__ = ["COMMIT_FILE", "LOCK_FILE", "RunFolder", "StoppingSource", "committed_size", "install_signal_handlers",
           "interrupted", "read_commits", "stop_requested", "track"]

COMMIT_FILE = "frames.commit"
LOCK_FILE = ".lock"


def track(path) -> bool:
    """Register an append-only output file with the innermost run folder holding it.

    Each commit then records its size. Writers that stream a file frame by frame call this when
    they open it (:class:`~stereoslam.io.tum.TumWriter`, :class:`~stereoslam.io.ply.PlyWriter`,
    the pipeline's ``LineFile`` and timings).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    bool
        True when the file continues the committed part of a resumed run (it was cut to its
        committed size): open it for appending and write no header. False for a fresh file, and
        for a file outside every run folder (nothing is recorded).
    """
    p = Path(path).resolve()
    for folder in reversed(_state.folders):
        if folder.root is not None and p.is_relative_to(folder.root):
            folder = folder._outer or folder
            name = p.relative_to(folder.root).as_posix()
            folder._tracked.setdefault(name, p)
            return name in folder._resumed
    return False


class RunFolder:
    """The output folder of one run: its lock, its commit record, its stop flag.

    Use as a context manager around everything the run writes.

    Parameters
    ----------
    path : str, Path or None
        The folder (created); ``None`` for a run that writes no folder: nothing is locked or
        recorded, but signals still stop it at a frame boundary.
    resume : bool
        Continue the run recorded in the folder: every file of its last commit is cut back to
        its committed size (the frame in flight when it was killed is dropped) and :attr:`records`
        holds its commits; :func:`track` tells the writers to append.

    Attributes
    ----------
    records : list of dict
        The commits of the resumed run (empty for a fresh one), oldest first.

    Raises
    ------
    InputError
        The folder cannot be created, or another process holds it (the message names the folder
        and that process's PID).
    DatasetError
        ``resume`` and a committed file is shorter than its record says.
    """

    def __init__(self, path, *, resume: bool = False):
        self.path = None if path is None else Path(path)
        self.root = None if path is None else self.path.resolve()
        self.resume = resume
        self.records: list[dict] = []
        self._tracked: dict[str, Path] = {}
        self._resumed: set[str] = set()
        self._lock_fd = self._record = None
        self._last: dict | None = None  # the latest commit, without its sizes
        self._outer = None  # the folder already held when this one names the same path
        self._previous = None  # handlers to put back when this folder installed its own

    def __enter__(self) -> RunFolder:
        if not _state.folders:
            _state.signum = None  # a new run: a signal of a finished one does not stop it
            if not _state.installed and threading.current_thread() is threading.main_thread():
                self._previous = [signal.signal(s, _handler) for s in _SIGNALS]
        self._outer = next((f for f in _state.folders if self.root is not None and f.root == self.root), None)
        _state.folders.append(self)
        try:
            if self.root is not None and self._outer is None:
                self._open()
        except BaseException:
            self._release()
            raise
        return self

    def _open(self) -> None:
        from stereoslam._validate import writing

        with writing(self.path, folder=True):
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        import fcntl

        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            pid = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise InputError(f"{self.path} is in use by another stereoslam run (PID {pid}); wait for it "
                             "to finish or choose another --out folder") from None
        self._lock_fd = fd
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        record = self.path / COMMIT_FILE
        if self.resume:
            self.records = read_commits(self.path)
            self._cut_back(record)
            if self.records:
                self._last = {k: v for k, v in self.records[-1].items() if k != "sizes"}
        self._record = open(record, "a" if self.resume else "w")

    def _cut_back(self, record: Path) -> None:
        """Cut the record after its last whole line and every committed file to its size."""
        keep = "".join(dumps_json(r, indent=None) + "\n" for r in self.records)
        record.write_text(keep)
        if not self.records:
            return
        for name, size in self.records[-1]["sizes"].items():
            p = self.path / name
            have = p.stat().st_size if p.is_file() else -1
            if have < size:
                raise DatasetError(f"cannot resume {self.path}: {name} holds {max(have, 0)} bytes, fewer than "
                                   f"the {size} its last committed frame recorded")
            os.truncate(p, size)
            self._resumed.add(name)

    def commit(self, frames: int, **info) -> None:
        """Record that ``frames`` frames are finished: every tracked file holds their outputs.

        Parameters
        ----------
        frames : int
            Frames finished so far (the last one included).
        **info
            JSON values stored with the record (``program``, ``seconds``).

        Returns
        -------
        None
        """
        _state.frames = int(frames)
        self._last = {"frames": int(frames), **info}
        if self._outer is not None:
            self._outer.commit(frames, **info)
            return
        if self._record is None:
            return
        from stereoslam._validate import writing

        sizes = {name: p.stat().st_size for name, p in self._tracked.items() if p.is_file()}
        with writing(self.path / COMMIT_FILE):  # a full disk: one line, not an OSError
            self._record.write(dumps_json({"frames": int(frames), **info, "sizes": sizes}, indent=None) + "\n")
            self._record.flush()

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None and self._record is not None and self._last is not None:
            # files rewritten at the end (a SLAM trajectory) are committed with their final size
            self.commit(**self._last)
        self._release()

    def _release(self) -> None:
        if self._record is not None:
            self._record.close()
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock; the file stays (unlinking it would race)
        self._record = self._lock_fd = None
        if self in _state.folders:
            _state.folders.remove(self)
        if self._previous is not None:
            for s, h in zip(_SIGNALS, self._previous, strict=True):
                signal.signal(s, h)
            self._previous = None


def read_commits(folder) -> list[dict]:
    """The commit records of a run folder, oldest first; a torn last line is left out.

    Parameters
    ----------
    folder : str or Path

    Returns
    -------
    list of dict
        Each with ``frames`` (frames finished) and ``sizes`` (bytes per tracked file, names
        relative to the folder); empty without a record.
    """
    p = Path(folder) / COMMIT_FILE
    out = []
    if not p.is_file():
        return out
    for line in p.read_text(errors="replace").splitlines():
        try:
            rec = json.loads(line)
        except ValueError:
            break  # killed while writing it: the frame was not committed
        if not isinstance(rec, dict) or not isinstance(rec.get("frames"), int) or \
                not isinstance(rec.get("sizes"), dict):
            break
        out.append(rec)
    return out


def committed_size(path) -> int | None:
    """How many bytes of ``path`` its run folder's last commit vouches for.

    Parameters
    ----------
    path : str or Path
        A file directly inside a run folder (``OUT/trajectory.tum``).

    Returns
    -------
    int or None
        The committed size; ``None`` when the folder has no commit record or the record does not
        list the file (read it whole).
    """
    p = Path(path)
    records = read_commits(p.parent)
    if not records:
        return None
    return records[-1]["sizes"].get(p.name)


class StoppingSource:
    """A frame source that ends at the first frame boundary after SIGINT or SIGTERM.

    Every attribute (``rig``, ``name``, ``T_base_cam``, ``len()``) is the wrapped source's, so the
    algorithms that take a source take this one.

    Parameters
    ----------
    source : iterable of StereoPair
    """

    def __init__(self, source):
        self.source = source
        self.yielded = 0

    def __getattr__(self, name):
        if name == "source":
            raise AttributeError(name)
        return getattr(self.source, name)

    def __len__(self) -> int:
        return len(self.source)

    def __iter__(self):
        it = iter(self.source)
        while not stop_requested():
            try:
                pair = next(it)
            except StopIteration:
                return
            self.yielded += 1
            yield pair
